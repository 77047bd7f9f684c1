"""Write every node's config YAML and docs/parameters.md from the parameter declarations.

    python -m regrasp_executive.tools.write_parameters [--check] [REPO_ROOT]

The declarations (each package's parameters.py) are the one source; the YAML files and the
reference are generated, and tests check they are current. --check writes nothing and exits
1 when a file differs.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from regrasp_planner.core.budget import HARD_STOP
from regrasp_sim.parameter_spec import render_markdown

INTRO = [
    "# Parameters",
    "",
    "Every parameter of the four nodes: default, unit, accepted range and whether it can change",
    "while the node runs. Generated from the declarations (`<package>/parameters.py`) by",
    "`python -m regrasp_executive.tools.write_parameters`; a test checks it is current.",
    "",
    "A node refuses to start with a value outside its range (the log names the parameter and",
    "the rule) and `ros2 param set` of such a value is refused, changing nothing. Read-only",
    "parameters are used when the node starts; change them in the YAML or with",
    "`--ros-args -p name:=value` and restart the node. Run-time parameters take effect at",
    "their next use (the executive's: from the next session on).",
    "",
    f"One rule spans two nodes: the planner's `time_budget` times its hard stop ({HARD_STOP}) must stay",
    "below the executive's `planning_timeout`, or a plan found late is thrown away. The",
    "executive checks it when a session starts and refuses the session otherwise.",
]


def nodes():
    """(node, package, config file, params, render) of each node, in the order of the graph."""
    from regrasp_executive import parameters as executive
    from regrasp_perception import parameters as perception
    from regrasp_planner import parameters as planner
    from regrasp_sim import parameters as sim
    return [(m.NODE_NAME, pkg, f"src/{pkg}/config/{name}.yaml", m.PARAMS, m.render)
            for m, pkg, name in ((sim, "regrasp_sim", "sim"), (perception, "regrasp_perception", "perception"),
                                 (planner, "regrasp_planner", "planner"),
                                 (executive, "regrasp_executive", "executive"))]


def reference() -> str:
    return render_markdown([(node, config, params) for node, _, config, params, _ in nodes()], INTRO)


def outputs() -> dict[str, str]:
    """Relative path -> generated text."""
    out = {config: render() for _, _, config, _, render in nodes()}
    out["docs/parameters.md"] = reference()
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("root", nargs="?", default=".", help="the repository root (default: .)")
    ap.add_argument("--check", action="store_true", help="only report files that are not current")
    args = ap.parse_args(argv)
    root = Path(args.root)
    if not (root / "src" / "regrasp_sim").is_dir():
        print(f"{root} is not the regrasp repository root (no src/regrasp_sim)", file=sys.stderr)
        return 2
    texts = outputs()          # all rendered before any file is opened: a failure truncates none
    stale = [rel for rel, text in texts.items()
             if not (root / rel).is_file() or (root / rel).read_text() != text]
    if args.check:
        for rel in stale:
            print(f"not current: {rel}")
        return 1 if stale else 0
    for rel in stale:
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_text(texts[rel])
        print(f"wrote {rel}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
