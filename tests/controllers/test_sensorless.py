"""Tests of valvelib.controllers.sensorless: the sensorless flow controller and its fault flags."""

import dataclasses
import inspect
import math

import numpy as np
import pytest

from valvelib.controllers.flow import Commissioning
from valvelib.controllers.sensorless import (
    FLOW_CONTROLLER_PARAMETERS,
    SensorlessFlowController,
    _model_at,
)
from valvelib.core.tables import table_inverse, table_value
from valvelib.models.cv import N_CV, eq4_flow
from valvelib.models.logistic import PAPER_CV, LogisticCv
from valvelib.models.tabulated import TabulatedCv
from valvelib.models.travel import THETA_FULL_OPEN


@pytest.fixture(scope="module")
def fc():
    """Controller with the system-curve model, drift detection off."""
    return SensorlessFlowController(PAPER_CV, system_slope=2.8e8)


def _run(fc, n, setpoint, p1, p2, theta, mem=None, noise=100.0):
    """n updates; live meters get 100 Pa of noise (a constant reading counts as frozen)."""
    rng = np.random.default_rng(7)
    mem = fc.initial_memory(theta) if mem is None else mem
    out = []
    for i in range(n):
        a = p1[i] if np.ndim(p1) else p1
        b = p2[i] if np.ndim(p2) else p2
        a = a + noise * rng.standard_normal() if a > 0 else a
        b = b + noise * rng.standard_normal() if b > 0 else b
        out.append(fc.step(setpoint, a, b, theta, mem))
    return np.array(out), mem


def test_signature_has_no_flow_meter_input():
    params = inspect.signature(SensorlessFlowController.step).parameters
    assert list(params) == ["self", "setpoint", "p1", "p2", "theta", "memory"]
    assert SensorlessFlowController.input_names() == ("setpoint", "p1", "p2", "theta")
    assert "q_meter" not in SensorlessFlowController.instruments
    fields = [f.name for f in dataclasses.fields(SensorlessFlowController)]
    assert not any("meter" in f or f.startswith("q_") or "measured_flow" in f for f in fields)


@pytest.mark.parametrize("x", [0.5, 10.0, 37.5, 68.75, 99.0])
def test_kernel_table_matches_eq2_and_its_inverse(x):
    tab = SensorlessFlowController(PAPER_CV).cv_table()
    cv = PAPER_CV.cv(x)
    assert table_value(tab, x) == pytest.approx(cv, rel=1e-7)
    assert table_inverse(tab, cv) == pytest.approx(PAPER_CV.opening(cv), abs=1e-6)


def test_one_search_gives_the_fitted_cv_fl_and_sigma_of_the_opening(fc):
    # Ĉv exactly as table_value, F_L and σ linear between the nodes with the ends held
    tab = fc.cv_table()
    nodes = tab[0]
    xs = np.concatenate([nodes, np.nextafter(nodes, -np.inf), np.nextafter(nodes, np.inf),
                         np.linspace(-5.0, 105.0, 2201)])
    for x in xs:
        cv, fl, sigma = _model_at(tab, float(x))
        assert cv == table_value(tab, float(x))
        assert fl == pytest.approx(np.interp(x, nodes, tab[4]), rel=1e-14, abs=1e-15)
        assert sigma == pytest.approx(np.interp(x, nodes, tab[3]), rel=1e-14, abs=1e-15)
    assert all(math.isnan(v) for v in _model_at(tab, math.nan))


def test_params_record_holds_every_field(fc):
    rec = fc.params()[0]
    assert set(rec.dtype.names) == set(FLOW_CONTROLLER_PARAMETERS.names)
    assert rec["ts"] == fc.sample_time and rec["b_sys"] == fc.system_slope
    assert rec["sg"] == fc.specific_gravity and rec["fl"] == fc.fl
    assert rec["dp_alpha"] == pytest.approx(math.exp(-fc.sample_time / fc.dp_filter_time))
    assert rec["rate"] == pytest.approx(fc.max_opening_rate * fc.sample_time)


def test_any_characteristic_works_as_the_model():
    x = np.linspace(0.0, 100.0, 11)
    table = TabulatedCv(x, PAPER_CV.cv(x))
    fc = SensorlessFlowController(table)
    _, mem = _run(fc, 1, 0.012, 380e3, 300e3, 0.5, noise=0.0)
    cv_req = 0.012 * math.sqrt(fc.specific_gravity / 80e3) / N_CV
    assert mem[0]["x_target"] == pytest.approx(table.opening(cv_req), rel=1e-9)


def test_steady_state_command_is_eq1_inverse():
    # plain Eq. 1 on the measured Δp: required Cv = Q·√(G/Δp)/N, opening from Eq. 2 inverse
    fc = SensorlessFlowController(PAPER_CV)
    q, dp = 0.012, 80e3
    theta_m = THETA_FULL_OPEN * PAPER_CV.opening(PAPER_CV.cv(1.0) + 1) / 100
    _, mem = _run(fc, 1, q, 300e3 + dp, 300e3, theta_m, noise=0.0)
    cv_req = q * math.sqrt(fc.specific_gravity / dp) / N_CV
    assert mem[0]["x_target"] == pytest.approx(PAPER_CV.opening(cv_req), rel=1e-6)


def test_nan_reading_holds_last_opening(fc):
    th, mem = _run(fc, 5, 0.012, 380e3, 300e3, 0.4)
    held = th[-1]
    th2, mem = _run(fc, 5, 0.02, math.nan, 300e3, 0.4, mem)
    assert np.all(np.isfinite(th2)) and np.all(th2 == held)
    assert {"pressure_nan", "holding"} <= set(fc.flags(mem))


def test_frozen_reading_is_flagged(fc):
    rng = np.random.default_rng(0)
    n = int(fc.frozen_time / fc.sample_time) + 3
    p1 = 380e3 + rng.normal(0, 100, n)
    _, mem = _run(fc, n, 0.012, p1, 300e3, 0.4, noise=0.0)
    assert "pressure_frozen" in fc.flags(mem)


def test_dropout_reading_is_flagged(fc):
    th, mem = _run(fc, 3, 0.012, 380e3, 0.0, 0.4)
    assert "pressure_dropout" in fc.flags(mem)
    assert np.all(np.isfinite(th))


@pytest.mark.parametrize("dp, flag", [(300.0, "dp_low"), (-5e3, "reverse_flow")])
def test_small_or_negative_dp_is_flagged_without_division(fc, dp, flag):
    th, mem = _run(fc, 3, 0.012, 300e3 + dp, 300e3, 0.4)
    assert flag in fc.flags(mem)
    assert np.all(np.isfinite(th))
    assert th[-1] == pytest.approx(0.4)   # held at the starting opening


def test_unreachable_setpoint_saturates_fully_open(fc):
    th, mem = _run(fc, int(2.0 / fc.sample_time), 0.2, 305e3, 300e3, 0.4)
    assert "setpoint_unreachable" in fc.flags(mem)
    assert th[-1] == pytest.approx(THETA_FULL_OPEN)


def test_choked_conditions_are_flagged(fc):
    # p1 = 200 kPa gauge, Δp = 180 kPa > FL²·(p1 + p_atm − FF·pv) ≈ 115 kPa
    th, mem = _run(fc, 3, 0.002, 200e3, 20e3, 0.1)
    assert "choked" in fc.flags(mem)
    assert np.all(np.isfinite(th))


def test_invalid_setpoint_is_held(fc):
    th, mem = _run(fc, 3, math.nan, 380e3, 300e3, 0.4)
    assert "setpoint_invalid" in fc.flags(mem)
    assert np.all(np.isfinite(th))


def test_drift_latches_when_system_curve_residual_persists():
    fc = SensorlessFlowController(PAPER_CV, p_back=250e3, k_down=1.3e8, system_slope=2.8e8)
    n = int((fc.steady_time + fc.drift_time) / fc.sample_time) + 10
    # p2 far above p_back + k_down·Q̂² while everything else is steady
    _, mem = _run(fc, n, 0.012, 420e3, 340e3, 0.4)
    assert "pressure_drift" in fc.flags(mem)


@pytest.mark.parametrize("kwargs, name", [
    ({"sample_time": 0.0}, "sample_time"),
    ({"sample_time": -1e-3}, "sample_time"),
    ({"dp_min": 0.0}, "dp_min"),
    ({"frozen_time": 0.0}, "frozen_time"),
    ({"max_opening_rate": 0.0}, "max_opening_rate"),
    ({"span": (1.0, 0.0)}, "span"),
    ({"identification_fit": 1.5}, "identification_fit"),
    ({"prior_closed_loop_time": 0.0}, "prior_closed_loop_time"),
])
def test_bad_configuration_raises(kwargs, name):
    with pytest.raises(ValueError, match=name):
        SensorlessFlowController(PAPER_CV, **kwargs)


def test_characteristic_must_have_cv_and_opening():
    with pytest.raises(TypeError, match="cv_model"):
        SensorlessFlowController(lambda x: x)


def test_characteristic_without_inverse_is_rejected():
    flat = object.__new__(LogisticCv)          # bypasses LogisticCv's own checks
    for k, v in {"a": 10.0, "b": 1e-300, "x0": 50.0, "p": 2.0}.items():
        object.__setattr__(flat, k, v)
    with pytest.raises(ValueError, match="invertible"):
        SensorlessFlowController(flat)


# -- the first opening ----------------------------------------------------------------
def test_opening_estimate_inverts_the_controllers_own_models():
    fc = SensorlessFlowController(PAPER_CV, system_slope=2.8e8, head=1.8e5)
    q = 0.012
    x = fc.opening_estimate(q)
    dp = fc.head - fc.system_slope * q * q
    assert PAPER_CV.cv(x) == pytest.approx(q * math.sqrt(fc.specific_gravity / dp) / N_CV,
                                           rel=1e-6)
    # without a commissioned head, or out of reach: fully open
    assert SensorlessFlowController(PAPER_CV).opening_estimate(q) == 100.0
    assert fc.opening_estimate(1.0) == 100.0
    assert fc.opening_estimate(0.0) == pytest.approx(0.0, abs=1e-6)
    with pytest.raises(ValueError, match="setpoint"):
        fc.opening_estimate(-0.01)


# -- the column's law on a column of water -------------------------------------------------
M_COLUMN, A_LOOP, B_LOOP = 1.3e7, 1.8e5, 2.8e8      # inertance, head, system slope [SI]


def _column_run(fc, q0, setpoint, duration, seed=0):
    """The controller from Python on a column M·dQ/dt = A − B·Q² − Δp_v, the valve its own
    characteristic (a disk that follows its reference with a 20 ms lag); returns
    (t, Q, the memory)."""
    rng = np.random.default_rng(seed)
    sg, cv = fc.specific_gravity, fc.cv_model
    x = cv.opening(q0 * math.sqrt(sg / (A_LOOP - B_LOOP * q0**2)) / N_CV)
    mem = fc.initial_memory(THETA_FULL_OPEN * x / 100.0)
    q, t_out, q_out = q0, [], []
    h, n_sub = 1e-3, int(round(fc.sample_time / 1e-3))
    theta_ref = THETA_FULL_OPEN * x / 100.0
    for k in range(int(round(duration / fc.sample_time))):
        dpv = sg * (q / (N_CV * float(cv.cv(100.0 * x / 100.0)))) ** 2
        p2 = 250e3 + 100.0 * rng.standard_normal()
        p1 = 250e3 + dpv + 100.0 * rng.standard_normal()
        sp = setpoint(k * fc.sample_time)
        theta_ref = fc.step(sp, p1, p2, THETA_FULL_OPEN * x / 100.0, mem)
        for _ in range(n_sub):
            x += (100.0 * theta_ref / THETA_FULL_OPEN - x) * h / 0.02
            dpv = sg * (q / (N_CV * float(cv.cv(x)))) ** 2
            q += h * (A_LOOP - B_LOOP * q * q - dpv) / M_COLUMN
        t_out.append((k + 1) * fc.sample_time)
        q_out.append(q)
    return np.array(t_out), np.array(q_out), mem


def test_law_moves_the_flow_to_its_set_point_without_overshoot():
    fc = SensorlessFlowController(PAPER_CV, system_slope=B_LOOP, inertance=M_COLUMN)
    t, q, mem = _column_run(fc, 0.008, lambda t: 0.012, 4.0)
    assert abs(q[-1] / 0.012 - 1) < 0.002                   # Eq. 4 is the truth here
    assert q.max() < 0.012 * 1.01
    settled = np.abs(q / 0.012 - 1) <= 0.02
    assert t[np.nonzero(~settled)[0][-1] + 1] < 1.0          # T_c = 0.2 s
    assert fc.flags(mem) == []


def test_law_holds_a_settled_flow():
    fc = SensorlessFlowController(PAPER_CV, system_slope=B_LOOP, inertance=M_COLUMN)
    _, q, _ = _column_run(fc, 0.012, lambda t: 0.012, 3.0)
    assert np.ptp(q) < 0.012 * 0.002


def test_inertance_is_identified_on_the_controllers_own_moves():
    # the prior is three times too heavy: a set-point step and the window after it give
    # the column's true inertance
    fc = SensorlessFlowController(PAPER_CV, system_slope=B_LOOP, inertance=3 * M_COLUMN)
    _, _, mem = _column_run(fc, 0.008, lambda t: 0.008 if t < 0.5 else 0.014, 4.0)
    assert mem[0]["m_hat"] == pytest.approx(M_COLUMN, rel=0.1)
    off = SensorlessFlowController(PAPER_CV, system_slope=B_LOOP, inertance=3 * M_COLUMN,
                                   identification_time=0.0)
    _, _, mem = _column_run(off, 0.008, lambda t: 0.008 if t < 0.5 else 0.014, 4.0)
    assert mem[0]["m_hat"] == 3 * M_COLUMN


def test_a_poor_fit_keeps_the_prior_inertance():
    # the same step as above, but no fit is good enough: the prior stays in use, and the
    # window's r² is logged
    fc = SensorlessFlowController(PAPER_CV, system_slope=B_LOOP, inertance=3 * M_COLUMN,
                                  identification_fit=1.0)
    _, _, mem = _column_run(fc, 0.008, lambda t: 0.008 if t < 0.5 else 0.014, 4.0)
    assert mem[0]["m_hat"] == 3 * M_COLUMN and mem[0]["m_ident"] == 0.0
    assert 0.98 < mem[0]["id_r2"] < 1.0


def _settling_time(t, q, setpoint, start):
    out = np.abs(q / setpoint - 1.0) > 0.02
    late = (t >= start) & out
    return t[np.nonzero(late)[0][-1] + 1] - start


def test_the_law_takes_its_faster_time_constant_once_the_inertance_is_identified():
    # two equal steps up: the first on the prior (T_c = 0.2 s), the second after the
    # window of the first identified the column (T_c = 0.12 s)
    fc = SensorlessFlowController(PAPER_CV, system_slope=B_LOOP, inertance=1.5 * M_COLUMN)
    t, q, mem = _column_run(fc, 0.008, lambda t: 0.012 if 0.5 <= t < 4.5 or t >= 8.5
                            else 0.008, 11.0)
    assert mem[0]["m_ident"] == 1.0
    first = _settling_time(t[t < 4.5], q[t < 4.5], 0.012, 0.5)
    second = _settling_time(t, q, 0.012, 8.5)
    assert second < 0.8 * first
    assert q[t >= 8.5].max() < 0.012 * 1.02


def test_closing_never_asks_for_more_than_the_choked_dp():
    # at full flow a set point of 10 %: the first command keeps Eq. 1's Δp within
    # choke_margin of F_L²·(p1 − F_F·p_v) for the flow of the moment
    from valvelib.models.cv import choke_dp, critical_pressure_ratio

    fc = SensorlessFlowController(PAPER_CV, system_slope=B_LOOP, inertance=M_COLUMN)
    p1, p2, theta = 340e3, 330e3, 0.9
    mem = fc.initial_memory(theta)
    theta_ref = fc.step(0.0025, p1, p2, theta, mem)
    q_now = float(mem[0]["qc"])
    cv_cmd = float(PAPER_CV.cv(100.0 * theta_ref / THETA_FULL_OPEN))
    dp_cmd = fc.specific_gravity * (q_now / (N_CV * cv_cmd)) ** 2
    pv_ff = critical_pressure_ratio(fc.vapour_pressure) * fc.vapour_pressure
    assert theta_ref < theta
    assert dp_cmd <= fc.choke_margin * choke_dp(p1 + fc.atmospheric_pressure, pv_ff, fc.fl)


def test_prior_inertance_errs_heavy():
    from valvelib.models.pipe import column_inertance_bound

    fc = SensorlessFlowController(PAPER_CV, system_slope=B_LOOP)
    assert fc.prior_inertance == column_inertance_bound(B_LOOP, fc.pipe_bore)
    assert fc.params()[0]["m0"] == fc.prior_inertance
    assert SensorlessFlowController(PAPER_CV, inertance=2e7).prior_inertance == 2e7
    assert SensorlessFlowController(PAPER_CV).prior_inertance > 3e7   # 300 m of DN100


# -- drift detection sized by the Cv model's stated uncertainty ------------------------------
def _steady_residual_run(fc, residual, n=None):
    """Steady readings at 0.4 rad whose p2 sits ``residual`` above p_back + k_down·Q̂²."""
    mem = fc.initial_memory(0.4)
    dp = 60e3
    q = float(eq4_flow(float(PAPER_CV.cv(100 * 0.4 / THETA_FULL_OPEN)), dp,
                       fc.specific_gravity))
    p2 = fc.p_back + fc.k_down * q * q + residual
    n = int((fc.steady_time + fc.drift_time) / fc.sample_time) + 20 if n is None else n
    _, mem = _run(fc, n, q, p2 + dp, p2, 0.4, mem)
    return q, mem


def test_drift_threshold_covers_the_models_stated_uncertainty():
    # a 3 % error of Q̂ moves the residual by 2·0.03·k_down·Q̂²: with that uncertainty stated
    # the residual is no drift, with an exact model it is
    base = {"p_back": 250e3, "k_down": 1.3e8, "system_slope": 2.8e8}
    exact = SensorlessFlowController(PAPER_CV, cv_uncertainty=0.0, **base)
    stated = SensorlessFlowController(PAPER_CV, cv_uncertainty=0.03, **base)
    q = _steady_residual_run(exact, 0.0, n=1)[0]
    residual = exact.drift_threshold + 2 * 0.025 * exact.k_down * q * q
    assert "pressure_drift" in exact.flags(_steady_residual_run(exact, residual)[1])
    assert "pressure_drift" not in stated.flags(_steady_residual_run(stated, residual)[1])
    x = 100 * 0.4 / THETA_FULL_OPEN
    assert stated.drift_threshold_at(x, q) == pytest.approx(
        stated.drift_threshold + 2 * 0.03 * stated.k_down * q * q)


@pytest.mark.parametrize("uncertainty", [lambda x: 0.01 + 0.0004 * x,
                                         ((0.0, 50.0, 100.0), (0.01, 0.03, 0.05))])
def test_uncertainty_may_vary_with_opening(uncertainty):
    fc = SensorlessFlowController(PAPER_CV, cv_uncertainty=uncertainty)
    assert fc.uncertainty(0.0) == pytest.approx(0.01)
    assert fc.uncertainty(50.0) == pytest.approx(0.03)
    tab = fc.cv_table()
    assert tab.shape[0] == 5                          # openings, Cv, slope, σ, choked F_L
    assert np.interp(25.0, tab[0], tab[3]) == pytest.approx(0.02, rel=1e-3)
    assert fc.as_dict()["cv_uncertainty"]["sigma"][0] == pytest.approx(0.01)


@pytest.mark.parametrize("value, exc", [(0.7, ValueError), (-0.01, ValueError),
                                        (((0.0, 0.0), (0.01, 0.01)), ValueError),
                                        (lambda x: "one", TypeError)])
def test_bad_uncertainty_raises(value, exc):
    with pytest.raises(exc, match="cv_uncertainty"):
        SensorlessFlowController(PAPER_CV, cv_uncertainty=value)


def test_drift_is_judged_only_where_the_survey_identified_the_curve():
    from valvelib.rigs.pipe_loop import PipeLoop

    loop = PipeLoop()
    xs = (15.0, 20.0, 30.0, 60.0)
    inst = loop.calibrate_instruments(np.random.default_rng(3))
    survey = loop.survey(inst, xs, np.random.default_rng(4))
    comm = Commissioning.from_survey(survey, xs, PAPER_CV, loop.water.specific_gravity)
    fc = SensorlessFlowController.from_commissioning(PAPER_CV, comm)
    assert 0.0 < fc.drift_min_flow == comm.q_min < loop.steady_state(15.0).q * 1.1
    base = {"p_back": 250e3, "k_down": 1.3e8, "system_slope": 2.8e8, "cv_uncertainty": 0.0}
    below = SensorlessFlowController(PAPER_CV, drift_min_flow=1.0, **base)
    assert "pressure_drift" not in below.flags(_steady_residual_run(below, 20e3)[1])
    within = SensorlessFlowController(PAPER_CV, **base)
    assert "pressure_drift" in within.flags(_steady_residual_run(within, 20e3)[1])


def test_piping_makes_eq4_use_the_installed_cv():
    from valvelib.models.piping import Piping

    pipe = Piping(0.08, 0.1, 0.09)
    fc = SensorlessFlowController(PAPER_CV, piping=pipe)
    tab = fc.cv_table()
    for x in (20.0, 50.0, 90.0):
        c = float(PAPER_CV.cv(x))
        assert table_value(tab, x) == pytest.approx(pipe.fp(c) * c, rel=1e-7)
    # the same readings: Q̂ lower by F_P at that opening
    plain = SensorlessFlowController(PAPER_CV)
    _, m_pipe = _run(fc, 1, 0.01, 380e3, 300e3, 0.6, noise=0.0)
    _, m_line = _run(plain, 1, 0.01, 380e3, 300e3, 0.6, noise=0.0)
    x = 100 * 0.6 / THETA_FULL_OPEN
    assert m_pipe[0]["qhat"] / m_line[0]["qhat"] == pytest.approx(
        pipe.fp(float(PAPER_CV.cv(x))), rel=1e-6)
    assert fc.as_dict()["piping"]["valve_diameter"] == 0.08
    with pytest.raises(TypeError, match="piping"):
        SensorlessFlowController(PAPER_CV, piping=0.93)


@pytest.mark.parametrize("p2", [300e3, 200e3, 120e3, 60e3])
def test_choked_flag_between_reducers_takes_flp_over_fp(p2):
    # the IEC 60534-2-1 choked test of fluids with F_LP and F_P at the opening's fitted Cv
    from fluids.control_valve import FF_critical_pressure_ratio_l, is_choked_turbulent_l

    from valvelib.models.piping import Piping

    pipe = Piping(0.08, 0.1, 0.09)
    fc = SensorlessFlowController(PAPER_CV, piping=pipe, fl=0.9)
    theta, p1 = 0.9, 480e3
    cv = float(PAPER_CV.cv(100 * theta / THETA_FULL_OPEN))
    _, mem = _run(fc, 1, 0.01, p1, p2, theta, noise=0.0)
    ff = FF_critical_pressure_ratio_l(fc.vapour_pressure, 22.064e6)
    choked = is_choked_turbulent_l(p1 - p2, p1 + fc.atmospheric_pressure, fc.vapour_pressure,
                                   ff, FLP=pipe.flp(cv, 0.9), FP=pipe.fp(cv))
    assert ("choked" in fc.flags(mem)) == choked
    line = SensorlessFlowController(PAPER_CV, fl=0.9)
    assert np.all(line.cv_table()[4] == 0.9)
