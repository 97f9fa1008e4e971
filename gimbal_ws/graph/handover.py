"""What a run's recorder takes at its stop that is known only once the plant is done, written by
whoever started the graph (the runner, ``gimbal-ws up SCENARIO``) into the run's directory: in
lockstep the counts of a complete run, which the recorder drains until (``--expect``); in real
time the plant's timing, the recording's ``realtime`` metadata record (``--closing-metadata-json``,
``realtime_report.closing_metadata``)."""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from gimbal_common import protocol
from gimbal_ws.graph.realtime_report import closing_metadata

EXPECT_FILE = "expected_counts.json"  # written at the end of a completed lockstep run
CLOSING_FILE = "closing_metadata.json"  # written at the end of a completed realtime run


@dataclass(frozen=True)
class RecorderHandover:
    directory: Path

    @property
    def expect_file(self) -> Path:
        return self.directory / EXPECT_FILE

    @property
    def closing_file(self) -> Path:
        return self.directory / CLOSING_FILE

    def argv(self) -> list[str]:
        """The recorder's options that name the two files (read at its stop, when they exist)."""
        return ["--expect", str(self.expect_file), "--closing-metadata-json", str(self.closing_file)]

    def clear(self) -> None:
        """Remove what an earlier run left in the same directory."""
        for path in (self.expect_file, self.closing_file):
            path.unlink(missing_ok=True)

    def write(
        self, realtime: bool, expected: Mapping[str, int], sim_s: float, plant: protocol.Realtime | None
    ) -> None:
        """Once the plant is done, before the recorder stops: the expected counts in lockstep, the
        plant's timing in real time (nothing where the plant reported none)."""
        if not realtime:
            self.expect_file.write_text(json.dumps(dict(expected)))
        elif plant is not None:
            self.closing_file.write_text(json.dumps(closing_metadata(sim_s, dataclasses.asdict(plant))))
