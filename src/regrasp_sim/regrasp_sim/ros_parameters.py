"""Declare a node's parameters from their specs (parameter_spec.Param) and police them.

- every parameter gets a descriptor: description with unit and range, a
  FloatingPointRange / IntegerRange where it has one, read_only unless it may change;
- a value given at start that breaks its rules (range, type, choices, length) stops the
  node with one message listing every problem (ParameterError);
- `ros2 param set` of a bad value is refused with the same message and changes nothing;
  an accepted change of a run-time parameter is handed to the node's `apply` callback.
"""
from __future__ import annotations

import sys
from typing import Callable, Optional, Sequence

import rclpy

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node

from .parameter_spec import Param


def plain(value):
    """A parameter value as Python: array-typed values (array.array) as lists."""
    if isinstance(value, (str, bytes)) or not hasattr(value, "__iter__"):
        return value
    return list(value)


class ParameterError(ValueError):
    """A parameter value the node cannot start with."""


def node_or_exit(make: Callable[[], Node], name: str) -> Node:
    """make() (rclpy initialised), or exit 2 with the parameter problems logged: a node given
    bad values does not half-start."""
    try:
        return make()
    except ParameterError as exc:
        rclpy.logging.get_logger(name).fatal(str(exc))
        rclpy.try_shutdown()
        sys.exit(2)


def descriptor(p: Param) -> ParameterDescriptor:
    d = ParameterDescriptor(description=p.summary(), read_only=not p.dynamic)
    if p.range is not None:
        numeric = p.element if p.kind is list else p.kind
        lo, hi = p.range
        if numeric is int:
            d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
        elif numeric is float:
            d.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)]
    if p.choices:
        d.additional_constraints = "one of: " + ", ".join(p.choices)
    return d


class NodeParameters:
    """The declared parameters of `node`; `values` holds the current value of each."""

    def __init__(self, node: Node, params: Sequence[Param],
                 apply: Optional[Callable[[dict], Optional[str]]] = None,
                 relations: Optional[Callable[[dict], list]] = None):
        """apply(changes) puts accepted run-time changes into effect (a message refuses them);
        relations(values) lists what breaks a rule between parameters."""
        self.node = node
        self.params = {p.name: p for p in params}
        self.apply = apply
        self.relations = relations
        self._declared = False
        node.add_on_set_parameters_callback(self._on_set)
        problems = []
        for p in params:
            try:
                node.declare_parameter(p.name, p.default, descriptor(p))
            except (InvalidParameterValueException, InvalidParameterTypeException) as exc:
                problems.append(self._reason(p.name, exc))
                node.declare_parameter(p.name, p.default, descriptor(p), ignore_override=True)
        self.values = {n: plain(node.get_parameter(n).value) for n in self.params}
        if not problems and self.relations is not None:
            problems = list(self.relations(self.values))
        if problems:
            raise ParameterError(f"{node.get_name()}: invalid parameters: " + "; ".join(problems))
        self._declared = True

    def __getitem__(self, name: str):
        return self.values[name]

    @staticmethod
    def _reason(name: str, exc: Exception) -> str:
        text = str(exc)
        if "Reason: " not in text:
            return f"{name}: {text}"
        reason = text.split("Reason: ", 1)[1]
        return reason[:-len(f": {name}")] if reason.endswith(f": {name}") else reason

    def _on_set(self, changes) -> SetParametersResult:
        problems = []
        for c in changes:
            spec = self.params.get(c.name)
            if spec is None:
                continue            # not one of ours (use_sim_time, ...)
            if self._declared and not spec.dynamic:
                problems.append(f"{c.name} is read-only: it is used when the node starts (restart it with "
                                f"the new value)")
                continue
            problem = spec.check(plain(c.value))
            if problem:
                problems.append(problem)
        if not problems and self._declared and self.relations is not None:
            problems = list(self.relations({**self.values, **{c.name: plain(c.value) for c in changes
                                                              if c.name in self.params}}))
        if problems:
            reason = "; ".join(problems)
            if self._declared:
                self.node.get_logger().warning(f"parameter change refused: {reason}")
            return SetParametersResult(successful=False, reason=reason)
        if self._declared:
            update = {c.name: plain(c.value) for c in changes if c.name in self.params}
            if update and self.apply is not None:
                refused = self.apply(update)
                if refused:
                    self.node.get_logger().warning(f"parameter change refused: {refused}")
                    return SetParametersResult(successful=False, reason=refused)
            self.values.update(update)
            if update:
                self.node.get_logger().info("parameters changed: " + ", ".join(f"{k}={v!r}" for k, v in update.items()))
        return SetParametersResult(successful=True)
