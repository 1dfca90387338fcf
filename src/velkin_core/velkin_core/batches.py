"""Batches of configurations in chunks on a small thread pool, so that one batch runs on every core.

The compiled kernels release the GIL (``jit``). ``in_chunks(run, N)`` calls ``run(part)`` for slices ``part``
covering range(N), ``CHUNK`` configurations each, on the pool when there is more than one chunk (and in the
calling thread when it is itself one of the pool's). Each configuration is computed alone by the same code
whatever its chunk, so a result does not depend on the chunking or on the number of threads, bit for bit.
The pool starts with the first batch, and again in a forked child (whose copy of the parent's pool has no threads).
"""

import os
import threading
from concurrent.futures import ThreadPoolExecutor

CHUNK = 4096  # configurations per task: milliseconds of work against the pool's ~20 us per task
THREADS = max(1, min(os.cpu_count() or 1, 8))  # the pool's threads
_PREFIX = "velkin-batch"
_pools = {}  # process id -> its pool


def executor():
    """This process's pool of THREADS threads (made on first use)."""
    pid = os.getpid()
    pool = _pools.get(pid)
    if pool is None:
        pool = _pools.setdefault(pid, ThreadPoolExecutor(THREADS, thread_name_prefix=_PREFIX))
    return pool


def in_chunks(run, N, chunk=CHUNK):
    """run(part) for consecutive slices ``part`` of range(N), ``chunk`` long, in parallel threads; returns when all are done."""
    parts = [slice(a, min(a + chunk, N)) for a in range(0, N, chunk)]
    if len(parts) > 1 and not threading.current_thread().name.startswith(_PREFIX):
        list(executor().map(run, parts))  # re-raises the first exception of a chunk
    else:
        for part in parts:
            run(part)
