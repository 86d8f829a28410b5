"""Start the suite's three nodes as processes (as ``ros2 run`` would) and stop them all.

No launch files come from PyPI, so this is the suite's launcher: each node runs its installed
executable with its installed params file and the caller's overrides; on exit, Ctrl-C or an
error every process is stopped (SIGINT, then SIGTERM, then SIGKILL) and none is left running.
Nodes named in ``composed`` run together in one ``impact_container`` process instead
(:mod:`impact_bringup.graph.container`), their overrides in a params file of their own.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from ament_index_python.packages import get_package_share_directory

from impact_bringup.graph.discovery_profile import with_discovery_profile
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

#: The lockstep pair: the nodes the job runs in one process unless asked for separate ones.
PAIRED: tuple[str, ...] = ("impact_sim", "impact_controller")


def ros_arg_value(value: Any) -> str:
    """A parameter value as ``-p name:=value`` text (YAML syntax)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(ros_arg_value(v) for v in value) + "]"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def installed_params(spec: NodeSpec) -> list[str]:
    """``--params-file`` of the node's installed params file (none when it has none)."""
    if spec.params_file:
        path = Path(get_package_share_directory(spec.package), "config", spec.params_file)
        if path.is_file():
            return ["--params-file", str(path)]
    return []


def node_ros_args(spec: NodeSpec, overrides: Mapping[str, Any], namespace: str = "") -> list[str]:
    """``--ros-args`` list: the installed params file, then ``-p`` overrides, then the
    namespace (``-r __ns:=``) when not the root."""
    args = installed_params(spec)
    for name, value in overrides.items():
        args += ["-p", f"{name}:={ros_arg_value(value)}"]
    return args + (["-r", f"__ns:={namespace}"] if namespace else [])


def container_ros_args(
    specs: Sequence[NodeSpec],
    overrides: Mapping[str, Mapping[str, Any]],
    params_path: Path,
    namespace: str = "",
) -> list[str]:
    """``--ros-args`` of a container of ``specs``: every installed params file, then
    ``params_path`` (written here) with each node's overrides in its own section, named by
    the node's full name in ``namespace`` (a ``-p`` would reach every node of the process)."""
    sections = {
        f"{namespace}/{spec.node_name}": {
            "ros__parameters": _plain(dict(overrides.get(spec.node_name, {})))
        }
        for spec in specs
    }
    params_path.parent.mkdir(parents=True, exist_ok=True)
    params_path.write_text(yaml.safe_dump(sections, sort_keys=False))
    args: list[str] = []
    for spec in specs:
        args += installed_params(spec)
    return [*args, "--params-file", str(params_path)]


def container_process(
    names: Sequence[str],
    overrides: Mapping[str, Mapping[str, Any]],
    params_path: Path,
    *,
    env: Mapping[str, str] | None = None,
    log_path: Path | None = None,
    nodes: Sequence[NodeSpec] = SUITE_NODES,
    namespace: str = "",
) -> NodeProcess:
    """The ``impact_container`` process (not started) of the suite's nodes ``names`` (in the
    order of ``nodes``), each with its overrides (:func:`container_ros_args`, written to
    ``params_path``), all in ``namespace`` (empty: the root)."""
    specs = [spec for spec in nodes if spec.node_name in names]
    return NodeProcess(
        "impact_bringup",
        "impact_container",
        container_ros_args(specs, overrides, params_path, namespace),
        args=[f"{namespace}/{spec.node_name}" if namespace else spec.node_name for spec in specs],
        env=env,
        log_path=log_path,
    )


def _plain(value: Any) -> Any:
    """``value`` with tuples as lists and numpy scalars as Python ones (YAML-safe)."""
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if hasattr(value, "item"):
        return value.item()
    return value


@dataclass
class Suite:
    """The three nodes as processes. Use as a context manager.

    Args:
        log_dir: each process's stdout/stderr goes to ``<log_dir>/<node>.log`` (a container's
            to ``<log_dir>/<node>+<node>.log``).
        overrides: node name → parameter overrides.
        env: extra environment for the children (e.g. ROS_DOMAIN_ID).
        composed: names of nodes to run together in one ``impact_container`` process (in the
            order of ``nodes``); empty or a single name: every node in a process of its own.
        namespace: every node's namespace (``/left``: its topics and services under it, so
            two suites share one graph); empty: the root.

    Attributes:
        processes: node name → its process (the nodes of a container share one).
    """

    log_dir: Path
    overrides: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    env: Mapping[str, str] | None = None
    nodes: tuple[NodeSpec, ...] = SUITE_NODES
    composed: tuple[str, ...] = ()
    namespace: str = ""
    processes: dict[str, NodeProcess] = field(default_factory=dict)
    _logs: dict[str, Path] = field(default_factory=dict)

    def groups(self) -> list[tuple[NodeSpec, ...]]:
        """The processes to start, each as the nodes it runs (the container where the first of
        ``composed`` is)."""
        together = tuple(s for s in self.nodes if s.node_name in self.composed)
        if len(together) < 2:
            return [(spec,) for spec in self.nodes]
        groups: list[tuple[NodeSpec, ...]] = []
        for spec in self.nodes:
            if spec not in together:
                groups.append((spec,))
            elif spec == together[0]:
                groups.append(together)
        return groups

    def start(self) -> Suite:
        """Start every process (each in its own process group)."""
        self.log_dir.mkdir(parents=True, exist_ok=True)
        try:
            for group in self.groups():
                name = "+".join(spec.node_name for spec in group)
                log_path = self.log_dir / f"{name}.log"
                env = dict(self.env or {})
                if len(group) == 1:
                    (spec,) = group
                    process = NodeProcess(
                        spec.package,
                        spec.executable,
                        node_ros_args(spec, self.overrides.get(spec.node_name, {}), self.namespace),
                        env=env,
                        log_path=log_path,
                    )
                else:
                    process = container_process(
                        [spec.node_name for spec in group],
                        self.overrides,
                        self.log_dir / f"{name}.params.yaml",
                        env=env,
                        log_path=log_path,
                        nodes=self.nodes,
                        namespace=self.namespace,
                    )
                process.start()
                for spec in group:
                    self.processes[spec.node_name] = process
                    self._logs[spec.node_name] = log_path
        except BaseException:
            self.stop()
            raise
        return self

    def dead(self) -> list[str]:
        """Names of nodes whose process has exited."""
        return [name for name, proc in self.processes.items() if not proc.running()]

    def shares_process(self, node_name: str) -> list[str]:
        """The other nodes that run in ``node_name``'s process."""
        proc = self.processes.get(node_name)
        return [n for n, p in self.processes.items() if p is proc and n != node_name]

    def log_tail(self, node_name: str, lines: int = 20) -> str:
        """The last lines a node's process printed."""
        path = self._logs.get(node_name, self.log_dir / f"{node_name}.log")
        if not path.is_file():
            return ""
        return "\n".join(path.read_text(errors="replace").splitlines()[-lines:])

    def stop(self) -> dict[str, int | None]:
        """Stop every process, last started first; return each node's exit code."""
        codes: dict[str, int | None] = {}
        stopped: dict[int, int | None] = {}
        for name in reversed(list(self.processes)):
            proc = self.processes[name]
            if id(proc) not in stopped:
                stopped[id(proc)] = proc.stop()
            codes[name] = stopped[id(proc)]
        return codes

    def __enter__(self) -> Suite:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()


def default_env() -> dict[str, str]:
    """Environment passed to the nodes: the caller's, with localhost discovery by default and
    the suite's Fast DDS discovery profile unless the caller names one
    (:mod:`impact_bringup.graph.discovery_profile`)."""
    env = dict(os.environ)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    with_discovery_profile(env)
    return env
