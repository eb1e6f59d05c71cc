"""Valve files: one valve installation described in TOML, read with ``tomllib``.

A valve file names the valve, gives its flow characteristic, the liquid and the pressure
meters, and optionally the actuator, the friction and the pipe loop around it. Only
``name``, ``[cv]`` and ``[fluid]`` are required; every other key has a default, the
paper's DN100 virtual valve as valvelib models it, its actuator and friction as its
datasheet gives them (:data:`~valvelib.models.datasheet.DN100_DATASHEET`: nominal values,
not one unit's truth; :data:`VALVE_FILE_KEYS` lists every key with its type, unit and
default; ``README.md`` prints the same table)::

    name = "Paper DN100 butterfly valve (virtual)"
    size_mm = 100
    fl = 0.62                 # before the first [table]: a top-level key

    [cv]
    model = "logistic"        # Eq. 2; or "table" (PCHIP through the points)
    a = 767.25
    b = 766.38
    x0 = 68.75
    p = 2.67

    [fluid]
    temperature_c = 20.0      # water; or specific_gravity (+ vapour_pressure_pa)

``[cv]`` is one of: ``model = "logistic"`` with ``a``, ``b``, ``x0``, ``p``;
``model = "logistic"`` with ``file`` (Eq. 2 fitted to that CSV, whose residuals become the
characteristic's uncertainty); ``model = "table"`` with ``file`` or with inline
``openings`` [%] and ``cvs`` [US Cv]. A ``file`` is a CSV of :mod:`valvelib.io.csv_readers`,
its path relative to the TOML file. ``fl`` is one value or a ``[fl]`` table of
``openings`` [%] and ``values`` [-], interpolated linearly (constant beyond its ends).
``[pipe]`` gives the valve's bore and the pipes before and after its reducers (IEC
60534-2-1 piping factors, :mod:`valvelib.models.piping`); ``[fluid].viscosity_pa_s`` the
liquid's viscosity (the Reynolds factor).

Every problem (TOML syntax, an unknown key, a missing required key, a wrong type, a value
out of range, a CSV that cannot be read) raises one :class:`ValveFileError` whose message
names the file, the key path (``[cv].p``) and what is expected.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from fluids.control_valve import rho0 as fluids_rho0

from ..core.validate import check_magnitude, check_path_like
from ..models.cv import BUTTERFLY_FL, WATER_PC, CvCharacteristic
from ..models.datasheet import DN100_DATASHEET
from ..models.fitted_cv import CvFit, cv_model, cv_model_names
from ..models.instruments import Instrument, pressure_meter
from ..models.logistic import LogisticCv
from ..models.piping import BUTTERFLY_FD, Piping
from ..models.tabulated import TabulatedCv
from ..models.water import water_properties
from .csv_readers import CsvFormatError, CvData, read_cv_csv

__all__ = ["ValveFileError", "ValveSpec", "load_valve", "VALVE_FILE_KEYS", "PIPE_LOOP_DEFAULTS",
           "MIN_SPAN_PA", "MIN_DP_SPAN_PA", "MAX_ACCURACY"]

_INF = math.inf
#: Density of water at 15 °C, the ρ₀ of IEC 60534-2-1's specific gravity [kg/m³].
_RHO0 = float(fluids_rho0)
#: Plausibility of the pressure meters: the smallest span [Pa] and the largest accuracy
#: class [fraction of span] a valve file may give (beyond them, likely a unit mistake).
MIN_SPAN_PA = 10e3
MAX_ACCURACY = 0.05
#: The smallest span of a differential-pressure transmitter a valve file may give [Pa]
#: (draft-range transmitters span a few hundred Pa; below this, likely a unit mistake).
MIN_DP_SPAN_PA = 20.0


class ValveFileError(ValueError):
    """A valve file that cannot be used; the message names the file and the key path."""


@dataclass(frozen=True)
class _Key:
    kind: str            # number | integer | string | path | choice | array
    unit: str = "-"
    lo: float = -_INF
    hi: float = _INF
    lo_open: bool = False
    default: object = None
    default_text: str = ""
    doc: str = ""
    choices: tuple = ()
    hint: str = ""

    def expected(self) -> str:
        if self.kind == "choice":
            return " or ".join(f'"{c}"' for c in self.choices)
        if self.kind == "cv_model":
            return (" or ".join(f'"{c}"' for c in cv_model_names())
                    + " (a registered Cv model: valvelib.models.fitted_cv.register_cv_model "
                      "adds one)")
        if self.kind == "parameters":
            return "a table of numbers, one per parameter of the model"
        if self.kind == "string":
            return "a string"
        if self.kind == "path":
            return "a file path (relative to the valve file)"
        what = {"number": "a number", "integer": "an integer",
                "array": "an array of numbers"}[self.kind]
        if self.lo > -_INF and self.hi < _INF:
            rng = f" in {'(' if self.lo_open else '['}{self.lo:g}, {self.hi:g}]"
        elif self.lo > -_INF:
            rng = f" {'>' if self.lo_open else '>='} {self.lo:g}"
        else:
            rng = ""
        unit = f" [{self.unit}]" if self.unit not in ("-", "") else ""
        return f"{what}{rng}{unit}"


#: Defaults of ``[actuator]`` and ``[friction]``: the DN100 datasheet's nominal values.
_ACT = {name: getattr(DN100_DATASHEET, name)
        for name in ("inertia", "torque_limit", "drive_time_constant", "damping")}
_PM = pressure_meter()

#: Defaults of ``[pipe_loop]``: the virtual DN100 pipe loop of valvelib.rigs.pipe_loop
#: (pump, 40 m + 60 m of DN100 steel pipe, expansion tank at 250 kPa gauge) [SI].
PIPE_LOOP_DEFAULTS = {
    "pump_shutoff_head": 18.0, "pump_head_coefficient": 5600.0, "roughness": 4.5e-5,
    "upstream_length": 40.0, "upstream_k": 4.0, "downstream_length": 60.0,
    "downstream_k": 6.0, "static_pressure": 250e3, "static_lift": 0.0,
}

_TOP = {
    "name": _Key("string", doc="what the valve is (required)"),
    "size_mm": _Key("number", "mm", 0.0, lo_open=True, default=100.0, default_text="100",
                    doc="nominal size DN"),
    "source": _Key("string", default="", default_text='""', doc="where the data come from"),
    "fl": _Key("number", "-", 0.0, 1.0, lo_open=True, default=BUTTERFLY_FL,
               default_text=f"{BUTTERFLY_FL}",
               doc="liquid pressure-recovery factor F_L (IEC 60534-2-1), one value or a "
                   "[fl] table; default the IEC typical value of a swing-through butterfly "
                   "disk at 70°",
               hint="for F_L varying with opening write a [fl] table with openings = [...] "
                    "[%] and values = [...] [-]"),
    "fd": _Key("number", "-", 0.0, 1.0, lo_open=True, default=BUTTERFLY_FD,
               default_text=f"{BUTTERFLY_FD}",
               doc="valve style modifier F_d (IEC 60534-2-1), for the Reynolds factor F_R "
                   "with a [fluid].viscosity_pa_s; default the IEC typical value of a "
                   "swing-through butterfly disk at 70°"),
}
_SECTIONS = {
    "cv": {
        "model": _Key("cv_model",
                      doc='"logistic" (Eq. 2), "table" (PCHIP through the points) or any '
                          "registered Cv model (valvelib.models.fitted_cv.CV_MODELS); "
                          "required"),
        "a": _Key("number", "US Cv", 0.0, lo_open=True, doc="Eq. 2 upper asymptote"),
        "b": _Key("number", "US Cv", 0.0, lo_open=True, doc="Eq. 2 span (b <= a)"),
        "x0": _Key("number", "%", 0.0, lo_open=True, doc="Eq. 2 inflection opening"),
        "p": _Key("number", "-", 0.0, lo_open=True, doc="Eq. 2 steepness"),
        "parameters": _Key("parameters", doc="another registered model: its parameters by "
                                             "name (e.g. {cv_max = 650, rangeability = 50})"),
        "file": _Key("path", doc="CSV of Cv points (a fitted model, logistic included: fitted; "
                                 "table: interpolated, with the closed point Cv(0) = 0 added, "
                                 "and noted, when the table starts above 0 %)"),
        "openings": _Key("array", "%", 0.0, 100.0, doc="inline points: openings"),
        "cvs": _Key("array", "US Cv", 0.0, doc="inline points: Cv at those openings"),
        "weighting": _Key("choice", choices=("absolute", "relative"), default="absolute",
                          default_text='"absolute"',
                          doc="a model fitted to points: least squares on Cv or on "
                              "Cv/reading"),
        "uncertainty": _Key("number", "fraction of reading", 0.0, 1.0, default=0.0,
                            default_text="0 (+ the fit's residuals for a fitted model)",
                            doc="relative uncertainty of the characteristic's Cv"),
        "source": _Key("string", default="", default_text="the CSV's comments",
                       doc="citation of the characteristic (a table keeps it)"),
    },
    "fl": {
        "openings": _Key("array", "%", 0.0, 100.0, doc="openings of the F_L table"),
        "values": _Key("array", "-", 0.0, 1.0, lo_open=True, doc="F_L at those openings"),
    },
    "fluid": {
        "temperature_c": _Key("number", "°C", 0.0, 100.0,
                              doc="water at this temperature (IAPWS tables of "
                                  "valvelib.models.water); or specific_gravity"),
        "specific_gravity": _Key("number", "-", 0.0, lo_open=True,
                                 doc="G of another liquid (relative to water at 15.6 °C)"),
        "vapour_pressure_pa": _Key("number", "Pa", 0.0, default=0.0, default_text="0",
                                   doc="with specific_gravity: vapour pressure for the "
                                       "choked-flow limit"),
        "critical_pressure_pa": _Key("number", "Pa", 0.0, lo_open=True, default=WATER_PC,
                                     default_text="22.064e6 (water)",
                                     doc="with specific_gravity: critical pressure (F_F)"),
        "name": _Key("string", default="", default_text='"water" or ""',
                     doc="name of the liquid"),
        "viscosity_pa_s": _Key("number", "Pa·s", 0.0, lo_open=True, default=None,
                               default_text="none (F_R = 1)",
                               doc="dynamic viscosity of the liquid: the soft meter applies "
                                   "the Reynolds factor F_R (IEC 60534-2-1; below 1 only "
                                   "where the valve Reynolds number is under 10 000)"),
    },
    "pipe": {
        "valve_diameter_mm": _Key("number", "mm", 0.0, lo_open=True, default=None,
                                  default_text="size_mm",
                                  doc="inner diameter of the valve's bore, d of IEC 60534-2-1"),
        "upstream_diameter_mm": _Key("number", "mm", 0.0, lo_open=True, default=None,
                                     default_text="valve_diameter_mm",
                                     doc="inner diameter of the pipe before the inlet reducer "
                                         "(D1); another than the valve's: F_P and F_LP apply"),
        "downstream_diameter_mm": _Key("number", "mm", 0.0, lo_open=True, default=None,
                                       default_text="valve_diameter_mm",
                                       doc="inner diameter of the pipe after the outlet "
                                           "expander (D2); another than the valve's: F_P "
                                           "applies"),
    },
    "pressure_meters": {
        "name": _Key("string", default=_PM.name, default_text=f'"{_PM.name}"',
                     doc="model of the two (identical) gauge pressure meters"),
        "span_lo_pa": _Key("number", "Pa", default=0.0, default_text="0",
                           doc="lower range value"),
        "span_hi_pa": _Key("number", "Pa", default=_PM.span_hi, default_text="500e3",
                           doc="upper range value (the span must be >= 10 kPa: a "
                               "smaller one is a unit mistake)"),
        "accuracy": _Key("number", "fraction of span", 0.0, MAX_ACCURACY, lo_open=True,
                         default=_PM.accuracy, default_text=f"{_PM.accuracy}",
                         doc="accuracy class (a fraction: 0.0025 is ±0.25 %)",
                         hint="a fraction of span, e.g. 0.0025 for ±0.25 % (a percentage "
                              "typed as a fraction?)"),
        "noise_std_pa": _Key("number", "Pa", 0.0, default=None,
                             default_text="0.02 % of span",
                             doc="standard deviation of one reading's noise"),
        "resolution_pa": _Key("number", "Pa", 0.0, default=None,
                              default_text="span / 2^16",
                              doc="quantisation step; or resolution_bits"),
        "resolution_bits": _Key("integer", "bit", 1.0, 32.0, default=None,
                                default_text="16", doc="converter bits over the span"),
        "sample_rate_hz": _Key("number", "Hz", 0.0, lo_open=True, default=_PM.sample_rate,
                               default_text=f"{_PM.sample_rate:g}", doc="output rate"),
        "atmospheric_pressure_pa": _Key("number", "Pa", 0.0, lo_open=True, default=101325.0,
                                        default_text="101325",
                                        doc="ambient pressure: gauge + this = absolute"),
    },
    "dp_meter": {
        "name": _Key("string", default=None, default_text="as [pressure_meters]",
                     doc="model of the differential-pressure transmitter of a log's dp_pa "
                         "(without this table: one meter of the [pressure_meters] "
                         "datasheet)"),
        "span_lo_pa": _Key("number", "Pa", default=None, default_text="as [pressure_meters]",
                           doc="lower range value of the Δp transmitter"),
        "span_hi_pa": _Key("number", "Pa", default=None, default_text="as [pressure_meters]",
                           doc=f"upper range value (the span must be >= {MIN_DP_SPAN_PA:g} Pa)"),
        "accuracy": _Key("number", "fraction of span", 0.0, MAX_ACCURACY, lo_open=True,
                         default=None, default_text="as [pressure_meters]",
                         doc="accuracy class of the Δp transmitter",
                         hint="a fraction of span, e.g. 0.00075 for ±0.075 % (a percentage "
                              "typed as a fraction?)"),
        "noise_std_pa": _Key("number", "Pa", 0.0, default=None,
                             default_text="0.02 % of its span",
                             doc="standard deviation of one Δp reading's noise"),
        "resolution_pa": _Key("number", "Pa", 0.0, default=None,
                              default_text="its span / 2^16",
                              doc="quantisation step of Δp; or resolution_bits"),
        "resolution_bits": _Key("integer", "bit", 1.0, 32.0, default=None,
                                default_text="16", doc="converter bits over its span"),
    },
    "actuator": {
        "inertia_kg_m2": _Key("number", "kg·m²", 0.0, lo_open=True,
                              default=_ACT["inertia"], default_text=f"{_ACT['inertia']:g}",
                              doc="everything turning with the shaft, at the shaft"),
        "torque_limit_nm": _Key("number", "N·m", 0.0, lo_open=True,
                                default=_ACT["torque_limit"],
                                default_text=f"{_ACT['torque_limit']:g}",
                                doc="saturation of the drive's torque"),
        "drive_time_constant_s": _Key("number", "s", 0.0, lo_open=True,
                                      default=_ACT["drive_time_constant"],
                                      default_text=f"{_ACT['drive_time_constant']:g}",
                                      doc="first-order lag of the drive's torque loop"),
        "damping_nm_s_per_rad": _Key("number", "N·m·s/rad", 0.0, default=_ACT["damping"],
                                     default_text=f"{_ACT['damping']:g}",
                                     doc="viscous damping of drive and gearbox"),
        "disk_diameter_m": _Key("number", "m", 0.0, lo_open=True, default=None,
                                default_text="size_mm / 1000",
                                doc="disk diameter (hydrodynamic torque)"),
    },
    "friction": {
        "log": _Key("path", doc="torque log CSV of the valve (time_s, angle_rad, torque_nm): "
                                "its friction is identified from it"),
        "torque_bandwidth_hz": _Key("number", "Hz", 0.0, lo_open=True, default=None,
                                    default_text="not modelled",
                                    doc="with log: corner of the torque channel's "
                                        "first-order filter (its datasheet)"),
        "breakaway_nm": _Key("number", "N·m", 0.0, lo_open=True,
                             default=DN100_DATASHEET.breakaway_torque,
                             default_text=f"{DN100_DATASHEET.breakaway_torque:g}",
                             doc="datasheet break-away torque F_s"),
        "running_nm": _Key("number", "N·m", 0.0, lo_open=True,
                           default=DN100_DATASHEET.running_torque,
                           default_text=f"{DN100_DATASHEET.running_torque:g}",
                           doc="datasheet running torque F_c (<= breakaway_nm)"),
    },
    "pipe_loop": {
        "pump_shutoff_head_m": _Key("number", "m", 0.0, lo_open=True, default=18.0,
                                    default_text="18", doc="pump head at zero flow"),
        "pump_head_coefficient_s2_per_m5": _Key("number", "m/(m³/s)²", 0.0, default=5600.0,
                                                default_text="5600",
                                                doc="k_p of H = H0 − k_p·Q²"),
        "pipe_diameter_m": _Key("number", "m", 0.0, lo_open=True, default=None,
                                default_text="size_mm / 1000", doc="inner pipe diameter"),
        "roughness_m": _Key("number", "m", 0.0, default=4.5e-5, default_text="4.5e-5",
                            doc="wall roughness"),
        "upstream_length_m": _Key("number", "m", 0.0, lo_open=True, default=40.0,
                                  default_text="40", doc="pipe from pump to valve"),
        "upstream_k": _Key("number", "-", 0.0, default=4.0, default_text="4",
                           doc="minor losses upstream"),
        "downstream_length_m": _Key("number", "m", 0.0, lo_open=True, default=60.0,
                                    default_text="60", doc="pipe from valve to tank"),
        "downstream_k": _Key("number", "-", 0.0, default=6.0, default_text="6",
                             doc="minor losses downstream"),
        "static_pressure_pa": _Key("number", "Pa", 0.0, default=250e3, default_text="250e3",
                                   doc="gauge pressure at the pump suction"),
        "static_lift_pa": _Key("number", "Pa", 0.0, default=0.0, default_text="0",
                               doc="return tank above the suction tank"),
    },
}
_REQUIRED_SECTIONS = ("cv", "fluid")
_PIPE_NAMES = {
    "pump_shutoff_head_m": "pump_shutoff_head",
    "pump_head_coefficient_s2_per_m5": "pump_head_coefficient",
    "pipe_diameter_m": "pipe_diameter", "roughness_m": "roughness",
    "upstream_length_m": "upstream_length", "upstream_k": "upstream_k",
    "downstream_length_m": "downstream_length", "downstream_k": "downstream_k",
    "static_pressure_pa": "static_pressure", "static_lift_pa": "static_lift",
}
_ACT_NAMES = {"inertia_kg_m2": "inertia", "torque_limit_nm": "torque_limit",
              "drive_time_constant_s": "drive_time_constant",
              "damping_nm_s_per_rad": "damping", "disk_diameter_m": "disk_diameter"}


def _rows():
    rows = []
    for key, spec in _TOP.items():
        rows.append((key, spec))
    for section, keys in _SECTIONS.items():
        for key, spec in keys.items():
            rows.append((f"[{section}].{key}", spec))
    return tuple(rows)


#: Every key of a valve file: (key path, type with range and unit, default, meaning).
VALVE_FILE_KEYS = tuple(
    (path, spec.expected(), spec.default_text or ("required" if path in ("name",
     "[cv].model") else "-"), spec.doc) for path, spec in _rows())


class _Reader:
    """Checks one parsed TOML document; every error names ``path`` and the key."""

    def __init__(self, path: Path):
        self.path = path

    def fail(self, key: str, message: str):
        raise ValveFileError(f"{self.path}: {key}: {message}")

    def value(self, key_path: str, spec: _Key, raw):
        if spec.kind == "parameters":
            if not isinstance(raw, dict) or not raw:
                self.fail(key_path, f"expected {spec.expected()} (got {raw!r})")
            return {k: self._number(f"{key_path}.{k}", _Key("number"), v)
                    for k, v in raw.items()}
        if spec.kind in ("string", "path", "choice", "cv_model"):
            if not isinstance(raw, str):
                self.fail(key_path, f"expected {spec.expected()} (got {raw!r})")
            if spec.kind == "choice" and raw not in spec.choices:
                self.fail(key_path, f"expected {spec.expected()} (got {raw!r})")
            if spec.kind == "cv_model" and raw not in cv_model_names():
                self.fail(key_path, f"expected {spec.expected()} (got {raw!r})")
            if spec.kind == "path":
                target = (self.path.parent / raw)
                if not target.is_file():
                    self.fail(key_path, f"file not found: {target}")
                return target
            return raw
        if spec.kind == "array":
            if not isinstance(raw, list) or not raw:
                self.fail(key_path, f"expected {spec.expected()} (got {raw!r})")
            return np.array([self._number(f"{key_path}[{i}]", spec, v)
                             for i, v in enumerate(raw)], dtype=float)
        if spec.kind == "integer":
            if isinstance(raw, bool) or not isinstance(raw, int):
                self.fail(key_path, f"expected {spec.expected()} (got {raw!r})")
            return int(self._number(key_path, spec, raw))
        return self._number(key_path, spec, raw)

    def _number(self, key_path, spec, raw):
        if isinstance(raw, bool) or not isinstance(raw, (int, float)):
            self.fail(key_path, f"expected {spec.expected()} (got {raw!r})")
        v = float(raw)
        ok = math.isfinite(v) and (v > spec.lo if spec.lo_open else v >= spec.lo) \
            and v <= spec.hi
        if not ok:
            hint = f"; {spec.hint}" if spec.hint else ""
            self.fail(key_path, f"expected {spec.expected()} (got {raw!r}){hint}")
        too_large = check_magnitude(v)
        if too_large is not None:
            self.fail(key_path, f"{raw!r} is {too_large}")
        return v

    def table(self, section: str, raw) -> dict:
        if not isinstance(raw, dict):
            self.fail(f"[{section}]", f"expected a table [{section}] (got {raw!r})")
        keys = _SECTIONS[section]
        out = {}
        for key, value in raw.items():
            if key not in keys:
                self.fail(f"[{section}].{key}",
                          f"unknown key (expected one of: {', '.join(keys)})")
            out[key] = self.value(f"[{section}].{key}", keys[key], value)
        return out


@dataclass(frozen=True, eq=False)
class ValveSpec:
    """One valve installation read from a valve file (:func:`load_valve`).

    Attributes
    ----------
    path : pathlib.Path
        The valve file.
    name : str
        What the valve is.
    size_mm : float
        Nominal size [mm].
    source : str
        Where the data come from.
    cv_model : str
        Name of the characteristic's model (``"logistic"``, ``"table"`` or another
        registered one, :data:`valvelib.models.fitted_cv.CV_MODELS`).
    cv_uncertainty : float
        Relative uncertainty of Cv stated in the file [fraction of reading].
    cv_source : str
        Citation of the characteristic (``[cv].source``, else the CSV's comments).
    cv_fit : CvFit or None
        The fit when a fitted model (Eq. 2 included) is fitted to points (``[cv].file`` or
        inline ``openings`` and ``cvs``).
    cv_data : CvData or None
        The CSV points of ``[cv].file``.
    fl_openings, fl_values : numpy.ndarray
        The F_L table [%], [-] (one point for a single value).
    temperature_c : float or None
        Water temperature [°C], or None for another liquid.
    meters : dict
        The pressure meters' datasheet (keys of ``[pressure_meters]``, defaults filled).
    dp_meters : dict or None
        The differential-pressure transmitter's datasheet (keys of ``[dp_meter]``,
        defaults filled), or None when the file has no ``[dp_meter]``.
    actuator_keys : tuple of str
        The keys the file gives in ``[actuator]`` (empty: every value is the default).
    notes : tuple of str
        What reading the file added or assumed (e.g. the closed point of a Cv table).
    piping : Piping or None
        The valve's fittings from ``[pipe]`` (None: a line-size valve, F_P = 1).
    viscosity : float or None
        Dynamic viscosity of the liquid [Pa·s] (None: F_R = 1).
    fd : float
        Valve style modifier F_d [-].
    """

    path: Path
    name: str
    size_mm: float
    source: str
    cv_model: str
    cv_uncertainty: float
    fl_openings: np.ndarray
    fl_values: np.ndarray
    temperature_c: float | None
    fluid_name: str
    meters: dict
    cv_source: str = ""
    cv_fit: CvFit | None = None
    cv_data: CvData | None = None
    actuator_keys: tuple = ()
    notes: tuple = ()
    piping: Piping | None = None
    viscosity: float | None = None
    fd: float = BUTTERFLY_FD
    dp_meters: dict | None = None
    _characteristic: CvCharacteristic = dataclasses.field(default=None, repr=False)
    _fluid: dict = dataclasses.field(default=None, repr=False)
    _actuator: dict = dataclasses.field(default=None, repr=False)
    _friction: dict = dataclasses.field(default=None, repr=False)
    _pipe_loop: dict = dataclasses.field(default=None, repr=False)

    # ------------------------------------------------------------------ the valve
    def characteristic(self) -> CvCharacteristic:
        """The valve's Cv characteristic [US Cv]: a :class:`LogisticCv`, a :class:`TabulatedCv`
        or the registered model the file names."""
        return self._characteristic

    def cv_residual_envelope(self) -> tuple[np.ndarray, np.ndarray]:
        """Openings [%] and |data − curve| there [US Cv] of a fitted logistic (else empty).

        At an opening with several points the largest residual is kept.
        """
        if self.cv_fit is None:
            return np.empty(0), np.empty(0)
        x, inverse = np.unique(self.cv_fit.opening, return_inverse=True)
        r = np.zeros(x.size)
        np.maximum.at(r, inverse, np.abs(self.cv_fit.residuals))
        return x, r

    def cv_error(self, opening):
        """Uncertainty of the characteristic's Cv at ``opening`` [US Cv].

        ``uncertainty · Cv(x)`` plus, for a logistic fitted to a CSV, the fit's
        |residual| interpolated linearly between the fitted openings.

        Parameters
        ----------
        opening : float or array_like
            Opening [% of travel], 0-100.
        """
        x = np.asarray(opening, dtype=float)
        err = self.cv_uncertainty * np.asarray(self._characteristic.cv(x), dtype=float)
        rx, rr = self.cv_residual_envelope()
        if rx.size:
            err = err + np.interp(x, rx, rr)
        return err if err.ndim else float(err)

    def fl(self, opening=None):
        """Liquid pressure-recovery factor F_L [-] at ``opening`` [%] (linear in the table).

        With no opening: the single value, or the table's value at 100 %.
        """
        x = 100.0 if opening is None else np.asarray(opening, dtype=float)
        out = np.interp(x, self.fl_openings, self.fl_values)
        return out if np.ndim(out) else float(out)

    # ------------------------------------------------------------------ the fluid
    @property
    def is_water(self) -> bool:
        """True when ``[fluid]`` gives a water temperature (properties from IAPWS)."""
        return self.temperature_c is not None

    def _water(self, temperature_c):
        t = self.temperature_c if temperature_c is None else float(temperature_c)
        if not (0.0 <= t <= 100.0):
            raise ValueError(f"temperature_c must be within [0, 100] °C (got {t})")
        return water_properties(t + 273.15)

    def specific_gravity(self, temperature_c: float | None = None) -> float:
        """Specific gravity G of the liquid [-] (water: at ``temperature_c`` [°C] if given).

        Raises
        ------
        ValueError
            A temperature for a liquid given by its specific gravity, or one outside
            0-100 °C.
        """
        if self.is_water:
            return self._water(temperature_c).specific_gravity
        if temperature_c is not None:
            raise ValueError("temperature_c applies only to water ([fluid].temperature_c); "
                             f"{self.path} gives [fluid].specific_gravity")
        return self._fluid["specific_gravity"]

    def vapour_pressure(self, temperature_c: float | None = None) -> float:
        """Vapour pressure of the liquid [Pa] (water: IAPWS-IF97 at ``temperature_c`` [°C])."""
        if self.is_water:
            return self._water(temperature_c).vapour_pressure
        if temperature_c is not None:
            raise ValueError("temperature_c applies only to water ([fluid].temperature_c); "
                             f"{self.path} gives [fluid].specific_gravity")
        return self._fluid["vapour_pressure_pa"]

    def kinematic_viscosity(self, temperature_c: float | None = None) -> float | None:
        """ν = μ/ρ of the liquid [m²/s] (ρ = G·ρ₀, ρ₀ of water at 15 °C), or None without a
        ``[fluid].viscosity_pa_s``."""
        if self.viscosity is None:
            return None
        return self.viscosity / (self.specific_gravity(temperature_c) * _RHO0)

    @property
    def critical_pressure(self) -> float:
        """Critical pressure of the liquid [Pa] (water: 22.064 MPa), for F_F."""
        return self._fluid["critical_pressure_pa"]

    # ------------------------------------------------------------------ meters
    @property
    def atmospheric_pressure(self) -> float:
        """Ambient pressure [Pa]: a gauge reading plus this is absolute."""
        return self.meters["atmospheric_pressure_pa"]

    def pressure_meter(self) -> Instrument:
        """The pressure meters' datasheet as an ideal :class:`Instrument` (gauge, [Pa])."""
        m = self.meters
        return Instrument(name=m["name"], unit="Pa", span_lo=m["span_lo_pa"],
                          span_hi=m["span_hi_pa"], accuracy=m["accuracy"],
                          accuracy_basis="span", noise_std=m["noise_std_pa"],
                          resolution=m["resolution_pa"], sample_rate=m["sample_rate_hz"])

    def dp_meter(self) -> Instrument:
        """The differential-pressure transmitter of a log's ``dp_pa`` as an ideal
        :class:`Instrument` [Pa]: ``[dp_meter]``, or without it one meter of the
        ``[pressure_meters]`` datasheet."""
        if self.dp_meters is None:
            return self.pressure_meter()
        m = self.dp_meters
        return Instrument(name=m["name"], unit="Pa", span_lo=m["span_lo_pa"],
                          span_hi=m["span_hi_pa"], accuracy=m["accuracy"],
                          accuracy_basis="span", noise_std=m["noise_std_pa"],
                          resolution=m["resolution_pa"],
                          sample_rate=self.meters["sample_rate_hz"])

    # ------------------------------------------------------------------ the rest
    def actuator_params(self) -> dict:
        """Keyword arguments of :class:`~valvelib.models.actuator.ValveActuator` [SI]:
        ``inertia``, ``torque_limit``, ``drive_time_constant``, ``damping``,
        ``disk_diameter``."""
        return dict(self._actuator)

    def friction_params(self) -> dict:
        """``{"log": Path, "torque_bandwidth": Hz or None}`` of a torque log, or
        ``{"log": None, "fs": ..., "fc": ...}``: the datasheet break-away and running
        torques [N·m] (LuGre's F_s and F_c)."""
        return dict(self._friction)

    def pipe_loop_params(self) -> dict:
        """Keyword arguments of the pipe loop (``valvelib.rigs.pipe_loop.PipeLoop``) [SI]:
        ``pump_shutoff_head`` [m], ``pump_head_coefficient`` [m/(m³/s)²],
        ``pipe_diameter``, ``roughness``, ``upstream_length``, ``downstream_length`` [m],
        ``upstream_k``, ``downstream_k`` [-], ``static_pressure``, ``static_lift`` [Pa]."""
        return dict(self._pipe_loop)

    def as_dict(self) -> dict:
        """JSON-able summary of the valve (characteristic, F_L, fluid, meters)."""
        return {
            "path": str(self.path), "name": self.name, "size_mm": self.size_mm,
            "source": self.source, "cv": self._characteristic.as_dict(),
            "cv_uncertainty": self.cv_uncertainty,
            "fl": {"openings": self.fl_openings.tolist(), "values": self.fl_values.tolist()},
            "fluid": {"temperature_c": self.temperature_c,
                      "specific_gravity": self.specific_gravity(),
                      "vapour_pressure_pa": self.vapour_pressure(),
                      "critical_pressure_pa": self.critical_pressure},
            "pressure_meters": dict(self.meters),
            "dp_meter": None if self.dp_meters is None else dict(self.dp_meters),
            "actuator": self.actuator_params(),
            "friction": {k: (str(v) if isinstance(v, Path) else v)
                         for k, v in self._friction.items()},
            "pipe_loop": self.pipe_loop_params(),
            "actuator_keys": list(self.actuator_keys), "notes": list(self.notes),
            "pipe": None if self.piping is None else self.piping.as_dict(),
            "viscosity_pa_s": self.viscosity, "fd": self.fd,
        }


def load_valve(path) -> ValveSpec:
    """Read and check a valve file (TOML; see the module docstring and :data:`VALVE_FILE_KEYS`).

    Parameters
    ----------
    path : str or pathlib.Path
        The valve file.

    Returns
    -------
    ValveSpec

    Raises
    ------
    ValveFileError
        Any problem with the file, as one line naming the file and the key path.
    TypeError
        If ``path`` is not a ``str`` or an ``os.PathLike``.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> f = pathlib.Path(tempfile.mkdtemp()) / "v.toml"
    >>> _ = f.write_text('name = "demo"\\n[cv]\\nmodel = "logistic"\\na = 767.25\\n'
    ...                  'b = 766.38\\nx0 = 68.75\\np = 2.67\\n[fluid]\\ntemperature_c = 20\\n')
    >>> valve = load_valve(f)
    >>> round(float(valve.characteristic().cv(50.0)), 2), valve.fl()
    (230.31, 0.62)
    """
    path = check_path_like(path, "path", "valve file (TOML)")
    r = _Reader(path)
    try:
        with open(path, "rb") as fh:
            doc = tomllib.load(fh)
    except FileNotFoundError:
        raise ValveFileError(f"{path}: no such valve file") from None
    except OSError as exc:
        raise ValveFileError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ValveFileError(f"{path}: not valid TOML: {exc}") from None

    allowed = list(_TOP) + [k for k in _SECTIONS if k != "fl"]
    for key in doc:
        if key not in _TOP and key not in _SECTIONS:
            r.fail(key, f"unknown key (expected one of: {', '.join(allowed)})")
    if "name" not in doc:
        r.fail("name", "missing (required: a string naming the valve)")
    for section in _REQUIRED_SECTIONS:
        if section not in doc:
            r.fail(f"[{section}]", "missing (required table; see VALVE_FILE_KEYS)")

    name = r.value("name", _TOP["name"], doc["name"])
    size_mm = r.value("size_mm", _TOP["size_mm"], doc.get("size_mm", 100.0))
    source = r.value("source", _TOP["source"], doc.get("source", ""))
    fl_x, fl_v = _fl(r, doc.get("fl", BUTTERFLY_FL))
    fd = r.value("fd", _TOP["fd"], doc.get("fd", BUTTERFLY_FD))
    cv = _cv(r, r.table("cv", doc["cv"]))
    fluid, temperature_c, fluid_name = _fluid(r, r.table("fluid", doc["fluid"]))
    meters = _meters(r, r.table("pressure_meters", doc.get("pressure_meters", {})))
    dp_meters = (_meters(r, r.table("dp_meter", doc["dp_meter"]), "dp_meter",
                         MIN_DP_SPAN_PA, base=meters) if "dp_meter" in doc else None)
    act = r.table("actuator", doc.get("actuator", {}))
    actuator = {_ACT_NAMES[k]: act.get(k, _SECTIONS["actuator"][k].default)
                for k in _ACT_NAMES}
    if actuator["disk_diameter"] is None:
        actuator["disk_diameter"] = size_mm / 1000.0
    friction = _friction(r, r.table("friction", doc.get("friction", {})))
    pipe = r.table("pipe_loop", doc.get("pipe_loop", {}))
    pipe_loop = {_PIPE_NAMES[k]: pipe.get(k, _SECTIONS["pipe_loop"][k].default)
                 for k in _PIPE_NAMES}
    if pipe_loop["pipe_diameter"] is None:
        pipe_loop["pipe_diameter"] = size_mm / 1000.0
    piping = _piping(r, r.table("pipe", doc.get("pipe", {})), size_mm)
    viscosity = fluid.pop("viscosity_pa_s")

    return ValveSpec(
        path=path, name=name, size_mm=size_mm, source=source, cv_model=cv["model"],
        cv_uncertainty=cv["uncertainty"], cv_source=cv["source"], fl_openings=fl_x, fl_values=fl_v,
        temperature_c=temperature_c, fluid_name=fluid_name, meters=meters,
        cv_fit=cv["fit"], cv_data=cv["data"], actuator_keys=tuple(act),
        notes=tuple(cv["notes"]), piping=piping, viscosity=viscosity, fd=fd,
        dp_meters=dp_meters, _characteristic=cv["characteristic"],
        _fluid=fluid, _actuator=actuator, _friction=friction, _pipe_loop=pipe_loop)


def _fl(r: _Reader, raw):
    if isinstance(raw, dict):
        t = r.table("fl", raw)
        for key in ("openings", "values"):
            if key not in t:
                r.fail(f"[fl].{key}", "missing (an F_L table needs openings [%] and "
                                      "values [-] of equal length)")
        x, v = t["openings"], t["values"]
        if x.size != v.size:
            r.fail("[fl].values", f"expected {x.size} values, one per opening (got {v.size})")
        if np.any(np.diff(x) <= 0):
            r.fail("[fl].openings", "expected strictly increasing openings [%]")
        return x, v
    if isinstance(raw, list):
        r.fail("fl", f"expected one number in (0, 1] (got {raw!r}); for F_L varying with "
                     "opening write a [fl] table with openings = [...] [%] and "
                     "values = [...] [-]")
    value = r.value("fl", _TOP["fl"], raw)
    return np.array([100.0]), np.array([value])


def _cv(r: _Reader, t: dict) -> dict:
    if "model" not in t:
        r.fail("[cv].model", 'missing (expected "logistic" (Eq. 2), "table" or another '
                             "registered Cv model)")
    model = t["model"]
    cls = cv_model(model)
    params = [k for k in ("a", "b", "x0", "p") if k in t]
    inline = [k for k in ("openings", "cvs") if k in t]
    uncertainty = t.get("uncertainty", 0.0)
    out = {"model": model, "uncertainty": uncertainty, "fit": None, "data": None,
           "source": "", "notes": []}
    data = None
    if "file" in t:
        try:
            data = read_cv_csv(t["file"])
        except CsvFormatError as exc:
            r.fail("[cv].file", str(exc))
        out["data"] = data
    source = t.get("source", data.source if data is not None else "")
    out["source"] = source
    if "file" in t and inline:
        r.fail(f"[cv].{inline[0]}", "give either file or openings and cvs, not both")
    if params and model != "logistic":
        r.fail(f"[cv].{params[0]}", 'only for model = "logistic"')
    if "parameters" in t and model in ("logistic", "table"):
        r.fail("[cv].parameters", f'not for model = "{model}" (a logistic takes a, b, x0, '
                                  "p; a table its points)")
    if len(inline) == 1:
        missing = "cvs" if inline[0] == "openings" else "openings"
        r.fail(f"[cv].{missing}", "missing (points need openings [%] and cvs [US Cv] of "
                                  "equal length)")
    if len(inline) == 2 and t["openings"].size != t["cvs"].size:
        r.fail("[cv].cvs", f"expected {t['openings'].size} values, one per opening "
                           f"(got {t['cvs'].size})")
    if model == "table":
        _table(r, t, data, source, out)
        return out
    fitted_to = "[cv].file" if "file" in t else "[cv].openings" if inline else None
    if fitted_to is not None:
        given = params[:1] or (["parameters"] if "parameters" in t else [])
        if given:
            r.fail(f"[cv].{given[0]}", "give either the parameters or the points (file, or "
                                       "openings and cvs), not both")
        x, y = (data.opening, data.cv) if data is not None else (t["openings"], t["cvs"])
        sigma = None
        if t.get("weighting", "absolute") == "relative":
            sigma = np.maximum(y, 1e-3 * float(np.max(y)))
        what = "Eq. 2" if model == "logistic" else f"the {model} model"
        try:
            fit = cls.fit(x, y, sigma=sigma)
        except ValueError as exc:
            where = data.path if data is not None else "the points"
            r.fail(fitted_to, f"{where}: {what} cannot be fitted: {exc}")
        out["fit"], out["characteristic"] = fit, fit.model
        return out
    if "weighting" in t:
        r.fail("[cv].weighting", "only for a model fitted to points (file, or openings "
                                 "and cvs)")
    if model == "logistic":
        missing = [k for k in ("a", "b", "x0", "p") if k not in t]
        if missing:
            r.fail(f"[cv].{missing[0]}", "missing (Eq. 2 needs a, b, x0, p [US Cv, US Cv, "
                                         "%, -], or file to fit them)")
        if t["b"] > t["a"]:
            r.fail("[cv].b", f"expected b <= a so that Cv(0) = a − b >= 0 "
                             f"(got a = {t['a']:g}, b = {t['b']:g})")
        out["characteristic"] = LogisticCv(t["a"], t["b"], t["x0"], t["p"])
        return out
    if "parameters" not in t:
        r.fail("[cv].parameters", f"missing (model {model!r} needs its parameters, or file "
                                  "or openings and cvs to fit it)")
    try:
        out["characteristic"] = cls.from_parameters(**t["parameters"])
    except (TypeError, ValueError) as exc:
        r.fail("[cv].parameters", f"model {model!r} cannot be built from them: {exc}")
    return out


def _table(r: _Reader, t: dict, data, source: str, out: dict) -> None:
    """``model = "table"``: PCHIP through the file's or the inline points."""
    if "weighting" in t:
        r.fail("[cv].weighting", "only for a model fitted to points (a table passes them)")
    if "file" in t:
        x, cvs = data.unique()
        if x.size and x[0] > 0.0 and np.all(cvs >= 0.0):
            # a vendor table starts at its first printed angle (often 10°); a butterfly
            # valve is shut at 0 %, so its closed point is Cv(0) = 0
            out["notes"].append(f"[cv].file: {data.path} starts at {x[0]:.4g} %: the closed "
                                "point Cv(0) = 0 is added to the table")
            x, cvs = np.concatenate(([0.0], x)), np.concatenate(([0.0], cvs))
        try:
            out["characteristic"] = TabulatedCv(x, cvs, source=source)
        except ValueError as exc:
            r.fail("[cv].file", f"{data.path}: cannot be a Cv table: {exc}")
        return
    for key in ("openings", "cvs"):
        if key not in t:
            r.fail(f"[cv].{key}", "missing (a table needs file, or openings [%] and "
                                  "cvs [US Cv])")
    try:
        out["characteristic"] = TabulatedCv(t["openings"], t["cvs"], source=source)
    except ValueError as exc:
        r.fail("[cv].openings", str(exc))


def _fluid(r: _Reader, t: dict):
    has_t, has_g = "temperature_c" in t, "specific_gravity" in t
    if has_t == has_g:
        r.fail("[fluid]", "expected exactly one of temperature_c [°C] (water) or "
                          "specific_gravity [-]")
    keys = _SECTIONS["fluid"]
    if has_t:
        for key in ("vapour_pressure_pa", "critical_pressure_pa"):
            if key in t:
                r.fail(f"[fluid].{key}", "only with specific_gravity (water's comes from "
                                         "temperature_c)")
        # water's G and p_v come from temperature_c when asked (ValveSpec.specific_gravity)
        fluid = {"critical_pressure_pa": WATER_PC, "viscosity_pa_s": t.get("viscosity_pa_s")}
        return fluid, t["temperature_c"], t.get("name", "water")
    fluid = {"specific_gravity": t["specific_gravity"],
             "vapour_pressure_pa": t.get("vapour_pressure_pa",
                                         keys["vapour_pressure_pa"].default),
             "critical_pressure_pa": t.get("critical_pressure_pa",
                                           keys["critical_pressure_pa"].default),
             "viscosity_pa_s": t.get("viscosity_pa_s")}
    if fluid["vapour_pressure_pa"] >= fluid["critical_pressure_pa"]:
        r.fail("[fluid].vapour_pressure_pa", "expected < critical_pressure_pa")
    return fluid, None, t.get("name", "")


def _piping(r: _Reader, t: dict, size_mm: float):
    """The fittings of ``[pipe]`` (None without the table: a line-size valve)."""
    if not t:
        return None
    d = t.get("valve_diameter_mm", size_mm)
    for key in ("upstream_diameter_mm", "downstream_diameter_mm"):
        if t.get(key, d) < d:
            r.fail(f"[pipe].{key}", f"expected >= valve_diameter_mm = {d:g} mm (the "
                                    f"IEC 60534-2-1 piping factors are for a valve between "
                                    f"reducers; got {t[key]:g} mm)")
    return Piping(d / 1000.0, t.get("upstream_diameter_mm", d) / 1000.0,
                  t.get("downstream_diameter_mm", d) / 1000.0)


def _meters(r: _Reader, t: dict, section: str = "pressure_meters",
            min_span: float = MIN_SPAN_PA, base: dict | None = None) -> dict:
    """A meter's datasheet: the keys of ``section``, defaults filled (from ``base`` where
    the schema says "as [pressure_meters]"), its span checked."""
    keys = _SECTIONS[section]
    m = {k: t.get(k, spec.default) for k, spec in keys.items()}
    for k in m:
        if m[k] is None and base is not None and k in ("name", "span_lo_pa", "span_hi_pa",
                                                       "accuracy"):
            m[k] = base[k]
    if not m["span_hi_pa"] > m["span_lo_pa"]:
        r.fail(f"[{section}].span_hi_pa",
               f"expected > span_lo_pa = {m['span_lo_pa']:g} Pa (got {m['span_hi_pa']:g})")
    span = m["span_hi_pa"] - m["span_lo_pa"]
    if span < min_span:
        r.fail(f"[{section}].span_hi_pa",
               f"expected a span span_hi_pa − span_lo_pa >= {min_span:g} Pa (got "
               f"{span:g} Pa: a pressure in bar or kPa typed as Pa? {span:g} bar is "
               f"{span * 1e5:g} Pa)")
    if "resolution_pa" in t and "resolution_bits" in t:
        r.fail(f"[{section}].resolution_bits", "give resolution_pa or resolution_bits, "
                                               "not both")
    if m["resolution_pa"] is None:
        m["resolution_pa"] = span / 2.0 ** (m["resolution_bits"] or 16)
    if m["noise_std_pa"] is None:
        m["noise_std_pa"] = 2e-4 * span
    m.pop("resolution_bits")
    return m

def _friction(r: _Reader, t: dict) -> dict:
    if "log" in t:
        extra = [k for k in ("breakaway_nm", "running_nm") if k in t]
        if extra:
            r.fail(f"[friction].{extra[0]}", "give either log or the datasheet torques "
                                              "breakaway_nm and running_nm, not both")
        return {"log": t["log"], "torque_bandwidth": t.get("torque_bandwidth_hz")}
    if "torque_bandwidth_hz" in t:
        r.fail("[friction].torque_bandwidth_hz", "only with log (the filter of the torque "
                                                 "log's channel)")
    keys = _SECTIONS["friction"]
    fs = t.get("breakaway_nm", keys["breakaway_nm"].default)
    fc = t.get("running_nm", keys["running_nm"].default)
    if fc > fs:
        r.fail("[friction].running_nm", f"expected <= breakaway_nm = {fs:g} N·m (got {fc:g})")
    return {"log": None, "fs": fs, "fc": fc}
