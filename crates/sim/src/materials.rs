//! Surface materials: how much of the laser a surface returns, and how (diffuse, specular,
//! transparent). A [`MaterialTable`] is a TOML file of materials and ordered regex rules that
//! map an element's description (material names, name, IFC class, taxonomy classes) to one of
//! them; the built-in table is `data/materials.toml`.

use serde::{Deserialize, Serialize};

/// Errors of material tables.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {message}")]
pub struct MaterialError {
    /// File.
    pub path: String,
    /// What is wrong (with line/column when known) and what to do.
    pub message: String,
}

/// How a surface returns the laser.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SurfaceMaterial {
    /// Name (referenced by rules).
    pub name: String,
    /// Diffuse reflectance ρ at the scanner wavelength (0–1).
    pub reflectance: f64,
    /// Specular share k_s (0–1) of the Phong BRDF.
    #[serde(default)]
    pub specular: f64,
    /// Phong exponent n of the specular lobe.
    #[serde(default = "d_shininess")]
    pub shininess: f64,
    /// Share of rays passing through (glass); 0 = opaque.
    #[serde(default)]
    pub transmission: f64,
}

fn d_shininess() -> f64 {
    20.0
}

impl SurfaceMaterial {
    /// A Lambertian (matte, opaque) material.
    pub fn lambert(name: &str, reflectance: f64) -> Self {
        SurfaceMaterial {
            name: name.into(),
            reflectance,
            specular: 0.0,
            shininess: d_shininess(),
            transmission: 0.0,
        }
    }

    /// BRDF term f(α) = ρ[(1−k_s)·cos α + k_s·max(cos 2α, 0)^n] (monostatic Phong, as in
    /// HELIOS++ `EnergyMaths::phongBDRF`, lobe clipped beyond 45°).
    pub fn brdf(&self, cos_inc: f64) -> f64 {
        let c = cos_inc.clamp(0.0, 1.0);
        if self.specular <= 0.0 {
            return self.reflectance * c;
        }
        let c2 = (2.0 * c * c - 1.0).max(0.0);
        self.reflectance * ((1.0 - self.specular) * c + self.specular * c2.powf(self.shininess))
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RuleFile {
    #[serde(rename = "match")]
    pattern: String,
    material: String,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct TableFile {
    default: String,
    #[serde(default)]
    material: Vec<SurfaceMaterial>,
    #[serde(default)]
    rule: Vec<RuleFile>,
}

/// Materials plus the rules assigning them to elements. Serialized (for a plan's checksum)
/// as its materials, the default's index and the rules' patterns with their materials.
#[derive(Clone, Debug, Serialize)]
pub struct MaterialTable {
    /// The materials.
    pub materials: Vec<SurfaceMaterial>,
    default: usize,
    #[serde(serialize_with = "rule_patterns")]
    rules: Vec<(regex::Regex, usize)>,
}

/// The rules as (pattern, material index) pairs.
fn rule_patterns<S: serde::Serializer>(
    rules: &[(regex::Regex, usize)],
    s: S,
) -> Result<S::Ok, S::Error> {
    s.collect_seq(rules.iter().map(|(re, m)| (re.as_str(), m)))
}

/// The built-in table as TOML.
pub const DEFAULT_TOML: &str = include_str!("../data/materials.toml");

impl MaterialTable {
    /// The built-in table.
    pub fn default_table() -> Self {
        Self::from_toml(DEFAULT_TOML, "<built-in materials.toml>").expect("built-in table is valid")
    }

    /// Reads the table file at `path`, or gives the built-in table.
    pub fn load_or_builtin(path: Option<&std::path::Path>) -> Result<Self, MaterialError> {
        match path {
            Some(p) => MaterialTable::load(p),
            None => Ok(MaterialTable::default_table()),
        }
    }

    /// Reads a material table (TOML).
    pub fn load(path: &std::path::Path) -> Result<Self, MaterialError> {
        let text = std::fs::read_to_string(path).map_err(|e| MaterialError {
            path: path.display().to_string(),
            message: format!("cannot read: {e}"),
        })?;
        Self::from_toml(&text, &path.display().to_string())
    }

    /// Parses and validates a table.
    pub fn from_toml(text: &str, path: &str) -> Result<Self, MaterialError> {
        let err = |message: String| MaterialError {
            path: path.into(),
            message,
        };
        let f: TableFile = toml::from_str(text).map_err(|e| err(e.to_string()))?;
        for m in &f.material {
            for (v, n) in [
                (m.reflectance, "reflectance"),
                (m.specular, "specular"),
                (m.transmission, "transmission"),
            ] {
                if !(0.0..=1.0).contains(&v) {
                    return Err(err(format!(
                        "material '{}': {n} must be within 0..=1, got {v}",
                        m.name
                    )));
                }
            }
            if !(m.shininess.is_finite() && m.shininess >= 0.0) {
                return Err(err(format!(
                    "material '{}': shininess must be zero or positive, got {}",
                    m.name, m.shininess
                )));
            }
        }
        let find = |name: &str| -> Result<usize, MaterialError> {
            f.material
                .iter()
                .position(|m| m.name == name)
                .ok_or_else(|| {
                    err(format!(
                        "unknown material '{name}' (defined: {})",
                        f.material
                            .iter()
                            .map(|m| m.name.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ))
                })
        };
        let default = find(&f.default)?;
        let mut rules = Vec::new();
        for (i, r) in f.rule.iter().enumerate() {
            let re = regex::Regex::new(&r.pattern)
                .map_err(|e| err(format!("rule {} ('{}'): bad regex: {e}", i + 1, r.pattern)))?;
            rules.push((re, find(&r.material)?));
        }
        Ok(MaterialTable {
            materials: f.material,
            default,
            rules,
        })
    }

    /// Index of the material for an element described by `text`.
    pub fn assign(&self, text: &str) -> u16 {
        self.rules
            .iter()
            .find(|(re, _)| re.is_match(text))
            .map_or(self.default, |r| r.1) as u16
    }

    /// The material index of each element from its description (as
    /// `taxonomy::Labelling::material_descriptions` writes them).
    pub fn assign_all(&self, descriptions: &[String]) -> Vec<u16> {
        descriptions.iter().map(|d| self.assign(d)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn built_in_rules() {
        let t = MaterialTable::default_table();
        let name = |s: &str| t.materials[t.assign(s) as usize].name.clone();
        assert_eq!(name("Glass | IfcWindow"), "glass");
        assert_eq!(name("Concrete C30/37 | Slab | IfcSlab"), "concrete");
        assert_eq!(name("pipe | IfcPipeSegment | piping"), "painted-steel");
        assert_eq!(name("AISI 316L | pipe"), "stainless-polished");
        assert_eq!(
            name("Cable tray | IfcCableCarrierSegment"),
            "galvanized-steel"
        );
        assert_eq!(name("evaluation"), "painted-steel");
        assert_eq!(name("Mineral wool insulation"), "aluminium-cladding");
    }
    #[test]
    fn brdf_shapes() {
        let m = SurfaceMaterial::lambert("x", 0.5);
        assert!((m.brdf(1.0) - 0.5).abs() < 1e-12);
        assert!((m.brdf(0.5) - 0.25).abs() < 1e-12);
        let s = MaterialTable::default_table();
        let st = &s.materials[s.assign("stainless") as usize];
        assert!(
            (st.brdf(1.0) - st.reflectance).abs() < 1e-12,
            "mirror lobe at normal incidence"
        );
        assert!(
            st.brdf(20f64.to_radians().cos()) < 0.03 * st.reflectance,
            "little off the lobe"
        );
    }
    #[test]
    fn bad_tables_are_explained() {
        let e = MaterialTable::from_toml("default = \"x\"\n", "m.toml").unwrap_err();
        assert!(e.to_string().contains("unknown material 'x'"), "{e}");
        let e = MaterialTable::from_toml(
            "default = \"a\"\n[[material]]\nname = \"a\"\nreflectance = 1.5\n",
            "m.toml",
        )
        .unwrap_err();
        assert!(e.to_string().contains("reflectance must be within"), "{e}");
        let e = MaterialTable::from_toml(
            "default = \"a\"\n[[material]]\nname = \"a\"\nreflectance = 0.5\n[[rule]]\nmatch = \"(\"\nmaterial = \"a\"\n",
            "m.toml",
        )
        .unwrap_err();
        assert!(e.to_string().contains("bad regex"), "{e}");
        let e = MaterialTable::from_toml("default = 3\n", "m.toml").unwrap_err();
        assert!(e.to_string().starts_with("m.toml:"), "{e}");
    }
}
