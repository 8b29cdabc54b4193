//! Charts as PNG (plotters with an embedded font; no system fonts needed): histograms, bars,
//! maps, sections, lines and legends, for the evaluation report, the survey's class split and
//! the benchmarks. The one home of drawing besides [`crate::panorama`] and [`crate::render`].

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

/// The p1–p99 range of the finite `values` (a colour scale or histogram range one outlier
/// cannot squash), widened when the values are all equal. `None` without finite values.
pub fn robust_range(values: &[f64]) -> Option<(f64, f64)> {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_unstable_by(f64::total_cmp);
    let q = |f: f64| v[((f * (v.len() - 1) as f64).round() as usize).min(v.len() - 1)];
    let (lo, hi) = (q(0.01), q(0.99));
    if hi > lo {
        Some((lo, hi))
    } else {
        let pad = lo.abs().max(1e-9) * 0.5;
        Some((lo - pad, hi + pad))
    }
}

/// Histogram of `values` with `bins` bins over their robust range ([`robust_range`]); the
/// points outside it are counted in the caption, not drawn.
pub fn histogram(path: &Path, title: &str, xlabel: &str, values: &[f64], bins: usize) -> R {
    init_font();
    let Some((lo, hi)) = robust_range(values) else {
        return Ok(());
    };
    let w = (hi - lo) / bins as f64;
    let mut counts = vec![0u64; bins];
    let (mut below, mut above) = (0u64, 0u64);
    for &x in values.iter().filter(|x| x.is_finite()) {
        if x < lo {
            below += 1;
        } else if x > hi {
            above += 1;
        } else {
            counts[(((x - lo) / w) as usize).min(bins - 1)] += 1;
        }
    }
    let maxc = *counts.iter().max().unwrap_or(&1) as f64;
    let root = BitMapBackend::new(path, (800, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    let mut ch = framed(&root, title)
        .build_cartesian_2d(lo..hi, 0.0..maxc.max(1.0) * 1.05)
        .map_err(e)?;
    ch.configure_mesh()
        .x_desc(format!(
            "{xlabel} (p1–p99; {below} points below, {above} above not drawn)"
        ))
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

/// Draws a legend (a swatch and a name per entry, colours `#rrggbb`) onto `pic` from column
/// `x0`.
pub fn legend_on(pic: &mut crate::Picture, x0: u32, entries: &[(String, String)]) -> R {
    init_font();
    let (w, h) = (pic.width, pic.height);
    let mut buf: Vec<u8> = pic.pixels.iter().flatten().copied().collect();
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        for (k, (name, colour)) in entries.iter().enumerate() {
            let y = 12 + 20 * k as i32;
            let x = x0 as i32;
            root.draw(&Rectangle::new(
                [(x, y), (x + 13, y + 13)],
                hex(colour).filled(),
            ))
            .map_err(e)?;
            root.draw(&Rectangle::new([(x, y), (x + 13, y + 13)], BLACK))
                .map_err(e)?;
            root.draw(&Text::new(name.clone(), (x + 20, y), ("sans-serif", 14)))
                .map_err(e)?;
        }
        root.present().map_err(e)?;
    }
    for (p, c) in pic.pixels.iter_mut().zip(buf.chunks_exact(3)) {
        *p = [c[0], c[1], c[2]];
    }
    Ok(())
}

/// A confusion matrix (rows: true class, columns: predicted; each row normalised to its
/// total, shown in a white-to-blue scale with the share in each cell).
pub fn confusion(path: &Path, title: &str, names: &[String], counts: &[Vec<u64>]) -> R {
    init_font();
    let n = names.len();
    if n == 0 || counts.len() != n || counts.iter().any(|r| r.len() != n) {
        return Err("confusion: names and an n × n matrix of counts".into());
    }
    let cell = 36i32;
    let (left, top) = (170i32, 60i32);
    let side = cell * n as i32;
    let size = ((left + side + 20) as u32, (top + side + 150) as u32);
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    root.draw(&Text::new(title.to_string(), (10, 15), ("sans-serif", 18)))
        .map_err(e)?;
    for (i, row) in counts.iter().enumerate() {
        let total = row.iter().sum::<u64>().max(1) as f64;
        for (j, &c) in row.iter().enumerate() {
            let share = c as f64 / total;
            let v = (255.0 * (1.0 - share)) as u8;
            let (x, y) = (left + cell * j as i32, top + cell * i as i32);
            root.draw(&Rectangle::new(
                [(x, y), (x + cell, y + cell)],
                RGBColor(v, v, 255).filled(),
            ))
            .map_err(e)?;
            if c > 0 {
                let ink = if share > 0.6 { WHITE } else { BLACK };
                root.draw(&Text::new(
                    format!("{:.0}", 100.0 * share),
                    (x + 6, y + 11),
                    ("sans-serif", 12).into_font().color(&ink),
                ))
                .map_err(e)?;
            }
        }
        root.draw(&Text::new(
            names[i].clone(),
            (8, top + cell * i as i32 + 11),
            ("sans-serif", 12),
        ))
        .map_err(e)?;
    }
    for (j, name) in names.iter().enumerate() {
        let style = ("sans-serif", 12)
            .into_font()
            .transform(FontTransform::Rotate90);
        root.draw(&Text::new(
            name.clone(),
            (left + cell * j as i32 + 24, top + side + 6),
            style,
        ))
        .map_err(e)?;
    }
    root.present().map_err(e)
}

/// A legend alone, as a PNG.
pub fn legend(path: &Path, entries: &[(String, String)]) -> R {
    let mut pic = crate::Picture::new(260, 24 + 20 * entries.len() as u32, [255, 255, 255]);
    legend_on(&mut pic, 10, entries)?;
    pic.write_png(path).map_err(e)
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

/// How a top-down map shows its values.
pub struct MapStyle<'a> {
    /// Title.
    pub title: &'a str,
    /// Unit of the values (colour bar label).
    pub unit: &'a str,
    /// Colour scale range; `None`: the values' robust range ([`robust_range`]).
    pub range: Option<(f64, f64)>,
    /// Logarithmic colour scale (for values spanning decades, such as densities).
    pub log: bool,
    /// Marked places (x, y in the points' frame, label): the scanner positions.
    pub markers: &'a [(f64, f64, String)],
}

/// Map pixel geometry: the xy extent of the points (and markers) at a fixed width.
struct MapFrame {
    x0: f64,
    y1: f64,
    /// Metres per pixel.
    m_per_px: f64,
    w: usize,
    h: usize,
}

impl MapFrame {
    const LEFT: i32 = 60;
    const TOP: i32 = 40;
    fn new(pts: &[(f64, f64)], markers: &[(f64, f64, String)]) -> MapFrame {
        let (mut x0, mut x1, mut y0, mut y1) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for (x, y) in pts
            .iter()
            .copied()
            .chain(markers.iter().map(|m| (m.0, m.1)))
        {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
        let w = 700usize;
        let m_per_px = ((x1 - x0).max(1e-6) / (w - 1) as f64).max((y1 - y0) / 899.0);
        let h = (((y1 - y0) / m_per_px) as usize + 1).clamp(100, 900);
        MapFrame {
            x0,
            y1,
            m_per_px,
            w,
            h,
        }
    }
    fn pixel(&self, x: f64, y: f64) -> Option<(usize, usize)> {
        let i = ((x - self.x0) / self.m_per_px) as usize;
        let j = ((self.y1 - y) / self.m_per_px) as usize;
        (i < self.w && j < self.h).then_some((i, j))
    }
}

/// A round length (1, 2 or 5 × 10ᵏ m) near a fifth of `span` metres, for a scale bar.
pub fn scale_bar_length(span: f64) -> f64 {
    let target = (span / 5.0).max(1e-3);
    let k = 10f64.powf(target.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|f| f * k)
        .rfind(|l| *l <= target * 1.5)
        .unwrap_or(k)
}

/// Top-down map: mean of `values` per pixel over the xy extent of `pts` (metres), with a
/// colour bar, axes in metres, a scale bar and the marked positions.
pub fn map(path: &Path, pts: &[(f64, f64)], values: &[f64], style: &MapStyle) -> R {
    init_font();
    if pts.is_empty() {
        return Ok(());
    }
    let f = MapFrame::new(pts, style.markers);
    let scale = |v: f64| if style.log { v.max(1e-12).log10() } else { v };
    let (vmin, vmax) = match style.range.or_else(|| robust_range(values)) {
        Some((a, b)) => (scale(a), scale(b)),
        None => return Ok(()),
    };
    let mut sum = vec![0f64; f.w * f.h];
    let mut cnt = vec![0u32; f.w * f.h];
    for (&(x, y), &v) in pts.iter().zip(values) {
        if let (true, Some((i, j))) = (v.is_finite(), f.pixel(x, y)) {
            sum[j * f.w + i] += scale(v);
            cnt[j * f.w + i] += 1;
        }
    }
    let root = BitMapBackend::new(path, (f.w as u32 + 200, f.h as u32 + 100)).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    root.draw(&Text::new(
        style.title.to_string(),
        (10, 5),
        ("sans-serif", 18),
    ))
    .map_err(e)?;
    let (l, t) = (MapFrame::LEFT, MapFrame::TOP);
    for j in 0..f.h {
        for i in 0..f.w {
            let k = j * f.w + i;
            if cnt[k] > 0 {
                let c =
                    ((sum[k] / cnt[k] as f64 - vmin) / (vmax - vmin).max(1e-12)).clamp(0.0, 1.0);
                root.draw_pixel((i as i32 + l, j as i32 + t), &ViridisRGB::get_color(c))
                    .map_err(e)?;
            }
        }
    }
    draw_map_axes(&root, &f)?;
    draw_markers(&root, &f, style.markers)?;
    draw_colour_bar(&root, &f, style, (vmin, vmax))?;
    root.present().map_err(e)
}

type Area<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;

/// Frame, tick labels in metres (the points' frame) and a scale bar.
fn draw_map_axes(root: &Area, f: &MapFrame) -> R {
    let (l, t) = (MapFrame::LEFT, MapFrame::TOP);
    let (w, h) = (f.w as i32, f.h as i32);
    root.draw(&Rectangle::new(
        [(l - 1, t - 1), (l + w, t + h)],
        BLACK.stroke_width(1),
    ))
    .map_err(e)?;
    let font = ("sans-serif", 12);
    for k in 0..=4 {
        let px = l + (w - 1) * k / 4;
        let x = f.x0 + f.m_per_px * (px - l) as f64;
        root.draw(&Text::new(format!("{x:.1}"), (px - 12, t + h + 4), font))
            .map_err(e)?;
        let py = t + (h - 1) * k / 4;
        let y = f.y1 - f.m_per_px * (py - t) as f64;
        root.draw(&Text::new(format!("{y:.1}"), (4, py - 6), font))
            .map_err(e)?;
    }
    root.draw(&Text::new("x (m)", (l + w / 2 - 15, t + h + 20), font))
        .map_err(e)?;
    let len = scale_bar_length(f.m_per_px * f.w as f64);
    let px = (len / f.m_per_px).round() as i32;
    let y = t + h + 50;
    root.draw(&Rectangle::new([(l, y), (l + px, y + 5)], BLACK.filled()))
        .map_err(e)?;
    root.draw(&Text::new(format!("{len} m"), (l + px + 8, y - 4), font))
        .map_err(e)
}

/// Scanner positions: red crosses with their names.
fn draw_markers(root: &Area, f: &MapFrame, markers: &[(f64, f64, String)]) -> R {
    for (x, y, name) in markers {
        let Some((i, j)) = f.pixel(*x, *y) else {
            continue;
        };
        let (x, y) = (i as i32 + MapFrame::LEFT, j as i32 + MapFrame::TOP);
        root.draw(&Cross::new((x, y), 5, RED.stroke_width(2)))
            .map_err(e)?;
        root.draw(&Text::new(
            name.clone(),
            (x + 6, y - 14),
            ("sans-serif", 11),
        ))
        .map_err(e)?;
    }
    Ok(())
}

/// The colour bar with its range (log-scaled values shown as the values themselves).
fn draw_colour_bar(root: &Area, f: &MapFrame, style: &MapStyle, (vmin, vmax): (f64, f64)) -> R {
    let (x, t, h) = (MapFrame::LEFT + f.w as i32 + 20, MapFrame::TOP, f.h as i32);
    for j in 0..h {
        let c = 1.0 - j as f64 / (h - 1).max(1) as f64;
        root.draw(&Rectangle::new(
            [(x, t + j), (x + 20, t + j + 1)],
            ViridisRGB::get_color(c).filled(),
        ))
        .map_err(e)?;
    }
    let show = |v: f64| {
        let v = if style.log { 10f64.powf(v) } else { v };
        if v.abs() >= 100.0 {
            format!("{v:.0}")
        } else {
            format!("{v:.3}")
        }
    };
    let font = ("sans-serif", 13);
    root.draw(&Text::new(show(vmax), (x + 25, t), font))
        .map_err(e)?;
    root.draw(&Text::new(show(vmin), (x + 25, t + h - 12), font))
        .map_err(e)?;
    let scale = if style.log { ", log" } else { "" };
    root.draw(&Text::new(
        format!("{}{scale}", style.unit),
        (x, t + h + 20),
        font,
    ))
    .map_err(e)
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

/// The frame of a plot on `root`: its caption, margin and axis label areas (histograms and
/// line charts alike).
fn framed<'a, 'b>(
    root: &'a DrawingArea<BitMapBackend<'b>, plotters::coord::Shift>,
    title: &str,
) -> ChartBuilder<'a, 'b, BitMapBackend<'b>> {
    let mut b = ChartBuilder::on(root);
    b.caption(title, ("sans-serif", 22))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(70);
    b
}

/// Draws `pts` as a line in `colour` with a marker at every point (linear or logarithmic x
/// axis), with a legend entry when `label` is given.
fn draw_points_line<X>(
    ch: &mut ChartContext<
        '_,
        BitMapBackend<'_>,
        Cartesian2d<X, plotters::coord::types::RangedCoordf64>,
    >,
    pts: &[(f64, f64)],
    colour: RGBColor,
    label: Option<&str>,
) -> R
where
    X: Ranged<ValueType = f64>,
{
    let line = ch
        .draw_series(LineSeries::new(pts.iter().copied(), colour.stroke_width(2)))
        .map_err(e)?;
    if let Some(label) = label {
        line.label(label).legend(move |(x, y)| {
            PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
        });
    }
    ch.draw_series(pts.iter().map(|p| Circle::new(*p, 4, colour.filled())))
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
    let mut b = framed(&root, title);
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
        draw_points_line(&mut ch, &pts, BLUE, None)?;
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
        draw_points_line(&mut ch, &pts, BLUE, None)?;
    }
    root.present().map_err(e)
}

/// One named curve of [`lines`].
pub struct Series<'a> {
    /// Legend entry.
    pub name: &'a str,
    /// Colour (hex `#rrggbb`).
    pub colour: &'a str,
    /// The points.
    pub points: &'a [(f64, f64)],
}

/// Several curves on one axis with markers and a legend (e.g. a synthetic scan's statistic
/// beside a real one's); the y axis starts at 0 unless a value is negative.
pub fn lines(path: &Path, title: &str, xlabel: &str, ylabel: &str, series: &[Series]) -> R {
    init_font();
    let finite = |p: &&(f64, f64)| p.0.is_finite() && p.1.is_finite();
    let all: Vec<(f64, f64)> = series
        .iter()
        .flat_map(|s| s.points.iter().filter(finite).copied())
        .collect();
    if all.is_empty() {
        return Ok(());
    }
    let fold = |f: fn(f64, f64) -> f64, init: f64, g: fn(&(f64, f64)) -> f64| {
        all.iter().map(g).fold(init, f)
    };
    let (x0, x1) = (
        fold(f64::min, f64::INFINITY, |p| p.0),
        fold(f64::max, f64::NEG_INFINITY, |p| p.0),
    );
    let (y0, y1) = (fold(f64::min, 0.0, |p| p.1), fold(f64::max, 0.0, |p| p.1));
    let pad = if x1 > x0 {
        (x1 - x0) * 0.05
    } else {
        0.5 * x0.abs().max(1.0)
    };
    let ypad = if y1 > y0 { (y1 - y0) * 0.1 } else { 1.0 };
    let root = BitMapBackend::new(path, (800, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    let mut ch = framed(&root, title)
        .build_cartesian_2d(
            x0 - pad..x1 + pad,
            (y0 - if y0 < 0.0 { ypad } else { 0.0 })..y1 + ypad,
        )
        .map_err(e)?;
    ch.configure_mesh()
        .x_desc(xlabel)
        .y_desc(ylabel)
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(e)?;
    for s in series {
        let pts: Vec<(f64, f64)> = s.points.iter().filter(finite).copied().collect();
        draw_points_line(&mut ch, &pts, hex(s.colour), Some(s.name))?;
    }
    ch.configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(e)?;
    root.present().map_err(e)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn robust_ranges_ignore_outliers_and_scale_bars_are_round() {
        let mut v: Vec<f64> = (0..1000).map(|i| i as f64 / 1000.0).collect();
        v.push(1e6);
        v.push(f64::NAN);
        let (lo, hi) = robust_range(&v).unwrap();
        assert!(lo < 0.02 && (0.97..1.0).contains(&hi), "{lo} {hi}");
        assert_eq!(robust_range(&[f64::NAN]), None);
        assert_eq!(scale_bar_length(12.0), 2.0);
        assert_eq!(scale_bar_length(40.0), 10.0);
        assert_eq!(scale_bar_length(0.9), 0.2);
    }

    #[test]
    fn two_curves_are_drawn_on_one_axis_in_their_colours() {
        let d = tempfile::tempdir().unwrap();
        let path = d.path().join("two.png");
        let (a, b) = (
            [(1.0, 1.0), (2.0, 2.0), (3.0, 3.0)],
            [(1.0, 3.0), (3.0, 1.0)],
        );
        let series = [
            Series {
                name: "synthetic",
                colour: "#1f77b4",
                points: &a,
            },
            Series {
                name: "real",
                colour: "#d62728",
                points: &b,
            },
        ];
        lines(&path, "t", "x", "y", &series).unwrap();
        let img = image::open(&path).unwrap().to_rgb8();
        let count = |c: [u8; 3]| img.pixels().filter(|p| p.0 == c).count();
        assert!(count([0x1f, 0x77, 0xb4]) > 200 && count([0xd6, 0x27, 0x28]) > 200);
        // Nothing to draw: no file.
        let none = d.path().join("none.png");
        lines(&none, "t", "x", "y", &[]).unwrap();
        assert!(!none.exists());
    }
}
