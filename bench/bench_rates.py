"""rates: cost per step against the control rate, engine and graph."""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path
from typing import Any

from harness import config, timed_engine, timed_graph


def run(a) -> dict[str, Any]:
    tmp = Path(tempfile.mkdtemp(prefix="bench_rates_"))
    out: dict[str, Any] = {"engine_duration_s": a.engine_duration, "graph_duration_s": a.rate_duration}
    rows = []
    for rate in a.rates:
        e = timed_engine(config(a.engine_duration, rate))
        g = timed_graph(config(a.rate_duration, rate), tmp / f"r{int(rate)}")
        row = {
            "control_rate_hz": rate,
            "engine_rtf": e["rtf"],
            "engine_us_per_step": 1e6 * e["wall_s"] / e["n_steps"],
            "engine_loadavg": e["loadavg"],
            "graph_rtf": g["rtf"],
            "graph_us_per_step": 1e6 * g["wall_s"] / g["n_steps"],
            "graph_loadavg": g["loadavg"],
        }
        rows.append(row)
        print(f"  rate {rate:.0f} Hz: engine RTF {row['engine_rtf']:.1f}, graph RTF {row['graph_rtf']:.3f}")
    shutil.rmtree(tmp, ignore_errors=True)
    out["rows"] = rows
    return out


def lines(r: dict[str, Any]) -> list[str]:
    return [
        f"{'rate ' + str(int(row['control_rate_hz'])) + ' Hz':34s}"
        f" engine {row['engine_us_per_step']:7.1f} us/step, "
        f"graph {row['graph_us_per_step']:8.1f} us/step"
        for row in r.get("rates", {}).get("rows", [])
    ]
