"""Finding a package's executable as `ros2 run` does: <prefix>/lib/<package>/<executable>
in the package's install prefix from the ament index (AMENT_PREFIX_PATH)."""
from __future__ import annotations

import os
from pathlib import Path

from ament_index_python.packages import PackageNotFoundError, get_package_prefix

from .graph import CliError


def executables(package: str) -> list[str]:
    try:
        prefix = Path(get_package_prefix(package))
    except PackageNotFoundError:
        raise CliError(f"Package '{package}' not found") from None
    lib = prefix / "lib" / package
    if not lib.is_dir():
        return []
    return sorted(p.name for p in lib.iterdir() if p.is_file() and os.access(p, os.X_OK))


def find_executable(package: str, name: str) -> str:
    if name not in executables(package):
        raise CliError("No executable found")
    return str(Path(get_package_prefix(package)) / "lib" / package / name)
