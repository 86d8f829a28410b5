"""The main job's options: vectors with negative components, clear refusals, unreachable walls."""

from __future__ import annotations

import math

import pytest

from impact_bringup.job.cli import EXIT_USAGE, attach_negative_values, parse_args
from impact_bringup.job.main import main


@pytest.mark.parametrize(
    "argv",
    [
        ["--wall-point", "1.6,0.8", "--wall-normal", "-0.8,-0.6"],
        ["--wall-point=1.6,0.8", "--wall-normal=-0.8,-0.6"],
    ],
)
def test_negative_components_in_both_spellings(argv):
    args = parse_args(argv)
    assert args.wall_normal == (-0.8, -0.6)
    assert args.wall_point == (1.6, 0.8)


def test_negative_values_of_every_vector_option():
    args = parse_args(["--test-q-deg", "-10,-20,-30", "--wall-point", "-.5,2.4"])
    assert args.test_q_deg == (-10.0, -20.0, -30.0)
    assert args.wall_point == (-0.5, 2.4)


def test_other_options_are_left_alone():
    argv = ["--output", "-x", "--wall-normal", "--h1", "1,2"]
    assert attach_negative_values(argv) == argv


@pytest.mark.parametrize(
    ("argv", "option", "text"),
    [
        (["--wall-normal", "-0.8"], "--wall-normal", "expected two numbers"),
        (["--wall-normal", "-0.8,abc"], "--wall-normal", "comma-separated numbers"),
        (["--wall-point", "1,nan"], "--wall-point", "finite"),
        (["--test-q-deg", "-1,2"], "--test-q-deg", "needs 3 values for paper_3r"),
        (["--h1", "-1,2"], "h1", ">= 0"),
        # the planner's range, not a wider one it would refuse later
        (["--force-limit", "1e-7"], "--force-limit", "[1e-06, 1e+07] N"),
        (["--force-limit", "2e7"], "--force-limit", "[1e-06, 1e+07] N"),
    ],
)
def test_bad_vectors_name_the_option(argv, option, text, capsys):
    with pytest.raises(SystemExit) as exc:
        parse_args(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert option in err and text in err


def test_unreachable_wall_is_refused_before_anything_starts(tmp_path, capsys):
    # 5 m from the base: outside the 3 m reach of the arm; nothing is started or written.
    code = main(["--wall-point", "5,0", "--wall-normal", "-1,0", "--output", str(tmp_path)])
    assert code == EXIT_USAGE
    err = capsys.readouterr().err
    assert "cannot touch the wall" in err and "--wall-point 5,0" in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("value", [1e-7, 2e7, math.inf])
def test_the_study_takes_the_planners_force_limits(value):
    from impact_bringup.study.cli import parser, spec_from_args
    from impact_dynamics.planning.plan_request import REQUEST_RANGES

    with pytest.raises(ValueError, match="--force-limit must be in"):
        spec_from_args(parser().parse_args(["--force-limit", str(value)]))
    low, _ = REQUEST_RANGES["force_limit"]
    spec = spec_from_args(parser().parse_args(["--force-limit", str(low)]))
    assert spec.force_limit == low
