"""Logged plant data, streamed: a compiled CSV reader of the log and writer of the result.

A plant log is a CSV file whose header names its columns with their units:

==================  =========  =================================================
column              unit       meaning
==================  =========  =================================================
``time_s``          s          time of the sample
``opening_pct``     %          valve opening, 0-100 % of travel
``p1_pa``           Pa         upstream pressure, gauge
``p2_pa``           Pa         downstream pressure, gauge
``temperature_c``   °C         water temperature (optional)
==================  =========  =================================================

Other columns (tag names, status words) are allowed and ignored. Lines starting with
``#`` are comments and blank lines are skipped, before or after the header; every other
line is one sample. A sample is never dropped: a field that is empty, ``nan`` or ``inf``
(any case, signed) reads as NaN or ±inf (a *missing* value), a field of text that is not a
number (``ERR``, ``abc``) reads as NaN and marks the sample *malformed* (the column is
noted in :attr:`LogBlock.text_slots`), and so does a line with a different number of
fields than the header, so the estimator above this layer can flag it.

The file is read in blocks of whole lines (a few MiB, :data:`BLOCK_BYTES`) and parsed by a
numba kernel, so a log of any length runs in bounded memory. A number is parsed exactly
(correctly rounded, as ``float()``) when its digits, read as an integer m with the number
= m·10^k, have at most 15 digits and |k| <= 22 (``250123.4`` = 2501234·10^-1; plant data
always are); any other is within a few units in its last place.

The writer (:func:`format_rows`) copies each sample's ``time_s`` field as it was written in
the log (so output rows match input rows exactly), then the value columns with seven
significant digits (``2.366512e-02``), empty where a sample has no value, then a text
column of flags.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numba import njit

__all__ = ["LogFormatError", "LogHeader", "LogBlock", "LOG_COLUMNS", "OPTIONAL_COLUMNS",
           "BLOCK_BYTES", "read_log_header", "iter_log_blocks", "read_plant_log",
           "format_rows", "code_table", "parse_number", "SLOT_TIME", "SLOT_OPENING",
           "SLOT_P1", "SLOT_P2", "SLOT_TEMPERATURE"]

#: Required columns of a plant log, in their units (s, % of travel, Pa gauge, Pa gauge).
LOG_COLUMNS = ("time_s", "opening_pct", "p1_pa", "p2_pa")
#: Optional columns: the water temperature [°C].
OPTIONAL_COLUMNS = ("temperature_c",)
#: Slots of the parsed values (columns of :attr:`LogBlock.values`).
SLOT_TIME, SLOT_OPENING, SLOT_P1, SLOT_P2, SLOT_TEMPERATURE = range(5)
_N_SLOTS = 5
#: Bytes read at a time (whole lines): 4 MiB, about 100 000 samples.
BLOCK_BYTES = 4 << 20

_POW10 = np.array([10.0 ** k for k in range(23)])
#: 10^k for k = -324 ... 309 (index k + 324), the powers that bracket every double.
_POW10_ALL = np.array([float(f"1e{k}") for k in range(-324, 310)])
#: 10^(6 - e) for e = 306 ... -306 (index 306 - e): the scale of a 7-digit mantissa.
_POW10_SCALE = np.array([float(f"1e{6 - e}") for e in range(306, -307, -1)])


class LogFormatError(ValueError):
    """A plant log that cannot be read at all (no file, no header, a missing column)."""


@dataclass(frozen=True)
class LogHeader:
    """The header of a plant log (:func:`read_log_header`).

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
    """

    path: Path
    names: tuple
    slots: np.ndarray
    has_temperature: bool
    line: int
    data_offset: int


@dataclass(frozen=True, eq=False)
class LogBlock:
    """The samples of one block of whole lines.

    Attributes
    ----------
    buf : numpy.ndarray
        The block's bytes (uint8); ``time_start``/``time_end`` index into it.
    values : numpy.ndarray
        (n, 5) float64: time [s], opening [%], p1 [Pa], p2 [Pa], temperature [°C]
        (NaN where a field is missing or not a number, or the log has no temperature).
    malformed : numpy.ndarray
        bool, True where the line's number of fields differs from the header's or a field
        holds text that is not a number.
    time_start, time_end : numpy.ndarray
        Byte span of each sample's ``time_s`` text (empty when it is not a number).
    lines : numpy.ndarray
        Line number of each sample (1-based).
    text_slots : numpy.ndarray
        int64 bit set per sample: bit ``k`` when the field of slot ``k`` (``SLOT_*``) holds
        text that is not a number (such a sample is also :attr:`malformed`); None: none.
    """

    buf: np.ndarray
    values: np.ndarray
    malformed: np.ndarray
    time_start: np.ndarray
    time_end: np.ndarray
    lines: np.ndarray
    text_slots: np.ndarray | None = None

    def __post_init__(self):
        if self.text_slots is None:
            object.__setattr__(self, "text_slots", np.zeros(len(self), dtype=np.int64))

    def __len__(self) -> int:
        return int(self.values.shape[0])

    def head(self, stop: int) -> "LogBlock":
        """The first ``stop`` samples, sharing this block's arrays (no copy)."""
        return LogBlock(buf=self.buf, values=self.values[:stop],
                        malformed=self.malformed[:stop], time_start=self.time_start[:stop],
                        time_end=self.time_end[:stop], lines=self.lines[:stop],
                        text_slots=self.text_slots[:stop])

    def take(self, start: int, stop: int) -> "LogBlock":
        """Samples ``start:stop`` as a block of their own (their time texts copied)."""
        ts, te = self.time_start[start:stop], self.time_end[start:stop]
        lengths = te - ts
        offsets = np.concatenate(([0], np.cumsum(lengths)))
        index = np.repeat(ts - offsets[:-1], lengths) + np.arange(offsets[-1])
        return LogBlock(buf=self.buf[index],
                        values=self.values[start:stop].copy(),
                        malformed=self.malformed[start:stop].copy(),
                        time_start=offsets[:-1].astype(np.int64),
                        time_end=offsets[1:].astype(np.int64),
                        lines=self.lines[start:stop].copy(),
                        text_slots=self.text_slots[start:stop].copy())

    @staticmethod
    def join(first: "LogBlock", second: "LogBlock") -> "LogBlock":
        """The samples of ``first`` then those of ``second``, as one block."""
        shift = first.buf.size
        return LogBlock(buf=np.concatenate([first.buf, second.buf]),
                        values=np.concatenate([first.values, second.values]),
                        malformed=np.concatenate([first.malformed, second.malformed]),
                        time_start=np.concatenate([first.time_start,
                                                   second.time_start + shift]),
                        time_end=np.concatenate([first.time_end, second.time_end + shift]),
                        lines=np.concatenate([first.lines, second.lines]),
                        text_slots=np.concatenate([first.text_slots, second.text_slots]))


# ------------------------------------------------------------------------- kernels
@njit(cache=True, nogil=True, inline="always")
def _is_space(c):
    return c == 32 or c == 9 or c == 13 or c == 34  # space, tab, CR, double quote


@njit(cache=True, nogil=True, inline="always")
def _parse_float(buf, s, e):
    """(value, ok, start, end) of the number in buf[s:e] (trimmed of spaces and quotes)."""
    while s < e and _is_space(buf[s]):
        s += 1
    while e > s and _is_space(buf[e - 1]):
        e -= 1
    start, end = s, e
    if s == e:
        return math.nan, False, start, end
    neg = False
    c = buf[s]
    if c == 45:
        neg = True
        s += 1
    elif c == 43:
        s += 1
    mant = 0
    nd = 0
    exp10 = 0
    digits = 0
    while s < e and 48 <= buf[s] <= 57:
        d = buf[s] - 48
        digits += 1
        if nd < 19:
            mant = mant * 10 + d
            if mant > 0:
                nd += 1
        else:
            exp10 += 1
        s += 1
    if s < e and buf[s] == 46:
        s += 1
        while s < e and 48 <= buf[s] <= 57:
            d = buf[s] - 48
            digits += 1
            if nd < 19:
                mant = mant * 10 + d
                if mant > 0:
                    nd += 1
                exp10 -= 1
            s += 1
    if digits == 0:
        return math.nan, False, start, end
    if s < e and (buf[s] == 101 or buf[s] == 69):
        s += 1
        eneg = False
        if s < e and (buf[s] == 45 or buf[s] == 43):
            eneg = buf[s] == 45
            s += 1
        ed = 0
        ev = 0
        while s < e and 48 <= buf[s] <= 57:
            if ev < 100000:
                ev = ev * 10 + (buf[s] - 48)
            ed += 1
            s += 1
        if ed == 0:
            return math.nan, False, start, end
        exp10 += -ev if eneg else ev
    if s != e:
        return math.nan, False, start, end
    v = float(mant)
    if mant == 0:
        v = 0.0
    elif exp10 > 0:
        while exp10 > 22:
            v *= 1e22
            exp10 -= 22
        v *= _POW10[exp10]
    elif exp10 < 0:
        while exp10 < -22:
            v /= 1e22
            exp10 += 22
        v /= _POW10[-exp10]
    if not math.isfinite(v):  # a number too large for a double: infinite, not text
        return (-math.inf if neg else math.inf), False, start, end
    return (-v if neg else v), True, start, end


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


@njit(cache=True, nogil=True)
def _parse_block(buf, slots, first_line, values, malformed, tstart, tend, lines, text):
    """Parse the whole lines of ``buf``; return the number of samples and of lines."""
    n = buf.size
    n_fields = slots.size
    i = 0
    row = 0
    line = first_line
    while i < n:
        j = i
        while j < n and buf[j] != 10:
            j += 1
        k = i
        while k < j and (buf[k] == 32 or buf[k] == 9 or buf[k] == 13):
            k += 1
        if k < j and buf[k] != 35:
            for s in range(values.shape[1]):
                values[row, s] = math.nan
            tstart[row] = 0
            tend[row] = 0
            text[row] = 0
            f = 0
            fs = i
            p = i
            while True:
                if p == j or buf[p] == 44:
                    if f < n_fields:
                        slot = slots[f]
                        if slot >= 0:
                            v, ok, a, b = _parse_float(buf, fs, p)
                            values[row, slot] = v
                            if slot == 0 and ok:
                                tstart[row] = a
                                tend[row] = b
                            elif not ok and math.isnan(v) and _is_text(buf, fs, p):
                                text[row] |= 1 << slot
                    f += 1
                    if p == j:
                        break
                    fs = p + 1
                p += 1
            malformed[row] = f != n_fields or text[row] != 0
            lines[row] = line
            row += 1
        line += 1
        i = j + 1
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
    for k in range(7, 0, -1):
        out[pos + k] = 48 + m % 10
        m //= 10
    out[pos] = out[pos + 1]
    out[pos + 1] = 46
    pos += 8
    out[pos] = 101
    pos += 1
    if e < 0:
        out[pos] = 45
        e = -e
    else:
        out[pos] = 43
    pos += 1
    if e >= 100:
        out[pos] = 48 + e // 100
        pos += 1
        e %= 100
    out[pos] = 48 + e // 10
    out[pos + 1] = 48 + e % 10
    return pos + 2


@njit(cache=True, nogil=True)
def _format_rows(buf, tstart, tend, cols, valid, codes, text, text_len, out):
    pos = 0
    n, k = cols.shape
    for r in range(n):
        for b in range(tstart[r], tend[r]):
            out[pos] = buf[b]
            pos += 1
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
    v, ok, _, _ = _parse_float(b, 0, b.size)
    return float(v) if ok else math.nan


def read_log_header(path) -> LogHeader:
    """Read and check the header of a plant log (first line that is not blank or ``#``).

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
        A missing or unreadable file, no header, a required column missing (``time_s``,
        ``opening_pct``, ``p1_pa``, ``p2_pa``) or a column named twice; the message names
        the file and the line.
    """
    path = Path(path)
    try:
        fh = open(path, "rb")
    except FileNotFoundError:
        raise LogFormatError(f"{path}: no such log file") from None
    except OSError as exc:
        raise LogFormatError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    with fh:
        number = 0
        while True:
            try:
                raw = fh.readline()
            except OSError as exc:
                raise LogFormatError(f"{path}: cannot be read ({exc.strerror or exc})") \
                    from None
            if not raw:
                raise LogFormatError(f"{path}: no header line (expected "
                                     f"{','.join(LOG_COLUMNS)}[,temperature_c])")
            number += 1
            if number == 1 and raw.startswith(b"\xef\xbb\xbf"):
                raw = raw[3:]
            text = raw.decode("utf-8", errors="replace").strip()
            if text and not text.startswith("#"):
                break
        offset = fh.tell()
    names = tuple(n.strip().strip('"').strip() for n in text.split(","))
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise LogFormatError(f"{path}:{number}: column {dup[0]} appears twice in the header")
    missing = [c for c in LOG_COLUMNS if c not in names]
    if missing:
        raise LogFormatError(
            f"{path}:{number}: missing column {missing[0]} (a plant log needs "
            f"{', '.join(LOG_COLUMNS)} [, temperature_c]; the header has {', '.join(names)})")
    order = LOG_COLUMNS + OPTIONAL_COLUMNS
    slots = np.array([order.index(n) if n in order else -1 for n in names], dtype=np.int64)
    return LogHeader(path=path, names=names, slots=slots,
                     has_temperature="temperature_c" in names, line=number,
                     data_offset=offset)


def _parse(buf: bytes, slots, first_line):
    arr = np.frombuffer(buf, dtype=np.uint8)
    cap = buf.count(b"\n") + 1
    values = np.empty((cap, _N_SLOTS))
    malformed = np.empty(cap, dtype=np.bool_)
    tstart = np.empty(cap, dtype=np.int64)
    tend = np.empty(cap, dtype=np.int64)
    lines = np.empty(cap, dtype=np.int64)
    text = np.empty(cap, dtype=np.int64)
    n, n_lines = _parse_block(arr, slots, first_line, values, malformed, tstart, tend, lines,
                              text)
    block = LogBlock(buf=arr, values=values[:n], malformed=malformed[:n],
                     time_start=tstart[:n], time_end=tend[:n], lines=lines[:n],
                     text_slots=text[:n])
    return block, n_lines


def iter_log_blocks(header: LogHeader, block_bytes: int = BLOCK_BYTES):
    """Yield the log's samples as :class:`LogBlock` s of whole lines, in file order.

    Parameters
    ----------
    header : LogHeader
        From :func:`read_log_header`.
    block_bytes : int
        Bytes read at a time, >= 1 (a line longer than this is read whole).
    """
    if isinstance(block_bytes, bool) or not isinstance(block_bytes, int) or block_bytes < 1:
        raise ValueError(f"block_bytes must be an integer >= 1 (got {block_bytes!r})")
    line = header.line + 1
    with open(header.path, "rb") as fh:
        fh.seek(header.data_offset)
        rest = b""
        while True:
            chunk = fh.read(block_bytes)
            if not chunk:
                if rest:
                    block, n_lines = _parse(rest, header.slots, line)
                    if len(block):
                        yield block
                return
            data = rest + chunk if rest else chunk
            cut = data.rfind(b"\n")
            if cut < 0:
                rest = data
                continue
            rest = data[cut + 1:]
            block, n_lines = _parse(data[:cut + 1], header.slots, line)
            line += n_lines
            if len(block):
                yield block


def read_plant_log(path) -> dict:
    """The whole plant log as arrays (for a notebook; memory grows with the file).

    Parameters
    ----------
    path : str or pathlib.Path
        The log file (see the module docstring for its columns).

    Returns
    -------
    dict
        ``time_s`` [s], ``opening_pct`` [%], ``p1_pa``, ``p2_pa`` [Pa gauge],
        ``temperature_c`` [°C] (only if the log has it), ``malformed`` (bool: a wrong
        number of fields or a field of text that is not a number) and
        ``line`` (line number): one element per sample, NaN where a field is missing or
        not a number.

    Raises
    ------
    LogFormatError
        As :func:`read_log_header`.
    """
    header = read_log_header(path)
    blocks = list(iter_log_blocks(header))
    values = (np.concatenate([b.values for b in blocks]) if blocks
              else np.empty((0, _N_SLOTS)))
    out = {name: values[:, i].copy() for i, name in enumerate(LOG_COLUMNS)}
    if header.has_temperature:
        out["temperature_c"] = values[:, SLOT_TEMPERATURE].copy()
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

    Parameters
    ----------
    block : LogBlock
        The samples (their ``time_s`` text is copied).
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
    cap = int(np.sum(block.time_end - block.time_start)) + n * (columns.shape[1] * 16
                                                               + text.shape[1] + 4)
    out = np.empty(cap, dtype=np.uint8)
    size = _format_rows(block.buf, block.time_start, block.time_end, columns,
                        np.asarray(valid, dtype=np.bool_), codes, text, text_len, out)
    return out[:size].data
