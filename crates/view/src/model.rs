//! The model in a page: loaded and classified as `convert` does (so its triangles carry the
//! classes the labelled mesh has), plus the distance from each kept point to it, measured with
//! `eval`'s search (the exact curved surface where the nearest facet lies on one).

use crate::points::Kept;
use crate::ViewError;
use std::path::Path;

/// A labelled model.
pub struct ViewModel {
    /// The model.
    pub model: import::Model,
    /// Its classes and instances.
    pub labelling: taxonomy::Labelling,
}

impl ViewModel {
    /// Loads and classifies `path` (with the taxonomy file, else the built-in one).
    pub fn load(path: &Path, taxonomy: Option<&Path>) -> Result<ViewModel, ViewError> {
        let model = import::load(path, &import::ImportOptions::default())?;
        let tax = taxonomy::Taxonomy::load_or_builtin(taxonomy)?;
        let labelling = tax.classify(&model);
        Ok(ViewModel { model, labelling })
    }

    /// Number of triangles.
    pub fn triangles(&self) -> usize {
        self.model.triangle_count()
    }

    /// Every triangle's corners (world) and the L1, L2, L3 classes of its element.
    pub fn labelled_triangles(&self) -> impl Iterator<Item = ([geom::DVec3; 3], [u16; 3])> + '_ {
        self.model
            .elements
            .iter()
            .enumerate()
            .flat_map(move |(i, e)| {
                let c = self.labelling.element_classes(i);
                e.mesh
                    .indices
                    .iter()
                    .map(move |t| (t.map(|k| e.mesh.positions[k as usize]), c))
            })
    }

    /// Unsigned distance of each kept point to the model (NaN beyond `max_d`).
    pub fn distances(&self, kept: &Kept, max_d: f64) -> Vec<f32> {
        let scene = scene::Scene::build(&self.model);
        let origin = kept.bounds().center();
        // Each point as the evaluation reads it: f32 offsets from the kept points' centre.
        let world = |i: usize| {
            let p: geom::DVec3 = kept.points[i].position;
            origin + (p - origin).as_vec3().as_dvec3()
        };
        scene
            .distances_exact(kept.points.len(), world, max_d)
            .into_iter()
            .map(|(d, _)| d as f32)
            .collect()
    }
}
