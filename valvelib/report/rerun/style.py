"""How a run looks in rerun: legend symbols, colours, the plots and tabs of the layout.

The tables every other module of :mod:`valvelib.report.rerun` reads: the paper's symbol of
each standard signal path (:data:`SYMBOLS`), its colour (:data:`COLORS`), the standard
plots in the paper's order (:data:`PLOTS`, each a :class:`Plot` of one tab), and how the
signals of a run are grouped into plots (:func:`plots_for`) and entities
(:func:`entities_for`), with the legend placed where the traces leave most room
(:func:`legend_corner`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["SIM_TIMELINE", "NS_PER_S", "SYMBOLS", "COLORS", "PALETTE", "Plot", "PLOTS",
           "TABS", "FLAGS_ENTITY", "LOG_ENTITY", "MAX_LOG_PER_FLAG", "import_rerun",
           "series_name", "color", "plots_for", "entities_for", "legend_corner", "plot_name",
           "unit_of_name", "flag_changes"]


#: Name of the rerun timeline holding simulation time (a duration timeline) [s].
SIM_TIMELINE = "sim_time"


NS_PER_S = 1_000_000_000


# Legend symbols of the standard signal paths (paper notation); the unit is appended.
SYMBOLS = {
    "position/theta": "θ",
    "position/theta_ref": "θ_ref",
    "position/theta_measured": "θ_m (encoder)",
    "position/omega": "ω",
    "position/omega_hat": "ω̂",
    "friction/torque": "F (LuGre)",
    "friction/torque_hat": "F̂ (compensation)",
    "friction/z": "z",
    "friction/z_hat": "ẑ",
    "control/tau": "τ",
    "control/tau_drive": "τ_drive",
    "control/load_estimate": "T̂_L (load estimate)",
    "control/s": "s",
    "control/e": "e = θ_m − θ_ref",
    "flow/measured": "Q_meas (flow meter)",
    "flow/predicted": "Q_pred (Eq. 4)",
    "flow/predicted_window": "Q_pred (Eq. 4, meter window)",
    "flow/estimate": "Q̂ (controller)",
    "flow/setpoint": "Q_set",
    "flow/true": "Q_true (rig)",
    "pressure/p1": "p₁",
    "pressure/p2": "p₂",
    "pressure/p1_true": "p₁ true",
    "pressure/p2_true": "p₂ true",
    "pressure/dp": "Δp",
    "pressure/dp_window": "Δp (meter window)",
    "pressure/dp_true": "Δp true",
    "pressure/dp_predicted": "Δp expected (A − B·Q²)",
    "pressure/drift_residual": "p₂ drift residual",
    "valve/opening_ref": "opening reference",
    "valve/cv_required": "Cv required (US)",
    "pump/speed": "pump speed (relative)",
}


# Fixed colours [RGB] of the standard paths; other signals cycle through PALETTE.
_BLUE, _ORANGE, _GREEN, _RED, _PURPLE = (31, 119, 180), (255, 127, 14), (44, 160, 44), \
    (214, 39, 40), (148, 103, 189)


_BROWN, _GREY, _CYAN = (140, 86, 75), (127, 127, 127), (23, 190, 207)


_REF = (170, 170, 170)  # references and set points: visible on dark and light themes


COLORS = {
    "position/theta": _BLUE,
    "position/theta_ref": _REF,
    "position/theta_measured": _ORANGE,
    "position/omega": _GREEN,
    "position/omega_hat": _PURPLE,
    "friction/torque": _RED,
    "friction/torque_hat": _PURPLE,
    "friction/z": _ORANGE,
    "friction/z_hat": _PURPLE,
    "control/tau": _BLUE,
    "control/tau_drive": _ORANGE,
    "control/load_estimate": _GREEN,
    "control/s": _BROWN,
    "control/e": _RED,
    "flow/measured": _BLUE,
    "flow/predicted": _ORANGE,
    "flow/predicted_window": _RED,
    "flow/estimate": _PURPLE,
    "flow/setpoint": _REF,
    "flow/true": _GREEN,
    "pressure/p1": _BLUE,
    "pressure/p2": _ORANGE,
    "pressure/p1_true": _CYAN,
    "pressure/p2_true": _RED,
    "pressure/dp": _GREEN,
    "pressure/dp_window": _PURPLE,
    "pressure/dp_true": _GREY,
    "pressure/dp_predicted": (227, 119, 194),
    "pressure/drift_residual": _BROWN,
    "valve/opening_ref": _BLUE,
    "valve/cv_required": _BLUE,
    "pump/speed": _BLUE,
}


PALETTE = [_BLUE, _ORANGE, _GREEN, _RED, _PURPLE, _BROWN, (227, 119, 194), _GREY,
            (188, 189, 34), _CYAN]


@dataclass(frozen=True)
class Plot:
    """One time-series plot of the default layout.

    ``entity`` holds its signals as columns when two or more of them are written
    together; a plot with one signal uses that signal's path.
    """

    entity: str
    tab: str
    title: str
    unit: str
    members: tuple[str, ...]


# The standard plots, in the paper's order: tab, title, SI unit, signal paths.
PLOTS = (
    Plot("position/angles", "Position", "Disk angle θ and its reference", "rad",
          ("position/theta", "position/theta_ref", "position/theta_measured")),
    Plot("position/velocities", "Position", "Disk angular velocity ω", "rad/s",
          ("position/omega", "position/omega_hat")),
    Plot("friction/torques", "Friction", "Friction torque F (LuGre, Eq. 5)", "N·m",
          ("friction/torque", "friction/torque_hat")),
    Plot("friction/bristles", "Friction", "Bristle state z and its estimate ẑ (Eq. 6)", "rad",
          ("friction/z", "friction/z_hat")),
    Plot("control/torques", "Control", "Control torque τ", "N·m",
          ("control/tau", "control/tau_drive", "control/load_estimate")),
    Plot("control/surface", "Control", "Sliding surface s", "rad/s", ("control/s",)),
    Plot("control/error", "Control", "Angle error e", "rad", ("control/e",)),
    Plot("flow/flows", "Flow", "Flow: measured vs predicted (Eq. 4)", "m³/s",
          ("flow/measured", "flow/predicted", "flow/predicted_window", "flow/estimate",
           "flow/setpoint", "flow/true")),
    Plot("valve/opening", "Flow", "Valve opening reference", "%", ("valve/opening_ref",)),
    Plot("valve/cv", "Flow", "Required Cv (US, Eq. 1)", "1", ("valve/cv_required",)),
    Plot("pump/speeds", "Flow", "Pump speed", "1", ("pump/speed",)),
    Plot("pressure/pressures", "Pressures", "Pressures p₁, p₂", "Pa",
          ("pressure/p1", "pressure/p2", "pressure/p1_true", "pressure/p2_true")),
    Plot("pressure/drops", "Pressures", "Pressure drop Δp", "Pa",
          ("pressure/dp", "pressure/dp_window", "pressure/dp_true", "pressure/dp_predicted")),
    Plot("pressure/residuals", "Pressures", "p₂ drift residual", "Pa",
          ("pressure/drift_residual",)),
)


_PLOT_OF = {m: p for p in PLOTS for m in p.members}


_TAB_OF_SUBSYSTEM = {"position": "Position", "friction": "Friction", "control": "Control",
                     "flow": "Flow", "valve": "Flow", "pump": "Flow", "pressure": "Pressures"}


TABS = ("Position", "Friction", "Control", "Flow", "Pressures")


#: Entity of the fault flags (one 0/1 column per flag) and of the fault log.
FLAGS_ENTITY, LOG_ENTITY = "faults/flags", "faults/log"


# At most this many /faults/log entries per flag; a flag that toggles more often (e.g. a
# sampling indicator) gets one summary entry instead of the rest (its series is complete).
MAX_LOG_PER_FLAG = 50


def flag_changes(values) -> np.ndarray:
    """Sample indices where a fault flag changes: raised or cleared.

    Parameters
    ----------
    values : array_like of bool
        The flag at every sample (1-D) [-].

    Returns
    -------
    numpy.ndarray
        The indices, ascending; a flag already active at the first sample counts as
        raised there (index 0) [-].

    Examples
    --------
    >>> flag_changes([True, True, False, True]).tolist()
    [0, 2, 3]
    """
    f = np.asarray(values, dtype=bool).ravel()
    idx = np.flatnonzero(f[1:] != f[:-1]) + 1
    if f.size and f[0]:
        idx = np.concatenate((np.zeros(1, dtype=idx.dtype), idx))
    return idx


def import_rerun():
    """Import rerun lazily (it costs ~0.5 s and is not needed by the rest of valvelib)."""
    import rerun as rr

    return rr


def series_name(path: str, unit: str, label: str = "") -> str:
    """Legend name with the unit in brackets, e.g. ``"θ [rad]"``.

    Standard paths use the paper's symbols; other signals their label (or name).
    """
    name = path.split("/")[-1]
    symbol = SYMBOLS.get(path) or label or name
    return f"{symbol} [{unit}]" if unit else symbol


def color(path: str, index: int) -> tuple[int, int, int]:
    return COLORS.get(path, PALETTE[index % len(PALETTE)])


def _slug(unit: str) -> str:
    text = unit.replace("/", " per ").replace("%", "percent").replace("·", " ")
    return "_".join("".join(c if c.isalnum() else " " for c in text).split()) or "none"


def plots_for(paths, units) -> list[tuple[Plot, list[str]]]:
    """The plots showing ``paths``, with the members present, in layout order.

    Standard signals go to their plot of :data:`PLOTS`; the others get one plot per
    (subsystem, unit), in first-seen order, in their subsystem's tab.
    """
    present = list(dict.fromkeys(paths))
    taken = set(present)
    out = []
    for plot in PLOTS:
        members = [m for m in plot.members if m in taken]
        if members:
            out.append((plot, members))
    extra: dict[tuple[str, str], list[str]] = {}
    for p in present:
        if p not in _PLOT_OF:
            extra.setdefault((p.split("/")[0], units.get(p, "")), []).append(p)
    for (subsystem, unit), members in extra.items():
        entity = f"{subsystem}/{_slug(unit)}_signals"
        while entity in taken:
            entity += "_"
        tab = _TAB_OF_SUBSYSTEM.get(subsystem, subsystem)
        out.append((Plot(entity, tab, subsystem, unit, tuple(members)), members))
    return out


def entities_for(plots, nan_paths=()) -> list[tuple[str, list[str]]]:
    """The entities that hold the plots' signals: ``[(entity path, member paths)]``.

    The NaN-free members of a plot share one entity (the plot's, or the member's own
    path when it is alone); a member with a NaN sample is its own entity at its path.
    """
    nan = set(nan_paths)
    out = []
    for plot, members in plots:
        dense = [m for m in members if m not in nan]
        if len(dense) == 1:
            out.append((dense[0], dense))
        elif dense:
            out.append((plot.entity, dense))
        out.extend((m, [m]) for m in members if m in nan)
    return out


_CORNERS = ("LeftTop", "RightTop", "RightBottom", "LeftBottom")


def legend_corner(columns, visible_rows: int) -> str:
    """The plot corner where a legend of ``visible_rows`` lines covers the fewest samples.

    The samples (at most ~400 per signal) are scaled to the plot's box (time by sample
    index, the values to their joint range), the legend taken as 35 % of the width and
    7 % of the height a line. Returns a ``rerun.blueprint.Corner2D`` member name;
    ``"LeftTop"`` without data.
    """
    if not columns or not len(columns[0]):
        return _CORNERS[0]
    step = max(1, len(columns[0]) // 400)
    y = np.stack([c[::step] for c in columns])
    finite = np.isfinite(y)
    if finite.all():
        lo, hi = y.min(), y.max()
    elif not finite.any():
        return _CORNERS[0]
    else:
        y = np.where(finite, y, np.nan)
        lo, hi = np.nanmin(y), np.nanmax(y)
    y = (y - lo) / (hi - lo) if hi > lo else np.full_like(y, 0.5)
    n = y.shape[1]
    width, height = 0.35, min(0.9, 0.07 * visible_rows + 0.04)
    k = max(1, int(width * n))
    left, right = y[:, :k], y[:, n - k:]
    with np.errstate(invalid="ignore"):
        counts = [np.count_nonzero(left > 1.0 - height), np.count_nonzero(right > 1.0 - height),
                  np.count_nonzero(right < height), np.count_nonzero(left < height)]
    return _CORNERS[int(np.argmin(counts))]


def plot_name(plot: Plot, members, units) -> str:
    found = list(dict.fromkeys(units.get(m) or plot.unit for m in members))
    unit = ", ".join(u for u in found if u) or plot.unit
    return f"{plot.title} [{unit}]" if unit else plot.title


def unit_of_name(name: str) -> str:
    """The unit in a legend name's last brackets (``"θ [rad]"`` -> ``"rad"``), else ""."""
    if name.endswith("]") and "[" in name:
        return name[name.rfind("[") + 1:-1]
    return ""
