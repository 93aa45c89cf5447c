"""Process pools that Ctrl-C stops cleanly (used by the CLI commands and by the cached designs)."""

from __future__ import annotations

import contextlib
import signal

__all__ = ["worker_pool"]


def _ignore_sigint():  # pragma: no cover - runs in the worker processes
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@contextlib.contextmanager
def worker_pool(workers: int):
    """A ``ProcessPoolExecutor`` of ``workers`` processes (``None`` for 0), stopped however the block ends.

    The workers ignore SIGINT (Ctrl-C reaches the whole process group; only this process
    handles it); when the block is left by an exception (``KeyboardInterrupt`` included)
    pending work is cancelled and the workers are terminated, so no orphan keeps running.
    """
    if not workers or workers <= 0:
        yield None
        return
    import concurrent.futures as cf

    ex = cf.ProcessPoolExecutor(workers, initializer=_ignore_sigint)
    try:
        yield ex
    except BaseException:
        procs = list((getattr(ex, "_processes", None) or {}).values())
        ex.shutdown(wait=False, cancel_futures=True)
        for proc in procs:
            if proc.is_alive():
                proc.terminate()
        for proc in procs:
            proc.join(timeout=5)
        raise
    else:
        ex.shutdown()
