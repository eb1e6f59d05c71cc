"""LuGre friction of the valve disk (paper Section 3, Eqs. 5-7).

The LuGre model (Canudas de Wit, Olsson, Åström and Lischinsky, 1995) describes
friction as the mean deflection ``z`` of elastic bristles between the two
surfaces. The paper writes it for the rotary valve shaft (Eqs. 5-7):

.. math::

    F = \\sigma_0 z + \\sigma_1 \\dot z + \\sigma_2 v                     \\quad (5)

    \\dot z = v - \\frac{|v|}{g(v)} z                                    \\quad (6)

    g(v) = \\frac{1}{\\sigma_0}\\left[F_c + (F_s - F_c)\\,e^{-(v/v_s)^2}\\right] \\quad (7)

with ``v`` the shaft velocity (the paper's :math:`\\dot\\theta`). ``g(v)`` is the
steady-state bristle deflection, so in steady sliding the friction is the
Stribeck curve ``sign(v)·(Fc + (Fs − Fc)·exp(−(v/vs)²)) + σ2·v``.

Units: the code is unit-agnostic. For the valve shaft, angle is in rad,
velocity in rad/s, torque in N·m (σ0 in N·m/rad, σ1 and σ2 in N·m·s/rad); the
classic examples of the 1995 paper use m, m/s and N. The friction ``F``
*opposes* motion: it enters the equation of motion as ``J·ω̇ = τ − F``.

One formula lives in one place: the scalar cores ``_g_core`` ... ``_step_core``
and ``_gprime_core`` below (Eq. 5 in ``_bristle_core`` and ``_eq5_core``, which the
controllers' compensation and the analyses call too). The numba kernels (``lugre_*``,
taking the parameter record ``p = LuGre().params()``) and the array-capable methods of
:class:`LuGre` (numba ufuncs) both call these cores.

Friction models are pluggable: :class:`FrictionModel` is the small base class the
actuator, the engines and the rigs use, and :class:`LuGre` is one implementation. A
model provides three numba kernels (``advance``, ``viscous``, ``rates``, see
:class:`FrictionModel`) on its own state vector and parameter record, and the few
quantities linear analysis and tuning need (break-away torque, the Stribeck curve, its
small-signal response); a second model is one new class, with no edit to the actuator,
the engines or the rigs.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from numba import njit, vectorize

from ..core.blocks import Block, Field
from ..core.validate import check_finite, check_positive

__all__ = [
    "FrictionModel",
    "LuGre",
    "ValveShaftFriction",
    "LUGRE_PARAMETERS",
    "VALVE_SHAFT_PARAMETERS",
    "CANUDAS_1995",
    "DN100_LUGRE",
    "VALVE_DN100_FRICTION",
    "lugre_g",
    "lugre_gprime",
    "lugre_zdot",
    "lugre_force",
    "lugre_step",
    "lugre_relaxation",
    "lugre_steady_state_force",
    "lugre_advance",
    "lugre_viscous",
    "lugre_rates",
]

_FIELDS = ("sigma0", "sigma1", "sigma2", "fc", "fs", "vs")
_UNITS = {
    "sigma0": "[force/displacement, e.g. N·m/rad]",
    "sigma1": "[force·s/displacement, e.g. N·m·s/rad]",
    "sigma2": "[force·s/displacement, e.g. N·m·s/rad]",
    "fc": "[force, e.g. N·m]",
    "fs": "[force, e.g. N·m]",
    "vs": "[velocity, e.g. rad/s]",
}


#: Parameter record of the LuGre kernels (``LuGre.params()``): the six parameters of
#: Eqs. 5-7 and three factors derived from them once (so that the engines' inner loop
#: has one division on its critical path).
LUGRE_PARAMETERS = Block("LuGre parameters", [
    Field("sigma0", "N·m/rad", "bristle stiffness σ0"),
    Field("sigma1", "N·m·s/rad", "bristle damping σ1"),
    Field("sigma2", "N·m·s/rad", "viscous friction σ2"),
    Field("fc", "N·m", "Coulomb friction Fc"),
    Field("fs", "N·m", "static (break-away) friction Fs"),
    Field("vs", "rad/s", "Stribeck velocity vs"),
    Field("inv_sigma0", "rad/(N·m)", "1/σ0"),
    Field("dfs", "N·m", "Fs − Fc"),
    Field("inv_vs", "s/rad", "1/vs"),
])


# ---------------------------------------------------------------------------
# The formulas, once (scalar cores).
# ---------------------------------------------------------------------------
@njit(cache=True, inline="always")
def _g_core(v, sigma0, fc, fs, vs):
    """Eq. 7: steady-state bristle deflection g(v) [displacement]."""
    r2 = (v / vs) ** 2
    if r2 > 50.0:
        # exp(-50) = 2e-22: (fs - fc)·exp(-r²) is below half an ulp of fc for any
        # fs/fc < 1e5, so skipping the exponential gives the identical float.
        return fc / sigma0
    return (fc + (fs - fc) * math.exp(-r2)) / sigma0


@njit(cache=True, inline="always")
def _gprime_core(v, sigma0, fc, fs, vs):
    """dg/dv of Eq. 7 [displacement·s/velocity-unit]: −2v/vs²·(Fs − Fc)·exp(−(v/vs)²)/σ0."""
    r = v / vs
    return (fs - fc) * math.exp(-r * r) * (-2.0 * v / (vs * vs)) / sigma0


@njit(cache=True, inline="always")
def _zdot_core(v, z, sigma0, fc, fs, vs):
    """Eq. 6: bristle deflection rate [velocity]."""
    return v - abs(v) / _g_core(v, sigma0, fc, fs, vs) * z


@njit(cache=True, inline="always")
def _bristle_core(z, zdot, sigma0, sigma1):
    """The bristle part of Eq. 5, σ0·z + σ1·ż [force] (a given ż: Eq. 6, a step's mean
    rate or an observer's)."""
    return sigma0 * z + sigma1 * zdot


@njit(cache=True, inline="always")
def _eq5_core(z, zdot, v, sigma0, sigma1, sigma2):
    """Eq. 5 for a given ż: F = σ0·z + σ1·ż + σ2·v [force]."""
    return _bristle_core(z, zdot, sigma0, sigma1) + sigma2 * v


@njit(cache=True, inline="always")
def _force_core(v, z, sigma0, sigma1, sigma2, fc, fs, vs):
    """Eq. 5 with ż from Eq. 6: friction force opposing motion [force]."""
    zdot = _zdot_core(v, z, sigma0, fc, fs, vs)
    return _eq5_core(z, zdot, v, sigma0, sigma1, sigma2)


@njit(cache=True, inline="always")
def _steady_core(v, sigma0, sigma2, fc, fs, vs):
    """Stribeck curve: Eq. 5 at ż = 0, i.e. z = sign(v)·g(v) [force]."""
    if v > 0.0:
        s = 1.0
    elif v < 0.0:
        s = -1.0
    else:
        s = 0.0
    return sigma0 * s * _g_core(v, sigma0, fc, fs, vs) + sigma2 * v


@njit(cache=True, inline="always")
def _relaxed(z, zss, em1):
    """z(h) = z_ss + (z − z_ss)·exp(−a·h) of Eq. 6 at constant v, from ``em1`` =
    expm1(−a·h) (:func:`_relax_core`): the one place the exact step is written."""
    return z - (zss - z) * em1


@njit(cache=True, inline="always")
def _step_core(z, v, h, sigma0, fc, fs, vs):
    """Exact solution of Eq. 6 after ``h`` at constant ``v`` [displacement].

    For fixed v, Eq. 6 reads ż = v − a·z with a = |v|/g(v) >= 0, so
    z(h) = z_ss + (z − z_ss)·exp(−a·h) with z_ss = v/a = sign(v)·g(v).
    Written with expm1 so that small a·h keeps full precision.
    """
    if v == 0.0:
        return z
    zss, em1 = _relax_core(v, h, sigma0, fc, fs, vs)
    return _relaxed(z, zss, em1)


@njit(cache=True, inline="always")
def _relax_core(v, h, sigma0, fc, fs, vs):
    """Steady state z_ss = sign(v)·g(v) and expm1(−|v|·h/g(v)) of Eq. 6 at constant v ≠ 0.

    The two numbers that define the exact step; a caller that needs several steps at
    the same v and h (the observer of :mod:`valvelib.controllers.position`) computes them once.
    """
    return _relax_fast(v, h, sigma0, 1.0 / sigma0, fc, fs - fc, 1.0 / vs)


@njit(cache=True, inline="always")
def _relax_fast(v, h, sigma0, inv_sigma0, fc, dfs, inv_vs):
    """:func:`_relax_core` with the v-independent factors 1/σ0, Fs − Fc, 1/vs given.

    Eq. 7 arranged for the engines' critical path: one division on the v-dependent
    chain. The plant substep hoists the factors out of its loop.
    """
    r2 = (v * inv_vs) ** 2
    den = fc if r2 > 50.0 else fc + dfs * math.exp(-r2)   # σ0·g(v)
    g = den * inv_sigma0
    zss = g if v > 0.0 else -g
    return zss, _expm1_neg(abs(v) * sigma0 * h / den)


@njit(cache=True, inline="always")
def _advance_core(z, omega, h, inv_h, sigma0, inv_sigma0, sigma1, fc, dfs, inv_vs):
    """(z⁺, σ0·z⁺ + σ1·(z⁺ − z)/h): the exact step of Eq. 6 over h at velocity ω and the
    step's mean bristle force, for the levels Fc and Fs = Fc + dfs (the ``advance``
    kernels of every LuGre-bristle friction model)."""
    if omega == 0.0:
        z_new = z
    else:
        zss, em1 = _relax_fast(omega, h, sigma0, inv_sigma0, fc, dfs, inv_vs)
        z_new = _relaxed(z, zss, em1)
    return z_new, _bristle_core(z_new, (z_new - z) * inv_h, sigma0, sigma1)


@njit(cache=True, inline="always")
def _expm1_neg(y):
    """expm1(−y) for y >= 0; below y = 1e-3 by its Taylor series to 7 terms (relative
    truncation error < y⁷/8! < 3e-26, far below the float resolution), faster than the
    libm call in the near-rest regime where the engines spend most substeps."""
    if y < 1e-3:
        return -y * (1.0 - y * (0.5 - y * (1.0 / 6.0 - y * (1.0 / 24.0 - y * (
            1.0 / 120.0 - y * (1.0 / 720.0 - y * (1.0 / 5040.0)))))))
    return math.expm1(-y)


# ---------------------------------------------------------------------------
# Numba kernels with the parameter record p = LuGre().params().
# ---------------------------------------------------------------------------
@njit(cache=True)
def lugre_g(v, p):
    """Eq. 7: g(v) = [Fc + (Fs − Fc)·exp(−(v/vs)²)]/σ0 [displacement, e.g. rad].

    Parameters
    ----------
    v : float
        Sliding velocity [velocity, e.g. rad/s].
    p : numpy.ndarray
        ``LuGre.params()`` (a :data:`LUGRE_PARAMETERS` record) [SI].

    Returns
    -------
    float
        Steady-state bristle deflection [displacement, e.g. rad].
    """
    q = p[0]
    return _g_core(v, q.sigma0, q.fc, q.fs, q.vs)


@njit(cache=True)
def lugre_gprime(v, p):
    """dg/dv of Eq. 7 [displacement·s/velocity], −2v/vs²·(Fs − Fc)·exp(−(v/vs)²)/σ0.

    Parameters
    ----------
    v : float
        Sliding velocity [velocity, e.g. rad/s].
    p : numpy.ndarray
        ``LuGre.params()`` [SI].

    Returns
    -------
    float
        Slope of the steady-state deflection [displacement per velocity].
    """
    q = p[0]
    return _gprime_core(v, q.sigma0, q.fc, q.fs, q.vs)


@njit(cache=True)
def lugre_zdot(v, z, p):
    """Eq. 6: ż = v − |v|·z/g(v) [velocity, e.g. rad/s].

    Parameters
    ----------
    v : float
        Sliding velocity [velocity, e.g. rad/s].
    z : float
        Bristle deflection [displacement, e.g. rad].
    p : numpy.ndarray
        ``LuGre.params()`` [SI].

    Returns
    -------
    float
        Bristle deflection rate [velocity, e.g. rad/s].
    """
    q = p[0]
    return _zdot_core(v, z, q.sigma0, q.fc, q.fs, q.vs)


@njit(cache=True)
def lugre_force(v, z, p):
    """Eq. 5 with ż from Eq. 6: F = σ0·z + σ1·ż + σ2·v [force, e.g. N·m].

    The friction opposes motion: J·ω̇ = τ − F.

    Parameters
    ----------
    v : float
        Sliding velocity [velocity, e.g. rad/s].
    z : float
        Bristle deflection [displacement, e.g. rad].
    p : numpy.ndarray
        ``LuGre.params()`` [SI].

    Returns
    -------
    float
        Friction force or torque [force, e.g. N·m].
    """
    q = p[0]
    return _force_core(v, z, q.sigma0, q.sigma1, q.sigma2, q.fc, q.fs, q.vs)


@njit(cache=True)
def lugre_step(z, v, h, p):
    """Bristle deflection after ``h`` at constant ``v``, exact solution of Eq. 6.

    Stable and exact for any ``h >= 0``; ``v = 0`` leaves ``z`` unchanged.

    Parameters
    ----------
    z : float
        Bristle deflection at the start of the step [displacement, e.g. rad].
    v : float
        Sliding velocity held over the step [velocity, e.g. rad/s].
    h : float
        Step length [s].
    p : numpy.ndarray
        ``LuGre.params()`` [SI].

    Returns
    -------
    float
        Bristle deflection at the end of the step [displacement, e.g. rad].
    """
    q = p[0]
    return _step_core(z, v, h, q.sigma0, q.fc, q.fs, q.vs)


@njit(cache=True)
def lugre_relaxation(v, h, p):
    """``(z_ss, expm1(−|v|·h/g(v)))`` of the exact bristle step at constant ``v`` ≠ 0.

    :func:`lugre_step` is ``z − (z_ss − z)·expm1(...)``; these two numbers serve any
    number of steps with the same ``v`` and ``h``.

    Parameters
    ----------
    v : float
        Sliding velocity, ≠ 0 [velocity, e.g. rad/s].
    h : float
        Step length [s].
    p : numpy.ndarray
        ``LuGre.params()`` [SI].

    Returns
    -------
    tuple of float
        z_ss [displacement] and expm1(−|v|·h/g(v)) [-].
    """
    q = p[0]
    return _relax_fast(v, h, q.sigma0, q.inv_sigma0, q.fc, q.dfs, q.inv_vs)


@njit(cache=True)
def lugre_steady_state_force(v, p):
    """Stribeck curve sign(v)·(Fc + (Fs − Fc)·exp(−(v/vs)²)) + σ2·v [force, e.g. N·m].

    Parameters
    ----------
    v : float
        Sliding velocity [velocity, e.g. rad/s].
    p : numpy.ndarray
        ``LuGre.params()`` [SI].

    Returns
    -------
    float
        Steady-state friction [force, e.g. N·m].
    """
    q = p[0]
    return _steady_core(v, q.sigma0, q.sigma2, q.fc, q.fs, q.vs)


# -- the three kernels of the FrictionModel protocol ------------------------------
@njit(cache=True, inline="always")
def lugre_advance(s, p, theta, omega, dp, h, inv_h):
    """Advance the bristle state ``s = [z]`` IN PLACE over a step at constant ``omega``.

    The protocol kernel :attr:`FrictionModel.advance` for LuGre: ``z`` takes the exact
    step of Eq. 6 (:func:`lugre_step`), and the returned torque is the step's mean
    friction without its viscous part, σ0·z⁺ + σ1·(z⁺ − z)/h; the engines add σ2·ω
    (:func:`lugre_viscous`) implicitly. ``theta`` and ``dp`` are not used by LuGre.

    Parameters
    ----------
    s : numpy.ndarray
        State float64[1] = [z] [rad], overwritten.
    p : numpy.ndarray
        ``LuGre.params()`` [SI].
    theta : float
        Disk angle [rad] (unused).
    omega : float
        Velocity held over the step [rad/s].
    dp : float
        Pressure drop across the valve [Pa] (unused).
    h, inv_h : float
        Step length [s] and its inverse [1/s].

    Returns
    -------
    float
        Mean friction torque over the step minus σ2·ω [N·m].
    """
    q = p[0]
    s[0], force = _advance_core(s[0], omega, h, inv_h, q.sigma0, q.inv_sigma0, q.sigma1,
                                q.fc, q.dfs, q.inv_vs)
    return force


@njit(cache=True, inline="always")
def lugre_viscous(p):
    """The part of the LuGre friction linear in velocity, σ2 [N·m·s/rad] (protocol kernel)."""
    return p[0].sigma2


@njit(cache=True, inline="always")
def lugre_rates(s, p, theta, omega, dp, ds):
    """Continuous time: ds/dt = [ż] (Eq. 6) into ``ds``; returns F of Eq. 5 [N·m].

    Parameters
    ----------
    s : numpy.ndarray
        State [z] [rad].
    p : numpy.ndarray
        ``LuGre.params()`` [SI].
    theta, omega, dp : float
        Angle [rad] (unused), velocity [rad/s], pressure drop [Pa] (unused).
    ds : numpy.ndarray
        float64[1], overwritten with [ż] [rad/s].

    Returns
    -------
    float
        Friction torque F = σ0·z + σ1·ż + σ2·ω [N·m].
    """
    q = p[0]
    zdot = _zdot_core(omega, s[0], q.sigma0, q.fc, q.fs, q.vs)
    ds[0] = zdot
    return _eq5_core(s[0], zdot, omega, q.sigma0, q.sigma1, q.sigma2)


# ---------------------------------------------------------------------------
# Element-wise (numpy ufunc) forms of the same cores, for the dataclass methods.
# ---------------------------------------------------------------------------
_F8 = "float64"


@vectorize([f"{_F8}({', '.join([_F8] * 5)})"], cache=True)
def _g_ufunc(v, sigma0, fc, fs, vs):
    return _g_core(v, sigma0, fc, fs, vs)


@vectorize([f"{_F8}({', '.join([_F8] * 6)})"], cache=True)
def _zdot_ufunc(v, z, sigma0, fc, fs, vs):
    return _zdot_core(v, z, sigma0, fc, fs, vs)


@vectorize([f"{_F8}({', '.join([_F8] * 8)})"], cache=True)
def _force_ufunc(v, z, sigma0, sigma1, sigma2, fc, fs, vs):
    return _force_core(v, z, sigma0, sigma1, sigma2, fc, fs, vs)


@vectorize([f"{_F8}({', '.join([_F8] * 6)})"], cache=True)
def _steady_ufunc(v, sigma0, sigma2, fc, fs, vs):
    return _steady_core(v, sigma0, sigma2, fc, fs, vs)


@vectorize([f"{_F8}({', '.join([_F8] * 7)})"], cache=True)
def _step_ufunc(z, v, h, sigma0, fc, fs, vs):
    return _step_core(z, v, h, sigma0, fc, fs, vs)


def _out(value):
    """A 0-d result as a Python float, arrays unchanged."""
    arr = np.asarray(value, dtype=float)
    return float(arr) if arr.ndim == 0 else arr


def _arg(value, name):
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be a real number or an array of real numbers") from exc


class FrictionModel:
    """Friction torque of the valve shaft: the base class of the models the engines run.

    A model has a state vector (``state_names``, e.g. LuGre's bristle deflection ``z``),
    a parameter record (:meth:`params`, a :class:`~valvelib.core.blocks.Block` record) and
    three numba kernels, module-level ``@njit`` functions assigned as static methods, which
    the actuator's engine calls through :func:`valvelib.core.kernels.specialise`:

    ``advance(s, p, theta, omega, dp, h, inv_h) -> f``
        Advance the state ``s`` IN PLACE over a step ``h`` [s] (``inv_h`` = 1/h) with the
        velocity ``omega`` [rad/s] held, at disk angle ``theta`` [rad] and pressure drop
        ``dp`` [Pa] (the water's load on the bearings); return the step's mean friction
        torque WITHOUT its viscous part [N·m]. Must be stable for any h the engines use.
    ``viscous(p) -> c``
        The friction's part linear in velocity, c·ω [N·m·s/rad]; the engines treat it
        implicitly (trapezoidal), so stiff viscous friction stays stable.
    ``rates(s, p, theta, omega, dp, ds) -> F``
        Continuous time (python-control, Radau references): write ds/dt into ``ds`` and
        return the friction torque F [N·m], viscous part included.

    The friction opposes motion: it enters J·ω̇ = τ − F. Python methods give what linear
    analysis, tuning and the rigs need: :meth:`breakaway_torque`, :meth:`steady_state_force`
    (the Stribeck curve), :meth:`rest_state`, :meth:`sliding_state` and
    :meth:`velocity_admittance` (the small-signal δF/δω). ``theta`` and ``dp`` default to
    None and 0: a model that depends on them uses a documented default angle.

    Examples
    --------
    >>> DN100_LUGRE.state_names, DN100_LUGRE.n_states
    (('z',), 1)
    >>> DN100_LUGRE.breakaway_torque()
    42.0
    """

    #: Names of the state variables, in the order of the state vector.
    state_names: tuple = ()
    #: Their units.
    state_units: tuple = ()
    #: Parameters that a robustness study may vary (names of :meth:`perturbed` keywords).
    uncertain: tuple = ()
    advance = None
    viscous = None
    rates = None

    @property
    def n_states(self) -> int:
        """Length of the state vector."""
        return len(self.state_names)

    def params(self) -> np.ndarray:  # pragma: no cover - abstract
        """The kernels' parameter record (one-record structured array) [SI]."""
        raise NotImplementedError

    def initial_state(self) -> np.ndarray:
        """State at rest with no load, float64[n_states] (zeros)."""
        return np.zeros(self.n_states)

    def breakaway_torque(self, theta=None, dp=0.0) -> float:  # pragma: no cover
        """Torque that starts sliding from rest [N·m] (the Stribeck curve at v → 0⁺)."""
        raise NotImplementedError

    def steady_state_force(self, v, theta=None, dp=0.0):  # pragma: no cover
        """Friction in steady sliding at velocity ``v`` [rad/s] (the Stribeck curve) [N·m]."""
        raise NotImplementedError

    def rest_state(self, torque, theta=None, dp=0.0) -> np.ndarray:  # pragma: no cover
        """State in which the friction at rest carries ``torque`` [N·m]."""
        raise NotImplementedError

    def sliding_state(self, v, theta=None, dp=0.0) -> np.ndarray:  # pragma: no cover
        """State of steady sliding at velocity ``v`` ≠ 0 [rad/s]."""
        raise NotImplementedError

    def velocity_admittance(self, v0=0.0, theta=None, dp=0.0):  # pragma: no cover
        """Small-signal δF/δω(s) about rest (``v0 = 0``) or steady sliding at ``v0``.

        Returns
        -------
        control.TransferFunction
            [N·m·s/rad]: the friction's linear response to a velocity perturbation.
        """
        raise NotImplementedError

    def perturbed(self, **factors) -> "FrictionModel":  # pragma: no cover
        """A copy with each named parameter of :attr:`uncertain` multiplied by its factor."""
        raise NotImplementedError

    def force(self, v, state, theta=0.0, dp=0.0) -> float:
        """Friction torque [N·m] at velocity ``v`` [rad/s] and ``state`` (the rates kernel)."""
        s = np.ascontiguousarray(state, dtype=np.float64).reshape(self.n_states)
        ds = np.empty(self.n_states)
        return float(type(self).rates(s, self.params(), float(theta), float(v), float(dp), ds))

    def as_dict(self) -> dict:  # pragma: no cover - abstract
        """JSON-able parameters, with ``"model"`` naming the class."""
        raise NotImplementedError


@dataclass(frozen=True)
class LuGre(FrictionModel):
    """LuGre friction model of the paper's Eqs. 5-7 (Canudas de Wit et al., 1995).

    Parameters
    ----------
    sigma0 : float
        Bristle stiffness σ0 [N·m/rad for the valve shaft; N/m for a linear slider].
    sigma1 : float
        Bristle damping σ1 [N·m·s/rad; N·s/m].
    sigma2 : float
        Viscous friction coefficient σ2 [N·m·s/rad; N·s/m].
    fc : float
        Coulomb friction Fc [N·m; N].
    fs : float
        Static (break-away) friction Fs >= Fc [N·m; N].
    vs : float
        Stribeck velocity vs [rad/s; m/s].

    Raises
    ------
    ValueError
        If a parameter is not positive and finite, or ``fs < fc``; the message
        names the parameter.

    Examples
    --------
    >>> from valvelib.models.friction import CANUDAS_1995
    >>> round(CANUDAS_1995.steady_state_force(0.0), 6)
    0.0
    >>> round(CANUDAS_1995.g(0.0), 8)   # Fs/σ0 [m]
    1.5e-05
    >>> CANUDAS_1995.step(0.0, 1.0, 10.0) == CANUDAS_1995.g(1.0)
    True
    """

    sigma0: float
    sigma1: float
    sigma2: float
    fc: float
    fs: float
    vs: float

    state_names = ("z",)
    state_units = ("rad",)
    uncertain = ("sigma0", "sigma1", "sigma2", "fc", "fs_excess", "vs")
    advance = staticmethod(lugre_advance)
    viscous = staticmethod(lugre_viscous)
    rates = staticmethod(lugre_rates)

    def __post_init__(self):
        for name in _FIELDS:
            value = getattr(self, name)
            if np.ndim(value) != 0:
                raise TypeError(f"{name} must be a real scalar {_UNITS[name]}")
            value = float(check_positive(value, name, _UNITS[name]))
            object.__setattr__(self, name, value)
        if self.fs < self.fc:
            raise ValueError(
                f"fs must be >= fc (static friction at least Coulomb friction; "
                f"got fs={self.fs:g}, fc={self.fc:g})"
            )

    # -- parameter record for the numba kernels ---------------------------------
    def params(self) -> np.ndarray:
        """The kernels' parameter record (:data:`LUGRE_PARAMETERS`) [SI]."""
        return LUGRE_PARAMETERS.pack(
            **{n: getattr(self, n) for n in _FIELDS}, inv_sigma0=1.0 / self.sigma0,
            dfs=self.fs - self.fc, inv_vs=1.0 / self.vs)

    def as_dict(self) -> dict:
        """Parameters as a JSON-able dict keyed sigma0, sigma1, sigma2, fc, fs, vs [SI]."""
        return asdict(self)

    # -- the FrictionModel protocol ----------------------------------------------
    def breakaway_torque(self, theta=None, dp=0.0) -> float:
        """Fs, the torque that starts sliding from rest [N·m]."""
        return self.fs

    def rest_state(self, torque, theta=None, dp=0.0) -> np.ndarray:
        """[z] with σ0·z = ``torque`` [N·m]: the bristles carry it at rest.

        Raises
        ------
        ValueError
            If |torque| >= Fs (the disk would slide).
        """
        torque = float(check_finite(torque, "torque"))
        if abs(torque) >= self.fs:
            raise ValueError(f"torque must be within (-{self.fs:g}, {self.fs:g}) N·m "
                             "(below break-away, the presliding range)")
        return np.array([torque / self.sigma0])

    def sliding_state(self, v, theta=None, dp=0.0) -> np.ndarray:
        """[z] of steady sliding at ``v`` ≠ 0: z = sign(v)·g(v) (ż = 0) [rad]."""
        v = float(check_finite(v, "v"))
        if v == 0.0:
            raise ValueError("v must be != 0 rad/s (use rest_state at rest)")
        return np.array([math.copysign(self.g(v), v)])

    def gprime(self, v) -> float:
        """dg/dv of Eq. 7 at ``v`` [rad·s/rad] (negative for v > 0: the Stribeck drop)."""
        return float(_gprime_core(float(v), self.sigma0, self.fc, self.fs, self.vs))

    def stribeck_slope(self, v0) -> float:
        """dF_ss/dv of the Stribeck curve at ``v0`` ≠ 0, σ0·sign(v)·g'(v) + σ2 [N·m·s/rad]."""
        return math.copysign(1.0, v0) * self.sigma0 * self.gprime(v0) + self.sigma2

    def velocity_admittance(self, v0=0.0, theta=None, dp=0.0):
        """Small-signal δF/δω(s) [N·m·s/rad] of Eqs. 5-7.

        * at rest (``v0 = 0``), inside the presliding region: ż ≈ ω (the |ω|·z term has
          zero symmetric derivative), so δF/δω = σ0/s + σ1 + σ2;
        * in steady sliding at ``v0``: with a = |v0|/g(v0) and b = v0·g'(v0)/g(v0)
          (δż = −a·δz + b·δω), δF/δω = σ2 + σ1·b + (σ0 − σ1·a)·b/(s + a), whose DC gain
          is the Stribeck slope dF_ss/dv.
        """
        import control as ct

        s = ct.tf("s")
        v0 = float(check_finite(v0, "v0"))
        if v0 == 0.0:
            return self.sigma0 / s + self.sigma1 + self.sigma2
        g = self.g(v0)
        a = abs(v0) / g
        b = v0 * self.gprime(v0) / g
        return self.sigma2 + self.sigma1 * b + (self.sigma0 - self.sigma1 * a) * b / (s + a)

    def perturbed(self, sigma0=1.0, sigma1=1.0, sigma2=1.0, fc=1.0, fs_excess=1.0,
                  vs=1.0) -> "LuGre":
        """A copy with parameters multiplied by factors [-] (robustness studies).

        ``fs_excess`` scales Fs − Fc, so that Fs >= Fc for any factors >= 0.
        """
        fc_new = self.fc * fc
        return LuGre(self.sigma0 * sigma0, self.sigma1 * sigma1, self.sigma2 * sigma2,
                     fc_new, fc_new + (self.fs - self.fc) * fs_excess, self.vs * vs)

    # -- the model ----------------------------------------------------------------
    def g(self, v):
        """Eq. 7: steady-state bristle deflection g(v), including its 1/σ0.

        Parameters
        ----------
        v : float or array_like
            Sliding velocity [rad/s].

        Returns
        -------
        float or numpy.ndarray
            g(v) [rad].
        """
        return _out(_g_ufunc(_arg(v, "v"), self.sigma0, self.fc, self.fs, self.vs))

    def zdot(self, v, z):
        """Eq. 6: bristle deflection rate ż = v − |v|·z/g(v).

        Parameters
        ----------
        v : float or array_like
            Sliding velocity [rad/s].
        z : float or array_like
            Bristle deflection [rad].

        Returns
        -------
        float or numpy.ndarray
            ż [rad/s].
        """
        return _out(
            _zdot_ufunc(_arg(v, "v"), _arg(z, "z"), self.sigma0, self.fc, self.fs, self.vs)
        )

    def force(self, v, z):
        """Eq. 5 with ż from Eq. 6: friction F = σ0·z + σ1·ż + σ2·v (opposes motion).

        Parameters
        ----------
        v : float or array_like
            Sliding velocity [rad/s].
        z : float or array_like
            Bristle deflection [rad].

        Returns
        -------
        float or numpy.ndarray
            Friction torque [N·m]; it enters J·ω̇ = τ − F.
        """
        return _out(
            _force_ufunc(
                _arg(v, "v"), _arg(z, "z"), *(getattr(self, n) for n in _FIELDS)
            )
        )

    def steady_state_force(self, v, theta=None, dp=0.0):
        """Stribeck curve sign(v)·(Fc + (Fs − Fc)·exp(−(v/vs)²)) + σ2·v.

        Parameters
        ----------
        v : float or array_like
            Sliding velocity [rad/s].

        Returns
        -------
        float or numpy.ndarray
            Steady-state friction torque [N·m] (0 at v = 0).
        """
        return _out(
            _steady_ufunc(_arg(v, "v"), self.sigma0, self.sigma2, self.fc, self.fs, self.vs)
        )

    def step(self, z, v, h):
        """Bristle deflection after ``h`` seconds at constant ``v`` (exact solution of Eq. 6).

        For fixed v, Eq. 6 is linear in z, so z relaxes exponentially to
        sign(v)·g(v) with rate |v|/g(v). Exact and stable at any ``h``, where
        forward Euler needs h well below g(v)/|v|; ``v = 0`` leaves z unchanged.

        Parameters
        ----------
        z : float or array_like
            Bristle deflection at the start [rad].
        v : float or array_like
            Velocity held during the step [rad/s].
        h : float or array_like
            Step length, >= 0 [s].

        Returns
        -------
        float or numpy.ndarray
            Bristle deflection after the step [rad].

        Raises
        ------
        ValueError
            If ``h`` is negative or not finite.
        """
        h = _arg(h, "h")
        if not np.all(np.isfinite(h)) or np.any(h < 0):
            raise ValueError("h must be finite and >= 0 s (valid range [0, inf))")
        return _out(
            _step_ufunc(_arg(z, "z"), _arg(v, "v"), h, self.sigma0, self.fc, self.fs, self.vs)
        )


#: The parameter set of Canudas de Wit, Olsson, Åström & Lischinsky (1995),
#: "A new model for control of systems with friction", IEEE TAC 40(3), in
#: N, m, m/s: σ0 = 1e5 N/m, σ1 = √1e5 N·s/m, σ2 = 0.4 N·s/m, Fc = 1 N,
#: Fs = 1.5 N, vs = 0.001 m/s.
CANUDAS_1995 = LuGre(
    sigma0=1e5, sigma1=math.sqrt(1e5), sigma2=0.4, fc=1.0, fs=1.5, vs=0.001
)

# ---------------------------------------------------------------------------
# The friction of a real valve shaft: LuGre bristles with levels that depend on the
# disk angle (seat), the direction of motion and the water's load on the bearings.
# ---------------------------------------------------------------------------
#: Parameter record of :class:`ValveShaftFriction` (``ValveShaftFriction().params()``).
VALVE_SHAFT_PARAMETERS = Block("ValveShaftFriction parameters", [
    Field("sigma0", "N·m/rad", "bristle stiffness σ0"),
    Field("sigma1", "N·m·s/rad", "bristle damping σ1"),
    Field("sigma2", "N·m·s/rad", "viscous friction σ2"),
    Field("fc", "N·m", "Coulomb friction at mid travel, no load, mean of both directions"),
    Field("fs", "N·m", "static friction there"),
    Field("vs", "rad/s", "Stribeck velocity vs"),
    Field("asymmetry", "1", "opening levels ×(1 + a), closing levels ×(1 − a)"),
    Field("seat_torque", "N·m", "extra Coulomb torque of the seat with the disk closed"),
    Field("seat_angle", "rad", "angle over which the seat torque decays by e"),
    Field("seat_static_ratio", "1", "extra static / extra Coulomb torque of the seat"),
    Field("bearing_coefficient", "N·m/Pa", "bearing friction per pascal of valve Δp"),
    Field("inv_sigma0", "rad/(N·m)", "1/σ0"),
    Field("inv_vs", "s/rad", "1/vs"),
])


@njit(cache=True, inline="always")
def _shaft_levels(q, theta, direction, dp):
    """(Fc, Fs) of the valve shaft at angle θ, for motion in ``direction`` (±1, 0), at Δp."""
    scale = 1.0 + q.asymmetry * direction
    seat = q.seat_torque * math.exp(-max(theta, 0.0) / q.seat_angle)
    bearing = q.bearing_coefficient * abs(dp)
    fc = q.fc * scale + seat + bearing
    fs = q.fs * scale + q.seat_static_ratio * seat + bearing
    return fc, fs


@njit(cache=True, inline="always")
def valve_shaft_advance(s, p, theta, omega, dp, h, inv_h):
    """:attr:`FrictionModel.advance` of :class:`ValveShaftFriction` (exact step of Eq. 6
    with the levels of the angle, the direction and the load)."""
    q = p[0]
    # the levels matter only in motion (at rest z holds): no exp on the resting substeps
    fc, fs = (_shaft_levels(q, theta, 1.0 if omega > 0.0 else -1.0, dp) if omega != 0.0
              else (q.fc, q.fs))
    s[0], force = _advance_core(s[0], omega, h, inv_h, q.sigma0, q.inv_sigma0, q.sigma1,
                                fc, fs - fc, q.inv_vs)
    return force


@njit(cache=True, inline="always")
def valve_shaft_viscous(p):
    """σ2 [N·m·s/rad] (:attr:`FrictionModel.viscous`)."""
    return p[0].sigma2


@njit(cache=True, inline="always")
def valve_shaft_rates(s, p, theta, omega, dp, ds):
    """:attr:`FrictionModel.rates` of :class:`ValveShaftFriction`: ż into ``ds``, F returned."""
    q = p[0]
    direction = 1.0 if omega > 0.0 else (-1.0 if omega < 0.0 else 0.0)
    fc, fs = _shaft_levels(q, theta, direction, dp)
    zdot = _zdot_core(omega, s[0], q.sigma0, fc, fs, q.vs)
    ds[0] = zdot
    return _eq5_core(s[0], zdot, omega, q.sigma0, q.sigma1, q.sigma2)


_SHAFT_FIELDS = ("sigma0", "sigma1", "sigma2", "fc", "fs", "vs", "asymmetry", "seat_torque",
                 "seat_angle", "seat_static_ratio", "bearing_coefficient")
#: Angle at which the shaft levels are quoted when no angle is given (mid travel) [rad].
MID_TRAVEL = math.pi / 4


@dataclass(frozen=True)
class ValveShaftFriction(FrictionModel):
    """Friction of a butterfly valve's shaft: LuGre bristles (Eqs. 5-7) whose Coulomb and
    static levels depend on the disk angle, the direction of motion and the water's load.

    .. math::

        F_c(\\theta, \\pm, \\Delta p) = F_c (1 \\pm a) + T_{seat} e^{-\\theta/\\theta_{seat}}
                                    + k_b |\\Delta p|, \\qquad
        F_s(\\theta, \\pm, \\Delta p) = F_s (1 \\pm a) + r_s T_{seat} e^{-\\theta/\\theta_{seat}}
                                    + k_b |\\Delta p|

    with the bristle state z of Eq. 6 relaxing to g(v) = [F_c + (F_s − F_c)·e^{−(v/vs)²}]/σ0
    of these levels, and F = σ0·z + σ1·ż + σ2·v (Eq. 5). Three things a real valve has that
    LuGre with constant parameters lacks:

    * **seat interference**: a resilient seat grips the disk edge near closed; the extra
      running torque T_seat decays over θ_seat from closed, and breaking the disk out of
      its seat takes r_s times more;
    * **direction asymmetry**: packing, seat and disk offset make opening and closing
      torques differ by ±a;
    * **bearing load**: the pressure drop pushes the disk against its bearings with
      |Δp|·π·d²/4; bearing friction k_b·|Δp| grows with it (k_b = μ_b·r_b·π·d²/4).

    Parameters
    ----------
    sigma0, sigma1, sigma2 : float
        LuGre σ0 [N·m/rad], σ1, σ2 [N·m·s/rad], > 0.
    fc, fs : float
        Coulomb and static torque at mid travel with no load, mean of both directions
        [N·m], 0 < fc <= fs.
    vs : float
        Stribeck velocity [rad/s], > 0.
    asymmetry : float
        a, relative difference of the opening and closing levels [-], in [0, 0.5).
    seat_torque : float
        T_seat, extra Coulomb torque with the disk on its seat [N·m], >= 0.
    seat_angle : float
        θ_seat [rad], > 0.
    seat_static_ratio : float
        r_s >= 1: the seat's extra break-out torque over its extra running torque [-].
    bearing_coefficient : float
        k_b [N·m/Pa], >= 0.

    Examples
    --------
    >>> f = ValveShaftFriction(3e4, 70.0, 6.0, 30.0, 42.0, 0.02, asymmetry=0.05,
    ...                        seat_torque=20.0, seat_angle=0.1, seat_static_ratio=1.5)
    >>> round(f.breakaway_torque(theta=math.pi / 4), 1)   # opening, mid travel, no load
    44.1
    >>> f.breakaway_torque(theta=0.0) > 70.0               # out of the seat
    True
    """

    sigma0: float
    sigma1: float
    sigma2: float
    fc: float
    fs: float
    vs: float
    asymmetry: float = 0.0
    seat_torque: float = 0.0
    seat_angle: float = 0.1
    seat_static_ratio: float = 1.0
    bearing_coefficient: float = 0.0

    state_names = ("z",)
    state_units = ("rad",)
    uncertain = ("sigma0", "sigma1", "sigma2", "fc", "fs_excess", "vs", "seat_torque",
                 "bearing_coefficient")
    advance = staticmethod(valve_shaft_advance)
    viscous = staticmethod(valve_shaft_viscous)
    rates = staticmethod(valve_shaft_rates)

    def __post_init__(self):
        base = LuGre(self.sigma0, self.sigma1, self.sigma2, self.fc, self.fs, self.vs)
        for name in _FIELDS:
            object.__setattr__(self, name, getattr(base, name))
        for name, lo, hi, unit in (("asymmetry", 0.0, 0.4999, "[-]"),
                                   ("seat_torque", 0.0, math.inf, "[N·m]"),
                                   ("bearing_coefficient", 0.0, math.inf, "[N·m/Pa]")):
            value = float(check_finite(getattr(self, name), name))
            if not lo <= value <= hi:
                raise ValueError(f"{name} must be within [{lo:g}, {hi:g}] {unit}")
            object.__setattr__(self, name, value)
        object.__setattr__(self, "seat_angle",
                           float(check_positive(self.seat_angle, "seat_angle", "[rad]")))
        ratio = float(check_finite(self.seat_static_ratio, "seat_static_ratio"))
        if ratio < 1.0:
            raise ValueError("seat_static_ratio must be >= 1 (break-out at least running)")
        object.__setattr__(self, "seat_static_ratio", ratio)

    def params(self) -> np.ndarray:
        """The kernels' parameter record (:data:`VALVE_SHAFT_PARAMETERS`) [SI]."""
        return VALVE_SHAFT_PARAMETERS.pack(
            **{n: getattr(self, n) for n in _SHAFT_FIELDS}, inv_sigma0=1.0 / self.sigma0,
            inv_vs=1.0 / self.vs)

    def as_dict(self) -> dict:
        """JSON-able parameters with ``"model": "ValveShaftFriction"`` [SI]."""
        return {"model": "ValveShaftFriction", **asdict(self)}

    def lugre_at(self, theta=None, dp=0.0, direction=1.0) -> LuGre:
        """The LuGre model with this shaft's levels at angle ``theta`` [rad] (default mid
        travel), pressure drop ``dp`` [Pa] and direction of motion (+1 opening, −1 closing)."""
        theta = MID_TRAVEL if theta is None else float(check_finite(theta, "theta"))
        q = self.params()[0]
        fc, fs = _shaft_levels(q, theta, float(np.sign(direction)), float(dp))
        return LuGre(self.sigma0, self.sigma1, self.sigma2, fc, fs, self.vs)

    def force(self, v, state, theta=None, dp=0.0) -> float:
        """Friction torque [N·m] at velocity ``v`` [rad/s], ``state``, angle ``theta`` [rad]
        (default mid travel, as the other methods) and pressure drop ``dp`` [Pa]."""
        theta = MID_TRAVEL if theta is None else theta
        return super().force(v, state, theta, dp)

    def breakaway_torque(self, theta=None, dp=0.0) -> float:
        """Torque that starts the disk moving from rest, the larger of the two directions [N·m]."""
        return max(self.lugre_at(theta, dp, +1).fs, self.lugre_at(theta, dp, -1).fs)

    def steady_state_force(self, v, theta=None, dp=0.0):
        """Stribeck curve at angle ``theta`` and load ``dp``, each direction its levels [N·m]."""
        v = np.asarray(v, dtype=float)
        up = self.lugre_at(theta, dp, +1).steady_state_force(v)
        down = self.lugre_at(theta, dp, -1).steady_state_force(v)
        return _out(np.where(v >= 0, up, down))

    def rest_state(self, torque, theta=None, dp=0.0) -> np.ndarray:
        """[z] with σ0·z = ``torque`` [N·m] (below the break-away torque of its direction)."""
        torque = float(check_finite(torque, "torque"))
        limit = self.lugre_at(theta, dp, 1.0 if torque >= 0 else -1.0).fs
        if abs(torque) >= limit:
            raise ValueError(f"torque must be within (-{limit:g}, {limit:g}) N·m here "
                             "(below break-away, the presliding range)")
        return np.array([torque / self.sigma0])

    def sliding_state(self, v, theta=None, dp=0.0) -> np.ndarray:
        """[z] of steady sliding at ``v`` ≠ 0 [rad]."""
        return self.lugre_at(theta, dp, np.sign(v)).sliding_state(v)

    def velocity_admittance(self, v0=0.0, theta=None, dp=0.0):
        """Small-signal δF/δω(s) [N·m·s/rad]: that of the local LuGre (see :class:`LuGre`)."""
        return self.lugre_at(theta, dp, np.sign(v0) if v0 else 1.0).velocity_admittance(v0)

    def perturbed(self, sigma0=1.0, sigma1=1.0, sigma2=1.0, fc=1.0, fs_excess=1.0, vs=1.0,
                  seat_torque=1.0, bearing_coefficient=1.0) -> "ValveShaftFriction":
        """A copy with parameters multiplied by factors [-] (``fs_excess`` scales Fs − Fc)."""
        fc_new = self.fc * fc
        return ValveShaftFriction(
            self.sigma0 * sigma0, self.sigma1 * sigma1, self.sigma2 * sigma2, fc_new,
            fc_new + (self.fs - self.fc) * fs_excess, self.vs * vs, self.asymmetry,
            self.seat_torque * seat_torque, self.seat_angle, self.seat_static_ratio,
            self.bearing_coefficient * bearing_coefficient)


#: LuGre parameters of the DN100 (100 mm) valve shaft at mid travel with no load (seat +
#: bearings + packing), rotary units: σ0 [N·m/rad], σ1, σ2 [N·m·s/rad], Fc, Fs [N·m],
#: vs [rad/s]; the base of :data:`VALVE_DN100_FRICTION`.
#:
#: Where the numbers come from (the paper gives no values):
#:
#: * Fs = 42 N·m, Fc = 30 N·m: manufacturers' published seating / break-away
#:   torque tables for DN100 (4 in) resilient-seated butterfly valves list
#:   roughly 30-60 N·m; the break-away (static) torque is taken in the lower
#:   half of that range (a low differential pressure test), and the running
#:   (Coulomb) torque as about 70 % of it. The ratio is an assumption: elastomer
#:   seats and packings show a break-away torque clearly above the running one.
#: * vs = 0.02 rad/s (about 1.1 °/s): Stribeck velocities reported for
#:   lubricated contacts in the friction literature are 0.1-10 mm/s of sliding
#:   speed; at the disk edge (r = 50 mm) 0.02 rad/s is 1 mm/s.
#: * σ2 = 6 N·m·s/rad: a 90° stroke in ~1.5 s (≈ 1 rad/s) adds ~6 N·m of
#:   viscous (grease, packing) torque, 20 % of the running torque.
#: * σ0 = 3.0e4 N·m/rad: presliding deflection Fs/σ0 = 1.4 mrad (0.08°) of
#:   seat-and-shaft compliance before gross sliding.
#: * σ1 = 70 N·m·s/rad: with σ0 the bristle mode of the drive train is about critically
#:   damped (Canudas de Wit et al. recommend σ1 near critical damping).
DN100_LUGRE = LuGre(sigma0=3.0e4, sigma1=70.0, sigma2=6.0, fc=30.0, fs=42.0, vs=0.02)

#: The TRUE friction of the virtual DN100 valve's shaft (what its rigs and plant use):
#: :data:`DN100_LUGRE` with
#:
#: * ``asymmetry = 0.06``: opening torques 6 % above, closing 6 % below the mean (packing
#:   and seat of a concentric disk; vendor torque tables differ by direction by ~5-15 %);
#: * ``seat_torque = 22`` N·m over ``seat_angle = 0.09`` rad (5°), ``seat_static_ratio =
#:   1.5``: break-out from closed 42 + 33 = 75 N·m, the seating / unseating torques of
#:   4 in resilient-seated valves (33-46 N·m at 50-250 psi in vendor tables, plus the
#:   packing and bearings) and a seat that lets go within the first ~10° of travel;
#: * ``bearing_coefficient = 1.2e-5`` N·m/Pa: μ_b = 0.15 (bronze/PTFE bushing) on a
#:   shaft of 20 mm (r_b = 10 mm) carrying |Δp|·π·(0.1 m)²/4: +2.1 N·m at 176 kPa.
#:
#: The identification of the paper fits plain LuGre to a torque-rig run at mid travel
#: with no flow, so it sees the mean of the two directions and none of the seat or the
#: bearing load: the model error the report shows.
VALVE_DN100_FRICTION = ValveShaftFriction(
    sigma0=DN100_LUGRE.sigma0, sigma1=DN100_LUGRE.sigma1, sigma2=DN100_LUGRE.sigma2,
    fc=DN100_LUGRE.fc, fs=DN100_LUGRE.fs, vs=DN100_LUGRE.vs, asymmetry=0.06,
    seat_torque=22.0, seat_angle=0.09, seat_static_ratio=1.5, bearing_coefficient=1.2e-5)
