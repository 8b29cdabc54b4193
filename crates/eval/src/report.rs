//! `report.md` and the self-contained `report.html` (tables from [`metrics::Metrics`], the PNG
//! plots embedded).

use crate::{metrics, EvalError};
use std::path::Path;

/// The run a report is about (the survey's manifest): scanner, resolution, pulses, realism,
/// seed, positions, version and the inputs' checksums.
fn metadata_block(m: &metrics::Metrics) -> String {
    let Some(r) = &m.run else {
        return String::new();
    };
    let mut out = format!(
        "**Run**: bim2scan {}, scanner {} ({}), {} pulses per scan, realism {}, ideal {}, seed {}, {} positions.\n\n",
        r.version, r.scanner, r.timing, r.pulses_per_scan, r.realism, r.ideal, r.seed, r.positions.len(),
    );
    for i in &r.inputs {
        out += &format!(
            "- input `{}`: {} bytes, SHA-256 `{}`\n",
            i.path, i.bytes, i.sha256
        );
    }
    out + "\n"
}

/// Per-class distance tables (L1, L2) and the elements farthest from the model.
fn distance_tables(path: &str, d: &metrics::Distance) -> String {
    let mm = |x: f64| format!("{:.3}", x * 1e3);
    let mut md = format!("\n## Distance to the model by class: {path}\n\n| level | class | points | median (mm) | p75 (mm) | p95 (mm) |\n|---|---|---|---|---|---|\n");
    for c in d.per_class_l1.iter().chain(&d.per_class_l2) {
        md += &format!(
            "| L{} | {} | {} | {} | {} | {} |\n",
            c.level,
            c.name,
            c.stats.n,
            mm(c.stats.median),
            mm(c.stats.p75),
            mm(c.stats.p95)
        );
    }
    if !d.worst_elements.is_empty() {
        md += "\n### Elements farthest from the model\n\n| element | GlobalId | instance | class | points | median (mm) | p95 (mm) |\n|---|---|---|---|---|---|---|\n";
        for e in &d.worst_elements {
            md += &format!(
                "| {} | {} | {} | {} | {} | {} | {} |\n",
                e.name,
                e.guid,
                e.instance,
                e.class_l2,
                e.points,
                mm(e.median),
                mm(e.p95)
            );
        }
    }
    md
}

pub(crate) fn write_reports(
    out: &Path,
    m: &metrics::Metrics,
    images: &[(String, String)],
) -> Result<(), EvalError> {
    use base64::Engine;
    let mut md = String::from("# bim2scan evaluation report\n\n");
    // Units: densities in points/m² (whole numbers), distances in millimetres (3 decimals).
    let mm = |v: Option<f64>| v.map_or("-".into(), |x| format!("{:.3}", x * 1e3));
    let dens = |x: f64| format!("{x:.0}");
    md.push_str(&metadata_block(m));
    md.push_str("| cloud | points | density median (pts/m²) | density p25 | density p75 | distance median (mm) | distance p75 (mm) | distance max (mm) | coverage |\n|---|---|---|---|---|---|---|---|---|\n");
    let mut rows: Vec<&metrics::CloudMetrics> = m.clouds.iter().collect();
    if let Some(r) = &m.reference {
        rows.push(&r.metrics);
    }
    for c in rows {
        let d = c.distance_to_model.as_ref();
        md.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
            c.path,
            c.points,
            dens(c.density.median),
            dens(c.density.p25),
            dens(c.density.p75),
            mm(d.map(|d| d.median)),
            mm(d.map(|d| d.p75)),
            mm(d.map(|d| d.max)),
            c.coverage
                .as_ref()
                .map_or("-".into(), |x| format!("{:.1} %", 100.0 * x.share))
        ));
    }
    for c in &m.clouds {
        if let Some(d) = &c.distance_to_model {
            md.push_str(&distance_tables(&c.path, d));
        }
    }
    if let Some(r) = &m.reference {
        md.push_str(&format!(
            "\nCloud-to-cloud distance: synthetic → real median {} mm, real → synthetic median {} mm.\n",
            mm(Some(r.cloud_to_reference.median)),
            mm(Some(r.reference_to_cloud.median))
        ));
        if let Some(f) = &r.fingerprint {
            md.push_str(&f.markdown());
        }
        if let Some(n) = &r.fingerprint_note {
            md.push_str(&format!("\nNo realism fingerprint: {n}\n"));
        }
    }
    if let Some(c) = &m.coverage {
        md.push_str(&coverage_section(c));
    }
    if !m.pipe_sections.is_empty() {
        md.push_str(&pipe_table(&m.pipe_sections));
    }
    md.push_str(
        "\n## Class split\n\n| cloud | level | class | points | share |\n|---|---|---|---|---|\n",
    );
    for c in &m.clouds {
        for s in c.class_split.iter().filter(|s| s.level == 1) {
            md.push_str(&format!(
                "| {} | 1 | {} | {} | {:.1} % |\n",
                c.path,
                s.name,
                s.points,
                100.0 * s.share
            ));
        }
    }
    md.push_str("\n## Plots\n\n");
    let mut html = String::from("<!doctype html><html><head><meta charset=\"utf-8\"><title>bim2scan evaluation</title><style>body{font-family:sans-serif;max-width:1100px;margin:2em auto}table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:3px 8px}img{max-width:100%;border:1px solid #eee}</style></head><body>\n");
    for (file, caption) in images {
        let p = out.join(file);
        if !p.exists() {
            continue;
        }
        md.push_str(&format!("![{caption}]({file})\n\n"));
    }
    io::write_atomic(&out.join("report.md"), md.as_bytes())?;
    // HTML: the markdown tables converted line by line, images embedded.
    let mut in_table = false;
    for line in md.lines() {
        if line.starts_with("|---") {
            continue;
        }
        if line.starts_with('|') {
            if !in_table {
                html.push_str("<table>");
                in_table = true;
            }
            html.push_str("<tr>");
            for cell in line.trim_matches('|').split('|') {
                html.push_str(&format!("<td>{}</td>", esc(cell.trim())));
            }
            html.push_str("</tr>\n");
            continue;
        }
        if in_table {
            html.push_str("</table>\n");
            in_table = false;
        }
        if let Some(h) = line.strip_prefix("# ") {
            html.push_str(&format!("<h1>{}</h1>\n", esc(h)));
        } else if let Some(h) = line.strip_prefix("## ") {
            html.push_str(&format!("<h2>{}</h2>\n", esc(h)));
        } else if line.starts_with("![") {
            let cap = &line[2..line.find("](").unwrap_or(2)];
            let file = &line[line.find("](").map(|i| i + 2).unwrap_or(0)..line.len() - 1];
            if let Ok(b) = std::fs::read(out.join(file)) {
                html.push_str(&format!("<figure><img alt=\"{}\" src=\"data:image/png;base64,{}\"><figcaption>{}</figcaption></figure>\n", esc(cap), base64::engine::general_purpose::STANDARD.encode(b), esc(cap)));
            }
        } else if !line.is_empty() {
            html.push_str(&format!("<p>{}</p>\n", esc(line)));
        }
    }
    if in_table {
        html.push_str("</table>\n");
    }
    html.push_str("</body></html>\n");
    io::write_atomic(&out.join("report.html"), html.as_bytes())?;
    Ok(())
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Coverage: of the whole surface and of the scannable part, and the least covered elements.
fn coverage_section(c: &metrics::Coverage) -> String {
    let mut md = format!(
        "\n## Coverage\n\n{:.1} % of the model's surface has a point within {} mm ({}).\n\n",
        100.0 * c.share,
        c.distance * 1e3,
        if c.distance_source.is_empty() {
            "given"
        } else {
            &c.distance_source
        }
    );
    if let Some(s) = &c.scannable {
        md += &format!(
            "Scannable surface (in sight of at least one of the {} scanner positions): {:.1} m², {:.1} % of the surface; {:.1} % of it is covered.\n\n",
            s.positions,
            s.area_m2,
            100.0 * s.share_of_surface,
            100.0 * s.covered_share
        );
    }
    md += "Least covered elements:\n\n| element | GlobalId | instance | IFC class | area (m²) | covered |\n|---|---|---|---|---|---|\n";
    for e in c.least_covered.iter().take(10) {
        md += &format!(
            "| {} | {} | {} | {} | {:.2} | {:.1} % |\n",
            e.name,
            e.guid.as_deref().unwrap_or("-"),
            e.instance,
            e.ifc_class.as_deref().unwrap_or(""),
            e.area_m2,
            100.0 * e.share
        );
    }
    md
}

/// Pipe cross-sections: robust residuals against the circle and the model, mixed pixels apart.
fn pipe_table(pipes: &[metrics::PipeSection]) -> String {
    let mm = |x: f64| format!("{:.3}", x * 1e3);
    let mut md = String::from("\n## Pipe cross-sections\n\nResiduals without mixed pixels (more than five scaled MADs and 5 mm from the median).\n\n| pipe | GlobalId | radius (mm) | points | mixed pixels | circle median (mm) | circle MAD (mm) | circle p95 abs (mm) | model median (mm) | model p95 abs (mm) |\n|---|---|---|---|---|---|---|---|---|---|\n");
    for x in pipes {
        let (c, m) = (&x.residual_circle, &x.residual_mesh);
        md += &format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
            x.name,
            x.guid.as_deref().unwrap_or("-"),
            mm(x.radius),
            x.points,
            x.mixed_pixels,
            mm(c.robust_median),
            mm(c.robust_mad),
            mm(c.robust_p95_abs),
            mm(m.robust_median),
            mm(m.robust_p95_abs)
        );
    }
    md
}
