"""Body regions of a person a collaborative robot may touch, as data: the force limits, the
effective spring constant and the effective mass of each (``config/body_regions.yaml``, example
values from ISO/TS 15066 Annex A, to be checked against the standard before use). The safe
approach speed (:mod:`impact_dynamics.linear.safe_speed`) takes a region's transient force and
stiffness, its effective-mass baseline the region's mass."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import yaml

from .arm import config_path

REGIONS_FILE = "body_regions.yaml"
FIELDS = ("force_quasi_static", "force_transient", "stiffness", "mass")


@dataclass(frozen=True)
class BodyRegion:
    """One body region (SI units).

    Attributes:
        name: its key in the file.
        force_quasi_static, force_transient: permissible contact forces [N].
        stiffness: effective spring constant k [N/m].
        mass: effective mass [kg].
    """

    name: str
    force_quasi_static: float
    force_transient: float
    stiffness: float
    mass: float


def load_body_regions(path: str | Path | None = None) -> dict[str, BodyRegion]:
    """The regions of ``path`` (default: the installed ``config/body_regions.yaml``).

    Raises:
        FileNotFoundError: no such file.
        ValueError: a region without one of :data:`FIELDS`, or a value not finite and > 0.
    """
    file = Path(path) if path is not None else config_path(REGIONS_FILE)
    data = yaml.safe_load(file.read_text()) or {}
    regions = {}
    for name, values in (data.get("regions") or {}).items():
        missing = [f for f in FIELDS if f not in (values or {})]
        if missing:
            raise ValueError(f"{file.name}: region {name!r} lacks {', '.join(missing)}")
        numbers = {f: float(values[f]) for f in FIELDS}
        bad = [f for f, v in numbers.items() if not (math.isfinite(v) and v > 0.0)]
        if bad:
            raise ValueError(f"{file.name}: region {name!r}: {', '.join(bad)} must be > 0")
        regions[name] = BodyRegion(name=name, **numbers)
    return regions


def body_region(name: str, path: str | Path | None = None) -> BodyRegion:
    """The region ``name``.

    Raises:
        ValueError: an unknown region (the known ones named).
    """
    regions = load_body_regions(path)
    if name not in regions:
        raise ValueError(f"unknown body region {name!r}; known: {', '.join(regions)}")
    return regions[name]
