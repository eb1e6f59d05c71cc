"""Tests of valvelib.report.rerun: recording, read-back, determinism, failure safety, CLI."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import valvelib as vl
from valvelib.cli import main as cli_main
from valvelib.core.results import RunResult
from valvelib.report import rerun as rec_mod
from valvelib.report.rerun import blueprint as rec_blueprint
from valvelib.report.rerun import style as rec_style
from valvelib.report.rerun import viewer as rec_viewer
from valvelib.report.rerun import write as rec_write
from valvelib.sim.commissioning import commissioned_actuator

#: The nominal model the controllers are built on: the commissioned paper valve.
MODEL = commissioned_actuator(0)

STANDARD = {
    "position/theta": "rad",
    "position/theta_ref": "rad",
    "position/omega": "rad/s",
    "friction/torque": "N·m",
    "friction/z": "rad",
    "friction/z_hat": "rad",
    "control/tau": "N·m",
    "control/s": "rad/s",
    "flow/measured": "m³/s",
    "flow/predicted": "m³/s",
    "flow/setpoint": "m³/s",
    "pressure/p1": "Pa",
    "pressure/p2": "Pa",
    "pressure/dp": "Pa",
}


def make_result(n=2001, seed=7, scenario="unit-step"):
    """A RunResult with every standard signal (seeded noise) and two fault flags."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 1e-3  # 1 kHz control period [s]; 0.003 s is not a float multiple
    result = RunResult(
        time=t,
        scenario=scenario,
        params={
            "seed": seed,
            "controller": {"lambda": 40.0, "k": 2.5, "phi": 0.01},
            "friction": {"sigma0": 1e4, "fc": 1.2, "fs": [1.5, 1.6]},
            "note": None,
        },
    )
    for i, (path, unit) in enumerate(STANDARD.items()):
        result.add_signal(path, np.sin(t * (i + 1)) + 1e-3 * rng.standard_normal(n), unit)
    result.flags["dropout"] = (t >= 0.5) & (t < 0.75)
    result.flags["unreachable_setpoint"] = t >= 1.9
    return result


@pytest.fixture(scope="module")
def result():
    return make_result()


@pytest.fixture(scope="module")
def recorded(result, tmp_path_factory):
    return vl.record_run(result, tmp_path_factory.mktemp("rec") / "unit-step.rrd")


@pytest.fixture(scope="module")
def readback(recorded):
    return vl.read_recording(recorded)


def view_names(blueprint):
    """Names of every view in a blueprint, depth first."""
    out = []

    def walk(node):
        contents = getattr(node, "contents", None)
        if isinstance(contents, (list, tuple)) and contents and not isinstance(contents[0], str):
            for child in contents:
                walk(child)
        else:
            out.append(node.name)

    walk(blueprint.root_container)
    return out


# ----------------------------------------------------------------------------- file format


def test_recorded_file_passes_rrd_verify(recorded):
    ok, out = vl.report.verify_recording(recorded)
    assert ok, out


def test_record_run_returns_absolute_rrd_path(recorded):
    assert recorded.is_absolute() and recorded.suffix == ".rrd" and recorded.stat().st_size > 0


def test_readback_holds_every_signal_entity(readback, result):
    assert set(readback["signals"]) == set(result.signals)


@pytest.mark.parametrize("path", sorted(STANDARD))
def test_readback_signal_has_same_samples_and_values(readback, result, path):
    t, v = readback["signals"][path]
    assert v.size == result.time.size
    np.testing.assert_array_equal(v, result[path])
    np.testing.assert_allclose(t, result.time, rtol=0, atol=0.5e-9)  # ns timeline, rounded


def test_nan_samples_round_trip_and_still_compare_equal(tmp_path):
    r = RunResult(time=np.arange(6) * 0.1)
    r.add_signal("position/theta_measured", [0.0, 0.1, np.nan, np.nan, 0.4, 0.5], "rad")
    r.add_signal("flow/measured", np.full(6, np.nan), "m³/s")
    a, b = (vl.record_run(r, tmp_path / d / "dropout.rrd") for d in ("a", "b"))
    back = vl.read_recording(a)["signals"]
    np.testing.assert_array_equal(back["position/theta_measured"][1], r["position/theta_measured"])
    assert back["flow/measured"][1].size == 6 and np.all(np.isnan(back["flow/measured"][1]))
    ok, out = vl.report.compare_recordings(a, b)
    assert ok, out


def test_sim_time_is_rounded_not_truncated(readback):
    t, _ = readback["signals"]["position/theta"]
    assert round(t[3] * 1e9) == 3_000_000  # 3e-3 * 1e9 = 2999999.9999999995


@pytest.mark.parametrize("flag", ["dropout", "unreachable_setpoint"])
def test_readback_flag_series_matches(readback, result, flag):
    t, v = readback["flags"][flag]
    assert v.size == result.time.size
    np.testing.assert_array_equal(v, result.flags[flag])


def test_fault_log_has_one_entry_per_flag_change(readback):
    log = [(round(t, 9), level, *text.split()[:2]) for t, level, text in readback["log"]]
    assert log == [
        (0.5, "WARN", "dropout", "raised"),
        (0.75, "INFO", "dropout", "cleared"),
        (1.9, "WARN", "unreachable_setpoint", "raised"),
    ]


def test_a_toggling_flag_gets_capped_log_entries_and_a_summary(tmp_path):
    t = np.arange(1000) * 1e-2
    r = RunResult(time=t, flags={"meter_sample": np.arange(1000) % 5 == 0})  # 400 changes
    log = vl.read_recording(vl.record_run(r, tmp_path / "m.rrd"))["log"]
    assert len(log) == rec_style.MAX_LOG_PER_FLAG + 1
    assert "changed 350 more times" in log[-1][2]


def test_flag_changes_count_a_flag_active_at_the_first_sample_as_raised_there():
    flag = np.array([True, True, False, False, True])
    assert rec_style.flag_changes(flag).tolist() == [0, 2, 4]
    assert rec_style.flag_changes(~flag).tolist() == [2, 4]


def test_fault_log_of_a_flag_active_from_the_start_begins_with_its_raise(tmp_path):
    t = np.arange(10) * 0.1
    r = RunResult(time=t, flags={"held": t < 0.35})
    log = vl.read_recording(vl.record_run(r, tmp_path / "held.rrd"))["log"]
    assert [(round(at, 9), level, text) for at, level, text in log] == [
        (0.0, "WARN", "held raised at t = 0 s"), (0.4, "INFO", "held cleared at t = 0.4 s")]


@pytest.mark.parametrize("toggles, shown", [(rec_style.MAX_LOG_PER_FLAG, True),
                                            (rec_style.MAX_LOG_PER_FLAG + 1, False)])
def test_a_flag_active_from_the_start_is_shown_unless_it_toggles_too_often(toggles, shown):
    change = np.zeros(200, dtype=int)
    change[1:toggles + 1] = 1
    flag = np.cumsum(change) % 2 == 0  # active at t = 0, then ``toggles`` changes
    r = RunResult(time=np.arange(200) * 0.01, flags={"f": flag})
    assert np.count_nonzero(np.diff(flag)) == toggles
    assert ("f" in rec_blueprint.Layout.of(r).raised) is shown


@pytest.mark.parametrize(
    "path, name",
    [("position/theta", "θ [rad]"), ("position/theta_ref", "θ_ref [rad]"),
     ("friction/torque", "F (LuGre) [N·m]"), ("friction/z_hat", "ẑ [rad]"),
     ("flow/measured", "Q_meas (flow meter) [m³/s]"), ("pressure/dp", "Δp [Pa]"),
     ("faults/dropout", "dropout [1 = active]")],
)
def test_series_names_carry_the_unit(readback, path, name):
    assert readback["names"][path] == name


def test_standard_path_uses_the_papers_symbol_over_the_label(tmp_path):
    r = RunResult(time=np.linspace(0, 1, 5))
    r.add_signal("position/theta", np.zeros(5), "rad", label="disk angle")
    assert vl.read_recording(vl.record_run(r, tmp_path / "s.rrd"))["names"] == {
        "position/theta": "θ [rad]"}


def test_custom_label_is_kept_with_its_unit(tmp_path):
    r = RunResult(time=np.linspace(0, 1, 5))
    r.add_signal("rig/opening", np.linspace(0, 90, 5), "%", label="opening x")
    assert vl.read_recording(vl.record_run(r, tmp_path / "o.rrd"))["names"] == {
        "rig/opening": "opening x [%]"}


def test_params_are_recorded_with_scenario_and_version(readback, result):
    params = readback["params"]
    assert params["controller"] == result.params["controller"]
    assert params["friction"] == result.params["friction"]
    assert params["seed"] == 7 and params["scenario"] == "unit-step"
    assert params["valvelib_version"] == vl.__version__


def test_file_carries_one_blueprint(readback):
    assert readback["blueprints"] == 1


def test_two_open_recordings_never_mix(tmp_path):
    a, b = RunResult(time=np.arange(3.0)), RunResult(time=np.arange(4.0))
    a.add_signal("position/theta", np.zeros(3), "rad")
    b.add_signal("flow/measured", np.ones(4), "m³/s")
    with vl.Recording(tmp_path / "a.rrd") as ra, vl.Recording(tmp_path / "b.rrd") as rb:
        ra.log_result(a)
        rb.log_result(b)
    assert list(vl.read_recording(tmp_path / "a.rrd")["signals"]) == ["position/theta"]
    assert list(vl.read_recording(tmp_path / "b.rrd")["signals"]) == ["flow/measured"]


def test_recording_does_not_touch_the_global_stream(recorded):
    import rerun as rr

    assert rr.get_global_data_recording() is None


# ------------------------------------------------------------------------------ determinism


def test_two_recordings_of_the_same_result_compare_equal(result, recorded, tmp_path):
    again = vl.record_run(result, tmp_path / "unit-step.rrd")
    ok, out = vl.report.compare_recordings(recorded, again)
    assert ok, out


def test_compare_detects_a_changed_sample(result, recorded, tmp_path):
    changed = make_result()
    changed.signals["flow/measured"].values[1000] += 1e-6
    again = vl.record_run(changed, tmp_path / "unit-step.rrd")
    ok, _ = vl.report.compare_recordings(recorded, again)
    assert not ok


def test_recording_id_is_deterministic_and_differs_per_file(result, readback, tmp_path):
    same = vl.read_recording(vl.record_run(result, tmp_path / "unit-step.rrd"))
    other = vl.read_recording(vl.record_run(result, tmp_path / "other.rrd"))
    assert same["recording_id"] == readback["recording_id"]
    assert other["recording_id"] != readback["recording_id"]


# ------------------------------------------------------------------------- entity layout


def test_signals_of_one_plot_are_one_entity(readback):
    entities = readback["entities"]
    assert entities["position/theta"] == entities["position/theta_ref"] == "position/angles"
    assert entities["flow/measured"] == entities["flow/setpoint"] == "flow/flows"


def test_a_plot_with_one_signal_uses_its_path(readback):
    assert readback["entities"]["control/s"] == "control/s"


def test_flags_are_the_columns_of_one_entity(readback):
    assert readback["entities"]["faults/dropout"] == rec_mod.FLAGS_ENTITY
    assert readback["entities"]["faults/unreachable_setpoint"] == rec_mod.FLAGS_ENTITY


def test_a_signal_with_nan_samples_is_its_own_entity(tmp_path):
    r = RunResult(time=np.arange(4) * 0.1)
    r.add_signal("pressure/p1", [1.0, np.nan, 3.0, 4.0], "Pa")
    r.add_signal("pressure/p2", [1.0, 2.0, 3.0, 4.0], "Pa")
    r.add_signal("pressure/p1_true", [1.0, 2.0, 3.0, 4.0], "Pa")
    back = vl.read_recording(vl.record_run(r, tmp_path / "nan.rrd"))
    assert back["entities"] == {"pressure/p1": "pressure/p1",
                                "pressure/p2": "pressure/pressures",
                                "pressure/p1_true": "pressure/pressures"}


@pytest.mark.parametrize("path", sorted(STANDARD))
def test_readback_signal_has_its_unit(readback, path):
    assert readback["units"][path] == STANDARD[path]


def test_file_with_one_entity_per_plot_is_smaller_than_one_per_signal(result, recorded):
    # rerun stores a row id and the time column per entity and row: fewer entities,
    # fewer bytes (16 signals in 10 entities here).
    per_sample = recorded.stat().st_size / result.time.size
    assert per_sample < (len(STANDARD) + 2) * (8 + 8 + 16)


# ----------------------------------------------------------------------------- blueprint


def tab_names(blueprint):
    return [tab.name for tab in blueprint.root_container.contents]


def test_blueprint_has_one_tab_per_subject(result):
    assert tab_names(rec_blueprint.blueprint_for(result)) == [
        "Position", "Friction", "Control", "Flow", "Pressures", "Faults", "Parameters"]


def test_blueprint_opens_on_the_flow_tab_of_a_flow_run(result):
    bp = rec_blueprint.blueprint_for(result)
    assert tab_names(bp)[bp.root_container.active_tab] == "Flow"


def test_blueprint_views_follow_the_papers_figures(result):
    names = view_names(rec_blueprint.blueprint_for(result))
    assert names[:2] == ["Disk angle θ and its reference [rad]", "Disk angular velocity ω [rad/s]"]
    assert "Flow: measured vs predicted (Eq. 4) [m³/s]" in names
    assert names[-3:] == ["Fault flags [1 = active]", "Fault log", "Parameters"]


def test_every_plot_name_carries_its_unit(result):
    names = view_names(rec_blueprint.blueprint_for(result))
    assert all(n.endswith("]") for n in names if n not in ("Fault log", "Parameters"))


def test_blueprint_shows_only_views_whose_entities_exist():
    bp = rec_mod.default_blueprint(["position/theta", "position/theta_ref"])
    assert view_names(bp) == ["Disk angle θ and its reference [rad]", "Parameters"]
    assert tab_names(bp) == ["Position", "Parameters"]


def test_blueprint_groups_unknown_signals_by_subsystem_and_unit():
    paths = ["position/theta", "mass/x", "mass/v", "mass/x_ref"]
    units = {"position/theta": "rad", "mass/x": "m", "mass/v": "m/s", "mass/x_ref": "m"}
    bp = rec_mod.default_blueprint(paths, units=units)
    assert view_names(bp) == ["Disk angle θ and its reference [rad]", "mass [m]", "mass [m/s]",
                              "Parameters"]
    assert tab_names(bp) == ["Position", "mass", "Parameters"]


def test_plot_name_shows_the_recorded_unit(tmp_path):
    bp = rec_mod.default_blueprint(["pressure/p1", "pressure/p2"],
                                   units={"pressure/p1": "bar", "pressure/p2": "bar"})
    assert view_names(bp)[0] == "Pressures p₁, p₂ [bar]"


def test_a_plot_of_one_series_hides_its_legend_and_several_show_it(result):
    views = [v for tab in rec_blueprint.blueprint_for(result).root_container.contents
             if not isinstance(tab.contents, str) for v in tab.contents]
    legend = {v.name: v.properties["PlotLegend"] for v in views if "PlotLegend" in v.properties}
    assert legend["Sliding surface s [rad/s]"].visible.as_arrow_array().to_pylist() == [False]
    assert legend["Disk angle θ and its reference [rad]"].visible.as_arrow_array() \
        .to_pylist() == [True]


@pytest.mark.parametrize("direction, corners", [
    (+1, {"LeftTop", "RightBottom"}),   # a rising trace leaves the top left free
    (-1, {"RightTop", "LeftBottom"}),   # a falling one the top right
])
def test_legend_goes_to_a_corner_the_traces_leave_free(direction, corners):
    t = np.linspace(0.0, 1.0, 500)
    columns = [direction * t, direction * t + 0.05]
    assert rec_style.legend_corner(columns, 2) in corners


def test_viewer_opens_on_the_whole_run(result):
    panel = rec_blueprint.blueprint_for(result).time_panel
    assert panel.timeline == rec_mod.SIM_TIMELINE and panel.play_state == "following"


def test_nan_signal_entity_is_in_its_plot(tmp_path):
    r = RunResult(time=np.arange(4) * 0.1)
    r.add_signal("pressure/p1", [1.0, np.nan, 3.0, 4.0], "Pa")
    r.add_signal("pressure/p2", [1.0, 2.0, 3.0, 4.0], "Pa")
    r.add_signal("pressure/p2_true", [1.0, 2.0, 3.0, 4.0], "Pa")
    view = rec_blueprint.blueprint_for(r).root_container.contents[0].contents[0]
    assert {"/pressure/pressures", "/pressure/p1"} <= set(view.contents)


def broken_internal(*args):
    raise AttributeError("no such internal")


def blueprint_views(path):
    """The class of every view of the file's blueprint (``TimeSeries``, ``TextLog`` ...)."""
    from rerun.chunk import RrdReader

    reader = RrdReader(path)
    (store,) = reader.blueprints()
    views = []
    for chunk in reader.stream(store=store):
        batch = chunk.to_record_batch()
        if "ViewBlueprint:class_identifier" in batch.schema.names:
            views += [v[0] for v in batch.column("ViewBlueprint:class_identifier").to_pylist()]
    return sorted(views)


def test_blueprint_sent_without_the_cached_messages_is_still_in_the_file(tmp_path, result,
                                                                        monkeypatch):
    monkeypatch.setattr(rec_blueprint, "_blueprint_messages", broken_internal)
    path = vl.record_run(result, tmp_path / "fallback.rrd")
    assert vl.read_recording(path)["blueprints"] == 1
    assert blueprint_views(path) == blueprint_views(vl.record_run(result, tmp_path / "a.rrd"))


def test_styles_sent_without_the_cached_chunks_are_still_in_the_file(tmp_path, result,
                                                                    monkeypatch):
    monkeypatch.setattr(rec_write, "_style_chunks", broken_internal)
    back = vl.read_recording(vl.record_run(result, tmp_path / "fallback.rrd"))
    assert back["names"] == vl.read_recording(vl.record_run(result, tmp_path / "a.rrd"))["names"]
    assert back["units"]["position/theta"] == "rad"


def test_two_files_of_one_layout_carry_the_same_blueprint(tmp_path, result):
    from rerun.chunk import RrdReader

    a, b = (vl.record_run(result, tmp_path / f"{n}.rrd") for n in "ab")
    assert RrdReader(a).blueprints()[0].recording_id == RrdReader(b).blueprints()[0].recording_id


def test_no_chunk_of_the_file_has_a_wall_clock_timeline(recorded):
    from rerun.chunk import RrdReader

    reader = RrdReader(recorded)
    for store in reader.recordings() + reader.blueprints():
        for chunk in reader.stream(store=store):
            assert "log_time" not in chunk.timeline_names, chunk.entity_path


def test_a_run_failing_after_its_result_gets_one_blueprint_with_the_fault_log(tmp_path):
    r = make_result()
    r.flags.clear()  # no flags: the run's own layout has no fault log
    path = tmp_path / "late.rrd"
    with pytest.raises(KeyError):
        with vl.Recording(path, scenario="late") as rec:
            rec.log_result(r)
            raise KeyError("post-processing")
    assert vl.read_recording(path)["blueprints"] == 1
    assert "TextLog" in blueprint_views(path)
    assert "TextLog" not in blueprint_views(vl.record_run(r, tmp_path / "fine.rrd"))


def params_values(path):
    """The static ``/params`` AnyValues of a file: name -> the one value logged."""
    from rerun.chunk import RrdReader

    reader = RrdReader(path)
    for chunk in reader.stream(store=reader.recordings()[0]):
        if chunk.entity_path.strip("/") == "params":
            batch = chunk.to_record_batch()
            return {n: batch.column(n).to_pylist()[0][0] for n in batch.schema.names
                    if not n.startswith(("rerun.", "TextDocument:"))}
    return {}


def test_a_parameter_keeps_its_own_type_after_a_run_where_it_had_another(tmp_path):
    # rerun's AnyValues keeps the first Arrow type it saw for a name, in the process.
    def run(value, name):
        r = RunResult(time=np.linspace(0.0, 1.0, 3), scenario="t", params={"gain": value})
        r.add_signal("position/theta", np.zeros(3), "rad")
        return params_values(vl.record_run(r, tmp_path / name))

    assert run(1, "int.rrd")["gain"] == 1
    assert run(0.5, "float.rrd")["gain"] == 0.5
    assert run("high", "text.rrd")["gain"] == "high"


def test_params_document_turns_nan_into_null_and_arrays_into_lists(tmp_path):
    r = RunResult(time=np.linspace(0.0, 1.0, 11), scenario="odd",
                  params={"seed": np.int64(3), "gain": float("nan"),
                          "table": np.array([1.0, np.nan]), "nested": [{"b": 1, "a": 2}]})
    r.add_signal("position/theta", np.zeros(11), "rad")
    params = vl.read_recording(vl.record_run(r, tmp_path / "odd.rrd"))["params"]
    assert params["seed"] == 3 and params["gain"] is None
    assert params["table"] == [1.0, None] and params["nested"] == [{"a": 2, "b": 1}]


# -------------------------------------------------------------------------- failure safety


def test_failing_simulation_still_leaves_a_valid_file(tmp_path):
    path = tmp_path / "crash.rrd"
    with pytest.raises(RuntimeError, match="solver diverged"):
        with vl.Recording(path, scenario="crash", seed=1, params={"seed": 1}):
            raise RuntimeError("solver diverged")
    ok, out = vl.report.verify_recording(path)
    assert ok, out
    back = vl.read_recording(path)
    assert back["params"]["scenario"] == "crash"
    (t, level, text), = back["log"]
    assert level == "ERROR" and "RuntimeError: solver diverged" in text


def test_error_after_a_logged_result_keeps_the_data(tmp_path, result):
    path = tmp_path / "late.rrd"
    with pytest.raises(KeyError):
        with vl.Recording(path, scenario="late") as rec:
            rec.log_result(result)
            raise KeyError("post-processing")
    back = vl.read_recording(path)
    assert set(back["signals"]) == set(result.signals)
    assert back["log"][-1][1] == "ERROR" and back["log"][-1][0] == pytest.approx(result.time[-1])


def test_bad_result_inside_recording_still_closes_the_file(tmp_path):
    path = tmp_path / "bad.rrd"
    with pytest.raises(TypeError, match="RunResult"):
        with vl.Recording(path) as rec:
            rec.log_result({"time": [0.0]})
    assert vl.report.verify_recording(path)[0]


def _unwritable_paths(tmp_path):
    a_file = tmp_path / "plain.txt"
    a_file.write_text("x")
    folder = tmp_path / "folder.rrd"
    folder.mkdir()
    return {
        "parent is a file": a_file / "sub" / "run.rrd",
        "a directory": folder,
        "read-only file system": Path("/proc/valvelib-test/run.rrd"),
        "no permission": Path("/proc/valvelib-test.rrd"),
        "not .rrd": tmp_path / "run.txt",
    }


@pytest.mark.parametrize(
    "case", ["parent is a file", "a directory", "read-only file system", "no permission",
             "not .rrd"],
)
def test_unwritable_path_is_a_value_error_before_the_run(tmp_path, case):
    path = _unwritable_paths(tmp_path)[case]
    ran = []
    with pytest.raises(ValueError, match="path"):
        with vl.Recording(path):
            ran.append(True)
    assert ran == []


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0, reason="root ignores permissions")
def test_read_only_folder_is_a_value_error(tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o500)
    with pytest.raises(ValueError, match="cannot be written"):
        vl.Recording(locked / "run.rrd")


def test_missing_parent_folders_are_created(tmp_path, result):
    out = vl.record_run(result, tmp_path / "a" / "b" / "run.rrd")
    assert out.is_file()


def test_record_run_rejects_a_non_result(tmp_path):
    with pytest.raises(TypeError, match="result"):
        vl.record_run({"time": [0.0, 1.0]}, tmp_path / "x.rrd")


def test_non_finite_time_is_rejected(tmp_path):
    r = RunResult(time=np.array([0.0, np.nan]))
    with pytest.raises(ValueError, match="result.time"):
        vl.record_run(r, tmp_path / "nan.rrd")


def test_a_recording_holds_one_result(tmp_path, result):
    with pytest.raises(RuntimeError, match="one result"):
        with vl.Recording(tmp_path / "twice.rrd") as rec:
            rec.log_result(result)
            rec.log_result(result)


def test_empty_run_records_a_valid_file(tmp_path):
    out = vl.record_run(RunResult(time=np.array([])), tmp_path / "empty.rrd")
    assert vl.report.verify_recording(out)[0]


# ------------------------------------------------------------------------- real engines


def smc_step_run(seed=3):
    from valvelib.controllers.references import StepReference
    from valvelib.controllers.sliding_mode import SlidingModeController
    from valvelib.models.actuator import ValveActuator
    from valvelib.sim.position import simulate

    smc = SlidingModeController(model=MODEL, lam=30.0, eta=60.0, phi=0.5, observer_gain=5.0)
    return simulate(ValveActuator(), smc, StepReference(0.5, 0.2), 0.5, seed=seed,
                    sensor_dropouts=[(0.2, 0.25)], scenario="smc-step")


def test_records_a_position_loop_run_exactly(tmp_path):
    res = smc_step_run()
    back = vl.read_recording(vl.record_run(res, tmp_path / "smc-step.rrd"))
    assert set(back["signals"]) == set(res.signals) and set(back["flags"]) == set(res.flags)
    for path in res.signals:
        np.testing.assert_array_equal(back["signals"][path][1], res[path])
    assert back["params"]["controller"] == res.params["controller"]
    assert any(text.startswith("measurement_invalid raised") for _, _, text in back["log"])


@pytest.mark.parametrize("name", ["position_step_smc_lugre", "flow_pressure_dropout"])
def test_two_runs_of_a_seeded_scenario_record_identically(tmp_path, name):
    from valvelib.sim.scenarios import run_scenario

    a, b = (vl.record_run(run_scenario(name, duration=0.6, seed=4), tmp_path / d / f"{name}.rrd")
            for d in ("a", "b"))
    ok, out = vl.report.compare_recordings(a, b)
    assert ok, out


def test_different_seeds_do_not_compare_equal(tmp_path):
    from valvelib.sim.scenarios import run_scenario

    a, b = (vl.record_run(run_scenario("position_step_smc", duration=0.3, seed=seed),
                          tmp_path / str(seed) / "position_step_smc.rrd") for seed in (1, 2))
    assert not vl.report.compare_recordings(a, b)[0]


def test_records_a_flow_loop_run_exactly(tmp_path):
    from valvelib.models.logistic import PAPER_CV
    from valvelib.rigs.pipe_loop import PipeLoop
    from valvelib.sim.commissioning import setup_flow_loop
    from valvelib.sim.flow import simulate_flow

    rig = PipeLoop()
    fc, inst = setup_flow_loop(rig, PAPER_CV, seed=1)
    res = simulate_flow(rig, fc, 0.012, 1.0, seed=1, instruments=inst, scenario="flow-hold")
    path = vl.record_run(res, tmp_path / "flow-hold.rrd")
    assert vl.report.verify_recording(path)[0]
    back = vl.read_recording(path)
    for p in res.signals:
        np.testing.assert_array_equal(back["signals"][p][1], res[p])
    for name, flag in res.flags.items():
        np.testing.assert_array_equal(back["flags"][name][1], flag)


# -------------------------------------------------------------------------- notebook, bench


def test_show_inline_is_off_under_make_report(monkeypatch, result):
    monkeypatch.setenv("VALVELIB_REPORT", "1")
    assert vl.report.show_inline(result) is None


def test_show_inline_returns_the_notebook_viewer(monkeypatch, result):
    monkeypatch.delenv("VALVELIB_REPORT", raising=False)
    from rerun.notebook import Viewer

    assert isinstance(vl.report.show_inline(result, display=False), Viewer)


def test_recording_overhead_reports_size_and_samples(result):
    out = rec_mod.recording_overhead(result, repeats=1, simulation_seconds=1.0)
    assert out["samples"] == result.time.size and out["entities"] == 10
    assert out["bytes"] > 16 * result.time.size * 8 and out["fraction"] == out["record_s"]


# ------------------------------------------------------------------------------------ CLI


@pytest.fixture
def runs_dir(tmp_path, result):
    folder = tmp_path / "runs"
    vl.record_run(result, folder / "unit-step.rrd")
    vl.record_run(make_result(scenario="flow-step"), folder / "flow-step.rrd")
    return folder


def test_view_without_files_tells_to_run_make_report(tmp_path, capsys):
    assert cli_main(["view", "--runs", str(tmp_path / "none")]) == 2
    assert "make report" in capsys.readouterr().err


def test_view_unknown_run_is_one_stderr_line(runs_dir, capsys):
    assert cli_main(["view", "--runs", str(runs_dir), "--run", "nope"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "nope" in err[0] and "flow-step" in err[0]


URL = "http://127.0.0.1:9090/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A9876%2Fproxy"


@pytest.fixture
def headless(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(subprocess, "Popen", lambda *a, **k: pytest.fail("spawned a viewer"))
    monkeypatch.setattr(subprocess, "call", lambda *a, **k: pytest.fail("started a server"))


def test_view_headless_prints_one_command_and_the_url(runs_dir, headless, capsys):
    assert cli_main(["view", "--runs", str(runs_dir), "--run", "flow-step"]) == 0
    out = capsys.readouterr().out.splitlines()
    commands = [line.strip() for line in out if line.startswith("  ")]
    assert len(commands) == 1
    assert commands[0].endswith(f"view --runs {runs_dir} --run flow-step --web")
    assert f"then open {URL}" in out


def test_view_headless_command_keeps_a_bind_address_asked_for(runs_dir, headless, capsys):
    assert cli_main(["view", "--runs", str(runs_dir), "--bind", "0.0.0.0"]) == 0
    (command,) = [line for line in capsys.readouterr().out.splitlines() if line.startswith("  ")]
    assert command.endswith("--web --bind 0.0.0.0")


def test_view_web_serves_the_files_and_layout_on_localhost(runs_dir, headless, capsys):
    assert cli_main(["view", "--runs", str(runs_dir), "--web", "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert URL in out
    cmd = out.strip().splitlines()[-1].split()
    assert Path(cmd[0]).name.startswith("rerun")
    assert cmd[1:8] == ["--serve-web", "--bind", "127.0.0.1", "--web-viewer-port", "9090",
                        "--port", "9876"]
    assert [Path(c).name for c in cmd[8:]] == ["flow-step.rrd", "unit-step.rrd",
                                               "valvelib-runs.rbl"]


def test_view_web_binds_where_asked(runs_dir, headless, capsys):
    assert cli_main(["view", "--runs", str(runs_dir), "--web", "--dry-run", "--bind", "::"]) == 0
    assert "--bind :: " in capsys.readouterr().out


def test_view_web_runs_rerun_until_stopped(runs_dir, monkeypatch, capsys):
    calls = []
    monkeypatch.setattr(subprocess, "call", lambda cmd, **k: calls.append(cmd) or 0)
    assert cli_main(["view", "--runs", str(runs_dir), "--web"]) == 0
    (cmd,) = calls
    assert "--serve-web" in cmd and cmd[cmd.index("--bind") + 1] == "127.0.0.1"


def test_view_web_runs_rerun_with_its_usage_statistics_off(runs_dir, monkeypatch):
    envs = []
    monkeypatch.setattr(subprocess, "call", lambda cmd, **k: envs.append(k["env"]) or 0)
    assert cli_main(["view", "--runs", str(runs_dir), "--web"]) == 0
    (env,) = envs
    settings = Path(env["XDG_CONFIG_HOME"]) / "rerun" / "analytics.json"
    assert json.loads(settings.read_text())["analytics_enabled"] is False


def test_viewer_environment_leaves_the_callers_environment_alone(tmp_path):
    mine = {"PATH": "/bin", "XDG_CONFIG_HOME": "/home/me/.config"}
    env = rec_viewer.viewer_environment(tmp_path, mine)
    assert mine == {"PATH": "/bin", "XDG_CONFIG_HOME": "/home/me/.config"}
    assert env["PATH"] == "/bin" and env["XDG_CONFIG_HOME"] == str(tmp_path / "config")
    settings = json.loads((tmp_path / "config" / "rerun" / "analytics.json").read_text())
    assert settings["config_file_path"] == str(tmp_path / "config" / "rerun" / "analytics.json")
    assert rec_viewer.viewer_environment(tmp_path, mine) == env   # a second start, same file


def test_view_spawns_the_viewer_on_every_file(runs_dir, monkeypatch):
    monkeypatch.setenv("DISPLAY", ":99")
    calls = []
    monkeypatch.setattr(subprocess, "Popen", lambda cmd, **k: calls.append(cmd))
    assert cli_main(["view", "--runs", str(runs_dir)]) == 0
    (cmd,) = calls
    assert Path(cmd[0]).name.startswith("rerun")
    assert cmd[1:3] == ["--bind", "127.0.0.1"]
    assert [Path(c).name for c in cmd[3:5]] == ["flow-step.rrd", "unit-step.rrd"]
    assert cmd[-1].endswith(".rbl")  # the union blueprint of all runs


def test_union_blueprint_covers_the_entities_of_every_run(tmp_path, monkeypatch):
    a, b = RunResult(time=np.arange(3.0)), RunResult(time=np.arange(3.0))
    a.add_signal("position/theta", np.zeros(3), "rad")
    a.add_signal("position/theta_ref", np.zeros(3), "rad")
    b.add_signal("pressure/p1", [1.0, np.nan, 2.0], "Pa")
    b.flags["choked"] = np.array([False, True, False])
    files = [vl.record_run(a, tmp_path / "a.rrd"), vl.record_run(b, tmp_path / "b.rrd")]
    specs = []
    build = rec_blueprint.blueprint_from_spec
    monkeypatch.setattr(rec_viewer, "blueprint_from_spec", lambda spec: specs.append(spec)
                        or build(spec))
    assert rec_viewer.union_blueprint(files, tmp_path, "valvelib").is_file()
    tabs, flag_view, has_log, _, active = specs[0]
    contents = {view[0]: view[1] for _, views in tabs for view in views}
    assert tabs[active][0] == "Position"
    assert contents == {"Disk angle θ and its reference [rad]": ("/position/angles",),
                        "Pressures p₁, p₂ [Pa]": ("/pressure/p1",)}
    assert flag_view is not None and has_log


@pytest.mark.parametrize("signals, tab", [
    (("flow/measured", "position/theta"), "Flow"),
    (("position/theta",), "Position"),
], ids=["flow-run", "position-run"])
def test_union_blueprint_of_one_run_opens_on_its_subject(tmp_path, monkeypatch, signals, tab):
    run = RunResult(time=np.arange(3.0))
    for name in signals:
        run.add_signal(name, np.zeros(3), "m³/s" if name.startswith("flow/") else "rad")
    specs = []
    build = rec_blueprint.blueprint_from_spec
    monkeypatch.setattr(rec_viewer, "blueprint_from_spec", lambda spec: specs.append(spec)
                        or build(spec))
    rec_viewer.union_blueprint([vl.record_run(run, tmp_path / "r.rrd")], tmp_path, "valvelib")
    tabs, *_, active = specs[0]
    assert tabs[active][0] == tab


@pytest.mark.parametrize("host, url", [
    ("0.0.0.0", URL),
    ("10.1.2.3", "http://10.1.2.3:9090/?url=rerun%2Bhttp%3A%2F%2F10.1.2.3%3A9876%2Fproxy"),
    ("::1", "http://[::1]:9090/?url=rerun%2Bhttp%3A%2F%2F%5B%3A%3A1%5D%3A9876%2Fproxy"),
])
def test_viewer_url_reaches_the_bound_address(host, url):
    assert rec_mod.viewer_url(host) == url


@pytest.mark.slow  # a fresh interpreter imports all of valvelib (~4 s)
def test_make_view_command_runs_as_a_module(tmp_path):
    # Exactly what `make view` runs; stderr is one clean line (no runpy warning).
    proc = subprocess.run(
        [sys.executable, "-m", "valvelib", "view", "--runs", str(tmp_path)],
        capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [proc.stderr.strip()]
    assert "make report" in proc.stderr


def test_cli_verify_accepts_a_recording_and_rejects_junk(recorded, tmp_path, capsys):
    junk = tmp_path / "junk.rrd"
    junk.write_bytes(b"not an rrd file")
    assert cli_main(["verify", str(recorded)]) == 0
    assert cli_main(["verify", str(junk)]) != 0


def test_a_complete_recording_has_no_problem(recorded):
    assert rec_mod.rrd_problem(recorded) is None


@pytest.mark.parametrize("keep", [100, 0.5, -1], ids=["100-bytes", "half", "last-byte-cut"])
def test_a_recording_cut_short_is_truncated(recorded, tmp_path, keep):
    data = Path(recorded).read_bytes()
    n = keep if isinstance(keep, int) and keep > 0 else (
        int(len(data) * keep) if isinstance(keep, float) else len(data) + keep)
    cut = tmp_path / "cut.rrd"
    cut.write_bytes(data[:n])
    problem = rec_mod.rrd_problem(cut)
    assert problem is not None and ("truncated" in problem or "damaged" in problem), problem


def test_verify_prints_ok_on_stdout_and_rerun_only_on_stderr(recorded, tmp_path, capsys):
    empty = tmp_path / "empty.rrd"
    empty.write_bytes(b"")
    assert cli_main(["verify", str(recorded), str(empty)]) == 1
    captured = capsys.readouterr()
    assert captured.out.splitlines() == [f"ok {os.fspath(recorded)}"]
    assert captured.err.splitlines()[-1] == (f"valvelib verify: error: {empty}: "
                                             "empty file (0 bytes)")
