"""Logged plant data, streamed: a compiled CSV reader of the log and writer of the result.

A plant log is a CSV file whose header names its columns with their units:

==================  =========  =================================================
column              unit       meaning
==================  =========  =================================================
``time_s``          s          time of the sample, or an ISO 8601 timestamp
``timestamp``       -          the same, under another name (one of the two)
``opening_pct``     %          valve opening, 0-100 % of travel
``p1_pa``           Pa         upstream pressure, gauge
``p2_pa``           Pa         downstream pressure, gauge
``dp_pa``           Pa         differential pressure p1 − p2 of one Δp transmitter
``temperature_c``   °C         water temperature (optional)
==================  =========  =================================================

The pressure drop comes either from two gauge pressures (``p1_pa`` and ``p2_pa``) or from
one differential-pressure transmitter (``dp_pa``), with ``p1_pa`` optional beside it (it
gives the choked-flow limit); a log with both ``p2_pa`` and ``dp_pa`` is refused, as it
would say Δp twice.

**Time.** The time column holds seconds (``12.5``) or ISO 8601 timestamps
(``2024-03-01T12:00:00``, ``2024-03-01 12:00:00.125``, ``...Z``, ``...+02:00``; date and
time, the time to the minute or second with any fraction, read to the nanosecond). The
first sample whose time can be read decides which: in a log of seconds a timestamp is not
a time, and in a log of timestamps neither is a number nor a timestamp without a UTC offset
when the first has one (or the reverse). Timestamps with an offset are converted to UTC;
timestamps without one are taken as written (local time). A timestamp becomes ``time_s``,
the seconds from the first sample's timestamp, computed exactly from the integer seconds
and nanoseconds (:attr:`LogBlock.time_sec`, :attr:`LogBlock.time_ns`).

Other columns (tag names, status words) are allowed and ignored. Lines starting with
``#`` are comments and blank lines are skipped, before or after the header; every other
line is one sample. A sample is never dropped: a field that is empty, ``nan`` or ``inf``
(any case, signed) reads as NaN or ±inf (a *missing* value), a field of text that is not a
number (``ERR``, ``abc``, a time of the other kind) reads as NaN and marks the sample
*malformed* (the column is noted in :attr:`LogBlock.text_slots`), and so does a line with a
different number of fields than the header, so the estimator above this layer can flag it.

The file is read in blocks of whole lines (a few MiB, :data:`BLOCK_BYTES`), each with one
read into a buffer of its own, and parsed there by a numba kernel in one pass over the
bytes, so a log of any length runs in bounded memory and no block is copied to join
another; :func:`read_log_span` reads from any sample's line, so a block can start again
from a sample of the one before (:meth:`LogSpan.resume`). A
number is parsed exactly (correctly rounded, as ``float()``) when its digits, read as an
integer m with the number = m·10^k, have at most 15 digits and |k| <= 22
(``250123.4`` = 2501234·10^-1; plant data always are); any other is within a few units in
its last place.

The writer (:func:`format_rows`) copies each sample's time field as it was written in the
log (so output rows match input rows exactly; for a log of timestamps it follows it with
``time_s``, the seconds from the first timestamp, as an exact decimal), then the value
columns with seven significant digits (``2.366512e-02``), empty where a sample has no
value, then a text column of flags.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numba import njit

__all__ = ["LogFormatError", "LogHeader", "LogBlock", "LogSpan", "LOG_COLUMNS", "DP_COLUMNS",
           "TIME_COLUMNS", "OPTIONAL_COLUMNS", "BLOCK_BYTES", "read_log_header",
           "iter_log_blocks", "read_log_span", "read_plant_log", "format_rows", "code_table",
           "parse_number", "parse_timestamp", "SLOT_TIME", "SLOT_OPENING", "SLOT_P1", "SLOT_P2",
           "SLOT_TEMPERATURE", "SLOT_DP", "TIME_NONE", "TIME_SECONDS", "TIME_LOCAL",
           "TIME_UTC"]

#: Columns of a log of two gauge pressures, in their units (s, % of travel, Pa gauge, Pa
#: gauge).
LOG_COLUMNS = ("time_s", "opening_pct", "p1_pa", "p2_pa")
#: Columns of a log of one differential-pressure transmitter (s, % of travel, Pa); a
#: ``p1_pa`` beside it is optional.
DP_COLUMNS = ("time_s", "opening_pct", "dp_pa")
#: Names the time column may have (seconds or ISO 8601 timestamps under either).
TIME_COLUMNS = ("time_s", "timestamp")
#: Optional columns: the water temperature [°C].
OPTIONAL_COLUMNS = ("temperature_c",)
#: Slots of the parsed values (columns of :attr:`LogBlock.values`).
SLOT_TIME, SLOT_OPENING, SLOT_P1, SLOT_P2, SLOT_TEMPERATURE, SLOT_DP = range(6)
_N_SLOTS = 6
_SLOT_OF = {"time_s": SLOT_TIME, "timestamp": SLOT_TIME, "opening_pct": SLOT_OPENING,
            "p1_pa": SLOT_P1, "p2_pa": SLOT_P2, "temperature_c": SLOT_TEMPERATURE,
            "dp_pa": SLOT_DP}
#: Kinds of time a log holds: none read yet, seconds, timestamps without a UTC offset
#: (local), timestamps with one (converted to UTC).
TIME_NONE, TIME_SECONDS, TIME_LOCAL, TIME_UTC = range(4)
#: Bytes read at a time (whole lines): 4 MiB, about 100 000 samples.
BLOCK_BYTES = 4 << 20

_POW10 = np.array([10.0 ** k for k in range(23)])
#: 10^k for k = -324 ... 309 (index k + 324), the powers that bracket every double.
_POW10_ALL = np.array([float(f"1e{k}") for k in range(-324, 310)])
#: 10^(6 - e) for e = 306 ... -306 (index 306 - e): the scale of a 7-digit mantissa.
_POW10_SCALE = np.array([float(f"1e{6 - e}") for e in range(306, -307, -1)])
#: "00" ... "99": two decimal digits at a time.
_DIGIT_PAIRS = np.frombuffer("".join(f"{k:02d}" for k in range(100)).encode(),
                             dtype=np.uint8).copy()
#: "0000" ... "9999": four decimal digits at a time.
_DIGIT_QUADS = np.frombuffer("".join(f"{k:04d}" for k in range(10000)).encode(),
                             dtype=np.uint8).copy()
#: Days before each month in a common year.
_MONTH_DAYS = np.array([31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31], dtype=np.int64)


class LogFormatError(ValueError):
    """A plant log that cannot be read at all (no file, no header, a missing column)."""


@dataclass(frozen=True)
class LogHeader:
    """The header of a plant log and the kind of its time (:func:`read_log_header`).

    Attributes
    ----------
    path : pathlib.Path
        The log file.
    names : tuple of str
        Column names as written.
    slots : numpy.ndarray
        For each column, its value slot (``SLOT_*``) or -1 for an ignored column.
    has_temperature : bool
        True when the log has a ``temperature_c`` column.
    line : int
        Line number of the header (1-based).
    data_offset : int
        Byte offset of the first line after the header.
    has_p1, has_p2, has_dp : bool
        Which pressure columns the log has: ``p1_pa`` and ``p2_pa``, or ``dp_pa`` with or
        without ``p1_pa``.
    time_name : str
        Name of the time column (``time_s`` or ``timestamp``).
    time_kind : int
        ``TIME_SECONDS``, ``TIME_LOCAL`` or ``TIME_UTC``: decided by the first sample whose
        time can be read (``TIME_NONE`` if none can).
    epoch_sec, epoch_ns : int
        For timestamps: the first one, in seconds since 1970-01-01 (UTC, or as written
        for local time) and nanoseconds; ``time_s`` counts from it.
    """

    path: Path
    names: tuple
    slots: np.ndarray
    has_temperature: bool
    line: int
    data_offset: int
    has_p1: bool = True
    has_p2: bool = True
    has_dp: bool = False
    time_name: str = "time_s"
    time_kind: int = TIME_SECONDS
    epoch_sec: int = 0
    epoch_ns: int = 0

    @property
    def timestamps(self) -> bool:
        """True when the log's time is ISO 8601 timestamps (``time_s`` counted from the
        first)."""
        return self.time_kind in (TIME_LOCAL, TIME_UTC) or (
            self.time_kind == TIME_NONE and self.time_name == "timestamp")

    @property
    def slot_names(self) -> tuple:
        """The column name of each value slot (``SLOT_*``), as in the header, or the
        canonical name of a column the log does not have."""
        out = ["time_s", "opening_pct", "p1_pa", "p2_pa", "temperature_c", "dp_pa"]
        out[SLOT_TIME] = self.time_name
        return tuple(out)

    @property
    def pressure_slots(self) -> tuple:
        """The pressure channels the log has, as value slots: ``(SLOT_P1, SLOT_P2)``,
        ``(SLOT_P1, SLOT_DP)`` or ``(SLOT_DP,)``."""
        return tuple(s for s, has in ((SLOT_P1, self.has_p1), (SLOT_P2, self.has_p2),
                                      (SLOT_DP, self.has_dp)) if has)


@dataclass(frozen=True, eq=False)
class LogBlock:
    """The samples of one block of whole lines.

    Attributes
    ----------
    buf : numpy.ndarray
        The block's bytes (uint8); ``time_start``/``time_end`` index into it.
    values : numpy.ndarray
        (n, 6) float64: time [s], opening [%], p1 [Pa], p2 [Pa], temperature [°C], Δp [Pa]
        (NaN where a field is missing or not a number, or the log has no such column).
    malformed : numpy.ndarray
        bool, True where the line's number of fields differs from the header's or a field
        holds text that is not a number.
    time_start, time_end : numpy.ndarray
        Byte span of each sample's time text (empty when it is not a time).
    lines : numpy.ndarray
        Line number of each sample (1-based).
    text_slots : numpy.ndarray
        int64 bit set per sample: bit ``k`` when the field of slot ``k`` (``SLOT_*``) holds
        text that is not a number (such a sample is also :attr:`malformed`); None: none.
    time_sec, time_ns : numpy.ndarray
        int64, for a log of timestamps: each sample's time from the first timestamp in
        whole seconds and nanoseconds (0 <= ns < 10^9); None: zeros.
    timestamps : bool
        True when the log's time is timestamps (the writer adds ``time_s`` after each).
    """

    buf: np.ndarray
    values: np.ndarray
    malformed: np.ndarray
    time_start: np.ndarray
    time_end: np.ndarray
    lines: np.ndarray
    text_slots: np.ndarray | None = None
    time_sec: np.ndarray | None = None
    time_ns: np.ndarray | None = None
    timestamps: bool = False

    def __post_init__(self):
        for name in ("text_slots", "time_sec", "time_ns"):
            if getattr(self, name) is None:
                object.__setattr__(self, name, np.zeros(len(self), dtype=np.int64))

    def __len__(self) -> int:
        return int(self.values.shape[0])

    def head(self, stop: int) -> "LogBlock":
        """The first ``stop`` samples, sharing this block's arrays (no copy)."""
        index = slice(None, stop)
        return LogBlock(buf=self.buf, values=self.values[index],
                        malformed=self.malformed[index], time_start=self.time_start[index],
                        time_end=self.time_end[index], lines=self.lines[index],
                        text_slots=self.text_slots[index], time_sec=self.time_sec[index],
                        time_ns=self.time_ns[index], timestamps=self.timestamps)


# ------------------------------------------------------------------------- kernels
@njit(cache=True, nogil=True, inline="always")
def _is_space(c):
    return c == 32 or c == 9 or c == 13 or c == 34  # space, tab, CR, double quote


@njit(cache=True, nogil=True, inline="always")
def _ends_field(c):
    return c == 44 or c == 10  # comma, newline


@njit(cache=True, nogil=True, inline="always")
def _scaled(mant, exp10):
    """mant·10^exp10 as a double (correctly rounded for mant < 2^53, |exp10| <= 22)."""
    v = float(mant)
    if mant == 0:
        return 0.0
    if exp10 > 0:
        while exp10 > 22:
            v *= 1e22
            exp10 -= 22
        v *= _POW10[exp10]
    elif exp10 < 0:
        while exp10 < -22:
            v /= 1e22
            exp10 += 22
        v /= _POW10[-exp10]
    return v


@njit(cache=True, nogil=True, inline="always")
def _field(buf, s, n):
    """The number in the field starting at ``buf[s]``, read in one pass.

    The field ends at the next comma or newline, or at ``n``. Returns
    ``(value, ok, a, b, q)``: the value (NaN unless ``ok``; ±inf for a number too large
    for a double, which is not text), whether the field is one number, ``a:b`` the field
    trimmed of spaces and quotes, and ``q`` the index of its end.
    """
    while s < n and _is_space(buf[s]):
        s += 1
    a = s
    p = s
    neg = False
    if p < n and (buf[p] == 45 or buf[p] == 43):
        neg = buf[p] == 45
        p += 1
    mant = 0
    nd = 0
    exp10 = 0
    digits = 0
    while p < n:
        d = buf[p] - 48
        if d < 0 or d > 9:
            break
        digits += 1
        if nd < 19:
            mant = mant * 10 + d
            if mant > 0:
                nd += 1
        else:
            exp10 += 1
        p += 1
    if p < n and buf[p] == 46:
        p += 1
        while p < n:
            d = buf[p] - 48
            if d < 0 or d > 9:
                break
            digits += 1
            if nd < 19:
                mant = mant * 10 + d
                if mant > 0:
                    nd += 1
                exp10 -= 1
            p += 1
    good = digits > 0
    if good and p < n and (buf[p] == 101 or buf[p] == 69):
        p += 1
        eneg = False
        if p < n and (buf[p] == 45 or buf[p] == 43):
            eneg = buf[p] == 45
            p += 1
        ed = 0
        ev = 0
        while p < n:
            d = buf[p] - 48
            if d < 0 or d > 9:
                break
            if ev < 100000:
                ev = ev * 10 + d
            ed += 1
            p += 1
        if ed == 0:
            good = False
        exp10 += -ev if eneg else ev
    b = p
    while p < n and _is_space(buf[p]):
        p += 1
    if p < n and not _ends_field(buf[p]):
        good = False
        while p < n and not _ends_field(buf[p]):
            p += 1
        b = p
        while b > a and _is_space(buf[b - 1]):
            b -= 1
    if not good:
        return math.nan, False, a, b, p
    v = _scaled(mant, exp10)
    if not math.isfinite(v):  # a number too large for a double: infinite, not text
        return (-math.inf if neg else math.inf), False, a, b, p
    return (-v if neg else v), True, a, b, p


@njit(cache=True, nogil=True, inline="always")
def _number_field(buf, s, n):
    """:func:`_field` of the field starting at ``buf[s]``, read at once when it is a plain
    decimal (an optional ``-``, at most 18 digits with an optional point, then a comma, a
    newline or ``n``), the form of nearly every field of a plant log; any other form goes
    to :func:`_field`. Both give the same result (the same mantissa and exponent)."""
    p = s
    neg = False
    if p < n and buf[p] == 45:
        neg = True
        p += 1
    mant = 0
    digits = 0
    exp10 = 0
    while p < n:
        d = buf[p] - 48
        if d < 0 or d > 9:
            break
        mant = mant * 10 + d
        digits += 1
        p += 1
    if p < n and buf[p] == 46:
        p += 1
        while p < n:
            d = buf[p] - 48
            if d < 0 or d > 9:
                break
            mant = mant * 10 + d
            digits += 1
            exp10 -= 1
            p += 1
    if digits == 0 or digits > 18 or (p < n and not _ends_field(buf[p])):
        return _field(buf, s, n)
    v = _scaled(mant, exp10)
    return (-v if neg else v), True, s, p, p


@njit(cache=True, nogil=True, inline="always")
def _lower(c):
    return c + 32 if 65 <= c <= 90 else c


@njit(cache=True, nogil=True)
def _is_text(buf, s, e):
    """True if buf[s:e] (trimmed) is text that is not a number, nan or inf (any case)."""
    while s < e and _is_space(buf[s]):
        s += 1
    while e > s and _is_space(buf[e - 1]):
        e -= 1
    if s == e:
        return False
    if buf[s] == 45 or buf[s] == 43:
        s += 1
    n = e - s
    if n == 3 and _lower(buf[s]) == 110 and _lower(buf[s + 1]) == 97 \
            and _lower(buf[s + 2]) == 110:  # nan
        return False
    if n == 3 or n == 8:  # inf, infinity
        word = (105, 110, 102, 105, 110, 105, 116, 121)
        for k in range(n):
            if _lower(buf[s + k]) != word[k]:
                return True
        return False
    return True


@njit(cache=True, nogil=True, inline="always")
def _digits(buf, s, count):
    """The integer of ``count`` decimal digits at ``buf[s]``, or -1 if one is not a digit."""
    v = 0
    for k in range(count):
        d = buf[s + k] - 48
        if d < 0 or d > 9:
            return -1
        v = v * 10 + d
    return v


@njit(cache=True, nogil=True, inline="always")
def _days_from_civil(y, m, d):
    """Days from 1970-01-01 to the proleptic Gregorian date y-m-d."""
    if m <= 2:
        y -= 1
    era = (y if y >= 0 else y - 399) // 400
    yoe = y - era * 400
    mp = m + 9 if m <= 2 else m - 3
    doy = (153 * mp + 2) // 5 + d - 1
    doe = yoe * 365 + yoe // 4 - yoe // 100 + doy
    return era * 146097 + doe - 719468


@njit(cache=True, nogil=True)
def _timestamp(buf, s, e):
    """(kind, seconds, nanoseconds) of the ISO 8601 timestamp in ``buf[s:e]``.

    ``YYYY-MM-DD``, optionally followed by ``T`` (or a space) and ``hh:mm``, ``hh:mm:ss``
    or ``hh:mm:ss.f...``, then optionally ``Z`` or a UTC offset ``±hh:mm``, ``±hhmm`` or
    ``±hh``. Kind ``TIME_UTC`` with an offset (the seconds are then UTC), ``TIME_LOCAL``
    without, 0 when the text is not such a timestamp; the seconds count from 1970-01-01.
    """
    if e - s < 10 or buf[s + 4] != 45 or buf[s + 7] != 45:
        return 0, 0, 0
    year = _digits(buf, s, 4)
    month = _digits(buf, s + 5, 2)
    day = _digits(buf, s + 8, 2)
    if year < 0 or not 1 <= month <= 12 or day < 1:
        return 0, 0, 0
    leap = (year % 4 == 0 and year % 100 != 0) or year % 400 == 0
    if day > _MONTH_DAYS[month - 1] + (1 if month == 2 and leap else 0):
        return 0, 0, 0
    p = s + 10
    hh = 0
    mm = 0
    ss = 0
    ns = 0
    if p < e:
        c = buf[p]
        if not (c == 84 or c == 116 or c == 32) or p + 6 > e or buf[p + 3] != 58:
            return 0, 0, 0  # T, t or a space, then hh:mm
        hh = _digits(buf, p + 1, 2)
        mm = _digits(buf, p + 4, 2)
        if not 0 <= hh <= 23 or not 0 <= mm <= 59:
            return 0, 0, 0
        p += 6
        if p < e and buf[p] == 58:
            if p + 3 > e:
                return 0, 0, 0
            ss = _digits(buf, p + 1, 2)
            if not 0 <= ss <= 59:
                return 0, 0, 0
            p += 3
            if p < e and buf[p] == 46:
                p += 1
                scale = 100000000
                count = 0
                while p < e and 48 <= buf[p] <= 57:
                    ns += (buf[p] - 48) * scale  # beyond nanoseconds: truncated
                    scale //= 10
                    count += 1
                    p += 1
                if count == 0:
                    return 0, 0, 0
    kind = TIME_LOCAL
    offset = 0
    if p < e:
        c = buf[p]
        if c == 90 or c == 122:  # Z
            kind = TIME_UTC
            p += 1
        elif c == 43 or c == 45:
            if p + 3 > e:
                return 0, 0, 0
            oh = _digits(buf, p + 1, 2)
            om = 0
            q = p + 3
            if q < e and buf[q] == 58:
                if q + 3 > e:
                    return 0, 0, 0
                om = _digits(buf, q + 1, 2)
                q += 3
            elif q + 2 <= e:
                om = _digits(buf, q, 2)
                q += 2
            if not 0 <= oh <= 23 or not 0 <= om <= 59:
                return 0, 0, 0
            offset = (oh * 3600 + om * 60) * (1 if c == 43 else -1)
            kind = TIME_UTC
            p = q
    if p != e:
        return 0, 0, 0
    sec = _days_from_civil(year, month, day) * 86400 + hh * 3600 + mm * 60 + ss - offset
    return kind, sec, ns


@njit(cache=True, nogil=True)
def _parse_block(buf, n, slots, clock, first_line, values, malformed, tstart, tend, tsec,
                 tns, tkind, lines, text, starts):
    """Parse the whole lines of ``buf[:n]`` in one pass; return the samples and the lines.

    ``clock`` is ``(time_kind, epoch_sec, epoch_ns)`` of the log (``TIME_NONE``: accept any
    time and leave the timestamps absolute: the header's look at the first samples).
    ``starts`` receives the index in ``buf`` of each sample's line.
    """
    n_fields = slots.size
    n_slots = values.shape[1]
    kind_of_log, epoch_sec, epoch_ns = clock
    i = 0
    row = 0
    line = first_line
    while i < n:
        k = i
        while k < n and (buf[k] == 32 or buf[k] == 9 or buf[k] == 13):
            k += 1
        if k == n:
            line += 1
            break
        if buf[k] == 10 or buf[k] == 35:  # a blank line, a comment
            while k < n and buf[k] != 10:
                k += 1
            line += 1
            i = k + 1
            continue
        for s in range(n_slots):
            values[row, s] = math.nan
        tstart[row] = 0
        tend[row] = 0
        tsec[row] = 0
        tns[row] = 0
        tkind[row] = TIME_NONE
        bits = 0
        f = 0
        p = i
        while True:
            slot = slots[f] if f < n_fields else -1
            if slot >= 0:
                v, ok, a, b, q = _number_field(buf, p, n)
                if slot == SLOT_TIME:
                    kind = TIME_SECONDS if ok else TIME_NONE
                    sec = 0
                    ns = 0
                    if not ok and math.isnan(v) and b > a:
                        kind, sec, ns = _timestamp(buf, a, b)
                    if kind != TIME_NONE and (kind_of_log == TIME_NONE
                                              or kind == kind_of_log):
                        tkind[row] = kind
                        tstart[row] = a
                        tend[row] = b
                        if kind == TIME_SECONDS:
                            values[row, SLOT_TIME] = v
                        else:
                            sec -= epoch_sec
                            ns -= epoch_ns
                            if ns < 0:
                                ns += 1000000000
                                sec -= 1
                            tsec[row] = sec
                            tns[row] = ns
                            values[row, SLOT_TIME] = sec + ns * 1e-9
                    elif kind != TIME_NONE:  # a time, but not of the log's kind
                        bits |= 1 << SLOT_TIME
                    elif ok or not math.isnan(v):
                        values[row, SLOT_TIME] = v
                    elif _is_text(buf, a, b):
                        bits |= 1 << SLOT_TIME
                else:
                    values[row, slot] = v
                    if not ok and math.isnan(v) and _is_text(buf, a, b):
                        bits |= 1 << slot
            else:
                q = p
                while q < n and not _ends_field(buf[q]):
                    q += 1
            f += 1
            if q >= n or buf[q] == 10:
                break
            p = q + 1
        text[row] = bits
        malformed[row] = f != n_fields or bits != 0
        lines[row] = line
        starts[row] = i
        row += 1
        line += 1
        i = q + 1
    return row, line - first_line


@njit(cache=True, nogil=True, inline="always")
def _mantissa(v, e):
    """round(v·10^(6 − e)): the 7 significant digits of v > 0 of decimal exponent e."""
    if e < -300:
        return int(math.floor(v * 1e300 * _POW10_SCALE[6 - e] + 0.5))
    if e > 300:
        return int(math.floor(v * 1e-300 * _POW10_SCALE[606 - e] + 0.5))
    return int(math.floor(v * _POW10_SCALE[306 - e] + 0.5))


@njit(cache=True, nogil=True, inline="always")
def _pair(out, pos, d):
    """Write the two digits of 0 <= d < 100 at out[pos]."""
    out[pos] = _DIGIT_PAIRS[2 * d]
    out[pos + 1] = _DIGIT_PAIRS[2 * d + 1]


@njit(cache=True, nogil=True, inline="always")
def _write_sci(out, pos, v):
    """Write v with 7 significant digits (d.dddddde±XX) at out[pos]; return the new pos.

    Nothing is written for a non-finite v (an empty field).
    """
    if not math.isfinite(v):
        return pos
    if v == 0.0:
        out[pos] = 48
        return pos + 1
    if v < 0.0:
        out[pos] = 45
        pos += 1
        v = -v
    e = int(math.floor((math.frexp(v)[1] - 1) * 0.30102999566398120))
    if v >= _POW10_ALL[e + 1 + 324]:
        e += 1
    m = _mantissa(v, e)
    if m >= 10000000:
        e += 1
        m = (m + 5) // 10
    elif m < 1000000:
        e -= 1
        m = _mantissa(v, e)
    # the digits: one, a pair and a quad, by two unsigned divisions
    um = np.uint64(m)
    lead = um // np.uint64(1000000)
    r = um - lead * np.uint64(1000000)
    a = r // np.uint64(10000)
    q = np.uint64(4) * (r - a * np.uint64(10000))
    a2 = np.uint64(2) * a
    out[pos] = np.uint64(48) + lead
    out[pos + 1] = 46
    out[pos + 2] = _DIGIT_PAIRS[a2]
    out[pos + 3] = _DIGIT_PAIRS[a2 + np.uint64(1)]
    for k in range(4):
        out[pos + 4 + k] = _DIGIT_QUADS[q + np.uint64(k)]
    out[pos + 8] = 101
    if e < 0:
        out[pos + 9] = 45
        e = -e
    else:
        out[pos + 9] = 43
    pos += 10
    if e >= 100:
        out[pos] = 48 + e // 100
        pos += 1
        e %= 100
    _pair(out, pos, e)
    return pos + 2


@njit(cache=True, nogil=True, inline="always")
def _write_int(out, pos, v):
    """Write the integer v >= 0 at out[pos]; return the new pos."""
    k = 0
    x = v
    while True:
        k += 1
        x //= 10
        if x == 0:
            break
    for j in range(k - 1, -1, -1):
        out[pos + j] = 48 + v % 10
        v //= 10
    return pos + k


@njit(cache=True, nogil=True, inline="always")
def _write_seconds(out, pos, sec, ns):
    """Write sec + ns·10^-9 (0 <= ns < 10^9) as an exact decimal; return the new pos."""
    if sec < 0 and ns > 0:
        sec += 1
        ns = 1000000000 - ns
        out[pos] = 45
        pos += 1
    elif sec < 0:
        out[pos] = 45
        pos += 1
    pos = _write_int(out, pos, abs(sec))
    if ns > 0:
        out[pos] = 46
        pos += 1
        div = 100000000
        while ns > 0:
            out[pos] = 48 + ns // div
            ns %= div
            div //= 10
            pos += 1
    return pos


@njit(cache=True, nogil=True)
def _format_rows(buf, times, timestamps, cols, valid, codes, text, text_len, out):
    tstart, tend, tsec, tns = times
    pos = 0
    n, k = cols.shape
    for r in range(n):
        for b in range(tstart[r], tend[r]):
            out[pos] = buf[b]
            pos += 1
        if timestamps:
            out[pos] = 44
            pos += 1
            if tend[r] > tstart[r]:
                pos = _write_seconds(out, pos, tsec[r], tns[r])
        for c in range(k):
            out[pos] = 44
            pos += 1
            if valid[r]:
                pos = _write_sci(out, pos, cols[r, c])
        out[pos] = 44
        pos += 1
        code = codes[r]
        for b in range(text_len[code]):
            out[pos] = text[code, b]
            pos += 1
        out[pos] = 10
        pos += 1
    return pos


# ------------------------------------------------------------------------- Python API
def parse_number(text: str) -> float:
    """The plant-log parser's value of one field (NaN when it is not a number).

    Examples
    --------
    >>> parse_number(" 2.5e3 "), parse_number("abc")
    (2500.0, nan)
    """
    b = np.frombuffer(text.encode(), dtype=np.uint8)
    v, ok, _, _, q = _field(b, 0, b.size)
    return float(v) if ok and q == b.size else math.nan


def parse_timestamp(text: str):
    """The plant-log parser's reading of one ISO 8601 timestamp (None when it is not one).

    Returns
    -------
    tuple or None
        ``(seconds, nanoseconds, has_offset)``: whole seconds since 1970-01-01 (UTC when
        the timestamp has an offset or ``Z``, else as written) and the fraction [ns].

    Examples
    --------
    >>> parse_timestamp("2024-03-01T12:00:00.25+02:00")
    (1709287200, 250000000, True)
    >>> parse_timestamp("2024-03-01 10:00:00.25") == (1709287200, 250000000, False)
    True
    >>> parse_timestamp("2024-02-30") is None
    True
    """
    b = np.frombuffer(text.encode(), dtype=np.uint8)
    s, e = 0, b.size
    while s < e and _is_space(b[s]):
        s += 1
    while e > s and _is_space(b[e - 1]):
        e -= 1
    kind, sec, ns = _timestamp(b, s, e)
    if kind == TIME_NONE:
        return None
    return int(sec), int(ns), bool(kind == TIME_UTC)


def _open(path: Path):
    try:
        return open(path, "rb")
    except FileNotFoundError:
        raise LogFormatError(f"{path}: no such log file") from None
    except IsADirectoryError:
        raise LogFormatError(f"{path}: is a folder, not a log file") from None
    except OSError as exc:
        raise LogFormatError(f"{path}: cannot be read ({exc.strerror or exc})") from None


def _check_columns(path: Path, number: int, names: tuple) -> None:
    """Refuse a header without its columns, with a message naming file and line."""
    def fail(what):
        raise LogFormatError(f"{path}:{number}: {what}")

    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        fail(f"column {dup[0]} appears twice in the header")
    needs = (f"a plant log needs {', '.join(LOG_COLUMNS)} [, temperature_c], or dp_pa in "
             f"place of p2_pa (p1_pa then optional); the header has {', '.join(names)}")
    times = [n for n in TIME_COLUMNS if n in names]
    if not times:
        fail(f"missing column time_s (or timestamp) ({needs})")
    if len(times) > 1:
        fail("columns time_s and timestamp both give the time: keep one (seconds or ISO "
             "8601 timestamps, under either name)")
    if "opening_pct" not in names:
        fail(f"missing column opening_pct ({needs})")
    has_p1, has_p2, has_dp = ("p1_pa" in names, "p2_pa" in names, "dp_pa" in names)
    if has_p2 and has_dp:
        fail("columns p2_pa and dp_pa both give the pressure drop: keep p1_pa and p2_pa "
             "(two gauge meters) or dp_pa (one Δp transmitter, with p1_pa optional)")
    if has_dp:
        return
    if not has_p1:
        fail(f"missing column p1_pa ({needs})")
    if not has_p2:
        fail(f"missing column p2_pa ({needs})")


def _first_time(fh, header_slots, first_line):
    """(kind, seconds, nanoseconds) of the first sample whose time can be read, or
    ``(TIME_NONE, 0, 0)``: what decides the log's time (read in whole-line chunks)."""
    rest = b""
    clock = (TIME_NONE, 0, 0)
    while True:
        chunk = fh.read(1 << 16)
        data = rest + chunk
        cut = data.rfind(b"\n") if chunk else len(data) - 1
        if cut >= 0:
            block, _, kinds, _ = _parse(data[:cut + 1], header_slots, first_line, clock)
            hit = np.flatnonzero(kinds)
            if hit.size:
                i = hit[0]
                return int(kinds[i]), int(block.time_sec[i]), int(block.time_ns[i])
            rest = data[cut + 1:]
        else:
            rest = data
        if not chunk:
            return TIME_NONE, 0, 0


def read_log_header(path) -> LogHeader:
    """Read and check the header of a plant log (first line that is not blank or ``#``),
    and the kind of its time (the first sample whose time can be read).

    Parameters
    ----------
    path : str or pathlib.Path
        The log file.

    Returns
    -------
    LogHeader

    Raises
    ------
    LogFormatError
        A missing or unreadable file, no header, a required column missing (``time_s`` or
        ``timestamp``, ``opening_pct``, and ``p1_pa`` with ``p2_pa`` or ``dp_pa``), a
        column named twice, or both ``p2_pa`` and ``dp_pa``; the message names the file
        and the line.
    """
    path = Path(path)
    with _open(path) as fh:
        number = 0
        while True:
            try:
                raw = fh.readline()
            except OSError as exc:
                raise LogFormatError(f"{path}: cannot be read ({exc.strerror or exc})") \
                    from None
            if not raw:
                raise LogFormatError(f"{path}: no header line (expected "
                                     f"{','.join(LOG_COLUMNS)}[,temperature_c], or dp_pa "
                                     "in place of p2_pa)")
            number += 1
            if number == 1 and raw.startswith(b"\xef\xbb\xbf"):
                raw = raw[3:]
            text = raw.decode("utf-8", errors="replace").strip()
            if text and not text.startswith("#"):
                break
        offset = fh.tell()
        names = tuple(n.strip().strip('"').strip() for n in text.split(","))
        _check_columns(path, number, names)
        slots = np.array([_SLOT_OF.get(n, -1) for n in names], dtype=np.int64)
        try:
            kind, sec, ns = _first_time(fh, slots, number + 1)
        except OSError as exc:
            raise LogFormatError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    return LogHeader(path=path, names=names, slots=slots,
                     has_temperature="temperature_c" in names, line=number,
                     data_offset=offset, has_p1="p1_pa" in names, has_p2="p2_pa" in names,
                     has_dp="dp_pa" in names,
                     time_name="timestamp" if "timestamp" in names else "time_s",
                     time_kind=kind, epoch_sec=sec, epoch_ns=ns)


def _parse(buf: bytes, slots, first_line, clock, timestamps=False, size=None):
    """(block, lines, kinds, starts): the samples of ``buf[:size]`` (default all of it), its
    number of lines, the kind of each sample's time (``TIME_*``) and the index in ``buf``
    of each sample's line."""
    size = len(buf) if size is None else size
    arr = np.frombuffer(buf, dtype=np.uint8, count=size)
    cap = buf.count(b"\n", 0, size) + 1
    values = np.empty((cap, _N_SLOTS))
    malformed = np.empty(cap, dtype=np.bool_)
    tstart, tend, tsec, tns, lines, text, starts = (np.empty(cap, dtype=np.int64)
                                                    for _ in range(7))
    tkind = np.empty(cap, dtype=np.int8)
    n, n_lines = _parse_block(arr, arr.size, slots, clock, first_line, values, malformed,
                              tstart, tend, tsec, tns, tkind, lines, text, starts)
    block = LogBlock(buf=arr, values=values[:n], malformed=malformed[:n],
                     time_start=tstart[:n], time_end=tend[:n], lines=lines[:n],
                     text_slots=text[:n], time_sec=tsec[:n], time_ns=tns[:n],
                     timestamps=timestamps)
    return block, n_lines, tkind[:n], starts[:n]


def _check_block_bytes(block_bytes) -> int:
    if isinstance(block_bytes, bool) or not isinstance(block_bytes, int) or block_bytes < 1:
        raise ValueError(f"block_bytes must be an integer >= 1 (got {block_bytes!r})")
    return block_bytes


@dataclass(frozen=True, eq=False)
class LogSpan:
    """The samples of the whole lines read from one position of a log (:func:`read_log_span`).

    Attributes
    ----------
    block : LogBlock
        The samples.
    starts : numpy.ndarray
        int64, byte offset in the file of each sample's line.
    end : int
        Byte offset in the file just past the last line read.
    end_line : int
        Line number of the line at ``end`` (1-based).
    eof : bool
        True when the lines read end the file.
    """

    block: LogBlock
    starts: np.ndarray
    end: int
    end_line: int
    eof: bool

    def resume(self, i: int) -> tuple[int, int]:
        """``(offset, line)`` from which to read again so that sample ``i`` comes first
        (``len(block)``: the lines after this span)."""
        if i >= len(self.block):
            return self.end, self.end_line
        return int(self.starts[i]), int(self.block.lines[i])


def read_log_span(header: LogHeader, fh, offset: int, line: int,
                  block_bytes: int = BLOCK_BYTES) -> LogSpan:
    """Read and parse the whole lines of about ``block_bytes`` bytes at byte ``offset``.

    A block is read with one call into a buffer of its own and parsed in place (no copy
    joins it to the one before), so a caller can read again from any sample's line
    (:meth:`LogSpan.resume`).

    Parameters
    ----------
    header : LogHeader
        From :func:`read_log_header`.
    fh : file object
        The log, opened in binary mode (``readinto``/``seek``), e.g. ``open(path, "rb",
        buffering=0)``.
    offset : int
        Byte offset of a line's start (``header.data_offset`` for the first).
    line : int
        Its line number (1-based; ``header.line + 1`` for the first).
    block_bytes : int
        Bytes to read, >= 1; a line longer than this is read whole.

    Returns
    -------
    LogSpan
    """
    size = _check_block_bytes(block_bytes)
    clock = (header.time_kind, header.epoch_sec, header.epoch_ns)
    while True:
        fh.seek(offset)
        buf = bytearray(size)
        got = 0
        view = memoryview(buf)
        while got < size:
            k = fh.readinto(view[got:])
            if not k:
                break
            got += k
        view.release()
        eof = got < size
        used = got if eof else buf.rfind(b"\n", 0, got) + 1
        if used == 0 and not eof:  # no whole line yet: a longer read
            size *= 2
            continue
        block, n_lines, _, starts = _parse(buf, header.slots, line, clock, header.timestamps,
                                           used)
        return LogSpan(block=block, starts=starts + offset, end=offset + used,
                       end_line=line + n_lines, eof=eof)


def iter_log_blocks(header: LogHeader, block_bytes: int = BLOCK_BYTES):
    """Yield the log's samples as :class:`LogBlock` s of whole lines, in file order.

    Parameters
    ----------
    header : LogHeader
        From :func:`read_log_header`.
    block_bytes : int
        Bytes read at a time, >= 1 (a line longer than this is read whole).
    """
    _check_block_bytes(block_bytes)
    offset, line = header.data_offset, header.line + 1
    with open(header.path, "rb", buffering=0) as fh:
        while True:
            span = read_log_span(header, fh, offset, line, block_bytes)
            if len(span.block):
                yield span.block
            if span.eof:
                return
            offset, line = span.end, span.end_line


def read_plant_log(path) -> dict:
    """The whole plant log as arrays (for a notebook; memory grows with the file).

    Parameters
    ----------
    path : str or pathlib.Path
        The log file (see the module docstring for its columns).

    Returns
    -------
    dict
        ``time_s`` [s] (for timestamps: from the first one), ``opening_pct`` [%], the
        pressure columns the log has (``p1_pa``, ``p2_pa``, ``dp_pa`` [Pa]),
        ``temperature_c`` [°C] (only if the log has it), ``malformed`` (bool: a wrong
        number of fields or a field of text that is not a number) and ``line`` (line
        number): one element per sample, NaN where a field is missing or not a number.

    Raises
    ------
    LogFormatError
        As :func:`read_log_header`.
    """
    header = read_log_header(path)
    blocks = list(iter_log_blocks(header))
    values = (np.concatenate([b.values for b in blocks]) if blocks
              else np.empty((0, _N_SLOTS)))
    out = {"time_s": values[:, SLOT_TIME].copy(),
           "opening_pct": values[:, SLOT_OPENING].copy()}
    for name, slot, has in (("p1_pa", SLOT_P1, header.has_p1), ("p2_pa", SLOT_P2,
                            header.has_p2), ("dp_pa", SLOT_DP, header.has_dp),
                            ("temperature_c", SLOT_TEMPERATURE, header.has_temperature)):
        if has:
            out[name] = values[:, slot].copy()
    out["malformed"] = (np.concatenate([b.malformed for b in blocks]) if blocks
                        else np.empty(0, dtype=bool))
    out["line"] = (np.concatenate([b.lines for b in blocks]) if blocks
                   else np.empty(0, dtype=np.int64))
    return out


def code_table(code_text) -> tuple[np.ndarray, np.ndarray]:
    """The texts of the flag codes as the writer's (codes, width) byte table and lengths.

    Parameters
    ----------
    code_text : sequence of bytes
        The text of each code (no commas or newlines).
    """
    width = max((len(t) for t in code_text), default=0)
    text = np.zeros((max(len(code_text), 1), max(width, 1)), dtype=np.uint8)
    text_len = np.zeros(text.shape[0], dtype=np.int64)
    for i, t in enumerate(code_text):
        if b"," in t or b"\n" in t:
            raise ValueError("code_text must not hold commas or newlines")
        text[i, :len(t)] = np.frombuffer(t, dtype=np.uint8)
        text_len[i] = len(t)
    return text, text_len


def format_rows(block: LogBlock, columns: np.ndarray, valid: np.ndarray, codes: np.ndarray,
                code_text) -> memoryview:
    """CSV lines for the samples of ``block``: time as logged, the columns, a flag text.

    For a log of timestamps each line starts with the timestamp as logged and ``time_s``,
    the seconds from the first timestamp (an exact decimal).

    Parameters
    ----------
    block : LogBlock
        The samples (their time text is copied).
    columns : numpy.ndarray
        (n, k) float64 values [their units], written with 7 significant digits.
    valid : numpy.ndarray
        bool (n,): False leaves the k value fields of that row empty.
    codes : numpy.ndarray
        int (n,): index into ``code_text`` of each row's last field.
    code_text : sequence of bytes or tuple
        The text of each code (no commas or newlines), or its :func:`code_table`.

    Returns
    -------
    memoryview
        The bytes of ``n`` lines, each ending in a newline (write it to a binary file).
    """
    n = len(block)
    columns = np.ascontiguousarray(columns, dtype=np.float64).reshape(n, -1)
    text, text_len = code_text if isinstance(code_text, tuple) else code_table(code_text)
    codes = np.asarray(codes, dtype=np.int64)
    if codes.size and (codes.min() < 0 or codes.max() >= text.shape[0]):
        raise ValueError("codes must index code_text")
    cap = int(np.sum(block.time_end - block.time_start)) + n * (
        columns.shape[1] * 16 + text.shape[1] + 4 + (32 if block.timestamps else 0))
    out = np.empty(cap, dtype=np.uint8)
    times = (block.time_start, block.time_end, block.time_sec, block.time_ns)
    size = _format_rows(block.buf, times, bool(block.timestamps), columns,
                        np.asarray(valid, dtype=np.bool_), codes, text, text_len, out)
    return out[:size].data
