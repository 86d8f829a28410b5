"""The `impact_planner` node in this process: /plan_impact over DDS, bad input, concurrency, params.

Launch-free: the node and its clients live in a private rclpy context, spun by executors in
threads; every wait is on a condition with a generous timeout.
"""

from __future__ import annotations

import math
import threading

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rclpy.executors import MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.parameter import Parameter

from impact_common.params import ParameterConfigError
from impact_common.testing import wait_for
from impact_dynamics import ArmModel
from impact_dynamics.planning.planner import ImpactPlanner
from impact_dynamics.planning.planner_choice import impact_planner
from impact_interfaces.srv import PlanImpact
from impact_planner.planner_node import SERVICE_NAME, ImpactPlannerNode

TIMEOUT = 30.0
KD = (200.0, 150.0, 100.0)


def make_request(
    point=(1.5, 0.5, 0.0), normal=(-1.0, 0.0, 0.0), criterion="", **fields
) -> PlanImpact.Request:
    request = PlanImpact.Request()
    request.contact_point.x, request.contact_point.y, request.contact_point.z = map(float, point)
    request.wall_normal.x, request.wall_normal.y, request.wall_normal.z = map(float, normal)
    request.criterion = criterion
    for name, value in fields.items():
        setattr(request, name, value)
    return request


class Planner:
    """The node under test plus a client node, both spun in threads of one private context."""

    def __init__(self, context, spinner_factory, **node_kwargs) -> None:
        self.node = ImpactPlannerNode(context=context, **node_kwargs)
        executor = MultiThreadedExecutor(num_threads=4, context=context)
        executor.add_node(self.node)
        spinner_factory(executor)
        from rclpy.node import Node

        self.client_node = Node("planner_test_client", context=context)
        client_executor = SingleThreadedExecutor(context=context)
        client_executor.add_node(self.client_node)
        spinner_factory(client_executor)
        self.client = self.client_node.create_client(PlanImpact, SERVICE_NAME)
        assert wait_for(self.client.service_is_ready, TIMEOUT), "service never appeared"

    def call(self, request: PlanImpact.Request, client=None) -> PlanImpact.Response:
        future = (client or self.client).call_async(request)
        assert wait_for(future.done, TIMEOUT), "no answer"
        return future.result()


@pytest.fixture
def planner(ros_context, spinner_factory):
    p = Planner(ros_context, spinner_factory)
    yield p
    p.client_node.destroy_node()
    p.node.destroy_node()


@pytest.fixture(scope="module")
def reference() -> ImpactPlanner:
    return impact_planner(ArmModel(), np.asarray(KD))


def test_answers_like_the_pure_search(planner: Planner, reference: ImpactPlanner) -> None:
    for criterion in ("", "a_x", "k_x_over_m_x", "effective_mass", "peak_penetration"):
        response = planner.call(make_request(criterion=criterion, approach_speed=0.2))
        assert response.success, response.message
        plan = reference.plan((1.5, 0.5), (-1.0, 0.0), criterion=criterion, approach_speed=0.2)
        state = response.configuration
        assert list(state.name) == ["joint1", "joint2", "joint3"]
        np.testing.assert_allclose(state.position, plan.q, atol=1e-12)
        np.testing.assert_allclose(state.velocity, plan.dq, atol=1e-12)
        assert response.branch == plan.branch
        assert response.link_angle == pytest.approx(plan.link_angle, abs=1e-12)
        assert response.wall_angle == pytest.approx(plan.wall_angle, abs=1e-12)
        assert response.criterion_value == pytest.approx(plan.criterion_value, rel=1e-12)
        assert response.a_x == pytest.approx(plan.a_x, rel=1e-12)
        assert response.c_x == pytest.approx(plan.c_x, rel=1e-12)
        assert response.effective_mass == pytest.approx(plan.effective_mass, rel=1e-12)
        assert response.effective_mass_locked == pytest.approx(
            plan.effective_mass_locked, rel=1e-12
        )
        assert response.k_x_over_m_x == pytest.approx(plan.k_x_over_m_x, rel=1e-12)
        assert response.predicted_peak_penetration == pytest.approx(
            plan.prediction.peak_penetration, rel=1e-12
        )
        assert response.predicted_peak_force == pytest.approx(plan.peak_force, rel=1e-12)
        assert response.predicted_time_to_peak == pytest.approx(
            plan.prediction.time_to_peak, rel=1e-12
        )
        assert len(response.sweep_a_x) == 0


def test_linear_model_and_stability_margin_in_the_answer(
    planner: Planner, reference: ImpactPlanner
) -> None:
    """The request's h2 and control period reach the linear model and the stability limit;
    0 takes the parameters' defaults (h2 = 1, 1 ms)."""
    for fields, h2, period in (({}, 1.0, 1e-3), ({"h2": 0.5, "control_period": 2e-3}, 0.5, 2e-3)):
        response = planner.call(make_request(criterion="peak_penetration", h1=2.0, **fields))
        assert response.success, response.message
        plan = reference.plan(
            (1.5, 0.5),
            (-1.0, 0.0),
            criterion="peak_penetration",
            h1=2.0,
            h2=h2,
            control_period=period,
        )
        assert response.criterion_value == pytest.approx(plan.linear.peak_penetration, rel=1e-12)
        assert response.predicted_linear_peak_penetration == response.criterion_value
        assert response.predicted_linear_time_to_peak == pytest.approx(plan.linear.time_of_peak)
        assert response.predicted_linear_peak_force == pytest.approx(plan.linear.peak_force)
        assert response.h1_stable_limit == pytest.approx(plan.stability.h1_limit, rel=1e-12)
        assert response.stability_margin == pytest.approx(plan.stability.h1_limit / 2.0)
        assert response.stability_margin > 1.0


def test_sweep_arrays(planner: Planner) -> None:
    response = planner.call(make_request(return_sweep=True))
    assert response.success, response.message
    n = len(response.sweep_a_x)
    assert n > 100
    for name in (
        "sweep_link_angle",
        "sweep_branch",
        "sweep_wall_angle",
        "sweep_k_x_over_m_x",
        "sweep_effective_mass",
        "sweep_predicted_penetration",
    ):
        assert len(getattr(response, name)) == n, name
    assert set(response.sweep_branch) == {1, -1}
    assert response.a_x >= max(response.sweep_a_x) - 1e-9


def test_request_zeros_take_the_parameter_defaults(ros_context, spinner_factory) -> None:
    p = Planner(
        ros_context,
        spinner_factory,
        parameter_overrides=[
            Parameter("approach_speed", value=0.3),
            Parameter("wall_stiffness", value=2e5),
        ],
    )
    response = p.call(make_request())
    explicit = p.call(make_request(approach_speed=0.3, wall_stiffness=2e5, h1=1.0))
    assert response.success and explicit.success
    assert response.predicted_peak_penetration == explicit.predicted_peak_penetration
    np.testing.assert_allclose(response.configuration.velocity, explicit.configuration.velocity)
    assert np.linalg.norm(response.configuration.velocity) > 0.0


BAD_REQUESTS = [
    (make_request(normal=(0.0, 0.0, 0.0)), "wall_normal must be non-zero"),
    (make_request(normal=(math.nan, -1.0, 0.0)), "wall_normal must be finite"),
    (make_request(normal=(-1.0, 0.0, math.inf)), "wall_normal must be finite"),
    (make_request(normal=(-1.0, 0.0, 1.0)), "x-y plane"),
    (make_request(point=(3.5, 0.0, 0.0)), "unreachable"),
    (make_request(point=(0.0, 0.0, 0.0), normal=(1.0, 0.0, 0.0)), None),  # reachable: folded
    (make_request(point=(math.nan, 0.0, 0.0)), "contact_point must be finite"),
    (make_request(point=(1.5, 0.5, 0.1)), "x-y plane"),
    (make_request(criterion="max_force"), "unknown 'max_force'"),
    (make_request(approach_speed=-1.0), "approach_speed must be in [0, 100]"),
    (make_request(approach_speed=math.inf), "approach_speed must be finite"),
    (make_request(approach_speed=1e308), "approach_speed must be in [0, 100]"),
    (make_request(h1=-2.0), "h1 must be in [1e-06, 1000]"),
    (make_request(h1=math.nan), "h1 must be finite"),
    (make_request(wall_stiffness=-5.0), "wall_stiffness must be in [1, 1e+10]"),
    (make_request(point=(1e308, 1e308, 0.0)), "contact_point coordinates must be in"),
    (make_request(normal=(-1e308, -1e308, 0.0)), None),  # huge but a direction: normalised
    (make_request(normal=(-5e-324, 0.0, 0.0)), "wall_normal must be non-zero"),  # |n| < 1e-9
]


def test_bad_requests_answer_with_a_reason_and_the_node_lives_on(planner: Planner) -> None:
    good = planner.call(make_request())
    assert good.success
    for request, words in BAD_REQUESTS:
        response = planner.call(request)
        if words is None:
            assert response.success, response.message
            continue
        assert not response.success, words
        assert words in response.message, (words, response.message)
        assert len(response.configuration.position) == 0
    again = planner.call(make_request())
    assert again.success
    np.testing.assert_array_equal(again.configuration.position, good.configuration.position)
    assert planner.node.failures == sum(words is not None for _, words in BAD_REQUESTS)


#: The whole float64 range, its extremes and its special values.
finite_or_not = st.one_of(
    st.floats(-4.0, 4.0),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from(
        [0.0, -0.0, math.nan, math.inf, -math.inf, 1e300, -1e-300, 1e308, -1e308, 5e-324]
    ),
)


@settings(
    max_examples=60,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(
    point=st.tuples(finite_or_not, finite_or_not, st.sampled_from([0.0, 0.0, 1e-3, math.nan])),
    normal=st.tuples(finite_or_not, finite_or_not, st.sampled_from([0.0, 0.0, 0.5, math.inf])),
    criterion=st.sampled_from(
        ["", "a_x", "k_x_over_m_x", "effective_mass", "peak_penetration", "A_X", "penetration"]
    ),
    speed=finite_or_not,
    h1=finite_or_not,
    stiffness=st.one_of(st.floats(-1e6, 1e7), st.floats(), st.just(math.nan)),
    sweep=st.booleans(),
)
def test_any_request_gets_an_answer(
    planner: Planner, point, normal, criterion, speed, h1, stiffness, sweep
) -> None:
    response = planner.call(
        make_request(
            point,
            normal,
            criterion,
            approach_speed=speed,
            h1=h1,
            wall_stiffness=stiffness,
            return_sweep=sweep,
        )
    )
    assert response.message
    # every refusal names its reason; "internal error" is a bug in the planner
    assert "internal error" not in response.message, response.message
    assert planner.node.guard.total == 0, planner.node.guard.last_error
    if response.success:
        values = [
            response.a_x,
            response.c_x,
            response.effective_mass,
            response.predicted_peak_penetration,
            *response.configuration.position,
            *response.configuration.velocity,
        ]
        assert all(math.isfinite(v) for v in values)
        tip = ArmModel().tip_position(np.asarray(response.configuration.position))
        np.testing.assert_allclose(tip, point[:2], atol=1e-9)


def test_several_clients_at_once(planner: Planner, reference: ImpactPlanner) -> None:
    cases = [
        ((1.5, 0.5, 0.0), (-1.0, 0.0, 0.0), "a_x"),
        ((2.2, -0.4, 0.0), (-0.6, 0.8, 0.0), "peak_penetration"),
        ((0.4, 1.1, 0.0), (0.3, -1.0, 0.0), "k_x_over_m_x"),
        ((-1.2, -1.6, 0.0), (1.0, 1.0, 0.0), "effective_mass"),
    ]
    expected = [reference.plan(p[:2], n, criterion=c).q for p, n, c in cases]
    clients = [
        planner.client_node.create_client(PlanImpact, SERVICE_NAME) for _ in range(len(cases))
    ]
    for client in clients:
        assert wait_for(client.service_is_ready, TIMEOUT)
    results: dict[int, list] = {}
    start = threading.Barrier(len(cases))

    def work(k: int) -> None:
        start.wait()
        futures = [
            clients[k].call_async(make_request(*cases[k], return_sweep=(i % 2 == 1)))
            for i in range(5)
        ]  # all in flight together
        results[k] = [f.result() if wait_for(f.done, TIMEOUT) else None for f in futures]

    threads = [threading.Thread(target=work, args=(k,)) for k in range(len(cases))]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=2 * TIMEOUT)
    for k, responses in results.items():
        for response in responses:
            assert response is not None and response.success, k
            np.testing.assert_allclose(response.configuration.position, expected[k], atol=1e-12)
    assert len(results) == len(cases)


def test_bad_start_parameters_are_refused(ros_context) -> None:
    with pytest.raises(ParameterConfigError, match="kd"):
        ImpactPlannerNode(
            context=ros_context, parameter_overrides=[Parameter("kd", value=[200.0, 0.0, 100.0])]
        )
    with pytest.raises(ParameterConfigError, match="samples"):
        ImpactPlannerNode(context=ros_context, parameter_overrides=[Parameter("samples", value=4)])


def test_run_time_parameters(planner: Planner) -> None:
    node = planner.node
    before = planner.call(make_request(criterion="k_x_over_m_x"))
    result = node.set_parameters([Parameter("kd", value=[200.0, -1.0, 100.0])])[0]
    assert not result.successful and "kd" in result.reason
    assert list(node.get_parameter("kd").value) == list(KD)
    same = planner.call(make_request(criterion="k_x_over_m_x"))
    assert same.k_x_over_m_x == before.k_x_over_m_x
    result = node.set_parameters([Parameter("kd", value=[400.0, 300.0, 200.0])])[0]
    assert result.successful
    doubled = planner.call(make_request(criterion="k_x_over_m_x"))
    assert doubled.k_x_over_m_x == pytest.approx(2.0 * before.k_x_over_m_x, rel=1e-9)


class _Broken:
    """Stands in for the search and fails inside it, as a bug would."""

    def plan(self, *_args: object, **_kwargs: object) -> None:
        raise RuntimeError("injected fault")


def test_an_exception_inside_the_service_answers_and_the_node_serves_on(
    planner: Planner, monkeypatch
) -> None:
    good = planner.call(make_request())
    monkeypatch.setattr(planner.node, "_planner", _Broken())
    failed = planner.call(make_request())
    assert not failed.success
    assert failed.message.startswith("internal error") and "injected fault" in failed.message
    assert planner.node.guard.errors == {"plan_impact": 1}
    monkeypatch.undo()
    again = planner.call(make_request())
    assert again.success
    np.testing.assert_array_equal(again.configuration.position, good.configuration.position)
