"""Where a study's tool touches: a grid on a plane, or points and normals read from a CSV.

A study point is a contact point p [m] in the task axes and the surface's outward normal n
there (toward the arm; the impact direction is u = −n, as everywhere in the suite).

- :func:`plane_grid`: a rectangle on a plane through ``center`` with normal n, of ``size``
  (width, height) [m] along two in-plane axes e₁, e₂, sampled on a ``counts`` = (nu, nv) grid.
  For a spatial arm e₁ is ``axis`` (default world x, else y) projected onto the plane and
  e₂ = n × e₁. For a planar arm the "plane" is a line of the arm's plane: e₁ runs along it
  (e₁ = (−n_y, n_x)) and e₂ along n, so the second grid axis moves the wall (parallel walls).
- :func:`csv_points`: a CSV with a header ``x, y, z, nx, ny, nz`` (a planar arm: ``x, y, nx,
  ny``); one point per row. A row whose normal is zero or non-finite is kept with the reason
  in :attr:`StudyPoint.problem` (the study skips it); a file that cannot be read as such a
  table raises :class:`SurfaceError` naming the line.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

#: Columns of a points CSV for a spatial and for a planar arm.
CSV_COLUMNS: dict[int, tuple[str, ...]] = {
    3: ("x", "y", "z", "nx", "ny", "nz"),
    2: ("x", "y", "nx", "ny"),
}


class SurfaceError(ValueError):
    """The surface given to a study cannot be used; the message says why."""


@dataclass(frozen=True)
class StudyPoint:
    """One contact point of a study.

    Attributes:
        index: its place in the study (the row order of the table).
        i, j: grid indices along e₁ and e₂ (a CSV row: its row number and 0).
        u, v: coordinates on the surface along e₁, e₂ [m] (NaN for a CSV row).
        point: p in the task axes [m].
        normal: the outward unit normal n (as read, not normalised, when :attr:`problem`).
        problem: why the point cannot be studied ("" when it can).
    """

    index: int
    i: int
    j: int
    u: float
    v: float
    point: tuple[float, ...]
    normal: tuple[float, ...]
    problem: str = ""

    @property
    def case_id(self) -> str:
        """The point's name in the results, stable across runs of the same study."""
        return f"p{self.index:06d}"


def unit_normal(normal: Sequence[float], dims: int) -> tuple[float, ...]:
    """n/|n| with ``dims`` components.

    Raises:
        SurfaceError: the wrong size, non-finite or zero.
    """
    n = np.asarray(normal, dtype=float)
    if n.shape != (dims,) or not np.all(np.isfinite(n)):
        raise SurfaceError(f"a normal needs {dims} finite numbers, got {list(normal)!r}")
    scale = float(np.max(np.abs(n))) if n.size else 0.0
    if scale == 0.0:
        raise SurfaceError(f"a normal must be non-zero, got {n.tolist()}")
    # scaled first: the norm of 1e308 components would overflow, that of 5e-324 ones underflow
    n = n / scale
    return tuple(float(c) for c in n / np.linalg.norm(n))


def _in_plane_axes(n: np.ndarray, axis: Sequence[float] | None) -> tuple[np.ndarray, np.ndarray]:
    """e₁, e₂ of a plane with unit normal n (see the module)."""
    if n.size == 2:
        e1 = np.array([-n[1], n[0]])
        return e1, n.copy()
    candidates = [np.eye(3)[0], np.eye(3)[1]] if axis is None else [np.asarray(axis, float)]
    for a in candidates:
        e1 = a - float(a @ n) * n
        if np.linalg.norm(e1) > 1e-6:
            e1 /= np.linalg.norm(e1)
            return e1, np.cross(n, e1)
    raise SurfaceError(f"the rectangle's axis {list(candidates[0])} is along the normal")


def plane_grid(
    center: Sequence[float],
    normal: Sequence[float],
    size: Sequence[float],
    counts: Sequence[int],
    *,
    axis: Sequence[float] | None = None,
) -> list[StudyPoint]:
    """The ``counts`` = (nu, nv) grid of a ``size`` = (width, height) [m] rectangle centred on
    ``center`` [m] on the plane of outward ``normal`` (see the module); nu = 1 (or nv = 1)
    puts one column (row) through the centre.

    Raises:
        SurfaceError: a bad normal, centre, size or count.
    """
    c = np.asarray(center, dtype=float)
    if c.ndim != 1 or c.size not in (2, 3) or not np.all(np.isfinite(c)):
        raise SurfaceError(f"the centre needs 2 or 3 finite numbers, got {list(center)!r}")
    n = np.asarray(unit_normal(normal, c.size))
    if len(size) != 2 or not all(math.isfinite(s) and s >= 0.0 for s in size):
        raise SurfaceError(f"the size needs two finite lengths >= 0 m, got {list(size)!r}")
    if len(counts) != 2 or not all(int(k) == k and k >= 1 for k in counts):
        raise SurfaceError(f"the grid needs two counts >= 1, got {list(counts)!r}")
    e1, e2 = _in_plane_axes(n, axis)
    nu, nv = (int(k) for k in counts)
    us = [(a / (nu - 1) - 0.5) * size[0] if nu > 1 else 0.0 for a in range(nu)]
    vs = [(b / (nv - 1) - 0.5) * size[1] if nv > 1 else 0.0 for b in range(nv)]
    points = []
    for j, v in enumerate(vs):
        for i, u in enumerate(us):
            p = c + u * e1 + v * e2
            points.append(
                StudyPoint(
                    len(points), i, j, u, v, tuple(float(x) for x in p), tuple(map(float, n))
                )
            )
    return points


def csv_points(path: str | Path, dims: int) -> list[StudyPoint]:
    """The points and normals of the CSV at ``path`` for an arm with ``dims`` task axes.

    Raises:
        SurfaceError: a missing or empty file, missing columns, or a value that is not a
            number (with its line).
    """
    columns = CSV_COLUMNS[dims]
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise SurfaceError(f"cannot read the points CSV {path}: {exc}") from exc
    reader = csv.DictReader(text.splitlines())
    header = [h.strip() for h in reader.fieldnames or []]
    missing = [c for c in columns if c not in header]
    if missing:
        raise SurfaceError(
            f"{path}: the header needs the columns {', '.join(columns)}; missing "
            f"{', '.join(missing)} (found {header})"
        )
    points: list[StudyPoint] = []
    for line, row in enumerate(reader, start=2):
        row = {(k or "").strip(): v for k, v in row.items()}
        try:
            values = [float(row[c]) for c in columns]
        except (TypeError, ValueError) as exc:
            raise SurfaceError(f"{path}, line {line}: not a number in {row}: {exc}") from exc
        p, n = values[:dims], values[dims:]
        problem = ""
        if not all(math.isfinite(x) for x in p):
            problem = f"the point {p} is not finite"
        else:
            try:
                n = list(unit_normal(n, dims))
            except SurfaceError as exc:
                problem = f"bad normal: {exc}"
        k = len(points)
        points.append(StudyPoint(k, k, 0, math.nan, math.nan, tuple(p), tuple(n), problem))
    if not points:
        raise SurfaceError(f"{path}: no points (a header and at least one row are needed)")
    return points
