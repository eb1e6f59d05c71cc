"""Where notebooks put their outputs: figures, summary sections, recorded runs.

``make report`` (:mod:`valvelib.report.notebooks`) sets, for each notebook it executes,
``VALVELIB_REPORT=1``, ``VALVELIB_REPORT_DIR`` (the reports folder) and
``VALVELIB_NOTEBOOK`` (the notebook's file stem, e.g. ``01-flow-coefficient``).

Run by hand (Jupyter, a script), nothing is written into the report: :func:`report_dir`
is a scratch folder per notebook, ``<cache>/notebook-outputs/<stem>`` with ``<cache>``
the valvelib cache root (``$VALVELIB_CACHE_DIR``, else ``$XDG_CACHE_HOME/valvelib`` or
``~/.cache/valvelib``), and the first use prints that folder once. The stem is
``$VALVELIB_NOTEBOOK``, else the notebook Jupyter runs (``$JPY_SESSION_NAME``), else
``session``. An explicit ``VALVELIB_REPORT_DIR`` is always honoured. The folder never
depends on where valvelib is installed, so an installed package never writes into
site-packages.

The paths returned here are :class:`ReportPath` objects: ordinary paths for every file
operation, which show themselves relative to the report folder (``figures/fig02.png``)
when they are the value of a notebook cell or put in an f-string, so no executed page
shows a local folder.

All figures are written with the Agg backend under :func:`figures_dir`; each is listed
with its notebook and caption in ``<figures>/manifest.json``, from which the report's
index groups them.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import numpy as np

from ..core.kernels import cache_root

__all__ = [
    "ReportPath",
    "is_report_run",
    "report_dir",
    "figures_dir",
    "runs_dir",
    "save_figure",
    "figure_caption",
    "read_manifest",
    "update_summary",
    "read_summary",
    "MANIFEST",
]

_ENV_DIR = "VALVELIB_REPORT_DIR"
_ENV_FLAG = "VALVELIB_REPORT"
_ENV_NOTEBOOK = "VALVELIB_NOTEBOOK"

#: File name of the figure manifest in the figures folder.
MANIFEST = "manifest.json"

_announced: set[str] = set()


class ReportPath(type(Path())):
    """A path in the report folder that shows itself relative to that folder.

    It is a :class:`pathlib.Path` (``str()`` and ``os.fspath()`` give the absolute
    path, so every file operation is unchanged); ``repr()`` and ``format()`` (f-strings)
    give the path relative to :func:`report_dir`, e.g. ``figures/fig02-cv-vs-opening.png``,
    or relative to the working folder, or the bare file name, whichever applies first.

    Examples
    --------
    >>> import os
    >>> p = ReportPath(os.path.join(_report_root(), "figures", "fig.png"))
    >>> f"{p}"
    'figures/fig.png'
    >>> p.is_absolute()
    True
    """

    def _shown(self) -> str:
        for root in (_report_root(), Path.cwd()):
            try:
                return self.relative_to(root).as_posix() or "."
            except ValueError:
                continue
        return self.name

    def __repr__(self) -> str:
        return f"ReportPath({self._shown()!r})"

    def __format__(self, spec: str) -> str:
        return format(self._shown(), spec)

    def _repr_pretty_(self, printer, cycle) -> None:  # IPython's display of a cell value
        printer.text(repr(self))


def is_report_run() -> bool:
    """True when executed by ``make report`` (headless: no widgets, no inline viewer)."""
    return os.environ.get(_ENV_FLAG, "") == "1"


def _notebook_stem() -> str:
    """Stem of the running notebook: the runner's variable, Jupyter's session, or "session"."""
    for value in (os.environ.get(_ENV_NOTEBOOK), os.environ.get("JPY_SESSION_NAME")):
        if value:
            stem = Path(value).stem
            if stem:
                return "".join(c if c.isalnum() or c in "-_." else "_" for c in stem)
    return "session"


def _report_root() -> Path:
    """The report folder without creating it (see :func:`report_dir`)."""
    env = os.environ.get(_ENV_DIR)
    if env:
        return Path(env).expanduser().resolve()
    return (cache_root() / "notebook-outputs" / _notebook_stem()).resolve()


def report_dir() -> ReportPath:
    """The folder this notebook writes to, created if absent.

    ``$VALVELIB_REPORT_DIR`` when set (``make report`` sets it), else the scratch folder
    ``<cache>/notebook-outputs/<notebook stem>``; the first use of a scratch folder prints
    one line naming it.

    Returns
    -------
    ReportPath
        The absolute folder.
    """
    path = _report_root()
    path.mkdir(parents=True, exist_ok=True)
    if not os.environ.get(_ENV_DIR) and str(path) not in _announced:
        _announced.add(str(path))
        print(f"valvelib: not a `make report` run, so outputs go to {path} "
              "(the report is untouched)", file=sys.stdout)
    return ReportPath(path)


def figures_dir() -> ReportPath:
    """``<reports>/figures``, created if absent."""
    path = report_dir() / "figures"
    path.mkdir(parents=True, exist_ok=True)
    return path


def runs_dir() -> ReportPath:
    """``<reports>/runs`` for recorded ``.rrd`` files, created if absent."""
    path = report_dir() / "runs"
    path.mkdir(parents=True, exist_ok=True)
    return path


def figure_caption(fig) -> str:
    """The default one-line caption of ``fig``: its suptitle, else its first axes title.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.

    Returns
    -------
    str
        The caption on one line ("" when the figure has no title at all).
    """
    texts = [fig.get_suptitle()] if hasattr(fig, "get_suptitle") else []
    for ax in fig.get_axes():
        texts.extend(ax.get_title(loc) for loc in ("center", "left", "right"))
    for text in texts:
        if text and text.strip():
            return " ".join(text.split())
    return ""


def read_manifest(folder=None) -> dict:
    """The figure manifest ``{name: {"notebook": stem, "caption": text}}`` of ``folder``.

    Parameters
    ----------
    folder : path-like or None
        A figures folder; default :func:`figures_dir`.

    Returns
    -------
    dict
        Empty if there is no (readable) manifest.
    """
    path = Path(folder if folder is not None else figures_dir()) / MANIFEST
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def _write_manifest(folder: Path, data: dict) -> None:
    text = json.dumps(data, indent=2, sort_keys=True, ensure_ascii=False) + "\n"
    (Path(folder) / MANIFEST).write_text(text, encoding="utf-8")


def save_figure(fig, name: str, dpi: int = 120, caption: str | None = None) -> ReportPath:
    """Write ``fig`` as ``<figures>/<name>.png``, list it in the figure manifest and, in a
    Jupyter kernel, show it in the cell.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure (axes should carry units in brackets).
    name : str
        File stem, e.g. ``"fig02-cv-vs-opening"``; letters, digits, ``-`` and ``_`` only.
    dpi : int
        Resolution [dots per inch].
    caption : str or None
        One-line caption in the report's index; default :func:`figure_caption` (the
        suptitle, else the first axes title).

    Returns
    -------
    ReportPath
        The written file.

    Raises
    ------
    ValueError
        If ``name`` has other characters.
    TypeError
        If ``caption`` is not a str.
    """
    if not isinstance(name, str) or not name or not all(c.isalnum() or c in "-_" for c in name):
        raise ValueError(f"name must be letters, digits, '-' or '_' (got {name!r})")
    if caption is not None and not isinstance(caption, str):
        raise TypeError(f"caption must be a str (got {type(caption).__name__})")
    folder = figures_dir()
    path = folder / f"{name}.png"
    # Fixed metadata so two runs write byte-identical files.
    fig.savefig(path, dpi=dpi, bbox_inches="tight", metadata={"Software": None})
    manifest = read_manifest(folder)
    text = " ".join((figure_caption(fig) if caption is None else caption).split())
    manifest[name] = {"notebook": os.environ.get(_ENV_NOTEBOOK, ""), "caption": text}
    _write_manifest(folder, manifest)
    _show_in_notebook(path, text or name)
    return path


def _show_in_notebook(png: Path, caption: str) -> None:
    """Show the saved figure ``png`` in the cell that saved it, when that runs in a Jupyter
    kernel (a saved figure is on its notebook's page wherever in the cell it was saved,
    a pyplot figure or not), with ``caption`` as the image's alternative text (the
    report's page prints it under the image)."""
    ipython = sys.modules.get("IPython")
    shell = ipython.get_ipython() if ipython is not None else None
    if shell is not None and getattr(shell, "kernel", None) is not None:
        from IPython.display import Image, display

        display(Image(filename=str(png)), metadata={"image/png": {"alt": caption}})


def _to_jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [_to_jsonable(v) for v in obj.tolist()]
    if isinstance(obj, (np.bool_, bool)):
        return bool(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.floating, float)):
        value = float(obj)
        if not np.isfinite(value):
            return None
        # 12 significant digits: stable across runs, free of float noise.
        return float(f"{value:.12g}")
    return obj


def update_summary(section: str, data: dict) -> ReportPath:
    """Merge ``{section: data}`` into ``<reports>/summary.json`` (keys sorted, floats rounded).

    Parameters
    ----------
    section : str
        Top-level key, e.g. ``"cv_fit"``.
    data : dict
        JSON-serialisable content (numpy scalars and arrays are converted; NaN -> null).

    Returns
    -------
    ReportPath
        The summary file.
    """
    path = report_dir() / "summary.json"
    summary = read_summary()
    summary[section] = _to_jsonable(data)
    path.write_text(json.dumps(summary, indent=2, sort_keys=True) + "\n")
    return path


def read_summary() -> dict:
    """The current ``<reports>/summary.json`` as a dict (empty if absent)."""
    path = report_dir() / "summary.json"
    if not path.exists():
        return {}
    return json.loads(path.read_text())
