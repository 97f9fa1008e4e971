"""numpy imported with its OpenBLAS on one thread, for this process only.

At load, OpenBLAS starts a thread per core that spins for a while before it sleeps: ~0.09 s of CPU
on the 2-core machine for every process that imports numpy, taken from the command's own threads
(the recording's compression) and from whatever else runs. gimbal-ws's arrays are small (3x3
matrices, traces of a few thousand samples), which OpenBLAS computes on the calling thread anyway,
so one thread changes no result (the recordings and metrics are compared bit for bit). What the
user sets for OpenBLAS's threads is kept; the environment is restored after the import, so the
processes this one starts (nodes, workers) start as they would have.
"""

from __future__ import annotations

import os
import sys

# what OpenBLAS reads for its thread count at load, in its order
THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "GOTO_NUM_THREADS", "OMP_NUM_THREADS")


def import_numpy() -> None:
    """Import numpy (a no-op once imported) with OpenBLAS on one thread unless the environment
    names a thread count."""
    if "numpy" in sys.modules or any(os.environ.get(v) for v in THREAD_VARIABLES):
        import numpy  # noqa: F401

        return
    name = THREAD_VARIABLES[0]
    before = os.environ.get(name)  # None, or set empty (OpenBLAS's default)
    os.environ[name] = "1"
    try:
        import numpy  # noqa: F401
    finally:
        if before is None:
            del os.environ[name]
        else:
            os.environ[name] = before
