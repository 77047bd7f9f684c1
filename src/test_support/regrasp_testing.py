"""Helpers for tests that run real nodes as separate processes (used by src/conftest.py
and importable from any test as `regrasp_testing`)."""
from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path
from typing import Iterable, Mapping

ROOT = Path(__file__).resolve().parents[2]
INSTALL = ROOT / "install"



def executable(pkg: str, exe: str) -> Path:
    path = INSTALL / pkg / "lib" / pkg / exe
    if not path.exists():
        raise FileNotFoundError(f"{path} not found: run 'make build'")
    return path


def package_config(pkg: str, name: str) -> Path:
    return INSTALL / pkg / "share" / pkg / "config" / name


def _ros_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(_ros_value(v) for v in value) + "]"
    return str(value)


class NodeProcess:
    """A node started like `ros2 run` would, in its own process group."""

    def __init__(self, pkg: str, exe: str, log_dir: Path, params_file: Path | None = None,
                 params: Mapping[str, object] | None = None, args: Iterable[str] = (),
                 env: Mapping[str, str] | None = None):
        self.name = f"{pkg}/{exe}"
        self.log_path = log_dir / f"{pkg}.{exe}.log"
        cmd = [str(executable(pkg, exe)), *args, "--ros-args"]
        if params_file is not None:
            cmd += ["--params-file", str(params_file)]
        for k, v in (params or {}).items():
            cmd += ["-p", f"{k}:={_ros_value(v)}"]
        self._log = open(self.log_path, "w")
        self.proc = subprocess.Popen(cmd, stdout=self._log, stderr=subprocess.STDOUT,
                                     env={**os.environ, **(env or {})}, start_new_session=True)
        self.pid = self.proc.pid

    def alive(self) -> bool:
        return self.proc.poll() is None

    def log(self) -> str:
        if not self._log.closed:
            self._log.flush()
        try:
            return self.log_path.read_text(errors="replace")
        except OSError:
            return ""

    def stop(self, timeout: float = 10.0) -> int | None:
        rc = self.kill_group(self.proc, timeout)
        self._log.close()
        return rc

    @staticmethod
    def kill_group(proc: subprocess.Popen, timeout: float = 10.0) -> int | None:
        """SIGINT (clean shutdown), then SIGTERM, then SIGKILL the whole process group."""
        for sig, wait in ((signal.SIGINT, timeout), (signal.SIGTERM, 3.0), (signal.SIGKILL, 3.0)):
            if proc.poll() is not None:
                break
            try:
                os.killpg(proc.pid, sig)
            except ProcessLookupError:
                break
            try:
                proc.wait(wait)
            except subprocess.TimeoutExpired:
                continue
        try:  # children that outlived the leader
            os.killpg(proc.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
        return proc.returncode


def wait_for(predicate, timeout: float, interval: float = 0.05, what: str = "condition"):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return
        time.sleep(interval)
    raise TimeoutError(f"timed out after {timeout:.0f} s waiting for {what}")


def call_service(node, client, request, timeout: float = 30.0):
    """Call a service from a test node and wait for the answer (spins the node)."""
    import rclpy

    if not client.wait_for_service(timeout_sec=timeout):
        raise TimeoutError(f"service {client.srv_name} not available after {timeout:.0f} s")
    future = client.call_async(request)
    rclpy.spin_until_future_complete(node, future, timeout_sec=timeout)
    if not future.done():
        raise TimeoutError(f"service {client.srv_name} did not answer in {timeout:.0f} s")
    return future.result()
