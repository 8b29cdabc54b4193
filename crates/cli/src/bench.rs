//! `bim2scan bench`: measures scene build and ray casting speed.

use anyhow::Result;
use geom::DVec3;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

/// Arguments of `bench`.
#[derive(clap::Args)]
pub struct BenchArgs {
    /// Model file; default: a synthetic sliver-heavy plant of about `--triangles` triangles.
    #[arg(long)]
    model: Option<std::path::PathBuf>,
    /// Target triangle count of the synthetic plant.
    #[arg(long, default_value_t = 1_400_000)]
    triangles: usize,
    /// Scanner preset or file.
    #[arg(long, default_value = "faro-focus-s150")]
    scanner: String,
    /// Resolution setting.
    #[arg(long, default_value = "1/10")]
    resolution: String,
    /// Scanner position X,Y,Z (default: inside the plant at 1.5 m).
    #[arg(long, allow_hyphen_values = true)]
    position: Option<String>,
    /// Sub-rays per pulse.
    #[arg(long, default_value_t = 1)]
    subrays: u32,
    /// Instead of ray casting: write and read back N points in every output format (LAS, LAZ,
    /// PLY, XYZ, E57) and print points/s.
    #[arg(long)]
    formats: Option<u64>,
    /// Instead: scaling curves (time vs pulses, time per pulse and build time vs triangles on
    /// the synthetic plant) as CSV + PNG into DIR.
    #[arg(long)]
    scaling: Option<std::path::PathBuf>,
    /// Intersect the flat facets of curved elements (no round pipes).
    #[arg(long)]
    flat_surfaces: bool,
    /// With --formats: only this format.
    #[arg(long, value_parser = crate::args::choice::<io::Format>(), ignore_case = true)]
    format: Option<io::Format>,
    /// Also cast the identical central rays through another engine and compare: `bvh` (our
    /// BVH, one ray at a time; hits must be identical) or `embree` (Embree 3; needs the
    /// `embree` cargo feature and libembree-dev).
    #[arg(long)]
    backend: Option<String>,
    /// Stop after the ray-casting pass (no full simulation).
    #[arg(long)]
    rays_only: bool,
    /// Instead: read these clouds as `eval` does and compute their density (r = 0.05 m).
    #[arg(long, num_args = 1..)]
    eval: Vec<std::path::PathBuf>,
    /// Instead: per-point features (`bim2scan.features` defaults) of this cloud subsampled
    /// to `--voxel`, then of all of it.
    #[arg(long)]
    features: Option<std::path::PathBuf>,
    /// Voxel size (m) for `--features`.
    #[arg(long, default_value_t = 0.02)]
    voxel: f64,
    /// With `--features`: the neighbourhood pyramid (0: every neighbour; default: the API's).
    #[arg(long)]
    pyramid: Option<f64>,
}

/// Writes `n` synthetic scan points in every format and reads LAS/LAZ/PLY/E57 back.
fn bench_formats(n: u64, only: Option<io::Format>) -> Result<()> {
    let dir = tempfile_dir()?;
    println!(
        "{:<6} {:>12} {:>14} {:>14} {:>12}",
        "format", "points", "write Mpts/s", "read Mpts/s", "bytes/point"
    );
    for f in io::FORMATS
        .iter()
        .map(|e| e.format)
        .filter(|f| only.is_none_or(|o| o == *f))
    {
        let b = io::synthetic::round_trip(f, n, &dir)?;
        let read = b
            .read_s
            .map_or("-".into(), |s| format!("{:.2}", n as f64 / s / 1e6));
        let write = n as f64 / b.write_s / 1e6;
        println!(
            "{:<6} {n:>12} {write:>14.2} {read:>14} {:>12.1}",
            f.extension(),
            b.bytes as f64 / n.max(1) as f64
        );
    }
    let _ = std::fs::remove_dir(&dir);
    Ok(())
}

fn tempfile_dir() -> Result<std::path::PathBuf> {
    let d = std::env::temp_dir().join(format!("bim2scan-bench-{}", std::process::id()));
    std::fs::create_dir_all(&d)?;
    Ok(d)
}

/// One timed scan of `scene` from `pos`; returns the statistics and the number of points.
fn scan_once(
    scene: &scene::Scene,
    elements: usize,
    cfg: &sim::ScanConfig,
    pos: DVec3,
) -> Result<(sim::ScanStats, u64)> {
    let labels = sim::ElementLabels::one_class(elements);
    let station = sim::Station {
        index: 0,
        name: "bench".into(),
        position: pos,
        heading_deg: 0.0,
    };
    let cancel = AtomicBool::new(false);
    let mut points = 0u64;
    let stats = sim::scan_station(
        scene,
        &labels,
        cfg,
        &station,
        0.0,
        &mut io::filters::FnSink(|p: &[io::ScanPoint]| {
            points += p.len() as u64;
            Ok(())
        }),
        &|_| {},
        &cancel,
    )?;
    Ok((stats, points))
}

/// An engine as "nearest (t, triangle) of ray (line, sample)", with a hint slot.
type NearestHit<'a> = dyn Fn(u32, u32, &mut Option<u32>) -> Option<(f32, u32)> + Sync + 'a;

/// Ray casting alone: the nearest hit of every pulse's central ray, by angular rasterisation,
/// and optionally the same rays through `backend`, with a comparison on every 7th ray.
fn ray_pass(
    scene: &scene::Scene,
    grid: &scanner::ScanGrid,
    pos: DVec3,
    cfg: &sim::ScanConfig,
    backend: Option<&str>,
) -> Result<()> {
    use rayon::prelude::*;
    let heads = grid.head_angles(0.0);
    let mirrors = grid.mirror_angles();
    let t_max = sim::trace_limit(&cfg.spec);
    let o = scene.to_local(pos);
    let spl = (262_144 / grid.samples.max(1)).max(1);
    let n = grid.pulses() as f64;
    let r = scene::ScanRaster::new(scene, o, &heads, &mirrors, t_max, spl);
    let tp = r.stats().prepare_seconds;
    let t = Instant::now();
    let sectors = grid.lines.div_ceil(spl);
    let hits: usize = (0..sectors)
        .into_par_iter()
        .map(|j| {
            let mut c = Vec::new();
            r.cast_lines(j * spl, ((j + 1) * spl).min(grid.lines), &mut c);
            c.iter().filter(|&&k| k != scene::raster::EMPTY).count()
        })
        .sum();
    let tc = t.elapsed().as_secs_f64();
    println!(
        "rays (raster): {} rays, {hits} hits; prepare {tp:.2} s ({} triangles in range, {} sector entries) + cast {tc:.2} s = {:.2} M rays/s",
        grid.pulses(),
        r.stats().triangles,
        r.stats().entries,
        n / (tp + tc) / 1e6
    );
    let Some(b) = backend else {
        return Ok(());
    };
    let dir = |l: u32, s: u32| {
        geom::direction_from_angles(heads[l as usize], mirrors[s as usize]).as_vec3()
    };
    // Each engine as "nearest (t, triangle) of ray (line, sample)"; lines in parallel.
    let (name, cast): (&str, Box<NearestHit<'_>>) = match b {
        "bvh" => (
            "bvh",
            Box::new(|l, s, hint: &mut Option<u32>| {
                let h = scene.cast_ref_hint(o, dir(l, s), t_max, *hint);
                *hint = h.map(|h| h.1);
                h.map(|(h, _)| (h.t, h.prim))
            }),
        ),
        #[cfg(feature = "embree")]
        "embree" => {
            let tb = Instant::now();
            let e = scene::embree::EmbreeScene::new(scene).map_err(anyhow::Error::msg)?;
            println!("embree: scene build {:.2} s", tb.elapsed().as_secs_f64());
            let e = Box::leak(Box::new(e));
            (
                "embree",
                Box::new(move |l, s, _: &mut Option<u32>| e.cast(o, dir(l, s), t_max)),
            )
        }
        #[cfg(not(feature = "embree"))]
        "embree" => anyhow::bail!(
            "--backend embree needs a build with `--features embree` (and Debian's libembree-dev)"
        ),
        other => anyhow::bail!("unknown --backend '{other}': use bvh or embree"),
    };
    let t = Instant::now();
    let bh: usize = (0..grid.lines)
        .into_par_iter()
        .map(|l| {
            let mut hint = None;
            (0..grid.samples)
                .filter(|&s| cast(l, s, &mut hint).is_some())
                .count()
        })
        .sum();
    let tb = t.elapsed().as_secs_f64();
    // Comparison on every 7th ray of every 7th line.
    let (mut same, mut close, mut total) = (0u64, 0u64, 0u64);
    for j in (0..sectors).step_by(3) {
        let l0 = j * spl;
        let l1 = ((j + 1) * spl).min(grid.lines);
        let mut c = Vec::new();
        r.cast_lines(l0, l1, &mut c);
        for l in (l0..l1).step_by(7) {
            for s in (0..grid.samples).step_by(7) {
                let k = c[(l - l0) as usize * grid.samples as usize + s as usize];
                let mine = r.hit(k, l, s).map(|h| (h.0.t, h.0.prim));
                let theirs = cast(l, s, &mut None);
                total += 1;
                if mine == theirs {
                    same += 1;
                    close += 1;
                } else if let (Some(a), Some(b)) = (mine, theirs) {
                    close += ((a.0 - b.0).abs() <= 1e-4 * a.0.max(1.0)) as u64;
                }
            }
        }
    }
    println!(
        "rays ({name}): {} rays, {bh} hits in {tb:.2} s = {:.2} M rays/s; raster is {:.2}× faster; of {total} compared rays {same} identical (triangle and t bits), {close} within 0.1 mm",
        grid.pulses(),
        n / tb / 1e6,
        tb / (tp + tc)
    );
    Ok(())
}

/// Scaling curves on the synthetic plant: scan time against pulses (fixed scene) and against
/// triangles (fixed grid); CSV and PNG into `dir`.
fn scaling(dir: &std::path::Path, scanner: &str) -> Result<()> {
    std::fs::create_dir_all(dir)?;
    let spec = scanner::load(scanner)?;
    let res: Vec<String> = spec.resolutions.iter().map(|r| r.name.clone()).collect();
    // Time against pulses: the synthetic 400 k-triangle hall, every resolution up to ~30 M pulses.
    let model = scene::synthetic::plant_hall(400_000, 1);
    let scene = scene::Scene::build(&model);
    let b = model.bounds();
    let pos = DVec3::new(b.center().x + 0.37, b.center().y + 0.21, b.min.z + 1.5);
    let mut csv = String::from("series,triangles,pulses,seconds,pulses_per_s,build_s\n");
    let mut by_pulses = vec![];
    for r in &res {
        let grid =
            scanner::ScanGrid::resolve(&spec, &scanner::Timing::Resolution(r.clone()), None)?;
        if grid.pulses() > 30_000_000 || grid.pulses() < 100_000 {
            continue;
        }
        let mut cfg = sim::ScanConfig::new(spec.clone(), grid.clone(), 1);
        cfg.subrays = 1;
        let (st, _) = scan_once(&scene, model.elements.len(), &cfg, pos)?;
        println!(
            "pulses {:>10}: {:.2} s ({:.2} M pulses/s)",
            st.pulses,
            st.seconds,
            st.pulses as f64 / st.seconds / 1e6
        );
        csv += &format!(
            "pulses,{},{},{:.4},{:.0},\n",
            scene.triangle_count(),
            st.pulses,
            st.seconds,
            st.pulses as f64 / st.seconds
        );
        by_pulses.push((st.pulses as f64 / 1e6, st.seconds));
    }
    // Time against triangles: the same 100 k-triangle hall with every triangle split into 4,
    // 16, 64 (identical surfaces, more triangles), on a fixed grid near 2048 points per 360°.
    let r20 = spec
        .resolutions
        .iter()
        .min_by_key(|r| (r.points_per_360 as i64 - 2048).abs())
        .map(|r| r.name.clone())
        .unwrap_or_else(|| spec.default_resolution.clone());
    let grid = scanner::ScanGrid::resolve(&spec, &scanner::Timing::Resolution(r20.clone()), None)?;
    let mut by_tris = vec![];
    let mut build = vec![];
    let mut model = scene::synthetic::plant_hall(100_000, 1);
    let b = model.bounds();
    let pos = DVec3::new(b.center().x + 0.37, b.center().y + 0.21, b.min.z + 1.5);
    for level in 0..4 {
        if level > 0 {
            for e in &mut model.elements {
                e.mesh = e.mesh.split4();
            }
        }
        let t = Instant::now();
        let scene = scene::Scene::build(&model);
        let bs = t.elapsed().as_secs_f64();
        let tri = scene.triangle_count();
        // Both engines (identical points); the default (`RasterUse::Auto`) picks one by the
        // pulses per triangle, and its curve is the one plotted.
        let mut runs = vec![];
        for mode in [sim::RasterUse::Always, sim::RasterUse::Never] {
            let mut cfg = sim::ScanConfig::new(spec.clone(), grid.clone(), 1);
            cfg.subrays = 1;
            cfg.raster = mode;
            runs.push(scan_once(&scene, model.elements.len(), &cfg, pos)?.0);
        }
        let auto = sim::RasterUse::Auto.rasterise(grid.pulses(), tri);
        let st = &runs[if auto { 0 } else { 1 }];
        println!(
            "triangles {:>9}: build {:.2} s, {:.1} bytes/triangle, scan raster {:.2} s, BVH {:.2} s -> default ({}) {:.2} M pulses/s",
            tri,
            bs,
            scene.memory_bytes() as f64 / tri as f64,
            runs[0].seconds,
            runs[1].seconds,
            if auto { "raster" } else { "BVH" },
            st.pulses as f64 / st.seconds / 1e6
        );
        for (name, r) in [
            ("triangles_raster", &runs[0]),
            ("triangles_bvh", &runs[1]),
            ("triangles", st),
        ] {
            csv += &format!(
                "{name},{},{},{:.4},{:.0},{:.4}\n",
                tri,
                r.pulses,
                r.seconds,
                r.pulses as f64 / r.seconds,
                bs
            );
        }
        by_tris.push((tri as f64 / 1e6, st.seconds * 1e9 / st.pulses as f64));
        build.push((tri as f64 / 1e6, bs));
    }
    io::write_atomic(&dir.join("scaling.csv"), csv.as_bytes())?;
    let plot = |f: &str, t: &str, x: &str, y: &str, p: &[(f64, f64)], log: bool| {
        pictures::chart::line(&dir.join(f), t, x, y, p, log)
            .map_err(|m| anyhow::anyhow!("{f}: {m}"))
    };
    plot(
        "time_vs_pulses.png",
        &format!(
            "scan time vs pulses ({} triangles, 1 ray/pulse)",
            scene.triangle_count()
        ),
        "pulses (millions)",
        "seconds",
        &by_pulses,
        false,
    )?;
    plot(
        "time_per_pulse_vs_triangles.png",
        &format!("time per pulse vs triangles ({scanner} {r20})"),
        "million triangles (log scale)",
        "ns per pulse",
        &by_tris,
        true,
    )?;
    plot(
        "build_vs_triangles.png",
        "scene build time vs triangles",
        "million triangles (log scale)",
        "seconds",
        &build,
        true,
    )?;
    println!("scaling curves in {} (scaling.csv, time_vs_pulses.png, time_per_pulse_vs_triangles.png, build_vs_triangles.png)", dir.display());
    Ok(())
}

/// Runs `bench`.
pub fn run(a: BenchArgs) -> Result<()> {
    if let Some(n) = a.formats {
        return bench_formats(n, a.format);
    }
    if let Some(d) = &a.scaling {
        return scaling(d, &a.scanner);
    }
    if !a.eval.is_empty() {
        print!("{}", eval::bench::bench_clouds(&a.eval, 0.05)?);
        return Ok(());
    }
    if let Some(p) = &a.features {
        let mut opts = features::FeatureOptions::default();
        opts.pyramid = a.pyramid.unwrap_or(opts.pyramid);
        print!("{}", eval::bench::bench_features(p, a.voxel, &opts)?);
        return Ok(());
    }
    let threads = rayon::current_num_threads();
    let t0 = Instant::now();
    let model = match &a.model {
        Some(p) => import::load(p, &import::ImportOptions::default())?,
        None => scene::synthetic::plant_hall(a.triangles, 1),
    };
    let load_s = t0.elapsed().as_secs_f64();
    let tb = Instant::now();
    let scene = scene::Scene::build(&model);
    let build_s = tb.elapsed().as_secs_f64();
    let st = scene.stats().clone();
    println!(
        "model: {} elements, {} triangles (load/generate {:.2} s)",
        model.elements.len(),
        st.triangles,
        load_s
    );
    println!(
        "build: {:.3} s, {} references ({:.2}/triangle), {} nodes, {:.1} bytes/triangle",
        build_s,
        st.references,
        st.references as f64 / st.triangles.max(1) as f64,
        st.nodes,
        scene.memory_bytes() as f64 / st.triangles.max(1) as f64
    );
    let b = model.bounds();
    let pos = match &a.position {
        Some(s) => survey::parse_position(s)?.0,
        None => DVec3::new(b.center().x + 0.37, b.center().y + 0.21, b.min.z + 1.5),
    };
    let spec = scanner::load(&a.scanner)?;
    let grid = scanner::ScanGrid::resolve(
        &spec,
        &scanner::Timing::Resolution(a.resolution.clone()),
        None,
    )?;
    let mut cfg = sim::ScanConfig::new(spec, grid.clone(), 1);
    cfg.subrays = a.subrays;
    cfg.round_surfaces = !a.flat_surfaces;
    ray_pass(&scene, &grid, pos, &cfg, a.backend.as_deref())?;
    if a.rays_only {
        return Ok(());
    }
    let (stats, points) = scan_once(&scene, model.elements.len(), &cfg, pos)?;
    {
        // Diagnostics: raw central-ray hits of the grid.
        let o = scene.to_local(pos);
        let (mut miss, mut near) = (0u64, 0u64);
        for l in (0..grid.lines).step_by(7) {
            for smp in (0..grid.samples).step_by(7) {
                let d = grid.direction(l, smp, 0.0).as_vec3();
                use scene::RayCaster;
                match scene.cast(o, d, f32::INFINITY) {
                    None => miss += 1,
                    Some(h) if (h.t as f64) < cfg.spec.min_range_m => near += 1,
                    _ => {}
                }
            }
        }
        println!(
            "diagnostics (every 49th pulse): {miss} misses, {near} closer than the minimum range"
        );
    }
    println!(
        "scan: {} at {}, {} pulses, {} sub-rays, {} points, {:.2} s",
        a.scanner, a.resolution, stats.pulses, a.subrays, points, stats.seconds
    );
    println!(
        "speed: {:.3} M pulses/s, {:.3} M rays/s on {} threads",
        stats.pulses as f64 / stats.seconds / 1e6,
        stats.rays as f64 / stats.seconds / 1e6,
        threads
    );
    Ok(())
}
