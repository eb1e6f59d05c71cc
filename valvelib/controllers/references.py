"""Disk-angle reference signals for the position loop: step, ramp, sine, step-then-sine.

The sliding-mode controller of the paper (Section 4) tracks a disk-angle
reference θ_ref(t) and uses its first two derivatives in the equivalent control
(θ̇_ref, θ̈_ref). Each reference here is a small frozen dataclass that gives the
value and both derivatives *analytically*, so neither the controller nor the
engine differentiates a sampled signal. All angles are in rad, times in s.

The engine samples a reference once per control period with
:meth:`Reference.sample`; :func:`sample_reference` also accepts a constant, a
callable ``f(t) -> rad`` or an array of samples (their derivatives are then
taken numerically with :func:`numpy.gradient`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from functools import cached_property

import numpy as np

from ..core.validate import check_finite, check_nonnegative, check_positive, check_scalar

__all__ = [
    "Reference",
    "ConstantReference",
    "StepReference",
    "RampReference",
    "SineReference",
    "StepThenSineReference",
    "sample_reference",
]


class Reference:
    """Base class of the analytic references (value, velocity and acceleration).

    Subclasses implement :meth:`value`, :meth:`velocity` and :meth:`acceleration`
    for arrays of time; :meth:`sample` returns all three at once.
    """

    kind = "reference"

    def value(self, t):  # pragma: no cover - abstract
        """θ_ref(t) [rad]."""
        raise NotImplementedError

    def velocity(self, t):
        """dθ_ref/dt [rad/s] (0 unless overridden)."""
        return np.zeros_like(np.asarray(t, dtype=float))

    def acceleration(self, t):
        """d²θ_ref/dt² [rad/s²] (0 unless overridden)."""
        return np.zeros_like(np.asarray(t, dtype=float))

    def __call__(self, t):
        """Same as :meth:`value`."""
        return self.value(t)

    def sample(self, t):
        """Value, velocity and acceleration at the times ``t``.

        Parameters
        ----------
        t : array_like
            Sample times [s].

        Returns
        -------
        tuple of numpy.ndarray
            (θ_ref [rad], θ̇_ref [rad/s], θ̈_ref [rad/s²]), float64 arrays shaped like ``t``.
        """
        t = np.asarray(t, dtype=float)
        return (
            np.asarray(self.value(t), dtype=float) + 0.0 * t,
            np.asarray(self.velocity(t), dtype=float) + 0.0 * t,
            np.asarray(self.acceleration(t), dtype=float) + 0.0 * t,
        )

    def step_info(self):
        """``(t_step [s], initial [rad], final [rad])`` of the first step, or None."""
        return None

    def as_dict(self) -> dict:
        """JSON-able description ``{"kind": ..., <fields>}`` [SI]."""
        return {"kind": self.kind, **asdict(self)}


@dataclass(frozen=True)
class ConstantReference(Reference):
    """A constant disk angle.

    Parameters
    ----------
    angle : float
        θ_ref [rad].

    Examples
    --------
    >>> ConstantReference(0.5).value(3.0)
    0.5
    """

    angle: float
    kind = "constant"

    def __post_init__(self):
        object.__setattr__(self, "angle", check_scalar(self.angle, "angle"))

    def value(self, t):
        t = np.asarray(t, dtype=float)
        out = np.full_like(t, self.angle)
        return float(out) if out.ndim == 0 else out


@dataclass(frozen=True)
class StepReference(Reference):
    """A step of the disk angle from ``initial`` to ``final`` at ``t_step``.

    Parameters
    ----------
    final : float
        Angle after the step [rad].
    initial : float
        Angle before the step [rad].
    t_step : float
        Time of the step, >= 0 [s].

    Examples
    --------
    >>> r = StepReference(final=0.5, initial=0.1, t_step=0.2)
    >>> r.value([0.0, 0.3]).tolist()
    [0.1, 0.5]
    """

    final: float
    initial: float = 0.0
    t_step: float = 0.0
    kind = "step"

    def __post_init__(self):
        object.__setattr__(self, "final", check_scalar(self.final, "final"))
        object.__setattr__(self, "initial", check_scalar(self.initial, "initial"))
        object.__setattr__(
            self, "t_step", check_scalar(self.t_step, "t_step", check_nonnegative, "[s]")
        )

    def value(self, t):
        t = np.asarray(t, dtype=float)
        out = np.where(t >= self.t_step, self.final, self.initial)
        return float(out) if out.ndim == 0 else out

    def step_info(self):
        return (self.t_step, self.initial, self.final)


@dataclass(frozen=True)
class RampReference(Reference):
    """A constant-rate move from ``initial`` (until ``t_start``) to ``final`` (at ``t_end``).

    Parameters
    ----------
    final : float
        Angle reached at ``t_end`` and held after it [rad].
    initial : float
        Angle held until ``t_start`` [rad].
    t_start : float
        Start of the ramp, >= 0 [s].
    t_end : float
        End of the ramp, > ``t_start`` [s].

    Examples
    --------
    >>> r = RampReference(final=1.0, initial=0.0, t_start=0.0, t_end=2.0)
    >>> float(r.value(1.0)), float(r.velocity(1.0))
    (0.5, 0.5)
    """

    final: float
    initial: float = 0.0
    t_start: float = 0.0
    t_end: float = 1.0
    kind = "ramp"

    def __post_init__(self):
        object.__setattr__(self, "final", check_scalar(self.final, "final"))
        object.__setattr__(self, "initial", check_scalar(self.initial, "initial"))
        t0 = check_scalar(self.t_start, "t_start", check_nonnegative, "[s]")
        t1 = check_scalar(self.t_end, "t_end", check_positive, "[s]")
        if t1 <= t0:
            raise ValueError(f"t_end must be > t_start (got t_start={t0:g} s, t_end={t1:g} s)")
        object.__setattr__(self, "t_start", t0)
        object.__setattr__(self, "t_end", t1)

    @property
    def rate(self) -> float:
        """Ramp rate (final − initial)/(t_end − t_start) [rad/s]."""
        return (self.final - self.initial) / (self.t_end - self.t_start)

    def value(self, t):
        t = np.asarray(t, dtype=float)
        tc = np.clip(t, self.t_start, self.t_end)
        return self.initial + self.rate * (tc - self.t_start)

    def velocity(self, t):
        t = np.asarray(t, dtype=float)
        return np.where((t >= self.t_start) & (t < self.t_end), self.rate, 0.0)


def _sin_where(ph, on):
    """sin ph where ``on``, 0 elsewhere: a sine that has not started yet costs no
    evaluations (the values where ``on`` are numpy's own)."""
    ph = np.asarray(ph, dtype=float)
    return np.sin(ph, out=np.zeros_like(ph), where=on)


def _cos_where(ph, on):
    """cos ph where ``on``, 0 elsewhere (see :func:`_sin_where`)."""
    ph = np.asarray(ph, dtype=float)
    return np.cos(ph, out=np.zeros_like(ph), where=on)


@dataclass(frozen=True)
class SineReference(Reference):
    """θ_ref = offset + amplitude·sin(2π·frequency·(t − t_start)) for t >= t_start, offset before.

    Parameters
    ----------
    offset : float
        Centre angle [rad].
    amplitude : float
        Amplitude, >= 0 [rad].
    frequency : float
        Frequency, > 0 [Hz].
    t_start : float
        Start of the oscillation, >= 0 [s].

    Examples
    --------
    >>> r = SineReference(offset=0.7, amplitude=0.1, frequency=0.5)
    >>> round(float(r.value(0.5)), 12)
    0.8
    """

    offset: float
    amplitude: float
    frequency: float
    t_start: float = 0.0
    kind = "sine"

    def __post_init__(self):
        object.__setattr__(self, "offset", check_scalar(self.offset, "offset"))
        object.__setattr__(
            self, "amplitude", check_scalar(self.amplitude, "amplitude", check_nonnegative, "[rad]")
        )
        object.__setattr__(
            self, "frequency", check_scalar(self.frequency, "frequency", check_positive, "[Hz]")
        )
        object.__setattr__(
            self, "t_start", check_scalar(self.t_start, "t_start", check_nonnegative, "[s]")
        )

    def _phase(self, t):
        t = np.asarray(t, dtype=float)
        return 2.0 * math.pi * self.frequency * (t - self.t_start), t >= self.t_start

    def value(self, t):
        ph, on = self._phase(t)
        return self.offset + np.where(on, self.amplitude * _sin_where(ph, on), 0.0)

    def velocity(self, t):
        ph, on = self._phase(t)
        w = 2.0 * math.pi * self.frequency
        return np.where(on, self.amplitude * w * _cos_where(ph, on), 0.0)

    def acceleration(self, t):
        ph, on = self._phase(t)
        w = 2.0 * math.pi * self.frequency
        return np.where(on, -self.amplitude * w * w * _sin_where(ph, on), 0.0)


@dataclass(frozen=True)
class StepThenSineReference(Reference):
    """A step from ``initial`` to ``final`` at ``t_step``, then a sine about ``final``.

    The reference of the benchmark (a disk-angle step followed by a sine).

    Parameters
    ----------
    final : float
        Angle after the step and centre of the sine [rad].
    amplitude : float
        Sine amplitude, >= 0 [rad].
    frequency : float
        Sine frequency, > 0 [Hz].
    initial : float
        Angle before the step [rad].
    t_step : float
        Time of the step, >= 0 [s].
    t_sine : float
        Start of the sine, >= ``t_step`` [s].

    Examples
    --------
    >>> r = StepThenSineReference(0.8, 0.1, 0.25, t_step=1.0, t_sine=4.0)
    >>> r.value([0.0, 2.0, 5.0]).round(6).tolist()
    [0.0, 0.8, 0.9]
    """

    final: float
    amplitude: float
    frequency: float
    initial: float = 0.0
    t_step: float = 0.0
    t_sine: float = 5.0
    kind = "step_then_sine"

    def __post_init__(self):
        step = StepReference(self.final, self.initial, self.t_step)
        sine = SineReference(self.final, self.amplitude, self.frequency, self.t_sine)
        if sine.t_start < step.t_step:
            raise ValueError(
                f"t_sine must be >= t_step (got t_step={step.t_step:g} s, "
                f"t_sine={sine.t_start:g} s)"
            )
        for name, val in (
            ("final", step.final),
            ("initial", step.initial),
            ("t_step", step.t_step),
            ("amplitude", sine.amplitude),
            ("frequency", sine.frequency),
            ("t_sine", sine.t_start),
        ):
            object.__setattr__(self, name, val)

    @cached_property
    def _parts(self):
        # built once per reference: the validated step and sine it is made of
        return (
            StepReference(self.final, self.initial, self.t_step),
            SineReference(0.0, self.amplitude, self.frequency, self.t_sine),
        )

    def value(self, t):
        step, sine = self._parts
        return step.value(t) + sine.value(t)

    def velocity(self, t):
        return self._parts[1].velocity(t)

    def acceleration(self, t):
        return self._parts[1].acceleration(t)

    def sample(self, t):
        """Value, velocity and acceleration at ``t`` (see :meth:`Reference.sample`), with
        the sine's phase and sine evaluated once for all three (the same numbers)."""
        t = np.asarray(t, dtype=float)
        step, sine = self._parts
        ph, on = sine._phase(t)
        sin, cos = _sin_where(ph, on), _cos_where(ph, on)
        w = 2.0 * math.pi * self.frequency
        a = self.amplitude
        value = step.value(t) + (0.0 + np.where(on, a * sin, 0.0))
        return (
            np.asarray(value, dtype=float) + 0.0 * t,
            np.where(on, a * w * cos, 0.0) + 0.0 * t,
            np.where(on, -a * w * w * sin, 0.0) + 0.0 * t,
        )

    def step_info(self):
        return (self.t_step, self.initial, self.final)


def sample_reference(reference, t):
    """Sample any supported reference at the times ``t``: value, velocity, acceleration.

    Parameters
    ----------
    reference : Reference, float, callable or array_like
        A :class:`Reference`; a constant angle [rad]; a callable ``f(t) -> rad``
        (vectorised or not); or one sample per entry of ``t`` [rad]. For a
        callable or an array the derivatives are central differences
        (:func:`numpy.gradient`).
    t : array_like
        Sample times, strictly increasing [s].

    Returns
    -------
    tuple of numpy.ndarray
        (θ_ref [rad], θ̇_ref [rad/s], θ̈_ref [rad/s²]).

    Raises
    ------
    ValueError
        If a sample is not finite or an array has the wrong length.

    Examples
    --------
    >>> r, rd, rdd = sample_reference(0.3, [0.0, 0.5, 1.0])
    >>> r.tolist(), rd.tolist()
    ([0.3, 0.3, 0.3], [0.0, 0.0, 0.0])
    """
    t = np.asarray(t, dtype=float)
    if not callable(reference) and np.ndim(reference) == 0:
        reference = ConstantReference(reference)
    if isinstance(reference, Reference):
        out = reference.sample(t)
    else:
        if callable(reference):
            try:
                r = np.asarray(reference(t), dtype=float)
                if r.shape != t.shape:
                    raise ValueError
            except (TypeError, ValueError):
                r = np.array([float(reference(float(ti))) for ti in t])
        else:
            r = np.asarray(reference, dtype=float)
            if r.shape != t.shape:
                raise ValueError(
                    f"reference array must have one sample per control period "
                    f"({t.size}), got shape {r.shape}"
                )
        if t.size >= 2:
            rd = np.gradient(r, t)
            rdd = np.gradient(rd, t)
        else:
            rd = np.zeros_like(r)
            rdd = np.zeros_like(r)
        out = (r, rd, rdd)
    names = ("reference", "reference velocity", "reference acceleration")
    for name, arr in zip(names, out, strict=True):
        check_finite(arr, name)
    return tuple(np.ascontiguousarray(a, dtype=np.float64) for a in out)
