"""The Fig. 4 impacts as an animated GIF: the arm hitting the wall, the tip zoomed to the mm.

At the arm's scale (3 m) a sub-millimetre penetration is invisible, so each frame has three
parts: the arm and the wall at full scale, a zoomed inset of the contact point in wall
coordinates (into the wall along −n and along the surface, [mm]) where each h1's tip, its last
link and its path are drawn, and the penetration against time traced so far (Fig. 4 growing).
Everything is read back from the impacts' CSV files (joint angles and contact state of each
1 ms state), the arm drawn with :meth:`impact_dynamics.ArmModel.link_points` (as the markers).

Any arm: the picture is a plane of the world (:func:`view_plane`): a planar arm's own x–y plane,
or for a spatial arm the plane through the wall normal and the arm's reach to the contact point
(a side view of the Panda over its table).
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from PIL import Image

from impact_bringup.job.impact_run import ImpactRun
from impact_dynamics import ArmModel

MM = 1e3
#: Most frames of one GIF; the states are subsampled evenly to stay below it.
MAX_FRAMES = 60
#: Frames per second of the GIF (the impacts play in slow motion).
FPS = 15
#: Length of the last link drawn in the inset [m].
INSET_LINK = 3e-3


@dataclass
class _Trace:
    """One impact read back from its CSV: times [s], joint angles [rad], contact columns."""

    h1: float
    t: np.ndarray
    q: np.ndarray
    penetration: np.ndarray
    force: np.ndarray


def _read(run: ImpactRun, n: int) -> _Trace:
    with open(run.csv, newline="") as handle:
        rows = list(csv.DictReader(handle))
    col = {k: np.array([float(r[k]) for r in rows]) for k in ("t", "penetration", "normal_force")}
    q = np.array([[float(r[f"q{i}"]) for i in range(1, n + 1)] for r in rows]).reshape(-1, n)
    return _Trace(run.h1, col["t"], q, col["penetration"], col["normal_force"])


def view_plane(
    task_axes: Sequence[int], wall_point: Sequence[float], wall_normal: Sequence[float]
) -> np.ndarray:
    """The 2×3 world directions (rows, unit, orthogonal) of the picture's horizontal and
    vertical axes: the task plane of a 2-D task; for a 3-D task the reach to the wall point
    along the surface (horizontal) and the wall normal (vertical)."""
    if len(task_axes) == 2:
        return np.eye(3)[list(task_axes)]
    n = np.asarray(wall_normal, dtype=float)
    n = n / np.linalg.norm(n)
    reach = np.asarray(wall_point, dtype=float)
    for candidate in (reach, *np.eye(3)):
        along = candidate - (candidate @ n) * n
        if np.linalg.norm(along) > 1e-6:
            return np.array([along / np.linalg.norm(along), n])
    raise ValueError("no view plane for this wall")  # pragma: no cover - an axis always works


def write_impact_animation(
    runs: Sequence[ImpactRun],
    wall_point: Sequence[float],
    wall_normal: Sequence[float],
    path: Path,
    arm: ArmModel | None = None,
) -> Path | None:
    """Render ``runs`` (the Fig. 4 impacts, one per h1) as an animated GIF at ``path``.

    Args:
        runs: impacts with a CSV each; all start at the same configuration.
        wall_point: point of the wall's surface in the task axes [m].
        wall_normal: outward normal n of the wall in the task axes.
        path: the GIF to write.
        arm: the arm model (the paper's when None).

    Returns:
        ``path``, or None when there is nothing to draw (no runs, empty CSVs).
    """
    arm = arm or ArmModel()
    traces = [tr for tr in (_read(r, arm.n) for r in runs) if tr.t.size]
    if not traces:
        return None
    world = np.zeros((2, 3))  # the wall's point and normal in the world, z = 0 for a plane
    world[0, list(arm.task_axes)] = wall_point
    world[1, list(arm.task_axes)] = wall_normal
    view = view_plane(arm.task_axes, world[0], world[1])
    p_wall = view @ world[0]
    n = view @ world[1]
    n = n / np.hypot(*n)
    into, along = -n, np.array([n[1], -n[0]])  # inset axes: into the wall, along its surface
    points = [np.array([arm.link_points(q) @ view.T for q in tr.q]) for tr in traces]
    length = min(tr.t.size for tr in traces)
    frames = np.unique(np.linspace(0, length - 1, min(MAX_FRAMES, length)).round().astype(int))
    colors = plt.get_cmap("viridis")(np.linspace(0.0, 0.85, len(traces)))

    def inset_xy(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        d = p - p_wall
        return d @ into * MM, d @ along * MM

    fig = plt.figure(figsize=(9.6, 4.4), dpi=80)
    ax_arm = fig.add_axes((0.05, 0.11, 0.44, 0.8))
    ax_pen = fig.add_axes((0.59, 0.14, 0.39, 0.74))

    # Full scale: the wall as a shaded slab behind its surface, the arm as a polyline; the
    # room below the arm holds the zoom.
    every = np.concatenate([p[:length].reshape(-1, 2) for p in points] + [p_wall[None]])
    (x0, y0), (x1, y1) = every.min(axis=0) - 0.3, every.max(axis=0) + 0.3
    y0 -= max(1.6, 1.2 * (y1 - y0))
    ax_arm.set_xlim(x0, x1 + 0.4)
    ax_arm.set_ylim(y0, y1)
    ax_arm.set_aspect("equal")
    surface = np.array([p_wall + s * along for s in (-5.0, 5.0)])
    slab = np.array([*surface, surface[1] + 0.25 * into, surface[0] + 0.25 * into])
    ax_arm.fill(slab[:, 0], slab[:, 1], facecolor="0.8", edgecolor="0.4")
    ax_arm.plot(*p_wall, "s", ms=9, mfc="none", mec="tab:red")  # where the zoom looks
    ax_arm.set_title("arm and wall (full scale)", fontsize=10)
    names = [_axis_name(row) for row in view]
    ax_arm.set_xlabel(f"{names[0]} [m]", fontsize=9)
    ax_arm.set_ylabel(f"{names[1]} [m]", fontsize=9)
    ax_arm.tick_params(labelsize=8)
    arm_lines = [ax_arm.plot([], [], "-o", color=c, lw=3, ms=5)[0] for c in colors]

    # Zoom: the tip at the wall in mm (equal scales), the wall's inside shaded.
    ax_zoom = ax_arm.inset_axes((0.1, 0.09, 0.62, 0.38))
    pen_max = max(tr.penetration[:length].max() for tr in traces) * MM
    ax_zoom.axvspan(0.0, 10.0 * pen_max, facecolor="0.8")
    ax_zoom.axvline(0.0, color="0.3", lw=1)
    ax_zoom.set_xlim(-1.6 * pen_max, 1.6 * pen_max)
    # Vertically: where the tips slide along the surface while in contact.
    along_mm = np.concatenate(
        [
            inset_xy(p[:length, -1])[1][tr.penetration[:length] > 0]
            for p, tr in zip(points, traces, strict=True)
        ]
    )
    mid = 0.5 * (along_mm.min() + along_mm.max()) if along_mm.size else 0.0
    half = max(0.8 * pen_max, 0.6 * np.ptp(along_mm) if along_mm.size else 0.0)
    ax_zoom.set_ylim(mid - half, mid + half)
    ax_zoom.set_aspect("equal", adjustable="box")
    ax_zoom.set_title("tip at the wall (red square), mm", fontsize=8, color="tab:red", pad=2)
    ax_zoom.set_xlabel("into the wall [mm]", fontsize=7, labelpad=1)
    ax_zoom.tick_params(labelsize=6, pad=1)
    for side in ax_zoom.spines.values():
        side.set_edgecolor("tab:red")
    links = [ax_zoom.plot([], [], "-", color=c, lw=2)[0] for c in colors]
    tips = [ax_zoom.plot([], [], "o", color=c, ms=5)[0] for c in colors]
    trails = [ax_zoom.plot([], [], ":", color=c, lw=1)[0] for c in colors]

    # Penetration against time, traced so far (Fig. 4).
    t_end = traces[0].t[length - 1] * MM
    ax_pen.set_xlim(0.0, t_end)
    low = min(tr.penetration[:length].min() for tr in traces) * MM
    ax_pen.set_ylim(max(min(low, -0.1 * pen_max), -0.6 * pen_max), 1.15 * pen_max)
    ax_pen.axhline(0.0, color="k", lw=0.8)
    ax_pen.set_xlabel("time after first contact [ms]")
    ax_pen.set_ylabel("tip position into the wall [mm]")
    ax_pen.set_title("Fig. 4: penetration for several h1", fontsize=10)
    curves = [
        ax_pen.plot([], [], color=c, label=f"h1 = {tr.h1:g}")[0]
        for c, tr in zip(colors, traces, strict=True)
    ]
    ax_pen.legend(loc="upper right", fontsize=8)
    clock = ax_pen.text(0.02, 0.04, "", transform=ax_pen.transAxes, fontsize=9)

    def draw(k: int) -> list:
        for i, tr in enumerate(traces):
            pts = points[i][k]
            arm_lines[i].set_data(pts[:, 0], pts[:, 1])
            tip = pts[-1]
            link = (pts[-2] - tip) / np.hypot(*(pts[-2] - tip))
            seg = np.array([tip, tip + INSET_LINK * link])
            links[i].set_data(*inset_xy(seg))
            tips[i].set_data(*(np.atleast_1d(v) for v in inset_xy(tip)))
            trails[i].set_data(*inset_xy(points[i][: k + 1, -1]))
            curves[i].set_data(tr.t[: k + 1] * MM, tr.penetration[: k + 1] * MM)
        forces = ", ".join(f"{tr.force[k]:.0f}" for tr in traces)
        clock.set_text(f"t = {traces[0].t[k] * MM:5.1f} ms   wall force [N]: {forces}")
        return [*arm_lines, *links, *tips, *trails, *curves, clock]

    # The axes, ticks and the wall are drawn once; each frame restores them and draws only
    # the moving artists (a full redraw per frame costs ten times more, mostly tick labels).
    moving = [*arm_lines, *links, *tips, *trails, *curves, clock]
    for artist in moving:
        artist.set_animated(True)
    canvas = fig.canvas
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    images = []
    for k in frames:
        canvas.restore_region(background)
        for artist in draw(int(k)):
            artist.axes.draw_artist(artist)
        images.append(Image.fromarray(np.asarray(canvas.buffer_rgba())[..., :3].copy()))
    plt.close(fig)
    # One palette for every frame (from the last, which shows every curve): smaller, no flicker.
    palette = images[-1].quantize(colors=64, method=Image.Quantize.MEDIANCUT)
    frames_p = [im.quantize(palette=palette, dither=Image.Dither.NONE) for im in images]
    path.parent.mkdir(parents=True, exist_ok=True)
    durations = [round(1000 / FPS)] * len(frames_p)
    durations[-1] = 1500  # hold the last frame before the loop starts again
    frames_p[0].save(
        path, save_all=True, append_images=frames_p[1:], duration=durations, loop=0, optimize=True
    )
    return path


def _axis_name(direction: np.ndarray) -> str:
    """ "x", "y", "z" for a world axis, else the direction's components."""
    for i, axis in enumerate(np.eye(3)):
        if abs(float(direction @ axis)) > 1 - 1e-9:
            return ("−" if direction @ axis < 0 else "") + "xyz"[i]
    return "(" + ", ".join(f"{v:.2f}" for v in direction) + ")"


#: File name of the Fig. 4 animation in a run's ``figures/`` (and in ``docs/figures``).
FIG4_GIF = "fig4_impacts.gif"
