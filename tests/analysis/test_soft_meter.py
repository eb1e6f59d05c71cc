"""Tests of valvelib.analysis.soft_meter: Eq. 4 on logged data, its band, flags and streaming."""

import math
from pathlib import Path

import numpy as np
import pytest
from fluids.control_valve import FF_critical_pressure_ratio_l, is_choked_turbulent_l

from valvelib.analysis.soft_meter import (
    BAD_FLAGS,
    DP_ONLY,
    FLAG_BITS,
    OUTPUT_COLUMNS,
    TIMESTAMP_OUTPUT_COLUMNS,
    SoftFlowMeter,
    estimate_flow,
    estimate_flow_file,
)
from valvelib.io.plant_log import read_plant_log
from valvelib.io.valve_file import load_valve
from valvelib.models.cv import GPM, PSI, WATER_PC, flow_error_bound, flow_from_cv
from valvelib.models.instruments import pressure_meter
from valvelib.models.logistic import PAPER_CV
from valvelib.models.tabulated import TabulatedCv
from valvelib.models.water import water_properties

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "examples" / "valves" / "paper-dn100.toml"
A, B, X0, P = 767.25, 766.38, 68.75, 2.67
P_ATM = 101325.0


def _cv(x):
    """Eq. 2 by hand [US Cv]."""
    return A - B / (1.0 + (x / X0) ** P)


def _q(cv, dp, sg):
    """Eq. 4 by hand: Cv in US gal/min at 1 psi, so Q = Cv·GPM·√(Δp[psi]/G) [m³/s]."""
    return cv * GPM * math.sqrt(dp / PSI / sg)


@pytest.fixture(scope="module")
def paper():
    return SoftFlowMeter.from_valve(PAPER)


@pytest.fixture(scope="module")
def sg20():
    return water_properties(293.15).specific_gravity


@pytest.mark.parametrize("x, p1, p2", [(50.0, 150e3, 130e3), (20.0, 300e3, 250e3),
                                       (90.0, 160e3, 158e3), (100.0, 200e3, 150e3),
                                       (0.0, 250e3, 150e3)])
def test_flow_is_eq4_by_hand(paper, sg20, x, p1, p2):
    est = paper.estimate([x], [p1], [p2])
    assert est.flow[0] == pytest.approx(_q(_cv(x), p1 - p2, sg20), rel=1e-9)
    assert est.flags[0] == 0


@pytest.mark.parametrize("x, p1, p2", [(50.0, 150e3, 130e3), (80.0, 400e3, 300e3)])
def test_band_is_eq4_at_the_bounds_of_its_inputs(paper, sg20, x, p1, p2):
    m = pressure_meter()
    dp_err = 2 * m.accuracy * m.span + m.resolution + 2 * math.sqrt(2) * m.noise_std
    est = paper.estimate([x], [p1], [p2])
    dp = p1 - p2
    assert paper.dp_error == pytest.approx(dp_err)
    assert est.flow_low[0] == pytest.approx(_q(_cv(x), dp - dp_err, sg20), rel=1e-9)
    assert est.flow_high[0] == pytest.approx(_q(_cv(x), dp + dp_err, sg20), rel=1e-9)


def test_band_to_first_order_is_the_error_bound_of_eq4(sg20):
    meter = SoftFlowMeter(PAPER_CV, pressure_meter(), specific_gravity=sg20,
                          cv_uncertainty=0.002, frozen_samples=0)
    x, dp = 60.0, 100e3
    est = meter.estimate([x], [dp + 2e5], [2e5])
    cv = float(PAPER_CV.cv(x))
    first = flow_error_bound(cv, dp, meter.dp_error, 0.002 * cv, sg20)
    half = 0.5 * (est.flow_high[0] - est.flow_low[0])
    d = meter.dp_error / dp  # the half-widths differ from it in third order: (d/2)^3
    assert half == pytest.approx(first, rel=d ** 2)


def test_fit_residuals_widen_the_band_where_they_are(tmp_path):
    x = np.arange(0.0, 101.0, 10.0)
    cv = PAPER_CV.cv(x) * np.where(x == 30.0, 1.2, 1.0)
    (tmp_path / "cv.csv").write_text("opening_pct,cv\n" + "".join(
        f"{a:g},{b:.9g}\n" for a, b in zip(x, cv, strict=True)))
    (tmp_path / "v.toml").write_text('name = "v"\n[cv]\nmodel = "logistic"\nfile = "cv.csv"\n'
                                     "[fluid]\ntemperature_c = 20\n")
    valve = load_valve(tmp_path / "v.toml")
    est = estimate_flow(valve, [30.0, 70.0], [200e3, 200e3], [150e3, 150e3])
    rel = (est.flow_high - est.flow) / est.flow
    err = valve.cv_error(np.array([30.0, 70.0])) / valve.characteristic().cv([30.0, 70.0])
    assert rel[0] - rel[1] == pytest.approx(err[0] - err[1], rel=0.05)
    assert err[0] > 0.1 > err[1]


def _ff_pv(pv):
    return FF_critical_pressure_ratio_l(pv, WATER_PC) * pv


@pytest.mark.parametrize("x, p1, p2", [(80.0, 300e3, 150e3), (100.0, 100e3, 0.0),
                                       (50.0, 200e3, 120e3), (30.0, 450e3, 300e3),
                                       (70.0, 150e3, 60e3)])
def test_choked_flag_agrees_with_fluids(paper, x, p1, p2):
    pv = water_properties(293.15).vapour_pressure
    ff = FF_critical_pressure_ratio_l(pv, WATER_PC)
    choked = is_choked_turbulent_l(p1 - p2, p1 + P_ATM, pv, ff, FL=0.62)
    est = paper.estimate([x], [p1], [p2])
    assert bool(est.has("choked")[0]) == choked


def test_choked_flow_is_the_iec_choked_flow(paper, sg20):
    pv = water_properties(293.15).vapour_pressure
    x, p1, p2 = 80.0, 300e3, 50e3
    est = paper.estimate([x], [p1], [p2])
    dp_max = 0.62 ** 2 * (p1 + P_ATM - _ff_pv(pv))
    assert est.flag_names() == ["choked"]
    assert est.flow[0] == pytest.approx(_q(_cv(x), dp_max, sg20), rel=1e-9)
    assert est.flow_low[0] < est.flow[0] < est.flow_high[0]


@pytest.mark.parametrize("x, p1, p2, temperature, flags", [
    (math.nan, 2e5, 1e5, None, "non_finite"),
    (50.0, math.inf, 1e5, None, "non_finite"),
    (50.0, 2e5, 1e5, math.nan, "non_finite"),
    (101.0, 2e5, 1e5, None, "out_of_range"),
    (-0.6, 2e5, 1e5, None, "out_of_range"),
    (100.6, 2e5, 1e5, None, "out_of_range"),
    (50.0, 500e3, 1e5, None, "out_of_range"),
    (50.0, 2e5, -10.0, None, "out_of_range"),
    (50.0, 2e5, 1e5, 120.0, "out_of_range"),
    (50.0, 1e5, 1.5e5, None, "reverse_flow"),
    (50.0, 1e5, 1e5 + 5.0, None, "reverse_flow;dp_low"),
])
def test_a_bad_sample_is_flagged_and_has_no_flow(paper, x, p1, p2, temperature, flags):
    est = paper.estimate([x], [p1], [p2], temperature_c=None if temperature is None
                         else [temperature])
    assert est.flag_names() == [flags]
    assert not est.valid[0]
    assert np.isnan([est.flow[0], est.flow_low[0], est.flow_high[0]]).all()


@pytest.mark.parametrize("x, clipped", [(100.4, 100.0), (-0.3, 0.0)])
def test_opening_just_beyond_the_travel_is_clipped_to_it(paper, sg20, x, clipped):
    est = paper.estimate([x], [2e5], [1.5e5])
    assert est.flags[0] == 0
    assert est.flow[0] == pytest.approx(_q(_cv(clipped), 50e3, sg20), rel=1e-9)


@pytest.mark.parametrize("dp", [0.0, 10.0, -0.0])
def test_small_dp_is_flagged_but_keeps_its_flow(paper, dp):
    est = paper.estimate([50.0], [1e5 + dp], [1e5])
    assert est.flag_names() == ["dp_low"]
    assert est.valid[0] and est.flow_low[0] == 0.0 and est.flow_high[0] > est.flow[0] >= 0.0


def test_nan_time_is_a_bad_sample(paper):
    est = paper.estimate([50.0, 50.0], [2e5, 2e5], [1e5, 1.1e5], time=[0.0, math.nan])
    assert est.flag_names() == ["", "non_finite"]


def test_frozen_samples_flag_the_whole_run_of_identical_readings():
    meter = SoftFlowMeter(PAPER_CV, pressure_meter(), frozen_samples=4)
    p1 = np.array([2e5] * 5 + [2.1e5] * 3 + [2.2e5])
    p2 = 1e5 + np.arange(p1.size)
    est = meter.estimate(np.full(p1.size, 50.0), p1, p2)
    assert est.has("pressure_frozen").tolist() == [True] * 5 + [False] * 4
    assert np.isnan(est.flow[est.has("pressure_frozen")]).all()


@pytest.mark.parametrize("run, frozen", [(6, True), (5, False)])
def test_frozen_time_flags_a_run_lasting_that_long_from_its_first_sample(run, frozen):
    meter = SoftFlowMeter(PAPER_CV, pressure_meter(), frozen_time=5.0)
    n = 12
    p2 = 1e5 + np.arange(n, dtype=float)
    p2[3:3 + run] = p2[3]  # at 1 Hz, `run` samples span run - 1 seconds
    est = meter.estimate(np.full(n, 50.0), np.full(n, 2e5) + np.arange(n), p2,
                         time=np.arange(n, dtype=float))
    expected = [3 <= i < 3 + run and frozen for i in range(n)]
    assert est.has("pressure_frozen").tolist() == expected


def test_time_that_does_not_increase_flags_time_order(paper):
    t = [0.0, 1.0, 1.0, 0.5, 2.0, -1.0]
    est = paper.estimate(np.full(6, 50.0), np.full(6, 2e5) + np.arange(6),
                         np.full(6, 1.5e5) + np.arange(6) * 7, time=t)
    assert est.has("time_order").tolist() == [False, False, True, True, False, True]
    assert est.valid.tolist() == [True, True, False, False, True, False]


def test_frozen_run_is_broken_by_a_missing_reading():
    meter = SoftFlowMeter(PAPER_CV, pressure_meter(), frozen_samples=3)
    p2 = np.array([1e5, 1e5, math.nan, 1e5, 1e5, 1e5])
    est = meter.estimate(np.full(6, 50.0), 2e5 + np.arange(6), p2)
    assert est.has("pressure_frozen").tolist() == [False, False, False, True, True, True]


def test_constant_opening_and_frozen_check_off_are_not_frozen():
    meter = SoftFlowMeter(PAPER_CV, pressure_meter(), frozen_samples=0)
    est = meter.estimate(np.full(50, 40.0), np.full(50, 2e5), np.full(50, 1e5))
    assert not est.has("pressure_frozen").any() and est.valid.all()


def test_logged_temperature_sets_the_waters_gravity(paper):
    t = np.array([10.0, 40.0, 85.0])
    est = paper.estimate(np.full(3, 60.0), np.full(3, 250e3), np.full(3, 200e3),
                         temperature_c=t)
    sg = [water_properties(v + 273.15).specific_gravity for v in t]
    expected = [_q(_cv(60.0), 50e3, g) for g in sg]
    np.testing.assert_allclose(est.flow, expected, rtol=1e-6)


def test_hot_water_chokes_where_cold_water_does_not(paper):
    args = (np.full(2, 90.0), np.full(2, 60e3), np.full(2, 0.0))
    est = paper.estimate(*args, temperature_c=[20.0, 95.0])
    assert est.has("choked").tolist() == [False, True]


def _oil(tmp_path, gravity=0.85):
    text = ('name = "oil"\n[cv]\nmodel = "logistic"\na = 767.25\nb = 766.38\nx0 = 68.75\n'
            f"p = 2.67\n[fluid]\nspecific_gravity = {gravity}\n")
    (tmp_path / "oil.toml").write_text(text)
    return tmp_path / "oil.toml"


def test_temperature_array_for_another_liquid_is_refused(tmp_path):
    meter = SoftFlowMeter.from_valve(_oil(tmp_path))
    with pytest.raises(ValueError, match="temperature_c applies only to water"):
        meter.estimate([50.0], [2e5], [1e5], temperature_c=[20.0])


def test_logged_temperature_is_not_used_for_a_liquid_given_by_its_gravity(tmp_path):
    (tmp_path / "log.csv").write_text("time_s,opening_pct,p1_pa,p2_pa,temperature_c\n"
                                      "0,60,250000,200000,85\n1,60,250000,200000,abc\n")
    summary = estimate_flow_file(tmp_path / "log.csv", _oil(tmp_path, 0.998),
                                 tmp_path / "out.csv")
    rows = _read_out(tmp_path / "out.csv")
    assert [r[4] for r in rows] == ["", ""]  # the temperature column is not read at all
    assert float(rows[0][1]) == pytest.approx(_q(_cv(60.0), 50e3, 0.998), rel=1e-6)
    assert len(summary.notes) == 1 and "temperature_c is not used" in summary.notes[0]
    assert any("note: the log's temperature_c is not used" in line for line in summary.lines())


@pytest.mark.parametrize("kwargs, match", [
    ({"frozen_samples": 1}, "frozen_samples must be an integer >= 2"),
    ({"frozen_samples": 2.5}, "frozen_samples must be an integer"),
    ({"dp_floor": -1.0}, "dp_floor must be >= 0 Pa"),
    ({"specific_gravity": 0.0}, "specific_gravity must be > 0"),
    ({"cv_uncertainty": -0.1}, "cv_uncertainty must be >= 0"),
    ({"fl_values": [1.2]}, "fl_openings and fl_values"),
    ({"meter": "PSH"}, "meter must be a valvelib Instrument"),
])
def test_bad_meter_arguments_name_the_argument(kwargs, match):
    args = {"characteristic": PAPER_CV, "meter": pressure_meter(), **kwargs}
    with pytest.raises((ValueError, TypeError), match=match):
        SoftFlowMeter(**args)


def test_mismatched_arrays_are_refused(paper):
    with pytest.raises(ValueError, match=r"p2 must have one value per sample \(2\), got 1"):
        paper.estimate([50.0, 60.0], [2e5, 2e5], [1e5])


# ----------------------------------------------------------------------- the log file
def _log(tmp_path, n=400, seed=5, temperature=False):
    rng = np.random.default_rng(seed)
    x = rng.uniform(-2, 102, n)
    p2 = rng.uniform(0, 2e5, n)
    p1 = p2 + rng.uniform(-2e4, 2.5e5, n)
    p1[50:120] = p1[50]  # a frozen meter, 6.9 s at 10 Hz
    lines = ["# logged by the plant historian", "time_s,opening_pct,p1_pa,p2_pa,tag"
             + (",temperature_c" if temperature else "")]
    for i in range(n):
        t = f",{rng.uniform(5, 95):.2f}" if temperature else ""
        lines.append(f"{i * 0.1:.1f},{x[i]:.3f},{p1[i]:.1f},{p2[i]:.1f},FIC-101{t}")
    lines[30] = "2.8,50,oops,1e5,FIC-101" + (",20" if temperature else "")
    lines[31] = "2.9,50"
    lines[32] = ""
    lines[33] = "# operator note"
    path = tmp_path / "log.csv"
    path.write_text("\n".join(lines) + "\n")
    return path


def _read_out(path):
    rows = [line.split(",") for line in path.read_text().splitlines()]
    assert tuple(rows[0]) == OUTPUT_COLUMNS
    return rows[1:]


def _assert_rows_are(rows, est, malformed):
    """The output rows are the in-memory estimate, but where the line was malformed."""
    for row, q, lo, hi, good, names, bad_line in zip(
            rows, est.flow, est.flow_low, est.flow_high, est.valid, est.flag_names(),
            malformed, strict=True):
        if bad_line:  # the file knows text from a missing value, the arrays do not
            assert row[4].split(";")[0] == "malformed" and row[1:4] == ["", "", ""]
            continue
        assert row[4] == names
        if good:
            np.testing.assert_allclose([float(v) for v in row[1:4]], [q, lo, hi], rtol=5e-7)
        else:
            assert row[1:4] == ["", "", ""]


@pytest.mark.parametrize("temperature", [False, True])
def test_file_rows_match_the_in_memory_estimate(tmp_path, paper, temperature):
    log = _log(tmp_path, temperature=temperature)
    summary = estimate_flow_file(log, PAPER, tmp_path / "out.csv")
    rows = _read_out(tmp_path / "out.csv")
    data = read_plant_log(log)
    est = paper.estimate(data["opening_pct"], data["p1_pa"], data["p2_pa"],
                         temperature_c=data.get("temperature_c"), time=data["time_s"])
    assert len(rows) == len(est) == summary.samples == 398
    _assert_rows_are(rows, est, data["malformed"])


def test_file_output_has_no_nan_and_one_row_per_sample(tmp_path):
    log = _log(tmp_path)
    estimate_flow_file(log, PAPER, tmp_path / "out.csv")
    text = (tmp_path / "out.csv").read_text()
    assert "nan" not in text.lower() and "inf" not in text.lower()
    rows = _read_out(tmp_path / "out.csv")
    assert [r[0] for r in rows[:3]] == ["0.0", "0.1", "0.2"]
    bad = [r for r in rows if r[1] == ""]
    assert bad and all(r[4] for r in bad)
    assert rows[28][4] == "malformed" and rows[29][4] == "malformed;non_finite"


@pytest.mark.parametrize("block_bytes", [40, 333, 4096])
def test_streaming_in_blocks_equals_one_shot(tmp_path, block_bytes):
    log = _log(tmp_path)
    estimate_flow_file(log, PAPER, tmp_path / "one.csv", block_bytes=1 << 24)
    estimate_flow_file(log, PAPER, tmp_path / "blocks.csv", block_bytes=block_bytes)
    assert (tmp_path / "blocks.csv").read_bytes() == (tmp_path / "one.csv").read_bytes()


@pytest.mark.parametrize("block_bytes", [1, 50, 120, 333])
def test_frozen_flags_do_not_depend_on_the_block_size(tmp_path, block_bytes):
    log = ROOT / "examples" / "logs" / "dn100-plant-log.csv"  # p2 frozen 12-17 s at 1 Hz
    estimate_flow_file(log, PAPER, tmp_path / "one.csv", block_bytes=1 << 24)
    estimate_flow_file(log, PAPER, tmp_path / "blocks.csv", block_bytes=block_bytes)
    one, blocks = _read_out(tmp_path / "one.csv"), _read_out(tmp_path / "blocks.csv")
    assert [r[4] for r in blocks] == [r[4] for r in one]
    assert [r[0] for r in blocks if "pressure_frozen" in r[4]] == [f"{t}.0" for t in range(12, 18)]


def test_summary_counts_every_flag_and_where_it_first_appears(tmp_path):
    log = _log(tmp_path)
    summary = estimate_flow_file(log, PAPER, tmp_path / "out.csv")
    rows = _read_out(tmp_path / "out.csv")
    for name in FLAG_BITS:
        assert summary.counts[name] == sum(name in r[4].split(";") for r in rows), name
    assert summary.counts["pressure_frozen"] == 70 and summary.first_line["malformed"] == 31
    assert summary.first_column["malformed"] == "p1_pa"  # "oops" in line 31
    assert summary.valid == sum(r[1] != "" for r in rows)
    assert any("m³/s" in line for line in summary.lines())
    assert BAD_FLAGS & FLAG_BITS["choked"] == 0


def test_output_may_not_overwrite_the_log(tmp_path, paper):
    log = _log(tmp_path)
    with pytest.raises(ValueError, match="would overwrite the log"):
        paper.prepare(log, log)


def test_the_characteristics_own_uncertainty_widens_the_band_when_asked():
    from valvelib.models.logistic import LogisticCv

    x = np.arange(0.0, 101.0, 10.0)
    fitted = LogisticCv.fit(x, PAPER_CV.cv(x) * (1 + 0.02 * np.cos(x))).model
    plain = SoftFlowMeter(fitted, pressure_meter())
    wide = SoftFlowMeter(fitted, pressure_meter(), cv_coverage=2.0)
    a, b = (m.estimate([30.0], [300e3], [250e3]) for m in (plain, wide))
    assert a.flow[0] == b.flow[0]
    # Eq. 4 is linear in Cv: the upper bound gains N·2σ_Cv·√((Δp + δΔp)/G)
    extra = flow_from_cv(2.0 * fitted.cv_uncertainty(30.0), 50e3 + plain.dp_error)
    assert b.flow_high[0] - a.flow_high[0] == pytest.approx(extra, rel=1e-9)
    with pytest.raises(ValueError, match="uncertainty"):
        SoftFlowMeter(TabulatedCv([0.0, 100.0], [0.0, 600.0]), pressure_meter(),
                      cv_coverage=1.0)


# -- reducers and viscosity (IEC 60534-2-1) ---------------------------------------------------
#: IEC 60534-2-1 example 1 (fluids' test case) with an inlet reducer and an outlet expander:
#: a DN80 valve between DN100 and DN90 pipes, water at 90 °C, 680 → 220 kPa (absolute).
_EX1 = dict(rho=965.4, Psat=70.1e3, Pc=22120e3, mu=3.1472e-4, P1=680e3, P2=220e3, Q=0.1,
            D1=0.1, D2=0.09, d=0.08, FL=0.9, Fd=0.46)


def _iec_valve(tmp_path, pipe=True, viscosity=None):
    from fluids.control_valve import Kv_to_Cv, rho0, size_control_valve_l

    cv = Kv_to_Cv(size_control_valve_l(**_EX1))
    text = (f'name = "IEC 60534-2-1 example 1"\nsize_mm = 80\nfl = 0.9\nfd = 0.46\n'
            f'[cv]\nmodel = "table"\nopenings = [0.0, 100.0]\ncvs = [0.0, {cv!r}]\n'
            f'[fluid]\nspecific_gravity = {965.4 / rho0!r}\nvapour_pressure_pa = 70.1e3\n'
            f'critical_pressure_pa = 22120e3\n'
            + (f"viscosity_pa_s = {viscosity!r}\n" if viscosity else "")
            + '[pressure_meters]\nspan_hi_pa = 1.0e6\n'
            + ('[pipe]\nvalve_diameter_mm = 80\nupstream_diameter_mm = 100\n'
               'downstream_diameter_mm = 90\n' if pipe else ""))
    path = tmp_path / ("pipe.toml" if pipe else "line.toml")
    path.write_text(text)
    return SoftFlowMeter.from_valve(path)


def test_soft_meter_between_reducers_meets_the_iec_example(tmp_path):
    # the Kv sized for 0.1 m³/s between the reducers: the soft meter gives the flow back
    # within 0.5 %; without the piping factor (F_P = 0.93) it is 7.5 % high. (The example
    # sits on its choked limit: with F_LP/F_P at this Kv, 0.864, Δp_max is 458 kPa against
    # the 460 kPa across the valve, so the meter may flag it choked; the flow is the same.)
    p1, p2 = _EX1["P1"] - P_ATM, _EX1["P2"] - P_ATM
    est = _iec_valve(tmp_path).estimate([100.0], [p1], [p2])
    assert est.flow[0] == pytest.approx(0.1, rel=5e-3)
    assert est.flag_names()[0] in ("", "choked")
    line = _iec_valve(tmp_path, pipe=False).estimate([100.0], [p1], [p2])
    assert line.flow[0] / 0.1 - 1 == pytest.approx(0.075, abs=0.005)


@pytest.mark.parametrize("p2", [200e3, 150e3, 120e3, 100e3, 60e3])
def test_choked_flag_between_reducers_agrees_with_fluids(tmp_path, p2):
    from valvelib.models.piping import Piping

    meter = _iec_valve(tmp_path)
    p1 = 480e3
    cv = float(meter.characteristic.cv(100.0))
    pipe = Piping(0.08, 0.1, 0.09)
    ff = FF_critical_pressure_ratio_l(70.1e3, 22120e3)
    choked = is_choked_turbulent_l(p1 - p2, p1 + P_ATM, 70.1e3, ff, FLP=pipe.flp(cv, 0.9),
                                   FP=pipe.fp(cv))
    assert bool(meter.estimate([100.0], [p1], [p2]).has("choked")[0]) == choked


def test_viscosity_lowers_a_laminar_flow_by_its_reynolds_factor(tmp_path):
    from valvelib.models.piping import viscous_flow

    p1, p2 = 300e3, 290e3
    turbulent = _iec_valve(tmp_path).estimate([5.0], [p1], [p2])
    water = _iec_valve(tmp_path, viscosity=3.1472e-4).estimate([5.0], [p1], [p2])
    assert water.flow[0] == turbulent.flow[0]                  # Re_v >> 10 000: F_R = 1
    oil = _iec_valve(tmp_path, viscosity=2.0)
    est = oil.estimate([5.0], [p1], [p2])
    cv = float(oil.characteristic.cv(5.0))
    expected = viscous_flow(turbulent.flow[0], cv, oil.kinematic_viscosity, 0.9, 0.46,
                            oil.piping)
    assert est.flow[0] == pytest.approx(expected, rel=1e-12) and est.flow[0] < turbulent.flow[0]
    assert est.flow_low[0] < est.flow[0] < est.flow_high[0]


def test_a_characteristic_in_place_of_the_valve_is_a_type_error_naming_it():
    with pytest.raises(TypeError, match="^valve must be a ValveSpec or the path of a valve "
                                        "file"):
        estimate_flow(PAPER_CV, 50.0, 2e5, 1e5)


@pytest.mark.parametrize("argument", ["opening", "p1", "p2"])
def test_a_number_given_as_text_is_a_type_error_naming_it(argument):
    values = {"opening": 50.0, "p1": 2e5, "p2": 1e5, argument: "50"}
    with pytest.raises(TypeError, match=f"^{argument} must be a real number"):
        estimate_flow(PAPER, **values)


def test_samples_of_two_dimensions_are_refused_not_flattened():
    with pytest.raises(ValueError, match=r"^p1 must be a number or a 1-D array of them \[Pa\]"):
        estimate_flow(PAPER, [50.0, 60.0], np.full((2, 1), 2e5), [1e5, 1e5])


def test_a_dp_given_as_text_or_in_two_dimensions_is_refused(paper):
    with pytest.raises(TypeError, match="^dp must be a real number"):
        paper.estimate([50.0], dp="20e3")
    with pytest.raises(ValueError, match=r"^dp must be a number or a 1-D array of them \[Pa\]"):
        paper.estimate([50.0, 60.0], dp=np.full((2, 1), 20e3))


# ------------------------------------------------------- one Δp transmitter, timestamps
def test_dp_transmitter_gives_eq4_of_its_reading(paper, sg20):
    est = paper.estimate([50.0, 80.0], dp=[20e3, 5e3])
    np.testing.assert_allclose(est.flow, [_q(_cv(50.0), 20e3, sg20), _q(_cv(80.0), 5e3, sg20)],
                               rtol=1e-9)
    assert est.flags.tolist() == [0, 0]


def test_dp_transmitter_band_is_one_readings_error(paper, sg20):
    m = paper.meter
    one = m.accuracy * m.span + m.zero_floor + 0.5 * m.resolution + 2.0 * m.noise_std
    assert paper.dp_transmitter_error == pytest.approx(one)
    assert paper.dp_transmitter_error < paper.dp_error  # one reading, not a difference
    est = paper.estimate([50.0], dp=[20e3])
    u = paper.cv_uncertainty
    assert est.flow_high[0] == pytest.approx(_q(_cv(50.0) * (1 + u), 20e3 + one, sg20),
                                             rel=1e-9)
    assert est.flow_low[0] == pytest.approx(_q(_cv(50.0) * (1 - u), 20e3 - one, sg20),
                                            rel=1e-9)


def test_dp_alone_cannot_see_choked_flow_and_with_p1_it_can(paper, sg20):
    # 80 % open, p1 = 100 kPa gauge: Δp = 90 kPa is beyond F_L²·(p1 − F_F·p_v)
    gauges = paper.estimate([80.0], [100e3], [10e3])
    with_p1 = paper.estimate([80.0], [100e3], dp=[90e3])
    alone = paper.estimate([80.0], dp=[90e3])
    assert gauges.flag_names() == with_p1.flag_names() == ["choked"]
    assert with_p1.flow[0] == pytest.approx(gauges.flow[0], rel=1e-12)
    assert alone.flag_names() == [""]
    assert alone.flow[0] == pytest.approx(_q(_cv(80.0), 90e3, sg20), rel=1e-9)
    assert alone.flow[0] > with_p1.flow[0]  # Eq. 4 beyond the choke: an overestimate


@pytest.mark.parametrize("dp, p1, flags", [
    (-5e3, None, "out_of_range;reverse_flow"),  # below the transmitter's span (0 Pa)
    (600e3, None, "out_of_range"),
    (math.nan, None, "non_finite"),
    (20e3, math.nan, "non_finite"),
    (20e3, 600e3, "out_of_range"),
])
def test_a_bad_dp_sample_is_flagged(paper, dp, p1, flags):
    est = paper.estimate([50.0], None if p1 is None else [p1], dp=[dp])
    assert est.flag_names() == [flags]
    assert not est.valid[0] and np.isnan(est.flow[0])


def test_a_missing_p2_does_not_matter_to_a_dp_sample(paper):
    est = paper.estimate([50.0], [2e5], dp=[20e3])
    assert est.flags[0] == 0  # p2 is not a channel of this sample


def test_frozen_dp_transmitter_is_flagged():
    meter = SoftFlowMeter(PAPER_CV, pressure_meter(), frozen_samples=4)
    dp = np.array([2e4] * 5 + [2.1e4, 2.2e4, 2.3e4])
    est = meter.estimate(np.full(dp.size, 50.0), dp=dp)
    assert est.has("pressure_frozen").tolist() == [True] * 5 + [False] * 3


def test_small_dp_of_a_transmitter_is_its_own_resolution(tmp_path):
    valve = tmp_path / "dp.toml"
    valve.write_text(PAPER.read_text() + "\n[dp_meter]\nname = \"DP-50\"\nspan_lo_pa = "
                     "0.0\nspan_hi_pa = 50e3\naccuracy = 0.00075\nresolution_bits = 16\n")
    meter = SoftFlowMeter.from_valve(valve)
    step = 50e3 / 65536
    assert meter.dp_floor_for(DP_ONLY) == pytest.approx(2 * step)
    assert meter.dp_floor_for() == pytest.approx(2 * 500e3 / 65536)
    est = meter.estimate([50.0, 50.0, 50.0], dp=[1.5 * step, 20e3, 50e3])
    assert est.flag_names() == ["dp_low", "", "out_of_range"]  # 50 kPa: saturated
    m = meter.dp_meter
    assert meter.dp_transmitter_error == pytest.approx(
        0.00075 * 50e3 + m.zero_floor + 0.5 * step + 2.0 * m.noise_std)


@pytest.mark.parametrize("kwargs, match", [
    ({}, r"p1 and p2 \(two gauge meters \[Pa\]\) or dp"),
    ({"p1": [2e5]}, r"p1 and p2 .* or dp"),
    ({"p1": [2e5], "p2": [1e5], "dp": [1e5]}, "give p2 or dp, not both"),
    ({"dp": [1e5, 2e5]}, r"dp must have one value per sample \(1\), got 2"),
])
def test_pressure_arguments_are_checked(paper, kwargs, match):
    with pytest.raises(ValueError, match=match):
        paper.estimate([50.0], **kwargs)


def _dp_log(tmp_path, n=300, seed=3, p1=False, stamps=None):
    """A log of one Δp transmitter at 10 Hz, in seconds or in timestamps of the kind
    ``stamps`` (a key of :data:`_OFFSETS`), with a frozen run and two bad lines."""
    rng = np.random.default_rng(seed)
    x = rng.uniform(-2, 102, n)
    dp = rng.uniform(-1e4, 3e5, n)
    up = dp + rng.uniform(0, 2e5, n)
    dp[40:110] = dp[40]  # a frozen transmitter, 6.9 s
    head = ("timestamp" if stamps else "time_s") + ",opening_pct," + ("p1_pa," if p1 else "") \
        + "dp_pa,status"
    lines = [head]
    for i in range(n):
        t = _stamp(i * 0.1, stamps) if stamps else f"{i * 0.1:.1f}"
        lines.append(f"{t},{x[i]:.3f}," + (f"{up[i]:.1f}," if p1 else "") + f"{dp[i]:.1f},OK")
    fields = lines[20].split(",")
    lines[20] = ",".join([fields[0], "ERR"] + fields[2:-1])  # text, and a field short
    lines[21] = lines[21].split(",")[0] + ",50"
    path = tmp_path / "dp-log.csv"
    path.write_text("\n".join(lines) + "\n")
    return path


_OFFSETS = {"naive": "", "Z": "Z", "+02:00": "+02:00"}


def _stamp(t, kind):
    """An ISO 8601 timestamp t seconds after 2024-03-01 23:59:55 (local, Z or +02:00)."""
    whole = int(math.floor(t + 1e-9))
    frac = round((t - whole) * 1000)
    total = 23 * 3600 + 59 * 60 + 55 + whole
    d, total = divmod(total, 86400)
    h, rem = divmod(total, 3600)
    mi, sec = divmod(rem, 60)
    return f"2024-03-{1 + d:02d}T{h:02d}:{mi:02d}:{sec:02d}.{frac:03d}{_OFFSETS[kind]}"


@pytest.mark.parametrize("p1", [False, True])
def test_dp_log_rows_match_the_in_memory_estimate(tmp_path, paper, p1):
    log = _dp_log(tmp_path, p1=p1)
    summary = estimate_flow_file(log, PAPER, tmp_path / "out.csv")
    rows = _read_out(tmp_path / "out.csv")
    data = read_plant_log(log)
    est = paper.estimate(data["opening_pct"], data.get("p1_pa"), dp=data["dp_pa"],
                         time=data["time_s"])
    assert len(rows) == len(est) == summary.samples == 300
    _assert_rows_are(rows, est, data["malformed"])
    assert summary.counts["pressure_frozen"] == 70
    assert summary.first_column["malformed"] == "opening_pct"
    assert (summary.counts["choked"] > 0) == p1
    assert any("no p1_pa: choked flow is not checked" in n for n in summary.notes) != p1
    assert any("[dp_meter]" in n for n in summary.notes)


@pytest.mark.parametrize("kind", sorted(_OFFSETS))
def test_timestamp_log_keeps_the_timestamp_and_counts_seconds_from_the_first(tmp_path,
                                                                              paper, kind):
    log = _dp_log(tmp_path, n=120, stamps=kind)
    estimate_flow_file(log, PAPER, tmp_path / "out.csv")
    text = (tmp_path / "out.csv").read_text().splitlines()
    assert tuple(text[0].split(",")) == TIMESTAMP_OUTPUT_COLUMNS
    rows = [r.split(",") for r in text[1:]]
    logged = [line.split(",")[0] for line in log.read_text().splitlines()[1:]]
    good = [i for i, r in enumerate(rows) if "malformed" not in r[5]]
    assert [rows[i][0] for i in good] == [logged[i] for i in good]
    # across midnight (23:59:55 + 12 s), to the millisecond, exactly
    np.testing.assert_array_equal([float(rows[i][1]) for i in good],
                                  [round(i * 0.1, 1) for i in good])
    assert rows[0][:2] == [logged[0], "0"] and rows[1][1] == "0.1"
    seconds = tmp_path / "s.csv"
    estimate_flow_file(_dp_log(tmp_path, n=120), PAPER, seconds)
    same = [r.split(",") for r in seconds.read_text().splitlines()[1:]]
    assert [r[2:] for r in rows] == [r[1:] for r in same]  # the same flows as in seconds


def test_mixed_bad_row_is_flagged_and_named(tmp_path):
    log = tmp_path / "log.csv"
    log.write_text("timestamp,opening_pct,p1_pa,dp_pa\n"
                   "2024-03-01T12:00:00+02:00,50,150000,20000\n"
                   "2024-03-01T12:00:01,ERR,150000,,extra\n"          # every fault at once
                   "3.5,50,150000,20000\n"                            # seconds among stamps
                   "2024-03-01T11:59:59.5+02:00,50,150000,20000\n"    # before the first
                   "2024-03-01T10:00:02Z,50,150000,21000\n")
    summary = estimate_flow_file(log, PAPER, tmp_path / "out.csv")
    rows = [r.split(",") for r in (tmp_path / "out.csv").read_text().splitlines()[1:]]
    assert [r[5] for r in rows] == ["", "malformed;non_finite", "malformed", "time_order", ""]
    assert [r[0] for r in rows] == ["2024-03-01T12:00:00+02:00", "", "",
                                    "2024-03-01T11:59:59.5+02:00", "2024-03-01T10:00:02Z"]
    assert [r[1] for r in rows] == ["0", "", "", "-0.5", "2"]
    assert summary.first_line["malformed"] == 3 and summary.first_column["malformed"] == \
        "timestamp"
    assert summary.first_column["time_order"] == "timestamp"
    assert summary.first_column["non_finite"] == "dp_pa"


@pytest.mark.parametrize("block_bytes", [1, 60, 777, 1 << 24])
@pytest.mark.parametrize("p1, stamps", [(False, None), (True, None), (False, "Z"),
                                        (True, "+02:00")])
def test_dp_and_timestamp_logs_stream_the_same_in_small_and_large_blocks(
        tmp_path, block_bytes, p1, stamps):
    log = _dp_log(tmp_path, p1=p1, stamps=stamps)
    one = estimate_flow_file(log, PAPER, tmp_path / "one.csv", block_bytes=1 << 26)
    blocks = estimate_flow_file(log, PAPER, tmp_path / "blocks.csv", block_bytes=block_bytes)
    assert (tmp_path / "blocks.csv").read_bytes() == (tmp_path / "one.csv").read_bytes()
    assert blocks.counts == one.counts and blocks.first_line == one.first_line


def test_the_valve_files_water_is_the_valve_specs(paper):
    spec = load_valve(PAPER)
    assert paper.specific_gravity == spec.specific_gravity()
    assert paper.vapour_pressure == spec.vapour_pressure()


def test_stored_water_tables_are_the_computed_ones(tmp_path, monkeypatch):
    from valvelib.analysis import soft_meter
    from valvelib.models.water import water_specific_gravity

    monkeypatch.setattr(soft_meter, "cache_dir", lambda: tmp_path)
    k = np.array([280.0, 293.15, 350.0])
    first = soft_meter._stored("sg", lambda: water_specific_gravity(k))
    assert (tmp_path / "soft_meter" / "sg.npy").is_file()
    again = soft_meter._stored("sg", lambda: pytest.fail("computed again"))
    np.testing.assert_array_equal(again, first)
    np.testing.assert_array_equal(first, water_specific_gravity(k))


def test_a_process_estimating_a_log_imports_no_scipy_fit_or_spline(tmp_path):
    import os
    import subprocess
    import sys

    log = _log(tmp_path, temperature=True)
    code = ("import sys\nfrom valvelib.analysis.soft_meter import estimate_flow_file\n"
            f"estimate_flow_file({str(log)!r}, {str(PAPER)!r}, {str(tmp_path / 'o.csv')!r})\n"
            "print(sorted(m for m in ('scipy.optimize', 'scipy.interpolate') "
            "if m in sys.modules))")
    runs = [subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           check=True, env=dict(os.environ)) for _ in range(2)]
    assert runs[1].stdout.strip() == "[]"  # the second: water's G stored by the first
