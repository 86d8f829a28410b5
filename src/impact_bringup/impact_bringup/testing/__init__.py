"""The suite's pytest plugin (entry point ``pytest11``: ``impact_suite``): the ``impact_rig``
fixture, a factory of :class:`~impact_bringup.testing.rig.ImpactRig` (a lockstep simulator, the
planner and the controller in a private rclpy context, spun by the executor you name).
``pytest -p impact_bringup.testing`` or ``pytest_plugins = ["impact_bringup.testing"]`` load it
explicitly; :mod:`.rig` says how to use it."""

from impact_bringup.testing.executors import EXECUTOR_NAMES, make_executor
from impact_bringup.testing.rig import TIMEOUT, Impact, ImpactRig, impact_rig

__all__ = ["EXECUTOR_NAMES", "TIMEOUT", "Impact", "ImpactRig", "impact_rig", "make_executor"]
