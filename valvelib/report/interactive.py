"""Interactive design: sliders that re-simulate the position and flow loops at once.

Notebooks 04 and 05 call :func:`position_explorer` and :func:`flow_explorer` when they run
interactively (``not valvelib.report.outputs.is_report_run()``).

:class:`PositionExplorer` (the disk-angle loop) rebuilds on each slider change a
:class:`~valvelib.controllers.sliding_mode.SlidingModeController` (λ, η, φ, observer
gain, LuGre compensation on or off) on the commissioned model of the valve, and the
plant's TRUE friction from the friction sliders (the LuGre levels of Eqs. 5-7 of the
valve shaft's :class:`~valvelib.models.friction.ValveShaftFriction`, its seat, direction
asymmetry and bearing load kept; the controller keeps its commissioned friction unless
"controller knows the friction" is ticked). It then

1. re-simulates the loop (:func:`valvelib.sim.position.simulate`);
2. analyses it in the regime picked (presliding at rest, or sliding) with
   :func:`valvelib.analysis.position_loop.analyse_position_loop`: the Bode plot with gain
   and phase margins and the crossover (``ct.stability_margins``), the critical boundary
   layer φ* (marked on the φ slider's scale) and the describing-function prediction of
   chattering (``ct.describing_function_response``), and a plain sentence when the loop
   is unstable or will chatter;
3. redraws the time response (:class:`valvelib.plots.explorers.PositionResponsePanel`,
   the error on a symlog axis) beside the frequency panel
   (:class:`valvelib.plots.position_loop.LoopPanel`), with the commissioned baseline or
   the previous setting in grey.

:class:`FlowExplorer` (the sensorless flow loop) has the flow loop's own controls: the
set point and its steps, the pump speed, the flow controller's parameters, the Cv model's
error (:class:`~valvelib.models.cv_error.DistortedCv` of the fitted Eq. 2), the meters'
accuracy classes, and the position loop's gains and friction. A change commissions the
loop again as :func:`valvelib.sim.commissioning.setup_flow_loop` does (the disk positioned for the
survey only when the position loop or its friction changed) and runs it
(:func:`valvelib.sim.flow.simulate_flow`) over whole steps of the set point; the figure
(:class:`valvelib.plots.explorers.FlowResponsePanel`) shows the true, predicted and
metered flow and the prediction error in % of reading.

Figures are drawn at 100 dpi and shown at that size; a change redraws only the data over
a cached background (blitting) and sends PNGs to ``ipywidgets.Image``. The explorers are
plain objects with an :meth:`~PositionExplorer.update` method, testable without a browser;
ipywidgets is imported only when a widget is built. :meth:`~PositionExplorer.code`
prints the current settings as Python ("copy as code"); :meth:`~PositionExplorer.reset`
returns to the starting settings.
"""

from __future__ import annotations

import dataclasses
import html
import math
import struct
import time
import zlib
from dataclasses import replace
from functools import lru_cache
from typing import NamedTuple

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg

from ..analysis.position_loop import LOOP_REGIMES, analyse_position_loop
from ..controllers.references import StepThenSineReference
from ..controllers.sliding_mode import SlidingModeController
from ..models.actuator import ValveActuator
from ..models.cv_error import DistortedCv
from ..models.friction import FrictionModel, LuGre
from ..plots.explorers import FlowResponsePanel, PositionResponsePanel
from ..plots.position_loop import LoopPanel

__all__ = [
    "Slider",
    "SMC_SLIDERS",
    "FRICTION_SLIDERS",
    "ANALYSIS_SLIDERS",
    "SETPOINT_SLIDERS",
    "FLOW_CONTROLLER_SLIDERS",
    "CV_ERROR_SLIDERS",
    "METER_SLIDERS",
    "OVERLAYS",
    "PositionExplorer",
    "FlowExplorer",
    "position_explorer",
    "flow_explorer",
]


class Slider(NamedTuple):
    """One slider: label, range, step, unit, meaning (the tooltip) and scale.

    ``log`` sliders (φ, σ0 and other parameters spanning decades) move the base-10
    exponent of the value; ``step`` is then the exponent's step.
    """

    label: str
    lo: float
    hi: float
    step: float
    unit: str
    meaning: str
    log: bool = False

    @property
    def tooltip(self) -> str:
        """What the tooltip says: the meaning and the unit."""
        return f"{self.meaning} [{self.unit}]"


#: SMC sliders: name -> :class:`Slider`.
SMC_SLIDERS = {
    "lam": Slider("λ", 5.0, 100.0, 1.0, "1/s", "slope of the sliding surface s = ė + λ·e: the "
                  "bandwidth of the loop inside the boundary layer"),
    "eta": Slider("η", 5.0, 120.0, 1.0, "N·m", "switching gain: the torque that drives s into "
                  "the boundary layer against the friction's mismatch"),
    "phi": Slider("φ", 0.05, 20.0, 0.01, "rad/s", "boundary layer of the switching term "
                  "η·sat(s/φ); below φ* it chatters", log=True),
    "observer_gain": Slider("k obs", 0.0, 50.0, 0.5, "1/s", "correction gain k of the LuGre "
                            "observer (ż̂ = ω̂ − |ω̂|/g·ẑ − k·e)"),
}
#: Friction sliders (the LuGre levels of the plant's TRUE friction): name -> :class:`Slider`.
FRICTION_SLIDERS = {
    "fc": Slider("Fc", 0.0, 60.0, 1.0, "N·m", "Coulomb friction level of the plant (Eq. 7)"),
    "fs": Slider("Fs", 0.0, 80.0, 1.0, "N·m", "static (break-away) friction of the plant, "
                 "never below Fc (Eq. 7)"),
    "sigma0": Slider("σ0", 3e3, 3e5, 0.01, "N·m/rad", "bristle stiffness of the plant: the "
                     "presliding spring (Eq. 6)", log=True),
    "sigma1": Slider("σ1", 0.0, 200.0, 5.0, "N·m·s/rad", "bristle damping of the plant (Eq. 5)"),
    "sigma2": Slider("σ2", 0.0, 20.0, 0.5, "N·m·s/rad", "viscous friction of the plant (Eq. 5)"),
    "vs": Slider("vs", 0.002, 0.1, 0.002, "rad/s", "Stribeck velocity of the plant (Eq. 7)"),
}
#: Sliders of the frequency panel: name -> :class:`Slider`.
ANALYSIS_SLIDERS = {
    "v0": Slider("v0", 0.005, 1.0, 0.01, "rad/s", "sliding velocity of the plant's sliding "
                 "model (the regime 'sliding' of a controller without compensation)", log=True),
}
#: Set point and pump of the flow explorer: name -> :class:`Slider`.
SETPOINT_SLIDERS = {
    "start": Slider("set point", 5.0, 100.0, 1.0, "% of range", "first flow set point, in % of "
                    "the loop's range (valve fully open at rated pump speed)"),
    "step": Slider("step", -50.0, 50.0, 1.0, "% of range", "size of each set-point step"),
    "steps": Slider("steps", 1.0, 4.0, 1.0, "1", "number of set-point steps"),
    "hold": Slider("hold", 2.0, 8.0, 0.5, "s", "time each set point is held (the window shows "
                   "whole holds)"),
    "speed": Slider("pump speed", 0.6, 1.2, 0.01, "1", "relative pump speed (1 = rated)"),
}
#: The flow controller's parameters: name -> :class:`Slider`.
FLOW_CONTROLLER_SLIDERS = {
    "closed_loop_time": Slider("T_c", 0.05, 1.0, 0.01, "s", "time constant with which the "
                               "column's law moves the flow to its set point", log=True),
    "dp_filter_time": Slider("T Δp", 0.005, 0.5, 0.01, "s", "time constant of the Δp filter",
                             log=True),
    "head_filter_time": Slider("T head", 0.05, 3.0, 0.01, "s", "time constant of the on-line "
                               "estimate of the loop's head A", log=True),
    "max_opening_rate": Slider("rate", 5.0, 400.0, 1.0, "%/s", "largest change of the opening "
                               "reference"),
    "max_cv_rate": Slider("Cv rate", 0.2, 10.0, 0.01, "1/s", "largest relative change of the "
                          "commanded Cv (water hammer)", log=True),
}
#: The Cv model's error (of the fitted Eq. 2 the controller uses): name -> :class:`Slider`.
CV_ERROR_SLIDERS = {
    "cv_scale_error": Slider("Ĉv scale", -10.0, 10.0, 0.5, "%", "scale error of the "
                             "controller's Cv model: every Ĉv times (1 + s)"),
    "cv_shape_error": Slider("Ĉv shape", -0.3, 0.3, 0.01, "1", "shape error k of the "
                             "controller's Cv model: the curve reached at 100·(x/100)^(1+k)"),
}
#: Accuracy classes of the loop's meters: name -> :class:`Slider`.
METER_SLIDERS = {
    "pressure_accuracy": Slider("p meters", 0.0, 1.0, 0.05, "% of span", "accuracy class of "
                                "the two pressure meters (calibration error drawn within it)"),
    "flow_accuracy": Slider("flow meter", 0.0, 2.0, 0.05, "% of reading", "accuracy class of "
                            "the verification flow meter"),
}
#: What the grey overlay shows.
OVERLAYS = ("commissioned baseline", "previous setting", "none")


def _friction_from(values, base: FrictionModel) -> FrictionModel:
    """``base`` (the plant's friction, any model with the LuGre fields) with the sliders'
    LuGre levels; the rest of it (a valve shaft's seat, asymmetry, bearing load) kept."""
    return replace(base, **{k: float(values.get(k, getattr(base, k))) for k in FRICTION_SLIDERS})


def _lugre_from(values) -> LuGre:
    """The sliders' LuGre (what a controller that "knows the friction" is given)."""
    return LuGre(**{k: float(values[k]) for k in FRICTION_SLIDERS})


def _with_fs_at_least_fc(values) -> dict:
    """Fs >= Fc: a static friction below the Coulomb level is not LuGre; the one moved last
    wins (an Fc raised above Fs lifts Fs)."""
    out = dict(values)
    if "fc" in out and "fs" in out and out["fs"] < out["fc"]:
        out["fs"] = out["fc"]
    return out


class _BlitCanvas:
    """Agg canvas of a :class:`~valvelib.plots.explorers.BlitPanel` that redraws only its
    data artists over a cached background.

    A full draw (axes, ticks, labels, legends) costs ~100 ms in matplotlib; redrawing the
    data artists over the saved background and encoding the PNG costs a few ms. The
    background is drawn again when the panel's limits changed.
    """

    def __init__(self, panel):
        self.panel = panel
        self.canvas = FigureCanvasAgg(panel.fig)
        self.background = None
        self.full_draws = 0

    def render(self, stale: bool) -> bytes:
        """The figure as PNG bytes (blitted unless ``stale`` or never drawn)."""
        fig, artists = self.panel.fig, self.panel.artists
        if stale or self.background is None:
            for a in artists:
                a.set_visible(False)
            self.canvas.draw()
            self.background = self.canvas.copy_from_bbox(fig.bbox)
            for a in artists:
                a.set_visible(True)
            self.full_draws += 1
        else:
            self.canvas.restore_region(self.background)
        for a in artists:
            (a.axes or fig).draw_artist(a)
        return _png_rgba(np.asarray(self.canvas.buffer_rgba()))


def _png_chunk(kind: bytes, data: bytes) -> bytes:
    return (struct.pack(">I", len(data)) + kind + data
            + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))


def _png_rgba(rgba: np.ndarray) -> bytes:
    """PNG bytes of an (h, w, 4) uint8 image: no row filter, zlib level 1.

    A figure of flat colours compresses as well without PNG's row filters (the file is
    within 10 % of Pillow's at level 1), and skipping Pillow's per-row filter choice halves
    the encoding time (measured 6 against 12 ms for a 640 × 560 figure).
    """
    h, w, _ = rgba.shape
    raw = np.zeros((h, 4 * w + 1), dtype=np.uint8)   # filter byte 0 (none) on every row
    raw[:, 1:] = rgba.reshape(h, 4 * w)
    header = struct.pack(">IIBBBBB", w, h, 8, 6, 0, 0, 0)   # 8-bit RGBA
    return (b"\x89PNG\r\n\x1a\n" + _png_chunk(b"IHDR", header)
            + _png_chunk(b"IDAT", zlib.compress(raw.tobytes(), 1)) + _png_chunk(b"IEND", b""))


class _Explorer:
    """Shared plumbing: values, options, timing, status, overlay, widgets, reset."""

    #: tab or column title -> slider names
    groups: dict
    #: option name -> (description, choices or None for a checkbox, tooltip)
    option_specs: dict = {}

    def __init__(self):
        self.values = {}
        self.options = {"overlay": OVERLAYS[0]}
        self.status = ""
        self.timings = {}
        self.pngs = []
        self.state = None
        self.baseline = None
        self.previous = None
        self.controls = {}
        self._syncing = False

    @property
    def sliders(self) -> dict:
        """Every slider: name -> :class:`Slider`."""
        return {k: v for names in self.groups.values() for k, v in names.items()}

    @property
    def png(self) -> bytes:
        """The time response as PNG bytes."""
        return self.pngs[0] if self.pngs else b""

    def _start(self):
        """Remember the starting settings and draw them (the commissioned baseline)."""
        self.initial = (dict(self.values), dict(self.options))
        if not self.update():
            raise ValueError(self.status)
        self.baseline = self.state

    def _consistent(self, values) -> dict:
        return _with_fs_at_least_fc(values)

    @property
    def result(self):
        """The last valid run (a :class:`~valvelib.core.results.RunResult`)."""
        return self.state["result"]

    def update(self, **values) -> bool:
        """Apply slider values, re-simulate, re-analyse and redraw; False on bad input.

        A bad value (for example φ = 0) never raises out of a widget callback: the
        figures keep the last valid run and ``status`` holds the error message.
        """
        unknown = sorted(set(values) - set(self.sliders))
        if unknown:
            self.status = (f"not simulated: no slider {', '.join(unknown)}; the sliders are "
                           f"{', '.join(self.sliders)}")
            return False
        new = dict(self.values)
        new.update({k: float(v) for k, v in values.items()})
        new = self._consistent(new)
        t0 = time.perf_counter()
        try:
            state = self._compute(new)
        except (ValueError, TypeError) as exc:
            self.status = f"not simulated: {exc}"
            return False
        t1 = time.perf_counter()
        if self.state is not None and (new != self.values or state.get("options")
                                       != self.state.get("options")):
            self.previous = self.state
        self.values, self.state = new, state
        self.pngs = self._render(state, self._overlay_state())
        t2 = time.perf_counter()
        self.timings.update(draw_ms=(t2 - t1) * 1e3, total_ms=(t2 - t0) * 1e3)
        self.status = self._status(state)
        return True

    def _overlay_state(self):
        mode = self.options["overlay"]
        if mode == "commissioned baseline":
            return self.baseline
        if mode == "previous setting":
            return self.previous
        return None

    def set_option(self, name, value) -> bool:
        """Set an option (a checkbox or a choice) and update; False (status says why) if
        ``value`` is not one of its choices."""
        if name not in self.option_specs:
            raise ValueError(f"option must be one of {sorted(self.option_specs)} (got {name!r})")
        choices = self.option_specs[name][1]
        if choices is not None and value not in choices:
            self.status = f"not simulated: {name} must be one of {choices} (got {value!r})"
            return False
        old = dict(self.options)
        self.options[name] = bool(value) if choices is None else value
        if not self.update():
            self.options = old
            return False
        return True

    def reset(self) -> bool:
        """Back to the starting settings (the commissioned baseline)."""
        values, options = self.initial
        self.options = dict(options)
        self.values = dict(values)
        ok = self.update()
        self._refresh_widgets()
        return ok

    # ------------------------------------------------------------------ widgets
    @property
    def _label_px(self) -> int:
        """Width of the slider descriptions [px]: the longest one's, 120-170 px."""
        longest = max(len(f"{s.label} [{s.unit}]") for s in self.sliders.values())
        return int(min(170, max(120, 7 * longest + 8)))

    def _slider_widget(self, w, name, s: Slider):
        px = self._label_px
        common = {"description": f"{s.label} [{s.unit}]", "continuous_update": True,
                  "readout_format": ".3g", "style": {"description_width": f"{px}px"},
                  "layout": w.Layout(width=f"{px + 250}px"), "tooltip": s.tooltip}
        value = self.values[name]
        if s.log:
            return w.FloatLogSlider(value=value, base=10.0, min=math.log10(s.lo),
                                    max=math.log10(s.hi), step=s.step, **common)
        if s.step == 1.0 and s.unit == "1" and float(s.lo).is_integer():
            return w.IntSlider(value=int(value), min=int(s.lo), max=int(s.hi), step=1,
                               **{k: v for k, v in common.items() if k != "readout_format"})
        return w.FloatSlider(value=value, min=s.lo, max=s.hi, step=s.step, **common)

    def _option_widget(self, w, name):
        desc, choices, tip = self.option_specs[name]
        px = self._label_px
        if choices is None:
            return w.Checkbox(value=bool(self.options[name]), description=desc, tooltip=tip,
                              indent=False, layout=w.Layout(width=f"{px + 250}px"))
        return w.Dropdown(options=list(choices), value=self.options[name], description=desc,
                          tooltip=tip, style={"description_width": f"{px}px"},
                          layout=w.Layout(width=f"{px + 250}px"))

    def widget(self, display: bool = True):
        """The ipywidgets panel (sliders, options, figures, status); displayed if ``display``."""
        import ipywidgets as w

        self.controls = {name: self._slider_widget(w, name, s)
                         for name, s in self.sliders.items()}
        self.option_controls = {name: self._option_widget(w, name) for name in self.option_specs}
        self.images = [w.Image(value=png, format="png",
                               layout=w.Layout(width=f"{c.panel.fig.bbox.width:.0f}px",
                                               height="auto"))
                       for png, c in zip(self.pngs, self._canvases, strict=True)]
        self.status_label = w.HTML(value=self._status_html(),
                                   layout=w.Layout(width="100%"))
        self.reset_button = w.Button(description="reset", icon="undo",
                                     tooltip="back to the commissioned baseline")
        self.code_button = w.Button(description="copy as code", icon="code",
                                    tooltip="print the current settings as Python")
        self.code_output = w.HTML(value="", layout=w.Layout(width="100%"))
        self.reset_button.on_click(lambda _b: self.reset())
        self.code_button.on_click(lambda _b: self._show_code())
        for name, c in self.controls.items():
            c.observe(lambda change, n=name: self._on_slider(n, change["new"]), names="value")
        for name, c in self.option_controls.items():
            c.observe(lambda change, n=name: self._on_option(n, change["new"]), names="value")
        extra = self._extra_widgets(w)
        columns = []
        for title, names in self.groups.items():
            items = [w.HTML(f"<b>{html.escape(title)}</b>")]
            for n in names:
                items.append(self.controls[n])
                items += extra.get(n, [])
            items += [self.option_controls[o] for o in self._options_in(title)]
            columns.append(w.VBox(items))
        wrap = w.Layout(display="flex", flex_flow="row wrap", align_items="flex-start")
        panel = w.VBox([w.Box(columns, layout=wrap),
                        w.HBox([self.reset_button, self.code_button]),
                        w.Box(self.images, layout=wrap), *self._below_figures(w),
                        self.status_label, self.code_output])
        self._refresh_widgets()
        if display:
            from IPython.display import display as show

            show(panel)
        return panel

    def _options_in(self, title):
        return [o for o, (_d, _c, _t) in self.option_specs.items()
                if self.option_group.get(o) == title]

    option_group: dict = {}

    def _extra_widgets(self, w) -> dict:
        return {}

    def _below_figures(self, w) -> list:
        return []

    def _on_slider(self, name, value):
        if self._syncing or self._same_setting(name, value):
            return
        self.update(**{name: value})
        self._refresh_widgets()

    def _same_setting(self, name, value) -> bool:
        """True if ``value`` is the value held, rounded to the slider's step.

        A slider shows and reports its value on its own grid (a log slider's 3.0 rad/s
        becomes 10^0.48 = 3.02): that echo is not a change of setting, and the explorer
        keeps the exact value; a move of the slider is at least one step.
        """
        s, cur, value = self.sliders[name], float(self.values[name]), float(value)
        if s.log:
            return cur > 0 and value > 0 and abs(math.log10(value / cur)) < 0.5 * s.step
        return abs(value - cur) < 0.5 * s.step

    def _on_option(self, name, value):
        if self._syncing:
            return
        self.set_option(name, value)
        self._refresh_widgets()

    def _status_html(self) -> str:
        return (f"<div style='white-space: normal; font-size: 12px'>"
                f"{html.escape(self.status)}</div>")

    def _show_code(self):
        self.code_output.value = ("<pre style='user-select: all; white-space: pre-wrap; "
                                  "font-size: 12px'>" + html.escape(self.code()) + "</pre>")

    def _refresh_widgets(self):
        if not self.controls:
            return
        self._syncing = True
        try:
            for name, c in self.controls.items():
                if name == "fs":
                    c.min = min(c.min, self.values["fc"])
                    c.value = self.values[name]
                    c.min = self.values["fc"]   # Fs >= Fc on the slider itself
                else:
                    c.value = self.values[name]
            for name, c in self.option_controls.items():
                c.value = self.options[name]
        finally:
            self._syncing = False
        for img, png in zip(self.images, self.pngs, strict=True):
            img.value = png
        self.status_label.value = self._status_html()
        self._refresh_extra()

    def _refresh_extra(self):
        pass


class PositionExplorer(_Explorer):
    """The disk-angle loop under the SMC with LuGre compensation, re-simulated and
    re-analysed per change.

    Parameters
    ----------
    actuator : ValveActuator, optional
        The plant (default the DN100 valve with its true friction); the friction sliders
        start at its friction's LuGre levels.
    model : ValveActuator, optional
        The controller's nominal model (default the commissioned model of the valve,
        :func:`valvelib.sim.commissioning.commissioned_actuator`).
    reference : Reference, optional
        Disk-angle reference [rad] (default a 0.2 -> 0.8 rad step at 0.1 s, then a
        0.5 Hz, 0.1 rad sine from 1 s).
    duration : float
        Simulated time per change [s].
    dp : float
        Pressure drop across the valve (hydrodynamic torque) [Pa].
    lam, eta, phi, observer_gain : float
        Initial SMC gains [1/s, N·m, rad/s, 1/s].
    regime : {"presliding", "sliding"}
        Initial regime of the frequency panel.

    Examples
    --------
    >>> ex = PositionExplorer(duration=0.5)
    >>> ex.update(phi=0.25)
    True
    >>> ex.values["phi"], ex.analysis.phi_star < 0.25
    (0.25, True)
    """

    groups = {"sliding-mode controller": SMC_SLIDERS, "plant friction": FRICTION_SLIDERS,
              "frequency panel": ANALYSIS_SLIDERS}
    option_specs = {
        "compensation": ("LuGre compensation", None, "the controller's friction compensation "
                         "(observer and reference bristles)"),
        "know_friction": ("controller knows the friction", None, "give the controller the "
                          "sliders' LuGre instead of the commissioned one"),
        "regime": ("regime", LOOP_REGIMES, "presliding: at rest, in the bristles' spring; "
                   "sliding: moving (the compensated loop is the rigid body's)"),
        "overlay": ("overlay", OVERLAYS, "what the grey lines show"),
    }
    option_group = {"compensation": "sliding-mode controller",
                    "know_friction": "sliding-mode controller", "regime": "frequency panel",
                    "overlay": "frequency panel"}

    #: Transient left out of the time response's metrics [s].
    skip = 0.2

    def __init__(self, actuator=None, reference=None, duration=2.0, dp=50e3, lam=30.0, eta=60.0,
                 phi=3.0, observer_gain=30.0, model=None, regime="presliding"):
        super().__init__()
        from ..sim.commissioning import as_plant, commissioned_actuator

        self.actuator = as_plant(None).installed_actuator() if actuator is None else actuator
        self._default_model = model is None
        self.model = commissioned_actuator(0) if model is None else model
        self.reference = StepThenSineReference(final=0.8, amplitude=0.1, frequency=0.5,
                                               initial=0.2, t_step=0.1, t_sine=1.0) \
            if reference is None else reference
        self.duration = float(duration)
        self.dp = dp
        fr = self.actuator.friction
        self.values = {"lam": lam, "eta": eta, "phi": phi, "observer_gain": observer_gain,
                       **{k: float(getattr(fr, k)) for k in FRICTION_SLIDERS}, "v0": 0.05}
        self.options.update(compensation=True, know_friction=False, regime=regime)
        t = np.linspace(0.0, self.duration, 201)
        # the angle the reference holds most of the run: the linear models' operating point
        self.theta_op = float(np.median(self.reference(t)))
        time_panel = PositionResponsePanel(skip=self.skip)
        s = SMC_SLIDERS["phi"]
        self.loop_panel = LoopPanel(phi_range=(s.lo, s.hi), text=False)
        self._canvases = [_BlitCanvas(time_panel), _BlitCanvas(self.loop_panel)]
        self.time_panel = time_panel
        self._start()

    @property
    def analysis(self):
        """Its frequency-domain analysis (a
        :class:`~valvelib.analysis.position_loop.PositionLoopAnalysis`)."""
        return self.state["analysis"]

    @property
    def loop_png(self) -> bytes:
        """The frequency panel as PNG bytes."""
        return self.pngs[1] if len(self.pngs) > 1 else b""

    def plant(self, values=None) -> ValveActuator:
        """The plant the sliders set: the actuator with the sliders' friction levels."""
        v = self.values if values is None else values
        return replace(self.actuator, friction=_friction_from(v, self.actuator.friction))

    def controller(self, values=None) -> SlidingModeController:
        """The controller the sliders and options set."""
        v = self.values if values is None else values
        model = replace(self.model, friction=_lugre_from(v)) if self.options["know_friction"] \
            else self.model
        return SlidingModeController(lam=v["lam"], eta=v["eta"], phi=v["phi"],
                                     observer_gain=v["observer_gain"],
                                     friction_compensation=bool(self.options["compensation"]),
                                     model=model)

    def _compute(self, v):
        from ..sim.position import simulate

        plant, smc = self.plant(v), self.controller(v)
        t0 = time.perf_counter()
        res = simulate(plant, smc, self.reference, self.duration, dp=self.dp)
        t1 = time.perf_counter()
        an = analyse_position_loop(plant, smc, regime=self.options["regime"], v0=v["v0"],
                                   theta0=self.theta_op, dp=self.dp)
        t2 = time.perf_counter()
        self.timings.update(sim_ms=(t1 - t0) * 1e3, analysis_ms=(t2 - t1) * 1e3)
        return {"result": res, "analysis": an, "options": dict(self.options)}

    def _render(self, state, overlay):
        label = self.options["overlay"]
        stale_t = self.time_panel.show(state["result"], overlay and overlay["result"], label)
        over = overlay["analysis"] if overlay is not None else None
        if over is not None and over.regime != state["analysis"].regime:
            over = None   # another regime's Bode plot would mislead
        stale_f = self.loop_panel.show(state["analysis"], over)
        return [self._canvases[0].render(stale_t), self._canvases[1].render(stale_f)]

    def _status(self, state):
        m = state["result"].metrics(skip=self.skip)
        tm = self.timings
        return (f"simulated {self.duration:g} s in {tm['sim_ms']:.1f} ms, analysed in "
                f"{tm['analysis_ms']:.1f} ms, drawn in {tm['draw_ms']:.1f} ms "
                f"({tm['total_ms']:.0f} ms in all); after {self.skip:g} s: tracking RMS "
                f"{m['tracking_rms'] * 1e3:.2f} mrad, steady-state error "
                f"{m['steady_state_error'] * 1e3:.3f} mrad, chattering {m['chattering']:.2f} N·m")

    def code(self) -> str:
        """The current controller as Python ("copy as code"): ``SlidingModeController(...)``
        on the model the explorer uses."""
        v = self.values
        lines = ["import valvelib as vl", ""]
        if self._default_model:
            lines.append("model = vl.commissioned_actuator(0)   # the commissioned model: "
                         "identified J, B and LuGre")
        else:
            lines.append("model = ...   # the nominal ValveActuator given to the explorer")
        if self.options["know_friction"]:
            fr = ", ".join(f"{k}={float(v[k])!r}" for k in FRICTION_SLIDERS)
            lines += ["import dataclasses", f"model = dataclasses.replace(model, "
                      f"friction=vl.LuGre({fr}))"]
        args = ", ".join(f"{k}={float(v[k])!r}" for k in SMC_SLIDERS)
        comp = "" if self.options["compensation"] else ", friction_compensation=False"
        lines.append(f"controller = vl.SlidingModeController({args}{comp}, model=model)")
        return "\n".join(lines)

    def phi_scale_html(self) -> str:
        """φ* on the φ slider's scale: a bar under the slider, red where it chatters."""
        s = SMC_SLIDERS["phi"]
        a = self.analysis
        span = math.log10(s.hi) - math.log10(s.lo)
        pct = min(max((math.log10(max(a.phi_star, 1e-12)) - math.log10(s.lo)) / span, 0.0),
                  1.0) * 100.0
        return (f"<div style='margin-left:{self._label_px + 8}px'><div style='width:176px'>"
                f"<div style='position:relative; height:7px; background:#bfe3bf'>"
                f"<div style='position:absolute; left:0; width:{pct:.1f}%; height:7px; "
                f"background:#f0a0a0'></div></div></div>"
                f"<div style='font-size:11px; line-height:1.3'>φ* = {a.phi_star:.3g} rad/s "
                f"(red: below it the loop chatters)</div></div>")

    def _extra_widgets(self, w):
        self.phi_star_bar = w.HTML(value=self.phi_scale_html())
        return {"phi": [self.phi_star_bar]}

    def panel_numbers(self) -> str:
        """The frequency panel's numbers in one line (shown under the figures)."""
        a = self.analysis
        c = a.chattering
        gm = "GM ∞" if not math.isfinite(a.gain_margin_db) else \
            f"GM {a.gain_margin_db:.2f} dB at {a.phase_crossover:.1f} rad/s"
        pm = "PM ∞" if not math.isfinite(a.phase_margin) else \
            f"PM {a.phase_margin:.1f}° at the crossover {a.gain_crossover:.3g} rad/s"
        cycle = (f"limit cycle {c.frequency:.0f} rad/s, A = {c.amplitude:.3g} rad/s of s, "
                 f"{c.amplitude_theta * 1e3:.3g} mrad of θ" if c.chatters
                 else "no limit cycle predicted")
        return (f"{a.regime_text}: {gm}, {pm}, closed loop "
                f"{'stable' if a.closed_loop_stable else 'unstable'}; φ* = {a.phi_star:.3g} "
                f"rad/s, φ = {a.phi:.3g} rad/s; {cycle}")

    def _below_figures(self, w):
        self.numbers_label = w.HTML(value="", layout=w.Layout(width="100%"))
        self.verdict_label = w.HTML(value="", layout=w.Layout(width="100%"))
        return [self.numbers_label, self.verdict_label]

    def _refresh_extra(self):
        a = self.analysis
        colour = ("#b00000" if a.chatters or not a.closed_loop_stable
                  else "#b06000" if a.thin_margins else "#006000")
        self.verdict_label.value = (f"<div style='white-space: normal; font-size: 13px; "
                                    f"color: {colour}'><b>{html.escape(a.verdict)}</b></div>")
        self.numbers_label.value = (f"<div style='white-space: normal; font-size: 12px'>"
                                    f"{html.escape(self.panel_numbers())}</div>")
        self.phi_star_bar.value = self.phi_scale_html()
        self.controls["phi"].tooltip = (f"{SMC_SLIDERS['phi'].tooltip}; φ* = "
                                        f"{a.phi_star:.3g} rad/s now")


@lru_cache(maxsize=16)
def _survey_positions(rig, plant, position_controller, seed):
    """The disk's positions at the commissioning survey (cached: the slowest step)."""
    from ..sim.commissioning import SURVEY_OPENINGS, position_disk

    return position_disk(rig, SURVEY_OPENINGS, actuator=plant,
                         position_controller=position_controller, seed=seed)


class FlowExplorer(_Explorer):
    """The sensorless flow loop with its own controls, commissioned and run per change.

    The loop is the seed's: the valve commissioned with ``seed`` (its fitted Eq. 2 and
    identified actuator, :func:`valvelib.sim.commissioning.commission_valve`), the default
    pipe loop, the position loop's SMC on the commissioned model. A change re-commissions
    the flow controller as :func:`valvelib.sim.commissioning.setup_flow_loop` does, with the
    sliders' Cv model error, meter accuracy classes and controller parameters, and runs
    the set-point staircase (``steps`` steps of ``step`` % from ``start`` %, each held
    ``hold`` seconds; the window ends with the last hold, so every step is whole).

    Parameters
    ----------
    seed : int
        Seed of the commissioning, the instruments and the noise, >= 0.
    cv_test : {"improved", "paper"}
        The Cv test whose Eq. 2 fit the controller uses.
    start, step : float
        First set point and step size [% of range].
    steps : int
        Number of steps, 1-4.
    hold : float
        Time each set point is held [s].

    Examples
    --------
    >>> ex = FlowExplorer(hold=1.0, steps=1)
    >>> ex.update(closed_loop_time=0.3, cv_scale_error=5.0)
    True
    >>> float(ex.result.time[-1])
    2.0
    """

    groups = {"set point and pump": SETPOINT_SLIDERS,
              "flow controller": FLOW_CONTROLLER_SLIDERS,
              "Cv model and meters": {**CV_ERROR_SLIDERS, **METER_SLIDERS},
              "position loop": SMC_SLIDERS, "plant friction": FRICTION_SLIDERS}
    option_specs = {"overlay": ("overlay", OVERLAYS, "what the grey lines show")}
    option_group = {"overlay": "set point and pump"}

    def __init__(self, seed=0, cv_test="improved", start=30.0, step=20.0, steps=2, hold=4.0):
        super().__init__()
        from ..controllers.sensorless import SensorlessFlowController
        from ..rigs.pipe_loop import PipeLoop
        from ..sim.commissioning import commission_valve

        self.seed = int(seed)
        self.cv_test = cv_test
        self.valve = commission_valve(self.seed, cv_test)
        self.rig = PipeLoop()
        self.full_scale = self.rig.full_scale_flow()
        defaults = {f.name: f.default for f in dataclasses.fields(SensorlessFlowController)}
        fr = ValveActuator().friction                 # the plant's true friction
        pos = SlidingModeController(model=self.valve.actuator)
        self.values = {"start": start, "step": step, "steps": steps, "hold": hold, "speed": 1.0,
                       **{k: float(defaults[k]) for k in FLOW_CONTROLLER_SLIDERS},
                       "cv_scale_error": 0.0, "cv_shape_error": 0.0,
                       "pressure_accuracy": self.rig.pressure.accuracy * 100.0,
                       "flow_accuracy": self.rig.flow.accuracy * 100.0,
                       **{k: float(getattr(pos, k)) for k in SMC_SLIDERS},
                       **{k: float(getattr(fr, k)) for k in FRICTION_SLIDERS}}
        self.values = {k: float(v) for k, v in self.values.items()}
        self._plant_friction = fr
        self.panel = FlowResponsePanel()
        self._canvases = [_BlitCanvas(self.panel)]
        self._start()

    @property
    def duration(self) -> float:
        """Simulated time: every hold of the staircase [s]."""
        return (int(round(self.values["steps"])) + 1) * self.values["hold"]

    def setpoint(self, values=None):
        """The set-point staircase (times [s], flows [m³/s]) of the sliders."""
        from ..sim.scenarios import staircase

        v = self.values if values is None else values
        n = int(round(v["steps"]))
        if not 1 <= n <= 4:
            raise ValueError(f"steps must be within 1-4 (got {v['steps']:g})")
        levels = [v["start"] + i * v["step"] for i in range(n + 1)]
        if min(levels) < 0.0:
            raise ValueError(f"the set point must stay >= 0 % of range (step {v['step']:g} % "
                             f"from {v['start']:g} % reaches {min(levels):g} %)")
        times, pct = staircase(tuple(levels), float(v["hold"]))
        return np.asarray(times), np.asarray(pct) / 100.0 * self.full_scale

    def _rig(self, v):
        return replace(self.rig,
                       pressure=replace(self.rig.pressure, accuracy=v["pressure_accuracy"] / 100),
                       flow=replace(self.rig.flow, accuracy=v["flow_accuracy"] / 100))

    def _cv_model(self, v):
        if v["cv_scale_error"] == 0.0 and v["cv_shape_error"] == 0.0:
            return self.valve.cv_model
        return DistortedCv(self.valve.cv_model, v["cv_scale_error"] / 100.0, v["cv_shape_error"])

    def _compute(self, v):
        from ..sim.commissioning import commission_flow_controller, seed_streams
        from ..sim.flow import simulate_flow

        t0 = time.perf_counter()
        if not v["hold"] > 0:
            raise ValueError(f"hold must be > 0 s (got {v['hold']:g})")
        setpoint = self.setpoint(v)
        pos = SlidingModeController(lam=v["lam"], eta=v["eta"], phi=v["phi"],
                                    observer_gain=v["observer_gain"], model=self.valve.actuator)
        plant = ValveActuator(friction=_friction_from(v, self._plant_friction))
        rig = self._rig(v)
        positions = _survey_positions(self.rig, plant, pos, self.seed)
        instruments = rig.calibrate_instruments(seed_streams(self.seed)[0])
        fc = commission_flow_controller(rig, self._cv_model(v), instruments, positions,
                                        self.seed, **{k: v[k] for k in FLOW_CONTROLLER_SLIDERS})
        t1 = time.perf_counter()
        duration = (int(round(v["steps"])) + 1) * v["hold"]
        res = simulate_flow(rig, fc, setpoint, duration, speed=v["speed"], seed=self.seed,
                            instruments=instruments, actuator=plant, position_controller=pos,
                            scenario="explorer")
        t2 = time.perf_counter()
        self.timings.update(commission_ms=(t1 - t0) * 1e3, sim_ms=(t2 - t1) * 1e3)
        return {"result": res, "controller": fc, "options": dict(self.options)}

    def _render(self, state, overlay):
        stale = self.panel.show(state["result"], overlay and overlay["result"],
                                self.options["overlay"])
        return [self._canvases[0].render(stale)]

    def _status(self, state):
        res = state["result"]
        es = res.error_statistics()
        cm = res.control_metrics()
        flags = res.fault_flags()
        tm = self.timings
        return (f"commissioned in {tm['commission_ms']:.1f} ms, simulated {res.time[-1]:g} s in "
                f"{tm['sim_ms']:.1f} ms, drawn in {tm['draw_ms']:.1f} ms "
                f"({tm['total_ms']:.0f} ms in all); prediction RMS "
                f"{es['rmse_pct_of_reading']:.2f} % of reading (max "
                f"{es['max_abs_error_pct_of_reading']:.2f} %, {es['n_valid']} valid 1 s "
                f"averages); flow tracking RMS {cm['rms_error_pct_fs']:.2f} % of range"
                + (f"; flags: {', '.join(flags)}" if flags else ""))

    def code(self) -> str:
        """The current loop as Python ("copy as code"): the position loop's
        ``SlidingModeController(...)``, the flow controller's commissioning and the run."""
        v = self.values
        smc = ", ".join(f"{k}={float(v[k])!r}" for k in SMC_SLIDERS)
        fr = ", ".join(f"{k}={float(v[k])!r}" for k in FRICTION_SLIDERS)
        fc = ", ".join(f"{k}={float(v[k])!r}" for k in FLOW_CONTROLLER_SLIDERS)
        times, flows = self.setpoint()
        lines = [
            "import dataclasses",
            "import valvelib as vl",
            "from valvelib.models.cv_error import DistortedCv",
            "",
            f"valve = vl.commission_valve({self.seed}, {self.cv_test!r})",
            f"position = vl.SlidingModeController({smc}, model=valve.actuator)",
            "plant = vl.ValveActuator(friction=dataclasses.replace("
            f"vl.ValveActuator().friction, {fr}))",
            "rig = vl.PipeLoop()",
            "rig = dataclasses.replace(rig, pressure=dataclasses.replace(rig.pressure, "
            f"accuracy={v['pressure_accuracy'] / 100!r}), flow=dataclasses.replace(rig.flow, "
            f"accuracy={v['flow_accuracy'] / 100!r}))",
            (f"cv_model = DistortedCv(valve.cv_model, {v['cv_scale_error'] / 100.0!r}, "
             f"{v['cv_shape_error']!r})"
             if v["cv_scale_error"] or v["cv_shape_error"] else "cv_model = valve.cv_model"),
            f"fc, meters = vl.setup_flow_loop(rig, cv_model, {self.seed}, actuator=plant, "
            f"position_controller=position, {fc})",
            f"setpoint = ({[float(x) for x in times]!r}, {[float(x) for x in flows]!r})  # [s], "
            "[m³/s]",
            f"result = vl.simulate_flow(rig, fc, setpoint, {self.duration!r}, "
            f"speed={v['speed']!r}, seed={self.seed}, instruments=meters, actuator=plant, "
            "position_controller=position)",
        ]
        return "\n".join(lines)


def position_explorer(display: bool = True, **kwargs):
    """Sliders for the SMC and the plant's friction, with the loop's frequency panel.

    Parameters
    ----------
    display : bool
        Show the panel (in a notebook) at once.
    **kwargs
        :class:`PositionExplorer` arguments (actuator, reference, duration [s], dp [Pa],
        initial gains, regime).

    Returns
    -------
    PositionExplorer
        The explorer (its ``widget`` panel is built and, if ``display``, shown).
    """
    ex = PositionExplorer(**kwargs)
    ex.widget(display=display)
    return ex


def flow_explorer(display: bool = True, **kwargs):
    """Sliders for the flow loop: set point, pump, flow controller, Cv model, meters.

    Parameters
    ----------
    display : bool
        Show the panel at once.
    **kwargs
        :class:`FlowExplorer` arguments (seed, cv_test, start, step, steps, hold).

    Returns
    -------
    FlowExplorer
    """
    ex = FlowExplorer(**kwargs)
    ex.widget(display=display)
    return ex
