"""Each started graph gets a ROS domain no other graph on the machine holds: the Python
claims (tests, benchmarks) and scripts/domain.sh (run_nodes.sh, model_object.sh) share one
set of locks, a domain is free again when its holder ends, and run_nodes.sh refuses a
domain another graph holds."""
import os
import subprocess

import pytest

from regrasp_testing import ROOT
from regrasp_executive.core import domains


@pytest.fixture
def lock_dir(tmp_path, monkeypatch):
    monkeypatch.setenv("REGRASP_DOMAIN_DIR", str(tmp_path / "locks"))
    return tmp_path / "locks"


def _bash(script: str, env_extra=None) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "ROS_DOMAIN_ID"}
    env.update(env_extra or {})
    return subprocess.run(["bash", "-c", f"source {ROOT / 'scripts' / 'domain.sh'} && {script}"],
                          capture_output=True, text=True, env=env, timeout=30)


def test_claims_never_share_a_domain_and_stay_in_the_linux_range(lock_dir):
    held = [domains.claim() for _ in range(5)]
    ids = [c.domain for c in held]
    assert len(set(ids)) == 5 and all(1 <= i <= 101 for i in ids)
    # bash sees them held: --auto takes the next free one, a plain claim 0.
    r = _bash("regrasp_claim_domain --auto && echo $ROS_DOMAIN_ID")
    assert r.returncode == 0 and int(r.stdout.split()[-1]) not in ids and int(r.stdout.split()[-1]) != 0
    assert _bash("regrasp_claim_domain && echo $ROS_DOMAIN_ID").stdout.split()[-1] == "0"
    held[0].release()
    assert domains.claim().domain == ids[0]   # free again once released


def test_a_domain_held_by_a_script_is_skipped_while_its_processes_live(lock_dir):
    # The lock lives on a descriptor the script's children inherit: `sleep` keeps it.
    holder = subprocess.Popen(["bash", "-c", f"source {ROOT / 'scripts' / 'domain.sh'} && "
                               "regrasp_claim_domain --auto && echo $ROS_DOMAIN_ID && exec sleep 60"],
                              stdout=subprocess.PIPE, text=True,
                              env={**{k: v for k, v in os.environ.items() if k != "ROS_DOMAIN_ID"},
                                   "REGRASP_DOMAIN_DIR": str(lock_dir)})
    try:
        taken = int(holder.stdout.readline())
        assert domains.try_claim(taken) is None
        assert domains.claim().domain != taken
        r = _bash("regrasp_claim_domain", {"ROS_DOMAIN_ID": str(taken)})
        assert r.returncode != 0 and "in use by another regrasp graph" in r.stderr
    finally:
        holder.kill()
        holder.wait()
    assert domains.try_claim(taken) is not None


def test_a_domain_claimed_by_an_ancestor_is_ours(lock_dir):
    mine = domains.claim()   # this process, the parent of the script below
    r = _bash("regrasp_claim_domain && echo ok", {"ROS_DOMAIN_ID": str(mine.domain)})
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr
    r = _bash("regrasp_claim_domain", {"ROS_DOMAIN_ID": "150"})
    assert r.returncode != 0 and "0..101" in r.stderr
