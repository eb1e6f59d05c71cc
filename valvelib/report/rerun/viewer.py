"""Showing runs: rerun's notebook viewer (:func:`show_inline`) and ``valvelib view``
(:func:`view_runs`: the native viewer, or the web viewer on a machine without a display).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import urllib.parse
import uuid
from pathlib import Path

from ...core.results import RunResult
from ..outputs import is_report_run
from .blueprint import Layout, blueprint_for, blueprint_from_spec, blueprint_spec
from .read import manifests, rerun_command
from .style import import_rerun, plots_for
from .write import write_result

__all__ = ["WEB_VIEWER_PORT", "GRPC_PORT", "show_inline", "viewer_url", "view_runs",
           "runs_to_view", "union_blueprint", "viewer_environment"]


#: Ports of ``valvelib view --web``: the web viewer (HTTP) and rerun's gRPC proxy.
WEB_VIEWER_PORT, GRPC_PORT = 9090, 9876


def show_inline(result: RunResult, *, width=None, height=None, display: bool = True):
    """Show a run in rerun's notebook viewer (the ``rerun-sdk[notebook]`` extra).

    Off under ``make report``: when :func:`valvelib.report.outputs.is_report_run` is True
    this does nothing and returns None (notebooks also guard the call with
    ``if not vl.report.is_report_run():``), so executed reports stay headless and fast.
    The viewer's script and Wasm come from the installed ``rerun-notebook`` package, so it
    works offline (:func:`valvelib.report.viewer_assets.use_local_viewer_assets`).

    Parameters
    ----------
    result : valvelib.core.results.RunResult
        The run to show [-].
    width, height : int or None
        Viewer size [px]; rerun's defaults if None.
    display : bool
        Display the widget now (True) or return it for the caller to display [-].

    Returns
    -------
    rerun.notebook.Viewer or None
        The viewer widget when ``display`` is False, else None.
    """
    if not isinstance(result, RunResult):
        raise TypeError(f"result must be a valvelib RunResult (got {type(result).__name__})")
    if is_report_run():
        return None
    rr = import_rerun()
    from ..viewer_assets import use_local_viewer_assets

    use_local_viewer_assets()   # the viewer's script and Wasm from the installed package
    from rerun.notebook import Viewer

    name = result.scenario or "run"
    rec = rr.RecordingStream(
        "valvelib", recording_id=str(uuid.uuid4()),  # a live view, nothing is stored
        send_properties=False,
    )
    rec.set_log_time_enabled(False)
    rec.set_log_tick_enabled(False)
    layout = Layout.of(result)
    viewer = Viewer(width=width, height=height, recording=rec,
                    blueprint=blueprint_for(result, layout=layout))
    if display:
        viewer.display()
    rec.send_recording_name(name)
    write_result(rec, result, result.scenario, layout)
    rec.flush()
    return None if display else viewer


def _is_headless() -> bool:
    if sys.platform.startswith("linux") or sys.platform.startswith("freebsd"):
        return not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    return False


def viewer_environment(folder: Path, environ=None) -> dict:
    """The environment of a viewer ``valvelib view`` starts: rerun's usage statistics off.

    rerun reads its analytics setting from ``$XDG_CONFIG_HOME/rerun/analytics.json`` and
    offers no environment variable to turn it off (``rerun analytics disable`` writes that
    file for the user). The viewer runs with ``XDG_CONFIG_HOME`` at ``folder/config``,
    whose ``rerun/analytics.json`` says ``analytics_enabled: false``; the user's own rerun
    settings are left as they are.

    Parameters
    ----------
    folder : Path
        Folder of the viewer's files (created if missing).
    environ : mapping, optional
        The environment to start from (default ``os.environ``).

    Returns
    -------
    dict
        The environment for the viewer's process.
    """
    config = Path(folder) / "config"
    rerun_dir = config / "rerun"
    rerun_dir.mkdir(parents=True, exist_ok=True)
    settings = {"analytics_enabled": False, "analytics_id": "valvelib-view",
                "metadata": {}, "config_file_path": str(rerun_dir / "analytics.json"),
                "data_dir_path": str(Path(folder) / "data" / "rerun" / "analytics")}
    path = rerun_dir / "analytics.json"
    text = json.dumps(settings)
    if not path.is_file() or path.read_text(encoding="utf-8") != text:
        path.write_text(text, encoding="utf-8")
    env = dict(os.environ if environ is None else environ)
    env["XDG_CONFIG_HOME"] = str(config)
    return env


def viewer_url(host: str = "127.0.0.1", web_port: int = WEB_VIEWER_PORT,
               grpc_port: int = GRPC_PORT) -> str:
    """The browser URL of rerun's web viewer connected to its gRPC proxy.

    Parameters
    ----------
    host : str
        Address the viewer serves on; an any-address bind (``0.0.0.0``, ``::``) is
        reached at ``127.0.0.1`` [-].
    web_port, grpc_port : int
        HTTP port of the web viewer and port of the gRPC proxy [-].

    Returns
    -------
    str
        ``http://HOST:WEB/?url=<rerun+http://HOST:GRPC/proxy, URL-encoded>``.

    Examples
    --------
    >>> viewer_url()
    'http://127.0.0.1:9090/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A9876%2Fproxy'
    """
    if host in ("", "0.0.0.0", "::", "[::]"):
        host = "127.0.0.1"
    elif ":" in host and not host.startswith("["):
        host = f"[{host}]"  # an IPv6 address in a URL
    proxy = urllib.parse.quote(f"rerun+http://{host}:{grpc_port}/proxy", safe="")
    return f"http://{host}:{web_port}/?url={proxy}"


def union_blueprint(files: list[Path], out_dir: Path, application_id: str) -> Path | None:
    """One .rbl blueprint covering every entity of ``files`` (the viewer keeps one per app)."""
    paths, units, flags = [], {}, []
    entity_of: dict[str, list[str]] = {}
    flow_runs = 0
    for f in files:
        try:
            found = manifests(f)
        except Exception:  # noqa: BLE001 - an odd file must not stop the viewer
            continue
        flow_runs += any(m.startswith("flow/") for _, members, _ in found for m in members)
        for entity, members, member_units in found:
            for m, u in zip(members, member_units, strict=False):
                if m.startswith("faults/"):
                    flags.append(m[len("faults/"):])
                    continue
                paths.append(m)
                units.setdefault(m, u)
                entity_of.setdefault(m, [])
                if entity not in entity_of[m]:
                    entity_of[m].append(entity)
    if not paths and not flags:
        return None
    plots = plots_for(paths, units)
    # Flow runs alone open on the Flow tab (as each file's own layout does); position runs,
    # or a mix, on Position: every run, position or flow loop, has its plots.
    active = "Flow" if flow_runs == len(files) else "Position"
    bp = blueprint_from_spec(blueprint_spec(plots, entity_of, sorted(set(flags)), units=units,
                                              has_log=True, active=active))
    out = out_dir / "valvelib-runs.rbl"
    bp.save(application_id, out)
    return out


def _shown_command(argv: list[str]) -> str:
    """``argv`` as one shell line, paths under the working folder shown relative to it."""
    import shlex

    cwd = Path.cwd()
    shown = []
    for a in argv:
        if os.path.isabs(a) and Path(a).is_relative_to(cwd):
            a = os.path.relpath(a, cwd)
        shown.append(shlex.quote(a))
    return " ".join(shown)


def _valvelib_command() -> list[str]:
    """How to run this valvelib: the console script beside the interpreter, else ``-m``."""
    here = Path(sys.executable).parent / ("valvelib.exe" if os.name == "nt" else "valvelib")
    if here.is_file():
        return [str(here)]
    return [sys.executable, "-m", "valvelib"]


def runs_to_view(runs, run=None) -> list[Path]:
    """The ``.rrd`` files of the folder ``runs`` to open (only ``run``'s if given), or
    ``ValueError`` saying why there are none (``valvelib view`` checks this first).

    Examples
    --------
    >>> runs_to_view("no/such/folder")
    Traceback (most recent call last):
    ...
    ValueError: no recordings in no/such/folder/: run `make report` first ...
    """
    runs = Path(runs)
    files = sorted(runs.glob("*.rrd")) if runs.is_dir() else []
    if not files:
        raise ValueError(f"no recordings in {runs}/: run `make report` first (it writes "
                         f"{runs}/<scenario>.rrd for every scenario the notebooks run)")
    if run:
        stem = run[:-4] if run.endswith(".rrd") else run
        chosen = [f for f in files if f.stem == stem]
        if not chosen:
            available = ", ".join(f.stem for f in files)
            raise ValueError(f"unknown run {run!r} in {runs}/ (available: {available})")
        files = chosen
    return files


def view_runs(runs="reports/runs", run=None, web=False, dry_run=False,
              bind: str = "127.0.0.1") -> int:
    """Open recorded runs in the rerun viewer (``valvelib view``); returns the exit status.

    With a display, the native viewer opens on the files and a blueprint covering them.
    On a machine without one (no ``DISPLAY`` / ``WAYLAND_DISPLAY``), it prints the one
    command that serves them to a browser (this function with ``web=True``) and the URL
    to open. With ``web=True`` it runs ``rerun --serve-web`` on the files and the
    blueprint, bound to ``bind``, after printing that URL. Either runs with rerun's usage
    statistics off (:func:`viewer_environment`).

    Parameters
    ----------
    runs : str or Path
        Folder of ``.rrd`` files.
    run : str, optional
        One run (file stem) to open.
    web : bool
        Serve the web viewer (for a headless machine).
    dry_run : bool
        Print the viewer command instead of running it.
    bind : str
        Address rerun's servers listen on; the default keeps them local to this machine
        (``0.0.0.0`` would open them to the network) [-].

    Returns
    -------
    int
        0 (or the web viewer's exit status).

    Raises
    ------
    ValueError
        When there is nothing (or no such run) to open, before anything starts
        (:func:`runs_to_view`).
    """
    runs = Path(runs)
    files = runs_to_view(runs, run)
    url = viewer_url(bind)
    if not web and _is_headless():
        again = _valvelib_command() + ["view", "--runs", str(runs)]
        again += (["--run", run] if run else []) + ["--web"]
        again += ["--bind", bind] if bind != "127.0.0.1" else []
        print("no display here (DISPLAY and WAYLAND_DISPLAY are unset); serve the "
              f"{'run' if run else 'runs'} to a browser with\n"
              f"  {_shown_command(again)}\n"
              f"then open {url}\n"
              f"(from another machine, first: ssh -L {WEB_VIEWER_PORT}:127.0.0.1:"
              f"{WEB_VIEWER_PORT} -L {GRPC_PORT}:127.0.0.1:{GRPC_PORT} THIS_HOST)")
        return 0
    rerun = rerun_command()
    # Recordings of one application share the viewer's blueprint: pass one that covers
    # every opened run (it becomes the active one; the files' own blueprints are
    # defaults, restored with "Reset blueprint").
    uid = os.getuid() if hasattr(os, "getuid") else 0
    out_dir = Path(tempfile.gettempdir()) / f"valvelib-view-{uid}"
    out_dir.mkdir(parents=True, exist_ok=True)
    rbl = union_blueprint(files, out_dir, "valvelib")
    inputs = [str(f) for f in files] + ([str(rbl)] if rbl is not None else [])
    if web:
        cmd = rerun + ["--serve-web", "--bind", bind, "--web-viewer-port",
                       str(WEB_VIEWER_PORT), "--port", str(GRPC_PORT), *inputs]
        print(f"serving {len(files)} {'run' if len(files) == 1 else 'runs'} to a browser: "
              f"open {url} (Ctrl-C stops)")
        if dry_run:
            print(_shown_command(cmd))
            return 0
        try:
            return subprocess.call(cmd, env=viewer_environment(out_dir))  # noqa: S603
        except KeyboardInterrupt:
            return 0
    cmd = rerun + ["--bind", bind, *inputs]
    print("opening the rerun viewer on " + ", ".join(f.name for f in files))
    if dry_run:
        print(_shown_command(cmd))
        return 0
    subprocess.Popen(cmd, start_new_session=True,  # noqa: S603 - our own CLI
                     env=viewer_environment(out_dir))
    return 0

