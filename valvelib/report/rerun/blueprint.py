"""The default rerun blueprint of a run: one tab per subject, each plot named with its unit.

:class:`Layout` is what a run's file holds and how it is shown (its entities, their
columns, its plots); :func:`blueprint_spec` describes the blueprint as hashable nested
tuples, :func:`blueprint_from_spec` builds the ``rerun.blueprint.Blueprint``, and
:func:`encode_recording` encodes a recording with it at the start (its messages made once
per layout and process). :func:`default_blueprint` is the public entry point.
"""

from __future__ import annotations

import functools

import numpy as np

from ...core.results import RunResult
from .style import (
    FLAGS_ENTITY,
    LOG_ENTITY,
    MAX_LOG_PER_FLAG,
    SIM_TIMELINE,
    TABS,
    entities_for,
    flag_changes,
    import_rerun,
    legend_corner,
    plot_name,
    plots_for,
)

__all__ = ["Layout", "default_blueprint", "blueprint_spec", "blueprint_from_spec",
           "encode_recording", "spec_for", "blueprint_for"]


def blueprint_spec(plots, entity_of, flags, *, units, series=None, raised=None,
                    has_log=False, has_params=True, active="Flow") -> tuple:
    """The layout as nested tuples (hashable): what :func:`blueprint_from_spec` builds.

    ``(tabs, flags view, has_log, has_params, active tab)`` with
    ``tabs = ((tab, views), ...)``, a view ``(name, contents, legend corner, legend
    visible, row share)`` and the flags view ``(corner,)`` or None. The tab ``active``
    is shown first when it exists, else the first tab.
    """
    tabs: dict[str, list] = {}
    for plot, members in plots:
        contents = tuple(dict.fromkeys(f"/{e}" for m in members
                                       for e in entity_of.get(m, (m,))))
        several = len(members) > 1  # a one-series plot has no legend: its name says it all
        columns = [series[m] for m in members] if series is not None and several else []
        # Room by the number of series: the flow plot's six get half the Flow tab.
        tabs.setdefault(plot.tab, []).append(
            (plot_name(plot, members, units), contents,
             legend_corner(columns, len(members)), several, max(1.0, len(members) / 2)))
    order = [t for t in TABS if t in tabs] + [t for t in tabs if t not in TABS]
    flag_view = None
    if flags:
        shown = [f for f in flags if raised is None or f in raised] or list(flags)
        columns = [series[f"faults/{f}"] for f in shown] if series is not None else []
        flag_view = (legend_corner(columns, len(shown)),)
    active = order.index(active) if active in order else 0
    return (tuple((t, tuple(tabs[t])) for t in order), flag_view, bool(has_log),
            bool(has_params), active)


def blueprint_from_spec(spec):
    """The ``rerun.blueprint.Blueprint`` of a layout spec (:func:`blueprint_spec`)."""
    import rerun.blueprint as rrb

    tabs, flag_view, has_log, has_params, active = spec
    containers = []
    for tab, views in tabs:
        containers.append(rrb.Vertical(*[
            rrb.TimeSeriesView(name=name, origin="/", contents=list(contents),
                               plot_legend=rrb.PlotLegend(corner=getattr(rrb.Corner2D, corner),
                                                          visible=visible))
            for name, contents, corner, visible, _ in views],
            row_shares=[share for *_, share in views], name=tab))
    faults = []
    if flag_view is not None:
        faults.append(rrb.TimeSeriesView(
            name="Fault flags [1 = active]", origin="/", contents=[f"/{FLAGS_ENTITY}"],
            plot_legend=rrb.PlotLegend(corner=getattr(rrb.Corner2D, flag_view[0]),
                                       visible=True)))
    if has_log:
        faults.append(rrb.TextLogView(name="Fault log", origin=f"/{LOG_ENTITY}"))
    if faults:
        containers.append(rrb.Vertical(*faults, name="Faults",
                                       row_shares=[2, 1] if len(faults) == 2 else None))
    if has_params or not containers:
        containers.append(rrb.TextDocumentView(name="Parameters", origin="/params"))
    return rrb.Blueprint(
        rrb.Tabs(*containers, active_tab=active),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(timeline=SIM_TIMELINE, state="collapsed", play_state="following"),
        auto_views=False,
    )


def _memory_stream(application_id: str, recording_id: str):
    """A recording stream to memory with no wall-clock or tick timeline, and its sink."""
    rr = import_rerun()
    rec = rr.RecordingStream(application_id, recording_id=recording_id, send_properties=False,
                             batcher_config=rr.ChunkBatcherConfig.NEVER())
    rec.set_log_time_enabled(False)
    rec.set_log_tick_enabled(False)
    return rec, rec.memory_recording()


@functools.lru_cache(maxsize=16)
def _blueprint_messages(application_id: str, spec: tuple):
    """The blueprint of ``spec`` as rerun sends it to a recording, held in memory (made once).

    A stream of its own (the carrier, never written) receives, by rerun's
    ``send_blueprint``, the blueprint store's info, its chunks (views, containers, panels;
    logged without the wall-clock ``log_time`` timeline) and the command that makes it the
    application's default blueprint; the carrier's own store info is dropped first. The
    messages stay in the carrier's memory sink, so every file of one layout gets the same
    blueprint (the same store id) without building it again. Returns ``(carrier, sink)``;
    the carrier keeps the sink alive.
    """
    rr = import_rerun()
    import rerun_bindings as bindings

    stream = rr.RecordingStream._from_native(bindings.new_blueprint(
        application_id=application_id, make_default=False, make_thread_default=False,
        default_enabled=True))
    stream.set_log_time_enabled(False)
    stream.set_log_tick_enabled(False)
    stream.set_time("blueprint", sequence=0)
    blueprint_from_spec(spec)._log_to_stream(stream)
    memory = stream.memory_recording()  # after the logging, as create_in_memory_blueprint does
    carrier, sink = _memory_stream(application_id, f"{application_id}-blueprint")
    carrier.flush()
    sink.storage.drain_as_bytes()  # the carrier's own store info: not part of a file
    bindings.send_blueprint(memory.storage, False, True, recording=carrier.to_native())
    carrier.flush()
    return carrier, sink


def encode_recording(rec, memory, application_id: str, spec: tuple | None) -> bytes:
    """The ``.rrd`` bytes of the memory sink ``memory`` of ``rec``, the blueprint first.

    With ``spec``, the file starts with the blueprint of ``spec`` as the application's
    default (not active) blueprint: rerun encodes the layout's messages
    (:func:`_blueprint_messages`, made once per layout) and the recording's in one stream
    (``concat_as_bytes``), so the blueprint is sent once per file without being built or
    copied again. Should that path fail (a rerun whose internals differ), the blueprint is
    built and sent the ordinary way, after the data. Without ``spec``, the recording alone.

    The layout's messages are encoded again for every file (~3 ms for its ~65 chunks with
    rerun 0.41): the file must be ONE stream. A blueprint encoded once to bytes of its own
    and put before or after the recording's stream is read by rerun's streaming decoder,
    but not by ``rerun rrd verify`` ("Corrupt RRD manifest") nor ``rerun.chunk.RrdReader``
    ("CRC check failed"): both read the footer at the file's end, whose manifest gives the
    chunks' byte offsets within its own stream.
    """
    if spec is not None:
        try:
            _, sink = _blueprint_messages(application_id, spec)
            rec.flush()
            return sink.storage.concat_as_bytes(memory.storage)
        except (AttributeError, TypeError, ImportError, IndexError):
            rec.send_blueprint(blueprint_from_spec(spec), make_active=False,
                               make_default=True)
    rec.flush()
    return memory.storage.drain_as_bytes()


class Layout:
    """What a run's file holds and how it is shown: entities, their columns, the plots."""

    def __init__(self, paths, units=None, flags=(), *, nan_paths=(), series=None,
                 raised=None, changes=None):
        self.units = dict(units or {})
        self.plots = plots_for(paths, self.units)
        self.entities = entities_for(self.plots, nan_paths)
        self.flags = list(flags)
        self.series = series
        self.raised = raised
        #: Sample indices where each flag changes (:func:`~.style.flag_changes`), or None.
        self.changes = changes

    @classmethod
    def of(cls, result: RunResult) -> Layout:
        """The layout of ``result``: its signals' plots and entities, its flags, and from
        the data the legend corners, the NaN signals and the flags shown."""
        series = {p: np.asarray(s.values, dtype=np.float64) for p, s in result.signals.items()}
        flags = sorted(result.flags)
        changes = {}
        for f in flags:
            values = np.asarray(result.flags[f], dtype=bool)
            series[f"faults/{f}"] = values.astype(np.float64)
            changes[f] = flag_changes(values)
        nan = [p for p in result.signals if np.isnan(series[p]).any()]
        # Shown in the plot: the flags raised, except indicators that toggle more often
        # than the fault log follows (e.g. the flow meter's sampling); the rest are hidden
        # series, one click away in the legend. (A flag active at the first sample has
        # its first change at index 0, which is not a toggle.)
        raised = {f for f in flags if changes[f].size
                  and changes[f].size - (changes[f][0] == 0) <= MAX_LOG_PER_FLAG}
        return cls(list(result.signals), {p: s.unit for p, s in result.signals.items()},
                   flags, nan_paths=nan, series=series, raised=raised, changes=changes)

    def spec(self, *, has_log=None, has_params=True) -> tuple:
        """The hashable description of this layout's blueprint."""
        entity_of: dict[str, list[str]] = {}
        for entity, members in self.entities:
            for m in members:
                entity_of.setdefault(m, []).append(entity)
        return blueprint_spec(
            self.plots, entity_of, self.flags, units=self.units, series=self.series,
            raised=self.raised, has_log=bool(self.flags) if has_log is None else has_log,
            has_params=has_params)

    def blueprint(self, *, has_log=None, has_params=True):
        """The rerun blueprint of this layout."""
        return blueprint_from_spec(self.spec(has_log=has_log, has_params=has_params))


def default_blueprint(signal_paths, flag_names=(), *, units=None, has_params=True,
                      has_log=None):
    """The default rerun blueprint for a run with these signals and flags.

    One tab per subject, in the paper's order: Position (disk angle θ against its
    reference, angular velocity), Friction (torque, Eq. 5; bristle state z, Eq. 6),
    Control (torques, sliding surface, error), Flow (measured against predicted flow,
    Eq. 4; opening; required Cv), Pressures (p₁, p₂; Δp), Faults (flag series and the
    fault log) and Parameters. Each plot is named with its unit. Only plots whose signals
    exist are included; signals outside the standard paths get one plot per
    (subsystem, unit) in their subsystem's tab.

    Parameters
    ----------
    signal_paths : iterable of str
        Signal paths ``"subsystem/name"`` present in the run [-].
    flag_names : iterable of str
        Fault flag names present in the run [-].
    units : dict or None
        Unit of each signal path, shown in the plot names and used to split non-standard
        signals into one plot per (subsystem, unit); default: the standard SI units [-].
    has_params : bool
        Include the ``/params`` text tab [-].
    has_log : bool or None
        Include the ``/faults/log`` text-log view; default: when there are flags [-].

    Returns
    -------
    rerun.blueprint.Blueprint
        The blueprint (``sim_time`` selected in the time panel, following the end).

    Examples
    --------
    >>> bp = default_blueprint(["position/theta", "position/theta_ref"])
    >>> type(bp).__name__
    'Blueprint'
    """
    return Layout(signal_paths, units, sorted(flag_names)).blueprint(
        has_log=has_log, has_params=has_params)


def spec_for(result: RunResult | None, *, has_error: bool = False, layout=None) -> tuple:
    if result is None:
        return Layout([]).spec(has_log=True)
    layout = layout or Layout.of(result)
    return layout.spec(has_log=bool(result.flags) or has_error)


def blueprint_for(result: RunResult | None, *, has_error: bool = False, layout=None):
    return blueprint_from_spec(spec_for(result, has_error=has_error, layout=layout))
