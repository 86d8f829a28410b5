"""When the impact control law is applied: the controller's contact gate, as one object that the
controller node, the in-process lockstep loop and the sampled models all step.

``always``: damping from the first sample on. ``on_contact`` (the controller's default): zero
damping until a sample whose wall force exceeds the threshold, then damping until the tip has
been out of contact for ``release_time``. The gate sees the wall only at the samples, so the
first sample in contact comes up to one control period after the contact's onset (the detection
delay; :mod:`impact_dynamics.conditions`). Gravity compensation is not gated: the controller
sends it whatever the gate says (:func:`.held_command.held_command`).
"""

from __future__ import annotations

import math

from ..conditions import ACTIVATIONS


class ContactGate:
    """The controller's contact gate (see the module).

    Times are the samples' stamps [s], so the gate follows simulated time in lockstep; a stamp
    earlier than the last one (a simulator reset) starts the gate over.

    Args:
        activation: ``on_contact`` or ``always``.
        contact_force_threshold: wall force magnitude above which the tip is in contact [N].
        release_time: time out of contact after which control stops [s].

    Raises:
        ValueError: unknown activation or negative/non-finite threshold or time.
    """

    def __init__(
        self, activation: str, contact_force_threshold: float, release_time: float
    ) -> None:
        if activation not in ACTIVATIONS:
            raise ValueError(f"activation must be one of {ACTIVATIONS}, got {activation!r}")
        for name, value in (
            ("contact_force_threshold", contact_force_threshold),
            ("release_time", release_time),
        ):
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} must be finite and >= 0, got {value!r}")
        self.activation = activation
        self.threshold = float(contact_force_threshold)
        self.release_time = float(release_time)
        self.reset()

    def with_activation(self, activation: str) -> ContactGate:
        """A new gate of ``activation`` with this one's threshold and release time (free
        motion: it starts over).

        Raises:
            ValueError: unknown activation.
        """
        return ContactGate(activation, self.threshold, self.release_time)

    def reset(self) -> None:
        """Forget every contact (free motion)."""
        self.active = self.activation == "always"
        self._last_contact: float | None = None
        self._last_t = -math.inf

    def in_contact(self, force_norm: float) -> bool:
        """True when the wall force magnitude [N] is above the threshold."""
        return force_norm > self.threshold

    def update(self, contact: bool, t: float) -> bool:
        """Advance to time ``t`` [s] with the current contact flag; return whether active."""
        if t < self._last_t:
            self.reset()
        self._last_t = t
        if self.activation == "always":
            return True
        if contact:
            self._last_contact = t
            self.active = True
        elif self.active and (
            self._last_contact is None or t - self._last_contact > self.release_time
        ):
            self.active = False
        return self.active
