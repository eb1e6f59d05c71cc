"""Identification of the LuGre parameters from torque-rig measurements (paper Section 3), and
of the installed actuator's inertia, damping and drive lag from its drive test.

:func:`identify_lugre` works on a :class:`valvelib.models.instruments.TorqueExperiment`,
i.e. only on what the DAQ recorded (time, the drive's programme, the shaft encoder's
angle, the measured torque, phase labels, the torque channel's datasheet bandwidth). The
shaft does not follow the programme exactly (the torque sensor's coupling twists under
the friction torque), so the kinematics come from the shaft encoder: its angle smoothed
by a Savitzky-Golay filter (``scipy.signal.savgol_filter``) and differentiated. The
Two stages:

1. **Static parameters** (Fc, Fs, vs, σ2). Each constant-velocity plateau of the
   ``stribeck`` phase gives one steady-state point (mean torque over the last
   ``settle_fraction`` of the plateau, where the bristles have settled, at the encoder's
   mean velocity there, a straight-line fit of the angle). The Stribeck curve
   ``sign(v)·(Fc + (Fs − Fc)·exp(−(v/vs)²)) + σ2·v`` is fitted to the points by nonlinear
   least squares (``scipy.optimize.least_squares``, several starting values of vs, the
   best kept).
2. **Dynamic parameters** (σ0, σ1). With the static parameters fixed, the model
   ``τ = σ0·z + σ1·ż + σ2·ω + c`` (Eqs. 5-6; c the sensor offset, a nuisance parameter)
   is evaluated along the measured motion of
   the ``reset``, ``presliding`` and ``breakaway`` phases, passed through the torque
   channel's datasheet filter, and fitted to the measured torque of the ``presliding``
   and ``breakaway`` samples: a fit of the simulated transient. For fixed σ0 the model is
   linear in (σ1, c), so σ0 is found by a 1-D search (variable projection) and the
   three parameters are then polished together by least squares. The shaft's inertia
   torque J·ω̇ is left out: the programme's accelerations (5 rad/s² on the 2e-3 kg·m² of
   the bare shaft) give 0.01 N·m, a fifth of the sensor noise, so the rig cannot resolve
   J (fitted, it comes out negative, absorbing the friction's model error); the drive
   test of the installed actuator does (:func:`identify_drive`).

The bristle state is integrated here by its own exponential integrator
(:func:`_bristle_path`), and the filter is the bilinear (Tustin) discretisation of the
datasheet's first-order low-pass (``scipy.signal.lfilter``): the identification shares
no integrator with the rig's simulation of the truth, and knows only the datasheet. The
equations themselves (g(v) of Eq. 7, the Stribeck curve) are the scalar cores of
:mod:`valvelib.models.friction`.

Standard errors come from the Gauss-Newton covariance ``s²·(JᵀJ)⁻¹`` of each
stage. Bad data raises ``ValueError``: too few velocity levels, one direction
only, non-finite samples, missing phases.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy.optimize import least_squares, minimize_scalar
from scipy.signal import bilinear, lfilter, lfilter_zi, savgol_filter

from ..core.plotting import figure
from ..core.validate import check_in_range, check_int_at_least
from ..models.friction import FrictionModel, LuGre
from ..models.friction.cores import eq7_g, stribeck_curve_ufunc
from ..models.instruments import DriveRecord, TorqueExperiment

__all__ = ["LAG_STARTS", "StribeckPoints", "LuGreFit", "DriveFit", "stribeck_points",
           "fit_stribeck", "identify_lugre", "identify_drive", "shaft_kinematics"]

_STATIC = ("fc", "fs", "vs", "sigma2")
#: Smallest bristle damping the transient fit accepts, as σ1/σ0 [s]: 1 µs, a damping far
#: below any measured bristle's and above none (σ1 > 0 keeps the model LuGre's).
SIGMA1_FLOOR = 1e-6
_LUGRE_FIELDS = ("sigma0", "sigma1", "sigma2", "fc", "fs", "vs")


@dataclass(frozen=True, eq=False)
class StribeckPoints:
    """Steady-state torque-velocity points from the constant-velocity plateaus.

    Parameters
    ----------
    velocity : numpy.ndarray
        Plateau velocity [rad/s].
    torque : numpy.ndarray
        Mean measured torque over the settled part of the plateau [N·m].
    stderr : numpy.ndarray
        Standard error of each mean [N·m].
    n_samples : numpy.ndarray
        Samples averaged for each point [-].
    """

    velocity: np.ndarray
    torque: np.ndarray
    stderr: np.ndarray
    n_samples: np.ndarray


@dataclass(frozen=True, eq=False)
class LuGreFit:
    """Result of :func:`identify_lugre`.

    Parameters
    ----------
    lugre : LuGre
        Identified parameters [N·m, rad, s].
    stderr : dict
        Standard error of each parameter, keyed sigma0 ... vs [same units].
    r_squared : float
        R² of the Stribeck fit on the steady-state points [-].
    residuals : numpy.ndarray
        Stribeck-fit residuals, measured − fitted, per point [N·m].
    points : StribeckPoints
        The steady-state points the static fit used.
    r_squared_dynamic : float
        R² of the transient fit on the presliding and break-away samples [-].
    dynamic_residual_rms : float
        RMS of the transient-fit residual [N·m].
    torque_offset : float
        Sensor offset identified with the transient (nuisance parameter) [N·m].
    """

    lugre: LuGre
    stderr: dict
    r_squared: float
    residuals: np.ndarray
    points: StribeckPoints
    r_squared_dynamic: float
    dynamic_residual_rms: float
    torque_offset: float

    def plot(self, truth=None):
        """The identified Stribeck curve over the measured steady-state points, and
        ``truth``'s curve if given (a friction model, e.g. a virtual rig's) → Figure
        (:func:`valvelib.plots.friction.plot_stribeck_fit`)."""
        return figure("plot_stribeck_fit", self, truth=truth)

    def relative_error(self, truth) -> dict:
        """|identified − true|/true for each parameter (for a virtual rig whose truth is known).

        Parameters
        ----------
        truth : LuGre or FrictionModel
            Reference parameters: a LuGre, or any friction model with the six LuGre
            attributes (a :class:`~valvelib.models.friction.ValveShaftFriction` gives its
            mid-travel, no-load, mean-of-both-directions levels).

        Returns
        -------
        dict
            Relative errors keyed sigma0, sigma1, sigma2, fc, fs, vs [-].
        """
        est = self.lugre.as_dict()
        try:
            ref = {k: float(getattr(truth, k)) for k in _LUGRE_FIELDS}
        except (AttributeError, TypeError):
            raise TypeError("truth must have the LuGre parameters sigma0, sigma1, sigma2, fc, "
                            "fs, vs") from None
        return {k: abs(est[k] - ref[k]) / ref[k] for k in _LUGRE_FIELDS}


# ---------------------------------------------------------------------------
# Data checks
# ---------------------------------------------------------------------------
def _check_experiment(exp):
    if not isinstance(exp, TorqueExperiment):
        raise TypeError("experiment must be a valvelib.models.instruments.TorqueExperiment")
    for name in ("time", "angle_command", "velocity_command", "angle", "torque"):
        if not np.all(np.isfinite(getattr(exp, name))):
            raise ValueError(f"experiment.{name} contains non-finite samples (NaN or inf)")
    if exp.time.size < 10 or np.any(np.diff(exp.time) <= 0):
        raise ValueError("experiment.time must be strictly increasing with >= 10 samples")


# ---------------------------------------------------------------------------
# Stage 1: Stribeck curve
# ---------------------------------------------------------------------------
def _plateau_point(time, angle, torque, start, stop, settle_fraction):
    """(velocity [rad/s], mean torque [N·m], its standard error [N·m], samples [-]) of the
    plateau ``start:stop``, over its last ``settle_fraction``, where the bristles have
    settled; the velocity is the slope of the encoder angle there (a straight-line fit)."""
    k = max(2, int(round((stop - start) * settle_fraction)))
    seg = torque[stop - k:stop]
    vel = float(np.polyfit(time[stop - k:stop], angle[stop - k:stop], 1)[0])
    return vel, float(seg.mean()), float(seg.std(ddof=1) / np.sqrt(k)), k


def stribeck_points(experiment: TorqueExperiment, settle_fraction: float = 0.5,
                    min_samples: int = 20) -> StribeckPoints:
    """Steady-state points of the constant-velocity plateaus of the ``stribeck`` phase.

    Parameters
    ----------
    experiment : TorqueExperiment
        The DAQ record.
    settle_fraction : float
        Fraction of each plateau, at its end, that is averaged (0, 1] [-].
    min_samples : int
        Shortest plateau used [samples].

    Returns
    -------
    StribeckPoints
        One point per plateau, sorted by velocity.

    Raises
    ------
    ValueError
        For non-finite samples or no plateau.
    """
    _check_experiment(experiment)
    settle_fraction = float(check_in_range(settle_fraction, "settle_fraction", 1e-3, 1.0))
    min_samples = check_int_at_least(min_samples, "min_samples", 2)
    v = experiment.velocity_command
    use = experiment.mask("stribeck") & (v != 0.0)
    # Runs of identical commanded velocity.
    brk = np.nonzero((np.diff(v) != 0.0) | (np.diff(use.astype(int)) != 0))[0] + 1
    starts = np.concatenate(([0], brk))
    ends = np.concatenate((brk, [v.size]))
    vel, tq, se, ns = [], [], [], []
    for a, b in zip(starts, ends, strict=True):
        if not use[a] or b - a < min_samples:
            continue
        point = _plateau_point(experiment.time, experiment.angle, experiment.torque, a, b,
                               settle_fraction)
        for out, x in zip((vel, tq, se, ns), point, strict=True):
            out.append(x)
    if not vel:
        raise ValueError("experiment has no constant-velocity plateau in its 'stribeck' phase")
    order = np.argsort(vel)
    return StribeckPoints(*(np.asarray(x, dtype=float)[order] for x in (vel, tq, se, ns)))


def _stribeck_model(v, fc, fs, vs, s2):
    # the Stribeck curve of the friction model (its σ0 cancels: 1 here)
    return stribeck_curve_ufunc(v, 1.0, s2, fc, fs, vs)


def fit_stribeck(points: StribeckPoints, min_levels: int = 4) -> tuple:
    """Nonlinear least-squares fit of the Stribeck curve to steady-state points.

    Parameters
    ----------
    points : StribeckPoints
        Steady-state points (both directions).
    min_levels : int
        Fewest distinct speeds required in EACH direction [-].

    Returns
    -------
    tuple
        ``(params, stderr, r_squared, residuals)``: dicts keyed fc, fs, vs,
        sigma2 [N·m, N·m, rad/s, N·m·s/rad], R² [-], residuals [N·m].

    Raises
    ------
    ValueError
        With fewer than ``min_levels`` speeds in a direction, or one direction only.
    """
    v = np.asarray(points.velocity, dtype=float)
    tq = np.asarray(points.torque, dtype=float)
    if not (np.all(np.isfinite(v)) and np.all(np.isfinite(tq))):
        raise ValueError("points contain non-finite values")
    n_pos, n_neg = np.unique(v[v > 0]).size, np.unique(v[v < 0]).size
    if n_pos == 0 or n_neg == 0:
        raise ValueError("velocity must cover both directions (one direction only: "
                         f"{n_pos} positive, {n_neg} negative speeds)")
    if min(n_pos, n_neg) < min_levels:
        raise ValueError(f"too few velocity levels: need >= {min_levels} speeds in each "
                         f"direction (got {n_pos} positive, {n_neg} negative)")
    av, at = np.abs(v), tq * np.sign(v)
    # Starting values: Coulomb + viscous line through the fastest half of the levels.
    fast = av >= np.median(av)
    s2_0, fc_0 = np.polyfit(av[fast], at[fast], 1)
    s2_0 = max(s2_0, 1e-6 * max(at.max(), 1e-12) / av.max())
    fc_0 = max(fc_0, 1e-3 * at.max())
    fs_0 = max(at[np.argmin(av)], fc_0 * 1.001)
    lo = [1e-12, 0.0, np.log(av.min() * 1e-2), 0.0]
    hi = [np.inf, np.inf, np.log(av.max() * 1e2), np.inf]

    def resid(x):
        fc, dfs, lvs, s2 = x
        return _stribeck_model(v, fc, fc + dfs, np.exp(lvs), s2) - tq

    best = None
    for vs0 in np.geomspace(av.min(), av.max(), 7):
        x0 = [fc_0, max(fs_0 - fc_0, 1e-6 * fc_0), np.log(vs0), s2_0]
        sol = least_squares(resid, x0, bounds=(lo, hi), x_scale="jac", method="trf",
                            xtol=1e-12, ftol=1e-12, gtol=1e-12)
        if best is None or sol.cost < best.cost:
            best = sol
    fc, dfs, lvs, s2 = best.x
    params = {"fc": fc, "fs": fc + dfs, "vs": float(np.exp(lvs)), "sigma2": s2}
    res = best.fun
    dof = max(1, v.size - 4)
    s2_res = float(res @ res) / dof
    # Covariance in (fc, fs, vs, sigma2): Jacobian by the chain rule.
    jac = best.jac.copy()
    t = np.array([[1, 0, 0, 0], [-1, 1, 0, 0], [0, 0, 1.0 / params["vs"], 0], [0, 0, 0, 1]],
                 dtype=float)
    jac_p = jac @ t
    try:
        cov = np.linalg.pinv(jac_p.T @ jac_p) * s2_res
        se = np.sqrt(np.clip(np.diag(cov), 0, None))
    except np.linalg.LinAlgError:  # pragma: no cover - pinv converges on finite data
        se = np.full(4, np.nan)
    stderr = dict(zip(("fc", "fs", "vs", "sigma2"), (float(x) for x in se), strict=True))
    ss_tot = float(np.sum((tq - tq.mean()) ** 2))
    r2 = 1.0 - float(res @ res) / ss_tot if ss_tot > 0 else float("nan")
    return {k: float(x) for k, x in params.items()}, stderr, r2, -res


# ---------------------------------------------------------------------------
# Stage 2: presliding / break-away transient
# ---------------------------------------------------------------------------
@njit(cache=True)
def _bristle_path(v, dt, sigma0, fc, fs, vs):
    """z and ż of Eq. 6 along a velocity record, piecewise constant per interval.

    Over an interval at velocity v, ż = v − a·z with a = |v|/g(v) relaxes z exponentially
    to its sliding value v/a: z⁺ = v/a + (z − v/a)·e^{−a·dt} (z⁺ = z at v = 0). ż is that of
    Eq. 6 at the start of each interval.
    """
    n = v.size
    z = np.empty(n)
    zd = np.empty(n)
    zk = 0.0
    for k in range(n):
        vk = v[k]
        g = eq7_g(vk, sigma0, fc, fs, vs)
        z[k] = zk
        zd[k] = vk - abs(vk) / g * zk
        if k + 1 < n and vk != 0.0:
            a = abs(vk) / g
            zs = vk / a
            zk = zs + (zk - zs) * np.exp(-a * dt[k])
    return z, zd


def _channel_filter(bandwidth, sample_rate):
    """(b, a) of the torque channel's first-order low-pass at its datasheet corner: the
    bilinear (Tustin) discretisation of 1/(s/ω_c + 1), the corner prewarped when it lies
    below the Nyquist frequency (above it the prewarping tan() is meaningless; the plain
    transform tends to the identity as the corner grows)."""
    wc = 2.0 * np.pi * bandwidth
    if bandwidth < 0.5 * sample_rate:
        wc = 2.0 * sample_rate * np.tan(wc / (2.0 * sample_rate))
    return bilinear([wc], [1.0, wc], fs=sample_rate)


def shaft_kinematics(experiment: TorqueExperiment, window: int = 25) -> tuple:
    """The shaft's angle, velocity and acceleration from its encoder [rad, rad/s, rad/s²].

    A Savitzky-Golay filter of order 3 over ``window`` samples smooths the quantised
    angle and gives its first two derivatives.

    Parameters
    ----------
    experiment : TorqueExperiment
        The DAQ record.
    window : int
        Odd filter length, >= 5 [samples].

    Returns
    -------
    (numpy.ndarray, numpy.ndarray, numpy.ndarray)
    """
    window = check_int_at_least(window, "window", 5)
    if window % 2 == 0:
        raise ValueError("window must be odd")
    dt = 1.0 / experiment.sample_rate
    theta = savgol_filter(experiment.angle, window, 3)
    omega = savgol_filter(experiment.angle, window, 3, deriv=1, delta=dt)
    alpha = savgol_filter(experiment.angle, window, 3, deriv=2, delta=dt)
    return theta, omega, alpha


def _fit_transient(t, v, torque, w, static, bandwidth, sample_rate):
    """Stage 2: σ0, σ1 and the sensor offset c from a transient record.

    The bristle path of Eq. 6 is integrated along the shaft velocity ``v`` [rad/s] at the
    times ``t`` [s] from z = 0 at the first sample, Eq. 5 (with the static parameters
    ``static`` fixed) is passed through the torque channel's first-order filter of corner
    ``bandwidth`` [Hz] (None: no filter) at ``sample_rate`` [Hz], and fitted to
    ``torque[w]`` [N·m] (``w`` a mask of the samples fitted).

    Returns
    -------
    tuple
        ``(sigma0, sigma1, offset, stderr (σ0, σ1, c), residual, measured torque)``.
    """
    dt = np.append(np.diff(t), 0.0)
    tau = torque[w]
    if bandwidth is None:
        def lp(x):
            return np.ascontiguousarray(x, dtype=float)[w]
    else:
        b_f, a_f = _channel_filter(bandwidth, sample_rate)
        zi = lfilter_zi(b_f, a_f)

        def lp(x):
            # the torque channel's output filter, from its datasheet corner
            x = np.ascontiguousarray(x, dtype=float)
            return lfilter(b_f, a_f, x, zi=zi * x[0])[0][w]

    ones = np.ones(w.sum())

    def columns(sigma0):
        z, zd = _bristle_path(v, dt, sigma0, static["fc"], static["fs"], static["vs"])
        return lp(sigma0 * z + static["sigma2"] * v), lp(zd)

    def projected(log_s0):
        base, zd = columns(np.exp(log_s0))
        a = np.column_stack((zd, ones))
        coef, *_ = np.linalg.lstsq(a, tau - base, rcond=None)
        r = tau - base - a @ coef
        return float(r @ r), coef

    # Coarse log-grid around the scale Fs / (typical presliding angle), then refine.
    grid = np.log(static["fs"]) + np.linspace(np.log(1e-1), np.log(1e7), 41)
    costs = [projected(x)[0] for x in grid]
    i = int(np.argmin(costs))
    lo_b, hi_b = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
    opt = minimize_scalar(lambda x: projected(x)[0], bounds=(lo_b, hi_b), method="bounded",
                          options={"xatol": 1e-6})
    log_s0 = float(opt.x)
    _, (s1_0, c_0) = projected(log_s0)

    def resid(x):
        base, zd = columns(np.exp(x[0]))
        return base + x[1] * zd + x[2] - tau

    # sigma1 >= SIGMA1_FLOOR * sigma0: a friction truth that is not LuGre (a seat, another
    # Stribeck shape) can pull the unconstrained damping below zero, which no bristle has
    floor = SIGMA1_FLOOR * float(np.exp(log_s0))
    sol = least_squares(resid, [log_s0, max(s1_0, 2.0 * floor), c_0], x_scale="jac",
                        bounds=([-np.inf, floor, -np.inf], [np.inf, np.inf, np.inf]),
                        xtol=1e-10, ftol=1e-10)
    s0, s1, c = float(np.exp(sol.x[0])), float(sol.x[1]), float(sol.x[2])
    r = sol.fun
    dof = max(1, r.size - 3)
    s2_res = float(r @ r) / dof
    jac = sol.jac.copy()
    jac[:, 0] /= s0  # d r/d sigma0 = (d r/d log sigma0) / sigma0
    cov = np.linalg.pinv(jac.T @ jac) * s2_res
    se_dyn = np.sqrt(np.clip(np.diag(cov), 0, None))
    return s0, s1, c, se_dyn, r, tau


def identify_lugre(experiment: TorqueExperiment, settle_fraction: float = 0.5,
                   min_levels: int = 4, window: int = 25) -> LuGreFit:
    """Identify the six LuGre parameters (Eqs. 5-7) from a torque-rig record.

    Parameters
    ----------
    experiment : TorqueExperiment
        What the DAQ recorded (:meth:`valvelib.rigs.torque_rig.TorqueRig.run`); needs
        ``stribeck`` plateaus in both directions and ``reset`` + ``presliding``
        and/or ``breakaway`` phases.
    settle_fraction : float
        Fraction of each plateau, at its end, averaged for the Stribeck point [-].
    min_levels : int
        Fewest distinct sweep speeds required in each direction [-].
    window : int
        Savitzky-Golay window of the shaft kinematics (:func:`shaft_kinematics`) [samples].

    Returns
    -------
    LuGreFit
        Parameters, standard errors, R², residuals.

    Raises
    ------
    ValueError
        Non-finite samples, too few velocity levels, one direction only, no
        presliding/break-away data.

    See Also
    --------
    identify_drive : J and B from the drive test.
    valvelib.analysis.friction_log.identify_friction_log : from an unlabelled torque log.

    References
    ----------
    .. [1] C. Canudas de Wit, H. Olsson, K. J. Åström, P. Lischinsky, "A new model for control of
       systems with friction", IEEE Transactions on Automatic Control 40(3), 419-425, 1995.
    .. [2] "Flow control system design without flow meter sensor", Sensors and Actuators A:
       Physical, 2012, Section 3, Eqs. 5-7.

    Examples
    --------
    >>> from valvelib.rigs.torque_rig import TorqueRig
    >>> fit = identify_lugre(TorqueRig().run(seed=3))
    >>> bool(fit.r_squared > 0.99)
    True
    """
    _check_experiment(experiment)
    points = stribeck_points(experiment, settle_fraction)
    static, se_static, r2, residuals = fit_stribeck(points, min_levels)

    dyn = experiment.mask("reset", "presliding", "breakaway")
    fit_mask = experiment.mask("presliding", "breakaway")
    if not np.any(fit_mask) or not np.any(dyn):
        raise ValueError("experiment has no 'presliding' or 'breakaway' samples for σ0, σ1")
    first = int(np.argmax(dyn))
    sl = slice(first, None)
    t = experiment.time[sl]
    _, omega_all, _ = shaft_kinematics(experiment, window)
    v = omega_all[sl]
    w = fit_mask[sl]
    if np.ptp(experiment.angle[sl][w]) <= 0:
        raise ValueError("the presliding/break-away phases contain no motion")
    transient = _fit_transient(t, v, experiment.torque[sl], w, static,
                               experiment.torque_bandwidth, experiment.sample_rate)
    return _lugre_fit(static, se_static, r2, residuals, points, transient)


def _lugre_fit(static, se_static, r2, residuals, points, transient) -> LuGreFit:
    """The :class:`LuGreFit` of the two stages: the Stribeck fit and the transient fit."""
    s0, s1, c, se_dyn, r, tau = transient
    lugre = LuGre(sigma0=s0, sigma1=s1, sigma2=static["sigma2"], fc=static["fc"],
                  fs=static["fs"], vs=static["vs"])
    stderr = {"sigma0": float(se_dyn[0]), "sigma1": float(se_dyn[1]), **se_static}
    stderr = {k: stderr[k] for k in ("sigma0", "sigma1", "sigma2", "fc", "fs", "vs")}
    ss_tot = float(np.sum((tau - tau.mean()) ** 2))
    return LuGreFit(
        lugre=lugre,
        stderr=stderr,
        r_squared=float(r2),
        residuals=np.asarray(residuals, dtype=float),
        points=points,
        r_squared_dynamic=1.0 - float(r @ r) / ss_tot,
        dynamic_residual_rms=float(np.sqrt(np.mean(r**2))),
        torque_offset=c,
    )


# ---------------------------------------------------------------------------
# The drive test: inertia, damping and drive lag of the installed actuator
# ---------------------------------------------------------------------------
#: Starting drive lags of :func:`identify_drive`, in units of the datasheet's [-]: the fit
#: keeps the start with the least squared error (a true lag a third of the datasheet's, or
#: three times it, can leave a single start in a local minimum with J off by half).
LAG_STARTS = (1.0, 1.0 / 3.0, 3.0)
_DRIVE_PARAMETERS = ("inertia", "damping", "drive_time_constant", "coulomb_correction",
                     "torque_offset", "bristle_damping")


@dataclass(frozen=True, eq=False)
class DriveFit:
    """Result of :func:`identify_drive`.

    Parameters
    ----------
    inertia : float
        J of everything that turns with the shaft, at the shaft [kg·m²].
    damping : float
        B, viscous damping of motor and gearbox at the shaft [N·m·s/rad] (with the
        identified friction's σ2: the two act alike, so B carries σ2's error).
    coulomb_correction : float
        Running torque of the installed valve beyond the friction model's, added to its
        Coulomb and static levels [N·m] (positive: the installed valve runs stiffer).
    torque_offset : float
        Constant torque the drive spends (its current-sensor offset; the even part of a
        direction asymmetry of the friction shows here too) [N·m].
    stderr : dict
        Standard errors keyed inertia, damping, drive_time_constant, coulomb_correction,
        torque_offset, bristle_damping [same units].
    r_squared : float
        R² of the simulated angle against the encoder over the moves [-].
    residual_rms : float
        RMS of the angle residual, encoder − simulated [rad].
    n_samples : int
        Samples fitted [-].
    drive_time_constant : float
        T_d of the drive's torque loop, identified [s].
    bristle_damping : float
        σ1 of the friction as the moves of the installed actuator show it [N·m·s/rad] (a
        nuisance parameter of this fit; the friction model keeps the torque rig's).
    """

    inertia: float
    damping: float
    coulomb_correction: float
    torque_offset: float
    stderr: dict
    r_squared: float
    residual_rms: float
    n_samples: int
    drive_time_constant: float = float("nan")
    bristle_damping: float = float("nan")

    def plot(self, record):
        """The drive test's ``record`` (encoder angle, torque command) with this fit's
        model torque → Figure (:func:`valvelib.plots.friction.plot_drive_test`)."""
        return figure("plot_drive_test", record, self)


def _drive_torque(u, ts, lag):
    """The drive's torque at the sample instants for the command ``u`` held over each
    period (zero-order hold) through the lag 1/(T_d·s + 1): τ_k = e^(−Ts/T_d)·τ_(k−1) +
    (1 − e^(−Ts/T_d))·u_(k−1), the exact discretisation, from τ_0 = u_0 [N·m]."""
    a = np.exp(-ts / lag)
    return lfilter([0.0, 1.0 - a], [1.0, -a], u, zi=[a * u[0]])[0]


@njit(cache=True)
def _drive_response(u, tau0, ts, n_sub, starts, stops, theta0, omega0, inertia, damping, lag,
                    offset, sigma0, sigma1, sigma2, fc, fs, vs, out):
    """The angle the model gives for the recorded command: over the windows
    ``starts[i]:stops[i]``, each from the angle ``theta0[i]`` [rad] and the velocity
    ``omega0[i]`` [rad/s] at its start, into ``out`` [rad].

    The identification's own integrator (it shares none with the rigs): per substep of
    Ts/``n_sub`` with the command ``u`` held, the drive lag's exact exponential (and its
    mean over the substep), the bristle state of Eq. 6 relaxed exactly at the substep's
    start velocity (the exponential of :func:`_bristle_path`, g(v) of Eq. 7), the
    velocity with the viscous terms trapezoidal, the angle trapezoidal. The drive torque
    at the start of a window is ``tau0`` (the lag's response to the command before it);
    the bristles start in steady sliding at ``omega0``, or at rest (``omega0`` = 0)
    carrying the drive's torque less the offset (within ±Fs).
    """
    h = ts / n_sub
    r = h / lag
    em1 = np.expm1(-r)
    mean_fac = -em1 / r
    decay = 1.0 + em1
    visc = damping + sigma2
    inv_den = 1.0 / (inertia + 0.5 * h * visc)
    for i in range(starts.size):
        k0 = starts[i]
        th = theta0[i]
        w = omega0[i]
        td = tau0[k0]
        if w == 0.0:   # at rest the bristles carry the drive's torque less the offset
            z = min(max((td - offset) / sigma0, -fs / sigma0), fs / sigma0)
        else:          # in steady sliding
            z = eq7_g(w, sigma0, fc, fs, vs)
            z = z if w > 0.0 else -z
        out[k0] = th
        for k in range(k0, stops[i] - 1):
            uk = u[k]
            for _ in range(n_sub):
                t_mean = uk + (td - uk) * mean_fac
                td = uk + (td - uk) * decay
                z_new = z
                if w != 0.0:
                    g = eq7_g(w, sigma0, fc, fs, vs)
                    zs = g if w > 0.0 else -g
                    z_new = zs + (z - zs) * np.exp(-abs(w) / g * h)
                bristle = sigma0 * z_new + sigma1 * (z_new - z) / h
                z = z_new
                w_new = (inertia * w + h * (t_mean - offset - bristle - 0.5 * visc * w)) \
                    * inv_den
                th += 0.5 * h * (w + w_new)
                w = w_new
            out[k + 1] = th
    return out


def _drive_moves(command, omega, jump, speed, lead=3):
    """(starts, stops) of the moves of a drive test: from ``lead`` samples before a jump of
    the ``command`` by more than ``jump`` [N·m] (a step of the programme, the disk at rest)
    to where the disk, having slid faster than ``speed`` [rad/s], falls below it again."""
    edges = np.nonzero(np.abs(np.diff(command)) > jump)[0] + 1
    fast = np.abs(omega) > speed
    starts, stops = [], []
    for e in edges:
        a = max(int(e) - lead, 0)
        if stops and a < stops[-1]:
            continue
        after = np.nonzero(fast[a:])[0]
        if after.size == 0:
            continue
        first = a + int(after[0])
        slow = np.nonzero(~fast[first:])[0]
        if slow.size == 0:
            continue
        starts.append(a)
        stops.append(first + int(slow[0]))
    return np.asarray(starts, dtype=np.int64), np.asarray(stops, dtype=np.int64)


def _drive_regression(record, terms, window, speed, lag):
    """Starting values of J, B, ΔF and the offset: the torque balance on the sliding
    samples, τ_d − F_ss(ω) = J·ω̇ + B·ω + ΔF·sign(ω) + c, linear least squares with the
    drive torque of the lag ``lag`` [s] and the encoder's Savitzky-Golay derivatives."""
    ts = record.sample_time
    lim = record.torque_limit
    u = np.clip(record.torque_command, -lim, lim)
    tau_d = _drive_torque(u, ts, lag)
    omega = savgol_filter(record.angle, window, 3, deriv=1, delta=ts)
    alpha = savgol_filter(record.angle, window, 3, deriv=2, delta=ts)
    half = window // 2
    use = (np.abs(omega) > speed) & (np.abs(record.torque_command) < lim)
    use[:half] = use[-half:] = False
    n_pos = int(np.count_nonzero(use & (omega > 0)))
    n_neg = int(np.count_nonzero(use & (omega < 0)))
    if min(n_pos, n_neg) < 20:
        raise ValueError("too few sliding samples (need >= 20 in each direction; got "
                         f"{n_pos} opening, {n_neg} closing): move farther or faster")
    w = omega[use]
    y = tau_d[use] - stribeck_curve_ufunc(w, terms.sigma0, terms.sigma2, terms.fc, terms.fs,
                                          terms.vs)
    a = np.column_stack((alpha[use], w, np.sign(w), np.ones(w.size)))
    coef, *_ = np.linalg.lstsq(a, y, rcond=None)
    return coef


#: A move of the drive test is fitted from rest until the disk slows below this many
#: Stribeck velocities of the identified friction [-]: the slow approach to the target
#: that follows is where the friction's Stribeck curve (whose shape the identified LuGre
#: may not have) decides the motion, so its model error stays out of the drive's fit.
SLIDING_SPEED = 20.0


def identify_drive(record: DriveRecord, friction: FrictionModel, window: int = 11,
                   min_speed: float | None = None, substeps: int = 10) -> DriveFit:
    """Inertia J, damping B and drive lag T_d of the installed actuator from a drive test.

    An output-error least-squares fit: the model (J, B, T_d and the identified friction)
    is driven by the recorded torque command and its angle is fitted to the encoder's.

    * **Model.** The drive's torque follows the command held over each period through
      T_d·τ̇_d = τ_cmd − τ_d; J·ω̇ = τ_d − c − B·ω − F, with F the friction's bristle
      model (Eqs. 5-7 with its :meth:`~valvelib.models.friction.FrictionModel.observer_terms`),
      its Coulomb and static levels raised by ΔF; c a constant torque of the drive.
    * **Moves.** Each step of the programme (a jump of the command) starts a move from
      rest at the encoder's smoothed angle (Savitzky-Golay, order 3, ``window`` samples);
      the model integrates the move with its own integrator (:func:`_drive_response`,
      ``substeps`` per period) to the next step.
    * **Fit.** ``scipy.optimize.least_squares`` over (J, B, ln T_d, ΔF, c, σ1): σ1, the
      bristle damping, is a nuisance parameter (the torque rig's reads high, and the
      start of each move shows it). The starting values are the torque balance on the
      sliding samples (linear least squares, with the datasheet's lag
      ``record.drive_time_constant``: the only use of it) and the friction's σ1. The fit
      starts from :data:`LAG_STARTS` times that lag and keeps the least squared error.

    Parameters
    ----------
    record : DriveRecord
        The drive test's commands and encoder readings
        (:meth:`valvelib.rigs.drive_test.DriveTest.run`); its commands stay within the
        drive's torque limit (the tool's ``record.torque_limit`` is below it).
    friction : FrictionModel
        The identified friction (from the torque rig, :func:`identify_lugre`: a LuGre;
        any friction model that offers its LuGre ``observer_terms``).
    window : int
        Odd Savitzky-Golay window, >= 5 [samples].
    min_speed : float, optional
        Slowest speed of the starting values' torque balance [rad/s] (default 5·vs of
        ``friction``'s observer terms).
    substeps : int
        Integration substeps per sample period, >= 1.

    Returns
    -------
    DriveFit

    Raises
    ------
    ValueError
        Non-finite samples, too few sliding samples in either direction, no move, or a
        friction model without LuGre terms.

    See Also
    --------
    identify_lugre : the friction it takes.

    References
    ----------
    .. [1] "Flow control system design without flow meter sensor", Sensors and Actuators A:
       Physical, 2012, Section 3 (the actuator's model J·θ̈ = τ − B·θ̇ − F).

    Examples
    --------
    >>> from valvelib.models.actuator import ValveActuator
    >>> from valvelib.models.friction import DN100_LUGRE
    >>> from valvelib.rigs.drive_test import DriveTest
    >>> rec = DriveTest(ValveActuator(friction=DN100_LUGRE, drive_time_constant=6e-3)).run(1)
    >>> fit = identify_drive(rec, DN100_LUGRE)
    >>> round(fit.drive_time_constant * 1e3, 1), round(fit.inertia, 3)   # ms, kg·m²
    (6.0, 0.103)
    """
    if not isinstance(record, DriveRecord):
        raise TypeError("record must be a valvelib.models.instruments.DriveRecord")
    if not isinstance(friction, FrictionModel):
        raise TypeError("friction must be a valvelib FrictionModel (the identified friction, "
                        "e.g. the LuGre of identify_lugre)")
    window = check_int_at_least(window, "window", 5)
    if window % 2 == 0:
        raise ValueError("window must be odd")
    substeps = check_int_at_least(substeps, "substeps", 1)
    for name in ("time", "torque_command", "angle"):
        if not np.all(np.isfinite(getattr(record, name))):
            raise ValueError(f"record.{name} contains non-finite samples (NaN or inf)")
    if len(record) < 10 * window:
        raise ValueError(f"record must hold at least {10 * window} samples (got {len(record)})")
    terms = friction.observer_terms()
    if terms is None:
        raise ValueError("friction must offer the LuGre terms of its bristles "
                         "(observer_terms(); e.g. the LuGre of identify_lugre)")
    if min_speed is None:
        speed = 5.0 * terms.vs
    else:
        speed = float(check_in_range(min_speed, "min_speed", 0.0, np.inf))
    ts = record.sample_time
    lag0 = record.drive_time_constant
    j0, b0, df0, c0 = _drive_regression(record, terms, window, speed, lag0)
    lim = record.torque_limit
    u = np.ascontiguousarray(np.clip(record.torque_command, -lim, lim), dtype=float)
    half = window // 2
    omega = savgol_filter(record.angle, window, 3, deriv=1, delta=ts)
    omega[:half] = omega[-half:] = 0.0
    starts, stops = _drive_moves(u, omega, 0.3 * lim, SLIDING_SPEED * terms.vs)
    if starts.size < 2:
        raise ValueError(f"record holds {starts.size} moves from rest faster than "
                         f"{SLIDING_SPEED:g}·vs (need >= 2): move farther or faster")
    theta0 = savgol_filter(record.angle, window, 3)[starts]
    omega0 = np.zeros(starts.size)
    fitted = np.zeros(len(record), dtype=bool)
    for a, b in zip(starts, stops, strict=True):
        fitted[a:b] = True
    angle = record.angle[fitted]
    out = np.zeros(len(record))

    def resid(x):
        inertia, damping, log_lag, dfc, offset, sigma1 = x
        lag = float(np.exp(log_lag))
        _drive_response(u, _drive_torque(u, ts, lag), ts, substeps, starts, stops, theta0,
                        omega0, inertia, damping, lag, offset, terms.sigma0, sigma1, terms.sigma2,
                        terms.fc + dfc, terms.fs + dfc, terms.vs, out)
        return out[fitted] - angle

    x0 = np.array([j0, b0, np.log(lag0), df0, c0, terms.sigma1])
    lo = [1e-9, -np.inf, np.log(0.05 * ts), -terms.fc, -np.inf, 1e-3 * terms.sigma1]
    hi = [np.inf, np.inf, np.log(100.0 * lag0 + 1.0), np.inf, np.inf, 1e3 * terms.sigma1]
    scale = [0.1 * abs(j0), 0.1, 0.2, 0.5, 0.5, 0.1 * terms.sigma1]
    sol = None
    for factor in LAG_STARTS:  # the datasheet's lag first; the others guard a local minimum
        start = x0.copy()
        start[2] += np.log(factor)
        start = np.clip(start, np.nextafter(lo, np.inf), np.nextafter(hi, -np.inf))
        trial = least_squares(resid, start, bounds=(lo, hi), diff_step=1e-4, x_scale=scale)
        if sol is None or trial.cost < (1.0 - 1e-9) * sol.cost:
            sol = trial
    inertia, damping, log_lag, dfc, offset, sigma1 = (float(v) for v in sol.x)
    lag = float(np.exp(log_lag))
    r = sol.fun
    dof = max(1, r.size - sol.x.size)
    cov = np.linalg.pinv(sol.jac.T @ sol.jac) * float(r @ r) / dof
    se = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    se[2] *= lag   # d T_d = T_d · d ln T_d
    stderr = dict(zip(_DRIVE_PARAMETERS, (float(v) for v in se), strict=True))
    ss_tot = float(np.sum((angle - angle.mean()) ** 2))
    return DriveFit(inertia=inertia, damping=damping, coulomb_correction=dfc,
                    torque_offset=offset, stderr=stderr,
                    r_squared=1.0 - float(r @ r) / ss_tot if ss_tot > 0 else float("nan"),
                    residual_rms=float(np.sqrt(np.mean(r**2))), n_samples=int(r.size),
                    drive_time_constant=lag, bristle_damping=sigma1)
