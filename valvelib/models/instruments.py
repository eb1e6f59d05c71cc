"""Measuring instruments of the virtual rigs: accuracy class, noise, resolution, span.

A real instrument does not report the true value. valvelib models each reading as

.. math::

    m = \\mathrm{quantize}\\big(\\mathrm{clip}((1 + e_g)\\,y + e_0 + n,\\ \\text{span})\\big),
    \\qquad n \\sim \\mathcal{N}(0, \\sigma_n^2)

where :math:`e_g, e_0` are the *calibration errors of this particular unit*, drawn
once (:meth:`Instrument.calibrate`) so that the combined systematic error stays
within the instrument's accuracy class, and :math:`n` is the random noise of each
sample. Everything is drawn from a caller-supplied ``numpy.random.Generator``, so a
seeded rig gives the same "measurements" every run.

The instruments the paper names (Section 2 and 3) and the figures used here:

* **Pressure meter, Sensys PSHF0500RCBJ** (PSH series piezoresistive transmitter):
  range code 0500 read as 0-500 kPa gauge; accuracy class ±0.25 % of span
  (the figure the PSH series datasheets give for their standard grade); noise
  0.02 % of span RMS; 16-bit conversion (span/65536); sampled at 1 kHz.
* **Flow meter, Euromag MC308C** electromagnetic converter on a DN100 sensor:
  accuracy ±0.4 % of reading (the converter's standard class; ±0.2 % is the
  calibrated option) with a zero-point floor of 1 mm/s flow velocity
  (7.9e-6 m³/s on DN100); noise 0.1 % of reading-equivalent at 100 m³/h;
  span 0-0.1 m³/s (360 m³/h, 12.7 m/s); 10 Hz output.
* **Flow meter of a metered loop** (:func:`magnetic_flow_meter`): a datasheet-class
  magmeter, ±0.5 % of reading, 10 Hz, 0.2 s output damping.

* **Angle encoder of the positioner** (:class:`AngleSensor`): 16-bit absolute encoder
  on the valve shaft, 2π/65536 rad per count, 3e-5 rad RMS noise before quantisation.
* **Torque rig channels** (:func:`torque_sensor`, :func:`angle_encoder`) and the record
  of a torque-rig run (:class:`TorqueExperiment`): what identification reads.

These are datasheet *classes*, not a calibration certificate: the virtual rigs use
them to decide how far a reading may be from the truth. The data is simulated.

One source for the reading model: the scalar core :func:`reading` is the compiled
engines' meter (with the :data:`INSTRUMENT_PARAMETERS` record of a calibrated unit,
:meth:`Instrument.params`) and, as a numpy ufunc, :meth:`Instrument.read`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from ..core.blocks import Block, fields
from ..core.kernels import lazy_vectorize
from ..core.validate import check_finite, check_nonnegative, check_positive, check_scalar

__all__ = [
    "Instrument",
    "INSTRUMENT_PARAMETERS",
    "pressure_meter",
    "flow_meter",
    "clamp_on_flow_meter",
    "magnetic_flow_meter",
    "reading",
    "AngleSensor",
    "ANGLE_SENSOR_PARAMETERS",
    "sensor_measure",
    "torque_sensor",
    "angle_encoder",
    "TorqueExperiment",
    "DriveRecord",
    "RIG_PHASES",
    "first_order_response",
    "DN100_AREA",
]

#: Parameter record of a calibrated instrument in the kernels (:meth:`Instrument.params`).
INSTRUMENT_PARAMETERS = Block("Instrument parameters", fields("""
    gain_error    1     e_g of this unit
    offset_error  unit  e_0 of this unit
    noise_std     unit  standard deviation of the reading noise
    resolution    unit  quantisation step (0: none)
    span_lo       unit  lower end of the span
    span_hi       unit  upper end of the span
    damping       s     time constant of the output's first-order damping (0: none)
"""))


@njit(cache=True, inline="always")
def reading(y, noise, gain_error, offset_error, noise_std, resolution, span_lo, span_hi):
    """One reading: quantize(clip((1 + e_g)·y + e_0 + σ·noise, span)) [unit of y].

    ``noise`` is a standard-normal draw [1]; the quantisation counts from ``span_lo``.
    """
    m = (1.0 + gain_error) * y + offset_error + noise_std * noise
    m = min(max(m, span_lo), span_hi)
    if resolution > 0.0:
        m = span_lo + np.rint((m - span_lo) / resolution) * resolution
    return m


@lazy_vectorize(["float64(float64, float64, float64, float64, float64, float64, float64, "
            "float64)"], cache=True)
def _reading_ufunc(y, noise, gain_error, offset_error, noise_std, resolution, span_lo,
                   span_hi):
    return reading(y, noise, gain_error, offset_error, noise_std, resolution, span_lo,
                   span_hi)

#: Flow area of a DN100 pipe (inner diameter 0.1 m) [m²].
DN100_AREA = np.pi * 0.1**2 / 4


@dataclass(frozen=True)
class Instrument:
    """A sensor with an accuracy class, noise and a resolution.

    Parameters
    ----------
    name : str
        Model or role, e.g. ``"Sensys PSHF0500RCBJ"``.
    unit : str
        SI unit of readings, e.g. ``"Pa"``.
    span_lo, span_hi : float
        Measuring range [unit]; readings are clipped to it.
    accuracy : float
        Accuracy class as a fraction (0.0025 = ±0.25 %) of span or of reading [-].
    accuracy_basis : {"span", "reading"}
        What ``accuracy`` is a fraction of.
    noise_std : float
        Standard deviation of the random noise of one sample [unit].
    resolution : float
        Quantisation step of the output [unit]; 0 for none.
    sample_rate : float
        Output rate [Hz].
    zero_floor : float
        Additional absolute error bound (zero stability) [unit].
    damping : float
        Time constant of the first-order damping the transmitter applies to its output
        [s], >= 0 (0: none; :meth:`damping_pole`).
    gain_error, offset_error : float
        Calibration errors of this unit [-] and [unit]; zero for an ideal unit, set
        by :meth:`calibrate`.

    Examples
    --------
    >>> import numpy as np
    >>> pm = pressure_meter().calibrate(np.random.default_rng(1))
    >>> err = pm.read(200e3, np.random.default_rng(2)) - 200e3
    >>> abs(err) < pm.max_error(200e3) + 5 * pm.noise_std
    True
    """

    name: str
    unit: str
    span_lo: float
    span_hi: float
    accuracy: float
    accuracy_basis: str = "span"
    noise_std: float = 0.0
    resolution: float = 0.0
    sample_rate: float = 1000.0
    zero_floor: float = 0.0
    damping: float = 0.0
    gain_error: float = 0.0
    offset_error: float = 0.0

    def __post_init__(self):
        check_finite(self.span_lo, "span_lo")
        check_finite(self.span_hi, "span_hi")
        if not self.span_hi > self.span_lo:
            raise ValueError("span_hi must be > span_lo")
        check_nonnegative(self.accuracy, "accuracy")
        if self.accuracy_basis not in ("span", "reading"):
            raise ValueError("accuracy_basis must be 'span' or 'reading'")
        check_nonnegative(self.noise_std, "noise_std", self.unit)
        check_nonnegative(self.resolution, "resolution", self.unit)
        check_positive(self.sample_rate, "sample_rate", "Hz")
        check_nonnegative(self.zero_floor, "zero_floor", self.unit)
        check_nonnegative(self.damping, "damping", "s")
        check_finite(self.gain_error, "gain_error")
        check_finite(self.offset_error, "offset_error")

    @property
    def span(self) -> float:
        """Width of the measuring range [unit]."""
        return self.span_hi - self.span_lo

    def max_error(self, reading):
        """Accuracy-class bound of the systematic error at ``reading`` [unit].

        ``accuracy·span + zero_floor`` for a span-based class,
        ``accuracy·|reading| + zero_floor`` for a reading-based class.
        """
        reading = np.asarray(reading, dtype=float)
        if self.accuracy_basis == "span":
            bound = self.accuracy * self.span + self.zero_floor + 0.0 * reading
        else:
            bound = self.accuracy * np.abs(reading) + self.zero_floor
        return bound if bound.ndim else float(bound)

    def calibrate(self, rng: np.random.Generator) -> "Instrument":
        """This unit as built: draw its fixed calibration error within the accuracy class.

        The gain and offset errors are uniform so that the combined systematic error
        at any reading in the span never exceeds :meth:`max_error` (each takes at most
        half of the class bound).

        Parameters
        ----------
        rng : numpy.random.Generator
            Seeded generator.
        """
        _check_rng(rng)
        if self.accuracy_basis == "span":
            # Offset and gain (referred to span) share the bound.
            offset = rng.uniform(-0.5, 0.5) * (self.accuracy * self.span + self.zero_floor)
            full = max(abs(self.span_lo), abs(self.span_hi))
            gain = rng.uniform(-0.5, 0.5) * self.accuracy * self.span / full
        else:
            offset = rng.uniform(-1.0, 1.0) * self.zero_floor
            gain = rng.uniform(-1.0, 1.0) * self.accuracy
        return dataclasses.replace(self, gain_error=float(gain), offset_error=float(offset))

    def read(self, true_value, rng: np.random.Generator):
        """One reading per element of ``true_value`` [unit], as the instrument reports it.

        Parameters
        ----------
        true_value : float or array_like
            The physical quantity [unit]; must be finite.
        rng : numpy.random.Generator
            Seeded generator for the noise.

        Returns
        -------
        float or numpy.ndarray
            Readings, clipped to the span and quantised to ``resolution`` [unit].
        """
        _check_rng(rng)
        y = check_finite(true_value, "true_value")
        noise = rng.standard_normal(size=y.shape) if self.noise_std > 0 else np.zeros(y.shape)
        m = _reading_ufunc(y, noise, self.gain_error, self.offset_error, self.noise_std,
                           self.resolution, self.span_lo, self.span_hi)
        return m if m.ndim else float(m)

    def params(self) -> np.ndarray:
        """This unit's :data:`INSTRUMENT_PARAMETERS` record for the kernels [unit]."""
        return INSTRUMENT_PARAMETERS.pack(
            gain_error=self.gain_error, offset_error=self.offset_error,
            noise_std=self.noise_std, resolution=self.resolution, span_lo=self.span_lo,
            span_hi=self.span_hi, damping=self.damping)

    def damping_pole(self, sample_time: float) -> float:
        """Pole exp(−T/τ) of the output damping sampled every ``sample_time`` T [s]:
        y_k = a·y_(k−1) + (1 − a)·m_k [-] (0 without damping)."""
        dt = float(check_positive(sample_time, "sample_time", "s"))
        return math.exp(-dt / self.damping) if self.damping > 0 else 0.0

    def as_dict(self) -> dict:
        """JSON-able description of the unit (its calibration errors included)."""
        return dataclasses.asdict(self)


def _check_rng(rng):
    if not isinstance(rng, np.random.Generator):
        raise TypeError("rng must be a numpy.random.Generator (np.random.default_rng(seed))")


def pressure_meter(span_hi: float = 500e3) -> Instrument:
    """The paper's Sensys PSHF0500RCBJ pressure meter (PSH class), gauge pressure [Pa].

    Parameters
    ----------
    span_hi : float
        Upper range value [Pa]; 500 kPa for the 0500 range code.

    Returns
    -------
    Instrument
        Ideal unit (no calibration error yet; call ``.calibrate(rng)``):
        ±0.25 % of span, noise 0.02 % of span RMS, 16-bit resolution, 1 kHz.
    """
    span_hi = float(check_positive(span_hi, "span_hi", "Pa"))
    return Instrument(
        name="Sensys PSHF0500RCBJ",
        unit="Pa",
        span_lo=0.0,
        span_hi=span_hi,
        accuracy=0.0025,
        accuracy_basis="span",
        noise_std=2e-4 * span_hi,
        resolution=span_hi / 65536,
        sample_rate=1000.0,
    )


def flow_meter(span_hi: float = 0.1) -> Instrument:
    """The paper's Euromag MC308C electromagnetic flow meter on DN100, flow rate [m³/s].

    Parameters
    ----------
    span_hi : float
        Upper range value [m³/s]; 0.1 m³/s = 360 m³/h.

    Returns
    -------
    Instrument
        Ideal unit: ±0.4 % of reading plus a 1 mm/s zero floor
        (1e-3 m/s × DN100 area = 7.85e-6 m³/s), noise 2.8e-5 m³/s RMS
        (0.1 % of 100 m³/h), resolution 1e-6 m³/s, 10 Hz.
    """
    span_hi = float(check_positive(span_hi, "span_hi", "m³/s"))
    return Instrument(
        name="Euromag MC308C (DN100)",
        unit="m³/s",
        span_lo=0.0,
        span_hi=span_hi,
        accuracy=0.004,
        accuracy_basis="reading",
        noise_std=1e-3 * 100.0 / 3600.0,
        resolution=1e-6,
        sample_rate=10.0,
        zero_floor=1e-3 * DN100_AREA,
    )


def magnetic_flow_meter(span_hi: float = 0.1) -> Instrument:
    """A datasheet-class electromagnetic flow meter on DN100 for a metered flow loop, flow
    rate [m³/s].

    Parameters
    ----------
    span_hi : float
        Upper range value [m³/s]; 0.1 m³/s = 360 m³/h.

    Returns
    -------
    Instrument
        Ideal unit: the converter of :func:`flow_meter` (1 mm/s zero floor, noise
        2.8e-5 m³/s RMS, resolution 1e-6 m³/s, 10 Hz) in the standard class of process
        magmeters, ±0.5 % of reading, with a 0.2 s first-order damping of its output (the
        transmitter's damping setting). An assumed class, no particular product.

    Examples
    --------
    >>> m = magnetic_flow_meter()
    >>> m.accuracy, m.damping, round(m.damping_pole(0.1), 3)
    (0.005, 0.2, 0.607)
    """
    return dataclasses.replace(flow_meter(span_hi), accuracy=0.005, damping=0.2,
                               name="electromagnetic flow meter, ±0.5 % of reading (DN100)")


def clamp_on_flow_meter(span_hi: float = 0.1) -> Instrument:
    """A temporary clamp-on (transit-time ultrasonic) flow meter strapped to a DN100 pipe for
    commissioning, flow rate [m³/s].

    Parameters
    ----------
    span_hi : float
        Upper range value [m³/s].

    Returns
    -------
    Instrument
        Ideal unit: ±1 % of reading (the usual class of clamp-on meters with a measured pipe
        wall; an assumption, no particular product) plus a 5 mm/s zero floor, noise
        5.6e-5 m³/s RMS per 1 s reading, resolution 1e-6 m³/s, 1 Hz.
    """
    span_hi = float(check_positive(span_hi, "span_hi", "m³/s"))
    return Instrument(
        name="clamp-on ultrasonic flow meter (DN100)",
        unit="m³/s",
        span_lo=0.0,
        span_hi=span_hi,
        accuracy=0.01,
        accuracy_basis="reading",
        noise_std=2e-3 * 100.0 / 3600.0,
        resolution=1e-6,
        sample_rate=1.0,
        zero_floor=5e-3 * DN100_AREA,
    )


# ------------------------------------------------------------------------- angle sensor
#: Parameter record of the positioner's encoder in the kernels (:meth:`AngleSensor.params`).
ANGLE_SENSOR_PARAMETERS = Block("AngleSensor parameters", fields("""
    resolution  rad  quantization step (0: none)
    noise_std   rad  standard deviation of the white reading noise
"""))


@njit(cache=True, inline="always")
def sensor_measure(theta, sp, noise, fault):
    """Encoder reading of the disk angle: θ + σ·noise, quantized to the resolution.

    Parameters
    ----------
    theta : float
        True disk angle [rad].
    sp : numpy.ndarray
        ``AngleSensor.params()`` record [rad].
    noise : float
        A standard-normal draw for this sample [1] (the caller's seeded generator).
    fault : bool
        True makes the reading NaN (a dropout).

    Returns
    -------
    float
        Measured angle [rad] (NaN on a fault).
    """
    if fault:
        return math.nan
    s = sp[0]
    y = theta + s.noise_std * noise
    res = s.resolution
    if res > 0.0:
        y = res * math.floor(y / res + 0.5)
    return y


@dataclass(frozen=True)
class AngleSensor:
    """Absolute encoder on the valve shaft: quantization and seeded white noise.

    Parameters
    ----------
    resolution : float
        Quantization step, >= 0 (0 = none) [rad]; the default is a 16-bit absolute
        encoder, 2π/65536 ≈ 9.59e-5 rad (0.0055°).
    noise_std : float
        Standard deviation of the white reading noise before quantization, >= 0 [rad];
        default 3e-5 rad (a third of one count).

    Examples
    --------
    >>> enc = AngleSensor()
    >>> round(enc.resolution * 65536 / (2 * np.pi), 12)
    1.0
    >>> y = enc.read(0.5, np.random.default_rng(0))
    >>> abs(y - 0.5) < 3 * enc.resolution
    True
    """

    resolution: float = 2.0 * math.pi / 65536.0
    noise_std: float = 3e-5

    def __post_init__(self):
        for name in ("resolution", "noise_std"):
            object.__setattr__(self, name, check_scalar(getattr(self, name), name,
                                                        check_nonnegative, "[rad]"))

    @classmethod
    def ideal(cls) -> "AngleSensor":
        """A perfect sensor (no quantization, no noise), for model validation."""
        return cls(resolution=0.0, noise_std=0.0)

    def params(self) -> np.ndarray:
        """The :data:`ANGLE_SENSOR_PARAMETERS` record for the kernels [rad]."""
        return ANGLE_SENSOR_PARAMETERS.pack(resolution=self.resolution,
                                            noise_std=self.noise_std)

    def as_dict(self) -> dict:
        """JSON-able parameters [rad]."""
        return {"resolution": self.resolution, "noise_std": self.noise_std}

    def read(self, theta, rng):
        """Measured angle(s) for true angle(s) ``theta`` [rad] with the generator ``rng``.

        Parameters
        ----------
        theta : float or array_like
            True angle [rad].
        rng : numpy.random.Generator
            Seeded generator for the noise.

        Returns
        -------
        float or numpy.ndarray
            Reading [rad], quantized to ``resolution`` (the kernel :func:`sensor_measure`).
        """
        _check_rng(rng)
        theta = np.asarray(theta, dtype=float)
        noise = rng.standard_normal(theta.shape)
        sp = self.params()
        y = np.array([sensor_measure(float(a), sp, float(n), False)
                      for a, n in zip(theta.ravel(), noise.ravel(), strict=True)])
        y = y.reshape(theta.shape)
        return float(y) if y.ndim == 0 else y


# ------------------------------------------------------------------ torque-rig channels

#: Phase labels of a friction programme; ``TorqueExperiment.phase`` holds their indices.
RIG_PHASES = ("rest", "stribeck", "reset", "presliding", "breakaway")
_PHASE = {name: i for i, name in enumerate(RIG_PHASES)}

def torque_sensor() -> Instrument:
    """The rig's torque sensor read through the NI USB-6221 DAQ, torque [N·m].

    Returns
    -------
    Instrument
        Datasheet (uncalibrated) unit: span ±100 N·m, ±0.1 % of span, noise
        0.05 N·m RMS, resolution 200/65536 N·m (16 bit over ±10 V), 1 kHz.

    Examples
    --------
    >>> round(torque_sensor().resolution, 6)
    0.003052
    """
    return Instrument(
        name="Sensortech SBS-100K torque sensor + NI USB-6221 (16 bit, ±10 V)",
        unit="N·m",
        span_lo=-100.0,
        span_hi=100.0,
        accuracy=0.001,
        accuracy_basis="span",
        noise_std=0.05,
        resolution=200.0 / 65536,
        sample_rate=1000.0,
    )


def angle_encoder() -> Instrument:
    """The rig's absolute shaft encoder (19 bit), angle [rad].

    Returns
    -------
    Instrument
        Span 0-2π rad, accuracy ±2e-5 of span, resolution 2π/2¹⁹ rad, 1 kHz.
    """
    return Instrument(
        name="19-bit absolute shaft encoder",
        unit="rad",
        span_lo=0.0,
        span_hi=2 * np.pi,
        accuracy=2e-5,
        accuracy_basis="span",
        noise_std=0.0,
        resolution=2 * np.pi / 2**19,
        sample_rate=1000.0,
    )


@dataclass(frozen=True, eq=False)
class TorqueExperiment:
    """What the DAQ recorded in one run of the torque rig.

    Parameters
    ----------
    time : numpy.ndarray
        Sample times [s].
    angle_command : numpy.ndarray
        Commanded shaft angle (the programme) [rad].
    velocity_command : numpy.ndarray
        Commanded shaft velocity [rad/s].
    angle : numpy.ndarray
        Encoder reading of the shaft angle [rad].
    torque : numpy.ndarray
        Torque sensor reading [N·m].
    phase : numpy.ndarray
        Programme phase index of each sample, into :data:`RIG_PHASES` [-].
    sample_rate : float
        DAQ sample rate [Hz].
    torque_sensor : Instrument
        Datasheet spec of the torque channel (no unit-specific calibration error).
    encoder : Instrument
        Datasheet spec of the encoder.
    torque_bandwidth : float
        Cut-off of the torque channel's first-order output filter (datasheet) [Hz].
    seed : int
        Seed of the run.
    """

    time: np.ndarray
    angle_command: np.ndarray
    velocity_command: np.ndarray
    angle: np.ndarray
    torque: np.ndarray
    phase: np.ndarray
    sample_rate: float
    torque_sensor: Instrument = field(default_factory=torque_sensor)
    encoder: Instrument = field(default_factory=angle_encoder)
    torque_bandwidth: float = 200.0
    seed: int = 0

    def __post_init__(self):
        n = np.shape(self.time)
        for name in ("time", "angle_command", "velocity_command", "angle", "torque", "phase"):
            arr = np.asarray(getattr(self, name), dtype=int if name == "phase" else float)
            if arr.ndim != 1 or arr.shape != n:
                raise ValueError(f"{name} must be a 1-D array with one value per sample "
                                 f"({n[0] if n else 0} samples)")
            object.__setattr__(self, name, arr)
        check_positive(self.sample_rate, "sample_rate", "Hz")
        check_positive(self.torque_bandwidth, "torque_bandwidth", "Hz")

    def mask(self, *phases: str) -> np.ndarray:
        """Boolean mask of the samples in any of the named phases (see :data:`RIG_PHASES`)."""
        bad = [p for p in phases if p not in _PHASE]
        if bad:
            raise ValueError(f"phases must be among {RIG_PHASES} (got {bad})")
        return np.isin(self.phase, [_PHASE[p] for p in phases])

    def __len__(self) -> int:
        return int(self.time.size)


@njit(cache=True)
def first_order_response(u, t, tau):
    """Exact response of τ·ẏ = u − y to an input linear between samples (y₀ = u₀).

    Parameters
    ----------
    u : numpy.ndarray
        Input samples [any unit].
    t : numpy.ndarray
        Sample times, increasing [s].
    tau : float
        Time constant, 1/(2π·bandwidth) [s].

    Returns
    -------
    numpy.ndarray
        Filtered samples [unit of u].
    """
    n = u.size
    y = np.empty(n)
    if n == 0:
        return y
    y[0] = u[0]
    for k in range(n - 1):
        h = t[k + 1] - t[k]
        a = np.exp(-h / tau)
        s = (u[k + 1] - u[k]) / h
        y[k + 1] = a * y[k] + u[k + 1] - a * u[k] - tau * s * (1.0 - a)
    return y


@dataclass(frozen=True, eq=False)
class DriveRecord:
    """What the commissioning tool recorded during a drive test.

    Parameters
    ----------
    time : numpy.ndarray
        Sample times [s].
    torque_command : numpy.ndarray
        Torque command sent to the drive each period [N·m].
    angle : numpy.ndarray
        Encoder reading of the disk angle [rad].
    sample_time : float
        Period of the samples [s].
    drive_time_constant : float
        Datasheet time constant of the drive's torque loop [s] (a starting guess: the
        installed drive's is identified).
    torque_limit : float
        Limit of the commands the tool sent [N·m], below the drive's own torque limit.
    """

    time: np.ndarray
    torque_command: np.ndarray
    angle: np.ndarray
    sample_time: float
    drive_time_constant: float
    torque_limit: float

    def __len__(self) -> int:
        return int(np.size(self.time))
