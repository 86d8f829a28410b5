"""``impact_container``: several of the suite's nodes in one process, served by one executor.

    ros2 run impact_bringup impact_container impact_sim impact_controller \\
        --ros-args --params-file sim.yaml --params-file controller.yaml

ROS 2's composition, for the suite's rclpy nodes: the same node classes as their own
executables (``simulator``, ``impact_controller``, ``impact_planner``), the same topics,
services and parameters over DDS, built in the order named and spun together by one
:class:`~impact_common.hot_loop.HotLoop` (unless the first node's ``executor`` parameter says
``single_threaded``). Parameters come from params files with a section per node name (the
installed ones have); a ``-p name:=value`` would reach every node of the process. A node
named ``/NAMESPACE/NAME`` runs in that namespace (its topics and services under it), so one
process can hold two arms: ``impact_container /left/impact_sim /left/impact_controller
/right/impact_sim /right/impact_controller``, each section of the params file named by the
node's full name (``/left/impact_sim:``).

What it is for: the lockstep hand-over between the simulator and the controller. Between two
processes each step wakes the other process up twice; in one process the controller's answer
is taken from the same kept wait set, with no process to wake. In the bench run of
``docs/performance.md`` the same two nodes ran 1254 steps/s as two processes (535 + 344 µs of
CPU a step) and 2453 /s in one (410 µs). The physics is the same (lockstep steps only on the
command stamped with the state, whatever serves it); what a separate process gives that this
does not is isolation: a crash of one node ends the others of its process.
"""

from __future__ import annotations

import gc
import re
import sys
from collections.abc import Callable, Sequence
from functools import partial

from rclpy.node import Node

from impact_common.spin import EXIT_BAD_PARAMETERS, run_nodes


def _simulator(namespace: str) -> Node:
    from impact_sim.simulator_node import SimulatorNode

    return SimulatorNode(namespace=namespace)


def _controller(namespace: str) -> Node:
    from impact_control.controller_node import ImpactControllerNode

    return ImpactControllerNode(namespace=namespace)


def _planner(namespace: str) -> Node:
    from impact_planner.planner_node import ImpactPlannerNode

    return ImpactPlannerNode(namespace=namespace)


#: Node name → factory (given the node's namespace) of the suite's nodes the container holds.
NODES: dict[str, Callable[[str], Node]] = {
    "impact_sim": _simulator,
    "impact_controller": _controller,
    "impact_planner": _planner,
}

USAGE = (
    f"usage: impact_container NODE [NODE ...] [--ros-args ...]  (NODE: [/NAMESPACE/]NAME, "
    f"NAME: {' | '.join(NODES)}; each node at most once, e.g. /left/impact_sim "
    "/right/impact_sim for two arms)"
)

#: A namespace's tokens (ROS 2 names: letters, digits and _, not starting with a digit).
_TOKEN = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def parse_nodes(argv: Sequence[str]) -> list[tuple[str, str]]:
    """The nodes before ``--ros-args`` (``argv`` without the program name), each as (its
    namespace, its name): ``impact_sim`` → ("", "impact_sim"), ``/left/impact_sim`` →
    ("/left", "impact_sim"). An empty namespace is the process's (``-r __ns:=``, else
    the root).

    Raises:
        ValueError: none, an unknown name, a bad namespace, or a node named twice.
    """
    words = list(argv[: argv.index("--ros-args")] if "--ros-args" in argv else argv)
    if not words:
        raise ValueError("no node named")
    nodes = []
    for word in words:
        namespace, _, name = word.rpartition("/")
        if name not in NODES:
            raise ValueError(f"unknown node {name!r} (in {word!r})")
        if word.count("/") and not (
            namespace.startswith("/") and all(_TOKEN.fullmatch(t) for t in namespace[1:].split("/"))
        ):
            raise ValueError(f"bad namespace {namespace!r} in {word!r}: /name[/name...]")
        nodes.append((namespace, name))
    if len(set(nodes)) != len(nodes):
        raise ValueError("a node is named twice")
    return nodes


def main(args: Sequence[str] | None = None) -> int:
    """Entry point of ``impact_container`` (exit 2 on a bad command line or bad parameters)."""
    argv = list(sys.argv if args is None else args)
    try:
        nodes = parse_nodes(argv[1:])
    except ValueError as exc:
        print(f"[ERROR] {exc}\n{USAGE}", file=sys.stderr, flush=True)
        return EXIT_BAD_PARAMETERS
    factories = [partial(NODES[name], namespace) for namespace, name in nodes]

    def last() -> Node:
        # the objects alive after start-up move to the permanent generation: the collector's
        # full passes in the 1 kHz loop scan only what the loop allocated (as the controller's
        # own executable does)
        node = factories[-1]()
        gc.freeze()
        return node

    return run_nodes([*factories[:-1], last], argv)


if __name__ == "__main__":
    sys.exit(main())
