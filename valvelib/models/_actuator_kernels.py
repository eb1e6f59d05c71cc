"""Kernel template of the valve actuator, specialised per friction model.

The equations of motion of :mod:`valvelib.models.actuator` with the friction left as
three slots (the :class:`~valvelib.models.friction.FrictionModel` kernels).
:meth:`valvelib.models.actuator.ValveActuator.kernels` binds them to the actuator's
friction model with :func:`valvelib.core.kernels.specialise`; the engines call the
specialised :func:`actuator_advance` once per control period.

State ``x = [theta, omega, s..., tau_drive]``: angle [rad], velocity [rad/s], the
friction model's state (LuGre: z [rad]) and the drive torque [N·m]. ``plant`` is the
tuple ``(actuator record, friction record, C_t table)`` of
:meth:`~valvelib.models.actuator.ValveActuator.plant`.

A template is copied verbatim into the specialised module, so it imports absolutely.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from valvelib.core.kernels import Slot
from valvelib.models.actuator import drive_saturation, hydro_torque, stop_torque

friction_advance = Slot("friction_advance", "FrictionModel.advance of the plant's friction")
friction_viscous = Slot("friction_viscous", "FrictionModel.viscous of the plant's friction")
friction_rates = Slot("friction_rates", "FrictionModel.rates of the plant's friction")


@njit(cache=True)
def actuator_rhs(x, tau_cmd, dp, plant):
    """Right-hand side of the actuator's equations of motion (the single source).

    Parameters
    ----------
    x : numpy.ndarray
        State [theta rad, omega rad/s, friction state..., tau_drive N·m].
    tau_cmd : float
        Torque command to the drive [N·m] (saturated at ±torque_limit).
    dp : float
        Pressure drop across the valve [Pa].
    plant : tuple
        ``ValveActuator.plant()``.

    Returns
    -------
    numpy.ndarray
        dx/dt [rad/s, rad/s², friction state rates, N·m/s].
    """
    ap, fp, ct = plant
    a = ap[0]
    n = x.size
    theta = x[0]
    omega = x[1]
    tau_d = x[n - 1]
    dx = np.empty(n)
    fric = friction_rates(x[2:n - 1], fp, theta, omega, dp, dx[2:n - 1])
    torque = (tau_d - a.damping * omega - fric
              - hydro_torque(theta, dp, ap, ct) - stop_torque(theta, omega, ap))
    dx[0] = omega
    dx[1] = torque / a.inertia
    dx[n - 1] = (drive_saturation(tau_cmd, ap) - tau_d) / a.drive_time_constant
    return dx


@njit(cache=True, inline="always")
def actuator_friction(x, dp, plant, scratch):
    """Friction torque F [N·m] at the state ``x`` (the friction model's rates kernel).

    ``scratch`` is a float64 array of at least the friction model's state length (it
    receives the state rates, which are not needed here; passed in so that a loop does
    not allocate).
    """
    _, fp, _ = plant
    n = x.size
    return friction_rates(x[2:n - 1], fp, x[0], x[1], dp, scratch[:n - 3])


@njit(cache=True, inline="always")
def actuator_step_constants(h, plant):
    """The substep's factors that depend only on its length ``h`` [s] and the plant.

    ``(h, 1/h, the drive lag's mean factor (1 − e^(−h/τ))/(h/τ), its decay e^(−h/τ), the
    trapezoidal denominator 1/(J + h·(B + c)/2), the friction's viscous c, B + c)``: an
    engine computes them once per run and advances with :func:`actuator_advance_with`.

    Parameters
    ----------
    h : float
        Substep length, > 0 [s].
    plant : tuple
        ``ValveActuator.plant()``.

    Returns
    -------
    tuple of float
        ``(h [s], 1/h [1/s], mean factor [-], decay [-], 1/(J + h·(B + c)/2) [1/(kg·m²)],
        c [N·m·s/rad], B + c [N·m·s/rad])``.
    """
    ap, fp, _ = plant
    a = ap[0]
    J = a.inertia
    c_visc = friction_viscous(fp)
    visc = a.damping + c_visc
    r = h / a.drive_time_constant
    em1 = math.expm1(-r)
    return (h, 1.0 / h, -em1 / r, 1.0 + em1, 1.0 / (J + 0.5 * h * visc), c_visc, visc)


@njit(cache=True, inline="always")
def actuator_advance(x, tau_cmd, dp, h, n_sub, plant):
    """Advance ``x`` IN PLACE by ``n_sub`` substeps of ``h`` with the command held.

    Each substep (the discretisation the sampled-data engines use, command and Δp held):

    1. drive lag: exact exponential, and its exact mean over the step drives the shaft;
    2. friction: the model's ``advance`` kernel steps its state at the start-of-step
       velocity (LuGre: the exact solution of Eq. 6, stable however stiff |ω|/g(ω) is)
       and returns the step's mean friction without its viscous part;
    3. velocity: that friction and the held torques drive it (symplectic Euler for the
       bristle spring, stable for h·√(σ0/J) < 2), the viscous terms B + c (``viscous``)
       are trapezoidal (Crank-Nicolson), and the hydrodynamic torque is the one at the
       start of the period;
    4. angle: trapezoidal, ``θ⁺ = θ + h·(ω + ω⁺)/2``.

    In end-stop contact (the free step would cross a stop) velocity and angle switch to
    backward / symplectic Euler with the stop's spring-damper implicit, stable for any
    stop stiffness; the contact is kept only if its implicit force pushes (never pulls).
    The factors of the substep's length (drive-lag decay, trapezoidal denominator,
    :func:`actuator_step_constants`) are computed once per call here, once per run by the
    engines (:func:`actuator_advance_with`); saturation and hydrodynamic torque once per
    call. Within a 1 ms period the disk turns by at most ~1e-3 rad, which changes the
    hydrodynamic torque by ~1e-4 of itself.

    Parameters
    ----------
    x : numpy.ndarray
        State [rad, rad/s, friction state..., N·m], overwritten.
    tau_cmd : float
        Torque command held over the period [N·m].
    dp : float
        Pressure drop held over the period [Pa].
    h : float
        Substep length, > 0 [s].
    n_sub : int
        Number of substeps, >= 1.
    plant : tuple
        ``ValveActuator.plant()``.

    Returns
    -------
    float
        Friction torque of the last substep [N·m] (opposes motion).
    """
    return actuator_advance_with(x, tau_cmd, dp, n_sub, plant,
                                 actuator_step_constants(h, plant))


@njit(cache=True, inline="always")
def actuator_advance_with(x, tau_cmd, dp, n_sub, plant, k):
    """:func:`actuator_advance` with the substep's factors ``k`` of
    :func:`actuator_step_constants` (the substep length among them) computed once."""
    ap, fp, ct = plant
    a = ap[0]
    n = x.size
    J = a.inertia
    h, inv_h, mean_fac, decay, inv_den, c_visc, visc = k
    sat = drive_saturation(tau_cmd, ap)
    hydro = hydro_torque(x[0], dp, ap, ct)
    th_min = a.theta_min
    th_max = a.theta_max
    k_stop = a.stop_stiffness
    c_stop = a.stop_damping
    s = x[2:n - 1]
    theta = x[0]
    omega = x[1]
    tau_d = x[n - 1]
    f = 0.0
    for _ in range(n_sub):
        # 1. drive lag, exact for the held set point
        tau_mean = sat + (tau_d - sat) * mean_fac
        tau_new = sat + (tau_d - sat) * decay
        # 2. friction state over the step, its mean torque without the viscous part
        f_known = friction_advance(s, fp, theta, omega, dp, h, inv_h)
        # 3.-4. velocity and angle
        known = tau_mean - f_known - hydro
        w_new = (J * omega + h * (known - 0.5 * visc * omega)) * inv_den
        th_new = theta + 0.5 * h * (omega + w_new)
        if th_new > th_max or th_new < th_min:
            den_c = J + h * (visc + c_stop + h * k_stop)
            w_new = (J * omega + h * known) / (J + h * visc)
            if th_new > th_max:
                pen = theta - th_max
                w_c = (J * omega + h * (known - k_stop * pen)) / den_c
                if k_stop * (pen + h * w_c) + c_stop * w_c > 0.0:
                    w_new = w_c
            else:
                pen = th_min - theta
                w_c = (J * omega + h * (known + k_stop * pen)) / den_c
                if k_stop * (pen - h * w_c) - c_stop * w_c > 0.0:
                    w_new = w_c
            th_new = theta + h * w_new
        f = f_known + c_visc * w_new
        theta = th_new
        omega = w_new
        tau_d = tau_new
    x[0] = theta
    x[1] = omega
    x[n - 1] = tau_d
    return f
