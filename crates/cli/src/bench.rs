//! `bim2scan bench`: measures scene build and ray casting speed.

use anyhow::Result;
use geom::{DVec3, Mesh, Rng};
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
    /// Intersect the flat facets of curved elements (no round pipes).
    #[arg(long)]
    flat_surfaces: bool,
    /// With --formats: only this format (las, laz, ply, xyz, e57).
    #[arg(long)]
    format: Option<String>,
}

/// Writes `n` synthetic scan points in every format and reads LAS/LAZ/PLY/E57 back.
fn bench_formats(n: u64, only: Option<&str>) -> Result<()> {
    let dir = tempfile_dir()?;
    let mut rng = Rng::new(7);
    let chunk: Vec<io::ScanPoint> = (0..65_536u32)
        .map(|i| {
            let p = DVec3::new(rng.uniform(), rng.uniform(), rng.uniform() * 0.2) * 50.0;
            io::ScanPoint {
                position: p,
                intensity: (rng.uniform() * 65535.0) as u16,
                gps_time: i as f64 * 1e-6,
                label: (i % 40) as u16,
                classes: [(i % 6) as u16 + 1, (i % 36) as u16 + 1, (i % 84) as u16 + 1],
                instance: i / 100,
                range: p.length() as f32,
                incidence_deg: (rng.uniform() * 90.0) as f32,
                elevation_deg: 0.0,
                scan: 0,
                line: i / 1000,
                sample: i % 1000,
                return_number: 1,
                returns: 1,
            }
        })
        .collect();
    println!(
        "{:<6} {:>12} {:>14} {:>14} {:>12}",
        "format", "points", "write Mpts/s", "read Mpts/s", "bytes/point"
    );
    let only: Option<io::Format> = only.map(str::parse).transpose()?;
    for f in [
        io::Format::Las,
        io::Format::Laz,
        io::Format::Ply,
        io::Format::Xyz,
        io::Format::E57,
    ] {
        if only.is_some_and(|o| o != f) {
            continue;
        }
        let path = dir.join(format!("bench.{}", f.extension()));
        let t = Instant::now();
        let mut sink = io::create_sink(
            f,
            &path,
            &io::SinkHeader {
                offset: DVec3::ZERO,
                scale: 1e-5,
                source_id: 0,
                pose: Some((DVec3::ZERO, 0.0)),
            },
        )?;
        let mut left = n;
        while left > 0 {
            let k = left.min(chunk.len() as u64) as usize;
            sink.write(&chunk[..k])?;
            left -= k as u64;
        }
        sink.finish()?;
        let w = n as f64 / t.elapsed().as_secs_f64() / 1e6;
        let bytes = std::fs::metadata(&path)?.len() as f64 / n.max(1) as f64;
        let r = if f == io::Format::Xyz {
            "-".to_string()
        } else {
            let t = Instant::now();
            let c = eval::cloud::read_cloud(&path)?;
            anyhow::ensure!(
                c.len() as u64 == n,
                "{}: read {} of {n} points",
                path.display(),
                c.len()
            );
            format!("{:.2}", n as f64 / t.elapsed().as_secs_f64() / 1e6)
        };
        println!(
            "{:<6} {:>12} {:>14.2} {:>14} {:>12.1}",
            f.extension(),
            n,
            w,
            r,
            bytes
        );
        std::fs::remove_file(&path)?;
    }
    let _ = std::fs::remove_dir(&dir);
    Ok(())
}

fn tempfile_dir() -> Result<std::path::PathBuf> {
    let d = std::env::temp_dir().join(format!("bim2scan-bench-{}", std::process::id()));
    std::fs::create_dir_all(&d)?;
    Ok(d)
}

/// A synthetic plant hall: floor, walls, roof, racks of long pipes (16–32 sides), boxes.
pub fn synthetic_plant(target_tris: usize, seed: u64) -> import::Model {
    let mut rng = Rng::new(seed);
    let mut els = Vec::new();
    let (lx, ly, lz) = (60.0, 40.0, 15.0);
    let mut room = Mesh::default();
    room.push_box(DVec3::new(0.0, 0.0, 0.0), DVec3::new(lx, ly, lz));
    els.push(import::Element {
        name: "hall".into(),
        label_source: "structure".into(),
        mesh: room,
        ..Default::default()
    });
    let mut tris = 12;
    let mut i = 0;
    while tris < target_tris {
        let mut m = Mesh::default();
        let kind = i % 10;
        if kind < 8 {
            // Pipe along x or y on one of 5 racks with 5 tiers, or a diagonal/vertical run.
            let r = 0.02 + 0.28 * rng.uniform().powi(2);
            let seg = 16 + (rng.uniform() * 17.0) as u32;
            let rack = (rng.uniform() * 5.0) as usize;
            let tier = (rng.uniform() * 5.0) as usize;
            let z = 3.0 + tier as f64 * 1.8 + r;
            let (a, b) = if kind < 6 {
                let y = 4.0 + rack as f64 * 8.0 + rng.uniform() * 3.0;
                let x0 = rng.uniform() * 40.0;
                (
                    DVec3::new(x0, y, z),
                    DVec3::new(x0 + 5.0 + rng.uniform() * 15.0, y, z),
                )
            } else if kind == 6 {
                let x = rng.uniform() * lx;
                let y = rng.uniform() * ly;
                (
                    DVec3::new(x, y, 0.5),
                    DVec3::new(x, y, 0.5 + 2.0 + rng.uniform() * 10.0),
                )
            } else {
                let p = DVec3::new(
                    rng.uniform() * lx,
                    rng.uniform() * ly,
                    1.0 + rng.uniform() * 12.0,
                );
                let d = DVec3::new(
                    rng.uniform() - 0.5,
                    rng.uniform() - 0.5,
                    0.3 * (rng.uniform() - 0.5),
                )
                .normalize()
                    * (2.0 + rng.uniform() * 6.0);
                (p, p + d)
            };
            m.push_cylinder(a, b, r, seg);
            els.push(import::Element {
                name: format!("pipe {i}"),
                label_source: "pipe".into(),
                mesh: m,
                ..Default::default()
            });
        } else {
            let c = DVec3::new(rng.uniform() * lx, rng.uniform() * ly, rng.uniform() * 12.0);
            let s = DVec3::new(
                0.2 + rng.uniform() * 2.0,
                0.2 + rng.uniform() * 2.0,
                0.2 + rng.uniform() * 2.0,
            );
            m.push_box(c, c + s);
            els.push(import::Element {
                name: format!("box {i}"),
                label_source: "equipment".into(),
                mesh: m,
                ..Default::default()
            });
        }
        tris += els.last().map(|e| e.mesh.triangle_count()).unwrap_or(0);
        i += 1;
    }
    import::Model {
        elements: els,
        ..Default::default()
    }
}

/// Runs `bench`.
pub fn run(a: BenchArgs) -> Result<()> {
    if let Some(n) = a.formats {
        return bench_formats(n, a.format.as_deref());
    }
    let threads = rayon::current_num_threads();
    let t0 = Instant::now();
    let model = match &a.model {
        Some(p) => import::load(p, &import::ImportOptions::default())?,
        None => synthetic_plant(a.triangles, 1),
    };
    let load_s = t0.elapsed().as_secs_f64();
    let tb = Instant::now();
    let scene = scene::Scene::build(&model);
    let build_s = tb.elapsed().as_secs_f64();
    let st = scene.stats().clone();
    let b = model.bounds();
    let pos = match &a.position {
        Some(s) => crate::survey::parse_position(s)?.0,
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
    let labels = sim::ElementLabels {
        label: vec![1; model.elements.len()],
        instance: (1..=model.elements.len() as u32).collect(),
        classes: vec![[1, 1, 1]; model.elements.len()],
    };
    let station = sim::Station {
        index: 0,
        name: "bench".into(),
        position: pos,
        heading_deg: 0.0,
    };
    let cancel = AtomicBool::new(false);
    let mut points = 0u64;
    let stats = sim::scan_station(
        &scene,
        &labels,
        &cfg,
        &station,
        0.0,
        &mut |p| {
            points += p.len() as u64;
            Ok(())
        },
        &|_| {},
        &cancel,
    )?;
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
