//! The scene model every stage shares: labelled [`Element`]s with their geometry in world
//! metres (Z up), the files they came from and what could not be read. Readers (`import`)
//! produce it; the scene, the taxonomy, the simulator and the evaluation consume it.

use crate::{Aabb, DVec3, Mesh};
use std::collections::BTreeMap;

/// One scannable object of a model: geometry plus the semantics used for labelling.
#[derive(Clone, Debug, Default)]
pub struct Element {
    /// Display name (OBJ object/group name, IFC Name …).
    pub name: String,
    /// The string labels are derived from when no richer semantics exist
    /// (OBJ: material name, falling back to the group/object name).
    pub label_source: String,
    /// Source file the element came from.
    pub source: String,
    /// Identifier of the element in its source (IFC GlobalId, OBJ group name and index …).
    pub source_id: String,
    /// Material names.
    pub materials: Vec<String>,
    /// Further semantics as key/value pairs (entity class, predefined type, properties …).
    pub attributes: BTreeMap<String, String>,
    /// Geometry in world metres.
    pub mesh: Mesh,
    /// The mesh tessellates curved surfaces (IFC swept circles: circle profiles, swept disks,
    /// revolved areas, cylindrical/spherical/toroidal surfaces). The scene then intersects the
    /// smooth surface through crease-angle corner normals instead of the flat facets, so pipes
    /// come out round.
    pub curved: bool,
    /// The exact curved surfaces the mesh tessellates, in world metres (IFC circles: pipe
    /// walls, elbows, vessel shells and heads); the scene intersects these instead of the
    /// facets that lie on them. Empty when the source defines none or the importer does not
    /// know them.
    pub surfaces: Vec<crate::analytic::Patch>,
}

/// A unit vector perpendicular to `d` (any one; deterministic).
pub fn any_perpendicular(d: DVec3) -> DVec3 {
    let d = d.normalize_or_zero();
    let a = if d.x.abs() < 0.9 { DVec3::X } else { DVec3::Y };
    a.cross(d).normalize_or_zero()
}

/// A file that contributed to a model.
#[derive(Clone, Debug, serde::Serialize)]
pub struct SourceFile {
    /// Path as given.
    pub path: String,
    /// Size in bytes.
    pub bytes: u64,
}

/// An element of a source file that produced no scannable geometry.
#[derive(Clone, Debug)]
pub struct ElementFailure {
    /// Id in the source (IFC GlobalId).
    pub guid: String,
    /// Entity class.
    pub ifc_class: String,
    /// Why (e.g. "no geometry", a kernel error).
    pub reason: String,
}

/// The result of importing one or more files.
#[derive(Clone, Debug, Default)]
pub struct Model {
    /// Elements that were skipped, and why.
    pub failures: Vec<ElementFailure>,
    /// Elements in file order.
    pub elements: Vec<Element>,
    /// Files read.
    pub sources: Vec<SourceFile>,
    /// Non-fatal problems (skipped faces, missing material libraries …).
    pub warnings: Vec<String>,
}

impl Model {
    /// Total triangle count.
    pub fn triangle_count(&self) -> usize {
        self.elements.iter().map(|e| e.mesh.triangle_count()).sum()
    }
    /// Bounding box of all elements.
    pub fn bounds(&self) -> Aabb {
        self.elements
            .iter()
            .fold(Aabb::empty(), |b, e| b.union(&e.mesh.bounds()))
    }
    /// Appends another model.
    pub fn extend(&mut self, other: Model) {
        self.elements.extend(other.elements);
        self.sources.extend(other.sources);
        self.warnings.extend(other.warnings);
        self.failures.extend(other.failures);
    }
}

impl Model {
    /// A model of plain meshes, one element per mesh named `name_i` (tests, generated
    /// geometry, callers with their own meshes).
    pub fn from_meshes(meshes: impl IntoIterator<Item = Mesh>, name: &str) -> Model {
        Model {
            elements: meshes
                .into_iter()
                .enumerate()
                .map(|(i, mesh)| Element {
                    name: format!("{name}_{i}"),
                    label_source: name.to_string(),
                    source_id: i.to_string(),
                    mesh,
                    ..Element::default()
                })
                .collect(),
            ..Model::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn from_meshes_makes_one_element_per_mesh() {
        let mut a = Mesh::default();
        a.push_box(crate::DVec3::ZERO, crate::DVec3::ONE);
        let mut b = Mesh::default();
        b.push_box(crate::DVec3::ONE, crate::DVec3::splat(3.0));
        let m = Model::from_meshes([a, b], "box");
        assert_eq!(m.elements.len(), 2);
        assert_eq!(m.elements[1].name, "box_1");
        assert_eq!(m.triangle_count(), 24);
        assert_eq!(m.bounds().max, crate::DVec3::splat(3.0));
    }
}
