//! `bim2scan generate plant`.

use anyhow::Result;

use crate::args::generate::GenerateArgs;

/// Builds the parameters from a size and overrides.
pub fn params(size: &str, seed: u64, a: Option<&GenerateArgs>) -> Result<plantgen::PlantParams> {
    let size: plantgen::Size = size.parse().map_err(anyhow::Error::msg)?;
    let variety = a.map(|a| a.variety).unwrap_or_default();
    let mut p = plantgen::PlantParams::drawn(size, seed, variety);
    if let Some(a) = a {
        p.racks = a.racks.unwrap_or(p.racks).clamp(1, 50);
        p.bays = a.bays.unwrap_or(p.bays).clamp(1, 200);
        p.tiers = a.tiers.unwrap_or(p.tiers).clamp(1, 8);
        p.pipes_per_tier = a.pipes_per_tier.unwrap_or(p.pipes_per_tier).clamp(1, 40);
        p.equipment_per_side = a.equipment.unwrap_or(p.equipment_per_side).clamp(0, 100);
        p.positions = a.positions.unwrap_or(p.positions).clamp(1, 10_000);
        p.sides = a.sides.unwrap_or(p.sides).clamp(1, 2);
    }
    Ok(p)
}

/// Runs `generate`.
pub fn run(a: GenerateArgs) -> Result<()> {
    if a.what != "plant" {
        anyhow::bail!(
            "unknown generator '{}': only `bim2scan generate plant` exists",
            a.what
        );
    }
    let p = params(&a.size, a.seed, Some(&a))?;
    let plant = plantgen::generate(&p);
    let survey = survey::write_generated_plant(&a.out, &plant, &a.resolution, a.seed)?;
    let n: usize = plant.counts.values().sum();
    println!(
        "{}: {} products ({:?}), {} scan positions; survey {}",
        a.out.display(),
        n,
        p,
        plant.positions.len(),
        survey.display()
    );
    for (c, k) in &plant.counts {
        println!("  {c:<28} {k:>7}");
    }
    Ok(())
}
