"""The soft flow meter: the paper's method (Eq. 4) on logged plant data.

From the valve opening x and the pressure drop Δp of each sample, with the valve's
characteristic Cv(x) (:meth:`valvelib.io.valve_file.ValveSpec.characteristic`):

.. math:: \\hat Q = N\\,C_v(x)\\,\\sqrt{\\Delta p / G}

(Eq. 4 in SI, :func:`valvelib.models.cv.eq4_flow`), G the specific gravity of the liquid
(water: at the logged ``temperature_c`` if the log has it, else at the valve file's). Δp is
p1 − p2 of two gauge pressure meters, or the reading of one differential-pressure
transmitter (a log's ``dp_pa``), with or without p1 beside it.

**Reducers and viscosity** (IEC 60534-2-1, :mod:`valvelib.models.piping`). A valve file
whose ``[pipe]`` gives fittings of another diameter than the valve's makes Eq. 4 use the
installed F_P·Cv(x), and the choked limit F_LP/F_P in place of F_L (both at each
opening's Cv). A ``[fluid].viscosity_pa_s`` multiplies each flow (and its band) by the
Reynolds factor F_R(Re_v), solved with the flow it depends on; F_R = 1 in turbulent flow
(Re_v >= 10 000), so for water it changes nothing but the smallest flows.

**Uncertainty band.** Eq. 4 grows with Cv and with Δp, so the flow lies between Eq. 4 at
the lower and at the upper bounds of its inputs:

.. math:: \\hat Q_{low} = N (C_v - \\delta C_v) \\sqrt{(\\Delta p - \\delta\\Delta p)/G},
          \\qquad \\hat Q_{high} = N (C_v + \\delta C_v) \\sqrt{(\\Delta p + \\delta\\Delta p)/G}

(each factor clipped at zero). To first order both half-widths are the bound of
:func:`valvelib.models.cv.flow_error_bound`, δQ/Q = δCv/Cv + ½·δΔp/Δp; the interval form
stays finite as Δp → 0, where the linearisation does not. The input bounds are

* from two gauge meters, δΔp = 2·(accuracy·span + zero_floor) + resolution + 2·√2·σ_noise:
  the accuracy class of both meters (systematic, each up to its class), the quantisation
  of the difference of two readings (±½ step each) and the noise of the difference at
  coverage 2 (:attr:`SoftFlowMeter.dp_error`);
* from one Δp transmitter, δΔp = accuracy·span + zero_floor + ½·resolution + 2·σ_noise of
  its own datasheet: one reading (:attr:`SoftFlowMeter.dp_transmitter_error`);
* δCv(x) = uncertainty·Cv(x) (the valve file's ``[cv].uncertainty``) plus, for a logistic
  fitted to a table, the fit's |residual| interpolated linearly between the tabulated
  openings (:meth:`~valvelib.io.valve_file.ValveSpec.cv_error`).

**Flags.** Each sample carries the names of the conditions it meets (``flags`` column,
``;``-separated); Eq. 4's conditions are the flow controllers' words, decided by the same
core (:func:`valvelib.models.cv.eq4_validity`). All but ``choked`` and ``dp_low`` make it a
*bad* sample (:data:`BAD_FLAGS`): its three flow fields are empty (NaN in arrays); a sample
without them always has finite flows.

=====================  =================================================================
``malformed``          the line has a different number of fields than the header, or a
                       field holds text that is not a number (``ERR``, ``abc``)
``non_finite``         time, opening, a pressure (or the temperature) is missing (empty or
                       absent), NaN or infinite
``out_of_range``       opening more than ``opening_margin`` (0.5 %) outside 0-100 % (within
                       it the opening is clipped to the travel), a pressure outside its
                       meter's span [span_lo, span_hi) (at span_hi a meter is saturated),
                       temperature outside 0-100 °C, or p1 (absolute) at or below F_F·p_v
``reverse_flow``       Δp < 0: the flow runs backwards; Eq. 4 with this characteristic
                       does not apply
``pressure_frozen``    a pressure channel (p1, p2 or Δp) has read the same value for
                       ``frozen_time`` (5 s) from the first to the last sample of the run,
                       or for ``frozen_samples`` samples in a row if set: every sample of
                       the run is flagged, from its first
``choked``             Δp >= F_L²·(p1 − F_F·p_v) (IEC 60534-2-1 via
                       :func:`valvelib.models.cv.choke_dp`, p1 absolute, F_L at the opening;
                       F_LP/F_P between reducers):
                       cavitating or flashing, choked flow. The flow is the IEC choked flow,
                       Eq. 4 at Δp_max, and its band uses δΔp_max = F_L²·δp1
``dp_low``             |Δp| below ``dp_floor`` (default two resolution steps of what reads
                       Δp: quantisation alone may then be the whole reading); the flow is
                       kept with its (wide) band
``time_order``         the time is negative or not above the previous sample's (repeated
                       or backwards): the sample cannot be placed in the log's time
=====================  =================================================================

The opening channel is not checked for frozen readings: a valve at rest reads a constant
opening. **Without p1** (a log of ``dp_pa`` alone) the meter cannot check what needs the
upstream pressure: no ``choked`` flag (a choked sample keeps Eq. 4's flow, an
overestimate), no span or vapour-pressure check of p1 and no frozen test of it; the other
flags, the band and the flow are those of Δp.

Everything per sample is one numba kernel (:func:`soft_meter_kernel`), run on whole arrays
(:meth:`SoftFlowMeter.estimate`) or block by block on a CSV log
(:meth:`SoftFlowMeter.prepare` / :func:`estimate_flow_file`) with its state (the current
runs of readings and the previous time) carried from block to block, and the samples of a
run that may still become frozen read again at the head of the next block, so the streamed
result equals the one-shot one whatever the block size. A log streams in three threads
(read and parse, estimate, format and write), the kernels releasing the GIL, with three
blocks in memory. The water's G of the valve file and of the temperature grid is stored
beside the compiled kernels, so a command's start-up imports no spline code.
"""

from __future__ import annotations

import dataclasses
import math
import os
import time as _time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np
from numba import njit

from ..core.blocks import Block, fields
from ..core.kernels import cache_dir
from ..core.tables import table_value
from ..core.validate import (
    as_samples,
    check_in_range,
    check_int_at_least,
    check_nonnegative,
    check_path_like,
    check_positive,
)
from ..io.plant_log import (
    BLOCK_BYTES,
    SLOT_DP,
    SLOT_OPENING,
    SLOT_P1,
    SLOT_P2,
    SLOT_TEMPERATURE,
    SLOT_TIME,
    LogBlock,
    LogHeader,
    code_table,
    format_rows,
    read_log_header,
    read_log_span,
)
from ..io.valve_file import ValveSpec, load_valve
from ..models.cv import (
    CHOKED,
    DP_LOW,
    EQ4_CHOKED,
    EQ4_DP_LOW,
    EQ4_REVERSE_FLOW,
    PRESSURE_FROZEN,
    REVERSE_FLOW,
    CvCharacteristic,
    as_characteristic,
    choke_dp,
    critical_pressure_ratio,
    eq4_flow,
    eq4_validity,
)
from ..models.instruments import Instrument
from ..models.piping import BUTTERFLY_FD, Piping, installed_tables, viscous_flow
from ..models.water import water_specific_gravity, water_vapour_pressure

__all__ = ["FLAG_NAMES", "FLAG_BITS", "BAD_FLAGS", "OUTPUT_COLUMNS", "TIMESTAMP_OUTPUT_COLUMNS",
           "GAUGE_PRESSURES", "DP_PRESSURES", "DP_ONLY", "SOFT_METER_PARAMETERS",
           "SoftFlowMeter", "FlowEstimate", "SoftMeterSummary", "FlowJob", "estimate_flow",
           "estimate_flow_file", "soft_meter_kernel", "frozen_runs", "flag_text", "MAX_RUN"]

#: Flag names in bit order (bit k is 1 << k); Eq. 4's conditions and a frozen meter in the
#: words of :mod:`valvelib.models.cv`, as the flow controllers name them.
FLAG_NAMES = ("malformed", "non_finite", "out_of_range", REVERSE_FLOW, PRESSURE_FROZEN, CHOKED,
              DP_LOW, "time_order")
#: Bit of each flag.
FLAG_BITS = {name: 1 << k for k, name in enumerate(FLAG_NAMES)}
_MALFORMED, _NON_FINITE, _OUT_OF_RANGE, _REVERSE, _FROZEN, _CHOKED, _LOW_DP, _TIME_ORDER = (
    FLAG_BITS[n] for n in FLAG_NAMES)
#: Flags that make a sample bad (its flow fields empty).
BAD_FLAGS = _MALFORMED | _NON_FINITE | _OUT_OF_RANGE | _REVERSE | _FROZEN | _TIME_ORDER
#: A run of this many identical readings is frozen whatever its duration (it also bounds
#: the samples the streamed meter holds back while a run is undecided).
MAX_RUN = 1 << 20
#: Column names of the value slots (:data:`valvelib.io.plant_log.SLOT_TIME` ...) of
#: samples given as arrays.
_SLOT_NAMES = ("time_s", "opening_pct", "p1_pa", "p2_pa", "temperature_c", "dp_pa")
#: Columns of the output CSV (units in the names).
OUTPUT_COLUMNS = ("time_s", "flow_m3_per_s", "flow_low_m3_per_s", "flow_high_m3_per_s",
                  "flags")
#: Columns of the output CSV of a log of timestamps: the timestamp as logged, then the
#: seconds from the first.
TIMESTAMP_OUTPUT_COLUMNS = ("timestamp",) + OUTPUT_COLUMNS
#: The pressure channels a sample may have, as value slots: two gauge meters; one Δp
#: transmitter with the upstream gauge; the transmitter alone.
GAUGE_PRESSURES, DP_PRESSURES, DP_ONLY = (SLOT_P1, SLOT_P2), (SLOT_P1, SLOT_DP), (SLOT_DP,)

#: Temperature grid of the water tables the kernel interpolates [°C] (0.05 K steps).
_T_LO, _T_STEP, _T_N = 0.0, 0.05, 2001


def flag_text(code: int) -> str:
    """The ``;``-separated names of the flags set in ``code``.

    Examples
    --------
    >>> flag_text(FLAG_BITS["choked"] | FLAG_BITS["dp_low"])
    'choked;dp_low'
    """
    return ";".join(n for n in FLAG_NAMES if int(code) & FLAG_BITS[n])


_CODE_TABLE = code_table([flag_text(c).encode() for c in range(1 << len(FLAG_NAMES))])


def _stored(name: str, compute) -> np.ndarray:
    """``compute()`` as a float array, kept in the kernel cache folder for later processes.

    Water's G comes from a cubic spline whose scipy import costs a command more than the
    rest of its start-up; a process that finds the numbers stored loads them instead. The
    folder is named by the package's source (:func:`valvelib.core.kernels.cache_dir`), as
    the compiled kernels are, so a stored number never outlives the code that computed it;
    one that cannot be read or written is computed again.
    """
    path = cache_dir() / "soft_meter" / f"{name}.npy"
    try:
        return np.load(path)
    except (OSError, ValueError, EOFError):
        pass
    value = np.asarray(compute(), dtype=float)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
        with open(tmp, "wb") as fh:
            np.save(fh, value)
        os.replace(tmp, path)
    except OSError:
        pass
    return value


def _water_sg_at(temperature_c: float) -> float:
    """G of water at ``temperature_c`` [°C] [-] (:func:`water_specific_gravity`, stored)."""
    t = float(temperature_c)
    return float(_stored(f"water-sg-{t.hex()}",
                         lambda: [water_specific_gravity(t + 273.15)])[0])


@lru_cache(maxsize=1)
def _water_tables():
    """sg(T) [-] and F_F(p_v)·p_v(T) [Pa] on the kernel's temperature grid."""
    t = _T_LO + _T_STEP * np.arange(_T_N)
    k = t + 273.15
    sg = _stored("water-sg-grid", lambda: water_specific_gravity(k))
    pv = np.asarray(water_vapour_pressure(k), dtype=float)
    ff = np.array([critical_pressure_ratio(v) for v in pv])
    return sg, ff * pv


# ------------------------------------------------------------------------- kernel
@njit(cache=True, inline="always")
def _interp(x, xs, vs):
    """np.interp for one x: linear between the nodes, the end values beyond them."""
    n = xs.size
    if n == 1 or x <= xs[0]:
        return vs[0]
    if x >= xs[n - 1]:
        return vs[n - 1]
    j = np.searchsorted(xs, x, side="right")
    t = (x - xs[j - 1]) / (xs[j] - xs[j - 1])
    return vs[j - 1] + t * (vs[j] - vs[j - 1])


@njit(cache=True, inline="always")
def _grid(x, lo, step, vs):
    """Linear interpolation on an evenly spaced grid starting at ``lo``."""
    u = (x - lo) / step
    n = vs.size
    if u <= 0.0:
        return vs[0]
    if u >= n - 1:
        return vs[n - 1]
    j = int(u)
    t = u - j
    return vs[j] + t * (vs[j + 1] - vs[j])


@njit(cache=True, nogil=True)
def frozen_runs(values, channels, state, frozen_n, frozen_t, final, frozen):
    """Mark the samples of frozen pressure runs; return how many samples are decided.

    A run is a sequence of identical finite readings of one meter; it is frozen when it
    holds ``frozen_n`` samples (0: no count limit), spans ``frozen_t`` seconds from its first
    to its last sample (0: no time limit) or holds :data:`MAX_RUN` samples, and then every
    sample of it is marked. ``values`` is (n, 6) as in :func:`soft_meter_kernel`;
    ``channels`` (int64) the value slots of the meters checked (one or two: p1 and p2, p1
    and Δp, or Δp); ``state`` is (2, 4): per channel the value, sample count, start time
    and frozen status of the run that ends just before ``values[0]`` (NaN, 0, NaN, 0:
    none), updated in place to the run before the first undecided sample. Unless ``final``,
    the samples from the start of a run still open at the end and not yet frozen are
    undecided (the run may still grow long enough): the returned count ``cut`` excludes
    them, and they are to be passed again at the head of the next block. ``frozen`` (bool,
    n) is written for every sample.
    """
    n = values.shape[0]
    n_ch = channels.size
    enabled = frozen_n > 0 or frozen_t > 0.0
    t = values[:, SLOT_TIME]
    mask = np.zeros((n_ch, n), dtype=np.bool_)
    cut = n
    for ch in range(n_ch):
        slot = channels[ch]
        last = state[ch, 0]
        count = state[ch, 1]
        t0 = state[ch, 2]
        fz = state[ch, 3] > 0.0
        start = 0
        for i in range(n):
            v = values[i, slot]
            if math.isfinite(v) and v == last:
                count += 1.0
                if fz:
                    mask[ch, i] = True
                elif enabled and ((frozen_n > 0 and count >= frozen_n)
                                  or (frozen_t > 0.0 and t[i] - t0 >= frozen_t)
                                  or count >= MAX_RUN):
                    fz = True
                    for j in range(start, i + 1):
                        mask[ch, j] = True
            else:
                last = v if math.isfinite(v) else math.nan
                count = 1.0 if math.isfinite(v) else 0.0
                t0 = t[i]
                fz = False
                start = i
        if enabled and not final and math.isfinite(last) and not fz:
            cut = min(cut, start)
    if cut > 0:
        for ch in range(n_ch):  # the run holding sample cut - 1, as the next block starts it
            slot = channels[ch]
            k = cut - 1
            v = values[k, slot]
            if not math.isfinite(v):
                state[ch, 0] = math.nan
                state[ch, 1] = 0.0
                state[ch, 2] = t[k]
                state[ch, 3] = 0.0
                continue
            r = k
            while r > 0 and values[r - 1, slot] == v:
                r -= 1
            if r == 0 and v == state[ch, 0]:  # the run goes on from the previous block
                count = state[ch, 1] + k + 1
                t0 = state[ch, 2]
            else:
                count = float(k - r + 1)
                t0 = t[r]
            state[ch, 0] = v
            state[ch, 1] = count
            state[ch, 2] = t0
            state[ch, 3] = 1.0 if mask[ch, k] else 0.0
    for i in range(n):
        hit = False
        for ch in range(n_ch):
            hit = hit or mask[ch, i]
        frozen[i] = hit
    return cut


#: The soft meter's parameter record (:meth:`SoftFlowMeter.params`), the numbers of
#: :func:`soft_meter_kernel` besides its arrays.
SOFT_METER_PARAMETERS = Block("SoftFlowMeter parameters", fields("""
    sg               1   specific gravity G without a logged temperature
    ffpv             Pa  F_F·p_v without a logged temperature
    patm             Pa  gauge-to-absolute offset
    span_lo          Pa  lower end of the gauge meters' span
    span_hi          Pa  upper end of the gauge meters' span (saturated there)
    dp_span_lo       Pa  lower end of the Δp transmitter's span
    dp_span_hi       Pa  upper end of the Δp transmitter's span (saturated there)
    dp_err           Pa  δΔp, the bound of the error of Δp
    p1_err           Pa  δp1, the bound of one reading's error
    dp_floor         Pa  |Δp| below which a sample is dp_low
    x_margin         %   readings of the opening this far outside 0-100 % are clipped
    rel_u            1   relative uncertainty of Cv
    required         1   bit set of the value slots a sample needs (bit k: slot k)
    has_p1           1   1.0: p1 is read (its span, the choked-flow limit)
    dp_measured      1   1.0: Δp is the dp slot (one transmitter), else p1 − p2
    has_temperature  1   1.0: the values' temperature slot sets G and p_v
    check_time       1   1.0: check time_order
"""))


@njit(cache=True, nogil=True)
def soft_meter_kernel(block, frozen, p, tables, state, out):
    """Eq. 4, its band and its flags for each sample (see the module docstring).

    Parameters
    ----------
    block : tuple
        ``(values, malformed, text_slots)``: values (n, 6) of time [s], opening [%], p1, p2
        [Pa gauge], temperature [°C], Δp [Pa] (slots :data:`valvelib.io.plant_log.SLOT_TIME`
        ...); the samples whose line was malformed; the bit set of the slots whose field
        was text (malformed, not a missing value).
    frozen : numpy.ndarray
        The samples of frozen runs (:func:`frozen_runs`).
    p : numpy.ndarray
        One :data:`SOFT_METER_PARAMETERS` record.
    tables : tuple
        ``(cv_tab, res_x, res_v, fl_x, fl_v, sg_t, ffpv_t, sig_x, sig_v)``: the
        characteristic's kernel table; the fit's |residual| at its openings [%, US Cv];
        the F_L table [%, -]; G and F_F·p_v of water on the temperature grid; the
        characteristic's own k·σ over opening [%, US Cv] (empty: not used).
    state : numpy.ndarray
        [time of the previous sample], updated in place.
    out : tuple
        ``(q, q_lo, q_hi, flags)`` written: the flow and its band [m³/s] (NaN for a bad
        sample) and the flag bits.
    """
    values, malformed, text_slots = block
    cv_tab, res_x, res_v, fl_x, fl_v, sg_t, ffpv_t, sig_x, sig_v = tables
    q, q_lo, q_hi, flags = out
    c = p[0]
    has_temperature = c.has_temperature > 0.0
    has_p1 = c.has_p1 > 0.0
    dp_measured = c.dp_measured > 0.0
    required = int(c.required)
    n, n_slots = values.shape
    for i in range(n):
        t = values[i, SLOT_TIME]
        x = values[i, SLOT_OPENING]
        p1 = values[i, SLOT_P1]
        temp = values[i, SLOT_TEMPERATURE]
        f = 0
        if malformed[i]:
            f |= _MALFORMED
        fin = True
        for k in range(n_slots):
            if (required >> k) & 1 and not math.isfinite(values[i, k]):
                fin = False
                if not (text_slots[i] >> k) & 1:
                    f |= _NON_FINITE
        if c.check_time > 0.0 and math.isfinite(t):
            if t < 0.0 or t <= state[0]:
                f |= _TIME_ORDER
            state[0] = t
        if frozen[i]:
            f |= _FROZEN
        qq = math.nan
        lo = math.nan
        hi = math.nan
        if fin:
            outside = (x < -c.x_margin or x > 100.0 + c.x_margin
                       or (has_temperature and (temp < 0.0 or temp > 100.0))
                       or (has_p1 and (p1 < c.span_lo or p1 >= c.span_hi)))
            if dp_measured:
                dp = values[i, SLOT_DP]
                outside = outside or dp < c.dp_span_lo or dp >= c.dp_span_hi
            else:
                p2 = values[i, SLOT_P2]
                outside = outside or p2 < c.span_lo or p2 >= c.span_hi
                dp = p1 - p2
            if outside:
                f |= _OUT_OF_RANGE
            if has_temperature:
                sg = _grid(temp, _T_LO, _T_STEP, sg_t)
                ffpv = _grid(temp, _T_LO, _T_STEP, ffpv_t)
            else:
                sg = c.sg
                ffpv = c.ffpv
            x = min(max(x, 0.0), 100.0)
            fl = _interp(x, fl_x, fl_v)
            dp_max = choke_dp(p1 + c.patm, ffpv, fl) if has_p1 else math.inf
            valid = eq4_validity(dp, dp_max, c.dp_floor, 0.0)     # the controllers' core
            if valid & EQ4_REVERSE_FLOW:
                f |= _REVERSE
            if valid & EQ4_DP_LOW:
                f |= _LOW_DP
            if f & BAD_FLAGS == 0:
                if dp_max <= 0.0:
                    f |= _OUT_OF_RANGE
                else:
                    cv = table_value(cv_tab, x)
                    dcv = c.rel_u * cv
                    if res_x.size > 0:
                        dcv += _interp(x, res_x, res_v)
                    if sig_x.size > 0:
                        dcv += _interp(x, sig_x, sig_v)
                    if valid & EQ4_CHOKED:
                        f |= _CHOKED
                        d = dp_max
                        e = fl * fl * c.p1_err
                    else:
                        d = dp
                        e = c.dp_err
                    qq = eq4_flow(cv, d, sg)
                    hi = eq4_flow(cv + dcv, d + e, sg)
                    lo = eq4_flow(max(cv - dcv, 0.0), max(d - e, 0.0), sg)
        q[i] = qq
        q_lo[i] = lo
        q_hi[i] = hi
        flags[i] = f


# ------------------------------------------------------------------------- results
@dataclass(frozen=True, eq=False)
class FlowEstimate:
    """The soft meter's result for a set of samples (:meth:`SoftFlowMeter.estimate`).

    Attributes
    ----------
    flow, flow_low, flow_high : numpy.ndarray
        Estimated flow and its band [m³/s]; NaN exactly where :attr:`valid` is False.
    flags : numpy.ndarray
        uint16 bit set of :data:`FLAG_NAMES` per sample.
    time : numpy.ndarray or None
        Sample times [s], if given.
    """

    flow: np.ndarray
    flow_low: np.ndarray
    flow_high: np.ndarray
    flags: np.ndarray
    time: np.ndarray | None = None

    @property
    def valid(self) -> np.ndarray:
        """True for a sample without a bad flag (finite flow and band)."""
        return (self.flags & BAD_FLAGS) == 0

    def has(self, name: str) -> np.ndarray:
        """True where flag ``name`` (one of :data:`FLAG_NAMES`) is set."""
        if name not in FLAG_BITS:
            raise ValueError(f"name must be one of {', '.join(FLAG_NAMES)} (got {name!r})")
        return (self.flags & FLAG_BITS[name]) != 0

    def flag_names(self) -> list[str]:
        """The flags column of the CSV: each sample's ``;``-separated flag names."""
        return [flag_text(c) for c in self.flags]

    def counts(self) -> dict:
        """Number of samples carrying each flag, and ``valid``."""
        out = {name: int(np.count_nonzero(self.has(name))) for name in FLAG_NAMES}
        out["valid"] = int(np.count_nonzero(self.valid))
        return out

    def __len__(self) -> int:
        return int(self.flow.size)


@dataclass
class SoftMeterSummary:
    """What :meth:`FlowJob.run` did: samples, flag counts, flow range and speed.

    Attributes
    ----------
    log, out : pathlib.Path
        Input log and output CSV.
    samples : int
        Samples read (= rows written).
    valid : int
        Samples with a flow.
    counts : dict
        Samples carrying each flag.
    first_line : dict
        Line of the log where each flag first appears (absent if never).
    first_column : dict
        For ``malformed``, ``non_finite`` and ``time_order``: the column of that first
        sample's problem (``malformed`` with a wrong number of fields: ``"fields"``).
    notes : list of str
        What the meter assumed about the log (e.g. a temperature column it did not use).
    flow_mean, flow_min, flow_max : float
        Over the valid samples [m³/s] (NaN if none).
    elapsed : float
        Wall time [s].
    """

    log: Path
    out: Path
    samples: int = 0
    valid: int = 0
    counts: dict = field(default_factory=lambda: dict.fromkeys(FLAG_NAMES, 0))
    first_line: dict = field(default_factory=dict)
    first_column: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)
    flow_mean: float = math.nan
    flow_min: float = math.nan
    flow_max: float = math.nan
    elapsed: float = 0.0

    @property
    def rate(self) -> float:
        """Samples per second of wall time [1/s]."""
        return self.samples / self.elapsed if self.elapsed > 0 else math.inf

    def lines(self) -> list[str]:
        """The summary as text lines, every number with its unit."""
        share = 100.0 * self.valid / self.samples if self.samples else 0.0
        out = [f"{self.samples} samples from {self.log} -> {self.out} in {self.elapsed:.3g} s "
               f"({self.rate:.3g} samples/s)",
               f"  valid samples   {self.valid} ({share:.2f} %)"]
        for name in FLAG_NAMES:
            at = ""
            if name in self.first_line:
                col = self.first_column.get(name)
                what = ("" if col is None else ", the line's number of fields" if col == "fields"
                        else f", column {col}")
                at = f" (first at line {self.first_line[name]}{what})"
            out.append(f"  {name:<15} {self.counts[name]} samples{at}")
        if self.valid:
            out.append(f"  flow            mean {self.flow_mean:.6g} m³/s, min "
                       f"{self.flow_min:.6g} m³/s, max {self.flow_max:.6g} m³/s "
                       f"({self.flow_mean * 3600:.5g} m³/h mean)")
        out.extend(f"  note: {note}" for note in self.notes)
        return out


# ------------------------------------------------------------------------- the meter
@dataclass(frozen=True, eq=False)
class SoftFlowMeter:
    """Eq. 4 on logged samples, with its uncertainty band and flags (module docstring).

    Build it from a valve file with :meth:`from_valve`.

    Parameters
    ----------
    characteristic : CvCharacteristic
        Cv against opening [US Cv].
    meter : Instrument
        Datasheet of the two (identical) gauge pressure meters [Pa].
    specific_gravity : float
        G of the liquid at the valve file's conditions [-] (used without a temperature).
    vapour_pressure : float
        p_v of the liquid [Pa] (used without a temperature).
    water : bool
        True if the liquid is water: a logged temperature then sets G and p_v.
    fl_openings, fl_values : array_like
        F_L table [%], [-], linear in opening.
    cv_uncertainty : float
        Relative uncertainty of Cv [fraction of reading], >= 0.
    cv_residual_openings, cv_residual : array_like
        |residual| of a fitted characteristic at its data openings [%], [US Cv].
    atmospheric_pressure : float
        Gauge-to-absolute offset [Pa], > 0.
    critical_pressure : float
        p_c of the liquid [Pa] (F_F of IEC 60534-2-1).
    dp_floor : float or None
        |Δp| below which a sample is flagged ``dp_low`` [Pa]; default two resolution steps.
    frozen_time : float
        A run of identical p1 or p2 readings lasting this long from its first to its last
        sample flags ``pressure_frozen``, every sample of it [s], >= 0; 0 turns the time limit off;
        default 5 s (needs the sample times).
    frozen_samples : int
        A run of this many identical readings flags ``pressure_frozen`` too, >= 2; default 0 (no
        count limit). A run of :data:`MAX_RUN` samples is frozen whatever the limits.
    opening_margin : float
        Readings of the opening up to this far outside 0-100 % are clipped to the travel
        (a positioner's reading scatters around its end stops); farther ones flag
        ``out_of_range`` [% of travel], >= 0; default 0.5 %.
    cv_coverage : float
        Coverage factor k of the characteristic's own uncertainty: δCv(x) gains
        k·σ_Cv(x) of a fitted model (:meth:`valvelib.models.fitted_cv.FittedCv.cv_uncertainty`,
        Eq. 2's from its covariance), tabulated over opening [-], >= 0; default 0 (not used).
    piping : Piping, optional
        The valve's reducers (:class:`valvelib.models.piping.Piping`): Eq. 4 then uses the
        installed F_P·Cv and the choked limit F_LP/F_P in place of F_L (IEC 60534-2-1).
    kinematic_viscosity : float, optional
        ν of the liquid [m²/s]: the flow is multiplied by the Reynolds factor F_R(Re_v)
        (:func:`valvelib.models.piping.viscous_flow`; 1 in turbulent flow).
    fd : float
        Valve style modifier F_d for Re_v [-] (default a butterfly disk's).
    dp_meter : Instrument, optional
        Datasheet of the differential-pressure transmitter of samples that give Δp
        directly [Pa]; default: one meter of ``meter``'s datasheet.

    See Also
    --------
    valvelib.controllers.sensorless.SensorlessFlowController : the same Eq. 4 in a control loop.
    valvelib.analysis.error_budget.flow_error_budget : the error of Eq. 4 term by term.

    References
    ----------
    .. [1] "Flow control system design without flow meter sensor", Sensors and Actuators A:
       Physical, 2012, Section 2, Eq. 4.
    .. [2] IEC 60534-2-1:2011, Industrial-process control valves, Part 2-1: Flow capacity, sizing
       equations for fluid flow under installed conditions, clause 6 (choked flow of liquids).
    .. [3] JCGM 100:2008, Evaluation of measurement data, Guide to the expression of uncertainty in
       measurement (GUM), clause 5.1 (the law of propagation of uncertainty).
    """

    characteristic: CvCharacteristic
    meter: Instrument
    specific_gravity: float = 1.0
    vapour_pressure: float = 2339.0
    water: bool = True
    fl_openings: np.ndarray = field(default_factory=lambda: np.array([100.0]))
    fl_values: np.ndarray = field(default_factory=lambda: np.array([0.62]))
    cv_uncertainty: float = 0.0
    cv_residual_openings: np.ndarray = field(default_factory=lambda: np.empty(0))
    cv_residual: np.ndarray = field(default_factory=lambda: np.empty(0))
    atmospheric_pressure: float = 101325.0
    critical_pressure: float = 22.064e6
    dp_floor: float | None = None
    frozen_time: float = 5.0
    frozen_samples: int = 0
    opening_margin: float = 0.5
    cv_coverage: float = 0.0
    piping: Piping | None = None
    kinematic_viscosity: float | None = None
    fd: float = BUTTERFLY_FD
    dp_meter: Instrument | None = None

    def __post_init__(self):
        object.__setattr__(self, "characteristic",
                           as_characteristic(self.characteristic, "characteristic"))
        if not isinstance(self.meter, Instrument):
            raise TypeError("meter must be a valvelib Instrument (the pressure meters)")
        if self.dp_meter is not None and not isinstance(self.dp_meter, Instrument):
            raise TypeError("dp_meter must be a valvelib Instrument (the Δp transmitter) or "
                            "None")
        for name in ("specific_gravity", "atmospheric_pressure", "critical_pressure"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be > 0 (valid range (0, inf))")
            object.__setattr__(self, name, v)
        object.__setattr__(self, "vapour_pressure",
                           float(check_nonnegative(self.vapour_pressure, "vapour_pressure",
                                                   "Pa")))
        object.__setattr__(self, "cv_uncertainty",
                           float(check_nonnegative(self.cv_uncertainty, "cv_uncertainty")))
        object.__setattr__(self, "opening_margin",
                           float(check_nonnegative(self.opening_margin, "opening_margin", "%")))
        fx = np.ascontiguousarray(self.fl_openings, dtype=float).ravel()
        fv = np.ascontiguousarray(self.fl_values, dtype=float).ravel()
        if fx.size < 1 or fx.shape != fv.shape or np.any(np.diff(fx) <= 0) \
                or np.any(~(fv > 0)) or np.any(fv > 1):
            raise ValueError("fl_openings and fl_values must be of equal length >= 1, "
                             "openings increasing [%], values in (0, 1]")
        object.__setattr__(self, "fl_openings", fx)
        object.__setattr__(self, "fl_values", fv)
        rx = np.ascontiguousarray(self.cv_residual_openings, dtype=float).ravel()
        rv = np.ascontiguousarray(self.cv_residual, dtype=float).ravel()
        if rx.shape != rv.shape or np.any(np.diff(rx) <= 0) or np.any(~(rv >= 0)):
            raise ValueError("cv_residual_openings (increasing) [%] and cv_residual (>= 0) "
                             "[US Cv] must be of equal length")
        object.__setattr__(self, "cv_residual_openings", rx)
        object.__setattr__(self, "cv_residual", rv)
        object.__setattr__(self, "_dp_floor_default", self.dp_floor is None)
        if self.dp_floor is None:
            object.__setattr__(self, "dp_floor", 2.0 * self.meter.resolution)
        object.__setattr__(self, "dp_floor",
                           float(check_nonnegative(self.dp_floor, "dp_floor", "Pa")))
        n = self.frozen_samples
        if n != 0:
            n = check_int_at_least(n, "frozen_samples", 2)
        object.__setattr__(self, "frozen_samples", int(n))
        object.__setattr__(self, "frozen_time",
                           float(check_nonnegative(self.frozen_time, "frozen_time", "s")))
        if self.piping is not None and not isinstance(self.piping, Piping):
            raise TypeError("piping must be a valvelib.models.piping.Piping")
        if self.kinematic_viscosity is not None:
            object.__setattr__(self, "kinematic_viscosity", float(check_positive(
                self.kinematic_viscosity, "kinematic_viscosity", "m²/s")))
        object.__setattr__(self, "fd", float(check_in_range(self.fd, "fd", 1e-6, 1.0)))
        # the installation as the kernel sees it: F_P·Cv, F_LP/F_P, residuals through F_P
        curve, fl_kernel, res_kernel = installed_tables(self.characteristic, self.piping,
                                                        (fx, fv), (rx, rv))
        object.__setattr__(self, "_cv_tab", np.ascontiguousarray(curve.kernel_table(),
                                                                 dtype=float))
        object.__setattr__(self, "_fl_kernel", fl_kernel)
        object.__setattr__(self, "_res_kernel", res_kernel)
        k = float(check_nonnegative(self.cv_coverage, "cv_coverage"))
        object.__setattr__(self, "cv_coverage", k)
        sigma = (np.empty(0), np.empty(0))
        if k > 0.0:
            own = getattr(self.characteristic, "cv_uncertainty", None)
            if not callable(own):
                raise ValueError("cv_coverage > 0 needs a characteristic with its own "
                                 "uncertainty, cv_uncertainty(opening) (a fitted one)")
            grid = np.linspace(0.0, 100.0, 201)
            sigma = (grid, k * np.asarray(own(grid), dtype=float))
        object.__setattr__(self, "_sigma", sigma)

    @classmethod
    def from_valve(cls, valve, *, frozen_time: float = 5.0, frozen_samples: int = 0,
                   dp_floor: float | None = None, cv_coverage: float = 0.0) -> "SoftFlowMeter":
        """The soft meter of a valve file (a :class:`ValveSpec` or its path).

        Parameters
        ----------
        valve : ValveSpec or str or pathlib.Path
            The valve.
        frozen_time : float
            See the class; default 5 s [s].
        frozen_samples : int
            See the class; default 0 (no count limit).
        dp_floor : float, optional
            See the class [Pa].
        cv_coverage : float
            See the class; default 0 [-].
        """
        if not isinstance(valve, ValveSpec):
            check_path_like(valve, "valve", "valve file (TOML)", alternative="a ValveSpec")
        spec = valve if isinstance(valve, ValveSpec) else load_valve(valve)
        rx, rv = spec.cv_residual_envelope()
        if spec.is_water:  # the valve file's water, as ValveSpec gives it, G stored
            t = float(check_in_range(spec.temperature_c, "temperature_c", 0.0, 100.0, "°C"))
            sg, pv = _water_sg_at(t), float(water_vapour_pressure(t + 273.15))
        else:
            sg, pv = spec.specific_gravity(), spec.vapour_pressure()
        return cls(characteristic=spec.characteristic(), meter=spec.pressure_meter(),
                   specific_gravity=sg, vapour_pressure=pv, water=spec.is_water,
                   fl_openings=spec.fl_openings, fl_values=spec.fl_values,
                   cv_uncertainty=spec.cv_uncertainty, cv_residual_openings=rx,
                   cv_residual=rv, atmospheric_pressure=spec.atmospheric_pressure,
                   critical_pressure=spec.critical_pressure, dp_floor=dp_floor,
                   frozen_time=frozen_time, frozen_samples=frozen_samples,
                   cv_coverage=cv_coverage, piping=spec.piping,
                   kinematic_viscosity=spec.kinematic_viscosity(), fd=spec.fd,
                   dp_meter=None if spec.dp_meters is None else spec.dp_meter())

    # ---------------------------------------------------------------- bounds
    @property
    def dp_error(self) -> float:
        """δΔp, the bound of the error of Δp = p1 − p2 [Pa] (module docstring)."""
        m = self.meter
        return (2.0 * (m.accuracy * m.span + m.zero_floor) + m.resolution
                + 2.0 * math.sqrt(2.0) * m.noise_std)

    @staticmethod
    def _reading_error(m: Instrument) -> float:
        return m.accuracy * m.span + m.zero_floor + 0.5 * m.resolution + 2.0 * m.noise_std

    @property
    def p1_error(self) -> float:
        """δp1, the bound of the error of one reading [Pa] (for the choked flow's band)."""
        return self._reading_error(self.meter)

    @property
    def transmitter(self) -> Instrument:
        """What reads Δp directly: :attr:`dp_meter`, or one meter of :attr:`meter`'s
        datasheet."""
        return self.meter if self.dp_meter is None else self.dp_meter

    @property
    def dp_transmitter_error(self) -> float:
        """δΔp of one Δp transmitter [Pa]: accuracy·span + zero_floor + ½·resolution +
        2·σ_noise of :attr:`transmitter` (one reading; module docstring)."""
        return self._reading_error(self.transmitter)

    def dp_floor_for(self, pressures=GAUGE_PRESSURES) -> float:
        """|Δp| below which a sample is ``dp_low`` [Pa], for samples with the pressure
        channels ``pressures`` (:data:`GAUGE_PRESSURES`, :data:`DP_PRESSURES` or
        :data:`DP_ONLY`): the given ``dp_floor``, else two resolution steps of what reads
        Δp."""
        if self._dp_floor_default and SLOT_DP in pressures:
            return 2.0 * self.transmitter.resolution
        return self.dp_floor

    # ---------------------------------------------------------------- running
    def _ffpv(self) -> float:
        return critical_pressure_ratio(self.vapour_pressure, self.critical_pressure) \
            * self.vapour_pressure

    def new_state(self) -> dict:
        """Fresh state of a stream of samples: no run of readings, no previous time."""
        runs = np.zeros((2, 4))
        runs[:, 0] = runs[:, 2] = math.nan
        return {"runs": runs, "time": np.array([math.nan])}

    def _frozen(self, values, state, final, pressures=GAUGE_PRESSURES):
        """The frozen samples of ``values`` and how many of them are decided."""
        frozen = np.zeros(values.shape[0], dtype=np.bool_)
        cut = frozen_runs(values, np.array(pressures, dtype=np.int64), state["runs"],
                          self.frozen_samples, self.frozen_time, bool(final), frozen)
        return frozen, cut

    def _run(self, values, malformed, text_slots, frozen, has_temperature, state,
             check_time=True, pressures=GAUGE_PRESSURES):
        if has_temperature and not self.water:
            raise ValueError("temperature_c applies only to water: this valve's liquid is "
                             "given by its specific gravity")
        n = values.shape[0]
        q, lo, hi = np.empty(n), np.empty(n), np.empty(n)
        flags = np.empty(n, dtype=np.uint16)
        sg_t, ffpv_t = _water_tables() if has_temperature else (np.ones(1), np.zeros(1))
        tables = (self._cv_tab, self.cv_residual_openings, self._res_kernel, *self._fl_kernel,
                  sg_t, ffpv_t, *self._sigma)
        soft_meter_kernel((values, malformed, text_slots), frozen,
                          self.params(has_temperature, check_time, pressures), tables,
                          state["time"], (q, lo, hi, flags))
        if self.kinematic_viscosity is not None:
            self._reynolds(values[:, SLOT_OPENING], flags, q, lo, hi)
        return q, lo, hi, flags

    def _reynolds(self, opening, flags, q, lo, hi):
        """Eq. 4's flows times the Reynolds factor F_R of each valid sample, in place."""
        fl = np.interp(opening, self.fl_openings, self.fl_values)
        x = np.clip(opening, 0.0, 100.0)
        for i in np.nonzero(((flags & BAD_FLAGS) == 0) & (q > 0))[0]:
            cv = float(self.characteristic.cv(float(x[i])))
            if cv <= 0.0:
                continue
            args = (cv, self.kinematic_viscosity, float(fl[i]), self.fd, self.piping,
                    self.piping.valve_diameter if self.piping is not None else 0.1)
            factor = viscous_flow(float(q[i]), *args) / q[i]
            if factor < 1.0:
                q[i] *= factor
                lo[i] *= factor
                hi[i] *= factor

    def params(self, has_temperature: bool = False, check_time: bool = True,
               pressures=GAUGE_PRESSURES) -> np.ndarray:
        """The kernel's :data:`SOFT_METER_PARAMETERS` record [SI] (with or without a logged
        temperature, with or without the time-order check, for samples with the pressure
        channels ``pressures``: :data:`GAUGE_PRESSURES`, :data:`DP_PRESSURES` or
        :data:`DP_ONLY`)."""
        pressures = tuple(pressures)
        if pressures not in (GAUGE_PRESSURES, DP_PRESSURES, DP_ONLY):
            raise ValueError("pressures must be GAUGE_PRESSURES, DP_PRESSURES or DP_ONLY "
                             f"(got {pressures!r})")
        m, d = self.meter, self.transmitter
        measured = SLOT_DP in pressures
        slots = (SLOT_TIME, SLOT_OPENING, *pressures) + (
            (SLOT_TEMPERATURE,) if has_temperature else ())
        return SOFT_METER_PARAMETERS.pack(
            sg=self.specific_gravity, ffpv=self._ffpv(), patm=self.atmospheric_pressure,
            span_lo=float(m.span_lo), span_hi=float(m.span_hi), dp_span_lo=float(d.span_lo),
            dp_span_hi=float(d.span_hi),
            dp_err=self.dp_transmitter_error if measured else self.dp_error,
            p1_err=self.p1_error, dp_floor=self.dp_floor_for(pressures),
            x_margin=self.opening_margin, rel_u=self.cv_uncertainty,
            required=float(sum(1 << k for k in slots)),
            has_p1=1.0 if SLOT_P1 in pressures else 0.0, dp_measured=1.0 if measured else 0.0,
            has_temperature=1.0 if has_temperature else 0.0,
            check_time=1.0 if check_time else 0.0)

    def estimate(self, opening, p1=None, p2=None, temperature_c=None, time=None, *,
                 dp=None) -> FlowEstimate:
        """Eq. 4 with its band and flags for arrays of samples (a notebook's entry point).

        Give the pressure drop as ``p1`` and ``p2`` (two gauge meters) or as ``dp`` (one
        Δp transmitter), with ``p1`` beside it or not (without it no choked-flow check).

        Parameters
        ----------
        opening : array_like
            Valve opening [% of travel].
        p1, p2 : array_like
            Gauge pressures upstream and downstream [Pa].
        temperature_c : array_like, optional
            Water temperature of each sample [°C] (water only).
        time : array_like, optional
            Sample times [s] (a NaN time flags ``non_finite`` and one not above the
            previous sample's ``time_order``, as in a log). Without times only
            ``frozen_samples`` (and :data:`MAX_RUN`) can make a run frozen.
        dp : array_like, optional
            Differential pressure p1 − p2 read by one transmitter [Pa], in place of ``p2``.

        Returns
        -------
        FlowEstimate

        Examples
        --------
        >>> from valvelib.models.cv import flow_from_cv
        >>> from valvelib.models.logistic import PAPER_CV
        >>> from valvelib.models.instruments import pressure_meter
        >>> meter = SoftFlowMeter(PAPER_CV, pressure_meter(), specific_gravity=1.0)
        >>> est = meter.estimate([50.0, 50.0], [150e3, 120e3], [130e3, 130e3])
        >>> bool(abs(est.flow[0] - flow_from_cv(PAPER_CV.cv(50.0), 20e3)) < 1e-12)
        True
        >>> est.flag_names()
        ['', 'reverse_flow']
        >>> bool(meter.estimate([50.0], dp=[20e3]).flow[0] == est.flow[0])
        True
        """
        if dp is None and (p1 is None or p2 is None):
            raise ValueError("p1 and p2 (two gauge meters [Pa]) or dp (one Δp transmitter "
                             "[Pa], p1 optional) are required")
        if dp is not None and p2 is not None:
            raise ValueError("give p2 or dp, not both (both say the pressure drop)")
        pressures = GAUGE_PRESSURES if dp is None else DP_ONLY if p1 is None else DP_PRESSURES
        opening = as_samples(opening, "opening", "[%]")
        p1, p2, dp, temperature_c, time = (
            None if v is None else as_samples(v, name, unit) for v, name, unit in (
                (p1, "p1", "[Pa]"), (p2, "p2", "[Pa]"), (dp, "dp", "[Pa]"),
                (temperature_c, "temperature_c", "[°C]"), (time, "time", "[s]")))
        x = np.asarray(opening, dtype=float).ravel()
        n = x.size
        values = np.full((n, len(_SLOT_NAMES)), math.nan)
        given = {SLOT_TIME: ("time", np.zeros(n) if time is None else time),
                 SLOT_OPENING: ("opening", x), SLOT_P1: ("p1", p1), SLOT_P2: ("p2", p2),
                 SLOT_DP: ("dp", dp), SLOT_TEMPERATURE: ("temperature_c", temperature_c)}
        for slot, (name, c) in given.items():
            if c is None:
                continue
            c = np.asarray(c, dtype=float).ravel()
            if c.size != n:
                raise ValueError(f"{name} must have one value per sample ({n}), got {c.size}")
            values[:, slot] = c
        has_t = temperature_c is not None
        state = self.new_state()
        frozen, _ = self._frozen(values, state, True, pressures)
        q, lo, hi, flags = self._run(values, np.zeros(n, dtype=np.bool_),
                                     np.zeros(n, dtype=np.int64), frozen, has_t, state,
                                     check_time=time is not None, pressures=pressures)
        return FlowEstimate(flow=q, flow_low=lo, flow_high=hi, flags=flags,
                            time=None if time is None else values[:, SLOT_TIME].copy())

    def prepare(self, log, out, block_bytes: int = BLOCK_BYTES) -> "FlowJob":
        """Check a log and open the output, before any sample is processed.

        Parameters
        ----------
        log : str or pathlib.Path
            Plant log CSV (:mod:`valvelib.io.plant_log`).
        out : str or pathlib.Path
            Output CSV (:data:`OUTPUT_COLUMNS`); overwritten.
        block_bytes : int
            Bytes of log per block (bounded memory).

        Raises
        ------
        LogFormatError
            The log cannot be read or lacks a column.
        ValueError
            ``out`` is the log.
        OSError
            The output cannot be written.

        A ``temperature_c`` column sets the water's G and p_v sample by sample; for a liquid
        given by its specific gravity it is not used (the valve file's G and p_v apply) and
        the summary says so in a note. A log of ``dp_pa`` gets a note of what it cannot
        check without ``p1_pa``, and of the datasheet its Δp is read with when the meter
        has no :attr:`dp_meter`.
        """
        header = read_log_header(log)
        notes = []
        use_temperature = header.has_temperature
        if header.has_temperature and not self.water:
            use_temperature = False
            header = dataclasses.replace(header, has_temperature=False, slots=np.where(
                header.slots == SLOT_TEMPERATURE, -1, header.slots))
            notes.append(f"the log's temperature_c is not used: the valve file gives the "
                         f"liquid's specific gravity G = {self.specific_gravity:g} (and "
                         f"vapour pressure {self.vapour_pressure:g} Pa), which apply to "
                         "every sample")
        if header.has_dp and self.dp_meter is None:
            m = self.meter
            notes.append(f"dp_pa is read as one meter of the pressure meters' datasheet "
                         f"({m.name}, span {m.span_lo:g} to {m.span_hi:g} Pa, "
                         f"δΔp = {self.dp_transmitter_error:.4g} Pa): a [dp_meter] table in "
                         "the valve file gives the transmitter's own")
        if header.has_dp and not header.has_p1:
            notes.append("the log has no p1_pa: choked flow is not checked (a choked sample "
                         "keeps Eq. 4's flow, an overestimate), nor the upstream pressure's "
                         "span, vapour-pressure margin or frozen readings")
        out = Path(out)
        if out.exists() and os.path.samefile(out, header.path):
            raise ValueError(f"{out}: the output would overwrite the log")
        if out.is_dir():
            raise IsADirectoryError(21, "Is a directory", str(out))
        fh = open(out, "wb")
        return FlowJob(meter=self, header=header, out=out, fh=fh, block_bytes=block_bytes,
                       use_temperature=use_temperature, notes=notes)


@dataclass
class FlowJob:
    """A checked log and an open output, ready to :meth:`run` (:meth:`SoftFlowMeter.prepare`)."""

    meter: SoftFlowMeter
    header: LogHeader
    out: Path
    fh: object
    block_bytes: int = BLOCK_BYTES
    use_temperature: bool = True
    notes: list = field(default_factory=list)

    @property
    def columns(self) -> tuple:
        """The output's columns: :data:`OUTPUT_COLUMNS`, or for a log of timestamps
        :data:`TIMESTAMP_OUTPUT_COLUMNS`."""
        return TIMESTAMP_OUTPUT_COLUMNS if self.header.timestamps else OUTPUT_COLUMNS

    def _decided(self, state):
        """Yield ``(block, frozen)``: the log's samples block by block, each with its frozen
        samples, once decided.

        The samples from the start of a run of identical readings still open at the end of
        a block (it may yet become frozen) are not yielded with it: the next block is read
        from the line of the first of them, so they are parsed again with the samples that
        decide them (a block that one open run fills is read again twice as long). No
        block is ever joined to another.
        """
        header, size = self.header, self.block_bytes
        offset, line = header.data_offset, header.line + 1
        pressures = header.pressure_slots
        with open(header.path, "rb", buffering=0) as fh:
            while True:
                span = read_log_span(header, fh, offset, line, size)
                block = span.block
                frozen, cut = self.meter._frozen(block.values, state, span.eof, pressures)
                if cut == 0 and len(block) and not span.eof:
                    size *= 2
                    continue
                if cut:
                    yield (block if cut == len(block) else block.head(cut)), frozen[:cut]
                if span.eof:
                    return
                offset, line = span.resume(cut)
                size = self.block_bytes

    def run(self) -> SoftMeterSummary:
        """Stream the log through the meter into the output; return the summary.

        The samples of a run of identical readings that may still become frozen at the end
        of a block are read again at the head of the next one (at most the samples of one
        run: ``frozen_time``, ``frozen_samples`` or :data:`MAX_RUN`), so the output does not
        depend on the block size.
        """
        t0 = _time.perf_counter()
        summary = SoftMeterSummary(log=self.header.path, out=self.out, notes=list(self.notes))
        state = self.meter.new_state()
        totals = [0.0]
        pressures = self.header.pressure_slots
        needed = (SLOT_TIME, SLOT_OPENING, *pressures) + (
            (SLOT_TEMPERATURE,) if self.use_temperature else ())
        names = self.header.slot_names
        blocks = self._decided(state)
        written = [None]

        def write(done, q, lo, hi, flags):
            """Format and write ``done`` in the writer thread, after the block before it."""
            if written[0] is not None:
                written[0].result()
            written[0] = writer.submit(lambda: self.fh.write(_format(done, q, lo, hi, flags)))

        # Three stages, each a thread (the kernels release the GIL): one worker reads,
        # parses and decides the frozen runs of the next block, this thread estimates the
        # current one, another formats and writes the one before it, in order: three blocks
        # in memory.
        try:
            with ThreadPoolExecutor(max_workers=1) as pool, \
                    ThreadPoolExecutor(max_workers=1) as writer:
                self.fh.write((",".join(self.columns) + "\n").encode())
                pending = pool.submit(next, blocks, None)
                while (item := pending.result()) is not None:
                    pending = pool.submit(next, blocks, None)
                    done, frozen = item
                    q, lo, hi, flags = self.meter._run(
                        done.values, done.malformed, done.text_slots, frozen,
                        self.use_temperature, state, pressures=pressures)
                    write(done, q, lo, hi, flags)
                    _tally(summary, done, q, flags, needed, names)
                    good = (flags & BAD_FLAGS) == 0
                    totals[0] += float(np.sum(q[good]))
                if written[0] is not None:
                    written[0].result()
        finally:
            blocks.close()
            self.fh.close()
        total = totals[0]
        if summary.valid:
            summary.flow_mean = total / summary.valid
        summary.elapsed = _time.perf_counter() - t0
        return summary


def _format(block: LogBlock, q, lo, hi, flags) -> memoryview:
    cols = np.empty((q.size, 3))
    cols[:, 0], cols[:, 1], cols[:, 2] = q, lo, hi
    return format_rows(block, cols, (flags & BAD_FLAGS) == 0, flags, _CODE_TABLE)


def _tally(summary: SoftMeterSummary, block: LogBlock, q, flags, needed, names):
    summary.samples += q.size
    good = (flags & BAD_FLAGS) == 0
    n_good = int(np.count_nonzero(good))
    summary.valid += n_good
    if n_good:
        qg = q[good]
        lo, hi = float(qg.min()), float(qg.max())
        summary.flow_min = lo if math.isnan(summary.flow_min) else min(summary.flow_min, lo)
        summary.flow_max = hi if math.isnan(summary.flow_max) else max(summary.flow_max, hi)
    if np.any(flags):
        for name in FLAG_NAMES:
            hit = np.flatnonzero(flags & FLAG_BITS[name])
            if hit.size:
                summary.counts[name] += int(hit.size)
                if name not in summary.first_line:
                    summary.first_line[name] = int(block.lines[hit[0]])
                    column = _first_column(name, block, hit[0], needed, names)
                    if column is not None:
                        summary.first_column[name] = column


def _first_column(name: str, block: LogBlock, i: int, needed, names):
    """The column behind flag ``name`` on sample ``i`` (None if not one column's), among
    the value slots ``needed``, named ``names`` (by slot)."""
    if name == "time_order":
        return names[SLOT_TIME]
    if name == "malformed":
        text = int(block.text_slots[i])
        slots = [k for k in range(len(names)) if text >> k & 1]
        return names[slots[0]] if slots else "fields"
    if name == "non_finite":
        text = int(block.text_slots[i])
        for k in needed:
            if not (text >> k & 1) and not math.isfinite(block.values[i, k]):
                return names[k]
    return None


def estimate_flow(valve, opening, p1=None, p2=None, temperature_c=None, time=None, *,
                  dp=None, frozen_time: float = 5.0, frozen_samples: int = 0) -> FlowEstimate:
    """Eq. 4 with its band and flags for arrays of samples of a valve file's valve.

    Parameters
    ----------
    valve : ValveSpec or str or pathlib.Path
        The valve (:func:`valvelib.io.valve_file.load_valve`).
    opening : array_like
        Valve opening [% of travel].
    p1, p2 : array_like
        Gauge pressures upstream and downstream [Pa] (``p1`` optional with ``dp``).
    temperature_c : array_like, optional
        Water temperature [°C].
    time : array_like, optional
        Sample times [s].
    dp : array_like, optional
        Differential pressure read by one transmitter [Pa], in place of ``p2`` (read with
        the valve file's ``[dp_meter]``, else its pressure meters' datasheet).
    frozen_time : float
        Duration of a run of identical pressure readings that flags it ``pressure_frozen``
        [s] (0: no time limit; needs ``time``).
    frozen_samples : int
        Length of such a run that flags it ``pressure_frozen`` (0: no count limit).

    Returns
    -------
    FlowEstimate
    """
    meter = SoftFlowMeter.from_valve(valve, frozen_time=frozen_time,
                                     frozen_samples=frozen_samples)
    return meter.estimate(opening, p1, p2, temperature_c=temperature_c, time=time, dp=dp)


def estimate_flow_file(log, valve, out, *, frozen_time: float = 5.0,
                       frozen_samples: int = 0, block_bytes: int = BLOCK_BYTES) -> SoftMeterSummary:
    """The soft flow meter on a plant log CSV, streamed into an output CSV.

    Reads ``time_s`` (seconds, or ISO 8601 timestamps; or a ``timestamp`` column),
    ``opening_pct`` and ``p1_pa, p2_pa`` or ``dp_pa`` [, ``p1_pa``] [, ``temperature_c``]
    (:mod:`valvelib.io.plant_log`) and writes one row per sample:
    ``time_s, flow_m3_per_s, flow_low_m3_per_s, flow_high_m3_per_s, flags``, after the
    logged ``timestamp`` for a log of timestamps.

    Parameters
    ----------
    log : str or pathlib.Path
        The plant log.
    valve : ValveSpec or str or pathlib.Path
        The valve file.
    out : str or pathlib.Path
        Output CSV.
    frozen_time : float
        Duration of a run of identical pressure readings that flags it ``pressure_frozen``
        [s] (0: no time limit).
    frozen_samples : int
        Length of such a run that flags it ``pressure_frozen`` (0: no count limit).
    block_bytes : int
        Bytes of log per block.

    Returns
    -------
    SoftMeterSummary
    """
    meter = SoftFlowMeter.from_valve(valve, frozen_time=frozen_time,
                                     frozen_samples=frozen_samples)
    return meter.prepare(log, out, block_bytes=block_bytes).run()
