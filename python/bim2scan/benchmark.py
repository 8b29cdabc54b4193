"""Learnability benchmark: are bim2scan's labels learnable, and what does realism change?

    python -m bim2scan.benchmark --plants 3 --size small --seed 0 --resolution 1/32 --out bench/
    python -m bim2scan.benchmark --matrix --out bench/          # train × test realism, 3 × 3
    python -m bim2scan.benchmark --out bench/ --save-model model.pkl [--no-intensity]
    python -m bim2scan.benchmark predict --model model.pkl REAL.e57 --out pred.npy

Generates plants by seed (``seed``, ``seed + 1``, …), scans each from its survey's positions,
subsamples each plant's scans to ``--voxel`` (first point per voxel), computes per-point
features in Rust (``bim2scan.features``: eigenvalue features at ``--radii``, height above
the ground, intensity), trains a random forest (scikit-learn) on a class-balanced sample of
the training plants and predicts the held-out plants (the last third, at least one). Reports
per-class IoU, mean IoU and overall accuracy at L1 and L2 (L1 from the predicted L2 class's
parent when ``--level 2``) beside two baselines scored the same way (``baselines``: the
majority training class everywhere, and the label of the nearest training point, which needs
no learning and scores high where test plants repeat the training plants' layout), a
confusion-matrix PNG per run and ``results.json``. The same
arguments give the same ``results.json`` (timings are printed, not stored).

``--save-model FILE`` keeps the forest trained on ``--realism`` (a pickle with the feature
settings and the class tables); ``predict`` applies it to any cloud ``bim2scan.read`` reads
(a real scan's E57, LAS, LAZ, PLY): the cloud is subsampled to the model's voxel, the same
features are computed from the cloud alone (xyz, and intensity only when the model was trained
with it: train with ``--no-intensity`` for scanners whose intensity means something else), and
every point takes its voxel's prediction. ``PRED.npy`` is an int64 array of N × 2 class ids
(L1, L2; L2 is 0 for a model trained on L1), in the cloud's point order, ids as in
``classes.json`` (the taxonomy's).
"""

import pickle

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

from . import _native, features, generate_plant, scan

try:  # Python 3.11+
    import tomllib
except ImportError:  # pragma: no cover
    import tomli as tomllib  # the package's dependency below Python 3.11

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
    p.add_argument("--save-model", help="keep the forest trained on --realism in this file (pickle)")
    p.add_argument("--variety", default="low", choices=("low", "medium", "high"),
                   help="how much the plants differ from seed to seed (generate plant --variety)")
    p.add_argument("--no-intensity", action="store_true",
                   help="features from xyz alone (for clouds whose intensity means something else)")
    a = p.parse_args(argv)
    if a.plants < 2:
        p.error("--plants must be at least 2 (one to train on, one to test)")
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


def feature_matrix(cloud, radii, intensity=True):
    f = features(cloud["xyz"], radii=radii, intensity=cloud["intensity"] if intensity else None)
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


def baselines(train_tree, train_y, test_xyz, test_y, names):
    """The trivial baselines a model must beat, scored like the model: the majority training
    class everywhere, and the label of the nearest training point (``train_tree``, a
    ``cKDTree`` of the training points; no learning: plants that repeat each other's layout
    score high here)."""
    values, counts = np.unique(train_y, return_counts=True)
    majority = np.full(len(test_y), values[np.argmax(counts)], dtype=train_y.dtype)
    _, nearest = train_tree.query(test_xyz, k=1)
    return {
        "majority": scores(test_y, majority, names),
        "nearest_training_point": scores(test_y, train_y[nearest], names),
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
    from scipy.spatial import cKDTree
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
                                   resolution=args.resolution, variety=args.variety)
    realisms = REALISMS if args.matrix else (args.realism,)
    data = {}
    for r in realisms:
        for s in seeds:
            cloud = plant_cloud(*plants[s], args, r)
            x, feature_names = feature_matrix(cloud, args.radii, not args.no_intensity)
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
        tree = cKDTree(np.concatenate([data[(a, s)][1]["xyz"] for s in train_seeds]))
        pick = balanced(y, args.per_class, np.random.RandomState(args.seed))
        forest = RandomForestClassifier(n_estimators=args.trees, min_samples_leaf=2,
                                        random_state=args.seed, n_jobs=-1)
        forest.fit(x[pick], y[pick])
        # Prediction sums the trees' votes in whatever order the threads finish, so ties can
        # fall either way: one thread keeps results.json the same run after run.
        forest.n_jobs = 1
        if args.save_model and a == args.realism:
            save_model(args, forest, feature_names, labels)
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
            entry["baselines"] = baselines(
                tree, y, np.concatenate([data[(b, s)][1]["xyz"] for s in test_seeds]),
                truth[key], names[args.level])
            if a == b:
                ids = sorted(int(c) for c in np.unique(truth[key]))
                png = out / f"confusion_{a}_{key}.png"
                _native.plot_confusion(str(png), f"train {a}, test {b} ({key.upper()}, row %)",
                                       [names[args.level].get(c, f"class {c}") for c in ids],
                                       confusion(truth[key], pred, ids))
                entry["confusion_png"] = png.name
            runs.append(entry)
            base = entry["baselines"]
            print(f"train {a} → test {b}: mean IoU {key.upper()} {entry[key]['mean_iou']:.3f} "
                  f"(nearest training point {base['nearest_training_point']['mean_iou']:.3f}, "
                  f"majority {base['majority']['mean_iou']:.3f})", file=sys.stderr)
    results = {
        "tool": "python -m bim2scan.benchmark",
        "settings": {k: getattr(args, k) for k in
                     ("plants", "size", "seed", "resolution", "level", "realism", "matrix", "voxel",
                      "radii", "trees", "per_class", "variety")},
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


MODEL_FORMAT = "bim2scan.benchmark model 1"


def save_model(args, forest, feature_names, labels):
    """The forest with what ``predict`` needs to compute the same features."""
    model = {
        "format": MODEL_FORMAT,
        "forest": forest,
        "level": args.level,
        "voxel": args.voxel,
        "radii": args.radii,
        "intensity": not args.no_intensity,
        "features": feature_names,
        "labels": labels,
        "realism": args.realism,
        "scanner": "faro-focus-s150",
    }
    Path(args.save_model).write_bytes(pickle.dumps(model))


def voxels(xyz, size):
    """Each point's voxel (as an index into the voxels) and each voxel's first point."""
    k = np.floor((xyz - xyz.min(axis=0)) / size).astype(np.int64)
    if k.max(initial=0) >= 1 << 21:
        raise SystemExit(f"the cloud spans more than {(1 << 21) * size:.0f} m at a {size} m voxel")
    key = (k[:, 0] << 42) | (k[:, 1] << 21) | k[:, 2]
    _, first, inverse = np.unique(key, return_index=True, return_inverse=True)
    return inverse.reshape(-1), first


def predict(model_path, cloud_path, out):
    """Class ids (L1, L2) for every point of ``cloud_path`` from the model at ``model_path``."""
    from . import read

    model = pickle.loads(Path(model_path).read_bytes())
    if not isinstance(model, dict) or model.get("format") != MODEL_FORMAT:
        raise SystemExit(f"{model_path}: not a model written by --save-model")
    cloud = read(str(cloud_path))
    if len(cloud) == 0:
        raise SystemExit(f"{cloud_path}: no points")
    xyz = np.asarray(cloud.xyz, dtype=np.float64)
    inverse, first = voxels(xyz, model["voxel"])
    sub = {"xyz": xyz[first], "intensity": np.asarray(cloud.intensity)[first].astype(np.float32)}
    x, names = feature_matrix(sub, model["radii"], model["intensity"])
    if names != model["features"]:
        raise SystemExit(f"{model_path}: its features {model['features']} are not these {names}")
    forest = model["forest"]
    forest.n_jobs = 1
    pred = forest.predict(x).astype(np.int64)[inverse]
    _, parent = class_tables(model["labels"])
    if model["level"] == 2:
        ids = np.column_stack([np.array([parent.get(int(c), 0) for c in range(pred.max() + 1)])[pred], pred])
    else:
        ids = np.column_stack([pred, np.zeros_like(pred)])
    # Written beside the destination and renamed: never a half-written file.
    out = Path(out)
    tmp = out.with_name(f".{out.name}.{os.getpid()}.tmp")
    with open(tmp, "wb") as f:
        np.save(f, ids.astype(np.int64))
    os.replace(tmp, out)
    return ids


def parse_predict(argv):
    p = argparse.ArgumentParser(prog="python -m bim2scan.benchmark predict",
                                description="Predict every point's class of a cloud with a saved model.")
    p.add_argument("--model", required=True, help="a model written by --save-model")
    p.add_argument("cloud", help="the cloud (E57, LAS, LAZ, PLY)")
    p.add_argument("--out", required=True, help="the N × 2 int64 array (L1, L2) to write (.npy)")
    return p.parse_args(argv)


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
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["predict"]:
        a = parse_predict(argv[1:])
        t0 = time.time()
        ids = predict(a.model, a.cloud, a.out)
        print(f"{a.out}: {len(ids)} points ({len(ids) / max(time.time() - t0, 1e-9) / 1e6:.2f} M points/s)",
              file=sys.stderr)
        return ids
    return run(parse_args(argv))


if __name__ == "__main__":
    main()
