"""The damping correcting torque and its net/null split (paper Section 3.4, eqs. 16–20)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TorqueSplit:
    """A joint torque split into net and null parts (eq. 17), each [N m].

    Attributes:
        net: Jᵀ J_H⁺ᵀ τ: the part that accelerates the tip (τ_Dp).
        null: (I − Jᵀ J_H⁺ᵀ) τ: the part that leaves the tip unaccelerated (τ_Dh).
    """

    net: np.ndarray
    null: np.ndarray

    @property
    def total(self) -> np.ndarray:
        """net + null [N m]."""
        return self.net + self.null


def damping_torque(kd: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """τ_D = K_D (θ̇_d − θ̇) = −K_D θ̇ with θ̇_d = 0 (eq. 16) [N m].

    Args:
        kd: diagonal of K_D [N m s/rad] (n values) or the full n×n matrix.
        dq: joint rates θ̇ [rad/s].
    """
    kd = np.asarray(kd, dtype=float)
    dq = np.asarray(dq, dtype=float)
    return -(kd @ dq) if kd.ndim == 2 else -(kd * dq)


def split_net_null(tau: np.ndarray, J: np.ndarray, J_H_pinv: np.ndarray) -> TorqueSplit:
    """Split τ into τ_p = Jᵀ J_H⁺ᵀ τ and τ_h = τ − τ_p (eq. 17).

    Args:
        tau: joint torque, n [N m].
        J: m×n tip Jacobian [m/rad].
        J_H_pinv: n×m inertia-weighted pseudoinverse H⁻¹ Jᵀ M (eq. 6) [rad/m].
    """
    tau = np.asarray(tau, dtype=float)
    net = J.T @ (J_H_pinv.T @ tau)
    return TorqueSplit(net=net, null=tau - net)


def scaled_damping_torque(
    kd: np.ndarray,
    dq: np.ndarray,
    J: np.ndarray,
    J_H_pinv: np.ndarray,
    h1: float,
    h2: float,
) -> TorqueSplit:
    """The scaled damping torque of eqs. 18–20, returned as its two scaled parts [N m].

    τ̃_Dp = h1 τ_Dp (eq. 18), τ̃_Dh = h2 τ_Dh (eq. 19), τ̃_D = τ̃_Dp + τ̃_Dh (eq. 20) is ``.total``.
    """
    split = split_net_null(damping_torque(kd, dq), J, J_H_pinv)
    return TorqueSplit(net=h1 * split.net, null=h2 * split.null)
