"""Functional tests of bench at tiny sizes (no timing assertions)."""

import json

import numpy as np
import pytest
from bench import (
    GOALS,
    RMS_GOAL,
    SUBSTEP_LADDER,
    _montecarlo_timing,
    _tune_substeps,
    benchmark_loop,
    continuous_loop_rhs,
    continuous_reference,
    format_table,
    main,
    rms_error,
    run_python_control,
    run_valvelib,
    sampled_data_reference,
    time_median,
)

from valvelib.sim.position import closed_loop_nlsys


@pytest.fixture(scope="module")
def loop():
    # the benchmark loop on a short horizon: step at 20 ms, sine from 0.1 s
    return benchmark_loop(0.15, t_step=0.02, t_sine=0.1)


def test_benchmark_loop_is_a_step_then_sine_of_ten_seconds():
    loop = benchmark_loop()
    assert loop.duration == 10.0 and loop.controller.Ts == 1e-3 and loop.n_sub == 10
    assert loop.controller.friction_compensation
    assert loop.reference.kind == "step_then_sine"
    assert loop.time.size == 10001


def test_continuous_rhs_equals_the_interconnected_system(loop):
    rhs, ufun = continuous_loop_rhs(loop)
    sys_ = closed_loop_nlsys(loop.actuator, loop.controller)
    rng = np.random.default_rng(0)
    for t in (0.0, 0.0213, 0.1177):
        x = np.concatenate([[0.5, 0.3, 1e-4, 10.0], loop.controller.initial_state(0.49)])
        x = x + 1e-3 * rng.standard_normal(x.size)
        np.testing.assert_allclose(rhs(t, x), sys_._rhs(t, x, ufun(t)), rtol=1e-12, atol=1e-12)


@pytest.fixture(scope="module")
def sampled_ref(loop):
    return sampled_data_reference(loop, rtol=1e-8, atol=1e-11)


def test_engine_meets_the_accuracy_goal_against_its_reference(loop, sampled_ref):
    res = run_valvelib(loop)
    assert np.ptp(sampled_ref) > 0.3      # the step happened
    assert rms_error(res.theta, sampled_ref) < RMS_GOAL


def test_reference_is_sensitive_to_the_substeps(loop, sampled_ref):
    # a much coarser engine (1 substep per period) is measurably less accurate
    from dataclasses import replace

    coarse = run_valvelib(replace(loop, n_sub=1))
    fine = run_valvelib(loop)
    assert rms_error(coarse.theta, sampled_ref) > rms_error(fine.theta, sampled_ref)


def test_substep_search_takes_the_fewest_substeps_that_meet_the_goal(loop, sampled_ref):
    n_sub, rms, tries = _tune_substeps(loop, sampled_ref, SUBSTEP_LADDER, log=lambda s: None)
    assert n_sub == tries[-1]["n_sub"] and rms < RMS_GOAL
    assert all(t["rms"] >= RMS_GOAL for t in tries[:-1])


def test_substep_search_reports_none_when_no_setting_meets_the_goal(loop, sampled_ref):
    n_sub, rms, tries = _tune_substeps(loop, sampled_ref + 1.0, (1, 2), log=lambda s: None)
    assert n_sub is None and rms > 0.5 and len(tries) == 2


def test_python_control_converges_to_the_continuous_reference(loop):
    ref = continuous_reference(loop, rtol=1e-8, atol=1e-11)
    tight = rms_error(run_python_control(loop, "LSODA", 1e-6), ref)
    loose = rms_error(run_python_control(loop, "LSODA", 1e-1), ref)
    assert tight < RMS_GOAL
    assert tight < loose


def test_rms_error_and_shape_check():
    assert rms_error([1.0, -1.0], [0.0, 0.0]) == pytest.approx(1.0)
    with pytest.raises(ValueError, match="same shape"):
        rms_error([1.0], [1.0, 2.0])


def test_time_median_returns_the_last_result():
    med, times, out = time_median(lambda: 42, 3)
    assert out == 42 and len(times) == 3 and med >= 0


def test_bad_duration_raises():
    with pytest.raises(ValueError, match="duration"):
        benchmark_loop(0.0)


def test_command_line_writes_the_report_keys(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    out = tmp_path / "bench.json"
    rc = main(["--out", str(out), "--duration", "0.05", "--repeat", "1", "--pc-repeat", "1",
               "--mc-runs", "0", "--methods", "RK45", "--no-compile", "--workers", "1",
               "--soft-meter-rows", "0", "--explorer-updates", "2"])
    assert rc == 0
    report = json.loads(out.read_text())
    for key in ("valvelib_wall_s", "python_control_best_wall_s", "speedup_vs_python_control",
                "realtime_factor", "montecarlo_1000x10s_wall_s", "recording_vs_rerun_floor",
                "soft_meter_rows_per_s_end_to_end", "soft_meter_vs_pandas", "machine",
                "methods", "explorer_position_update_ms", "explorer_flow_update_ms"):
        assert key in report, key
    assert [r["slider"] for r in report["explorers"]["position"]["updates_ms"]] == ["phi", "phi"]
    assert report["methods"][0]["method"] == "valvelib.sim.position"
    assert report["valvelib_n_sub"] in SUBSTEP_LADDER
    assert set(report["goals"]) == set(GOALS)
    for goal in report["goals"].values():
        assert "cores" in goal["machine"] and goal["goal"].startswith(("<=", ">="))
    assert "valvelib.sim.position" in capsys.readouterr().out
    assert "python-control RK45" in format_table(report)


def test_montecarlo_timing_keeps_every_repeat_and_takes_their_median():
    lines = []
    out = _montecarlo_timing(0.5, 4, 2, lines.append, repeats=2)
    for executor in ("thread", "process"):
        runs = out["wall_runs_s"][executor]
        assert len(runs) == 2 and out["wall_s"][executor] == pytest.approx(np.mean(runs))
    assert out["executors_agree"] and len(lines) == 4
