"""Start the suite's three nodes as separate processes (as ``ros2 run`` would) and stop them all.

No launch files come from PyPI, so this is the suite's launcher: each node runs its installed
executable with its installed params file and the caller's overrides; on exit, Ctrl-C or an
error every process is stopped (SIGINT, then SIGTERM, then SIGKILL) and none is left running.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ament_index_python.packages import get_package_share_directory

from impact_common.processes import NodeProcess


@dataclass(frozen=True)
class NodeSpec:
    """One node of the suite: package, executable, node name, params file in share/<pkg>/config."""

    package: str
    executable: str
    node_name: str
    params_file: str | None


SUITE_NODES: tuple[NodeSpec, ...] = (
    NodeSpec("impact_sim", "simulator", "impact_sim", "simulator.yaml"),
    NodeSpec("impact_control", "impact_controller", "impact_controller", "controller.yaml"),
    NodeSpec("impact_planner", "impact_planner", "impact_planner", "planner.yaml"),
)


def ros_arg_value(value: Any) -> str:
    """A parameter value as ``-p name:=value`` text (YAML syntax)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(ros_arg_value(v) for v in value) + "]"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def node_ros_args(spec: NodeSpec, overrides: Mapping[str, Any]) -> list[str]:
    """``--ros-args`` list: the installed params file, then ``-p`` overrides."""
    args: list[str] = []
    if spec.params_file:
        path = Path(get_package_share_directory(spec.package), "config", spec.params_file)
        if path.is_file():
            args += ["--params-file", str(path)]
    for name, value in overrides.items():
        args += ["-p", f"{name}:={ros_arg_value(value)}"]
    return args


@dataclass
class Suite:
    """The three nodes as processes. Use as a context manager.

    Args:
        log_dir: each node's stdout/stderr goes to ``<log_dir>/<node>.log``.
        overrides: node name → parameter overrides.
        env: extra environment for the children (e.g. ROS_DOMAIN_ID).
    """

    log_dir: Path
    overrides: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    env: Mapping[str, str] | None = None
    nodes: tuple[NodeSpec, ...] = SUITE_NODES
    processes: dict[str, NodeProcess] = field(default_factory=dict)

    def start(self) -> Suite:
        """Start every node (each in its own process group)."""
        self.log_dir.mkdir(parents=True, exist_ok=True)
        try:
            for spec in self.nodes:
                process = NodeProcess(
                    spec.package,
                    spec.executable,
                    node_ros_args(spec, self.overrides.get(spec.node_name, {})),
                    env=dict(self.env or {}),
                    log_path=self.log_dir / f"{spec.node_name}.log",
                )
                self.processes[spec.node_name] = process.start()
        except BaseException:
            self.stop()
            raise
        return self

    def dead(self) -> list[str]:
        """Names of nodes whose process has exited."""
        return [name for name, proc in self.processes.items() if not proc.running()]

    def log_tail(self, node_name: str, lines: int = 20) -> str:
        """The last lines a node printed."""
        path = self.log_dir / f"{node_name}.log"
        if not path.is_file():
            return ""
        return "\n".join(path.read_text(errors="replace").splitlines()[-lines:])

    def stop(self) -> dict[str, int | None]:
        """Stop every node, last started first; return the exit codes."""
        codes = {}
        for name in reversed(list(self.processes)):
            codes[name] = self.processes[name].stop()
        return codes

    def __enter__(self) -> Suite:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()


def default_env() -> dict[str, str]:
    """Environment passed to the nodes: the caller's, with localhost discovery by default."""
    env = dict(os.environ)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    return env
