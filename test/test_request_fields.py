"""Every number of every request a user can send by hand, at the float64 and uint64 extremes.

``ros2 service call /impact_sim/run ... "{until: 1.0e308}"`` used to answer "internal error:
OverflowError", ``/impact_sim/reset`` with ``run_duration: .nan`` "internal error: ValueError"
after it had already reset the state, and ``/plan_impact`` with ``h2`` or ``control_period``
at 1e308 (or a 5e-324 s period) an internal error. Here each field of ResetSimulation,
RunSimulation and PlanImpact gets ±1e308, 5e-324, −0.0, NaN and ±inf (an integer field its
type's largest values) over DDS, from a client node to the real nodes. The expected verdict of
each value is the range the .srv comment gives the field (A: accepted, R: refused, ?: either,
by the state: the wall, the limits). Properties: a refusal names the field and says nothing
changed, and nothing did (the simulator's state, clock, step count and run; the planner's next
answer); no answer is an internal error; an accepted −0.0 acts as 0.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from impact_common.testing import Spinner, wait_for
from impact_interfaces.srv import PlanImpact, ResetSimulation, RunSimulation
from impact_planner.planner_node import SERVICE_NAME, ImpactPlannerNode
from impact_sim.simulator_node import SimulatorNode

TIMEOUT = 30.0
#: The extremes of a float64 field, in the order of the verdict strings below.
EXTREMES = (1e308, -1e308, 5e-324, -0.0, math.nan, math.inf, -math.inf)
UINT64_MAX = 2**64 - 1


def _cases(table: dict[str, str]) -> list[tuple[str, float, str]]:
    return [(f, v, verdict[i]) for f, verdict in table.items() for i, v in enumerate(EXTREMES)]


def _set(request: object, field: str, value: object) -> None:
    """``request.<field> = value``; ``field`` may be dotted (``wall_point.y``); a JointState
    array gets the value in one entry (joint 2 of ``position``, joint 1 of the others)."""
    *path, last = field.split(".")
    for name in path:
        request = getattr(request, name)
    if path == ["state"]:
        values = list(getattr(request, last))
        values[1 if last == "position" else 0] = value
        value = values
    setattr(request, last, value)


class Caller(Node):
    """A client node of its own: every request goes over DDS."""

    def call(self, client, request):
        future = client.call_async(request)
        assert wait_for(future.done, TIMEOUT), f"{client.srv_name}: no answer"
        return future.result()


# --- the simulator: /impact_sim/run and /impact_sim/reset -----------------------------------
@pytest.fixture
def lockstep(ros_context, lockstep_nodes) -> Iterator[tuple]:
    """The lockstep simulator and the suite's controller, a caller with the two clients."""
    controller, sim = lockstep_nodes(ros_context, lockstep_timeout=60.0)
    caller = Caller("request_fields_caller", context=ros_context)
    run = caller.create_client(RunSimulation, "/impact_sim/run")
    reset = caller.create_client(ResetSimulation, "/impact_sim/reset")
    executor = SingleThreadedExecutor(context=ros_context)
    for node in (controller, sim, caller):
        executor.add_node(node)
    with Spinner(executor):
        assert wait_for(run.service_is_ready, TIMEOUT) and wait_for(reset.service_is_ready, TIMEOUT)
        yield sim, lambda r: caller.call(run, r), lambda r: caller.call(reset, r)
    executor.shutdown()
    for node in (caller, sim, controller):
        node.destroy_node()


def snapshot(sim: SimulatorNode) -> tuple:
    """Everything a refused request must leave as it was."""
    s = sim.stepper
    return (
        s.q.tolist(),
        s.dq.tolist(),
        s.steps,
        sim.stamp_ns,
        s.wall,
        sim._lockstep.pause_step,
        sim.steps_published,
    )


def run_to(sim: SimulatorNode, run, request: RunSimulation.Request) -> list[float]:
    """Run ``request`` from a paused state to its pause; the joint angles there [rad]."""
    answer = run(request)
    assert answer.success, answer.message
    pause = (answer.pause_at.sec * 1_000_000_000 + answer.pause_at.nanosec) // 1_000_000
    assert wait_for(lambda: sim.stepper.steps == pause, TIMEOUT), (sim.stepper.steps, pause)
    return sim.stepper.q.tolist()


RUN_FIELDS = {"duration": "RRAARRR", "until": "RRAARRR"}
RUN_CASES = [
    *_cases(RUN_FIELDS),
    ("steps", UINT64_MAX, "R"),
    ("steps", 2**63, "R"),
    ("steps", 2_147_483_648_000, "R"),  # the step after the latest stamp (2^31 s)
    ("steps", 2**32, "A"),  # 49.7 days of sim time: a run like any
]


def test_run_refuses_every_extreme_and_changes_nothing(lockstep) -> None:
    sim, run, reset = lockstep
    assert reset(ResetSimulation.Request(run_duration=-1.0)).success  # paused at the reset
    good = RunSimulation.Request(steps=20)
    expected = run_to(sim, run, good)  # the oracle: the same run without any bad request
    assert reset(ResetSimulation.Request(run_duration=-1.0)).success
    refused = 0
    for field, value, verdict in RUN_CASES:
        before = snapshot(sim)
        request = RunSimulation.Request()
        setattr(request, field, value)
        answer = run(request)
        assert "internal error" not in answer.message, (field, value, answer.message)
        if verdict == "R":
            refused += 1
            assert not answer.success, (field, value, answer.message)
            assert answer.message.startswith("run refused, nothing changed: "), answer.message
            assert field in answer.message, (field, value, answer.message)
            assert snapshot(sim) == before, (field, value)
            continue
        assert answer.success, (field, value, answer.message)
        # as the .srv says: 2^32 steps; a positive duration at least one step; the rest now
        more = value if field == "steps" else int(field == "duration" and value > 0.0)
        assert sim._lockstep.pause_step == before[2] + more, (field, value)
        stop = run(RunSimulation.Request())  # all zero: pause now
        assert stop.success, stop.message
        assert reset(ResetSimulation.Request(run_duration=-1.0)).success
    assert refused == len(RUN_CASES) - 5
    assert run_to(sim, run, good) == expected  # bit for bit: the refusals changed nothing
    assert sim.guard.total == 0, sim.guard.last_error


RESET_FIELDS = {
    "run_duration": "RAAARRR",  # -1e308: < 0, stay paused; 5e-324: one step; -0.0 is 0
    "approach_speed": "RRAARRR",  # [0, 100] m/s with an empty velocity
    "wall_point.y": "RRAARRR",  # with move_wall: within 1e6 m
    "wall_point.z": "AAAARRR",  # a planar arm ignores z, but it must be finite
    "wall_normal.x": "?ARRRRR",  # -1e308: the same direction; 5e-324, -0.0 alone: zero
    "wall_normal.z": "RRAARRR",  # a planar arm: in its plane
    "state.position": "RR??RRR",  # joint 2 [rad]: inside the limits, the tip outside the wall
    "state.velocity": "RRAARRR",  # joint 1 [rad/s]: within the speed limits
    "state.effort": "AAAAAAA",  # not read by a reset
}


def _reset_request(field: str, value: float) -> ResetSimulation.Request:
    request = ResetSimulation.Request(run_duration=-1.0, approach_speed=0.1)
    if field.startswith("wall_"):
        request.move_wall = True
        request.wall_point.x, request.wall_normal.x = 2.0, -1.0
    if field.startswith("state."):
        request.state.position = [1.0471975511965976, -1.0471975511965976, -1.0471975511965976]
        request.state.velocity = [0.0, 0.0, 0.0] if field != "state.effort" else []
        request.state.effort = [0.0, 0.0, 0.0]
    _set(request, field, value)
    return request


def test_reset_refuses_every_extreme_and_changes_nothing(lockstep) -> None:
    sim, run, reset = lockstep
    # away from any reset state: a run of 7 steps from the reset of the approach at 0.1 m/s
    assert reset(ResetSimulation.Request(run_duration=0.007)).success
    assert wait_for(lambda: sim.stepper.steps == 8 and sim._lockstep.paused(8), TIMEOUT)
    first, first_rates = sim.stepper.q.tolist(), sim.stepper.dq.tolist()  # the oracle
    period = 1_000_000  # [ns] the simulator's default publish_period
    for field, value, verdict in _cases(RESET_FIELDS):
        before = snapshot(sim)
        answer = reset(_reset_request(field, value))
        assert "internal error" not in answer.message, (field, value, answer.message)
        if verdict == "?" and not answer.success:
            verdict = "R"
        if verdict == "R":
            assert not answer.success, (field, value, answer.message)
            assert answer.message.startswith("reset refused, nothing changed: "), answer.message
            assert snapshot(sim) == before, (field, value, answer.message)
            if field in ("run_duration", "approach_speed", "state.velocity"):  # named
                assert field.split(".")[-1] in answer.message, (field, answer.message)
            continue
        assert answer.success, (field, value, answer.message)
        stamp = answer.header.stamp.sec * 1_000_000_000 + answer.header.stamp.nanosec
        assert stamp == (before[2] + 1) * period  # the reset state: one step on
        if field == "run_duration":  # 5e-324: one step; -0.0: reset_run_duration (1 s)
            runs = {5e-324: 1, -1e308: 0}.get(value, 1000)
            assert sim._lockstep.pause_step == before[2] + 1 + runs, (value, answer.message)
            assert run(RunSimulation.Request()).success  # pause now
    # a good reset after all of them acts as the first one did: the same state 7 steps on
    again = reset(ResetSimulation.Request(run_duration=0.007))
    assert again.success, again.message
    start = (again.header.stamp.sec * 1_000_000_000 + again.header.stamp.nanosec) // period
    assert wait_for(lambda: sim.stepper.steps == start + 7, TIMEOUT)
    assert sim.stepper.q.tolist() == first and sim.stepper.dq.tolist() == first_rates
    assert sim.guard.total == 0, sim.guard.last_error


# --- the planner: /plan_impact ----------------------------------------------------------------
@pytest.fixture
def planner(ros_context) -> Iterator[tuple]:
    node = ImpactPlannerNode(context=ros_context)
    caller = Caller("request_fields_planner_caller", context=ros_context)
    client = caller.create_client(PlanImpact, SERVICE_NAME)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    executor.add_node(caller)
    with Spinner(executor):
        assert wait_for(client.service_is_ready, TIMEOUT)
        yield node, lambda r: caller.call(client, r)
    executor.shutdown()
    caller.destroy_node()
    node.destroy_node()


PLAN_FIELDS = {
    "approach_speed": "RRAARRR",  # [0, 100] m/s (0: the parameter)
    "h1": "RRRARRR",  # [1e-6, 1e3]
    "wall_stiffness": "RRRARRR",  # [1, 1e10] N/m
    "h2": "RRAARRR",  # [0, 1e3] (was: 1e308 an internal error)
    "control_period": "RRRARRR",  # [1e-5, 1] s (was: 1e308 and 5e-324 internal errors)
    "contact_phase": "RRAARRR",  # [0, 1)
    "force_limit": "RRRAARR",  # [1e-6, 1e7] N; 0 and NaN: none asked
    "body_mass": "ARAARAR",  # > 0 kg, +inf and 0: a fixed wall (with a force limit)
    "contact_point.x": "RRAARRR",  # [-1e6, 1e6] m, reachable
    "contact_point.z": "RRAARRR",  # a planar arm: z = 0 within 1e-6 m
    "wall_normal.x": "AARRRRR",  # a direction, of length >= 1e-9
    "wall_normal.y": "AAAARRR",  # beside x = -1: any finite direction
    "wall_normal.z": "RRAARRR",  # a planar arm: in its plane
}


def _plan_request(field: str, value: float) -> PlanImpact.Request:
    request = PlanImpact.Request()
    request.contact_point.x, request.contact_point.y = 1.5, 0.5
    request.wall_normal.x = -1.0
    if field == "body_mass":
        request.force_limit = 100.0
    _set(request, field, value)
    return request


def _answer(response: PlanImpact.Response) -> str:
    """The answer's numbers, bit for bit (repr: NaN equals NaN)."""
    return repr(
        (
            response.success,
            list(response.configuration.position),
            list(response.configuration.velocity),
            response.criterion_value,
            response.predicted_linear_peak_penetration,
            response.h1_stable_limit,
            response.max_approach_speed,
        )
    )


def test_plan_impact_refuses_every_extreme_and_answers_on_as_before(planner) -> None:
    node, call = planner
    good = _answer(call(_plan_request("approach_speed", 0.0)))
    assert good.startswith("(True")
    refused = 0
    for field, value, verdict in _cases(PLAN_FIELDS):
        response = call(_plan_request(field, value))
        assert "internal error" not in response.message, (field, value, response.message)
        if verdict == "R":
            refused += 1
            assert not response.success, (field, value, response.message)
            assert field.split(".")[0] in response.message, (field, value, response.message)
            assert len(response.configuration.position) == 0
            continue
        assert response.success, (field, value, response.message)
        numbers = [*response.configuration.position, *response.configuration.velocity]
        assert all(math.isfinite(v) for v in (*numbers, response.criterion_value))
        if value == 0.0:  # -0.0 acts as 0 (the parameter's value, none, a fixed wall)
            assert _answer(response) == _answer(call(_plan_request(field, 0.0))), field
    assert node.failures == refused and node.guard.total == 0, node.guard.last_error
    assert _answer(call(_plan_request("approach_speed", 0.0))) == good  # as before them


def test_plan_impact_refuses_unknown_names_and_huge_strings(planner) -> None:
    node, call = planner
    for field, value in (
        ("criterion", "x" * 100_000),
        ("activation", "sometimes"),
        ("activation", "\u00e9" * 1000),
    ):
        response = call(_plan_request(field, value))
        assert not response.success and field in response.message, response.message[:200]
    assert node.guard.total == 0
