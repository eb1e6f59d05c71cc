"""Eq. 2's fit says when it makes no physical sense (models.logistic.logistic_problems)."""

import warnings

import numpy as np
import pytest

from valvelib.models.logistic import (
    PAPER_CV,
    Eq2FitWarning,
    LogisticCv,
    logistic_problems,
)
from valvelib.rigs.cv_library import published_characteristics


def _valmate_dn200():
    """The published Valmate DN200 split-shaft table: (opening [%], Cv [US Cv])."""
    (shape,) = [s for s in published_characteristics() if s.name == "valmate-split-shaft-dn200"]
    return shape.opening(), np.asarray(shape.cv, float)


def test_the_papers_fit_is_physical():
    x = np.arange(0.0, 101.0, 10.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error", Eq2FitWarning)
        fit = LogisticCv.fit(x, PAPER_CV.cv(x))
    assert fit.problems == ()


def test_an_inflection_beyond_the_travel_warns_and_is_listed():
    x, cv = _valmate_dn200()
    with pytest.warns(Eq2FitWarning, match="x0 = .* outside the travel 0-100 %"):
        fit = LogisticCv.fit(x, cv, sigma=np.maximum(cv, 1e-3 * cv.max()))
    assert any("x0" in p and "outside" in p for p in fit.problems)


def test_an_undetermined_parameter_is_named_with_its_relative_error():
    x, cv = _valmate_dn200()
    with pytest.warns(Eq2FitWarning):
        fit = LogisticCv.fit(x, cv, sigma=np.maximum(cv, 1e-3 * cv.max()))
    assert any(p.startswith("a = ") and "exceeds 100 %" in p for p in fit.problems)


def test_a_valve_that_does_not_close_is_named():
    leaky = LogisticCv(a=800.0, b=700.0, x0=60.0, p=2.5)     # Cv(0) = 100 of ~790
    (problem,) = logistic_problems(leaky)
    assert problem.startswith("Cv(0) = 100 US Cv") and "does not close" in problem


def test_a_tight_parameter_is_not_a_problem():
    assert logistic_problems(PAPER_CV, {"a": 1.0, "b": 1.0, "x0": 0.5, "p": 0.01}) == ()


def test_problems_need_a_logistic():
    with pytest.raises(TypeError, match="model must be a LogisticCv"):
        logistic_problems("logistic")


def test_kernel_table_is_the_one_of_the_ufuncs():
    from valvelib.models.cv import CvCharacteristic

    np.testing.assert_array_equal(PAPER_CV.kernel_table(),
                                  CvCharacteristic.kernel_table(PAPER_CV))
