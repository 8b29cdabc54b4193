"""Block sampling over a data set written by ``bim2scan dataset``, without a deep-learning framework.

:class:`BlockDataset` reads any of the three layouts (Pointcept ``.npy`` scenes, the S3DIS tree,
Semantic3D text) the way their loaders read them, cuts every scene of a split into vertical
columns of ``block`` × ``block`` m on a ``stride`` grid (the PointNet++ S3DIS recipe) and returns
``num_points`` points per block, sampled with replacement where a block has fewer. Items are
numpy arrays, so ``torch.utils.data.DataLoader(BlockDataset(...))`` works as is.

>>> from bim2scan.data import BlockDataset
>>> ds = BlockDataset("data", "train", level=2, num_points=4096)
>>> points, labels, instance = ds[0]      # (4096, 4) float32, (4096,) int64, (4096,) int64
"""

from __future__ import annotations

import json
import os
from typing import List, NamedTuple, Sequence, Tuple

import numpy as np

from ._native import Bim2ScanError

FEATURES = {
    "xyz": 3,  # x, y centred on the block, z above the scene's lowest point (m)
    "xyz_norm": 3,  # coordinates divided by the scene's extent (0..1), PointNet's extra channels
    "intensity": 1,  # 0..1
    "color": 3,  # the intensity grey as r g b, 0..1 (never a class colour)
}


class Scene(NamedTuple):
    """One scene's points, as read from its layout."""

    name: str
    xyz: np.ndarray  # float64 (N, 3), world coordinates
    intensity: np.ndarray  # float32 (N,), 0..1
    labels: np.ndarray  # int64 (N,), class index at the requested level, -1 = unlabelled
    instance: np.ndarray  # int64 (N,), -1 = none


def _load_json(path: str) -> dict:
    try:
        with open(path, encoding="utf-8") as f:
            return json.load(f)
    except FileNotFoundError:
        raise Bim2ScanError(
            f"{path}: not found; BlockDataset reads a folder written by `bim2scan dataset`"
        ) from None


def _level_map(classes: dict, stored: int, wanted: int) -> np.ndarray:
    """Index at ``stored`` → index at ``wanted`` (≤ stored) through the parents; -1 stays -1."""
    if wanted > stored:
        raise Bim2ScanError(
            f"this data set stores level {stored} labels; level {wanted} cannot be derived "
            f"(make the data set with --level {wanted}, or use the pointcept layout, which stores all levels)"
        )
    levels = {lv["level"]: lv["classes"] for lv in classes["levels"]}
    mapping = np.arange(len(levels[stored]), dtype=np.int64)
    for lv in range(stored, wanted, -1):
        parent = np.array(
            [c["parent_index"] if c["parent_index"] is not None else -1 for c in levels[lv]],
            dtype=np.int64,
        )
        mapping = parent[mapping]
    return mapping


def _with_map(labels: np.ndarray, mapping: np.ndarray) -> np.ndarray:
    out = np.full(labels.shape, -1, dtype=np.int64)
    ok = labels >= 0
    out[ok] = mapping[labels[ok]]
    return out


def _read_pointcept(root: str, scene: dict, level: int) -> Scene:
    d = os.path.join(root, scene["split"], scene["name"])
    coord = np.load(os.path.join(d, "coord.npy")).astype(np.float64)
    strength = np.load(os.path.join(d, "strength.npy")).reshape(-1).astype(np.float32)
    seg = np.load(os.path.join(d, f"segment_l{level}.npy")).reshape(-1).astype(np.int64)
    inst = np.load(os.path.join(d, "instance.npy")).reshape(-1).astype(np.int64)
    return Scene(scene["name"], coord, strength, seg, inst)


def _loadtxt(path: str, cols: int) -> np.ndarray:
    a = np.loadtxt(path, dtype=np.float64, ndmin=2)
    if a.shape[1] != cols:
        raise Bim2ScanError(f"{path}: {a.shape[1]} columns, expected {cols}")
    return a


def _read_s3dis(root: str, scene: dict, classes: dict, mapping: np.ndarray) -> Scene:
    area = {"train": "Area_1", "val": "Area_2", "test": "Area_3"}[scene["split"]]
    ann = os.path.join(root, area, scene["name"], "Annotations")
    index = {c["s3dis_name"]: c["index"] for c in classes["classes"]}
    parts, labels, instance = [], [], []
    # As Pointcept's preprocessing: the sorted annotation files, class from the name's prefix,
    # instance = position of the file.
    for k, f in enumerate(sorted(x for x in os.listdir(ann) if x.endswith(".txt"))):
        a = _loadtxt(os.path.join(ann, f), 6)
        parts.append(a)
        labels.append(np.full(len(a), index.get(f.split("_")[0], -1), dtype=np.int64))
        instance.append(np.full(len(a), k, dtype=np.int64))
    a = np.concatenate(parts)
    return Scene(
        scene["name"],
        a[:, :3],
        (a[:, 3] / 255.0).astype(np.float32),
        _with_map(np.concatenate(labels), mapping),
        np.concatenate(instance),
    )


def _read_semantic3d(root: str, scene: dict, mapping: np.ndarray) -> Scene:
    a = _loadtxt(os.path.join(root, scene["name"] + ".txt"), 7)
    labels_path = os.path.join(root, scene["name"] + ".labels")
    if scene["split"] == "test":
        labels_path = os.path.join(root, "test-labels", scene["name"] + ".labels")
    lab = np.loadtxt(labels_path, dtype=np.int64, ndmin=1) - 1
    return Scene(
        scene["name"],
        a[:, :3] + np.asarray(scene["offset"], dtype=np.float64),
        (a[:, 3] / 2047.0).astype(np.float32),
        _with_map(lab, mapping),
        np.full(len(a), -1, dtype=np.int64),
    )


class Block(NamedTuple):
    """A block: its scene, the points inside and the block's centre (x, y)."""

    scene: int
    index: np.ndarray
    centre: Tuple[float, float]


def _blocks(s: Scene, scene_index: int, block: float, stride: float, min_points: int) -> List[Block]:
    lo = s.xyz[:, :2].min(axis=0)
    hi = s.xyz[:, :2].max(axis=0)
    steps = [max(1, int(np.ceil((hi[k] - lo[k] - block) / stride)) + 1) for k in (0, 1)]
    cells = [int(np.floor((hi[k] - lo[k]) / stride)) + 1 for k in (0, 1)]
    cx = np.floor((s.xyz[:, 0] - lo[0]) / stride).astype(np.int64)
    cy = np.floor((s.xyz[:, 1] - lo[1]) / stride).astype(np.int64)
    # Points sorted by their stride cell: a block gathers the cells it spans, then its bounds.
    key = cx * cells[1] + cy
    order = np.argsort(key, kind="stable")
    first = np.searchsorted(key[order], np.arange(cells[0] * cells[1] + 1))
    span = int(np.floor(block / stride)) + 1
    out = []
    for i in range(steps[0]):
        for j in range(steps[1]):
            x0, y0 = lo[0] + i * stride, lo[1] + j * stride
            parts = [
                order[first[a * cells[1] + j] : first[a * cells[1] + min(j + span, cells[1])]]
                for a in range(i, min(i + span, cells[0]))
            ]
            cand = np.sort(np.concatenate(parts)) if parts else np.zeros(0, dtype=np.int64)
            p = s.xyz[cand]
            inside = (p[:, 0] >= x0) & (p[:, 0] < x0 + block) & (p[:, 1] >= y0) & (p[:, 1] < y0 + block)
            idx = cand[inside].astype(np.int64)
            if len(idx) >= min_points:
                out.append(Block(scene_index, idx, (x0 + block / 2, y0 + block / 2)))
    return out


class BlockDataset:
    """Blocks of the scenes of one split of a bim2scan data set, as numpy arrays.

    ``root``: the folder ``bim2scan dataset`` wrote (any layout); ``split``: train, val or test;
    ``level``: taxonomy level of the labels (1–3; S3DIS and Semantic3D store one level, from which
    the coarser ones derive); ``block``/``stride``: column size and grid step (m);
    ``num_points``: points per item; ``features``: channels, from ``xyz``, ``xyz_norm``,
    ``intensity``, ``color``; ``seed``: the sampling (item ``i`` draws from ``(seed, epoch, i)``,
    so items are the same in any order and with any number of workers); ``min_points``: blocks
    with fewer points are left out.

    ``ds[i]`` returns ``(points, labels, instance)``: float32 ``(num_points, F)``, int64
    ``(num_points,)`` (-1 = unlabelled, the ``ignore_index``) and int64 ``(num_points,)``.
    """

    def __init__(
        self,
        root: str,
        split: str,
        level: int = 2,
        block: float = 2.0,
        stride: float = 1.0,
        num_points: int = 4096,
        features: Sequence[str] = ("xyz", "intensity"),
        seed: int = 0,
        min_points: int = 100,
    ):
        if split not in ("train", "val", "test"):
            raise Bim2ScanError(f"split must be train, val or test, got {split!r}")
        if level not in (1, 2, 3):
            raise Bim2ScanError(f"level must be 1, 2 or 3, got {level!r}")
        if not (block > 0 and stride > 0 and num_points > 0):
            raise Bim2ScanError("block, stride and num_points must be positive")
        unknown = [f for f in features if f not in FEATURES]
        if unknown:
            raise Bim2ScanError(f"unknown features {unknown}; choose from {sorted(FEATURES)}")
        self.root, self.split, self.level = os.fspath(root), split, level
        self.block, self.stride, self.num_points = float(block), float(stride), int(num_points)
        self.features, self.seed, self.epoch = tuple(features), int(seed), 0
        manifest = _load_json(os.path.join(self.root, "dataset.json"))
        classes = _load_json(os.path.join(self.root, "classes.json"))
        self.layout = manifest["request"]["layout"]
        levels = {lv["level"]: lv["classes"] for lv in classes["levels"]}
        self.class_names = [c["name"] for c in levels[level]]
        self.num_classes = len(self.class_names)
        self.ignore_index = -1
        mapping = _level_map(classes, classes["level"], level) if self.layout != "pointcept" else None
        self.scenes: List[Scene] = []
        self.blocks: List[Block] = []
        self._bounds: List[Tuple[np.ndarray, np.ndarray]] = []
        for rec in manifest["scenes"]:
            if rec["split"] != split:
                continue
            if self.layout == "pointcept":
                s = _read_pointcept(self.root, rec, level)
            elif self.layout == "s3dis":
                s = _read_s3dis(self.root, rec, classes, mapping)
            else:
                s = _read_semantic3d(self.root, rec, mapping)
            self.blocks.extend(_blocks(s, len(self.scenes), self.block, self.stride, min_points))
            self.scenes.append(s)
            self._bounds.append((s.xyz.min(axis=0), s.xyz.max(axis=0)))

    def set_epoch(self, epoch: int) -> None:
        """Draws a different (still deterministic) sample of every block from now on."""
        self.epoch = int(epoch)

    def __len__(self) -> int:
        return len(self.blocks)

    def __getitem__(self, i: int):
        if not -len(self) <= i < len(self):
            raise IndexError(i)
        i %= len(self)
        b = self.blocks[i]
        s = self.scenes[b.scene]
        rng = np.random.default_rng([self.seed, self.epoch, i])
        n = len(b.index)
        if n >= self.num_points:
            pick = rng.choice(n, self.num_points, replace=False)
        else:
            pick = np.concatenate([np.arange(n), rng.choice(n, self.num_points - n, replace=True)])
        idx = b.index[pick]
        return self._features(s, b, idx), s.labels[idx], s.instance[idx]

    def _features(self, s: Scene, b: Block, idx: np.ndarray) -> np.ndarray:
        xyz = s.xyz[idx]
        lo, hi = self._bounds[b.scene]
        cols = []
        for f in self.features:
            if f == "xyz":
                cols.append(xyz - np.array([b.centre[0], b.centre[1], lo[2]]))
            elif f == "xyz_norm":
                cols.append((xyz - lo) / np.maximum(hi - lo, 1e-9))
            elif f == "intensity":
                cols.append(s.intensity[idx, None])
            else:
                cols.append(np.repeat(s.intensity[idx, None], 3, axis=1))
        return np.concatenate(cols, axis=1).astype(np.float32)


__all__ = ["BlockDataset", "Block", "Scene", "FEATURES"]
