"""The four LuGre behaviours of Canudas de Wit et al. (1995), each with a Radau reference.

Canudas de Wit, Olsson, Åström & Lischinsky, "A new model for control of systems
with friction", IEEE Trans. Automatic Control 40(3), 1995, show that the LuGre
model (the paper's Eqs. 5-7, :mod:`valvelib.models.friction`) reproduces four
experimental friction phenomena. This module simulates each with

* the *fast engine*: a fixed-step numba integrator that advances the bristle
  state with the exact exponential step :func:`valvelib.models.friction.lugre_step`
  (the scheme the valve simulations use), and
* a *reference*: scipy's stiff ``Radau`` solver at tight tolerances on the full
  ODE, so the engine can be checked against it.

The experiments (1995 parameter set, :data:`valvelib.models.friction.CANUDAS_1995`,
units N, m, s):

1. **Presliding displacement** (:func:`presliding`): a unit mass under a slowly
   oscillating force below break-away moves like a spring, x ≈ u/σ0, with a
   small hysteresis.
2. **Frictional lag** (:func:`frictional_lag`): under an imposed velocity
   v(t) = v_mean + v_amp·sin(ωt) the friction force lags the velocity; the
   hysteresis loop in the (v, F) plane widens with ω.
3. **Break-away force** (:func:`breakaway`): a force u = r·t applied to a unit
   mass; the force at break-away (displacement past ``x_break``) grows with the
   rate r.
4. **Stick-slip** (:func:`stick_slip`): a 1 kg mass pulled through a 2 N/m
   spring whose end moves at 0.1 m/s sticks and slips periodically.

Mass experiments integrate m·ẍ = u(t) + k·(v_pull·t − x) − F(v, z) (friction
opposes motion). Every function returns a :class:`BehaviourResult` (a
:class:`valvelib.core.results.RunResult`) with signals ``mass/x``, ``mass/v``,
``friction/z``, ``friction/force``, ``input/u``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from scipy.integrate import solve_ivp

from ..core.results import RunResult
from ..core.validate import check_int_at_least, check_nonnegative, check_positive
from ..models.friction import (
    CANUDAS_1995,
    LuGre,
    lugre_force,
    lugre_g,
    lugre_gprime,
    lugre_step,
    lugre_zdot,
)

__all__ = [
    "BehaviourResult",
    "presliding",
    "frictional_lag",
    "breakaway",
    "breakaway_forces",
    "stick_slip",
    "stick_slip_period",
]

_METHODS = ("engine", "radau")


class BehaviourResult(RunResult):
    """Result of one behaviour experiment (time [s], signals with units, params)."""


# ---------------------------------------------------------------------------
# Fast engine (numba): mass + spring + external force, exact bristle step.
# ---------------------------------------------------------------------------
@njit(cache=True)
def _mass_engine(p, mass, k_spring, v_pull, u_ext, h, decim, x_stop):
    """Semi-implicit Euler for (x, v) with the exact bristle step for z.

    Per step: F = lugre_force(v, z); v += h·(u − F)/m; z = lugre_step(z, v, h);
    x += h·v. ``u_ext[k]`` is the external force at step k. Stops early when
    |x| exceeds ``x_stop`` (> 0). Returns decimated t, x, v, z, F, u and the
    number of stored samples.
    """
    n = u_ext.size
    m_out = n // decim + 2
    t_o = np.empty(m_out)
    x_o = np.empty(m_out)
    v_o = np.empty(m_out)
    z_o = np.empty(m_out)
    f_o = np.empty(m_out)
    u_o = np.empty(m_out)
    x = 0.0
    v = 0.0
    z = 0.0
    j = 0
    for k in range(n):
        t = k * h
        u = u_ext[k] + k_spring * (v_pull * t - x)
        f = lugre_force(v, z, p)
        stop = x_stop > 0.0 and abs(x) > x_stop
        if k % decim == 0 or stop:
            t_o[j] = t
            x_o[j] = x
            v_o[j] = v
            z_o[j] = z
            f_o[j] = f
            u_o[j] = u
            j += 1
        if stop:
            break
        v_new = v + h * (u - f) / mass
        z = lugre_step(z, v_new, h, p)
        x = x + h * v_new
        v = v_new
    return t_o[:j], x_o[:j], v_o[:j], z_o[:j], f_o[:j], u_o[:j]


@njit(cache=True)
def _imposed_velocity_engine(p, t, v_mean, v_amp, omega):
    """Bristle state under v(t) = v_mean + v_amp·sin(ωt): exact steps at the midpoint velocity."""
    n = t.size
    z_o = np.empty(n)
    f_o = np.empty(n)
    z = 0.0
    for k in range(n):
        v = v_mean + v_amp * math.sin(omega * t[k])
        z_o[k] = z
        f_o[k] = lugre_force(v, z, p)
        if k + 1 < n:
            h = t[k + 1] - t[k]
            vm = v_mean + v_amp * math.sin(omega * (t[k] + 0.5 * h))
            z = lugre_step(z, vm, h, p)
    return z_o, f_o


# ---------------------------------------------------------------------------
# Radau reference: the full ODE with its analytic Jacobian.
# ---------------------------------------------------------------------------
def _mass_reference(p, mass, k_spring, v_pull, u_fun, t_end, t_eval, events=None):
    q = p[0]
    s0, s1, s2 = q["sigma0"], q["sigma1"], q["sigma2"]

    def rhs(t, y):
        x, v, z = y
        zd = lugre_zdot(v, z, p)
        f = lugre_force(v, z, p)
        u = u_fun(t) + k_spring * (v_pull * t - x)
        return [v, (u - f) / mass, zd]

    def jac(t, y):
        x, v, z = y
        g = lugre_g(v, p)
        a = abs(v) / g
        # d(|v|/g)/dv: g depends on v through the Stribeck exponential.
        dg = lugre_gprime(v, p)
        da = (np.sign(v) * g - abs(v) * dg) / g**2
        dzd_dv = 1.0 - da * z
        dzd_dz = -a
        df_dv = s1 * dzd_dv + s2
        df_dz = s0 + s1 * dzd_dz
        return [
            [0.0, 1.0, 0.0],
            [-k_spring / mass, -df_dv / mass, -df_dz / mass],
            [0.0, dzd_dv, dzd_dz],
        ]

    sol = solve_ivp(
        rhs, (0.0, t_end), [0.0, 0.0, 0.0], method="Radau", jac=jac,
        rtol=1e-9, atol=[1e-12, 1e-10, 1e-13], t_eval=t_eval, events=events,
        max_step=t_end / 20,
    )
    if not sol.success:  # pragma: no cover - the references are well posed
        raise RuntimeError(f"Radau reference failed: {sol.message}")
    return sol


def _mass_result(t, x, v, z, f, u, params, scenario):
    res = BehaviourResult(time=t, params=params, scenario=scenario)
    res.add_signal("mass/x", x, "m", "displacement x")
    res.add_signal("mass/v", v, "m/s", "velocity v")
    res.add_signal("friction/z", z, "m", "bristle deflection z")
    res.add_signal("friction/force", f, "N", "friction force F")
    res.add_signal("input/u", u, "N", "applied force u")
    return res


def _check_method(method):
    if method not in _METHODS:
        raise ValueError(f"method must be one of {_METHODS} (got {method!r})")


def _check_lugre(lugre):
    if not isinstance(lugre, LuGre):
        raise TypeError("lugre must be a valvelib.models.friction.LuGre")


def _run_mass(lugre, mass, k_spring, v_pull, u_fun, u_arr_fun, t_end, h, n_out,
              method, scenario, extra, x_stop=0.0):
    p = lugre.params()
    params = {"lugre": lugre.as_dict(), "mass": mass, "k_spring": k_spring,
              "v_pull": v_pull, "method": method, **extra}
    if method == "engine":
        n = int(round(t_end / h)) + 1
        decim = max(1, (n - 1) // n_out)
        u_ext = u_arr_fun(np.arange(n) * h)
        out = _mass_engine(p, mass, k_spring, v_pull, u_ext, h, decim, x_stop)
        params["h"] = h
        return _mass_result(*out, params, scenario)
    t_eval = np.linspace(0.0, t_end, n_out + 1)
    events = None
    if x_stop > 0.0:
        def events(t, y):
            return abs(y[0]) - x_stop
        events.terminal = True
    sol = _mass_reference(p, mass, k_spring, v_pull, u_fun, t_end, t_eval, events)
    x, v, z = sol.y
    if x_stop > 0.0 and sol.t_events[0].size:
        te = sol.t_events[0][0]
        x_e, v_e, z_e = sol.y_events[0][0]
        t = np.append(sol.t, te)
        x, v, z = np.append(x, x_e), np.append(v, v_e), np.append(z, z_e)
    else:
        t = sol.t
    f = lugre.force(v, z)
    u = u_fun(t) + k_spring * (v_pull * t - x)
    return _mass_result(t, x, v, z, f, u, params, scenario)


# ---------------------------------------------------------------------------
# 1. Presliding displacement
# ---------------------------------------------------------------------------
def presliding(lugre: LuGre = CANUDAS_1995, amplitude: float = 0.9, period: float = 4.0,
               cycles: int = 2, mass: float = 1.0, method: str = "engine", h: float = 1e-5,
               n_out: int = 4000) -> BehaviourResult:
    """Presliding displacement: a mass under u(t) = A·sin(2πt/T) with A below break-away.

    Below the break-away force the mass does not slide: the bristles deflect
    like a spring, x ≈ z ≈ u/σ0, with a small hysteresis from the |v|·z/g(v)
    term of Eq. 6.

    Parameters
    ----------
    lugre : LuGre
        Friction parameters [N, m, s] (default the 1995 set).
    amplitude : float
        Force amplitude A, must be below ``lugre.fs`` [N].
    period : float
        Force period T [s].
    cycles : int
        Number of periods simulated [-].
    mass : float
        Moving mass [kg].
    method : {"engine", "radau"}
        Fixed-step numba engine or the Radau reference.
    h : float
        Engine step [s] (ignored by Radau).
    n_out : int
        Number of output samples [-].

    Returns
    -------
    BehaviourResult
        Signals mass/x, mass/v, friction/z, friction/force, input/u.

    Raises
    ------
    ValueError
        For a non-positive argument, ``amplitude >= lugre.fs`` or an unknown method.

    Examples
    --------
    >>> r = presliding(cycles=1, n_out=100)
    >>> bool(abs(r["mass/x"]).max() < 2 * CANUDAS_1995.fs / CANUDAS_1995.sigma0)
    True
    """
    _check_lugre(lugre)
    _check_method(method)
    amplitude = float(check_positive(amplitude, "amplitude", "N"))
    if amplitude >= lugre.fs:
        raise ValueError(f"amplitude must be below the break-away force fs={lugre.fs:g} N")
    period = float(check_positive(period, "period", "s"))
    cycles = check_int_at_least(cycles, "cycles", 1)
    mass = float(check_positive(mass, "mass", "kg"))
    h = float(check_positive(h, "h", "s"))
    n_out = check_int_at_least(n_out, "n_out", 10)
    w = 2 * np.pi / period

    def u_fun(t):
        return amplitude * np.sin(w * t)

    return _run_mass(lugre, mass, 0.0, 0.0, u_fun, u_fun, cycles * period, h, n_out,
                     method, "presliding", {"amplitude": amplitude, "period": period})


# ---------------------------------------------------------------------------
# 2. Frictional lag
# ---------------------------------------------------------------------------
def frictional_lag(lugre: LuGre = CANUDAS_1995, omega: float = 10.0, v_mean: float = 1e-3,
                   v_amp: float = 0.9e-3, cycles: int = 3, method: str = "engine",
                   n_per_cycle: int = 20000) -> BehaviourResult:
    """Frictional lag: friction under an imposed velocity v(t) = v_mean + v_amp·sin(ωt).

    Only Eq. 6 is integrated (the velocity is imposed); F is Eq. 5. The loop of
    F against v is a hysteresis that widens with ω, the lag of the 1995 paper.

    Parameters
    ----------
    lugre : LuGre
        Friction parameters [N, m, s].
    omega : float
        Angular frequency of the velocity oscillation [rad/s].
    v_mean : float
        Mean velocity [m/s].
    v_amp : float
        Velocity amplitude, <= v_mean so the motion does not reverse [m/s].
    cycles : int
        Number of periods simulated [-]; the last one is the periodic loop.
    method : {"engine", "radau"}
        Exact-step engine (midpoint velocity) or the Radau reference.
    n_per_cycle : int
        Samples (engine steps) per period [-].

    Returns
    -------
    BehaviourResult
        Signals mass/v (the imposed velocity), friction/z, friction/force.

    Raises
    ------
    ValueError
        For non-positive values, ``v_amp > v_mean`` or an unknown method.

    Examples
    --------
    >>> r = frictional_lag(omega=1.0, cycles=1, n_per_cycle=2000)
    >>> bool(r["friction/force"].max() < CANUDAS_1995.fs + 0.01)
    True
    """
    _check_lugre(lugre)
    _check_method(method)
    omega = float(check_positive(omega, "omega", "rad/s"))
    v_mean = float(check_positive(v_mean, "v_mean", "m/s"))
    v_amp = float(check_nonnegative(v_amp, "v_amp", "m/s"))
    if v_amp > v_mean:
        raise ValueError("v_amp must be <= v_mean [m/s] (the velocity must not reverse)")
    cycles = check_int_at_least(cycles, "cycles", 1)
    n_per_cycle = check_int_at_least(n_per_cycle, "n_per_cycle", 100)
    t_end = cycles * 2 * np.pi / omega
    t = np.linspace(0.0, t_end, cycles * n_per_cycle + 1)
    p = lugre.params()
    v = v_mean + v_amp * np.sin(omega * t)
    if method == "engine":
        z, f = _imposed_velocity_engine(p, t, v_mean, v_amp, omega)
    else:
        sol = solve_ivp(
            lambda tt, y: [lugre_zdot(v_mean + v_amp * math.sin(omega * tt), y[0], p)],
            (0.0, t_end), [0.0], method="Radau", t_eval=t, rtol=1e-10, atol=1e-14,
            jac=lambda tt, y: [[-abs(v_mean + v_amp * math.sin(omega * tt))
                                / lugre_g(v_mean + v_amp * math.sin(omega * tt), p)]],
        )
        z = sol.y[0]
        f = lugre.force(v, z)
    res = BehaviourResult(time=t, scenario="frictional_lag", params={
        "lugre": lugre.as_dict(), "omega": omega, "v_mean": v_mean, "v_amp": v_amp,
        "cycles": cycles, "method": method})
    res.add_signal("mass/v", v, "m/s", "imposed velocity v")
    res.add_signal("friction/z", z, "m", "bristle deflection z")
    res.add_signal("friction/force", f, "N", "friction force F")
    return res


# ---------------------------------------------------------------------------
# 3. Break-away force versus force rate
# ---------------------------------------------------------------------------
def breakaway(lugre: LuGre = CANUDAS_1995, rate: float = 1.0, x_break: float | None = None,
              mass: float = 1.0, method: str = "engine", h: float = 1e-5,
              n_out: int = 4000) -> BehaviourResult:
    """Break-away experiment: a force u = rate·t applied to a mass at rest.

    The run stops when the displacement first exceeds ``x_break``; the applied
    force at that instant is the break-away force (``params["breakaway_force"]``).

    Parameters
    ----------
    lugre : LuGre
        Friction parameters [N, m, s].
    rate : float
        Rate of the applied force [N/s].
    x_break : float, optional
        Displacement defining break-away [m]; default 2·Fs/σ0, twice the
        largest elastic (presliding) deflection.
    mass : float
        Moving mass [kg].
    method : {"engine", "radau"}
        Fixed-step engine or Radau reference.
    h : float
        Engine step [s].
    n_out : int
        Output samples [-].

    Returns
    -------
    BehaviourResult
        Signals as :func:`presliding`; ``params["breakaway_force"]`` [N].

    Raises
    ------
    ValueError
        For non-positive arguments or an unknown method.

    Examples
    --------
    >>> r = breakaway(rate=10.0, n_out=200)
    >>> bool(r.params["breakaway_force"] > CANUDAS_1995.fc)
    True
    """
    _check_lugre(lugre)
    _check_method(method)
    rate = float(check_positive(rate, "rate", "N/s"))
    x_break = 2 * lugre.fs / lugre.sigma0 if x_break is None else float(
        check_positive(x_break, "x_break", "m"))
    mass = float(check_positive(mass, "mass", "kg"))
    h = float(check_positive(h, "h", "s"))
    n_out = check_int_at_least(n_out, "n_out", 10)
    # Long enough to pass Fs plus the dynamic overshoot.
    t_end = 3.0 * lugre.fs / rate + 0.5

    def u_fun(t):
        return rate * np.asarray(t, dtype=float)

    res = _run_mass(lugre, mass, 0.0, 0.0, u_fun, u_fun, t_end, h, n_out, method,
                    "breakaway", {"rate": rate, "x_break": x_break}, x_stop=x_break)
    x = res["mass/x"]
    if abs(x[-1]) < x_break * (1 - 1e-9):
        raise RuntimeError("no break-away within the simulated time")  # pragma: no cover
    # Interpolate the crossing between the last two samples.
    x0, x1 = abs(x[-2]), abs(x[-1])
    t0, t1 = res.time[-2], res.time[-1]
    tb = t0 + (x_break - x0) / (x1 - x0) * (t1 - t0) if x1 > x0 else t1
    res.params["breakaway_time"] = float(tb)
    res.params["breakaway_force"] = float(rate * tb)
    return res


def breakaway_forces(rates, lugre: LuGre = CANUDAS_1995, method: str = "engine",
                     **kwargs) -> np.ndarray:
    """Break-away force for each force rate (see :func:`breakaway`).

    Parameters
    ----------
    rates : array_like
        Force rates [N/s].
    lugre : LuGre
        Friction parameters [N, m, s].
    method : {"engine", "radau"}
        Engine or reference.
    **kwargs
        Passed to :func:`breakaway`.

    Returns
    -------
    numpy.ndarray
        Break-away forces [N].
    """
    rates = np.atleast_1d(check_positive(rates, "rates", "N/s"))
    return np.array([breakaway(lugre, r, method=method, **kwargs).params["breakaway_force"]
                     for r in rates])


# ---------------------------------------------------------------------------
# 4. Stick-slip
# ---------------------------------------------------------------------------
def stick_slip(lugre: LuGre = CANUDAS_1995, mass: float = 1.0, k_spring: float = 2.0,
               v_pull: float = 0.1, duration: float = 30.0, method: str = "engine",
               h: float = 1e-4, n_out: int = 6000) -> BehaviourResult:
    """Stick-slip of a mass pulled through a spring whose end moves at constant speed.

    m·ẍ = k·(v_pull·t − x) − F(ẋ, z), from rest with the spring relaxed.
    ``params["period"]`` holds the stick-slip period (:func:`stick_slip_period`).

    Parameters
    ----------
    lugre : LuGre
        Friction parameters [N, m, s].
    mass : float
        Mass [kg] (1 in the 1995 paper).
    k_spring : float
        Spring stiffness [N/m] (2 in the 1995 paper).
    v_pull : float
        Speed of the spring's free end [m/s] (0.1 in the 1995 paper).
    duration : float
        Simulated time [s].
    method : {"engine", "radau"}
        Fixed-step engine or Radau reference.
    h : float
        Engine step [s].
    n_out : int
        Output samples [-].

    Returns
    -------
    BehaviourResult
        Signals as :func:`presliding` (``input/u`` is the spring force).

    Raises
    ------
    ValueError
        For non-positive arguments or an unknown method.

    Examples
    --------
    >>> r = stick_slip(duration=22.0, n_out=2200)
    >>> round(r.params["period"], 2)
    6.36
    """
    _check_lugre(lugre)
    _check_method(method)
    mass = float(check_positive(mass, "mass", "kg"))
    k_spring = float(check_positive(k_spring, "k_spring", "N/m"))
    v_pull = float(check_positive(v_pull, "v_pull", "m/s"))
    duration = float(check_positive(duration, "duration", "s"))
    h = float(check_positive(h, "h", "s"))
    n_out = check_int_at_least(n_out, "n_out", 10)

    def zero(t):
        return np.zeros_like(np.asarray(t, dtype=float))

    res = _run_mass(lugre, mass, k_spring, v_pull, zero, zero, duration, h, n_out,
                    method, "stick_slip", {"duration": duration})
    try:
        res.params["period"] = stick_slip_period(res.time, res["mass/v"], v_pull)
    except ValueError:
        res.params["period"] = float("nan")
    return res


def stick_slip_period(time, velocity, v_pull: float, skip: int = 1) -> float:
    """Mean stick-slip period from the upward crossings of v through v_pull.

    Parameters
    ----------
    time : array_like
        Sample times [s].
    velocity : array_like
        Mass velocity [m/s].
    v_pull : float
        Crossing level [m/s] (the pulling speed).
    skip : int
        Number of initial crossings to discard (start-up transient) [-].

    Returns
    -------
    float
        Mean interval between successive upward crossings [s].

    Raises
    ------
    ValueError
        If fewer than ``skip + 2`` crossings are found.
    """
    t = np.asarray(time, dtype=float)
    v = np.asarray(velocity, dtype=float) - v_pull
    skip = check_int_at_least(skip, "skip", 0)
    idx = np.nonzero((v[:-1] < 0) & (v[1:] >= 0))[0]
    tc = t[idx] - v[idx] * (t[idx + 1] - t[idx]) / (v[idx + 1] - v[idx])
    tc = tc[skip:]
    if tc.size < 2:
        raise ValueError("velocity must cross v_pull upwards at least skip + 2 times")
    return float(np.mean(np.diff(tc)))
