//! How different the test plants are from the training plants: the L2 mean IoU of copying
//! the label of the nearest training point, with no learning at all. A data set whose test
//! split this labels well measures memorisation of places, not generalisation.
//!
//! Method. Every plant's scenes are sampled at one point per [`SAMPLE_VOXEL_M`] voxel (the
//! first in file order, per scene), written beside its part manifest as
//! `parts/plant_NNN.sample` (per point x, y, z as f32 and the L2 class index as i32, little
//! endian; points without a class are left out). At the end a k-d tree (kiddo) over the
//! training plants' samples gives each test sample the class of its nearest training sample,
//! in the plants' own coordinates (generated plants share one frame, as the data set's scenes
//! do). The mean IoU averages TP / (TP + FP + FN) over the L2 classes that occur in the test
//! samples or in their transferred labels.

use crate::error::os;
use crate::{FileRecord, Result, SceneData, Split};
use kiddo::immutable::float::kdtree::ImmutableKdTree;
use kiddo::SquaredEuclidean;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Voxel of the samples (m).
pub const SAMPLE_VOXEL_M: f64 = 0.1;

/// The diversity measure of a data set (`dataset.json` → `diversity`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Diversity {
    /// How it is measured.
    pub method: String,
    /// Voxel of the samples (m).
    pub voxel_m: f64,
    /// Training samples.
    pub train_points: u64,
    /// Test samples.
    pub test_points: u64,
    /// L2 classes the mean runs over.
    pub classes: usize,
    /// The L2 mean IoU of nearest-training-point label transfer on the test split.
    pub nearest_transfer_l2_miou: f64,
}

/// One sampled point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// Position (m).
    pub xyz: [f32; 3],
    /// L2 class index.
    pub class: i32,
}

/// Path of plant `index`'s sample under `out`.
pub fn sample_path(out: &Path, index: usize) -> PathBuf {
    out.join(crate::parts::PARTS_DIR)
        .join(format!("plant_{index:03}.sample"))
}

/// The samples of `scene`: one per voxel, with an L2 class.
pub fn sample_scene(scene: &SceneData) -> Vec<Sample> {
    crate::scene::first_per_voxel(&scene.xyz, SAMPLE_VOXEL_M)
        .into_iter()
        .filter(|&k| scene.segment[1][k] >= 0)
        .map(|k| Sample {
            xyz: [0, 1, 2].map(|a| scene.xyz[3 * k + a] as f32),
            class: scene.segment[1][k],
        })
        .collect()
}

/// Writes plant `index`'s samples (temp file + rename) and returns their record.
pub fn write_samples(out: &Path, index: usize, samples: &[Sample]) -> Result<FileRecord> {
    let mut bytes = Vec::with_capacity(samples.len() * 16);
    for s in samples {
        for c in s.xyz {
            bytes.extend_from_slice(&c.to_le_bytes());
        }
        bytes.extend_from_slice(&s.class.to_le_bytes());
    }
    let path = sample_path(out, index);
    io::write_atomic(&path, &bytes)?;
    let rel = path
        .strip_prefix(out)
        .unwrap_or(&path)
        .to_string_lossy()
        .to_string();
    FileRecord::of(out, &rel)
}

/// Reads the samples at `path`.
pub fn read_samples(path: &Path) -> Result<Vec<Sample>> {
    let bytes = std::fs::read(path).map_err(os(path))?;
    if bytes.len() % 16 != 0 {
        return Err(crate::DatasetError::Invalid(format!(
            "{}: {} bytes, not whole 16-byte samples (damaged: make the plant again)",
            path.display(),
            bytes.len()
        )));
    }
    let f = |b: &[u8]| f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
    Ok(bytes
        .chunks_exact(16)
        .map(|c| Sample {
            xyz: [f(&c[0..4]), f(&c[4..8]), f(&c[8..12])],
            class: i32::from_le_bytes([c[12], c[13], c[14], c[15]]),
        })
        .collect())
}

/// The measure from the plants' samples by split; None without training or test samples.
pub fn measure(plants: &[(Split, PathBuf)]) -> Result<Option<Diversity>> {
    let mut train = Vec::new();
    let mut test = Vec::new();
    for (split, path) in plants {
        match split {
            Split::Train => train.extend(read_samples(path)?),
            Split::Test => test.extend(read_samples(path)?),
            Split::Val => {}
        }
    }
    Ok(
        transfer_miou(&train, &test).map(|(miou, classes)| Diversity {
            method: "L2 mean IoU of nearest-training-point label transfer on the test split \
                 (samples one per 0.1 m voxel per scene)"
                .into(),
            voxel_m: SAMPLE_VOXEL_M,
            train_points: train.len() as u64,
            test_points: test.len() as u64,
            classes,
            nearest_transfer_l2_miou: miou,
        }),
    )
}

/// The mean IoU of labelling `test` by its nearest `train` sample, and the classes it runs
/// over; None when either is empty.
pub fn transfer_miou(train: &[Sample], test: &[Sample]) -> Option<(f64, usize)> {
    if train.is_empty() || test.is_empty() {
        return None;
    }
    let pts: Vec<[f64; 3]> = train.iter().map(|s| s.xyz.map(f64::from)).collect();
    let tree: ImmutableKdTree<f64, u64, 3, 32> = ImmutableKdTree::new_from_slice(&pts);
    let predicted: Vec<i32> = test
        .par_iter()
        .map(|s| {
            train[tree
                .nearest_one::<SquaredEuclidean>(&s.xyz.map(f64::from))
                .item as usize]
                .class
        })
        .collect();
    let n = train
        .iter()
        .chain(test)
        .map(|s| s.class)
        .max()
        .unwrap_or(0)
        .max(0) as usize
        + 1;
    let (mut tp, mut fp, mut fn_) = (vec![0u64; n], vec![0u64; n], vec![0u64; n]);
    for (s, &p) in test.iter().zip(&predicted) {
        let (t, p) = (s.class as usize, p as usize);
        if t == p {
            tp[t] += 1;
        } else {
            fn_[t] += 1;
            fp[p] += 1;
        }
    }
    let ious: Vec<f64> = (0..n)
        .filter(|&c| tp[c] + fp[c] + fn_[c] > 0)
        .map(|c| tp[c] as f64 / (tp[c] + fp[c] + fn_[c]) as f64)
        .collect();
    Some((ious.iter().sum::<f64>() / ious.len() as f64, ious.len()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(x: f32, class: i32) -> Sample {
        Sample {
            xyz: [x, 0.0, 0.0],
            class,
        }
    }

    #[test]
    fn label_transfer_scores_copies_one_and_moved_plants_less() {
        // Class 0 at x < 5, class 1 beyond, in training; the test plant the same: IoU 1.
        let train: Vec<Sample> = (0..10).map(|i| s(i as f32, (i >= 5) as i32)).collect();
        let same: Vec<Sample> = (0..10)
            .map(|i| s(i as f32 + 0.1, (i >= 5) as i32))
            .collect();
        assert_eq!(transfer_miou(&train, &same), Some((1.0, 2)));
        // The test plant's classes swapped: every point wrong, IoU 0 for both classes.
        let swapped: Vec<Sample> = (0..10).map(|i| s(i as f32, (i < 5) as i32)).collect();
        assert_eq!(transfer_miou(&train, &swapped), Some((0.0, 2)));
        // Half the test points of class 1 sit where training has class 0: class 0 has TP 5,
        // FP 2 (IoU 5/7); class 1 TP 3, FN 2 (IoU 3/5).
        let mut moved = same.clone();
        moved[5].xyz[0] = 1.0;
        moved[6].xyz[0] = 2.0;
        let (m, k) = transfer_miou(&train, &moved).unwrap();
        assert_eq!(k, 2);
        assert!((m - (5.0 / 7.0 + 3.0 / 5.0) / 2.0).abs() < 1e-12, "{m}");
        assert_eq!(transfer_miou(&[], &same), None);
    }

    #[test]
    fn samples_round_trip_and_damage_is_named() {
        let d = tempfile::tempdir().unwrap();
        std::fs::create_dir_all(d.path().join(crate::parts::PARTS_DIR)).unwrap();
        let v = vec![s(1.5, 3), s(-2.25, 0)];
        let rec = write_samples(d.path(), 4, &v).unwrap();
        assert_eq!(rec.path, "parts/plant_004.sample");
        assert_eq!(read_samples(&sample_path(d.path(), 4)).unwrap(), v);
        std::fs::write(sample_path(d.path(), 4), [0u8; 17]).unwrap();
        let e = read_samples(&sample_path(d.path(), 4))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("plant_004.sample") && e.contains("damaged"),
            "{e}"
        );
    }
}
