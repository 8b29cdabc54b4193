"""Type stubs of bim2scan.data."""

from os import PathLike
from typing import List, NamedTuple, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__all__ = ["BlockDataset", "Block", "Scene", "FEATURES"]

FEATURES: dict

class Scene(NamedTuple):
    name: str
    xyz: npt.NDArray[np.float64]
    intensity: npt.NDArray[np.float32]
    labels: npt.NDArray[np.int64]
    instance: npt.NDArray[np.int64]

class Block(NamedTuple):
    scene: int
    index: npt.NDArray[np.int64]  # type: ignore[assignment]  # a field, shadowing tuple.index
    centre: Tuple[float, float]

class BlockDataset:
    root: str
    split: str
    level: int
    layout: str
    class_names: List[str]
    num_classes: int
    ignore_index: int
    scenes: List[Scene]
    blocks: List[Block]
    def __init__(
        self,
        root: Union[str, PathLike],
        split: str,
        level: int = 2,
        block: float = 2.0,
        stride: float = 1.0,
        num_points: int = 4096,
        features: Sequence[str] = ("xyz", "intensity"),
        seed: int = 0,
        min_points: int = 100,
    ) -> None: ...
    def set_epoch(self, epoch: int) -> None: ...
    def __len__(self) -> int: ...
    def __getitem__(
        self, i: int
    ) -> Tuple[npt.NDArray[np.float32], npt.NDArray[np.int64], npt.NDArray[np.int64]]: ...
