//! PNG plots (plotters with an embedded font; no system fonts needed).

use plotters::prelude::*;
use std::path::Path;

static FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

fn init_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

type R = Result<(), String>;

fn e<E: std::fmt::Display>(x: E) -> String {
    x.to_string()
}

/// Histogram of `values` with `bins` bins.
pub fn histogram(path: &Path, title: &str, xlabel: &str, values: &[f64], bins: usize) -> R {
    init_font();
    let v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return Ok(());
    }
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for &x in &v {
        lo = lo.min(x);
        hi = hi.max(x);
    }
    if hi <= lo {
        hi = lo + 1.0;
    }
    let w = (hi - lo) / bins as f64;
    let mut counts = vec![0u64; bins];
    for &x in &v {
        counts[(((x - lo) / w) as usize).min(bins - 1)] += 1;
    }
    let maxc = *counts.iter().max().unwrap_or(&1) as f64;
    let root = BitMapBackend::new(path, (800, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    let mut ch = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(lo..hi, 0.0..maxc * 1.05)
        .map_err(e)?;
    ch.configure_mesh()
        .x_desc(xlabel)
        .y_desc("points")
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(e)?;
    ch.draw_series(counts.iter().enumerate().map(|(i, &c)| {
        Rectangle::new(
            [
                (lo + i as f64 * w, 0.0),
                (lo + (i + 1) as f64 * w, c as f64),
            ],
            BLUE.mix(0.6).filled(),
        )
    }))
    .map_err(e)?;
    root.present().map_err(e)
}

/// Bar chart of named values with colours (#rrggbb).
pub fn bars(path: &Path, title: &str, ylabel: &str, items: &[(String, f64, String)]) -> R {
    init_font();
    if items.is_empty() {
        return Ok(());
    }
    let maxv = items.iter().map(|i| i.1).fold(0.0, f64::max).max(1e-9);
    let root = BitMapBackend::new(path, (900, 520)).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    let n = items.len();
    let mut ch = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(15)
        .x_label_area_size(10)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..n as f64, 0.0..maxv * 1.1)
        .map_err(e)?;
    ch.configure_mesh()
        .y_desc(ylabel)
        .disable_x_mesh()
        .x_labels(0)
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(e)?;
    ch.draw_series(items.iter().enumerate().map(|(i, (_, v, c))| {
        Rectangle::new(
            [(i as f64 + 0.1, 0.0), (i as f64 + 0.9, *v)],
            hex(c).filled(),
        )
    }))
    .map_err(e)?;
    ch.draw_series(items.iter().enumerate().map(|(i, (name, v, _))| {
        Text::new(
            format!("{name} {v:.1}"),
            (i as f64 + 0.12, *v + maxv * 0.02),
            ("sans-serif", 12),
        )
    }))
    .map_err(e)?;
    root.present().map_err(e)
}

/// Parses #rrggbb.
pub fn hex(c: &str) -> RGBColor {
    let h = |i: usize| u8::from_str_radix(c.get(i..i + 2).unwrap_or("80"), 16).unwrap_or(128);
    RGBColor(h(1), h(3), h(5))
}

/// Top-down map: mean of `values` per pixel over the xy extent of `pts`.
pub fn map(
    path: &Path,
    title: &str,
    pts: &[(f64, f64)],
    values: &[f64],
    vmin: f64,
    vmax: f64,
) -> R {
    init_font();
    if pts.is_empty() {
        return Ok(());
    }
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for &(x, y) in pts {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    let (wpx, hpx) = (
        700usize,
        (700.0 * ((y1 - y0) / (x1 - x0).max(1e-9))).clamp(100.0, 900.0) as usize,
    );
    let mut sum = vec![0f64; wpx * hpx];
    let mut cnt = vec![0u32; wpx * hpx];
    for (&(x, y), &v) in pts.iter().zip(values) {
        if !v.is_finite() {
            continue;
        }
        let i = (((x - x0) / (x1 - x0).max(1e-9)) * (wpx - 1) as f64) as usize;
        let j = (((y1 - y) / (y1 - y0).max(1e-9)) * (hpx - 1) as f64) as usize;
        sum[j * wpx + i] += v;
        cnt[j * wpx + i] += 1;
    }
    let root = BitMapBackend::new(path, (wpx as u32 + 120, hpx as u32 + 60)).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    root.draw(&Text::new(title.to_string(), (10, 5), ("sans-serif", 18)))
        .map_err(e)?;
    for j in 0..hpx {
        for i in 0..wpx {
            let k = j * wpx + i;
            if cnt[k] > 0 {
                let t =
                    ((sum[k] / cnt[k] as f64 - vmin) / (vmax - vmin).max(1e-12)).clamp(0.0, 1.0);
                root.draw_pixel((i as i32 + 10, j as i32 + 40), &ViridisRGB::get_color(t))
                    .map_err(e)?;
            }
        }
    }
    // Colour bar.
    for j in 0..hpx {
        let t = 1.0 - j as f64 / (hpx - 1) as f64;
        for i in 0..20 {
            root.draw_pixel(
                (wpx as i32 + 30 + i, j as i32 + 40),
                &ViridisRGB::get_color(t),
            )
            .map_err(e)?;
        }
    }
    root.draw(&Text::new(
        format!("{vmax:.3}"),
        (wpx as i32 + 55, 40),
        ("sans-serif", 13),
    ))
    .map_err(e)?;
    root.draw(&Text::new(
        format!("{vmin:.3}"),
        (wpx as i32 + 55, hpx as i32 + 28),
        ("sans-serif", 13),
    ))
    .map_err(e)?;
    root.present().map_err(e)
}

/// Scatter of 2D points (a pipe cross-section) with the ideal circle.
pub fn section(path: &Path, title: &str, pts: &[(f64, f64)], radius: f64) -> R {
    init_font();
    let lim = radius * 1.4;
    let root = BitMapBackend::new(path, (600, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    let mut ch = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 18))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(-lim..lim, -lim..lim)
        .map_err(e)?;
    ch.configure_mesh()
        .x_desc("m")
        .y_desc("m")
        .label_style(("sans-serif", 12))
        .draw()
        .map_err(e)?;
    ch.draw_series(LineSeries::new(
        (0..=360).map(|a| {
            let t = (a as f64).to_radians();
            (radius * t.cos(), radius * t.sin())
        }),
        RED.stroke_width(1),
    ))
    .map_err(e)?;
    ch.draw_series(
        pts.iter()
            .take(50_000)
            .map(|&(x, y)| Circle::new((x, y), 1, BLUE.filled())),
    )
    .map_err(e)?;
    root.present().map_err(e)
}

/// Draws `pts` as a line with a marker at every point (linear or logarithmic x axis).
fn draw_points_line<X>(
    ch: &mut ChartContext<
        '_,
        BitMapBackend<'_>,
        Cartesian2d<X, plotters::coord::types::RangedCoordf64>,
    >,
    pts: &[(f64, f64)],
) -> R
where
    X: Ranged<ValueType = f64>,
{
    ch.draw_series(LineSeries::new(pts.iter().copied(), BLUE.stroke_width(2)))
        .map_err(e)?;
    ch.draw_series(pts.iter().map(|p| Circle::new(*p, 4, BLUE.filled())))
        .map_err(e)?;
    Ok(())
}

/// Line chart of `(x, y)` points with markers (e.g. benchmark scaling curves); `log_x` draws
/// the x axis logarithmically.
pub fn line(
    path: &Path,
    title: &str,
    xlabel: &str,
    ylabel: &str,
    pts: &[(f64, f64)],
    log_x: bool,
) -> R {
    init_font();
    let pts: Vec<(f64, f64)> = pts
        .iter()
        .copied()
        .filter(|p| p.0.is_finite() && p.1.is_finite() && (!log_x || p.0 > 0.0))
        .collect();
    if pts.is_empty() {
        return Ok(());
    }
    let (mut x0, mut x1, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64);
    for p in &pts {
        x0 = x0.min(p.0);
        x1 = x1.max(p.0);
        y1 = y1.max(p.1);
    }
    if x1 <= x0 {
        x1 = x0 * 2.0 + 1.0;
    }
    let y1 = if y1 > 0.0 { y1 * 1.1 } else { 1.0 };
    let root = BitMapBackend::new(path, (800, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    let mut b = ChartBuilder::on(&root);
    b.caption(title, ("sans-serif", 22))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(70);
    if log_x {
        let mut ch = b
            .build_cartesian_2d((x0 * 0.8..x1 * 1.25).log_scale(), 0.0..y1)
            .map_err(e)?;
        ch.configure_mesh()
            .x_desc(xlabel)
            .y_desc(ylabel)
            .x_labels(6)
            .x_label_formatter(&|x| format!("{x:.3}"))
            .light_line_style(WHITE)
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(e)?;
        draw_points_line(&mut ch, &pts)?;
    } else {
        let pad = (x1 - x0) * 0.05;
        let mut ch = b
            .build_cartesian_2d((x0 - pad).min(0.0)..x1 + pad, 0.0..y1)
            .map_err(e)?;
        ch.configure_mesh()
            .x_desc(xlabel)
            .y_desc(ylabel)
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(e)?;
        draw_points_line(&mut ch, &pts)?;
    }
    root.present().map_err(e)
}
