"""loop_echo: the far end of the transport benchmark.

Echoes every sensor_msgs/JointState from /bench/ping to /bench/pong with the
graph's loop QoS, doing nothing else, so the round trip measured by
``rehab bench --loop`` is the transport's own limit between two rclpy
processes.
"""
from __future__ import annotations

from rclpy.node import Node
from sensor_msgs.msg import JointState

from rehab_contracts.node_main import run_node
from rehab_contracts.params import Param
from rehab_contracts.qos import LOOP_QOS

PING = "/bench/ping"
PONG = "/bench/pong"
PARAMETERS: list[Param] = []


class LoopEcho(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__("loop_echo", **kwargs)
        self.pub = self.create_publisher(JointState, PONG, LOOP_QOS)
        self.create_subscription(JointState, PING, self.pub.publish, LOOP_QOS)


def main(args: list[str] | None = None) -> int:
    return run_node(LoopEcho, args)

if __name__ == "__main__":
    raise SystemExit(main())
