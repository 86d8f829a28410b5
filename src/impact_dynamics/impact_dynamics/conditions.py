"""One record of an impact's conditions: the wall, the approach and the controller as it runs.

Every prediction and every plan is for the controller the user runs, not for an idealised one
(DESIGN.md, physics conventions). :class:`ImpactConditions` holds everything besides the arm and
the contact configuration that decides an impact, and the planner request, the main job, the
study and the models all take it:

- the wall and the approach: K_e [N/m] and v₀ [m/s] (eq. 35);
- the law (eqs. 16–20): K_D [N m s/rad] (None: the arm's, or the planner's, own), h1, h2;
- the loop: the control period T [s] (the torque is held over it; 0: the continuous law of the
  paper's analysis), the torque limits [N m] (``None``: no limit) of the net-first saturation;
- the gate (:class:`.law.gate.ContactGate`): ``activation`` (``on_contact``, the controller's
  default: zero damping until the first sample whose wall force exceeds
  ``contact_force_threshold`` [N], released after ``release_time`` [s] out of contact;
  ``always``: damping from the first sample on) and the contact's onset phase;
- gravity [m/s²] in the world, which the controller compensates with G(θ) held over each period,
  whether its gate is open or not (the suite's controller with its ``gravity`` parameter set as
  the simulator's).

The onset phase φ ∈ [0, 1) says where in a control period the contact begins: the last sample
before it came φ T earlier, so the first sample that can see the wall comes (1 − φ) T after the
onset. φ = 0 (the default) is the worst case and what the suite's simulator does: its impacts
begin exactly at a sample, which sees zero force, so a whole period is undamped under
``on_contact``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

from .model import paper

#: The controller's gate modes; the first is its default.
ACTIVATIONS: tuple[str, ...] = ("on_contact", "always")
DEFAULT_ACTIVATION = ACTIVATIONS[0]
#: The controller's defaults for its gate (``config/controller.yaml``).
DEFAULT_CONTACT_FORCE_THRESHOLD = 1.0  # [N]
DEFAULT_RELEASE_TIME = 0.05  # [s]
DEFAULT_CONTROL_PERIOD = 1e-3  # [s]
NO_GRAVITY: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class ImpactConditions:
    """What an impact is judged for besides the arm and its configuration (see the module).

    The indices of eqs. 33–37 use h1, K_e and v₀ only; the sampled models use all of it.

    Attributes:
        h1: net damping scale (eq. 18), in A = h1 J H⁻¹ K_D J_H⁺ (eq. 33).
        wall_stiffness: K_e [N/m], in c_x = K_e uᵀ M⁻¹ u (eq. 35).
        approach_speed: v₀ ≥ 0 [m/s], the tip's speed along u at contact (eq. 35's ẋ(0)).
        h2: null damping scale (eq. 19).
        kd: diagonal of K_D [N m s/rad]; None: the arm's (the planner's) own.
        control_period: T [s] of the held law; 0: the continuous law.
        torque_limit: per-joint limits [N m] of the saturation; None: no limit.
        activation: ``on_contact`` (the controller's default) or ``always``.
        contact_force_threshold: wall force [N] above which the gate sees contact.
        release_time: time out of contact after which the gate closes again [s].
        contact_phase: φ ∈ [0, 1), the onset's phase in the control period (0: worst case).
        gravity: gravity in the world [m/s²], compensated by the controller.
        force_limit: F_max [N] of the safe approach speed (NaN: none).
        joint_speed_limits: the joints' speed limits [rad/s] the net-only approach must keep
            (None: none), for the safe approach speed.
    """

    h1: float = paper.H1
    wall_stiffness: float = paper.WALL_STIFFNESS
    approach_speed: float = paper.APPROACH_SPEED
    h2: float = 1.0
    kd: tuple[float, ...] | None = None
    control_period: float = DEFAULT_CONTROL_PERIOD
    torque_limit: tuple[float, ...] | None = None
    activation: str = DEFAULT_ACTIVATION
    contact_force_threshold: float = DEFAULT_CONTACT_FORCE_THRESHOLD
    release_time: float = DEFAULT_RELEASE_TIME
    contact_phase: float = 0.0
    gravity: tuple[float, float, float] = NO_GRAVITY
    force_limit: float = math.nan
    joint_speed_limits: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        reason = self.problem()
        if reason:
            raise ValueError(reason)

    def problem(self) -> str | None:
        """Why these conditions are invalid, or None (checked at construction)."""
        if self.activation not in ACTIVATIONS:
            return f"activation must be one of {', '.join(ACTIVATIONS)}, got {self.activation!r}"
        for name in ("h1", "h2", "approach_speed", "control_period", "release_time"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0.0):
                return f"{name} must be finite and >= 0, got {value!r}"
        if not (math.isfinite(self.wall_stiffness) and self.wall_stiffness > 0.0):
            return f"wall_stiffness must be finite and > 0, got {self.wall_stiffness!r}"
        threshold = self.contact_force_threshold
        if not (math.isfinite(threshold) and threshold >= 0.0):
            return f"contact_force_threshold must be finite and >= 0, got {threshold!r}"
        if not (math.isfinite(self.contact_phase) and 0.0 <= self.contact_phase < 1.0):
            return f"contact_phase must be in [0, 1), got {self.contact_phase!r}"
        for name in ("kd", "torque_limit"):
            values = getattr(self, name)
            if values is not None and not all(math.isfinite(v) and v > 0.0 for v in values):
                return f"{name} must be finite values > 0, got {list(values)}"
        if len(self.gravity) != 3 or not all(math.isfinite(g) for g in self.gravity):
            return f"gravity must be 3 finite numbers [m/s^2], got {self.gravity!r}"
        if not (math.isnan(self.force_limit) or 0.0 < self.force_limit < math.inf):
            return f"force_limit must be > 0 N and finite (NaN: none), got {self.force_limit!r}"
        limits = self.joint_speed_limits
        if limits is not None and not all(v > 0.0 for v in limits):
            return f"joint_speed_limits must be > 0 rad/s (inf: none), got {list(limits)}"
        return None

    @property
    def held(self) -> bool:
        """True for the sampled law (control period > 0)."""
        return self.control_period > 0.0

    @property
    def has_gravity(self) -> bool:
        """True when gravity is not zero (the controller then compensates G(θ))."""
        return any(g != 0.0 for g in self.gravity)

    def with_values(self, **values: Any) -> ImpactConditions:
        """These conditions with some fields changed (``replace``; sequences of ``kd``,
        ``torque_limit`` and ``gravity`` become tuples of floats).

        Raises:
            ValueError: a changed value is invalid (:meth:`problem`).
        """
        for key in ("kd", "torque_limit", "gravity", "joint_speed_limits"):
            if values.get(key) is not None:
                values[key] = tuple(float(v) for v in values[key])
        return replace(self, **values)

    def as_dict(self) -> dict[str, Any]:
        """JSON-friendly dict (tuples as lists)."""
        return {
            key: list(value) if isinstance(value, tuple) else value
            for key, value in self.__dict__.items()
        }


#: The paper's conditions (Section 5: h1 = 1, K_e = 1e5 N/m, v₀ = 0.1 m/s; its analysis's
#: controller damps from the first instant: ``always``).
PAPER_CONDITIONS = ImpactConditions(activation="always")
