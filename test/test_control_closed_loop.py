"""Closed loop: simulator (lockstep) and impact controller in one executor (paper Section 5.3).

The paper's test: θ = (60°, −60°, −60°), the tip on the wall (K_e = 1e5 N/m) moving into it at
0.1 m/s with net motion only. Each run resets the simulator, sets h1/h2 on the running
controller and records the simulator's ContactState until ``RUN_TIME`` of simulated time.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from impact_common.testing import RecordingNode, wait_for
from impact_control.controller_node import ImpactControllerNode
from impact_dynamics import ArmModel, effective_mass_free, operational_inertia
from impact_interfaces.msg import ContactState
from impact_interfaces.srv import ResetSimulation
from impact_sim.simulator_node import SimulatorNode

NAMES = ["joint1", "joint2", "joint3"]
Q0 = np.radians([60.0, -60.0, -60.0])
SPEED = 0.1  # [m/s]
RUN_TIME = 0.06  # [s] simulated: past the peak (≈ 10 ms) and the h1 = 0 separation (≈ 21 ms)


def _ns(stamp: object) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


@dataclass
class Run:
    """One impact: times from the reset [s], penetration [m], contact flags."""

    t: np.ndarray
    penetration: np.ndarray
    in_contact: np.ndarray

    @property
    def peak(self) -> float:
        return float(self.penetration.max())


class Probe(RecordingNode):
    """Records the simulator's output and resets it."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__("control_loop_probe", **kwargs)
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.contacts: list[ContactState] = self.record(ContactState, "/impact_sim/contact", qos)
        self.joints: list[JointState] = self.record(JointState, "/joint_states", qos)
        self.reset_client = self.create_client(ResetSimulation, "/impact_sim/reset")

    def reset_stamp(self) -> int | None:
        """Stamp of the state published by the reset: the first at exactly the reset q."""
        with self.lock:
            for msg in self.joints:
                if list(msg.position) == Q0.tolist():
                    return _ns(msg.header.stamp)
        return None

    def since(self, start_ns: int) -> list[ContactState]:
        with self.lock:
            return [c for c in self.contacts if _ns(c.header.stamp) >= start_ns]


@dataclass
class Loop:
    sim: SimulatorNode
    controller: ImpactControllerNode
    probe: Probe
    executor: SingleThreadedExecutor

    def run(self, h1: float, h2: float, run_time: float = RUN_TIME) -> Run:
        """Set the gains, reset the simulator, record one impact."""
        self.controller.set_parameters(
            [Parameter("h1", value=float(h1)), Parameter("h2", value=float(h2))]
        )
        assert (self.controller.law.h1, self.controller.law.h2) == (h1, h2)
        self.probe.clear()
        request = ResetSimulation.Request()
        request.state.name = NAMES
        request.state.position = Q0.tolist()
        request.approach_speed = SPEED
        future = self.probe.reset_client.call_async(request)
        assert wait_for(future.done, 20.0), "reset did not answer"
        assert future.result().success, future.result().message
        assert wait_for(lambda: self.probe.reset_stamp() is not None, 20.0)
        start = self.probe.reset_stamp()
        end = start + round(run_time * 1e9)
        assert wait_for(
            lambda: any(_ns(c.header.stamp) >= end for c in self.probe.since(start)), 60.0
        ), "the loop did not advance"
        samples = [c for c in self.probe.since(start) if _ns(c.header.stamp) <= end]
        assert not any(c.diverged for c in samples)
        return Run(
            t=np.array([(_ns(c.header.stamp) - start) * 1e-9 for c in samples]),
            penetration=np.array([c.penetration for c in samples]),
            in_contact=np.array([c.in_contact for c in samples]),
        )


@pytest.fixture(scope="module")
def loop(lockstep_rig) -> Iterator[Loop]:
    with lockstep_rig(lambda context: Probe(context=context)) as (controller, sim, probe, ex):
        assert wait_for(lambda: controller.commands_sent > 5, 20.0), "loop did not close"
        yield Loop(sim, controller, probe, ex)


def test_peak_penetration_falls_as_h1_grows(loop: Loop) -> None:
    h1_values = (0.0, 0.5, 1.0, 2.0, 5.0)
    peaks = [loop.run(h1, 1.0).peak for h1 in h1_values]
    assert all(p > 0 for p in peaks)
    assert all(a > b for a, b in itertools.pairwise(peaks)), peaks
    # the undamped impact is v0 sqrt(m/K_e) with the frictionless-wall mass (≈ 0.67 mm)
    arm = ArmModel()
    kin = arm.kinematics(Q0)
    m_free = effective_mass_free(operational_inertia(kin.J, kin.H_inv).M_inv, np.array([1.0, 0.0]))
    assert peaks[0] == pytest.approx(SPEED * math.sqrt(m_free / 1e5), rel=0.03)
    assert peaks[-1] < 0.6 * peaks[0]


def test_large_h1_takes_out_the_rebound_but_the_tip_still_leaves(loop: Loop) -> None:
    """Large net damping takes the rebound out, yet the tip does not stay sunk (README).

    The 1-D model (eq. 35) predicts no separation at all once a_x > 2 sqrt(c_x) (h1 ≳ 4.4 here).
    The full planar arm on a frictionless wall does leave the wall even then, through the
    tangential coupling of A, but only by a hair: the rebound distance is a small fraction of
    the undamped one, where the tip bounces off.
    """
    bouncing = loop.run(0.0, 1.0, run_time=0.1)
    sunk = loop.run(10.0, 1.0, run_time=0.1)
    rebound_free = -float(bouncing.penetration[bouncing.t > 0.015].min())
    rebound_sunk = -float(sunk.penetration[sunk.t > 0.015].min())
    assert rebound_free > 1e-3  # the undamped tip flies off the wall (millimetres)
    assert rebound_sunk < 0.05 * rebound_free, (rebound_sunk, rebound_free)
    # and in contact at least as long as the bouncing tip
    assert sunk.in_contact.sum() >= bouncing.in_contact.sum()
    # but it does leave: contact ends within the run, not the paper's "stays sunk"
    first = int(np.argmax(sunk.in_contact))
    assert sunk.in_contact[first] and not sunk.in_contact[first:].all()


def test_h2_matters_far_less_than_h1(loop: Loop) -> None:
    scales = (0.1, 1.0, 10.0)
    by_h2 = [loop.run(1.0, h2).peak for h2 in scales]
    by_h1 = [loop.run(h1, 1.0).peak for h1 in scales]
    spread_h2 = max(by_h2) - min(by_h2)
    spread_h1 = max(by_h1) - min(by_h1)
    assert spread_h2 < 0.25 * spread_h1, (by_h2, by_h1)


def test_silent_controller_stalls_lockstep_without_a_zero_torque_step(
    loop: Loop, monkeypatch
) -> None:
    """Lockstep: a controller that stops answering stalls the simulator (reported, the state
    sent again) and no step is taken without its command; answering again resumes it."""
    loop.run(1.0, 1.0, run_time=0.01)
    sim = loop.sim
    timeouts, stalls, steps = sim.timeout_steps, sim._lockstep.stalls, sim.stepper.steps
    monkeypatch.setattr(loop.controller, "_send", lambda _command: None)
    request = ResetSimulation.Request(run_duration=0.05)
    future = loop.probe.reset_client.call_async(request)
    assert wait_for(future.done, 20.0) and future.result().success
    steps = sim.stepper.steps
    # lockstep_timeout is 0.5 s: a stall is reported, nothing is stepped
    assert wait_for(lambda: sim._lockstep.stalls >= stalls + 1, 30.0)
    assert sim.stepper.steps == steps and sim.timeout_steps == timeouts
    monkeypatch.undo()
    # the next re-sent state is answered: the run goes on to its end
    assert wait_for(lambda: sim.stepper.steps >= steps + 50, 30.0), sim.stepper.steps
    assert sim.timeout_steps == timeouts
    run = loop.run(1.0, 1.0, run_time=0.01)  # the loop closes again
    assert len(run.t) >= 5
