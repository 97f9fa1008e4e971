"""gimbal-ws study: validation, determinism (workers, chunking), resume, --only --record."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from study_files import small_study, write_study

from gimbal_ws.cli import main
from gimbal_ws.common.errors import UserError
from gimbal_ws.study.execute import Partial, chunks, run_study
from gimbal_ws.study.spec import load_study

REPO = Path(__file__).resolve().parents[1]

STUDY = small_study(
    "small_mc",
    seed=11,
    samples=4,
    vary=(
        "plant.motor.elevation.torque_constant: {uniform: {low: 0.8, high: 0.9}}",
        "plant.motor.azimuth.resistance: {lognormal: {median: 4.5, sigma: 0.05}, max: 4.6}",
        "base.angular_rate.j: {normal: {mean: 10 deg/s, std: 1 deg/s}}",
    ),
    tail="spec:\n  elevation.overshoot_pct: {max: 60}\n",
)


@pytest.fixture
def study_file(tmp_path: Path) -> Path:
    return write_study(tmp_path, STUDY)


def test_sampling_is_per_index_and_within_bounds(study_file: Path) -> None:
    study = load_study(study_file)
    assert study.n_runs == 4 and study.loops == ["traditional", "cascade"]
    seeds = [study.run_settings(i)[0] for i in range(4)]
    assert len(set(seeds)) == 4
    # A run's values depend on the seed and its index only (not on how many runs there are).
    bigger = load_study(study_file)
    bigger.samples = 1000
    for i in range(4):
        assert bigger.run_settings(i)[2] == study.run_settings(i)[2]
    values = pd.DataFrame([study.run_settings(i)[2] for i in range(4)])
    assert (values["plant.inner.cg_offset"] >= 0).all()
    assert values["plant.motor.elevation.torque_constant"].between(0.8, 0.9).all()
    assert (values["plant.motor.azimuth.resistance"] <= 4.6).all()
    many = pd.DataFrame([bigger.run_settings(i)[2] for i in range(1000)])
    assert many["base.angular_rate.j"].mean() == pytest.approx(10 * math.pi / 180, rel=0.02)
    assert many["base.angular_rate.j"].std() == pytest.approx(math.pi / 180, rel=0.1)
    assert many["plant.inner.cg_offset"].median() == pytest.approx(0.00076, rel=0.03)


def test_per_process_scenario_reuse_equals_validating_every_run_whole(study_file: Path) -> None:
    from gimbal_ws.study.execute import run_scenario

    study = load_study(study_file)
    for i in range(study.n_runs):
        seed, values, fast = run_scenario(study, i)
        seed2, values2, full = run_scenario(study, i, full=True)
        assert (seed, values) == (seed2, values2)
        assert fast.overrides == full.overrides
        # spec.overrides holds them as written (flat here, possibly nested in a file): compare resolved
        assert fast.spec.model_copy(update={"overrides": None}) == full.spec.model_copy(
            update={"overrides": None}
        )
        assert fast.motion_spec() == full.motion_spec()


def test_a_run_breaking_a_parameter_rule_is_invalid_with_the_whole_files_error(tmp_path: Path) -> None:
    """A sampled inertia breaking the triangle inequality: both loops 'invalid', the error the
    whole scenario's validation gives (scenario file and line, the study's line of the value)."""
    from gimbal_ws.study.execute import evaluate, run_scenario

    inertia = "plant.inner.inertia[1]: {uniform: {low: 0.008, high: 0.0112}}"
    study = load_study(write_study(tmp_path, small_study("rule", seed=3, samples=8, vary=(inertia,))))
    rows = [r for i in range(study.n_runs) for r in evaluate(study, i)]
    bad = [r for r in rows if r["status"] != "ok"]
    assert bad and len(bad) < len(rows) and len(bad) % 2 == 0
    for r in bad:
        assert r["status"] == "invalid" and r["plant.inner.inertia[1]"] > 0.0105
        with pytest.raises(UserError) as whole:
            run_scenario(study, r["run"], full=True)
        assert r["error"] == str(whole.value)
        assert "triangle inequality" in r["error"] and "rule.yaml:10" in r["error"]
    assert {r["loop"] for r in bad} == set(study.loops)


def test_study_runs_resumes_and_does_not_depend_on_chunking(study_file: Path, tmp_path: Path) -> None:
    study = load_study(study_file)
    whole = run_study(study, tmp_path / "whole", workers=1)
    assert list(whole.columns[:3]) == ["run", "loop", "seed"]
    assert len(whole) == 8 and (whole["status"] == "ok").all()
    assert np.isfinite(whole["elevation.overshoot_pct"]).all()
    # Interrupted after one chunk (chunks of 1 run here), then resumed: the same table.
    out = tmp_path / "resumed"
    Partial(out, study, 2)  # a different chunk size, fixed at the first start
    assert run_study(study, out, workers=1, stop_after=1) is None
    assert len(list((out / "partial").glob("chunk-*.parquet"))) == 1
    resumed = run_study(study, out, workers=1)
    pd.testing.assert_frame_equal(resumed, whole)
    assert chunks(5, 2, tail_chunks=0) == [[0, 1], [2, 3], [4]]
    # the last 4 chunks' runs in quarter chunks: the workers' last chunks end close together
    plan = chunks(1000, 25)
    assert [len(c) for c in plan] == [25] * 36 + [6] * 16 + [4]
    assert [i for c in plan for i in c] == list(range(1000))
    assert chunks(5, 2) == [[0], [1], [2], [3], [4]]
    # a partial directory keeps its chunking; one that names no tail had regular chunks to the end
    meta_file = out / "partial" / "study.json"
    meta = json.loads(meta_file.read_text())
    assert (meta["chunk_size"], meta["tail_chunks"]) == (2, 4)
    assert Partial(out, study, 3).chunks() == chunks(4, 2)
    meta_file.write_text(json.dumps({k: v for k, v in meta.items() if k != "tail_chunks"}))
    assert Partial(out, study, 3).chunks() == [[0, 1], [2, 3]]


def test_cli_writes_results_summary_report_and_reruns_one_recorded(
    study_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    assert main(["study", str(study_file), "--workers", "1", "--out", str(out), "--no-progress"]) == 0
    table = pd.read_parquet(out / "results.parquet")
    csv = pd.read_csv(out / "results.csv")
    assert list(csv.columns) == list(table.columns) and len(csv) == 8
    assert {"plant.inner.cg_offset", "elevation.los_jitter_urad", "status"} <= set(table.columns)
    summary = json.loads((out / "summary.json").read_text())
    cas = summary["loops"]["cascade"]
    stats = cas["metrics"]["elevation.overshoot_pct"]
    assert set(stats) == {"n", "mean", "std", "min", "p5", "p50", "p95", "max"}
    ok = table[table.loop == "cascade"]["elevation.overshoot_pct"]
    assert stats["mean"] == pytest.approx(ok.mean()) and stats["max"] == pytest.approx(ok.max())
    assert cas["yield"]["all"] == pytest.approx((ok <= 60).mean())
    report = (out / "report.md").read_text()
    assert "Yield" in report and "Spearman" in report and "histograms.png" in report
    assert (out / "histograms.png").stat().st_size > 0 and (out / "metric_vs_parameter.png").is_file()
    assert not (out / "partial").exists()
    capsys.readouterr()

    # --only INDEX --record: the recorded run's metrics (computed from the MCAP) equal its row.
    assert main(["study", str(study_file), "--only", "3", "--record", "--out", str(out)]) == 0
    rows = [json.loads(line) for line in capsys.readouterr().out.splitlines() if line.startswith("{")]
    assert [r["loop"] for r in rows] == ["traditional", "cascade"]
    assert sorted(p.name for p in (out / "run_3").iterdir()) == ["test2_a2__cascade", "test2_a2__traditional"]
    for r in rows:
        ref = table[(table.run == 3) & (table.loop == r["loop"])].iloc[0]
        assert r["seed"] == ref["seed"]
        for col in table.columns:
            if "." in col and col.split(".")[0] in ("elevation", "azimuth"):
                want, got = ref[col], r[col]
                if want is None or (isinstance(want, float) and math.isnan(want)):
                    assert got is None, col
                else:
                    assert got == pytest.approx(want, rel=1e-9, abs=1e-12), col


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (("samples: 4", "samples: zero"), "small_mc.yaml:5: samples: expected a"),
        (
            ("plant.inner.cg_offset:", "plant.inner.cg_ofset:"),
            "small_mc.yaml:9: plant.inner.cg_ofset: unknown plant "
            "parameter 'inner.cg_ofset'; did you mean 'inner.cg_offset'",
        ),
        (
            ("{normal: {mean: 10 deg/s", "{normal: {mean: 10 m"),
            "small_mc.yaml:12: vary.base.angular_rate.j: mixed",
        ),
        (
            ("mean: 10 deg/s, std: 1 deg/s", "mean: 10 m/s^2, std: 1 m/s^2"),
            "small_mc.yaml:12: base.angular_rate.j: wrong unit",
        ),
        (
            ("uniform: {low: 0.8, high: 0.9}", "uniform: {low: 0.9, high: 0.8}"),
            "uniform: high must be above low",
        ),
        (("elevation.overshoot_pct:", "elevation.overshot_pct:"), "did you mean 'elevation.overshoot_pct'"),
        (("seed: 11", "seed: -1"), "small_mc.yaml:4: seed:"),
        (("normal: {mean: 0.76 mm", "gauss: {mean: 0.76 mm"), "unknown key 'gauss'"),
    ],
)
def test_bad_study_files_are_refused_with_file_line_field(tmp_path: Path, change, message) -> None:
    f = tmp_path / "small_mc.yaml"
    assert change[0] in STUDY
    f.write_text(STUDY.replace(change[0], change[1], 1))
    with pytest.raises(UserError) as err:
        load_study(f)
    assert message in str(err.value), str(err.value)


def test_grid_is_full_factorial(tmp_path: Path) -> None:
    f = tmp_path / "grid.yaml"
    f.write_text(
        f"version: 1\nname: g\nscenario: {REPO}/scenarios/test1_S3.yaml\nseed: 1\nset: {{duration: 0.2 s}}\n"
        "grid:\n  controller.elevation.outer.kp: [0.05, 0.09]\n"
        "  base.angular_rate.j: [5 deg/s, 10 deg/s, 15 deg/s]\n"
    )
    study = load_study(f)
    assert study.n_runs == 6
    vals = [study.run_settings(i)[2] for i in range(6)]
    assert vals[0] == {
        "controller.elevation.outer.kp": 0.05,
        "base.angular_rate.j": pytest.approx(5 * math.pi / 180),
    }
    assert vals[5]["controller.elevation.outer.kp"] == 0.09
    assert vals[5]["base.angular_rate.j"] == pytest.approx(15 * math.pi / 180)


def test_shipped_studies_validate() -> None:
    for f in sorted((REPO / "studies").glob("*.yaml")):
        if "tune" not in f.stem:  # tune files (tests/test_tune.py validates them)
            assert load_study(f).n_runs > 0


@pytest.mark.ros
@pytest.mark.slow
def test_graph_engine_gives_the_rows_of_the_compiled_engine(
    ros_domain: int, study_file: Path, tmp_path: Path
) -> None:
    from gimbal_ws.study.execute import evaluate, evaluate_graph

    study = load_study(study_file)
    graph = evaluate_graph(study, [1], tmp_path)
    core = evaluate(study, 1)
    assert [r["status"] for r in graph] == ["ok", "ok"]
    for g, c in zip(graph, core, strict=True):
        for key, value in c.items():
            if isinstance(value, str):
                assert g[key] == value, key
            elif isinstance(value, float) and math.isnan(value):
                assert math.isnan(g[key]), key
            else:
                assert g[key] == pytest.approx(value, rel=1e-9, abs=1e-12), key


def test_spearman_by_numpy_ranks_equals_scipy() -> None:
    from scipy.stats import rankdata, spearmanr

    from gimbal_ws.study.report import average_ranks, spearman

    rng = np.random.default_rng(5)
    x = rng.normal(size=300)
    y = 0.3 * x + rng.normal(size=300)
    tied = np.round(x * 2) / 2  # many ties
    assert np.array_equal(average_ranks(tied), rankdata(tied))
    for a, b in ((x, y), (tied, y), (x, np.round(y)), (tied, np.round(y))):
        assert spearman(a, b) == pytest.approx(spearmanr(a, b).statistic, rel=1e-12, abs=1e-15)
    with_nan = y.copy()
    with_nan[::7] = np.nan
    sel = np.isfinite(with_nan)
    assert spearman(x, with_nan) == pytest.approx(spearmanr(x[sel], with_nan[sel]).statistic, rel=1e-12)
    assert math.isnan(spearman(x[:2], y[:2])) and math.isnan(spearman(np.ones(5), y[:5]))
