//! STL / PLY / glTF readers on third-party files, checked against trimesh where available.
use std::path::Path;
use std::process::Command;

const FILES: &[&str] = &[
    "mikedh-trimesh/featuretype.STL",
    "mikedh-trimesh/1002_tray_bottom.STL",
    "mikedh-trimesh/ADIS16480.STL",
    "mikedh-trimesh/cycloidal.ply",
    "mikedh-trimesh/octagonal_pocket.ply",
    "mikedh-trimesh/no_indices_3storybuilding.glb",
    "assimp/2CylinderEngine.glb",
];

fn trimesh_area(p: &Path) -> Option<(f64, usize)> {
    let script = "import sys, trimesh\nm = trimesh.load(sys.argv[1], process=False, force='mesh')\nprint(m.area, len(m.faces))";
    let o = Command::new("python3")
        .args(["-c", script, p.to_str()?])
        .output()
        .ok()?;
    if !o.status.success() {
        return None;
    }
    let s = String::from_utf8_lossy(&o.stdout);
    let mut it = s.split_whitespace();
    Some((it.next()?.parse().ok()?, it.next()?.parse().ok()?))
}

#[test]
#[ignore = "needs ../shared/data (run by .ci/run with --include-ignored)"]
fn mesh_files_load_and_agree_with_trimesh() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data");
    assert!(root.exists(), "../shared/data not found");
    let have = Command::new("python3")
        .args(["-c", "import trimesh"])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    if !have && std::env::var("CI").is_ok() {
        panic!("trimesh must be installed in CI");
    }
    for f in FILES {
        let p = root.join(f);
        let m = import::load(&p, &import::ImportOptions::default())
            .unwrap_or_else(|e| panic!("{f}: {e}"));
        assert!(m.triangle_count() > 0, "{f}");
        let area: f64 = m.elements.iter().map(|e| e.mesh.area()).sum();
        if have {
            let (ta, tn) = trimesh_area(&p).unwrap_or_else(|| panic!("trimesh failed on {f}"));
            assert!(
                (area - ta).abs() <= 1e-4 * ta,
                "{f}: area {area} vs trimesh {ta}"
            );
            // trimesh keeps zero-area faces (we drop them), so counts may only be lower.
            assert!(
                m.triangle_count() <= tn,
                "{f}: {} triangles vs trimesh {tn}",
                m.triangle_count()
            );
        }
    }
    // The engine assembly keeps its node hierarchy as separate elements.
    let e = import::load(
        &root.join("assimp/2CylinderEngine.glb"),
        &import::ImportOptions::default(),
    )
    .unwrap();
    assert!(e.elements.len() > 10);
}

#[test]
fn malformed_mesh_files_are_errors() {
    let t = std::env::temp_dir().join(format!("meshbad-{}", std::process::id()));
    std::fs::create_dir_all(&t).unwrap();
    for (name, body) in [
        (
            "a.stl",
            &b"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0\n"[..],
        ),
        (
            "b.ply",
            b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nend_header\n1\n",
        ),
        ("c.glb", b"glTF\x02\x00\x00\x00garbage"),
    ] {
        let p = t.join(name);
        std::fs::write(&p, body).unwrap();
        let r = import::load(&p, &import::ImportOptions::default());
        assert!(r.is_err(), "{name} should fail");
        assert!(
            r.unwrap_err().to_string().contains(name),
            "error names the file"
        );
    }
    std::fs::remove_dir_all(&t).ok();
}
