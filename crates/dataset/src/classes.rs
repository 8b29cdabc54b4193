//! Class indices of a data set and `classes.json`.
//!
//! The taxonomy's classes of each level, in taxonomy order, are numbered 0..K−1 (the
//! `segment` values; −1 = unlabelled). Semantic3D's labels are that index + 1 (0 = unlabelled);
//! S3DIS file names use [`ClassEntry::s3dis_name`] (no `_`, which the loaders split on).

use crate::Split;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// Taxonomy ids → contiguous class indices, per level.
#[derive(Clone, Debug)]
pub struct ClassMap {
    index: [HashMap<u16, i32>; 3],
    classes: [Vec<taxonomy::Class>; 3],
}

impl ClassMap {
    /// The classes of `t`, numbered per level in taxonomy order.
    pub fn new(t: &taxonomy::Taxonomy) -> ClassMap {
        let index = std::array::from_fn(|l| {
            t.levels[l]
                .iter()
                .enumerate()
                .map(|(i, c)| (c.id, i as i32))
                .collect()
        });
        ClassMap {
            index,
            classes: t.levels.clone(),
        }
    }
    /// The index of taxonomy id `id` at `level` (1–3); −1 for 0 or an unknown id.
    pub fn index(&self, level: u8, id: u16) -> i32 {
        self.index[level as usize - 1]
            .get(&id)
            .copied()
            .unwrap_or(-1)
    }
    /// Number of classes at `level`.
    pub fn len(&self, level: u8) -> usize {
        self.classes[level as usize - 1].len()
    }
    /// True without classes at `level`.
    pub fn is_empty(&self, level: u8) -> bool {
        self.len(level) == 0
    }
    /// The S3DIS file-name class of index `i` at `level`.
    pub fn s3dis_name(&self, level: u8, i: i32) -> String {
        s3dis_name(&self.classes[level as usize - 1][i as usize].name)
    }
    /// `classes.json` from the per-split point counts of each level.
    pub fn file(&self, level: u8, counts: &[Vec<SplitCounts>; 3]) -> ClassesFile {
        let levels: Vec<LevelClasses> = (1..=3u8)
            .map(|l| LevelClasses {
                level: l,
                classes: self.entries(l, &counts[l as usize - 1]),
            })
            .collect();
        let chosen = &levels[level as usize - 1].classes;
        let present: Vec<&ClassEntry> = chosen.iter().filter(|c| c.present).collect();
        ClassesFile {
            level,
            ignore_index: -1,
            semantic3d_unlabelled: 0,
            names: chosen.iter().map(|c| c.name.clone()).collect(),
            s3dis_names: chosen.iter().map(|c| c.s3dis_name.clone()).collect(),
            present_indices: present.iter().map(|c| c.index).collect(),
            present_names: present.iter().map(|c| c.name.clone()).collect(),
            classes: levels[level as usize - 1].classes.clone(),
            levels,
        }
    }
    fn entries(&self, level: u8, counts: &[SplitCounts]) -> Vec<ClassEntry> {
        let l = level as usize - 1;
        let counts: Vec<SplitCounts> = (0..self.classes[l].len())
            .map(|i| counts.get(i).copied().unwrap_or_default())
            .collect();
        let train: Vec<u64> = counts.iter().map(|c| c.train).collect();
        let basis = if train.iter().sum::<u64>() > 0 {
            train
        } else {
            counts.iter().map(SplitCounts::total).collect()
        };
        let (inverse, median) = weights(&basis);
        self.classes[l]
            .iter()
            .enumerate()
            .map(|(i, c)| {
                let parent_index = c.parent.as_ref().filter(|_| l > 0).and_then(|p| {
                    self.classes[l - 1]
                        .iter()
                        .position(|q| &q.name == p)
                        .map(|k| k as i32)
                });
                ClassEntry {
                    index: i as i32,
                    taxonomy_id: c.id,
                    name: c.name.clone(),
                    s3dis_name: s3dis_name(&c.name),
                    semantic3d_label: i as i32 + 1,
                    color: c.color.clone(),
                    parent: c.parent.clone(),
                    parent_index,
                    points: counts[i],
                    present: counts[i].total() > 0,
                    weight_inverse_frequency: inverse[i],
                    weight_median_frequency: median[i],
                }
            })
            .collect()
    }
}

/// A class name as an S3DIS file-name prefix: `_` and spaces become `-`.
pub fn s3dis_name(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c == '_' || c.is_whitespace() {
                '-'
            } else {
                c
            }
        })
        .collect()
}

/// Inverse-frequency (total / (K · n_c)) and median-frequency (median f / f_c) weights over
/// the classes with points; 0 for classes without.
fn weights(n: &[u64]) -> (Vec<f64>, Vec<f64>) {
    let total: u64 = n.iter().sum();
    let present: Vec<f64> = n
        .iter()
        .filter(|&&c| c > 0)
        .map(|&c| c as f64 / total as f64)
        .collect();
    let k = present.len() as f64;
    let mut sorted = present.clone();
    sorted.sort_by(f64::total_cmp);
    let median = match sorted.len() {
        0 => 0.0,
        m if m % 2 == 1 => sorted[m / 2],
        m => 0.5 * (sorted[m / 2 - 1] + sorted[m / 2]),
    };
    let inverse = n
        .iter()
        .map(|&c| {
            if c > 0 {
                total as f64 / (k * c as f64)
            } else {
                0.0
            }
        })
        .collect();
    let med = n
        .iter()
        .map(|&c| {
            if c > 0 {
                median / (c as f64 / total as f64)
            } else {
                0.0
            }
        })
        .collect();
    (inverse, med)
}

/// Points of a class per split.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SplitCounts {
    /// Training points.
    pub train: u64,
    /// Validation points.
    pub val: u64,
    /// Test points.
    pub test: u64,
}

impl SplitCounts {
    /// Adds `n` points of `split`.
    pub fn add(&mut self, split: Split, n: u64) {
        match split {
            Split::Train => self.train += n,
            Split::Val => self.val += n,
            Split::Test => self.test += n,
        }
    }
    /// All splits.
    pub fn total(&self) -> u64 {
        self.train + self.val + self.test
    }
}

/// A class of `classes.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClassEntry {
    /// The value in `segment*.npy` (0..K−1).
    pub index: i32,
    /// The taxonomy's id (the LAS extra-bytes value).
    pub taxonomy_id: u16,
    /// Name.
    pub name: String,
    /// The S3DIS annotation-file prefix.
    pub s3dis_name: String,
    /// The Semantic3D `.labels` value (index + 1; 0 = unlabelled).
    pub semantic3d_label: i32,
    /// Display colour `#rrggbb` (never a point feature).
    pub color: String,
    /// Parent class name (one level up).
    pub parent: Option<String>,
    /// Parent class index (one level up).
    pub parent_index: Option<i32>,
    /// Points per split.
    pub points: SplitCounts,
    /// Whether the data set holds points of it (in any split).
    #[serde(default)]
    pub present: bool,
    /// total / (K · n_c) over the training points (all points if training is empty).
    pub weight_inverse_frequency: f64,
    /// median frequency / frequency (Eigen & Fergus), same basis.
    pub weight_median_frequency: f64,
}

/// The classes of one level.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LevelClasses {
    /// Level 1–3.
    pub level: u8,
    /// Classes in index order.
    pub classes: Vec<ClassEntry>,
}

/// `classes.json`: the class list of the chosen level (the only configuration a loader
/// needs), with every level beside it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClassesFile {
    /// The level of `segment.npy`, the S3DIS names and the Semantic3D labels.
    pub level: u8,
    /// Unlabelled in `segment*.npy` (−1).
    pub ignore_index: i32,
    /// Unlabelled in Semantic3D `.labels` (0).
    pub semantic3d_unlabelled: i32,
    /// Class names of `level` in index order (a config's `names`).
    pub names: Vec<String>,
    /// The S3DIS annotation-file prefixes of `level` in index order: the class list to give
    /// Pointcept's `preprocess_s3dis.py` (it matches the prefix before the first `_`, so
    /// `names` with `_` in them would never match, and their points would become clutter).
    #[serde(default)]
    pub s3dis_names: Vec<String>,
    /// Indices of the classes of `level` the data set holds points of (in any split): the
    /// classes a mean IoU should average over (the others are the taxonomy's, absent here).
    #[serde(default)]
    pub present_indices: Vec<i32>,
    /// Their names, in the same order.
    #[serde(default)]
    pub present_names: Vec<String>,
    /// Classes of `level`.
    pub classes: Vec<ClassEntry>,
    /// Classes of every level (`segment_l1/l2/l3.npy`).
    pub levels: Vec<LevelClasses>,
}

impl ClassesFile {
    /// Reads a `classes.json`.
    pub fn read(path: &std::path::Path) -> crate::Result<ClassesFile> {
        let text = std::fs::read_to_string(path).map_err(crate::error::os(path))?;
        serde_json::from_str(&text).map_err(|e| {
            crate::DatasetError::Invalid(format!("{}: not a classes.json: {e}", path.display()))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_follow_their_definitions() {
        let (inv, med) = weights(&[100, 0, 300, 600]);
        // K = 3 present classes, total 1000.
        assert!((inv[0] - 1000.0 / 300.0).abs() < 1e-12);
        assert_eq!(inv[1], 0.0);
        assert!((inv[3] - 1000.0 / 1800.0).abs() < 1e-12);
        // Median frequency 0.3.
        assert!((med[0] - 3.0).abs() < 1e-12);
        assert!((med[2] - 1.0).abs() < 1e-12);
        assert!((med[3] - 0.5).abs() < 1e-12);
        assert_eq!(s3dis_name("pipe_fitting"), "pipe-fitting");
    }

    #[test]
    fn indices_are_contiguous_per_level_and_parents_resolve() {
        let t = taxonomy::Taxonomy::default_taxonomy();
        let m = ClassMap::new(&t);
        for l in 1..=3u8 {
            let ids: Vec<i32> = t.levels[l as usize - 1]
                .iter()
                .map(|c| m.index(l, c.id))
                .collect();
            assert_eq!(ids, (0..m.len(l) as i32).collect::<Vec<_>>());
        }
        assert_eq!(m.index(2, 0), -1);
        let f = m.file(2, &[vec![], vec![], vec![]]);
        assert_eq!(f.names.len(), m.len(2));
        assert!(f.classes.iter().all(|c| c.parent_index.is_some()));
        assert!(f.levels[0].classes.iter().all(|c| c.parent_index.is_none()));
    }
}
