//! The taxonomy file: classes and rules (TOML).

use regex::Regex;
use serde::Deserialize;
use std::collections::HashMap;

/// Errors in a taxonomy file.
#[derive(Debug, thiserror::Error)]
pub enum TaxonomyError {
    /// Syntax or a semantic problem, with location.
    #[error("{path}:{line}: {message}")]
    Invalid {
        /// File.
        path: String,
        /// 1-based line (0 when unknown).
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// The file could not be read.
    #[error("cannot read taxonomy file {path}: {source}")]
    Io {
        /// File.
        path: String,
        /// Cause.
        source: std::io::Error,
    },
}

/// A class at one level.
#[derive(Clone, Debug, Deserialize, serde::Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Class {
    /// Level 1, 2 or 3.
    pub level: u8,
    /// Id, unique per level (1..=65535; 0 is "unlabelled").
    pub id: u16,
    /// Name, unique per level.
    pub name: String,
    /// Parent class name (one level up); required for levels 2 and 3.
    #[serde(default)]
    pub parent: Option<String>,
    /// Display colour `#rrggbb`.
    #[serde(default = "grey")]
    pub color: String,
    /// Chosen when no rule refines the parent further.
    #[serde(default)]
    pub default: bool,
}

fn grey() -> String {
    "#808080".into()
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RuleToml {
    id: Option<String>,
    entity: Option<Vec<String>>,
    type_entity: Option<Vec<String>>,
    predefined: Option<Vec<String>>,
    name: Option<String>,
    system: Option<String>,
    material: Option<String>,
    profile: Option<String>,
    diameter_min_m: Option<f64>,
    diameter_max_m: Option<f64>,
    class: String,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileToml {
    #[serde(default)]
    class: Vec<Class>,
    #[serde(default)]
    rule: Vec<RuleToml>,
}

/// A compiled rule. Serialized (for a plan's checksum) with its regexes as their patterns.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Rule {
    /// Rule id (shown by `classify --explain`).
    pub id: String,
    /// Occurrence classes (upper case).
    pub entity: Option<Vec<String>>,
    /// Type object classes (upper case).
    pub type_entity: Option<Vec<String>>,
    /// PredefinedType values (upper case).
    pub predefined: Option<Vec<String>>,
    /// Name regex.
    #[serde(serialize_with = "pattern")]
    pub name: Option<Regex>,
    /// System regex.
    #[serde(serialize_with = "pattern")]
    pub system: Option<Regex>,
    /// Material regex.
    #[serde(serialize_with = "pattern")]
    pub material: Option<Regex>,
    /// Profile regex.
    #[serde(serialize_with = "pattern")]
    pub profile: Option<Regex>,
    /// Minimum nominal diameter (m).
    pub diameter_min_m: Option<f64>,
    /// Maximum nominal diameter (m).
    pub diameter_max_m: Option<f64>,
    /// Target class: (level, index into that level's classes).
    pub target: (u8, usize),
}

/// A regex as its pattern.
fn pattern<S: serde::Serializer>(re: &Option<Regex>, s: S) -> Result<S::Ok, S::Error> {
    serde::Serialize::serialize(&re.as_ref().map(Regex::as_str), s)
}

/// Classes and rules. Serialized (for a plan's checksum) as its classes and rules: what
/// decides every label, wherever the file came from.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Taxonomy {
    /// Classes per level (index 0 = L1).
    pub levels: [Vec<Class>; 3],
    /// Rules in priority order.
    pub rules: Vec<Rule>,
    /// Where it came from.
    #[serde(skip)]
    pub source: String,
    #[serde(skip)]
    pub(crate) parent_idx: [Vec<Option<usize>>; 3],
}

/// The built-in taxonomy file.
pub const DEFAULT_TOML: &str = include_str!("../data/default.toml");

/// Line (1-based) of the n-th occurrence of `header` in `text`.
fn line_of(text: &str, header: &str, n: usize) -> usize {
    text.lines()
        .enumerate()
        .filter(|(_, l)| l.trim() == header)
        .nth(n)
        .map(|(i, _)| i + 1)
        .unwrap_or(0)
}

impl Taxonomy {
    /// The built-in default taxonomy.
    pub fn default_taxonomy() -> Taxonomy {
        Taxonomy::from_toml(DEFAULT_TOML, "<default taxonomy>")
            .expect("the built-in taxonomy is valid (tested)")
    }

    /// Reads the taxonomy file at `path`, or gives the built-in taxonomy.
    pub fn load_or_builtin(path: Option<&std::path::Path>) -> Result<Taxonomy, TaxonomyError> {
        match path {
            Some(p) => Taxonomy::load(p),
            None => Ok(Taxonomy::default_taxonomy()),
        }
    }

    /// Reads a taxonomy file.
    pub fn load(path: &std::path::Path) -> Result<Taxonomy, TaxonomyError> {
        let text = std::fs::read_to_string(path).map_err(|e| TaxonomyError::Io {
            path: path.display().to_string(),
            source: e,
        })?;
        Taxonomy::from_toml(&text, &path.display().to_string())
    }

    /// Parses and validates taxonomy text.
    pub fn from_toml(text: &str, path: &str) -> Result<Taxonomy, TaxonomyError> {
        let bad = |line: usize, message: String| TaxonomyError::Invalid {
            path: path.to_string(),
            line,
            message,
        };
        let f: FileToml = toml::from_str(text).map_err(|e| {
            let line = e
                .span()
                .map(|s| text[..s.start.min(text.len())].lines().count().max(1))
                .unwrap_or(0);
            bad(line, e.message().to_string())
        })?;
        let mut levels: [Vec<Class>; 3] = [vec![], vec![], vec![]];
        for (n, c) in f.class.into_iter().enumerate() {
            let line = line_of(text, "[[class]]", n);
            validate_class(&c, &levels).map_err(|m| bad(line, m))?;
            levels[(c.level - 1) as usize].push(c);
        }
        if levels.iter().any(|l| l.is_empty()) {
            return Err(bad(
                0,
                "every level (1, 2, 3) needs at least one class".into(),
            ));
        }
        let mut parent_idx: [Vec<Option<usize>>; 3] = [vec![None; levels[0].len()], vec![], vec![]];
        for lv in 1..3 {
            let mut v = vec![];
            for (k, c) in levels[lv].iter().enumerate() {
                let p = c.parent.as_deref().unwrap_or("");
                let Some(pi) = levels[lv - 1].iter().position(|o| o.name == p) else {
                    let n = levels[..lv].iter().map(|l| l.len()).sum::<usize>() + k;
                    return Err(bad(
                        line_of(text, "[[class]]", n),
                        format!("class '{}': unknown parent '{}' at level {}", c.name, p, lv),
                    ));
                };
                v.push(Some(pi));
            }
            parent_idx[lv] = v;
        }
        // Every class of levels 1 and 2 needs a child.
        for lv in 0..2 {
            for (k, c) in levels[lv].iter().enumerate() {
                if !parent_idx[lv + 1].contains(&Some(k)) {
                    return Err(bad(
                        0,
                        format!(
                            "class '{}' (level {}) has no child at level {}",
                            c.name,
                            lv + 1,
                            lv + 2
                        ),
                    ));
                }
            }
        }
        let rules = rules(f.rule, &levels, text, path)?;
        Ok(Taxonomy {
            levels,
            rules,
            source: path.to_string(),
            parent_idx,
        })
    }

    /// Name of class `id` at `level` (1–3).
    pub fn class_name(&self, level: u8, id: u16) -> Option<&str> {
        self.levels
            .get((level as usize).wrapping_sub(1))?
            .iter()
            .find(|c| c.id == id)
            .map(|c| c.name.as_str())
    }

    /// Class at `level` by id.
    pub fn class(&self, level: u8, id: u16) -> Option<&Class> {
        self.levels
            .get((level as usize).wrapping_sub(1))?
            .iter()
            .find(|c| c.id == id)
    }

    /// The chain (L1, L2, L3) of class indices for a class at `level` with index `i`, refining
    /// downward with `refine(level_of_child, parent_index)` (returns a child index) when needed.
    pub(crate) fn chain(
        &self,
        level: u8,
        i: usize,
        mut refine: impl FnMut(u8, usize) -> Option<usize>,
    ) -> [usize; 3] {
        let mut out = [0usize; 3];
        out[(level - 1) as usize] = i;
        // Up.
        let mut lv = level as usize - 1;
        while lv > 0 {
            out[lv - 1] = self.parent_idx[lv][out[lv]].expect("validated parents");
            lv -= 1;
        }
        // Down.
        for lv in level as usize..3 {
            let parent = out[lv - 1];
            let child =
                refine(lv as u8 + 1, parent).unwrap_or_else(|| self.default_child(lv, parent));
            out[lv] = child;
        }
        out
    }

    /// Index of the default child (level index `lv`, 0-based) of `parent`.
    pub(crate) fn default_child(&self, lv: usize, parent: usize) -> usize {
        let kids: Vec<usize> = (0..self.levels[lv].len())
            .filter(|&k| self.parent_idx[lv][k] == Some(parent))
            .collect();
        kids.iter()
            .copied()
            .find(|&k| self.levels[lv][k].default)
            .unwrap_or(kids[0])
    }

    /// True when class index `child` at level index `lv` has parent `parent`.
    pub(crate) fn is_child(&self, lv: usize, child: usize, parent: usize) -> bool {
        self.parent_idx[lv][child] == Some(parent)
    }
}

/// The checks of one class against the classes before it: level, id, unique id and name per
/// level, colour, parent present.
fn validate_class(c: &Class, levels: &[Vec<Class>; 3]) -> Result<(), String> {
    if !(1..=3).contains(&c.level) {
        return Err(format!(
            "class '{}': level must be 1, 2 or 3, got {}",
            c.name, c.level
        ));
    }
    if c.id == 0 {
        return Err(format!(
            "class '{}': id 0 is reserved for 'unlabelled'",
            c.name
        ));
    }
    let lv = &levels[(c.level - 1) as usize];
    if lv.iter().any(|o| o.id == c.id) {
        return Err(format!(
            "duplicate id {} at level {} (class '{}')",
            c.id, c.level, c.name
        ));
    }
    if lv.iter().any(|o| o.name == c.name) {
        return Err(format!(
            "duplicate class name '{}' at level {}",
            c.name, c.level
        ));
    }
    if !(c.color.len() == 7
        && c.color.starts_with('#')
        && c.color[1..].chars().all(|ch| ch.is_ascii_hexdigit()))
    {
        return Err(format!(
            "class '{}': color must be #rrggbb, got '{}'",
            c.name, c.color
        ));
    }
    if c.level > 1 && c.parent.is_none() {
        return Err(format!(
            "class '{}' (level {}) needs a parent",
            c.name, c.level
        ));
    }
    Ok(())
}

/// The rules, compiled: regexes checked, target classes resolved, entity names upper-case.
fn rules(
    rule: Vec<RuleToml>,
    levels: &[Vec<Class>; 3],
    text: &str,
    path: &str,
) -> Result<Vec<Rule>, TaxonomyError> {
    let bad = |line: usize, message: String| TaxonomyError::Invalid {
        path: path.to_string(),
        line,
        message,
    };
    let by_name: Vec<HashMap<&str, usize>> = levels
        .iter()
        .map(|l| {
            l.iter()
                .enumerate()
                .map(|(i, c)| (c.name.as_str(), i))
                .collect()
        })
        .collect();
    let mut rules = vec![];
    for (n, r) in rule.into_iter().enumerate() {
        let line = line_of(text, "[[rule]]", n);
        let id = r.id.clone().unwrap_or_else(|| format!("rule-{}", n + 1));
        let re = |s: &Option<String>, what: &str| -> Result<Option<Regex>, TaxonomyError> {
            s.as_ref()
                .map(|p| {
                    Regex::new(p)
                        .map_err(|e| bad(line, format!("rule '{id}': bad {what} regex: {e}")))
                })
                .transpose()
        };
        let target = (0..3)
            .find_map(|lv| {
                by_name[lv]
                    .get(r.class.as_str())
                    .map(|&i| (lv as u8 + 1, i))
            })
            .ok_or_else(|| bad(line, format!("rule '{id}': unknown class '{}'", r.class)))?;
        let up = |v: Option<Vec<String>>| {
            v.map(|v| v.into_iter().map(|s| s.to_ascii_uppercase()).collect())
        };
        rules.push(Rule {
            entity: up(r.entity),
            type_entity: up(r.type_entity),
            predefined: up(r.predefined),
            name: re(&r.name, "name")?,
            system: re(&r.system, "system")?,
            material: re(&r.material, "material")?,
            profile: re(&r.profile, "profile")?,
            diameter_min_m: r.diameter_min_m,
            diameter_max_m: r.diameter_max_m,
            target,
            id,
        });
    }
    Ok(rules)
}
