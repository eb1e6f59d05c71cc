"""Reader of a torque log: a valve shaft's friction test as a CSV file, without labels.

Three columns, each name carrying its unit: ``time_s`` [s], ``angle_rad`` [rad] (or
``angle_deg`` [°], converted) of the shaft's encoder, and ``torque_nm`` [N·m] of the
torque sensor, at any constant sample rate. What the test did (sweeps, presliding moves,
break-aways) is found from the motion itself
(:func:`valvelib.analysis.friction_log.identify_friction_log`); no phase column is needed.

As in :mod:`valvelib.io.csv_readers`: lines starting with ``#`` are comments, kept as
:attr:`TorqueLog.source`; blank lines are skipped; the first other line is the header;
every other line is a data row, and a row that does not parse, has the wrong number of
fields, or whose time does not follow the previous row's is an error naming the file, the
line and the column. No row is dropped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .csv_readers import (
    CsvFormatError,
    _fail,
    _field_number,
    _header_names,
    _read_lines,
    _row_fields,
)

__all__ = ["TorqueLog", "read_torque_log", "TORQUE_LOG_COLUMNS"]

#: The columns of a torque log; the angle is ``angle_rad`` or ``angle_deg``.
TORQUE_LOG_COLUMNS = ("time_s", "angle_rad", "torque_nm")
_ANGLES = ("angle_rad", "angle_deg")
_KNOWN = ("time_s", *_ANGLES, "torque_nm")
_EXPECTED = "a torque log has time_s [s], angle_rad [rad] or angle_deg [°], and torque_nm [N·m]"


@dataclass(frozen=True, eq=False)
class TorqueLog:
    """A torque log read from CSV (:func:`read_torque_log`).

    Attributes
    ----------
    time : numpy.ndarray
        Sample times, strictly increasing [s].
    angle : numpy.ndarray
        Shaft angle [rad] (converted from degrees for an ``angle_deg`` column).
    torque : numpy.ndarray
        Measured torque [N·m].
    source : str
        The file's comment lines, joined with newlines.
    path : pathlib.Path or None
        The file read.
    lines : numpy.ndarray
        Line number of each sample in the file (1-based).
    """

    time: np.ndarray
    angle: np.ndarray
    torque: np.ndarray
    source: str = ""
    path: Path | None = None
    lines: np.ndarray = field(default=None, repr=False)

    def __len__(self) -> int:
        return int(self.time.size)

    @property
    def label(self) -> str:
        """The file name, or ``"log"`` for samples not read from a file."""
        return self.path.name if self.path is not None else "log"


def _header(raw, path, line):
    names = _header_names(raw, path, line, _KNOWN, _EXPECTED)
    angles = [n for n in names if n in _ANGLES]
    if len(angles) > 1:
        _fail(path, line, "give one of angle_rad [rad] or angle_deg [°], not both")
    for need in ("time_s", "angle_rad", "torque_nm"):
        if need == "angle_rad" and angles:
            continue
        if need not in names:
            _fail(path, line, f"missing column {need} ({_EXPECTED})")
    return names


def read_torque_log(path) -> TorqueLog:
    """Read a torque log (``time_s``, ``angle_rad`` or ``angle_deg``, ``torque_nm``) from CSV.

    Parameters
    ----------
    path : str or pathlib.Path
        The CSV file (UTF-8; a byte-order mark is allowed).

    Returns
    -------
    TorqueLog
        The samples in file order, in SI units.

    Raises
    ------
    CsvFormatError
        A missing or unreadable file, no header, an unknown, repeated or missing column, a
        row with the wrong number of fields, a field that is empty or not a finite number,
        a time that does not follow the previous row's, or no data rows. The message
        names the file, the line and the column.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> f = pathlib.Path(tempfile.mkdtemp()) / "torque.csv"
    >>> _ = f.write_text("# rig 2, run 7\\ntime_s,angle_deg,torque_nm\\n0,45,0.1\\n0.001,45,0.3\\n")
    >>> log = read_torque_log(f)
    >>> log.time.tolist(), log.angle.round(6).tolist(), log.torque.tolist(), log.source
    ([0.0, 0.001], [0.785398, 0.785398], [0.1, 0.3], 'rig 2, run 7')
    """
    path = Path(path)
    comments, (header_line, raw_header), rows = _read_lines(
        path, "'time_s,angle_rad,torque_nm'")
    names = _header(raw_header, path, header_line)
    columns, lines = [[] for _ in names], []
    last_time, last_line = -math.inf, 0
    for number, raw in rows:
        fields = _row_fields(raw, path, number, names, header_line)
        for i, (name, text_value) in enumerate(zip(names, fields, strict=True)):
            value = _field_number(text_value, path, number, name)
            if name == "time_s":
                if value <= last_time:
                    _fail(path, number, f"column time_s: {value:g} s does not follow the "
                                        f"previous sample's {last_time:g} s (line "
                                        f"{last_line}): time must increase")
                last_time, last_line = value, number
            columns[i].append(value)
        lines.append(number)
    if not lines:
        raise CsvFormatError(f"{path}: no data rows after the header (line {header_line})")
    data = {n: np.asarray(c, dtype=float) for n, c in zip(names, columns, strict=True)}
    angle = data["angle_rad"] if "angle_rad" in data else np.radians(data["angle_deg"])
    return TorqueLog(time=data["time_s"], angle=angle, torque=data["torque_nm"],
                     source="\n".join(comments), path=path,
                     lines=np.asarray(lines, dtype=int))
