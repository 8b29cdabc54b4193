//! The points a page shows: every point of the clouds, or exactly `max` of them chosen by a
//! seeded hash (the `max` smallest hashes of (seed, file, point index): a uniform random subset,
//! the same for the same inputs and seed). Clouds are read one at a time; memory holds one cloud
//! plus the kept points.

use crate::ViewError;
use geom::DVec3;
use std::collections::BinaryHeap;
use std::path::{Path, PathBuf};

/// One kept point.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ViewPoint {
    /// World position.
    pub position: DVec3,
    /// Class ids at L1, L2, L3.
    pub classes: [u16; 3],
    /// Instance id (0 = none).
    pub instance: u32,
    /// Intensity.
    pub intensity: u16,
    /// Scan (station) index.
    pub scan: u16,
    /// Measured range (m; 0 when the file has none).
    pub range: f32,
}

/// The kept points in file order, with what they were kept from.
#[derive(Clone, Debug, Default)]
pub struct Kept {
    /// The points.
    pub points: Vec<ViewPoint>,
    /// Points in all the clouds.
    pub total: u64,
    /// The clouds read.
    pub files: Vec<PathBuf>,
}

impl Kept {
    /// Number of kept points.
    pub fn len(&self) -> usize {
        self.points.len()
    }
    /// True without points.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }
    /// Bounds of the kept points (a unit box at the origin without points).
    pub fn bounds(&self) -> geom::Aabb {
        let mut b = geom::Aabb::empty();
        for p in &self.points {
            b.grow(p.position);
        }
        if self.points.is_empty() {
            b.grow(DVec3::ZERO);
            b.grow(DVec3::ONE);
        }
        b
    }
}

/// A point in the selection heap, ordered by its hash (then by where it comes from).
struct Candidate {
    key: (u64, u32, u32),
    point: ViewPoint,
}

impl PartialEq for Candidate {
    fn eq(&self, o: &Self) -> bool {
        self.key == o.key
    }
}
impl Eq for Candidate {}
impl PartialOrd for Candidate {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Candidate {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        self.key.cmp(&o.key)
    }
}

/// Reads every cloud and keeps at most `max` points (all when they are fewer).
pub fn select(clouds: &[PathBuf], max: usize, seed: u64) -> Result<Kept, ViewError> {
    let mut heap: BinaryHeap<Candidate> = BinaryHeap::new();
    let mut total = 0u64;
    for (f, path) in clouds.iter().enumerate() {
        let points = read(path)?;
        total += points.len() as u64;
        let file_seed = geom::mix64(seed ^ geom::mix64(f as u64 + 1));
        for (i, p) in points.into_iter().enumerate() {
            let key = (geom::mix64(file_seed ^ i as u64), f as u32, i as u32);
            if heap.len() < max {
                heap.push(Candidate { key, point: p });
            } else if heap.peek().is_some_and(|top| key < top.key) {
                heap.pop();
                heap.push(Candidate { key, point: p });
            }
        }
    }
    let mut kept = heap.into_vec();
    kept.sort_unstable_by_key(|c| (c.key.1, c.key.2));
    Ok(Kept {
        points: kept.into_iter().map(|c| c.point).collect(),
        total,
        files: clouds.to_vec(),
    })
}

/// Every point of one cloud: all fields from LAS, LAZ, PLY and E57; coordinates and labels
/// from XYZ text.
fn read(path: &Path) -> Result<Vec<ViewPoint>, ViewError> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    if matches!(ext.as_str(), "xyz" | "txt") {
        let c = io::read_cloud(path)?;
        return Ok((0..c.len())
            .map(|i| ViewPoint {
                position: c.world(i),
                classes: c.classes[i],
                instance: c.instance[i],
                ..ViewPoint::default()
            })
            .collect());
    }
    let c = io::read_points(path)?;
    Ok((0..c.len())
        .map(|i| ViewPoint {
            position: DVec3::new(c.xyz[3 * i], c.xyz[3 * i + 1], c.xyz[3 * i + 2]),
            classes: [c.class_l1[i], c.class_l2[i], c.class_l3[i]],
            instance: c.instance[i],
            intensity: c.intensity[i],
            scan: c.scan_id[i],
            range: c.range[i],
        })
        .collect())
}
