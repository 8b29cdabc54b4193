"""Tests of the Python package against independent readers (laspy) and the CLI."""

import _thread
import json
import os
import subprocess
import threading
import time
from pathlib import Path

import laspy
import numpy as np
import pytest

import bim2scan

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(os.environ.get("BIM2SCAN_BIN", ROOT / "target" / "release" / "bim2scan"))


@pytest.fixture(scope="module")
def plant(tmp_path_factory):
    d = tmp_path_factory.mktemp("plant")
    ifc, survey = bim2scan.generate_plant("small", seed=2, out=str(d / "plant.ifc"))
    return Path(ifc), Path(survey)


def test_generate_plant_writes_the_model_and_its_survey(plant):
    ifc, survey = plant
    assert ifc.read_text().startswith("ISO-10303-21;")
    assert "[[position]]" in survey.read_text()


@pytest.mark.skipif(not BIN.exists(), reason="needs the bim2scan binary (cargo build --release)")
def test_python_scan_equals_the_cli_point_for_point(plant, tmp_path):
    ifc, _ = plant
    pos = "1.0,2.0,1.6,30"
    cli = tmp_path / "cli"
    subprocess.run(
        [str(BIN), "scan", "--model", str(ifc), "-p", pos, "--resolution", "1/32", "--seed", "5",
         "--format", "las", "--out", str(cli)],
        check=True, capture_output=True,
    )
    (s,) = bim2scan.scan([str(ifc)], [pos], resolution="1/32", seed=5, out=str(tmp_path / "py"))
    las = laspy.read(cli / "scan_000.las")
    assert len(s) == len(las.points) > 1000
    np.testing.assert_array_equal(s.xyz, np.column_stack([las.x, las.y, las.z]))
    np.testing.assert_array_equal(s.intensity, las.intensity)
    np.testing.assert_array_equal(s.gps_time, las.gps_time)
    np.testing.assert_array_equal(s.return_number, las.return_number)
    np.testing.assert_array_equal(s.scan_id, las.point_source_id)
    for f in ["class_l1", "class_l2", "class_l3", "instance", "line", "sample"]:
        np.testing.assert_array_equal(getattr(s, f), np.asarray(las[f]), err_msg=f)
    np.testing.assert_allclose(s.range, np.asarray(las["range"]), atol=1e-6)
    # The Python run wrote the same bytes as the CLI.
    assert (tmp_path / "py" / "scan_000.las").read_bytes() == (cli / "scan_000.las").read_bytes()
    # Pose: the position, turned by the heading.
    np.testing.assert_allclose(s.pose[:3, 3], [1.0, 2.0, 1.6])
    np.testing.assert_allclose(s.pose[0, :2], [np.cos(np.radians(30)), -np.sin(np.radians(30))])


@pytest.mark.skipif(not BIN.exists(), reason="needs the bim2scan binary (cargo build --release)")
def test_unset_options_are_the_cli_defaults_for_any_scanner(plant, tmp_path):
    # A scanner whose resolutions are not FARO's (a Leica P50 file with a coarse default):
    # the Python call without a resolution scans at the scanner's own default, as the CLI
    # does, instead of a Python-side "1/20" the scanner does not have.
    ifc, _ = plant
    spec = (ROOT / "crates/scanner/presets/leica-p50.toml").read_text()
    spec = spec.replace('name = "leica-p50"', 'name = "coarse-p50"', 1)
    spec = spec.replace('default_resolution = "6.3mm"', 'default_resolution = "100mm"', 1)
    spec = spec.replace("resolutions = [", 'resolutions = [\n  { name = "100mm", points_per_360 = 628 },', 1)
    scanner = tmp_path / "coarse-p50.toml"
    scanner.write_text(spec)
    pos = "1.0,2.0,1.6"
    cli = tmp_path / "cli"
    subprocess.run([str(BIN), "scan", "--model", str(ifc), "-p", pos, "--scanner", str(scanner),
                    "--format", "las", "--out", str(cli)], check=True, capture_output=True)
    (s,) = bim2scan.scan([str(ifc)], [pos], scanner=str(scanner), out=str(tmp_path / "py"))
    assert len(s) > 1000
    assert (tmp_path / "py" / "scan_000.las").read_bytes() == (cli / "scan_000.las").read_bytes()


def test_scan_arrays_labels_and_read_back(plant, tmp_path):
    ifc, _ = plant
    scans = bim2scan.scan([str(ifc)], [(0.0, 0.0, 1.6), "3,1,1.6"], resolution="1/32", seed=1,
                          realism="none", out=str(tmp_path))
    assert len(scans) == 2
    s = scans[0]
    assert s.xyz.dtype == np.float64 and s.xyz.shape == (len(s), 3)
    assert s.class_l2.dtype == np.uint16 and s.instance.dtype == np.uint32
    ids = {c["id"] for c in s.labels["classes"] if c["level"] == 2}
    assert set(np.unique(s.class_l2)) <= ids | {0}
    inst = {i["id"] for i in s.labels["instances"]}
    assert set(np.unique(s.instance)) <= inst | {0}
    r = bim2scan.read(str(tmp_path / "scan_001.las"))
    np.testing.assert_array_equal(r.xyz, scans[1].xyz)
    np.testing.assert_array_equal(r.class_l3, scans[1].class_l3)
    assert r.labels == scans[1].labels


def test_run_survey_from_a_dict_and_evaluate(plant, tmp_path):
    ifc, _ = plant
    survey = {
        "seed": 4,
        "scanner": {"preset": "faro-focus-s150", "resolution": "1/32"},
        "model": [{"path": str(ifc)}],
        "position": [{"name": "A", "xyz": [0.5, 0.5, 1.6]}],
    }
    (s,) = bim2scan.run_survey(survey, out=str(tmp_path / "scans"))
    assert len(s) > 1000
    m = bim2scan.evaluate([str(tmp_path / "scans" / "scan_000.las")], model=str(ifc),
                          out=str(tmp_path / "report"))
    assert m["clouds"][0]["points"] == len(s)
    assert m["clouds"][0]["distance_to_model"]["median"] < 0.01
    assert (tmp_path / "report" / "report.html").exists()


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(models=["/no/such/model.ifc"], positions=[(0, 0, 1)]), "model.ifc"),
        (dict(positions=[(0, 0)]), "3 or 4 numbers"),
        (dict(positions=["a,b,c"]), "a,b,c"),
        (dict(positions=[(0, 0, 1)], scanner="no-such-scanner"), "no-such-scanner"),
        (dict(positions=[(0, 0, 1)], realism="extreme"), "extreme"),
    ],
)
def test_bad_input_raises_bim2scan_error_and_writes_nothing(plant, tmp_path, kwargs, message):
    ifc, _ = plant
    kwargs.setdefault("models", [str(ifc)])
    out = tmp_path / "out"
    with pytest.raises(bim2scan.Bim2ScanError, match=message.replace(".", r"\.")):
        bim2scan.scan(resolution="1/32", out=str(out), **kwargs)
    assert not out.exists() or not any(out.glob("*.las"))


def test_read_rejects_what_it_cannot_read(tmp_path):
    with pytest.raises(bim2scan.Bim2ScanError, match="no such file"):
        bim2scan.read(str(tmp_path / "missing.las"))
    with pytest.raises(bim2scan.Bim2ScanError, match="LAS, LAZ, PLY and E57"):
        bim2scan.read(str(tmp_path / "cloud.xyz"))


def test_ctrl_c_interrupts_a_scan(plant, tmp_path):
    ifc, _ = plant
    threading.Timer(1.0, _thread.interrupt_main).start()
    t0 = time.time()
    with pytest.raises(KeyboardInterrupt):
        bim2scan.scan([str(ifc)], [(0, 0, 1.6)] * 20, resolution="1/4", out=str(tmp_path))
    assert time.time() - t0 < 30
    manifest = json.loads((tmp_path / "manifest.json").read_text()) if (tmp_path / "manifest.json").exists() else None
    assert manifest is None or manifest["complete"] is False


@pytest.mark.skipif(not BIN.exists(), reason="needs the bim2scan binary (cargo build --release)")
@pytest.mark.parametrize("other", ["ply", "e57"])
def test_read_gives_the_same_fields_as_from_las(plant, tmp_path, other):
    ifc, _ = plant
    for fmt in ["las", other]:
        subprocess.run(
            [str(BIN), "scan", "--model", str(ifc), "-p", "0,0,1.6", "--resolution", "1/32",
             "--seed", "2", "--format", fmt, "--out", str(tmp_path / fmt)],
            check=True, capture_output=True,
        )
    a = bim2scan.read(str(tmp_path / "las" / "scan_000.las"))
    b = bim2scan.read(str(tmp_path / other / f"scan_000.{other}"))
    assert len(a) == len(b) > 1000
    np.testing.assert_allclose(a.xyz, b.xyz, atol=1e-4)  # LAS stores 0.1 mm steps
    fields = ["intensity", "class_l1", "class_l2", "class_l3", "instance", "line", "sample", "scan_id", "gps_time"]
    if other == "ply":
        fields.append("return_number")  # E57 has no return number
    for f in fields:
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f), err_msg=f)
    np.testing.assert_allclose(a.range, b.range, atol=1e-4)


@pytest.mark.skipif(not BIN.exists(), reason="needs the bim2scan binary (cargo build --release)")
def test_calibrate_gives_the_cli_estimates_as_a_dict(plant, tmp_path):
    ifc, _ = plant
    subprocess.run([str(BIN), "scan", "--model", str(ifc), "-p", "0,0,1.6", "--resolution", "1/32",
                    "--hfov", "60", "--format", "e57", "--out", str(tmp_path / "s")],
                   check=True, capture_output=True)
    e57 = tmp_path / "s" / "scan_000.e57"
    subprocess.run([str(BIN), "calibrate", str(e57), "--out", str(tmp_path / "c.toml"),
                    "--report", str(tmp_path / "rep")], check=True, capture_output=True)
    cli = json.loads((tmp_path / "rep" / "calibration.json").read_text())
    got = bim2scan.calibrate([str(e57)])
    steps = got["scans"][0]["steps"]
    # FARO 1/32: 1280 pulses per turn, 0.28125° both ways.
    assert abs(steps["horizontal_step_deg"]["value"] - 0.28125) < 1e-3
    assert abs(steps["vertical_step_deg"]["value"] - 0.28125) < 1e-3
    assert got["scans"] == cli["scans"]
    assert "points_per_360 = 1280" in got["scanner_toml"]
    subprocess.run([str(BIN), "scan", "--model", str(ifc), "-p", "0,0,1.6", "--resolution", "1/32",
                    "--hfov", "60", "--out", str(tmp_path / "l")], check=True, capture_output=True)
    las = str(tmp_path / "l" / "scan_000.las")
    with pytest.raises(bim2scan.Bim2ScanError, match="records no scan position"):
        bim2scan.calibrate([las])
    same = bim2scan.fingerprint(str(e57), str(e57))
    assert same["rows"] and all(r["ratio"] == 1.0 for r in same["rows"])
    with_position = bim2scan.calibrate([las], position=(0.0, 0.0, 1.6))
    assert abs(with_position["scans"][0]["steps"]["vertical_step_deg"]["value"] - 0.28125) < 1e-3
