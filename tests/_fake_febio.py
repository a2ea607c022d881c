"""A fake ``febio4`` for runner and CLI tests: a tiny Python script replaying real outputs.

Its behaviour comes from environment variables (inherited by the child process):

``FAKE_FEBIO_MODE``  ``normal`` (replays the blocks_tied_sliding run: log, plot file and
                     logfiles), ``slow`` (the same, 0.3 s per time step, output flushed
                     line by line as FEBio does), ``error`` (replays
                     blocks_error_termination's log),
                     ``input_error`` (prints parse_error/bad_mat.stdout, writes no log),
                     ``sleep`` (prints a first step, then sleeps), ``crash`` (exits -> no
                     termination line), ``silent`` (writes nothing, exits 1).
``FAKE_FEBIO_SRC``   the FEBio fixtures folder.
"""

from __future__ import annotations

import os
import stat
import sys
from pathlib import Path

SCRIPT = r'''#!{python}
import os, shutil, sys, time
from pathlib import Path

args = sys.argv[1:]
if "-info" in args:
    print("compiled on Jan  1 2026")
    print("FEBio version  = 4.11.0")
    sys.exit(1)
mode = os.environ.get("FAKE_FEBIO_MODE", "normal")
src = Path(os.environ["FAKE_FEBIO_SRC"])
feb = Path(args[args.index("-i") + 1])
stem = feb.stem
with open("fake_febio_args.txt", "w") as fh:
    fh.write("\n".join(args))


def replay(log, pause=0.01):
    text = log.read_text()
    with open(stem + ".log", "w") as out:
        for line in text.splitlines(True):
            out.write(line)
            sys.stdout.write(line)
            if mode == "slow":
                sys.stdout.flush()
            if "converged at time" in line:
                sys.stdout.flush()
                out.flush()
                time.sleep(pause)
    sys.stdout.flush()


if mode in ("normal", "slow"):
    folder = src / "blocks_tied_sliding"
    for f in folder.iterdir():
        if f.suffix == ".xplt":
            shutil.copy(f, stem + ".xplt")
        elif f.suffix == ".txt":
            shutil.copy(f, f.name)
    replay(folder / "model_small.log", 0.3 if mode == "slow" else 0.01)
    sys.exit(0)
if mode == "error":
    replay(src / "blocks_error_termination" / "model.log")
    sys.exit(1)
if mode == "input_error":
    sys.stdout.write((src / "parse_error" / "bad_mat.stdout").read_text())
    sys.exit(1)
if mode == "sleep":
    with open(stem + ".log", "w") as out:
        out.write("===== beginning time step 1 : 0.1 =====\n")
    print("===== beginning time step 1 : 0.1 =====", flush=True)
    print("------- converged at time : 0.1", flush=True)
    with open("fake_febio_pid.txt", "w") as fh:
        fh.write(str(os.getpid()))
    time.sleep(120)
    sys.exit(0)
if mode == "crash":
    with open(stem + ".log", "w") as out:
        out.write("===== beginning time step 1 : 0.1 =====\n")
    os.abort()
sys.exit(1)
'''


def make_fake_febio(folder: Path) -> Path:
    """Write the fake ``febio4`` into ``folder`` and return its path."""
    folder.mkdir(parents=True, exist_ok=True)
    exe = folder / "febio4"
    exe.write_text(SCRIPT.replace("{python}", sys.executable))
    exe.chmod(exe.stat().st_mode | stat.S_IXUSR | stat.S_IXGRP | stat.S_IXOTH)
    return exe


def fake_env(monkeypatch, fixtures: Path, mode: str) -> None:
    monkeypatch.setenv("FAKE_FEBIO_MODE", mode)
    monkeypatch.setenv("FAKE_FEBIO_SRC", str(fixtures))


def pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    # a zombie still answers; look at its state
    try:
        state = Path(f"/proc/{pid}/stat").read_text().split()[2]
    except OSError:
        return False
    return state != "Z"
