//! `generate`'s flags (the plant's parameters are built in `crate::generate`).

use std::path::PathBuf;

/// Arguments of `generate`.
#[derive(clap::Args)]
pub struct GenerateArgs {
    /// What to generate (only `plant`).
    pub what: String,
    /// small (~20 k triangles), medium (~200 k), large (~1.4 M) or paper (large, 28 positions).
    #[arg(long, default_value = "small")]
    pub size: String,
    /// Seed of the layout.
    #[arg(long, default_value_t = plantgen::DEFAULT_SEED)]
    pub seed: u64,
    /// Output IFC file; the survey goes beside it as <stem>.survey.toml.
    #[arg(long, short = 'o')]
    pub out: PathBuf,
    /// How much plants differ from seed to seed: low (the size's fixed inventory and
    /// footprint), medium (counts drawn around the size's, turned ±15°, moved ±10 m) or high
    /// (wider counts, any heading, moved ±50 m). Overrides below still apply.
    #[arg(long, value_parser = crate::args::choice::<plantgen::Variety>(), default_value_t = plantgen::Variety::default())]
    pub variety: plantgen::Variety,
    /// Override: parallel pipe racks.
    #[arg(long)]
    pub racks: Option<u32>,
    /// Override: 6 m bays per rack.
    #[arg(long)]
    pub bays: Option<u32>,
    /// Override: pipe tiers per rack.
    #[arg(long)]
    pub tiers: Option<u32>,
    /// Override: pipe runs per tier.
    #[arg(long)]
    pub pipes_per_tier: Option<u32>,
    /// Override: equipment items per rack side.
    #[arg(long)]
    pub equipment: Option<u32>,
    /// Override: rack sides with equipment (1 or 2).
    #[arg(long)]
    pub sides: Option<u32>,
    /// Override: scan positions.
    #[arg(long)]
    pub positions: Option<u32>,
    /// Resolution written into the survey.
    #[arg(long, default_value = survey::GENERATED_SURVEY_RESOLUTION)]
    pub resolution: String,
}
