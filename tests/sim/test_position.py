"""Tests of valvelib.sim.position: the sampled-data position loop and its python-control twin."""

import dataclasses
import warnings

import numpy as np
import pytest

from valvelib.controllers.pid import PIDController
from valvelib.controllers.references import SineReference, StepReference, StepThenSineReference
from valvelib.controllers.sliding_mode import SlidingModeController
from valvelib.core.results import RunResult
from valvelib.models.actuator import ValveActuator
from valvelib.models.friction import VALVE_DN100_FRICTION
from valvelib.models.instruments import AngleSensor
from valvelib.sim.commissioning import commission_valve, commissioned_actuator
from valvelib.sim.position import (
    POSITION_LOG,
    PositionResult,
    loop_kernels,
    simulate,
    simulate_continuous,
)

#: The nominal model the controllers are built on: the commissioned paper valve.
MODEL = commissioned_actuator(0)


@pytest.fixture(scope="module")
def act():
    return ValveActuator()


@pytest.fixture(scope="module")
def step_run(act):
    return simulate(act, SlidingModeController(model=MODEL), StepReference(0.5, 0.2, 0.05), 1.5)


CONTROLLERS = {
    "smc+lugre": lambda **kw: SlidingModeController(**{"model": MODEL, **kw}),
    "smc": lambda **kw: SlidingModeController(**{"model": MODEL, "friction_compensation": False,
                                                 **kw}),
    "pid": lambda **kw: PIDController(**{"model": MODEL, **kw}),
}


# -- the result object ----------------------------------------------------------------
def test_result_has_the_standard_signals_and_flags(step_run):
    assert isinstance(step_run, PositionResult) and isinstance(step_run, RunResult)
    for path in ("position/theta", "position/theta_ref", "position/omega", "friction/z",
                 "friction/z_hat", "friction/torque", "control/tau", "control/s"):
        assert step_run[path].shape == step_run.time.shape
    assert {"measurement_invalid", "torque_saturated", "end_stop_contact"} <= set(
        step_run.flags)
    assert step_run.time[1] - step_run.time[0] == pytest.approx(1e-3)
    assert step_run.time[-1] == pytest.approx(1.5)
    d = step_run.to_dict()
    assert "flag:torque_saturated" in d and "control/tau" in d
    assert step_run.z_hat is not None and step_run.sliding_variable is not None
    assert np.array_equal(step_run.torque_command, step_run["control/tau"])


def test_step_metrics_are_consistent(step_run):
    m = step_run.metrics()
    assert 0.01 < m["rise_time"] < 0.5
    assert m["overshoot"] >= 0.0
    assert m["steady_state_error"] < 1e-3
    assert m["control_effort"] > 0.0 and m["chattering"] > 0.0


def test_runs_are_deterministic_and_seeded(act):
    ref = SineReference(0.6, 0.1, 1.0)
    a = simulate(act, SlidingModeController(model=MODEL), ref, 0.5, seed=3)
    b = simulate(act, SlidingModeController(model=MODEL), ref, 0.5, seed=3)
    c = simulate(act, SlidingModeController(model=MODEL), ref, 0.5, seed=4)
    assert np.array_equal(a.theta, b.theta)
    assert not np.array_equal(a["position/theta_measured"], c["position/theta_measured"])


# -- the engine against python-control ------------------------------------------------
@pytest.mark.parametrize("name", CONTROLLERS)
def test_engine_agrees_with_input_output_response(act, name):
    """At small Ts the sampled-data loop matches the continuous-time loop within 1 % of the step."""
    ctl = CONTROLLERS[name](Ts=2e-4, angle_sensor=AngleSensor.ideal())
    ref = StepReference(0.5, 0.2, 0.01)
    eng = simulate(act, ctl, ref, 0.4, n_sub=2)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        cont = simulate_continuous(act, ctl, ref, 0.4, timepts=eng.time, method="LSODA",
                                   rtol=1e-8, atol=1e-10)
    rms = np.sqrt(np.mean((cont.theta - eng.theta) ** 2))
    assert rms < 0.01 * 0.3


# -- closed-loop behaviour ------------------------------------------------------------
@pytest.mark.parametrize("target", [-0.5, 2.5], ids=["below-closed", "beyond-open"])
def test_angle_stays_within_end_stops(act, target):
    res = simulate(act, SlidingModeController(model=MODEL), StepReference(target, 0.8, 0.05), 1.0)
    tol = 2e-3  # contact compliance of the stiff end stop [rad]
    assert np.all(res.theta >= act.theta_min - tol)
    assert np.all(res.theta <= act.theta_max + tol)
    assert np.any(res.flags["end_stop_contact"])
    assert np.all(np.isfinite(res["control/tau"]))


@pytest.mark.parametrize("name", CONTROLLERS)
def test_nan_measurement_is_held_not_propagated(act, name):
    ref = StepReference(0.6, 0.5, 0.1)
    clean = simulate(act, CONTROLLERS[name](), ref, 1.5)
    res = simulate(act, CONTROLLERS[name](), ref, 1.5,
                   sensor_dropouts=[(0.5, 0.55), (1.0, 1.002)])
    invalid = res.flags["measurement_invalid"]
    assert np.count_nonzero(invalid) == 50 + 2
    assert np.all(np.isnan(res["position/theta_measured"][invalid]))
    for path in ("control/tau", "position/theta", "position/omega", "control/tau_drive"):
        assert np.all(np.isfinite(res[path])), path
    assert abs(res.theta[-1] - clean.theta[-1]) < 0.01  # recovered after the dropouts


def test_torque_command_never_exceeds_the_limit(act):
    ctl = SlidingModeController(model=MODEL, torque_limit=60.0)
    res = simulate(act, ctl, StepReference(1.2, 0.2, 0.05), 1.0)
    assert np.max(np.abs(res["control/tau"])) <= 60.0
    assert np.any(res.flags["torque_saturated"])


@pytest.mark.parametrize("mode", ["back_calculation", "clamping"])
def test_anti_windup_reduces_overshoot_of_a_saturated_step(act, mode):
    ref = StepReference(1.3, 0.2, 0.1)
    kw = dict(kp=600.0, ki=6000.0, kd=22.6, torque_limit=60.0)
    wound = simulate(act, PIDController(model=MODEL, anti_windup="none", **kw), ref, 2.0).metrics()
    guarded = simulate(act, PIDController(model=MODEL, anti_windup=mode, **kw), ref, 2.0).metrics()
    assert wound["overshoot"] > 10.0  # % of the step: the integrator wound up
    assert guarded["overshoot"] < 0.5 * wound["overshoot"]


@pytest.fixture(scope="module")
def nominal():
    """The commissioned model of seed 0 (what the controllers believe)."""
    return commission_valve(0).actuator


def test_ranking_smc_lugre_smc_pid_on_the_true_plant(act):
    # the step and sine of the position scenarios, at 50 kPa, the controllers of the
    # scenarios (the designed SMC of the commissioned valve, with and without its
    # compensation; the PID on its model), the plant the true valve (seat, asymmetry,
    # bearing load). Reached: steady state 0.33 / 0.52 / 12.1 mrad, sine tracking 0.71 /
    # 4.2 / 34 mrad (SMC + LuGre over the SMC's steady state 0.47-0.63, seeds 0-4)
    ref = StepThenSineReference(final=0.8, amplitude=0.1, frequency=0.5, initial=0.2,
                                t_step=0.1, t_sine=2.0)
    valve = commission_valve(0)
    smc = valve.position_controller()
    controllers = {"smc+lugre": smc,
                   "smc": dataclasses.replace(smc, friction_compensation=False),
                   "pid": PIDController(model=valve.actuator)}
    m = {name: simulate(act, ctl, ref, 4.0, dp=50e3).metrics(skip=2.0)
         for name, ctl in controllers.items()}
    ss = {k: v["steady_state_error"] for k, v in m.items()}
    tr = {k: v["tracking_rms"] for k, v in m.items()}
    assert ss["smc+lugre"] < 0.7 * ss["smc"] and ss["smc"] < 0.1 * ss["pid"]
    assert tr["smc+lugre"] < 0.2 * tr["smc"] and tr["smc"] < 0.2 * tr["pid"]


# -- holding a constant reference: hunting ------------------------------------------------
_HOLD = StepReference(0.8, 0.2, 0.1)


def test_hold_metrics_see_the_hunting_of_a_soft_pid(act, nominal):
    # a soft PID on the valve's friction hunts in a stick-slip cycle (notebook 04)
    res = simulate(act, PIDController(kp=60.0, ki=300.0, model=nominal), _HOLD, 8.0, dp=50e3)
    m = res.metrics(hold_after=2.0)
    assert m["hold_slips"] >= 2
    assert m["hold_p2p_counts"] > 1000
    assert m["hold_p2p"] == pytest.approx(m["hold_p2p_counts"] * AngleSensor().resolution)
    assert m["hold_error"] > 0.05


def test_smc_lugre_holds_without_slipping(act, nominal):
    res = simulate(act, SlidingModeController(model=nominal), _HOLD, 8.0, dp=50e3)
    m = res.metrics()
    assert m["hold_slips"] == 0
    assert m["hold_p2p_counts"] < 3.0              # reached 2.0 counts from 3 s
    assert m["hold_error"] < 2.5e-4
    # without a final constant reference long enough, the hold metrics are NaN
    short = res.metrics(hold_after=10.0)
    assert np.isnan(short["hold_p2p"]) and np.isnan(short["hold_slips"])


@pytest.mark.parametrize("factors", [
    {},                                                                   # the true friction
    dict(sigma0=0.7, sigma1=0.7, sigma2=0.7, fc=0.7, fs_excess=0.7, vs=0.7),
    dict(sigma0=1.3, sigma1=1.3, sigma2=1.3, fc=1.3, fs_excess=1.3, vs=1.3),
    dict(sigma0=0.7),                                         # the softer bristle spring
    dict(sigma0=1.3, sigma1=0.7, sigma2=1.3, fc=1.3, fs_excess=1.3, vs=1.3),
    dict(seat_torque=2.0, bearing_coefficient=2.0),
], ids=["truth", "all-0.7", "all-1.3", "sigma0-0.7", "worst", "seat-bearing-x2"])
@pytest.mark.parametrize("dp", [0.0, 50e3])
def test_no_hunting_under_friction_mismatch(nominal, factors, dp):
    # the commissioned SMC+LuGre on plants whose friction is off by ±30 %: no slip event
    # and at most 2.8 encoder counts peak-to-peak from 4 s into the hold
    plant = ValveActuator(friction=VALVE_DN100_FRICTION.perturbed(**factors))
    res = simulate(plant, SlidingModeController(model=nominal), _HOLD, 8.0, dp=dp)
    m = res.metrics(hold_after=4.0)
    assert m["hold_slips"] == 0
    assert m["hold_p2p_counts"] < 3.5


def test_hydrodynamic_torque_is_rejected_by_the_compensated_smc(act):
    ref = StepReference(1.0, 0.6, 0.05)
    res = simulate(act, SlidingModeController(model=MODEL), ref, 2.0, dp=2.0e5)
    assert act.hydro_torque(1.0, 2.0e5) > 10.0  # a real disturbance [N·m]
    assert res.metrics()["steady_state_error"] < 2e-3


def test_position_loop_period_reproduces_the_engine(act):
    ctl = SlidingModeController(model=MODEL)
    ref = StepReference(0.5, 0.3, 0.004)
    res = simulate(act, ctl, ref, 0.01, seed=7)
    noise = np.random.default_rng(7).standard_normal(res.time.size)
    x = np.array([0.3, 0.0, 0.0, 0.0])
    cm = ctl.initial_memory()
    cp, sp, plant = ctl.params(), ctl.angle_sensor.params(), act.plant()
    kernels = loop_kernels(act, ctl)
    period, substep = kernels.position_loop_period, kernels.position_step_constants(1e-4, plant)
    for k in range(res.time.size):
        assert x[0] == res.theta[k]
        tau, y, _ = period(x, cm, cp, sp, plant, ref.value(res.time[k]), 0.0, 0.0,
                           0.0, noise[k], False, 10, substep)
        assert tau == res["control/tau"][k]


def test_every_log_field_is_written(act):
    """With NaN-filled logs (Block.empty), the kernel leaves no field of any row unwritten."""
    from valvelib.controllers.references import sample_reference

    ctl = SlidingModeController(model=MODEL)
    n = 50
    t = np.arange(n) * ctl.Ts
    r, rd, rdd = sample_reference(StepReference(0.5, 0.3, 0.004), t)
    x = np.array([0.3, 0.0, 0.0, 0.0])
    xlog = np.full((n, act.n_states), np.nan)
    log, mlog = POSITION_LOG.empty(n), ctl.MEMORY.empty(n)
    loop_kernels(act, ctl).run_position_loop(
        x, ctl.initial_memory(), ctl.params(), ctl.angle_sensor.params(), act.plant(), r, rd,
        rdd, np.zeros(n), np.zeros(n), np.zeros(n, dtype=bool), 10, 1e-4, xlog, log, mlog)
    assert np.all(np.isfinite(xlog))
    for name in POSITION_LOG.names:
        assert np.all(np.isfinite(log[name])), name
    for name in ctl.MEMORY.names:
        assert np.all(np.isfinite(mlog[name][1:])), name   # y_last is NaN before a sample


# -- bad input ------------------------------------------------------------------------
@pytest.mark.parametrize(
    "kwargs",
    [dict(duration=0.0), dict(duration=-1.0), dict(n_sub=0), dict(dp=np.nan),
     dict(dp=np.zeros(3)), dict(reference=np.zeros(3)), dict(theta0=np.inf),
     dict(sensor_dropouts=[(0.2, 0.1)])],
    ids=["duration=0", "duration<0", "n_sub=0", "dp-nan", "dp-length", "ref-length",
         "theta0-inf", "dropout-window"],
)
def test_bad_input_raises_value_error(act, kwargs):
    args = dict(reference=0.5, duration=0.1)
    args.update(kwargs)
    with pytest.raises(ValueError):
        simulate(act, SlidingModeController(model=MODEL), args.pop("reference"),
                 args.pop("duration"), **args)


@pytest.mark.parametrize("theta0", [5.0, -0.1])
def test_theta0_off_the_end_stops_raises_value_error(act, theta0):
    with pytest.raises(ValueError, match=r"theta0 must be within \[0, 1\.5708\] rad"):
        simulate(act, SlidingModeController(model=MODEL), 0.5, 0.1, theta0=theta0)


def test_wrong_types_raise_type_error(act):
    with pytest.raises(TypeError):
        simulate("valve", SlidingModeController(model=MODEL), 0.5, 0.1)
    with pytest.raises(TypeError):
        simulate(act, object(), 0.5, 0.1)


# -- linear prediction and hunting ----------------------------------------------------
@pytest.mark.parametrize("name", CONTROLLERS)
def test_linear_closed_loop_is_stable_with_unit_dc_gain(act, name):
    from valvelib.analysis.linearize import linear_closed_loop

    t = linear_closed_loop(act, CONTROLLERS[name]())
    assert np.all(np.real(t.poles()) < 0)
    assert float(np.real(t.dcgain())) == pytest.approx(1.0, rel=1e-6)


def test_soft_pid_hunts_and_compensated_smc_does_not(act):
    hold = StepReference(0.55, 0.5, 0.1)
    soft = simulate(act, PIDController(model=MODEL, kp=60.0, ki=300.0, kd=1.0), hold, 30.0)
    smc = simulate(act, SlidingModeController(model=MODEL), hold, 30.0)
    late = soft.time > 5.0
    assert soft.metrics(skip=5.0)["slip_events"] >= 4  # a stick-slip limit cycle
    assert np.ptp(soft.error[late]) > 0.05
    assert smc.metrics(skip=5.0)["slip_events"] == 0
    assert np.ptp(smc.error[late]) < 1e-3
