"""``make report``: execute every notebook into HTML, then write reports/index.html.

Run as ``valvelib report --notebooks notebooks --out reports --kernel valvelib``
(:mod:`valvelib.cli`).

* Each ``notebooks/NN-*.ipynb`` is executed in order with nbclient, on the named
  Jupyter kernel, which must run this very interpreter (the project's ``.venv``):
  the runner checks the kernel spec before it starts, so a notebook never runs
  under another Python.
* The kernel sees ``VALVELIB_REPORT=1``, ``VALVELIB_REPORT_DIR=<out>`` and
  ``VALVELIB_NOTEBOOK=<stem>``; notebooks write figures to ``<out>/figures`` (listed
  with their notebook and caption in ``figures/manifest.json``), recordings to
  ``<out>/runs`` and their numbers to ``<out>/summary.json`` through
  :mod:`valvelib.report.outputs`.
* Pages work offline: they are exported with a template based on nbconvert's "lab"
  one without require.js, mermaid or any remote font, and MathJax 2.7 (from the
  ``jupyter-server-mathjax`` package) is copied to ``<out>/_static/mathjax``. Each page's
  title is its notebook's first ``# `` heading and it links back to ``index.html``.
* A failing notebook stops the report with exit status 1 and one line naming the
  notebook and the cell as Jupyter shows it (``In [7]`` and its first line); the
  notebook's page is still written, with the error in place and a banner that links it.
* ``<out>/index.html`` links every notebook page; lists, for every number the paper
  states, the paper's value beside the reproduced one and their difference
  (:data:`CLAIMS`), with each row's stated tolerance (:class:`Goal`) marked met or
  missed, counted in the page's header and written to summary.json under ``goals``;
  lists the recorded runs with the command that opens each; and shows
  the figures grouped by notebook, each with its caption.

Wall times are printed, never written into summary.json, so two runs give the
same summary.
"""

from __future__ import annotations

import html
import importlib.util
import json
import os
import re
import shutil
import struct
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .outputs import MANIFEST, read_manifest

__all__ = ["Goal", "Claim", "CLAIMS", "NotebookFailed", "check_kernel", "execute_notebook",
           "figures_missing_from_page", "notebook_title", "mathjax_source", "install_mathjax",
           "goal_summary", "write_index", "build_report", "MATHJAX_URL"]

#: Where pages load MathJax from, relative to the reports folder.
MATHJAX_URL = "_static/mathjax/MathJax.js?config=TeX-AMS-MML_HTMLorMML-full,Safe"

_MATHJAX_DIR = Path("_static") / "mathjax"


class _Num(float):
    """A float whose format spec ``[+].NS`` gives N significant digits without exponent.

    >>> f"{_Num(0.0376):.2S} {_Num(40.3):.2S} {_Num(2.85):+.3S} {_Num(0.5):.1%}"
    '0.038 40 +2.85 50.0%'
    """

    def __format__(self, spec: str) -> str:
        if spec.endswith("S"):
            sign = spec.startswith("+")
            digits = int(spec.lstrip("+")[1:-1] or 3)
            text = np.format_float_positional(float(self), precision=digits, unique=False,
                                              fractional=False, trim="-")
            return f"+{text}" if sign and float(self) >= 0 else text
        return float.__format__(self, spec)


#: The comparisons a :class:`Goal` can state against a threshold, with their signs as shown.
_GOAL_OPS = {"<=": "≤", "<": "<", ">=": "≥", ">": ">", "==": "="}

#: The statistics over seeds a :class:`Goal` can be on (keys of a summary's statistic).
_GOAL_STATS = ("p5", "p50", "p95", "p99", "min", "max")


def _finite(name: str, value, positive: bool = False) -> float:
    """``value`` as a float, or a TypeError / ValueError naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"Goal: {name} must be a real number, got {value!r}")
    if not np.isfinite(value) or (positive and value <= 0):
        kind = "a finite number > 0" if positive else "a finite number"
        raise ValueError(f"Goal: {name} must be {kind}, got {value!r}")
    return float(value)


def _plain(x: float) -> str:
    """``x`` without exponent or trailing zeros: 3.0 -> '3', 5e-06 -> '0.000005'."""
    return np.format_float_positional(float(x), trim="-")


@dataclass(frozen=True)
class Goal:
    """A row's stated tolerance: a threshold, or an agreement with the paper's number.

    A goal is on the value the row shows: the summary's number times the row's
    ``scale``, and times 100 where the row formats it as a percentage (``{:.1%}``).
    It states exactly one of a threshold (``op`` and ``value``), an absolute tolerance
    against the row's ``paper_value`` (``within``) or a relative one (``within_rel``).

    Parameters
    ----------
    op : {"<=", "<", ">=", ">", "=="}, optional
        How the value must compare with ``value``.
    value : float, optional
        The threshold [the row's shown unit].
    within : float, optional
        Largest |value − paper value| [the row's shown unit], > 0.
    within_rel : float, optional
        Largest |value − paper value| / |paper value| [-], > 0.
    stat : {"p5", "p50", "p95", "p99", "min", "max"} or None
        The statistic over seeds the goal is on, read from the row's statistic; on a
        key that holds a single number, the statistic that number is (``gm_db_p5``).
        None: a single value.
    unit : str
        The shown unit, for the goal's text, written after the number with a space
        unless it starts with one or is "°" ("%" -> "3 %", "°" -> "30°").
    part : int
        Which of the row's ``|``-joined keys the goal is on (0: the first).
    name : str
        What the goal is on, when a row states several ("GM", "Fc").
    why : str
        Where a tolerance comes from, shown after it ("the paper's rounding").

    Raises
    ------
    ValueError, TypeError
        Naming the argument: an unknown ``op`` or ``stat``, no goal or two, a
        threshold that is not a finite number, a tolerance that is not > 0.

    Examples
    --------
    >>> Goal("<=", 3.0, stat="p95", unit="%").text()
    '≤ 3 % at p95'
    >>> Goal("<=", 3.0, stat="p95", unit="%").met(1.89)
    True
    >>> Goal(within=0.05).text(paper_value=2.67, ascii=True)
    '2.67 +/- 0.05'
    """

    op: str | None = None
    value: float | None = None
    within: float | None = None
    within_rel: float | None = None
    stat: str | None = None
    unit: str = ""
    part: int = 0
    name: str = ""
    why: str = ""

    def __post_init__(self):
        kinds = [k for k, v in (("op", self.op), ("within", self.within),
                                ("within_rel", self.within_rel)) if v is not None]
        if len(kinds) != 1:
            raise ValueError("Goal: give exactly one of op (with value), within or within_rel, "
                             f"got {', '.join(kinds) or 'none'}")
        if self.op is not None:
            if self.op not in _GOAL_OPS:
                raise ValueError(f"Goal: op must be one of {', '.join(_GOAL_OPS)}, "
                                 f"got {self.op!r}")
            if self.value is None:
                raise ValueError(f"Goal: op {self.op!r} needs a value (the threshold)")
            object.__setattr__(self, "value", _finite("value", self.value))
        elif self.value is not None:
            raise ValueError("Goal: value is the threshold of an op; a tolerance against the "
                             "paper's value is within or within_rel alone")
        for name in ("within", "within_rel"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, _finite(name, getattr(self, name), True))
        if self.stat is not None and self.stat not in _GOAL_STATS:
            raise ValueError(f"Goal: stat must be one of {', '.join(_GOAL_STATS)} or None, "
                             f"got {self.stat!r}")
        if isinstance(self.part, bool) or not isinstance(self.part, int) or self.part < 0:
            raise ValueError(f"Goal: part must be an int >= 0 (a key of the row), "
                             f"got {self.part!r}")
        for name in ("unit", "name", "why"):
            if not isinstance(getattr(self, name), str):
                raise TypeError(f"Goal: {name} must be a str, got {getattr(self, name)!r}")

    @classmethod
    def paper_rounding(cls, printed: str, stat: str | None = "p50", **kwargs) -> Goal:
        """Agreement with the paper's number to the digits it prints.

        Parameters
        ----------
        printed : str
            The paper's number as printed ("0.99953"): the tolerance is half a unit
            of its last digit.
        stat : str or None
            As in :class:`Goal`.
        **kwargs
            Other fields of :class:`Goal` (``unit``, ``part``, ``name``).

        Returns
        -------
        Goal
            A tolerance ``within`` of half a unit of the printed number's last digit.

        Examples
        --------
        >>> Goal.paper_rounding("0.99953").within
        5e-06
        """
        if not isinstance(printed, str) or not re.fullmatch(r"[+-]?\d+(\.\d+)?", printed):
            raise ValueError(f"Goal: printed must be a number as the paper prints it "
                             f"('0.99953'), got {printed!r}")
        decimals = len(printed.partition(".")[2])
        return cls(within=round(0.5 * 10.0 ** -decimals, decimals + 1), stat=stat,
                   why="the paper's rounding", **kwargs)

    def text(self, paper_value: float | None = None, ascii: bool = False) -> str:
        """The goal written out: ``"≤ 3 % at p95"`` (``"<= 3 % at p95"`` with ``ascii``).

        Parameters
        ----------
        paper_value : float, optional
            The paper's number, for a tolerance against it [the row's shown unit].
        ascii : bool
            Operators in ASCII (``<=``, ``+/-``), as summary.json writes them.
        """
        unit = self.unit if not self.unit or self.unit[0] in " °" else f" {self.unit}"
        if self.op is not None:
            sign = self.op if ascii else _GOAL_OPS[self.op]
            body = f"{sign} {_plain(self.value)}{unit}"
        else:
            pm = "+/-" if ascii else "±"
            ref = "the paper" if paper_value is None else _plain(paper_value)
            if self.within is not None:
                body = f"{ref} {pm} {_plain(self.within)}{unit}"
            else:
                body = f"{ref}{unit} {pm} {_plain(100 * self.within_rel)} %"
        head = f"{self.name} " if self.name else ""
        at = f" at {self.stat}" if self.stat else ""
        why = f" ({self.why})" if self.why else ""
        return f"{head}{body}{at}{why}"

    def met(self, x: float, paper_value: float | None = None) -> bool:
        """Whether the value ``x`` [the row's shown unit] meets the goal (never for NaN)."""
        x = float(x)
        if not np.isfinite(x):
            return False
        if self.op is not None:
            return {"<=": x <= self.value, "<": x < self.value, ">=": x >= self.value,
                    ">": x > self.value, "==": x == self.value}[self.op]
        if paper_value is None:
            raise ValueError("Goal: a tolerance against the paper needs the paper's value")
        tol = self.within if self.within is not None else self.within_rel * abs(paper_value)
        return abs(x - paper_value) <= tol


@dataclass(frozen=True)
class Claim:
    """A number the paper states, and where the reproduction's value is in summary.json.

    Attributes
    ----------
    topic : str
        Paper section / equation, e.g. ``"Eq. (2)"``.
    quantity : str
        What the number is.
    paper : str
        The paper's value as printed.
    key : str
        Dotted path into summary.json (``"cv_fit.a"``), several joined by ``|``; "" if
        the row is a method statement. A key that names a statistic over seeds (a dict with
        ``p50`` and ``p95``) fills the median and the p95 columns.
    fmt : str
        Format of the reproduced values after ``scale``; ``{:.2S}`` gives two significant
        digits without exponent.
    note : str
        How to read the comparison.
    scale : float
        Factor from summary.json's SI value to the shown unit (1e3: rad -> mrad) [-].
    paper_value : float or tuple of float or None
        The paper's number in the shown unit, or its (low, high) range, for the
        deviation column (of the median); None if the paper prints no number.
    truth : str
        Where the virtual rig's truth and the fitted or identified model differ.
    goal : Goal or tuple of Goal or None
        The row's stated tolerance (a goal valvelib sets itself, or agreement with
        the paper's number), or several on its keys (each with a ``name``); None if the
        row states none: the index then shows no mark.

    Raises
    ------
    TypeError, ValueError
        A ``goal`` that is not a :class:`Goal`, is on a key the row does not have, or
        is a tolerance against a paper value the row lacks or gives as a range.
    """

    topic: str
    quantity: str
    paper: str
    key: str
    fmt: str = "{:.4g}"
    note: str = ""
    scale: float = 1.0
    paper_value: float | tuple[float, float] | None = None
    truth: str = ""
    goal: Goal | tuple[Goal, ...] | None = None

    def __post_init__(self):
        goals = self.goals
        if not all(isinstance(g, Goal) for g in goals):
            raise TypeError(f"Claim {self.quantity!r}: goal must be a Goal or a tuple of "
                            f"Goal, got {self.goal!r}")
        n_keys = len(self.key.split("|")) if self.key else 0
        for g in goals:
            if g.part >= n_keys:
                raise ValueError(f"Claim {self.quantity!r}: goal part must be below the "
                                 f"row's {n_keys} keys, got {g.part}")
            if g.op is None and not isinstance(self.paper_value, (int, float)):
                raise ValueError(f"Claim {self.quantity!r}: goal within/within_rel needs a "
                                 f"single paper_value, got {self.paper_value!r}")
        names = [g.name for g in goals]
        if len(goals) > 1 and (not all(names) or len(set(names)) < len(names)):
            raise ValueError(f"Claim {self.quantity!r}: the goals of a row need distinct "
                             f"names, got {names}")

    @property
    def goals(self) -> tuple[Goal, ...]:
        """The row's goals, () if it states none."""
        if self.goal is None:
            return ()
        return self.goal if isinstance(self.goal, tuple) else (self.goal,)


_CV = "cv_fit.over_seeds.paper_test"
_CVI = "cv_fit.over_seeds.improved_test"
_ID = "lugre_identification.over_seeds"
_POS = "position_control.over_seeds"
#: Goals valvelib sets itself (notebooks 03, 05 and 08): the largest flow error [% of the
#: reading] and the margins at rest [dB, °], on the bad side over seeds or plants.
_FLOW_GOAL = Goal("<=", 3.0, stat="p95", unit="%")
_MARGIN_GOALS = (Goal(">=", 6.0, stat="p5", unit="dB", part=0, name="GM"),
                 Goal(">=", 30.0, stat="p5", unit="°", part=1, name="PM"))


def _error_below(bound: float, part: int, name: str) -> Goal:
    """An identification's error below ``bound`` [%] at p95 of its magnitude (notebook 02)."""
    return Goal("<", bound, stat="p95", unit="%", part=part, name=name)


_TRUE_CV = ("true curve = Eq. 2 × a vendor-shaped departure (not logistic); its best Eq. 2: "
            "x0 65.8 %, p 2.85")

#: The loops' comparison of notebook 09 (summary.json ``flow_dynamics``): (quantity, metric,
#: format, note); each row shows the sensorless loop beside the metered one, on the true flow.
_FLOW_DYNAMICS_ROWS = (
    ("slowest set-point step, 10-90 % of range", "settle_s",
     "{:.2f} / {:.2f} s", "±2 % of the set point; a step unsettled in its 4 s counts as 4 s",
     Goal("<=", 3.0, stat="p95", unit="s")),
    ("largest overshoot of those steps", "overshoot_pct",
     "{:.1f} / {:.1f} % of the step", "", Goal("<=", 5.0, stat="p95", unit="%")),
    ("pump-speed step 100 → 90 %: peak deviation", "disturbance_peak_pct",
     "{:.1f} / {:.1f} % of set point", "", Goal("<=", 5.0, stat="p95", unit="%")),
    ("the same: back within 2 %", "disturbance_settle_s",
     "{:.2f} / {:.2f} s", "", Goal("<=", 3.0, stat="p95", unit="s")),
    ("supply-pressure step +30 kPa: peak deviation", "supply_peak_pct",
     "{:.1f} / {:.1f} % of set point", "the worse of the step up and the step back", None),
    ("the same: back within 2 %", "supply_settle_s", "{:.2f} / {:.2f} s", "", None),
    ("start-up from 10-100 % open: slowest settling", "startup_settle_s",
     "{:.2f} / {:.2f} s", "set points 20, 50 and 80 % of range",
     Goal("<=", 5.0, stat="p95", unit="s")),
    ("steady error of the steps", "steady_error_pct", "{:.2f} / {:.2f} % of set point",
     "the sensorless loop's is its Cv model's, the metered loop's its meter's", None),
)

CLAIMS: list[Claim] = [
    Claim("Sec. 2", "valve size (butterfly)", "100 mm", "cv_fit.valve_diameter_mm", "{:.0f} mm",
          paper_value=100.0),
    Claim("Sec. 2", "opening steps of the Cv test", "10 %", "cv_fit.opening_step_pct", "{:.0f} %",
          paper_value=10.0),
    Claim("Sec. 2", "test points (0-100 %)", "11 (implied)", "cv_fit.n_points", "{:.0f}",
          paper_value=11.0),
    Claim("Sec. 2", "Cv unit: 1 US gal/min", "3.785 l/min", "cv_fit.gpm_in_l_per_min",
          "{:.4g} l/min", "from fluids.constants", paper_value=3.785),
    Claim("Sec. 2", "Cv unit: 1 lbf/in²", "0.07 kg/cm²", "cv_fit.psi_in_kgf_per_cm2",
          "{:.4g} kg/cm²", "from fluids.constants; the paper rounds", paper_value=0.07,
          goal=Goal.paper_rounding("0.07", stat=None, unit="kg/cm²")),
    Claim("Sec. 2", "test water temperature", "5-40 °C", "cv_fit.water_temperature_c", "{:.0f} °C",
          paper_value=(5.0, 40.0)),
    Claim("Eq. (2)", "a (10 % test, unweighted fit)", "767.25", f"{_CV}.a", "{:.2f}",
          "another valve: its own coefficients", paper_value=767.25, truth=_TRUE_CV),
    Claim("Eq. (2)", "b", "766.38", f"{_CV}.b", "{:.2f}", paper_value=766.38, truth=_TRUE_CV),
    Claim("Eq. (2)", "x0 [%]", "68.75", f"{_CV}.x0", "{:.2f}", paper_value=68.75,
          truth=_TRUE_CV),
    Claim("Eq. (2)", "p", "2.67", f"{_CV}.p", "{:.3f}", paper_value=2.67, truth=_TRUE_CV),
    Claim("Eq. (3)", "R² of the fit", "0.99953", f"{_CV}.r_squared", "{:.5f}",
          "the truth's departure was sized to give the paper's R²", paper_value=0.99953,
          goal=Goal(within=1e-4, stat="p50",
                    why="the scatter of R² between the bench's seeds"),
          truth="Eq. 2 fitted to the noise-free truth at 10 % steps: R² 0.99954"),
    Claim("Eq. (2)", "fit error against the true Cv, largest over 10-100 %, 10 % test",
          "(not in the paper)", f"{_CV}.max_error_pct", "{:.3S} %",
          "largest at 10-20 % opening: few small-Cv points, unweighted",
          truth="model error of Eq. 2 plus the test's resolution"),
    Claim("beyond", "the same, improved test (encoder travel, 2.5 % steps below 30 %, "
          "relative fit)", "(not in the paper)", f"{_CVI}.max_error_pct", "{:.3S} %",
          truth="what is left is Eq. 2's model error"),
    Claim("Eqs. (5)-(7)", "LuGre from the torque rig, signed error of Fc, Fs, vs",
          "(method; no values printed)", f"{_ID}.fc_error|{_ID}.fs_error|{_ID}.vs_error",
          "{:+.2%}, {:+.2%}, {:+.2%}",
          "against the true friction at mid travel, mean of both directions",
          truth="truth has seat torque near closed (break-out 78 against 42 N·m), ±6 % by "
                "direction, bearing load; LuGre has none",
          goal=(_error_below(0.5, 0, "|Fc|"), _error_below(0.5, 1, "|Fs|"),
                _error_below(3.0, 2, "|vs|"))),
    Claim("Eqs. (5)-(7)", "signed error of σ0, σ1, σ2", "(method; no values printed)",
          f"{_ID}.sigma0_error|{_ID}.sigma1_error|{_ID}.sigma2_error",
          "{:+.1%}, {:+.1%}, {:+.1%}",
          "σ1 reads high: direction asymmetry and the smoothed quantised angle",
          truth="rig filter corner ±10 % off datasheet; shaft lags the programme through "
                "the coupling",
          goal=(_error_below(3.0, 0, "|σ0|"), _error_below(30.0, 1, "|σ1|"),
                _error_below(1.0, 2, "|σ2|"))),
    Claim("beyond", "drive test: signed error of J, B", "(not in the paper)",
          f"{_ID}.inertia_error|{_ID}.damping_error", "{:+.2%}, {:+.0%}",
          "B (0.5 N·m·s/rad) is masked by σ2 (6 N·m·s/rad)",
          goal=_error_below(0.5, 0, "|J|")),
    Claim("Sec. 4", "SMC + LuGre loop at rest: gain / phase margin (commissioned model)",
          "(not in the paper)",
          "actuator_linearization.smc_lugre_margins_over_seeds.gm_db|"
          "actuator_linearization.smc_lugre_margins_over_seeds.pm_deg",
          "{:.1f} dB / {:.0f}°", "κ = 0.5 of the bristle force from the observer; κ = 1 "
          "leaves 0.6 dB", goal=_MARGIN_GOALS),
    Claim("Sec. 4", "disk-angle steady-state error after a step, Δp 2 bar",
          "SMC + LuGre compensation best (Sec. 4 not available)",
          f"{_POS}.position_step_dp2bar_pid/steady_state_error|"
          f"{_POS}.position_step_dp2bar_smc/steady_state_error|"
          f"{_POS}.position_step_dp2bar_smc_lugre/steady_state_error",
          "PID {:.2S}, SMC {:.2S}, SMC+LuGre {:.2S} mrad", scale=1e3,
          truth="controllers built on the identified model, run on the true friction"),
    Claim("Sec. 4", "disk-angle tracking RMS, sine, Δp 2 bar",
          "SMC + LuGre compensation best (Sec. 4 not available)",
          f"{_POS}.position_sine_dp2bar_pid/tracking_rms|"
          f"{_POS}.position_sine_dp2bar_smc/tracking_rms|"
          f"{_POS}.position_sine_dp2bar_smc_lugre/tracking_rms",
          "PID {:.2S}, SMC {:.2S}, SMC+LuGre {:.2S} mrad", scale=1e3),
    Claim("beyond", "held reference, 30 s: peak to peak, SMC + LuGre / PID", "(not in the paper)",
          f"{_POS}.position_hunting_smc_lugre/hold_p2p_counts|"
          f"{_POS}.position_hunting_pid/hold_p2p_counts", "{:.1f} / {:.0f} encoder counts",
          "no slip with the SMC + LuGre (64 mismatched plants too, notebook 04)"),
    Claim("Sec. 4", "predicted vs flow-meter flow, RMSE (Δp ≥ 10 % of span), improved Cv test",
          "predicted agrees with measured (Sec. 4 not available)",
          "flow_control.over_seeds.rmse_pct_of_reading", "{:.2f} % of reading",
          "1 s means of prediction and flow meter",
          truth="loop's valve has the true Cv and an F_L falling 0.80 → 0.55; the controller "
                "the fit and the datasheet F_L 0.62"),
    Claim("Sec. 4", "the same, largest error (goal: 3 %)", "(Sec. 4 not available)",
          "flow_control.over_seeds.max_abs_error_pct_of_reading", "{:.2f} % of reading",
          paper_value=None, goal=_FLOW_GOAL),
    Claim("Sec. 4", "the same over the ramp 10 → 90 % of the range (openings 12-47 %)",
          "(Sec. 4 not available)",
          "flow_control.ramp.over_seeds.max_abs_error_pct_of_reading", "{:.2f} % of reading",
          "between the plateaus of flow_steps", goal=_FLOW_GOAL),
    Claim("Sec. 4", "largest error with the paper's 10 % Cv test", "(Sec. 4 not available)",
          "flow_control.paper_test.over_seeds.max_abs_error_pct_of_reading",
          "{:.2f} % of reading", "the fit's error at small openings goes into the flow"),
    Claim("beyond", "flow-prediction error over Monte Carlo variants, p50 / p95 / p99",
          "(not in the paper)",
          "robustness.flow_prediction_error_pct.p50|robustness.flow_prediction_error_pct.p95|"
          "robustness.flow_prediction_error_pct.p99",
          "{:.2f} / {:.2f} / {:.2f} % of reading",
          "friction ±30 %, vendor Cv ±10 %, meter bias and noise"),
    Claim("beyond", "in-situ calibration with a clamp-on meter, vendor Cv ±10 %: largest "
          "prediction error before / after", "(not in the paper)",
          "robustness.calibration.max_before_pct|robustness.calibration.max_after_pct",
          "{:.2f} / {:.2f} % of reading", "one Cv factor from three openings"),
    Claim("beyond", "population of plants (published Valmate and Siemens Cv shapes, truths "
          "within the datasheet): largest flow error, chosen Cv model (goal: 3 % at p95)",
          "(not in the paper)", "population.flow_max_error_pct", "{:.2f} % of reading",
          "each plant its own bench, rigs and instruments (notebook 08)",
          truth="each plant's Cv a published table on a spline of ln Cv with a smooth departure; "
                "the models a PCHIP, a Hyman-filtered spline and Eq. 2", goal=_FLOW_GOAL),
    Claim("beyond", "the same with the paper's Eq. 2 on the same readings", "(not in the paper)",
          "population.eq2_flow_max_error_pct", "{:.1f} % of reading",
          "Eq. 2 cannot follow the bends of real valves"),
    Claim("beyond", "population: largest Cv error where Cv ≥ 3 % of Cv(100 %), chosen model "
          "(goal: 2 % at p95)", "(not in the paper)", "population.cv_max_error_pct", "{:.2f} %",
          "adaptive test: 21 points at 5 % and 6 where neighbours disagree",
          goal=Goal("<=", 2.0, stat="p95", unit="%")),
    Claim("beyond", "the same, Eq. 2 fitted to the same points", "(not in the paper)",
          "population.eq2_cv_max_error_pct", "{:.1f} %"),
    Claim("beyond", "population: disk hold after a step (goal: 4 counts at p95, no slip)",
          "(not in the paper)", "population.hold_p2p_counts", "{:.1f} encoder counts",
          "each controller designed on its commissioned model",
          goal=Goal("<=", 4.0, stat="p95", unit="counts")),
    Claim("beyond", "population: margins at rest on the true plants, GM / PM at p5 (goals: "
          "6 dB, 30°)", "(not in the paper)", "population.gm_db_p5|population.pm_deg_p5",
          "{:.2f} dB / {:.0f}°", goal=_MARGIN_GOALS),
    Claim("beyond", "population: fault flags in fault-free runs (goal: none)", "(not in the paper)",
          "population.false_flags", "{:.0f}", goal=Goal("==", 0)),
    Claim("beyond", "Monte Carlo members that hunt (friction ±30 %, flow held 20 s)",
          "(not in the paper)", "robustness.hold.hunting_fraction", "{:.1%}",
          goal=Goal("==", 0, unit="%")),
    Claim("beyond", "the price of κ = 0.5 while the flow is trimmed: settled position error, "
          "κ = 0.5 / κ = 1", "(not in the paper)",
          "kappa_price.kappa_0p5.position_error_mrad|kappa_price.kappa_1.position_error_mrad",
          "{:.2f} / {:.2f} mrad RMS", "the disk follows slow trims in stick-slip steps; "
          "κ = 1 hunts on a plant whose σ0 is below the model's"),
    Claim("beyond", "the same: true-flow ripple, κ = 0.5 / κ = 1", "(not in the paper)",
          "kappa_price.kappa_0p5.flow_ripple_pct_fs|kappa_price.kappa_1.flow_ripple_pct_fs",
          "{:.2f} / {:.2f} % of full scale", "the flow prediction is the same for both"),
    *(Claim("beyond", f"flow loop, sensorless / metered: {what}", "(not in the paper)",
            f"flow_dynamics.sensorless.{key}|flow_dynamics.metered.{key}", fmt, note,
            goal=goal)   # the goals are the sensorless loop's (the first key)
      for what, key, fmt, note, goal in _FLOW_DYNAMICS_ROWS),
]


#: Rows of CLAIMS that state the test's set-up or a unit conversion, not a result: the
#: index lists them in a second table, after the results.
SETUP_KEYS = frozenset({"cv_fit.valve_diameter_mm", "cv_fit.opening_step_pct", "cv_fit.n_points",
                        "cv_fit.gpm_in_l_per_min", "cv_fit.psi_in_kgf_per_cm2",
                        "cv_fit.water_temperature_c"})


#: The rows of a valve's design report (``make report VALVE=...``; the sections that
#: notebook 07 writes). No paper values: the valve is the user's.
DESIGN_CLAIMS: list[Claim] = [
    Claim("valve", "nominal size", "", "valve.size_mm", "{:.0f} mm"),
    Claim("Eq. (2)", "logistic fitted to the characteristic: R² (Eq. 3)", "",
          "valve_cv.r_squared", "{:.5f}", "relative least squares"),
    Claim("Eq. (2)", "largest |Eq. 2 − characteristic| over 10-100 % opening", "",
          "valve_cv.max_error_pct", "{:.3S} % of the reading",
          "where Eq. 2 would mislead the flow prediction"),
    Claim("Eq. (4)", "choked-flow limit at the design inlet pressure", "",
          "valve_cv.choked_dp_limit_pa", "{:.0f} kPa", "IEC 60534-2-1 with the file's F_L",
          scale=1e-3),
    Claim("Eqs. (5)-(7)", "friction: break-away / running torque", "",
          "valve_design.friction.fs|valve_design.friction.fc", "{:.3S} / {:.3S} N·m"),
    Claim("Sec. 4", "SMC gains λ, η, φ", "",
          "valve_design.lam|valve_design.eta|valve_design.phi",
          "{:.3S} 1/s, {:.3S} N·m, {:.3S} rad/s"),
    Claim("Sec. 4", "loop at rest: gain / phase margin", "",
          "valve_design.gain_margin_db|valve_design.phase_margin_deg", "{:.1f} dB / {:.0f}°"),
    Claim("Sec. 4", "critical boundary layer φ* (describing function)", "",
          "valve_design.phi_star", "{:.3S} rad/s", "φ must exceed it, or the switching chatters"),
    Claim("Sec. 4", "simulated step: steady-state error / hold peak-to-peak", "",
          "valve_position.steady_state_error|valve_position.hold_p2p_counts",
          "{:.2S} mrad / {:.1f} counts", scale=1.0),
    Claim("Sec. 4", "simulated loop: flow prediction RMSE / largest error (Δp ≥ 10 % of span)",
          "", "valve_flow.rmse_pct_of_reading|valve_flow.max_abs_error_pct_of_reading",
          "{:.2f} / {:.2f} % of reading", "1 s means; the controller uses Eq. 2 of the "
          "characteristic, the simulated valve the characteristic itself"),
]


class NotebookFailed(RuntimeError):
    """A notebook raised while executing; the message is one line naming notebook and cell.

    Attributes
    ----------
    page : pathlib.Path or None
        The notebook's partial HTML page (written up to the failing cell), if any.
    """

    def __init__(self, message: str, page: Path | None = None):
        super().__init__(message)
        self.page = page


def check_kernel(kernel: str) -> None:
    """Raise ``RuntimeError`` unless Jupyter kernel ``kernel`` runs this interpreter."""
    from jupyter_client.kernelspec import KernelSpecManager, NoSuchKernel

    try:
        spec = KernelSpecManager().get_kernel_spec(kernel)
    except NoSuchKernel:
        raise RuntimeError(
            f"Jupyter kernel {kernel!r} is not registered; run `make install`") from None
    exe = Path(spec.argv[0])
    if exe.name.startswith("python") and exe.resolve() != Path(sys.executable).resolve():
        if Path(shutil.which(str(exe)) or exe).resolve() != Path(sys.executable).resolve():
            raise RuntimeError(
                f"kernel {kernel!r} runs {spec.argv[0]}, not this interpreter {sys.executable}; "
                "run `make install` to register the .venv kernel")


# ------------------------------------------------------------------------ HTML export

# Based on nbconvert's "lab" template: no require.js, no mermaid loader, no widget
# manager from a CDN; MathJax 2.7 from the local copy with its STIX-Web fonts (the only
# ones jupyter-server-mathjax ships); a link back to the index above and below the page.
_TEMPLATE_NAME = "valvelib_offline.html.j2"
_TEMPLATE = r"""{%- extends 'lab/index.html.j2' -%}
{%- block html_head_js_requirejs -%}{%- endblock html_head_js_requirejs -%}
{%- block jupyter_widgets -%}{%- endblock jupyter_widgets -%}
{%- block html_head_js_mermaidjs -%}{%- endblock html_head_js_mermaidjs -%}
{%- block html_head_js_mathjax -%}
<script type="text/x-mathjax-config">
MathJax.Hub.Config({
  tex2jax: {inlineMath: [['$','$'], ['\\(','\\)']], displayMath: [['$$','$$'], ['\\[','\\]']],
            processEscapes: true, processEnvironments: true},
  TeX: {equationNumbers: {autoNumber: "AMS", useLabelIds: true}},
  "HTML-CSS": {availableFonts: [], preferredFont: null, webFont: "STIX-Web", imageFont: null},
  displayAlign: 'center', messageStyle: 'none'
});
</script>
<script src="{{ resources.mathjax_url }}"></script>
{%- endblock html_head_js_mathjax -%}
{%- block html_head_css -%}
<style>
.vl-nav{font-family:sans-serif;font-size:14px;padding:8px 16px;background:#f3f3f3;
border-bottom:1px solid #ddd}
.vl-nav a{text-decoration:none}
.vl-failed{background:#fde8e8;border-left:4px solid #c00;padding:8px 12px}
.vl-figure{margin:0}.vl-figure figcaption{font-family:sans-serif;font-size:14px;margin:4px 0}
</style>
{%- endblock html_head_css -%}
{% block data_png scoped %}
{%- set caption = output | get_metadata('alt', 'image/png') -%}
{%- if caption %}
<div class="jp-RenderedImage jp-OutputArea-output {{ extra_class }}">
<figure class="vl-figure">
<img src="data:image/png;base64,{{ output.data['image/png'] | escape_html }}"
alt="{{ caption | escape_html }}">
<figcaption>{{ caption | escape_html }}</figcaption></figure>
</div>
{%- else %}
{{ super() }}
{%- endif %}
{%- endblock data_png %}
{%- block body_header -%}
{{ super() }}
<nav class="vl-nav"><a href="index.html">&larr; valvelib report (index)</a></nav>
{%- endblock body_header -%}
{% block body_footer %}
<nav class="vl-nav"><a href="index.html">&larr; valvelib report (index)</a></nav>
{{ super() }}
{% endblock body_footer %}
"""


def notebook_title(nb) -> str:
    """The notebook's title: its first markdown ``# `` heading (plain text), or "".

    Parameters
    ----------
    nb : nbformat.NotebookNode
        The notebook.
    """
    for cell in nb.cells:
        if cell.cell_type != "markdown":
            continue
        for line in cell.source.splitlines():
            if line.startswith("# "):
                text = re.sub(r"[*_`]{1,2}([^*_`]+)[*_`]{1,2}", r"\1", line[2:])
                return " ".join(text.strip().rstrip("#").split())
    return ""


def _export_html(nb, title: str) -> str:
    from jinja2 import DictLoader
    from nbconvert import HTMLExporter

    exporter = HTMLExporter(template_name="lab", template_file=_TEMPLATE_NAME,
                            extra_loaders=[DictLoader({_TEMPLATE_NAME: _TEMPLATE})],
                            mathjax_url=MATHJAX_URL)
    from nbformat import NotebookNode

    nb = NotebookNode(nb)  # shallow: the page never loads the widget manager from a CDN
    nb["metadata"] = NotebookNode({k: v for k, v in nb.metadata.items() if k != "widgets"})
    body, _ = exporter.from_notebook_node(nb, resources={"metadata": {"name": title}})
    return body


def mathjax_source() -> Path:
    """The MathJax 2.7 folder that ``jupyter-server-mathjax`` ships (``.../static``).

    Raises
    ------
    RuntimeError
        If the package is not installed.
    """
    spec = importlib.util.find_spec("jupyter_server_mathjax")
    if spec is None or not spec.submodule_search_locations:
        raise RuntimeError("MathJax for offline pages comes from the jupyter-server-mathjax "
                           "package, which is not installed; run `make install`")
    folder = Path(next(iter(spec.submodule_search_locations))) / "static"
    if not (folder / "MathJax.js").is_file():
        raise RuntimeError(f"jupyter-server-mathjax has no static/MathJax.js in {folder}")
    return folder


def install_mathjax(out_dir, source=None) -> Path:
    """Copy MathJax into ``<out_dir>/_static/mathjax`` (what :data:`MATHJAX_URL` points at).

    Parameters
    ----------
    out_dir : path-like
        Reports folder.
    source : path-like or None
        A MathJax 2.7 folder (holding ``MathJax.js``); default :func:`mathjax_source`.

    Returns
    -------
    pathlib.Path
        The copy.

    Raises
    ------
    ValueError
        If ``source`` holds no ``MathJax.js``.
    """
    src = Path(source) if source is not None else mathjax_source()
    if not (src / "MathJax.js").is_file():
        raise ValueError(f"source must be a MathJax folder with MathJax.js (got {str(src)!r})")
    dest = Path(out_dir) / _MATHJAX_DIR
    shutil.copytree(src, dest, dirs_exist_ok=True)
    return dest


# -------------------------------------------------------------------------- execution


def _failed_cell(nb):
    """(index, cell) of the cell that stopped execution: the last one with an error
    output, else the last one that started executing (a timeout, a dead kernel)."""
    found = None
    for i, c in enumerate(nb.cells):
        if c.cell_type == "code" and any(o.get("output_type") == "error"
                                         for o in c.get("outputs", [])):
            found = (i, c)
    if found is None:
        for i, c in enumerate(nb.cells):
            if c.cell_type == "code" and c.get("execution_count") is not None:
                found = (i, c)
    return found


def _mark_failure(nb, index: int, text: str) -> None:
    """Put a banner at the top of ``nb`` and an anchor above its failing cell ``index``."""
    import nbformat

    anchor = nbformat.v4.new_markdown_cell('<a id="valvelib-failed-cell"></a>')
    nb.cells.insert(index, anchor)
    banner = nbformat.v4.new_markdown_cell(
        f'<div class="vl-failed"><strong>This notebook stopped with an error:</strong> '
        f'{html.escape(text)} &mdash; <a href="#valvelib-failed-cell">go to the cell</a>. '
        "The cells after it did not run.</div>")
    nb.cells.insert(0, banner)


def _forget_figures(out_dir: Path, stem: str) -> None:
    """Drop the manifest entries of notebook ``stem`` (it is about to write them again)."""
    folder = out_dir / "figures"
    manifest = read_manifest(folder)
    kept = {k: v for k, v in manifest.items() if v.get("notebook") != stem}
    if kept != manifest:
        (folder / MANIFEST).write_text(
            json.dumps(kept, indent=2, sort_keys=True, ensure_ascii=False) + "\n",
            encoding="utf-8")


def execute_notebook(path, out_dir, kernel: str = "valvelib", timeout: int = 900,
                     parameters: dict | None = None, workdir=None) -> Path:
    """Execute one notebook headless and write ``<out_dir>/<name>.html``.

    Parameters
    ----------
    path : path-like
        The ``.ipynb`` file (never modified).
    out_dir : path-like
        Reports folder; also passed to the notebook as ``VALVELIB_REPORT_DIR``.
    kernel : str
        Jupyter kernel name (must run this interpreter).
    timeout : int
        Per-cell timeout [s].
    parameters : dict, optional
        Values for the notebook's cell tagged ``parameters``, injected after it by
        papermill (``papermill.parameterize.parameterize_notebook``), e.g. ``{"VALVE":
        "/path/to/valve.toml"}``.
    workdir : path-like, optional
        The kernel's working folder (default: the notebook's folder); relative paths in
        ``parameters`` are read from it.

    Returns
    -------
    pathlib.Path
        The page. It loads MathJax from ``<out_dir>/_static/mathjax``
        (:func:`install_mathjax`).

    Raises
    ------
    NotebookFailed
        If a cell raises (or times out, or the kernel dies); the message is one line with
        the notebook, ``In [n]``, the cell's first line and the error. The page is
        written all the same, up to the failing cell.
    """
    import nbformat
    from nbclient import NotebookClient
    from nbclient.exceptions import CellControlSignal, DeadKernelError

    path = Path(path)
    out_dir = Path(out_dir).resolve()
    out_dir.mkdir(parents=True, exist_ok=True)
    nb = nbformat.read(path, as_version=4)
    if parameters:
        from papermill.iorw import load_notebook_node
        from papermill.parameterize import parameterize_notebook

        nb = load_notebook_node(str(path))   # with the metadata papermill keeps per cell
        if not any("parameters" in c.metadata.get("tags", []) for c in nb.cells):
            raise ValueError(f"{path.name} has no cell tagged 'parameters' to inject "
                             f"{sorted(parameters)} after")
        nb = parameterize_notebook(nb, dict(parameters), kernel_name=kernel, language="python")
    title = notebook_title(nb) or path.stem
    _forget_figures(out_dir, path.stem)
    keys = ("VALVELIB_REPORT", "VALVELIB_REPORT_DIR", "VALVELIB_NOTEBOOK", "MPLBACKEND")
    old = {k: os.environ.get(k) for k in keys}
    os.environ.update(VALVELIB_REPORT="1", VALVELIB_REPORT_DIR=str(out_dir),
                      VALVELIB_NOTEBOOK=path.stem,
                      MPLBACKEND="module://matplotlib_inline.backend_inline")
    failure = None
    try:
        client = NotebookClient(nb, kernel_name=kernel, timeout=timeout,
                                resources={"metadata": {"path": str(
                                    Path(workdir).resolve() if workdir is not None
                                    else path.parent.resolve())}})
        log_dir = out_dir / "logs"
        log_dir.mkdir(exist_ok=True)
        try:
            with open(log_dir / f"{path.stem}.kernel.log", "w") as log:
                # The kernel's own stderr (start-up notices, C-level warnings) goes to a log
                # file; cell errors are still captured in the notebook and reported here.
                client.execute(stderr=log)
        except (CellControlSignal, DeadKernelError) as exc:
            failure = exc
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    html_path = out_dir / f"{path.stem}.html"
    message = None
    if failure is not None:
        found = _failed_cell(nb)
        ename = getattr(failure, "ename", type(failure).__name__)
        evalue = (getattr(failure, "evalue", None) or "").strip().splitlines()
        error = ename + (f": {evalue[0]}" if evalue else "")
        if found is not None:
            index, cell = found
            count = cell.get("execution_count")
            first = next((ln.strip() for ln in cell.source.splitlines() if ln.strip()), "")
            where = f"In [{count if count is not None else ' '}] `{first}`"
            _mark_failure(nb, index, f"In [{count}] raised {error}")
        else:
            where = "a cell"
        message = f"{path.name}: {where} raised {error} (partial page: {html_path})"
    page = _export_html(nb, title)
    html_path.write_text(page, encoding="utf-8")
    if message is not None:
        raise NotebookFailed(message, page=html_path)
    missing = figures_missing_from_page(page, out_dir / "figures", path.stem)
    if missing:
        raise NotebookFailed(f"{path.name}: saved figures not shown on its page with their "
                             f"captions: {', '.join(missing)} ({html_path})", page=html_path)
    return html_path


_IMG_ALT = re.compile(r"<img\b[^>]*?\salt=\"([^\"]*)\"", re.IGNORECASE)


def figures_missing_from_page(page: str, figures, notebook: str) -> list:
    """The figures ``notebook`` saved that its page does not show with their caption.

    Parameters
    ----------
    page : str
        The notebook's HTML page.
    figures : path-like
        The report's figures folder (its manifest names each figure's notebook and caption).
    notebook : str
        The notebook's file stem.

    Returns
    -------
    list of str
        Names of the figures whose caption is the alternative text of no image on the page.
    """
    shown = {" ".join(html.unescape(alt).split()) for alt in _IMG_ALT.findall(page)}
    return sorted(name for name, entry in read_manifest(figures).items()
                  if isinstance(entry, dict) and entry.get("notebook") == notebook
                  and (entry.get("caption") or name) not in shown)


# ------------------------------------------------------------------------------ index


def _lookup(summary: dict, key: str):
    node = summary
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node


def _deviation(claim: Claim, value: float) -> str:
    """The reproduced value's difference from the paper's: absolute and relative."""
    ref = claim.paper_value
    if isinstance(ref, tuple):
        low, high = ref
        if low <= value <= high:
            return "within the range"
        edge = low if value < low else high
        return f"{_Num(value - edge):+.3S} outside the range"
    diff = value - ref
    if diff == 0:
        return "0 (equal)"
    rel = f" ({_Num(100 * diff / ref):+.2S} %)" if ref else ""
    return f"{_Num(diff):+.3S}{rel}"


def _is_stat(v) -> bool:
    return isinstance(v, dict) and "p50" in v and "p95" in v


def _number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _shown_factor(fmt: str, part: int) -> float:
    """100 where the row formats its ``part``-th value as a percentage (``{:.1%}``), else 1."""
    fields = re.findall(r"\{[^{}]*\}", fmt)
    return 100.0 if part < len(fields) and fields[part].endswith("%}") else 1.0


def _verdicts(claim: Claim, summary: dict) -> list[tuple[Goal, float | None, float | None,
                                                        bool]]:
    """(goal, the paper's value it is against or None, the row's value it is on or None,
    met) per goal [shown unit]."""
    keys = claim.key.split("|")
    out = []
    for goal in claim.goals:
        factor = claim.scale * _shown_factor(claim.fmt, goal.part)
        v = _lookup(summary, keys[goal.part])
        if isinstance(v, dict):
            v = v.get(goal.stat) if goal.stat else None
        x = float(v) * factor if _number(v) and np.isfinite(v) else None
        ref = None
        if goal.op is None:
            ref = float(claim.paper_value) * _shown_factor(claim.fmt, goal.part)
        out.append((goal, ref, x, x is not None and goal.met(x, ref)))
    return out


def _verdict_cell(claim: Claim, summary: dict) -> str:
    """The goal column: each goal written out with ✓ or ✗; &mdash; for a row without."""
    parts = []
    for goal, ref, x, met in _verdicts(claim, summary):
        mark = ("<span class='met'>✓</span>" if met else "<span class='missed'>✗</span>")
        if x is None:
            mark += " <em>not reproduced</em>"
        parts.append(f"{html.escape(goal.text(ref))}: {mark}")
    return "<br>".join(parts) or "&mdash;"


def goal_summary(claims, summary: dict) -> dict:
    """``{quantity: {"goal", "value", "met"}}`` of every goal of ``claims`` on ``summary``.

    A row with several goals has one entry per goal, its quantity followed by the goal's
    name in brackets. The value is in the goal's unit (None if the run did not
    reproduce it, and then the goal is not met).

    Parameters
    ----------
    claims : sequence of Claim
        The rows.
    summary : dict
        The report's summary.json.
    """
    out = {}
    for claim in claims:
        verdicts = _verdicts(claim, summary)
        for goal, ref, x, met in verdicts:
            name = claim.quantity if len(verdicts) == 1 else f"{claim.quantity} ({goal.name})"
            out[name] = {"goal": goal.text(ref, ascii=True),
                         "value": None if x is None else float(f"{x:.12g}"), "met": bool(met)}
    return out


def _claim_rows(claims, summary: dict) -> str:
    """The rows of ``claims``, a truth the row above states already said once ("as above")."""
    rows, previous = [], ""
    for claim in claims:
        shown = replace(claim, truth="as above") if claim.truth and claim.truth == previous \
            else claim
        previous = claim.truth
        rows.append(_claim_row(shown, summary))
    return "".join(rows)


def _claim_row(claim: Claim, summary: dict) -> str:
    """One row: where, quantity, paper, reproduced (median), p95 over seeds, deviation,
    truth vs model, note."""
    values = [_lookup(summary, k) for k in claim.key.split("|")] if claim.key else [None]
    deviation, p95 = "&mdash;", "&mdash;"
    if any(v is None for v in values):
        shown = "<em>not reproduced in this run</em>"
    elif all(_is_stat(v) for v in values) and all(_number(v["p50"]) and _number(v["p95"])
                                                   for v in values):
        med = [_Num(v["p50"] * claim.scale) for v in values]
        shown = html.escape(claim.fmt.format(*med))
        tail = {v.get("tail", "upper") for v in values}
        # the bad side: a quality's 5th percentile where the record holds it apart
        worst = [v["p5"] if v.get("tail") == "lower" and "p5" in v else v["p95"]
                 for v in values]
        fmt = claim.fmt.replace("{:+", "{:") if tail == {"abs"} else claim.fmt  # magnitudes
        p95 = html.escape(fmt.format(*(_Num(w * claim.scale) for w in worst)))
        if tail == {"abs"}:
            p95 = f"|&middot;| {p95}"
        elif tail == {"lower"}:
            p95 = f"p5 {p95}"
        n = values[0].get("n_seeds")
        if n:
            p95 += f" <span class='meta'>({int(n)} seeds)</span>"
        if claim.paper_value is not None and len(med) == 1:
            deviation = html.escape(_deviation(claim, float(med[0])))
    elif all(_number(v) for v in values):
        scaled = [_Num(v * claim.scale) for v in values]
        shown = html.escape(claim.fmt.format(*scaled))
        if claim.paper_value is not None and len(scaled) == 1:
            deviation = html.escape(_deviation(claim, float(scaled[0])))
    else:
        shown = html.escape(", ".join(str(v) for v in values))
    return (f"<tr><td>{html.escape(claim.topic)}</td><td>{html.escape(claim.quantity)}</td>"
            f"<td>{html.escape(claim.paper)}</td><td>{shown}</td><td>{p95}</td>"
            f"<td>{deviation}</td><td>{_verdict_cell(claim, summary)}</td>"
            f"<td>{html.escape(claim.truth)}</td>"
            f"<td>{html.escape(claim.note)}</td></tr>")


def _png_size(path: Path) -> tuple[int, int]:
    """(width, height) [px] of a PNG file from its header; (0, 0) if it is not one."""
    try:
        with open(path, "rb") as f:
            head = f.read(24)
    except OSError:
        return 0, 0
    if len(head) < 24 or head[:8] != b"\x89PNG\r\n\x1a\n":
        return 0, 0
    return struct.unpack(">II", head[16:24])


def _page_title(page: Path) -> str:
    try:
        text = page.read_text(encoding="utf-8", errors="replace")[:20000]
    except OSError:
        return page.stem
    m = re.search(r"<title>(.*?)</title>", text, re.DOTALL)
    return html.unescape(m.group(1)).strip() if m and m.group(1).strip() else page.stem


def _figure(f: Path, caption: str) -> str:
    width, height = _png_size(f)
    wide = width > 0 and (width / max(height, 1) > 1.8 or width > 1500)
    css = "fig wide" if wide else "fig"
    name = html.escape(f.name)
    cap = html.escape(caption) if caption else html.escape(f.stem)
    return (f'<figure class="{css}"><a href="figures/{name}"><img src="figures/{name}" '
            f'alt="{cap}" loading="lazy"></a><figcaption>{cap} '
            f'<span class="meta">(<code>{html.escape(f.stem)}</code>, '
            f'<a href="figures/{name}">full size</a>)</span></figcaption></figure>')


def _gallery(out_dir: Path, pages: list[Path]) -> str:
    figs = sorted((out_dir / "figures").glob("*.png"))
    manifest = read_manifest(out_dir / "figures")
    by_notebook: dict[str, list[Path]] = {}
    for f in figs:
        by_notebook.setdefault(manifest.get(f.stem, {}).get("notebook", ""), []).append(f)
    stems = [p.stem for p in pages]
    order = [s for s in stems if s in by_notebook]
    order += sorted(s for s in by_notebook if s not in stems)
    parts = []
    for stem in order:
        if stem in stems:
            page = pages[stems.index(stem)]
            head = (f'<h3><a href="{html.escape(page.name)}">'
                    f"{html.escape(_page_title(page))}</a></h3>")
        else:
            head = f"<h3>{html.escape(stem) if stem else 'Other figures'}</h3>"
        items = "\n".join(_figure(f, manifest.get(f.stem, {}).get("caption", ""))
                          for f in by_notebook[stem])
        parts.append(f'<section>{head}<div class="gallery">{items}</div></section>')
    return "\n".join(parts) or "<p>none</p>"


def _reproduce(stem: str) -> str:
    """How a recording is made again: its scenario's command, or the notebook that ran it."""
    from ..sim.scenarios import SCENARIOS

    if stem in SCENARIOS:
        return f"<code>valvelib simulate {html.escape(stem)}</code>"
    return "the design notebook (07) of this report, on the report's valve file"


def _run_list(out_dir: Path) -> str:
    runs = sorted((out_dir / "runs").glob("*.rrd"))
    if not runs:
        return "<p>none</p>"
    rows = "\n".join(
        f'<tr><td><a href="runs/{html.escape(r.name)}">{html.escape(r.name)}</a></td>'
        f"<td>{r.stat().st_size / 1e6:.1f} MB</td>"
        f"<td><code>make view RUN={html.escape(r.stem)}</code></td>"
        f"<td>{_reproduce(r.stem)}</td></tr>" for r in runs)
    return ("<p>Each file is a <a href=\"https://rerun.io\">rerun</a> recording with its "
            "own layout; <code>make view</code> opens them all (on a machine without a "
            "display it prints the command and the browser URL).</p>"
            "<table><tr><th>recording</th><th>size</th><th>open it with</th>"
            "<th>made again by</th></tr>"
            f"{rows}</table>")


def _design_index(summary: dict, valve) -> tuple[str, str]:
    """(title, body) of a valve's design report index."""
    name = str(_lookup(summary, "valve.name") or Path(valve).stem)
    rows = _claim_rows(DESIGN_CLAIMS, summary)
    notes = _lookup(summary, "valve.fallbacks") or []
    fall = "".join(f"<li>{html.escape(str(n))}</li>" for n in notes) or "<li>none</li>"
    body = f"""<h1>valvelib design report: {html.escape(name)}</h1>
<p class="note">The valve file <code>{html.escape(Path(valve).name)}</code> describes the valve;
its characteristic, F_L, fluid, meters, actuator and friction are used as given, every key it
leaves out takes the documented default, and where the file lacks data a notebook needs, the
fallback is listed here. The loops are simulated (the plant is the valve as the file describes
it).</p>
<h2>Fallbacks used</h2><ul>{fall}</ul>
<h2>Notebooks</h2><ol>{{links}}</ol>
<h2>The valve's numbers</h2>
<table><tr><th>where</th><th>quantity</th><th></th><th>value</th><th>p95</th><th>deviation</th>
<th>goal</th><th>model vs valve</th><th>note</th></tr>
{rows}</table>"""
    return f"valvelib design report: {name}", body


def write_index(out_dir, pages: list[Path], valve=None) -> Path:
    """Write ``<out_dir>/index.html``: notebooks, paper-vs-reproduced table, runs, figures.

    Parameters
    ----------
    out_dir : path-like
        Reports folder (holding ``summary.json``, ``figures/``, ``runs/``).
    pages : list of pathlib.Path
        The notebook pages, in order.
    valve : path-like, optional
        The valve file of a design report: the index lists that valve's numbers
        (:data:`DESIGN_CLAIMS`) instead of the paper's.

    Returns
    -------
    pathlib.Path
        The index.
    """
    out_dir = Path(out_dir)
    summary_path = out_dir / "summary.json"
    summary = json.loads(summary_path.read_text()) if summary_path.exists() else {}
    goals = goal_summary(CLAIMS, summary) if valve is None else {}
    if goals and summary_path.exists():
        summary["goals"] = goals
        summary_path.write_text(json.dumps(summary, indent=2, sort_keys=True) + "\n")
    n_met = sum(g["met"] for g in goals.values())
    verdict = (f'<p class="goals"><strong>{n_met} of {len(goals)} stated goals met</strong>. '
               "The goal column writes out each row's stated tolerance, marked ✓ met or ✗ "
               "missed; a row that states none shows &mdash;.</p>") if goals else ""
    rows = _claim_rows([c for c in CLAIMS if c.key not in SETUP_KEYS], summary)
    setup_rows = _claim_rows([c for c in CLAIMS if c.key in SETUP_KEYS], summary)
    links = "\n".join(f'<li><a href="{html.escape(p.name)}">{html.escape(_page_title(p))}</a>'
                      "</li>" for p in pages)
    sections = ", ".join(sorted(summary)) or "none"
    title = "valvelib report"
    paper_body = f"""<h1>valvelib: reproduction of "Flow control system design without flow
meter sensor"</h1>
{verdict}
<p class="note"><strong>All data in this report are simulated.</strong> The paper's raw data
and its Section 4 are not available, so documented virtual rigs (valve test bench, torque rig,
pipe loop, drive test) with seeded instrument noise stand in for the experiments. Their truths
are not members of the model families that are fitted to them (a non-logistic Cv curve, an F_L that
varies with opening, a shaft friction with seat, direction and load effects), and the fitting,
identification and control code sees only what the virtual instruments record.</p>
<h2>Notebooks</h2><ol>{links}</ol>
<h2>The paper's numbers beside the reproduction</h2>
<p>Each headline number is a statistic over seeds: every seed is another run of the whole chain
(Cv bench, torque rig, drive test, pipe loop), with other instrument units and other noise. The
reproduced column is the median, beside it the 95th percentile on the bad side: of the magnitude
for a signed error (marked |&middot;|), the 5th percentile for a fit quality such as R² (marked
p5); single values are of the reference seed or not random. Angles in mrad, flows in % of the
flow meter's reading; the deviation is the median minus the paper's value (and that difference
in % of it). The truth column says where the virtual rig's truth and the fitted or identified
model differ.</p>
<table><tr><th>where</th><th>quantity</th><th>paper</th><th>reproduced (median)</th>
<th>p95</th><th>deviation</th><th>goal</th><th>truth vs model</th><th>note</th></tr>
{rows}</table>
<h2>The test's set-up and unit conversions</h2>
<table><tr><th>where</th><th>quantity</th><th>paper</th><th>here</th>
<th>p95</th><th>deviation</th><th>goal</th><th>truth vs model</th><th>note</th></tr>
{setup_rows}</table>"""
    if valve is not None:
        title, body = _design_index(summary, valve)
        body = body.replace("{links}", links)
    else:
        body = paper_body
    page = f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{html.escape(title)}</title>
<meta name="viewport" content="width=device-width, initial-scale=1.0">
<style>body{{font-family:sans-serif;max-width:1200px;margin:2em auto;padding:0 1em}}
table{{border-collapse:collapse}}td,th{{border:1px solid #bbb;padding:4px 8px;
vertical-align:top}}th{{background:#eee}}
.gallery{{display:flex;flex-wrap:wrap;gap:12px;align-items:flex-start}}
figure.fig{{margin:0;width:460px}}figure.fig.wide{{width:100%}}
figure.fig img{{width:100%;height:auto;border:1px solid #ddd}}
figcaption{{font-size:14px;margin-top:4px}}.meta{{color:#666;font-size:12px}}
.note{{background:#fff6d5;padding:8px;border-left:4px solid #e0b000}}
.met{{color:#070}}.missed{{color:#c00;font-weight:bold}}.goals{{font-size:18px}}</style></head><body>
{body}
<p>Sections in <a href="summary.json">summary.json</a>: {html.escape(sections)}.</p>
<h2>Recorded runs</h2>{_run_list(out_dir)}
<h2>Figures</h2>{_gallery(out_dir, pages)}
</body></html>
"""
    index = out_dir / "index.html"
    index.write_text(page, encoding="utf-8")
    return index


def _clean(out_dir: Path) -> None:
    """Remove what a previous report wrote (keeps README.md, bench.json and _static)."""
    for name in ("figures", "runs"):
        shutil.rmtree(out_dir / name, ignore_errors=True)
    for f in list(out_dir.glob("*.html")) + [out_dir / "summary.json"]:
        if f.exists():
            f.unlink()


#: The notebooks of a valve's design report (``make report VALVE=...``): NN prefixes.
DESIGN_NOTEBOOKS = ("07",)


def valve_report_dir(out, valve) -> Path:
    """The folder of a valve's design report: ``<out>/<valve file stem>``."""
    return Path(out) / Path(valve).stem


def _report_line(bar, head: str, outcome: str) -> None:
    """End a notebook's line: after its head (no bar), or whole above the bar."""
    if bar.disable:
        print(outcome, flush=True)
    else:
        bar.write(f"{head} {outcome}", file=sys.stdout)


def build_report(notebooks="notebooks", out="reports", kernel="valvelib", only=None,
                 valve=None, progress=None) -> int:
    """Execute the notebooks into ``out`` and write its index (``make report``).

    With ``valve`` (a valve file), the design report of that valve: the notebooks of
    :data:`DESIGN_NOTEBOOKS`, their ``VALVE`` parameter set to the file (papermill), into
    :func:`valve_report_dir` with its own index, summary, figures and recordings.

    Parameters
    ----------
    notebooks : str or Path
        Folder of ``NN-*.ipynb``.
    out : str or Path
        Reports folder.
    kernel : str
        Jupyter kernel that runs this environment's interpreter.
    only : sequence of str, optional
        Notebook stems (or their NN prefixes) to run; the others' pages are kept.
    valve : str or Path, optional
        A valve file (TOML): build that valve's design report instead.
    progress : bool or None
        A progress bar over the notebooks (``tqdm``; None: on a terminal, off under CI,
        see :func:`valvelib.studies.montecarlo.progress_bar`). A line per notebook is
        printed either way.

    Returns
    -------
    int
        Exit status: 0, or 1 with one line on stderr (the failing notebook and cell, a
        missing kernel or MathJax).
    """
    nb_dir, out_dir = Path(notebooks), Path(out)
    notebooks = sorted(nb_dir.glob("[0-9][0-9]-*.ipynb"))
    parameters, design, workdir = None, None, None
    if valve is not None:
        valve = Path(valve).resolve()
        if not valve.is_file():
            print(f"valvelib report: error: valve file {valve.name} not found", file=sys.stderr)
            return 1
        out_dir = valve_report_dir(out, valve)
        notebooks = [n for n in notebooks if n.stem[:2] in DESIGN_NOTEBOOKS]
        # the page shows no local folder: a valve file of this checkout is named relative
        # to the notebooks' folder (where they run); any other runs in the valve file's
        # own folder and is named by its file name alone
        here = nb_dir.resolve()
        if os.path.commonpath([valve, here.parent]) == str(here.parent):
            parameters, workdir = {"VALVE": os.path.relpath(valve, here)}, None
        else:
            parameters, workdir = {"VALVE": valve.name}, valve.parent
        design = valve
    if only:
        notebooks = [n for n in notebooks if n.stem in only or n.stem[:2] in only]
    if not notebooks:
        print(f"valvelib report: error: no notebooks NN-*.ipynb in {nb_dir}", file=sys.stderr)
        return 1
    try:
        check_kernel(kernel)
        mathjax = mathjax_source()
    except RuntimeError as exc:
        print(f"valvelib report: error: {exc}", file=sys.stderr)
        return 1
    out_dir.mkdir(parents=True, exist_ok=True)
    if not only:
        _clean(out_dir)
    install_mathjax(out_dir, mathjax)
    from ..studies.montecarlo import progress_bar

    pages, t_all = [], time.perf_counter()
    # a bar on a terminal (off under CI); one line per notebook either way
    with progress_bar(len(notebooks), "report", progress=progress, unit="notebook",
                      file=sys.stdout) as bar:
        for i, nb in enumerate(notebooks, 1):
            head = f"[{i}/{len(notebooks)}] {nb.name} ..."
            if bar.disable:   # no bar: say which notebook runs before it runs
                print(head, end=" ", flush=True)
            else:
                bar.set_postfix_str(nb.name, refresh=True)
            t0 = time.perf_counter()
            try:
                pages.append(execute_notebook(nb, out_dir, kernel, parameters=parameters,
                                              workdir=workdir))
            except NotebookFailed as exc:
                _report_line(bar, head, "FAILED")
                print(f"valvelib report: error: {exc}", file=sys.stderr)
                return 1
            _report_line(bar, head, f"ok ({time.perf_counter() - t0:.1f} s)")
            bar.update(1)
    if only:
        pages = sorted(out_dir.glob("[0-9][0-9]-*.html"))
    index = write_index(out_dir, pages, valve=design)
    print(f"report: {len(notebooks)} notebooks in {time.perf_counter() - t_all:.1f} s -> {index}")
    return 0
