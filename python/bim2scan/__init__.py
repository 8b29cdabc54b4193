"""bim2scan: labelled terrestrial laser scans of BIM/CAD models of industrial plants.

Every point carries its class in the 3-level industrial taxonomy (``class_l1``, ``class_l2``,
``class_l3``) and the instance it came from (``instance``, traceable to the IFC GlobalId through
``Scan.labels["instances"]``). The functions call the Rust library (the same engine as the
``bim2scan`` command line); arrays come without copies.

>>> import bim2scan
>>> ifc, survey = bim2scan.generate_plant("small", seed=1, out="plant.ifc")
>>> scans = bim2scan.run_survey(survey)
>>> scans[0].xyz.shape, scans[0].class_l2[:5]
>>> bim2scan.make_dataset("data", layout="pointcept", plants=3)   # dataset.json as a dict
>>> from bim2scan.data import BlockDataset                          # blocks for training
"""

from ._native import (  # noqa: F401
    Bim2ScanError,
    Scan,
    calibrate,
    evaluate,
    features,
    fingerprint,
    generate_plant,
    make_dataset,
    read,
    run_survey,
    scan,
)

from . import data  # noqa: E402,F401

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
