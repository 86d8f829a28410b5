"""config/*.yaml against the nodes' parameter tables, and both against the paper's constants.

Each file lists every parameter of its node with the default the table declares, so a user's
copy of it starts from exactly what the node does without it; the paper's numbers themselves
(K_D, the test configuration, the wall, K_e, v₀) have one home, :mod:`impact_dynamics.model.paper`.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from impact_common.robot_params import ROBOT_PARAMETERS
from impact_control.controller_params import ARM_PARAMETERS as CONTROLLER_ARM
from impact_control.controller_params import PARAMETERS as CONTROLLER_TABLE
from impact_dynamics import paper
from impact_planner.planner_params import ARM_PARAMETERS as PLANNER_ARM
from impact_planner.planner_params import PARAMETERS as PLANNER_TABLE
from impact_sim.simulator_params import ARM_PARAMETERS as SIMULATOR_ARM
from impact_sim.simulator_params import PARAMETERS as SIMULATOR_TABLE

# Every node declares the robot's parameters first, then its own arm-dependent ones.
SIMULATOR = (*ROBOT_PARAMETERS, *SIMULATOR_ARM, *SIMULATOR_TABLE)
CONTROLLER = (*ROBOT_PARAMETERS, *CONTROLLER_ARM, *CONTROLLER_TABLE)
PLANNER = (*ROBOT_PARAMETERS, *PLANNER_ARM, *PLANNER_TABLE)

CONFIG = Path(__file__).resolve().parents[1] / "config"
TABLES = {
    "simulator.yaml": ("/**/impact_sim", SIMULATOR),
    "controller.yaml": ("/**/impact_controller", CONTROLLER),
    "planner.yaml": ("/**/impact_planner", PLANNER),
}
#: rclpy's own parameters that a file may set beside the table's.
ROS_PARAMETERS = {"use_sim_time"}


@pytest.mark.parametrize("name", sorted(TABLES))
def test_every_parameter_is_listed_with_its_default(name: str) -> None:
    node, table = TABLES[name]
    listed = yaml.safe_load((CONFIG / name).read_text())[node]["ros__parameters"]
    defaults = {spec.name: spec.default for spec in table}
    assert set(listed) - ROS_PARAMETERS == set(defaults), name
    for key, default in defaults.items():
        assert (
            listed[key] == pytest.approx(default)
            if not isinstance(default, str)
            else (listed[key] == default)
        ), (name, key, listed[key], default)


def test_the_tables_default_to_the_papers_constants() -> None:
    sim = {s.name: s.default for s in SIMULATOR}
    ctl = {s.name: s.default for s in CONTROLLER}
    plan = {s.name: s.default for s in PLANNER}
    assert sim["initial_position_deg"] == list(paper.TEST_Q_DEG)
    assert sim["wall_point"] == list(paper.WALL_POINT)
    assert sim["wall_normal"] == list(paper.WALL_NORMAL)
    assert sim["wall_stiffness"] == plan["wall_stiffness"] == paper.WALL_STIFFNESS
    assert sim["approach_speed"] == plan["approach_speed"] == paper.APPROACH_SPEED
    assert ctl["kd"] == plan["kd"] == list(paper.KD)
    assert (ctl["h1"], ctl["h2"], plan["h1"]) == (paper.H1, paper.H2, paper.H1)
    assert ctl["default_normal"] == list(paper.WALL_NORMAL)


def test_the_papers_wall_point_is_the_tip_at_its_test_configuration() -> None:
    import numpy as np

    from impact_dynamics import ArmModel

    tip = ArmModel().tip_position(np.radians(paper.TEST_Q_DEG))
    np.testing.assert_allclose(tip, paper.WALL_POINT, atol=1e-12)
