//! One scene in memory: coordinates, intensity and labels as the layouts write them.

use crate::ClassMap;
use std::collections::HashSet;

/// A scene's points (world coordinates), intensity and labels (class indices per level,
/// −1 = unlabelled; instance ids, −1 = none).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SceneData {
    /// Scene name.
    pub name: String,
    /// x y z per point.
    pub xyz: Vec<f64>,
    /// Intensity (0–65535).
    pub intensity: Vec<u16>,
    /// Class index at levels 1, 2, 3.
    pub segment: [Vec<i32>; 3],
    /// Instance id of `labels.json` (−1 = none).
    pub instance: Vec<i32>,
}

impl SceneData {
    /// The points of `cols`, labelled through `classes`, optionally voxel-subsampled (the
    /// first point of each voxel in file order is kept).
    pub fn from_columns(
        name: String,
        cols: &io::PointColumns,
        classes: &ClassMap,
        voxel: Option<f64>,
    ) -> SceneData {
        let keep = match voxel {
            Some(v) => first_per_voxel(&cols.xyz, v),
            None => (0..cols.len()).collect(),
        };
        let ids = [&cols.class_l1, &cols.class_l2, &cols.class_l3];
        SceneData {
            name,
            xyz: keep
                .iter()
                .flat_map(|&i| cols.xyz[3 * i..3 * i + 3].iter().copied())
                .collect(),
            intensity: keep.iter().map(|&i| cols.intensity[i]).collect(),
            segment: std::array::from_fn(|l| {
                keep.iter()
                    .map(|&i| classes.index(l as u8 + 1, ids[l][i]))
                    .collect()
            }),
            instance: keep
                .iter()
                .map(|&i| match cols.instance[i] {
                    0 => -1,
                    id => id.min(i32::MAX as u32) as i32,
                })
                .collect(),
        }
    }
    /// Number of points.
    pub fn len(&self) -> usize {
        self.intensity.len()
    }
    /// True without points.
    pub fn is_empty(&self) -> bool {
        self.intensity.is_empty()
    }
    /// The point `i`.
    pub fn point(&self, i: usize) -> [f64; 3] {
        [self.xyz[3 * i], self.xyz[3 * i + 1], self.xyz[3 * i + 2]]
    }
    /// Centre of the bounding box, rounded to whole metres (Semantic3D's offset).
    pub fn rounded_centre(&self) -> [f64; 3] {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in self.xyz.chunks_exact(3) {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        std::array::from_fn(|k| {
            if lo[k].is_finite() {
                (0.5 * (lo[k] + hi[k])).round()
            } else {
                0.0
            }
        })
    }
}

/// Intensity as an 8-bit grey value (the colour of every layout).
pub fn grey(intensity: u16) -> u8 {
    ((intensity as u32 * 255 + 32767) / 65535) as u8
}

/// Indices of the first point in each `v`-sized voxel, in file order.
pub(crate) fn first_per_voxel(xyz: &[f64], v: f64) -> Vec<usize> {
    let mut seen: HashSet<[i64; 3]> = HashSet::with_capacity(xyz.len() / 6);
    let mut keep = Vec::new();
    for (i, p) in xyz.chunks_exact(3).enumerate() {
        let key = [
            (p[0] / v).floor() as i64,
            (p[1] / v).floor() as i64,
            (p[2] / v).floor() as i64,
        ];
        if seen.insert(key) {
            keep.push(i);
        }
    }
    keep
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn voxel_keeps_the_first_point_of_each_cell_and_grey_spans_0_255() {
        let xyz = [
            0.01, 0.01, 0.0, 0.02, 0.03, 0.0, 0.11, 0.0, 0.0, 0.05, 0.05, 0.05,
        ];
        assert_eq!(first_per_voxel(&xyz, 0.1), vec![0, 2]);
        assert_eq!(grey(0), 0);
        assert_eq!(grey(65535), 255);
        assert_eq!(grey(32768), 128);
    }
}
