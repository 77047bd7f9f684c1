"""A ROS domain no other regrasp graph on this machine uses (ROS-free).

The same protocol as scripts/domain.sh (which run_nodes.sh and model_object.sh use): a
graph holds domain N by an flock on <REGRASP_DOMAIN_DIR>/N.lock (default
/tmp/regrasp-domains) for as long as the claiming process lives; the file holds the
claimer's pid, so a child started with ROS_DOMAIN_ID=N (run_nodes.sh) knows the domain
was claimed for it. Domains 0..101 are those whose DDS ports are valid on Linux; claims
here never take 0, every shell's default domain.
"""
from __future__ import annotations

import fcntl
import os
from pathlib import Path

MAX_DOMAIN = 101


def lock_dir() -> Path:
    return Path(os.environ.get("REGRASP_DOMAIN_DIR", "/tmp/regrasp-domains"))


class DomainClaim:
    """A held domain; release() (or the process' end) frees it."""

    def __init__(self, domain: int, fd: int):
        self.domain, self._fd = domain, fd

    def release(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None


def try_claim(domain: int) -> DomainClaim | None:
    d = lock_dir()
    d.mkdir(parents=True, exist_ok=True)
    try:
        os.chmod(d, 0o1777)
    except OSError:
        pass
    path = d / f"{domain}.lock"
    old = os.umask(0)
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
    except PermissionError:
        fd = os.open(path, os.O_RDONLY)
    finally:
        os.umask(old)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        return None
    try:
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()} python\n".encode(), 0)
    except OSError:
        pass
    return DomainClaim(domain, fd)


def claim(first: int = 1) -> DomainClaim:
    """The first free domain of first..101."""
    for domain in range(first, MAX_DOMAIN + 1):
        c = try_claim(domain)
        if c is not None:
            return c
    raise RuntimeError(f"no free ROS domain in {first}..{MAX_DOMAIN} (every one is held under {lock_dir()})")
