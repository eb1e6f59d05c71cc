"""Kernel template of the flow loop, specialised per plant, position and flow controller.

Three slots: ``position_period``, the position loop's one-period building block, itself
specialised for the plant's friction model and the position controller
(:func:`valvelib.sim.position.loop_kernels`), with ``position_constants``, the factors of
its plant substep computed once per run, and ``flow_update``, the flow controller's
kernel (:class:`~valvelib.controllers.flow.FlowController`). :mod:`valvelib.sim.flow`
binds them with :func:`valvelib.core.kernels.specialise`. A template is copied verbatim
into the specialised module, so it imports absolutely.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from valvelib.controllers.flow import mask_readings
from valvelib.core.borrow import borrowed, keep_alive
from valvelib.core.kernels import Slot
from valvelib.core.tables import table_value
from valvelib.models.cv import choke_dp, eq4_flow
from valvelib.models.instruments import reading
from valvelib.models.travel import opening_of_angle
from valvelib.rigs.pipe_loop import column_terms, hydraulic_step_at, loop_state_at, true_cv

position_period = Slot("position_period", "position_loop_period of the position-loop kernels")
position_constants = Slot("position_constants",
                          "position_step_constants of the position-loop kernels")
flow_update = Slot("flow_update", "FlowController.update: (q_ref, readings, p, m, tab) -> θ_ref")

# Fault kind codes of the schedule (valvelib.sim.faults.FAULT_KINDS).
_NAN, _FREEZE, _DRIFT, _DROPOUT, _ANGLE_NAN = 1, 2, 3, 4, 5


@njit(cache=True, inline="always")
def instrument_read(y, noise, ip):
    """One reading of a calibrated instrument (its ``params()`` record ``ip``) [unit of y]."""
    c = ip[0]
    return reading(y, noise, c.gain_error, c.offset_error, c.noise_std, c.resolution,
                   c.span_lo, c.span_hi)


@njit(cache=True)
def apply_faults(value, meter, t, faults, frozen):
    """Apply the meter faults scheduled for ``meter`` (0 = p1, 1 = p2, 2 = the flow meter) at
    time t; frozen[i] keeps freeze values."""
    for i in range(faults.shape[0]):
        f = faults[i]
        kind = int(f.kind)
        if kind == _ANGLE_NAN or int(f.meter) != meter:
            continue
        if t < f.start:
            continue
        if kind == _DRIFT:  # drift: grows from start, stays after end
            value += f.value * (min(t, f.end) - f.start)
            continue
        if t >= f.end:
            continue
        if kind == _NAN:
            value = math.nan
        elif kind == _FREEZE:
            if math.isnan(frozen[i]):
                frozen[i] = value
            value = frozen[i]
        elif kind == _DROPOUT:
            value = f.value
    return value


@njit(cache=True, nogil=True)
def simulate_flow_arrays(rig_p, rig_tab, rig_fl, plant, pos_p, sens_p, fc_p, fc_tab, fc_use,
                         pred_p, m1_p, m2_p, mf_p, setpoint, speed, supply, faults, x0, q0, cm,
                         fm, rd,
                         rng, n_sub, fc_every, mf_every, log_every, ts, out, xlog, mlog, fmlog):
    """Run the flow loop for ``setpoint.size`` control periods (the batch entry point).

    Parameters
    ----------
    rig_p, rig_tab, rig_fl : numpy.ndarray
        ``PipeLoop.params()``, ``PipeLoop.cv_table()`` (the valve's TRUE characteristic) and
        ``PipeLoop.fl_table()`` (its TRUE F_L over opening).
    plant : tuple
        ``ValveActuator.plant()``.
    pos_p, sens_p : numpy.ndarray
        The position controller's ``params()`` and ``AngleSensor.params()``.
    fc_p, fc_tab : numpy.ndarray
        The flow controller's ``params()`` and its ``cv_table()`` (the FITTED curve).
    fc_use : numpy.ndarray
        The controller's ``readings_mask()``: the instruments it declared (the others
        reach it as NaN).
    pred_p : numpy.ndarray
        The Eq. 4 prediction's record (:data:`~valvelib.sim.flow.PREDICTION`: Δp₀ and G
        of the commissioned loop), with ``fc_tab``.
    m1_p, m2_p, mf_p : numpy.ndarray
        ``Instrument.params()`` of the p1, p2 meters [Pa] and the flow meter [m³/s] (its
        ``damping`` [s] filters the meter's output, sampled every ``mf_every`` periods).
    setpoint, speed : numpy.ndarray
        Flow set point [m³/s] and relative pump speed [-] per control period.
    supply : numpy.ndarray
        Change of the supply pressure at the pump suction per control period [Pa] (a
        header's or a tank head's change; the return tank's pressure stays): it adds to
        the loop's static pressure and to the head that drives the column, on a copy of
        ``rig_p``.
    faults : numpy.ndarray
        Fault schedule, :data:`~valvelib.sim.faults.FAULT_ROW` records.
    x0 : numpy.ndarray
        Actuator state, advanced in place.
    q0 : float
        Initial flow [m³/s].
    cm, fm : numpy.ndarray
        Initial memory records of the position controller and of the flow controller
        (its ``flags`` word is ORed into the log).
    rd : numpy.ndarray
        One :data:`~valvelib.controllers.flow.READINGS` record, the flow controller's
        readings of each sample (overwritten).
    rng : numpy.random.Generator
        Seeded generator of all the noise (meters, encoder).
    n_sub : int
        Actuator substeps per period.
    fc_every, mf_every, log_every : int
        Periods per flow-controller sample, per flow-meter sample, per logged row.
    ts : float
        Control period of the position loop [s].
    out, xlog, mlog, fmlog : numpy.ndarray
        Logs of ceil(n/log_every) rows: :data:`~valvelib.sim.flow.FLOW_LOG` records, the
        plant state, the position and the flow controller's memory records.

    Returns
    -------
    int
        Rows written.
    """
    n = setpoint.size
    h = ts / n_sub
    # borrowed views: the loop computes on them without numba's atomic reference counts
    rig_tab, rig_fl, pos_p, sens_p = (borrowed(rig_tab), borrowed(rig_fl), borrowed(pos_p),
                                      borrowed(sens_p))
    plant = (borrowed(plant[0]), borrowed(plant[1]), borrowed(plant[2]))
    k_plant = position_constants(h, plant)   # the plant substep's factors, once
    fc_p, fc_tab = borrowed(fc_p), borrowed(fc_tab)
    fc_use, pred_p = borrowed(fc_use), borrowed(pred_p)
    m1_p, m2_p, mf_p = borrowed(m1_p), borrowed(m2_p), borrowed(mf_p)
    setpoint, speed, supply = borrowed(setpoint), borrowed(speed), borrowed(supply)
    faults, cm, fm, rd = borrowed(faults), borrowed(cm), borrowed(fm), borrowed(rd)
    out, xlog, mlog, fmlog = borrowed(out), borrowed(xlog), borrowed(mlog), borrowed(fmlog)
    x = borrowed(x0)
    q = q0
    pred = pred_p[0]
    # the supply pressure moves the suction tank's pressure against the return tank's:
    # p_s + δ and a return lift − δ (the kernels of the loop read both from the record)
    rig_mem = rig_p.copy()
    rig_p = borrowed(rig_mem)
    rig = rig_p[0]
    p_static = rig.pstatic
    lift = rig.lift
    theta_ref = x[0]
    y_last = x[0]
    frozen_mem = np.full(faults.shape[0], math.nan)
    frozen = borrowed(frozen_mem)
    p1m = math.nan
    p2m = math.nan
    # the flow meter's output: a reading every mf_every periods through the transmitter's
    # first-order damping (Instrument.damping), then the scheduled faults of the output
    damping = mf_p[0].damping
    mf_pole = math.exp(-mf_every * ts / damping) if damping > 0.0 else 0.0
    qd = instrument_read(q, rng.standard_normal(), mf_p)
    qm = apply_faults(qd, 2, 0.0, faults, frozen)
    q_acc = 0.0
    pred_acc = 0.0
    dp_acc = 0.0
    n_acc = 0
    q_pred = 0.0
    q_pred_win = 0.0
    dp_win = 0.0
    meter_new = 0.0
    flags_acc = 0
    tau = 0.0
    fr = 0.0
    row = 0
    # periods left to the next flow-controller sample and the next logged row: countdowns
    # instead of k % every, two integer divisions a period fewer
    fc_left = 0
    log_left = 0
    has_faults = faults.shape[0] > 0
    x_open = opening_of_angle(x[0])
    cv = true_cv(x_open, rig_p, rig_tab)
    fl = table_value(rig_fl, x_open)
    for k in range(n):
        t = k * ts
        s_k = speed[k]
        rig.pstatic = p_static + supply[k]
        rig.lift = lift - supply[k]
        # the pump's and the pipes' terms at this period's flow serve both the tap
        # pressures and the column's step
        column = column_terms(q, s_k, rig_p)
        f, p1t, p2t, dpv, p1abs = loop_state_at(q, cv, fl, column, rig_p)
        choked = dpv > choke_dp(p1abs, rig.pv_ff, fl)
        # 1. pressure meters (1 kHz = every period)
        p1m = instrument_read(p1t, rng.standard_normal(), m1_p)
        p2m = instrument_read(p2t, rng.standard_normal(), m2_p)
        angle_fault = False
        if has_faults:
            p1m = apply_faults(p1m, 0, t, faults, frozen)
            p2m = apply_faults(p2m, 1, t, faults, frozen)
            for i in range(faults.shape[0]):
                if int(faults[i].kind) == _ANGLE_NAN and faults[i].start <= t < faults[i].end:
                    angle_fault = True
        # verification prediction, Eq. 4 from the instantaneous readings
        dpm = p1m - p2m - pred.dp_zero
        if math.isfinite(dpm) and math.isfinite(y_last):
            q_pred = eq4_flow(table_value(fc_tab, opening_of_angle(y_last)), dpm, pred.sg)
        else:
            dpm = dp_win
        if k == 0:
            q_pred_win = q_pred
            dp_win = dpm
        # 2. flow controller, with the readings it declared (NaN for the others)
        if fc_left == 0:
            fc_left = fc_every
            mask_readings(rd, fc_use, p1m, p2m, y_last, qm)
            theta_ref = flow_update(setpoint[k], rd, fc_p, fm, fc_tab)
        fc_left -= 1
        flags_acc |= int(fm[0].flags)
        # 5. flow meter window (mean of the flow over its period)
        q_acc += q
        pred_acc += q_pred
        dp_acc += dpm
        n_acc += 1
        if n_acc >= mf_every:
            qd += (1.0 - mf_pole) * (instrument_read(q_acc / n_acc, rng.standard_normal(),
                                                     mf_p) - qd)
            qm = apply_faults(qd, 2, t, faults, frozen)
            q_pred_win = pred_acc / n_acc
            dp_win = dp_acc / n_acc
            q_acc = 0.0
            pred_acc = 0.0
            dp_acc = 0.0
            n_acc = 0
            meter_new = 1.0
        if log_left == 0:
            log_left = log_every
            o = out[row]
            o.t = t
            o.theta_ref = theta_ref
            o.theta_meas = y_last
            o.tau = tau
            o.friction = fr
            o.q = q
            o.q_meter = qm
            o.q_pred = q_pred
            o.q_pred_win = q_pred_win
            o.meter_new = meter_new
            o.q_ref = setpoint[k]
            o.p1 = p1t
            o.p2 = p2t
            o.p1_meas = p1m
            o.p2_meas = p2m
            o.dp = dpv
            o.dp_meas_win = dp_win
            o.speed = s_k
            o.supply = supply[k]
            o.rig_choked = 1.0 if choked else 0.0
            o.flags = float(flags_acc)
            xlog[row, :] = x
            mlog[row] = cm[0]
            fmlog[row] = fm[0]
            flags_acc = 0
            meter_new = 0.0
            row += 1
        log_left -= 1
        # 3. position loop, one period
        tau, y, fr = position_period(x, cm, pos_p, sens_p, plant, theta_ref, 0.0, 0.0, dpv,
                                     rng.standard_normal(), angle_fault, n_sub, k_plant)
        if math.isfinite(y):
            y_last = y
        # 4. water column, one period, with the mean of the true Cv at both ends of it
        x_open = opening_of_angle(x[0])
        cv_end = true_cv(x_open, rig_p, rig_tab)
        fl_end = table_value(rig_fl, x_open)
        q = hydraulic_step_at(q, 0.5 * (cv + cv_end), 0.5 * (fl + fl_end), column, ts, rig_p)
        cv = cv_end
        fl = fl_end
    keep_alive(rig_mem)
    keep_alive(frozen_mem)
    return row
