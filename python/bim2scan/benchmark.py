"""Learnability benchmark: are bim2scan's labels learnable, and what does realism change?

    python -m bim2scan.benchmark --plants 3 --size small --seed 0 --resolution 1/32 --out bench/
    python -m bim2scan.benchmark --matrix --out bench/          # train × test realism, 3 × 3

Generates plants by seed (``seed``, ``seed + 1``, …), scans each from its survey's positions,
subsamples each plant's scans to ``--voxel`` (first point per voxel), computes per-point
features in Rust (``bim2scan.features``: eigenvalue features at ``--radii``, height above
the ground, intensity), trains a random forest (scikit-learn) on a class-balanced sample of
the training plants and predicts the held-out plants (the last third, at least one). Reports
per-class IoU, mean IoU and overall accuracy at L1 and L2 (L1 from the predicted L2 class's
parent when ``--level 2``), a confusion-matrix PNG per run and ``results.json``. The same
arguments give the same ``results.json`` (timings are printed, not stored).
"""

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from . import _native, features, generate_plant, scan

try:  # Python 3.11+
    import tomllib
except ImportError:  # pragma: no cover
    tomllib = None

REALISMS = ("none", "scanner", "full")
PIPING = ("pipe", "pipe_fitting", "valve")
STEEL = ("column", "beam", "member")


def parse_args(argv):
    p = argparse.ArgumentParser(prog="python -m bim2scan.benchmark", description=__doc__.split("\n")[0])
    p.add_argument("--plants", type=int, default=3, help="generated plants (≥ 2; the last third are held out)")
    p.add_argument("--size", default="small", help="plant size: small, medium, large")
    p.add_argument("--seed", type=int, default=0, help="seed of the first plant; also of the scans and the forest")
    p.add_argument("--resolution", default="1/32", help="FARO Focus S 150 resolution setting")
    p.add_argument("--level", type=int, choices=(1, 2), default=2, help="taxonomy level trained on")
    p.add_argument("--realism", choices=REALISMS, default="scanner", help="realism of a single run")
    p.add_argument("--matrix", action="store_true", help="train on each realism, test on each (3 × 3)")
    p.add_argument("--voxel", type=float, default=0.05, help="subsampling voxel (m) of each plant's scans")
    p.add_argument("--radii", default="0.1,0.25,0.5", help="feature radii (m), comma separated")
    p.add_argument("--trees", type=int, default=40, help="trees of the random forest")
    p.add_argument("--per-class", type=int, default=4000, help="training points per class (at most)")
    p.add_argument("--out", required=True, help="output folder (results.json, confusion PNGs)")
    a = p.parse_args(argv)
    if a.plants < 2:
        p.error("--plants must be at least 2 (one to train on, one to test)")
    if tomllib is None:
        p.error("needs Python 3.11 (tomllib) to read the generated surveys")
    a.radii = [float(r) for r in a.radii.split(",") if r.strip()]
    return a


def voxel_first(xyz, size):
    """Indices of the first point of each voxel, in point order."""
    keys = np.floor(xyz / size).astype(np.int64)
    _, first = np.unique(keys, axis=0, return_index=True)
    return np.sort(first)


def plant_cloud(ifc, survey, args, realism):
    """One plant's scans at ``realism``, merged and voxel-subsampled."""
    s = tomllib.loads(Path(survey).read_text())
    positions = [tuple(p["xyz"]) + (p.get("heading_deg", 0.0),) for p in s["position"]]
    scans = scan([ifc], positions, scanner="faro-focus-s150", resolution=args.resolution,
                 seed=args.seed, realism=realism)
    cat = lambda f: np.concatenate([getattr(x, f) for x in scans])  # noqa: E731
    xyz = cat("xyz")
    keep = voxel_first(xyz, args.voxel)
    return {
        "xyz": xyz[keep],
        "intensity": cat("intensity")[keep].astype(np.float32),
        "l1": cat("class_l1")[keep].astype(np.int64),
        "l2": cat("class_l2")[keep].astype(np.int64),
        "labels": scans[0].labels,
    }


def feature_matrix(cloud, radii):
    f = features(cloud["xyz"], radii=radii, intensity=cloud["intensity"])
    names = list(f.keys())
    return np.column_stack([f[n] for n in names]).astype(np.float32), names


def balanced(y, per_class, rng):
    """At most ``per_class`` indices of each class, drawn without replacement."""
    out = []
    for c in np.unique(y):
        idx = np.flatnonzero(y == c)
        if len(idx) > per_class:
            idx = np.sort(rng.choice(idx, per_class, replace=False))
        out.append(idx)
    return np.sort(np.concatenate(out))


def scores(y_true, y_pred, names):
    """Per-class IoU (classes present in the truth or the prediction), mean IoU over the
    classes of the truth, overall accuracy."""
    per_class = {}
    for c in sorted(set(np.unique(y_true)) | set(np.unique(y_pred))):
        tp = int(np.sum((y_true == c) & (y_pred == c)))
        fp = int(np.sum((y_true != c) & (y_pred == c)))
        fn = int(np.sum((y_true == c) & (y_pred != c)))
        per_class[names.get(int(c), f"class {c}")] = {
            "id": int(c),
            "iou": round(tp / (tp + fp + fn), 6),
            "points": int(np.sum(y_true == c)),
        }
    present = [v["iou"] for v in per_class.values() if v["points"] > 0]
    return {
        "per_class": per_class,
        "mean_iou": round(float(np.mean(present)), 6) if present else 0.0,
        "overall_accuracy": round(float(np.mean(y_true == y_pred)), 6),
        "points": int(len(y_true)),
    }


def confusion(y_true, y_pred, ids):
    index = {c: k for k, c in enumerate(ids)}
    m = [[0] * len(ids) for _ in ids]
    for t, p in zip(y_true.tolist(), y_pred.tolist()):
        if t in index and p in index:
            m[index[t]][index[p]] += 1
    return m


def class_tables(labels):
    names = {1: {}, 2: {}}
    parent = {}
    for c in labels["classes"]:
        if c["level"] in names:
            names[c["level"]][c["id"]] = c["name"]
        if c["level"] == 2 and c.get("parent") is not None:
            parent[c["id"]] = c["parent"]
    return names, parent


def run(args):
    from sklearn.ensemble import RandomForestClassifier

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    seeds = [args.seed + i for i in range(args.plants)]
    n_test = max(1, args.plants // 3)
    train_seeds, test_seeds = seeds[:-n_test], seeds[-n_test:]
    plants = {}
    for s in seeds:
        plants[s] = generate_plant(args.size, seed=s, out=str(out / "plants" / f"plant_{s}.ifc"),
                                   resolution=args.resolution)
    realisms = REALISMS if args.matrix else (args.realism,)
    data = {}
    for r in realisms:
        for s in seeds:
            cloud = plant_cloud(*plants[s], args, r)
            x, feature_names = feature_matrix(cloud, args.radii)
            data[(r, s)] = (x, cloud)
        print(f"realism {r}: {sum(len(data[(r, s)][0]) for s in seeds)} points, features done "
              f"({time.time() - t0:.0f} s)", file=sys.stderr)
    labels = data[(realisms[0], seeds[0])][1]["labels"]
    names, parent = class_tables(labels)
    key = f"l{args.level}"
    runs = []
    for a in realisms:
        x = np.concatenate([data[(a, s)][0] for s in train_seeds])
        y = np.concatenate([data[(a, s)][1][key] for s in train_seeds])
        pick = balanced(y, args.per_class, np.random.RandomState(args.seed))
        forest = RandomForestClassifier(n_estimators=args.trees, min_samples_leaf=2,
                                        random_state=args.seed, n_jobs=-1)
        forest.fit(x[pick], y[pick])
        # Prediction sums the trees' votes in whatever order the threads finish, so ties can
        # fall either way: one thread keeps results.json the same run after run.
        forest.n_jobs = 1
        for b in realisms:
            xt = np.concatenate([data[(b, s)][0] for s in test_seeds])
            pred = forest.predict(xt)
            truth = {lv: np.concatenate([data[(b, s)][1][lv] for s in test_seeds]) for lv in ("l1", "l2")}
            entry = {"train": a, "test": b}
            if args.level == 2:
                entry["l2"] = scores(truth["l2"], pred, names[2])
                pred_l1 = np.array([parent.get(int(c), 0) for c in pred], dtype=np.int64)
                entry["l1"] = scores(truth["l1"], pred_l1, names[1])
            else:
                entry["l1"] = scores(truth["l1"], pred, names[1])
            if a == b:
                ids = sorted(int(c) for c in np.unique(truth[key]))
                png = out / f"confusion_{a}_{key}.png"
                _native.plot_confusion(str(png), f"train {a}, test {b} ({key.upper()}, row %)",
                                       [names[args.level].get(c, f"class {c}") for c in ids],
                                       confusion(truth[key], pred, ids))
                entry["confusion_png"] = png.name
            runs.append(entry)
            print(f"train {a} → test {b}: mean IoU {key.upper()} {entry[key]['mean_iou']:.3f}", file=sys.stderr)
    results = {
        "tool": "python -m bim2scan.benchmark",
        "settings": {k: getattr(args, k) for k in
                     ("plants", "size", "seed", "resolution", "level", "realism", "matrix", "voxel",
                      "radii", "trees", "per_class")},
        "scanner": "faro-focus-s150",
        "train_plants": train_seeds,
        "test_plants": test_seeds,
        "features": feature_names,
        "classifier": "sklearn RandomForestClassifier(n_estimators=trees, min_samples_leaf=2)",
        "runs": runs,
    }
    if args.matrix:
        results["matrix"] = {
            "rows_train_columns_test": list(REALISMS),
            f"mean_iou_{key}": [[next(r[key]["mean_iou"] for r in runs if r["train"] == a and r["test"] == b)
                                 for b in REALISMS] for a in REALISMS],
        }
    results["focus"] = focus(runs, key)
    (out / "results.json").write_text(json.dumps(results, indent=2, sort_keys=True) + "\n")
    print(f"{out / 'results.json'} ({time.time() - t0:.0f} s)", file=sys.stderr)
    return results


def focus(runs, key):
    """Per-class IoU of piping (pipes, fittings, valves) against steel (columns, beams,
    members) in the runs trained and tested at the same realism."""
    out = {}
    if key != "l2":
        return out
    for r in runs:
        if r["train"] != r["test"]:
            continue
        pc = r["l2"]["per_class"]
        out[r["train"]] = {n: pc[n]["iou"] for n in PIPING + STEEL if n in pc}
    return out


def main(argv=None):
    return run(parse_args(sys.argv[1:] if argv is None else argv))


if __name__ == "__main__":
    main()
