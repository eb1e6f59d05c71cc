"""README.md's shell examples run as written and print what the README shows.

Every ```console block of the README is a terminal session: a line starting with ``$ `` is
a command, the lines after it, up to the next command, what it prints (stdout and stderr
together, as a terminal shows them). A block runs in a temporary folder of its own that
holds a copy of ``examples/`` and a ``.venv/bin/valvelib`` (and ``.venv/bin/python``) that
run this interpreter, so each command runs exactly as written, in the block's order, and the
files it writes (``flow.csv``) land in that folder. A line ``...`` (indented or not) stands
for any number of printed lines, none included. The only text that may differ is the one
that varies from run to run (``VARYING``: the wall time and rate ``estimate-flow`` prints).

Every ```sh block holds ``make`` commands only, each with a target the Makefile defines
(they run for minutes: the report, the tests, the viewer), and no block calls the program
as a bare ``valvelib``, which a shell finds only in an activated venv.
"""

from __future__ import annotations

import difflib
import re
import shlex
import shutil
import subprocess
import sys
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
MAKEFILE = ROOT / "Makefile"

ELISION = "..."
_NUMBER = r"[0-9]+(?:\.[0-9]+)?(?:e[+-]?[0-9]+)?"
VARYING = (
    # estimate-flow's wall time and rate: "in 0.058 s (379 samples/s)"
    (re.compile(rf"in {_NUMBER} s \({_NUMBER} samples/s\)"), "in <wall> s (<rate> samples/s)"),
)
BARE_PROGRAM = re.compile(r"(?<![\w./-])valvelib(?=\s|$)")


@dataclass(frozen=True)
class Command:
    """One ``$`` line of a console block and what the README shows it printing."""

    line: int                   # README line of the command (1-based)
    command: str
    expected: tuple[str, ...]


def fenced_blocks(text: str, language: str) -> list[tuple[int, list[str]]]:
    """The ```language blocks of a Markdown text: (line of the fence, the lines inside)."""
    blocks, inside, start, body = [], False, 0, []
    for number, line in enumerate(text.splitlines(), 1):
        if not inside and line.strip() == f"```{language}":
            inside, start, body = True, number, []
        elif inside and line.strip() == "```":
            blocks.append((start, body))
            inside = False
        elif inside:
            body.append(line)
    if inside:
        raise ValueError(f"README line {start}: ```{language} block is not closed")
    return blocks


def console_sessions(text: str) -> list[list[Command]]:
    """Each ```console block as its commands, each with the lines it is shown printing."""
    sessions = []
    for start, body in fenced_blocks(text, "console"):
        commands: list[Command] = []
        for offset, line in enumerate(body, 1):
            if line.startswith("$ "):
                commands.append(Command(start + offset, line[2:], ()))
            elif not commands:
                raise ValueError(f"README line {start + offset}: output before the block's "
                                 f"first '$ ' command")
            else:
                last = commands[-1]
                commands[-1] = Command(last.line, last.command, last.expected + (line,))
        sessions.append(commands)
    return sessions


def normalise(line: str) -> str:
    """A printed or expected line with the run-to-run varying numbers replaced."""
    for pattern, replacement in VARYING:
        line = pattern.sub(replacement, line)
    return line.rstrip()


def matches(expected: tuple[str, ...], printed: list[str]) -> bool:
    """Whether the printed lines are the expected ones, an ``...`` line standing for any run."""
    exp = [None if line.strip() == ELISION else normalise(line) for line in expected]
    got = [normalise(line) for line in printed]

    @lru_cache(maxsize=None)
    def match(i: int, j: int) -> bool:
        if i == len(exp):
            return j == len(got)
        if exp[i] is None:
            return match(i + 1, j) or (j < len(got) and match(i, j + 1))
        return j < len(got) and exp[i] == got[j] and match(i + 1, j + 1)

    return match(0, 0)


def mismatch(command: Command, returncode: int, printed: str) -> str | None:
    """None when the command ran and printed what the README shows, else what differs."""
    lines = printed.splitlines()
    if returncode != 0:
        return (f"README line {command.line}: `{command.command}` exited with status "
                f"{returncode}:\n{printed}")
    if matches(command.expected, lines):
        return None
    diff = difflib.unified_diff(list(command.expected), lines, "README", "printed",
                                lineterm="", n=2)
    return (f"README line {command.line}: `{command.command}` prints other lines than the "
            f"README shows:\n" + "\n".join(diff))


def prepare_folder(folder: Path) -> Path:
    """A folder laid out as a clone after ``make install``: examples/ and .venv/bin."""
    shutil.copytree(ROOT / "examples", folder / "examples")
    bindir = folder / ".venv" / "bin"
    bindir.mkdir(parents=True)
    python = shlex.quote(sys.executable)
    for name, call in (("valvelib", f"{python} -m valvelib"), ("python", python)):
        script = bindir / name
        script.write_text(f'#!/bin/sh\nexec {call} "$@"\n', encoding="utf-8")
        script.chmod(0o755)
    return folder


def run(command: Command, folder: Path) -> tuple[int, str]:
    """Run one command as a shell runs it in ``folder``: (exit status, what it printed)."""
    proc = subprocess.run(["bash", "-c", command.command], cwd=folder, stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, text=True, timeout=600)
    return proc.returncode, proc.stdout


def run_session(commands: list[Command], folder: Path) -> list[str]:
    """Run a block's commands in order in ``folder``; what differs, one entry a command."""
    problems = [mismatch(command, *run(command, folder)) for command in commands]
    return [p for p in problems if p]


SESSIONS = console_sessions(README.read_text(encoding="utf-8"))


def test_readme_has_console_examples_of_the_users_path():
    commands = " ".join(c.command for session in SESSIONS for c in session)
    for sub in ("fit-cv", "design", "estimate-flow", "identify-friction"):
        assert f".venv/bin/valvelib {sub}" in commands, sub


@pytest.mark.parametrize("session", SESSIONS, ids=[f"line{s[0].line}" for s in SESSIONS])
def test_readme_console_block_prints_what_it_shows(session, tmp_path):
    problems = run_session(session, prepare_folder(tmp_path))
    assert not problems, "\n\n".join(problems)


def test_readme_sh_blocks_hold_only_make_targets_the_makefile_defines():
    targets = set(re.findall(r"^([a-z]+):", MAKEFILE.read_text(encoding="utf-8"), re.M))
    blocks = fenced_blocks(README.read_text(encoding="utf-8"), "sh")
    assert blocks
    for start, body in blocks:
        for offset, line in enumerate(body, 1):
            words = line.split("#")[0].split()
            if not words:
                continue
            assert words[0] == "make" and words[1] in targets, (start + offset, line)


def test_readme_never_calls_the_program_bare():
    text = README.read_text(encoding="utf-8")
    lines = [c.command for session in console_sessions(text) for c in session]
    lines += [line for _, body in fenced_blocks(text, "sh") for line in body]
    assert not [line for line in lines if BARE_PROGRAM.search(line.split("#")[0])]


def test_readme_opens_with_three_lines_then_make_report_then_a_short_quick_start():
    lines = README.read_text(encoding="utf-8").splitlines()
    assert lines[0].startswith("# ") and lines[1] == lines[5] == "" and lines[6] == "```sh"
    assert all(lines[2:5]) and lines[7].startswith("make report")
    start = lines.index("## Quick start: your own valve")
    end = next(i for i in range(start + 1, len(lines)) if lines[i].startswith("## ")
               or (lines[i] == "```" and i > start + 2))
    assert 0 < sum(1 for line in lines[start + 1:end + 1] if line.strip()) <= 15


# --------------------------------------------------------------- the comparer itself
def test_elision_stands_for_any_number_of_lines():
    assert matches(("a", "  ...", "d"), ["a", "b", "c", "d"])
    assert matches(("a", "...", "b"), ["a", "b"])
    assert not matches(("a", "...", "d"), ["a", "b", "c"])
    assert not matches(("a", "b"), ["a", "b", "c"])


def test_only_the_varying_numbers_are_normalised():
    shown = ("22 samples from x.csv -> flow.csv in 0.058 s (379 samples/s)",)
    assert matches(shown, ["22 samples from x.csv -> flow.csv in 12.1 s (1.81 samples/s)"])
    assert not matches(shown, ["23 samples from x.csv -> flow.csv in 0.058 s (379 samples/s)"])
    assert not matches(("  R²  = 0.998579 -",), ["  R²  = 0.998578 -"])


def test_a_session_reports_a_failing_command_with_its_status(tmp_path):
    session = console_sessions("```console\n$ printf 'a\\n'; exit 3\na\n```\n")[0]
    (problem,) = run_session(session, tmp_path)
    assert "README line 2" in problem and "status 3" in problem


def test_a_doctored_readme_fails(tmp_path):
    """The README's first fit-cv example with one digit changed no longer passes."""
    text = README.read_text(encoding="utf-8")
    session = next(s for s in console_sessions(text)
                   if any("fit-cv" in c.command for c in s))
    command = next(c for c in session if "fit-cv" in c.command)
    index = next(i for i, line in enumerate(command.expected) if re.search(r"= \d", line))
    doctored = list(command.expected)
    doctored[index] = re.sub(r"= (\d)", lambda m: f"= {(int(m[1]) + 1) % 10}",
                             doctored[index], count=1)
    assert doctored[index] != command.expected[index]
    status, printed = run(command, prepare_folder(tmp_path))
    assert mismatch(command, status, printed) is None
    problem = mismatch(Command(command.line, command.command, tuple(doctored)), status, printed)
    assert f"README line {command.line}" in problem and doctored[index] in problem

