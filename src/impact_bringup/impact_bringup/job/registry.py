"""The registry of the main job's experiments: each is a function of the experiment runner,
registered by name with how many impacts it plans for a job configuration.

The experiments themselves are :mod:`impact_bringup.job.experiments`; this module only holds the
registry, so that the job's configuration (:mod:`impact_bringup.job.config`), the runner and
the experiments import it without importing each other in a circle.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

#: An experiment's function: runs its impacts on the runner
#: (:class:`impact_bringup.job.runner.ExperimentRunner`), returns them (None for each skipped).
ExperimentFunction = Callable[[Any], list[Any]]


@dataclass(frozen=True)
class Experiment:
    """One experiment of the job.

    Attributes:
        name: the key of its runs in the results and summary.json.
        impacts: how many impacts it plans for a :class:`~impact_bringup.job.config.JobConfig`
            (for progress; a run that skips some lowers the runner's total).
        run: runs its impacts; returns them, None for each impact skipped.
    """

    name: str
    impacts: Callable[[Any], int]
    run: ExperimentFunction


#: The registered experiments by name, in the order the job runs them.
REGISTRY: dict[str, Experiment] = {}


def experiment(
    name: str, impacts: Callable[[Any], int]
) -> Callable[[ExperimentFunction], Experiment]:
    """Register the decorated function as the experiment ``name`` planning ``impacts``."""

    def register(run: ExperimentFunction) -> Experiment:
        if name in REGISTRY:
            raise ValueError(f"experiment {name!r} is registered twice")
        REGISTRY[name] = Experiment(name, impacts, run)
        return REGISTRY[name]

    return register
