"""Test your own code against the suite in pytest: a lockstep simulator and the planner in-process.

Installed with the suite as a pytest plugin (entry point ``pytest11``: ``impact_suite``), so
its fixtures need no import; ``pytest -p impact_bringup.testing`` or ``pytest_plugins =
["impact_bringup.testing"]`` in a ``conftest.py`` load it explicitly. Fixtures:

- ``impact_rig``: a factory of :class:`ImpactRig` — a private rclpy context on a free DDS
  domain of its own (none another graph of the machine uses) with the simulator (lockstep: it
  steps only on the command of each state, paused between impacts), the planner, the suite's
  controller (or none: bring your own node), and a probe, all spun by the executor you name;
  torn down after the test.

A whole test of a controller, ours or yours::

    def test_damping_reduces_the_impact(impact_rig):
        rig = impact_rig(controller={"h1": 5.0})  # the controller's default gate
        plan = rig.plan(contact_point=(2.0, 0.0), wall_normal=(-1.0, 0.0), h1=5.0)
        impact = rig.impact(plan.configuration.position, duration=0.3)
        assert impact.timeout_steps == 0
        assert impact.peak_penetration < 0.3e-3  # undamped: 0.668 mm

For your own node: ``rig = impact_rig(controller=None)``, then ``rig.add(MyNode(context=
rig.context))``; it must answer each ``/joint_states`` message with a ``/joint_commands``
JointState stamped with that state's stamp.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
import rclpy
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy

from impact_bringup.graph.discovery_profile import with_discovery_profile
from impact_bringup.graph.suite import PAIRED, container_process, ros_arg_value
from impact_bringup.testing.executors import make_executor
from impact_common.background import Spinner, wait_for
from impact_common.domains import lease_free_domain
from impact_common.hot_path import HotPath
from impact_common.processes import NodeProcess
from impact_control.controller_node import ImpactControllerNode
from impact_interfaces.msg import ContactState
from impact_interfaces.srv import PlanImpact, ResetSimulation
from impact_planner.planner_node import ImpactPlannerNode
from impact_sim.simulator_node import SimulatorNode

#: Wall seconds a rig waits for an answer or a run before it fails the test.
TIMEOUT = 60.0
_RECORD_QOS = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)


def _ns(stamp: Any) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


@dataclass
class Impact:
    """One impact: the contact states from the reset on and what they say.

    Attributes:
        contacts: every ContactState from the reset state to the end of the run, by stamp.
        peak_penetration: the deepest penetration within any step [m].
        peak_force: the largest wall force within any step [N].
        timeout_steps: steps taken with zero torque for want of a command (lockstep: 0).
        stalls: waits for a command longer than the simulator's lockstep_timeout.
        wall_time: wall seconds from the reset call to the last state [s].
    """

    contacts: list[ContactState]
    peak_penetration: float
    peak_force: float
    timeout_steps: int
    stalls: int
    wall_time: float


class _Probe(Node):
    """Calls the planner and the reset; records /impact_sim/contact on a thread of its own (so
    that any executor keeps up with a lockstep run)."""

    def __init__(self, context: Context, namespace: str = "") -> None:
        super().__init__("impact_rig_probe", context=context, namespace=namespace)
        self.contacts: list[ContactState] = []
        self.hot_path = HotPath(self)
        self.hot_path.subscribe(
            ContactState, "impact_sim/contact", self.contacts.append, _RECORD_QOS
        )
        self.plan_client = self.create_client(PlanImpact, "plan_impact")
        self.reset_client = self.create_client(ResetSimulation, "impact_sim/reset")
        self.hot_path.start()

    def destroy_node(self) -> None:
        self.hot_path.stop()
        super().destroy_node()


class ImpactRig:
    """The simulator (lockstep), the planner and optionally the suite's controller, in-process
    (or each as a process of its own).

    Args:
        executor: an executor name (:func:`make_executor`).
        controller: the suite controller's parameters (``{}``: its defaults), or None for no
            controller (add your own with :meth:`add`).
        simulator: simulator parameters beyond the rig's (``mode`` is always lockstep).
        planner: planner parameters beyond the robot (e.g. its ``gravity``, which should be
            the simulator's and the controller's for its predictions to hold).
        robot: the arm of every node (``paper_3r``, ``planar_4r``, ``panda``).
        processes: start the suite's nodes as their executables (``ros2 run``), one process
            each, on the rig's domain; ``simulator``, ``planner`` and
            ``controller`` are then their :class:`~impact_common.processes.NodeProcess`.
            ``"paired"``: the simulator and the controller in one ``impact_container``
            process (both attributes are that process), the planner in its own.
            ``"external"``: the caller runs the nodes (e.g. one container of two arms); the
            rig brings only its probe (``simulator``, ``planner``, ``controller`` are None).
        log_dir: where the processes write their logs (default: inherit stdout).
        namespace: the namespace of every node of the rig (``/left``: its topics and
            services under ``/left``, so several rigs share one graph: give the second the
            first's ``domain``); empty: the root.
        domain: the DDS domain of the rig's graph; None (the default): a free private one of
            its own, held until :meth:`close` (:func:`impact_common.domains.lease_free_domain`,
            as the main job takes its own: no other rig, job, test or graph of this machine
            is on it), whatever ``ROS_DOMAIN_ID`` says.

    Attributes:
        domain: the DDS domain the rig's nodes are on.
    """

    def __init__(
        self,
        executor: str = "single_threaded",
        *,
        controller: dict[str, Any] | None = None,
        simulator: dict[str, Any] | None = None,
        planner: dict[str, Any] | None = None,
        robot: str = "paper_3r",
        processes: bool | str = False,
        log_dir: Path | None = None,
        namespace: str = "",
        domain: int | None = None,
    ) -> None:
        if processes not in (False, True, "paired", "external"):
            raise ValueError(
                f"processes must be False, True, 'paired' or 'external', got {processes!r}"
            )
        self.namespace = namespace
        self._lease = lease_free_domain() if domain is None else None
        self.domain = self._lease.domain if self._lease is not None else int(domain)
        self.context = Context()
        try:
            rclpy.init(context=self.context, domain_id=self.domain)
        except BaseException:
            self._release()
            raise
        self._nodes: list[Node] = []
        self._stack = contextlib.ExitStack()  # the spinner
        self._processes = contextlib.ExitStack()
        try:
            arm = [Parameter("robot", value=robot)]
            sim = {"lockstep_timeout": 0.2, **(simulator or {}), "mode": "lockstep"}
            plan = {"robot": robot, **(planner or {})}
            if processes == "external":
                self.simulator = self.planner = self.controller = None
            elif processes:
                self._start_processes(robot, sim, controller, plan, log_dir, processes == "paired")
            else:
                self._make_nodes(arm, sim, controller, plan)
            self.probe = _Probe(self.context, namespace)
            self.executor = make_executor(executor, self.context)
            for node in (self.simulator, self.planner, self.controller, self.probe):
                if isinstance(node, Node):
                    self.add(node)
            self._stack.enter_context(Spinner(self.executor))
            for client in (self.probe.plan_client, self.probe.reset_client):
                if not wait_for(client.service_is_ready, TIMEOUT):
                    raise TimeoutError(f"{client.srv_name} never matched")
        except BaseException:
            self.close()
            raise

    def _start_processes(
        self,
        robot: str,
        sim: dict[str, Any],
        controller: dict[str, Any] | None,
        planner: dict[str, Any],
        log_dir: Path | None,
        paired: bool = False,
    ) -> None:
        def start(package: str, executable: str, values: dict[str, Any]) -> NodeProcess:
            args = [a for k, v in values.items() for a in ("-p", f"{k}:={ros_arg_value(v)}")]
            args += ["-r", f"__ns:={self.namespace}"] if self.namespace else []
            log = None if log_dir is None else Path(log_dir) / f"{executable}.log"
            return self._processes.enter_context(
                NodeProcess(package, executable, args, env=env, log_path=log)
            )

        # the rig's domain; the suite's discovery profile, as the main job's nodes get (the
        # rest: the caller's)
        env = with_discovery_profile({**os.environ, "ROS_DOMAIN_ID": str(self.domain)})

        if paired and controller is not None:
            self.planner = start("impact_planner", "impact_planner", planner)
            folder = Path(
                log_dir
                if log_dir is not None
                else self._processes.enter_context(tempfile.TemporaryDirectory())
            )
            overrides = {
                "impact_sim": {"robot": robot, **sim},
                "impact_controller": {"robot": robot, **controller},
            }
            pair = container_process(
                PAIRED,
                overrides,
                folder / "pair.params.yaml",
                env=env,
                log_path=None if log_dir is None else folder / "impact_container.log",
                namespace=self.namespace,
            )
            self.simulator = self.controller = self._processes.enter_context(pair)
            return
        self.simulator = start("impact_sim", "simulator", {"robot": robot, **sim})
        self.planner = start("impact_planner", "impact_planner", planner)
        self.controller = (
            None
            if controller is None
            else start("impact_control", "impact_controller", {"robot": robot, **controller})
        )

    def _make_nodes(
        self,
        arm: list[Parameter],
        sim: dict[str, Any],
        controller: dict[str, Any] | None,
        planner: dict[str, Any],
    ) -> None:
        self.simulator = SimulatorNode(
            context=self.context,
            namespace=self.namespace,
            parameter_overrides=arm + [Parameter(k, value=v) for k, v in sim.items()],
        )
        self.planner = ImpactPlannerNode(
            context=self.context,
            namespace=self.namespace,
            parameter_overrides=[Parameter(k, value=v) for k, v in planner.items()],
        )
        self.controller = (
            None
            if controller is None
            else ImpactControllerNode(
                context=self.context,
                namespace=self.namespace,
                parameter_overrides=arm + [Parameter(k, value=v) for k, v in controller.items()],
            )
        )

    def add(self, node: Node) -> Node:
        """Spin ``node`` (built with ``context=rig.context``) with the rig; destroyed with it."""
        self._nodes.append(node)
        self.executor.add_node(node)
        return node

    def _call(self, client: Any, request: Any) -> Any:
        future = client.call_async(request)
        if not wait_for(future.done, TIMEOUT, period=0.001):
            raise TimeoutError(f"{client.srv_name}: no answer within {TIMEOUT:.0f} s")
        return future.result()

    def plan(
        self,
        contact_point: Sequence[float],
        wall_normal: Sequence[float],
        criterion: str = "",
        **fields: float | str,
    ) -> PlanImpact.Response:
        """Call /plan_impact (fields: ``h1``, ``h2``, ``approach_speed``, ``activation``, ...).

        Raises:
            AssertionError: the planner refused (its message says why).
        """
        request = PlanImpact.Request(criterion=criterion, **fields)
        for vector, values in (
            (request.contact_point, contact_point),
            (request.wall_normal, wall_normal),
        ):
            for axis, value in zip("xyz", values, strict=False):
                setattr(vector, axis, float(value))
        response = self._call(self.probe.plan_client, request)
        assert response.success, response.message
        return response

    def impact(
        self,
        position: Sequence[float],
        duration: float,
        approach_speed: float = 0.1,
        wall: tuple[Sequence[float], Sequence[float]] | None = None,
    ) -> Impact:
        """Reset the simulator at ``position`` [rad] with the net-only approach at
        ``approach_speed`` [m/s], run ``duration`` [s] of sim time, return the impact.
        ``wall``: (point [m], outward normal) to move the wall to first (None: where it is).

        Raises:
            AssertionError: the reset was refused.
            TimeoutError: the run did not end within :data:`TIMEOUT` wall seconds.
        """
        request = ResetSimulation.Request(approach_speed=float(approach_speed))
        request.state.position = [float(v) for v in position]
        if wall is not None:
            request.move_wall = True
            for vector, values in zip((request.wall_point, request.wall_normal), wall, strict=True):
                for axis, value in zip("xyz", values, strict=False):
                    setattr(vector, axis, float(value))
        request.run_duration = float(duration)
        started = time.monotonic()
        response = self._call(self.probe.reset_client, request)
        assert response.success, response.message
        start = _ns(response.header.stamp)
        end = start + round(duration * 1e9)
        contacts = self.probe.contacts
        if not wait_for(
            lambda: bool(contacts) and _ns(contacts[-1].header.stamp) >= end, TIMEOUT, 0.001
        ):
            raise TimeoutError(f"the run did not reach t = {end * 1e-9:.3f} s in {TIMEOUT:.0f} s")
        wall_time = time.monotonic() - started
        window = [c for c in list(contacts) if start <= _ns(c.header.stamp) <= end]
        first, last = window[0], window[-1]
        return Impact(
            contacts=window,
            peak_penetration=max(c.peak_penetration for c in window),
            peak_force=max(c.peak_force for c in window),
            timeout_steps=last.timeout_steps - first.timeout_steps,
            stalls=last.stalls - first.stalls,
            wall_time=wall_time,
        )

    def close(self) -> None:
        """Stop spinning, destroy every node, stop the processes, shut the context down."""
        self._stack.close()
        executor = getattr(self, "executor", None)
        if executor is not None:
            executor.shutdown()
        for node in reversed(self._nodes):
            node.destroy_node()
        self._nodes.clear()
        self._processes.close()
        rclpy.try_shutdown(context=self.context)
        self._release()

    def _release(self) -> None:
        """Let another graph take the rig's domain (its own lease only)."""
        if self._lease is not None:
            self._lease.release()
            self._lease = None


@pytest.fixture
def impact_rig() -> Iterator[Callable[..., ImpactRig]]:
    """A factory of :class:`ImpactRig` (same arguments); every rig made is closed after the
    test."""
    made: list[ImpactRig] = []

    def make(*args: Any, **kwargs: Any) -> ImpactRig:
        rig = ImpactRig(*args, **kwargs)
        made.append(rig)
        return rig

    yield make
    for rig in made:
        rig.close()
