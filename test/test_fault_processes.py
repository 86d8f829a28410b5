"""Fault injection, process faults: kills and restarts of separate node processes, lost commands.

The nodes under test run as their own processes (started like ``ros2 run``, killed with SIGKILL
like a crash); an observer node in the test process watches the topics. Counts of cycles are
asserted, never durations. The lossy-command test runs the nodes in this process (lockstep,
deterministic) with a relay that drops a seeded fraction of the commands on a best-effort link.
"""

from __future__ import annotations

import math
import random
import threading
import time
from functools import partial
from pathlib import Path

import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from impact_bringup.graph.client import SuiteClient, SuiteError, wait_for_answer
from impact_common.processes import NodeProcess
from impact_common.testing import wait_for
from impact_control.controller_node import ImpactControllerNode
from impact_interfaces.msg import ContactState, ImpactControllerState
from impact_interfaces.srv import PlanImpact, ResetSimulation
from impact_sim.simulator_node import SimulatorNode

# wall-clock timing (realtime rates, timeouts, a loaded machine of its own): never beside
# another test (scripts/run_tests.py runs the serial ones after the parallel phase)
pytestmark = pytest.mark.serial

TIMEOUT = 60.0
QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
PICK_UP_CYCLES = 2000  # states between the restarted controller's first command and its torque:
# DDS discovery of its writer by the simulator's reader, measured up to 1.2 s on a loaded CI run
ALL_TOPICS = ("/joint_states", "/joint_commands", "/impact_sim/contact", "/impact_controller/state")


def stamp_ns(msg: object) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def finite(values) -> bool:
    return all(math.isfinite(v) for v in values)


class Observer(Node):
    """Keeps every message of the watched topics (reliable, deep queues: nothing is missed)."""

    def __init__(self, context, topics: tuple[str, ...] = ALL_TOPICS) -> None:
        super().__init__("fault_process_observer", context=context)
        self.lock = threading.Lock()
        self.states: list[JointState] = []
        self.commands: list[JointState] = []
        self.contacts: list[ContactState] = []
        self.controller: list[ImpactControllerState] = []
        for msg_type, topic, target in (
            (JointState, "/joint_states", self.states),
            (JointState, "/joint_commands", self.commands),
            (ContactState, "/impact_sim/contact", self.contacts),
            (ImpactControllerState, "/impact_controller/state", self.controller),
        ):
            if topic in topics:
                self.create_subscription(msg_type, topic, self._keep(target), QOS)

    def _keep(self, target: list):
        def keep(msg: object) -> None:
            with self.lock:
                target.append(msg)

        return keep

    def reset_simulator(self) -> None:
        """Start a new impact from the configured pose (/impact_sim/reset, resent if lost)."""
        client = self.create_client(ResetSimulation, "/impact_sim/reset")
        assert client.wait_for_service(timeout_sec=TIMEOUT)
        send = partial(client.call_async, ResetSimulation.Request(approach_speed=0.1))
        assert wait_for_answer(send(), TIMEOUT, "/impact_sim/reset", resend=send).success

    def count(self, target: list) -> int:
        with self.lock:
            return len(target)

    def last_contact(self) -> ContactState:
        with self.lock:
            return self.contacts[-1] if self.contacts else ContactState()

    def copy(self, target: list) -> list:
        with self.lock:
            return list(target)


@pytest.fixture
def observer_factory(ros_context, spinner_factory):
    """Make an Observer of the given topics, spun in its own executor."""

    def make(*topics: str) -> Observer:
        node = Observer(ros_context, topics or ALL_TOPICS)
        executor = SingleThreadedExecutor(context=ros_context)
        executor.add_node(node)
        spinner_factory(executor)
        return node

    return make


@pytest.fixture
def observer(observer_factory) -> Observer:
    return observer_factory()


def controller_process(tmp_path: Path, name: str, *args: str) -> NodeProcess:
    return NodeProcess(
        "impact_control",
        "impact_controller",
        list(args),
        log_path=tmp_path / f"{name}.log",
    )


def sim_process(tmp_path: Path, name: str, mode: str = "realtime") -> NodeProcess:
    # a soft wall: with damping the tip stays in it for seconds, long enough to kill the
    # controller in the middle of the impact
    return NodeProcess(
        "impact_sim",
        "simulator",
        [
            *("-p", f"mode:={mode}", "-p", "wall_stiffness:=100.0", "-p", "approach_speed:=0.1"),
            *("-p", "start_run_duration:=1e4"),  # lockstep: runs on from the start
        ],
        log_path=tmp_path / f"{name}.log",
    )


def torque_applied(states: list[JointState]) -> bool:
    return any(e != 0.0 for s in states for e in s.effort)


def test_controller_killed_mid_impact_then_restarted(observer_factory, tmp_path) -> None:
    """Realtime: SIGKILL while the tip is in the wall -> zero torque once the last command is
    older than command_timeout, steps go on; a new controller's torque arrives within a few."""
    observer = observer_factory("/joint_states", "/joint_commands", "/impact_sim/contact")
    # always-on control: torque from the first state, so "mid-impact" needs no timing luck
    first = controller_process(tmp_path, "controller1", "-p", "activation:=always")
    first.start()
    assert wait_for(lambda: observer.count_subscribers("/joint_states") >= 2, TIMEOUT)
    with sim_process(tmp_path, "sim") as sim:
        try:
            # the impact the simulator starts with is over before discovery settles: start a
            # new one once the loop is closed and the observer sees it
            assert wait_for(lambda: observer.count(observer.commands) > 50, TIMEOUT)
            observer.reset_simulator()
            assert wait_for(
                lambda: (
                    observer.last_contact().in_contact
                    and torque_applied(observer.copy(observer.states)[-50:])
                ),
                TIMEOUT,
            ), (observer.last_contact(), (tmp_path / "sim.log").read_text()[-1000:])
            first.kill()  # mid-impact: the tip is in the wall, the controller's torque applied
            killed = observer.last_contact()
        finally:
            first.stop()
        timeouts = killed.timeout_steps
        assert wait_for(
            lambda: (
                sum(stamp_ns(s) > stamp_ns(killed) for s in observer.copy(observer.states)) > 300
            ),
            TIMEOUT,
        ), "simulator stopped publishing"
        # the steps go on without commands: the timeouts grow (waited for: the observer's
        # contact reports may lag its joint states on a loaded machine)
        assert wait_for(
            lambda: observer.last_contact().timeout_steps > timeouts + 200, TIMEOUT
        ), f"it never timed out ({observer.last_contact().timeout_steps} vs {timeouts})"
        # read once the observer has taken every command the killed controller sent: none new
        # for half a second (on a loaded machine its last ones reach the observer late)
        seen = [observer.count(observer.commands), time.monotonic()]

        def quiet() -> bool:
            count = observer.count(observer.commands)
            if count != seen[0]:
                seen[:] = [count, time.monotonic()]
            return time.monotonic() - seen[1] > 0.5

        assert wait_for(quiet, TIMEOUT), "the killed controller's commands kept arriving"
        last_command = max(stamp_ns(c) for c in observer.copy(observer.commands))
        # every command, the state-timeout one included, is stamped with a state's stamp (the
        # state itself may reach the observer after its answer)
        assert wait_for(lambda: stamp_ns(observer.copy(observer.states)[-1]) >= last_command), (
            f"a command stamped {last_command * 1e-9:.3f} s, in the simulator's future"
        )
        # state k carries the torque of step k-1 -> k, held while the command is <= 5 ms old;
        # wait for the observer to have 100 of them (it may lag the simulator on a slow machine)

        def held_states() -> list[JointState]:
            return [s for s in observer.copy(observer.states) if stamp_ns(s) > last_command + 7e6]

        assert wait_for(lambda: len(held_states()) > 100, TIMEOUT), len(held_states())
        held = held_states()
        assert not torque_applied(held)
        assert all(finite((*s.position, *s.velocity)) for s in held)
        commands_before = observer.count(observer.commands)
        with controller_process(tmp_path, "controller2", "-p", "activation:=always") as second:

            def answers() -> list[JointState]:  # not its zero state-timeout command
                return [
                    c for c in observer.copy(observer.commands)[commands_before:] if any(c.effort)
                ]

            assert wait_for(lambda: bool(answers()), TIMEOUT)
            restart = min(stamp_ns(c) for c in answers())

            def picked_up() -> list[JointState]:
                return [
                    s
                    for s in observer.copy(observer.states)
                    if stamp_ns(s) > restart and torque_applied([s])
                ]

            assert wait_for(lambda: bool(picked_up()), TIMEOUT), (
                "the restarted controller's torque never reached the simulator"
            )
            picked = min(stamp_ns(s) for s in picked_up())
            assert second.running() and sim.running()
    cycles = (picked - restart) // 1_000_000
    print(
        f"\ncontroller killed at t = {stamp_ns(killed) * 1e-9:.3f} s (penetration "
        f"{killed.penetration * 1e3:.2f} mm); {len(held)} zero-torque states; the restarted "
        f"controller's torque applied {cycles} cycles after its first command"
    )
    assert cycles <= PICK_UP_CYCLES
    assert not any(c.diverged for c in observer.copy(observer.contacts))
    assert all(finite(c.effort) for c in observer.copy(observer.commands))


def test_simulator_restarted_controller_waits_and_resumes(observer: Observer, tmp_path) -> None:
    """Lockstep: the simulator crashes (SIGKILL) -> the controller reports a state timeout and
    keeps running; a new simulator (stamps from 0 again) is answered: its steps are commanded."""
    with controller_process(tmp_path, "controller", "-p", "state_timeout:=0.2") as controller:
        with sim_process(tmp_path, "sim1", "lockstep") as sim1:
            assert wait_for(lambda: observer.count(observer.commands) > 50, TIMEOUT)
            sim1.kill()
        assert wait_for(
            lambda: any(
                s.status.startswith("state timeout") for s in observer.copy(observer.controller)
            ),
            TIMEOUT,
        ), "controller did not notice the simulator was gone"
        assert controller.running()
        states_before = observer.count(observer.states)
        commands_before = observer.count(observer.commands)
        with sim_process(tmp_path, "sim2", "lockstep") as sim2:
            assert wait_for(lambda: observer.count(observer.states) > states_before + 400, TIMEOUT)
            # judged after discovery settled (the first states may time out before it matched)
            settled = observer.copy(observer.states)[states_before + 200 :]
            stamps = {stamp_ns(s) for s in settled}
            answered = {
                stamp_ns(c)
                for c in observer.copy(observer.commands)[commands_before:]
                if stamp_ns(c) in stamps
            }
            contact = observer.last_contact()
            assert sim2.running() and controller.running()
    # lockstep: every step is taken on the command for its state (a stall waits for it)
    assert len(answered) >= 0.75 * len(stamps), (len(answered), len(stamps))
    assert contact.timeout_steps == 0
    print(
        f"\nrestarted simulator: {len(answered)} of {len(stamps)} states answered once "
        f"discovery settled, {contact.stalls} lockstep stalls in all"
    )
    assert all(finite(c.effort) for c in observer.copy(observer.commands))


def test_planner_killed_clients_time_out_cleanly(ros_context, spinner_factory, tmp_path) -> None:
    client = SuiteClient(context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(client)
    spinner_factory(executor)
    request = PlanImpact.Request()
    request.contact_point.x, request.contact_point.y = 1.5, 0.5
    request.wall_normal.x = -1.0
    planner = NodeProcess("impact_planner", "impact_planner", log_path=tmp_path / "p1.log")
    with planner:
        assert client.plan_client.wait_for_service(timeout_sec=TIMEOUT)
        good = client.plan(request, timeout=TIMEOUT)
        planner.kill()
        with pytest.raises(SuiteError, match="no answer within"):
            client.plan(request, timeout=1.0)
    # Restarted: DDS still lists the dead planner's endpoints (lease not expired), so the
    # service looks ready at once and the first request goes out before the new planner's reader
    # matched; it is lost, and only the client's resend of the (idempotent) request is answered.
    with NodeProcess("impact_planner", "impact_planner", log_path=tmp_path / "p2.log"):
        assert wait_for(client.plan_client.service_is_ready, TIMEOUT)
        again = client.plan(request, timeout=TIMEOUT / 2)
    assert good.success and again.success
    assert list(again.configuration.position) == list(good.configuration.position)
    client.destroy_node()


class LossyRelay(Node):
    """Forwards the controller's commands to the simulator over best effort, dropping some."""

    def __init__(self, context, fraction: float, seed: int = 8) -> None:
        super().__init__("fault_lossy_relay", context=context)
        self.random = random.Random(seed)
        self.fraction = fraction
        self.forwarded = 0
        self.dropped = 0
        best_effort = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
        self.pub = self.create_publisher(JointState, "/joint_commands", best_effort)
        self.create_subscription(JointState, "/lossy/joint_commands", self._relay, QOS)

    def _relay(self, msg: JointState) -> None:
        if self.random.random() < self.fraction:
            self.dropped += 1
            return
        self.forwarded += 1
        self.pub.publish(msg)


def test_best_effort_command_loss_keeps_the_loop_stable(ros_context, spinner_factory, observer):
    sim = SimulatorNode(
        context=ros_context,
        parameter_overrides=[
            Parameter("mode", value="lockstep"),
            Parameter("start_run_duration", value=1e4),
            Parameter("lockstep_timeout", value=0.02),
        ],
    )
    controller = ImpactControllerNode(
        context=ros_context,
        parameter_overrides=[Parameter("h1", value=2.0)],
        cli_args=["--ros-args", "-r", "/joint_commands:=/lossy/joint_commands"],
    )
    relay = LossyRelay(ros_context, fraction=0.2)
    executor = SingleThreadedExecutor(context=ros_context)
    for node in (sim, controller, relay):
        executor.add_node(node)
    spinner_factory(executor)
    assert wait_for(lambda: sim.stepper.steps >= 400, TIMEOUT * 2), sim.stepper.steps
    contacts = observer.copy(observer.contacts)
    assert relay.dropped > 20 and relay.forwarded > 100
    # lockstep never steps without the command of its state: every lost command is a stall
    # (the state is sent again, the new answer steps it), never a zero-torque step
    assert sim.timeout_steps == 0
    assert sim._lockstep.stalls >= relay.dropped // 2, (sim._lockstep.stalls, relay.dropped)
    # the published counter is the node's, sampled: never decreasing, never ahead of the node
    published = [c.stalls for c in contacts]
    assert published == sorted(published) and published[-1] <= sim._lockstep.stalls
    assert not sim.stepper.diverged and all(
        finite((c.penetration, c.normal_force)) for c in contacts
    )
    undamped_peak = 0.1 * math.sqrt(4.465 / 1e5)  # v0 sqrt(m_eff / K_e) at the paper's pose
    assert max(c.penetration for c in contacts) < undamped_peak, (
        "loss made the loop worse than none"
    )
    print(
        f"\n20 % command loss: {relay.dropped} dropped, {relay.forwarded} forwarded, simulator "
        f"stalls {sim._lockstep.stalls}, timeout steps {sim.timeout_steps}, peak penetration "
        f"{max(c.penetration for c in contacts) * 1e3:.3f} mm (undamped {undamped_peak * 1e3:.3f})"
    )
    for node in (sim, controller, relay):
        executor.remove_node(node)
