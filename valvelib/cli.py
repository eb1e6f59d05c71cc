"""The ``valvelib`` command line, one program with subcommands.

::

    valvelib scenarios
    valvelib simulate SCENARIO [--duration S] [--seed N] [--controller NAME] [--out DIR]
                      [--record FILE.rrd]
    valvelib view [--runs DIR] [--run NAME] [--web] [--bind ADDRESS] [--dry-run]
    valvelib verify FILE.rrd ...
    valvelib report [--notebooks DIR] [--out DIR] [--kernel NAME] [--only NN ...]
    valvelib bench [benchmark options ...]
    valvelib fit-cv FILE.csv [--json] [--relative]
    valvelib estimate-flow LOG.csv --valve VALVE.toml -o OUT.csv [--frozen-time S]
                           [--frozen-samples N]
    valvelib identify-friction LOG.csv [--json] [--bandwidth HZ]
    valvelib design --valve VALVE.toml [--json]
    valvelib --version

``simulate`` runs the scenario (``--duration`` up to :data:`MAX_DURATION`, an hour) and
prints a short metrics table, each number with its unit (angles in mrad, times in s,
torques in N·m; the JSON keeps SI); ``--out DIR`` also writes
``DIR/<scenario>.npz`` (every signal and flag, ``RunResult.to_dict()``) and
``DIR/<scenario>-metrics.json``; ``--record FILE.rrd`` writes a rerun recording
(:func:`valvelib.report.rerun.record_run`). The same program is installed as the ``valvelib``
console script (``python -m valvelib`` runs the same).

``view`` opens the rerun viewer on recorded runs (:func:`valvelib.report.rerun.view_runs`;
on a machine without a display it prints the command that serves them to a browser and
the URL to open; rerun listens on 127.0.0.1 unless ``--bind`` says otherwise),
``verify`` checks ``.rrd`` files, one line per file
(:func:`valvelib.report.rerun.read.verify_files`: the header, the footer and every message,
then ``rerun rrd verify``), ``report`` executes the notebooks into the report
(:func:`valvelib.report.notebooks.build_report`, what ``make report`` runs) and ``bench``
runs the benchmark kept outside the package, ``benchmarks/bench.py`` of a source checkout.

``fit-cv`` fits the paper's Eq. 2 to a Cv table or raw test data
(:func:`valvelib.analysis.cv_fit.compare_logistic`) and prints the coefficients, R² and the
residuals point by point (``--json``: one JSON object). ``estimate-flow`` runs the soft
flow meter (:func:`valvelib.analysis.soft_meter.estimate_flow_file`) on a plant log with
a valve file and prints what it found. ``identify-friction`` identifies the six LuGre
parameters from an unlabelled torque log
(:func:`valvelib.analysis.friction_log.identify_friction_log`) and ``design`` chooses the
sliding-mode controller's gains and boundary layer for a valve file
(:func:`valvelib.analysis.design.design_position_loop`); both print with units, or one
JSON object with ``--json``.

Errors, one convention for every subcommand
-------------------------------------------
Every error is ONE line on stderr, ``valvelib <command>: error: <what>`` (``valvelib:
error: ...`` when no command was named), and the exit status says what happened:

* **2, bad input, before any work.** An unknown scenario, a bad option or a bad input (a
  missing or empty file, a wrong column, a bad valve file, a size beyond what the machine
  can hold, an output that cannot be written). Every option is checked first, and output
  paths alike everywhere (``--out``, ``--record``, ``-o``): a file's missing folders are
  created when it is written, provided the nearest existing folder takes a new entry;
  anything else (a file where a folder should be, a read-only folder) is refused before
  the work starts.
* **1, an output failed while being written** (a full disk, a vanished folder, a closed or
  full standard output: ``valvelib design > /dev/full``), or ``verify`` found a bad file.
* **130, interrupted** (Ctrl-C), at any moment, start-up included.

``--help``, ``--version`` and the argument checks of every subcommand run before any heavy
import (numba, python-control, matplotlib, rerun): the program answers at once.
"""

from __future__ import annotations

import argparse
import functools
import math
import os
import signal
import sys
import warnings
from pathlib import Path

from ._version import __version__

__all__ = ["main", "build_parser", "CommandError", "MAX_DURATION", "benchmark_script",
           "EXIT_FAILED", "EXIT_BAD_INPUT", "EXIT_INTERRUPTED"]

PROG = "valvelib"
#: Exit status of an output that failed while being written (or a bad file for ``verify``).
EXIT_FAILED = 1
#: Exit status of a bad option or input, found before any work.
EXIT_BAD_INPUT = 2
#: Exit status after Ctrl-C (128 + SIGINT, as a shell reports it).
EXIT_INTERRUPTED = 130

#: Longest ``simulate --duration`` [s]: an hour of plant time (a few hundred MB of signals).
MAX_DURATION = 3600.0

_COMMANDS = ("simulate", "scenarios", "view", "verify", "report", "bench", "fit-cv",
             "estimate-flow", "identify-friction", "design")


class CommandError(Exception):
    """An error of a subcommand: one line for stderr and the exit status.

    Parameters
    ----------
    message : str
        What went wrong (its whitespace, newlines included, is folded to single spaces).
    status : int
        :data:`EXIT_BAD_INPUT` (default) or :data:`EXIT_FAILED`.
    """

    def __init__(self, message, status: int = EXIT_BAD_INPUT):
        super().__init__(" ".join(str(message).split()))
        self.status = status


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors are one line, ``<prog>: error: <what>``, and exit 2."""

    def error(self, message):  # noqa: D401 - argparse API
        message = " ".join(str(message).split())
        if message.startswith("argument {"):  # the subcommand: not its long metavar
            message = message.split("}: ", 1)[-1]
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(EXIT_BAD_INPUT)

    def _print_message(self, message, file=None):
        # argparse swallows a failed write (``--help > /dev/full`` would exit 0): not here
        if message:
            (file or sys.stderr).write(message)


def _number(text: str, ok, expected: str) -> float:
    """``text`` as a finite float for which ``ok(value)`` holds, else argparse's error
    ``expected`` (with the text given)."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and ok(value)):
        raise argparse.ArgumentTypeError(f"{expected} (got {text!r})")
    return value


def _duration(text: str) -> float:
    return _number(text, lambda v: 0 < v <= MAX_DURATION,
                   f"must be a number of seconds in (0, {MAX_DURATION:g}]")


def _integer(text: str, lo: int, expected: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{expected} (got {text!r})") from None
    if value < lo:
        raise argparse.ArgumentTypeError(f"{expected} (got {text!r})")
    return value


def _seed(text: str) -> int:
    value = _integer(text, 0, "must be an integer in [0, 2**63)")
    if value >= 2**63:
        raise argparse.ArgumentTypeError(f"must be an integer in [0, 2**63) (got {text!r})")
    return value


def _bandwidth(text: str) -> float:
    return _number(text, lambda v: v > 0, "must be a number of Hz > 0")


def _frozen_time(text: str) -> float:
    return _number(text, lambda v: 0 <= v <= 1e9, "must be 0 or a number of seconds > 0")


def _frozen(text: str) -> int:
    value = _integer(text, 0, "must be 0 or an integer >= 2")
    if value == 1:
        raise argparse.ArgumentTypeError(f"must be 0 or an integer >= 2 (got {text!r})")
    return value


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``valvelib`` program (the subparsers are ``_subparsers``)."""
    parser = _Parser(prog=PROG, description="Flow control of a butterfly valve without a flow "
                     "meter: scenarios, recordings, the report and the benchmark.")
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="{" + ",".join(_COMMANDS) + "}",
                                parser_class=_Parser)
    sub.required = True
    subs = {}

    def add(name, help_text, **kw):
        subs[name] = sub.add_parser(name, help=help_text, description=help_text[:1].upper()
                                    + help_text[1:] + ".", **kw)
        return subs[name]

    sim = add("simulate", "run one scenario and print its metrics")
    sim.add_argument("scenario", help="scenario name (see 'valvelib scenarios')")
    sim.add_argument("--duration", type=_duration, default=None,
                     help=f"simulated time [s], in (0, {MAX_DURATION:g}] (default: the "
                          "scenario's)")
    sim.add_argument("--seed", type=_seed, default=0, help="seed of all randomness (default 0)")
    sim.add_argument("--controller", choices=("sensorless", "metered"), default="sensorless",
                     help="flow scenarios: the sensorless loop or the metered PI on a "
                          "magnetic flow meter (default sensorless)")
    sim.add_argument("--out", type=Path, default=None,
                     help="folder for <scenario>.npz and <scenario>-metrics.json (created)")
    sim.add_argument("--record", type=Path, default=None,
                     help="write a rerun .rrd recording (its folders are created)")
    add("scenarios", "list the scenarios, one line each")
    view = add("view", "open the rerun viewer on recorded runs")
    view.add_argument("--runs", type=Path, default=Path("reports/runs"),
                      help="folder of .rrd files (default reports/runs)")
    view.add_argument("--run", default=None, help="one run (file name without .rrd)")
    view.add_argument("--web", action="store_true",
                      help="serve the runs to a browser (for a machine without a display)")
    view.add_argument("--bind", default="127.0.0.1", metavar="ADDRESS",
                      help="address rerun listens on (default 127.0.0.1: this machine "
                           "only; 0.0.0.0 opens it to the network)")
    view.add_argument("--dry-run", action="store_true",
                      help="print the viewer command instead of running it")
    verify = add("verify", "check .rrd recordings, one line per file")
    verify.add_argument("files", nargs="+", type=Path, help=".rrd files")
    report = add("report", "execute the notebooks into the report")
    report.add_argument("--notebooks", type=Path, default=Path("notebooks"),
                        help="folder of NN-*.ipynb (default notebooks)")
    report.add_argument("--out", type=Path, default=Path("reports"),
                        help="reports folder (default reports; created)")
    report.add_argument("--kernel", default="valvelib",
                        help="Jupyter kernel that runs this environment (default valvelib)")
    report.add_argument("--only", nargs="*", default=None,
                        help="notebook stems or NN prefixes to run")
    report.add_argument("--valve", type=Path, default=None,
                        help="valve file (TOML): the design report of that valve into "
                             "<out>/<file stem>/")
    bench = add("bench", "run the benchmark of a source checkout (benchmarks/bench.py)",
                add_help=False)
    bench.add_argument("args", nargs=argparse.REMAINDER,
                       help="options of the benchmark (--help lists them)")
    fit = add("fit-cv", "fit Eq. 2 to a Cv table CSV and print how well it describes the "
                        "valve")
    fit.add_argument("file", type=Path, help="CSV: opening_pct or angle_deg, and cv or kv "
                                             "(or flow_m3_per_s, p1_pa, p2_pa)")
    fit.add_argument("--json", action="store_true", help="print one JSON object")
    fit.add_argument("--relative", action="store_true",
                     help="least squares on Cv relative to the reading (default: on Cv, "
                          "as the paper)")
    est = add("estimate-flow", "the soft flow meter on a plant log: Eq. 4 with band and "
                               "flags per sample")
    est.add_argument("log", type=Path, help="CSV: time_s (seconds or ISO 8601 timestamps; "
                                            "or timestamp), opening_pct, p1_pa and p2_pa "
                                            "(gauge) or dp_pa [, p1_pa] [, temperature_c]")
    est.add_argument("--valve", type=Path, required=True, help="valve file (TOML)")
    est.add_argument("-o", "--out", type=Path, required=True,
                     help="output CSV (its folders are created)")
    est.add_argument("--frozen-time", type=_frozen_time, default=5.0, metavar="SECONDS",
                     help="a run of identical p1, p2 or dp readings lasting this long flags "
                          "'pressure_frozen', every sample of it [s] (default 5; 0 turns it "
                          "off)")
    est.add_argument("--frozen-samples", type=_frozen, default=0, metavar="N",
                     help="a run of N identical readings flags 'pressure_frozen' too "
                          "(default 0: no count limit)")
    ident = add("identify-friction", "the six LuGre parameters from an unlabelled torque log")
    ident.add_argument("log", type=Path, help="CSV: time_s, angle_rad (or angle_deg), "
                                              "torque_nm")
    ident.add_argument("--json", action="store_true", help="print one JSON object")
    ident.add_argument("--bandwidth", type=_bandwidth, default=None, metavar="HZ",
                       help="corner of the torque channel's first-order filter (its "
                            "datasheet) [Hz]; default: not modelled")
    design = add("design", "sliding-mode gains and boundary layer for a valve, with margins "
                           "and the chattering check")
    design.add_argument("--valve", type=Path, required=True, help="valve file (TOML)")
    design.add_argument("--json", action="store_true", help="print one JSON object")
    parser._subparsers_by_name = subs
    return parser


# --------------------------------------------------------------------------- formatting
def _fmt(value) -> str:
    import numpy as np

    if isinstance(value, (list, tuple)):
        return ", ".join(str(v) for v in value) or "-"
    if isinstance(value, (bool, np.bool_)):
        return str(bool(value))
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        return "nan" if not math.isfinite(value) else f"{value:.4g}"
    return str(value)


#: How ``simulate`` prints each metric: (factor from the metric's SI value, unit).
#: Angles in mrad, times in s, torques in N·m; a metric not listed prints as it is.
_METRIC_UNITS = {
    # position scenarios (valvelib.sim.position.PositionResult.metrics)
    "rise_time": (1.0, "s"),
    "overshoot": (1.0, "% of the step"),
    "settling_time": (1.0, "s"),
    "steady_state_error": (1e3, "mrad"),
    "steady_state_p2p": (1e3, "mrad"),
    "tracking_rms": (1e3, "mrad"),
    "max_abs_error": (1e3, "mrad"),
    "control_effort": (1.0, "N·m RMS"),
    "chattering": (1.0, "N·m RMS per sample"),
    "saturated_fraction": (100.0, "% of samples"),
    "invalid_samples": (1, "samples"),
    "slip_events": (1, "events"),
    "hold_p2p": (1e3, "mrad"),
    "hold_p2p_counts": (1.0, "encoder counts"),
    "hold_slips": (1, "events"),
    "hold_error": (1e3, "mrad"),
    # flow scenarios (valvelib.sim.flow.FlowResult.metrics)
    "rmse_pct_of_reading": (1.0, "% of reading"),
    "max_abs_error_pct_of_reading": (1.0, "% of reading"),
    "rmse_pct_of_full_scale": (1.0, "% of full scale"),
    "n_valid": (1, "samples"),
    "tracking_rms_pct_fs": (1.0, "% of full scale"),
    "final_error_pct_fs": (1.0, "% of full scale"),
}


def _metric_lines(metrics: dict) -> list[str]:
    """The metrics table of ``simulate``: one line per metric, each number with its unit."""
    import numpy as np

    rows = [(k, v) for k, v in metrics.items() if not isinstance(v, dict)]
    width = max((len(k) for k, _ in rows), default=0)
    out = []
    for key, value in rows:
        text = _fmt(value)
        if key in _METRIC_UNITS and isinstance(value, (int, float, np.integer, np.floating)) \
                and not isinstance(value, (bool, np.bool_)) and math.isfinite(value):
            factor, unit = _METRIC_UNITS[key]
            text = f"{_fmt(value * factor)} {unit}"
        out.append(f"  {key:<{width}}  {text}")
    return out


def _metrics(result) -> dict:
    out = dict(result.metrics())
    if "flags" not in out:
        out["flags"] = [f for f in result.raised_flags()]
    return out


def _jsonable(obj):
    import numpy as np

    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, (np.bool_, bool)):
        return bool(obj)
    if isinstance(obj, (np.integer, int)):
        return int(obj)
    if isinstance(obj, (np.floating, float)):
        return float(obj) if math.isfinite(obj) else None
    return obj


def _print_json(obj) -> None:
    import json

    print(json.dumps(_jsonable(obj), indent=2))


# --------------------------------------------------------------------------- inputs, outputs
def _output_file(path: Path, option: str) -> Path:
    """``path`` if the file can be written (its missing folders are created later), else
    :class:`CommandError` naming ``option``."""
    from .core.validate import output_problem

    problem = output_problem(path)
    if problem is not None:
        raise CommandError(f"{option}: {problem}")
    return path


def _output_folder(path: Path, option: str) -> Path:
    """``path`` if it is, or can become, a folder to write into, else :class:`CommandError`."""
    from .core.validate import output_problem

    problem = output_problem(path, folder=True)
    if problem is not None:
        raise CommandError(f"{option}: {problem}")
    return path


def _make_folders(folder: Path) -> list[Path]:
    """Create ``folder`` and its missing parents; the ones created, outermost first."""
    missing = []
    p = Path(folder)
    while not p.exists() and p != p.parent:
        missing.append(p)
        p = p.parent
    missing.reverse()
    for p in missing:
        p.mkdir()
    return missing


def _remove_folders(created: list[Path]) -> None:
    """Remove folders :func:`_make_folders` created (innermost first), if still empty."""
    for p in reversed(created):
        try:
            p.rmdir()
        except OSError:
            return


def _input_file(path: Path, what: str, option: str | None = None) -> Path:
    """``path`` if it is a file, else :class:`CommandError` saying it is missing (naming
    ``option`` first if the file was given by one)."""
    if not path.is_file():
        reason = "is a folder" if path.is_dir() else "no such file"
        where = f"{option}: " if option else ""
        raise CommandError(f"{where}{path}: {reason} (expected a {what})")
    return path


def _writing_failed(exc: OSError, what: str) -> CommandError:
    return CommandError(f"writing {exc.filename or what} failed: {exc.strerror or exc}",
                        EXIT_FAILED)


# --------------------------------------------------------------------------- commands
def _cmd_scenarios(args) -> int:
    from .sim.scenarios import SCENARIOS

    width = max(len(n) for n in SCENARIOS)
    for name, sc in SCENARIOS.items():
        print(f"{name:<{width}}  {sc.kind:<8}  {sc.duration:5.1f} s  {sc.description}")
    return 0


def _cmd_simulate(args) -> int:
    if args.record is not None:
        if args.record.suffix != ".rrd":
            raise CommandError(f"--record needs a .rrd file name (got {args.record})")
        _output_file(args.record, "--record")
    if args.out is not None:
        _output_folder(args.out, "--out")
        for name in (f"{args.scenario}.npz", f"{args.scenario}-metrics.json"):
            if (args.out / name).exists():
                _output_file(args.out / name, "--out")
    from .sim.scenarios import SCENARIOS  # the registry: the one import the name check needs

    if args.scenario not in SCENARIOS:
        raise CommandError(f"unknown scenario {args.scenario!r} (run '{PROG} scenarios' to "
                           "list them)")
    if args.controller != "sensorless" and SCENARIOS[args.scenario].kind != "flow":
        raise CommandError(f"--controller applies to flow scenarios only ({args.scenario!r} "
                           "is not one)")
    from .sim.scenarios import run_scenario

    result = run_scenario(args.scenario, duration=args.duration, seed=args.seed,
                          controller=args.controller)
    metrics = _metrics(result)
    print(f"scenario {args.scenario}  (seed {args.seed}, {result.time[-1]:.3g} s simulated)")
    print("\n".join(_metric_lines(metrics)))
    try:
        if args.out is not None:
            import json

            import numpy as np

            _make_folders(args.out)
            np.savez(args.out / f"{args.scenario}.npz", **{
                k.replace("/", "__").replace(":", "_"): v
                for k, v in result.to_dict().items()})
            (args.out / f"{args.scenario}-metrics.json").write_text(
                json.dumps(_jsonable(metrics), indent=2, sort_keys=True) + "\n")
            print(f"  wrote {args.out / (args.scenario + '.npz')}")
        if args.record is not None:
            from .report.rerun import record_run

            _make_folders(args.record.parent)
            path = record_run(result, args.record)
            print(f"  recorded {path}")
    except OSError as exc:  # the disk filled up or the folder vanished while running
        raise _writing_failed(exc, "the outputs") from None
    return 0


def _cmd_fit_cv(args) -> int:
    _input_file(args.file, "Cv table CSV")
    from .analysis.cv_fit import compare_logistic
    from .io.csv_readers import CsvFormatError, read_cv_csv
    from .models.logistic import Eq2FitWarning

    try:
        data = read_cv_csv(args.file)
    except CsvFormatError as exc:
        raise CommandError(exc) from None
    try:
        with warnings.catch_warnings():  # said below, once, in the command's own words
            warnings.simplefilter("ignore", Eq2FitWarning)
            comparison = compare_logistic(data, relative=args.relative)
    except ValueError as exc:
        raise CommandError(f"{args.file}: Eq. 2 cannot be fitted: {exc}") from None
    for problem in comparison.fit.problems:
        sys.stderr.write(f"{PROG} fit-cv: warning: {args.file}: {problem}\n")
    if args.json:
        _print_json(comparison.as_dict())
    else:
        print("\n".join(comparison.lines()))
    return 0


def _cmd_estimate_flow(args) -> int:
    _input_file(args.log, "plant log CSV")
    _input_file(args.valve, "valve file (TOML)", "--valve")
    _output_file(args.out, "-o")
    from .analysis.soft_meter import SoftFlowMeter
    from .io.plant_log import LogFormatError
    from .io.valve_file import ValveFileError, load_valve

    try:
        valve = load_valve(args.valve)
        meter = SoftFlowMeter.from_valve(valve, frozen_time=args.frozen_time,
                                         frozen_samples=args.frozen_samples)
    except (ValveFileError, ValueError) as exc:
        raise CommandError(exc) from None
    created = _make_folders(args.out.parent)
    try:
        job = meter.prepare(args.log, args.out)
    except (LogFormatError, ValueError) as exc:
        _remove_folders(created)
        raise CommandError(exc) from None
    except OSError as exc:
        _remove_folders(created)
        raise CommandError(f"-o: cannot write {args.out}: {exc.strerror or exc}") from None
    try:
        summary = job.run()
    except OSError as exc:  # the disk filled up or the log vanished while running
        raise _writing_failed(exc, str(args.out)) from None
    print(f"valve {valve.name} ({args.valve})")
    for note in valve.notes:
        print(f"  note: {note}")
    print("\n".join(summary.lines()))
    return 0


def _cmd_identify_friction(args) -> int:
    _input_file(args.log, "torque log CSV")
    import numpy as np

    from .analysis.friction_log import identify_friction_log
    from .io.csv_readers import CsvFormatError
    from .io.torque_log import read_torque_log

    try:
        log = read_torque_log(args.log)
    except CsvFormatError as exc:
        raise CommandError(exc) from None
    if args.bandwidth is not None and len(log) > 1:
        nyquist = 0.5 / float(np.median(np.diff(log.time)))
        if args.bandwidth >= nyquist:
            raise CommandError(
                f"--bandwidth {args.bandwidth:g} Hz must be below the Nyquist frequency of "
                f"{args.log} ({nyquist:g} Hz); a channel that fast is not resolved at this "
                "rate: leave --bandwidth out")
    try:
        result = identify_friction_log(log.time, log.angle, log.torque,
                                       torque_bandwidth=args.bandwidth, source=log.label)
    except ValueError as exc:
        raise CommandError(f"{args.log}: cannot identify the friction: {exc}") from None
    if args.json:
        _print_json(result.as_dict())
    else:
        print("\n".join(result.lines()))
    return 0


def _cmd_design(args) -> int:
    _input_file(args.valve, "valve file (TOML)", "--valve")
    from .analysis.design import design_position_loop
    from .io.valve_file import ValveFileError, load_valve

    try:
        valve = load_valve(args.valve)
    except ValveFileError as exc:
        raise CommandError(exc) from None
    try:
        design = design_position_loop(valve)
    except ValueError as exc:
        raise CommandError(f"{args.valve}: cannot design the position loop: {exc}") from None
    if args.json:
        _print_json({**design.as_dict(), "valve_notes": list(valve.notes)})
    else:
        print("\n".join(design.lines()))
        for note in valve.notes:
            print(f"  note: {note}")
    return 0


def _cmd_view(args) -> int:
    from .report.rerun.viewer import runs_to_view, view_runs

    try:
        runs_to_view(args.runs, args.run)
    except ValueError as exc:
        raise CommandError(exc) from None
    return view_runs(args.runs, args.run, web=args.web, dry_run=args.dry_run, bind=args.bind)


def _cmd_verify(args) -> int:
    missing = [str(f) for f in args.files if not f.exists()]
    if missing:
        raise CommandError(f"no such file: {', '.join(missing)}")
    from .report.rerun.read import verify_files

    return verify_files(args.files)


def _notebook_files(folder: Path) -> list[Path]:
    return sorted(folder.glob("[0-9][0-9]-*.ipynb"))


def _cmd_report(args) -> int:
    if not args.notebooks.is_dir():
        raise CommandError(f"--notebooks {args.notebooks} is not a folder")
    notebooks = _notebook_files(args.notebooks)
    if not notebooks:
        raise CommandError(f"--notebooks: no notebooks NN-*.ipynb in {args.notebooks}")
    if args.only is not None:
        if not args.only:
            raise CommandError("--only needs notebook stems or NN prefixes")
        unmatched = [o for o in args.only
                     if not any(n.stem == o or n.stem[:2] == o for n in notebooks)]
        if unmatched:
            names = ", ".join(n.stem for n in notebooks)
            raise CommandError(f"--only: no notebook in {args.notebooks} matches "
                               f"{', '.join(unmatched)} (there are: {names})")
    _output_folder(args.out, "--out")
    if args.valve is not None:
        _input_file(args.valve, "valve file (TOML)", "--valve")
        from .io.valve_file import ValveFileError, load_valve

        try:
            load_valve(args.valve)
        except (ValveFileError, OSError) as exc:
            raise CommandError(f"--valve: {exc}") from None
    from .report.notebooks import build_report

    return build_report(args.notebooks, args.out, kernel=args.kernel, only=args.only,
                        valve=args.valve)


def benchmark_script() -> Path | None:
    """``benchmarks/bench.py`` of the source checkout (cwd first, then the package's), or None."""
    here = Path(__file__).resolve().parents[1]
    for root in (Path.cwd(), here):
        script = root / "benchmarks" / "bench.py"
        if script.is_file():
            return script
    return None


def _cmd_bench(argv: list[str]) -> int:
    """Run ``benchmarks/bench.py`` in this process: its options are checked before it
    imports the engine, its errors read ``valvelib bench: error: ...``."""
    import importlib.util

    script = benchmark_script()
    if script is None:
        raise CommandError("benchmarks/bench.py not found: run `valvelib bench` in a source "
                           "checkout of valvelib (the benchmark is not installed with the "
                           "package)")
    module = sys.modules.get("bench")
    if module is None or Path(getattr(module, "__file__", "")).resolve() != script.resolve():
        folder = str(script.parent)
        if folder not in sys.path:
            sys.path.insert(0, folder)
        spec = importlib.util.spec_from_file_location("bench", script)
        module = importlib.util.module_from_spec(spec)
        sys.modules["bench"] = module
        spec.loader.exec_module(module)
    return module.main(argv, prog=f"{PROG} bench")


_HANDLERS = {
    "scenarios": _cmd_scenarios,
    "simulate": _cmd_simulate,
    "view": _cmd_view,
    "verify": _cmd_verify,
    "report": _cmd_report,
    "fit-cv": _cmd_fit_cv,
    "estimate-flow": _cmd_estimate_flow,
    "identify-friction": _cmd_identify_friction,
    "design": _cmd_design,
}


# --------------------------------------------------------------------------- the program
def _command_of(argv: list[str]) -> str | None:
    """The subcommand named in ``argv`` (its first word that is one), for messages."""
    for word in argv:
        if word in _COMMANDS:
            return word
        if not word.startswith("-"):
            return None
    return None


def _say(command: str | None, message: str) -> None:
    """Write one error line ``valvelib <command>: error: <message>`` to stderr."""
    where = f"{PROG} {command}" if command else PROG
    try:
        sys.stderr.write(f"{where}: error: {' '.join(str(message).split())}\n")
        sys.stderr.flush()
    except (OSError, ValueError):  # stderr itself is gone: nothing left to tell
        pass


class _WatchedStdout:
    """Standard output that remembers the error of a write or flush that failed, so that
    :func:`main` can tell "standard output failed" from any other output."""

    def __init__(self, stream):
        self.stream = stream
        self.failure = None

    def write(self, text):
        try:
            return self.stream.write(text)
        except OSError as exc:
            self.failure = exc
            raise

    def flush(self):
        try:
            return self.stream.flush()
        except OSError as exc:
            self.failure = exc
            raise

    def __getattr__(self, name):
        return getattr(self.stream, name)


def _silence_stdout() -> None:
    """Point the stdout file descriptor at /dev/null, so that the interpreter's last flush
    of what could not be written is silent (no "Exception ignored" lines); only when
    :func:`main` is the program (a caller's standard output is left alone)."""
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):  # not a real file (a test's capture)
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, fd)
    os.close(devnull)


def _compiling() -> bool:
    """Whether this thread holds numba's compiler lock (compiling, or loading a cache)."""
    lock = getattr(sys.modules.get("numba.core.compiler_lock"), "global_compiler_lock", None)
    return lock is not None and lock.is_locked()


def _on_ctrl_c(command: str, signum, frame):
    """The program's Ctrl-C: a KeyboardInterrupt, except while numba compiles.

    Inside numba's compiler a KeyboardInterrupt can land in one of llvmlite's callbacks,
    where Python ignores it (the run goes on) or leaves the compiler in a state that
    crashes later; so during a compilation the program reports the interrupt and ends at
    once (numba writes its cache files whole, so none is left half written); what was
    written to stdout is flushed first. Only a compilation in the main thread, where the
    signal arrives, is seen.
    """
    if not _compiling():
        raise KeyboardInterrupt
    try:
        sys.stdout.flush()
    except (OSError, ValueError):
        pass
    _say(command, "interrupted")
    os._exit(EXIT_INTERRUPTED)


def _interrupted(command: str, as_program: bool) -> int:
    """Report Ctrl-C in one line; the exit status 130."""
    if as_program:  # a second Ctrl-C changes nothing (a caller's handler is left alone)
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    _say(command, "interrupted")
    return EXIT_INTERRUPTED


def main(argv=None) -> int:
    """Entry point of ``python -m valvelib`` and the ``valvelib`` console script.

    Parameters
    ----------
    argv : list of str, optional
        Arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        Exit status: 0 on success; 2 on a bad option or input, found before any work
        (one line on stderr); 1 when an output fails while being written, standard output
        included (``valvelib design > /dev/full``), or ``verify`` finds a bad file; 130 on
        Ctrl-C. The reader of stdout closing it early (``valvelib design --json | head``)
        ends with 1 and no message.

    Examples
    --------
    >>> main(["scenarios"]) == 0  # doctest: +ELLIPSIS
    flow_steps ...
    True
    """
    as_program = argv is None
    argv = list(sys.argv[1:] if argv is None else argv)
    command = _command_of(argv)
    if as_program and signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, functools.partial(_on_ctrl_c, command))
    stdout = sys.stdout = _WatchedStdout(sys.stdout)
    try:
        try:
            status = _dispatch(argv)
            sys.stdout.flush()
        except CommandError as exc:
            _say(command, str(exc))
            status = exc.status
        return status
    except KeyboardInterrupt:
        return _interrupted(command, as_program)
    except SystemError as exc:
        # Ctrl-C while a compiled kernel is being dispatched: CPython reports the pending
        # KeyboardInterrupt as the cause of "returned a result with an exception set"
        if not isinstance(exc.__cause__, KeyboardInterrupt):
            raise
        return _interrupted(command, as_program)
    except BrokenPipeError:
        # The reader of stdout went away (`valvelib design --json | head`): stop quietly.
        if as_program:
            _silence_stdout()
        return EXIT_FAILED
    except OSError as exc:
        if stdout.failure is exc:
            if as_program:
                _silence_stdout()
            _say(command, f"writing to standard output failed: {exc.strerror or exc}")
        else:
            _say(command, f"{exc.filename or 'an output'}: {exc.strerror or exc}")
        return EXIT_FAILED
    finally:
        if sys.stdout is stdout:
            sys.stdout = stdout.stream


def _dispatch(argv: list) -> int:
    if argv[:1] == ["bench"]:  # everything after it belongs to benchmarks/bench.py
        try:
            return _cmd_bench(argv[1:])
        except SystemExit as exc:  # the benchmark's --help (0) or a bad option (2, printed)
            return int(exc.code or 0)
    parser = build_parser()
    try:
        args, extra = parser.parse_known_args(argv)
        if extra:
            sub = parser._subparsers_by_name.get(args.command, parser)
            sub.error(f"unrecognized arguments: {' '.join(extra)}")
    except SystemExit as exc:  # argparse: --help (0) or an error (2, already printed)
        return int(exc.code or 0)
    return _HANDLERS[args.command](args)
