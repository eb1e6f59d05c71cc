"""Figures of the flow-coefficient study (paper Figs. 2 and 3, and the Eq. 4 estimate).

Each function returns a :class:`matplotlib.figure.Figure`; axes carry units in
brackets. Save them with :func:`valvelib.report.outputs.save_figure`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure

from ..models.cv import BUTTERFLY_FL, choked_dp_limit, flow_error_bound, flow_from_cv
from ..models.logistic import PAPER_CV

if TYPE_CHECKING:  # annotations only
    from ..models.fitted_cv import CvFit
    from ..models.logistic import LogisticCv

__all__ = ["plot_cv_points", "plot_cv_fit", "plot_flow_estimate", "plot_cv_truth",
           "plot_fit_errors", "plot_logistic_comparison"]

_M3H = 3600.0  # m³/s -> m³/h for axis labels


def plot_cv_points(opening, cv) -> Figure:
    """Measured Cv against opening, the paper's Fig. 2.

    Parameters
    ----------
    opening : array_like
        Openings [%].
    cv : array_like
        Measured Cv [US Cv].
    """
    fig = Figure(figsize=(6.0, 4.0))
    ax = fig.subplots()
    ax.bar(opening, cv, width=6.0, color="tab:blue", alpha=0.75, label="measured (virtual bench)")
    ax.set_xlabel("valve opening x [%]")
    ax.set_ylabel("flow coefficient Cv [US gal/min/psi$^{1/2}$]")
    ax.set_title("Fig. 2: flow coefficient vs opening")
    ax.set_xticks(np.arange(0, 101, 10))
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left")
    return fig


def plot_cv_fit(opening, cv, fit: CvFit, paper: LogisticCv | None = PAPER_CV, *,
                label: str = "measured (virtual bench)",
                title: str = "Fig. 3: estimated flow coefficient") -> Figure:
    """Fitted Eq. (2) against the measured points, with residuals: the paper's Fig. 3.

    Parameters
    ----------
    opening, cv : array_like
        Measured points [%], [US Cv].
    fit : CvFit
        Result of :meth:`LogisticCv.fit` (or of another fitted Cv model).
    paper : LogisticCv or None
        The paper's published curve, drawn for comparison; None draws no other curve.
    label : str
        What the points are (their source), in the legend.
    title : str
        The figure's title.
    """
    from ..models.logistic import LogisticCv

    opening = np.asarray(opening, dtype=float)
    x = np.linspace(0.0, 100.0, 401)
    fig = Figure(figsize=(6.5, 5.5))
    ax, axr = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [3, 1]})
    ax.plot(opening, cv, "o", color="tab:blue", label=label)
    model = "Eq. (2)" if isinstance(fit.model, LogisticCv) else type(fit.model).__name__
    ax.plot(x, fit.model.cv(x), "-", color="tab:red",
            label=f"fit, {model}, R² = {fit.r_squared:.5f}")
    if paper is not None:
        ax.plot(x, paper.cv(x), "--", color="0.4", label="paper's Eq. (2), R² = 0.99953")
    ax.set_ylabel("Cv [US gal/min/psi$^{1/2}$]")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left")
    axr.axhline(0.0, color="0.5", lw=0.8)
    axr.plot(opening, fit.residuals, "s", color="tab:red")
    axr.set_xlabel("valve opening x [%]")
    axr.set_ylabel("residual [US Cv]")
    axr.grid(True, alpha=0.3)
    return fig


def plot_flow_estimate(model: LogisticCv, dp_error: float, cv_error: float = 0.0, *,
                       dps=(10e3, 50e3, 150e3), openings=(30.0, 60.0, 100.0),
                       p1_abs: float = 401.325e3, pv: float = 2339.0,
                       fl: float = BUTTERFLY_FL, sg: float = 1.0) -> Figure:
    """Eq. (4) over opening and over Δp with its uncertainty band and the choked-flow limit.

    Parameters
    ----------
    model : LogisticCv
        Characteristic used for the estimate [US Cv].
    dp_error : float
        Bound of the Δp measurement error [Pa] (both pressure meters).
    cv_error : float
        Bound of the Cv error [US Cv] (e.g. RMS residual of the fit).
    dps : sequence of float
        Pressure drops of the left panel [Pa].
    openings : sequence of float
        Openings of the right panel [%].
    p1_abs : float
        Absolute upstream pressure for the choked limit [Pa].
    pv : float
        Vapour pressure of the water [Pa].
    fl : float
        Liquid pressure-recovery factor [-].
    sg : float
        Specific gravity [-].
    """
    fig = Figure(figsize=(11.0, 4.2))
    ax1, ax2 = fig.subplots(1, 2)
    x = np.linspace(1.0, 100.0, 300)
    for dp in dps:
        cv = model.cv(x)
        q = flow_from_cv(cv, dp, sg)
        e = flow_error_bound(cv, dp, dp_error, cv_error, sg)
        line, = ax1.plot(x, q * _M3H, label=f"Δp = {dp / 1e3:g} kPa")
        ax1.fill_between(x, (q - e) * _M3H, (q + e) * _M3H, color=line.get_color(), alpha=0.25)
    ax1.set_xlabel("valve opening x [%]")
    ax1.set_ylabel("estimated flow $\\hat Q$ [m³/h]")
    ax1.set_title("Eq. (4) over opening (band: instrument + fit error)")
    ax1.grid(True, alpha=0.3)
    ax1.legend(loc="upper left")

    dp_lim = float(choked_dp_limit(p1_abs, pv, fl))
    dp = np.linspace(1e3, min(p1_abs - 1e3, 1.6 * dp_lim), 300)
    for xo in openings:
        cv = float(model.cv(xo))
        q = flow_from_cv(cv, dp, sg)
        e = flow_error_bound(cv, dp, dp_error, cv_error, sg)
        line, = ax2.plot(dp / 1e3, q * _M3H, label=f"x = {xo:g} %")
        ax2.fill_between(dp / 1e3, (q - e) * _M3H, (q + e) * _M3H,
                         color=line.get_color(), alpha=0.25)
    ax2.axvspan(dp_lim / 1e3, dp[-1] / 1e3, color="tab:red", alpha=0.12,
                label=f"choked (IEC 60534-2-1, F_L = {fl:g})")
    ax2.axvline(dp_lim / 1e3, color="tab:red", lw=1)
    ax2.set_xlabel("pressure drop Δp [kPa]")
    ax2.set_ylabel("estimated flow $\\hat Q$ [m³/h]")
    ax2.set_title(f"Eq. (4) over Δp, p1 = {p1_abs / 1e3:.0f} kPa abs")
    ax2.grid(True, alpha=0.3)
    ax2.legend(loc="upper left")
    fig.tight_layout()
    return fig


def plot_cv_truth(true_cv, paper: LogisticCv = PAPER_CV, vendor=None) -> Figure:
    """The virtual valve's TRUE characteristic beside the paper's Eq. (2), and how it departs.

    Parameters
    ----------
    true_cv : CvCharacteristic
        The rig's true curve [US Cv].
    paper : LogisticCv
        The paper's Eq. (2).
    vendor : (openings [%], cv [US Cv]), optional
        A published vendor table, scaled to the true curve's full-open Cv, for comparison.
    """
    x = np.linspace(0.0, 100.0, 401)
    fig = Figure(figsize=(11.0, 4.0), layout="constrained")
    ax, axr = fig.subplots(1, 2)
    ax.plot(x, true_cv.cv(x), "-", color="k", label="true curve (virtual valve)")
    ax.plot(x, paper.cv(x), "--", color="tab:red", label="paper's Eq. (2)")
    if vendor is not None:
        vx, vc = (np.asarray(v, dtype=float) for v in vendor)
        scale = float(true_cv.cv(100.0)) / vc[-1]
        ax.plot(vx, vc * scale, "o", color="tab:blue", ms=4,
                label="vendor table × Cv(100 %) ratio")
    ax.set_xlabel("valve opening x [%]")
    ax.set_ylabel("Cv [US gal/min/psi$^{1/2}$]")
    ax.legend(loc="upper left")
    ax.grid(True, alpha=0.3)
    xr = x[x >= 10.0]
    axr.axhline(0.0, color="0.5", lw=0.8)
    axr.plot(xr, (np.asarray(true_cv.cv(xr)) / np.asarray(paper.cv(xr)) - 1.0) * 100.0, "k-")
    axr.set_xlabel("valve opening x [%]")
    axr.set_ylabel("true / paper's Eq. (2) − 1 [%]")
    axr.set_title("departure of the true curve from the logistic shape")
    axr.grid(True, alpha=0.3)
    return fig


def plot_fit_errors(true_cv, fits: dict, test_points: dict | None = None,
                    x_min: float = 5.0) -> Figure:
    """Each fitted curve's error against the TRUE curve, between and at the test points.

    Parameters
    ----------
    true_cv : CvCharacteristic
        The rig's true curve [US Cv].
    fits : dict
        Label -> fitted characteristic (e.g. ``CvFit.model``) [US Cv].
    test_points : dict, optional
        Label -> the openings that test measured [%], marked on its curve.
    x_min : float
        Smallest opening drawn [%] (the relative error diverges at closed).
    """
    x = np.linspace(x_min, 100.0, 400)
    truth = np.asarray(true_cv.cv(x))
    fig = Figure(figsize=(7.0, 4.2), layout="constrained")
    ax = fig.subplots()
    ax.axhline(0.0, color="0.5", lw=0.8)
    for (label, model), color in zip(fits.items(), ("tab:red", "tab:blue", "tab:green",
                                                    "tab:orange"), strict=False):
        ax.plot(x, (np.asarray(model.cv(x)) / truth - 1.0) * 100.0, color=color, label=label)
        if test_points and label in test_points:
            xp = np.asarray(test_points[label], dtype=float)
            xp = xp[xp >= x_min]
            ax.plot(xp, (np.asarray(model.cv(xp)) / np.asarray(true_cv.cv(xp)) - 1.0) * 100.0,
                    "o", color=color, ms=4)
    ax.set_xlabel("valve opening x [%]")
    ax.set_ylabel("fitted / true Cv − 1 [%]")
    ax.set_title("Eq. (2) fits against the true curve (dots: test points)")
    ax.legend()
    ax.grid(True, alpha=0.3)
    return fig


def plot_logistic_comparison(comparison) -> Figure:
    """A vendor's Cv table, its PCHIP curve and the fitted Eq. (2), with the residuals.

    Parameters
    ----------
    comparison : valvelib.analysis.cv_fit.LogisticComparison
        Result of :func:`valvelib.analysis.cv_fit.compare_logistic`.
    """
    c = comparison
    x = np.linspace(0.0, 100.0, 401)
    fig = Figure(figsize=(6.5, 5.5))
    ax, axr = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [3, 1]})
    ax.plot(c.opening, c.cv, "o", color="tab:blue", label=f"table ({c.label})")
    if c.table is not None:
        ax.plot(x, c.table.cv(x), "-", color="tab:blue", alpha=0.5,
                label="table, monotone cubic (PCHIP)")
    elif len(c.opening) >= 2:  # a table that does not span 0-100 %: PCHIP over its own span
        from scipy.interpolate import PchipInterpolator

        order = np.argsort(c.opening)
        xt = np.linspace(c.opening[order[0]], c.opening[order[-1]], 401)
        ax.plot(xt, PchipInterpolator(c.opening[order], c.cv[order])(xt), "-",
                color="tab:blue", alpha=0.5, label="table, monotone cubic (PCHIP)")
    ax.plot(x, c.model.cv(x), "-", color="tab:red",
            label=f"Eq. (2) fit, R² = {c.r_squared:.5f}")
    ax.set_ylabel("Cv [US gal/min/psi$^{1/2}$]")
    ax.set_title("Eq. (2) against the tabulated characteristic")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left")
    axr.axhline(0.0, color="0.5", lw=0.8)
    r = c.residual_pct
    ok = np.isfinite(r)
    axr.plot(c.opening[ok], r[ok], "s", color="tab:red")
    worst, _ = c.max_residual_pct()
    limit = min(max(1.1 * worst, 1.0), 100.0)
    axr.set_ylim(-limit, limit)
    # A residual beyond the axis: a triangle at its edge, with its value.
    for xo, ro in zip(c.opening[ok], r[ok], strict=True):
        if abs(ro) > limit:
            edge = np.copysign(0.9 * limit, ro)
            axr.plot(xo, edge, "v" if ro < 0 else "^", color="tab:red", ms=8, clip_on=False)
            axr.annotate(f"{ro:+.0f} %", (xo, edge), xytext=(6, 0), textcoords="offset points",
                         va="center", fontsize=8, color="tab:red")
    axr.set_xlabel("valve opening x [%]")
    axr.set_ylabel("residual [% of reading]")
    axr.grid(True, alpha=0.3)
    return fig
