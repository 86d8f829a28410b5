"""Benchmark of the impact controller (issue 7): each figure beside its floor, same run.

    python bench/bench_control.py [--quick]      (inside scripts/env.sh)

Rows:

- control-law compute per cycle (:meth:`ImpactControlLaw.compute`: H⁻¹, J, J_H⁺, split,
  saturation, a_x and masses) vs the raw Pinocchio calls it needs, and vs a straightforward
  numpy version of the same law built from ``impact_dynamics``' numpy functions.

The cross-process figures (latency vs a bare echo node, realtime commands/s, lockstep rates,
resident memory) are in ``bench/bench_system.py``.
"""

from __future__ import annotations

import sys

import numpy as np
from bench_common import cli, time_per_call


# --- control law -----------------------------------------------------------------------------
def _straightforward_law(arm, q, dq, kd, h1, h2, limits, u):
    """The same cycle with impact_dynamics' numpy functions and a numpy saturation."""
    from impact_dynamics import (
        damping_map,
        effective_damping,
        effective_mass_free,
        effective_mass_locked,
        operational_inertia,
        scaled_damping_torque,
    )

    kin = arm.kinematics(q)
    op = operational_inertia(kin.J, kin.H_inv, allow_damping=True)
    split = scaled_damping_torque(kd, dq, kin.J, op.J_H_pinv, h1, h2)
    net, null = split.net, split.null
    alpha = min(1.0, float(np.min(limits / np.maximum(np.abs(net), 1e-300))))
    if alpha < 1.0:
        tau = alpha * net
    else:
        with np.errstate(divide="ignore", invalid="ignore"):
            hi = np.where(null > 0, (limits - net) / null, np.inf)
            lo = np.where(null < 0, (-limits - net) / null, np.inf)
        beta = float(np.clip(np.min(np.minimum(hi, lo)), 0.0, 1.0))
        tau = net + beta * null
    A = damping_map(kin.J, kin.H_inv, kd, op.J_H_pinv, h1)
    return (
        np.clip(tau, -limits, limits),
        effective_damping(A, u),
        effective_mass_free(op.M_inv, u),
        effective_mass_locked(op.M, u),
    )


def bench_law(quick: bool) -> list[dict]:
    import pinocchio as pin

    from impact_control.law import ImpactControlLaw
    from impact_dynamics import ArmModel, paper

    arm = ArmModel()
    law = ImpactControlLaw(arm, torque_limit=(1000.0,) * 3)
    q = np.radians(paper.TEST_Q_DEG)
    dq = [0.02, -0.06, 0.17]
    dq_np = np.array(dq)
    kd = np.array(law.kd)
    limits = np.array(law.torque_limit)
    u = np.array([1.0, 0.0])
    n = 2000 if quick else 20000
    model, data, frame = arm.model, arm.data, arm.tip_frame_id

    def raw() -> None:
        pin.computeMinverse(model, data, q)
        pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL_WORLD_ALIGNED)

    t_law = time_per_call(lambda: law.compute(q, dq), n)
    t_raw = time_per_call(raw, n)
    t_np = time_per_call(
        lambda: _straightforward_law(arm, q, dq_np, kd, 1.0, 1.0, limits, u), n // 4
    )
    # the two versions agree (otherwise the comparison is meaningless)
    ref = _straightforward_law(arm, q, dq_np, kd, 1.0, 1.0, limits, u)
    np.testing.assert_allclose(law.compute(q, dq).tau_command, ref[0], rtol=1e-9)
    return [
        {
            "figure": "control-law compute per cycle",
            "value": t_law * 1e6,
            "unit": "us",
            "floor": "raw Pinocchio computeMinverse + computeFrameJacobian",
            "floor_value": t_raw * 1e6,
            "target": "<= 30 us",
            "met": t_law * 1e6 <= 30.0,
        },
        {
            "figure": "speed-up of the law vs a straightforward numpy version",
            "value": t_np / t_law,
            "unit": "x",
            "floor": "numpy version per cycle [us]",
            "floor_value": t_np * 1e6,
            "target": ">= 2x",
            "met": t_np / t_law >= 2.0,
        },
    ]


def run(quick: bool = False) -> list[dict]:
    """All rows of the controller benchmark."""
    return bench_law(quick)


if __name__ == "__main__":
    sys.exit(cli(run))
