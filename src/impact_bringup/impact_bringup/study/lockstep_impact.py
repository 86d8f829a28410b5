"""One lockstep impact in one process: the simulator's stepper and the controller's law, no DDS.

What the main job's node pair does over ``/joint_states``, ``/wall/wrench`` and
``/joint_commands`` in lockstep (:mod:`impact_sim.lockstep`), here as one loop over the very
objects the nodes run:

1. the simulator resets to (θ, θ̇) — the net-only approach θ̇ = J_H⁺ v₀ u of eq. 30 unless given,
   checked by :func:`impact_sim.reset.validate_reset` — as a step of its own (the reset state
   gets a stamp of its own, :meth:`impact_sim.stepper.Stepper.reset`);
2. at every state k the wall force of that instant reaches the controller first (the node
   publishes the wrench before the joint state), its :class:`impact_control.law.ContactGate`
   updates on the state's stamp and :class:`impact_control.law.ImpactControlLaw` computes the
   command (eqs. 16–20, net-first saturation), the gravity compensation alone while the gate is
   closed;
3. the stepper integrates the period k → k+1 with that torque held (zero-order hold, eq. 21 with
   the wall force, RK4 substeps) and reports the peak within the step.

The measured metrics are the job's: :func:`impact_bringup.metrics.impact_metrics` on the same
samples the simulator's ContactState carries (within-step peaks and crossings), on a clock that
starts at the reset state. No rclpy import here: a study runs thousands of these as independent
tasks (:mod:`impact_bringup.study.case`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from impact_bringup.metrics import ImpactMetrics, impact_metrics
from impact_control.law import ContactGate, ImpactControlLaw
from impact_sim.reset import validate_reset
from impact_sim.stepper import DivergenceError, Stepper


@dataclass(frozen=True)
class LockstepImpact:
    """One simulated impact of the stepper and the law in lockstep.

    Attributes:
        metrics: peak penetration [m], its time [s], peak force [N], contact duration [s].
        saturated_steps: control cycles whose torque the saturation scaled.
        steps: periods integrated.
        diverged: the stepper's divergence message, "" when it did not diverge.
    """

    metrics: ImpactMetrics
    saturated_steps: int
    steps: int
    diverged: str = ""


def lockstep_impact(
    stepper: Stepper,
    law: ImpactControlLaw,
    gate: ContactGate,
    q: np.ndarray,
    dq: np.ndarray | None = None,
    *,
    approach_speed: float,
    duration: float,
    stop_after_separation: bool = True,
) -> LockstepImpact:
    """Reset ``stepper`` at θ = ``q`` [rad] and run ``duration`` [s] with ``law`` in lockstep.

    Args:
        stepper: the simulator's integrator, its wall already placed (its state is replaced).
        law: the controller's law with its gains (h1, h2, K_D, torque limits).
        gate: the controller's contact gate (reset here: a new impact starts in free motion).
        q: joint angles [rad]; dq: joint rates [rad/s], or None for the net-only approach at
            ``approach_speed`` [m/s] along u = −n (eq. 30).
        duration: the window [s] after the reset, as the job records it.
        stop_after_separation: end the window at the first step after the tip left the wall
            (the first impact's metrics are then complete; later contacts are not looked for).

    Raises:
        ValueError: the reset is refused (limits, tip inside the wall, singular), or the tip
            never touched the wall in the window.
    """
    q0, dq0 = validate_reset(stepper.arm, stepper.wall, q, dq, approach_speed)
    stepper.reset(q0, dq0)
    gate.reset()
    n_steps = max(3, round(duration / stepper.period))
    t0 = stepper.time
    normal = tuple(float(v) for v in stepper.wall.normal)
    # the samples of the simulator's ContactState: the reading and the within-step peak
    t, x, f, rate = (np.full(n_steps + 1, math.nan) for _ in range(4))
    peak, peak_t, peak_f, onset, separation = (np.full(n_steps + 1, math.nan) for _ in range(5))
    saturated = 0
    diverged = ""
    last = n_steps
    for k in range(n_steps + 1):
        reading = stepper.reading()
        step = stepper.step_peak()
        t[k], x[k], f[k], rate[k] = (
            stepper.time - t0,
            reading.penetration,
            reading.normal_force,
            reading.normal_velocity,
        )
        peak[k], peak_t[k], peak_f[k] = step.penetration, step.time - t0, step.force
        onset[k], separation[k] = step.onset_time - t0, step.separation_time - t0
        if k == n_steps or diverged:
            last = k
            break
        if stop_after_separation and k > 2 and math.isfinite(separation[k]):
            last = k
            break
        # the controller: the wrench of this instant, then the state (the nodes' order)
        contact = gate.in_contact(math.sqrt(sum(c * c for c in reading.force)))
        active = gate.update(contact, stepper.time)
        out = law.compute(stepper.q, stepper.dq.tolist(), normal)
        saturated += bool(active and out.saturation.saturated)
        try:
            stepper.step(np.asarray(out.command(active)))
        except DivergenceError as exc:
            diverged = str(exc)
    rows = slice(0, last + 1)
    metrics = impact_metrics(
        t[rows],
        x[rows],
        f[rows],
        rate=rate[rows],
        step_peaks=(peak[rows], peak_t[rows], peak_f[rows]),
        step_crossings=(onset[rows], separation[rows]),
    )
    return LockstepImpact(metrics, saturated, last, diverged)
