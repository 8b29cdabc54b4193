"""Type stubs of bim2scan."""

from os import PathLike
from typing import Any, Mapping, Optional, Sequence, Tuple, Union, final

import numpy as np
import numpy.typing as npt

from . import data as data

__all__ = [
    "data",
    "Bim2ScanError",
    "Scan",
    "calibrate",
    "evaluate",
    "features",
    "fingerprint",
    "generate_plant",
    "make_dataset",
    "read",
    "run_survey",
    "scan",
]

_Path = Union[str, PathLike]
_Position = Union[str, Sequence[float]]

class Bim2ScanError(Exception):
    """An error of bim2scan (bad input, unreadable file …), with the library's message."""

@final
class Scan:
    """One scan's points and labels, one row per point."""

    xyz: npt.NDArray[np.float64]
    """N×3 world coordinates (m)."""
    intensity: npt.NDArray[np.uint16]
    class_l1: npt.NDArray[np.uint16]
    class_l2: npt.NDArray[np.uint16]
    class_l3: npt.NDArray[np.uint16]
    instance: npt.NDArray[np.uint32]
    """Instance id (``labels["instances"]``; 0 = none)."""
    range: npt.NDArray[np.float32]
    incidence: npt.NDArray[np.float32]
    line: npt.NDArray[np.uint32]
    sample: npt.NDArray[np.uint32]
    return_number: npt.NDArray[np.uint8]
    scan_id: npt.NDArray[np.uint16]
    gps_time: npt.NDArray[np.float64]
    pose: npt.NDArray[np.float64]
    """4×4 scanner pose (world from scanner); identity when unknown."""
    labels: Optional[dict]
    """labels.json: ``classes`` and ``instances``."""
    path: str
    def __len__(self) -> int: ...

def scan(
    models: Sequence[_Path],
    positions: Sequence[_Position],
    scanner: Optional[str] = None,
    resolution: Optional[str] = None,
    seed: Optional[int] = None,
    realism: Optional[str] = None,
    taxonomy: Optional[_Path] = None,
    subrays: Optional[int] = None,
    threads: Optional[int] = None,
    out: Optional[_Path] = None,
) -> list[Scan]:
    """Scans ``models`` from ``positions`` ("x,y,z[,heading]" or (x, y, z[, heading])); one
    Scan per position. ``out`` keeps the files (LAS, labels.json, manifest.json). Unset options
    are the library's defaults, as for ``bim2scan scan``: the FARO Focus S 150 at its own default
    resolution, seed 0, realism ``scanner``."""

def run_survey(
    survey: Union[_Path, Mapping[str, Any]],
    out: Optional[_Path] = None,
    threads: Optional[int] = None,
) -> list[Scan]:
    """Runs a survey file (TOML or HELIOS++ XML) or a dict with the TOML's structure."""

def read(path: _Path) -> Scan:
    """Reads a LAS/LAZ/PLY/E57 cloud bim2scan wrote, every field (labels from the labels.json beside it;
    E57 stores no return number or incidence: 0, and its range is the distance from the scan origin)."""

def generate_plant(
    size: Optional[str] = None,
    seed: Optional[int] = None,
    out: Optional[_Path] = None,
    resolution: Optional[str] = None,
    variety: Optional[str] = None,
) -> Tuple[str, str]:
    """Writes a generated plant (IFC4) and its survey TOML; returns both paths. Defaults as
    ``bim2scan generate plant``: size small, seed 1, ``plant.ifc``, the survey at 1/10,
    variety low (``medium``/``high``: plants that differ from seed to seed)."""

def calibrate(
    scans: Sequence[_Path],
    position: Optional[Tuple[float, float, float]] = None,
    base: Optional[str] = None,
) -> dict:
    """Calibrates a scanner from real scans as ``bim2scan calibrate`` does: every scan's
    estimates (``steps``: ``horizontal_step_deg``, ``vertical_step_deg`` …; ``noise``:
    ``sigma_m``, ``against_range`` …; ``intensity``; ``dropouts``; ``mixed_pixels``), each
    with its standard error, and the scanner file as text under ``scanner_toml``. ``position``
    (world x, y, z) for LAS/LAZ/PLY files, which record no pose; ``base``: the preset or
    scanner file for what a scan cannot tell."""

def fingerprint(
    synthetic: _Path,
    real: _Path,
    position: Optional[Tuple[float, float, float]] = None,
    real_position: Optional[Tuple[float, float, float]] = None,
) -> dict:
    """The realism fingerprint of a synthetic scan against a real one, as ``eval --reference``
    shows it: ``rows`` of ``quantity``, ``unit``, ``synthetic``, ``real`` and ``ratio``
    (synthetic / real), and ``missing``. Positions for files that record no pose."""

def evaluate(
    clouds: Sequence[_Path],
    model: Optional[_Path] = None,
    out: Optional[_Path] = None,
    radius: Optional[float] = None,
) -> dict:
    """Evaluates clouds (against a model): metrics.json as a dict; the report goes to ``out``."""

def features(
    xyz: np.ndarray,
    radii: Optional[Sequence[float]] = None,
    ground_cell: Optional[float] = None,
    pyramid: Optional[float] = None,
    intensity: Optional[np.ndarray] = None,
    range: Optional[np.ndarray] = None,
) -> dict:
    """Per-point geometric features of ``xyz`` (N × 3 float64) as named float32 arrays:
    ``linearity_r0.1``, ``planarity_r0.1``, ``scattering``, ``omnivariance``, ``anisotropy``,
    ``eigenentropy``, ``change_of_curvature``, ``verticality``, ``normal_z``, ``density`` at
    each radius, ``height`` above the lowest point of its ``ground_cell`` grid cell, and
    ``intensity``/``range`` when given (float32). Features at radius r are computed on the
    cloud subsampled to r / ``pyramid`` voxels and shared by the points of a voxel (0: every
    point, exact)."""

def make_dataset(
    out: _Path,
    layout: Optional[str] = None,
    plants: Optional[int] = None,
    size: Optional[str] = None,
    seed: Optional[int] = None,
    models: Optional[Sequence[_Path]] = None,
    positions: Optional[int] = None,
    scanner: Optional[str] = None,
    resolution: Optional[str] = None,
    realism: Optional[str] = None,
    scene: Optional[str] = None,
    subsample_voxel: Optional[float] = None,
    split: Optional[Tuple[float, float, float]] = None,
    level: Optional[int] = None,
    taxonomy: Optional[_Path] = None,
    threads: Optional[int] = None,
    split_seed: Optional[int] = None,
    variety: Optional[str] = None,
) -> dict:
    """Makes a data set as ``bim2scan dataset`` does (``split_seed``: the seed of the plants'
    assignment to splits, default ``seed``): ``plants`` generated plants (seeds
    ``seed``…, ``positions`` scans each, default the size's) or ``models`` (with the survey
    beside each, else ``positions`` automatic positions, default 4) × their surveys, in the ``layout`` pointcept, s3dis or semantic3d under ``out``
    (absent or empty). Returns dataset.json as a dict."""
