"""Argument checks shared by every module and the command line.

Each check raises ``ValueError`` (or ``TypeError``) whose message names the
argument and its valid range, so a caller can tell at once what to fix. A number
given as text (``"50"``) is a ``TypeError``, never converted; an array of the wrong
dimension is refused, never flattened.

The checks of paths (:func:`check_output_file`, :func:`check_output_folder`) and of
sizes (:func:`check_fits_in_memory`) let a program refuse its inputs before any work
starts; they import nothing beyond numpy.
"""

from __future__ import annotations

import math
import os
from numbers import Real
from pathlib import Path

import numpy as np

__all__ = [
    "MAX_MAGNITUDE",
    "check_magnitude",
    "as_float_array",
    "as_samples",
    "check_path_like",
    "check_output_file",
    "check_output_folder",
    "output_problem",
    "check_fits_in_memory",
    "memory_bytes",
    "as_output",
    "check_scalar",
    "check_finite",
    "check_positive",
    "check_nonnegative",
    "check_in_range",
    "check_int_at_least",
]


#: The largest magnitude an input read from a file may have, in SI units or US Cv: far
#: beyond every quantity of a valve installation (pressures below 1e9 Pa, Cv below 1e7),
#: and small enough that the products of a computation cannot overflow float64 (1.8e308).
#: A value beyond it is a typing or unit mistake.
MAX_MAGNITUDE = 1e15


def check_magnitude(value: float) -> str | None:
    """None if ``|value| <= MAX_MAGNITUDE``, else why the value is refused (for a reader's
    message, which names the file and the key).

    Examples
    --------
    >>> check_magnitude(1e308)
    'too large to compute with (|value| <= 1e+15 expected)'
    """
    if abs(value) > MAX_MAGNITUDE:
        return f"too large to compute with (|value| <= {MAX_MAGNITUDE:g} expected)"
    return None


def _describe(value) -> str:
    """A short description of a value for an error message: its type and a glimpse."""
    text = repr(value)
    if len(text) > 40:
        text = text[:37] + "..."
    return f"{type(value).__name__} {text}"


def as_float_array(value, name: str) -> np.ndarray:
    """``value`` as a float ndarray, or ``TypeError`` naming ``name``.

    Numbers, sequences and arrays of numbers (booleans count as 0 and 1) are taken; text,
    ``None`` and anything that is not a number are refused, never converted.

    Examples
    --------
    >>> as_float_array([1, 2.5], "opening")
    array([1. , 2.5])
    >>> as_float_array("50", "opening")
    Traceback (most recent call last):
    ...
    TypeError: opening must be a real number or an array of real numbers (got str '50')
    """
    expected = f"{name} must be a real number or an array of real numbers"
    if value is None or isinstance(value, (str, bytes)):
        raise TypeError(f"{expected} (got {_describe(value)})")
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as exc:  # ragged nesting
        raise TypeError(f"{expected} (got {_describe(value)})") from exc
    if raw.dtype.kind in "USV" or (raw.dtype.kind == "O" and any(
            v is None or isinstance(v, (str, bytes)) for v in raw.flat)):
        raise TypeError(f"{expected} (got {_describe(value)})")
    if raw.dtype.kind == "c":
        raise TypeError(f"{expected} (got complex values)")
    try:
        return np.asarray(raw, dtype=float)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{expected} (got {_describe(value)})") from exc


def as_samples(value, name: str, unit: str = "") -> np.ndarray:
    """``value`` as a 1-D float array of samples (a scalar is one sample): text is a
    ``TypeError`` (:func:`as_float_array`), an array of two or more dimensions a
    ``ValueError`` naming ``name`` (it is not flattened).

    Examples
    --------
    >>> as_samples(3.0, "p1")
    array([3.])
    >>> as_samples([[1.0, 2.0], [3.0, 4.0]], "x", "[%]")
    Traceback (most recent call last):
    ...
    ValueError: x must be a number or a 1-D array of them [%] (got a 2-D array of shape (2, 2))
    """
    arr = as_float_array(value, name)
    if arr.ndim > 1:
        u = f" {unit}" if unit else ""
        raise ValueError(f"{name} must be a number or a 1-D array of them{u} (got a "
                        f"{arr.ndim}-D array of shape {arr.shape})")
    return np.atleast_1d(arr)


def check_path_like(value, name: str, what: str = "file", alternative: str = "") -> Path:
    """``value`` as a :class:`pathlib.Path`, or ``TypeError`` naming ``name`` unless it is a
    ``str`` or an ``os.PathLike`` (``alternative``: what else the caller takes, for the
    message).

    Examples
    --------
    >>> check_path_like(123, "path", "valve file (TOML)")
    Traceback (most recent call last):
    ...
    TypeError: path must be the path of a valve file (TOML), a str or os.PathLike (got int 123)
    """
    if isinstance(value, (str, os.PathLike)) and not isinstance(value, bytes):
        return Path(value)
    other = f"{alternative} or " if alternative else ""
    raise TypeError(f"{name} must be {other}the path of a {what}, a str or os.PathLike "
                    f"(got {_describe(value)})")


def output_problem(path, folder: bool = False) -> str | None:
    """Why ``path`` cannot be written (None if it can), without writing it.

    A file: it must not be a folder, an existing file must open for appending, and a new one
    needs its nearest existing folder to take a new entry (missing folders are created when
    the output is written). A folder (``folder=True``): it must not be a file, and it or its
    nearest existing parent must take a new entry. The check creates and removes a temporary
    file; it leaves nothing behind.
    """
    import tempfile

    path = Path(path)
    if folder:
        if path.exists() and not path.is_dir():
            return f"{path} is not a folder"
        probe = path
    else:
        if path.is_dir():
            return f"cannot write {path}: Is a directory"
        if path.exists():
            try:
                with open(path, "ab"):
                    pass
            except OSError as exc:
                return f"cannot write {path}: {exc.strerror or exc}"
            return None
        probe = path.parent
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    if not probe.is_dir():
        return f"cannot write {path}: {probe} is not a folder"
    try:
        with tempfile.TemporaryFile(dir=probe):
            pass
    except OSError as exc:
        return f"cannot write {path}: {exc.strerror or exc} (in {probe})"
    return None


def check_output_file(path, name: str) -> Path:
    """``path`` as a Path, or ``ValueError`` naming ``name`` if the file cannot be written
    (:func:`output_problem`; its missing folders are created by the writer)."""
    p = check_path_like(path, name, "file to write")
    problem = output_problem(p)
    if problem is not None:
        raise ValueError(f"{name}: {problem}")
    return p


def check_output_folder(path, name: str) -> Path:
    """``path`` as a Path, or ``ValueError`` naming ``name`` if the folder cannot be written
    into (:func:`output_problem`; a missing folder is created by the writer)."""
    p = check_path_like(path, name, "folder to write into")
    problem = output_problem(p, folder=True)
    if problem is not None:
        raise ValueError(f"{name}: {problem}")
    return p


def memory_bytes() -> int:
    """Physical memory of this machine [bytes] (``os.sysconf``; 0 if it cannot tell)."""
    try:
        return int(os.sysconf("SC_PAGE_SIZE")) * int(os.sysconf("SC_PHYS_PAGES"))
    except (AttributeError, ValueError, OSError):  # pragma: no cover - not POSIX
        return 0


def _bytes_text(n: float) -> str:
    for unit, size in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n:.0f} bytes"


def check_fits_in_memory(nbytes: float, name: str, what: str, fraction: float = 0.5) -> None:
    """``ValueError`` naming ``name`` if ``nbytes`` (what ``what`` would hold) exceeds
    ``fraction`` of this machine's memory, so a run that cannot finish is refused before it
    starts rather than failing after minutes of work.

    Examples
    --------
    >>> check_fits_in_memory(8e12, "--duration", "1e9 s of signals")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: --duration: 1e9 s of signals would need about 7.28 TiB of memory ...
    """
    total = memory_bytes()
    if total and nbytes > fraction * total:
        raise ValueError(f"{name}: {what} would need about {_bytes_text(nbytes)} of memory "
                         f"(this machine has {_bytes_text(total)}); ask for less")


def as_output(value):
    """A result as the caller expects it: a 0-d value as a Python float, an array as a float
    ndarray (the array functions of every module return through this)."""
    arr = np.asarray(value, dtype=float)
    return float(arr) if arr.ndim == 0 else arr


def check_finite(value, name: str) -> np.ndarray:
    """Raise ``ValueError`` unless every element of ``value`` is finite."""
    if type(value) is float or type(value) is np.float64:
        # a float scalar (a dataclass field, a perturbed parameter): checked without numpy
        if not math.isfinite(value):
            raise ValueError(f"{name} must be finite (got a NaN or infinite value)")
        return np.array(float(value))
    arr = as_float_array(value, name)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite (got a NaN or infinite value)")
    return arr


def check_positive(value, name: str, unit: str = "") -> np.ndarray:
    """Raise ``ValueError`` unless every element is finite and > 0."""
    arr = check_finite(value, name)
    if (float(arr) <= 0) if arr.ndim == 0 else np.any(arr <= 0):
        raise ValueError(f"{name} must be > 0{' ' + unit if unit else ''} (valid range (0, inf))")
    return arr


def check_nonnegative(value, name: str, unit: str = "") -> np.ndarray:
    """Raise ``ValueError`` unless every element is finite and >= 0."""
    arr = check_finite(value, name)
    if (float(arr) < 0) if arr.ndim == 0 else np.any(arr < 0):
        raise ValueError(f"{name} must be >= 0{' ' + unit if unit else ''} (valid range [0, inf))")
    return arr


def check_in_range(value, name: str, lo: float, hi: float, unit: str = "") -> np.ndarray:
    """Raise ``ValueError`` unless every element is finite and within ``[lo, hi]``."""
    arr = check_finite(value, name)
    if np.any(arr < lo) or np.any(arr > hi):
        u = f" {unit}" if unit else ""
        raise ValueError(f"{name} must be within [{lo:g}, {hi:g}]{u}")
    return arr


def check_int_at_least(value, name: str, lo: int) -> int:
    """Raise ``TypeError``/``ValueError`` unless ``value`` is an integer >= ``lo``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        if isinstance(value, Real) and float(value).is_integer() and math.isfinite(value):
            value = int(value)
        else:
            raise TypeError(f"{name} must be an integer >= {lo}")
    if value < lo:
        raise ValueError(f"{name} must be an integer >= {lo} (got {value})")
    return int(value)


def check_scalar(value, name: str, check=None, unit: str = "") -> float:
    """``value`` as a float, or ``TypeError`` unless a real scalar and the ``ValueError`` of
    ``check`` (:func:`check_finite` by default; :func:`check_positive`,
    :func:`check_nonnegative`) naming ``name`` and ``unit``.

    Examples
    --------
    >>> check_scalar(2, "lam", check_positive, "[1/s]")
    2.0
    >>> check_scalar([1.0, 2.0], "lam")
    Traceback (most recent call last):
    ...
    TypeError: lam must be a real scalar
    """
    if np.ndim(value) != 0:
        raise TypeError(f"{name} must be a real scalar {unit}".rstrip())
    if check is None or check is check_finite:
        return float(check_finite(value, name))
    return float(check(value, name, unit))
