"""Children die with their parent: the mesher child and FEBio (prctl PR_SET_PDEATHSIG).

A parent killed with SIGKILL (a lost Dask worker) must not leave its mesher or FEBio
running: they would use the cores of the retry and could write into its folder.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest
from _fake_febio import pid_alive

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"),
                                reason="PR_SET_PDEATHSIG is Linux only")

MESHER = """
import sys, time
from cargen_fe.meshing._child import run_in_child
print("ready", flush=True)
run_in_child(time.sleep, 120, label="probe", tool="Sleeper", timeout=300)
"""

FEBIO = """
import subprocess, sys
from cargen_fe._process import die_with_parent_preexec
p = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(120)"],
                     start_new_session=True, preexec_fn=die_with_parent_preexec())
print("ready", p.pid, flush=True)
p.wait()
"""


def _grandchild_dies_with(code: str, env: dict | None = None) -> int:
    parent = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True,
                              env=env)
    kids: list[int] = []
    try:
        assert parent.stdout is not None
        line = parent.stdout.readline()
        assert line.startswith("ready"), line
        deadline = time.monotonic() + 60
        while not kids and time.monotonic() < deadline:
            out = subprocess.run(["pgrep", "-P", str(parent.pid)], capture_output=True,
                                 text=True).stdout
            kids = [int(x) for x in out.split()]
            time.sleep(0.1)
        assert kids, "the child did not start"
        os.kill(parent.pid, signal.SIGKILL)
        parent.wait(30)
        deadline = time.monotonic() + 30
        while any(pid_alive(k) for k in kids) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not any(pid_alive(k) for k in kids), "the child outlived its killed parent"
        return parent.pid
    finally:
        if parent.poll() is None:
            parent.kill()
            parent.wait(30)
        for k in kids:  # when the test fails: leave nothing behind
            if pid_alive(k):
                os.kill(k, signal.SIGKILL)


def test_mesher_child_dies_with_its_parent(tmp_path):
    from cargen_fe.meshing._child import _host_tag, sweep_stale_workdirs

    pid = _grandchild_dies_with(MESHER, env={**os.environ, "TMPDIR": str(tmp_path)})
    # the killed parent could not remove its working directory; the next call's sweep does
    left = [p for p in tmp_path.iterdir() if p.name.startswith(f"cargen_sleeper_{pid}_")]
    assert len(left) == 1 and (left[0] / "mesher.log").exists()
    live = tmp_path / f"cargen_tetgen_{os.getpid()}_{_host_tag()}_abc"
    other_host = tmp_path / f"cargen_tetgen_{pid}_{'0' * 8}_abc"
    foreign = tmp_path / f"cargen_tetgen_{pid}_x"
    for d in (live, other_host, foreign):
        d.mkdir()
    assert sweep_stale_workdirs(tmp_path) == left
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        d.name for d in (live, other_host, foreign))


def test_febio_dies_with_its_parent():
    _grandchild_dies_with(FEBIO)
