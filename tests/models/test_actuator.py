"""Tests of valvelib.models.actuator: parameters, kernels, nlsys and linear models."""

import math

import control as ct
import numpy as np
import pytest
from scipy.integrate import solve_ivp

import valvelib as vl
from valvelib.analysis.linearize import linearize_central
from valvelib.models.actuator import ACTUATOR_PARAMETERS, ValveActuator, hydro_torque
from valvelib.sim.commissioning import commissioned_actuator

#: The nominal model the controllers are built on: the commissioned paper valve.
MODEL = commissioned_actuator(0)


@pytest.fixture(scope="module")
def act():
    return ValveActuator()


@pytest.fixture(scope="module")
def p(act):
    return act.plant()


def actuator_rhs(x, tau, dp, plant):
    return ValveActuator().kernels.actuator_rhs(np.asarray(x, dtype=np.float64), tau, dp, plant)


def actuator_substep(x, tau, dp, h, plant):
    return ValveActuator().kernels.actuator_advance(x, tau, dp, h, 1, plant)


@pytest.fixture(scope="module")
def sys(act):
    return act.nlsys()


# -- parameters ---------------------------------------------------------------
def test_default_is_dn100_valve(act):
    assert act.disk_diameter == 0.1
    assert act.friction == vl.VALVE_DN100_FRICTION
    assert act.theta_min == 0.0 and act.theta_max == pytest.approx(math.pi / 2)
    # the drive breaks the disk out of its seat even against the bearing load of 300 kPa
    assert act.torque_limit > act.friction.breakaway_torque(theta=0.0, dp=3e5)


def test_plant_records_hold_every_parameter(act, p):
    ap, fp, ct_table = p
    for name in ACTUATOR_PARAMETERS.names:
        assert ap[0][name] == getattr(act, name), name
    assert fp.tobytes() == act.friction.params().tobytes()
    np.testing.assert_array_equal(ct_table[0], act.ct_angles)
    np.testing.assert_array_equal(ct_table[1], act.ct_values)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"inertia": 0.0}, "inertia"),
        ({"inertia": -1.0}, "inertia"),
        ({"inertia": float("nan")}, "inertia"),
        ({"damping": -0.1}, "damping"),
        ({"torque_limit": float("inf")}, "torque_limit"),
        ({"drive_time_constant": 0.0}, "drive_time_constant"),
        ({"disk_diameter": -0.1}, "disk_diameter"),
        ({"theta_max": 0.0}, "theta_max"),
        ({"theta_min": float("nan")}, "theta_min"),
        ({"stop_stiffness": 0.0}, "stop_stiffness"),
        ({"ct_values": (0.0, float("nan"))}, "ct_values"),
        ({"ct_angles": (0.0, 1.0, 0.5), "ct_values": (0.0, 0.1, 0.0)}, "ct_angles"),
    ],
)
def test_bad_parameters_raise(kwargs, name):
    with pytest.raises(ValueError, match=name):
        ValveActuator(**kwargs)


def test_friction_must_be_a_friction_model():
    with pytest.raises(TypeError, match="friction"):
        ValveActuator(friction=(1, 2, 3, 4, 5, 6))


# -- hydrodynamic torque ----------------------------------------------------------
@pytest.mark.parametrize("deg, ct_value", [(0, 0.0), (30, 0.0251), (75, 0.3419), (80, 0.401),
                                            (90, 0.0)])
def test_hydro_torque_at_table_nodes(p, deg, ct_value):
    dp = 1e5
    ap, _, ct_table = p
    assert hydro_torque(math.radians(deg), dp, ap, ct_table) == pytest.approx(
        ct_value * 0.1**3 * dp)


def test_hydro_torque_closes_for_both_flow_directions(act):
    assert act.hydro_torque(1.0, 1e5) > 0
    assert act.hydro_torque(1.0, -1e5) == act.hydro_torque(1.0, 1e5)


def test_hydro_torque_peaks_near_80_degrees(act):
    th = np.linspace(0, math.pi / 2, 901)
    assert 75 <= math.degrees(th[np.argmax(act.hydro_torque(th, 1e5))]) <= 82


# -- kernels -------------------------------------------------------------------------
def test_rhs_matches_equation_of_motion(act, p):
    x = np.array([0.6, 0.05, 1e-4, 25.0])
    dx = actuator_rhs(x, 40.0, 5e4, p)
    # the true friction there: LuGre with the shaft's levels at 0.6 rad, opening, 50 kPa
    f = act.friction.lugre_at(0.6, 5e4, +1)
    fric = f.force(0.05, 1e-4)
    expected = (25.0 - act.damping * 0.05 - fric - act.hydro_torque(0.6, 5e4)) / act.inertia
    assert dx[0] == 0.05
    assert dx[1] == pytest.approx(expected, rel=1e-12)
    assert dx[2] == pytest.approx(f.zdot(0.05, 1e-4), rel=1e-12)
    assert dx[3] == pytest.approx((40.0 - 25.0) / act.drive_time_constant)


def test_drive_saturates_and_rejects_nan(act, p):
    x = np.zeros(4)
    assert actuator_rhs(x, 1e6, 0.0, p)[3] == pytest.approx(
        act.torque_limit / act.drive_time_constant)
    assert actuator_rhs(x, float("nan"), 0.0, p)[3] == 0.0


def _held_torque_run(p, h, tau_of, dp, t_end, x0):
    """States at 1 ms samples: substeps of h, torque held per sample."""
    x = np.array(x0, dtype=float)
    out = []
    for k in range(int(round(t_end / 1e-3))):
        tau = tau_of(k * 1e-3, x)
        for _ in range(int(round(1e-3 / h))):
            actuator_substep(x, tau, dp, h, p)
        out.append(x.copy())
    return np.array(out)


def _radau_run(p, tau_of, dp, t_end, x0):
    x = np.array(x0, dtype=float)
    out = []
    for k in range(int(round(t_end / 1e-3))):
        tau = tau_of(k * 1e-3, x)
        sol = solve_ivp(lambda t, y, tau=tau: actuator_rhs(y, tau, dp, p), (0, 1e-3), x,
                        method="Radau", rtol=1e-10, atol=1e-12)
        x = sol.y[:, -1]
        out.append(x.copy())
    return np.array(out)


def _pd(t, x):
    ref = 0.3 + (0.4 if t >= 0.02 else 0.0) + 0.05 * math.sin(2 * math.pi * 4 * t)
    return 400.0 * (ref - x[0]) - 30.0 * x[1]


def test_substep_matches_radau_in_closed_loop(p):
    """Sampled PD loop (step, sine, stick phases): 0.1 ms substeps within 1e-5 rad RMS."""
    x0 = [0.3, 0.0, 0.0, 0.0]
    ref = _radau_run(p, _pd, 5e4, 0.3, x0)
    sub = _held_torque_run(p, 1e-4, _pd, 5e4, 0.3, x0)
    rms = np.sqrt(np.mean((sub[:, 0] - ref[:, 0]) ** 2))
    assert rms < 1e-5


def test_substep_sticks_below_breakaway(p):
    x = np.array([0.5, 0.0, 0.0, 0.0])
    for _ in range(5000):  # 0.5 s at 20 N·m < Fc: no creep to gross sliding
        actuator_substep(x, 20.0, 0.0, 1e-4, p)
    assert abs(x[0] - 0.5) < 42.0 / 3e4  # presliding only (< Fs/σ0)
    assert abs(x[1]) < 1e-6


def test_substep_returns_friction(act, p):
    x = np.array([0.5, 0.5, act.friction.sliding_state(0.5, 0.5)[0], 60.0])
    f = actuator_substep(x, 60.0, 0.0, 1e-4, p)
    assert f == pytest.approx(act.friction.steady_state_force(0.5, theta=0.5), rel=0.02)


@pytest.mark.parametrize("tau, stop", [(200.0, math.pi / 2), (-200.0, 0.0)])
def test_angle_stays_within_end_stops(act, p, tau, stop):
    x = np.array([0.8, 0.0, 0.0, 0.0])
    theta = []
    for _ in range(10000):  # 1 s at the torque limit into a stop
        actuator_substep(x, tau, 0.0, 1e-4, p)
        theta.append(x[0])
    theta = np.array(theta)
    assert np.all(np.isfinite(theta))
    pen = 2e-3  # the stiff stop contact penetrates < 2 mrad even at impact
    assert theta.min() > act.theta_min - pen and theta.max() < act.theta_max + pen
    # at rest on the stop, the contact carries the drive torque minus what the
    # bristles hold (|σ0·z| <= Fs)
    hold = (act.torque_limit + act.friction.fs) / act.stop_stiffness
    assert x[0] == pytest.approx(stop, abs=hold)
    assert abs(x[1]) < 1e-3


def test_stops_in_nlsys_simulation(act, sys):
    T = np.linspace(0, 0.6, 601)
    U = [np.full_like(T, 150.0), np.zeros_like(T)]
    res = ct.input_output_response(sys, T, U, X0=[1.3, 0, 0, 0], solve_ivp_method="LSODA")
    assert res.outputs[0].max() < act.theta_max + 2e-3


# -- nlsys ---------------------------------------------------------------------------
def test_nlsys_signal_names(sys):
    assert isinstance(sys, ct.NonlinearIOSystem)
    assert sys.input_labels == ["tau", "dp"]
    assert sys.state_labels == ["theta", "omega", "z", "tau_drive"]
    assert sys.output_labels == ["theta", "omega"]
    assert sys.name == "actuator"
    assert (sys.ninputs, sys.nstates, sys.noutputs) == (2, 4, 2)


def test_nlsys_calls_the_kernel(sys, p):
    x = np.array([0.4, -0.02, -3e-4, -10.0])
    np.testing.assert_array_equal(sys.dynamics(0, x, [5.0, 2e4]), actuator_rhs(x, 5.0, 2e4, p))
    np.testing.assert_array_equal(sys.output(0, x, [5.0, 2e4]), x[:2])


def test_nlsys_response_shape(sys):
    T = np.linspace(0, 0.05, 51)
    res = ct.input_output_response(sys, T, [np.full_like(T, 60.0), np.zeros_like(T)],
                                   X0=[0.5, 0, 0, 0])
    assert res.outputs.shape == (2, 51)
    assert res.states.shape == (4, 51)
    assert res.outputs[0, -1] > 0.5  # 60 N·m > break-away: the disk opens


def test_operating_point_matches_closed_form(act):
    op = act.operating_point(0.7, dp=1e5, friction_torque=3.0)
    x0, u0 = act.holding_state(0.7, dp=1e5, friction_torque=3.0)
    assert x0[2] == pytest.approx(3.0 / act.friction.sigma0)
    np.testing.assert_allclose(op.states, x0, atol=1e-9)
    np.testing.assert_allclose(op.inputs, u0, rtol=1e-9)


# -- linear models ---------------------------------------------------------------------
@pytest.mark.parametrize("dp", [0.0, 1e5])
def test_linearize_poles_match_presliding_polynomial(act, sys, dp):
    x0, u0 = act.holding_state(math.pi / 4, dp=dp)
    lin = ct.linearize(sys, x0, u0)
    analytic = act.presliding_tf(drive=True, theta0=math.pi / 4, dp=dp).poles()
    poles = lin.poles()
    # the 4th pole is the uncontrollable mode theta - z at 0
    moving = poles[np.abs(poles) > 1e-6]
    np.testing.assert_allclose(np.sort_complex(moving), np.sort_complex(analytic), rtol=1e-5)


@pytest.fixture(scope="module")
def lugre_act():
    """The actuator with plain LuGre friction (no seat, no asymmetry, no bearing load)."""
    return ValveActuator(friction=vl.models.friction.DN100_LUGRE)


def test_central_linearization_at_loaded_rest(lugre_act):
    """With z0 != 0 at rest, one-sided differences see 1 - z0/g(0); central ones do not."""
    f = lugre_act.friction
    sys = lugre_act.nlsys()
    z0 = 0.5 * f.fs / f.sigma0
    x0, u0 = lugre_act.holding_state(math.pi / 4, friction_torque=0.5 * f.fs)
    fwd = ct.linearize(sys, x0, u0)
    cen = linearize_central(sys, x0, u0)
    assert fwd.A[2, 1] == pytest.approx(1 - z0 / f.g(0.0), rel=1e-4)
    assert cen.A[2, 1] == pytest.approx(1.0, rel=1e-6)
    analytic = lugre_act.presliding_tf(drive=True).poles()
    moving = cen.poles()[np.abs(cen.poles()) > 1e-6]
    np.testing.assert_allclose(np.sort_complex(moving), np.sort_complex(analytic), rtol=1e-5)


def test_central_linearization_of_the_true_valve_averages_the_two_directions(act, sys):
    # The true friction's levels differ by direction (±6 %): at loaded rest the bristle
    # rate is not differentiable in ω, and the central difference gives the mean of the
    # two one-sided slopes, 1 - z0/2·(1/g₊(0) - 1/g₋(0)), not LuGre's 1.
    up = act.friction.lugre_at(math.pi / 4, 0.0, +1)
    down = act.friction.lugre_at(math.pi / 4, 0.0, -1)
    z0 = 0.5 * up.fs / up.sigma0
    x0, u0 = act.holding_state(math.pi / 4, friction_torque=0.5 * up.fs)
    fwd = ct.linearize(sys, x0, u0)
    cen = linearize_central(sys, x0, u0)
    assert fwd.A[2, 1] == pytest.approx(1 - z0 / up.g(0.0), rel=1e-4)
    expected = 1 - 0.5 * z0 * (1 / up.g(0.0) - 1 / down.g(0.0))
    assert cen.A[2, 1] == pytest.approx(expected, rel=1e-6)
    assert abs(cen.A[2, 1] - 1.0) > 0.02


@pytest.mark.parametrize("v0", [0.01, 0.05, 1.0, -0.02])
def test_sliding_tf_matches_linearization(lugre_act, v0):
    # sliding_tf is the LuGre small-signal model: exact for a LuGre plant
    x0, u0 = lugre_act.sliding_state(v0)
    lin = ct.linearize(lugre_act.nlsys(), x0, u0, eps=1e-8)[0, 0]  # tau -> theta
    tf = lugre_act.sliding_tf(v0, drive=True)
    w = np.logspace(-1, 4, 11)
    np.testing.assert_allclose(lin(1j * w), tf(1j * w), rtol=1e-4)


@pytest.mark.parametrize("v0", [0.01, 0.05, 1.0, -0.02])
def test_sliding_tf_of_the_true_valve_leaves_out_the_seat(act, sys, v0):
    # The true friction depends on the angle (the seat torque decays from closed): a
    # spring that sliding_tf leaves out. It matters where the sliding loop's own
    # impedance is small (low frequency, near the Stribeck minimum), not above 10 rad/s.
    x0, u0 = act.sliding_state(v0)
    lin = ct.linearize(sys, x0, u0, eps=1e-8)[0, 0]
    tf = act.sliding_tf(v0, drive=True)
    w = np.logspace(1, 4, 7)
    np.testing.assert_allclose(lin(1j * w), tf(1j * w), rtol=3e-3)
    assert abs(lin(0.1j) / tf(0.1j) - 1) > 1e-3


def test_sliding_is_unstable_at_low_speed(act):
    assert act.stribeck_slope(0.01) < -act.damping
    assert np.max(act.sliding_tf(0.01).poles().real) > 0
    assert act.stribeck_slope(1.0) > 0
    assert np.max(act.sliding_tf(1.0).poles().real) < 1e-9


def test_nlsys_in_interconnect(act, sys):
    """A PD position loop built with ct.interconnect by signal names settles at the reference."""
    pd = ct.nlsys(
        None, lambda t, x, u, params: np.array([800.0 * (u[0] - u[1]) - 40.0 * u[2]]),
        inputs=["theta_ref", "theta", "omega"], outputs=["tau"], name="pd")
    loop = ct.interconnect([sys, pd], inplist=["pd.theta_ref", "actuator.dp"],
                           inputs=["theta_ref", "dp"], outlist=["actuator.theta"],
                           outputs=["theta"])
    T = np.linspace(0, 1.0, 201)
    res = ct.input_output_response(loop, T, [np.full_like(T, 0.9), np.full_like(T, 5e4)],
                                   X0=[0.8, 0, 0, 0], solve_ivp_method="LSODA")
    # P-control against friction: it stops inside the dead band |e| <= Fs/kp
    theta_end = np.atleast_2d(res.outputs)[0, -1]
    assert abs(theta_end - 0.9) < act.friction.fs / 800.0 + 1e-3
    op = ct.find_operating_point(loop, [0.9, 0, 0, 0], [0.9, 0.0])
    assert op.states[0] == pytest.approx(0.9, abs=1e-6)


@pytest.mark.parametrize("target", [2.0, -0.5])
def test_closed_loop_against_a_stop_stays_within_travel(act, target):
    """The SMC commanded beyond a stop pushes into it; the contact holds the disk there."""
    res = vl.simulate(act, vl.SlidingModeController(model=MODEL), target, 1.0, theta0=0.8)
    theta = res.theta
    assert np.all(np.isfinite(theta))
    assert theta.min() > act.theta_min - 2e-3 and theta.max() < act.theta_max + 2e-3
    stop = act.theta_max if target > act.theta_max else act.theta_min
    assert theta[-1] == pytest.approx(stop, abs=2e-3)


def test_the_step_with_its_constants_once_is_the_step():
    act = ValveActuator()
    plant, k = act.plant(), act.kernels
    a, b = np.array([0.5, 0.2, 1e-4, 3.0]), np.array([0.5, 0.2, 1e-4, 3.0])
    fa = k.actuator_advance(a, 40.0, 2e4, 1e-4, 10, plant)
    fb = k.actuator_advance_with(b, 40.0, 2e4, 10, plant, k.actuator_step_constants(1e-4, plant))
    assert fa == fb and np.array_equal(a, b)
