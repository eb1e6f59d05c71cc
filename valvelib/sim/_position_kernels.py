"""Kernel template of the sampled-data position loop, specialised per plant and controller.

Slots: the plant's ``actuator_advance_with``, ``actuator_step_constants`` and
``actuator_friction`` (the actuator kernels
specialised for its friction model, :attr:`valvelib.models.actuator.ValveActuator.kernels`)
and the position controller's ``update`` kernel
(:class:`~valvelib.controllers.position.PositionController`). :mod:`valvelib.sim.position`
binds them with :func:`valvelib.core.kernels.specialise`; the flow-loop template binds
:func:`position_loop_period` of the result in turn. A template is copied verbatim into
the specialised module, so it imports absolutely.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from valvelib.core.borrow import borrowed, keep_alive
from valvelib.core.kernels import Slot
from valvelib.models.instruments import sensor_measure

plant_advance = Slot("plant_advance", "actuator_advance_with of the plant's kernels")
plant_constants = Slot("plant_constants", "actuator_step_constants of the plant's kernels")
plant_friction = Slot("plant_friction", "actuator_friction of the plant's kernels")
controller_update = Slot("controller_update", "PositionController.update")


@njit(cache=True, inline="always")
def position_step_constants(h, plant):
    """The plant substep's factors for the substep ``h`` [s] (``k`` of
    :func:`position_loop_period`), once per run."""
    return plant_constants(h, plant)


@njit(cache=True, inline="always")
def position_loop_period(x, cm, cp, sp, plant, r, rd, rdd, dp, noise, fault, n_sub, k):
    """Advance the position loop by ONE control period (the engines' building block).

    1. ``y = sensor_measure(x[0], sp, noise, fault)``: the encoder reads the angle;
    2. ``tau = controller_update(y, r, rd, rdd, cp, cm)``: the controller (NaN held);
    3. ``plant_advance(x, tau, dp, n_sub, plant, k)``: ``n_sub`` plant substeps with the
       command held.

    Parameters
    ----------
    x : numpy.ndarray
        Actuator state [rad, rad/s, friction state..., N·m], advanced in place by
        ``n_sub·h`` seconds.
    cm : numpy.ndarray
        Controller memory record (``controller.initial_memory()``), in place.
    cp : numpy.ndarray
        ``controller.params()``.
    sp : numpy.ndarray
        ``AngleSensor.params()``.
    plant : tuple
        ``ValveActuator.plant()``.
    r, rd, rdd : float
        Angle reference [rad], its velocity [rad/s] and acceleration [rad/s²].
    dp : float
        Pressure drop across the valve held over the period [Pa].
    noise : float
        Standard-normal draw for the encoder noise this period [1].
    fault : bool
        True: the encoder reading is NaN this period (dropout).
    n_sub : int
        Plant substeps per period, >= 1.
    k : tuple
        :func:`position_step_constants` of the substep length Ts/n_sub [s].

    Returns
    -------
    tau : float
        Torque command held over the period [N·m] (finite, within the torque limit).
    y : float
        Encoder reading [rad] (NaN on a fault).
    friction : float
        Friction torque of the last substep [N·m].
    """
    y = sensor_measure(x[0], sp, noise, fault)
    tau = controller_update(y, r, rd, rdd, cp, cm)
    f = plant_advance(x, tau, dp, n_sub, plant, k)
    return tau, y, f


@njit(cache=True)
def run_position_loop(x, cm, cp, sp, plant, r, rd, rdd, dp, noise, fault, n_sub, h, xlog, log,
                      mlog):
    """Run ``r.size`` periods; row k of the logs holds the samples at t_k = k·Ts.

    ``xlog[k]`` is the plant state, ``log[k]`` the :data:`~valvelib.sim.position.POSITION_LOG`
    record (command, reading, friction torque, error), ``mlog[k]`` the controller's memory
    record after its update.
    """
    # borrowed views: the loop computes on them without numba's atomic reference counts
    scratch_mem = np.empty(x.size)
    scratch = borrowed(scratch_mem)
    x = borrowed(x)
    cm = borrowed(cm)
    cp = borrowed(cp)
    sp = borrowed(sp)
    plant = (borrowed(plant[0]), borrowed(plant[1]), borrowed(plant[2]))
    r, rd, rdd, dp = borrowed(r), borrowed(rd), borrowed(rdd), borrowed(dp)
    noise, fault = borrowed(noise), borrowed(fault)
    xlog, log, mlog = borrowed(xlog), borrowed(log), borrowed(mlog)
    constants = plant_constants(h, plant)
    for k in range(r.size):
        xlog[k, :] = x
        rec = log[k]
        rec.friction = plant_friction(x, dp[k], plant, scratch)
        tau, y, _f = position_loop_period(
            x, cm, cp, sp, plant, r[k], rd[k], rdd[k], dp[k], noise[k], fault[k], n_sub,
            constants
        )
        rec.tau = tau
        rec.y = y
        rec.e = y - r[k] if math.isfinite(y) else math.nan
        mlog[k] = cm[0]
    keep_alive(scratch_mem)
