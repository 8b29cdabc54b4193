"""Data sets read the way their loaders read them (shared/design/ml-layouts.md): Pointcept's
DefaultDataset, Pointcept's S3DIS preprocessing, Open3D-ML / RandLA-Net for Semantic3D; the
block loader; determinism against the CLI; bad input."""

import glob
import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import bim2scan
from bim2scan.data import BlockDataset

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(os.environ.get("BIM2SCAN_BIN", ROOT / "target" / "release" / "bim2scan"))
SMALL = dict(plants=3, size="small", seed=4, resolution="1/32")
VALID_ASSETS = ["coord", "color", "normal", "strength", "segment", "instance", "pose"]


@pytest.fixture(scope="module")
def datasets(tmp_path_factory):
    d = tmp_path_factory.mktemp("ds")
    out = {}
    for layout in ["pointcept", "s3dis", "semantic3d"]:
        out[layout] = d / layout
        m = bim2scan.make_dataset(str(out[layout]), layout=layout, **SMALL)
        assert m["request"]["layout"] == layout
    return out


def classes_of(root):
    return json.loads((root / "classes.json").read_text())


def manifest_of(root):
    return json.loads((root / "dataset.json").read_text())


def test_no_plant_in_two_splits_and_every_split_has_scenes(datasets):
    for root in datasets.values():
        m = manifest_of(root)
        split_of = {}
        for s in m["scenes"]:
            assert split_of.setdefault(s["plant"], s["split"]) == s["split"]
        assert sorted(set(split_of.values())) == ["test", "train", "val"]
        assert {p["name"]: p["split"] for p in m["plants"]} == split_of
        assert m["generator"]["name"] == "bim2scan" and len(m["generator"]["commit"]) >= 7


def pointcept_get_data_list(root, split):
    """DefaultDataset.get_data_list: a JSON split file, or glob(<root>/<split>/*)."""
    p = os.path.join(root, split)
    if os.path.isfile(p):
        with open(p) as f:
            return [os.path.join(root, x) for x in json.load(f)]
    return sorted(glob.glob(os.path.join(p, "*")))


def pointcept_get_data(path):
    """DefaultDataset.get_data: every *.npy in VALID_ASSETS, np.load defaults, the casts."""
    data = {}
    for asset in os.listdir(path):  # fails on a stray file in a split folder
        if not asset.endswith(".npy") or asset[:-4] not in VALID_ASSETS:
            continue
        data[asset[:-4]] = np.load(os.path.join(path, asset))
    data["coord"] = data["coord"].astype(np.float32)
    data["color"] = data["color"].astype(np.float32)
    data["segment"] = data["segment"].reshape([-1]).astype(np.int32)
    data["instance"] = data["instance"].reshape([-1]).astype(np.int32)
    return data


def test_pointcept_default_dataset_loads_every_scene(datasets):
    root = datasets["pointcept"]
    classes = classes_of(root)
    k = len(classes["names"])
    counts = np.zeros((k, 3), dtype=np.int64)
    for si, split in enumerate(["train", "val", "test"]):
        scenes = pointcept_get_data_list(str(root), split)
        # The JSON split file names the same scenes (Pointcept reads <root>/<split> as a file too).
        via_file = pointcept_get_data_list(str(root), f"splits/{split}.json")
        assert sorted(via_file) == scenes and scenes
        for sc in scenes:
            raw = {n: np.load(os.path.join(sc, n + ".npy")) for n in ["coord", "color", "strength", "segment", "instance"]}
            n = len(raw["coord"])
            assert raw["coord"].dtype == np.float32 and raw["coord"].shape == (n, 3)
            assert raw["color"].dtype == np.uint8 and raw["color"].shape == (n, 3)
            assert raw["strength"].dtype == np.float32 and raw["strength"].shape == (n, 1)
            assert raw["segment"].shape == (n, 1) and raw["instance"].shape == (n, 1)
            d = pointcept_get_data(sc)
            assert d["segment"].min() >= -1 and d["segment"].max() < k
            # Colour is the intensity as grey, never a class colour.
            assert (raw["color"][:, 0] == raw["color"][:, 1]).all()
            np.testing.assert_array_equal(raw["color"][:, 0], np.round(raw["strength"][:, 0] * 255).astype(np.uint8))
            counts[:, si] += np.bincount(d["segment"][d["segment"] >= 0], minlength=k)
            for lv in (1, 2, 3):
                s = np.load(os.path.join(sc, f"segment_l{lv}.npy")).reshape(-1)
                assert s.max() < len(classes["levels"][lv - 1]["classes"])
            np.testing.assert_array_equal(np.load(os.path.join(sc, "segment_l2.npy")).reshape(-1), d["segment"])
    want = np.array([[c["points"]["train"], c["points"]["val"], c["points"]["test"]] for c in classes["classes"]])
    np.testing.assert_array_equal(counts, want)
    assert [c["index"] for c in classes["classes"]] == list(range(k))


def test_s3dis_tree_loads_as_pointcept_preprocessing_reads_it(datasets):
    root = datasets["s3dis"]
    classes = classes_of(root)
    names = {c["s3dis_name"] for c in classes["classes"]}
    for area in ["Area_1", "Area_2", "Area_3"]:
        rows = np.loadtxt(root / area / f"{area}_alignmentAngle.txt", dtype=str)
        assert rows.ndim == 2 and len(rows) >= 2  # one row would load 1-D and break the loop
        for room, angle in rows:
            int(angle)
            files = sorted(glob.glob(str(root / area / room / "Annotations" / "*.txt")))
            assert files
            room_points = np.loadtxt(root / area / room / f"{room}.txt")
            n = 0
            for f in files:
                obj = np.loadtxt(f)
                assert obj.ndim == 2 and obj.shape[1] == 6  # Open3D-ML and PointNet need exactly 6
                xyz, rgb = obj[:, :3], obj[:, 3:6]
                assert ((rgb >= 0) & (rgb <= 255)).all()
                cls = os.path.basename(f).split("_")[0]
                assert cls in names and "_" not in cls
                n += len(xyz)
            assert 0 < n <= len(room_points)
            assert room_points.shape[1] == 6


def test_semantic3d_folder_loads_as_open3d_ml_and_randla_net_read_it(datasets):
    root = datasets["semantic3d"]
    k = len(classes_of(root)["names"])
    m = manifest_of(root)
    txts = sorted(glob.glob(str(root / "*.txt")))
    assert [os.path.basename(t)[:-4] for t in txts] == sorted(s["name"] for s in m["scenes"])
    train = [t for t in txts if os.path.exists(t.replace(".txt", ".labels"))]
    test = [t for t in txts if t not in train]
    split = {s["name"]: s["split"] for s in m["scenes"]}
    assert all(split[os.path.basename(t)[:-4]] == "test" for t in test) and test
    assert all(split[os.path.basename(t)[:-4]] != "test" for t in train) and train
    for t in txts:
        pc = np.loadtxt(t, dtype=np.float32)
        assert pc.shape[1] == 7
        half = np.loadtxt(t, dtype=np.float16)  # RandLA-Net parses the whole file as float16
        assert np.isfinite(half).all()
        np.testing.assert_allclose(half[:, :3], pc[:, :3], atol=0.04)
        np.testing.assert_array_equal(half[:, 3], pc[:, 3])  # intensity exact in float16
        np.testing.assert_array_equal(half[:, 4:7].astype(np.uint8), pc[:, 4:7].astype(np.uint8))
        name = os.path.basename(t)[:-4]
        lab_path = t.replace(".txt", ".labels") if t in train else str(root / "test-labels" / f"{name}.labels")
        lab = np.loadtxt(lab_path, dtype=np.int32)
        assert len(lab) == len(pc) and lab.min() >= 0 and lab.max() <= k
        # The offset in dataset.json brings the points back to world coordinates.
        s = next(s for s in m["scenes"] if s["name"] == name)
        assert s["points"] == len(pc) and len(s["offset"]) == 3


@pytest.mark.parametrize("layout", ["pointcept", "s3dis", "semantic3d"])
def test_block_dataset_shapes_labels_and_determinism(datasets, layout):
    root = datasets[layout]
    ds = BlockDataset(str(root), "train", level=2, block=2.0, stride=1.0, num_points=512, features=("xyz", "intensity", "color"), seed=3)
    k = len(classes_of(root)["levels"][1]["classes"])
    assert len(ds) > 10 and ds.num_classes == k
    pts, lab, inst = ds[0]
    assert pts.shape == (512, 7) and pts.dtype == np.float32
    assert lab.shape == (512,) and lab.dtype == np.int64 and inst.shape == (512,)
    assert (np.abs(pts[:, :2]) <= 1.0 + 1e-6).all()  # x, y centred on a 2 m block
    assert ((pts[:, 3] >= 0) & (pts[:, 3] <= 1)).all()
    again = BlockDataset(str(root), "train", level=2, num_points=512, features=("xyz", "intensity", "color"), seed=3)
    for i in [0, len(ds) // 2, len(ds) - 1]:
        for a, b in zip(ds[i], again[i]):
            np.testing.assert_array_equal(a, b)
    other = BlockDataset(str(root), "train", level=2, num_points=512, features=("xyz", "intensity", "color"), seed=4)
    assert not np.array_equal(ds[len(ds) // 2][0], other[len(ds) // 2][0])
    # A DataLoader-style loop without torch: shuffled indices, batches stacked.
    rng = np.random.default_rng(0)
    seen = np.zeros(k, dtype=np.int64)
    order = rng.permutation(len(ds))
    for start in range(0, min(len(order), 64), 16):
        batch = [ds[int(i)] for i in order[start : start + 16]]
        x = np.stack([b[0] for b in batch])
        y = np.stack([b[1] for b in batch])
        assert x.shape == (len(batch), 512, 7) and y.shape == (len(batch), 512)
        assert y.min() >= -1 and y.max() < k
        seen += np.bincount(y[y >= 0].ravel(), minlength=k)
    assert (seen > 0).sum() >= 3
    # Level 1 derives from level 2 through the parents, in every layout.
    l1 = BlockDataset(str(root), "train", level=1, num_points=512, seed=3)
    parent = np.array([c["parent_index"] for c in classes_of(root)["levels"][1]["classes"]])
    _, lab1, _ = l1[0]
    np.testing.assert_array_equal(lab1[lab >= 0], parent[lab[lab >= 0]])


def test_block_sampling_fills_small_blocks_with_replacement(datasets):
    ds = BlockDataset(str(datasets["pointcept"]), "val", num_points=100_000, min_points=1)
    sizes = [len(b.index) for b in ds.blocks]
    i = int(np.argmin(sizes))
    pts, _, _ = ds[i]
    assert pts.shape == (100_000, 4)
    assert len(np.unique(pts, axis=0)) <= sizes[i]


@pytest.mark.skipif(not BIN.exists(), reason="needs the bim2scan binary (cargo build --release)")
def test_the_cli_writes_the_same_files_as_python(datasets, tmp_path):
    out = tmp_path / "cli"
    subprocess.run(
        [str(BIN), "dataset", "--layout", "semantic3d", "--out", str(out), "--plants", "3", "--size", "small",
         "--seed", "4", "--resolution", "1/32"],
        check=True, capture_output=True,
    )
    ours = datasets["semantic3d"]
    files = sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.is_file())
    assert files == sorted(str(p.relative_to(ours)) for p in ours.rglob("*") if p.is_file())
    for f in files:
        assert (out / f).read_bytes() == (ours / f).read_bytes(), f


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(models=["no/such/model.ifc"]), "no/such/model.ifc"),
        (dict(scanner="no-such-scanner"), "no-such-scanner"),
        (dict(layout="kitti"), "layout must be pointcept, s3dis or semantic3d"),
        (dict(split=(0.5, -1.0, 0.5)), "split"),
        (dict(level=7), "level"),
    ],
)
def test_bad_input_raises_and_leaves_nothing(tmp_path, kwargs, message):
    out = tmp_path / "bad"
    args = dict(SMALL, **kwargs)
    with pytest.raises(bim2scan.Bim2ScanError, match=message.replace("(", r"\(")):
        bim2scan.make_dataset(str(out), **args)
    assert not out.exists()


def test_block_dataset_refuses_what_it_cannot_give(datasets, tmp_path):
    with pytest.raises(bim2scan.Bim2ScanError, match="level 3 cannot be derived"):
        BlockDataset(str(datasets["semantic3d"]), "train", level=3)
    with pytest.raises(bim2scan.Bim2ScanError, match="dataset.json"):
        BlockDataset(str(tmp_path), "train")
    with pytest.raises(bim2scan.Bim2ScanError, match="unknown features"):
        BlockDataset(str(datasets["pointcept"]), "train", features=("xyz", "label"))
