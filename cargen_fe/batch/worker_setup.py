"""Dask worker preload of the local cohort cluster: ``dask_setup(worker)``.

``run_batch`` starts its local workers with ``distributed.worker.preload`` set to this
module. A worker process then ignores ``SIGINT``: Ctrl-C in a terminal reaches the whole
process group, and the client alone should handle it (cancel the tasks, close the cluster,
which stops the workers and, through :mod:`cargen_fe._process`, their meshers and FEBio).
A cluster started by hand may use it too: ``dask worker --preload cargen_fe.batch.worker_setup``.
"""

from __future__ import annotations

import signal
import threading
from typing import Any

__all__ = ["dask_setup"]


def dask_setup(worker: Any) -> None:
    """Called by Dask when the worker starts."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
