"""Properties of liquid water from its temperature: density, vapour pressure, viscosity.

The virtual pipe loop (:mod:`valvelib.rigs.pipe_loop`) needs three properties of water:

* **density** ρ(T) [kg/m³], which gives the specific gravity G of Eqs. 1 and 4
  (G = ρ/ρ(60 °F), the reference of the US Cv) and the pump's pressure rise ρ·g·H;
* **vapour pressure** p_v(T) [Pa], for the IEC 60534-2-1 choked-flow limit
  (:func:`valvelib.models.cv.is_choked`), which hot water reaches at a much lower
  back pressure;
* **dynamic viscosity** μ(T) [Pa·s], for the Reynolds number of the pipe friction.

``fluids`` (the project's fluid-mechanics dependency) has none of these for water, so
they come from the standards:

* vapour pressure: the saturation-pressure equation of **IAPWS-IF97** (region 4,
  Eq. 30 of the IAPWS Revised Release, 2007), evaluated exactly; it reproduces the
  release's verification values (e.g. 3.53658941e3 Pa at 300 K);
* density: **IAPWS-95** values at 0.101325 MPa every 5 °C from 0 to 100 °C (as tabulated in
  the CRC Handbook of Chemistry and Physics, "Properties of water in the range 0-100 °C"),
  interpolated with a cubic spline (error of the interpolation < 0.005 kg/m³);
* viscosity: **IAPWS 2008** values at 0.101325 MPa every 10 °C (same CRC table),
  interpolated with a cubic spline in ln μ.

Temperatures are in kelvin at the public boundary (SI); the valid range of the
tables is 273.15-373.15 K (liquid water at atmospheric pressure).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..core.validate import as_output, check_in_range

__all__ = [
    "T_MIN",
    "T_MAX",
    "CV_REFERENCE_TEMPERATURE",
    "water_density",
    "water_vapour_pressure",
    "water_viscosity",
    "water_specific_gravity",
    "WaterProperties",
    "water_properties",
]

#: Lowest temperature of the tables [K] (0 °C).
T_MIN = 273.15
#: Highest temperature of the tables [K] (100 °C).
T_MAX = 373.15
#: Reference temperature of the US Cv and of the specific gravity G [K] (60 °F = 15.56 °C).
CV_REFERENCE_TEMPERATURE = 273.15 + (60.0 - 32.0) * 5.0 / 9.0

# IAPWS-95 density of water at 0.101325 MPa [kg/m³], 0-100 °C every 5 °C (CRC Handbook).
_T_RHO_C = np.arange(0.0, 101.0, 5.0)
_RHO = np.array([
    999.84, 999.97, 999.70, 999.10, 998.21, 997.05, 995.65, 994.03, 992.22, 990.21,
    988.04, 985.69, 983.20, 980.55, 977.76, 974.84, 971.79, 968.61, 965.31, 961.89,
    958.35,
])
# IAPWS 2008 viscosity of water at 0.101325 MPa [mPa·s], 0-100 °C every 10 °C (CRC Handbook).
_T_MU_C = np.arange(0.0, 101.0, 10.0)
_MU_MPAS = np.array([
    1.7914, 1.3059, 1.0016, 0.7972, 0.6527, 0.5465, 0.4660, 0.4035, 0.3540, 0.3142,
    0.2816,
])


@lru_cache(maxsize=1)
def _splines():
    """The cubic splines of density [kg/m³] and ln viscosity [ln Pa·s] over temperature [K]
    (built at the first property asked: importing scipy.interpolate costs more than the
    rest of a command's start-up)."""
    from scipy.interpolate import CubicSpline

    return (CubicSpline(_T_RHO_C + 273.15, _RHO),
            CubicSpline(_T_MU_C + 273.15, np.log(_MU_MPAS * 1e-3)))

# IAPWS-IF97 region 4 (saturation line) coefficients n1..n10.
_IF97_N = (
    0.11670521452767e4, -0.72421316703206e6, -0.17073846940092e2, 0.12020824702470e5,
    -0.32325550322333e7, 0.14915108613530e2, -0.48232657361591e4, 0.40511340542057e6,
    -0.23855557567849, 0.65017534844798e3,
)


def _temperature(temperature):
    return check_in_range(temperature, "temperature", T_MIN, T_MAX, "K")


def water_density(temperature):
    """Density of liquid water at atmospheric pressure (IAPWS-95 table, cubic spline) [kg/m³].

    Parameters
    ----------
    temperature : float or array_like
        Water temperature [K], within [273.15, 373.15].

    Returns
    -------
    float or numpy.ndarray
        Density [kg/m³].

    Raises
    ------
    ValueError
        If ``temperature`` is outside [273.15, 373.15] K or not finite.

    Examples
    --------
    >>> round(water_density(293.15), 2)
    998.21
    """
    return as_output(_splines()[0](_temperature(temperature)))


def water_vapour_pressure(temperature):
    """Saturation (vapour) pressure of water, IAPWS-IF97 Eq. 30 [Pa].

    .. math::

        \\vartheta = T + \\frac{n_9}{T - n_{10}},\\quad
        A = \\vartheta^2 + n_1\\vartheta + n_2,\\ B = n_3\\vartheta^2 + n_4\\vartheta + n_5,\\
        C = n_6\\vartheta^2 + n_7\\vartheta + n_8,\\quad
        p_s = \\left(\\frac{2C}{-B + \\sqrt{B^2 - 4AC}}\\right)^4 \\ \\mathrm{MPa}

    Parameters
    ----------
    temperature : float or array_like
        Water temperature [K], within [273.15, 373.15].

    Returns
    -------
    float or numpy.ndarray
        Vapour pressure [Pa].

    Raises
    ------
    ValueError
        If ``temperature`` is outside [273.15, 373.15] K or not finite.

    Examples
    --------
    >>> round(water_vapour_pressure(300.0), 4)  # IF97 verification value 3.53658941e-3 MPa
    3536.5894
    """
    t = _temperature(temperature)
    n = _IF97_N
    th = t + n[8] / (t - n[9])
    a = th * th + n[0] * th + n[1]
    b = n[2] * th * th + n[3] * th + n[4]
    c = n[5] * th * th + n[6] * th + n[7]
    ps_mpa = (2.0 * c / (-b + np.sqrt(b * b - 4.0 * a * c))) ** 4
    return as_output(ps_mpa * 1e6)


def water_viscosity(temperature):
    """Dynamic viscosity of liquid water at atmospheric pressure (IAPWS 2008 table) [Pa·s].

    Parameters
    ----------
    temperature : float or array_like
        Water temperature [K], within [273.15, 373.15].

    Returns
    -------
    float or numpy.ndarray
        Dynamic viscosity [Pa·s].

    Examples
    --------
    >>> round(water_viscosity(293.15) * 1e3, 4)
    1.0016
    """
    return as_output(np.exp(_splines()[1](_temperature(temperature))))


def water_specific_gravity(temperature):
    """Specific gravity G of water, the G of Eqs. 1 and 4 [-].

    G = ρ(T) / ρ(60 °F): the US Cv is defined with water at 60 °F (15.56 °C), so G = 1
    there and 0.9992 at 20 °C.

    Parameters
    ----------
    temperature : float or array_like
        Water temperature [K], within [273.15, 373.15].

    Returns
    -------
    float or numpy.ndarray
        Specific gravity [-].

    Examples
    --------
    >>> round(water_specific_gravity(CV_REFERENCE_TEMPERATURE), 12)
    1.0
    """
    rho_ref = _splines()[0](CV_REFERENCE_TEMPERATURE)
    return as_output(np.asarray(water_density(temperature)) / rho_ref)


@dataclass(frozen=True)
class WaterProperties:
    """Properties of water at one temperature (from :func:`water_properties`).

    Parameters
    ----------
    temperature : float
        Temperature [K].
    density : float
        Density [kg/m³].
    vapour_pressure : float
        Vapour pressure [Pa].
    viscosity : float
        Dynamic viscosity [Pa·s].
    specific_gravity : float
        G relative to water at 60 °F [-].
    """

    temperature: float
    density: float
    vapour_pressure: float
    viscosity: float
    specific_gravity: float


def water_properties(temperature: float) -> WaterProperties:
    """All properties of water at ``temperature`` [K] as one :class:`WaterProperties`.

    Parameters
    ----------
    temperature : float
        Water temperature [K], within [273.15, 373.15].

    Returns
    -------
    WaterProperties

    References
    ----------
    .. [1] IAPWS R6-95(2018), Revised release on the IAPWS formulation 1995 for the thermodynamic
       properties of ordinary water substance for general and scientific use.

    Examples
    --------
    >>> w = water_properties(353.15)
    >>> round(w.density, 2), round(w.vapour_pressure)
    (971.79, 47415)
    """
    t = float(_temperature(temperature))
    return WaterProperties(
        temperature=t,
        density=float(water_density(t)),
        vapour_pressure=float(water_vapour_pressure(t)),
        viscosity=float(water_viscosity(t)),
        specific_gravity=float(water_specific_gravity(t)),
    )
