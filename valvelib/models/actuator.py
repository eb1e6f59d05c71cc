"""The valve actuator: disk, shaft, gearbox and motor drive lumped at the valve shaft.

Equations of motion (one place: ``actuator_rhs`` of :mod:`valvelib.models._actuator_kernels`), state
``x = [theta, omega, z, tau_drive]``:

.. math::

    \\dot\\theta = \\omega

    J\\,\\dot\\omega = \\tau_d - B\\,\\omega - F_{LuGre}(\\omega, z)
                       - T_h(\\theta, \\Delta p) - T_{stop}(\\theta, \\omega)

    \\dot z = \\omega - \\frac{|\\omega|}{g(\\omega)} z          \\quad (6)

    T_d\\,\\dot\\tau_d = \\mathrm{sat}(\\tau_{cmd}) - \\tau_d

with the shaft friction ``F`` of any :class:`~valvelib.models.friction.FrictionModel`
(by default the LuGre friction ``F = σ0·z + σ1·ż + σ2·ω`` of the paper's Eqs. 5-7, whose
state is the bristle deflection z), the hydrodynamic torque of the water on the disk
``T_h = C_t(θ)·d³·|Δp|`` (positive = towards closed), one-sided spring-damper
end stops at ``theta_min`` (closed, disk on its seat) and ``theta_max`` (fully
open), and a first-order lag of the motor drive's current (torque) loop with
the command saturated at ``±torque_limit``.

The kernels take ``plant = ValveActuator().plant()``: the actuator's parameter record
(:data:`ACTUATOR_PARAMETERS`), the friction model's record and the C_t table. The
equations of motion with the friction model's kernels are compiled per friction model
(:meth:`ValveActuator.kernels`, from the template :mod:`valvelib.models._actuator_kernels`):
the sampled-data engines advance the state with its ``actuator_advance`` (allocation-free,
stable at 0.1 ms substeps), and python-control sees the same equations through
:meth:`ValveActuator.nlsys`.

Linear models in both regimes of the friction (presliding at rest, steady sliding) are
:meth:`ValveActuator.presliding_tf` / :meth:`ValveActuator.sliding_tf`, built from the
friction model's small-signal response (``velocity_admittance``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from numba import njit

from ..core.blocks import Block, fields
from ..core.kernels import specialise
from ..core.tables import cubic_table, table_value
from ..core.validate import check_finite, check_nonnegative, check_positive
from .friction import VALVE_DN100_FRICTION, FrictionModel
from .travel import THETA_FULL_OPEN

__all__ = [
    "ValveActuator",
    "ACTUATOR_PARAMETERS",
    "BRAY_SYMMETRIC_DISK_CT",
    "hydro_torque",
    "stop_torque",
    "drive_saturation",
]

#: Parameter record of the actuator kernels (``ValveActuator.plant()[0]``).
ACTUATOR_PARAMETERS = Block("ValveActuator parameters", fields("""
    inertia              kg·m²      J, everything that turns with the shaft, at the shaft
    damping              N·m·s/rad  B, viscous damping of motor and gearbox at the shaft
    torque_limit         N·m        saturation of the torque command
    theta_min            rad        lower end stop (closed)
    theta_max            rad        upper end stop (fully open)
    drive_time_constant  s          T_d of the drive's torque loop
    disk_diameter        m          d of the disk (hydrodynamic torque C_t·d³·|Δp|)
    stop_stiffness       N·m/rad    end-stop contact stiffness
    stop_damping         N·m·s/rad  end-stop contact damping
"""))

#: Dynamic-torque coefficient C_t = T/(d³·Δp) of a symmetric (centric) butterfly
#: disk against opening angle [deg from closed]: the values Bray International
#: publishes for its symmetrical-disc resilient-seated valves (Bray Series 30/31
#: owner manual, "Resilient Seated Butterfly Valves - Torques", Fig. 2; the
#: coefficient is dimensionless, T [lb·in] = C_dt·d³ [in³]·ΔP [psi]). The shape is
#: the classic one (Sarpkaya 1961; Kimura et al., ISA Trans. 1986): zero when
#: closed, rising slowly, a peak near 75-80° and back to zero at full open, always
#: in the closing direction for flow from either side.
BRAY_SYMMETRIC_DISK_CT = (
    (0.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0, 75.0, 80.0, 90.0),
    (0.0, 0.0126, 0.0140, 0.0251, 0.0505, 0.0809, 0.1394, 0.2384, 0.3419, 0.401, 0.0),
)

_DEG = math.pi / 180.0
#: DN100 shaft inertia: 80² × 1.6e-5 (motor + gearbox input) + 6e-4 (disk) + 2e-4 (shaft) [kg·m²].
_J_DN100 = 80.0**2 * 1.6e-5 + 6e-4 + 2e-4
#: End-stop contact natural frequency, 500 Hz [rad/s].
_W_STOP = 2.0 * math.pi * 500.0


# ---------------------------------------------------------------------------
# Kernels that do not depend on the friction model (the template
# valvelib.models._actuator_kernels holds the equations of motion).
# ---------------------------------------------------------------------------
@njit(cache=True, inline="always")
def hydro_torque(theta, dp, ap, ct_table):
    """Hydrodynamic torque of the water on the disk, T_h = C_t(θ)·d³·|Δp| [N·m].

    Positive values act towards closing (they enter the equation of motion as
    ``−T_h``). A symmetric disk is pushed closed by flow from either side, hence
    ``|Δp|``. C_t is the monotone cubic (PCHIP) through the table; outside its angle
    range C_t keeps its end value.

    Parameters
    ----------
    theta : float
        Disk opening angle from closed [rad].
    dp : float
        Pressure drop across the valve [Pa].
    ap : numpy.ndarray
        The actuator's :data:`ACTUATOR_PARAMETERS` record.
    ct_table : numpy.ndarray
        C_t table (3, n) [rad, 1, 1/rad] (``ValveActuator.plant()[2]``).

    Returns
    -------
    float
        Closing torque [N·m].
    """
    if dp == 0.0:  # no flow: skip the table look-up
        return 0.0
    d = ap[0].disk_diameter
    return table_value(ct_table, theta) * d * d * d * abs(dp)


@njit(cache=True, inline="always")
def stop_torque(theta, omega, ap):
    """Torque of the end stops on the disk (positive = towards closed) [N·m].

    Each stop is a one-sided Kelvin-Voigt contact: inside the travel it is
    zero; beyond a stop by a penetration δ it pushes back with
    ``k·δ + c·(penetration rate)``, clipped at zero so that it never pulls the
    disk into the stop (no sticking).

    Parameters
    ----------
    theta : float
        Disk angle [rad].
    omega : float
        Disk angular velocity [rad/s].
    ap : numpy.ndarray
        The actuator's :data:`ACTUATOR_PARAMETERS` record.

    Returns
    -------
    float
        Stop torque [N·m], entering the equation of motion as ``−T_stop``.
    """
    a = ap[0]
    k = a.stop_stiffness
    c = a.stop_damping
    pen = theta - a.theta_max
    if pen > 0.0:
        f = k * pen + c * omega
        return f if f > 0.0 else 0.0
    pen = a.theta_min - theta
    if pen > 0.0:
        f = k * pen - c * omega
        return -f if f > 0.0 else 0.0
    return 0.0


@njit(cache=True, inline="always")
def drive_saturation(tau_cmd, ap):
    """The drive's torque set point: ``tau_cmd`` clipped to ±torque_limit [N·m].

    A non-finite command (NaN, inf) is rejected by the drive: it sets zero torque.

    Parameters
    ----------
    tau_cmd : float
        Commanded torque [N·m].
    ap : numpy.ndarray
        The actuator's :data:`ACTUATOR_PARAMETERS` record.

    Returns
    -------
    float
        Saturated torque set point [N·m].
    """
    lim = ap[0].torque_limit
    if not (abs(tau_cmd) <= 1e300):  # NaN or inf
        return 0.0
    if tau_cmd > lim:
        return lim
    if tau_cmd < -lim:
        return -lim
    return tau_cmd


@lru_cache(maxsize=None)
def _kernels_for(friction_type):
    return specialise("valvelib.models._actuator_kernels",
                      friction_advance=friction_type.advance,
                      friction_viscous=friction_type.viscous,
                      friction_rates=friction_type.rates)


@lru_cache(maxsize=64)
def _plant_cached(actuator):
    ap = ACTUATOR_PARAMETERS.pack(
        inertia=actuator.inertia, damping=actuator.damping,
        torque_limit=actuator.torque_limit, theta_min=actuator.theta_min,
        theta_max=actuator.theta_max, drive_time_constant=actuator.drive_time_constant,
        disk_diameter=actuator.disk_diameter, stop_stiffness=actuator.stop_stiffness,
        stop_damping=actuator.stop_damping)
    ct_table = cubic_table(actuator.ct_angles, actuator.ct_values)
    fp = actuator.friction.params()
    for arr in (ap, fp, ct_table):
        arr.flags.writeable = False
    return ap, fp, ct_table


# ---------------------------------------------------------------------------
# The public face.
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class ValveActuator:
    """Disk, shaft, gearbox and motor of the 100 mm (DN100) butterfly valve, at the shaft.

    The defaults are the paper's DN100 valve with an electric positioner (the
    paper names neither motor nor gearbox; these are a consistent, documented
    choice):

    * ``inertia = 0.103`` kg·m²: a 200 W low-inertia AC servo motor (rotor plus
      coupling ≈ 1.4e-5 kg·m², catalogue value of that class) through an 80:1
      planetary gearbox (input inertia ≈ 0.2e-5 kg·m²) reflects
      80²·1.6e-5 = 0.1024 kg·m²; a steel disk of 100 mm diameter and ≈ 15 mm
      mean thickness (≈ 0.9 kg) turning about a diameter adds m·r²/4 ≈ 6e-4
      kg·m², shaft and coupling ≈ 2e-4 kg·m². The reflected motor dominates.
    * ``damping = 0.5`` N·m·s/rad: motor bearings and gearbox churning losses
      reflected to the shaft (the valve's own viscous friction is the LuGre σ2).
    * ``friction = VALVE_DN100_FRICTION``: seat, bearing and packing friction
      (LuGre, Eqs. 5-7; Fs = 42 N·m, Fc = 30 N·m). With this J the bristle mode
      √(σ0/J) ≈ 540 rad/s has damping ratio (B + σ1 + σ2)/(2√(σ0·J)) ≈ 0.69.
    * ``torque_limit = 120`` N·m: the drive's current limit; the motor's peak
      torque (≈ 1.9 N·m for a 200 W servo) × 80 × 0.9 gearbox efficiency is
      ≈ 137 N·m, so 120 N·m leaves a margin and is ≈ 2.9 × the break-away torque.
      Rated motor speed 3000 rpm / 80 gives ≈ 3.9 rad/s (90° in 0.4 s).
    * ``theta_min = 0``, ``theta_max = π/2`` rad: closed (disk on the seat) and
      fully open. Each end stop is a stiff one-sided spring-damper contact
      (:func:`stop_torque`): ``stop_stiffness = J·(2π·500 Hz)² ≈ 1.0e6`` N·m/rad
      (0.12 mrad penetration at the torque limit) and critically damped
      ``stop_damping = 2√(k·J) ≈ 642`` N·m·s/rad. The same contact is in the
      equations of motion (``kernels.actuator_rhs``) and, treated implicitly, in the
      engines' substep (``kernels.actuator_advance``), which is stable with it at
      0.1 ms substeps (ω_c·h ≈ 0.31).
    * ``drive_time_constant = 2e-3`` s: the drive's current (torque) loop and its
      command filter as a first-order lag (≈ 80 Hz bandwidth).
    * ``disk_diameter = 0.1`` m and ``ct_angles``/``ct_values``: the
      hydrodynamic torque T_h = C_t(θ)·d³·|Δp| (:func:`hydro_torque`), C_t the
      dynamic-torque coefficient of a symmetric disk (:data:`BRAY_SYMMETRIC_DISK_CT`),
      interpolated with a monotone cubic (PCHIP) so that T_h is C¹ in θ.

    Parameters
    ----------
    inertia : float
        J, everything that turns with the shaft, reflected to it [kg·m²]; > 0.
    damping : float
        B, viscous damping of drive and gearbox at the shaft [N·m·s/rad]; >= 0.
    friction : FrictionModel
        Shaft friction, any :class:`~valvelib.models.friction.FrictionModel` (default
        LuGre, Eqs. 5-7) [N·m, rad, rad/s].
    torque_limit : float
        Saturation of the torque command [N·m]; > 0.
    theta_min : float
        Lower end stop, valve closed [rad].
    theta_max : float
        Upper end stop, valve fully open [rad]; > theta_min.
    drive_time_constant : float
        T_d of the drive's torque loop [s]; > 0.
    disk_diameter : float
        d of the disk [m]; > 0.
    ct_angles : tuple of float
        Table nodes, opening angle from closed, strictly increasing [rad].
    ct_values : tuple of float
        Dynamic-torque coefficient C_t at those nodes [1].
    stop_stiffness : float
        End-stop contact stiffness [N·m/rad]; > 0.
    stop_damping : float
        End-stop contact damping [N·m·s/rad]; >= 0.

    Raises
    ------
    ValueError
        If a parameter is out of its range or not finite (the message names it).
    TypeError
        If ``friction`` is not a :class:`~valvelib.models.friction.FrictionModel`.

    Examples
    --------
    >>> import numpy as np
    >>> act = ValveActuator()
    >>> x = np.array([0.5, 0.0, 0.0, 0.0])   # theta, omega, z, tau_drive
    >>> _ = act.advance(x, 20.0, 0.0, 1e-4, n_sub=1000)   # 0.1 s, 20 N·m < break-away
    >>> bool(abs(x[0] - 0.5) < 2e-3)         # presliding only: the disk sticks
    True
    """

    inertia: float = _J_DN100
    damping: float = 0.5
    friction: FrictionModel = VALVE_DN100_FRICTION
    torque_limit: float = 120.0
    theta_min: float = 0.0
    theta_max: float = THETA_FULL_OPEN
    drive_time_constant: float = 2e-3
    disk_diameter: float = 0.1
    ct_angles: tuple = field(
        default=tuple(a * _DEG for a in BRAY_SYMMETRIC_DISK_CT[0]))
    ct_values: tuple = field(default=BRAY_SYMMETRIC_DISK_CT[1])
    stop_stiffness: float = _J_DN100 * _W_STOP**2
    stop_damping: float = 2.0 * _J_DN100 * _W_STOP

    def __post_init__(self):
        def scalar(name, check, unit):
            value = getattr(self, name)
            if np.ndim(value) != 0:
                raise TypeError(f"{name} must be a real scalar {unit}")
            object.__setattr__(self, name, float(check(value, name, unit)))

        scalar("inertia", check_positive, "[kg·m²]")
        scalar("damping", check_nonnegative, "[N·m·s/rad]")
        scalar("torque_limit", check_positive, "[N·m]")
        scalar("theta_min", lambda v, n, u: check_finite(v, n), "[rad]")
        scalar("theta_max", lambda v, n, u: check_finite(v, n), "[rad]")
        scalar("drive_time_constant", check_positive, "[s]")
        scalar("disk_diameter", check_positive, "[m]")
        scalar("stop_stiffness", check_positive, "[N·m/rad]")
        scalar("stop_damping", check_nonnegative, "[N·m·s/rad]")
        if not self.theta_max > self.theta_min:
            raise ValueError(
                f"theta_max must be > theta_min (got theta_min={self.theta_min:g}, "
                f"theta_max={self.theta_max:g} rad)")
        if not isinstance(self.friction, FrictionModel):
            raise TypeError("friction must be a valvelib.models.friction.FrictionModel "
                            "(e.g. a LuGre)")
        angles = np.asarray(check_finite(self.ct_angles, "ct_angles"), dtype=float)
        values = np.asarray(check_finite(self.ct_values, "ct_values"), dtype=float)
        if angles.ndim != 1 or angles.size < 2 or values.shape != angles.shape:
            raise ValueError("ct_angles and ct_values must be 1-D of equal length >= 2")
        if np.any(np.diff(angles) <= 0):
            raise ValueError("ct_angles must be strictly increasing [rad]")
        object.__setattr__(self, "ct_angles", tuple(float(a) for a in angles))
        object.__setattr__(self, "ct_values", tuple(float(v) for v in values))

    # -- kernels ----------------------------------------------------------------
    def plant(self) -> tuple:
        """``(actuator record, friction record, C_t table)`` for the kernels [SI].

        The actuator's :data:`ACTUATOR_PARAMETERS` record, ``friction.params()`` and the
        (3, n) C_t table [rad, 1, 1/rad]; read-only arrays, built once per actuator.
        """
        return _plant_cached(self)

    @property
    def kernels(self):
        """The equations of motion compiled for this actuator's friction model.

        The module :func:`valvelib.core.kernels.specialise` makes of
        :mod:`valvelib.models._actuator_kernels`: ``actuator_rhs(x, tau, dp, plant)``,
        ``actuator_advance(x, tau, dp, h, n_sub, plant)``, ``actuator_friction(x, dp,
        plant, scratch)``.
        """
        return _kernels_for(type(self.friction))

    @staticmethod
    def kernels_for(friction_type):
        """The actuator kernels compiled for a friction-model class (see :attr:`kernels`)."""
        return _kernels_for(friction_type)

    @property
    def state_names(self) -> list:
        """``['theta', 'omega', <friction states>, 'tau_drive']``."""
        return ["theta", "omega", *self.friction.state_names, "tau_drive"]

    @property
    def n_states(self) -> int:
        """Length of the state vector."""
        return 3 + self.friction.n_states

    def as_dict(self) -> dict:
        """JSON-able parameters (friction as a nested dict) [SI]."""
        return {
            "inertia": self.inertia, "damping": self.damping,
            "friction": self.friction.as_dict(), "torque_limit": self.torque_limit,
            "theta_min": self.theta_min, "theta_max": self.theta_max,
            "drive_time_constant": self.drive_time_constant,
            "disk_diameter": self.disk_diameter, "ct_angles": list(self.ct_angles),
            "ct_values": list(self.ct_values), "stop_stiffness": self.stop_stiffness,
            "stop_damping": self.stop_damping,
        }

    # -- model evaluations ------------------------------------------------------
    def hydro_torque(self, theta, dp):
        """T_h = C_t(θ)·d³·|Δp|, the water's closing torque on the disk.

        Parameters
        ----------
        theta : float or array_like
            Opening angle from closed [rad].
        dp : float or array_like
            Pressure drop across the valve [Pa].

        Returns
        -------
        float or numpy.ndarray
            Closing torque [N·m].
        """
        ap, _, ct_table = self.plant()
        th, d = np.broadcast_arrays(np.asarray(theta, float), np.asarray(dp, float))
        out = np.array([hydro_torque(a, b, ap, ct_table)
                        for a, b in zip(th.ravel(), d.ravel(), strict=True)])
        return float(out[0]) if th.ndim == 0 else out.reshape(th.shape)

    def rhs(self, x, tau, dp=0.0):
        """dx/dt of the state (see ``kernels.actuator_rhs``).

        Parameters
        ----------
        x : array_like
            State [theta rad, omega rad/s, friction state..., tau_drive N·m].
        tau : float
            Torque command [N·m].
        dp : float
            Pressure drop [Pa].

        Returns
        -------
        numpy.ndarray
            dx/dt [rad/s, rad/s², friction state rates, N·m/s].
        """
        return self.kernels.actuator_rhs(self._state(x), float(tau), float(dp), self.plant())

    def advance(self, x, tau, dp, h, n_sub=1):
        """Advance the state ``x`` IN PLACE by ``n_sub`` substeps of ``h`` [s]; return F [N·m].

        The discretisation of the sampled-data engines (``kernels.actuator_advance``),
        with the torque command ``tau`` [N·m] and the pressure drop ``dp`` [Pa] held.
        """
        if not isinstance(x, np.ndarray) or x.dtype != np.float64 or x.shape != (
                self.n_states,):
            raise TypeError(f"x must be a float64 array of {self.n_states} states "
                            f"{self.state_names} (advanced in place)")
        h = float(check_positive(h, "h", "[s]"))
        return float(self.kernels.actuator_advance(x, float(tau), float(dp), h, int(n_sub),
                                                   self.plant()))

    def friction_torque(self, x, dp=0.0) -> float:
        """Friction torque F at the state ``x`` [N·m] (opposes motion)."""
        x = self._state(x)
        return float(self.kernels.actuator_friction(x, float(dp), self.plant(), np.empty(x.size)))

    def _state(self, x):
        x = np.asarray(x, dtype=np.float64).reshape(-1)
        if x.size != self.n_states:
            raise ValueError(f"x must have {self.n_states} elements {self.state_names} "
                             f"(got {x.size})")
        return np.ascontiguousarray(x)

    def holding_state(self, theta0, dp=0.0, friction_torque=0.0):
        """State and input that hold the disk at rest at ``theta0``.

        At rest (ω = 0) the friction carries what the drive does not balance:
        τ0 = F_rest + T_h(θ0, Δp). By default the drive balances the hydrodynamic torque
        (``friction_torque = 0``, LuGre: z = 0, the middle of the presliding region);
        pass ``friction_torque`` (below break-away) to leave part of the load on the
        friction (LuGre: z = F_rest/σ0).

        Parameters
        ----------
        theta0 : float
            Angle [rad], within the end stops.
        dp : float
            Pressure drop [Pa].
        friction_torque : float
            Torque the friction carries at rest [N·m], below the break-away torque.

        Returns
        -------
        x0 : numpy.ndarray
            [theta0, 0, friction state..., tau0] [rad, rad/s, ..., N·m].
        u0 : numpy.ndarray
            [tau0, dp] [N·m, Pa].
        """
        theta0 = float(check_finite(theta0, "theta0"))
        if not self.theta_min <= theta0 <= self.theta_max:
            raise ValueError(
                f"theta0 must be within [{self.theta_min:g}, {self.theta_max:g}] rad")
        torque = float(check_finite(friction_torque, "friction_torque"))
        s0 = self.friction.rest_state(torque, theta0, float(dp))
        tau0 = torque + self.hydro_torque(theta0, dp)
        return np.concatenate([[theta0, 0.0], s0, [tau0]]), np.array([tau0, float(dp)])

    def operating_point(self, theta0, dp=0.0, friction_torque=0.0):
        """Rest operating point at ``theta0`` found with ``ct.find_operating_point``.

        Resting equilibria form a family (any presliding friction state with the
        matching drive torque), so the friction state (from ``friction_torque``) and
        ``dp`` are fixed and the search is for ω, τ_drive and the input τ that hold the
        output θ = θ0 (the friction state's derivative is zero at ω = 0 and is left out
        of the constraints). :meth:`holding_state` is the closed form of the same point.

        Parameters
        ----------
        theta0 : float
            Angle [rad], within the end stops.
        dp : float
            Pressure drop [Pa].
        friction_torque : float
            Torque the friction carries at rest [N·m].

        Returns
        -------
        control.OperatingPoint
            ``.states`` [rad, rad/s, ..., N·m], ``.inputs`` [N·m, Pa].
        """
        import control as ct
        x_guess, u_guess = self.holding_state(theta0, dp, friction_torque)
        n = self.n_states
        x_guess[n - 1] = 0.0
        u_guess[0] = 0.0
        fixed = list(range(2, n - 1))
        return ct.find_operating_point(
            self.nlsys(), x_guess, u_guess, [float(theta0), 0.0],
            ix=fixed, iu=[1], iy=[0], idx=[0, 1, n - 1])

    def sliding_state(self, v0, theta0=math.pi / 4, dp=0.0):
        """State and input of steady sliding at velocity ``v0`` through ``theta0``.

        The friction in its steady sliding state (LuGre: z = sign(v0)·g(v0), ż = 0) and
        the drive supplying B·v0 + F_ss(v0) + T_h. Not an equilibrium (θ moves), but
        every other state is stationary; with ``dp = 0`` and a friction that does not
        depend on the angle (LuGre) the dynamics do not depend on θ inside the travel (the
        valve shaft's seat torque does, near closed).

        Parameters
        ----------
        v0 : float
            Velocity, != 0 [rad/s].
        theta0 : float
            Angle at which to linearize [rad].
        dp : float
            Pressure drop [Pa].

        Returns
        -------
        x0, u0 : numpy.ndarray
            [theta0, v0, friction state..., tau0] and [tau0, dp].
        """
        v0 = float(check_finite(v0, "v0"))
        if v0 == 0.0:
            raise ValueError("v0 must be != 0 rad/s (use holding_state at rest)")
        f = self.friction
        s0 = f.sliding_state(v0, theta0, dp)
        tau0 = (self.damping * v0 + float(f.steady_state_force(v0, theta0, dp))
                + self.hydro_torque(theta0, dp))
        return np.concatenate([[theta0, v0], s0, [tau0]]), np.array([tau0, float(dp)])

    # -- python-control ---------------------------------------------------------
    def nlsys(self, name="actuator"):
        """The actuator as a python-control ``NonlinearIOSystem``.

        Inputs ``['tau', 'dp']`` [N·m, Pa], states ``['theta', 'omega', <friction
        states>, 'tau_drive']`` [rad, rad/s, ..., N·m] (LuGre: ``'z'`` [rad]), outputs
        ``['theta', 'omega']`` [rad, rad/s]. The update function is the engine's
        ``actuator_rhs`` (the same equations as the sampled-data engine).

        Parameters
        ----------
        name : str
            System name for ``ct.interconnect``.

        Returns
        -------
        control.NonlinearIOSystem

        Examples
        --------
        >>> import control as ct
        >>> from valvelib.models.actuator import ValveActuator
        >>> sys = ValveActuator().nlsys()
        >>> sys.input_labels, sys.state_labels, sys.output_labels
        (['tau', 'dp'], ['theta', 'omega', 'z', 'tau_drive'], ['theta', 'omega'])
        """
        import control as ct
        plant = self.plant()
        rhs = self.kernels.actuator_rhs

        def updfcn(t, x, u, params):
            return rhs(np.asarray(x, dtype=np.float64), float(u[0]), float(u[1]), plant)

        def outfcn(t, x, u, params):
            return np.array([x[0], x[1]], dtype=float)

        return ct.nlsys(updfcn, outfcn, inputs=["tau", "dp"], states=self.state_names,
                        outputs=["theta", "omega"], name=name)

    # -- analytic linear models -----------------------------------------------
    def hydro_stiffness(self, theta0, dp=0.0, eps=1e-6):
        """∂T_h/∂θ at (θ0, Δp): the water's torque acts as a spring [N·m/rad].

        Parameters
        ----------
        theta0 : float
            Angle [rad].
        dp : float
            Pressure drop [Pa].
        eps : float
            Central-difference step [rad].

        Returns
        -------
        float
            Hydrodynamic stiffness [N·m/rad] (positive below the C_t peak).
        """
        return (self.hydro_torque(theta0 + eps, dp) - self.hydro_torque(theta0 - eps, dp)) / (
            2 * eps)

    def _linear(self, dF, kh, drive, output, name):
        import control as ct
        s = ct.tf("s")
        G = 1 / (self.inertia * s + self.damping + dF + kh / s)
        if output == "theta":
            G = G / s
        if drive:
            G = G / (self.drive_time_constant * s + 1)
        G = ct.minreal(G, verbose=False)
        return ct.tf(G.num, G.den, inputs="tau", outputs=output, name=name)

    def presliding_tf(self, drive=True, theta0=math.pi / 4, dp=0.0):
        """Angle/torque at rest, in presliding: 1/(J·s² + (B + δF/δω)·s + k_h) [rad/(N·m)].

        At rest inside the presliding region the friction's small-signal response
        (``friction.velocity_admittance()``; LuGre: a spring σ0 with damping σ1 + σ2, so
        1/(J·s² + (B + σ1 + σ2)·s + σ0 + k_h)); k_h = ∂T_h/∂θ adds the hydrodynamic
        spring (0 for Δp = 0). ``drive=True`` multiplies by the torque lag 1/(T_d·s + 1).

        Parameters
        ----------
        drive : bool
            Include the drive's first-order lag.
        theta0 : float
            Operating angle, for k_h [rad].
        dp : float
            Pressure drop, for k_h [Pa].

        Returns
        -------
        control.TransferFunction
            θ(s)/τ_cmd(s) [rad/(N·m)], input 'tau', output 'theta'.
        """
        dF = self.friction.velocity_admittance(0.0, theta0, dp)
        return self._linear(dF, self.hydro_stiffness(theta0, dp), drive, "theta",
                            "presliding")

    def stribeck_slope(self, v0):
        """dF_ss/dv of the Stribeck curve at ``v0`` [N·m·s/rad] (negative at low speed).

        The DC gain of the friction's small-signal response in steady sliding.

        Parameters
        ----------
        v0 : float
            Velocity, != 0 [rad/s].

        Returns
        -------
        float
            dF_ss/dv at v0 [N·m·s/rad].
        """
        import control as ct
        v0 = float(check_finite(v0, "v0"))
        if v0 == 0.0:
            raise ValueError("v0 must be != 0 rad/s")
        return float(np.real(ct.dcgain(self.friction.velocity_admittance(v0))))

    def sliding_tf(self, v0, drive=True, output="theta"):
        """Linear model around steady sliding at velocity ``v0``.

        ``δω/δτ = 1/(J·s + B + δF/δω(s))`` with the friction's small-signal response in
        sliding (LuGre: ``δF/δω = σ2 + σ1·b + (σ0 − σ1·a)·b/(s + a)`` with a = |v0|/g(v0),
        b = v0·g'(v0)/g(v0), whose DC gain is the Stribeck slope); the low-frequency
        pole is unstable when B + dF_ss/dv < 0 (negative damping). With ``dp = 0`` the
        hydrodynamic torque does not enter; an angle dependence of the friction (the valve
        shaft's seat, :class:`~valvelib.models.friction.ValveShaftFriction`) is left out.

        Parameters
        ----------
        v0 : float
            Velocity, != 0 [rad/s].
        drive : bool
            Include the drive's first-order lag.
        output : {"theta", "omega"}
            Angle [rad/(N·m)] or velocity [rad/(s·N·m)].

        Returns
        -------
        control.TransferFunction
            Input 'tau', output ``output``.
        """
        v0 = float(check_finite(v0, "v0"))
        if v0 == 0.0:
            raise ValueError("v0 must be != 0 rad/s")
        if output not in ("theta", "omega"):
            raise ValueError("output must be 'theta' or 'omega'")
        return self._linear(self.friction.velocity_admittance(v0), 0.0, drive, output,
                            "sliding")
