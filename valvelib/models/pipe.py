"""Hydraulic components of a water loop: pipe friction (Darcy-Weisbach) and a pump curve.

* :func:`friction_factor_sj`: the Darcy friction factor from the Swamee-Jain explicit
  approximation of Colebrook (turbulent, checked against ``fluids.friction_factor`` in
  the tests), 64/Re below Re = 2000 and a linear blend up to 4000;
* :func:`pipe_dp`: Δp = (f·L/D + K)·ρ·v·|v|/2 of a straight pipe with minor losses K;
* :func:`pump_dp`: the pressure rise ρ·g·(H₀·s·|s| − k_p·Q·|Q|) of a centrifugal pump
  whose head curve obeys the affinity laws (s = n/n_rated);
* :func:`column_inertance_bound`: an upper estimate of a loop's water-column inertance
  from its system slope and line size.

Scalar numba kernels in SI units, used by the virtual pipe loop
(:mod:`valvelib.rigs.pipe_loop`).

Examples
--------
>>> round(friction_factor_sj(1e5, 4.5e-4), 4)
0.0202
"""

from __future__ import annotations

import math

from numba import njit

__all__ = ["GRAVITY", "friction_factor_sj", "pipe_dp", "pump_dp", "column_inertance_bound",
           "LOW_FRICTION_FACTOR"]

#: Standard gravity [m/s²].
GRAVITY = 9.80665

#: A Darcy friction factor at the low end of turbulent flow in commercial steel pipe
#: (Moody chart: 0.02 at Re ≈ 10⁵ for ε/D ≈ 5e-4, less only in smoother or larger pipe) [-].
LOW_FRICTION_FACTOR = 0.02


@njit(cache=True, inline="always")
def friction_factor_sj(re, rel_rough):
    """Darcy friction factor: Swamee-Jain (turbulent), 64/Re (laminar), blended 2000-4000 [-].

    Parameters
    ----------
    re : float
        Reynolds number [-] (its magnitude is used).
    rel_rough : float
        Relative roughness ε/D [-].

    Returns
    -------
    float
        Darcy friction factor f [-].
    """
    re = abs(re)
    if re < 1e-9:
        re = 1e-9
    if re <= 2000.0:
        return 64.0 / re
    ft = 0.25 / math.log10(rel_rough / 3.7 + 5.74 / max(re, 4000.0) ** 0.9) ** 2
    if re >= 4000.0:
        return ft
    w = (re - 2000.0) / 2000.0
    return (1.0 - w) * (64.0 / 2000.0) + w * ft


@njit(cache=True)
def pipe_dp(q, length, k_minor, d, rho, mu, roughness):
    """Pressure loss of a straight pipe plus minor losses (Darcy-Weisbach), signed with q [Pa].

    Parameters
    ----------
    q : float
        Flow [m³/s].
    length : float
        Pipe length [m].
    k_minor : float
        Sum of the minor-loss coefficients [-].
    d : float
        Inner diameter [m].
    rho : float
        Density [kg/m³].
    mu : float
        Dynamic viscosity [Pa·s].
    roughness : float
        Absolute wall roughness [m].

    Returns
    -------
    float
        Pressure loss [Pa], with the sign of q.
    """
    area = 0.25 * math.pi * d * d
    v = q / area
    re = rho * abs(v) * d / mu
    f = friction_factor_sj(re, roughness / d)
    return (f * length / d + k_minor) * 0.5 * rho * v * abs(v)


@njit(cache=True, inline="always")
def pump_dp(q, speed, h0, kp, rho):
    """Pressure rise of the pump, ρ·g·(H₀·s·|s| − k_p·Q·|Q|) [Pa] (affinity laws).

    Parameters
    ----------
    q : float
        Flow [m³/s].
    speed : float
        Relative speed n/n_rated [-].
    h0 : float
        Shut-off head at rated speed [m].
    kp : float
        Head coefficient [m/(m³/s)²].
    rho : float
        Density [kg/m³].

    Returns
    -------
    float
        Pressure rise [Pa].
    """
    return rho * GRAVITY * (h0 * speed * abs(speed) - kp * q * abs(q))


def column_inertance_bound(system_slope, diameter, friction_factor=LOW_FRICTION_FACTOR):
    """An upper estimate of the inertance ρ·L/A of a loop's water column [Pa·s²/m³].

    If the whole of the loop's quadratic loss B·Q² were wall friction (Darcy-Weisbach,
    f·(L/D)·ρ/(2A²) = B) of a pipe of diameter D, the pipe would be L = 2A²·B·D/(ρ·f)
    long and its column's inertance ρ·L/A = 2·A·B·D/f = π·D³·B/(2f), whatever the
    density. A pump's falling curve and the fittings take part of B, and the friction
    factor of a real line is at least ``friction_factor`` in turbulent flow, so the true
    column is lighter: the estimate errs on the high side.

    Parameters
    ----------
    system_slope : float
        B of the loop's system curve Δp_sys(Q) = A − B·Q² [Pa/(m³/s)²], >= 0.
    diameter : float
        Inner diameter of the line [m], > 0.
    friction_factor : float
        Darcy friction factor assumed for the line [-], > 0.

    Returns
    -------
    float
        π·D³·B/(2f) [Pa·s²/m³].

    Examples
    --------
    >>> round(column_inertance_bound(2.8e8, 0.1) / 1e7, 2)   # DN100, B = 2.8e8 Pa/(m³/s)²
    2.2
    """
    if not (math.isfinite(system_slope) and system_slope >= 0.0):
        raise ValueError("system_slope must be >= 0 Pa/(m³/s)² (valid range [0, inf))")
    if not (math.isfinite(diameter) and diameter > 0.0):
        raise ValueError("diameter must be > 0 m (valid range (0, inf))")
    if not (math.isfinite(friction_factor) and friction_factor > 0.0):
        raise ValueError("friction_factor must be > 0 (valid range (0, inf))")
    return math.pi * diameter**3 * system_slope / (2.0 * friction_factor)
