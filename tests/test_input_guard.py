"""InputGuard.accept: a value is taken iff it is finite and within its limit, one limit for all or
one per value (no ROS: a fake node's logger)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest
from gimbal_common.ros.hygiene import InputGuard

INF, NAN = math.inf, math.nan
VALUES = (0.0, -0.0, 1.0, -1.0, 2.0, -2.0, 1e308, -1e308, INF, -INF, NAN, 5e-324, 3, -3)


def guard() -> InputGuard:
    logger = SimpleNamespace(warn=lambda *_a, **_k: None)
    return InputGuard(SimpleNamespace(get_logger=lambda: logger))


def reference(values, limits) -> bool:
    return all(math.isfinite(v) and not abs(v) > lim for v, lim in zip(values, limits, strict=True))


@pytest.mark.parametrize("limit", [2.0, 1.5, 0.0, INF, NAN, 3])
def test_one_limit_for_all_values(limit):
    g = guard()
    for v in VALUES:
        for w in VALUES:
            assert g.accept("/t", (v, w), limit, "x") == reference((v, w), (limit, limit)), (v, w, limit)
    assert g.refused["/t"] == sum(not reference((v, w), (limit, limit)) for v in VALUES for w in VALUES)


def test_a_limit_per_value():
    g = guard()
    limits = (INF, 2.0, NAN, 0.0)
    for v in VALUES:
        values = (v, v / 2 if math.isfinite(v) else v, -v, 0.0 * v if math.isfinite(v) else v)
        assert g.accept("/t", values, limits, "x") == reference(values, limits), values
