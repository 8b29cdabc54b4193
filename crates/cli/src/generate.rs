//! `bim2scan generate plant`.

use anyhow::Result;
use std::path::PathBuf;

/// Arguments of `generate`.
#[derive(clap::Args)]
pub struct GenerateArgs {
    /// What to generate (only `plant`).
    what: String,
    /// small (~20 k triangles), medium (~200 k), large (~1.4 M) or paper (large, 28 positions).
    #[arg(long, default_value = "small")]
    size: String,
    /// Seed of the layout.
    #[arg(long, default_value_t = plantgen::DEFAULT_SEED)]
    seed: u64,
    /// Output IFC file; the survey goes beside it as <stem>.survey.toml.
    #[arg(long, short = 'o')]
    out: PathBuf,
    /// Override: parallel pipe racks.
    #[arg(long)]
    racks: Option<u32>,
    /// Override: 6 m bays per rack.
    #[arg(long)]
    bays: Option<u32>,
    /// Override: pipe tiers per rack.
    #[arg(long)]
    tiers: Option<u32>,
    /// Override: pipe runs per tier.
    #[arg(long)]
    pipes_per_tier: Option<u32>,
    /// Override: equipment items per rack side.
    #[arg(long)]
    equipment: Option<u32>,
    /// Override: rack sides with equipment (1 or 2).
    #[arg(long)]
    sides: Option<u32>,
    /// Override: scan positions.
    #[arg(long)]
    positions: Option<u32>,
    /// Resolution written into the survey.
    #[arg(long, default_value = survey::GENERATED_SURVEY_RESOLUTION)]
    resolution: String,
}

/// Builds the parameters from a size and overrides.
pub fn params(size: &str, seed: u64, a: Option<&GenerateArgs>) -> Result<plantgen::PlantParams> {
    let size: plantgen::Size = size.parse().map_err(anyhow::Error::msg)?;
    let mut p = plantgen::PlantParams::for_size(size, seed);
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
