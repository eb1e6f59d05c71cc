"""Tests of valvelib.plots.cv: figures of a user's Cv data speak of that data."""

import numpy as np
import pytest

from valvelib.analysis.cv_fit import compare_logistic
from valvelib.models.logistic import PAPER_CV, LogisticCv
from valvelib.plots.cv import plot_cv_fit

EXAMPLES = __import__("pathlib").Path(__file__).resolve().parents[2] / "examples" / "valves"
X = np.arange(0.0, 101.0, 10.0)


def labels(ax):
    return [line.get_label() for line in ax.get_lines() if not line.get_label().startswith("_")]


def test_a_fit_plots_its_own_points_without_the_papers_curve():
    fig = LogisticCv.fit(X, 1.5 * PAPER_CV.cv(X)).plot(label="DN200 vendor table")
    ax = fig.axes[0]
    assert ax.get_title() == "LogisticCv fitted to the DN200 vendor table Cv points"
    assert labels(ax)[0] == "DN200 vendor table"
    assert not any("paper" in t or "virtual" in t for t in labels(ax) + [ax.get_title()])


def test_a_fit_draws_the_papers_curve_when_asked():
    fit = LogisticCv.fit(X, 1.5 * PAPER_CV.cv(X))
    assert "paper's Eq. (2), R² = 0.99953" in labels(fit.plot(paper=PAPER_CV).axes[0])


def test_the_papers_figure_3_keeps_its_bench_and_curve():
    fit = LogisticCv.fit(X, PAPER_CV.cv(X))
    ax = plot_cv_fit(X, PAPER_CV.cv(X), fit).axes[0]
    assert ax.get_title() == "Fig. 3: estimated flow coefficient"
    assert labels(ax)[0] == "measured (virtual bench)" and len(labels(ax)) == 3


def test_a_residual_beyond_the_axis_is_marked_with_its_value():
    cmp = compare_logistic(EXAMPLES / "valmate-dn100-cv.csv")
    axr = cmp.plot().axes[1]
    worst = np.nanmin(cmp.residual_pct)
    assert worst < -100.0 and axr.get_ylim() == pytest.approx((-100.0, 100.0))
    assert f"{worst:+.0f} %" in [t.get_text() for t in axr.texts]


def test_the_pchip_curve_starts_at_the_tables_first_point(tmp_path):
    table = tmp_path / "from-10-degrees.csv"
    rows = "\n".join(f"{a},{c}" for a, c in zip(range(10, 100, 10),
                                                (1.7, 15, 48, 107, 196, 318, 463, 589, 647),
                                                strict=True))
    table.write_text("angle_deg,cv\n" + rows + "\n")
    cmp = compare_logistic(table)
    (pchip,) = [ln for ln in cmp.plot().axes[0].get_lines() if "PCHIP" in ln.get_label()]
    assert pchip.get_xdata()[0] == pytest.approx(cmp.opening.min())
    assert pchip.get_ydata()[0] == pytest.approx(1.7)
