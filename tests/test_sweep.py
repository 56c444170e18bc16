"""groundstation sweep: spec validation, reproducible expansion, identical rows on every backend,
resume after a kill, the report (issue 10 item 4).

The flights are bench/sweeps/tiny.yaml: 6 flights of a 4 s mission (about 25 s simulated each,
under a second of CPU)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from groundstation.cli import app
from groundstation.errors import InputError
from groundstation.sweep import results
from groundstation.sweep.engine import MANIFEST_FILE, SweepError, run_sweep
from groundstation.sweep.flight import STATUS_OK, STATUS_REFUSED, fly_run
from groundstation.sweep.report import build_report, markdown, write_report
from groundstation.sweep.spec import expand, load_spec, make_run

ROOT = Path(__file__).resolve().parent.parent
TINY = ROOT / "bench" / "sweeps" / "tiny.yaml"
runner = CliRunner()


def _spec(tmp_path: Path, text: str) -> Path:
    (tmp_path / "tiny-hold.yaml").write_text((ROOT / "bench" / "sweeps" / "tiny-hold.yaml").read_text())
    p = tmp_path / "spec.yaml"
    p.write_text(text)
    return p


@pytest.fixture(scope="module")
def tiny_runs() -> list[Any]:
    return expand(load_spec(TINY))


@pytest.fixture(scope="module")
def reference(tiny_runs: list[Any]) -> list[dict[str, Any]]:
    """The tiny sweep flown sequentially in this process, uninterrupted."""
    return run_sweep(tiny_runs, backend="sequential").rows


# ----------------------------------------------------------------------------------------------
# the spec


@pytest.mark.parametrize(
    ("body", "line", "words"),
    [
        ("missions: [tiny-hold.yaml]\nsampels: 3\n", 2, "unknown key"),
        ("missions: [tiny-hold.yaml]\nparameters:\n  model_error_a: {uniform: [1.2, 0.8]}\n", 3, "upper bound"),
        ("missions: [tiny-hold.yaml]\nparameters:\n  model_error_b: {uniform: [-0.1, 1.2]}\n", 3, "must be > 0"),
        (
            "missions: [tiny-hold.yaml]\nparameters:\n\n  mocap_latency_s: {normal: {mean: 0.01, std: 0.01}}\n",
            4,
            ">= 0",
        ),
        (
            "missions: [tiny-hold.yaml]\nparameters:\n  wind_speed_m_s: {uniform: [0, 1], choice: [1]}\n",
            3,
            "exactly one",
        ),
        ("missions: [tiny-hold.yaml]\npresets:\n  - adaptive\n  - pidd\n", 4, "not a preset"),
        ("missions:\n  - tiny-hold.yaml\n  - no-such-mission.yaml\n", 3, "missions[1]"),
        ("missions: [tiny-hold.yaml]\nconfigs: [bebop2-pair, no-such-pair]\n", 2, "configs[1]"),
        ("missions: [tiny-hold.yaml]\nseeds: [1, 2, 1]\n", 2, "listed twice"),
        (
            "missions: [tiny-hold.yaml]\npresets:\n  - name: soft\n    preset: pid\n    overrides: {kappa_d: [1, 2]}\n",
            5,
            "overrides",
        ),
    ],
)
def test_a_bad_spec_is_one_line_naming_the_file_and_line(tmp_path: Path, body: str, line: int, words: str) -> None:
    path = _spec(tmp_path, body)
    with pytest.raises(InputError) as info:
        expand(load_spec(path))
    text = str(info.value)
    assert text.startswith(f"{path}:{line}: "), text
    assert words in text and "\n" not in text


def test_the_command_reports_a_bad_spec_in_one_line_exit_2(tmp_path: Path) -> None:
    path = _spec(tmp_path, "missions: [tiny-hold.yaml]\nsamples: 0\n")
    r = runner.invoke(app, ["sweep", str(path), "--out", str(tmp_path / "out")])
    assert r.exit_code == 2
    assert f"{path}:2: samples" in " ".join(r.output.split())
    assert "Traceback" not in r.output and not (tmp_path / "out").exists()


def test_expansion_is_reproducible_and_each_draw_independent(tmp_path: Path, tiny_runs: list[Any]) -> None:
    again = expand(load_spec(TINY))
    assert [(r.run_id, r.parameters, r.seed) for r in again] == [(r.run_id, r.parameters, r.seed) for r in tiny_runs]
    assert len(tiny_runs) == 3 * 2 and len({r.run_id for r in tiny_runs}) == 6
    # every preset flies the same draws and seeds (paired comparison)
    by_sample = {(r.sample, r.preset): (r.parameters, r.seed) for r in tiny_runs}
    assert all(by_sample[(k, "adaptive")] == by_sample[(k, "pid")] for k in range(3))
    draws = [r.parameters["model_error_a1"] for r in tiny_runs if r.preset == "adaptive"]
    assert len(set(draws)) == 3 and all(0.8 <= d <= 1.2 for d in draws)
    assert all(0.0 <= r.parameters["mocap_latency_s"] <= 0.03 for r in tiny_runs)
    # more samples and one more parameter: the earlier draws stay what they were
    text = TINY.read_text().replace("samples: 3", "samples: 5") + "  gust_std_m_s: {uniform: [0, 0.3]}\n"
    more = expand(load_spec(_spec(tmp_path, text)))
    for old in tiny_runs:
        new = next(r for r in more if r.sample == old.sample and r.preset == old.preset)
        assert {k: new.parameters[k] for k in old.parameters} == old.parameters and new.seed == old.seed
    # another study seed draws other values
    other = expand(load_spec(_spec(tmp_path, TINY.read_text().replace("seed: 1", "seed: 2"))))
    assert [r.parameters for r in other] != [r.parameters for r in tiny_runs]


# ----------------------------------------------------------------------------------------------
# backends


def test_pool_and_sequential_give_identical_rows(tiny_runs: list[Any], reference: list[dict[str, Any]]) -> None:
    assert [r["status"] for r in reference] == [STATUS_OK] * 6
    pool = run_sweep(tiny_runs, backend="pool", workers=2)
    assert results.comparable(pool.rows) == results.comparable(reference)
    assert all(r["payload_rms_m"] > 0 for r in reference)


def test_ray_gives_the_rows_of_the_pool(tiny_runs: list[Any], reference: list[dict[str, Any]]) -> None:
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        out = run_sweep(tiny_runs[:4], backend="ray", workers=2)
    finally:
        ray.shutdown()
    assert out.backend == "ray"
    assert results.comparable(out.rows) == results.comparable(reference[:4])


def test_a_refused_flight_is_a_row_with_its_error_not_a_dead_sweep(tmp_path: Path) -> None:
    mission = str(ROOT / "bench" / "sweeps" / "tiny-hold.yaml")
    soft = {"pid": {"kp": [0.05, 0.05, 3.0]}}
    runs = [
        make_run(0, mission=mission, preset="pid", parameters={"cable_length_m": 0.8}),
        make_run(1, mission="no/such/mission.yaml"),
        make_run(2, mission=mission, preset="pid-soft", controller="pid", overrides=soft),
    ]
    assert fly_run(runs[1])["status"] == STATUS_REFUSED
    out = run_sweep(runs, backend="pool", workers=2, out_dir=tmp_path / "out")
    assert [r["status"] for r in out.rows] == [STATUS_OK, STATUS_REFUSED, STATUS_OK]
    assert out.rows[2]["controller"] == "pid" and json.loads(out.rows[2]["overrides"]) == soft
    assert out.rows[2]["payload_rms_m"] != out.rows[0]["payload_rms_m"]
    assert "no/such/mission.yaml" in out.rows[1]["error"] and out.rows[1]["payload_rms_m"] is None
    _header, rows = results.read_rows(tmp_path / "out" / results.RESULTS_FILE)
    assert rows == out.rows
    rep = build_report(out.rows)
    assert rep["presets"]["adaptive"]["refused"] == 1 and rep["presets"]["adaptive"]["success_rate"] == 0.0


def _dies_on_run_1(run: Any) -> dict[str, Any]:
    """A worker that dies (as if killed) on run 1 and reports the others (no flight)."""
    if run.index == 1:
        os._exit(3)
    return {"index": run.index, "run_id": run.run_id, "status": STATUS_OK}


def test_a_worker_that_dies_costs_its_run_only() -> None:
    from groundstation.sweep.engine import _pool

    runs = [make_run(i, mission="paper/task1", seed=i) for i in range(4)]
    rows = {r["index"]: r for r in _pool(runs, 2, _dies_on_run_1)}
    assert sorted(rows) == [0, 1, 2, 3]
    assert rows[1]["status"] == "died" and "died" in rows[1]["error"]
    assert all(rows[i]["status"] == STATUS_OK for i in (0, 2, 3))


def test_parquet_holds_the_rows_of_the_csv(tmp_path: Path, tiny_runs: list[Any]) -> None:
    pq = pytest.importorskip("pyarrow.parquet")
    out = run_sweep(tiny_runs[:1], backend="sequential", out_dir=tmp_path, parquet=True)
    assert pq.read_table(tmp_path / results.PARQUET_FILE).to_pylist() == out.rows


# ----------------------------------------------------------------------------------------------
# resume


def test_resume_after_a_kill_flies_only_the_missing_runs(
    tmp_path: Path, tiny_runs: list[Any], reference: list[dict[str, Any]]
) -> None:
    out = tmp_path / "out"
    csv_path = out / results.RESULTS_FILE
    proc = subprocess.Popen(
        [sys.executable, "-m", "groundstation.cli", "sweep", str(TINY), "--workers", "2", "--out", str(out), "-q"],
        cwd=tmp_path,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        deadline = time.monotonic() + 120.0
        while time.monotonic() < deadline and proc.poll() is None:
            if csv_path.exists() and len(results.read_rows(csv_path)[1]) >= 2:
                break
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    _, before = results.read_rows(csv_path)
    assert 2 <= len(before) < len(tiny_runs), "the sweep was killed after some rows and before the end"
    with csv_path.open("a") as f:  # a kill in the middle of a line
        f.write("3,deadbeef0000,tiny-hold")
    # without --resume the directory is refused, not overwritten
    with pytest.raises(SweepError, match="--resume"):
        run_sweep(tiny_runs, backend="sequential", out_dir=out)
    resumed = run_sweep(tiny_runs, backend="pool", workers=2, out_dir=out, resume=True)
    done_before = {r["run_id"] for r in before}
    assert set(resumed.flown) == {r.run_id for r in tiny_runs} - done_before
    assert resumed.skipped == len(done_before)
    _, final = results.read_rows(csv_path)
    assert results.comparable(final) == results.comparable(reference)
    assert [r["index"] for r in final] == list(range(len(tiny_runs)))
    # a finished sweep resumed flies nothing
    assert run_sweep(tiny_runs, backend="sequential", out_dir=out, resume=True).flown == []
    # another spec does not resume into it
    with pytest.raises(SweepError, match="another spec"):
        run_sweep(tiny_runs[:2], backend="sequential", out_dir=out, resume=True)
    # nor does a sweep whose results another version wrote (a column it did not have)
    manifest_path = out / MANIFEST_FILE
    manifest = json.loads(manifest_path.read_text(encoding="utf-8"))
    manifest["columns"].remove("tilt_at_limit")
    manifest_path.write_text(json.dumps(manifest), encoding="utf-8")
    with pytest.raises(SweepError, match=r"without tilt_at_limit\): made by another version of groundstation"):
        run_sweep(tiny_runs, backend="sequential", out_dir=out, resume=True)


# ----------------------------------------------------------------------------------------------
# report


def test_report_has_presets_side_by_side_worst_combinations_and_figure(
    tmp_path: Path, reference: list[dict[str, Any]]
) -> None:
    rep = write_report(reference, tmp_path, name="tiny")
    assert list(rep["presets"]) == ["adaptive", "pid"]
    for p, s in rep["presets"].items():
        rms = [r["payload_rms_m"] for r in reference if r["preset"] == p]
        assert s["flights"] == 3 and s["success_rate"] == 1.0
        assert s["payload_rms_m"]["max"] == max(rms)
        assert min(rms) <= s["payload_rms_m"]["p50"] <= s["payload_rms_m"]["p95"] <= max(rms)
        assert rep["worst"][p][0]["payload_rms_m"] == max(rms)
    assert "model_error_a1" in rep["varied"] and "mocap_latency_s" in rep["varied"]
    md = (tmp_path / "report.md").read_text()
    assert "| success rate | 100.0 % | 100.0 % |" in md and "Worst flights" in md
    assert json.loads((tmp_path / "report.json").read_text())["flights"] == 6
    assert (tmp_path / "histogram.png").stat().st_size > 1000
    assert markdown(rep) == md


def test_report_names_the_parameter_and_combination_that_make_errors_worst(reference: list[dict[str, Any]]) -> None:
    """Made-up rows: strong wind quadruples the error; strong wind with a high latency crashes."""
    rows = []
    for i in range(16):
        windy, late = i % 2 == 1, (i // 2) % 2 == 1
        row = dict(reference[0], index=i, run_id=f"r{i}", preset="adaptive", sample=i)
        row |= {"wind_speed_m_s": 1.0 if windy else 0.1, "mocap_latency_s": 0.03 if late else 0.01}
        row |= {"model_error_a1": 0.8 + 0.025 * i, "payload_rms_m": (0.04 if windy else 0.01) * (1 + 0.01 * i)}
        if windy and late:
            row |= {"status": "crashed", "crashed": True, "crash_reason": "left_room", "payload_rms_m": None}
        rows.append(row)
    rep = build_report(rows)
    top = rep["effects"]["adaptive"][0]
    assert top["parameter"] == "wind_speed_m_s" and top["when"].startswith("wind_speed_m_s >")
    assert top["with"]["failed"] == 4 and top["without"]["failed"] == 0
    assert 3.5 < top["ratio"] < 4.5
    worst = rep["combinations"]["adaptive"][0]
    assert "wind_speed_m_s >" in worst["when"] and "mocap_latency_s >" in worst["when"]
    assert worst["quadrant"] == {"n": 4, "failed": 4, "gmean_rms_m": None}
    assert rep["worst"]["adaptive"][0]["status"] == "crashed"
    assert rep["presets"]["adaptive"]["success_rate"] == 12 / 16
    assert "wind_speed_m_s >" in markdown(rep)


def test_report_command_re_reports_a_result_directory(tmp_path: Path, reference: list[dict[str, Any]]) -> None:
    cols = results.columns_for(expand(load_spec(TINY)))
    out = tmp_path / "done"
    out.mkdir()
    results.write_sorted(out / results.RESULTS_FILE, cols, reference)
    r = runner.invoke(app, ["sweep", "--report", str(out)])
    assert r.exit_code == 0, r.output
    assert "| payload RMS p95 [m] |" in r.output and (out / "report.md").is_file()
    r = runner.invoke(app, ["sweep", "--report", str(tmp_path / "nothing")])
    assert r.exit_code == 2 and "no results.csv" in r.output


def test_each_parameter_lands_where_the_project_keeps_it() -> None:
    """Model error, added mass, truth, wind and the measurement reach the resolved flight setup."""
    from groundstation.sweep.flight import build_setup

    params = {
        "model_error_a1": 1.1,
        "model_error_b3": 0.9,
        "payload_mass_kg": 0.05,
        "payload_offset_m": 0.2,
        "cable_length_m": 0.85,
        "wind_speed_m_s": 0.5,
        "wind_direction_deg": 90.0,
        "gust_std_m_s": 0.1,
        "command_latency_s": 0.05,
        "mocap_latency_s": 0.02,
        "mocap_pos_noise_m": 0.001,
    }
    base = build_setup(make_run(0, mission="paper/task2"))
    setup = build_setup(make_run(0, mission="paper/task2", parameters=params))
    assert setup.scenario.model_error.a_scale == (1.1, 0.8, 0.8)  # the mission's 0.8 where not drawn
    assert setup.scenario.model_error.b_scale == (0.8, 0.8, 0.9)
    a0 = base.pair.vehicles[0].model.identified_a[0] / 0.8
    assert setup.vehicle_models[0].identified_a[0] == pytest.approx(a0 * 1.1)
    masses = [(m.offset_m, m.mass_kg) for m in setup.scenario.extra_masses]
    assert masses == [(0.0, 0.18), (0.2, 0.05)]  # task 2's 180 g stays, the drawn mass is added
    assert setup.truth.world.cables.length_m == 0.85 and setup.geometry.cable_length_m == 0.8
    wind = setup.scenario.wind
    assert wind.velocity_m_s[0] == pytest.approx(0.0, abs=1e-12) and wind.velocity_m_s[1] == pytest.approx(0.5)
    assert wind.gust_std_m_s == 0.1
    assert setup.truth.command_latency_s == 0.05
    assert (setup.truth.mocap.latency_s, setup.truth.mocap.pos_noise_m) == (0.02, 0.001)
    assert base.truth.command_latency_s != 0.05 and base.scenario.wind is None
