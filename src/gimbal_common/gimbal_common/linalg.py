"""The matrix exponential the models discretize with (the plant's ETDRK4 coefficients, the gyro's
zero-order hold), numpy only.

Scaling and squaring of a degree-18 Taylor polynomial, matmuls only: scipy's expm calls threaded
LAPACK, ~100x slower on a loaded 2-core machine for these sizes, and importing scipy.linalg cost a
node process 0.4 s of CPU at start-up (bench/: the gyro was the last node of the graph to be up).
"""

from __future__ import annotations

import math

import numpy as np


def expm(a: np.ndarray) -> np.ndarray:
    """e^A of a square matrix (float64)."""
    norm = float(np.abs(a).sum(axis=0).max())
    s = max(0, math.ceil(math.log2(norm / 0.25))) if norm > 0.25 else 0
    x = a / 2.0**s
    term = np.eye(a.shape[0])
    out = term.copy()
    for k in range(1, 19):
        term = term @ x / k
        out += term
    for _ in range(s):
        out = out @ out
    return out
