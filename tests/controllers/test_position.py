"""Tests of the position controllers (the protocol, the SMC with LuGre observer, the PID)."""

import math

import control as ct
import numpy as np
import pytest

from valvelib.controllers import sliding_mode
from valvelib.controllers.pid import PID_MEMORY, PID_PARAMETERS, PIDController
from valvelib.controllers.position import COMMON_MEMORY, PositionController
from valvelib.controllers.sliding_mode import (
    SMC_MEMORY,
    SMC_PARAMETERS,
    SlidingModeController,
    smc_compensation,
)
from valvelib.models.instruments import AngleSensor
from valvelib.sim.commissioning import commissioned_actuator

#: The nominal model the controllers are built on: the commissioned paper valve.
MODEL = commissioned_actuator(0)


@pytest.fixture(scope="module")
def smc():
    return SlidingModeController(model=MODEL)


@pytest.fixture(scope="module")
def pid():
    return PIDController(model=MODEL)


CONTROLLERS = {
    "smc+lugre": lambda **kw: SlidingModeController(**{"model": MODEL, **kw}),
    "smc": lambda **kw: SlidingModeController(**{"model": MODEL, "friction_compensation": False,
                                                 **kw}),
    "pid": lambda **kw: PIDController(**{"model": MODEL, **kw}),
}


def run_open(controller, ys, r=0.5):
    """Feed a sequence of measurements; return the commands and the final memory."""
    cp, cm = controller.params(), controller.initial_memory()
    update = type(controller).update
    taus = np.array([update(float(y), r, 0.0, 0.0, cp, cm) for y in ys])
    return taus, cm[0]


# -- shape of the kernel interface ----------------------------------------------------
@pytest.mark.parametrize("name", CONTROLLERS)
def test_params_and_memory_are_their_blocks_records(name):
    c = CONTROLLERS[name]()
    assert isinstance(c, PositionController)
    params, memory = (PID_PARAMETERS, PID_MEMORY) if name == "pid" else (SMC_PARAMETERS,
                                                                         SMC_MEMORY)
    assert c.params().dtype == params.dtype and c.params().shape == (1,)
    assert c.initial_memory().dtype == memory.dtype
    assert {f.name for f in COMMON_MEMORY} <= set(memory.names)


def test_smc_params_record_holds_every_field():
    c = SlidingModeController(model=MODEL, lam=31.0, eta=61.0, phi=2.5, observer_gain=9.0,
                              load_gain=500.0, kappa=0.7)
    rec = c.params()[0]
    expected = {"ts": c.Ts, "torque_limit": c.torque_limit, "lam": 31.0, "eta": 61.0,
                "phi": 2.5, "inertia": c.inertia, "damping": c.damping, "compensation": 1.0,
                "observer_gain": 9.0, "load_gain": 500.0, "kappa": 0.7,
                "alpha": math.exp(-2 * math.pi * c.velocity_filter_cutoff * c.Ts),
                **{k: getattr(c.friction, k) for k in ("sigma0", "sigma1", "sigma2", "fc",
                                                        "fs", "vs")}}
    assert set(expected) == set(SMC_PARAMETERS.names)
    for name, value in expected.items():
        assert rec[name] == pytest.approx(value, rel=1e-15), name


def test_pid_params_record_holds_every_field():
    c = PIDController(model=MODEL, kp=500.0, ki=1500.0, kd=20.0, anti_windup="clamping")
    rec = c.params()[0]
    expected = {"ts": c.Ts, "torque_limit": c.torque_limit, "kp": 500.0, "ki": 1500.0,
                "kd": 20.0, "kt": c.tracking_gain, "anti_windup": 2.0,
                "alpha": math.exp(-2 * math.pi * c.velocity_filter_cutoff * c.Ts)}
    assert set(expected) == set(PID_PARAMETERS.names)
    for name, value in expected.items():
        assert rec[name] == pytest.approx(value, rel=1e-15), name


# -- bad parameters -------------------------------------------------------------------
@pytest.mark.parametrize(
    "make",
    [
        lambda: SlidingModeController(model=MODEL, Ts=0.0),
        lambda: SlidingModeController(model=MODEL, Ts=-1e-3),
        lambda: SlidingModeController(model=MODEL, lam=np.nan),
        lambda: SlidingModeController(model=MODEL, eta=np.inf),
        lambda: SlidingModeController(model=MODEL, phi=0.0),
        lambda: SlidingModeController(model=MODEL, observer_gain=-1.0),
        lambda: SlidingModeController(model=MODEL, velocity_filter_cutoff=600.0),  # > Nyquist
        lambda: SlidingModeController(model=MODEL, torque_limit=0.0),
        lambda: PIDController(model=MODEL, kp=0.0),
        lambda: PIDController(model=MODEL, ki=np.nan),
        lambda: PIDController(model=MODEL, kd=-1.0),
        lambda: PIDController(model=MODEL, Ts=0.0),
        lambda: PIDController(model=MODEL, anti_windup="magic"),
        lambda: AngleSensor(resolution=-1e-4),
        lambda: AngleSensor(noise_std=np.nan),
    ],
    ids=["Ts=0", "Ts<0", "lam-nan", "eta-inf", "phi=0", "k<0", "cutoff>nyquist",
         "torque_limit=0", "kp=0", "ki-nan", "kd<0", "pid-Ts=0", "anti_windup",
         "resolution<0", "noise-nan"],
)
def test_bad_parameters_raise_value_error(make):
    with pytest.raises(ValueError):
        make()


def test_model_without_nominal_parameters_is_a_type_error():
    with pytest.raises(TypeError, match="model"):
        SlidingModeController(model={"inertia": 0.1})


# -- the laws -------------------------------------------------------------------------
def test_smc_inside_boundary_layer_is_the_documented_pd(smc):
    plain = SlidingModeController(model=MODEL, friction_compensation=False)
    e = -0.01  # measured 0.49, reference 0.5: s = λ·e, well inside the layer
    tau, _ = plain.step(0.49, 0.5)
    kp, _ = plain.pd_gains()
    assert abs(plain.lam * e) < plain.phi
    assert tau == pytest.approx(-kp * e)


def test_pid_first_sample_is_proportional(pid):
    tau, _ = pid.step(0.49, 0.5)
    assert tau == pytest.approx(pid.kp * 0.01)


@pytest.mark.parametrize("name", CONTROLLERS)
def test_command_saturates_at_torque_limit(name):
    c = CONTROLLERS[name](torque_limit=50.0)  # below the SMC's switching gain η = 60 N·m
    taus, cm = run_open(c, np.full(200, -1.0), r=1.0)  # 2 rad error, far outside
    assert np.all(np.abs(taus) <= c.torque_limit)
    assert taus[-1] == pytest.approx(c.torque_limit)
    assert cm["saturated"] == 1.0


def test_back_calculation_keeps_the_integrator_bounded_while_saturated():
    ys = np.zeros(2000)  # constant 0.5 rad error for 2 s, command saturated throughout
    _, m_none = run_open(PIDController(model=MODEL, anti_windup="none"), ys)
    _, m_back = run_open(PIDController(model=MODEL, anti_windup="back_calculation"), ys)
    _, m_clamp = run_open(PIDController(model=MODEL, anti_windup="clamping"), ys)
    lim = PIDController(model=MODEL).torque_limit
    assert m_none["integral"] == pytest.approx(2000.0 * 0.5 * 2.0, rel=1e-3)  # wound up
    assert abs(m_back["integral"]) < lim  # settles where kp·e + I ≈ the limit
    assert m_clamp["integral"] == pytest.approx(0.0)  # never integrated (e, u same sign)


@pytest.mark.parametrize("name", CONTROLLERS)
def test_nan_measurement_is_held_and_flagged(name):
    c = CONTROLLERS[name]()
    ys = np.r_[np.full(20, 0.45), np.nan, np.nan, np.inf, np.full(5, 0.45)]
    taus, cm = run_open(c, ys)
    cp, mem = c.params(), c.initial_memory()
    flags = []
    for y in ys:
        type(c).update(float(y), 0.5, 0.0, 0.0, cp, mem)
        flags.append(mem[0]["invalid"])
        if not math.isfinite(y):
            assert mem[0]["y_last"] == 0.45  # the last valid reading is held
    assert np.all(np.isfinite(taus))
    assert flags[20:23] == [1.0, 1.0, 1.0] and flags[23] == 0.0


def test_no_valid_sample_yet_commands_zero(smc):
    taus, cm = run_open(smc, [np.nan, np.nan])
    assert np.all(taus == 0.0) and cm["invalid"] == 1.0


def test_observer_integrates_a_persistent_error(smc):
    # At rest with a constant error the bristle observer's −k·e term builds up ẑ
    # (Canudas de Wit et al. 1995): the compensation grows and removes the offset.
    taus, cm = run_open(smc, np.full(300, 0.495))
    assert cm["zhat"] > 0.0
    assert taus[-1] > taus[0]


def test_encoder_quantizes_to_its_resolution():
    enc = AngleSensor()
    y = enc.read(np.linspace(0.1, 1.4, 50), np.random.default_rng(1))
    counts = y / enc.resolution
    assert np.allclose(counts, np.round(counts), atol=1e-9)
    assert np.max(np.abs(y - np.linspace(0.1, 1.4, 50))) < 4 * enc.resolution


# -- python-control faces -------------------------------------------------------------
@pytest.mark.parametrize("name", CONTROLLERS)
def test_nlsys_signal_names(name):
    sys = CONTROLLERS[name]().nlsys()
    assert sys.input_labels == ["theta_ref", "omega_ref", "alpha_ref", "theta"]
    assert sys.output_labels == ["tau"]
    assert sys.isctime()


@pytest.mark.parametrize("name", CONTROLLERS)
def test_linear_equivalent_matches_linearized_nlsys(name):
    c = CONTROLLERS[name]()
    theta0 = 0.6
    x0 = c.initial_state(theta0)
    u0 = [theta0, 0.0, 0.0, theta0]
    lin = ct.linearize(c.nlsys(), x0, u0)
    # from the measured angle θ to τ is −C(s) (e_r = θ_ref − θ)
    g_theta = lin[0, 3]
    c_lin = c.linear_equivalent()
    for w in (0.3, 10.0, 200.0, 3000.0):
        assert complex(ct.evalfr(g_theta, 1j * w)) == pytest.approx(
            -complex(ct.evalfr(c_lin, 1j * w)), rel=1e-4
        )


def test_pid_linear_equivalent_is_pid_with_filtered_derivative(pid):
    c = pid.linear_equivalent()
    w = 5.0
    tf = pid.filter_time_constant
    expected = pid.kp + pid.ki / (1j * w) + pid.kd * 1j * w / (tf * 1j * w + 1)
    assert complex(ct.evalfr(c, 1j * w)) == pytest.approx(expected)
    assert c.input_labels == ["e"] and c.output_labels == ["tau"]


def test_controllers_are_deterministic():
    ys = np.linspace(0.3, 0.5, 100)
    a, _ = run_open(SlidingModeController(model=MODEL), ys)
    b, _ = run_open(SlidingModeController(model=MODEL), ys)
    assert np.array_equal(a, b)


# -- κ: the fraction of the bristle force compensated from the observer ------------------
@pytest.mark.parametrize("bad", [0.0, -0.5, 1.5, float("nan"), float("inf")])
def test_kappa_must_be_within_zero_and_one(bad):
    with pytest.raises(ValueError, match="kappa"):
        SlidingModeController(model=MODEL, kappa=bad)


@pytest.mark.parametrize("bad", [0.0, -0.5, 1.5])
def test_kappa_error_gives_the_range_zero_to_one(bad):
    with pytest.raises(ValueError, match=r"kappa must be within \(0, 1\] \[-\]"):
        SlidingModeController(model=MODEL, kappa=bad)


def test_kappa_one_is_the_full_observer_compensation():
    assert SlidingModeController(model=MODEL, kappa=1.0).kappa == 1.0
    assert SlidingModeController(model=MODEL).kappa == 0.5
    assert SlidingModeController(model=MODEL).as_dict()["kappa"] == 0.5


@pytest.mark.parametrize("seed", [0, 1])
def test_nominal_loop_margins_of_the_commissioned_smc(seed):
    from valvelib.analysis.describing import loop_transfer
    from valvelib.sim.commissioning import commission_valve

    model = commission_valve(seed).actuator
    loop = loop_transfer(model, SlidingModeController(model=model))
    gm, pm, *_ = ct.stability_margins(loop)
    # reached 7.1 dB and 62.5°
    assert 20 * math.log10(gm) >= 6.0
    assert pm >= 30.0
    assert np.all(ct.feedback(loop, 1).poles().real < 0)
    # the full observer compensation (κ = 1) cancels the presliding spring: 0.5 dB
    full = loop_transfer(model, SlidingModeController(model=model, kappa=1.0))
    assert 20 * math.log10(ct.stability_margins(full)[0]) < 1.0


def test_the_docstring_quotes_the_margin_of_the_full_compensation():
    from valvelib.analysis.describing import loop_transfer
    from valvelib.sim.commissioning import commission_valve

    model = commission_valve(0).actuator
    full = loop_transfer(model, SlidingModeController(model=model, kappa=1.0))
    assert 20 * math.log10(ct.stability_margins(full)[0]) == pytest.approx(0.6, abs=0.05)
    assert "about 0.6 dB of gain margin" in " ".join(sliding_mode.__doc__.split())


# -- F̂: Eq. 5 on the observer's and the reference's bristle states ------------------------
def test_compensation_blends_eq5_of_the_observer_and_the_reference():
    from valvelib.models.friction.cores import eq5_friction

    s0, s1, s2 = 3e4, 70.0, 6.0
    zh, zhd, zr, zrd, w = 1e-4, 0.02, -3e-4, 0.01, 0.05
    observer, reference = eq5_friction(zh, zhd, w, s0, s1, s2), eq5_friction(zr, zrd, w, s0, s1, s2)
    assert smc_compensation(1.0, zh, zhd, zr, zrd, w, s0, s1, s2) == observer
    assert smc_compensation(0.0, zh, zhd, zr, zrd, w, s0, s1, s2) == reference
    assert smc_compensation(0.25, zh, zhd, zr, zrd, w, s0, s1, s2) == pytest.approx(
        0.25 * observer + 0.75 * reference, rel=1e-14)


def test_continuous_twin_compensates_with_the_kernels_function(monkeypatch):
    calls = []

    def spy(*args):
        calls.append(args)
        return smc_compensation(*args)

    monkeypatch.setattr(sliding_mode, "smc_compensation", spy)
    smc = SlidingModeController(model=MODEL)
    x = np.array([0.5, 0.0, 1e-4, -2e-4])
    tau = smc.nlsys().output(0.0, x, np.array([0.5, 0.1, 0.0, 0.5]))[0]
    assert len(calls) == 1
    kap, zh, _, zr, _, w, *sig = calls[0]
    assert (kap, zh, zr, w) == (smc.kappa, 1e-4, -2e-4, 0.0)
    assert sig == [smc.friction.sigma0, smc.friction.sigma1, smc.friction.sigma2]
    assert np.isfinite(tau)


# -- the protocol's conformance helper -----------------------------------------------------
@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_the_package_controllers_conform(name):
    from valvelib.controllers.position import check_position_controller

    c = CONTROLLERS[name]()
    assert check_position_controller(c) is c


def test_a_controller_without_kernel_or_blocks_is_told_everything_it_lacks():
    from valvelib.controllers.position import PositionController, check_position_controller
    from valvelib.core.conformance import ConformanceError

    class Sketch(PositionController):
        Ts = 0.0

    with pytest.raises(ConformanceError) as err:
        check_position_controller(Sketch())
    for word in ("update kernel", "PARAMETERS", "MEMORY", "Ts must be", "torque_limit",
                 "angle_sensor"):
        assert word in str(err.value), word
