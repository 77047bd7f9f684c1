"""The packages form layers: perception and planner never import each other, no package
imports one that imports it back, and what a package's code imports it declares.

Imports are read with `ast` from every Python file of every package under src/ (without
running them), so a lazy import inside a function counts as much as one at the top.
"""
from __future__ import annotations

import ast
import xml.etree.ElementTree as ET
from pathlib import Path

SRC = Path(__file__).resolve().parents[2]
FORBIDDEN = {frozenset(("regrasp_perception", "regrasp_planner"))}


def packages(src: Path) -> dict[str, Path]:
    return {p.parent.name: p.parent for p in sorted(src.glob("*/package.xml"))}


def imports(pkg_dir: Path, names: set[str], tests: bool) -> dict[str, list[str]]:
    """Other project package -> ["file:line", ...] where pkg_dir's Python files import it
    (its test/ folder only when tests)."""
    out: dict[str, list[str]] = {}
    for f in sorted(pkg_dir.rglob("*.py")):
        if ("test" in f.relative_to(pkg_dir).parts[:1]) != tests:
            continue
        for node in ast.walk(ast.parse(f.read_text(), str(f))):
            if isinstance(node, ast.Import):
                mods = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                mods = [node.module]
            else:
                continue
            for m in mods:
                top = m.split(".")[0]
                if top in names and top != pkg_dir.name:
                    out.setdefault(top, []).append(f"{f.relative_to(pkg_dir.parent)}:{node.lineno}")
    return out


def declared(pkg_dir: Path) -> set[str]:
    root = ET.parse(pkg_dir / "package.xml").getroot()
    return {e.text.strip() for tag in ("depend", "exec_depend", "build_depend") for e in root.iter(tag) if e.text}


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """A list of packages [a, b, ..., a] that import each other in a ring, or None."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(n: str):
        state[n] = 1
        stack.append(n)
        for m in sorted(graph.get(n, ())):
            if state.get(m) == 1:
                return stack[stack.index(m):] + [m]
            if m not in state:
                found = visit(m)
                if found:
                    return found
        stack.pop()
        state[n] = 2
        return None

    for n in sorted(graph):
        if n not in state:
            found = visit(n)
            if found:
                return found
    return None


def layering_errors(src: Path) -> list[str]:
    pkgs = packages(src)
    names = set(pkgs)
    errors, graph = [], {}
    for name, d in pkgs.items():
        code = imports(d, names, tests=False)
        graph[name] = set(code)
        for other, where in {**imports(d, names, tests=True), **code}.items():
            if frozenset((name, other)) in FORBIDDEN:
                errors.append(f"{name} imports {other} ({', '.join(where[:3])})")
        for other in sorted(set(code) - declared(d)):
            errors.append(f"{name} imports {other} without declaring it in package.xml ({code[other][0]})")
    cycle = find_cycle(graph)
    if cycle:
        errors.append("packages import each other in a ring: " + " -> ".join(cycle))
    return errors


def test_the_workspace_is_layered():
    assert (SRC / "regrasp_common" / "package.xml").is_file(), SRC
    errors = layering_errors(SRC)
    assert not errors, "\n".join(errors)


def test_common_imports_no_other_package_and_no_ros_in_its_core():
    pkgs = packages(SRC)
    assert not imports(pkgs["regrasp_common"], set(pkgs), tests=False)
    for f in (SRC / "regrasp_common" / "regrasp_common" / "core").rglob("*.py"):
        tree = ast.parse(f.read_text())
        mods = {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names} | \
               {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module}
        ros = {m for m in mods if m.split(".")[0] in ("rclpy", "sensor_msgs", "geometry_msgs", "std_msgs")}
        assert not ros, f"{f.name} imports {ros}"


def _package(src: Path, name: str, depends: list[str], code: str, test_code: str = "") -> None:
    d = src / name
    (d / name).mkdir(parents=True)
    (d / "test").mkdir()
    deps = "".join(f"<exec_depend>{x}</exec_depend>" for x in depends)
    (d / "package.xml").write_text(f'<package format="3"><name>{name}</name>{deps}</package>')
    (d / name / "mod.py").write_text(code)
    (d / "test" / "test_mod.py").write_text(test_code)


def test_the_check_finds_each_kind_of_fault(tmp_path):
    """The checker itself: a ring, an undeclared import, a perception <-> planner import
    (even a lazy one in a test) are each reported; a clean tree is not."""
    _package(tmp_path, "regrasp_common", [], "import numpy\n")
    _package(tmp_path, "regrasp_sim", ["regrasp_common"], "from regrasp_common.core import robot\n")
    _package(tmp_path, "regrasp_perception", ["regrasp_sim"], "import regrasp_sim.x\n",
             "def test():\n    from regrasp_planner.core import planner\n")
    _package(tmp_path, "regrasp_planner", ["regrasp_sim"], "import regrasp_sim\n")
    errors = layering_errors(tmp_path)
    assert len(errors) == 1 and errors[0].startswith("regrasp_perception imports regrasp_planner"), errors

    (tmp_path / "regrasp_perception" / "test" / "test_mod.py").write_text("")
    assert layering_errors(tmp_path) == []

    (tmp_path / "regrasp_common" / "regrasp_common" / "mod.py").write_text(
        "def f():\n    from regrasp_planner import x\n")
    errors = layering_errors(tmp_path)
    assert any("without declaring" in e for e in errors), errors
    assert any("ring: regrasp_common -> regrasp_planner -> regrasp_sim -> regrasp_common" in e
               for e in errors), errors
