"""bim2scan.features against a numpy/scipy reference implementation of the same formulas, and
the learnability benchmark end to end on a tiny data set (two small plants)."""

import json

import numpy as np
import pytest
from scipy.spatial import cKDTree

import bim2scan
from bim2scan import benchmark


def reference(xyz, r):
    """The eigenvalue features (bim2scan.features' docstring) with scipy's k-d tree and numpy's
    eigh, in float64."""
    tree = cKDTree(xyz)
    out = {k: np.zeros(len(xyz)) for k in (
        "linearity", "planarity", "scattering", "omnivariance", "anisotropy",
        "eigenentropy", "change_of_curvature", "verticality", "normal_z", "density")}
    for i, nb in enumerate(tree.query_ball_point(xyz, r)):
        p = xyz[nb]
        out["density"][i] = len(p) / (4.0 / 3.0 * np.pi * r ** 3)
        if len(p) < 3:
            continue
        d = p - p.mean(axis=0)
        w, v = np.linalg.eigh(d.T @ d / len(p))
        e3, e2, e1 = np.clip(w / w.sum(), 0, None)
        nz = abs(v[2, 0])
        out["linearity"][i] = (e1 - e2) / e1
        out["planarity"][i] = (e2 - e3) / e1
        out["scattering"][i] = e3 / e1
        out["omnivariance"][i] = np.cbrt(e1 * e2 * e3)
        out["anisotropy"][i] = (e1 - e3) / e1
        out["eigenentropy"][i] = -sum(e * np.log(e) for e in (e1, e2, e3) if e > 0)
        out["change_of_curvature"][i] = e3 / (e1 + e2 + e3)
        out["verticality"][i] = 1 - nz
        out["normal_z"][i] = nz
    return out


def test_features_match_a_numpy_scipy_reference():
    rng = np.random.RandomState(3)
    xyz = rng.uniform(0, 1, (3000, 3)) * [4.0, 3.0, 1.0] + [100.0, -50.0, 2.0]
    r = 0.25
    f = bim2scan.features(xyz, radii=[r], pyramid=0.0)
    ref = reference(xyz, r)
    for name, want in ref.items():
        got = f[f"{name}_r{r}"]
        assert got.dtype == np.float32 and got.shape == (3000,)
        if name == "density":
            np.testing.assert_allclose(got, want, rtol=1e-6)
        elif name == "omnivariance":
            # A cube root: three neighbours are coplanar, e3 is rounding (±1e-17) and its cube
            # root ±1e-6 on either side.
            np.testing.assert_allclose(got, want, atol=3e-6, err_msg=name)
        else:
            np.testing.assert_allclose(got, want, atol=1e-6, err_msg=name)
    # Height above the lowest point of the 2 m ground cell.
    cells = np.floor(xyz[:, :2] / 2.0).astype(int)
    low = {}
    for c, z in zip(map(tuple, cells), xyz[:, 2]):
        low[c] = min(low.get(c, np.inf), z)
    want = xyz[:, 2] - np.array([low[tuple(c)] for c in cells])
    np.testing.assert_allclose(f["height"], want, atol=1e-5)


def test_features_take_optional_channels_and_refuse_bad_input():
    xyz = np.random.RandomState(0).uniform(0, 1, (200, 3))
    f = bim2scan.features(xyz, radii=(0.3,), intensity=np.arange(200, dtype=np.float32))
    assert set(f) >= {"planarity_r0.3", "height", "intensity"} and f["intensity"][7] == 7
    with pytest.raises(bim2scan.Bim2ScanError, match="radii"):
        bim2scan.features(xyz, radii=[0.0])
    with pytest.raises(bim2scan.Bim2ScanError, match="N × 3"):
        bim2scan.features(np.zeros((5, 2)))


TINY = ["--plants", "2", "--resolution", "1/32", "--voxel", "0.1", "--trees", "8",
        "--per-class", "400", "--radii", "0.2,0.5"]


def test_benchmark_runs_end_to_end_and_repeats_itself(tmp_path):
    a = benchmark.main(TINY + ["--out", str(tmp_path / "a")])
    run = a["runs"][0]
    assert (run["train"], run["test"]) == ("scanner", "scanner")
    for level in ("l1", "l2"):
        s = run[level]
        assert 0 <= s["mean_iou"] <= 1 and 0 <= s["overall_accuracy"] <= 1
        present = [c for c in s["per_class"].values() if c["points"] > 0]
        assert len(present) >= 3
        assert all(0 <= c["iou"] <= 1 for c in s["per_class"].values())
    # Learnable: far better than chance on the held-out plant.
    assert run["l1"]["overall_accuracy"] > 0.6
    # The baselines beside it, scored the same way: the majority class is one class right
    # and every other wrong; nearest-point transfer is a real labelling of every point.
    base = run["baselines"]
    majority = base["majority"]
    right = [c for c in majority["per_class"].values() if c["iou"] > 0]
    assert len(right) == 1 and majority["points"] == run["l2"]["points"]
    assert 0 < base["nearest_training_point"]["mean_iou"] <= 1
    assert (tmp_path / "a" / run["confusion_png"]).stat().st_size > 1000
    benchmark.main(TINY + ["--out", str(tmp_path / "b")])
    same = [json.loads((tmp_path / x / "results.json").read_text()) for x in ("a", "b")]
    assert same[0] == same[1]


def test_a_saved_model_predicts_every_point_of_another_cloud_in_order(tmp_path):
    model = tmp_path / "model.pkl"
    benchmark.main(TINY + ["--out", str(tmp_path / "b"), "--save-model", str(model), "--no-intensity"])
    ifc, _ = bim2scan.generate_plant("small", seed=7, out=str(tmp_path / "other.ifc"))
    (s,) = bim2scan.scan([ifc], [(2.0, 1.0, 1.6)], resolution="1/32", seed=3, out=str(tmp_path / "s"))
    cloud = tmp_path / "s" / "scan_000.las"
    pred = benchmark.main(["predict", "--model", str(model), str(cloud), "--out", str(tmp_path / "p.npy")])
    saved = np.load(tmp_path / "p.npy")
    assert saved.shape == (len(s), 2) and saved.dtype == np.int64
    np.testing.assert_array_equal(saved, pred)
    again = benchmark.main(["predict", "--model", str(model), str(cloud), "--out", str(tmp_path / "q.npy")])
    np.testing.assert_array_equal(again, saved)
    # Ids are the taxonomy's, L1 the parent of L2; better than chance on an unseen plant.
    classes = {(c["level"], c["id"]): c for c in s.labels["classes"]}
    for l1, l2 in set(map(tuple, saved.tolist())):
        assert classes[(2, l2)]["parent"] == l1 and (1, l1) in classes
    assert np.mean(saved[:, 0] == s.class_l1) > 0.5
    with pytest.raises(SystemExit, match="not a model"):
        (tmp_path / "bad.pkl").write_bytes(b"\x80\x04N.")
        benchmark.main(["predict", "--model", str(tmp_path / "bad.pkl"), str(cloud), "--out", str(tmp_path / "r.npy")])
    assert not (tmp_path / "r.npy").exists()
