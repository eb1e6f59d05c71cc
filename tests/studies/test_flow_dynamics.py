"""Tests of valvelib.studies.flow_dynamics: the loop's speed over seeds."""

import math

import pytest

from valvelib.sim.scenarios import run_scenario
from valvelib.studies.flow_dynamics import DYNAMICS_UNITS, flow_dynamics_study, seed_dynamics


@pytest.fixture(scope="module")
def one_seed():
    return seed_dynamics(0, startup_openings=(100.0,), startup_setpoints=(50.0,))


def test_every_metric_is_measured(one_seed):
    assert set(one_seed) == set(DYNAMICS_UNITS)
    assert all(math.isfinite(v) for v in one_seed.values())


def test_metrics_are_those_of_the_runs(one_seed):
    res = run_scenario("flow_pump_disturbance", seed=0)
    first = res.dynamics()["disturbances"][0]
    assert first.time == 3.0
    assert one_seed["disturbance_peak_pct"] == first.peak_deviation_pct
    steps = run_scenario("flow_steps", seed=0).dynamics()["steps"]
    assert one_seed["overshoot_pct"] >= max(s.overshoot_pct for s in steps)


def test_supply_metrics_are_the_worse_of_the_supply_steps(one_seed):
    res = run_scenario("flow_supply_disturbance", seed=0)
    dyn = res.dynamics()
    assert [d.time for d in dyn["supply_disturbances"]] == [3.0, 8.0]
    assert dyn["disturbances"] == []                     # the pump speed does not move
    assert one_seed["supply_peak_pct"] == max(d.peak_deviation_pct
                                              for d in dyn["supply_disturbances"])
    assert one_seed["supply_iae"] == max(d.iae for d in dyn["supply_disturbances"])


def test_study_holds_one_value_per_seed():
    st = flow_dynamics_study(2, startup_openings=(55.0,), startup_setpoints=(50.0,),
                             progress=False)
    assert st.n_seeds == 2 and st.units["settle_s"] == "s"
    assert st["disturbance_iae"].shape == (2,)


def test_the_sensorless_loop_meets_its_speed_goals_on_a_seed():
    # set-point steps over 10-90 % of range settle within 3 s (±2 % of the set point) with
    # at most 5 % overshoot; the pump-speed and the supply-pressure steps stay within 5 %
    # and come back within 2 % in 3 s; start-up from 10 or 100 % open settles within 5 s
    m = seed_dynamics(3, startup_openings=(10.0, 100.0), startup_setpoints=(20.0, 80.0))
    assert m["unsettled_steps"] == 0 and m["settle_s"] <= 3.0
    assert m["overshoot_pct"] <= 5.0
    assert m["disturbance_peak_pct"] <= 5.0 and m["disturbance_settle_s"] <= 3.0
    assert m["supply_peak_pct"] <= 5.0 and m["supply_settle_s"] <= 3.0
    assert m["startup_settle_s"] <= 5.0
