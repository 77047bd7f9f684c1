"""Every custom interface type, filled with non-default values, for round-trip tests."""
from __future__ import annotations

import hashlib
import importlib
import json

from rclpy.serialization import serialize_message

MSGS = ["Grasp", "HandoverPlan", "ModelingResult", "ModelingStatus", "ObservationGraph", "ViewPoint"]
SRVS = ["AddView", "Capture", "CheckFinish", "CommitGrasp", "Gripper", "PlanNextGrasp", "PlanViews",
        "RenderObserver", "ResetModel", "ResetSim", "SaveModel", "StartModeling"]
ACTIONS = ["ExecuteTrajectory"]


def interface(kind: str, name: str):
    return getattr(importlib.import_module(f"regrasp_interfaces.{kind}"), name)


def _type(type_str: str):
    pkg, _, name = type_str.partition("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


def _value(type_str: str, seed: int):
    """A deterministic non-default value for one field type."""
    if type_str == "string":
        return f"v{seed}"
    if type_str == "boolean":
        return seed % 2 == 1
    if type_str in ("float", "double"):
        return 0.25 + seed * 0.5
    if type_str.startswith(("int", "uint", "octet", "byte", "char")):
        return seed % 100 + 1
    return fill(_type(type_str)(), seed)


def fill(msg, seed: int = 1):
    """Set every field of msg (recursively) to a value derived from seed."""
    for i, (field, type_str) in enumerate(msg.get_fields_and_field_types().items()):
        s = seed * 7 + i
        if type_str.startswith("sequence<"):
            inner = type_str[len("sequence<"):-1].split(",")[0]
            value = [_value(inner, s + k) for k in range(2)]
        elif type_str.endswith("]") and "[" in type_str:  # fixed-size array
            inner, n = type_str[:-1].split("[")
            value = [_value(inner, s + k) for k in range(int(n))]
        else:
            value = _value(type_str, s)
        if field == "header" or type_str == "builtin_interfaces/Time":
            pass
        if type_str == "geometry_msgs/Quaternion":
            value.x, value.y, value.z, value.w = 0.0, 0.0, 0.0, 1.0
        setattr(msg, field, value)
    return msg


def canonical(value):
    """Plain-Python form of a message (CDR bytes are not canonical: padding varies)."""
    if hasattr(value, "get_fields_and_field_types"):
        return {f: canonical(getattr(value, f)) for f in value.get_fields_and_field_types()}
    if isinstance(value, (list, tuple)) or type(value).__name__ in ("array", "ndarray"):
        return [canonical(v) for v in value]
    if isinstance(value, bytes):
        return list(value)
    if isinstance(value, float):
        return repr(value)
    return value


def digest(msg) -> str:
    """Content hash of a message; also checks that it serializes."""
    serialize_message(msg)
    return hashlib.sha256(json.dumps(canonical(msg), sort_keys=True).encode()).hexdigest()
