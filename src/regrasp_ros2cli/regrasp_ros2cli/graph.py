"""`ros2 service|topic|param`: the graph verbs, over rclpy, printing what ros2cli prints.

There is no ros2 daemon here: every command starts its own hidden node. Commands about
one named entity wait for it (the service, the node, a publisher of the topic) with a
timeout; listing commands spin `--spin-time` seconds for discovery first, as ros2cli
does without its daemon.
"""
from __future__ import annotations

import math
import os
import statistics
import sys
import time
from collections import deque
from contextlib import contextmanager

import rclpy
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from . import messages
from .messages import InterfaceError

NODE_PREFIX = "_ros2cli"
DEFAULT_TRUNCATE_LENGTH = 128


class CliError(RuntimeError):
    """An error ros2cli would report (printed without a traceback, exit code 1)."""


@contextmanager
def cli_node(what: str):
    rclpy.init(args=[])
    node = rclpy.create_node(f"{NODE_PREFIX}_{what}_{os.getpid()}", start_parameter_services=False)
    try:
        yield node
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def spin_for(node, seconds: float) -> None:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=min(0.05, max(0.0, deadline - time.monotonic())))


def wait_until(node, predicate, timeout: float | None) -> bool:
    """Spin until predicate() holds; False when timeout (s, None = forever) passed first."""
    deadline = None if timeout is None else time.monotonic() + timeout
    while not predicate():
        if deadline is not None and time.monotonic() > deadline:
            return False
        rclpy.spin_once(node, timeout_sec=0.05)
    return True


def _hidden(name: str) -> bool:
    return any(part.startswith("_") for part in name.split("/") if part)


def absolute(name: str) -> str:
    return name if name.startswith("/") else "/" + name


# ------------------------------------------------------------------------------ service
def service_main(args) -> int:
    if args.verb == "call":
        return service_call(args)
    with cli_node("service") as node:
        spin_for(node, args.spin_time)
        services = sorted(node.get_service_names_and_types())
        if args.verb == "list":
            for name, types in services:
                if _hidden(name) and not args.include_hidden_services:
                    continue
                print(f"{name} [{', '.join(types)}]" if args.show_types else name)
            return 0
        # type
        for name, types in services:
            if name == absolute(args.service_name):
                print("\n".join(types))
                return 0
        raise CliError(f"Unable to find service '{args.service_name}'")


def service_call(args) -> int:
    srv = messages.get_interface(args.service_type, "srv")
    if not hasattr(srv, "Request") or not hasattr(srv, "Response"):
        raise CliError("The passed type is not a service")
    values = sys.stdin.read() if args.stdin else args.values
    try:
        request = messages.message_from_yaml(srv.Request, values)
    except InterfaceError as exc:
        raise CliError(f"Failed to populate field: {exc}") from None
    if args.rate is not None and args.rate <= 0:
        raise CliError("rate must be greater than zero")
    pkg, _, name = messages.split_type(args.service_type, "srv")
    with cli_node(f"requester_{pkg}_{name}") as node:
        client = node.create_client(srv, args.service_name)
        if not client.service_is_ready():
            print("waiting for service to become available...", flush=True)
            client.wait_for_service()
        while True:
            print(f"requester: making request: {request!r}\n", flush=True)
            last = time.monotonic()
            future = client.call_async(request)
            rclpy.spin_until_future_complete(node, future)
            if future.result() is None:
                raise CliError(f"Exception while calling service: {future.exception()!r}")
            print(f"response:\n{future.result()!r}\n", flush=True)
            if args.rate is None:
                return 0
            time.sleep(max(0.0, last + 1.0 / args.rate - time.monotonic()))


# ------------------------------------------------------------------------------ topic
def _publishers(node, topic):
    return node.get_publishers_info_by_topic(topic)


def adapted_qos(infos, depth: int = 10) -> QoSProfile:
    """The subscription QoS that matches every offered profile and keeps what they keep:
    reliable when all publishers are, transient-local (latched) when all publishers are."""
    reliable = bool(infos) and all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
    latched = bool(infos) and all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
    return QoSProfile(depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def _qos_from_args(args, infos) -> QoSProfile:
    qos = adapted_qos(infos, args.qos_depth or 10)
    if args.qos_reliability:
        qos.reliability = ReliabilityPolicy[args.qos_reliability.upper()]
    if args.qos_durability:
        qos.durability = DurabilityPolicy[args.qos_durability.upper()]
    return qos


def _topic_type(node, topic: str, given: str | None, timeout: float | None) -> str:
    if given:
        return given
    warned = []

    def known():
        types = dict(node.get_topic_names_and_types()).get(topic)
        if not types and not warned:
            print(f"WARNING: topic [{topic}] does not appear to be published yet", file=sys.stderr, flush=True)
            warned.append(1)
        return bool(types)
    if not wait_until(node, known, timeout):
        raise CliError(f"Could not determine the type for the passed topic '{topic}'")
    types = dict(node.get_topic_names_and_types())[topic]
    if len(types) > 1:
        raise CliError(f"topic '{topic}' has more than one type: {', '.join(types)}")
    return types[0]


def topic_main(args) -> int:
    with cli_node("topic") as node:
        if args.verb == "list":
            spin_for(node, args.spin_time)
            return _topic_list(node, args)
        topic = absolute(args.topic_name)
        if args.verb == "info":
            spin_for(node, args.spin_time)
            return _topic_info(node, topic, args.verbose)
        wait_until(node, lambda: bool(_publishers(node, topic)), args.spin_time)
        type_str = _topic_type(node, topic, getattr(args, "message_type", None), None)
        cls = messages.get_interface(type_str)
        if args.verb == "echo":
            return _topic_echo(node, topic, cls, args)
        return _topic_hz(node, topic, cls, args)


def _topic_list(node, args) -> int:
    topics = sorted(node.get_topic_names_and_types())
    if args.verbose:
        for title, count, word in (("Published topics:", node.count_publishers, "publisher"),
                                   ("Subscribed topics:", node.count_subscribers, "subscriber")):
            print(title)
            for name, types in topics:
                n = count(name)
                if n:
                    print(f" * {name} [{', '.join(types)}] {n} {word}{'s' if n > 1 else ''}")
            print()
        return 0
    for name, types in topics:
        print(f"{name} [{', '.join(types)}]" if args.show_types else name)
    return 0


def _topic_info(node, topic: str, verbose: bool) -> int:
    types = dict(node.get_topic_names_and_types()).get(topic)
    if not types:
        raise CliError(f"Unknown topic '{topic}'")
    print(f"Type: {', '.join(types)}")
    pubs, subs = node.get_publishers_info_by_topic(topic), node.get_subscriptions_info_by_topic(topic)
    if verbose:
        print()
    print(f"Publisher count: {len(pubs)}")
    for info in pubs if verbose else ():
        print(f"\n{info}\n")
    if verbose:
        print()
    print(f"Subscription count: {len(subs)}")
    for info in subs if verbose else ():
        print(f"\n{info}\n")
    return 0


def _topic_echo(node, topic: str, cls, args) -> int:
    truncate = None if args.full_length else args.truncate_length
    fields = args.field.split(".") if args.field else []
    got = []

    def on_msg(msg):
        value = msg
        for f in fields:
            if not hasattr(value, f):
                raise CliError(f"Invalid field '{args.field}': {messages.type_name(msg)} has no '{f}'")
            value = getattr(value, f)
        text = messages.value_to_yaml(value, truncate, args.no_arr, args.no_str)
        sys.stdout.write(text + "---\n")
        sys.stdout.flush()
        got.append(1)

    node.create_subscription(cls, topic, on_msg, _qos_from_args(args, _publishers(node, topic)))
    limit = 1 if args.once else args.times
    deadline = None if args.timeout is None else time.monotonic() + args.timeout
    while limit is None or len(got) < limit:
        if deadline is not None and time.monotonic() > deadline:
            raise CliError(f"no message on {topic} within {args.timeout:g} s")
        rclpy.spin_once(node, timeout_sec=0.1)
    return 0


def _topic_hz(node, topic: str, cls, args) -> int:
    stamps: deque = deque(maxlen=args.window)
    node.create_subscription(cls, topic, lambda _raw: stamps.append(time.monotonic()),
                             adapted_qos(_publishers(node, topic)), raw=True)
    next_print = time.monotonic() + 1.0
    while True:
        rclpy.spin_once(node, timeout_sec=0.05)
        if time.monotonic() < next_print:
            continue
        next_print += 1.0
        if len(stamps) < 2:
            continue
        gaps = [b - a for a, b in zip(list(stamps)[:-1], list(stamps)[1:])]
        mean = statistics.fmean(gaps)
        std = math.sqrt(statistics.fmean([(g - mean) ** 2 for g in gaps]))
        print(f"average rate: {1.0 / mean:.3f}\n\tmin: {min(gaps):.3f}s max: {max(gaps):.3f}s "
              f"std dev: {std:.5f}s window: {len(stamps)}", flush=True)


# ------------------------------------------------------------------------------ param
TYPE_NAMES = {0: "not set", 1: "boolean", 2: "integer", 3: "double", 4: "string", 5: "byte array",
              6: "boolean array", 7: "integer array", 8: "double array", 9: "string array"}
GET_LABELS = {1: ("Boolean value is:", "bool_value"), 2: ("Integer value is:", "integer_value"),
              3: ("Double value is:", "double_value"), 4: ("String value is:", "string_value"),
              5: ("Byte values are:", "byte_array_value"), 6: ("Boolean values are:", "bool_array_value"),
              7: ("Integer values are:", "integer_array_value"), 8: ("Double values are:", "double_array_value"),
              9: ("String values are:", "string_array_value")}


def _param_call(node, node_name: str, srv_name: str, srv_type, request, timeout: float):
    client = node.create_client(srv_type, f"{node_name}/{srv_name}")
    if not client.wait_for_service(timeout_sec=timeout):
        raise CliError("Node not found")
    future = client.call_async(request)
    rclpy.spin_until_future_complete(node, future, timeout_sec=timeout)
    if future.result() is None:
        raise CliError(f"Exception while calling service of node '{node_name}': {future.exception()!r}")
    return future.result()


def param_main(args) -> int:
    from rcl_interfaces.srv import DescribeParameters, GetParameters, ListParameters, SetParameters
    from rclpy.parameter import get_parameter_value

    target = absolute(args.node_name)
    with cli_node("param") as node:
        if args.verb == "list":
            resp = _param_call(node, target, "list_parameters", ListParameters,
                               ListParameters.Request(prefixes=[args.param_prefixes] if args.param_prefixes else []),
                               args.timeout)
            for name in sorted(resp.result.names):
                print(f"  {name}")
            return 0
        if args.verb == "get":
            resp = _param_call(node, target, "get_parameters", GetParameters,
                               GetParameters.Request(names=[args.parameter_name]), args.timeout)
            if not resp.values:
                raise CliError("Parameter not set")
            pv = resp.values[0]
            if pv.type == 0:
                print("Parameter not set.")
                return 0
            label, attr = GET_LABELS[pv.type]
            value = getattr(pv, attr)
            if hasattr(value, "tolist"):
                value = value.tolist()
            print(value if args.hide_type else f"{label} {value}")
            return 0
        if args.verb == "set":
            from rcl_interfaces.msg import Parameter
            req = SetParameters.Request(parameters=[Parameter(name=args.parameter_name,
                                                              value=get_parameter_value(args.value))])
            result = _param_call(node, target, "set_parameters", SetParameters, req, args.timeout).results[0]
            if result.successful:
                print("Set parameter successful" + (f": {result.reason}" if result.reason else ""))
                return 0
            print("Setting parameter failed" + (f": {result.reason}" if result.reason else ""), file=sys.stderr)
            return 1
        # describe
        resp = _param_call(node, target, "describe_parameters", DescribeParameters,
                           DescribeParameters.Request(names=list(args.parameter_names)), args.timeout)
        for d in resp.descriptors:
            print(f"Parameter name: {d.name}")
            print(f"  Type: {TYPE_NAMES.get(d.type, d.type)}")
            if d.description:
                print(f"  Description: {d.description}")
            constraints = []
            if d.read_only:
                constraints.append("    Read only: true")
            if d.dynamic_typing:
                constraints.append("    Dynamic typing: true")
            for r in list(d.integer_range) + list(d.floating_point_range):
                constraints += [f"    Min value: {r.from_value}", f"    Max value: {r.to_value}"]
                if r.step:
                    constraints.append(f"    Step: {r.step}")
            if d.additional_constraints:
                constraints.append(f"    {d.additional_constraints}")
            if constraints:
                print("  Constraints:")
                print("\n".join(constraints))
        return 0
