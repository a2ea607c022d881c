"""Run a mesher in a child process with a time limit; hangs and crashes become MeshingError.

TetGen and fTetWild are C++ libraries called in-process by their Python wrappers: a bad
input can make them loop for ever or abort the interpreter. :func:`run_in_child` runs the
call in a separate process (``fork`` on Linux, else ``spawn``; override with the environment
variable ``CARGEN_MP_START``), captures the child's stdout/stderr (the C++ code prints
there) in a log file inside a private working directory (TetGen writes files such as
``_skipped.node`` into its cwd), and turns a timeout, a non-zero exit or an exception into a
:class:`~cargen_fe.errors.MeshingError` that names the part, the tool, the cause and the
tail of the log.

The working directory is named for the process that made it and its host
(``cargen_<tool>_<pid>_<host hash>_...`` in the temporary folder) and removed when the call
ends. A process killed with SIGKILL (a lost Dask worker) cannot remove its own, so each call
first removes the working directories of this host's processes that no longer exist
(:func:`sweep_stale_workdirs`).
"""

from __future__ import annotations

import contextlib
import faulthandler
import hashlib
import multiprocessing as mp
import os
import re
import shutil
import signal
import socket
import sys
import tempfile
import time
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from .._process import die_with_parent
from ..errors import MeshingError

__all__ = ["run_in_child", "sweep_stale_workdirs"]

_WORKDIR = re.compile(r"^cargen_[a-z0-9]+_(\d+)_([0-9a-f]{8})_")


def _host_tag() -> str:
    return hashlib.sha1(socket.gethostname().encode()).hexdigest()[:8]


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    return True


def _make_workdir(tool: str) -> str:
    tag = re.sub(r"[^a-z0-9]", "", tool.lower()) or "mesher"
    return tempfile.mkdtemp(prefix=f"cargen_{tag}_{os.getpid()}_{_host_tag()}_")


def sweep_stale_workdirs(folder: str | os.PathLike[str] | None = None) -> list[Path]:
    """Remove the mesher working directories left in ``folder`` (default: the temporary
    folder) by processes of this host that no longer run; return the ones removed.

    Directories of live processes, of other hosts (a temporary folder shared over the
    network) and anything not named as :func:`run_in_child` names its directories are
    left alone; errors (a directory removed meanwhile, no permission) are ignored.
    """
    root = Path(folder if folder is not None else tempfile.gettempdir())
    host = _host_tag()
    removed: list[Path] = []
    try:
        entries = list(root.iterdir())
    except OSError:
        return removed
    for entry in entries:
        m = _WORKDIR.match(entry.name)
        if m is None or m.group(2) != host or _pid_alive(int(m.group(1))):
            continue
        with contextlib.suppress(OSError):
            if entry.is_dir() and not entry.is_symlink():
                shutil.rmtree(entry)
                removed.append(entry)
    return removed


def _start_method() -> str:
    env = os.environ.get("CARGEN_MP_START")
    if env:
        return env
    return "fork" if sys.platform.startswith("linux") else "spawn"


def _child_main(func: Callable, args: tuple, kwargs: dict, conn, log_path: str,
                workdir: str) -> None:
    die_with_parent()  # a killed parent (a Dask worker lost to kill -9) takes the mesher along
    os.chdir(workdir)  # TetGen writes files such as _skipped.node into the cwd
    faulthandler.disable()  # a C++ abort should leave the mesher's own last words in the log
    fd = os.open(log_path, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
    os.dup2(fd, 1)
    os.dup2(fd, 2)
    os.close(fd)
    try:
        result = func(*args, **kwargs)
        conn.send(("ok", result))
    except BaseException as exc:  # noqa: BLE001 - reported to the parent
        conn.send(("error", f"{type(exc).__name__}: {exc}",
                   traceback.format_exc(limit=3)))
    finally:
        with contextlib.suppress(Exception):
            sys.stdout.flush()
            sys.stderr.flush()
        conn.close()


def _tail(path: Path, n: int = 12) -> str:
    try:
        lines = path.read_text(errors="replace").splitlines()
    except OSError:
        return ""
    lines = [ln for ln in lines if ln.strip()]
    return " | ".join(lines[-n:])


def _describe_exit(code: int | None) -> str:
    if code is None:
        return "did not exit"
    if code < 0:
        try:
            return f"killed by signal {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit code {code}"


def run_in_child(func: Callable, *args: Any, label: str, tool: str, timeout: float,
                 isolate: bool = True, **kwargs: Any) -> Any:
    """Call ``func(*args, **kwargs)`` in a child process and return its (picklable) result.

    Parameters
    ----------
    func : callable
        A module-level function (it must be importable by the child).
    label : str
        The part's name, used in messages.
    tool : str
        The mesher's name, used in messages ("TetGen", "fTetWild").
    timeout : float
        Seconds before the child is killed.
    isolate : bool
        False runs in this process (debugging; no time limit).

    Raises
    ------
    MeshingError
        On timeout, crash, or an exception in ``func``.
    """
    if not isolate:
        try:
            return func(*args, **kwargs)
        except MeshingError:
            raise
        except Exception as exc:
            raise MeshingError(f"{label}: {tool} failed: {type(exc).__name__}: {exc}") from exc
    ctx = mp.get_context(_start_method())
    sweep_stale_workdirs()
    workdir = _make_workdir(tool)
    log_path = Path(workdir) / "mesher.log"
    log_name = str(log_path)
    recv_conn, send_conn = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_child_main,  # type: ignore[attr-defined]
                       args=(func, args, kwargs, send_conn, log_name, workdir),
                       daemon=True, name=f"{tool}-{label}")
    t0 = time.monotonic()
    try:
        proc.start()
        send_conn.close()
        msg = None
        if recv_conn.poll(timeout):
            try:
                msg = recv_conn.recv()
            except EOFError:
                msg = None
        else:
            proc.kill()
            proc.join(5)
            raise MeshingError(f"{label}: {tool} timed out after {timeout:g} s (killed); "
                               f"log: {_tail(log_path) or 'empty'}")
        proc.join(10)
        if proc.is_alive():
            proc.kill()
            proc.join(5)
        if msg is None:
            raise MeshingError(f"{label}: {tool} crashed ({_describe_exit(proc.exitcode)}) "
                               f"after {time.monotonic() - t0:.1f} s; log: "
                               f"{_tail(log_path) or 'empty'}")
        if msg[0] == "ok":
            return msg[1]
        tail = _tail(log_path)
        raise MeshingError(f"{label}: {tool} failed: {msg[1]}" + (f"; log: {tail}" if tail else ""))
    finally:
        recv_conn.close()
        if proc.is_alive():  # pragma: no cover - defensive
            proc.kill()
            proc.join(5)
        shutil.rmtree(workdir, ignore_errors=True)


def orient_positive(points: np.ndarray, tets: np.ndarray) -> tuple[np.ndarray, int]:
    """Swap two nodes of every negatively oriented tet; return the tets and how many flipped."""
    t = np.array(tets, dtype=np.int64)
    if not len(t):
        return t, 0
    p = np.asarray(points, dtype=np.float64)
    a, b, c, d = (p[t[:, k]] for k in range(4))
    vol = np.einsum("ij,ij->i", b - a, np.cross(c - a, d - a))
    neg = vol < 0
    t[neg, 1], t[neg, 2] = t[neg, 2].copy(), t[neg, 1].copy()
    return t, int(neg.sum())


def as_mesh(nodes: Any, tets: Any) -> tuple[np.ndarray, np.ndarray]:
    """A mesher's output as C-contiguous ``(n, 3) float64`` nodes and ``(k, 4) int64`` tets."""
    return np.ascontiguousarray(nodes, dtype=np.float64), np.ascontiguousarray(tets,
                                                                               dtype=np.int64)


def tetrahedralize_in_child(func: Callable, points: np.ndarray, faces: np.ndarray,
                            opts: dict, *, label: str, tool: str, timeout: float,
                            isolate: bool = True) -> tuple[np.ndarray, np.ndarray, int]:
    """Run a mesher ``func(points, faces, opts)`` in a child process (see
    :func:`run_in_child`); return its nodes, its tets positively oriented, and how many tets
    had to be reoriented.

    Raises
    ------
    MeshingError
        As :func:`run_in_child`, or when the mesher returned no tetrahedra.
    """
    nodes, tets = run_in_child(func, np.asarray(points), np.asarray(faces), opts, label=label,
                               tool=tool, timeout=timeout, isolate=isolate)
    if not len(tets):
        raise MeshingError(f"{label}: {tool} returned no tetrahedra")
    tets, flipped = orient_positive(nodes, tets)
    return nodes, tets, flipped
