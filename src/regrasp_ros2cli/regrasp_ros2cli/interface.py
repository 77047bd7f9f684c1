"""`ros2 interface show|list|package`: the installed interface definitions, as ros2interface prints them.

`show` prints the type's own definition file with its comments, and under every field of
a message type that type's fields (without comments), one tab deeper, recursively.
"""
from __future__ import annotations

import re
from pathlib import Path

from ament_index_python.packages import PackageNotFoundError, get_package_share_directory, get_packages_with_prefixes

from .messages import KINDS, InterfaceError, split_type

BUILTIN = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32", "uint32",
           "int64", "uint64", "string", "wstring", "duration", "time"}
_FIELD = re.compile(r"^\s*(?P<type>[A-Za-z][\w/]*)(?P<arr>\[[^\]]*\])?(?:<=\d+)?\s+\w+")


def definition_path(pkg: str, kind: str, name: str) -> Path:
    try:
        share = Path(get_package_share_directory(pkg))
    except PackageNotFoundError:
        raise InterfaceError(f"Unknown package '{pkg}'") from None
    path = share / kind / f"{name}.{kind}"
    if not path.is_file():
        raise InterfaceError(f"Could not find the interface '{pkg}/{kind}/{name}' ({path} does not exist)")
    return path


def _nested(pkg: str, type_str: str) -> tuple[str, str] | None:
    base = type_str.split("<=")[0]
    if base in BUILTIN:
        return None
    if "/" in base:
        p, _, n = base.partition("/")
        return p, n
    if base == "Header":
        return "std_msgs", "Header"
    return pkg, base


def _expand(lines: list[str], pkg: str, depth: int, out: list[str], comments: bool) -> None:
    for line in lines:
        stripped = line.strip()
        if not comments and (not stripped or stripped.startswith("#")):
            continue
        if not comments and "#" in line:
            line = line.split("#", 1)[0].rstrip()
        out.append("\t" * depth + line)
        m = _FIELD.match(line)
        if m is None or "=" in line.split("#", 1)[0]:   # a constant, not a field
            continue
        nested = _nested(pkg, m.group("type"))
        if nested is not None:
            text = definition_path(nested[0], "msg", nested[1]).read_text()
            _expand(text.splitlines(), nested[0], depth + 1, out, False)


def show(name: str, no_comments: bool = False) -> str:
    pkg, kind, cls = split_type(name, "msg")
    text = definition_path(pkg, kind, cls).read_text()
    out: list[str] = []
    _expand(text.splitlines(), pkg, 0, out, not no_comments)
    return "\n".join(out)


def list_interfaces(kinds=KINDS) -> dict[str, list[str]]:
    found: dict[str, list[str]] = {k: [] for k in kinds}
    for pkg in sorted(get_packages_with_prefixes()):
        share = Path(get_package_share_directory(pkg))
        for kind in kinds:
            for f in sorted((share / kind).glob(f"*.{kind}")) if (share / kind).is_dir() else []:
                found[kind].append(f"{pkg}/{kind}/{f.stem}")
    return found


def main(args) -> int:
    if args.verb == "show":
        print(show(args.type, args.no_comments))
        return 0
    found = list_interfaces()
    if args.verb == "package":
        names = [n for k in KINDS for n in found[k] if n.startswith(args.package + "/")]
        if not names:
            raise InterfaceError(f"Unknown package '{args.package}' or it has no interfaces")
        print("\n".join(sorted(names)))
        return 0
    titles = {"msg": "Messages", "srv": "Services", "action": "Actions"}
    for kind in KINDS:
        print(f"{titles[kind]}:")
        for n in found[kind]:
            print(f"    {n}")
    return 0
