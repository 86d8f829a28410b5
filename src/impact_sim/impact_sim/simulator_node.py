"""ROS 2 node `impact_sim` (skeleton: declares its parameters, logs them, spins)."""

from __future__ import annotations

import sys

from impact_common.params import ParamSpec, declare_parameters
from impact_common.spin import run_node
from rclpy.node import Node

PARAMETERS: tuple[ParamSpec, ...] = ()


class SimulatorNode(Node):
    """The `impact_sim` node."""

    def __init__(self) -> None:
        super().__init__("impact_sim")
        values = declare_parameters(self, PARAMETERS)
        self.get_logger().info(f"started with parameters {values}")


def main(args: list[str] | None = None) -> int:
    """Entry point of the executable."""
    return run_node(SimulatorNode, args)


if __name__ == "__main__":
    sys.exit(main())
