"""Writing a run to a rerun ``.rrd`` file: :class:`Recording` and :func:`record_run`.

One columnar batch per entity of the run's :class:`~valvelib.report.rerun.blueprint.Layout`
on the ``sim_time`` duration timeline, the fault flags and their log, the parameters as
static data; the file is encoded in memory, the default blueprint first, and written at
once, deterministically. What is the same for every run of one layout (the entities'
legends and units, the blueprint's messages) is made once per process and sent again.
"""

from __future__ import annotations

import functools
import json
import math
import os
import tempfile
import time as _time
import traceback
import uuid
import warnings
from pathlib import Path

import numpy as np

from ..._version import __version__
from ...core.results import RunResult
from ...core.validate import check_int_at_least, check_positive
from ..outputs import ReportPath
from .blueprint import Layout, _memory_stream, encode_recording, spec_for
from .style import (
    FLAGS_ENTITY,
    LOG_ENTITY,
    MAX_LOG_PER_FLAG,
    NS_PER_S,
    PALETTE,
    SIM_TIMELINE,
    color,
    flag_changes,
    import_rerun,
    series_name,
)

__all__ = ["Recording", "record_run", "recording_overhead", "write_result", "scalar_column"]


_UUID_NAMESPACE = uuid.UUID("6f0e7c52-4b1e-5d0a-9c39-8b1f6a1c2e77")


def _check_path(path) -> Path:
    """Resolve ``path`` and make sure a ``.rrd`` file can be written there, or raise."""
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"path must be a str or os.PathLike (got {type(path).__name__})")
    p = Path(path).expanduser()
    if p.suffix != ".rrd":
        raise ValueError(f"path must name a .rrd file (got {str(p)!r})")
    if p.is_dir():
        raise ValueError(f"path {str(p)!r} is a directory; it must name a .rrd file")
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ValueError(
            f"path {str(p)!r} cannot be written: its folder cannot be created "
            f"({exc.strerror or exc})"
        ) from exc
    # A real write probe: os.access() says yes to root even on read-only file systems.
    try:
        if p.exists():
            with open(p, "r+b"):
                pass
        else:
            with open(p, "xb"):
                pass
            p.unlink()
    except OSError as exc:
        raise ValueError(f"path {str(p)!r} cannot be written ({exc.strerror or exc})") from exc
    return p.resolve()


def _jsonable(obj):
    """A JSON-serialisable copy of ``obj`` (numpy scalars/arrays converted, NaN -> None)."""
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        value = float(obj)
        return value if math.isfinite(value) else None
    if obj is None or isinstance(obj, str):
        return obj
    return str(obj)


def _valvelib_version() -> str:
    return __version__


def _time_ns(time) -> np.ndarray:
    """Sample times [s] -> ``timedelta64[ns]`` rounded to the nearest ns.

    (rerun's own float path truncates: 0.0003 s would become 299 999 ns.)
    """
    t = np.asarray(time, dtype=float)
    if t.ndim != 1:
        raise ValueError(f"result.time must be 1-D (got shape {t.shape})")
    if not np.all(np.isfinite(t)):
        raise ValueError("result.time must be finite (got a NaN or infinite value)")
    return np.round(t * NS_PER_S).astype(np.int64).astype("timedelta64[ns]")


def _flag_events(time: np.ndarray, flags: dict, changes: dict | None = None):
    """Times [s], texts and levels of the flag changes, in time order (then flag name).

    At most ``MAX_LOG_PER_FLAG`` entries per flag, then one summary entry. ``changes``
    holds each flag's change indices if they are known already (:attr:`Layout.changes`);
    a flag missing from it has them found here.
    """
    events = []
    changes = changes or {}
    for name in sorted(flags):
        f = np.asarray(flags[name], dtype=bool).ravel()
        if f.size == 0:
            continue
        idx = changes.get(name)
        if idx is None:
            idx = flag_changes(f)
        head = idx[:MAX_LOG_PER_FLAG + 1]
        rows, at = head.tolist(), time[head].tolist()
        logged = head[:MAX_LOG_PER_FLAG]
        for i, t_i, raised in zip(rows, at, f[logged].tolist(), strict=False):
            what = "raised" if raised else "cleared"
            events.append((i, name, f"{name} {what} at t = {t_i:.6g} s",
                           "WARN" if raised else "INFO"))
        if idx.size > MAX_LOG_PER_FLAG:
            events.append((rows[-1], name, f"{name} changed {idx.size - MAX_LOG_PER_FLAG} "
                           f"more times from t = {at[-1]:.6g} s (not logged; see "
                           f"/faults/{name})", "INFO"))
    events.sort(key=lambda e: (e[0], e[1]))
    times = np.array([time[e[0]] for e in events], dtype=float)
    return times, [e[2] for e in events], [e[3] for e in events]


def _numpy_item(obj):
    """``default`` of the JSON encoder: numpy arrays and scalars as Python values."""
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    raise TypeError(type(obj).__name__)


#: The compiled JSON encoder for what holds no dict (NaN refused, numpy converted).
_LEAF_JSON = json.JSONEncoder(allow_nan=False, default=_numpy_item, sort_keys=True)
_JSON_CONSTANTS = {True: "true", False: "false", None: "null"}


def _json_leaf(obj) -> str:
    """One line of JSON for a value that holds no dict (NaN and infinities as null)."""
    kind = type(obj)
    if kind is float:
        return float.__repr__(obj) if math.isfinite(obj) else "null"
    if kind is int:
        return int.__repr__(obj)
    if kind is str:
        return json.encoder.encode_basestring_ascii(obj)
    if kind is bool or obj is None:
        return _JSON_CONSTANTS[obj]
    try:
        return _LEAF_JSON.encode(obj)
    except (TypeError, ValueError):  # NaN inside, or an object the encoder does not know
        return json.dumps(_jsonable(obj))


def _json_text(obj, pad: str = "") -> str:
    """``obj`` as JSON text, the keys of every dict sorted and on a line each.

    What holds no dict (a number, a string, a list of numbers) is one line
    (:func:`_json_leaf`, the json module's compiled encoder); anything that encoder
    refuses (NaN, an object it does not know) is converted by :func:`_jsonable` first
    (NaN -> null).
    """
    if isinstance(obj, dict):
        items = {str(k): v for k, v in obj.items()}
        inner = pad + "  "
        lines = [f"{inner}{json.encoder.encode_basestring_ascii(k)}: "
                 f"{_json_text(items[k], inner)}" for k in sorted(items)]
        return "{\n" + ",\n".join(lines) + f"\n{pad}}}" if lines else "{}"
    if isinstance(obj, (list, tuple)) and dict in map(type, obj):
        inner = pad + "  "
        return "[\n" + ",\n".join(inner + _json_text(v, inner) for v in obj) + f"\n{pad}]"
    return _json_leaf(obj)


def _params_document(params: dict, scenario: str) -> tuple[dict, str]:
    """The top-level scalars of the run's parameters (with scenario and version) and the
    markdown document of all of them (JSON)."""
    data = {str(k): v for k, v in params.items()}
    data.setdefault("scenario", scenario)
    data.setdefault("valvelib_version", _valvelib_version())
    scalars = {}
    for k, v in data.items():
        if not isinstance(v, (dict, list, tuple, np.ndarray)):
            v = _jsonable(v)
            if v is not None:
                scalars[k] = v
    title = scenario or "ad hoc run"
    return scalars, f"# Run parameters: {title}\n\n```json\n{_json_text(data)}\n```\n"


def _write_params(rec, params: dict, scenario: str) -> None:
    """Log the run's parameters once, as static AnyValues and a JSON TextDocument.

    Each AnyValues scalar is handed to rerun as a one-element Arrow array of its own type:
    rerun's parsing of plain Python values keeps the first Arrow type it saw for a name in
    the process, and drops (with a warning) a later run's value of another type (an int
    gain in one run, a float in the next).
    """
    import pyarrow as pa

    rr = import_rerun()
    scalars, text = _params_document(params, scenario)
    # AnyValues for the top-level scalars (seed, scenario, version, Ts ...) and the
    # TextDocument for everything: a component per nested leaf costs ~0.5 ms each.
    values = {k.replace(":", "_") or "_": v for k, v in sorted(scalars.items())}
    for k, v in values.items():  # also half the time of rerun's own parsing
        try:
            values[k] = pa.array([v])
        except (pa.ArrowException, OverflowError):  # an int beyond 64 bits: rerun's own way
            pass
    rec.log(
        "params",
        rr.AnyValues(**values),
        rr.TextDocument(text, media_type=rr.MediaType.MARKDOWN),
        static=True,
        strict=True,
    )


@functools.lru_cache(maxsize=1024)
def _entity_style(names: tuple, colors: tuple, signals: tuple, units: tuple,
                  step: bool = False, visible: tuple | None = None):
    """The static components of one entity: legend names and colours of its columns, and
    the valvelib signal path and unit of each (memoised: building them costs ~0.3 ms)."""
    rr = import_rerun()
    lines = rr.SeriesLines(names=list(names), colors=list(colors),
                           interpolation_mode="StepAfter" if step else None,
                           visible_series=list(visible) if visible is not None else None)
    return [lines, rr.AnyValues(valvelib_signals=list(signals), valvelib_units=list(units))]


def _styles(result: RunResult, layout: Layout) -> tuple:
    """The static style of every entity of ``layout`` as hashable tuples.

    ``(entity, legend names, colours, signal paths, units, step lines, visible series)``
    for each scalar entity, then the flags' entity if the run has flags.
    """
    out = []
    for i, (entity, members) in enumerate(layout.entities):
        sigs = [result.signals[m] for m in members]
        out.append((
            entity,
            tuple(series_name(m, s.unit, s.label) for m, s in zip(members, sigs, strict=True)),
            tuple(color(m, i + j) for j, m in enumerate(members)),
            tuple(members), tuple(s.unit for s in sigs), False, None))
    flags = layout.flags
    if flags:
        raised = layout.raised or set()
        out.append((
            FLAGS_ENTITY, tuple(f"{f} [1 = active]" for f in flags),
            tuple(PALETTE[(i + 3) % len(PALETTE)] for i in range(len(flags))),
            tuple(f"faults/{f}" for f in flags), ("1",) * len(flags), True,
            tuple(f in raised for f in flags) if raised else None))
    return tuple(out)


def _log_styles(rec, styles: tuple) -> None:
    for entity, *style in styles:
        rec.log(entity, *_entity_style(*style), static=True, strict=True)


@functools.lru_cache(maxsize=64)
def _style_chunks(styles: tuple):
    """The static chunks of ``styles`` (:func:`_styles`) as a loaded ChunkStore.

    Logging them costs ~0.1 ms an entity (the archetypes converted to Arrow each time);
    they are the same for every run of one layout, so they are logged once to a memory
    stream and its chunks sent again in one ``rr.send_chunks`` call.
    """
    from rerun.chunk import RrdReader

    rec, memory = _memory_stream("valvelib", "styles")
    try:
        _log_styles(rec, styles)
        rec.flush()
        raw = memory.storage.drain_as_bytes()
    finally:
        rec.disconnect()
    with tempfile.TemporaryDirectory(prefix="valvelib-styles-") as tmp:
        path = Path(tmp) / "styles.rrd"
        path.write_bytes(raw)
        reader = RrdReader(path)
        return reader.stream(store=reader.recordings()[0]).collect()


def _send_styles(rec, styles: tuple) -> None:
    """Send the static styles to ``rec``: the cached chunks, or logged one by one should
    that path fail (a rerun whose chunk API differs)."""
    rr = import_rerun()
    try:
        rr.send_chunks(_style_chunks(styles), recording=rec)
    except (AttributeError, TypeError, ImportError, IndexError):
        _log_styles(rec, styles)


def scalar_column(rr, values):
    """``rr.Scalars`` column with one row per sample; a NaN sample is a row WITHOUT a scalar.

    rerun's data model has "no value at this time" (an empty row), which is what a NaN
    reading (sensor dropout) means; it also keeps ``rerun rrd compare`` usable, which
    reports NaN != NaN. :func:`read_recording` turns empty rows back into NaN.
    """
    v = np.asarray(values, dtype=np.float64)
    missing = np.isnan(v)
    if not missing.any():
        return rr.Scalars.columns(scalars=v)
    present = ~missing
    return rr.Scalars.columns(scalars=v[present]).partition(present.astype(np.int32))


def write_result(rec, result: RunResult, scenario: str, layout: Layout | None = None) -> int:
    """Write ``result`` to the stream ``rec``: one columnar batch per entity of its layout.

    Returns
    -------
    int
        The number of scalar entities written [-].
    """
    rr = import_rerun()
    layout = layout or Layout.of(result)
    t = np.asarray(result.time, dtype=float)
    indexes = [rr.TimeColumn(SIM_TIMELINE, duration=_time_ns(t))]
    _write_params(rec, result.params, scenario)
    _send_styles(rec, _styles(result, layout))
    flags = layout.flags
    groups = list(layout.entities)
    if flags:
        groups.append((FLAGS_ENTITY, [f"faults/{f}" for f in flags]))
    if t.size:
        for entity, members in groups:
            if len(members) == 1:
                column = scalar_column(rr, layout.series[members[0]])
            else:
                column = rr.Scalars.columns(
                    scalars=np.column_stack([layout.series[m] for m in members]))
            rec.send_columns(entity, indexes=indexes, columns=column, strict=True)
    count = len(groups)
    ev_t, ev_text, ev_level = _flag_events(t, result.flags, layout.changes)
    if ev_t.size:
        rec.send_columns(
            LOG_ENTITY,
            indexes=[rr.TimeColumn(SIM_TIMELINE, duration=_time_ns(ev_t))],
            columns=rr.TextLog.columns(text=ev_text, level=ev_level),
            strict=True,
        )
    return count


class Recording:
    """A rerun recording of one run, written to ``path`` and closed even if the run raises.

    Use it around a simulation so that a crash still leaves a valid file (with the
    parameters, whatever was logged, and a ``TextLog`` of the error at ``/faults/log``)::

        with Recording("reports/runs/step.rrd", scenario="step", seed=0) as rec:
            result = simulate(...)
            rec.log_result(result)

    The path is checked (folder created, write probe) when the object is built, i.e.
    before the simulation starts. On an exception inside the ``with`` block the file is
    completed and the exception propagates.

    Parameters
    ----------
    path : str or os.PathLike
        Destination ``.rrd`` file; its folder is created if absent [-].
    scenario : str
        Scenario name; used for the recording name and id [-].
    seed : int or None
        The run's random seed; part of the recording id [-].
    params : dict or None
        Parameters known before the run, logged at once to ``/params`` (replaced by the
        result's params in :meth:`log_result`) [-].
    blueprint : bool
        Send the default blueprint (:func:`default_blueprint`) with the file [-].
    application_id : str
        rerun application id [-].
    recording_id : str or None
        Explicit recording id; default: a UUID derived from application id, scenario,
        seed and file name (deterministic) [-].

    Raises
    ------
    ValueError
        If ``path`` is not a ``.rrd`` file name, is a directory, or cannot be written.

    Examples
    --------
    >>> import tempfile, pathlib, numpy as np
    >>> from valvelib.core.results import RunResult
    >>> r = RunResult(time=np.linspace(0.0, 1.0, 11), scenario="doc", params={"seed": 0})
    >>> r.add_signal("position/theta", np.linspace(0.0, 0.5, 11), "rad")
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "doc.rrd"
    >>> with Recording(out, scenario="doc", seed=0) as rec:
    ...     rec.log_result(r)
    >>> out.exists()
    True
    """

    def __init__(
        self,
        path,
        *,
        scenario: str = "",
        seed=None,
        params: dict | None = None,
        blueprint: bool = True,
        application_id: str = "valvelib",
        recording_id: str | None = None,
    ):
        if not isinstance(application_id, str) or not application_id:
            raise ValueError("application_id must be a non-empty string")
        if not isinstance(scenario, str):
            raise TypeError(f"scenario must be a str (got {type(scenario).__name__})")
        self.path = _check_path(path)
        self.scenario = scenario
        self.seed = seed
        self.params = dict(params) if params is not None else None
        self.blueprint = bool(blueprint)
        self.application_id = application_id
        self.recording_id = recording_id or str(
            uuid.uuid5(
                _UUID_NAMESPACE, f"{application_id}|{scenario}|{seed}|{self.path.name}"
            )
        )
        self._rec = None
        self._memory = None
        self._result = None
        self._layout = None
        self._closed = False
        self._last_time = 0.0
        self._error_logged = False

    # -- lifecycle
    def open(self) -> Recording:
        """Create the recording stream (``with`` does this).

        The stream writes to memory: its chunks are whole columnar batches already, so
        rerun's batcher is off, and :meth:`close` encodes them and writes the file at once
        (a file sink's writer thread and the batcher's flush tick cost more than the
        data).
        """
        if self._rec is not None or self._closed:
            raise RuntimeError("a Recording can be opened only once")
        rec, self._memory = _memory_stream(self.application_id, self.recording_id)
        self._rec = rec
        rec.send_recording_name(self.scenario or self.path.stem)
        if self.params is not None:
            _write_params(self._rec, self.params, self.scenario)
        return self

    def close(self) -> Path:
        """Encode the recording with its blueprint first and write the file; returns its path.

        The blueprint is chosen here, once, for what the file holds (a fault-log view if
        the run has flags or failed; the tabs of the result's plots, none without a
        result). It is the file's DEFAULT blueprint (what rerun's
        ``save(default_blueprint=)`` does): the viewer activates it unless a blueprint is
        already active for this application, e.g. the union blueprint that ``view`` passes
        when several runs are opened. The file is written to a temporary name beside
        ``path`` and renamed, so ``path`` never holds a partial recording. Idempotent.
        """
        if self._closed:
            return self.path
        rec = self._rec
        try:
            if rec is not None:
                spec = (spec_for(self._result, has_error=self._error_logged,
                                 layout=self._layout) if self.blueprint else None)
                data = encode_recording(rec, self._memory, self.application_id, spec)
                tmp = self.path.with_name(f".{self.path.name}.{os.getpid()}.tmp")
                tmp.write_bytes(data)
                os.replace(tmp, self.path)
        finally:
            if rec is not None:
                rec.disconnect()
            self._closed = True
        return self.path

    def __enter__(self) -> Recording:
        return self.open()

    def __exit__(self, exc_type, exc, tb) -> bool:
        try:
            if exc is not None and self._rec is not None:
                try:
                    self.log_error(exc)
                except Exception as log_exc:  # noqa: BLE001 - keep the run's own error
                    warnings.warn(f"could not log the error to {self.path}: {log_exc}",
                                  RuntimeWarning, stacklevel=2)
        finally:
            self.close()
        return False  # re-raise the run's exception

    # -- content
    def log_result(self, result: RunResult) -> None:
        """Write every signal, flag and parameter of ``result`` (one batch per entity).

        Parameters
        ----------
        result : valvelib.core.results.RunResult
            The run to record; the signals of one plot are the columns of one entity,
            each listed with its path and unit [-].

        Raises
        ------
        TypeError
            If ``result`` is not a RunResult.
        ValueError
            If ``result.time`` is not finite.
        RuntimeError
            If the recording is not open or already holds a result.
        """
        if not isinstance(result, RunResult):
            raise TypeError(f"result must be a valvelib RunResult (got {type(result).__name__})")
        if self._rec is None or self._closed:
            raise RuntimeError("the Recording is not open (use it in a with-block)")
        if self._result is not None:
            raise RuntimeError("a Recording holds one result; use one file per run")
        if not self.scenario and result.scenario:
            self._rec.send_recording_name(result.scenario)
        t = np.asarray(result.time, dtype=float)
        _time_ns(t)  # validate before anything of the result is written
        self._result = result
        self._layout = Layout.of(result)
        self._last_time = float(t[-1]) if t.size else 0.0
        write_result(self._rec, result, result.scenario or self.scenario, self._layout)

    def log_error(self, exc: BaseException) -> None:
        """Log ``exc`` (type, message, traceback) as an ERROR ``TextLog`` at ``/faults/log``.

        It is stamped at the last recorded sample time [s] (0 if nothing was recorded).
        """
        if self._rec is None or self._closed:
            raise RuntimeError("the Recording is not open")
        rr = import_rerun()
        text = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__)).strip()
        self._rec.send_columns(
            "faults/log",
            indexes=[rr.TimeColumn(SIM_TIMELINE, duration=_time_ns([self._last_time]))],
            columns=rr.TextLog.columns(
                text=[f"run failed: {type(exc).__name__}: {exc}\n\n{text}"], level=["ERROR"]
            ),
            strict=True,
        )
        self._error_logged = True


def record_run(result: RunResult, path, *, blueprint: bool = True,
               application_id: str = "valvelib") -> Path:
    """Record one simulation result to a rerun ``.rrd`` file.

    The signals of each plot of the layout are the columns of one entity (one
    ``rr.send_columns`` batch on the ``sim_time`` duration timeline, legend names with
    their units, each column's signal path and unit stored with it), the fault flags the
    0/1 columns of ``/faults/flags`` with a ``/faults/log`` text entry at each change, and
    the parameters static data at ``/params``. The file is deterministic for a given
    result and file name.

    Parameters
    ----------
    result : valvelib.core.results.RunResult
        The run (time [s], signals with units, flags, params, scenario) [-].
    path : str or os.PathLike
        Destination ``.rrd`` file; its folder is created if absent [-].
    blueprint : bool
        Send the default blueprint (views laid out like the paper's figures) [-].
    application_id : str
        rerun application id [-].

    Returns
    -------
    ReportPath
        The absolute path of the written file (shown relative to the report folder).

    Raises
    ------
    TypeError
        If ``result`` is not a RunResult.
    ValueError
        If ``path`` cannot be written (checked before anything is written).

    Examples
    --------
    >>> import tempfile, pathlib, numpy as np
    >>> from valvelib.core.results import RunResult
    >>> r = RunResult(time=np.linspace(0.0, 1.0, 101), scenario="ramp", params={"seed": 1})
    >>> r.add_signal("position/theta", np.linspace(0.0, 0.3, 101), "rad")
    >>> out = record_run(r, pathlib.Path(tempfile.mkdtemp()) / "ramp.rrd")
    >>> from valvelib.report.rerun import read_recording
    >>> sorted(read_recording(out)["signals"])
    ['position/theta']
    """
    if not isinstance(result, RunResult):
        raise TypeError(f"result must be a valvelib RunResult (got {type(result).__name__})")
    rec = Recording(
        path,
        scenario=result.scenario,
        seed=_jsonable(result.params.get("seed")),
        blueprint=blueprint,
        application_id=application_id,
    )
    with rec:
        rec.log_result(result)
    return ReportPath(rec.path)


def recording_overhead(result: RunResult, path=None, *, repeats: int = 3,
                       simulation_seconds: float | None = None) -> dict:
    """Time :func:`record_run` on ``result`` (best of ``repeats`` after one warm-up).

    Parameters
    ----------
    result : valvelib.core.results.RunResult
        The run to record [-].
    path : str or os.PathLike or None
        Destination file; a temporary file (deleted afterwards) if None [-].
    repeats : int
        Timed repetitions, >= 1 [-].
    simulation_seconds : float or None
        Wall time the simulation took [s]; if given, ``fraction`` = record / simulation.

    Returns
    -------
    dict
        ``{"record_s": best wall time [s], "samples": n, "entities": scalar entities,
        "bytes": file size [B], "fraction": ratio or None}``.
    """
    repeats = check_int_at_least(repeats, "repeats", 1)
    if simulation_seconds is not None:
        simulation_seconds = float(check_positive(simulation_seconds, "simulation_seconds", "s"))
    with tempfile.TemporaryDirectory(prefix="valvelib-rec-") as tmp:
        target = Path(path) if path is not None else Path(tmp) / "overhead.rrd"
        record_run(result, target)  # warm-up: rerun import, pyarrow initialisation
        best = math.inf
        for _ in range(repeats):
            t0 = _time.perf_counter()
            record_run(result, target)
            best = min(best, _time.perf_counter() - t0)
        size = target.stat().st_size
    return {
        "record_s": best,
        "samples": int(np.asarray(result.time).size),
        "entities": len(Layout.of(result).entities) + bool(result.flags),
        "bytes": int(size),
        "fraction": best / simulation_seconds if simulation_seconds else None,
    }
