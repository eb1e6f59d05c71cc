"""The sampled-data engine of the disk-angle loop (the part python-control lacks).

python-control's ``interconnect`` does not mix continuous- and discrete-time
systems (python-control issue 936), yet a real positioner is exactly that: a
discrete controller (sample time Ts, default 1 ms) whose torque command is held
between samples, driving the continuous valve actuator. This module simulates
that loop:

* each control period the encoder (:class:`~valvelib.models.instruments.AngleSensor`)
  samples the true angle, the controller (any
  :class:`~valvelib.controllers.position.PositionController`) computes the torque
  command from the reading and the reference only;
* the command is held (zero-order hold) while the plant advances ``n_sub``
  substeps of ``Ts/n_sub`` (the actuator's ``actuator_advance``, with its friction
  model's own step: for LuGre the exact solution of Eq. 6).

The whole loop runs in one numba kernel, compiled for the plant's friction model and
the controller's class (:func:`loop_kernels`, from the template
:mod:`valvelib.sim._position_kernels`); the dataclasses hand it their parameter records
(``params()``, ``plant()``). Its ``position_loop_period`` is the building block (one
control period) of engines that nest the position loop, such as the flow loop.

:func:`closed_loop_nlsys` and :func:`simulate_continuous` build and simulate the
continuous-time equivalent loop with python-control (``ct.interconnect`` +
``ct.input_output_response``); at small Ts the two agree (see the tests).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .._version import __version__
from ..controllers.position import PositionController
from ..controllers.references import Reference, sample_reference
from ..core.blocks import Block, fields
from ..core.kernels import specialise
from ..core.memory import retain_freed_heap
from ..core.plotting import figure
from ..core.results import RunResult
from ..core.validate import check_finite, check_int_at_least, check_positive
from ..models.actuator import ValveActuator

__all__ = [
    "PositionResult",
    "POSITION_LOG",
    "simulate",
    "loop_kernels",
    "loop_kernels_for",
    "add_plant_signals",
    "check_loop",
    "closed_loop_nlsys",
    "simulate_continuous",
]

#: Log record of the position engine, one per control period (beside the plant state and
#: the controller's memory record).
POSITION_LOG = Block("position-loop log", fields("""
    tau       N·m  torque command held over the period
    y         rad  encoder reading (NaN in a dropout)
    friction  N·m  friction torque at the sample
    e         rad  measured error θ_m − θ_ref
"""))


# =====================================================================================
# Kernels
# =====================================================================================
@lru_cache(maxsize=None)
def loop_kernels_for(friction_type, controller_type):
    """The position-loop kernels for a friction model class and a controller class (cached)."""
    plant = ValveActuator.kernels_for(friction_type)
    return specialise("valvelib.sim._position_kernels",
                      plant_advance=plant.actuator_advance_with,
                      plant_constants=plant.actuator_step_constants,
                      plant_friction=plant.actuator_friction,
                      controller_update=controller_type.update)


def loop_kernels(actuator, controller):
    """The position-loop kernels compiled for this plant's friction model and controller.

    The module :func:`valvelib.core.kernels.specialise` makes of
    :mod:`valvelib.sim._position_kernels`: ``position_loop_period`` and
    ``run_position_loop``.
    """
    check_loop(actuator, controller)
    return loop_kernels_for(type(actuator.friction), type(controller))


# =====================================================================================
# Result
# =====================================================================================
@dataclass
class PositionResult(RunResult):
    """Result of a position-loop run (a :class:`~valvelib.core.results.RunResult`).

    Signals (sampled at the control instants t_k = k·Ts): ``position/theta`` (true
    angle), ``position/theta_ref``, ``position/theta_measured`` (encoder; NaN in a
    dropout), ``position/omega``, ``position/omega_hat`` (controller's estimate),
    ``friction/z``, ``friction/torque`` (LuGre, Eq. 5), ``control/tau`` (command),
    ``control/tau_drive``, ``control/e`` (θ_m − θ_ref as the controller saw it),
    ``pressure/dp``; the SMC adds ``control/s`` (sliding variable) and, with
    compensation, ``friction/z_hat`` and ``friction/torque_hat`` (observer).
    Flags: ``measurement_invalid``, ``torque_saturated``, ``end_stop_contact``.
    """

    @property
    def theta(self) -> np.ndarray:
        """True disk angle [rad]."""
        return self["position/theta"]

    @property
    def reference(self) -> np.ndarray:
        """Angle reference [rad]."""
        return self["position/theta_ref"]

    @property
    def error(self) -> np.ndarray:
        """Tracking error θ − θ_ref of the true angle [rad]."""
        return self.theta - self.reference

    @property
    def angle(self) -> np.ndarray:
        """True disk angle [rad] (same as :attr:`theta`)."""
        return self.theta

    @property
    def omega(self) -> np.ndarray:
        """Disk velocity [rad/s]."""
        return self["position/omega"]

    @property
    def z(self) -> np.ndarray:
        """Bristle deflection of the plant's LuGre friction [rad]."""
        return self["friction/z"]

    @property
    def z_hat(self):
        """Observer's bristle estimate [rad], or None without friction compensation."""
        sig = self.signals.get("friction/z_hat")
        return None if sig is None else sig.values

    @property
    def torque_command(self) -> np.ndarray:
        """Controller's torque command [N·m]."""
        return self["control/tau"]

    @property
    def friction_torque(self) -> np.ndarray:
        """LuGre friction torque of the plant, Eq. 5 [N·m]."""
        return self["friction/torque"]

    @property
    def sliding_variable(self):
        """SMC sliding variable s = ė + λ·e [rad/s], or None for a PID."""
        sig = self.signals.get("control/s")
        return None if sig is None else sig.values

    def plot(self, title: str = ""):
        """Angle, reference, error, command (:func:`valvelib.plots.position.plot_tracking`)."""
        label = self.params.get("controller", {}).get("controller", "run")
        return figure("plot_tracking", {label: self}, title=title or self.scenario)

    def metrics(self, skip: float = 0.0, slip_velocity: float = 0.05,
                hold_after: float = 3.0) -> dict:
        """Performance metrics of the run (evaluated on the TRUE angle).

        Parameters
        ----------
        skip : float
            Initial time excluded from ``tracking_rms``, ``max_abs_error``,
            ``control_effort`` and ``chattering`` (the start-up transient), >= 0 [s].

        Returns
        -------
        dict
            ``rise_time`` [s] (10 % → 90 % of the first step; NaN without a step or if
            never reached), ``overshoot`` [% of the step], ``settling_time`` [s] (2 % band),
            ``steady_state_error`` [rad] (mean |θ − θ_ref| over the last 10 % of the
            first plateau, or of the run without a step), ``steady_state_p2p`` [rad]
            (peak-to-peak error there: hunting), ``tracking_rms`` [rad],
            ``max_abs_error`` [rad], ``control_effort`` [N·m] (RMS command),
            ``chattering`` [N·m] (RMS of the command's sample-to-sample change),
            ``saturated_fraction`` [1], ``invalid_samples`` [1], ``slip_events`` [1]
            (times |ω| rose above ``slip_velocity`` after ``skip``: stick-slip hunting
            shows as repeated events at a constant reference); the hold metrics over the
            run's final constant reference from ``hold_after`` seconds into it (NaN if
            there is none that long): ``hold_p2p`` [rad] (peak-to-peak of the true
            angle), ``hold_p2p_counts`` [1] (the same in encoder counts),
            ``hold_slips`` [1] (slip events there) and ``hold_error`` [rad] (largest
            |θ − θ_ref| there).
        """
        t, e = self.time, self.error
        tau = self["control/tau"]
        step = self.params.get("step_info")
        plateau_end = float(self.params.get("plateau_end", t[-1]))
        nan = float("nan")
        rise = over = settle = nan
        if step is not None:
            t0, a0, a1 = step
            amp = a1 - a0
            win = (t >= t0) & (t <= plateau_end)
            if amp != 0 and np.any(win):
                tw, yw = t[win], (self.theta[win] - a0) / amp
                i10, i90 = np.argmax(yw >= 0.1), np.argmax(yw >= 0.9)
                if yw[i10] >= 0.1 and yw[i90] >= 0.9:
                    rise = float(tw[i90] - tw[i10])
                over = float(max(0.0, (np.max(yw) - 1.0) * 100.0))
                outside = np.abs(yw - 1.0) > 0.02
                if not outside[-1]:
                    last = np.nonzero(outside)[0]
                    settle = float(tw[last[-1] + 1] - t0) if last.size else 0.0
            t_start = float(t0)
        else:
            t_start = float(t[0])
        ss = (t >= plateau_end - 0.1 * (plateau_end - t_start)) & (t <= plateau_end)
        if not np.any(ss):
            ss = t >= t[-1]
        m = t >= float(skip)
        if not np.any(m):
            m = np.ones_like(t, dtype=bool)
        dtau = np.diff(tau[m]) if np.count_nonzero(m) > 1 else np.zeros(1)
        moving = np.abs(self["position/omega"][m]) > slip_velocity
        slips = int(np.count_nonzero(moving[1:] & ~moving[:-1]))
        hold = self.hold_metrics(slip_velocity, hold_after)
        return {
            "rise_time": rise,
            "overshoot": over,
            "settling_time": settle,
            "steady_state_error": float(np.mean(np.abs(e[ss]))),
            "steady_state_p2p": float(np.ptp(e[ss])),
            "tracking_rms": float(np.sqrt(np.mean(e[m] ** 2))),
            "max_abs_error": float(np.max(np.abs(e[m]))),
            "control_effort": float(np.sqrt(np.mean(tau[m] ** 2))),
            "chattering": float(np.sqrt(np.mean(dtau**2))),
            "saturated_fraction": float(np.mean(self.flags["torque_saturated"][m]))
            if "torque_saturated" in self.flags else nan,
            "invalid_samples": int(np.count_nonzero(self.flags.get("measurement_invalid", []))),
            "slip_events": slips,
            **hold,
        }

    def hold_metrics(self, slip_velocity: float = 0.05, hold_after: float = 3.0) -> dict:
        """Hunting at a held reference: see :meth:`metrics` (``hold_*`` entries)."""
        t, r = self.time, self.reference
        changed = np.nonzero(r != r[-1])[0]
        t_hold = t[changed[-1] + 1] if changed.size else t[0]
        win = t >= t_hold + hold_after
        nan = float("nan")
        if np.count_nonzero(win) < 2:
            return {"hold_p2p": nan, "hold_p2p_counts": nan, "hold_slips": nan,
                    "hold_error": nan}
        th = self.theta[win]
        moving = np.abs(self.omega[win]) > slip_velocity
        count = float(self.params.get("angle_sensor", {}).get("resolution", nan))
        p2p = float(np.ptp(th))
        return {"hold_p2p": p2p, "hold_p2p_counts": p2p / count if count > 0 else nan,
                "hold_slips": int(np.count_nonzero(moving[1:] & ~moving[:-1])),
                "hold_error": float(np.max(np.abs(th - r[win])))}


# =====================================================================================
# Input preparation
# =====================================================================================
def check_loop(actuator, controller):
    """Raise TypeError unless ``actuator`` is a ValveActuator and ``controller`` a
    :class:`~valvelib.controllers.position.PositionController` with its kernel and blocks."""
    if not isinstance(actuator, ValveActuator):
        raise TypeError("actuator must be a valvelib.ValveActuator")
    if not isinstance(controller, PositionController):
        raise TypeError("controller must be a valvelib.controllers.position.PositionController "
                        "(e.g. SlidingModeController, PIDController)")
    kind = type(controller).__name__
    if getattr(type(controller), "update", None) is None or controller.MEMORY is None:
        raise TypeError(f"controller {kind} defines no update kernel or MEMORY block")
    missing = [f for f in ("invalid", "saturated") if f not in controller.MEMORY]
    if missing:
        raise TypeError(f"controller {kind}: MEMORY lacks the common field(s) "
                        f"{', '.join(missing)} (include valvelib.controllers.position."
                        "COMMON_MEMORY)")


def _sample_dp(dp, t):
    """Δp per control period [Pa] from a float, a callable f(t) or an array."""
    if callable(dp):
        try:
            arr = np.asarray(dp(t), dtype=float)
            if arr.shape != t.shape:
                raise ValueError
        except (TypeError, ValueError):
            arr = np.array([float(dp(float(ti))) for ti in t])
    elif np.ndim(dp) == 0:
        arr = np.full_like(t, float(check_finite(dp, "dp")))
    else:
        arr = np.asarray(dp, dtype=float)
        if arr.shape != t.shape:
            raise ValueError(
                f"dp array must have one value per control period ({t.size}), got {arr.shape}"
            )
    check_finite(arr, "dp")
    return np.ascontiguousarray(arr, dtype=np.float64)


def _dropout_mask(dropouts, t):
    if dropouts is None:
        return np.zeros(t.shape, dtype=np.bool_)
    arr = np.asarray(dropouts)
    if arr.dtype == bool:
        if arr.shape != t.shape:
            raise ValueError(
                f"sensor_dropouts mask must have one entry per control period ({t.size})"
            )
        return np.ascontiguousarray(arr, dtype=np.bool_)
    mask = np.zeros(t.shape, dtype=np.bool_)
    for window in dropouts:
        if len(window) != 2:
            raise ValueError("sensor_dropouts must be (t_start, t_end) pairs [s] or a bool mask")
        a, b = (float(v) for v in check_finite(window, "sensor_dropouts"))
        if b < a:
            raise ValueError(f"sensor_dropouts window must have t_end >= t_start (got {window})")
        mask |= (t >= a) & (t < b)
    return mask


def _ref_params(reference, t_end):
    out = {}
    if isinstance(reference, Reference):
        out["reference"] = reference.as_dict()
        info = reference.step_info()
        if info is not None:
            out["step_info"] = [float(v) for v in info]
            t_sine = getattr(reference, "t_sine", None)
            out["plateau_end"] = float(t_sine) if t_sine is not None else float(t_end)
    elif np.ndim(reference) == 0 and not callable(reference):
        out["reference"] = {"kind": "constant", "angle": float(reference)}
    else:
        out["reference"] = {"kind": "callable" if callable(reference) else "array"}
    return out


# =====================================================================================
# The engine
# =====================================================================================
def simulate(
    actuator,
    controller,
    reference,
    duration,
    *,
    dp=0.0,
    n_sub=10,
    seed=0,
    theta0=None,
    angle_sensor=None,
    sensor_dropouts=None,
    scenario="",
):
    """Simulate the sampled-data disk-angle loop: discrete controller, held torque, actuator.

    Parameters
    ----------
    actuator : ValveActuator
        The plant (its ``friction`` is the TRUE friction, Eqs. 5-7).
    controller : SlidingModeController or PIDController
        The discrete controller; its ``Ts`` is the control period [s].
    reference : Reference, float, callable or array_like
        Angle reference [rad] (see :func:`valvelib.controllers.references.sample_reference`).
    duration : float
        Simulated time, > 0 [s]; ``round(duration/Ts) + 1`` samples from t = 0.
    dp : float, callable or array_like
        Pressure drop across the valve for the hydrodynamic torque [Pa]: a constant,
        ``f(t)`` sampled each period, or one value per period; held over the period.
    n_sub : int
        Plant substeps per control period, >= 1 (default 10: 0.1 ms at Ts = 1 ms).
    seed : int
        Seed of the encoder-noise generator (``numpy.random.default_rng(seed)``).
    theta0 : float, optional
        Initial angle at rest, within the end stops [``actuator.theta_min``,
        ``actuator.theta_max``] [rad] (default: the reference at t = 0, clipped to them).
    angle_sensor : AngleSensor, optional
        The encoder (default ``controller.angle_sensor``).
    sensor_dropouts : sequence of (t_start, t_end) or bool array, optional
        Windows [s] (or a per-period mask) in which the encoder reads NaN.
    scenario : str
        Scenario name stored in the result.

    Returns
    -------
    PositionResult
        Signals, flags and parameters of the run; ``.metrics()`` for the performance.

    Raises
    ------
    ValueError
        If ``duration`` is not positive, ``n_sub < 1``, ``theta0`` is outside the end
        stops, a reference/dp sample is not finite or an array has the wrong length.
    TypeError
        If ``actuator``/``controller`` are of the wrong type.

    Examples
    --------
    >>> import valvelib as vl
    >>> act = vl.ValveActuator()
    >>> smc = vl.SlidingModeController(model=vl.commissioned_actuator())   # the DN100 tuning
    >>> res = vl.simulate(act, smc, vl.StepReference(0.5, 0.2, t_step=0.1), 1.0)
    >>> bool(abs(res.theta[-1] - 0.5) < 1e-3)
    True
    """
    kernels = loop_kernels(actuator, controller)
    duration = float(check_positive(duration, "duration", "[s]"))
    retain_freed_heap()  # the next run reuses this one's freed logs, without page faults
    n_sub = check_int_at_least(n_sub, "n_sub", 1)
    seed = check_int_at_least(seed, "seed", 0)
    sensor = controller.angle_sensor if angle_sensor is None else angle_sensor
    ts = controller.Ts
    n = int(round(duration / ts)) + 1
    t = np.arange(n, dtype=np.float64) * ts
    r, rd, rdd = sample_reference(reference, t)
    dpa = _sample_dp(dp, t)
    fault = _dropout_mask(sensor_dropouts, t)
    # an encoder without noise reads no draws (its reading is the same for any draw)
    noise = (np.random.default_rng(seed).standard_normal(n) if sensor.noise_std > 0.0
             else np.zeros(n))
    if theta0 is None:
        theta0 = float(np.clip(r[0], actuator.theta_min, actuator.theta_max))
    theta0 = float(check_finite(theta0, "theta0"))
    if not actuator.theta_min <= theta0 <= actuator.theta_max:
        raise ValueError(f"theta0 must be within [{actuator.theta_min:g}, "
                         f"{actuator.theta_max:g}] rad (the actuator's end stops "
                         f"theta_min, theta_max; got {theta0:g})")
    x = np.zeros(actuator.n_states)
    x[0] = theta0
    x[2:-1] = actuator.friction.initial_state()
    cm = controller.initial_memory()
    xlog = np.empty((n, actuator.n_states))
    log = POSITION_LOG.uninitialized(n)
    mlog = controller.MEMORY.uninitialized(n)
    kernels.run_position_loop(
        x, cm, controller.params(), sensor.params(), actuator.plant(),
        r, rd, rdd, dpa, noise, fault, n_sub, ts / n_sub, xlog, log, mlog,
    )
    params = {
        "controller": controller.as_dict(),
        "actuator": actuator.as_dict(),
        "angle_sensor": sensor.as_dict(),
        "Ts": ts,
        "n_sub": n_sub,
        "duration": duration,
        "seed": seed,
        "theta0": theta0,
        "dp": float(dpa[0]) if np.ndim(dp) == 0 and not callable(dp) else "time-varying",
        "valvelib_version": __version__,
        **_ref_params(reference, t[-1]),
    }
    res = PositionResult(time=t, params=params, scenario=scenario)
    add_plant_signals(res, actuator, xlog, log["friction"])
    res.add_signal("position/theta_ref", r, "rad", "angle reference")
    res.add_signal("position/theta_measured", log["y"], "rad", "encoder reading")
    res.add_signal("control/tau", log["tau"], "N·m", "torque command")
    res.add_signal("control/e", log["e"], "rad", "measured error")
    res.add_signal("pressure/dp", dpa, "Pa", "valve pressure drop")
    for fld, (path, unit, label) in controller.signals().items():
        res.add_signal(path, mlog[fld], unit, label)
    res.flags["measurement_invalid"] = mlog["invalid"] > 0.5
    res.flags["torque_saturated"] = mlog["saturated"] > 0.5
    res.flags["end_stop_contact"] = (res.theta < actuator.theta_min) | (
        res.theta > actuator.theta_max
    )
    return res


def add_plant_signals(res, actuator, xlog, friction):
    """The plant's state and friction torque as signals (friction states under friction/)."""
    names = actuator.state_names
    res.add_signal("position/theta", np.ascontiguousarray(xlog[:, 0]), "rad", "disk angle")
    res.add_signal("position/omega", np.ascontiguousarray(xlog[:, 1]), "rad/s",
                   "disk velocity")
    fr = actuator.friction
    for i, (name, unit) in enumerate(zip(fr.state_names, fr.state_units, strict=True)):
        label = "bristle deflection" if name == "z" else f"friction state {name}"
        res.add_signal(f"friction/{name}", np.ascontiguousarray(xlog[:, 2 + i]), unit, label)
    res.add_signal("control/tau_drive", np.ascontiguousarray(xlog[:, len(names) - 1]), "N·m",
                   "drive torque")
    res.add_signal("friction/torque", np.ascontiguousarray(friction), "N·m",
                   f"{type(fr).__name__} friction torque")


# =====================================================================================
# The continuous-time equivalent with python-control
# =====================================================================================
def closed_loop_nlsys(actuator, controller, name="position_loop"):
    """Continuous-time equivalent loop: ``ct.interconnect`` of ``actuator.nlsys()`` and
    ``controller.nlsys()`` (no sampling, no quantization).

    Parameters
    ----------
    actuator : ValveActuator
        The plant.
    controller : SlidingModeController or PIDController
        The controller (its continuous-time ``nlsys``).
    name : str
        Name of the interconnected system.

    Returns
    -------
    control.InterconnectedSystem
        Inputs ``['theta_ref', 'omega_ref', 'alpha_ref', 'dp']`` [rad, rad/s, rad/s², Pa],
        outputs ``['theta', 'omega', 'tau']`` [rad, rad/s, N·m]; states: the actuator's
        (theta, omega, z, tau_drive) then the controller's.
    """
    import control as ct
    check_loop(actuator, controller)
    act = actuator.nlsys(name="actuator")
    ctl = controller.nlsys(name="controller")
    return ct.interconnect(
        [act, ctl],
        connections=[["actuator.tau", "controller.tau"], ["controller.theta", "actuator.theta"]],
        inplist=["controller.theta_ref", "controller.omega_ref", "controller.alpha_ref",
                 "actuator.dp"],
        inputs=["theta_ref", "omega_ref", "alpha_ref", "dp"],
        outlist=["actuator.theta", "actuator.omega", "controller.tau"],
        outputs=["theta", "omega", "tau"],
        name=name,
    )


def simulate_continuous(
    actuator,
    controller,
    reference,
    duration,
    *,
    dp=0.0,
    theta0=None,
    timepts=None,
    method="LSODA",
    rtol=1e-8,
    atol=1e-10,
    scenario="",
):
    """Simulate :func:`closed_loop_nlsys` with ``ct.input_output_response``.

    Parameters
    ----------
    actuator, controller
        As for :func:`simulate`.
    reference : Reference, float, callable or array_like
        Angle reference [rad]; sampled on ``timepts`` (python-control interpolates
        inputs linearly between them).
    duration : float
        Simulated time, > 0 [s].
    dp : float, callable or array_like
        Pressure drop [Pa].
    theta0 : float, optional
        Initial angle at rest [rad] (default: reference at t = 0).
    timepts : array_like, optional
        Evaluation and input times [s] (default: every ``controller.Ts`` from 0 to duration).
    method : str
        ``scipy.integrate.solve_ivp`` method (LSODA, BDF, Radau, RK45 ...).
    rtol, atol : float
        Solver tolerances [1, state units].
    scenario : str
        Scenario name stored in the result.

    Returns
    -------
    PositionResult
        ``position/theta``, ``position/theta_ref``, ``position/omega``, ``friction/z``,
        ``friction/torque``, ``control/tau``, ``pressure/dp`` (no flags but
        ``torque_saturated``).
    """
    import control as ct
    check_loop(actuator, controller)
    duration = float(check_positive(duration, "duration", "[s]"))
    if timepts is None:
        timepts = np.arange(int(round(duration / controller.Ts)) + 1) * controller.Ts
    t = np.asarray(timepts, dtype=float)
    r, rd, rdd = sample_reference(reference, t)
    dpa = _sample_dp(dp, t)
    if theta0 is None:
        theta0 = float(np.clip(r[0], actuator.theta_min, actuator.theta_max))
    sys = closed_loop_nlsys(actuator, controller)
    x0 = np.concatenate([[theta0, 0.0], actuator.friction.initial_state(), [0.0],
                         controller.initial_state(theta0)])
    resp = ct.input_output_response(
        sys, t, np.vstack([r, rd, rdd, dpa]), x0, return_states=True,
        solve_ivp_method=method, solve_ivp_kwargs={"rtol": rtol, "atol": atol},
    )
    theta, omega, tau = resp.outputs
    states = resp.states[: actuator.n_states]
    friction = np.array([actuator.friction_torque(states[:, k], dpa[k])
                         for k in range(states.shape[1])])
    params = {
        "controller": controller.as_dict(), "actuator": actuator.as_dict(),
        "duration": duration, "method": method, "rtol": rtol, "atol": atol,
        "theta0": float(theta0), "Ts": float(t[1] - t[0]) if t.size > 1 else 0.0,
        "valvelib_version": __version__, **_ref_params(reference, t[-1]),
    }
    res = PositionResult(time=t, params=params, scenario=scenario)
    res.add_signal("position/theta", theta, "rad", "disk angle")
    res.add_signal("position/theta_ref", r, "rad", "angle reference")
    res.add_signal("position/omega", omega, "rad/s", "disk velocity")
    fr = actuator.friction
    for i, (name, unit) in enumerate(zip(fr.state_names, fr.state_units, strict=True)):
        label = "bristle deflection" if name == "z" else f"friction state {name}"
        res.add_signal(f"friction/{name}", states[2 + i], unit, label)
    res.add_signal("friction/torque", friction, "N·m", f"{type(fr).__name__} friction torque")
    res.add_signal("control/tau", tau, "N·m", "torque command")
    res.add_signal("pressure/dp", dpa, "Pa", "valve pressure drop")
    res.flags["torque_saturated"] = np.abs(tau) >= controller.torque_limit * (1 - 1e-12)
    return res
