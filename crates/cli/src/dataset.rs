//! `bim2scan dataset`: many plants × their surveys in a training layout (the dataset crate).

use anyhow::Result;

/// Runs `dataset`.
pub fn run(a: crate::args::dataset::DatasetArgs) -> Result<()> {
    match a.run(&mut crate::scan::Terminal::new())? {
        (out, Some(m)) => println!("{}: {}", out.display(), m.describe()),
        (out, None) => println!(
            "{}: this run's share is done (dataset merge finishes)",
            out.display()
        ),
    }
    Ok(())
}
