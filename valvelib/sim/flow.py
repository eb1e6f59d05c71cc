"""The flow-loop sampled-data engine: pipe loop + valve actuator + SMC + a flow controller.

One numba kernel, ``simulate_flow_arrays`` of the template
:mod:`valvelib.sim._flow_kernels` (compiled per plant friction model, position controller
and flow controller, :func:`flow_kernels`), runs the whole flow loop of the paper's Section 4 on
parameter records; :func:`simulate_flow` is its public face (dataclasses in,
:class:`FlowResult` out). Per control period Ts of the position loop (1 ms):

1. the rig's state gives the true tap pressures (:func:`valvelib.rigs.pipe_loop.loop_state`,
   with the water column's inertia); the two pressure meters sample them (1 kHz: gain and
   offset error of this unit, seeded noise, clipped to span, quantised: the reading model
   of :meth:`valvelib.models.instruments.Instrument.read`), and the scheduled meter faults
   are applied;
2. every ``controller.sample_time`` the flow controller (any
   :class:`~valvelib.controllers.flow.FlowController`; the paper's is the
   :class:`~valvelib.controllers.sensorless.SensorlessFlowController`) turns the set point
   and the readings it declared (p1, p2, the last encoder reading, the flow meter's latest
   reading; NaN for the instruments it did not declare) into a disk-angle reference: the
   sensorless controller never sees the flow meter;
3. the position loop advances one period with its building block
   ``position_loop_period`` (encoder, position controller, ``n_sub`` actuator substeps;
   the valve's true Δp drives the hydrodynamic torque);
4. the water column advances one period (:func:`valvelib.rigs.pipe_loop.hydraulic_step`,
   linearly implicit, with the mean of the valve's TRUE Cv at the start and end of the
   period);
5. the flow meter (10 Hz) reports the mean flow of its window, through its transmitter's
   first-order damping (:attr:`~valvelib.models.instruments.Instrument.damping`, e.g. the
   0.2 s of :func:`~valvelib.models.instruments.magnetic_flow_meter`); it is logged for
   verification, and read by a flow controller that declares it (the
   :class:`~valvelib.controllers.metered.MeteredFlowController`).

The verification prediction ``flow/predicted`` is Eq. 4 from the instantaneous meter
readings, Q̂ = N·Ĉv(x_m)·√((p1 − p2 − Δp₀)/G), averaged over each flow-meter window so that
the two are compared on the same 100 ms (:meth:`FlowResult.prediction_errors`).

Batch studies
-------------
:func:`prepare_flow_run` builds every record the kernel needs from the dataclasses; a
batch then runs variants with :meth:`FlowRun.run`, replacing records (another vendor's
valve, another friction, biased meters) without Python in the inner loop::

    run = prepare_flow_run(rig, controller, setpoint, duration, seed=s)
    rig_p = run.rig_p.copy(); rig_p["cv_scale"] = 1.07            # another vendor's valve
    m1 = run.m1_p.copy(); m1["offset_error"] += 500.0             # p1 meter bias [Pa]
    logs = run.run(np.random.default_rng(s), rig_p=rig_p, m1_p=m1)
    err = flow_error_columns(logs.log[:logs.rows])                # prediction error per row

The kernel is compiled with ``nogil=True``: threads (``concurrent.futures``) run
batches on all cores.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache
from typing import NamedTuple

import numpy as np
from numba import njit

from .._version import __version__
from ..analysis.loop_performance import disturbance_responses, startup_response, step_responses
from ..controllers.flow import READINGS, check_flow_controller, decode_flags
from ..core.blocks import Block, fields
from ..core.kernels import specialise
from ..core.memory import retain_freed_heap
from ..core.plotting import figure
from ..core.results import RunResult
from ..core.validate import (
    check_finite,
    check_int_at_least,
    check_positive,
)
from ..models.actuator import ValveActuator
from ..models.instruments import AngleSensor, Instrument
from ..models.travel import angle_of_opening, opening_of_angle
from ..rigs.pipe_loop import PipeLoop, RigInstruments
from .commissioning import (
    as_plant,
    as_position_controller,
    default_position_controller,
    seed_streams,
)
from .faults import FAULT_ROW, MeterFault
from .position import add_plant_signals, check_loop, loop_kernels_for

__all__ = [
    "FlowResult",
    "FlowRun",
    "FlowLogs",
    "FLOW_LOG",
    "PREDICTION",
    "INVALID_FOR_EQ4",
    "invalid_mask",
    "eq4_comparisons",
    "simulate_flow",
    "prepare_flow_run",
    "flow_kernels",
    "flow_error_columns",
]

#: The record of the Eq. 4 prediction the engine logs beside the loop for verification
#: (the commissioned loop's Δp₀ and G, with the fitted characteristic's table).
PREDICTION = Block("Eq. 4 prediction", fields("""
    dp_zero  Pa  differential zero Δp₀ of the meter pair
    sg       1   specific gravity G
"""))

#: Log record of the flow engine, one per logged row (beside the plant state and the
#: position and flow controllers' memory records).
FLOW_LOG = Block("flow-loop log", fields("""
    t            s     time
    theta_ref    rad   disk-angle reference from the flow controller
    theta_meas   rad   last valid encoder reading
    tau          N·m   torque command
    friction     N·m   friction torque of the last substep
    q            m³/s  true flow (rig)
    q_meter      m³/s  flow meter reading (verification only)
    q_pred       m³/s  Eq. 4 prediction from the instantaneous readings
    q_pred_win   m³/s  Eq. 4 prediction averaged over the flow meter's window
    meter_new    1     1.0 where the flow meter reported
    q_ref        m³/s  flow set point
    p1           Pa    true p1 (gauge)
    p2           Pa    true p2 (gauge)
    p1_meas      Pa    p1 reading
    p2_meas      Pa    p2 reading
    dp           Pa    true valve Δp
    dp_meas_win  Pa    measured Δp, flow-meter window
    speed        1     relative pump speed
    supply       Pa    change of the supply pressure at the pump suction
    rig_choked   1     1.0 if the rig's valve is beyond the choked limit (truth)
    flags        1     OR of the flow controller's flag words since the last row
"""))


@lru_cache(maxsize=None)
def _flow_kernels(friction_type, controller_type, flow_controller_type):
    position = loop_kernels_for(friction_type, controller_type)
    return specialise("valvelib.sim._flow_kernels",
                      position_period=position.position_loop_period,
                      position_constants=position.position_step_constants,
                      flow_update=flow_controller_type.update)


def flow_kernels(actuator, position_controller, flow_controller):
    """The flow-loop kernels compiled for this plant's friction model, position controller
    and flow controller.

    The module :func:`valvelib.core.kernels.specialise` makes of
    :mod:`valvelib.sim._flow_kernels`; its ``simulate_flow_arrays`` is the engine.
    """
    check_loop(actuator, position_controller)
    check_flow_controller(flow_controller, full=False)
    return _flow_kernels(type(actuator.friction), type(position_controller),
                         type(flow_controller))


# --------------------------------------------------------------------------- python face
def _per_period(value, t, name, lo=None):
    """Sample a constant, a callable f(t) or a (times, values) table per period."""
    if callable(value):
        arr = np.array([float(value(float(ti))) for ti in t])
    elif np.ndim(value) == 0:
        arr = np.full(t.shape, float(check_finite(value, name)))
    else:
        try:
            times, vals = (np.asarray(v, dtype=float) for v in value)
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be a float, a callable f(t) or a (times, values) "
                             "pair") from None
        if times.ndim != 1 or times.shape != vals.shape or times.size < 1:
            raise ValueError(f"{name} table needs equal-length 1-D times [s] and values")
        check_finite(times, f"{name} times")
        if np.any(np.diff(times) < 0):
            raise ValueError(f"{name} times must be non-decreasing [s]")
        # piecewise linear; at a repeated time the later value holds from that time on
        j = np.searchsorted(times, t, side="right")
        inside = (j > 0) & (j < times.size)
        k = np.clip(j, 1, max(times.size - 1, 1))
        t0, t1 = times[k - 1], times[np.minimum(k, times.size - 1)]
        v0, v1 = vals[k - 1], vals[np.minimum(k, times.size - 1)]
        with np.errstate(divide="ignore", invalid="ignore"):
            w = np.where(t1 == t0, 0.0, (t - t0) / (t1 - t0))
        arr = np.where(inside, v0 + w * (v1 - v0), np.where(j == 0, vals[0], vals[-1]))
    check_finite(arr, name)
    if lo is not None and np.any(arr < lo):
        raise ValueError(f"{name} must be >= {lo:g} (got {arr.min():g})")
    return np.ascontiguousarray(arr, dtype=np.float64)


class FlowLogs(NamedTuple):
    """What one run of the flow-loop kernel wrote (:meth:`FlowRun.run`)."""

    #: :data:`FLOW_LOG` records.
    log: np.ndarray
    #: Plant states, one row per logged row.
    xlog: np.ndarray
    #: The position controller's memory records.
    mlog: np.ndarray
    #: The flow controller's memory records.
    fmlog: np.ndarray
    #: Rows written.
    rows: int

    def written(self) -> "FlowLogs":
        """The same logs cut to the rows written."""
        n = self.rows
        return FlowLogs(self.log[:n], self.xlog[:n], self.mlog[:n], self.fmlog[:n], n)


@dataclass
class FlowRun:
    """Every record :func:`~valvelib.sim._flow_kernels.simulate_flow_arrays` needs
    (from :func:`prepare_flow_run`); :meth:`run` executes it."""

    kernels: object
    rig_p: np.ndarray
    rig_tab: np.ndarray
    rig_fl: np.ndarray
    plant: tuple
    pos_p: np.ndarray
    sens_p: np.ndarray
    fc_p: np.ndarray
    fc_tab: np.ndarray
    fc_use: np.ndarray
    pred_p: np.ndarray
    m1_p: np.ndarray
    m2_p: np.ndarray
    mf_p: np.ndarray
    setpoint: np.ndarray
    speed: np.ndarray
    supply: np.ndarray
    faults: np.ndarray
    x0: np.ndarray
    q0: float
    cm0: np.ndarray
    fm0: np.ndarray
    memory_block: Block
    signals: dict
    flow_memory_block: Block
    flow_signals: dict
    flag_names: tuple
    actuator: ValveActuator
    n_sub: int
    fc_every: int
    mf_every: int
    log_every: int
    ts: float
    theta0: float
    params: dict = field(default_factory=dict)

    @property
    def n_log(self) -> int:
        """Rows of the logs."""
        return -(-self.setpoint.size // self.log_every)

    def run(self, rng, *, rig_p=None, plant=None, m1_p=None, m2_p=None, out=None,
            n_sub=None):
        """Run the loop once; records given here replace the prepared ones (batch variants).

        Parameters
        ----------
        rng : numpy.random.Generator
            Seeded generator of the run's noise.
        rig_p, plant, m1_p, m2_p : optional
            Replacements for the rig record, the plant tuple, the p1 and p2 meter records.
        out : tuple, optional
            ``(log, xlog, mlog)`` arrays to fill (reused between runs of a batch).
        n_sub : int, optional
            Actuator substeps per control period, >= 1 (default the prepared
            :attr:`n_sub`).

        Returns
        -------
        FlowLogs
            :data:`FLOW_LOG` records, plant states, the position and the flow
            controller's memory records, and the number of rows written.
        """
        if out is None:
            out = self.empty_logs()
        log, xlog, mlog, fmlog = out
        rows = self.kernels.simulate_flow_arrays(
            self.rig_p if rig_p is None else rig_p, self.rig_tab, self.rig_fl,
            self.plant if plant is None else plant, self.pos_p, self.sens_p, self.fc_p,
            self.fc_tab, self.fc_use, self.pred_p, self.m1_p if m1_p is None else m1_p,
            self.m2_p if m2_p is None else m2_p, self.mf_p, self.setpoint, self.speed,
            self.supply, self.faults, self.x0.copy(), self.q0, self.cm0.copy(), self.fm0.copy(),
            READINGS.empty(1), rng, self.n_sub if n_sub is None else n_sub, self.fc_every,
            self.mf_every, self.log_every, self.ts, log, xlog, mlog, fmlog)
        return FlowLogs(log, xlog, mlog, fmlog, int(rows))

    def empty_logs(self):
        """Fresh ``(log, xlog, mlog, fmlog)`` arrays of :attr:`n_log` rows."""
        n = self.n_log
        return (FLOW_LOG.uninitialized(n), np.empty((n, self.x0.size)),
                self.memory_block.uninitialized(n), self.flow_memory_block.uninitialized(n))


def prepare_flow_run(rig, controller, setpoint, duration, *, speed=1.0, supply=0.0, faults=(),
                     seed=0, instruments=None, actuator=None,
                     position_controller=default_position_controller, angle_sensor=None,
                     n_sub=10, log_interval=0.01, theta0=None) -> FlowRun:
    """Validate a flow-loop configuration and build the kernel records (see simulate_flow)."""
    if not isinstance(rig, PipeLoop):
        raise TypeError("rig must be a valvelib.PipeLoop")
    duration = float(check_positive(duration, "duration", "s"))
    seed = check_int_at_least(seed, "seed", 0)
    n_sub = check_int_at_least(n_sub, "n_sub", 1)
    actuator = as_plant(None).installed_actuator() if actuator is None else actuator
    pos = as_position_controller(position_controller)
    kernels = flow_kernels(actuator, pos, controller)
    retain_freed_heap()  # the next run reuses this one's freed logs, without page faults
    sensor = getattr(pos, "angle_sensor", None) if angle_sensor is None else angle_sensor
    sensor = AngleSensor() if sensor is None else sensor
    ts = pos.Ts
    fc_every = controller.sample_time / ts
    if abs(fc_every - round(fc_every)) > 1e-9 or round(fc_every) < 1:
        raise ValueError(f"controller.sample_time must be a whole multiple of the position "
                         f"loop's Ts = {ts:g} s (got {controller.sample_time:g} s)")
    fc_every = int(round(fc_every))
    log_interval = float(check_positive(log_interval, "log_interval", "s"))
    log_every = max(1, int(round(log_interval / ts)))
    if instruments is None:
        instruments = rig.calibrate_instruments(seed_streams(seed)[0])
    if not isinstance(instruments, RigInstruments):
        raise TypeError("instruments must be a valvelib.rigs.pipe_loop.RigInstruments")
    mf_every = max(1, int(round(1.0 / (instruments.flow.sample_rate * ts))))
    n = int(round(duration / ts)) + 1
    t = np.arange(n) * ts
    sp = _per_period(setpoint, t, "setpoint", lo=0.0)
    spd = _per_period(speed, t, "speed", lo=0.0)
    if np.any(spd > 1.5):
        raise ValueError("speed must be within [0, 1.5] (relative pump speed)")
    sup = _per_period(supply, t, "supply")
    if sup[0] != 0.0:
        raise ValueError(f"supply must start at 0 Pa, the loop's own pressures (got "
                         f"{sup[0]:g} Pa at t = 0; a change of it is a disturbance)")
    if np.any(np.abs(sup) > rig.static_pressure):
        raise ValueError(f"supply must stay within ±static_pressure = "
                         f"±{rig.static_pressure:g} Pa (got {np.abs(sup).max():g} Pa)")
    fault_list = tuple(faults)
    for f in fault_list:
        if not isinstance(f, MeterFault):
            raise TypeError("faults must be MeterFault instances")
    fault_arr = (FAULT_ROW.stack([f.as_row(rig.flow.span_lo if f.meter == "flow"
                                           else rig.pressure.span_lo) for f in fault_list])
                 if fault_list else FAULT_ROW.empty(0))
    if theta0 is None:
        # the controller's own estimate of the opening for the first set point
        theta0 = angle_of_opening(controller.opening_estimate(float(sp[0])))
    theta0 = float(np.clip(check_finite(theta0, "theta0"), actuator.theta_min,
                           actuator.theta_max))
    op = rig.steady_state(opening_of_angle(theta0), float(spd[0]))
    x0, _ = actuator.holding_state(theta0, op.dp)
    params = {
        "rig": _rig_dict(rig), "flow_controller": controller.as_dict(),
        "position_controller": pos.as_dict(), "actuator": actuator.as_dict(),
        "faults": [f.as_dict() for f in fault_list], "seed": seed, "duration": duration,
        "Ts": ts, "n_sub": n_sub, "theta0": theta0, "full_scale_flow": rig.full_scale_flow(),
        "instruments": {k: _inst_dict(getattr(instruments, k)) for k in ("p1", "p2", "flow")},
    }
    run = FlowRun(
        kernels=kernels, rig_p=rig.params(), rig_tab=rig.cv_table(), rig_fl=rig.fl_table(),
        plant=actuator.plant(),
        pos_p=pos.params(), sens_p=sensor.params(), fc_p=controller.params(),
        fc_tab=controller.cv_table(), fc_use=controller.readings_mask(),
        pred_p=PREDICTION.pack(dp_zero=controller.dp_zero, sg=controller.specific_gravity),
        m1_p=instruments.p1.params(),
        m2_p=instruments.p2.params(), mf_p=instruments.flow.params(), setpoint=sp, speed=spd,
        supply=sup, faults=fault_arr, x0=np.ascontiguousarray(x0, dtype=np.float64), q0=float(op.q),
        cm0=pos.initial_memory(), fm0=controller.initial_memory(theta0),
        memory_block=pos.MEMORY, signals=pos.signals(),
        flow_memory_block=controller.MEMORY, flow_signals=controller.signals(),
        flag_names=tuple(controller.flag_names), actuator=actuator, n_sub=n_sub,
        fc_every=fc_every, mf_every=mf_every,
        log_every=log_every, ts=ts, theta0=theta0, params=params,
    )
    return run


def _inst_dict(inst: Instrument) -> dict:
    return {"name": inst.name, "span_lo": inst.span_lo, "span_hi": inst.span_hi,
            "accuracy": inst.accuracy, "accuracy_basis": inst.accuracy_basis,
            "noise_std": inst.noise_std, "resolution": inst.resolution,
            "sample_rate": inst.sample_rate, "damping": inst.damping,
            "gain_error": inst.gain_error,
            "offset_error": inst.offset_error}


def _rig_dict(rig: PipeLoop) -> dict:
    out = {}
    for k in rig.__dataclass_fields__:
        v = getattr(rig, k)
        if k == "valve_cv":
            out[k] = v.as_dict()
        elif isinstance(v, Instrument):
            out[k] = v.name
        else:
            out[k] = v
    return out


def flow_error_columns(log: np.ndarray) -> dict:
    """Prediction errors of the rows where the flow meter reported (for batch studies).

    Parameters
    ----------
    log : numpy.ndarray
        :data:`FLOW_LOG` records (the written rows).

    Returns
    -------
    dict
        ``{"t", "q_meter", "q_pred", "dp", "error_pct_reading", "flags"}`` arrays; the
        error is (Q̂ − Q_meter)/Q_meter·100 with Q̂ averaged over the meter's window [%].
    """
    rows = log[log["meter_new"] > 0.5]
    qm = rows["q_meter"]
    with np.errstate(divide="ignore", invalid="ignore"):
        err = np.where(qm > 0, (rows["q_pred_win"] - qm) / qm * 100.0, np.nan)
    return {"t": rows["t"], "q_meter": qm, "q_pred": rows["q_pred_win"],
            "dp": rows["dp_meas_win"], "error_pct_reading": err,
            "flags": rows["flags"].astype(np.int64)}


def simulate_flow(rig, controller, setpoint, duration, *, speed=1.0, supply=0.0, faults=(),
                  seed=0, instruments=None, actuator=None,
                  position_controller=default_position_controller, angle_sensor=None,
                  n_sub=10, log_interval=0.01, theta0=None, scenario="") -> "FlowResult":
    """Simulate the flow loop (see the module docstring for what runs each period).

    Parameters
    ----------
    rig : PipeLoop
        The virtual loop (its valve's TRUE Cv drives the hydraulics).
    controller : FlowController
        The flow controller (with the FITTED Cv; see
        :func:`~valvelib.sim.commissioning.setup_flow_loop`), e.g. the
        :class:`~valvelib.controllers.sensorless.SensorlessFlowController`.
    setpoint : float, callable or (times, values)
        Flow set point [m³/s], >= 0: a constant, f(t), or a piecewise-linear table
        (repeat a time for a step).
    duration : float
        Simulated time [s], > 0.
    speed : float, callable or (times, values)
        Relative pump speed [-], 0-1.5 (disturbances).
    supply : float, callable or (times, values)
        Change of the supply pressure at the pump suction [Pa] (a header's or a tank
        head's change, the return tank's pressure held): 0 at t = 0, within
        ±``rig.static_pressure`` (disturbances).
    faults : sequence of MeterFault
        Instrument faults to inject.
    seed : int
        Seed, >= 0: the instruments' calibration (if ``instruments`` is None) and all noise.
    instruments : RigInstruments, optional
        Calibrated meters (default: drawn from ``seed`` as
        :func:`~valvelib.sim.commissioning.setup_flow_loop` does).
    actuator : ValveActuator, optional
        The valve's actuator, the plant (default ``Plant().installed_actuator()``: the
        virtual DN100 valve with its TRUE friction).
    position_controller : PositionController or callable
        Disk-angle controller, or a factory of it (default
        :func:`~valvelib.sim.commissioning.default_position_controller`, called: the SMC on
        the commissioned model of the paper's valve).
    angle_sensor : AngleSensor, optional
        Encoder (default the position controller's).
    n_sub : int
        Actuator substeps per control period, >= 1.
    log_interval : float
        Interval of the logged samples [s] (rounded to whole control periods).
    theta0 : float, optional
        Initial disk angle [rad] (default: the opening at which the rig passes the
        initial set point; the loop starts in that steady state).
    scenario : str
        Scenario name stored in the result.

    Returns
    -------
    FlowResult

    Raises
    ------
    ValueError
        Negative or non-finite set point, duration <= 0, a flow-controller sample time
        that is not a multiple of the position loop's Ts, speed outside [0, 1.5], a
        supply pressure that does not start at 0 Pa.

    Examples
    --------
    >>> from valvelib.models.logistic import PAPER_CV
    >>> from valvelib.sim.commissioning import setup_flow_loop
    >>> rig = PipeLoop()
    >>> fc, inst = setup_flow_loop(rig, PAPER_CV, seed=1)
    >>> res = simulate_flow(rig, fc, 0.012, 2.0, seed=1, instruments=inst)
    >>> bool(abs(res["flow/true"][-1] / 0.012 - 1) < 0.03)
    True
    """
    run = prepare_flow_run(rig, controller, setpoint, duration, speed=speed, supply=supply,
                           faults=faults, seed=seed, instruments=instruments, actuator=actuator,
                           position_controller=position_controller, angle_sensor=angle_sensor,
                           n_sub=n_sub, log_interval=log_interval, theta0=theta0)
    rng = seed_streams(run.params["seed"])[2]
    logs = run.run(rng)
    params = dict(run.params, scenario=scenario, valvelib_version=__version__,
                  full_scale_flow=rig.full_scale_flow(),
                  pressure_span=rig.pressure.span, flow_meter_accuracy=rig.flow.accuracy)
    return FlowResult.from_logs(logs, run, params, scenario)


# --------------------------------------------------------------------------- result
_SIGNALS = (
    ("position/theta_ref", "theta_ref", "rad", "angle reference (flow controller)"),
    ("position/theta_measured", "theta_meas", "rad", "encoder reading"),
    ("control/tau", "tau", "N·m", "torque command"),
    ("flow/true", "q", "m³/s", "true flow (rig)"),
    ("flow/measured", "q_meter", "m³/s", "flow meter (verification only)"),
    ("flow/predicted", "q_pred", "m³/s", "Eq. 4 prediction"),
    ("flow/predicted_window", "q_pred_win", "m³/s", "Eq. 4 prediction, flow-meter window"),
    ("flow/setpoint", "q_ref", "m³/s", "flow set point"),
    ("pressure/p1", "p1_meas", "Pa", "p1 reading (gauge)"),
    ("pressure/p2", "p2_meas", "Pa", "p2 reading (gauge)"),
    ("pressure/dp_window", "dp_meas_win", "Pa", "measured Δp, flow-meter window"),
    ("pressure/p1_true", "p1", "Pa", "true p1 (gauge)"),
    ("pressure/p2_true", "p2", "Pa", "true p2 (gauge)"),
    ("pressure/dp_true", "dp", "Pa", "true valve Δp"),
    ("pump/speed", "speed", "1", "relative pump speed"),
    ("supply/pressure", "supply", "Pa", "change of the supply pressure at the pump suction"),
)

#: Flags that make a sample unfit for judging Eq. 4 (instrument faults, Δp, choking).
INVALID_FOR_EQ4 = ("pressure_nan", "pressure_frozen", "pressure_dropout", "pressure_drift",
                   "dp_low", "reverse_flow", "choked", "angle_invalid", "setpoint_invalid")


@njit(cache=True, nogil=True)
def eq4_comparisons(t, meter_new, q_meter, q_pred, dp, invalid, skip, dp_min, window, ok):
    """Which logged rows are valid comparisons of Eq. 4 with the flow meter, into ``ok``.

    A row is one when the meter reported there (``meter_new``), at ``t >= skip`` [s], its
    reading ``q_meter`` > 0 and the window's prediction ``q_pred`` finite [m³/s], the
    window's measured Δp ``dp`` >= ``dp_min`` [Pa], and no row of the meter's last
    ``window`` rows is ``invalid`` (a flag of :data:`INVALID_FOR_EQ4`). The one definition
    of the valid region: :meth:`FlowResult.prediction_errors` and the batch metrics of
    :mod:`valvelib.studies.montecarlo` both select their samples with it.
    """
    for i in range(t.size):
        good = (meter_new[i] and t[i] >= skip and q_meter[i] > 0.0 and dp[i] >= dp_min
                and math.isfinite(q_pred[i]))
        if good:
            for j in range(max(0, i - window + 1), i + 1):
                if invalid[j]:
                    good = False
                    break
        ok[i] = good


def invalid_mask(flag_names) -> int:
    """Bit mask of the flags of :data:`INVALID_FOR_EQ4` in a controller's flag word
    (bit k is ``flag_names[k]``)."""
    return sum(1 << k for k, name in enumerate(flag_names) if name in INVALID_FOR_EQ4)


@dataclass
class FlowResult(RunResult):
    """Result of a flow-loop run (a :class:`~valvelib.core.results.RunResult`).

    Signals (one sample per ``log_interval``): ``position/theta``, ``theta_ref``,
    ``theta_measured``, ``omega`` [rad, rad/s]; ``control/tau`` [N·m], ``control/s`` [rad/s];
    ``friction/torque`` [N·m], ``friction/z``, ``friction/z_hat`` [rad]; ``flow/true`` (the
    rig's truth), ``flow/measured`` (flow meter), ``flow/predicted`` (Eq. 4 from the
    instantaneous readings), ``flow/predicted_window`` (the same averaged over the flow
    meter's window), ``flow/setpoint`` [m³/s]; ``pressure/p1``, ``p2`` (readings),
    ``dp_window``, ``p1_true``, ``p2_true``, ``dp_true`` [Pa]; ``pump/speed`` [-]; and the
    flow controller's own signals (its ``signals()``; the sensorless controller's
    ``flow/estimate`` (its filtered Q̂), ``pressure/dp`` (its filtered Δp),
    ``pressure/dp_predicted``, ``pressure/drift_residual`` [Pa], ``valve/opening_ref`` [%],
    ``valve/cv_required`` [US Cv]). Flags: one per name of the controller's
    ``flag_names`` (raised by the controller from what it measures) plus ``rig_choked``
    (the rig's truth) and ``meter_sample`` (rows where the
    flow meter reported, used for the verification statistics).
    """

    @classmethod
    def from_logs(cls, logs: FlowLogs, run, params: dict, scenario: str = "") -> "FlowResult":
        """Build the result from the kernel's logs (:meth:`FlowRun.run`; the rows written)."""
        log, xlog, mlog, fmlog, _ = logs.written()
        res = cls(time=np.ascontiguousarray(log["t"]), params=params, scenario=scenario)
        add_plant_signals(res, run.actuator, xlog, log["friction"])
        for path, col, unit, label in _SIGNALS:
            res.add_signal(path, np.ascontiguousarray(log[col]), unit, label)
        for fld, (path, unit, label) in run.flow_signals.items():
            res.add_signal(path, np.ascontiguousarray(fmlog[fld]), unit, label)
        for fld, (path, unit, label) in run.signals.items():
            res.add_signal(path, np.ascontiguousarray(mlog[fld]), unit, label)
        for name, arr in decode_flags(log["flags"], run.flag_names).items():
            res.flags[name] = arr
        res.flags["rig_choked"] = log["rig_choked"] > 0.5
        res.flags["meter_sample"] = log["meter_new"] > 0.5
        return res

    @property
    def full_scale(self) -> float:
        """Top of the loop's range (valve fully open, rated speed) [m³/s]."""
        return float(self.params["full_scale_flow"])

    def fault_flags(self) -> list[str]:
        """Raised flags, without the bookkeeping ones (``meter_sample``, ``holding``)."""
        return [f for f in self.raised_flags() if f not in ("meter_sample",)]

    def prediction_errors(self, dp_min_fraction: float = 0.1, skip: float = 0.5,
                          average: float = 1.0, predicted=None) -> dict:
        """Predicted vs measured flow, both averaged over the same ``average`` seconds.

        The flow meter reports every 100 ms the mean flow of its window, and the prediction
        is averaged over the same windows; ``average`` groups consecutive readings into
        blocks (1 s: ten readings, the damping a flow meter's display applies) so that the
        comparison is not dominated by the reference meter's own noise (at 10 % of the
        loop's range its 2.8e-5 m³/s RMS per reading is 1.1 % of the reading).
        ``average`` <= 0.1 s compares single readings.

        Parameters
        ----------
        dp_min_fraction : float
            The valid region is Δp >= this fraction of the pressure meters' span [-] (by
            the MEASURED Δp).
        skip : float
            Start-up time left out [s].
        average : float
            Averaging time of each comparison [s], > 0.
        predicted : array_like, optional
            Another prediction of every logged sample, in place of the run's
            ``flow/predicted_window`` (e.g. the same readings through another Cv model)
            [m³/s].

        Returns
        -------
        dict
            Arrays per block ``t`` (its end) [s], ``q_meter``, ``q_pred`` [m³/s], ``dp``
            (measured) [Pa], ``pct_reading``, ``pct_full_scale`` [%], boolean ``valid``
            (every reading of the block valid: Δp high enough and no flag of
            :data:`INVALID_FOR_EQ4` raised by the controller in its window).
        """
        average = float(check_positive(average, "average", "s"))
        q_window = self["flow/predicted_window"]
        if predicted is not None:
            predicted = np.asarray(predicted, dtype=float)
            if predicted.shape != q_window.shape:
                raise ValueError(f"predicted must have one value per logged sample, shape "
                                 f"{q_window.shape} (got {predicted.shape})")
            q_window = predicted
        m = self.flags["meter_sample"] & (self.time >= skip)
        bad = np.zeros_like(m)
        for f in INVALID_FOR_EQ4:
            if f in self.flags:
                bad |= self.flags[f]
        dt = self.time[1] - self.time[0] if self.time.size > 1 else 0.1
        # a fault anywhere in the meter's 100 ms window invalidates the sample
        ok = np.empty_like(m)
        eq4_comparisons(self.time, self.flags["meter_sample"], self["flow/measured"],
                        q_window, self["pressure/dp_window"], bad,
                        float(skip), dp_min_fraction * float(self.params["pressure_span"]),
                        max(1, int(round(0.1 / dt))), ok)
        qm = self["flow/measured"][m]
        qp = q_window[m]
        dp = self["pressure/dp_window"][m]
        ok = ok[m]
        k = max(1, int(round(average / 0.1)))
        nb = qm.size // k
        cut = nb * k
        t = self.time[m][:cut].reshape(nb, k)[:, -1] if nb else np.empty(0)
        qm, qp, dp = (a[:cut].reshape(nb, k).mean(axis=1) for a in (qm, qp, dp))
        valid = ok[:cut].reshape(nb, k).all(axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            pr = np.where(qm > 0, (qp - qm) / qm * 100.0, np.nan)
        pfs = (qp - qm) / self.full_scale * 100.0
        return {"t": t, "q_meter": qm, "q_pred": qp, "dp": dp, "pct_reading": pr,
                "pct_full_scale": pfs, "valid": valid & np.isfinite(pr)}

    def error_statistics(self, dp_min_fraction: float = 0.1, skip: float = 0.5,
                         average: float = 1.0,
                         ranges=((0, 20), (20, 40), (40, 60), (60, 80), (80, 101))) -> dict:
        """Error statistics of the prediction, overall and per operating range.

        Parameters
        ----------
        dp_min_fraction : float
            Valid region: Δp >= this fraction of the meters' span [-].
        skip : float
            Start-up time left out [s].
        average : float
            Averaging time of each comparison [s] (:meth:`prediction_errors`).
        ranges : sequence of (lo, hi)
            Operating ranges in % of full-scale flow (by the flow meter's reading).

        Returns
        -------
        dict
            ``n_valid``, ``rmse_pct_of_reading``, ``max_abs_error_pct_of_reading``,
            ``rmse_pct_of_full_scale``, ``max_abs_error_pct_of_full_scale`` over the valid
            region; ``all_samples`` the same over every non-faulty sample regardless of Δp;
            ``ranges``: one dict per range (``n``, ``rmse_pct_of_reading``,
            ``max_abs_pct_of_reading``, ``rmse_pct_of_full_scale``, ``mean_dp``) [%, Pa].
        """
        e = self.prediction_errors(dp_min_fraction, skip, average)
        v = e["valid"]

        def stats(mask):
            if not np.any(mask):
                return {"n": 0, "rmse_pct_of_reading": math.nan,
                        "max_abs_error_pct_of_reading": math.nan,
                        "rmse_pct_of_full_scale": math.nan,
                        "max_abs_error_pct_of_full_scale": math.nan, "mean_dp": math.nan}
            r, f = e["pct_reading"][mask], e["pct_full_scale"][mask]
            return {"n": int(mask.sum()), "rmse_pct_of_reading": float(np.sqrt(np.mean(r**2))),
                    "max_abs_error_pct_of_reading": float(np.max(np.abs(r))),
                    "rmse_pct_of_full_scale": float(np.sqrt(np.mean(f**2))),
                    "max_abs_error_pct_of_full_scale": float(np.max(np.abs(f))),
                    "mean_dp": float(np.mean(e["dp"][mask]))}

        overall = stats(v)
        unflagged = np.isfinite(e["pct_reading"]) & (e["q_meter"] > 0)
        q_pct = e["q_meter"] / self.full_scale * 100.0
        per_range = {}
        for lo, hi in ranges:
            mask = unflagged & (q_pct >= lo) & (q_pct < hi)
            s = stats(mask)
            s["n_valid"] = int(np.sum(mask & v))
            per_range[f"{lo}-{min(hi, 100)} %"] = s
        return {"n_valid": overall.pop("n"), **overall, "all_samples": stats(unflagged),
                "ranges": per_range}

    def control_metrics(self, tolerance: float = 0.02) -> dict:
        """How well the TRUE flow follows the set point.

        Parameters
        ----------
        tolerance : float
            Settling band as a fraction of the full-scale flow [-].

        Returns
        -------
        dict
            ``steps``: per set-point step, ``time`` [s], ``setpoint`` [m³/s],
            ``settling_time`` [s] (NaN if never inside the band before the next step),
            ``final_error_pct_fs`` [%]; ``rms_error_pct_fs`` over the run [%].
        """
        t, q, sp = self.time, self["flow/true"], self["flow/setpoint"]
        fs = self.full_scale
        # steps: jumps of more than 1 % of full scale between two samples (a ramp moves less)
        jumps = np.nonzero(np.abs(np.diff(sp)) > 0.01 * fs)[0] + 1
        bounds = [0] + [int(i) for i in jumps] + [t.size]
        steps = []
        for a, b in zip(bounds[:-1], bounds[1:], strict=True):
            if b - a < 2:
                continue
            err = np.abs(q[a:b] - sp[a:b])
            inside = err <= tolerance * fs
            settle = math.nan
            if inside[-1]:
                out_idx = np.nonzero(~inside)[0]
                settle = float(t[a + out_idx[-1] + 1] - t[a]) if out_idx.size else 0.0
            steps.append({"time": float(t[a]), "setpoint": float(sp[a]),
                          "settling_time": settle,
                          "final_error_pct_fs": float((q[b - 1] - sp[b - 1]) / fs * 100.0)})
        return {"steps": steps,
                "rms_error_pct_fs": float(np.sqrt(np.mean((q - sp) ** 2)) / fs * 100.0)}

    def dynamics(self, tolerance: float = 0.02, basis: str = "setpoint",
                 reference: str = "setpoint") -> dict:
        """Start-up, set-point steps and pump-speed disturbances of the TRUE flow.

        The conventions (band, settling time, overshoot, recovery, IAE) are those of
        :mod:`valvelib.analysis.loop_performance`.

        Parameters
        ----------
        tolerance : float
            Half-width of the settling band, fraction of its reference [-].
        basis : {"setpoint", "range"}
            What the band's half-width is a fraction of: the set point (default) or the
            loop's range.
        reference : {"setpoint", "final"}
            What the band is centred on: the set point (default) or the flow's final
            value in each window (the dynamics without the steady error).

        Returns
        -------
        dict
            ``startup`` (a :class:`~valvelib.analysis.loop_performance.StepResponse`),
            ``steps`` (list of them), ``disturbances`` (list of
            :class:`~valvelib.analysis.loop_performance.DisturbanceResponse`, from
            ``pump/speed``) and ``supply_disturbances`` (the same, from
            ``supply/pressure``; empty for a run without that signal).
        """
        args = (self.time, self["flow/true"], self["flow/setpoint"])
        kw = {"full_scale": self.full_scale, "tolerance": tolerance, "basis": basis,
              "reference": reference}
        speed = self["pump/speed"]
        supply = self["supply/pressure"] if "supply/pressure" in self.signals \
            else np.zeros_like(speed)
        # a start-up ends at the first move of either disturbance
        moved = (np.abs(speed - speed[0]) > 0) | (np.abs(supply - supply[0]) > 0)
        return {"startup": startup_response(*args, disturbance=moved.astype(float), **kw),
                "steps": step_responses(*args, **kw),
                "disturbances": disturbance_responses(*args, speed, **kw),
                "supply_disturbances": disturbance_responses(*args, supply, **kw)}

    def plot(self, title: str | None = None):
        """The verification figure (:func:`valvelib.plots.flow.plot_flow_verification`), or
        for a run that raised fault flags the fault figure (``plot_fault_run``) → Figure."""
        faulty = [f for f in self.fault_flags() if f != "holding"]
        return figure("plot_fault_run" if faulty else "plot_flow_verification", self, title)

    def metrics(self) -> dict:
        """Summary for tables and the CLI: prediction errors, tracking, raised flags."""
        es = self.error_statistics()
        cm = self.control_metrics()
        return {
            "rmse_pct_of_reading": es["rmse_pct_of_reading"],
            "max_abs_error_pct_of_reading": es["max_abs_error_pct_of_reading"],
            "rmse_pct_of_full_scale": es["rmse_pct_of_full_scale"],
            "n_valid": es["n_valid"],
            "tracking_rms_pct_fs": cm["rms_error_pct_fs"],
            "final_error_pct_fs": cm["steps"][-1]["final_error_pct_fs"] if cm["steps"]
            else math.nan,
            "flags": self.fault_flags(),
        }



