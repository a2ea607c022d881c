"""Child processes that do not outlive their parent (Linux).

A mesher or FEBio run as a child must stop when the process that started it is killed
(a Dask worker lost to ``kill -9`` or the out-of-memory killer): otherwise it runs on for
minutes, using the cores the retry needs, and may write into the folder the retry writes.
Linux can send a signal to a child when the thread that started it ends
(``prctl(PR_SET_PDEATHSIG)``); elsewhere these functions do nothing.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import logging
import signal
import sys
from collections.abc import Callable

__all__ = ["die_with_parent", "die_with_parent_preexec"]

logger = logging.getLogger(__name__)

_PR_SET_PDEATHSIG = 1


def _prctl() -> Callable[..., int] | None:
    if not sys.platform.startswith("linux"):
        return None
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        return libc.prctl
    except (OSError, AttributeError):  # pragma: no cover - no libc with prctl
        return None


def die_with_parent(sig: int = signal.SIGKILL) -> bool:
    """Ask the kernel to send ``sig`` to this process when its parent thread ends.

    Call it first thing in a child process. Returns whether the request was made.
    """
    prctl = _prctl()
    if prctl is None:
        return False
    return prctl(_PR_SET_PDEATHSIG, int(sig), 0, 0, 0) == 0


def die_with_parent_preexec(sig: int = signal.SIGKILL) -> Callable[[], None] | None:
    """A ``preexec_fn`` for :class:`subprocess.Popen` doing :func:`die_with_parent` in the
    child (libc is looked up here, before the fork); None where it is not supported."""
    prctl = _prctl()
    if prctl is None:
        return None
    signum = int(sig)

    def preexec() -> None:
        prctl(_PR_SET_PDEATHSIG, signum, 0, 0, 0)

    return preexec
