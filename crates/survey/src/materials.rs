//! Which surface material each element gets: the material table's rules matched against an
//! element's material names, name, object type, IFC class and taxonomy classes.

/// The text an element's material is matched against: material names, name, object type,
/// IFC class and taxonomy class names.
pub fn description(e: &import::Element, classes: [u16; 3], tax: &taxonomy::Taxonomy) -> String {
    let mut parts: Vec<String> = e.materials.clone();
    parts.push(e.name.clone());
    for k in ["object_type", "ifc_class"] {
        if let Some(v) = e.attributes.get(k) {
            parts.push(v.clone());
        }
    }
    parts.push(e.label_source.clone());
    for (l, id) in classes.iter().enumerate() {
        if let Some(n) = tax.class_name(l as u8 + 1, *id) {
            parts.push(n.to_string());
        }
    }
    parts.join(" | ")
}

/// Material index of every element.
pub fn assign(
    model: &import::Model,
    labelling: &taxonomy::Labelling,
    tax: &taxonomy::Taxonomy,
    table: &sim::MaterialTable,
) -> Vec<u16> {
    model
        .elements
        .iter()
        .enumerate()
        .map(|(i, e)| table.assign(&description(e, labelling.element_classes(i), tax)))
        .collect()
}
