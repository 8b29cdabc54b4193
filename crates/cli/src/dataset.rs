//! `bim2scan dataset`: many plants × their surveys in a training layout (the dataset crate).

use anyhow::Result;

/// Runs `dataset`.
pub fn run(a: dataset::DatasetArgs) -> Result<()> {
    let m = dataset::make(&a.request(), &a.out, &mut crate::scan::Terminal::new())?;
    let per_split = dataset::Split::ALL.map(|s| format!("{} {}", m.scenes_of(s).count(), s.name()));
    println!(
        "{}: {} plants, {} scenes ({}), {} points; classes.json, dataset.json",
        a.out.display(),
        m.plants.len(),
        m.scenes.len(),
        per_split.join(", "),
        m.points
    );
    Ok(())
}
