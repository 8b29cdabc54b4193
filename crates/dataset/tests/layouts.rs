//! Data sets of small generated plants in every layout, re-read by the loaders' rules
//! (`shared/design/ml-layouts.md`): file discovery, columns, dtypes, label ranges, splits by
//! plant, `classes.json` counts against the files, determinism, bad input leaving nothing.

use dataset::{npy, ClassesFile, DatasetManifest, Inputs, Layout, Request, SceneKind, Split};
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

fn request(layout: Layout, plants: u32) -> Request {
    Request {
        layout,
        inputs: Inputs::Generated {
            count: plants,
            size: "small".into(),
            seed: 5,
            positions: None,
            variety: plantgen::Variety::Low,
        },
        resolution: Some("1/32".into()),
        ..Default::default()
    }
}

/// A request for the user's `models` (twice the same file is two plants), `positions`
/// automatic positions each, split by `split` (train, val, test).
fn files_request(models: Vec<std::path::PathBuf>, positions: u32, split: [f64; 3]) -> Request {
    Request {
        inputs: Inputs::Files {
            paths: models,
            positions,
        },
        split: dataset::SplitFractions {
            train: split[0],
            val: split[1],
            test: split[2],
        },
        resolution: Some("1/32".into()),
        ..Default::default()
    }
}

fn make(req: &Request, out: &Path) -> DatasetManifest {
    let m = dataset::make(req, out, &mut survey::Quiet::default()).unwrap();
    assert!(!out.join(".bim2scan-work").exists());
    assert_eq!(DatasetManifest::read(&out.join("dataset.json")).unwrap(), m);
    m
}

/// Every file under `root` (relative path → bytes).
fn tree(root: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![root.to_owned()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p.strip_prefix(root).unwrap().to_string_lossy().to_string();
                out.insert(rel, std::fs::read(&p).unwrap());
            }
        }
    }
    out
}

/// Plants per split from the manifest's scenes; no plant in two splits.
fn check_splits(m: &DatasetManifest) {
    let mut split_of: BTreeMap<&str, Split> = BTreeMap::new();
    for s in &m.scenes {
        let prev = split_of.insert(&s.plant, s.split);
        assert!(
            prev.is_none_or(|p| p == s.split),
            "{} in two splits",
            s.plant
        );
    }
    for p in &m.plants {
        assert_eq!(split_of.get(p.name.as_str()), Some(&p.split));
    }
}

/// Adds the points of `segment` to per-class counts of `split`.
fn count(into: &mut BTreeMap<(i32, Split), u64>, segment: &[i32], split: Split) {
    for &c in segment {
        if c >= 0 {
            *into.entry((c, split)).or_default() += 1;
        }
    }
}

fn check_counts(classes: &ClassesFile, counted: &BTreeMap<(i32, Split), u64>) {
    for c in &classes.classes {
        for (split, n) in [
            (Split::Train, c.points.train),
            (Split::Val, c.points.val),
            (Split::Test, c.points.test),
        ] {
            assert_eq!(
                counted.get(&(c.index, split)).copied().unwrap_or(0),
                n,
                "{} {split:?}",
                c.name
            );
        }
    }
    assert!(classes.classes.iter().any(|c| c.points.train > 0));
}

#[test]
fn pointcept_scenes_load_as_default_dataset_reads_them() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("pc");
    let m = make(&request(Layout::Pointcept, 3), &out);
    check_splits(&m);
    let classes = ClassesFile::read(&out.join("classes.json")).unwrap();
    let k = classes.names.len() as i32;
    let mut counted = BTreeMap::new();
    for split in Split::ALL {
        // A split folder holds scene folders only.
        let dir = out.join(split.name());
        let listed: Vec<String> = serde_json::from_slice(
            &std::fs::read(out.join(format!("splits/{}.json", split.name()))).unwrap(),
        )
        .unwrap();
        let mut found = Vec::new();
        for e in std::fs::read_dir(&dir).unwrap() {
            let p = e.unwrap().path();
            assert!(p.is_dir(), "{} is not a scene folder", p.display());
            found.push(format!(
                "{}/{}",
                split.name(),
                p.file_name().unwrap().to_string_lossy()
            ));
        }
        found.sort();
        let mut want = listed.clone();
        want.sort();
        assert_eq!(found, want);
        assert!(!listed.is_empty(), "{split:?} has no scene");
        for scene in &listed {
            let a = |n: &str| npy::read(&out.join(scene).join(format!("{n}.npy"))).unwrap();
            let coord = a("coord");
            let n = coord.shape.0;
            assert_eq!((coord.descr.as_str(), coord.shape.1), ("<f4", 3));
            assert_eq!(
                (a("color").descr.as_str(), a("color").shape),
                ("|u1", (n, 3))
            );
            assert_eq!(
                (a("strength").descr.as_str(), a("strength").shape),
                ("<f4", (n, 1))
            );
            let seg = a("segment");
            assert_eq!((seg.descr.as_str(), seg.shape), ("<i4", (n, 1)));
            let seg = seg.i32s();
            assert!(seg.iter().all(|&c| (-1..k).contains(&c)));
            assert_eq!(seg, a("segment_l2").i32s());
            let l1 = a("segment_l1").i32s();
            // Level 2's parent is level 1's class, point by point.
            for (c2, c1) in seg.iter().zip(&l1) {
                if *c2 >= 0 {
                    assert_eq!(classes.classes[*c2 as usize].parent_index, Some(*c1));
                }
            }
            assert!(a("instance").i32s().iter().all(|&i| i == -1 || i >= 1));
            let s = m
                .scenes
                .iter()
                .find(|s| s.name == Path::new(scene).file_name().unwrap().to_string_lossy())
                .unwrap();
            assert_eq!(s.points as usize, n);
            count(&mut counted, &seg, s.split);
        }
    }
    check_counts(&classes, &counted);
    // The classes the files hold are the ones classes.json says are present, by name too;
    // the taxonomy has more (a mean IoU over `names` would count the absent ones as 0).
    let in_files: Vec<i32> = counted
        .keys()
        .map(|k| k.0)
        .collect::<BTreeSet<_>>()
        .into_iter()
        .collect();
    assert_eq!(classes.present_indices, in_files);
    let names: Vec<&str> = in_files
        .iter()
        .map(|&i| classes.names[i as usize].as_str())
        .collect();
    assert_eq!(classes.present_names, names);
    assert!(in_files.len() < classes.names.len());
}

#[test]
fn s3dis_annotations_have_six_columns_and_class_prefixes() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("s3");
    let m = make(&request(Layout::S3dis, 3), &out);
    check_splits(&m);
    let classes = ClassesFile::read(&out.join("classes.json")).unwrap();
    // Pointcept's preprocess_s3dis.py labels an annotation file by the position of its prefix
    // (before the first `_`) in the class list it is given: `s3dis_names`.
    let index: BTreeMap<&str, i32> = classes
        .s3dis_names
        .iter()
        .enumerate()
        .map(|(k, n)| (n.as_str(), k as i32))
        .collect();
    assert_eq!(classes.s3dis_names.len(), classes.names.len());
    for c in &classes.classes {
        assert_eq!(index[c.s3dis_name.as_str()], c.index, "{}", c.name);
    }
    let mut counted = BTreeMap::new();
    for (a, split) in ["Area_1", "Area_2", "Area_3"].into_iter().zip(Split::ALL) {
        let align =
            std::fs::read_to_string(out.join(a).join(format!("{a}_alignmentAngle.txt"))).unwrap();
        let rooms: Vec<&str> = align
            .lines()
            .filter(|l| !l.starts_with('#'))
            .map(|l| {
                let mut f = l.split_whitespace();
                let room = f.next().unwrap();
                assert_eq!(f.next().unwrap().parse::<i32>().unwrap(), 0);
                room
            })
            .collect();
        assert!(rooms.len() >= 2, "{a}: {rooms:?}");
        for room in rooms {
            let dir = out.join(a).join(room);
            let all = std::fs::read_to_string(dir.join(format!("{room}.txt"))).unwrap();
            let mut labelled = 0;
            for e in std::fs::read_dir(dir.join("Annotations")).unwrap() {
                let p = e.unwrap().path();
                let name = p.file_stem().unwrap().to_string_lossy().to_string();
                let class = name.split('_').next().unwrap();
                let c = *index
                    .get(class)
                    .unwrap_or_else(|| panic!("unknown class {class}"));
                let text = std::fs::read_to_string(&p).unwrap();
                assert!(text.is_ascii());
                let rows: Vec<&str> = text.lines().collect();
                assert!(rows.len() >= 2, "{}", p.display());
                for r in &rows {
                    let v: Vec<f64> = r.split(' ').map(|t| t.parse().unwrap()).collect();
                    assert_eq!(v.len(), 6, "{r}");
                    assert!(
                        v[3..].iter().all(|&g| (0.0..=255.0).contains(&g))
                            && v[3] == v[4]
                            && v[4] == v[5]
                    );
                }
                labelled += rows.len();
                *counted.entry((c, split)).or_default() += rows.len() as u64;
            }
            assert!(labelled > 0 && labelled <= all.lines().count());
        }
    }
    // Objects of a single point are only in the room files: counts may exceed the annotations.
    for c in &classes.classes {
        for (split, n) in [
            (Split::Train, c.points.train),
            (Split::Val, c.points.val),
            (Split::Test, c.points.test),
        ] {
            let got = counted.get(&(c.index, split)).copied().unwrap_or(0);
            assert!(
                got <= n && n - got <= 50,
                "{} {split:?}: {got} of {n}",
                c.name
            );
        }
    }
}

#[test]
fn semantic3d_is_flat_centred_and_test_labels_are_kept_apart() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("s3d");
    let mut req = request(Layout::Semantic3d, 3);
    req.scene = SceneKind::Plant;
    req.subsample_voxel = Some(0.05);
    let m = make(&req, &out);
    check_splits(&m);
    assert_eq!(m.scenes.len(), 3);
    let classes = ClassesFile::read(&out.join("classes.json")).unwrap();
    let k = classes.names.len() as u64;
    let mut counted = BTreeMap::new();
    for s in &m.scenes {
        let txt = std::fs::read_to_string(out.join(format!("{}.txt", s.name))).unwrap();
        let beside = out.join(format!("{}.labels", s.name));
        let labels = if s.split == Split::Test {
            assert!(
                !beside.exists(),
                "a test scene must have no labels beside it"
            );
            out.join(format!("test-labels/{}.labels", s.name))
        } else {
            beside
        };
        let labels: Vec<u64> = std::fs::read_to_string(labels)
            .unwrap()
            .lines()
            .map(|l| l.parse().unwrap())
            .collect();
        assert_eq!(labels.len(), txt.lines().count());
        assert_eq!(labels.len() as u64, s.points);
        assert!(labels.iter().all(|&l| l <= k));
        let mut seen = BTreeSet::new();
        for line in txt.lines() {
            let v: Vec<f64> = line.split(' ').map(|t| t.parse().unwrap()).collect();
            assert_eq!(v.len(), 7);
            // Centred: float16 parsers keep ≤ 3 cm steps below 64 m.
            assert!(v[..3].iter().all(|c| c.abs() < 64.0), "{line}");
            assert!(v[3] >= 0.0 && v[3] <= 2047.0 && v[3].fract() == 0.0);
            seen.insert((v[0] * 20.0).floor() as i64);
        }
        assert!(seen.len() > 10);
        let seg: Vec<i32> = labels.iter().map(|&l| l as i32 - 1).collect();
        count(&mut counted, &seg, s.split);
    }
    check_counts(&classes, &counted);
    // The folder's .txt files are exactly the scenes.
    let txts: BTreeSet<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .filter(|n| n.ends_with(".txt"))
        .collect();
    assert_eq!(
        txts,
        m.scenes.iter().map(|s| format!("{}.txt", s.name)).collect()
    );
}

#[test]
fn same_request_gives_identical_files_and_bad_input_leaves_nothing() {
    let d = tempfile::tempdir().unwrap();
    let mut req = request(Layout::Pointcept, 2);
    req.scene = SceneKind::Plant;
    req.subsample_voxel = Some(0.1);
    make(&req, &d.path().join("a"));
    make(&req, &d.path().join("b"));
    let (a, b) = (tree(&d.path().join("a")), tree(&d.path().join("b")));
    assert_eq!(a.keys().collect::<Vec<_>>(), b.keys().collect::<Vec<_>>());
    for (k, v) in &a {
        assert!(v == &b[k], "{k} differs");
    }
    // A non-empty output folder is refused and left alone.
    let e = dataset::make(&req, &d.path().join("a"), &mut survey::Quiet::default()).unwrap_err();
    assert!(e.to_string().contains("not empty"), "{e}");
    assert_eq!(tree(&d.path().join("a")).len(), a.len());
    // Bad scanner, bad resolution, a missing model: an error naming it, no folder left.
    for (bad, what) in [
        (
            Request {
                scanner: Some("no-such-scanner".into()),
                ..req.clone()
            },
            "no-such-scanner",
        ),
        (
            Request {
                resolution: Some("1/3".into()),
                ..req.clone()
            },
            "1/3",
        ),
        (
            Request {
                inputs: Inputs::Files {
                    paths: vec!["missing.ifc".into()],
                    positions: 2,
                },
                ..req.clone()
            },
            "missing.ifc",
        ),
        (
            Request {
                level: 4,
                ..req.clone()
            },
            "level",
        ),
    ] {
        let out = d.path().join("bad");
        let e = dataset::make(&bad, &out, &mut survey::Quiet::default()).unwrap_err();
        assert!(e.to_string().contains(what), "{e}");
        assert!(!out.exists(), "{what}: {} was left", out.display());
    }
    // An empty folder given by the user stays, empty.
    let empty = d.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let bad = Request {
        scanner: Some("nope".into()),
        ..req.clone()
    };
    assert!(dataset::make(&bad, &empty, &mut survey::Quiet::default()).is_err());
    assert!(empty.exists() && std::fs::read_dir(&empty).unwrap().next().is_none());
    // S3DIS with plant scenes and one plant per split cannot give 2 rooms per area.
    let s3 = Request {
        layout: Layout::S3dis,
        inputs: Inputs::Generated {
            count: 3,
            size: "small".into(),
            seed: 1,
            positions: None,
            variety: plantgen::Variety::Low,
        },
        ..req.clone()
    };
    let e = dataset::make(&s3, &d.path().join("s3"), &mut survey::Quiet::default()).unwrap_err();
    assert!(e.to_string().contains("at least 2 scenes per area"), "{e}");
    // Nor can scan scenes of plants with one position each.
    let one = Request {
        scene: SceneKind::Scan,
        inputs: Inputs::Generated {
            count: 3,
            size: "small".into(),
            seed: 1,
            positions: Some(1),
            variety: plantgen::Variety::Low,
        },
        ..s3
    };
    let e = dataset::make(&one, &d.path().join("s3"), &mut survey::Quiet::default()).unwrap_err();
    assert!(e.to_string().contains("at least 2 scenes per area"), "{e}");
    assert!(!d.path().join("s3").exists());
}

#[test]
fn user_models_without_a_survey_get_automatic_positions() {
    let d = tempfile::tempdir().unwrap();
    let p = plantgen::generate(&plantgen::PlantParams::for_size(plantgen::Size::Small, 2));
    let model = d.path().join("my plant.ifc");
    std::fs::write(&model, &p.ifc).unwrap();
    let req = files_request(vec![model.clone(), model], 2, [1.0, 0.0, 0.0]);
    let m = make(&req, &d.path().join("own"));
    let names: Vec<&str> = m.plants.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(names, ["my-plant", "my-plant-2"]);
    assert!(m.plants.iter().all(|p| p.scans == 2 && p.model.is_none()));
    assert!(
        matches!(&m.plants[0].source, dataset::PlantSource::File { survey, .. } if survey == "automatic")
    );
    assert_eq!(m.scenes.len(), 4);
    // Both stand outside the equipment and see the plant.
    assert!(
        m.scenes.iter().all(|s| s.points > 10_000),
        "{:?}",
        m.scenes.iter().map(|s| s.points).collect::<Vec<_>>()
    );
}

#[test]
fn tasks_and_merge_equal_a_whole_run_and_resume_redoes_only_damaged_plants() {
    let d = tempfile::tempdir().unwrap();
    let req = request(Layout::Semantic3d, 3);
    let whole = d.path().join("whole");
    make(&req, &whole);
    let parted = d.path().join("parted");
    let q = &mut survey::Quiet::default();
    for index in [1, 0] {
        let share = dataset::Share {
            task: Some(survey::TaskShare { index, count: 2 }),
            resume: false,
        };
        assert!(dataset::make_shared(&req, &parted, share, q)
            .unwrap()
            .is_none());
        if index == 1 {
            // Before task 0: the merge names the plants that are missing.
            let e = dataset::merge(&parted, q).unwrap_err().to_string();
            assert!(
                e.contains("2 of 3 plants") && e.contains("plant_000") && e.contains("plant_002"),
                "{e}"
            );
        }
    }
    dataset::merge(&parted, q).unwrap();
    assert_eq!(tree(&whole), tree(&parted));
    // Damage one scene file: --resume makes that plant again, the rest is reused.
    let m = DatasetManifest::read(&whole.join("dataset.json")).unwrap();
    let victim = &m.scenes[0];
    std::fs::write(parted.join(&victim.files[0].path), b"damaged").unwrap();
    let e = dataset::merge(&parted, q).unwrap_err().to_string();
    assert!(
        e.contains(&victim.files[0].path) && e.contains("truncated"),
        "{e}"
    );
    let share = dataset::Share {
        task: None,
        resume: true,
    };
    dataset::make_shared(&req, &parted, share, q)
        .unwrap()
        .unwrap();
    assert_eq!(tree(&whole), tree(&parted));
    // Another request is refused in that folder.
    let other = Request { level: 1, ..req };
    let e = dataset::make_shared(&other, &parted, share, q)
        .unwrap_err()
        .to_string();
    assert!(e.contains("another data set"), "{e}");
}

#[test]
fn the_diversity_measure_is_one_for_a_copied_plant_and_reported_for_generated_ones() {
    // The same model as the training and the test plant: nearest-point label transfer copies
    // every label (the scans of one survey of one model are identical).
    let d = tempfile::tempdir().unwrap();
    let p = plantgen::generate(&plantgen::PlantParams::for_size(plantgen::Size::Small, 2));
    let model = d.path().join("copy.ifc");
    std::fs::write(&model, &p.ifc).unwrap();
    let req = files_request(vec![model.clone(), model], 2, [0.5, 0.0, 0.5]);
    let m = make(&req, &d.path().join("copy"));
    let splits: BTreeSet<Split> = m.plants.iter().map(|p| p.split).collect();
    assert_eq!(splits, BTreeSet::from([Split::Train, Split::Test]));
    let div = m.diversity.as_ref().expect("a train and a test plant");
    assert!(div.test_points > 1000 && div.train_points > 1000, "{div:?}");
    assert!(div.nearest_transfer_l2_miou > 0.97, "{div:?}");
    // Generated plants of other seeds: measured, below a copy's, and the same for the same
    // request.
    let m = make(&request(Layout::Pointcept, 3), &d.path().join("gen"));
    let div = m.diversity.as_ref().unwrap();
    assert!(
        div.nearest_transfer_l2_miou > 0.0 && div.nearest_transfer_l2_miou < 1.0,
        "{div:?}"
    );
    assert!(m.describe().contains("label transfer"), "{}", m.describe());
}
