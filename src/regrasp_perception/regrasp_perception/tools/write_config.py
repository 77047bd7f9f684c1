"""Write config/perception.yaml from the parameter declarations (one source of truth).

    python -m regrasp_perception.tools.write_config src/regrasp_perception/config/perception.yaml

(python -m regrasp_executive.tools.write_parameters writes every node's YAML and the reference.)
"""
from __future__ import annotations

import sys

from ..parameters import render


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        print(__doc__, file=sys.stderr)
        return 2
    text = render()               # before opening: a failure must not truncate the file
    with open(argv[0], "w") as f:
        f.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
