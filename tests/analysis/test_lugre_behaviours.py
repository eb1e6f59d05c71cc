"""Tests of valvelib.analysis.lugre_behaviours: the 1995 behaviours against Radau references."""

import numpy as np
import pytest

from valvelib.analysis import lugre_behaviours
from valvelib.analysis.lugre_behaviours import (
    breakaway,
    breakaway_forces,
    frictional_lag,
    presliding,
    stick_slip,
    stick_slip_period,
)
from valvelib.models.friction import CANUDAS_1995 as C


@pytest.fixture(scope="module")
def stick_slip_pair():
    return stick_slip(method="engine"), stick_slip(method="radau")


def test_stick_slip_period_matches_radau_within_one_percent(stick_slip_pair):
    eng, ref = stick_slip_pair
    assert np.isfinite(eng.params["period"])
    assert eng.params["period"] == pytest.approx(ref.params["period"], rel=0.01)


def test_stick_slip_really_sticks(stick_slip_pair):
    eng, _ = stick_slip_pair
    v = eng["mass/v"][eng.time > 8.0]
    stuck = np.mean(np.abs(v) < 1e-3)
    assert 0.2 < stuck < 0.9
    assert v.max() > 2 * eng.params["v_pull"]


def test_stick_slip_velocity_follows_reference(stick_slip_pair):
    eng, ref = stick_slip_pair
    v_ref = np.interp(eng.time, ref.time, ref["mass/v"])
    assert np.max(np.abs(eng["mass/v"] - v_ref)) < 0.02 * np.max(np.abs(v_ref))


@pytest.mark.parametrize("amplitude", [0.3, 1.2])
def test_presliding_matches_radau(amplitude):
    eng = presliding(amplitude=amplitude, n_out=1000)
    ref = presliding(amplitude=amplitude, n_out=1000, method="radau")
    x_ref = np.interp(eng.time, ref.time, ref["mass/x"])
    assert np.max(np.abs(eng["mass/x"] - x_ref)) < 0.01 * np.max(np.abs(x_ref))


def test_small_force_presliding_is_spring_like():
    r = presliding(amplitude=0.2)
    x_peak = r["mass/x"].max()
    assert x_peak == pytest.approx(0.2 / C.sigma0, rel=0.1)


@pytest.mark.parametrize("omega", [2.0, 25.0])
def test_frictional_lag_matches_radau(omega):
    eng = frictional_lag(omega=omega, cycles=2, n_per_cycle=4000)
    ref = frictional_lag(omega=omega, cycles=2, n_per_cycle=4000, method="radau")
    assert np.max(np.abs(eng["friction/force"] - ref["friction/force"])) < 1e-4 * C.fs


def _loop_area(r):
    n = r.time.size
    last = slice(n - 1 - (n - 1) // r.params["cycles"], n)
    v, f = r["mass/v"][last], r["friction/force"][last]
    return abs(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(v)))


def test_frictional_lag_hysteresis_widens_with_frequency():
    areas = [_loop_area(frictional_lag(omega=w, n_per_cycle=4000)) for w in (1.0, 10.0, 25.0)]
    assert areas[0] < areas[1] < areas[2]


def test_breakaway_matches_radau():
    rates = [1.0, 100.0]
    np.testing.assert_allclose(breakaway_forces(rates), breakaway_forces(rates, method="radau"),
                               rtol=5e-3)


def test_breakaway_force_rises_with_rate():
    f = breakaway_forces([1.0, 30.0, 100.0, 300.0])
    assert np.all(np.diff(f) > 0)
    assert f[-1] > C.fs


def test_stick_slip_period_needs_enough_crossings():
    t = np.linspace(0, 1, 100)
    with pytest.raises(ValueError, match="cross"):
        stick_slip_period(t, np.zeros_like(t), 0.1)


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: presliding(amplitude=C.fs), "amplitude"),
        (lambda: presliding(period=0.0), "period"),
        (lambda: frictional_lag(v_amp=2e-3, v_mean=1e-3), "v_amp"),
        (lambda: frictional_lag(omega=-1.0), "omega"),
        (lambda: breakaway(rate=0.0), "rate"),
        (lambda: stick_slip(k_spring=-2.0), "k_spring"),
        (lambda: stick_slip(method="euler"), "method"),
    ],
)
def test_bad_arguments_raise(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_runs_are_deterministic():
    a, b = presliding(cycles=1), presliding(cycles=1)
    np.testing.assert_array_equal(a["mass/x"], b["mass/x"])


def test_radau_reference_takes_its_force_from_the_friction_model(monkeypatch):
    calls = []
    force = lugre_behaviours.lugre_force

    def spy(v, z, p):
        calls.append(v)
        return force(v, z, p)

    monkeypatch.setattr(lugre_behaviours, "lugre_force", spy)
    presliding(cycles=1, method="radau", n_out=50)
    assert calls
