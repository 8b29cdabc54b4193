//! Bad IFC input never panics: truncations and byte mutations of real files, doubled headers,
//! dangling references, unknown entities, and files that are not IFC at all.
use std::path::{Path, PathBuf};

fn shared_ifcs(max_bytes: u64) -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data");
    let mut out = vec![];
    fn walk(d: &Path, out: &mut Vec<PathBuf>, max: u64) {
        let Ok(rd) = std::fs::read_dir(d) else { return };
        for e in rd.flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(&p, out, max);
            } else if p.extension().is_some_and(|x| x.eq_ignore_ascii_case("ifc"))
                && e.metadata().map(|m| m.len() <= max).unwrap_or(false)
            {
                out.push(p);
            }
        }
    }
    walk(&root, &mut out, max_bytes);
    out.sort();
    out
}

fn read(bytes: &[u8]) -> Result<import::Model, String> {
    let opts = import::ImportOptions::default();
    match std::panic::catch_unwind(|| {
        import::formats::ifc::read_bytes(bytes, Path::new("mutant.ifc"), &opts)
    }) {
        Ok(r) => r.map_err(|e| e.to_string()),
        Err(_) => panic!("the IFC reader panicked"),
    }
}

#[test]
#[ignore = "needs ../shared/data (run by .ci/run with --include-ignored)"]
fn truncated_and_mutated_files_never_panic() {
    let files = shared_ifcs(400_000);
    assert!(!files.is_empty(), "no IFC files below ../shared/data");
    let mut rng = geom::Rng::new(9);
    for f in &files {
        let bytes = std::fs::read(f).unwrap();
        for k in 1..8 {
            let cut = bytes.len() * k / 8;
            let _ = read(&bytes[..cut]);
        }
        for _ in 0..6 {
            let mut m = bytes.clone();
            for _ in 0..20 {
                let i = (rng.uniform() * m.len() as f64) as usize % m.len();
                m[i] = b"#()',;=.$*0123456789E-"[(rng.uniform() * 22.0) as usize % 22];
            }
            let _ = read(&m);
        }
    }
}

#[test]
fn hand_written_bad_files() {
    let header = "ISO-10303-21;\nHEADER;\nFILE_DESCRIPTION((''),'2;1');\nFILE_NAME('x','',(''),(''),'','','');\nFILE_SCHEMA(('IFC4'));\nENDSEC;\nDATA;\n";
    // Doubled header line, dangling references, an unknown entity.
    let text = format!(
        "ISO-10303-21;\n{header}#1=IFCPROJECT('0001',$,'p',$,$,$,$,(#99),#98);\n#2=IFCWALL('0002',$,'w',$,$,#77,#78,$,$);\n#3=IFCFANTASYENTITY(1,2,3);\nENDSEC;\nEND-ISO-10303-21;\n"
    );
    let m = read(text.as_bytes()).expect("loads with warnings");
    assert_eq!(m.triangle_count(), 0);
    assert!(m.failures.iter().any(|f| f.guid == "0002"));
    // Not IFC at all.
    let e = read(b"solid cube\nfacet normal 0 0 1\n").unwrap_err();
    assert!(e.contains("not an IFC"), "{e}");
    let e = read(b"").unwrap_err();
    assert!(e.contains("not an IFC"), "{e}");
}
