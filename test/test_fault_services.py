"""Fault injection, bad service requests: /impact_sim/reset and /plan_impact (hypothesis).

Each example takes a good request and breaks one field (non-finite, zero, out of range or
unreachable). The answer must be success=false with a message, the node must stay alive and its
state must not change: the simulator's state, wall and time; the planner's parameters and its
answer to the good request. (test_planner_node.py covers arbitrary requests that may succeed;
here every request is bad.)
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rclpy.executors import MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from impact_common.testing import wait_for
from impact_interfaces.srv import PlanImpact, ResetSimulation
from impact_planner.planner_node import ImpactPlannerNode
from impact_sim.simulator_node import SimulatorNode

TIMEOUT = 30.0
NAMES = ["joint1", "joint2", "joint3"]
SETTINGS = settings(
    max_examples=50, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
CRITERIA = ("", "a_x", "k_x_over_m_x", "effective_mass", "peak_penetration")
NON_FINITE = st.sampled_from([math.nan, math.inf, -math.inf])


class Services:
    """Simulator and planner under test, a client node, all in one private context."""

    def __init__(self, context, spinner_factory) -> None:
        # lockstep with a long wall-clock timeout and no controller: the state only changes
        # when a reset is accepted
        self.sim = SimulatorNode(
            context=context,
            parameter_overrides=[
                Parameter("mode", value="lockstep"),
                Parameter("start_run_duration", value=1e4),
                Parameter("lockstep_timeout", value=600.0),
            ],
        )
        self.planner = ImpactPlannerNode(context=context)
        executor = MultiThreadedExecutor(num_threads=3, context=context)
        executor.add_node(self.sim)
        executor.add_node(self.planner)
        spinner_factory(executor)
        self.client_node = Node("fault_service_client", context=context)
        client_executor = SingleThreadedExecutor(context=context)
        client_executor.add_node(self.client_node)
        spinner_factory(client_executor)
        self.reset_client = self.client_node.create_client(ResetSimulation, "/impact_sim/reset")
        self.plan_client = self.client_node.create_client(PlanImpact, "/plan_impact")
        assert wait_for(self.reset_client.service_is_ready, TIMEOUT)
        assert wait_for(self.plan_client.service_is_ready, TIMEOUT)

    def call(self, client, request):
        future = client.call_async(request)
        assert wait_for(future.done, TIMEOUT), "no answer: the node is dead or stuck"
        return future.result()

    def sim_snapshot(self) -> tuple:
        s = self.sim.stepper
        return (s.q.tolist(), s.dq.tolist(), s.tau.tolist(), s.steps, s.wall, s.diverged)


@pytest.fixture
def services(ros_context, spinner_factory) -> Iterator[Services]:
    made = Services(ros_context, spinner_factory)
    yield made
    made.client_node.destroy_node()


# --- /impact_sim/reset -----------------------------------------------------------------------
def good_reset() -> ResetSimulation.Request:
    request = ResetSimulation.Request()
    request.state.name = list(NAMES)
    request.state.position = np.radians([60.0, -60.0, -60.0]).tolist()
    request.approach_speed = 0.1
    request.move_wall = True
    request.wall_point.x = 2.0
    request.wall_normal.x = -1.0
    return request


def _set_position(r, i: int, v: float) -> None:
    position = list(r.state.position)
    position[i] = v
    r.state.position = position


def _set_velocity(r, i: int, v: float) -> None:
    velocity = [0.0, 0.0, 0.0]
    velocity[i] = v
    r.state.velocity = velocity


RESET_FAULTS = st.one_of(
    st.tuples(st.just("position"), st.integers(0, 2), NON_FINITE),
    st.tuples(st.just("position"), st.integers(0, 2), st.floats(3.2, 1e6)),  # beyond limits
    st.tuples(st.just("velocity"), st.integers(0, 2), NON_FINITE),
    st.tuples(st.just("speed"), st.just(0), st.one_of(NON_FINITE, st.floats(-1e6, -1e-9))),
    st.tuples(st.just("wall_point"), st.integers(0, 2), NON_FINITE),
    st.tuples(st.just("wall_normal"), st.integers(0, 2), NON_FINITE),
    st.tuples(st.just("wall_normal_zero"), st.just(0), st.just(0.0)),
    st.tuples(st.just("wall_normal_z"), st.just(0), st.floats(0.01, 10.0)),
    st.tuples(st.just("inside_wall"), st.just(0), st.floats(1e-6, 0.5)),  # tip already inside
    st.tuples(st.just("lengths"), st.integers(0, 4).filter(lambda n: n not in (0, 3)), st.just(0)),
    st.tuples(st.just("names"), st.just(0), st.sampled_from(["wrist", "joint1", ""])),
)


def break_reset(fault: tuple) -> ResetSimulation.Request:
    kind, i, value = fault
    r = good_reset()
    axes = ("x", "y", "z")
    if kind == "position":
        _set_position(r, i, value)
    elif kind == "velocity":
        _set_velocity(r, i, value)
    elif kind == "speed":
        r.approach_speed = value
    elif kind == "wall_point":
        setattr(r.wall_point, axes[i], value)
    elif kind == "wall_normal":
        setattr(r.wall_normal, axes[i], value)
    elif kind == "wall_normal_zero":
        r.wall_normal.x = 0.0
    elif kind == "wall_normal_z":
        r.wall_normal.z = value
    elif kind == "inside_wall":
        r.wall_point.x = 2.0 - value  # the tip at x = 2 is behind the moved surface
    elif kind == "lengths":
        r.state.position = [0.1] * i
        r.state.name = [f"joint{k + 1}" for k in range(i)]
    elif kind == "names":
        r.state.name = ["joint1", "joint2", value]
    return r


@SETTINGS
@given(fault=RESET_FAULTS)
def test_bad_reset_is_refused_and_changes_nothing(services: Services, fault: tuple) -> None:
    before = services.sim_snapshot()
    response = services.call(services.reset_client, break_reset(fault))
    assert not response.success, (fault, response.message)
    assert "refused" in response.message and len(response.message) > 20, response.message
    assert services.sim_snapshot() == before, fault


def test_good_reset_after_bad_ones_still_works(services: Services) -> None:
    for fault in (("speed", 0, -1.0), ("position", 1, math.nan), ("wall_normal_zero", 0, 0.0)):
        assert not services.call(services.reset_client, break_reset(fault)).success
    steps = services.sim.stepper.steps
    response = services.call(services.reset_client, good_reset())
    assert response.success, response.message
    assert services.sim.stepper.steps == steps + 1


# --- /plan_impact ----------------------------------------------------------------------------
def good_plan() -> PlanImpact.Request:
    request = PlanImpact.Request()
    request.contact_point.x, request.contact_point.y = 1.5, 0.5
    request.wall_normal.x = -1.0
    request.approach_speed = 0.2
    return request


PLAN_FAULTS = st.one_of(
    st.tuples(st.just("normal"), st.integers(0, 2), NON_FINITE),
    st.tuples(st.just("normal_zero"), st.just(0), st.just(0.0)),
    st.tuples(st.just("normal_z"), st.just(0), st.floats(0.01, 10.0)),
    st.tuples(st.just("point"), st.integers(0, 2), NON_FINITE),
    st.tuples(st.just("point_z"), st.just(0), st.floats(0.01, 10.0)),
    st.tuples(st.just("unreachable"), st.just(0), st.floats(3.01, 1e6)),  # beyond the 3 m reach
    st.tuples(st.just("criterion"), st.just(0), st.text(min_size=1, max_size=12)),
    st.tuples(st.just("approach_speed"), st.just(0), st.one_of(NON_FINITE, st.floats(-1e6, -1e-9))),
    st.tuples(st.just("h1"), st.just(0), st.one_of(NON_FINITE, st.floats(-1e6, -1e-9))),
    st.tuples(st.just("wall_stiffness"), st.just(0), st.one_of(NON_FINITE, st.floats(-1e9, -1e-9))),
)


def break_plan(fault: tuple) -> PlanImpact.Request:
    kind, i, value = fault
    r = good_plan()
    axes = ("x", "y", "z")
    if kind == "normal":
        setattr(r.wall_normal, axes[i], value)
    elif kind == "normal_zero":
        r.wall_normal.x = 0.0
    elif kind == "normal_z":
        r.wall_normal.z = value
    elif kind == "point":
        setattr(r.contact_point, axes[i], value)
    elif kind == "point_z":
        r.contact_point.z = value
    elif kind == "unreachable":
        r.contact_point.x, r.contact_point.y = value * 0.6, value * 0.8
    elif kind == "criterion":
        r.criterion = value
    else:
        setattr(r, kind, value)
    return r


@SETTINGS
@given(fault=PLAN_FAULTS)
def test_bad_plan_is_refused_and_changes_nothing(services: Services, fault: tuple) -> None:
    kind, _, value = fault
    # a ROS string ends at its first NUL on the way (C strings): what the planner reads
    if kind == "criterion" and value.split("\x00")[0] in (*CRITERIA, ""):
        return  # hypothesis found a valid criterion ("": the default one)
    params = [p.value for p in services.planner.get_parameters(["kd", "h1", "approach_speed"])]
    response = services.call(services.plan_client, break_plan(fault))
    assert not response.success, (fault, response.message)
    assert response.message and len(response.configuration.position) == 0, response.message
    assert all(math.isfinite(v) for v in (response.a_x, response.c_x, response.effective_mass))
    assert [
        p.value for p in services.planner.get_parameters(["kd", "h1", "approach_speed"])
    ] == params


def test_planner_answers_the_same_after_bad_requests(services: Services) -> None:
    good = services.call(services.plan_client, good_plan())
    assert good.success, good.message
    for fault in (("normal", 0, math.nan), ("unreachable", 0, 10.0), ("h1", 0, -1.0)):
        assert not services.call(services.plan_client, break_plan(fault)).success
    again = services.call(services.plan_client, good_plan())
    assert again.success
    assert list(again.configuration.position) == list(good.configuration.position)
    assert again.a_x == good.a_x
