//! Sink filters (PDAL's filter stages): each is a [`PointSink`] wrapping other sinks, so a
//! survey's post-processing is a chain built once — `Transform` (registration error) →
//! `Tee` (the scan file, the merged cloud, the per-class split) → `VoxelSubsample` /
//! `MinDistance` (subsampled merged cloud) or `SplitBy` (one cloud per class).
//!
//! Filters keep the order of the points they pass on, so a chain is as deterministic as its
//! input. [`PointSink::finish`] finishes the wrapped sinks; the summary of a filter is its
//! first inner sink's, with the others (a `Tee`'s further sinks, a `SplitBy`'s classes) in
//! [`SinkSummary::parts`].

use crate::{IoError, PointSink, ScanPoint, SinkSummary};
use geom::{DMat3, DVec3};
use std::collections::{BTreeMap, HashMap, HashSet};

/// A rigid motion `p ↦ centre + rotation·(p − centre) + translation` (a scan's registration
/// error: a small rotation about the scanner centre and a shift).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigidTransform {
    /// Centre of the rotation (the scanner position).
    pub centre: DVec3,
    /// Rotation.
    pub rotation: DMat3,
    /// Translation applied after the rotation.
    pub translation: DVec3,
}

impl RigidTransform {
    /// The transformed point.
    pub fn apply(&self, p: DVec3) -> DVec3 {
        self.centre + self.rotation * (p - self.centre) + self.translation
    }
}

/// Moves every point by a [`RigidTransform`] before passing it on.
pub struct Transform<S> {
    inner: S,
    motion: RigidTransform,
    buffer: Vec<ScanPoint>,
}

impl<S: PointSink> Transform<S> {
    /// Wraps `inner`.
    pub fn new(inner: S, motion: RigidTransform) -> Self {
        Transform {
            inner,
            motion,
            buffer: Vec::new(),
        }
    }
    /// The wrapped sink.
    pub fn into_inner(self) -> S {
        self.inner
    }
}

impl<S: PointSink> PointSink for Transform<S> {
    fn write(&mut self, points: &[ScanPoint]) -> Result<(), IoError> {
        self.buffer.clear();
        self.buffer.extend(points.iter().map(|q| ScanPoint {
            position: self.motion.apply(q.position),
            ..*q
        }));
        self.inner.write(&self.buffer)
    }
    fn finish(self: Box<Self>) -> Result<SinkSummary, IoError> {
        Box::new(self.inner).finish()
    }
}

/// Passes every point to each of its sinks, in order.
#[derive(Default)]
pub struct Tee<'a> {
    sinks: Vec<Box<dyn PointSink + 'a>>,
}

impl<'a> Tee<'a> {
    /// A tee over `sinks`.
    pub fn new(sinks: Vec<Box<dyn PointSink + 'a>>) -> Self {
        Tee { sinks }
    }
    /// The sinks, to finish one by one or to reuse in the next chain.
    pub fn into_sinks(self) -> Vec<Box<dyn PointSink + 'a>> {
        self.sinks
    }
}

impl PointSink for Tee<'_> {
    fn write(&mut self, points: &[ScanPoint]) -> Result<(), IoError> {
        self.sinks.iter_mut().try_for_each(|s| s.write(points))
    }
    fn finish(self: Box<Self>) -> Result<SinkSummary, IoError> {
        let mut summaries = self
            .sinks
            .into_iter()
            .map(|s| s.finish())
            .collect::<Result<Vec<_>, _>>()?;
        if summaries.is_empty() {
            return Ok(SinkSummary::default());
        }
        let mut first = summaries.remove(0);
        first.parts.extend(summaries);
        Ok(first)
    }
}

/// Opens the sink of one class (its id) the first time a point of the class arrives.
pub type ClassSinkFactory<'a> =
    Box<dyn FnMut(u16) -> Result<Box<dyn PointSink + 'a>, IoError> + Send + 'a>;

/// One sink per class of a taxonomy level (`classes[level − 1]`), opened on first use.
pub struct SplitBy<'a> {
    level: u8,
    open: ClassSinkFactory<'a>,
    sinks: BTreeMap<u16, Box<dyn PointSink + 'a>>,
    groups: BTreeMap<u16, Vec<ScanPoint>>,
}

impl<'a> SplitBy<'a> {
    /// Splits by the class of `level` (1, 2 or 3), opening sinks with `open`.
    pub fn new(level: u8, open: ClassSinkFactory<'a>) -> Self {
        assert!((1..=3).contains(&level), "taxonomy levels are 1, 2 and 3");
        SplitBy {
            level,
            open,
            sinks: BTreeMap::new(),
            groups: BTreeMap::new(),
        }
    }
}

impl PointSink for SplitBy<'_> {
    fn write(&mut self, points: &[ScanPoint]) -> Result<(), IoError> {
        let k = (self.level - 1) as usize;
        for g in self.groups.values_mut() {
            g.clear();
        }
        for q in points {
            self.groups.entry(q.classes[k]).or_default().push(*q);
        }
        for (&c, g) in &self.groups {
            if g.is_empty() {
                continue;
            }
            if !self.sinks.contains_key(&c) {
                let sink = (self.open)(c)?;
                self.sinks.insert(c, sink);
            }
            self.sinks.get_mut(&c).expect("opened above").write(g)?;
        }
        Ok(())
    }
    /// The summary has no file of its own: one part per class, in class id order.
    fn finish(self: Box<Self>) -> Result<SinkSummary, IoError> {
        let parts = self
            .sinks
            .into_iter()
            .map(|(c, s)| {
                let mut part = s.finish()?;
                part.class = Some(c);
                Ok(part)
            })
            .collect::<Result<Vec<_>, IoError>>()?;
        Ok(SinkSummary {
            points: parts.iter().map(|p| p.points).sum(),
            parts,
            ..SinkSummary::default()
        })
    }
}

/// Integer cell of a point in a grid of cell size `size`.
fn cell(p: DVec3, size: f64) -> [i64; 3] {
    let c = (p / size).floor();
    [c.x as i64, c.y as i64, c.z as i64]
}

/// Keeps the first point of every cubic voxel of a given size (in arrival order).
pub struct VoxelSubsample<S> {
    inner: S,
    size: f64,
    seen: HashSet<[i64; 3]>,
    kept: Vec<ScanPoint>,
}

impl<S: PointSink> VoxelSubsample<S> {
    /// Wraps `inner`; `size` in metres.
    pub fn new(inner: S, size: f64) -> Self {
        VoxelSubsample {
            inner,
            size,
            seen: HashSet::new(),
            kept: Vec::new(),
        }
    }
}

impl<S: PointSink> PointSink for VoxelSubsample<S> {
    fn write(&mut self, points: &[ScanPoint]) -> Result<(), IoError> {
        self.kept.clear();
        for q in points {
            if self.seen.insert(cell(q.position, self.size)) {
                self.kept.push(*q);
            }
        }
        self.inner.write(&self.kept)
    }
    fn finish(self: Box<Self>) -> Result<SinkSummary, IoError> {
        Box::new(self.inner).finish()
    }
}

/// Keeps a point when no kept point lies closer than a distance (Poisson-disk-like, in arrival
/// order): a hash grid of that cell size over the kept points.
pub struct MinDistance<S> {
    inner: S,
    distance: f64,
    cells: HashMap<[i64; 3], Vec<DVec3>>,
    kept: Vec<ScanPoint>,
}

impl<S: PointSink> MinDistance<S> {
    /// Wraps `inner`; `distance` in metres.
    pub fn new(inner: S, distance: f64) -> Self {
        MinDistance {
            inner,
            distance,
            cells: HashMap::new(),
            kept: Vec::new(),
        }
    }

    /// Keeps `p` (returns true) when no kept point lies closer than the distance.
    fn insert(&mut self, p: DVec3) -> bool {
        let [cx, cy, cz] = cell(p, self.distance);
        let d2 = self.distance * self.distance;
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    if let Some(v) = self.cells.get(&[cx + dx, cy + dy, cz + dz]) {
                        if v.iter().any(|q| (*q - p).length_squared() < d2) {
                            return false;
                        }
                    }
                }
            }
        }
        self.cells.entry([cx, cy, cz]).or_default().push(p);
        true
    }
}

impl<S: PointSink> PointSink for MinDistance<S> {
    fn write(&mut self, points: &[ScanPoint]) -> Result<(), IoError> {
        let mut kept = std::mem::take(&mut self.kept);
        kept.clear();
        kept.extend(points.iter().filter(|q| self.insert(q.position)).copied());
        let r = self.inner.write(&kept);
        self.kept = kept;
        r
    }
    fn finish(self: Box<Self>) -> Result<SinkSummary, IoError> {
        Box::new(self.inner).finish()
    }
}

/// Collects points in memory (tests, small clouds, the Python bindings).
#[derive(Default)]
pub struct Collect {
    /// The points received, in order.
    pub points: Vec<ScanPoint>,
}

impl PointSink for Collect {
    fn write(&mut self, points: &[ScanPoint]) -> Result<(), IoError> {
        self.points.extend_from_slice(points);
        Ok(())
    }
    fn finish(self: Box<Self>) -> Result<SinkSummary, IoError> {
        Ok(SinkSummary {
            points: self.points.len() as u64,
            ..SinkSummary::default()
        })
    }
}

/// Passes every batch to a closure (a sink made of a function).
pub struct FnSink<F>(pub F);

impl<F: FnMut(&[ScanPoint]) -> Result<(), IoError> + Send> PointSink for FnSink<F> {
    fn write(&mut self, points: &[ScanPoint]) -> Result<(), IoError> {
        (self.0)(points)
    }
    fn finish(self: Box<Self>) -> Result<SinkSummary, IoError> {
        Ok(SinkSummary::default())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pt(x: f64, y: f64, z: f64, class: u16) -> ScanPoint {
        ScanPoint {
            position: DVec3::new(x, y, z),
            classes: [class, class + 10, class + 20],
            ..ScanPoint::default()
        }
    }

    fn collected(sink: &Collect) -> Vec<DVec3> {
        sink.points.iter().map(|q| q.position).collect()
    }

    #[test]
    fn transform_rotates_about_the_centre_then_shifts() {
        let motion = RigidTransform {
            centre: DVec3::new(1.0, 0.0, 0.0),
            rotation: DMat3::from_rotation_z(std::f64::consts::FRAC_PI_2),
            translation: DVec3::new(0.0, 0.0, 0.5),
        };
        let mut t = Transform::new(Collect::default(), motion);
        t.write(&[pt(2.0, 0.0, 0.0, 1)]).unwrap();
        let p = t.into_inner().points[0];
        assert!((p.position - DVec3::new(1.0, 1.0, 0.5)).length() < 1e-12);
        assert_eq!(p.classes, [1, 11, 21], "only the position changes");
    }

    #[test]
    fn tee_sends_every_batch_to_every_sink_and_reports_parts() {
        let mut tee = Tee::new(vec![
            Box::new(Collect::default()),
            Box::new(Collect::default()),
        ]);
        tee.write(&[pt(0.0, 0.0, 0.0, 1), pt(1.0, 0.0, 0.0, 2)])
            .unwrap();
        tee.write(&[pt(2.0, 0.0, 0.0, 1)]).unwrap();
        let s = Box::new(tee).finish().unwrap();
        assert_eq!(s.points, 3);
        assert_eq!(s.parts.len(), 1);
        assert_eq!(s.parts[0].points, 3);
    }

    #[test]
    fn split_by_opens_one_sink_per_class_of_the_level_in_first_seen_order() {
        let opened = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
        let log = opened.clone();
        let mut split = SplitBy::new(
            2,
            Box::new(move |c| {
                log.lock().unwrap().push(c);
                Ok(Box::new(Collect::default()) as Box<dyn PointSink>)
            }),
        );
        split
            .write(&[
                pt(0.0, 0.0, 0.0, 3),
                pt(1.0, 0.0, 0.0, 1),
                pt(2.0, 0.0, 0.0, 3),
            ])
            .unwrap();
        split.write(&[pt(3.0, 0.0, 0.0, 2)]).unwrap();
        // Level 2 ids are class + 10; sinks open in class id order within a batch.
        assert_eq!(*opened.lock().unwrap(), vec![11, 13, 12]);
        let s = Box::new(split).finish().unwrap();
        let per_class: Vec<(Option<u16>, u64)> =
            s.parts.iter().map(|p| (p.class, p.points)).collect();
        assert_eq!(per_class, vec![(Some(11), 1), (Some(12), 1), (Some(13), 2)]);
        assert_eq!(s.points, 4);
    }

    #[test]
    fn voxel_subsample_keeps_the_first_point_of_each_voxel() {
        let mut v = VoxelSubsample::new(Collect::default(), 1.0);
        v.write(&[
            pt(0.1, 0.1, 0.1, 1),
            pt(0.9, 0.9, 0.9, 1),
            pt(-0.1, 0.5, 0.5, 1),
        ])
        .unwrap();
        v.write(&[pt(0.5, 0.5, 0.5, 1), pt(1.5, 0.5, 0.5, 1)])
            .unwrap();
        assert_eq!(
            collected(&v.inner),
            vec![
                DVec3::new(0.1, 0.1, 0.1),
                DVec3::new(-0.1, 0.5, 0.5),
                DVec3::new(1.5, 0.5, 0.5)
            ]
        );
    }

    #[test]
    fn min_distance_keeps_points_no_closer_than_the_distance_across_cells() {
        let mut m = MinDistance::new(Collect::default(), 0.5);
        // 0.45 m apart across a cell border: the second is dropped; 0.55 m is kept.
        m.write(&[
            pt(0.49, 0.0, 0.0, 1),
            pt(0.94, 0.0, 0.0, 1),
            pt(1.04, 0.0, 0.0, 1),
        ])
        .unwrap();
        assert_eq!(
            collected(&m.inner),
            vec![DVec3::new(0.49, 0.0, 0.0), DVec3::new(1.04, 0.0, 0.0)]
        );
        // Brute-force check on a random cloud: every kept pair is ≥ d apart, every dropped
        // point has a kept neighbour closer than d.
        let mut rng = geom::Rng::new(7);
        let pts: Vec<ScanPoint> = (0..2000)
            .map(|_| pt(rng.uniform() * 3.0, rng.uniform() * 3.0, rng.uniform(), 1))
            .collect();
        let mut m = MinDistance::new(Collect::default(), 0.2);
        m.write(&pts).unwrap();
        let kept = collected(&m.inner);
        for (i, a) in kept.iter().enumerate() {
            for b in &kept[i + 1..] {
                assert!((*a - *b).length() >= 0.2);
            }
        }
        for q in &pts {
            assert!(kept
                .iter()
                .any(|k| (*k - q.position).length() < 0.2 || *k == q.position));
        }
    }
}
