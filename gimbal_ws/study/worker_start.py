"""What a local study worker needs before its first chunk, imported once by the process the local
cluster's workers are forked from (multiprocessing's fork server, ``set_forkserver_preload``).

The fork server is a fresh, single-threaded Python that imports this module and then forks one
worker per request: each worker starts with Dask, the engine and the compiled loop (numba, loaded
from its cache) already in memory, and no thread of the command's process is copied into it (a
worker forked from the command itself, whose Dask event loop and offload threads may hold locks at
the fork, deadlocked there: a LocalCluster waited for it for 300 s).
"""

from __future__ import annotations

import atexit
import contextlib

import distributed  # noqa: F401 - the worker process's own code
import pyarrow.parquet  # noqa: F401 - each chunk's Parquet file (study.execute.chunk_file)
import scipy.special  # noqa: F401 - a run's sampled values (spec.Distribution.ppf): 0.4 s of its first
from gimbal_common.process_exit import leave_now

from gimbal_ws.engine import jit
from gimbal_ws.engine import run as engine  # noqa: F401 - a run's modules
from gimbal_ws.scenario import loader  # noqa: F401
from gimbal_ws.study import execute  # noqa: F401 - the chunks' code (metrics, run set-up)

# the compiled loop from numba's cache (or compiled once, here, not per worker); where numba is not
# supported the engine runs interpreted in the workers too
with contextlib.suppress(jit.Unsupported):
    jit.loop()

# The fork server's own end (the command that started it gone): without the interpreter's teardown
# of what it imported (numba, Dask, scipy), which ran on for a quarter of a second of CPU after
# the command had ended. The workers forked from it never run it: they leave through os._exit.
atexit.register(leave_now, 0)
