//! `bim2scan classify`: how the taxonomy labels a model.

use anyhow::{bail, Result};
use std::collections::BTreeMap;
use std::path::PathBuf;

/// Arguments of `classify`.
#[derive(clap::Args)]
pub struct ClassifyArgs {
    /// Model file.
    model: PathBuf,
    /// Taxonomy file (TOML) replacing the built-in one.
    #[arg(long)]
    taxonomy: Option<PathBuf>,
    /// Show which rule decides the element with this GlobalId (or source id / name).
    #[arg(long)]
    explain: Option<String>,
    /// Print the built-in taxonomy file and exit.
    #[arg(long)]
    print_default: bool,
}

/// Groups names by pattern: digits and separators collapsed, so "Pipe 12" and "Pipe 7" group.
fn pattern(s: &str) -> String {
    let mut out = String::new();
    let mut last_digit = false;
    for c in s.chars() {
        if c.is_ascii_digit() {
            if !last_digit {
                out.push('#');
            }
            last_digit = true;
        } else {
            out.push(c);
            last_digit = false;
        }
    }
    out
}

/// Runs `classify`.
pub fn run(a: ClassifyArgs) -> Result<()> {
    if a.print_default {
        print!("{}", taxonomy::file_default_toml());
        return Ok(());
    }
    let tax = taxonomy::Taxonomy::load_or_builtin(a.taxonomy.as_deref())?;
    let model = import::load_allow_empty(&a.model, &import::ImportOptions::default())?;
    if let Some(g) = &a.explain {
        let Some((i, e)) = model.elements.iter().enumerate().find(|(_, e)| {
            e.attributes.get("guid") == Some(g) || &e.source_id == g || &e.name == g
        }) else {
            bail!(
                "no element with GlobalId/id/name '{g}' in {}",
                a.model.display()
            );
        };
        let l = tax.classify(&model);
        let inst = &l.instances[i];
        println!(
            "element {} '{}' ({})",
            g,
            e.name,
            e.attributes
                .get("ifc_class")
                .map(String::as_str)
                .unwrap_or("-")
        );
        for line in tax.explain(e) {
            println!("  {line}");
        }
        println!(
            "  result: L1 {} / L2 {} / L3 {} (rule {}, confidence {:.2})",
            tax.class_name(1, inst.class_l1).unwrap_or("?"),
            tax.class_name(2, inst.class_l2).unwrap_or("?"),
            tax.class_name(3, inst.class_l3).unwrap_or("?"),
            inst.rule,
            inst.confidence
        );
        return Ok(());
    }
    let l = tax.classify(&model);
    for level in 1..=3u8 {
        let mut counts: BTreeMap<u16, (usize, usize)> = BTreeMap::new();
        for (i, inst) in l.instances.iter().enumerate() {
            let id = [inst.class_l1, inst.class_l2, inst.class_l3][(level - 1) as usize];
            let c = counts.entry(id).or_default();
            c.0 += 1;
            c.1 += model.elements[i].mesh.triangle_count();
        }
        println!("level {level}:");
        println!(
            "  {:<6} {:<32} {:>9} {:>11}",
            "id", "class", "elements", "triangles"
        );
        for (id, (n, t)) in counts {
            println!(
                "  {:<6} {:<32} {:>9} {:>11}",
                id,
                tax.class_name(level, id).unwrap_or("?"),
                n,
                t
            );
        }
    }
    let mut by_rule: BTreeMap<&str, usize> = BTreeMap::new();
    for i in &l.instances {
        *by_rule.entry(i.rule.as_str()).or_default() += 1;
    }
    println!("rules used:");
    for (r, n) in by_rule {
        println!("  {n:>7}  {r}");
    }
    if l.decisions.is_empty() {
        println!("unmatched: none (every element matched a rule)");
    } else {
        println!(
            "unmatched: {} elements matched no rule; classified by shape, grouped by name pattern:",
            l.decisions.len()
        );
        let mut groups: BTreeMap<String, Vec<&taxonomy::Decision>> = BTreeMap::new();
        for d in &l.decisions {
            groups.entry(pattern(&d.name)).or_default().push(d);
        }
        for (p, ds) in groups {
            println!(
                "  {:>6} x '{}' -> {} (e.g. {:?})",
                ds.len(),
                p,
                ds[0].class,
                ds[0].guess
            );
        }
        println!("write rules for these patterns in a taxonomy file (see `bim2scan classify --print-default`).");
    }
    Ok(())
}
