"""Node parameters declared once, ROS-free.

A node's parameters are the fields of one dataclass; each field carries its default, a
description, a unit, a range and whether it may change while the node runs:

    max_range: float = param(1.5, "Farther capture points are dropped.", "m", (0.1, 10.0))

From that one line come the ROS declaration (ros_parameters.py: descriptor, range,
read_only, refusal of bad values), the shipped YAML (config/<node>.yaml) and the reference
(docs/parameters.md), so none of them can drift from the others. Tests and tools use this
module without a ROS graph.

Kept in regrasp_sim because every node package depends on it; it holds nothing of the sim.
"""
from __future__ import annotations

import dataclasses
import json
import math
from typing import Any, Iterable, Optional, Sequence

_META = "regrasp_param"


@dataclasses.dataclass(frozen=True)
class Param:
    """One ROS parameter: name (dots group it in the YAML), default in ROS form, and its rules."""

    name: str
    default: Any
    description: str
    unit: str = ""
    range: Optional[tuple] = None       # inclusive (low, high); for a list, of each element
    choices: tuple = ()                 # allowed strings (empty: any)
    dynamic: bool = False               # may change at run time (else read_only)
    length: Optional[int] = None        # a list's exact length (None: at least one element)
    field: str = ""                     # the dataclass field it fills

    @property
    def kind(self) -> type:
        v = self.default
        if isinstance(v, list):
            return list
        return type(v)

    @property
    def element(self) -> type:
        """A list's element type (int, float, str)."""
        return type(self.default[0]) if isinstance(self.default, list) and self.default else float

    def check(self, value) -> str:
        """'' when value is acceptable, else a message naming the parameter and the problem."""
        name, kind = self.name, self.kind
        if kind is list:
            if not isinstance(value, (list, tuple)):
                return f"{name}: expected a list, got {value!r}"
            if self.length is not None and len(value) != self.length:
                return f"{name}: needs exactly {self.length} values, got {len(value)}"
            if self.length is None and not value:
                return f"{name}: needs at least one value"
            for i, x in enumerate(value):
                problem = self._check_scalar(x, self.element, f"{name}[{i}]")
                if problem:
                    return problem
            return ""
        return self._check_scalar(value, kind, name)

    def _check_scalar(self, x, kind: type, name: str) -> str:
        if kind is bool:
            return "" if isinstance(x, bool) else f"{name}: expected true or false, got {x!r}"
        if kind is str:
            if not isinstance(x, str):
                return f"{name}: expected a string, got {x!r}"
            if self.choices and x not in self.choices:
                return f"{name}: '{x}' is not one of {', '.join(self.choices)}"
            return ""
        if isinstance(x, bool) or not isinstance(x, (int, float)) or (kind is int and not isinstance(x, int)):
            return f"{name}: expected {'an integer' if kind is int else 'a number'}, got {x!r}"
        if not math.isfinite(x):
            return f"{name}: {x} is not a finite number"
        if self.range is not None:
            lo, hi = self.range
            if not lo <= x <= hi:
                return f"{name}: {x} is outside [{lo}, {hi}]{' ' + self.unit if self.unit else ''}"
        return ""

    def summary(self) -> str:
        """Description with unit and range: the ROS descriptor's text and the doc's line."""
        rules = []
        if self.unit:
            rules.append(self.unit)
        if self.range is not None:
            rules.append(f"range [{self.range[0]}, {self.range[1]}]")
        if self.choices:
            rules.append("one of " + ", ".join(self.choices))
        rules.append("can change at run time" if self.dynamic else "read-only")
        return f"{self.description} ({'; '.join(rules)})"


def param(default, description: str, unit: str = "", range: Optional[tuple] = None, *,
          choices: Sequence[str] = (), dynamic: bool = False, length: Optional[int] = None,
          name: str = "", core: str = ""):
    """A dataclass field that is a node parameter (see the module docstring).

    name: the ROS name when it differs from the field's (e.g. "view.min_distance");
    core: the name of the core config's field it fills when that differs.
    """
    meta = {_META: dict(description=description, unit=unit, range=tuple(range) if range else None,
                        choices=tuple(choices), dynamic=dynamic, length=length, name=name, core=core)}
    if isinstance(default, (list, tuple)):
        frozen = tuple(default)
        return dataclasses.field(default_factory=lambda: list(frozen), metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def ros_value(v):
    """A value as a ROS parameter value: tuples as lists, nested sequences flattened, and a
    list of numbers all float unless every element is an int."""
    if not isinstance(v, (list, tuple)):
        return v
    flat, stack = [], list(v)
    while stack:
        x = stack.pop(0)
        if isinstance(x, (list, tuple)):
            stack = list(x) + stack
        else:
            flat.append(x)
    if all(isinstance(x, str) for x in flat) and flat:
        return flat
    if all(isinstance(x, int) and not isinstance(x, bool) for x in flat):
        return [int(x) for x in flat]
    return [float(x) for x in flat]


def params_of(cls) -> list[Param]:
    """The parameters of a dataclass built with param(), in field order."""
    out = []
    for f in dataclasses.fields(cls):
        meta = f.metadata.get(_META)
        if meta is None:
            continue
        default = f.default_factory() if f.default is dataclasses.MISSING else f.default
        out.append(Param(name=meta["name"] or f.name, default=ros_value(default), description=meta["description"],
                         unit=meta["unit"], range=meta["range"], choices=meta["choices"], dynamic=meta["dynamic"],
                         length=meta["length"], field=f.name))
    return out


def core_names(cls) -> dict[str, str]:
    """Field of cls -> the core config field it fills (its own name unless param(core=...))."""
    return {f.name: (f.metadata[_META]["core"] or f.name) for f in dataclasses.fields(cls) if _META in f.metadata}


def from_values(cls, values: dict):
    """An instance of cls from ROS parameter values keyed by ROS name (missing: defaults)."""
    by_name = {p.name: p for p in params_of(cls)}
    kwargs = {}
    for name, value in values.items():
        if name in by_name:
            kwargs[by_name[name].field] = list(value) if isinstance(value, (list, tuple)) else value
    return cls(**kwargs)


def to_values(obj) -> dict:
    """ROS name -> value of an instance of a param() dataclass."""
    return {p.name: ros_value(getattr(obj, p.field)) for p in params_of(type(obj))}


def to_core(obj, core_cls, **extra):
    """The core config (core_cls) filled from the fields of obj it shares (by core name)."""
    names = {f.name for f in dataclasses.fields(core_cls)}
    kwargs = {}
    for field_name, core_name in core_names(type(obj)).items():
        if core_name in names:
            value = getattr(obj, field_name)
            default = getattr(core_cls, core_name, None)
            kwargs[core_name] = tuple(value) if isinstance(default, tuple) else value
    kwargs.update(extra)
    return core_cls(**kwargs)


def check_all(params: Iterable[Param], values: dict) -> list[str]:
    """Every problem of values (ROS name -> value) against params."""
    by_name = {p.name: p for p in params}
    problems = [by_name[n].check(v) for n, v in values.items() if n in by_name]
    return [p for p in problems if p]


# -- YAML and Markdown, generated -------------------------------------------------------------
def yaml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(yaml_value(x) for x in v) + "]"
    return repr(v)


def render_yaml(node_name: str, params: Sequence[Param], header: Sequence[str]) -> str:
    """The node's YAML: every parameter with its default, its summary as a comment, dotted
    names as nested mappings (the order of first appearance of each group)."""
    lines = [f"# {h}" if h else "#" for h in header] + [f"{node_name}:", "  ros__parameters:"]
    tree: dict = {}
    for p in params:
        node = tree
        *groups, leaf = p.name.split(".")
        for g in groups:
            node = node.setdefault(g, {})
        node[leaf] = p

    def emit(node: dict, indent: int):
        for key, item in node.items():
            pad = " " * indent
            if isinstance(item, dict):
                lines.append(f"{pad}{key}:")
                emit(item, indent + 2)
            else:
                lines.append(f"{pad}# {item.summary()}")
                lines.append(f"{pad}{key}: {yaml_value(item.default)}")

    emit(tree, 4)
    return "\n".join(lines) + "\n"


def render_markdown(sections: Sequence[tuple[str, str, Sequence[Param]]], intro: Sequence[str]) -> str:
    """A reference table per node: (node name, config file, params)."""
    out = list(intro)
    for node, config, params in sections:
        out += ["", f"## {node}", "", f"Defaults: `{config}`.", "",
                "| Parameter | Default | Unit | Range | Run time | Description |",
                "|---|---|---|---|---|---|"]
        for p in params:
            rng = f"[{p.range[0]}, {p.range[1]}]" if p.range else (" / ".join(p.choices) if p.choices else "")
            desc = p.description.replace("|", "\\|")
            out.append(f"| `{p.name}` | `{yaml_value(p.default)}` | {p.unit} | {rng} | "
                       f"{'yes' if p.dynamic else 'read-only'} | {desc} |")
    return "\n".join(out) + "\n"
