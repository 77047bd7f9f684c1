"""Interface types by name, and messages to and from YAML, generically.

Everything here works from the generated classes' own introspection
(`get_fields_and_field_types()`): no per-type code, so any message, service or action
type installed in the environment works. The behaviour follows rosidl_runtime_py
(`set_message_fields`, `message_to_yaml`), which the wheel environment lacks.
"""
from __future__ import annotations

import array
import importlib
import re
import sys
from collections import OrderedDict

import yaml

KINDS = ("msg", "srv", "action")
_BASIC_FLOAT = {"float", "double", "float32", "float64", "long double"}
_BASIC_INT = {"byte", "octet", "char", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64"}
_SEQ = re.compile(r"^sequence<(?P<inner>[^,>]+)(?:,\s*\d+)?>$")
_ARR = re.compile(r"^(?P<inner>.+)\[(?P<n>\d+)\]$")


class InterfaceError(ValueError):
    """A type name that does not name an installed interface, or values that do not fit it."""


def split_type(name: str, default_kind: str) -> tuple[str, str, str]:
    """'pkg/msg/Name' or 'pkg/Name' -> (pkg, kind, Name)."""
    parts = name.strip("/").split("/")
    if len(parts) == 2:
        parts = [parts[0], default_kind, parts[1]]
    if len(parts) != 3 or not all(parts) or parts[1] not in KINDS:
        raise InterfaceError(f"'{name}' is not a type name like 'pkg/{default_kind}/Name'")
    return parts[0], parts[1], parts[2]


def get_interface(name: str, default_kind: str = "msg"):
    """The generated Python class of an interface type name."""
    pkg, kind, cls = split_type(name, default_kind)
    try:
        return getattr(importlib.import_module(f"{pkg}.{kind}"), cls)
    except (ImportError, AttributeError):
        raise InterfaceError(f"The passed {'message' if kind == 'msg' else kind} type '{name}' is invalid "
                             f"(no {pkg}.{kind}.{cls} in this environment)") from None


def type_name(cls_or_msg) -> str:
    """'pkg/msg/Name' of a message class or instance (the form the graph API reports)."""
    cls = cls_or_msg if isinstance(cls_or_msg, type) else type(cls_or_msg)
    parts = cls.__module__.split(".")
    return f"{parts[0]}/{parts[1]}/{cls.__name__}"


def is_message(value) -> bool:
    return hasattr(type(value), "get_fields_and_field_types") or hasattr(value, "get_fields_and_field_types")


def _element_type(field_type: str) -> str | None:
    """The element type of a sequence/array field type string, else None."""
    m = _SEQ.match(field_type) or _ARR.match(field_type)
    return m.group("inner").strip() if m else None


def _nested_class(type_str: str):
    """The class of a nested message field type like 'geometry_msgs/Pose'."""
    pkg, _, name = type_str.partition("/")
    return get_interface(f"{pkg}/msg/{name}")


def _basic(field: str, type_str: str, value):
    base = type_str.split("<=")[0].strip()
    if base in _BASIC_FLOAT:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise InterfaceError(f"field '{field}' ({type_str}): {value!r} is not a number")
        return float(value)
    if base in _BASIC_INT:
        if isinstance(value, bool) or not isinstance(value, int):
            raise InterfaceError(f"field '{field}' ({type_str}): {value!r} is not an integer")
        return value
    if base == "boolean":
        if not isinstance(value, bool):
            raise InterfaceError(f"field '{field}' (boolean): {value!r} is not true/false")
        return value
    if base in ("string", "wstring"):
        return value if isinstance(value, str) else str(value)
    raise InterfaceError(f"field '{field}': unsupported type {type_str}")


def set_message_fields(msg, values) -> None:
    """Fill msg from a mapping (YAML-loaded), recursively; unknown fields are an error."""
    if values is None:
        return
    if not isinstance(values, dict):
        raise InterfaceError(f"values for {type_name(msg)} must be a mapping, got {values!r}")
    fields = msg.get_fields_and_field_types()
    for key, value in values.items():
        if key not in fields:
            raise InterfaceError(f"{type_name(msg)} has no field '{key}' (fields: {', '.join(fields)})")
        ftype = fields[key]
        elem = _element_type(ftype)
        if elem is not None:
            if not isinstance(value, (list, tuple)):
                raise InterfaceError(f"field '{key}' ({ftype}) needs a list, got {value!r}")
            if "/" in elem:
                cls = _nested_class(elem)
                items = []
                for v in value:
                    item = cls()
                    set_message_fields(item, v)
                    items.append(item)
                setattr(msg, key, items)
            else:
                setattr(msg, key, [_basic(key, elem, v) for v in value])
        elif "/" in ftype:
            set_message_fields(getattr(msg, key), value)
        else:
            setattr(msg, key, _basic(key, ftype, value))


def message_to_ordereddict(msg, truncate_length: int | None = None, no_arr: bool = False,
                           no_str: bool = False) -> OrderedDict:
    """The fields of msg in declaration order, nested messages as mappings."""
    out = OrderedDict()
    for name in msg.get_fields_and_field_types():
        out[name] = _value(getattr(msg, name), truncate_length, no_arr, no_str)
    return out


def _value(value, truncate_length, no_arr, no_str):
    if is_message(value):
        return message_to_ordereddict(value, truncate_length, no_arr, no_str)
    if isinstance(value, (str, bytes)) and not isinstance(value, str):
        value = list(value)
    if isinstance(value, str):
        if no_str:
            return f"<string length: <{len(value)}>>"
        if truncate_length is not None and len(value) > truncate_length:
            return value[:truncate_length] + "..."
        return value
    if hasattr(value, "tolist") or isinstance(value, (list, tuple, array.array)):
        seq = value.tolist() if hasattr(value, "tolist") else list(value)
        if not isinstance(seq, list):   # a numpy scalar
            return seq
        if no_arr:
            return f"<sequence type: , length: {len(seq)}>"
        truncated = truncate_length is not None and len(seq) > truncate_length
        seq = [_value(v, truncate_length, no_arr, no_str) for v in (seq[:truncate_length] if truncated else seq)]
        return seq + ["..."] if truncated else seq
    return value


class _Dumper(yaml.SafeDumper):
    pass


_Dumper.add_representer(OrderedDict, lambda d, data: d.represent_dict(data.items()))


def value_to_yaml(value, truncate_length: int | None = None, no_arr: bool = False, no_str: bool = False) -> str:
    """A message (its fields in order, nested as mappings) or a field's value as YAML."""
    text = yaml.dump(_value(value, truncate_length, no_arr, no_str), Dumper=_Dumper, allow_unicode=True,
                     width=sys.maxsize, sort_keys=False)
    return text[:-len("...\n")] if text.endswith("\n...\n") else text   # a scalar's end-of-document mark


message_to_yaml = value_to_yaml


def message_from_yaml(cls, text: str):
    """An instance of cls filled from YAML text ('{a: 1}'); empty text gives the defaults."""
    try:
        values = yaml.safe_load(text) if text and text.strip() else {}
    except yaml.YAMLError as exc:
        raise InterfaceError(f"the values are not valid YAML: {exc}") from None
    msg = cls()
    set_message_fields(msg, values)
    return msg
