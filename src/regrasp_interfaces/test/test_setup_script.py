"""scripts/setup.sh: names a missing prerequisite and never trusts a half-built venv."""
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

from regrasp_testing import ROOT


def _copy_setup(tmp_path: Path) -> Path:
    (tmp_path / "scripts" / "requirements").mkdir(parents=True)
    shutil.copy(ROOT / "scripts" / "setup.sh", tmp_path / "scripts" / "setup.sh")
    for f in (ROOT / "scripts" / "requirements").glob("*.txt"):
        shutil.copy(f, tmp_path / "scripts" / "requirements" / f.name)
    (tmp_path / "src").mkdir()
    return tmp_path / "scripts" / "setup.sh"


def _run(script: Path, env: dict, user: str | None = None, timeout: float = 300):
    cmd = ["bash", str(script), "--no-build"]
    if user:
        cmd = ["setpriv", "--reuid", user, "--regid", "nogroup", "--clear-groups", *cmd]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout,
                          env={k: v for k, v in {**os.environ, **env}.items()
                               if k not in ("VIRTUAL_ENV", "REGRASP_VENV")})   # the copy's own .venv


def test_missing_debian_package_is_named_with_the_install_line():
    # pytest's tmp_path is private to root: use a folder the unprivileged user can enter.
    tmp_path = Path(tempfile.mkdtemp(prefix="regrasp-setup-"))
    try:
        os.chmod(tmp_path, 0o755)
        script = _copy_setup(tmp_path)
        for p in [tmp_path, *tmp_path.rglob("*")]:
            shutil.chown(p, "nobody")
        # As a non-root user setup cannot install: it must say exactly what to run.
        r = _run(script, {"REGRASP_REQUIRED_APT": "cmake regrasp-no-such-package", "HOME": str(tmp_path)},
                 user="nobody")
    finally:
        shutil.rmtree(tmp_path, ignore_errors=True)
    assert r.returncode != 0
    assert "regrasp-no-such-package" in r.stderr
    assert "sudo apt-get install -y regrasp-no-such-package" in r.stderr
    assert "cmake" not in r.stderr.split("install -y", 1)[1].split("\n")[0], "installed package listed"
    assert "venv" not in r.stdout, "setup went on past the missing prerequisite"


def test_missing_python_is_named(tmp_path):
    script = _copy_setup(tmp_path)
    r = _run(script, {"REGRASP_PYTHON": str(tmp_path / "no-python"), "REGRASP_USE_WHEELS": "1"})
    assert r.returncode != 0
    assert "no-python" in r.stderr and "python" in r.stderr.lower()
    assert not (tmp_path / ".venv" / ".regrasp-stamp").exists()


def test_failed_install_leaves_no_trusted_venv(tmp_path):
    script = _copy_setup(tmp_path)
    lock = tmp_path / "scripts" / "requirements" / "lock.txt"
    lock.write_text("regrasp-no-such-package-xyz==1.0\n")
    env = {"REGRASP_USE_WHEELS": "1", "PIP_DISABLE_PIP_VERSION_CHECK": "1"}
    first = _run(script, env)
    assert first.returncode != 0
    assert "pip install failed" in first.stderr
    assert (tmp_path / ".venv").exists() and not (tmp_path / ".venv" / ".regrasp-stamp").exists()
    # The next run does not trust what the failed one left: it rebuilds (and fails again).
    second = _run(script, env)
    assert "creating" in second.stdout and second.returncode != 0


def test_second_setup_run_is_quick_and_changes_nothing():
    import time
    t0 = time.monotonic()
    r = subprocess.run(["bash", str(ROOT / "scripts" / "setup.sh")], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    t1 = time.monotonic()
    r = subprocess.run(["bash", str(ROOT / "scripts" / "setup.sh")], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "up to date" in r.stdout and "colcon build" not in r.stdout, r.stdout
    # Correctness, not speed: the timing is reported, not asserted tightly.
    print(f"setup re-run: {time.monotonic() - t1:.2f} s (first call {t1 - t0:.1f} s)")
    assert time.monotonic() - t1 < 60
