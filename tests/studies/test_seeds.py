"""Tests of valvelib.studies.seeds and valvelib.plots.seeds: headline numbers over seeds."""

import json
import math

import numpy as np
import pytest
from matplotlib.figure import Figure

from valvelib.models.actuator import ValveActuator
from valvelib.plots.seeds import plot_seed_study
from valvelib.rigs.dn100 import true_characteristic
from valvelib.sim.commissioning import commission_valve
from valvelib.sim.scenarios import run_scenario
from valvelib.studies.seeds import (
    N_SEEDS,
    SeedStudy,
    cv_fit_study,
    flow_study,
    identification_study,
    position_study,
)


@pytest.fixture(scope="module")
def synthetic():
    return SeedStudy("synthetic", np.arange(5),
                     {"a": np.array([1.0, 2.0, 3.0, 4.0, 100.0]),
                      "b": np.array([0.5, np.nan, 0.5, 0.5, 0.5])},
                     {"a": "N·m"})


# -- the record -------------------------------------------------------------------------------
def test_summary_keys_and_values(synthetic):
    s = synthetic.summary()
    assert set(s) == {"a", "b"}
    assert set(s["a"]) == {"p50", "p95", "tail", "min", "max", "n_seeds", "unit"}
    assert s["a"]["p50"] == 3.0 and s["a"]["min"] == 1.0 and s["a"]["max"] == 100.0
    assert s["a"]["p95"] == pytest.approx(np.percentile([1, 2, 3, 4, 100], 95))
    assert s["a"]["n_seeds"] == 5 and s["a"]["unit"] == "N·m" and s["b"]["unit"] == ""
    assert set(synthetic.summary(["b"])) == {"b"}
    json.dumps(synthetic.as_dict())


def test_percentile_ignores_nan(synthetic):
    assert synthetic.percentile("b", 50) == 0.5
    assert synthetic.percentile("a", 0) == 1.0 and synthetic.percentile("a", 100) == 100.0
    assert synthetic.scatter("a") == pytest.approx(synthetic.percentile("a", 95) - 3.0)
    empty = SeedStudy("nan", np.arange(2), {"x": [np.nan, np.nan]})
    assert math.isnan(empty.percentile("x", 50))


def test_p95_of_a_signed_error_is_of_its_magnitude():
    st = SeedStudy("signed", np.arange(5), {"e": [-5.0, -4.0, -3.0, -2.0, 1.0]}, tails={"e": "abs"})
    s = st.summary()["e"]
    assert s["p50"] == -3.0 and s["tail"] == "abs"
    assert s["p95"] == pytest.approx(np.percentile([5, 4, 3, 2, 1], 95))  # not the good tail
    assert st.scatter("e") == pytest.approx(np.percentile([5, 4, 3, 2, 1], 95) - 3.0)


def test_p95_of_a_fit_quality_is_its_lower_tail():
    st = SeedStudy("fit", np.arange(5), {"r2": [0.9, 0.99, 0.995, 0.999, 0.9999]},
                   tails={"r2": "lower"})
    assert st.summary()["r2"]["p95"] == pytest.approx(np.percentile(st["r2"], 5))
    assert st.worst("r2") < st.percentile("r2", 50)


def test_tails_are_checked():
    with pytest.raises(ValueError, match=r"tails\['x'\] must be one of"):
        SeedStudy("bad", np.arange(2), {"x": [1.0, 2.0]}, tails={"x": "both"})
    with pytest.raises(ValueError, match="unknown metric 'y'"):
        SeedStudy("bad", np.arange(2), {"x": [1.0, 2.0]}, tails={"y": "abs"})


def test_reproduces_holds_within_the_reference_scatter_either_way(synthetic):
    p50, p95 = synthetic.percentile("a", 50), synthetic.worst("a")
    spread = p95 - p50
    assert synthetic.reproduces("a", p50, p95)
    assert synthetic.reproduces("a", p50 + 0.9 * spread, p95 - 0.9 * spread, k=2.0)
    assert synthetic.reproduces("a", p50 + 0.4 * spread, p95 + 0.4 * spread)
    with pytest.raises(AssertionError, match="the reference"):
        synthetic.reproduces("a", p50 - 2.0 * spread, p95 - 2.0 * spread)  # got worse
    with pytest.raises(AssertionError):
        synthetic.reproduces("a", p50 + 2.0 * spread, p95 + 2.0 * spread)  # got better
    with pytest.raises(ValueError, match="k must be"):
        synthetic.reproduces("a", p50, p95, k=0.0)


def test_one_value_per_seed_is_required():
    with pytest.raises(ValueError, match="values\\['x'\\] must hold one value per seed"):
        SeedStudy("bad", np.arange(3), {"x": [1.0, 2.0]})


def test_unknown_metric_is_named(synthetic):
    with pytest.raises(KeyError, match="unknown metric 'c'"):
        synthetic["c"]


def test_plot_seed_study_returns_a_figure(synthetic):
    fig = plot_seed_study(synthetic, reference={"a": 2.5}, title="t")
    assert isinstance(fig, Figure)
    visible = [ax for ax in fig.axes if ax.get_visible()]
    assert len(visible) == 2
    labels = [t.get_text() for t in visible[0].get_legend().get_texts()]
    assert any(label.startswith("reference 2.5") for label in labels)
    assert visible[0].get_ylabel() == "a [N·m]"
    assert isinstance(synthetic.plot(["a"]), Figure)
    with pytest.raises(ValueError, match="metrics"):
        plot_seed_study(synthetic, metrics=[])


# -- the studies (seeds 0 and 1: the cached commissionings) ------------------------------------
def test_cv_fit_study_reports_each_seeds_fit_against_the_truth():
    st = cv_fit_study(2, "paper", progress=False)
    assert st.n_seeds == 2 and N_SEEDS >= 20
    for s in (0, 1):
        fit = commission_valve(s, "paper").cv_fit
        assert st["x0"][s] == fit.model.x0 and st["r_squared"][s] == fit.r_squared
    x = np.arange(10.0, 100.0 + 1e-9, 0.5)
    err = (commission_valve(0, "paper").cv_model.cv(x) / true_characteristic().cv(x) - 1) * 100
    assert st["max_error_pct"][0] == pytest.approx(np.max(np.abs(err)))
    assert np.all(st["max_error_pct"] > 0.5)          # a fit is not the truth
    assert st.units["x0"] == "%"
    with pytest.raises(ValueError, match="cv_test"):
        cv_fit_study(2, "vendor")
    with pytest.raises(ValueError, match="n_seeds"):
        cv_fit_study(0)


def test_identification_study_errors_are_against_the_mean_levels():
    st = identification_study(2, progress=False)
    truth = ValveActuator()
    for s in (0, 1):
        vc = commission_valve(s)
        assert st["inertia_error"][s] == pytest.approx(vc.drive_fit.inertia / truth.inertia - 1)
        assert st["damping_error"][s] == pytest.approx(vc.drive_fit.damping / truth.damping - 1)
    # the rig sees the mean of the two directions' levels: Fc within 0.3 %
    assert np.all(np.abs(st["fc_error"]) < 3e-3)
    assert np.all(np.abs(st["inertia_error"]) < 5e-3)
    assert np.all(st["r_squared_static"] > 0.995)


def test_position_study_runs_each_seeds_commissioned_controller():
    st = position_study(["position_hold_smc_lugre"], 2, metrics=["hold_slips",
                                                                "hold_p2p_counts"],
                        progress=False)
    assert set(st.values) == {"position_hold_smc_lugre/hold_slips",
                              "position_hold_smc_lugre/hold_p2p_counts"}
    assert st.units["position_hold_smc_lugre/hold_p2p_counts"] == "counts"
    np.testing.assert_array_equal(st["position_hold_smc_lugre/hold_slips"], 0.0)
    again = run_scenario("position_hold_smc_lugre", seed=1).metrics(skip=2.5)
    assert st["position_hold_smc_lugre/hold_p2p_counts"][1] == again["hold_p2p_counts"]


def test_flow_study_averages_as_asked():
    st = flow_study("flow_ramp", 1, average=1.0, progress=False)
    res = run_scenario("flow_ramp", seed=0)
    assert st["n_valid"][0] == res.error_statistics()["n_valid"]
    assert st["rmse_pct_of_reading"][0] == res.error_statistics()["rmse_pct_of_reading"]
    single = flow_study("flow_ramp", 1, average=0.1, progress=False)
    assert single["n_valid"][0] > 5 * st["n_valid"][0]
