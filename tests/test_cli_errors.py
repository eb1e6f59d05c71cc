"""The command line's error convention, case by case over every subcommand.

Every error is one line on stderr, ``valvelib <command>: error: <what>``, with exit status 2
for a bad option or input (found before any work: nothing on stdout, no output written),
1 for an output that fails while being written (a full disk: ``/dev/full``) or a bad
recording for ``verify``, and 130 for Ctrl-C at any moment. The cases are the categories a
new user meets: bad numbers, numbers as text, missing, empty or wrong files, wrong columns,
unwritable outputs, a full disk, Ctrl-C, sizes that cannot fit, unknown names.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from valvelib.cli import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_INTERRUPTED, main

ROOT = Path(__file__).resolve().parents[1]
PAPER = str(ROOT / "examples" / "valves" / "paper-dn100.toml")
SIEMENS_CSV = str(ROOT / "examples" / "valves" / "siemens-flowrite-4in-cv.csv")
TORQUE_LOG = str(ROOT / "examples" / "logs" / "dn100-torque-log.csv")
PLANT_LOG = str(ROOT / "examples" / "logs" / "dn100-plant-log.csv")
COMMANDS = ("simulate", "scenarios", "view", "verify", "report", "bench", "fit-cv",
            "estimate-flow", "identify-friction", "design")

_VALVE = ('name = "x"\n[cv]\nmodel = "logistic"\na = {a}\nb = 766.38\nx0 = 68.75\np = {p}\n'
          "[fluid]\ntemperature_c = 20\n")


@pytest.fixture
def files(tmp_path, monkeypatch):
    """A folder of good, bad and empty inputs; the tests run inside it."""
    monkeypatch.chdir(tmp_path)
    w = tmp_path.joinpath
    w("log.csv").write_text("time_s,opening_pct,p1_pa,p2_pa\n0.0,50,150000,130000\n"
                            "0.1,60,150000,120000\n")
    w("empty.csv").write_text("")
    w("header.csv").write_text("time_s,opening_pct,p1_pa,p2_pa\n")
    w("short.csv").write_text("opening_pct,cv\n0,0\n100,5\n")
    w("text.csv").write_text("opening_pct,cv\n0,1\n10,abc\n20,9\n30,20\n40,40\n50,80\n")
    w("huge.csv").write_text("opening_pct,cv\n" + "".join(
        f"{x},{1e308 if x == 50 else x * 3 + 1}\n" for x in range(0, 101, 10)))
    w("back.csv").write_text("time_s,angle_rad,torque_nm\n0,0,0\n-1,0,0\n")
    w("still.csv").write_text("time_s,angle_rad,torque_nm\n"
                              + "".join(f"{k * 1e-3},0,0\n" for k in range(50)))
    w("torque-text.csv").write_text("time_s,angle_rad,torque_nm\n0,0,0\n0.001,zero,0\n")
    w("bad.toml").write_text(_VALVE.format(a=767.25, p=-2))
    w("overflow.toml").write_text(_VALVE.format(a="1e308", p=2.67))
    w("text.toml").write_text(_VALVE.format(a=767.25, p='"2.67"'))
    w("empty.toml").write_text("")
    w("broken.toml").write_text("name = \n[cv\n")
    w("short-log.toml").write_text(_VALVE.format(a=767.25, p=2.67)
                                   + '[friction]\nlog = "still.csv"\n')
    w("file").write_text("not a folder\n")
    w("folder").mkdir()
    w("folder.rrd").mkdir()
    w("notebooks").mkdir()
    w("notebooks", "01-flow.ipynb").write_text("{}")
    w("runs").mkdir()
    w("runs", "flow_steps.rrd").write_bytes(b"RRF2")
    w("empty.rrd").write_bytes(b"")
    w("truncated.rrd").write_bytes(b"RRF2" + bytes(range(96)))
    w("junk.rrd").write_bytes(b"this is no recording at all\n" * 4)
    w("run.csv").write_text("time_s\n0\n")
    return tmp_path


def prefix(argv) -> str:
    """``valvelib <command>: error: `` for ``argv`` (``valvelib: error: `` without one)."""
    command = next((w for w in argv if w in COMMANDS), None)
    return f"valvelib {command}: error: " if command else "valvelib: error: "


def _contents(folder: Path) -> dict:
    """Every file and folder under ``folder`` with its bytes (None for a folder)."""
    return {p.relative_to(folder).as_posix(): None if p.is_dir() else p.read_bytes()
            for p in sorted(folder.rglob("*"))}


# (argv, exit status, a text the one error line holds). Every case fails before any work.
CASES = {
    # -- the program itself ---------------------------------------------------------------
    "no-command": ([], 2, "the following arguments are required: {simulate,"),
    "unknown-command": (["teleport"], 2, "invalid choice: 'teleport'"),
    "unknown-option": (["--frobnicate", "scenarios"], 2,
                       "unrecognized arguments: --frobnicate"),
    # -- simulate: numbers, text, sizes, names, outputs -----------------------------------
    "sim-no-scenario": (["simulate"], 2, "required: scenario"),
    "sim-unknown-scenario": (["simulate", "flow_nope"], 2, "unknown scenario 'flow_nope'"),
    "sim-duration-negative": (["simulate", "flow_steps", "--duration", "-1"], 2, "(0, 3600]"),
    "sim-duration-zero": (["simulate", "flow_steps", "--duration", "0"], 2, "(0, 3600]"),
    "sim-duration-text": (["simulate", "flow_steps", "--duration", "abc"], 2, "got 'abc'"),
    "sim-duration-nan": (["simulate", "flow_steps", "--duration", "nan"], 2, "(0, 3600]"),
    "sim-duration-inf": (["simulate", "flow_steps", "--duration", "inf"], 2, "(0, 3600]"),
    "sim-duration-huge": (["simulate", "flow_steps", "--duration", "1e9"], 2, "(0, 3600]"),
    "sim-duration-hour-and-a-second": (["simulate", "flow_steps", "--duration", "3601"], 2,
                                       "(0, 3600]"),
    "sim-duration-missing": (["simulate", "flow_steps", "--duration"], 2, "expected one"),
    "sim-seed-negative": (["simulate", "flow_steps", "--seed", "-3"], 2, "[0, 2**63)"),
    "sim-seed-fraction": (["simulate", "flow_steps", "--seed", "1.5"], 2, "got '1.5'"),
    "sim-seed-text": (["simulate", "flow_steps", "--seed", "x"], 2, "got 'x'"),
    "sim-seed-too-large": (["simulate", "flow_steps", "--seed", str(2**63)], 2, "[0, 2**63)"),
    "sim-unknown-option": (["simulate", "flow_steps", "--bogus"], 2,
                           "unrecognized arguments: --bogus"),
    "sim-extra-argument": (["simulate", "flow_steps", "extra"], 2,
                           "unrecognized arguments: extra"),
    "sim-record-not-rrd": (["simulate", "flow_steps", "--record", "x.txt"], 2, ".rrd"),
    "sim-record-under-a-file": (["simulate", "flow_steps", "--record", "file/x.rrd"], 2,
                                "--record: cannot write file/x.rrd: file is not a folder"),
    "sim-record-is-a-folder": (["simulate", "flow_steps", "--record", "folder.rrd"], 2,
                               "Is a directory"),
    "sim-record-in-proc": (["simulate", "flow_steps", "--record", "/proc/x.rrd"], 2,
                           "--record: cannot write /proc/x.rrd"),
    "sim-out-is-a-file": (["simulate", "flow_steps", "--out", "file"], 2,
                          "--out: file is not a folder"),
    "sim-out-under-a-file": (["simulate", "flow_steps", "--out", "file/runs"], 2,
                             "--out: cannot write file/runs"),
    "sim-out-in-proc": (["simulate", "flow_steps", "--out", "/proc/runs"], 2,
                        "--out: cannot write /proc/runs"),
    # -- scenarios ------------------------------------------------------------------------
    "scenarios-extra-argument": (["scenarios", "all"], 2, "unrecognized arguments: all"),
    "scenarios-unknown-option": (["scenarios", "--long"], 2, "unrecognized arguments: --long"),
    # -- view -----------------------------------------------------------------------------
    "view-bind-missing": (["view", "--bind"], 2, "--bind: expected one argument"),
    "view-no-such-folder": (["view", "--runs", "no/such", "--dry-run"], 2,
                            "no recordings in no/such/"),
    "view-empty-folder": (["view", "--runs", "folder", "--dry-run"], 2,
                          "no recordings in folder/"),
    "view-unknown-run": (["view", "--runs", "runs", "--run", "nope", "--dry-run"], 2,
                         "unknown run 'nope' in runs/ (available: flow_steps)"),
    "view-unknown-option": (["view", "--bogus"], 2, "unrecognized arguments: --bogus"),
    # -- verify: the arguments (a bad recording is exit 1, below) ------------------------
    "verify-no-file": (["verify"], 2, "required: files"),
    "verify-missing-file": (["verify", "no/such/run.rrd"], 2, "no such file: no/such/run.rrd"),
    "verify-unknown-option": (["verify", "--bogus", "x.rrd"], 2, "--bogus"),
    # -- report ---------------------------------------------------------------------------
    "report-no-notebooks-folder": (["report", "--notebooks", "no/such"], 2,
                                   "--notebooks no/such is not a folder"),
    "report-notebooks-is-a-file": (["report", "--notebooks", "file"], 2,
                                   "--notebooks file is not a folder"),
    "report-no-notebooks": (["report", "--notebooks", "folder"], 2,
                            "no notebooks NN-*.ipynb in folder"),
    "report-only-no-match": (["report", "--notebooks", "notebooks", "--only", "99"], 2,
                             "--only: no notebook in notebooks matches 99 (there are: "
                             "01-flow)"),
    "report-only-empty": (["report", "--notebooks", "notebooks", "--only"], 2,
                          "--only needs notebook stems"),
    "report-out-is-a-file": (["report", "--notebooks", "notebooks", "--out", "file"], 2,
                             "--out: file is not a folder"),
    "report-out-under-a-file": (["report", "--notebooks", "notebooks", "--out", "file/r"], 2,
                                "--out: cannot write file/r"),
    "report-out-in-proc": (["report", "--notebooks", "notebooks", "--out", "/proc/r"], 2,
                           "--out: cannot write /proc/r"),
    "report-valve-missing": (["report", "--notebooks", "notebooks", "--out", "r", "--valve",
                              "none.toml"], 2, "--valve: none.toml: no such file"),
    "report-valve-bad": (["report", "--notebooks", "notebooks", "--out", "r", "--valve",
                          "bad.toml"], 2, "--valve: bad.toml: [cv].p: expected a number > 0"),
    "report-valve-overflow": (["report", "--notebooks", "notebooks", "--out", "r", "--valve",
                               "overflow.toml"], 2, "overflow.toml: [cv].a: 1e+308 is too "
                                                    "large"),
    "report-unknown-option": (["report", "--bogus"], 2, "unrecognized arguments: --bogus"),
    # -- bench: every option checked before the engine is imported -----------------------
    "bench-duration-huge": (["bench", "--duration", "1e9"], 2,
                            "--duration must be a number of seconds in (0, 3600]"),
    "bench-duration-negative": (["bench", "--duration", "-1"], 2, "(0, 3600]"),
    "bench-duration-text": (["bench", "--duration", "abc"], 2, "invalid float value: 'abc'"),
    "bench-mc-duration-huge": (["bench", "--mc-duration", "1e9"], 2, "--mc-duration"),
    "bench-mc-runs-negative": (["bench", "--mc-runs", "-1"], 2, "--mc-runs must be an integer"),
    "bench-mc-runs-beyond-memory": (["bench", "--mc-runs", str(10**15)], 2,
                                    "of memory"),
    "bench-mc-runs-text": (["bench", "--mc-runs", "many"], 2, "invalid int value: 'many'"),
    "bench-repeat-zero": (["bench", "--repeat", "0"], 2, "--repeat must be an integer >= 1"),
    "bench-workers-zero": (["bench", "--workers", "0"], 2, "--workers must be an integer"),
    "bench-budget-negative": (["bench", "--budget", "-5"], 2, "--budget must be"),
    "bench-unknown-method": (["bench", "--methods", "Euler"], 2, "--methods must name"),
    "bench-substeps-zero": (["bench", "--substeps", "0,1"], 2, "--substeps must be integers"),
    "bench-substeps-text": (["bench", "--substeps", "a,b"], 2, "--substeps must be integers"),
    "bench-out-in-proc": (["bench", "--out", "/proc/x.json"], 2,
                          "--out: cannot write /proc/x.json"),
    "bench-out-under-a-file": (["bench", "--out", "file/x.json"], 2,
                               "--out: cannot write file/x.json"),
    "bench-out-is-a-folder": (["bench", "--out", "folder"], 2, "Is a directory"),
    "bench-unknown-option": (["bench", "--bogus"], 2, "unrecognized arguments: --bogus"),
    # -- fit-cv: files, columns, values ---------------------------------------------------
    "fit-no-file": (["fit-cv"], 2, "required: file"),
    "fit-missing-file": (["fit-cv", "none.csv"], 2, "none.csv: no such file"),
    "fit-folder": (["fit-cv", "folder"], 2, "folder: is a folder"),
    "fit-empty-file": (["fit-cv", "empty.csv"], 2, "empty.csv"),
    "fit-header-only": (["fit-cv", "header.csv"], 2, "header.csv"),
    "fit-wrong-columns": (["fit-cv", "log.csv"], 2, "unknown column 'time_s'"),
    "fit-too-few-points": (["fit-cv", "short.csv"], 2, "Eq. 2 cannot be fitted"),
    "fit-text-value": (["fit-cv", "text.csv"], 2, "text.csv:3"),
    "fit-overflowing-value": (["fit-cv", "huge.csv"], 2, "huge.csv:7: column cv: '1e+308' is "
                                                         "too large"),
    "fit-unknown-option": (["fit-cv", SIEMENS_CSV, "--bogus"], 2, "--bogus"),
    # -- estimate-flow: the log, the valve, the output, the options -----------------------
    "est-no-valve": (["estimate-flow", "log.csv", "-o", "out.csv"], 2, "required: --valve"),
    "est-no-output": (["estimate-flow", "log.csv", "--valve", PAPER], 2, "required: -o/--out"),
    "est-missing-log": (["estimate-flow", "none.csv", "--valve", PAPER, "-o", "out.csv"], 2,
                        "none.csv: no such file (expected a plant log CSV)"),
    "est-log-is-a-folder": (["estimate-flow", "folder", "--valve", PAPER, "-o", "out.csv"], 2,
                            "folder: is a folder"),
    "est-empty-log": (["estimate-flow", "empty.csv", "--valve", PAPER, "-o", "out.csv"], 2,
                      "empty.csv"),
    "est-wrong-columns": (["estimate-flow", "short.csv", "--valve", PAPER, "-o", "out.csv"],
                          2, "missing column time_s"),
    "est-missing-valve": (["estimate-flow", "log.csv", "--valve", "none.toml", "-o",
                           "out.csv"], 2, "--valve: none.toml: no such file"),
    "est-empty-valve": (["estimate-flow", "log.csv", "--valve", "empty.toml", "-o",
                         "out.csv"], 2, "empty.toml"),
    "est-broken-valve": (["estimate-flow", "log.csv", "--valve", "broken.toml", "-o",
                          "out.csv"], 2, "broken.toml"),
    "est-bad-valve-value": (["estimate-flow", "log.csv", "--valve", "bad.toml", "-o",
                             "out.csv"], 2, "bad.toml: [cv].p: expected a number > 0"),
    "est-valve-number-as-text": (["estimate-flow", "log.csv", "--valve", "text.toml", "-o",
                                  "out.csv"], 2, "text.toml: [cv].p"),
    "est-valve-overflow": (["estimate-flow", "log.csv", "--valve", "overflow.toml", "-o",
                            "out.csv"], 2, "overflow.toml: [cv].a: 1e+308 is too large"),
    "est-out-is-a-folder": (["estimate-flow", "log.csv", "--valve", PAPER, "-o", "folder"], 2,
                            "-o: cannot write folder: Is a directory"),
    "est-out-under-a-file": (["estimate-flow", "log.csv", "--valve", PAPER, "-o",
                              "file/a/out.csv"], 2, "-o: cannot write file/a/out.csv"),
    "est-out-in-proc": (["estimate-flow", "log.csv", "--valve", PAPER, "-o", "/proc/x.csv"],
                        2, "-o: cannot write /proc/x.csv"),
    "est-out-is-the-log": (["estimate-flow", "log.csv", "--valve", PAPER, "-o", "log.csv"], 2,
                           "would overwrite the log"),
    "est-frozen-samples-one": (["estimate-flow", "log.csv", "--valve", PAPER, "-o", "out.csv",
                                "--frozen-samples", "1"], 2, "must be 0 or an integer >= 2"),
    "est-frozen-samples-text": (["estimate-flow", "log.csv", "--valve", PAPER, "-o",
                                 "out.csv", "--frozen-samples", "x"], 2, "got 'x'"),
    "est-frozen-time-negative": (["estimate-flow", "log.csv", "--valve", PAPER, "-o",
                                  "out.csv", "--frozen-time", "-1"], 2,
                                 "must be 0 or a number of seconds"),
    "est-frozen-time-text": (["estimate-flow", "log.csv", "--valve", PAPER, "-o", "out.csv",
                              "--frozen-time", "five"], 2, "got 'five'"),
    "est-frozen-time-nan": (["estimate-flow", "log.csv", "--valve", PAPER, "-o", "out.csv",
                             "--frozen-time", "nan"], 2, "must be 0 or a number of seconds"),
    # -- identify-friction ----------------------------------------------------------------
    "friction-no-log": (["identify-friction"], 2, "required: log"),
    "friction-missing-log": (["identify-friction", "none.csv"], 2, "none.csv: no such file"),
    "friction-folder": (["identify-friction", "folder"], 2, "folder: is a folder"),
    "friction-empty-log": (["identify-friction", "empty.csv"], 2, "empty.csv"),
    "friction-wrong-columns": (["identify-friction", "log.csv"], 2,
                               "unknown column 'opening_pct'"),
    "friction-time-backwards": (["identify-friction", "back.csv"], 2, "back.csv:3: column "
                                                                      "time_s"),
    "friction-text-value": (["identify-friction", "torque-text.csv"], 2, "torque-text.csv:3"),
    "friction-too-short": (["identify-friction", "still.csv"], 2, "the log is too short"),
    "friction-bandwidth-zero": (["identify-friction", TORQUE_LOG, "--bandwidth", "0"], 2,
                                "must be a number of Hz > 0"),
    "friction-bandwidth-text": (["identify-friction", TORQUE_LOG, "--bandwidth", "x"], 2,
                                "must be a number of Hz > 0 (got 'x')"),
    "friction-bandwidth-inf": (["identify-friction", TORQUE_LOG, "--bandwidth", "inf"], 2,
                               "must be a number of Hz > 0"),
    "friction-bandwidth-nyquist": (["identify-friction", TORQUE_LOG, "--bandwidth", "300"], 2,
                                   "below the Nyquist frequency"),
    # -- design ---------------------------------------------------------------------------
    "design-no-valve": (["design"], 2, "required: --valve"),
    "design-missing-valve": (["design", "--valve", "none.toml"], 2,
                             "--valve: none.toml: no such file"),
    "design-valve-folder": (["design", "--valve", "folder"], 2, "folder: is a folder"),
    "design-empty-valve": (["design", "--valve", "empty.toml"], 2, "empty.toml"),
    "design-bad-value": (["design", "--valve", "bad.toml"], 2, "[cv].p: expected a number > 0"),
    "design-number-as-text": (["design", "--valve", "text.toml"], 2, "[cv].p"),
    "design-overflow": (["design", "--valve", "overflow.toml"], 2, "overflow.toml: [cv].a"),
    "design-friction-log-too-short": (["design", "--valve", "short-log.toml"], 2,
                                      "[friction].log"),
}


@pytest.mark.parametrize("argv, status, match", CASES.values(), ids=CASES.keys())
def test_bad_input_is_one_line_and_status_2_before_any_work(files, capsys, argv, status,
                                                           match):
    before = _contents(files)
    assert main(argv) == status == EXIT_BAD_INPUT
    captured = capsys.readouterr()
    err = captured.err.splitlines()
    assert len(err) == 1, err
    assert err[0].startswith(prefix(argv)), err[0]
    assert match in err[0], err[0]
    assert captured.out == ""  # no work was done: nothing printed
    assert _contents(files) == before  # and nothing written, created or changed


# -- verify: a bad recording is exit 1, one line per file ---------------------------------
@pytest.mark.parametrize("name, match", [
    ("empty.rrd", "empty file (0 bytes)"),
    ("truncated.rrd", "truncated: no RRD footer"),
    ("junk.rrd", "not a rerun recording"),
    ("run.csv", "not an .rrd file name"),
    ("folder.rrd", "is a folder"),
])
def test_verify_fails_on_a_bad_recording_with_one_line(files, capsys, name, match):
    assert main(["verify", name]) == EXIT_FAILED
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.splitlines() == [f"valvelib verify: error: {name}: "
                                         f"{captured.err.split(': ', 3)[-1].strip()}"]
    assert match in captured.err


def test_verify_says_one_line_for_each_bad_file(files, capsys):
    assert main(["verify", "empty.rrd", "run.csv", "junk.rrd"]) == EXIT_FAILED
    err = capsys.readouterr().err.splitlines()
    assert [line.split(": ")[2] for line in err] == ["empty.rrd", "run.csv", "junk.rrd"]


# -- a full disk, Ctrl-C: whole processes --------------------------------------------------
def _run(argv, **kw):
    return subprocess.run([sys.executable, "-m", "valvelib", *argv], capture_output=True,
                          text=True, timeout=300, **kw)


@pytest.mark.parametrize("argv", [
    ["design", "--valve", PAPER],
    ["identify-friction", TORQUE_LOG, "--json", "--bandwidth", "200"],
    ["fit-cv", SIEMENS_CSV, "--json"],
    ["scenarios"],
    ["--help"],
], ids=["design", "identify-friction", "fit-cv", "scenarios", "help"])
def test_a_full_standard_output_is_status_1_with_one_line(argv):
    with open("/dev/full", "w") as full:
        proc = subprocess.run([sys.executable, "-m", "valvelib", *argv], stdout=full,
                              stderr=subprocess.PIPE, text=True, timeout=300)
    assert proc.returncode == EXIT_FAILED
    assert proc.stderr.splitlines() == [
        f"{prefix(argv)}writing to standard output failed: No space left on device"]


def test_a_full_disk_while_writing_the_soft_meters_output_is_status_1(tmp_path):
    proc = _run(["estimate-flow", PLANT_LOG, "--valve", PAPER, "-o", "/dev/full"])
    assert proc.returncode == EXIT_FAILED
    err = proc.stderr.splitlines()
    assert len(err) == 1 and err[0].startswith("valvelib estimate-flow: error: writing ")
    assert "No space left on device" in err[0]


def _interrupt(argv, after_s):
    proc = subprocess.Popen([sys.executable, "-m", "valvelib", *argv], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})
    time.sleep(after_s)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    return proc.returncode, out, err


def test_ctrl_c_during_start_up_is_status_130_with_one_line():
    # at 0.3 s the interpreter runs and the simulation's imports (numba, the engine) load; a
    # command that is still running then (a quick one may already have finished)
    status, _, err = _interrupt(["simulate", "flow_steps", "--duration", "3600"], 0.3)
    assert status == EXIT_INTERRUPTED
    assert err.splitlines() == ["valvelib simulate: error: interrupted"]


def test_ctrl_c_during_the_work_is_status_130_with_one_line():
    # with its kernels compiled and its valve commissioned (a short run first), an hour of
    # plant time runs for tens of seconds: at 5 s it is simulating
    subprocess.run([sys.executable, "-m", "valvelib", "simulate", "flow_steps", "--duration",
                    "1"], check=True, capture_output=True)
    status, out, err = _interrupt(["simulate", "flow_steps", "--duration", "3600"], 5.0)
    assert status == EXIT_INTERRUPTED
    assert err.splitlines() == ["valvelib simulate: error: interrupted"]
    assert out == ""


def test_ctrl_c_in_a_caller_of_main_keeps_the_callers_handler(monkeypatch, capsys):
    import valvelib.cli as cli

    def interrupted(argv):
        raise KeyboardInterrupt

    before = signal.getsignal(signal.SIGINT)
    monkeypatch.setattr(cli, "_dispatch", interrupted)
    assert main(["scenarios"]) == EXIT_INTERRUPTED
    assert capsys.readouterr().err == "valvelib scenarios: error: interrupted\n"
    assert signal.getsignal(signal.SIGINT) is before


def test_ctrl_c_reported_by_a_compiled_kernel_is_status_130(monkeypatch, capsys):
    import valvelib.cli as cli

    def dispatched(argv):
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as ctrl_c:
            raise SystemError("CPUDispatcher returned a result with an exception set") \
                from ctrl_c

    monkeypatch.setattr(cli, "_dispatch", dispatched)
    assert main(["scenarios"]) == EXIT_INTERRUPTED
    assert capsys.readouterr().err == "valvelib scenarios: error: interrupted\n"


def test_another_system_error_is_not_taken_for_ctrl_c(monkeypatch):
    import valvelib.cli as cli

    def broken(argv):
        raise SystemError("a broken extension")

    monkeypatch.setattr(cli, "_dispatch", broken)
    with pytest.raises(SystemError, match="broken extension"):
        main(["scenarios"])


def test_ctrl_c_while_numba_compiles_ends_at_once_with_one_line(monkeypatch, capsys):
    import valvelib.cli as cli

    class Exited(Exception):
        pass

    def exit_now(status):
        raise Exited(status)

    monkeypatch.setattr(cli, "_compiling", lambda: True)
    monkeypatch.setattr(cli.os, "_exit", exit_now)
    with pytest.raises(Exited) as ended:
        cli._on_ctrl_c("simulate", signal.SIGINT, None)
    assert ended.value.args == (EXIT_INTERRUPTED,)
    assert capsys.readouterr().err == "valvelib simulate: error: interrupted\n"
    monkeypatch.setattr(cli, "_compiling", lambda: False)
    with pytest.raises(KeyboardInterrupt):
        cli._on_ctrl_c("simulate", signal.SIGINT, None)


def test_the_program_sees_numbas_compiler_lock():
    from numba.core.compiler_lock import global_compiler_lock

    import valvelib.cli as cli

    assert not cli._compiling()
    with global_compiler_lock:
        assert cli._compiling()
    assert not cli._compiling()
