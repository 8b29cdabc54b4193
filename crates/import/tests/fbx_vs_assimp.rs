//! FBX reader against an independent implementation: assimp (Python `assimp_py`), whose
//! pre-transformed vertices must coincide with ours after the file's unit scale and the
//! Y-up → Z-up change — which checks node hierarchy, pivots, offsets and mirroring.
#![cfg(feature = "fbx")]
use std::path::{Path, PathBuf};
use std::process::Command;

fn files() -> Vec<PathBuf> {
    let mut v =
        vec![Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data/cubes_with_mirroring_and_pivot.fbx")];
    let shared = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/assimp/cubes_with_names.fbx");
    if shared.exists() {
        v.push(shared);
    }
    v
}

fn assimp_vertices(p: &Path) -> Option<Vec<[f64; 3]>> {
    let script = r#"
import sys, json
import assimp_py as a
s = a.import_file(sys.argv[1], a.Process_Triangulate | a.Process_PreTransformVertices)
out = []
for m in s.meshes:
    v = m.vertices
    idx = m.indices
    flat = [i for t in idx for i in t] if idx and not isinstance(idx[0], int) else list(idx)
    flatv = v and not isinstance(v[0], (int, float))
    for i in flat:
        out.append(list(v[i]) if flatv else [v[3 * i], v[3 * i + 1], v[3 * i + 2]])
print(json.dumps(out))
"#;
    let o = Command::new("python3")
        .args(["-c", script])
        .arg(p)
        .output()
        .ok()?;
    if !o.status.success() {
        if std::env::var_os("CI").is_some() {
            panic!(
                "assimp_py is required in CI: {}",
                String::from_utf8_lossy(&o.stderr)
            );
        }
        return None;
    }
    serde_json::from_slice(&o.stdout).ok()
}

#[test]
fn fbx_world_vertices_match_assimp() {
    for f in files() {
        let m = import::load(&f, &import::ImportOptions::default()).unwrap();
        let ours: Vec<[f64; 3]> = m
            .elements
            .iter()
            .flat_map(|e| (0..e.mesh.triangle_count()).flat_map(move |i| e.mesh.triangle(i)))
            .map(|p| p.to_array())
            .collect();
        let Some(theirs) = assimp_vertices(&f) else {
            eprintln!("skipping {}: assimp_py not installed", f.display());
            return;
        };
        assert_eq!(
            ours.len(),
            theirs.len(),
            "{}: triangle corners",
            f.display()
        );
        // Y-up → Z-up, then the unit scale (assimp keeps file units).
        let map = |v: &[f64; 3], s: f64| [v[0] * s, -v[2] * s, v[1] * s];
        let diag = {
            let (mut lo, mut hi) = ([f64::MAX; 3], [f64::MIN; 3]);
            for p in &ours {
                for k in 0..3 {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
            }
            ((hi[0] - lo[0]).powi(2) + (hi[1] - lo[1]).powi(2) + (hi[2] - lo[2]).powi(2)).sqrt()
        };
        let worst = |s: f64| -> f64 {
            // Every corner of ours has an assimp corner at the same place, and vice versa.
            let t: Vec<[f64; 3]> = theirs.iter().map(|v| map(v, s)).collect();
            let near = |a: &[[f64; 3]], b: &[[f64; 3]]| -> f64 {
                a.iter()
                    .map(|p| {
                        b.iter()
                            .map(|q| {
                                ((p[0] - q[0]).powi(2)
                                    + (p[1] - q[1]).powi(2)
                                    + (p[2] - q[2]).powi(2))
                                .sqrt()
                            })
                            .fold(f64::MAX, f64::min)
                    })
                    .fold(0.0, f64::max)
            };
            near(&ours, &t).max(near(&t, &ours))
        };
        let best = [1.0, 0.01, 100.0]
            .map(worst)
            .into_iter()
            .fold(f64::MAX, f64::min);
        assert!(
            best < 1e-6 * diag,
            "{}: worst corner distance {best} (diag {diag})",
            f.display()
        );
        // Names and materials come through.
        assert!(m
            .elements
            .iter()
            .any(|e| e.name.starts_with("Cube") || e.name.starts_with("Куб")));
        assert!(m.elements.iter().all(|e| !e.materials.is_empty()));
    }
}

#[test]
fn broken_fbx_is_a_clear_error() {
    let src = std::fs::read_to_string(files()[0].clone()).unwrap();
    let dir = std::env::temp_dir().join(format!("fbx-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for cut in [src.len() / 3, src.len() / 2, src.len() - 10] {
        let p = dir.join(format!("cut{cut}.fbx"));
        let mut c = cut;
        while !src.is_char_boundary(c) {
            c -= 1;
        }
        std::fs::write(&p, &src[..c]).unwrap();
        let e = import::load(&p, &import::ImportOptions::default());
        assert!(e.is_err(), "truncated file at {cut} accepted");
        assert!(e
            .unwrap_err()
            .to_string()
            .contains(&format!("cut{cut}.fbx")));
    }
    let p = dir.join("noise.fbx");
    std::fs::write(&p, [0xffu8, 0, 1, 2, 3, 250, 9]).unwrap();
    let e = import::load(&p, &import::ImportOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("noise.fbx") && e.contains("FBX"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn binary_fbx_reads_like_its_ascii_source() {
    // The ASCII file's tree written as binary FBX 7.4 with fbxcel's writer: the binary path
    // (fbxcel-dom's parser) gives the same elements as the ASCII path.
    use fbxcel::writer::v7400::binary::{FbxFooter, Writer};
    let dir = std::env::temp_dir().join(format!("fbx-bin-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for src in files() {
        let text = std::fs::read_to_string(&src).unwrap();
        let tree = import::formats::fbx::ascii::parse(&text).unwrap();
        let out = dir.join(src.file_name().unwrap());
        let f = std::fs::File::create(&out).unwrap();
        let mut w = Writer::new(std::io::BufWriter::new(f), fbxcel::low::FbxVersion::V7_4).unwrap();
        w.write_tree(&tree).unwrap();
        w.finalize_and_flush(&FbxFooter::default()).unwrap();
        assert!(std::fs::read(&out)
            .unwrap()
            .starts_with(b"Kaydara FBX Binary"));
        let a = import::load(&src, &import::ImportOptions::default()).unwrap();
        let b = import::load(&out, &import::ImportOptions::default()).unwrap();
        assert_eq!(a.elements.len(), b.elements.len());
        for (x, y) in a.elements.iter().zip(&b.elements) {
            assert_eq!(x.name, y.name);
            assert_eq!(x.materials, y.materials);
            assert_eq!(x.mesh, y.mesh);
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
