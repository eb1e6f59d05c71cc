"""Tests of valvelib.sim.scenarios: registry, each fault scenario's flag, position scenarios,
and the chain a scenario runs (the commissioned valve's models, the rig's truth apart)."""

import numpy as np
import pytest

import valvelib.sim.scenarios as scenarios
from valvelib.controllers.flow import Commissioning
from valvelib.models.actuator import ValveActuator
from valvelib.models.cv import BUTTERFLY_FL
from valvelib.models.friction import VALVE_DN100_FRICTION
from valvelib.models.travel import THETA_FULL_OPEN
from valvelib.rigs.dn100 import TRUE_FL_TABLE, true_characteristic
from valvelib.rigs.pipe_loop import PipeLoop
from valvelib.rigs.plant import Plant
from valvelib.sim.commissioning import commission_valve
from valvelib.sim.flow import FlowResult, FlowRun
from valvelib.sim.position import PositionResult
from valvelib.sim.scenarios import (
    SCENARIOS,
    fitted_cv,
    flow_scenario_names,
    prepare_scenario_run,
    run_scenario,
)

FAULT_SCENARIOS = [n for n, s in SCENARIOS.items() if s.expected_flags]


def test_registry_has_the_verification_and_fault_scenarios():
    for name in ("flow_steps", "flow_ramp", "flow_pump_disturbance", "flow_unreachable",
                 "flow_pressure_nan", "flow_pressure_frozen", "flow_pressure_drift",
                 "flow_pressure_dropout", "flow_pump_trip", "flow_reverse", "flow_choked"):
        assert name in SCENARIOS
    assert any(s.kind == "position" for s in SCENARIOS.values())


@pytest.mark.parametrize("name", FAULT_SCENARIOS)
def test_fault_scenario_raises_its_flag_without_nan(name):
    res = run_scenario(name)
    assert isinstance(res, FlowResult)
    for flag in SCENARIOS[name].expected_flags:
        assert res.flags[flag].any(), f"{name}: {flag} not raised ({res.raised_flags()})"
    assert np.all(np.isfinite(res["position/theta_ref"]))
    assert np.all(np.isfinite(res["flow/predicted"]))


@pytest.mark.parametrize("name", ["flow_steps", "flow_ramp", "flow_pump_disturbance"])
def test_verification_scenario_raises_no_fault(name):
    res = run_scenario(name)
    assert res.fault_flags() == []
    # 1 s comparisons (ten flow-meter readings each): 9-15 valid (the ramp's last ones are
    # below the valid Δp of 10 % of span, and the closer the loop tracks the ramp, the
    # sooner), within 1.6 % of reading
    stats = res.error_statistics()
    assert stats["n_valid"] >= 9
    assert stats["max_abs_error_pct_of_reading"] < 2.0
    assert res.error_statistics(average=0.1)["n_valid"] >= 90


def test_surge_guard_keeps_pressures_inside_the_span():
    res = run_scenario("flow_steps_down")
    assert not res.flags["pressure_dropout"].any()
    assert res["pressure/p1_true"].max() < 500e3


def test_position_scenario_returns_position_result():
    res = run_scenario("position_step_smc_lugre", duration=1.0)
    assert isinstance(res, PositionResult)
    assert res.scenario == "position_step_smc_lugre"


def test_unknown_scenario_raises():
    with pytest.raises(ValueError, match="unknown scenario"):
        run_scenario("flow_nope")


def test_bad_duration_raises():
    with pytest.raises(ValueError, match="duration"):
        run_scenario("flow_steps", duration=-1.0)


def test_prepare_scenario_run_for_batches():
    run, full_scale, dur = prepare_scenario_run("flow_steps", duration=2.0, seed=1)
    assert isinstance(run, FlowRun) and dur == 2.0 and 0.02 < full_scale < 0.03
    with pytest.raises(ValueError, match="position"):
        prepare_scenario_run("position_step_pid")


def test_fitted_cv_comes_from_the_bench_not_the_truth():
    from valvelib.models.logistic import PAPER_CV

    for test in ("improved", "paper"):
        cv = fitted_cv(0, test)
        assert cv is commission_valve(0, test).cv_model
        assert cv != PAPER_CV
        assert abs(cv.cv(50.0) / true_characteristic().cv(50.0) - 1) < 0.03
    with pytest.raises(ValueError, match="cv_test"):
        run_scenario("flow_steps", duration=1.0, cv_test="vendor")


def test_flow_scenario_names_are_flow_kind():
    assert all(SCENARIOS[n].kind == "flow" for n in flow_scenario_names())


# -- the chain a flow scenario runs -----------------------------------------------------------
@pytest.fixture(scope="module")
def flow_chain():
    """flow_steps with seed 1 and the paper's Cv test, every hand-over recorded."""
    mp = pytest.MonkeyPatch()
    seen = {}
    setup, simulate_flow = scenarios.setup_flow_loop, scenarios._simulate_flow
    from_survey, survey = Commissioning.from_survey.__func__, PipeLoop.survey

    def spy_setup(rig, cv_model, seed, **kw):
        seen["setup"] = dict(rig=rig, cv_model=cv_model, seed=seed, **kw)
        seen["fc"], seen["inst"] = out = setup(rig, cv_model, seed, **kw)
        return out

    def spy_simulate(rig, fc, setpoint, duration, **kw):
        seen["simulate"] = dict(rig=rig, fc=fc, setpoint=setpoint, **kw)
        return simulate_flow(rig, fc, setpoint, duration, **kw)

    def spy_from_survey(cls, sv, openings, cv_model, sg):
        seen["measured_openings"] = np.array(openings, dtype=float)
        seen["commissioning_cv"] = cv_model
        return from_survey(cls, sv, openings, cv_model, sg)

    def spy_survey(self, instruments, openings, rng, **kw):
        seen["true_openings"] = np.array(openings, dtype=float)
        return survey(self, instruments, openings, rng, **kw)

    mp.setattr(scenarios, "setup_flow_loop", spy_setup)
    mp.setattr(scenarios, "_simulate_flow", spy_simulate)
    mp.setattr(Commissioning, "from_survey", classmethod(spy_from_survey))
    mp.setattr(PipeLoop, "survey", spy_survey)
    try:
        seen["result"] = SCENARIOS["flow_steps"].run(duration=2.0, seed=1, cv_test="paper")
    finally:
        mp.undo()
    return seen


def test_flow_scenario_positions_the_disk_with_the_commissioned_model(flow_chain):
    model = commission_valve(1).actuator
    for step in ("setup", "simulate"):
        pos = flow_chain[step]["position_controller"]
        assert pos.inertia == model.inertia and pos.friction == model.friction, step
        assert pos.friction != VALVE_DN100_FRICTION and pos.inertia != ValveActuator().inertia
    # the plant is the default plant's installed valve (its true friction)
    truth = Plant().installed_actuator()
    assert flow_chain["simulate"]["actuator"] == truth == flow_chain["setup"]["actuator"]
    assert flow_chain["result"].params["actuator"]["friction"]["model"] == "ValveShaftFriction"
    assert flow_chain["result"].params["position_controller"]["nominal_inertia"] == model.inertia


def test_flow_scenario_uses_the_fit_of_its_cv_test(flow_chain):
    fit = commission_valve(1, "paper").cv_model
    assert flow_chain["setup"]["cv_model"] is fit
    assert flow_chain["commissioning_cv"] is fit
    assert flow_chain["fc"].cv_model is fit
    assert flow_chain["setup"]["rig"].valve_cv is true_characteristic()
    assert flow_chain["result"].params["cv_fit"]["x0"] == fit.x0


def test_flow_controller_takes_the_datasheet_fl_not_the_rigs_table(flow_chain):
    fc, rig = flow_chain["fc"], flow_chain["simulate"]["rig"]
    assert fc.fl == BUTTERFLY_FL
    assert rig.fl == TRUE_FL_TABLE
    x0 = flow_chain["result"].params["theta0"] / THETA_FULL_OPEN * 100.0
    assert abs(rig.fl_at(x0) - fc.fl) > 0.1          # 0.79 at the first opening


def test_flow_scenario_starts_at_the_controllers_estimate(flow_chain):
    from scipy.optimize import brentq

    fc, rig = flow_chain["fc"], flow_chain["simulate"]["rig"]
    times, values = flow_chain["simulate"]["setpoint"]
    q0 = float(values[0])
    theta0 = flow_chain["result"].params["theta0"]
    assert theta0 == pytest.approx(THETA_FULL_OPEN * fc.opening_estimate(q0) / 100.0, rel=1e-12)
    x_rig = brentq(lambda x: rig.steady_state(x).q - q0, 0.0, 100.0, xtol=1e-10)
    assert abs(theta0 / THETA_FULL_OPEN * 100.0 - x_rig) > 0.05


def test_flow_scenario_commissions_on_encoder_readings_not_true_openings(flow_chain):
    true_x, read_x = flow_chain["true_openings"], flow_chain["measured_openings"]
    assert true_x.shape == read_x.shape == (7,)
    assert np.all(read_x != true_x)
    np.testing.assert_allclose(read_x, true_x, atol=0.05)     # within a few counts


def test_choked_scenario_is_judged_by_the_controllers_flag_not_the_rigs():
    # 80 °C water at 40 kPa, 10 % of the range: the valve chokes (the rig's truth, reported
    # beside) and the controller, by its datasheet F_L (0.62), flags it and drops the samples
    res = run_scenario("flow_choked", duration=3.0)
    assert res.flags["choked"].mean() > 0.9 and res.flags["rig_choked"].any()
    assert res.error_statistics()["n_valid"] == 0
    # at 80 kPa the nearly shut disk (true F_L 0.80) does not choke, but the controller still
    # finds it choked by its datasheet F_L: the statistics follow the controller, which is
    # all a plant has
    sc = scenarios.FlowScenario("choked_by_datasheet", "", 3.0, setpoint=((0.0,), (10.0,)),
                                rig={"temperature": 353.15, "static_pressure": 80e3})
    res = sc.run()
    assert res.flags["choked"].mean() > 0.9 and not res.flags["rig_choked"].any()
    assert res.error_statistics()["n_valid"] == 0


# -- the chain a position scenario runs --------------------------------------------------------
def test_position_scenario_runs_the_commissioned_controller_on_the_true_plant(monkeypatch):
    seen = {}
    simulate = scenarios.simulate

    def spy(plant, controller, reference, duration, **kw):
        seen["plant"], seen["controller"] = plant, controller
        return simulate(plant, controller, reference, duration, **kw)

    monkeypatch.setattr(scenarios, "simulate", spy)
    res = run_scenario("position_step_smc_lugre", duration=0.5, seed=1)
    model = commission_valve(1).actuator
    assert seen["plant"] == Plant().installed_actuator()
    assert seen["plant"].friction == VALVE_DN100_FRICTION
    assert seen["controller"].inertia == model.inertia
    assert seen["controller"].friction == model.friction
    assert res.params["commissioning"] == commission_valve(1).as_dict()
    for name in ("position_step_smc", "position_hold_pid"):
        run_scenario(name, duration=0.2, seed=1)
        assert getattr(seen["controller"], "inertia", model.inertia) == model.inertia
        assert seen["controller"].torque_limit == model.torque_limit


def test_hold_scenarios_rank_the_controllers():
    m = {c: run_scenario(f"position_hold_{c}").metrics() for c in ("smc_lugre", "smc", "pid")}
    assert m["smc_lugre"]["hold_slips"] == 0 and m["smc"]["hold_slips"] == 0
    assert m["smc_lugre"]["hold_p2p_counts"] < 3.0               # reached 2.0
    assert m["smc_lugre"]["hold_p2p"] < m["smc"]["hold_p2p"] < m["pid"]["hold_p2p"]
    assert m["pid"]["hold_p2p_counts"] > 50


def test_kappa_sets_the_flow_loops_compensation_fraction():
    full = scenarios.run_scenario("flow_steps", duration=1.0, kappa=1.0)
    half = scenarios.run_scenario("flow_steps", duration=1.0)
    assert full.params["position_controller"]["kappa"] == 1.0
    assert half.params["position_controller"]["kappa"] == 0.5
    with pytest.raises(ValueError, match="kappa must be within"):
        scenarios.run_scenario("flow_steps", duration=1.0, kappa=1.5)
    with pytest.raises(ValueError, match="flow scenarios only"):
        scenarios.run_scenario("position_step_smc", kappa=1.0)


# -- another plant, another Cv model -------------------------------------------------------
@pytest.fixture(scope="module")
def power_law(power_law_cv):
    return Plant(cv=power_law_cv, name="power-law valve")


def test_a_plant_of_a_characteristic_defined_here_runs_through_a_scenario(power_law, power_law_cv):
    res = run_scenario("flow_steps", duration=8.0, seed=0, plant=power_law)
    vc = commission_valve(0, plant=power_law)
    assert res.params["plant"] == "power-law valve"
    assert res.params["flow_controller"]["cv_model"] == vc.cv_model.as_dict()
    # the loop ran the plant's true curve: another valve than the default one
    x = np.array([20.0, 50.0, 80.0])
    np.testing.assert_allclose(power_law.pipe_loop().valve_cv.cv(x),
                               power_law_cv.cv(x), rtol=1e-6)
    assert not np.allclose(power_law.pipe_loop().valve_cv.cv(x), Plant().cv.cv(x), rtol=0.05)
    # and the chain measured it: the prediction follows the flow meter (reached 0.6 %)
    stats = res.error_statistics()
    assert stats["n_valid"] >= 5 and stats["max_abs_error_pct_of_reading"] < 3.0
    assert not res.fault_flags()


def test_cv_model_names_the_flow_controllers_model(power_law):
    vc = commission_valve(0, plant=power_law)
    eq2 = run_scenario("flow_steps", duration=2.0, seed=0, plant=power_law, cv_model="logistic")
    assert eq2.params["cv_model"] == "logistic"
    assert eq2.params["flow_controller"]["cv_model"] == \
        vc.cv_selection.models["logistic"].as_dict()
    with pytest.raises(ValueError, match="cv_model must be one of"):
        run_scenario("flow_steps", duration=1.0, plant=power_law, cv_model="vendor")
    with pytest.raises(ValueError, match="cv_model applies to flow scenarios"):
        run_scenario("position_step_pid", duration=0.5, cv_model="logistic")


def test_a_position_scenario_runs_on_the_plants_actuator(power_law, monkeypatch):
    seen = {}
    simulate = scenarios.simulate

    def spy(plant, controller, reference, duration, **kw):
        seen["plant"], seen["controller"] = plant, controller
        return simulate(plant, controller, reference, duration, **kw)

    monkeypatch.setattr(scenarios, "simulate", spy)
    other = Plant(actuator=ValveActuator(disk_diameter=0.0985, inertia=0.09),
                  name="lighter disk train")
    res = run_scenario("position_hold_smc_lugre", duration=1.0, seed=2, plant=other)
    assert seen["plant"] == other.installed_actuator()
    assert seen["controller"] == commission_valve(2, plant=other).position_controller()
    assert res.params["plant"] == "lighter disk train"
    with pytest.raises(TypeError, match="plant"):
        run_scenario("position_hold_smc_lugre", duration=0.5, plant=ValveActuator())


def test_the_cv_uncertainty_goes_to_a_flow_controller_that_takes_it(monkeypatch):
    def u(x):
        return 0.01

    # today's sensorless controller has no such parameter: nothing is passed
    fields = scenarios.SensorlessFlowController.__dataclass_fields__
    assert ("cv_uncertainty" in fields) == bool(scenarios._uncertainty_kwargs(u))
    monkeypatch.setattr(scenarios.SensorlessFlowController, "__dataclass_fields__",
                        {**fields, "cv_uncertainty": None})
    assert scenarios._uncertainty_kwargs(u) == {"cv_uncertainty": u}
    assert scenarios._uncertainty_kwargs(None) == {}


def test_startup_scenario_starts_at_its_opening():
    res = run_scenario("flow_startup", duration=1.0)
    assert res.params["theta0"] == pytest.approx(THETA_FULL_OPEN, abs=1e-9)
    start = res.dynamics()["startup"]
    assert start.initial > start.final          # a fully open valve passes too much
    with pytest.raises(ValueError, match="initial_opening"):
        scenarios.FlowScenario("x", "", 1.0, initial_opening=120.0)


def test_dynamics_finds_the_pump_step_and_the_ramp():
    ds = run_scenario("flow_pump_disturbance").dynamics()["disturbances"]
    assert [round(d.time, 2) for d in ds] == [3.0, 8.01]
    assert ds[0].duration == 0.0 and ds[1].duration == pytest.approx(2.99)


def _run_with_model(name, seed, cv_model, **controller_kwargs):
    """A flow scenario (a name or a FlowScenario) with the chain's position loop but the
    flow controller built (and the loop commissioned) on ``cv_model``."""
    from valvelib.sim.commissioning import default_position_controller, setup_flow_loop
    from valvelib.sim.flow import simulate_flow

    sc = SCENARIOS[name] if isinstance(name, str) else name
    rig = PipeLoop(**sc.rig)
    times, pct = sc.setpoint
    setpoint = (np.asarray(times, float), np.asarray(pct, float) / 100 * rig.full_scale_flow())
    speed = sc.speed if np.ndim(sc.speed) == 0 else tuple(np.asarray(v, float) for v in sc.speed)
    pos = default_position_controller(commission_valve(seed).actuator)
    fc, inst = setup_flow_loop(rig, cv_model, seed, position_controller=pos, **controller_kwargs)
    return simulate_flow(rig, fc, setpoint, sc.duration, speed=speed, faults=sc.faults,
                         seed=seed, instruments=inst, position_controller=pos)


@pytest.mark.slow
def test_a_model_three_percent_off_with_its_uncertainty_stated_raises_no_drift():
    from valvelib.models.logistic import PAPER_CV

    model = PAPER_CV.scaled(1.03)          # 3 % above Eq. 2, which the virtual valve is not
    for name in ("flow_steps", "flow_steps_down", "flow_ramp"):
        for seed in range(5):
            res = _run_with_model(name, seed, model, cv_uncertainty=0.03)
            assert not res.flags["pressure_drift"].any(), (name, seed)
    res = _run_with_model("flow_pressure_drift", 0, model, cv_uncertainty=0.03)
    assert res.flags["pressure_drift"].any()


@pytest.mark.slow
def test_an_error_that_varies_with_opening_is_no_drift_once_stated():
    # Eq. 2 off by −6 % below 55 % opening and +6 % above: the system-curve residual of a
    # settled flow reaches 2·Δε·k_down·Q̂². With an exact model assumed the test latches
    # (before the drift starts, and at a fault-free 70 % of range); with the 6 % stated it
    # does not, and the drift is still caught
    from valvelib.models.logistic import PAPER_CV
    from valvelib.models.tabulated import TabulatedCv

    x = np.linspace(0.0, 100.0, 81)
    model = TabulatedCv(x, PAPER_CV.cv(x) * (1 + 0.06 * np.tanh((x - 55.0) / 8.0)))
    hold = scenarios.FlowScenario("hold_70", "", 12.0, setpoint=((0.0,), (70.0,)))
    drift_start = SCENARIOS["flow_pressure_drift"].faults[0].start

    def latch(sc, sigma):
        res = _run_with_model(sc, 0, model, cv_uncertainty=sigma)
        f = res.flags["pressure_drift"]
        return res.time[np.argmax(f)] if f.any() else None

    assert latch(hold, 0.0) is not None
    assert latch("flow_pressure_drift", 0.0) < drift_start
    assert latch(hold, 0.06) is None
    assert latch("flow_pressure_drift", 0.06) > drift_start


# -- the metered loop in the same engine -------------------------------------------------------
METERED_FAULTS = [n for n, s in SCENARIOS.items() if getattr(s, "metered_flags", ())]


@pytest.mark.parametrize("name", METERED_FAULTS)
def test_metered_loop_raises_its_flags_and_holds_a_safe_output(name):
    res = run_scenario(name, controller="metered")
    sc = SCENARIOS[name]
    for flag in sc.flags_for("metered"):
        assert res.flags[flag].any(), f"{name}: {flag} not raised ({res.raised_flags()})"
    assert np.all(np.isfinite(res["position/theta_ref"]))
    if sc.faults:
        f = sc.faults[0]
        win = (res.time > f.start + 0.6) & (res.time < f.end)   # frozen: flagged after 0.5 s
        assert res.flags["holding"][win].all()
        assert np.ptp(res["position/theta_ref"][win]) == 0.0


def test_the_sensorless_loop_does_not_read_the_flow_meter():
    res = run_scenario("flow_meter_failed")
    assert res.fault_flags() == [] and not res.flags["holding"].any()
    assert np.isnan(res["flow/measured"]).any()          # the meter did fail


def test_metered_loop_settles_a_set_point_step_on_the_true_flow():
    res = run_scenario("flow_steps", controller="metered")
    assert res.fault_flags() == [] and res.params["controller"] == "metered"
    steps = res.dynamics()["steps"]
    assert all(s.settled for s in steps)
    assert all(abs(s.final_error_pct) < 1.0 for s in steps)   # the meter's class, not Cv's
    fc = res.params["flow_controller"]
    assert fc["controller"] == "MeteredFlowController" and fc["tuning"]["rule"] == "simc"


def test_bump_test_runs_through_the_engine_and_reads_the_installed_meter():
    from valvelib.models.instruments import magnetic_flow_meter
    from valvelib.sim.commissioning import seed_streams
    from valvelib.sim.metered import bump_test_run

    rig = PipeLoop(flow=magnetic_flow_meter())
    inst = rig.calibrate_instruments(seed_streams(0)[0])
    model, res = bump_test_run(rig, inst, 0)
    q0, q1 = rig.steady_state(24.0).q, rig.steady_state(26.0).q
    assert model.gain == pytest.approx((q1 - q0) / 2.0, rel=0.1)
    assert 0.3 < model.time_constant < 1.2 and 0.05 < model.dead_time < 0.5
    # the meter's damping: its reading lags the true flow after the step
    t, q, qm = res.time, res["flow/true"], res["flow/measured"]
    half = q0 + 0.5 * (q1 - q0)
    assert t[np.argmax(qm >= half)] > t[np.argmax(q >= half)] + 0.1


def test_engine_applies_the_flow_meters_damping():
    import dataclasses

    from valvelib.models.instruments import magnetic_flow_meter
    from valvelib.sim.commissioning import seed_streams
    from valvelib.sim.metered import bump_test_run

    lag = {}
    for damping in (0.0, 0.2):
        rig = PipeLoop(flow=dataclasses.replace(magnetic_flow_meter(), damping=damping))
        inst = rig.calibrate_instruments(seed_streams(0)[0])
        lag[damping] = bump_test_run(rig, inst, 0, after=3.0)[0]
    assert lag[0.2].time_constant + lag[0.2].dead_time > \
        lag[0.0].time_constant + lag[0.0].dead_time + 0.1


def test_controller_option_is_checked():
    with pytest.raises(ValueError, match="controller"):
        run_scenario("flow_steps", controller="pid")
    with pytest.raises(ValueError, match="flow scenarios"):
        run_scenario("position_step_smc", controller="metered")
