"""recorder: the recorder's CPU and wall time per message for 1, 4 and 11 topics
(bench/recorder_throughput.py: a RecorderNode fed by a publisher process)."""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

from harness import BENCH, domain_env, json_line, load, stop_process


def run(a) -> dict[str, Any]:
    """The recorder alone: CPU and wall per message for 1, 4, 11 topics (the graph records 11)."""
    rows = []
    for n_topics in a.rec_topics:
        claim, env = domain_env()
        tmp = Path(tempfile.mkdtemp(prefix="bench_rec_"))
        py = [sys.executable, str(BENCH / "recorder_throughput.py")]
        la = load()
        rec = subprocess.Popen(
            [*py, "rec", "--topics", str(n_topics), "--n", str(a.rec_n), "--out", str(tmp / "bag")],
            env=env,
            stdout=subprocess.PIPE,
            text=True,
        )
        pub = subprocess.Popen(
            [*py, "pub", "--topics", str(n_topics), "--n", str(a.rec_n)],
            env=env,
            stdout=subprocess.PIPE,
            text=True,
        )
        try:
            rec_out, _ = rec.communicate(timeout=120)
        finally:
            stop_process(pub)
            claim.release()
        pub_out = pub.stdout.read() if pub.stdout else ""
        shutil.rmtree(tmp, ignore_errors=True)
        data = json_line(rec_out)
        if data["received"] != data["expected"]:
            raise RuntimeError(f"recorder received {data['received']} of {data['expected']} messages")
        n = data["expected"]
        row = {
            "topics": n_topics,
            "messages": n,
            "cpu_us_per_msg": 1e6 * data["cpu_s"] / n,
            "wall_us_per_msg": 1e6 * data["wall_s"] / n,
            "publisher_us_per_msg": 1e6 * json_line(pub_out).get("publish_s", float("nan")) / n,
            "loadavg": la,
        }
        rows.append(row)
        print(f"  recorder {n_topics} topics: {row['cpu_us_per_msg']:.1f} us CPU/msg")
    return {"messages_per_topic": a.rec_n, "rows": rows}


def lines(r: dict[str, Any]) -> list[str]:
    return [
        f"{'recorder ' + str(row['topics']) + ' topics':34s} {row['cpu_us_per_msg']:.1f} us CPU/msg"
        for row in r.get("recorder", {}).get("rows", [])
    ]
