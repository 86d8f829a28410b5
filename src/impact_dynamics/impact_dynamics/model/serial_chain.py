"""Kinematics and joint inertia of a serial chain of revolute joints, batched over configurations.

The n-joint planner (:mod:`.null_space`) evaluates thousands of configurations per call; through
Pinocchio each costs a few Python calls (``crba``, ``computeMinverse``, a frame Jacobian), so
here the same quantities are computed for N configurations in one numpy pass. The chain's
parameters are read from the Pinocchio model (bodies already merged over fixed joints);
Pinocchio stays the reference, and the tests check this module against its ``crba`` and frame
Jacobian.

For joint i with placement (Rᵢ⁰, tᵢ) in its parent joint's frame and unit axis aᵢ (in its own
frame), the world pose of joint frame i is

    Rᵢ = Rᵢ₋₁ Rᵢ⁰ Rot(aᵢ, θᵢ),   pᵢ = pᵢ₋₁ + Rᵢ₋₁ tᵢ,   zᵢ = Rᵢ aᵢ (world axis of joint i).

A point x carried by body i has position Jacobian columns zⱼ × (x − pⱼ) for j ≤ i and angular
columns zⱼ; the inertia matrix is (eq. 1)

    H = Σᵢ mᵢ J_{c,i}ᵀ J_{c,i} + J_{ω,i}ᵀ (Rᵢ Iᵢ Rᵢᵀ) J_{ω,i}

with Iᵢ the body's inertia about its centre of mass cᵢ = pᵢ + Rᵢ lᵢ (lever lᵢ). It is computed
by composite bodies, O(n²) per configuration (:meth:`SerialChain.state_t`).

The batch runs along the last axis internally (``*_t`` methods: every numpy call works on
contiguous rows of N values, and a product with a constant 3×3 matrix is one BLAS call); the
public methods take and return the batch first, as views.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .arm import ArmModel

#: Pinocchio's revolute joint models and their axis in the joint frame.
_REVOLUTE_AXES = {
    "JointModelRX": (1.0, 0.0, 0.0),
    "JointModelRY": (0.0, 1.0, 0.0),
    "JointModelRZ": (0.0, 0.0, 1.0),
}


@dataclass(frozen=True)
class ChainState:
    """What :meth:`SerialChain.state_t` computes for N configurations (the batch last; world
    axes and origin; all three rows, whatever the task axes).

    Attributes:
        z: joint axes zⱼ, 3×n×N; zp: zⱼ × pⱼ (pⱼ the joint origins), 3×n×N [m].
        first: each body's first moment mᵢ cᵢ, 3×n×N [kg m].
        inertia: each body's inertia about the origin, n×3×3×N [kg m²].
        tip: tip position, 3×N [m]; J: its position Jacobian, 3×n×N [m/rad].
        H: joint inertia, n×n×N [kg m²].
    """

    z: np.ndarray
    zp: np.ndarray
    first: np.ndarray
    inertia: np.ndarray
    tip: np.ndarray
    J: np.ndarray
    H: np.ndarray


@dataclass(frozen=True)
class SerialChain:
    """Immutable parameters of a serial chain of revolute joints (all arrays read-only).

    Attributes:
        rotations: Rᵢ⁰, n×3×3, joint placements' rotations in the parent joint frame.
        translations: tᵢ, n×3 [m].
        axes: aᵢ, n×3, unit joint axes in their own frame.
        masses: mᵢ, n [kg].
        levers: lᵢ, n×3 [m], centres of mass in the joint frames.
        inertias: Iᵢ, n×3×3 [kg m²], about the centres of mass, joint-frame axes.
        tip_joint: index (0-based) of the joint carrying the tip frame.
        tip_rotation, tip_translation: the tip frame's placement in that joint's frame.
        task_axes: world axes of the task rows (x, y for a planar arm; x, y, z otherwise).
    """

    rotations: np.ndarray
    translations: np.ndarray
    axes: np.ndarray
    masses: np.ndarray
    levers: np.ndarray
    inertias: np.ndarray
    tip_joint: int
    tip_rotation: np.ndarray
    tip_translation: np.ndarray
    task_axes: tuple[int, ...]

    def __post_init__(self) -> None:
        """Constants of the batched passes, derived from the parameters."""
        n = self.masses.size
        sign = np.array([a[2] if a[0] == 0.0 and a[1] == 0.0 else 0.0 for a in self.axes])
        placements = np.concatenate((self.rotations, self.translations[:, :, None]), axis=2)
        suffix = np.triu(np.ones((n, n)))
        derived = {
            "_z_sign": sign,  # ±1 for a joint about ±z, 0 otherwise
            "_placements": np.swapaxes(placements, 1, 2).copy(),  # [Rᵢ⁰ | tᵢ]ᵀ, n×4×3
            "_suffix": suffix,  # Σ over i ≥ k
            "_suffix_mass": suffix @ self.masses,  # Mₖ [kg]
        }
        for name, value in derived.items():
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        object.__setattr__(self, "_flips", self._find_flips())
        along = np.cross(self.tip_translation, self.axes[self.tip_joint])
        object.__setattr__(self, "_tip_on_axis", bool(np.all(np.abs(along) <= 1e-12)))

    def _find_flips(self) -> tuple[int, ...]:
        """The first joints i of the triples (i, i+1, i+2) whose second solution
        (θᵢ + π, −θᵢ₊₁, θᵢ₊₂ + π) leaves the frame of joint i+2, and so everything after it,
        unchanged (three axes through one point, the middle one perpendicular to the others:
        the ZYZ Euler angles' two solutions, e.g. the Panda's shoulder), checked numerically."""
        n = self.masses.size
        q = np.random.default_rng(0).uniform(-np.pi, np.pi, (n, 4))
        R, p = self.frames_t(q, n)
        flips = []
        for i in range(min(n, self.tip_joint + 1) - 2):
            flipped = q.copy()
            flipped[i] += np.pi
            flipped[i + 1] *= -1.0
            flipped[i + 2] += np.pi
            R2, p2 = self.frames_t(flipped, n)
            if np.allclose(R2[i + 2 :], R[i + 2 :], atol=1e-9) and np.allclose(
                p2[:, i + 2 :], p[:, i + 2 :], atol=1e-9
            ):
                flips.append(i)
        return tuple(flips)

    @property
    def flips(self) -> tuple[int, ...]:
        """The triples (i, i+1, i+2) with a second solution (θᵢ ± π, −θᵢ₊₁, θᵢ₊₂ ± π) that puts
        every body from i+2 on where the first does (:meth:`_find_flips`), by i."""
        return self._flips

    @property
    def suffix(self) -> np.ndarray:
        """The n×n upper triangle of ones: (suffix @ x)[k] = Σ_{i≥k} x[i]."""
        return self._suffix

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.masses.size)

    @classmethod
    def from_arm(cls, arm: ArmModel) -> SerialChain:
        """Read the chain of ``arm``.

        Raises:
            ValueError: a joint is not revolute, or the joints do not form one chain in order.
        """
        model = arm.model
        rotations, translations, axes = [], [], []
        masses, levers, inertias = [], [], []
        for i in range(1, model.njoints):
            if model.parents[i] != i - 1:
                raise ValueError(f"joint {model.names[i]} does not continue the chain")
            joint = model.joints[i]
            name = joint.shortname()
            if name in _REVOLUTE_AXES:
                axis = np.array(_REVOLUTE_AXES[name])
            elif name == "JointModelRevoluteUnaligned":
                axis = np.asarray(joint.extract().axis, dtype=float)
                axis = axis / np.linalg.norm(axis)
            else:
                raise ValueError(f"joint {model.names[i]} is {name}: only revolute joints")
            placement = model.jointPlacements[i]
            rotations.append(np.array(placement.rotation))
            translations.append(np.array(placement.translation))
            axes.append(axis)
            inertia = model.inertias[i]
            masses.append(float(inertia.mass))
            levers.append(np.array(inertia.lever))
            inertias.append(np.array(inertia.inertia))
        frame = model.frames[arm.tip_frame_id]
        if not 1 <= frame.parentJoint < model.njoints:
            raise ValueError("the tip frame is not carried by a joint of the chain")
        arrays = [
            np.array(rotations),
            np.array(translations),
            np.array(axes),
            np.array(masses),
            np.array(levers),
            np.array(inertias),
        ]
        tip_rotation = np.array(frame.placement.rotation)
        tip_translation = np.array(frame.placement.translation)
        for array in (*arrays, tip_rotation, tip_translation):
            array.setflags(write=False)
        return cls(
            *arrays,
            tip_joint=int(frame.parentJoint) - 1,
            tip_rotation=tip_rotation,
            tip_translation=tip_translation,
            task_axes=tuple(arm.task_axes),
        )

    # --- kinematics ----------------------------------------------------------------------
    def _check(self, q: np.ndarray) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.ndim != 2 or q.shape[1] != self.n:
            raise ValueError(f"q must have shape (N, {self.n}), got {q.shape}")
        return q

    def frames_t(
        self, q_t: np.ndarray, count: int, spin_last: bool = True
    ) -> tuple[np.ndarray, np.ndarray]:
        """World rotations (count×3×3×N) and origins (3×count×N) [m] of the first ``count``
        joint frames, for configurations q_t (n×N) [rad]. Without ``spin_last`` the last
        rotation leaves out its own joint's turn: right for every vector along that joint's
        axis (its axis, a tip on it), and one numpy pass cheaper."""
        N = q_t.shape[1]
        R = np.empty((count, 3, 3, N))
        p = np.empty((3, count, N))
        c = np.cos(q_t[:count])
        s = np.sin(q_t[:count])
        # (sin, −sin) of the ±z joints, signed by the axis: A Rz(θ) = c A + s A [[0,-1],[1,0]]
        swap = np.stack((s, -s), axis=1) * self._z_sign[:count, None, None]  # count×2×N
        for i in range(count):
            if i == 0:  # the parent frame is the world
                A = np.broadcast_to(self.rotations[0][:, :, None], (3, 3, N))
                p[:, 0] = self.translations[0][:, None]
            else:
                # [R_{i-1} R_i^0 | R_{i-1} t_i]: row a of R_{i-1} (3×N) times [R_i^0 | t_i]
                At = self._placements[i] @ R[i - 1]  # 3×4×N
                np.add(p[:, i - 1], At[:, 3], out=p[:, i])
                A = At[:, :3]
            if i == count - 1 and not spin_last:
                R[i] = A
            elif self._z_sign[i] != 0.0:  # about ±z, the common case: mix columns 0 and 1
                np.multiply(A[:, :2], c[i], out=R[i, :, :2])
                R[i, :, :2] += A[:, 1::-1] * swap[i]
                R[i, :, 2] = A[:, 2]
            else:  # Rodrigues: A Rot(a, θ) = A + sin θ A K + (1 − cos θ) A K²
                x, y, z = self.axes[i]
                K = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
                R[i] = A + s[i] * (K.T @ A) + (1.0 - c[i]) * ((K @ K).T @ A)
        return R, p

    def _axes_t(self, R: np.ndarray) -> np.ndarray:
        """World joint axes zᵢ = Rᵢ aᵢ (3×count×N) of the frames ``R`` (count×3×3×N)."""
        count = R.shape[0]
        sign = self._z_sign[:count]
        if np.all(sign == 1.0):  # every axis +z: the third columns
            return np.moveaxis(R[:, :, 2], 0, 1)
        z = np.empty((3, count, R.shape[-1]))
        for i in range(count):
            z[:, i] = sign[i] * R[i, :, 2] if sign[i] != 0.0 else self.axes[i] @ R[i]
        return z

    def _tip_jacobian_t(
        self, R: np.ndarray, p: np.ndarray, z: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Tip (m×N) [m] and position Jacobian (m×n×N) [m/rad] from the joint frames."""
        t = self.tip_joint
        tip = p[:, t] + self.tip_translation @ R[t]
        J = np.zeros((3, self.n, tip.shape[-1]))
        J[:, : t + 1] = _cross(z[:, : t + 1], tip[:, None, :] - p[:, : t + 1])
        rows = list(self.task_axes)
        return tip[rows], J[rows]

    def tip_and_jacobian_t(self, q_t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Tip position (m×N) [m] and position Jacobian J (m×n×N) [m/rad] in the task axes, for
        configurations q_t (n×N) [rad] (the batch last)."""
        R, p = self.frames_t(q_t, self.tip_joint + 1, spin_last=not self._tip_on_axis)
        return self._tip_jacobian_t(R, p, self._axes_t(R))

    def state_t(self, q_t: np.ndarray) -> ChainState:
        """Joint axes, body inertias, tip, J and H at q_t (n×N) [rad] (:class:`ChainState`).

        H by composite bodies: with Cₖ the bodies k…n−1, of mass Mₖ, first moment sₖ = Σ mᵢcᵢ
        and inertia Jₖ about the world origin, a unit rate of joint k gives Cₖ the linear
        momentum Lₖ = zₖ × (sₖ − Mₖ pₖ) and the angular momentum about the origin
        aₖ = Jₖ zₖ − sₖ × (zₖ × pₖ); H_jk = zⱼ · aₖ + (pⱼ × zⱼ) · Lₖ for j ≤ k (H symmetric).
        """
        n = self.n
        R, p = self.frames_t(q_t, n)
        z = self._axes_t(R)
        m = self.masses
        com = p + np.einsum("kabn,kb->akn", R, self.levers)  # 3×n×N
        # each body's inertia about the origin, world axes: Rᵢ Iᵢ Rᵢᵀ + mᵢ (|cᵢ|² I − cᵢ cᵢᵀ)
        rotated = np.einsum("kabn,kbc->kacn", R, self.inertias)
        inertia = np.einsum("kacn,kdcn->kadn", rotated, R)
        first = m[None, :, None] * com  # mᵢ cᵢ
        inertia -= np.einsum("akn,dkn->kadn", first, com)
        square = np.einsum("akn,akn->kn", first, com)
        for a in range(3):
            inertia[:, a, a] += square
        # suffix sums over the bodies k…n−1: a product with an upper triangle of ones (einsum,
        # not BLAS: a large enough matrix product starts BLAS threads, whose spinning costs CPU)
        composite = np.einsum("ik,kabn->iabn", self._suffix, inertia)
        composite_first = np.einsum("ik,akn->ain", self._suffix, first)
        zp = _cross(z, p)
        linear = _cross(z, composite_first) - self._suffix_mass[None, :, None] * zp
        angular = np.einsum("kabn,bkn->akn", composite, z) - _cross(composite_first, zp)
        G = np.einsum("ajn,akn->jkn", z, angular) - np.einsum("ajn,akn->jkn", zp, linear)
        t = self.tip_joint
        tip = p[:, t] + self.tip_translation @ R[t]
        J = np.zeros((3, n, tip.shape[-1]))
        J[:, : t + 1] = _cross(z[:, : t + 1], tip[:, None, :] - p[:, : t + 1])
        return ChainState(
            z=z, zp=zp, first=first, inertia=inertia, tip=tip, J=J, H=G[_mirror(n)]
        )

    def dynamics_t(self, q_t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """H (n×n×N) [kg m²], tip (m×N) [m] and J (m×n×N) [m/rad] at q_t (n×N) [rad]
        (:meth:`state_t`)."""
        state = self.state_t(q_t)
        rows = list(self.task_axes)
        return state.H, state.tip[rows], state.J[rows]

    def tip_and_jacobian(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Tip position (N×m) [m] and its position Jacobian J (N×m×n) [m/rad] in the task axes."""
        tip, J = self.tip_and_jacobian_t(self._check(q).T)
        return tip.T, np.moveaxis(J, -1, 0)

    def tip_pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World rotation (N×3×3) and position (N×3) [m] of the tip frame."""
        t = self.tip_joint
        R, p = self.frames_t(self._check(q).T, t + 1)
        rotation = self.tip_rotation.T @ R[t]  # R_t R_tip, row by row
        position = p[:, t] + self.tip_translation @ R[t]
        return np.moveaxis(rotation, -1, 0), position.T

    def dynamics(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """H (N×n×n) [kg m²], tip position (N×m) [m] and J (N×m×n) [m/rad] at q (N×n) [rad]."""
        H, tip, J = self.dynamics_t(self._check(q).T)
        return np.moveaxis(H, -1, 0), tip.T, np.moveaxis(J, -1, 0)


@functools.cache
def _mirror(n: int) -> tuple[np.ndarray, np.ndarray]:
    """The index pair (min(j, k), max(j, k)) over an n×n grid: mirrors an upper triangle."""
    j, k = np.indices((n, n))
    rows, cols = np.minimum(j, k), np.maximum(j, k)
    rows.setflags(write=False)
    cols.setflags(write=False)
    return rows, cols


_NEXT, _AFTER = np.array([1, 2, 0]), np.array([2, 0, 1])


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b over the first axis (numpy's ``cross`` costs several times more at these sizes)."""
    return a[_NEXT] * b[_AFTER] - a[_AFTER] * b[_NEXT]
