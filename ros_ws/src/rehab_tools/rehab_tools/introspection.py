"""Look inside a running graph without the ros2 CLI: topics and parameters.

:class:`GraphClient` is a hidden rclpy node (name ``_rehab_cli_<pid>``) in
its own context. Topics come from rclpy's graph API
(``get_topic_names_and_types``, ``get_publishers_info_by_topic``, ...);
messages are echoed or timed with a subscription whose QoS matches the
publishers' (transient local when they all are, so latched topics are
echoed too); parameters go through each node's parameter services
(``rcl_interfaces`` ``ListParameters``, ``GetParameters``,
``SetParameters``, ``DescribeParameters``), as ``ros2 param`` does.
The domain is the environment's ``ROS_DOMAIN_ID`` (``rehab up`` prints the
one a node set runs in).
"""
from __future__ import annotations

import array
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import rclpy
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterDescriptor, ParameterType
from rcl_interfaces.srv import DescribeParameters, GetParameters, ListParameters, SetParameters
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import get_parameter_value, parameter_value_to_python
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

__all__ = ["GraphClient", "IntrospectionError", "message_to_data", "PARAMETER_TYPE_NAMES"]

PARAMETER_TYPE_NAMES = {
    ParameterType.PARAMETER_NOT_SET: "not set",
    ParameterType.PARAMETER_BOOL: "bool",
    ParameterType.PARAMETER_INTEGER: "integer",
    ParameterType.PARAMETER_DOUBLE: "double",
    ParameterType.PARAMETER_STRING: "string",
    ParameterType.PARAMETER_BYTE_ARRAY: "byte array",
    ParameterType.PARAMETER_BOOL_ARRAY: "bool array",
    ParameterType.PARAMETER_INTEGER_ARRAY: "integer array",
    ParameterType.PARAMETER_DOUBLE_ARRAY: "double array",
    ParameterType.PARAMETER_STRING_ARRAY: "string array",
}


class IntrospectionError(RuntimeError):
    """A topic or node that is not there, a service that does not answer."""


def _hidden(name: str) -> bool:
    return any(part.startswith("_") for part in name.split("/") if part)


def message_to_data(msg: Any, arrays: bool = True) -> Any:
    """A ROS message as plain dicts/lists/numbers (for YAML or JSON output)."""
    if hasattr(msg, "get_fields_and_field_types"):
        return {name: message_to_data(getattr(msg, name), arrays) for name in msg.get_fields_and_field_types()}
    if isinstance(msg, (bytes, bytearray)):
        return list(msg) if len(msg) != 1 else msg[0]
    if isinstance(msg, (list, tuple, array.array)) or type(msg).__name__ == "ndarray":
        items = list(msg)
        if not arrays and len(items) > 0 and not hasattr(items[0], "get_fields_and_field_types"):
            return f"<sequence of {len(items)}>"
        return [message_to_data(x, arrays) for x in items]
    if hasattr(msg, "item"):  # numpy scalar
        return msg.item()
    return msg


@dataclass
class TopicEndpoints:
    name: str
    types: list[str]
    publishers: int
    subscribers: int


class GraphClient:
    """A hidden node for looking at the graph; use as a context manager."""

    def __init__(self, discovery_s: float = 3.0) -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node(f"_rehab_cli_{os.getpid()}", context=self.context,
                                      start_parameter_services=False, enable_rosout=False)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.discovery_s = discovery_s

    # -- lifetime -------------------------------------------------------------
    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)

    def __enter__(self) -> GraphClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- spinning ---------------------------------------------------------------
    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=min(0.05, max(0.0, end - time.monotonic())))

    def spin_until(self, predicate: Callable[[], bool], timeout: float) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if predicate():
                return True
            self.executor.spin_once(timeout_sec=0.02)
        return predicate()

    def _endpoints_known(self) -> bool:
        """Some other (not hidden) node known, and every such node's publishers discovered
        (every rclpy node has /rosout at least)."""
        others = [(n, ns) for n, ns in self.node.get_node_names_and_namespaces()
                  if not _hidden((ns.rstrip("/") + "/" + n) if ns != "/" else "/" + n)]
        if not others:
            return False
        try:
            return all(self.node.get_publisher_names_and_types_by_node(n, ns) for n, ns in others)
        except Exception:  # noqa: BLE001 - a node that left meanwhile
            return False

    def settle(self, quiet_s: float = 0.3) -> None:
        """Wait for discovery: until the other nodes and their endpoints are known and the graph
        stops changing (at most ``discovery_s``)."""
        end = time.monotonic() + self.discovery_s
        last: Any = None
        stable_since = time.monotonic()
        while time.monotonic() < end:
            snap = (sorted(self.node.get_node_names_and_namespaces()), sorted(self.node.get_topic_names_and_types()))
            if snap != last:
                last, stable_since = snap, time.monotonic()
            elif time.monotonic() - stable_since >= quiet_s and self._endpoints_known():
                return
            self.executor.spin_once(timeout_sec=0.05)

    # -- graph ---------------------------------------------------------------------
    def nodes(self, include_hidden: bool = False) -> list[str]:
        """Fully qualified names of the other nodes."""
        out = []
        for name, ns in self.node.get_node_names_and_namespaces():
            fq = (ns.rstrip("/") + "/" + name) if ns != "/" else "/" + name
            if fq == self.node.get_fully_qualified_name():
                continue
            if include_hidden or not _hidden(fq):
                out.append(fq)
        return sorted(set(out))

    def topics(self, include_hidden: bool = False) -> list[TopicEndpoints]:
        out = []
        for name, types in sorted(self.node.get_topic_names_and_types()):
            if not include_hidden and _hidden(name):
                continue
            pubs = [i for i in self.node.get_publishers_info_by_topic(name) if not _hidden(i.node_name)]
            subs = [i for i in self.node.get_subscriptions_info_by_topic(name)
                    if i.node_name != self.node.get_name()]
            out.append(TopicEndpoints(name, list(types), len(pubs), len(subs)))
        return out

    def publishers_info(self, topic: str) -> list[Any]:
        return list(self.node.get_publishers_info_by_topic(topic))

    def subscriptions_info(self, topic: str) -> list[Any]:
        return [i for i in self.node.get_subscriptions_info_by_topic(topic) if i.node_name != self.node.get_name()]

    def wait_for_topic(self, topic: str, timeout: float) -> str:
        """The type of ``topic`` once it has a publisher."""
        def found() -> bool:
            return bool(self.node.get_publishers_info_by_topic(topic))

        if not self.spin_until(found, timeout):
            known = ", ".join(t.name for t in self.topics()) or "none"
            raise IntrospectionError(f"no publisher of {topic} within {timeout:g} s; topics: {known}")
        return self.node.get_publishers_info_by_topic(topic)[0].topic_type

    def subscriber_qos(self, topic: str, depth: int = 100) -> QoSProfile:
        """A QoS that matches every publisher of ``topic`` (latched if they all are)."""
        infos = self.publishers_info(topic)
        reliable = bool(infos) and all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
        latched = bool(infos) and all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
        return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                          reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)

    def subscribe(self, topic: str, callback: Callable[[Any], None], raw: bool = False, timeout: float = 5.0):
        """Subscribe to a running topic with a matching QoS; returns (subscription, type name)."""
        from rehab_contracts.messages import message_class

        msgtype = self.wait_for_topic(topic, timeout)
        try:
            cls = message_class(msgtype)
        except (ImportError, AttributeError, ValueError) as exc:
            raise IntrospectionError(f"{topic}: message type {msgtype} is not installed here ({exc})") from exc
        sub = self.node.create_subscription(cls, topic, callback, self.subscriber_qos(topic), raw=raw)
        return sub, msgtype

    # -- parameters -------------------------------------------------------------------
    def resolve_node(self, name: str) -> str:
        fq = name if name.startswith("/") else "/" + name
        if not self.spin_until(lambda: fq in self.nodes(include_hidden=True), self.discovery_s):
            raise IntrospectionError(f"node {fq} not found; running nodes: {', '.join(self.nodes()) or 'none'}")
        return fq

    def _call(self, node: str, srv_type: Any, service: str, request: Any, timeout: float = 5.0) -> Any:
        client = self.node.create_client(srv_type, f"{node}/{service}")
        try:
            if not client.wait_for_service(timeout_sec=timeout):
                raise IntrospectionError(f"node {node} has no {service} service (parameter services off?)")
            future = client.call_async(request)
            self.executor.spin_until_future_complete(future, timeout_sec=timeout)
            if not future.done() or future.result() is None:
                raise IntrospectionError(f"{node}/{service} did not answer within {timeout:g} s")
            return future.result()
        finally:
            self.node.destroy_client(client)

    def list_parameters(self, node: str) -> list[str]:
        req = ListParameters.Request(prefixes=[], depth=0)
        return sorted(self._call(node, ListParameters, "list_parameters", req).result.names)

    def get_parameters(self, node: str, names: list[str]) -> dict[str, tuple[str, Any]]:
        """name -> (type name, value) ('not set' and None for an undeclared name)."""
        values = list(self._call(node, GetParameters, "get_parameters", GetParameters.Request(names=names)).values)
        if len(values) != len(names):
            # rclpy answers nothing at all when one name is not declared: ask one by one
            values = []
            for name in names:
                one = self._call(node, GetParameters, "get_parameters", GetParameters.Request(names=[name])).values
                values.append(one[0] if one else None)
        out = {}
        for name, value in zip(names, values, strict=False):
            if value is None:
                out[name] = ("not set", None)
                continue
            py = parameter_value_to_python(value)
            if hasattr(py, "tolist"):
                py = py.tolist()
            elif isinstance(py, (array.array, tuple)):
                py = list(py)
            out[name] = (PARAMETER_TYPE_NAMES.get(value.type, str(value.type)), py)
        return out

    def set_parameter(self, node: str, name: str, value_text: str) -> tuple[bool, str]:
        """Set ``name`` from its YAML text (as ``ros2 param set``); (successful, reason)."""
        value = get_parameter_value(value_text)
        if value.type == ParameterType.PARAMETER_INTEGER:
            # "2" for a double parameter means 2.0 (ros2 param set would refuse it)
            current = self.get_parameters(node, [name]).get(name, ("", None))[0]
            if current == "double":
                value = get_parameter_value(repr(float(value.integer_value)))
        req = SetParameters.Request(parameters=[ParameterMsg(name=name, value=value)])
        res = self._call(node, SetParameters, "set_parameters", req)
        r = res.results[0]
        return bool(r.successful), r.reason

    def describe_parameters(self, node: str, names: list[str]) -> list[ParameterDescriptor]:
        res = self._call(node, DescribeParameters, "describe_parameters", DescribeParameters.Request(names=names))
        return list(res.descriptors)


def run_action(command: str, actions: dict, args, graph: "GraphClient | None" = None,
               interrupted_code: int = 130) -> int:
    """Run ``actions[args.action](args, graph)`` for `rehab topic|param`:
    on ``graph`` if one is open, else on a GraphClient made for the call; an
    IntrospectionError becomes a one-line message and exit code 2."""
    import sys

    try:
        action = actions[args.action]
        if graph is not None:
            return action(args, graph)
        with GraphClient(discovery_s=args.discovery) as g:
            return action(args, g)
    except IntrospectionError as exc:
        print(f"rehab {command}: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return interrupted_code
