"""Tests of valvelib.analysis.identification: LuGre parameters from noisy torque-rig data,
J and B from the drive test.

The torque rig's truth is the valve shaft's friction (:data:`VALVE_DN100_FRICTION`: LuGre
bristles with direction asymmetry, seat torque and bearing load); plain LuGre fitted at
mid travel with no flow can only recover its mean levels, :data:`DN100_LUGRE`. The errors
below are bounded by what the identification reaches against those.
"""

import ast
import dataclasses
import inspect
import math

import numpy as np
import pytest

import valvelib.analysis.identification as identification
from valvelib.analysis.identification import (
    LAG_STARTS,
    DriveFit,
    LuGreFit,
    StribeckPoints,
    fit_stribeck,
    identify_drive,
    identify_lugre,
    stribeck_points,
)
from valvelib.models.actuator import ValveActuator
from valvelib.models.friction import DN100_LUGRE, VALVE_DN100_FRICTION, LuGre
from valvelib.models.instruments import RIG_PHASES, DriveRecord
from valvelib.rigs.drive_test import DriveTest
from valvelib.rigs.population import population
from valvelib.rigs.torque_rig import FrictionProgramme, TorqueRig
from valvelib.sim.commissioning import rig_seed

_PHASE = {name: i for i, name in enumerate(RIG_PHASES)}

STATIC = ("fc", "fs", "vs", "sigma2")
DYNAMIC = ("sigma0", "sigma1")


@pytest.fixture(scope="module")
def experiment():
    return TorqueRig().run(seed=2012)


@pytest.fixture(scope="module")
def fit(experiment):
    return identify_lugre(experiment)


def test_static_parameters_within_three_percent_of_the_mean_levels(fit):
    # the rig runs at mid travel without flow: the fit sees the mean of the two
    # directions' levels, DN100_LUGRE (reached: Fc, Fs 0.3 %, σ2 0.7 %, vs 2.5 %)
    err = fit.relative_error(DN100_LUGRE)
    for k in STATIC:
        assert err[k] < 0.03, (k, err[k])


def test_dynamic_parameters_within_what_the_rig_resolves(fit):
    # σ0 within 4 % (reached 2.4 %), σ1 within 20 % (reached 13 %; 11-24 % over seeds 0-7:
    # the unit's filter corner is only known to ±10 %)
    err = fit.relative_error(DN100_LUGRE)
    assert err["sigma0"] < 0.04, err["sigma0"]
    assert err["sigma1"] < 0.20, err["sigma1"]


def test_fit_quality_and_standard_errors(fit):
    assert isinstance(fit, LuGreFit)
    # the symmetric Stribeck curve cannot follow the ±6 % direction asymmetry (R² 0.9968)
    assert 0.995 < fit.r_squared < 0.999
    assert fit.r_squared_dynamic > 0.999
    assert fit.residuals.shape == fit.points.velocity.shape
    est = fit.lugre.as_dict()
    for k, se in fit.stderr.items():
        assert np.isfinite(se) and se > 0, k
    for k in ("sigma0", "sigma1", "fc", "fs"):
        assert fit.stderr[k] < 0.05 * est[k], k
    # the misfit of the asymmetry inflates those of the curve's shape (15 %, 39 %)
    assert fit.stderr["vs"] < 0.2 * est["vs"]
    assert fit.stderr["sigma2"] < 0.5 * est["sigma2"]


def test_stribeck_residuals_are_the_direction_asymmetry(fit):
    # An odd Stribeck curve fitted to opening levels ×1.06 and closing ×0.94 leaves the
    # even part: a residual of +a·F_ss(|v|) at every speed, in both directions.
    a = VALVE_DN100_FRICTION.asymmetry
    even = a * fit.lugre.steady_state_force(np.abs(fit.points.velocity))
    assert fit.residuals.min() > 1.0
    np.testing.assert_allclose(fit.residuals, even, atol=0.5)


def test_the_seat_and_the_bearing_load_are_absent_from_the_identified_lugre(fit):
    truth, lugre = VALVE_DN100_FRICTION, fit.lugre
    assert isinstance(lugre, LuGre) and not hasattr(lugre, "seat_torque")
    # out of the seat the true valve needs 77.5 N·m, the identified model 42 N·m
    assert truth.breakaway_torque(theta=0.0) - lugre.breakaway_torque() > 30.0
    # the bearing load at 176 kPa adds 2.1 N·m to the truth, nothing to the LuGre
    assert lugre.steady_state_force(0.5, dp=176e3) == lugre.steady_state_force(0.5)
    assert truth.steady_state_force(0.5, dp=176e3) - truth.steady_state_force(0.5) > 2.0
    # and each direction's level is off by the asymmetry (6 %), their mean is not
    assert lugre.fs == pytest.approx(truth.lugre_at(direction=+1).fs / 1.06, rel=0.01)
    assert abs(lugre.fs / truth.lugre_at(direction=+1).fs - 1) > 0.04


def test_identifies_a_different_valve():
    # The fit reads nothing but the record: another rig's friction comes out instead.
    other = LuGre(sigma0=1.5e4, sigma1=40.0, sigma2=3.0, fc=15.0, fs=25.0, vs=0.04)
    fit = identify_lugre(TorqueRig(friction=other).run(seed=1))
    err = fit.relative_error(other)
    assert max(err[k] for k in STATIC) < 0.05
    assert max(err[k] for k in DYNAMIC) < 0.20


def test_sensor_bandwidth_must_be_modelled(experiment, fit):
    # Ignoring the torque channel's 200 Hz filter moves the bristle damping by a quarter
    # (79 -> 59 N·m·s/rad); σ0 and the static levels do not depend on it.
    naive = identify_lugre(dataclasses.replace(experiment, torque_bandwidth=1e9))
    assert naive.lugre.sigma1 < 0.8 * fit.lugre.sigma1
    assert naive.lugre.sigma0 == pytest.approx(fit.lugre.sigma0, rel=1e-3)
    assert naive.lugre.fs == fit.lugre.fs


def test_identification_is_deterministic(experiment, fit):
    again = identify_lugre(experiment)
    assert again.lugre == fit.lugre


def _replace(exp, **arrays):
    return dataclasses.replace(exp, **arrays)


def test_nan_torque_raises(experiment):
    tq = experiment.torque.copy()
    tq[100] = np.nan
    with pytest.raises(ValueError, match="torque"):
        identify_lugre(_replace(experiment, torque=tq))


def test_non_increasing_time_raises(experiment):
    t = experiment.time.copy()
    t[10] = t[9]
    with pytest.raises(ValueError, match="time"):
        identify_lugre(_replace(experiment, time=t))


def test_one_direction_only_raises(experiment):
    phase = experiment.phase.copy()
    phase[(experiment.velocity_command < 0) & experiment.mask("stribeck")] = _PHASE["rest"]
    with pytest.raises(ValueError, match="both directions"):
        identify_lugre(_replace(experiment, phase=phase))


def test_too_few_velocity_levels_raises():
    prog = FrictionProgramme(stribeck_velocities=(0.01, 0.1, 0.5), presliding_amplitudes=(1e-3,),
                             breakaway_velocities=(0.01,))
    with pytest.raises(ValueError, match="too few velocity levels"):
        identify_lugre(TorqueRig().run(prog, seed=0))


def test_missing_presliding_data_raises(experiment):
    phase = experiment.phase.copy()
    phase[experiment.mask("reset", "presliding", "breakaway")] = _PHASE["rest"]
    with pytest.raises(ValueError, match="presliding"):
        identify_lugre(_replace(experiment, phase=phase))


def test_no_plateau_raises(experiment):
    phase = np.full_like(experiment.phase, _PHASE["rest"])
    with pytest.raises(ValueError, match="plateau"):
        stribeck_points(_replace(experiment, phase=phase))


def test_wrong_type_raises():
    with pytest.raises(TypeError, match="TorqueExperiment"):
        identify_lugre({"time": [0, 1]})


def test_wrong_type_names_the_module_of_the_experiment_class():
    with pytest.raises(TypeError, match=r"valvelib\.models\.instruments\.TorqueExperiment"):
        identify_lugre(None)


def test_stribeck_fit_uses_the_friction_models_curve():
    v = np.linspace(-0.1, 0.1, 20001)
    curve = LuGre(sigma0=1.0, sigma1=1.0, sigma2=6.0, fc=30.0, fs=42.0, vs=0.02)
    assert np.array_equal(identification._stribeck_model(v, 30.0, 42.0, 0.02, 6.0),
                          curve.steady_state_force(v))


def test_stribeck_fit_on_exact_points_is_exact():
    true = DN100_LUGRE
    v = np.concatenate([-np.geomspace(0.003, 1, 10), np.geomspace(0.003, 1, 10)])
    points = StribeckPoints(v, true.steady_state_force(v), np.zeros_like(v), np.ones_like(v))
    params, _, r2, res = fit_stribeck(points)
    for k in STATIC:
        assert params[k] == pytest.approx(getattr(true, k), rel=1e-6)
    assert r2 == pytest.approx(1.0)
    assert np.max(np.abs(res)) < 1e-6


# -- what the identification may read -----------------------------------------------------
def _names_used(module):
    tree = ast.parse(inspect.getsource(module))
    imported, used = set(), set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            imported.add("." * node.level + (node.module or ""))
            used.update(a.name for a in node.names)
        elif isinstance(node, ast.Import):
            imported.update(a.name for a in node.names)
        elif isinstance(node, ast.Name):
            used.add(node.id)
        elif isinstance(node, ast.Attribute):
            used.add(node.attr)
    return imported, used


def test_identification_shares_no_code_with_the_rigs_truth():
    imported, used = _names_used(identification)
    assert not [m for m in imported if "rigs" in m], imported
    forbidden = {"lugre_step", "first_order_response", "eq6_relaxation_fast", "lugre_advance"}
    assert not used & forbidden, used & forbidden
    assert not [n for n in used if n.startswith("valve_shaft")]
    # from the friction module only the LuGre class it returns and the equations (g(v) of
    # Eq. 7, the Stribeck curve), none of the simulation's integrators
    friction_names = set()
    for node in ast.walk(ast.parse(inspect.getsource(identification))):
        if isinstance(node, ast.ImportFrom) and "models.friction" in (node.module or ""):
            friction_names.update(a.name for a in node.names)
    assert friction_names <= {"FrictionModel", "LuGre", "eq7_g", "stribeck_curve_ufunc"}


# -- the drive test: J and B --------------------------------------------------------------
@pytest.fixture(scope="module")
def drive_record():
    return DriveTest().run(seed=3)


@pytest.fixture(scope="module")
def drive_fit(drive_record, fit):
    return identify_drive(drive_record, fit.lugre)


def test_drive_inertia_within_half_a_percent(drive_fit):
    truth = ValveActuator()
    assert isinstance(drive_fit, DriveFit)
    # J: reached 0.03-0.6 % (true lags 1-8 ms, seeds 0-3)
    assert drive_fit.inertia == pytest.approx(truth.inertia, rel=5e-3)
    assert drive_fit.stderr["inertia"] < 5e-3 * drive_fit.inertia
    assert drive_fit.r_squared > 0.999 and drive_fit.n_samples > 200


@pytest.mark.parametrize("lag", [1e-3, 4e-3, 8e-3])
def test_drive_lag_is_identified_not_assumed(fit, lag):
    # the datasheet says 3 ms: only the starting guess; reached within 1.5 % (seeds 0-3)
    rec = DriveTest(actuator=ValveActuator(drive_time_constant=lag)).run(seed=3)
    assert rec.drive_time_constant == 3e-3
    drive = identify_drive(rec, fit.lugre)
    assert drive.drive_time_constant == pytest.approx(lag, rel=0.2)
    assert drive.drive_time_constant == pytest.approx(lag, rel=0.03)
    assert drive.stderr["drive_time_constant"] < 0.05 * lag


def test_drive_lag_of_a_valve_whose_stribeck_curve_is_not_gaussian(fit):
    # δ = 0.6 against the identified LuGre's 2: the fit stops where the disk slows into
    # the Stribeck region, so the shape stays out of it (reached 0.8 %)
    shaft = VALVE_DN100_FRICTION.perturbed(stribeck_exponent=0.3)
    plant = ValveActuator(friction=shaft, drive_time_constant=5e-3)
    drive = identify_drive(DriveTest(actuator=plant).run(seed=3), fit.lugre)
    assert drive.drive_time_constant == pytest.approx(5e-3, rel=0.05)
    assert drive.inertia == pytest.approx(plant.inertia, rel=0.02)


def test_drive_damping_and_offset_carry_the_friction_models_error(drive_fit):
    # B with the friction's σ2 make the viscous torque (0.53 against the drive's 0.5
    # N·m·s/rad); the constant torque absorbs the direction asymmetry's even part,
    # a·F_c = 0.06·30 = 1.8 N·m; σ1 as the moves show it, near the shaft's 70 N·m·s/rad
    # where the torque rig reads 85
    assert drive_fit.damping == pytest.approx(ValveActuator().damping, rel=0.15)
    assert drive_fit.torque_offset == pytest.approx(
        VALVE_DN100_FRICTION.asymmetry * DN100_LUGRE.fc, rel=0.1)
    assert abs(drive_fit.coulomb_correction) < 0.5
    assert drive_fit.bristle_damping == pytest.approx(VALVE_DN100_FRICTION.sigma1, rel=0.1)


def test_drive_identification_reads_nothing_but_the_record(drive_record, fit):
    # a drive train twice as heavy comes out twice as heavy
    heavy = ValveActuator(inertia=2 * ValveActuator().inertia)
    rec = DriveTest(actuator=heavy).run(seed=3)
    assert identify_drive(rec, fit.lugre).inertia == pytest.approx(heavy.inertia, rel=5e-3)
    assert identify_drive(drive_record, fit.lugre).inertia == pytest.approx(
        ValveActuator().inertia, rel=5e-3)
    # the datasheet's lag in the record is a starting guess, not the answer
    guessed = dataclasses.replace(drive_record, drive_time_constant=6e-3)
    assert identify_drive(guessed, fit.lugre).drive_time_constant == pytest.approx(
        ValveActuator().drive_time_constant, rel=0.03)


def _record(rec, **arrays):
    return dataclasses.replace(rec, **arrays)


@pytest.mark.parametrize("change, match", [
    (lambda r: {"angle": np.where(np.arange(len(r)) == 50, np.nan, r.angle)}, "record.angle"),
    (lambda r: {"torque_command": np.full(len(r), np.inf)}, "record.torque_command"),
])
def test_identify_drive_rejects_non_finite_records(drive_record, fit, change, match):
    with pytest.raises(ValueError, match=match):
        identify_drive(_record(drive_record, **change(drive_record)), fit.lugre)


@pytest.mark.parametrize("kwargs, match", [
    ({"window": 10}, "window"),
    ({"window": 3}, "window"),
    ({"min_speed": -1.0}, "min_speed"),
    ({"min_speed": 50.0}, "sliding samples"),
    ({"substeps": 0}, "substeps"),
])
def test_identify_drive_rejects_bad_arguments_naming_them(drive_record, fit, kwargs, match):
    with pytest.raises(ValueError, match=match):
        identify_drive(drive_record, fit.lugre, **kwargs)


def test_identify_drive_rejects_a_short_record_and_wrong_types(drive_record, fit):
    r = drive_record
    short = DriveRecord(time=r.time[:50], torque_command=r.torque_command[:50],
                        angle=r.angle[:50], sample_time=r.sample_time,
                        drive_time_constant=r.drive_time_constant, torque_limit=r.torque_limit)
    with pytest.raises(ValueError, match="record"):
        identify_drive(short, fit.lugre)
    with pytest.raises(TypeError, match="record"):
        identify_drive({"angle": drive_record.angle}, fit.lugre)
    with pytest.raises(TypeError, match="friction"):
        identify_drive(drive_record, {"fs": 42.0, "fc": 30.0})   # not a friction model
    assert math.isfinite(identify_drive(drive_record, fit.lugre).damping)


def test_the_fits_plot_themselves(fit):
    from matplotlib.figure import Figure

    assert isinstance(fit.plot(), Figure)
    assert len(fit.plot(truth=VALVE_DN100_FRICTION).axes[0].lines) > len(fit.plot().axes[0].lines)
    record = DriveTest(cycles=1).run(seed=2)
    drive = identify_drive(record, fit.lugre)
    assert isinstance(drive.plot(record), Figure)


def test_a_friction_truth_that_is_not_lugre_still_gives_positive_bristle_damping():
    """A plant whose seat and Stribeck shape pull the unconstrained σ1 below zero."""
    from valvelib.analysis.identification import SIGMA1_FLOOR
    from valvelib.rigs.population import population
    from valvelib.sim.commissioning import rig_seed

    plant = population(50, 0)[20]
    fit = identify_lugre(plant.torque_rig().run(seed=rig_seed(20, "torque_rig")))
    assert fit.lugre.sigma1 >= SIGMA1_FLOOR * fit.lugre.sigma0 > 0


def test_a_drive_lag_a_third_of_the_datasheets_is_found_not_a_local_minimum():
    # plant 21 of population(22, 0): a 1.02 ms drive against the datasheet's 3 ms; one
    # start from 3 ms stopped at 6.2 ms with J at half its value (reached 1.1 %, 0.2 %)
    plant = population(22, 0)[21]
    torque = plant.torque_rig().run(seed=rig_seed(21, "torque_rig"))
    lugre = identify_lugre(torque).lugre
    rec = plant.drive_test().run(seed=rig_seed(21, "drive_test"))
    assert rec.drive_time_constant == 3e-3
    assert len(LAG_STARTS) >= 3 and LAG_STARTS[0] == 1.0
    drive = identify_drive(rec, lugre)
    truth = plant.actuator
    assert drive.drive_time_constant == pytest.approx(truth.drive_time_constant, rel=0.03)
    assert drive.inertia == pytest.approx(truth.inertia, rel=0.01)
