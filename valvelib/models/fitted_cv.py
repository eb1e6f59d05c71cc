"""Fitted Cv characteristics: the protocol, the record of a fit, and the registry of models.

A characteristic fitted to measured Cv points (Eq. 1 at the bench, a vendor's table) is a
:class:`FittedCv`: besides ``cv`` and ``opening`` (:class:`~valvelib.models.cv.CvCharacteristic`)
it has

* ``fit(opening, cv, sigma=None)``, a classmethod that returns a :class:`CvFit` (the model,
  Eq. 3's R², the residuals, the parameters' covariance);
* :meth:`~FittedCv.parameters`, :attr:`~FittedCv.parameter_names` and
  :meth:`~FittedCv.with_parameters` (the same kind of curve with other parameter values);
* :meth:`~FittedCv.parameter_jacobian`, ∂Cv/∂(parameters) at each opening (by default
  central differences through :meth:`~FittedCv.with_parameters`; Eq. 2 gives its own);
* :meth:`~FittedCv.cv_uncertainty`, the 1-σ of Cv at each opening [US Cv] from the fit's
  covariance (delta method), which the error budget of Eq. 4, the soft meter's band and
  the flow controllers can use.

:data:`CV_MODELS` names the models a valve file's ``[cv] model = ...`` and the Cv bench's
fit accept. The built-in entries are dotted paths, resolved when a name is looked up (the
model's module imports this one, not the other way round), so a model of the package is
one file plus one line here; a model defined elsewhere is one
:func:`register_cv_model` call.

Examples
--------
>>> import numpy as np
>>> x = np.arange(0.0, 101.0, 10.0)
>>> fit = fit_cv("logistic", x, cv_model("logistic")(767.25, 766.38, 68.75, 2.67).cv(x))
>>> round(fit.model.x0, 3), cv_model_names()[:2]
(68.75, ('logistic', 'table'))
"""

from __future__ import annotations

import importlib
import warnings
from dataclasses import dataclass, field

import numpy as np

from ..core.plotting import figure
from ..core.validate import as_output, as_samples, check_in_range
from .cv import CvCharacteristic, r_squared

__all__ = ["FittedCv", "CvFit", "CV_MODELS", "register_cv_model", "cv_model",
           "cv_model_names", "fit_cv", "least_squares_fit", "check_fit_data",
           "jacobian_uncertainty"]


def curve_fit(*args, **kwargs):
    """``scipy.optimize.curve_fit``, imported at the first fit (importing scipy.optimize
    costs a command more than the rest of its start-up)."""
    from scipy.optimize import curve_fit as fit

    return fit(*args, **kwargs)


@dataclass(frozen=True)
class CvFit:
    """A characteristic fitted to measured Cv points (``FittedCv.fit``).

    Attributes
    ----------
    model : FittedCv
        The fitted characteristic (it carries the covariance, so it knows its
        :meth:`~FittedCv.cv_uncertainty`).
    r_squared : float
        Eq. (3) over the fitted points [-].
    stderr : dict[str, float]
        Standard error of each parameter (for Eq. 2 ``a``, ``b``, ``x0``, ``p``), from the
        covariance of the least-squares fit [same units as the parameter].
    residuals : numpy.ndarray
        ``cv - model.cv(opening)`` at the fitted points [US Cv].
    covariance : numpy.ndarray or None
        Parameter covariance in the order of ``model.parameter_names`` (None for a curve
        through the points).
    opening : numpy.ndarray
        The fitted openings [%].
    cv : numpy.ndarray
        The fitted (measured) Cv [US Cv].
    problems : tuple of str
        What makes the fitted curve physically doubtful, one sentence each (empty when
        nothing does; e.g. :func:`valvelib.models.logistic.logistic_problems` for Eq. 2).
    """

    model: "FittedCv"
    r_squared: float
    stderr: dict
    residuals: np.ndarray
    covariance: np.ndarray | None
    opening: np.ndarray = field(default=None, repr=False)
    cv: np.ndarray = field(default=None, repr=False)
    problems: tuple = ()

    def cv_uncertainty(self, opening):
        """1-σ of the fitted Cv at ``opening`` [% of travel] from this fit's covariance and
        the model's parameter Jacobian (delta method) [US Cv].

        Raises
        ------
        ValueError
            If the fit has no covariance (a curve through the points).
        """
        if self.covariance is None:
            raise ValueError("this fit has no covariance (the curve passes the points): "
                             "its Cv has no uncertainty to give")
        x = np.atleast_1d(check_in_range(opening, "opening", 0.0, 100.0, "%")).astype(float)
        out = jacobian_uncertainty(self.model.parameter_jacobian(x), self.covariance)
        return as_output(out if np.ndim(opening) else out[0])

    def plot(self, paper=None, label: str = "measured"):
        """The fitted points (``label`` says what they are), the fitted curve and its
        residuals → Figure; the paper's Eq. 2 too only when asked (``paper=PAPER_CV``)."""
        return figure("plot_cv_fit", self.opening, self.cv, self, paper=paper, label=label,
                      title=f"{type(self.model).__name__} fitted to the {label} Cv points")


def jacobian_uncertainty(jac, covariance) -> np.ndarray:
    """√diag(J·Σ·Jᵀ): the 1-σ of a fitted quantity from its parameter Jacobian ``jac``
    (n × k) and covariance Σ (k × k), the delta method [unit of the quantity].

    References
    ----------
    .. [1] JCGM 100:2008, Evaluation of measurement data, Guide to the expression of uncertainty in
       measurement (GUM), clause 5.1 (the law of propagation of uncertainty).
    """
    var = np.einsum("ij,jk,ik->i", jac, np.asarray(covariance, float), jac)
    return np.sqrt(np.maximum(var, 0.0))


class FittedCv(CvCharacteristic):
    """A characteristic with parameters fitted to measured points (module docstring).

    A subclass defines :attr:`parameter_names`, :meth:`parameters`,
    :meth:`with_parameters` and the classmethod ``fit``; it may override
    :meth:`parameter_jacobian` with an analytic one. Its instances carry the fit's
    ``covariance`` (None when not fitted) and, like every model the engines cache, are
    hashable by value (the covariance not included).
    """

    #: Names of the parameters, in the order of :meth:`parameters` and of the covariance.
    parameter_names: tuple = ()
    covariance = None

    def parameters(self) -> np.ndarray:  # pragma: no cover - abstract
        """The parameter values, in the order of :attr:`parameter_names`."""
        raise NotImplementedError

    def with_parameters(self, values) -> "FittedCv":  # pragma: no cover - abstract
        """The same kind of curve with the parameters ``values`` (no covariance)."""
        raise NotImplementedError

    @classmethod
    def from_parameters(cls, **values) -> "FittedCv":
        """The curve with its parameters given by name (a valve file's ``[cv].parameters``);
        by default the class called with them."""
        return cls(**values)

    @classmethod
    def fit(cls, opening, cv, sigma=None) -> CvFit:  # pragma: no cover - abstract
        """Fit the model to measured points: openings [%], Cv [US Cv], optional σ [US Cv]."""
        raise NotImplementedError

    def parameter_jacobian(self, opening) -> np.ndarray:
        """∂Cv/∂(parameters) at each opening [US Cv per unit of the parameter], (n, k).

        Central differences of :meth:`with_parameters` (relative step 1e-6); a model with
        closed-form derivatives overrides it.
        """
        x = np.atleast_1d(check_in_range(opening, "opening", 0.0, 100.0, "%")).astype(float)
        theta = np.asarray(self.parameters(), dtype=float)
        jac = np.empty((x.size, theta.size))
        for j in range(theta.size):
            h = 1e-6 * max(abs(theta[j]), 1e-9)
            up, down = theta.copy(), theta.copy()
            up[j] += h
            down[j] -= h
            jac[:, j] = ((np.asarray(self.with_parameters(up).cv(x), float)
                          - np.asarray(self.with_parameters(down).cv(x), float)) / (2 * h))
        return jac

    def cv_uncertainty(self, opening):
        """1-σ of Cv at ``opening`` [%] from the fit's covariance (delta method) [US Cv].

        Raises
        ------
        ValueError
            If the curve carries no covariance (it was not fitted to data).
        """
        if self.covariance is None:
            raise ValueError(f"this {type(self).__name__} carries no covariance (it was not "
                             "fitted to data): its Cv has no uncertainty to give")
        x = np.atleast_1d(check_in_range(opening, "opening", 0.0, 100.0, "%")).astype(float)
        out = jacobian_uncertainty(self.parameter_jacobian(x), self.covariance)
        return as_output(out if np.ndim(opening) else out[0])


def check_fit_data(opening, cv, sigma=None, min_points: int = 5):
    """The points of a fit as float arrays ``(x, y, sigma)``, or ValueError saying what is
    wrong (lengths, fewer than ``min_points`` distinct openings, non-finite or negative
    values, constant data, bad σ)."""
    x = as_samples(opening, "opening", "[%]")
    y = as_samples(cv, "cv", "[US Cv]")
    if x.size != y.size:
        raise ValueError(f"opening and cv must have the same length ({x.size} != {y.size})")
    if x.size < min_points:
        raise ValueError(f"fit needs at least {min_points} points (got {x.size})")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise ValueError("opening and cv must be finite (NaN or infinite value in the data)")
    check_in_range(x, "opening", 0.0, 100.0, "%")
    if np.any(y < 0):
        raise ValueError("cv must be >= 0 US Cv")
    if np.unique(x).size < min_points:
        raise ValueError(f"fit needs at least {min_points} distinct openings")
    if np.ptp(y) <= 0:
        raise ValueError("cv must vary with opening (constant data cannot be fitted)")
    if sigma is not None:
        sigma = as_samples(sigma, "sigma", "[US Cv]")
        if sigma.shape != x.shape or not np.all(np.isfinite(sigma)) or np.any(sigma <= 0):
            raise ValueError("sigma must be finite and > 0, one value per point [US Cv]")
    return x, y, sigma


def least_squares_fit(curve, x, y, starts, bounds, sigma=None, what="the fit"):
    """Nonlinear least squares of ``curve(x, *params)`` to ``y`` from each starting guess
    (``scipy.optimize.curve_fit``); the best converged one as ``(params, covariance)``.

    Parameters
    ----------
    curve : callable
        ``curve(x, *params)`` [US Cv].
    x, y : numpy.ndarray
        Openings [%] and measured Cv [US Cv].
    starts : sequence of sequences
        Starting guesses of the parameters.
    bounds : (lower, upper)
        Bounds of the parameters (``curve_fit``'s).
    sigma : numpy.ndarray, optional
        Uncertainty of each point [US Cv] (weights 1/σ²); default equal weights.
    what : str
        Name of the fit in the error message.

    Raises
    ------
    ValueError
        If no start converges to finite parameters and covariance.
    """
    from scipy.optimize import OptimizeWarning

    best = None
    for guess in starts:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("error", OptimizeWarning)
                popt, pcov = curve_fit(curve, x, y, p0=guess, sigma=sigma, bounds=bounds,
                                       maxfev=20000)
        except (RuntimeError, OptimizeWarning, ValueError):
            continue
        if not np.all(np.isfinite(popt)) or not np.all(np.isfinite(pcov)):
            continue
        res = y - curve(x, *popt)
        sse = float(np.sum((res if sigma is None else res / sigma) ** 2))
        if best is None or sse < best[0]:
            best = (sse, popt, pcov)
    if best is None:
        raise ValueError(f"{what} did not converge for this data")
    return best[1], best[2]


def fit_record(model: FittedCv, x, y, covariance) -> CvFit:
    """The :class:`CvFit` of ``model`` fitted to the points ``x`` [%], ``y`` [US Cv]."""
    fitted = np.asarray(model.cv(x), dtype=float)
    names = tuple(model.parameter_names)
    if covariance is None:
        stderr = dict.fromkeys(names, 0.0)
    else:
        se = np.sqrt(np.clip(np.diag(covariance), 0.0, None))
        stderr = dict(zip(names, (float(s) for s in se), strict=True))
    return CvFit(model=model, r_squared=r_squared(y, fitted), stderr=stderr,
                 residuals=y - fitted, covariance=None if covariance is None
                 else np.asarray(covariance), opening=x, cv=y)


# --------------------------------------------------------------------------- the registry
#: The Cv models by name: a class, or the dotted path ``"module:Class"`` of one (resolved
#: when the name is looked up). A new model of the package is one line here.
CV_MODELS: dict = {
    "logistic": "valvelib.models.logistic:LogisticCv",
    "table": "valvelib.models.tabulated:TabulatedCv",
}


def cv_model_names() -> tuple:
    """The registered model names, in registry order."""
    return tuple(CV_MODELS)


def cv_model(name: str):
    """The characteristic class registered as ``name``.

    Raises
    ------
    ValueError
        If no model is registered under that name (the message lists the names).
    """
    try:
        entry = CV_MODELS[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown Cv model {name!r}; registered: "
                         f"{', '.join(CV_MODELS)}") from None
    if isinstance(entry, str):
        module, _, attr = entry.partition(":")
        entry = getattr(importlib.import_module(module), attr)
    return entry


def register_cv_model(name: str, model) -> None:
    """Register a characteristic class (or its dotted path ``"module:Class"``) as ``name``.

    The class needs a classmethod ``fit(opening, cv, sigma=None) -> CvFit`` (a
    :class:`FittedCv` has it); a valve file's ``[cv] model = "name"`` and
    ``CvBenchData.fit(model="name")`` then use it.

    Raises
    ------
    ValueError
        If ``name`` is taken or not a non-empty string.
    TypeError
        If a class is given without a ``fit`` classmethod.
    """
    if not isinstance(name, str) or not name:
        raise ValueError("name must be a non-empty string")
    if name in CV_MODELS:
        raise ValueError(f"Cv model {name!r} is already registered")
    if not isinstance(model, str) and not callable(getattr(model, "fit", None)):
        raise TypeError("model must be a characteristic class with a fit(opening, cv, sigma) "
                        "classmethod (a valvelib.models.fitted_cv.FittedCv)")
    CV_MODELS[name] = model


def fit_cv(name: str, opening, cv, sigma=None) -> CvFit:
    """Fit the registered model ``name`` to measured points (openings [%], Cv [US Cv], σ of
    each point [US Cv] or None) and return its :class:`CvFit`."""
    return cv_model(name).fit(opening, cv, sigma=sigma)
