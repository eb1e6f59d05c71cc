"""Tests of valvelib.analysis.design: the SMC's gains and boundary layer for a valve file."""

import json
import math
from pathlib import Path

import control as ct
import numpy as np
import pytest

from valvelib.analysis.describing import critical_boundary_layer, loop_transfer
from valvelib.analysis.design import (
    BRISTLE_DAMPING_SHARE,
    CROSSOVER_OVER_LAMBDA,
    EDGE_STRIBECK_SPEED,
    ETA_OVER_BREAKAWAY,
    PHASE_BUDGET,
    PHI_OVER_CRITICAL,
    PRESLIDING_DEFLECTION,
    TUNING_INERTIA,
    VISCOUS_SHARE,
    PositionLoopDesign,
    datasheet_lugre,
    design_position_controller,
    design_position_loop,
    velocity_loop_crossover,
)
from valvelib.controllers.sliding_mode import SlidingModeController
from valvelib.io.valve_file import load_valve
from valvelib.models.actuator import ValveActuator
from valvelib.models.datasheet import DN100_DATASHEET
from valvelib.models.friction import DN100_LUGRE, VALVE_DN100_FRICTION

VALVES = Path(__file__).resolve().parents[2] / "examples" / "valves"
EXAMPLES = sorted(VALVES.glob("*.toml"))
PAPER = VALVES / "paper-dn100.toml"

MINIMAL = ('name = "{name}"\n[cv]\nmodel = "logistic"\na = 767.25\nb = 766.38\nx0 = 68.75\n'
           "p = 2.67\n[fluid]\ntemperature_c = 20\n")


def _valve(tmp_path, extra, name="test valve"):
    path = tmp_path / "valve.toml"
    path.write_text(MINIMAL.format(name=name) + extra)
    return load_valve(path)


@pytest.fixture(scope="module")
def designs():
    return {p.name: design_position_loop(load_valve(p)) for p in EXAMPLES}


def test_there_is_an_example_with_a_torque_log():
    assert any(load_valve(p).friction_params()["log"] is not None for p in EXAMPLES)


def test_paper_valve_gives_the_controllers_defaults(designs):
    d = designs[PAPER.name]
    default = SlidingModeController.__dataclass_fields__
    assert (d.lam, d.eta, d.phi) == (default["lam"].default, default["eta"].default,
                                     default["phi"].default) == (30.0, 60.0, 3.0)
    assert d.controller.load_gain == default["load_gain"].default == 1200.0
    assert d.crossover == pytest.approx(60.0 / 3.0 / 0.1032)
    assert d.friction_source == "datasheet"
    # the file states the tuning point's torques: typical ratios give a LuGre near the
    # DN100 shaft's, not read from it
    f = d.actuator.friction
    assert (f.fs, f.fc, f.sigma2, f.vs) == (42.0, 30.0, 6.0, 0.02)
    assert f.sigma0 == pytest.approx(3e4) and f.sigma1 == pytest.approx(70.1, abs=0.05)


def test_datasheet_lugre_of_the_datasheet_is_not_the_truth():
    ds = DN100_DATASHEET
    f = datasheet_lugre(ds.breakaway_torque, ds.running_torque)
    assert f != DN100_LUGRE
    truth = VALVE_DN100_FRICTION.observer_terms()
    for name in ("sigma0", "sigma1", "sigma2", "fc", "fs"):
        assert getattr(f, name) != pytest.approx(getattr(truth, name), rel=0.02), name


def test_paper_valve_margins_at_rest(designs):
    # measured: 7.26 dB at 76.3 rad/s, 60.6° at 17.6 rad/s, φ* = 0.197 rad/s (φ = 15 φ*)
    d = designs[PAPER.name]
    assert d.gain_margin == pytest.approx(7.26, abs=0.01)
    assert d.phase_margin == pytest.approx(60.6, abs=0.1)
    assert d.phi_star == pytest.approx(0.197, abs=0.001)
    assert not d.chatters and d.torque_headroom == pytest.approx(18.0)


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_every_example_valve_keeps_the_design_rules(designs, path):
    d = designs[path.name]
    assert isinstance(d, PositionLoopDesign)
    fs = d.actuator.friction.fs
    assert d.eta == pytest.approx(ETA_OVER_BREAKAWAY * fs, rel=5e-3) and d.eta > fs
    assert d.lam == pytest.approx(d.crossover / CROSSOVER_OVER_LAMBDA, rel=5e-3)
    assert d.crossover == pytest.approx(d.eta / d.phi / d.actuator.inertia)
    assert 150.0 < d.crossover < 250.0 and d.lam < d.crossover / 5
    assert d.phi >= PHI_OVER_CRITICAL * d.phi_star
    assert d.gain_margin > 6.0 and d.phase_margin > 55.0 and not d.chatters
    # the reported numbers are python-control's on the design model
    gm, pm, *_ = ct.stability_margins(loop_transfer(d.actuator, d.controller))
    assert d.gain_margin == pytest.approx(20 * math.log10(gm)) and d.phase_margin == pm
    assert d.phi_star == critical_boundary_layer(d.actuator, d.controller)


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_every_design_is_one_json_object_with_the_same_keys(designs, path):
    d = designs[path.name].as_dict()
    assert set(d) == set(designs[PAPER.name].as_dict())
    assert json.loads(json.dumps(d, allow_nan=False)) == d
    for key in ("lam_per_s", "eta_nm", "phi_rad_s"):
        assert isinstance(d["controller"][key], float)


def test_datasheet_fallback_is_said(designs):
    for name, d in designs.items():
        text = "\n".join(d.lines())
        if d.friction_source == "datasheet":
            assert any("no [friction].log" in n for n in d.notes), name
            assert "datasheet torques" in text
        else:
            assert d.friction_fit is not None and "identified from the torque log" in text


def test_torque_log_valve_is_designed_on_its_identified_friction(designs):
    d = designs["paper-dn100-torque-log.toml"]
    assert d.friction_source == "log"
    f = d.actuator.friction
    # the example log's identification (500 Hz, 6 levels each way) against the truth
    assert f.fs == pytest.approx(42.0, rel=0.005) and f.fc == pytest.approx(30.0, rel=0.005)
    assert f.sigma0 == pytest.approx(3.0e4, rel=0.005)
    # on the datasheet's actuator (the file gives none): 3 ms, so a lower crossover
    assert d.actuator_source == "datasheet defaults"
    assert d.actuator.drive_time_constant == DN100_DATASHEET.drive_time_constant
    assert (d.lam, d.eta, d.phi) == (25.4, 60.2, 3.67)


def test_lines_print_gains_margins_and_checks_with_units(designs):
    text = "\n".join(designs[PAPER.name].lines())
    for part in ("λ = 30 1/s", "η = 60 N·m", "φ = 3 rad/s", "gain margin 7.26 dB",
                 "phase margin 60.6°", "φ* = 0.197 rad/s", "no limit cycle predicted",
                 "kg·m²", "N·m·s/rad"):
        assert part in text, part


def test_plot_is_the_bode_plot_of_the_loop(designs):
    fig = designs[PAPER.name].plot()
    assert len(fig.axes) >= 2


def test_a_heavier_slower_valve_gets_a_lower_crossover(tmp_path):
    d = design_position_loop(_valve(tmp_path, "[actuator]\ninertia_kg_m2 = 0.5\n"
                                              "torque_limit_nm = 400\ndrive_time_constant_s = "
                                              "0.005\n[friction]\nbreakaway_nm = 150\n"
                                              "running_nm = 100\n"))
    assert d.actuator_source == "valve file"
    assert d.crossover == pytest.approx(velocity_loop_crossover(5e-3, 70.0, 1e-3), rel=5e-3)
    assert d.crossover < 150.0 and d.eta == pytest.approx(214.0)
    # the same rules keep the loop's margins at rest
    assert d.gain_margin > 6.0 and d.phase_margin > 55.0


def test_a_weak_drive_is_reported(tmp_path):
    d = design_position_loop(_valve(tmp_path, "[actuator]\ntorque_limit_nm = 80\n"))
    assert d.torque_headroom == pytest.approx(80.0 - 64.3 - 45.0)
    assert any("exceeds the drive's torque limit" in n for n in d.notes)


def test_crossover_of_the_paper_valve_spends_its_phase_budget():
    w = velocity_loop_crossover(2e-3, 70.0, 1e-3)
    assert w == pytest.approx(60.0 / 3.0 / TUNING_INERTIA)
    assert math.degrees(PHASE_BUDGET) == pytest.approx(56.07, abs=0.01)
    assert velocity_loop_crossover(1e-3, 70.0, 1e-3) > w > velocity_loop_crossover(
        4e-3, 70.0, 1e-3)


@pytest.mark.parametrize("fs, fc, j, d", [(42.0, 30.0, 0.1032, 0.1), (150.0, 100.0, 0.5, 0.2),
                                          (12.0, 9.0, 0.02, 0.05)])
def test_datasheet_lugre_keeps_the_typical_ratios(fs, fc, j, d):
    f = datasheet_lugre(fs, fc, j, d)
    assert (f.fs, f.fc) == (fs, fc)
    assert f.fs / f.sigma0 == pytest.approx(PRESLIDING_DEFLECTION)    # 1.4 mrad
    assert f.sigma2 / f.fc == pytest.approx(VISCOUS_SHARE)            # 20 % at 1 rad/s
    assert f.sigma1 / (2 * np.sqrt(f.sigma0 * j)) == pytest.approx(BRISTLE_DAMPING_SHARE)
    assert f.vs * d / 2 == pytest.approx(EDGE_STRIBECK_SPEED)         # 1 mm/s at the edge


@pytest.mark.parametrize("args, match", [
    ((42.0, 50.0), "running must be <= breakaway"),
    ((0.0, 0.0), "breakaway must be > 0"),
    ((42.0, 30.0, -1.0), "inertia must be > 0"),
])
def test_datasheet_lugre_checks_its_arguments(args, match):
    with pytest.raises(ValueError, match=match):
        datasheet_lugre(*args)


def test_a_bad_torque_log_names_the_key_and_file(tmp_path):
    (tmp_path / "torque.csv").write_text("time_s,angle_rad,torque_nm\n0,0,0\n0.001,0,0\n")
    with pytest.raises(ValueError, match=r"\[friction\]\.log: .*torque\.csv: the log is too short"):
        design_position_loop(_valve(tmp_path, '[friction]\nlog = "torque.csv"\n'))
    (tmp_path / "torque.csv").write_text("time_s,angle_rad\n0,0\n")
    with pytest.raises(ValueError, match=r"\[friction\]\.log: .*missing column torque_nm"):
        design_position_loop(_valve(tmp_path, '[friction]\nlog = "torque.csv"\n'))


def test_design_needs_a_valve_spec():
    with pytest.raises(TypeError, match="ValveSpec"):
        design_position_loop("examples/valves/paper-dn100.toml")


def test_actuator_source_is_the_valve_file_when_it_gives_the_default_values():
    d = design_position_loop(load_valve(PAPER))  # [actuator] written out with the defaults
    assert d.actuator_source == "valve file"
    assert not any("gives no other values" in note for note in d.notes)


def test_the_defaults_of_a_valve_file_are_the_datasheets_not_the_truth(tmp_path):
    d = design_position_loop(_valve(tmp_path, ""))
    ds, truth = DN100_DATASHEET, ValveActuator()
    a = d.actuator
    assert d.actuator_source == "datasheet defaults"
    assert (a.inertia, a.drive_time_constant, a.torque_limit, a.damping) == (
        ds.inertia, ds.drive_time_constant, ds.torque_limit, ds.damping)
    for name in ("inertia", "drive_time_constant", "torque_limit", "damping"):
        assert getattr(a, name) != getattr(truth, name), name
    assert (a.friction.fs, a.friction.fc) == (ds.breakaway_torque, ds.running_torque)
    assert any("DN100 datasheet's nominal" in n for n in d.notes)


def test_a_model_is_designed_by_the_same_rules(designs):
    paper = designs[PAPER.name]
    d = design_position_controller(paper.actuator, name="the paper valve's model")
    assert (d.lam, d.eta, d.phi) == (paper.lam, paper.eta, paper.phi)
    assert d.gain_margin == paper.gain_margin and d.friction_source == "commissioned"
    with pytest.raises(TypeError, match="model"):
        design_position_controller({"inertia": 0.1})
