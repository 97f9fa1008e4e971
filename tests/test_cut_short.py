"""Recordings of a run cut short read as what they are: a bag stopped before its first step says so in
one line (and a folder's other runs are still shown, the skipped one named); a run stopped part way
says how far it got (inspect's header, its metrics of the recorded part, plot's label), and the
run's summary speaks of the simulated time reached. A complete run's metrics do not change."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from gimbal_common.ros import ports
from gimbal_common.timebase import period_ns
from mcap.reader import make_reader

from gimbal_ws.analysis.metrics import compute_metrics
from gimbal_ws.batch.runs import RunOutcome
from gimbal_ws.cli import main
from gimbal_ws.commands.inspect import WHOLE_RUN_METRICS
from gimbal_ws.commands.options import parse_settings
from gimbal_ws.commands.run import summary_table, wall_line
from gimbal_ws.recording.reader import find_recordings
from gimbal_ws.recording.writer import RunWriter
from gimbal_ws.rundata.load import load_traces
from gimbal_ws.rundata.runconfig import load_configs

REPO = Path(__file__).resolve().parents[1]
STEPS, CUT = 500, 136  # a 0.5 s run of test2_a1, stopped after its step 135
PLANNED = f"cut short: {CUT} of {STEPS} steps, {CUT / 1000:g} of 0.5 s"


def _config():
    settings = parse_settings(['duration="0.5 s"'])
    return load_configs(REPO / "scenarios" / "test2_a1.yaml", "cascade", False, settings)[0]


def write_cut(src: Path, dst: Path, steps: int | None) -> None:
    """``src``'s recording (its metadata, channels and messages) as the recorder leaves it when its
    run stops after ``steps`` steps: the messages logged before step ``steps`` (None: no message,
    a run stopped before its first step), with the project's own writer."""
    mcap = find_recordings(src)[0].mcap
    with mcap.open("rb") as f:
        reader = make_reader(f)
        meta = {m.name: dict(m.metadata) for m in reader.iter_metadata() if m.name != "rosbag2"}
        summary = reader.get_summary()
        dt_ns = period_ns(float(meta["run"]["control_rate_hz"]))
        with RunWriter(dst, meta) as w:
            for channel in summary.channels.values():
                w.add_topic(channel.topic, summary.schemas[channel.schema_id].name)
            if steps is None:
                return
            for _s, channel, message in reader.iter_messages(log_time_order=True):
                if message.log_time < steps * dt_ns:
                    w.write(channel.topic, message.data, message.log_time, message.publish_time)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """A complete run (in-process engine), the same run cut short after CUT steps, and one stopped
    before its first step, each in its own folder and together in one."""
    root = tmp_path_factory.mktemp("cut")
    code = main(
        ["run", "scenarios/test2_a1.yaml", "--engine", "core", "--loop", "cascade", "--no-progress"]
        + ["--out", str(root / "complete"), "--set", 'duration="0.5 s"']
    )
    assert code == 0
    complete = root / "complete" / "test2_a1__cascade"
    write_cut(complete, root / "cut" / "test2_a1__traditional", CUT)
    write_cut(complete, root / "both" / "test2_a1__traditional", CUT)
    write_cut(complete, root / "empty" / "test2_a1__cascade", None)
    write_cut(complete, root / "both" / "test2_a1__cascade", None)
    return root


def test_a_bag_stopped_before_its_first_step_says_so_in_one_line(runs, capsys):
    bag = runs / "empty" / "test2_a1__cascade"
    for extra in ([], ["--no-metrics"]):
        assert main(["inspect", str(bag), *extra]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1, err
        assert "holds no step: the run was stopped before its first step (500 steps planned, 0.5 s" in err
        assert "no message at all" in err and ports.STEP_TOPIC not in err  # its channels are not named


def test_only_topics_with_messages_are_listed(runs, tmp_path, capsys):
    """A bag whose run stopped before its first step, but after the static topics were written."""
    bag = tmp_path / "test2_a1__cascade"
    write_cut(runs / "empty" / "test2_a1__cascade", bag, None)
    mcap = find_recordings(runs / "complete" / "test2_a1__cascade")[0].mcap
    with mcap.open("rb") as f:
        reader = make_reader(f)
        meta = {m.name: dict(m.metadata) for m in reader.iter_metadata() if m.name != "rosbag2"}
        tf_static = next(m for _s, c, m in reader.iter_messages(topics=["/tf_static"]))
        summary = reader.get_summary()
    bag2 = tmp_path / "static_only"
    with RunWriter(bag2, meta) as w:
        for channel in summary.channels.values():
            w.add_topic(channel.topic, summary.schemas[channel.schema_id].name)
        w.write("/tf_static", tf_static.data, 0, 0)
    assert main(["inspect", str(bag2)]) == 2
    err = capsys.readouterr().err
    assert "before its first step" in err and "messages only on /tf_static (1))" in err, err
    assert "/gimbal/los_rate" not in err


def test_a_folder_shows_the_runs_it_can_and_names_the_skipped(runs, tmp_path, capsys):
    folder = runs / "both"
    assert main(["inspect", str(folder)]) == 1
    out = capsys.readouterr().out
    assert out.startswith(f"{folder}: 1 of 2 recordings")
    assert "\ntest2_a1__traditional  (" in out and PLANNED in out
    assert "\nskipped 1:\n  test2_a1__cascade: " in out and "before its first step" in out
    assert main(["inspect", str(folder), "--json"]) == 1
    captured = capsys.readouterr()
    assert [r["name"] for r in json.loads(captured.out)] == ["test2_a1__traditional"]
    assert "skipped test2_a1__cascade: " in captured.err
    png = tmp_path / "both.png"
    assert main(["plot", str(folder), "-o", str(png)]) == 1
    captured = capsys.readouterr()
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "skipped test2_a1__cascade: " in captured.err and "before its first step" in captured.err
    # nothing to show at all: one error, each bag named
    only_empty = tmp_path / "only_empty"
    write_cut(runs / "empty" / "test2_a1__cascade", only_empty / "a", None)
    write_cut(runs / "empty" / "test2_a1__cascade", only_empty / "b", None)
    assert main(["plot", str(only_empty), "-o", str(tmp_path / "none.png")]) == 2
    assert main(["inspect", str(only_empty)]) == 2
    err = capsys.readouterr().err
    assert "none of its 2 recordings can be shown" in err and "  a: " in err and "  b: " in err


def test_a_run_cut_short_says_how_far_it_got(runs, capsys):
    bag = runs / "cut" / "test2_a1__traditional"
    assert main(["inspect", str(bag)]) == 0
    out = capsys.readouterr().out
    assert out.splitlines()[1] == f"run         {PLANNED} (the run was stopped before its end)"
    assert f"metrics of the recorded part only ({CUT / 1000:g} of 0.5 s); withheld: " in out
    assert main(["inspect", str(bag), "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["cut_short"] == PLANNED
    assert rep["extent"] == {"steps": CUT, "n_steps": STEPS, "recorded_s": pytest.approx(CUT / 1000),
                             "duration_s": 0.5, "cut_short": True}  # fmt: skip
    # the recorded part's metrics are those of its traces; the whole-run ones withheld
    expected = compute_metrics(load_traces(bag))
    assert len(rep["metrics"]) == len(expected) == 2
    for got, want in zip(rep["metrics"], expected, strict=True):
        for key, value in want.items():
            if key in WHOLE_RUN_METRICS:
                assert got[key] is None
            elif isinstance(value, float) and math.isnan(value):
                assert got[key] is None or math.isnan(got[key]), key
            else:
                assert got[key] == value, key


def test_a_complete_run_reads_as_before(runs, capsys):
    bag = runs / "complete" / "test2_a1__cascade"
    assert main(["inspect", str(bag), "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["cut_short"] is None and rep["metrics_note"] is None
    assert rep["extent"]["steps"] == rep["extent"]["n_steps"] == STEPS
    want = json.loads(json.dumps(compute_metrics(load_traces(bag)), default=float))
    assert rep["metrics"] == want  # every metric, the whole-run ones included
    assert all(m["settling_time_s"] is not None for m in rep["metrics"])


def test_plot_labels_a_run_cut_short(runs, tmp_path, monkeypatch):
    from gimbal_ws.report import plotting

    drawn = []
    real = plotting.plot_runs
    monkeypatch.setattr(plotting, "plot_runs", lambda r, out: drawn.append(r) or real(r, out))
    png = tmp_path / "two.png"
    complete, cut = runs / "complete" / "test2_a1__cascade", runs / "cut" / "test2_a1__traditional"
    assert main(["plot", str(complete), str(cut), "-o", str(png)]) == 0
    assert [label for label, _ in drawn[0]] == ["test2_a1 cascade", f"test2_a1 cascade ({PLANNED})"]


def test_the_summary_of_a_run_stopped_part_way_speaks_of_the_time_reached(runs):
    config = _config()
    done = RunOutcome(config, runs / "complete" / "test2_a1__cascade", wall_s=1.0)
    cut = RunOutcome(config, runs / "cut" / "test2_a1__traditional", wall_s=1.0, error="stopped")
    cut.interrupted = True
    assert wall_line([done], 2.0) == "wall time 2.0 s for 0.5 s simulated (0.2x real time)"
    assert wall_line([done, cut], 2.0).startswith(
        f"wall time 2.0 s for {0.5 + CUT / 1000:g} of 1 s simulated"
    )
    assert f"INTERRUPTED at {CUT / 1000:g} of 0.5 s: stopped" in summary_table([cut])
    # no readable recording (a process killed before it closed its file): the plant's last progress
    lost = RunOutcome(config, runs / "nowhere", error="killed", progressed=40)
    assert wall_line([lost], 1.0).startswith("wall time 1.0 s for 0.04 of 0.5 s simulated")
    never = RunOutcome(config, runs / "nowhere", error="not started (interrupted)", interrupted=True)
    assert "INTERRUPTED: not started" in summary_table([never])
    assert wall_line([never], 1.0).startswith("wall time 1.0 s for 0 of 0.5 s simulated")


@pytest.mark.ros
@pytest.mark.slow
def test_a_graph_run_killed_part_way_reads_as_cut_short(ros_domain, tmp_path, capsys):
    """A node_kill at a simulated step (the lockstep graph holds there): the runner's summary, inspect
    and plot of its recording all say how far it got."""
    from gimbal_ws.batch.runs import execute
    from gimbal_ws.rundata.extent import recorded_steps

    config = _config().with_kill("gyro", CUT - 1)
    [outcome] = execute([config], tmp_path / "out", engine="graph", jobs=1, show_progress=False)
    assert not outcome.ok and "gyro" in outcome.error
    steps = recorded_steps(outcome.bag)
    assert steps is not None and abs(steps - CUT) <= 1, steps
    reached = f"{steps / 1000:g} of 0.5 s"
    assert f"for {reached} simulated" in wall_line([outcome], 1.0)
    assert f"FAILED at {reached}: " in summary_table([outcome])
    assert main(["inspect", str(outcome.bag), "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["cut_short"] == f"cut short: {steps} of {STEPS} steps, {reached}"
    assert all(m[k] is None for m in rep["metrics"] for k in WHOLE_RUN_METRICS)
    assert main(["plot", str(tmp_path / "out"), "-o", str(tmp_path / "k.png")]) == 0


def test_a_run_without_a_readable_recording_or_progress_says_no_time(runs, tmp_path):
    """A recording whose writer was killed before it closed the file (no summary): the summary says
    nothing of where the run stopped rather than 0."""
    config = _config()
    bag = tmp_path / "killed" / "test2_a1__cascade"
    bag.mkdir(parents=True)
    whole = find_recordings(runs / "complete" / "test2_a1__cascade")[0].mcap.read_bytes()
    (bag / "test2_a1__cascade_0.mcap").write_bytes(whole[: len(whole) // 2])  # no summary section
    killed = RunOutcome(config, bag, error="killed")
    assert killed.reached_s is None and "FAILED: killed" in summary_table([killed])
    killed.progressed = 250
    assert "FAILED at 0.25 of 0.5 s: killed" in summary_table([killed])
