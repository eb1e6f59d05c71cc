"""Tests of valvelib.sim.flow: the flow-loop engine, its instruments and the verification."""

import dataclasses
import math

import numpy as np
import pytest

from valvelib.models.logistic import PAPER_CV
from valvelib.models.travel import THETA_FULL_OPEN
from valvelib.rigs.pipe_loop import PipeLoop
from valvelib.sim.commissioning import (
    commission_valve,
    default_position_controller,
    setup_flow_loop,
)
from valvelib.sim.faults import MeterFault
from valvelib.sim.flow import FLOW_LOG, INVALID_FOR_EQ4, prepare_flow_run, simulate_flow


@pytest.fixture(scope="module")
def loop():
    return PipeLoop()


@pytest.fixture(scope="module")
def setup(loop):
    return setup_flow_loop(loop, PAPER_CV, seed=2)


@pytest.fixture(scope="module")
def valve():
    """The valve commissioned with seed 1 (cached): its Eq. 2 fit and its position loop."""
    return commission_valve(1)


@pytest.fixture(scope="module")
def step_run(loop, valve):
    # the commissioned chain, models built only from measurements: the fitted Ĉv (not the
    # rig's curve), the SMC on the commissioned model (not the plant), the flow controller
    # commissioned by the survey
    pos = default_position_controller(valve.actuator)
    fc, inst = setup_flow_loop(loop, valve.cv_model, seed=1, position_controller=pos)
    fs = loop.full_scale_flow()
    sp = (np.array([0.0, 1.0, 1.0]), np.array([0.3, 0.3, 0.6]) * fs)
    return simulate_flow(loop, fc, sp, 6.0, seed=1, instruments=inst, position_controller=pos)


def test_controller_reaches_setpoint_within_tolerance_and_settling_time(step_run, loop):
    # Ĉv is off the true curve by ~1 %, so the true flow overshoots the set point by up to
    # 2.1 % of full scale 3 s after the step (seeds 0-2: 2.1-2.2 %) and settles into the
    # 2 % band in 3.1 s
    fs = loop.full_scale_flow()
    t, q = step_run.time, step_run["flow/true"]
    late = t >= 1.0 + 3.0
    assert np.max(np.abs(q[late] - 0.6 * fs)) < 0.025 * fs
    steps = step_run.control_metrics()["steps"]
    assert steps[-1]["settling_time"] < 3.5


def test_prediction_within_3_percent_where_dp_is_large(step_run):
    # 1 s averages (ten flow-meter readings): every block valid but the step's (the valve
    # opens hard and Δp dips below 10 % of the span for a moment), 0.9 % at most
    stats = step_run.error_statistics()
    assert stats["n_valid"] >= 3
    assert stats["max_abs_error_pct_of_reading"] < 1.5
    # single readings carry the reference meter's own noise: 1.3 % at most
    single = step_run.error_statistics(average=0.1)
    assert single["n_valid"] > 50
    assert single["max_abs_error_pct_of_reading"] < 3.0
    assert single["n_valid"] >= 10 * stats["n_valid"]


def test_statistics_select_samples_by_the_controllers_flags_only(step_run):
    import copy

    base = step_run.error_statistics()
    assert "rig_choked" not in INVALID_FOR_EQ4
    # the rig's truth raising its choke flag everywhere changes nothing ...
    res = copy.copy(step_run)
    res.flags = {**step_run.flags, "rig_choked": np.ones_like(step_run.flags["rig_choked"])}
    np.testing.assert_equal(res.error_statistics(), base)
    # ... the controller's own choke flag invalidates every block
    res.flags = {**step_run.flags, "choked": np.ones_like(step_run.flags["choked"])}
    assert res.error_statistics()["n_valid"] == 0


def test_first_opening_is_the_controllers_estimate_not_the_rigs_steady_state(loop, valve):
    from scipy.optimize import brentq

    pos = default_position_controller(valve.actuator)
    fc, inst = setup_flow_loop(loop, valve.cv_model, seed=1, position_controller=pos)
    q0 = 0.3 * loop.full_scale_flow()
    run = prepare_flow_run(loop, fc, q0, 1.0, seed=1, instruments=inst, position_controller=pos)
    expected = THETA_FULL_OPEN * fc.opening_estimate(q0) / 100.0
    assert run.theta0 == pytest.approx(expected, rel=1e-12)
    assert run.x0[0] == run.theta0
    x_true = brentq(lambda x: loop.steady_state(x).q - q0, 0.0, 100.0, xtol=1e-10)
    assert abs(run.theta0 / THETA_FULL_OPEN * 100.0 - x_true) > 1e-3


def test_no_nan_in_command_and_flags_quiet(step_run):
    assert np.all(np.isfinite(step_run["position/theta_ref"]))
    assert step_run.fault_flags() == []


def test_runs_are_deterministic(loop, setup):
    fc, inst = setup
    a = simulate_flow(loop, fc, 0.01, 1.0, seed=4, instruments=inst)
    b = simulate_flow(loop, fc, 0.01, 1.0, seed=4, instruments=inst)
    for k in a.signals:
        np.testing.assert_array_equal(a[k], b[k])


def test_array_entry_point_matches_simulate_flow(loop, setup):
    fc, inst = setup
    res = simulate_flow(loop, fc, 0.012, 1.0, seed=3, instruments=inst)
    run = prepare_flow_run(loop, fc, 0.012, 1.0, seed=3, instruments=inst)
    rng = [np.random.default_rng(s) for s in np.random.SeedSequence(3).spawn(3)][2]
    log, xlog, mlog, fmlog, rows = run.run(rng)
    assert rows == run.n_log
    assert log.dtype == FLOW_LOG.dtype
    np.testing.assert_array_equal(log["q"], res["flow/true"])
    np.testing.assert_array_equal(xlog[:, 0], res["position/theta"])
    np.testing.assert_array_equal(mlog["s"], res["control/s"])
    np.testing.assert_array_equal(fmlog["qhat"], res["flow/estimate"])


def test_every_log_field_is_written(loop, setup):
    fc, inst = setup
    run = prepare_flow_run(loop, fc, 0.012, 0.5, seed=3, instruments=inst)
    n = run.n_log
    logs = (FLOW_LOG.empty(n), np.full((n, run.x0.size), np.nan), run.memory_block.empty(n),
            run.flow_memory_block.empty(n))
    log, xlog, mlog, fmlog, rows = run.run(np.random.default_rng(0), out=logs)
    assert rows == n and np.all(np.isfinite(xlog))
    for name in FLOW_LOG.names:
        assert np.all(np.isfinite(log[name])), name
    for name in run.memory_block.names:
        assert np.all(np.isfinite(mlog[name][1:])), name
    for name in run.flow_memory_block.names:
        assert np.all(np.isfinite(fmlog[name])), name


def test_fault_schedule_raises_flag_without_nan(loop, setup):
    fc, inst = setup
    res = simulate_flow(loop, fc, 0.012, 3.0, seed=1, instruments=inst,
                        faults=[MeterFault("nan", "p1", 1.0, 2.0)])
    assert res.flags["pressure_nan"].any()
    assert np.all(np.isfinite(res["position/theta_ref"]))


@pytest.mark.parametrize("kwargs, match", [
    ({"setpoint": -0.01}, "setpoint"),
    ({"setpoint": math.nan}, "setpoint"),
    ({"duration": 0.0}, "duration"),
    ({"speed": 2.0}, "speed"),
    ({"supply": 1e3}, "supply must start at 0"),
    ({"supply": ((0.0, 1.0), (0.0, 3e5))}, "supply must stay"),
])
def test_bad_configuration_raises_before_run(loop, setup, kwargs, match):
    fc, inst = setup
    args = {"setpoint": 0.01, "duration": 1.0} | kwargs
    with pytest.raises(ValueError, match=match):
        simulate_flow(loop, fc, args.pop("setpoint"), args.pop("duration"), instruments=inst,
                      **args)


def test_sample_time_must_be_multiple_of_position_period(loop):
    fc, inst = setup_flow_loop(loop, PAPER_CV, seed=0, sample_time=0.0105)
    with pytest.raises(ValueError, match="sample_time"):
        simulate_flow(loop, fc, 0.01, 1.0, instruments=inst)


def test_a_slower_controller_and_log_run_on_their_own_periods(loop):
    # a 5 ms flow controller logged every 3 ms: rows at 0, 3, 6 ... ms, and the disk-angle
    # reference changes only at the controller's samples (0, 5, 10 ... ms)
    fc, inst = setup_flow_loop(loop, PAPER_CV, seed=0, sample_time=0.005)
    fs = loop.full_scale_flow()
    res = simulate_flow(loop, fc, (np.array([0.0, 0.2]), np.array([0.3, 0.6]) * fs), 0.6,
                        instruments=inst, n_sub=1, log_interval=0.001)
    sparse = simulate_flow(loop, fc, (np.array([0.0, 0.2]), np.array([0.3, 0.6]) * fs), 0.6,
                           instruments=inst, n_sub=1, log_interval=0.003)
    k = np.round(res.time / 0.001).astype(int)
    moved = np.flatnonzero(np.diff(res["position/theta_ref"]) != 0.0) + 1
    assert moved.size > 10 and np.all(k[moved] % 5 == 0)
    np.testing.assert_allclose(sparse.time, np.arange(sparse.time.size) * 0.003, atol=1e-12)
    np.testing.assert_array_equal(sparse["position/theta_ref"], res["position/theta_ref"][::3])


# -- the flow meter reaches only a controller that declares it ------------------------------
def _flow_meter_variants(inst):
    fm = inst.flow
    return {
        "miscalibrated": dataclasses.replace(inst, flow=dataclasses.replace(
            fm, gain_error=fm.gain_error + 0.05, offset_error=1e-3, noise_std=10 * fm.noise_std)),
    }


@pytest.mark.parametrize("faults", [(), (MeterFault("nan", "flow", 0.5, 1.5),),
                                    (MeterFault("freeze", "flow", 0.2),),
                                    (MeterFault("drift", "flow", 0.0, rate=1e-3),)])
def test_perturbing_the_flow_meter_leaves_a_sensorless_run_bit_for_bit(loop, setup, faults):
    fc, inst = setup
    sp = (np.array([0.0, 1.0, 1.0]), np.array([0.012, 0.012, 0.016]))
    base = simulate_flow(loop, fc, sp, 2.0, seed=5, instruments=inst)
    other = simulate_flow(loop, fc, sp, 2.0, seed=5, faults=faults,
                          instruments=_flow_meter_variants(inst)["miscalibrated"])
    assert not np.array_equal(base["flow/measured"], other["flow/measured"], equal_nan=True)
    assert set(base.signals) == set(other.signals)
    for path in base.signals:
        if path != "flow/measured":
            np.testing.assert_array_equal(base[path], other[path], err_msg=path)
    for name, arr in base.flags.items():
        np.testing.assert_array_equal(arr, other.flags[name], err_msg=name)


def test_a_flow_meter_fault_strikes_the_flow_meter_only(loop, setup):
    fc, inst = setup
    res = simulate_flow(loop, fc, 0.012, 2.0, seed=5, instruments=inst,
                        faults=[MeterFault("nan", "flow", 0.5, 1.0)])
    t, qm = res.time, res["flow/measured"]
    assert np.all(np.isnan(qm[(t >= 0.6) & (t < 1.0)]))
    assert np.all(np.isfinite(qm[t >= 1.1])) and np.all(np.isfinite(res["pressure/p1"]))
    assert res.fault_flags() == []


def test_commission_flow_controller_is_what_setup_flow_loop_commissions(loop, setup):
    from valvelib.sim.commissioning import (
        SURVEY_OPENINGS,
        commission_flow_controller,
        position_disk,
        seed_streams,
    )

    fc, inst = setup
    positions = position_disk(loop, SURVEY_OPENINGS, seed=2)
    again = commission_flow_controller(loop, PAPER_CV, loop.calibrate_instruments(
        seed_streams(2)[0]), positions, 2)
    assert again == fc and inst == loop.calibrate_instruments(seed_streams(2)[0])


def test_commission_flow_controller_needs_calibrated_meters(loop):
    from valvelib.sim.commissioning import commission_flow_controller

    with pytest.raises(TypeError, match="instruments"):
        commission_flow_controller(loop, PAPER_CV, None, ([20.0, 60.0], [20.0, 60.0]))


@pytest.mark.parametrize("table, t, expected", [
    (((0.0, 4.0, 4.0, 8.0), (1.0, 1.0, 3.0, 3.0)), [3.999, 4.0, 7.0], [1.0, 3.0, 3.0]),
    (((2.0, 4.0), (0.0, 2.0)), [0.0, 3.0, 9.0], [0.0, 1.0, 2.0]),
    (((1.0,), (5.0,)), [0.0, 2.0], [5.0, 5.0]),
])
def test_a_table_is_piecewise_linear_and_a_repeated_time_steps(table, t, expected):
    from valvelib.sim.flow import _per_period

    np.testing.assert_allclose(_per_period(table, np.asarray(t), "setpoint"), expected,
                               rtol=0, atol=1e-12)


def test_a_supply_pressure_step_drives_the_column(loop):
    # the valve held in manual at 40 %: +30 kPa at the pump suction. At once the column's
    # inertia shares the step, both taps rise by its downstream share L_d/(L_u + L_d) and
    # the valve's Δp does not jump; then the column accelerates to a larger flow
    from valvelib.controllers.metered import ManualOpening

    manual = ManualOpening(40.0, 0.0, step_time=0.0)
    res = simulate_flow(loop, manual, 0.0, 4.0, supply=((0.0, 1.0, 1.0, 4.0),
                                                         (0.0, 0.0, 3e4, 3e4)))
    t, p1, p2, q = (res.time, res["pressure/p1_true"], res["pressure/p2_true"],
                    res["flow/true"])
    i = np.searchsorted(t, 1.0)
    share = loop.downstream_length / (loop.upstream_length + loop.downstream_length)
    assert p1[i + 1] - p1[i - 1] == pytest.approx(3e4 * share, rel=0.05)
    assert p2[i + 1] - p2[i - 1] == pytest.approx(3e4 * share, rel=0.05)
    assert np.all(res["supply/pressure"][t >= 1.0] == 3e4)
    assert q[i - 1] == pytest.approx(q[0], rel=1e-3)
    assert q[-1] > q[i - 1] * 1.02
