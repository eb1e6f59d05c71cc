"""Disk-angle controllers of the valve positioner: the protocol they share.

The paper (Section 4) positions the disk with a sliding-mode controller (SMC) and
improves it with compensation of the LuGre friction of Eqs. 5-7
(:mod:`valvelib.controllers.sliding_mode`); a PID with anti-windup is the baseline
(:mod:`valvelib.controllers.pid`). Both are :class:`PositionController` subclasses: a
new controller is one new class, run by the engines with no edit to them.

Conventions (all controllers)
-----------------------------
* Tracking error ``e = θ_m − θ_ref`` [rad] (measured minus reference), so the
  sliding variable ``s = ė + λ·e`` [rad/s] is positive when the disk is ahead
  of the reference. The python-control linear equivalents (``linear_equivalent``)
  use the usual negative-feedback convention instead: input ``e_r = θ_ref − θ``,
  output ``τ``, so that the loop transfer function is ``L = P·C``.
* Discrete time with sample time ``Ts`` [s] (default 1 ms): each period the
  controller sees ONLY the measured angle θ_m (an :class:`AngleSensor`:
  quantization and seeded noise), the reference and its first two derivatives,
  and its own memory. The velocity ω̂ is a first-order filtered difference of θ_m
  (cut-off ``velocity_filter_cutoff`` [Hz]), never the plant's velocity.
* A non-finite measurement (NaN, inf: an encoder dropout) is replaced by the last
  valid one, the ``measurement_invalid`` flag is raised and the controller's
  dynamic states (velocity filter, integrator, observer) are frozen; on recovery
  the velocity is estimated over the whole gap. The torque command is always
  finite and clipped to ±``torque_limit``.

The protocol
------------
A :class:`PositionController` declares two blocks (:class:`~valvelib.core.blocks.Block`),
its parameter record ``PARAMETERS`` and its memory record ``MEMORY``, and one numba
kernel, a module-level ``@njit`` function assigned as the static method ``update``::

    tau = update(y, r, rd, rdd, p, m)

with the measured angle ``y`` [rad] (NaN in a dropout), the reference [rad] and its
first two derivatives [rad/s, rad/s²], ``p = controller.params()`` and the memory
``m = controller.initial_memory()`` (one record each, ``m`` updated in place). The
memory must hold the fields of :data:`COMMON_MEMORY` (the engines read ``invalid`` and
``saturated`` for the result's flags and log the whole record every period); the
shared measurement front end :func:`measure` maintains them. :meth:`signals` names
the memory fields that become signals of a run. The engines are compiled per
controller class with :func:`valvelib.core.kernels.specialise`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..core.blocks import Block, fields
from ..core.conformance import hashable_by_value, kernel_problem, raise_problems, record_problem
from ..core.validate import check_nonnegative, check_positive, check_scalar
from ..models.instruments import AngleSensor

__all__ = [
    "PositionController",
    "COMMON_MEMORY",
    "COMMON_PARAMETERS",
    "measure",
    "clip_torque",
    "finish",
    "nominal_parameters",
    "MODEL_HINT",
    "check_position_controller",
]

#: Parameter fields every position controller's record starts with: what the measurement
#: front end (:func:`measure`) and the command's clip need (:meth:`PositionController.
#: common_parameters` fills them).
COMMON_PARAMETERS = fields("""
    ts            s    sample time Ts
    torque_limit  N·m  command saturation
    alpha         1    velocity filter pole exp(−2π·f_c·Ts)
""")

#: Memory fields every position controller keeps (maintained by :func:`measure` and
#: :func:`finish`): last valid measurement, velocity estimate, periods since the last
#: valid sample, 1.0 once a sample was seen, 1.0 if this period's sample was invalid,
#: 1.0 if the command was clipped, and the last command.
COMMON_MEMORY = fields("""
    y_last     rad    last valid measurement
    omega      rad/s  velocity estimate ω̂ (filtered difference of θ_m)
    gap        1      periods since the last valid sample
    init       1      1.0 once a valid sample was seen
    invalid    1      1.0 if this period's measurement was not finite
    saturated  1      1.0 if the command was clipped to the torque limit
    tau        N·m    torque command of the period
""", initial={"y_last": math.nan})


@njit(cache=True, inline="always")
def measure(y, ts, alpha, m):
    """Measurement front end of every controller; returns True if ``y`` was valid.

    A valid ``y`` updates the velocity estimate ω̂ = α·ω̂ + (1 − α)·Δy/(Ts·(gap + 1))
    (a first-order filter of the difference over the whole gap after a dropout); a
    non-finite ``y`` (NaN, inf: a dropout) is held (``y_last``), ``invalid`` is raised
    and ``gap`` counts the missed periods. ``m`` is any memory record with the
    :data:`COMMON_MEMORY` fields.
    """
    q = m[0]
    if math.isfinite(y):
        q.invalid = 0.0
        if q.init == 0.0:
            q.y_last = y
            q.omega = 0.0
            q.init = 1.0
        else:
            dy = (y - q.y_last) / (ts * (q.gap + 1.0))
            q.omega = alpha * q.omega + (1.0 - alpha) * dy
            q.y_last = y
        q.gap = 0.0
        return True
    q.invalid = 1.0
    if q.init != 0.0:
        q.gap += 1.0
    return False


@njit(cache=True, inline="always")
def clip_torque(u, lim):
    """``(u clipped to ±lim, 1.0 if clipped else 0.0)``."""
    if u > lim:
        return lim, 1.0
    if u < -lim:
        return -lim, 1.0
    return u, 0.0


@njit(cache=True, inline="always")
def finish(tau, sat, m):
    """Store the period's command; a non-finite one is replaced by the last (never emitted)."""
    q = m[0]
    if not math.isfinite(tau):
        tau = q.tau
        sat = 1.0
    q.tau = tau
    q.saturated = sat
    return tau


#: What to pass as ``model=``: the words of the error a controller without a model raises.
MODEL_HINT = ("pass model=, the nominal actuator model the controller is designed on: "
              "valvelib.commissioned_actuator(seed) for the paper's valve (J and B from its "
              "drive test, the LuGre identified on its torque rig; valvelib.commission_valve "
              "runs the chain), or a ValveActuator (or a dict of inertia [kg·m²], damping "
              "[N·m·s/rad], torque_limit [N·m] and friction) of your valve's commissioning")


def nominal_parameters(model, owner: str = "the controller"):
    """(J, B, friction, torque_limit) from a ValveActuator-like object or a dict.

    Parameters
    ----------
    model : ValveActuator or dict
        Nominal model: ``inertia`` [kg·m²], ``damping`` [N·m·s/rad], ``torque_limit``
        [N·m] and optionally ``friction``; the controller's belief, never a rig's truth.
    owner : str
        Who asks (for the error message).

    Raises
    ------
    TypeError
        ``model`` is None (no default model: :data:`MODEL_HINT` says what to pass) or lacks
        the nominal parameters.
    """
    if model is None:
        raise TypeError(f"{owner} needs a nominal model: {MODEL_HINT}")
    get = model.get if isinstance(model, dict) else (lambda k: getattr(model, k, None))
    inertia, damping, friction, limit = (
        get("inertia"), get("damping"), get("friction"), get("torque_limit")
    )
    if inertia is None or damping is None or limit is None:
        raise TypeError(
            "model must be a ValveActuator or a dict with inertia [kg·m²], damping [N·m·s/rad], "
            "torque_limit [N·m] (and friction)"
        )
    return (
        check_scalar(inertia, "model.inertia", check_positive, "[kg·m²]"),
        check_scalar(damping, "model.damping", check_nonnegative, "[N·m·s/rad]"),
        friction,
        check_scalar(limit, "model.torque_limit", check_positive, "[N·m]"),
    )


def filter_alpha(cutoff_hz, ts):
    """Pole α = exp(−2π·f_c·Ts) of the discrete velocity filter [-]."""
    return math.exp(-2.0 * math.pi * cutoff_hz * ts)


def check_ts_cutoff(ts, cutoff):
    """Validated (Ts [s], velocity-filter cut-off [Hz]) with the cut-off below Nyquist."""
    ts = check_scalar(ts, "Ts", check_positive, "[s]")
    cutoff = check_scalar(cutoff, "velocity_filter_cutoff", check_positive, "[Hz]")
    if cutoff >= 0.5 / ts:
        raise ValueError(
            f"velocity_filter_cutoff must be below the Nyquist frequency 1/(2·Ts) = "
            f"{0.5 / ts:g} Hz "
            f"(got {cutoff:g} Hz)"
        )
    return ts, cutoff


class PositionController:
    """Base class of the disk-angle controllers (see the module docstring).

    Subclasses are frozen dataclasses with at least ``Ts`` [s], ``torque_limit`` [N·m],
    ``velocity_filter_cutoff`` [Hz] and ``angle_sensor`` (:class:`AngleSensor`) fields,
    and define ``PARAMETERS``, ``MEMORY`` (a :class:`~valvelib.core.blocks.Block` that
    includes :data:`COMMON_MEMORY`), the kernel ``update`` and :meth:`params`.
    The engines pass their kernels borrowed array views (:mod:`valvelib.core.borrow`):
    a kernel computes on its array arguments and never returns nor stores them.
    """

    PARAMETERS = None
    MEMORY = None
    update = None

    @property
    def name(self) -> str:
        """Short label for tables and legends."""
        return type(self).__name__

    def params(self) -> np.ndarray:  # pragma: no cover - abstract
        """The kernel's parameter record (one ``PARAMETERS`` record) [SI]."""
        raise NotImplementedError

    def common_parameters(self) -> dict:
        """The :data:`COMMON_PARAMETERS` values: ``ts``, ``torque_limit`` and the velocity
        filter's pole ``alpha`` [SI]."""
        return {"ts": self.Ts, "torque_limit": self.torque_limit,
                "alpha": filter_alpha(self.velocity_filter_cutoff, self.Ts)}

    def initial_memory(self) -> np.ndarray:
        """Fresh memory record (nothing measured yet), from the ``MEMORY`` block."""
        return self.MEMORY.initial()

    def signals(self) -> dict:
        """Memory fields recorded as signals of a run: ``{field: (path, unit, label)}``."""
        return {"omega": ("position/omega_hat", "rad/s", "velocity estimate")}

    def as_dict(self) -> dict:  # pragma: no cover - abstract
        """JSON-able parameters [SI], with ``"controller"`` naming it."""
        raise NotImplementedError

    @property
    def filter_time_constant(self) -> float:
        """Continuous-time equivalent of the velocity filter, τf = 1/(2π·cutoff) [s]."""
        return 1.0 / (2.0 * math.pi * self.velocity_filter_cutoff)

    def _velocity_filter_tf(self):
        import control as ct
        tf = self.filter_time_constant
        return ct.tf([1.0, 0.0], [tf, 1.0])

    def _check_sensor(self):
        if not isinstance(self.angle_sensor, AngleSensor):
            raise TypeError("angle_sensor must be an AngleSensor")

    def step(self, y, r, rd=0.0, rdd=0.0, memory=None):
        """One controller period from Python (the same kernel the engines run).

        Parameters
        ----------
        y : float
            Measured angle [rad] (NaN is held).
        r, rd, rdd : float
            Reference [rad], its velocity [rad/s] and acceleration [rad/s²].
        memory : numpy.ndarray, optional
            Memory from :meth:`initial_memory`, updated in place (a fresh one if None).

        Returns
        -------
        tuple
            (torque command [N·m], memory).
        """
        if memory is None:
            memory = self.initial_memory()
        tau = type(self).update(float(y), float(r), float(rd), float(rdd), self.params(),
                                memory)
        return float(tau), memory


def check_position_controller(obj):
    """Check that ``obj`` is a position controller the engines can run; return it.

    Checks the class (a :class:`PositionController` with a numba ``update`` kernel and
    ``PARAMETERS`` and ``MEMORY`` blocks, the memory holding :data:`COMMON_MEMORY`), the
    attributes the engines read (``Ts`` > 0, ``torque_limit`` > 0, an
    :class:`~valvelib.models.instruments.AngleSensor` ``angle_sensor``), that
    :meth:`~PositionController.params` and :meth:`~PositionController.initial_memory` give
    one record of their blocks, that :meth:`~PositionController.signals` names memory
    fields, that one :meth:`~PositionController.step` gives a finite torque within the
    limit, and that it is hashable by value.

    Raises
    ------
    valvelib.core.conformance.ConformanceError
        If anything is missing or wrong; the message (a ``TypeError``'s) lists it all.

    Examples
    --------
    >>> from valvelib.controllers.pid import PIDController
    >>> check_position_controller(PIDController(torque_limit=100.0)).name
    'PID'
    """
    if not isinstance(obj, PositionController):
        raise_problems("position controller", obj,
                       ["it is not a valvelib.controllers.position.PositionController subclass"])
    cls = type(obj)
    out = [kernel_problem(cls, "update")]
    for name in ("PARAMETERS", "MEMORY"):
        if not isinstance(getattr(cls, name, None), Block):
            out.append(f"{name} must be a valvelib.core.blocks.Block")
    memory = cls.MEMORY if isinstance(cls.MEMORY, Block) else None
    if memory is not None:
        lacking = [f.name for f in COMMON_MEMORY if f.name not in memory]
        if lacking:
            out.append(f"MEMORY lacks the common field(s) {', '.join(lacking)} (include "
                       "valvelib.controllers.position.COMMON_MEMORY)")
    for attr in ("Ts", "torque_limit"):
        value = getattr(obj, attr, None)
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            out.append(f"{attr} must be a number > 0 (got {value!r})")
    if not isinstance(getattr(obj, "angle_sensor", None), AngleSensor):
        out.append("angle_sensor must be a valvelib AngleSensor")
    out = [p for p in out if p]
    if not out:
        out += [record_problem("params()", obj.params, cls.PARAMETERS),
                record_problem("initial_memory()", obj.initial_memory, memory)]
        out = [p for p in out if p]
        bad = [f for f in obj.signals() if f not in memory]
        if bad:
            out.append(f"signals() names {bad}, which are not fields of MEMORY")
        if not out:
            try:
                tau, _ = obj.step(0.0, 0.01)
                if not (math.isfinite(tau) and abs(tau) <= obj.torque_limit * (1 + 1e-12)):
                    out.append(f"update must return a finite torque within ±torque_limit "
                               f"(got {tau!r})")
            except Exception as exc:  # noqa: BLE001 - reported to the author
                out.append(f"one step of its update kernel raises {type(exc).__name__}: {exc}")
        out.append(hashable_by_value(obj))
    raise_problems("position controller", obj, out)
    return obj
