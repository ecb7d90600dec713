"""loop_echo: the far end of the transport benchmark.

Echoes every sensor_msgs/JointState from /bench/ping to /bench/pong with the
graph's loop QoS, doing nothing else, so the round trip measured by
``rehab bench --loop`` is the transport's own limit between two rclpy
processes.
"""
from __future__ import annotations

from rclpy.node import Node
from sensor_msgs.msg import JointState

from rehab_control import ros_interface as ri

PING = "/bench/ping"
PONG = "/bench/pong"
PARAMETERS: list[ri.Param] = []


class LoopEcho(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__("loop_echo", **kwargs)
        self.pub = self.create_publisher(JointState, PONG, ri.LOOP_QOS)
        self.create_subscription(JointState, PING, self.pub.publish, ri.LOOP_QOS)


def main(args: list[str] | None = None) -> int:
    return ri.run_node(LoopEcho, args)

if __name__ == "__main__":
    raise SystemExit(main())
