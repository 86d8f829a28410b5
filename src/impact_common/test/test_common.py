"""impact_common: joint-state checks, parameter tables and the process launcher."""

from __future__ import annotations

import math

import pytest
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from impact_common.joint_state import InvalidMessage, JointStateReader
from impact_common.params import (
    Bound,
    ParameterConfigError,
    ParamSpec,
    at_least,
    between,
    declare_parameters,
    descriptor,
    greater_than,
    length,
    non_negative,
    one_of,
    positive,
)
from impact_common.processes import PDEATHSIG, NodeProcess, executable_path
from impact_common.testing import wait_for

NAMES = ("joint1", "joint2", "joint3")


def test_reader_maps_reordered_names():
    reader = JointStateReader(NAMES)
    msg = JointState(name=["joint3", "joint1", "joint2"], position=[3.0, 1.0, 2.0])
    assert reader.read(msg, "position").tolist() == [1.0, 2.0, 3.0]
    # Unnamed messages are taken in model order.
    assert reader.read(JointState(position=[1.0, 2.0, 3.0]), "position").tolist() == [1, 2, 3]


@pytest.mark.parametrize(
    ("msg", "match"),
    [
        (JointState(name=list(NAMES), position=[1.0, 2.0]), "2 values"),
        (JointState(name=list(NAMES), position=[1.0, math.nan, 2.0]), "non-finite"),
        (JointState(name=["joint1", "joint2", "elbow"], position=[1.0] * 3), "unknown"),
        (JointState(name=["joint1", "joint1", "joint2"], position=[1.0] * 3), "missing"),
        (JointState(name=list(NAMES), position=[1.0, math.inf, 2.0]), "non-finite"),
    ],
)
def test_reader_rejects_bad_messages(msg, match):
    with pytest.raises(InvalidMessage, match=match):
        JointStateReader(NAMES).read(msg, "position")


def test_reader_allows_empty_optional_field():
    reader = JointStateReader(NAMES)
    assert reader.read(JointState(position=[0.0] * 3), "velocity", allow_empty=True) is None
    with pytest.raises(InvalidMessage):
        reader.read(JointState(position=[0.0] * 3), "velocity")


def test_checks_give_reasons():
    assert positive(1.0) is None and "> 0" in positive(0.0)
    assert non_negative([0.0, 1.0]) is None and ">= 0" in non_negative([1.0, -1.0])
    assert "finite" in positive(math.nan)
    assert length(3)([1, 2, 3]) is None and "3 values" in length(3)([1, 2])
    assert one_of("a", "b")("a") is None and "one of" in one_of("a", "b")("c")
    spec = ParamSpec("kd", [1.0], "x", checks=(positive,))
    assert spec.validate(["text"]).startswith("kd: invalid value")


SPECS = (
    ParamSpec("gain", 1.0, "a gain", read_only=False, checks=(non_negative,)),
    ParamSpec("mode", "a", "a mode", checks=(one_of("a", "b"),)),
)


def test_declare_validates_start_values(ros_context):
    import rclpy

    good = rclpy.create_node("params_good", context=ros_context)
    assert declare_parameters(good, SPECS) == {"gain": 1.0, "mode": "a"}
    # Run time: a bad value is refused with the reason and the old value stays.
    result = good.set_parameters([Parameter("gain", value=-2.0)])[0]
    assert not result.successful and "gain: must be >= 0" in result.reason
    assert good.get_parameter("gain").value == 1.0
    assert good.set_parameters([Parameter("gain", value=3.0)])[0].successful
    assert not good.set_parameters([Parameter("mode", value="b")])[0].successful  # read-only
    good.destroy_node()
    bad = rclpy.create_node(
        "params_bad",
        context=ros_context,
        parameter_overrides=[Parameter("gain", value=-1.0), Parameter("mode", value="z")],
    )
    with pytest.raises(ParameterConfigError, match=r"gain: must be >= 0.*mode: must be one of"):
        declare_parameters(bad, SPECS)
    wrong_type = rclpy.create_node(
        "params_type", context=ros_context, parameter_overrides=[Parameter("gain", value="x")]
    )
    with pytest.raises(ParameterConfigError, match="gain: wrong type"):
        declare_parameters(wrong_type, SPECS)


def test_executables_resolve_like_ros2_run_and_stop_cleanly(tmp_path):
    assert executable_path("impact_sim", "simulator").name == "simulator"
    with pytest.raises(FileNotFoundError, match="no executable"):
        executable_path("impact_sim", "no_such_exe")
    log = tmp_path / "p.log"
    proc = NodeProcess("impact_planner", "impact_planner", log_path=log).start()
    assert wait_for(lambda: "serving /plan_impact" in log.read_text(), timeout=60)
    assert proc.running()
    assert proc.stop() == 0  # SIGINT once up → the node's clean shutdown path, exit 0
    assert not proc.running()


PARENT = """
import sys, time
from impact_common.processes import NodeProcess
from impact_common.testing import wait_for
proc = NodeProcess("impact_planner", "impact_planner", log_path=sys.argv[1]).start()
assert wait_for(lambda: "serving /plan_impact" in open(sys.argv[1]).read(), timeout=60)
print(proc.pid, flush=True)
time.sleep(600)
"""


def _alive(pid: int) -> bool:
    """The process ``pid`` exists and is not a zombie."""
    try:
        with open(f"/proc/{pid}/stat") as stat:
            return stat.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


@pytest.mark.skipif(not PDEATHSIG, reason="no setpriv: no parent-death signal on this system")
def test_a_node_process_ends_when_its_parent_is_killed(tmp_path):
    """A parent killed without stopping its node (SIGKILL, as a segfault ends it): the node
    gets SIGTERM from the kernel and ends; it is not left running in its own session."""
    import signal
    import subprocess
    import sys

    log = tmp_path / "planner.log"
    with subprocess.Popen(
        [sys.executable, "-c", PARENT, str(log)], stdout=subprocess.PIPE, text=True
    ) as parent:
        try:
            child = int(parent.stdout.readline())
            assert _alive(child)
            parent.send_signal(signal.SIGKILL)
            parent.wait(timeout=10)
            assert wait_for(lambda: not _alive(child), timeout=20), "the node outlived its parent"
        finally:
            parent.kill()


def _all_tables():
    from impact_control.controller_params import PARAMETERS as controller
    from impact_planner.planner_params import PARAMETERS as planner
    from impact_sim.simulator_params import PARAMETERS as simulator

    return [spec for table in (controller, planner, simulator) for spec in table]


@pytest.mark.parametrize("spec", _all_tables(), ids=lambda s: s.name)
def test_descriptor_range_is_exactly_what_the_checks_accept(spec):
    d = descriptor(spec)
    assert d.description == spec.description and d.read_only == spec.read_only
    if isinstance(spec.default, float) and any(isinstance(c, Bound) for c in spec.checks):
        (rng,) = d.floating_point_range
        lo, hi = rng.from_value, rng.to_value
        # Every value the checks accept is inside the range (so rclpy's own range check can
        # never refuse a valid value) and the range is tight: just outside it is refused.
        for v in (lo, hi, lo + 1e-9, hi - 1e-9, 0.5 * (lo + hi), lo + 1.0, hi - 1.0, 1e300):
            if math.isfinite(v) and spec.validate(v) is None:
                assert lo <= v <= hi, (spec.name, v)
        for v in (math.nextafter(lo, -math.inf), math.nextafter(hi, math.inf)):
            assert spec.validate(v) is not None, (spec.name, v)
        assert not d.integer_range
    elif isinstance(spec.default, int) and any(isinstance(c, Bound) for c in spec.checks):
        (rng,) = d.integer_range
        assert spec.validate(rng.from_value) is None and spec.validate(rng.to_value) is None
        assert spec.validate(rng.from_value - 1) and spec.validate(rng.to_value + 1)
        assert rng.step == 1
    else:
        assert not d.floating_point_range and not d.integer_range
    if spec.checks and not isinstance(spec.default, str):
        assert d.additional_constraints, spec.name


def test_open_ends_and_text():
    assert descriptor(ParamSpec("k", 1.0, "k", checks=(positive,))).additional_constraints == "> 0"
    d = descriptor(
        ParamSpec("n", 3, "n", checks=(greater_than(1.5), Bound(upper=7, upper_open=True)))
    )
    assert (d.integer_range[0].from_value, d.integer_range[0].to_value) == (2, 6)
    assert d.additional_constraints == "> 1.5; < 7"
    assert "must be in [0, 99]" in between(0, 99)(100)
    assert "must be > 1.5" in greater_than(1.5)(1.5) and greater_than(1.5)(1.6) is None
    assert at_least(16)(15) == "must be >= 16, got 15"


def test_tools_see_the_range_and_refusals_keep_the_checks_reason(ros_context):
    import rclpy

    node = rclpy.create_node("params_describe", context=ros_context)
    declare_parameters(node, SPECS)
    (rng,) = node.describe_parameter("gain").floating_point_range
    assert (rng.from_value, rng.to_value) == (0.0, math.inf)
    for bad, words in ((-2.0, "gain: must be >= 0"), (math.nan, "gain: must be finite")):
        result = node.set_parameters([Parameter("gain", value=bad)])[0]
        assert not result.successful and words in result.reason, result.reason  # not rclpy's
        result = node.set_parameters_atomically([Parameter("gain", value=bad)])
        assert not result.successful and words in result.reason, result.reason
    assert node.get_parameter("gain").value == 1.0
    result = node.set_parameters([Parameter("gain", value="high")])[0]
    assert not result.successful and "Wrong parameter type" in result.reason
    node.destroy_node()
