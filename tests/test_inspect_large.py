"""inspect stays a summary-only listing on large files unless --metrics asks for the full decode."""

from __future__ import annotations

import json

from gimbal_ws.cli import main
from gimbal_ws.commands import inspect
from gimbal_ws.recording.synthetic import write_synthetic_run


def test_large_files_skip_metrics_unless_asked(tmp_path, monkeypatch, capsys):
    bag = tmp_path / "run"
    write_synthetic_run(bag, steps=200, loop="cascade")
    monkeypatch.setattr(inspect, "METRICS_MAX_BYTES", 0)  # every file counts as large
    assert main(["inspect", str(bag), "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert "pass --metrics" in json.dumps(rep)
    assert main(["inspect", str(bag), "--json", "--metrics"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert "pass --metrics" not in json.dumps(rep) and "elevation" in json.dumps(rep)
