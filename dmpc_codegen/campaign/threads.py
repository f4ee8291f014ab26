"""Worker start-up: BLAS/OpenMP pinned to one thread, SIGINT left to the parent.

Kept free of numpy imports: a spawned worker unpickles (imports) its initializer first, and the
thread-count variables only act if they are set before numpy loads. Measured here: a 2-worker
pool reached 0.71× the per-worker rate of one worker unpinned, 1.01× pinned.
"""

import os
import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager

THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                    "BLIS_NUM_THREADS", "VECLIB_MAXIMUM_THREADS", "NUMEXPR_NUM_THREADS")


def pin_threads() -> None:
    """Process-pool initializer: one BLAS/OpenMP thread per worker process."""
    for name in THREAD_VARIABLES:
        os.environ[name] = "1"


def start_worker() -> None:
    """Process-pool initializer: one BLAS thread, and Ctrl-C is the campaign's to handle
    (a worker interrupted mid-import printed a KeyboardInterrupt traceback)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    pin_threads()


@contextmanager
def sigint_ignored() -> Iterator[None]:
    """SIGINT ignored meanwhile (main thread only; a brief window). Processes spawned now
    inherit SIG_IGN through exec, from before their first import (no initializer runs that
    early), and Python keeps an inherited SIG_IGN. A handler would not do: exec resets it."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
