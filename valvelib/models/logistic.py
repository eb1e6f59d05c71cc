"""The paper's logistic characteristic, Eq. 2: its cores, :class:`LogisticCv`, and the
paper's fitted curve :data:`PAPER_CV` (R² = 0.99953 by Eq. 3).

.. math:: \\hat C_v(x) = a - \\frac{b}{1 + (x/x_0)^p}

The scalar cores (:func:`logistic_cv`, :func:`logistic_opening`, :func:`logistic_slope`)
are numba functions the kernels inline; the methods of :class:`LogisticCv` are ufuncs of
the same cores. :class:`LogisticCv` is a :class:`~valvelib.models.fitted_cv.FittedCv`
(registered as ``"logistic"``): nonlinear least squares (:meth:`LogisticCv.fit`), a closed-form
parameter Jacobian and, when fitted, its covariance.

References
----------
.. [1] "Flow control system design without flow meter sensor", Sensors and Actuators A:
   Physical, 2012, Section 2, Eqs. 2 and 3.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from ..core.kernels import lazy_vectorize
from ..core.tables import cubic_table
from ..core.validate import as_output, check_finite, check_in_range, check_positive
from .cv import TABLE_OPENINGS
from .fitted_cv import CvFit, FittedCv, check_fit_data, fit_record, least_squares_fit

__all__ = ["LogisticCv", "PAPER_CV", "PAPER_R_SQUARED", "logistic_cv", "logistic_opening",
           "logistic_slope", "Eq2FitWarning", "logistic_problems", "CLOSED_CV_LIMIT"]

#: Largest Cv(0) of a physical Eq. 2 fit, as a fraction of Cv(100 %) [-]: a butterfly
#: valve closes (its leakage class is far below this).
CLOSED_CV_LIMIT = 0.02


class Eq2FitWarning(UserWarning):
    """An Eq. 2 fit that makes no physical sense (:func:`logistic_problems`)."""



@njit(cache=True, inline="always")
def logistic_cv(x, a, b, x0, p):
    """Eq. 2, Ĉv(x) = a − b/(1 + (x/x₀)^p) [US Cv], x clipped to [0, 100] %.

    References
    ----------
    .. [1] "Flow control system design without flow meter sensor", Sensors and Actuators A:
       Physical, 2012, Section 2, Eq. 2.
    """
    x = min(max(x, 0.0), 100.0)
    return a - b / (1.0 + (x / x0) ** p)


@njit(cache=True, inline="always")
def logistic_opening(cv, a, b, x0, p):
    """Exact inverse of Eq. 2, x = x₀·((Cv − (a − b))/(a − Cv))^(1/p) [%], clipped to 0-100.

    Written as (Cv − Cv(0))/(a − Cv), without the cancellation of b/(a − Cv) − 1.
    """
    ratio = (cv - (a - b)) / (a - cv)
    if not ratio > 0.0:
        return 0.0
    x = x0 * ratio ** (1.0 / p)
    return min(max(x, 0.0), 100.0)


@njit(cache=True, inline="always")
def logistic_slope(x, a, b, x0, p):
    """dĈv/dx of Eq. 2 [US Cv per %] (0 at x = 0)."""
    if x <= 0.0:
        return 0.0
    r = (x / x0) ** p
    return b * p * r / (x * (1.0 + r) ** 2)


_F8 = "float64"


@lazy_vectorize([f"{_F8}({', '.join([_F8] * 5)})"], cache=True)
def _logistic_cv_ufunc(x, a, b, x0, p):
    return logistic_cv(x, a, b, x0, p)


@lazy_vectorize([f"{_F8}({', '.join([_F8] * 5)})"], cache=True)
def _logistic_opening_ufunc(cv, a, b, x0, p):
    return logistic_opening(cv, a, b, x0, p)


@lazy_vectorize([f"{_F8}({', '.join([_F8] * 5)})"], cache=True)
def _logistic_slope_ufunc(x, a, b, x0, p):
    return logistic_slope(x, a, b, x0, p)


@njit(cache=True)
def _logistic_nodes(x, a, b, x0, p):
    """Cv [US Cv] and dCv/dx [US Cv per %] of Eq. 2 at the openings ``x`` [%], by the same
    cores as the ufuncs (one compiled loop: a kernel table without building two ufuncs)."""
    cv = np.empty(x.size)
    slope = np.empty(x.size)
    for i in range(x.size):
        cv[i] = logistic_cv(x[i], a, b, x0, p)
        slope[i] = logistic_slope(x[i], a, b, x0, p)
    return cv, slope


def _logistic(x, a, b, x0, p):
    """Eq. 2 for ``curve_fit`` (the ufunc of the core :func:`logistic_cv`)."""
    return _logistic_cv_ufunc(np.asarray(x, dtype=float), a, b, x0, p)


def _starting_guesses(x, y):
    top = float(np.max(y))
    bottom = float(np.min(y))
    guesses = []
    for a_mult in (1.2, 2.0, 4.0):
        a0 = a_mult * top
        for x0 in (50.0, 70.0, 90.0):
            guesses.append([a0, a0 - bottom, x0, 2.5])
    return guesses


@dataclass(frozen=True)
class LogisticCv(FittedCv):
    """Logistic flow characteristic of the valve, Eq. (2).

    .. math:: \\hat C_v(x) = a - \\frac{b}{1 + (x/x_0)^p}

    Parameters
    ----------
    a : float
        Upper asymptote [US Cv], > 0.
    b : float
        Span of the curve [US Cv], 0 < b <= a (so Cv(0) = a - b >= 0).
    x0 : float
        Opening of the inflection (half-span) point [%], > 0.
    p : float
        Steepness exponent [-], > 0.
    covariance : numpy.ndarray, optional
        4×4 covariance of (a, b, x0, p) when fitted (:meth:`fit`); gives
        :meth:`~valvelib.models.fitted_cv.FittedCv.cv_uncertainty`. Not part of equality.

    See Also
    --------
    valvelib.models.tabulated.TabulatedCv : a curve through a vendor's points.
    valvelib.models.fitted_cv.FittedCv : the protocol it implements.
    valvelib.analysis.cv_fit.compare_logistic : Eq. 2 against a vendor's table.

    References
    ----------
    .. [1] "Flow control system design without flow meter sensor", Sensors and Actuators A:
       Physical, 2012, Section 2, Eqs. 2 and 3 (the fit and its R² = 0.99953).

    Examples
    --------
    >>> round(PAPER_CV.cv(50.0), 2)
    230.31
    >>> round(PAPER_CV.opening(PAPER_CV.cv(37.5)), 9)
    37.5
    """

    a: float
    b: float
    x0: float
    p: float
    covariance: np.ndarray | None = field(default=None, repr=False, compare=False)

    def __post_init__(self):
        for name in ("a", "b", "x0", "p"):
            object.__setattr__(self, name, float(check_positive(getattr(self, name), name)))
        if self.b > self.a:
            raise ValueError(
                f"b must be <= a so that Cv(0) = a - b >= 0 (got a={self.a}, b={self.b})")

    def cv(self, opening):
        """Cv at ``opening`` [% of travel, 0-100], Eq. (2); returns US Cv."""
        x = check_in_range(opening, "opening", 0.0, 100.0, "%")
        return as_output(_logistic_cv_ufunc(x, self.a, self.b, self.x0, self.p))

    def opening(self, cv):
        """Opening [%] at which the curve passes ``cv`` [US Cv]: the exact inverse of Eq. (2).

        .. math:: x = x_0 \\left(\\frac{b}{a - C_v} - 1\\right)^{1/p}

        Raises
        ------
        ValueError
            If ``cv`` lies outside [cv(0), cv(100)].
        """
        lo, hi = self.cv_min, self.cv_max
        c = check_finite(cv, "cv")
        tol = 1e-12 * max(1.0, hi)
        if np.any(c < lo - tol) or np.any(c > hi + tol):
            raise ValueError(
                f"cv must be within [cv(0), cv(100)] = [{lo:.6g}, {hi:.6g}] US Cv "
                "(the characteristic cannot reach it)"
            )
        c = np.clip(c, lo, hi)
        return as_output(_logistic_opening_ufunc(c, self.a, self.b, self.x0, self.p))

    def dcv_dopening(self, opening):
        """Slope dCv/dx of Eq. (2) [US Cv per %] (the gain the flow loop sees)."""
        x = check_in_range(opening, "opening", 0.0, 100.0, "%")
        return as_output(_logistic_slope_ufunc(x, self.a, self.b, self.x0, self.p))

    def kernel_table(self) -> np.ndarray:
        """Dense (3, n) cubic table of Eq. 2 for the kernels
        (:meth:`~valvelib.models.cv.CvCharacteristic.kernel_table`), its nodes and slopes
        from the cores in one compiled loop."""
        x = TABLE_OPENINGS
        return cubic_table(x, *_logistic_nodes(x, self.a, self.b, self.x0, self.p))

    def scaled(self, factor: float) -> "LogisticCv":
        """The same shape with every Cv multiplied by ``factor`` [-] (another vendor's valve;
        a covariance scales with a and b)."""
        factor = float(check_positive(factor, "factor"))
        cov = None
        if self.covariance is not None:
            s = np.array([factor, factor, 1.0, 1.0])
            cov = np.asarray(self.covariance) * np.outer(s, s)
        return LogisticCv(self.a * factor, self.b * factor, self.x0, self.p, covariance=cov)

    def as_dict(self) -> dict:
        """``{"model": "logistic", "a", "b", "x0", "p"}`` [US Cv, US Cv, %, -]."""
        return {"model": "logistic", "a": self.a, "b": self.b, "x0": self.x0, "p": self.p}

    parameter_names = ("a", "b", "x0", "p")
    #: Bounds of the least-squares fit (a, b, x0, p).
    fit_bounds = ([1e-9, 1e-9, 1e-6, 0.05], [np.inf, np.inf, 1e4, 50.0])

    def parameters(self) -> np.ndarray:
        """(a, b, x0, p) [US Cv, US Cv, %, -]."""
        return np.array([self.a, self.b, self.x0, self.p])

    def with_parameters(self, values) -> "LogisticCv":
        """Eq. 2 with the parameters (a, b, x0, p) ``values`` (no covariance)."""
        a, b, x0, p = (float(v) for v in values)
        return LogisticCv(a, b, x0, p)

    def parameter_jacobian(self, opening) -> np.ndarray:
        """∂Ĉv/∂(a, b, x0, p) of Eq. 2 at the openings [%] (one row each), closed form.

        With u = (x/x0)^p: ∂/∂a = 1, ∂/∂b = −1/(1 + u), ∂/∂x0 = −b·p·u/(x0·(1 + u)²),
        ∂/∂p = b·u·ln(x/x0)/(1 + u)² (x floored at 1e-9 % so that ln x stays finite).

        Examples
        --------
        >>> PAPER_CV.parameter_jacobian([0.0, 100.0]).shape
        (2, 4)
        """
        x = np.maximum(np.atleast_1d(np.asarray(opening, dtype=float)), 1e-9)
        u = (x / self.x0) ** self.p
        common = self.b / (1.0 + u) ** 2
        return np.column_stack([
            np.ones_like(x),
            -1.0 / (1.0 + u),
            common * (-self.p * u / self.x0),
            common * u * np.log(x / self.x0),
        ])

    @classmethod
    def fit(cls, opening, cv, p0=None, sigma=None) -> CvFit:
        """Fit Eq. (2) to measured Cv points by nonlinear least squares (``curve_fit``).

        A fit that makes no physical sense (:func:`logistic_problems`: x0 outside the
        travel, a valve that does not close, a parameter the points do not determine)
        issues one :class:`Eq2FitWarning` per problem and lists them in
        :attr:`CvFit.problems <valvelib.models.fitted_cv.CvFit>`.

        Parameters
        ----------
        opening : array_like
            Openings [%], within [0, 100]; at least 5 distinct points.
        cv : array_like
            Measured Cv at those openings [US Cv], finite and >= 0.
        p0 : sequence of 4 floats, optional
            Starting guess (a, b, x0, p); by default derived from the data.
        sigma : array_like, optional
            Uncertainty of each point [US Cv], > 0 (``curve_fit``'s weights 1/σ²): pass
            σ ∝ Cv to minimise relative rather than absolute error. Default: equal weights.

        Returns
        -------
        CvFit

        Raises
        ------
        ValueError
            Fewer than 5 points, non-finite data, mismatched lengths, or a fit that
            does not converge.

        Warns
        -----
        Eq2FitWarning
            For each problem of :func:`logistic_problems`.

        Examples
        --------
        >>> import numpy as np
        >>> x = np.arange(0.0, 101.0, 10.0)
        >>> fit = LogisticCv.fit(x, PAPER_CV.cv(x))
        >>> round(fit.model.x0, 3), round(fit.r_squared, 9)
        (68.75, 1.0)
        """
        x, y, sigma = check_fit_data(opening, cv, sigma)
        starts = [p0] if p0 is not None else _starting_guesses(x, y)
        popt, pcov = least_squares_fit(_logistic, x, y, starts, cls.fit_bounds, sigma,
                                       what="the logistic fit of Eq. (2)")
        a, b, x0, p = (float(v) for v in popt)
        b = min(b, a)  # Cv(0) >= 0 is physical; curve_fit may land on b = a + 1e-12
        record = fit_record(cls(a=a, b=b, x0=x0, p=p, covariance=np.asarray(pcov)), x, y, pcov)
        problems = logistic_problems(record.model, record.stderr)
        for problem in problems:
            warnings.warn(f"Eq. 2 fit: {problem}", Eq2FitWarning, stacklevel=2)
        return dataclasses.replace(record, problems=problems)


def logistic_problems(model: LogisticCv, stderr: dict | None = None) -> tuple:
    """What makes a fitted Eq. 2 physically doubtful, one sentence per problem.

    * the inflection x0 outside the travel 0-100 % (the points never reach the
      logistic's middle: its a and b then extrapolate far beyond the data);
    * Cv(0) = a − b above :data:`CLOSED_CV_LIMIT` of Cv(100 %) (the fitted valve does not
      close);
    * a parameter whose standard error exceeds its value (relative standard error above
      100 %: the points do not determine it).

    Parameters
    ----------
    model : LogisticCv
        The fitted curve.
    stderr : dict, optional
        Standard error of each parameter (``CvFit.stderr``) [the parameter's unit].

    Returns
    -------
    tuple of str
        Empty when the fit is physical.

    Examples
    --------
    >>> logistic_problems(PAPER_CV)
    ()
    >>> logistic_problems(LogisticCv(a=2.25e6, b=2.2499e6, x0=1994.0, p=1.7))[0]
    'x0 = 1994 % lies outside the travel 0-100 %'
    """
    if not isinstance(model, LogisticCv):
        raise TypeError(f"model must be a LogisticCv (got {type(model).__name__})")
    out = []
    if not 0.0 <= model.x0 <= 100.0:
        out.append(f"x0 = {model.x0:.4g} % lies outside the travel 0-100 %")
    cv0, cv100 = float(model.cv(0.0)), float(model.cv(100.0))
    if cv100 > 0.0 and cv0 > CLOSED_CV_LIMIT * cv100:
        out.append(f"Cv(0) = {cv0:.4g} US Cv is {100.0 * cv0 / cv100:.3g} % of Cv(100 %) "
                   f"(more than {100.0 * CLOSED_CV_LIMIT:g} %): the fitted valve does not close")
    for name, se in (stderr or {}).items():
        value = abs(float(getattr(model, name)))
        if math.isfinite(se) and value > 0.0 and se > value:
            out.append(f"{name} = {getattr(model, name):.4g} ± {se:.3g}: its relative standard "
                       f"error {100.0 * se / value:.3g} % exceeds 100 % (the points do not "
                       "determine it)")
        elif not math.isfinite(se):
            out.append(f"{name} = {getattr(model, name):.4g} has no finite standard error "
                       "(the points do not determine it)")
    return tuple(out)



#: The paper's fitted characteristic of the 100 mm butterfly valve, Eq. (2).
PAPER_CV = LogisticCv(a=767.25, b=766.38, x0=68.75, p=2.67)


#: The paper's R² of that fit, Eq. (3).
PAPER_R_SQUARED = 0.99953
