"""Tests of valvelib.report.notebooks: the `make report` runner, its pages and its index."""

import html
import json
import re
import struct
import zlib
from pathlib import Path

import nbformat
import pytest

import valvelib.report.notebooks as report

ROOT = Path(__file__).resolve().parents[2]
NOTEBOOKS = ROOT / "notebooks"

# A remote script, stylesheet, import or font: what a page must not load.
REMOTE = re.compile(r"""<script[^>]*\ssrc=["']?(https?:)?//|<link[^>]*\shref=["']?(https?:)?//"""
                    r"""|@import\s+(url\()?["']?(https?:)?//|url\(["']?(https?:)?//"""
                    r"""|import\(["'](https?:)?//""", re.IGNORECASE)

TINY = [
    nbformat.v4.new_markdown_cell("# 99 · A *tiny* notebook\n\nInline math $x^2$."),
    nbformat.v4.new_code_cell(
        "import numpy as np\nimport valvelib as vl\nfrom matplotlib.figure import Figure\n"
        "from valvelib.report import save_figure, update_summary, runs_dir"),
    nbformat.v4.new_code_cell(
        "fig = Figure(figsize=(12, 3)); ax = fig.subplots(); ax.plot([0, 1])\n"
        "ax.set_title('A wide line [m]')\nsave_figure(fig, 'fig99-line')"),
    nbformat.v4.new_code_cell("update_summary('tiny', {'x': 1})"),
    nbformat.v4.new_code_cell(
        "r = vl.RunResult(time=np.arange(3.0))\n"
        "r.add_signal('position/theta', np.zeros(3), 'rad')\n"
        "print(f'recorded to {runs_dir()}')\nvl.record_run(r, runs_dir() / 'tiny.rrd')"),
    nbformat.v4.new_code_cell("runs_dir()"),
]


def write_notebook(path, cells):
    nb = nbformat.v4.new_notebook()
    nb.cells = cells
    nbformat.write(nb, path)
    return path


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """The tiny notebook executed into a reports folder: (page text, reports folder)."""
    folder = tmp_path_factory.mktemp("tiny")
    page = report.execute_notebook(write_notebook(folder / "99-tiny.ipynb", TINY),
                                   folder / "reports")
    return page.read_text(encoding="utf-8"), folder / "reports"


@pytest.fixture(scope="module")
def broken(tmp_path_factory):
    """A notebook whose third code cell fails: (the exception, reports folder)."""
    folder = tmp_path_factory.mktemp("broken")
    cells = [nbformat.v4.new_markdown_cell("# 98 · Broken"),
             nbformat.v4.new_code_cell("x = 1"),
             nbformat.v4.new_code_cell("y = 2"),
             nbformat.v4.new_code_cell("# check x\nassert x == 2, 'x is not two'\nz = 3"),
             nbformat.v4.new_code_cell("print('never printed')")]
    path = write_notebook(folder / "98-broken.ipynb", cells)
    with pytest.raises(report.NotebookFailed) as info:
        report.execute_notebook(path, folder / "reports")
    return info.value, folder / "reports"


def png(path, width, height):
    """A valid PNG header of the given size [px] (enough for the index)."""
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    chunk = struct.pack(">I", 13) + b"IHDR" + ihdr + struct.pack(">I", zlib.crc32(b"IHDR" + ihdr))
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk)


# ------------------------------------------------------------------------------ pages


def test_page_title_is_the_notebooks_first_heading(tiny):
    assert "<title>99 · A tiny notebook</title>" in tiny[0]


def test_page_links_back_to_the_index(tiny):
    assert '<a href="index.html">' in tiny[0]


def test_page_loads_nothing_from_the_network(tiny):
    assert REMOTE.search(tiny[0]) is None


def test_page_loads_mathjax_from_the_local_copy(tiny):
    assert f'<script src="{report.MATHJAX_URL}"></script>' in tiny[0]


def test_page_shows_no_local_path(tiny):
    text, folder = tiny
    assert str(ROOT) not in text and str(folder) not in text and str(Path.home()) not in text


def test_page_shows_report_paths_relative_to_the_report(tiny):
    text = tiny[0]
    assert "ReportPath('figures/fig99-line.png')" in text
    assert "recorded to runs" in text


def test_runner_lists_the_notebook_of_each_figure(tiny):
    manifest = json.loads((tiny[1] / "figures" / "manifest.json").read_text())
    assert manifest == {"fig99-line": {"notebook": "99-tiny", "caption": "A wide line [m]"}}


def test_page_shows_each_saved_figure_with_its_caption_under_it(tiny):
    text, folder = tiny
    assert 'alt="A wide line [m]"' in text and "<figcaption>A wide line [m]</figcaption>" in text
    assert "No description has been provided" not in text
    assert report.figures_missing_from_page(text, folder / "figures", "99-tiny") == []


def test_a_saved_figure_missing_from_its_page_is_named(tmp_path):
    (tmp_path / "manifest.json").write_text(json.dumps({
        "fig1": {"notebook": "99-x", "caption": "Shown [m]"},
        "fig2": {"notebook": "99-x", "caption": "The paper's curve"},
        "fig3": {"notebook": "98-other", "caption": "Elsewhere"}}))
    page = '<img src="data:image/png;base64,AA" alt="Shown [m]">'
    assert report.figures_missing_from_page(page, tmp_path, "99-x") == ["fig2"]
    page += '<img alt="The paper&#x27;s curve" src="x.png">'
    assert report.figures_missing_from_page(page, tmp_path, "99-x") == []


def test_notebook_title_ignores_emphasis():
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_markdown_cell("intro"),
                nbformat.v4.new_markdown_cell("# 05 — **Sensorless** flow `control`")]
    assert report.notebook_title(nb) == "05 — Sensorless flow control"


# --------------------------------------------------------------------------- failures


def test_failing_notebook_is_named_with_its_prompt_and_first_line(broken):
    message = str(broken[0])
    assert message.startswith("98-broken.ipynb: In [3] `# check x` raised AssertionError: "
                              "x is not two")
    assert "\n" not in message


def test_failing_notebook_still_writes_its_partial_page(broken):
    page = broken[0].page
    text = page.read_text(encoding="utf-8")
    assert page == broken[1] / "98-broken.html"
    assert "x is not two" in text and "never printed" in text  # the cell is there, unrun
    assert 'href="#valvelib-failed-cell"' in text and 'id="valvelib-failed-cell"' in text


def test_report_stops_with_one_line_naming_the_cell(tmp_path, monkeypatch, capsys):
    write_notebook(tmp_path / "01-fails.ipynb", [nbformat.v4.new_code_cell("1 / 0")])
    monkeypatch.setattr(report, "mathjax_source", lambda: fake_mathjax(tmp_path / "mj"))
    assert report.build_report(tmp_path, tmp_path / "out") == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "01-fails.ipynb: In [1] `1 / 0` raised ZeroDivisionError" in err[0]


def test_parameters_are_injected_after_the_tagged_cell(tmp_path):
    params = nbformat.v4.new_code_cell("VALVE = None")
    params.metadata["tags"] = ["parameters"]
    cells = [nbformat.v4.new_markdown_cell("# 97 · Parameterised"), params,
             nbformat.v4.new_code_cell("assert VALVE == 'my.toml', VALVE\nprint('valve', VALVE)")]
    path = write_notebook(tmp_path / "97-param.ipynb", cells)
    page = report.execute_notebook(path, tmp_path / "reports", parameters={"VALVE": "my.toml"})
    assert "valve my.toml" in page.read_text(encoding="utf-8")
    assert nbformat.read(path, as_version=4).cells[1].source == "VALVE = None"  # untouched


def test_parameters_need_a_tagged_cell(tmp_path):
    path = write_notebook(tmp_path / "96-plain.ipynb", [nbformat.v4.new_code_cell("x = 1")])
    with pytest.raises(ValueError, match="parameters"):
        report.execute_notebook(path, tmp_path / "reports", parameters={"VALVE": "x"})


def test_check_kernel_rejects_unknown_kernel():
    with pytest.raises(RuntimeError, match="not registered"):
        report.check_kernel("no-such-kernel-xyz")


# ---------------------------------------------------------------------------- MathJax


def fake_mathjax(folder):
    (folder / "config").mkdir(parents=True, exist_ok=True)
    (folder / "MathJax.js").write_text("// MathJax")
    (folder / "config" / "Safe.js").write_text("// Safe")
    return folder


def test_install_mathjax_copies_the_folder_where_pages_look(tmp_path):
    dest = report.install_mathjax(tmp_path / "out", fake_mathjax(tmp_path / "mj"))
    assert (tmp_path / "out" / report.MATHJAX_URL.split("?")[0]).is_file()
    assert (dest / "config" / "Safe.js").is_file()


def test_install_mathjax_rejects_a_folder_without_mathjax(tmp_path):
    with pytest.raises(ValueError, match="source"):
        report.install_mathjax(tmp_path / "out", tmp_path)


def test_mathjax_comes_from_the_installed_package():
    source = report.mathjax_source()
    assert (source / "config" / "TeX-AMS-MML_HTMLorMML-full.js").is_file()
    assert (source / "fonts" / "HTML-CSS" / "STIX-Web").is_dir()


def test_report_copies_mathjax_next_to_the_pages(tmp_path, monkeypatch):
    write_notebook(tmp_path / "01-ok.ipynb", [nbformat.v4.new_markdown_cell("# 01 · OK")])
    monkeypatch.setattr(report, "mathjax_source", lambda: fake_mathjax(tmp_path / "mj"))
    assert report.build_report(tmp_path, tmp_path / "out") == 0
    assert (tmp_path / "out" / "_static" / "mathjax" / "MathJax.js").is_file()
    assert "01 · OK" in (tmp_path / "out" / "index.html").read_text(encoding="utf-8")


# ------------------------------------------------------------------------------ index


def _stat(p50, p95, n=20):
    return {"p50": p50, "p95": p95, "n_seeds": n}


def test_index_lists_paper_numbers_beside_the_median_and_p95(tmp_path):
    summary = {"cv_fit": {"over_seeds": {"paper_test": {"a": _stat(770.1, 775.0),
                                                        "r_squared": _stat(0.9995, 0.9997)}}}}
    (tmp_path / "summary.json").write_text(json.dumps(summary))
    text = report.write_index(tmp_path, []).read_text()
    assert "767.25" in text and "<td>770.10</td>" in text and "775.00" in text
    assert "0.99953" in text and "(20 seeds)" in text
    assert "simulated" in text and "truth vs model" in text


def test_index_shows_the_deviation_of_the_median_from_the_paper(tmp_path):
    summary = {"cv_fit": {"over_seeds": {"paper_test": {"a": _stat(770.1, 775.0)}}}}
    (tmp_path / "summary.json").write_text(json.dumps(summary))
    text = report.write_index(tmp_path, []).read_text()
    row = text[text.index("<td>770.10</td>"):]
    assert row.index("+2.85 (+0.37 %)") < row.index("</tr>")


def test_index_says_a_value_lies_in_the_papers_range(tmp_path):
    (tmp_path / "summary.json").write_text(json.dumps({"cv_fit": {"water_temperature_c": 20}}))
    assert "<td>20 °C</td><td>&mdash;</td><td>within the range</td>" in \
        report.write_index(tmp_path, []).read_text()


def test_index_lists_results_before_the_set_up_and_unit_conversions(tmp_path):
    summary = {"cv_fit": {"water_temperature_c": 20, "over_seeds": {"paper_test": {
        "a": _stat(770.1, 775.0)}}}}
    (tmp_path / "summary.json").write_text(json.dumps(summary))
    text = report.write_index(tmp_path, []).read_text()
    setup = text.index("<h2>The test's set-up and unit conversions</h2>")
    assert text.index("<td>770.10</td>") < setup < text.index("<td>20 °C</td>")
    assert text.index("3.785 l/min") > setup


def test_index_says_a_truth_shared_by_rows_once(tmp_path):
    text = report.write_index(tmp_path, []).read_text()
    shared = next(c.truth for c, d in zip(report.CLAIMS, report.CLAIMS[1:], strict=False)
                  if c.truth and c.truth == d.truth)
    assert text.count(html.escape(shared)) == 1 and "<td>as above</td>" in text


def test_index_shows_the_sensorless_loop_beside_the_metered_one(tmp_path):
    loops = {"sensorless": {"settle_s": _stat(2.64, 2.79), "startup_settle_s": _stat(4.15, 4.52)},
             "metered": {"settle_s": _stat(4.01, 4.01), "startup_settle_s": _stat(7.70, 8.26)}}
    (tmp_path / "summary.json").write_text(json.dumps({"flow_dynamics": loops}))
    text = report.write_index(tmp_path, []).read_text()
    assert "<td>2.64 / 4.01 s</td>" in text and "2.79 / 4.01 s" in text
    assert "<td>4.15 / 7.70 s</td>" in text and "4.52 / 8.26 s" in text


@pytest.mark.parametrize("kwargs, name", [
    ({"op": "=<", "value": 3.0}, "op"),
    ({"op": "<=", "value": "3"}, "value"),
    ({"op": "<=", "value": float("nan")}, "value"),
    ({"op": "<="}, "value"),
    ({"within": 0.0}, "within"),
    ({"within_rel": -0.1}, "within_rel"),
    ({"op": "<=", "value": 3.0, "stat": "p90"}, "stat"),
    ({"op": "<=", "value": 3.0, "part": -1}, "part"),
    ({"op": "<=", "value": 3.0, "within": 0.5}, "within"),
    ({}, "op"),
])
def test_goal_refuses_bad_arguments_naming_them(kwargs, name):
    with pytest.raises((TypeError, ValueError), match=rf"\b{name}\b"):
        report.Goal(**kwargs)


def test_claim_refuses_a_goal_on_a_key_it_does_not_have():
    with pytest.raises(ValueError, match="part"):
        report.Claim("beyond", "x", "", "a.b|a.c", goal=report.Goal("<=", 1.0, part=2))


def test_goal_within_the_papers_rounding():
    goal = report.Goal.paper_rounding("0.99953")
    assert goal.met(0.999534, 0.99953) and not goal.met(0.999461, 0.99953)
    assert goal.text(0.99953) == "0.99953 ± 0.000005 at p50 (the paper's rounding)"


GOAL_ROWS = [report.Claim("beyond", "largest flow error", "(not in the paper)", "run.flow",
                          "{:.2f} %", goal=report.Goal("<=", 3.0, stat="p95", unit="%")),
             report.Claim("beyond", "disk hold", "(not in the paper)", "run.hold",
                          "{:.1f} counts", goal=report.Goal("<=", 4.0, stat="p95",
                                                            unit="counts")),
             report.Claim("beyond", "ripple", "(not in the paper)", "run.ripple", "{:.2f} %")]
GOAL_SUMMARY = {"run": {"flow": _stat(1.2, 1.9), "hold": _stat(3.9, 6.9), "ripple": 0.16}}


def _goal_index(tmp_path, monkeypatch):
    monkeypatch.setattr(report, "CLAIMS", GOAL_ROWS)
    (tmp_path / "summary.json").write_text(json.dumps(GOAL_SUMMARY))
    return report.write_index(tmp_path, []).read_text()


def _row(text, quantity):
    start = text.index(f"<td>{quantity}</td>")
    return text[start:text.index("</tr>", start)]


def test_index_marks_a_missed_goal_and_counts_it_in_the_header(tmp_path, monkeypatch):
    text = _goal_index(tmp_path, monkeypatch)
    assert "≤ 4 counts at p95: <span class='missed'>✗</span>" in _row(text, "disk hold")
    assert "≤ 3 % at p95: <span class='met'>✓</span>" in _row(text, "largest flow error")
    assert "<strong>1 of 2 stated goals met</strong>" in text


def test_index_shows_no_mark_on_a_row_without_a_goal(tmp_path, monkeypatch):
    row = _row(_goal_index(tmp_path, monkeypatch), "ripple")
    assert "<td>0.16 %</td><td>&mdash;</td><td>&mdash;</td><td>&mdash;</td>" in row
    assert "✓" not in row and "✗" not in row


def test_summary_lists_each_goal_with_its_value_and_verdict(tmp_path, monkeypatch):
    _goal_index(tmp_path, monkeypatch)
    goals = json.loads((tmp_path / "summary.json").read_text())["goals"]
    assert goals == {"largest flow error": {"goal": "<= 3 % at p95", "value": 1.9, "met": True},
                     "disk hold": {"goal": "<= 4 counts at p95", "value": 6.9, "met": False}}


def test_index_shows_angle_errors_in_mrad(tmp_path):
    over = {f"position_step_dp2bar_{c}/steady_state_error": _stat(e, 2 * e)
            for c, e in (("pid", 0.0112), ("smc", 7.6e-4), ("smc_lugre", 3.76e-05))}
    (tmp_path / "summary.json").write_text(json.dumps({"position_control": {"over_seeds": over}}))
    text = report.write_index(tmp_path, []).read_text()
    assert "PID 11, SMC 0.76, SMC+LuGre 0.038 mrad" in text
    assert "PID 22, SMC 1.5, SMC+LuGre 0.075 mrad" in text


def test_index_lists_each_run_with_the_command_that_opens_it(tmp_path):
    (tmp_path / "runs").mkdir()
    (tmp_path / "runs" / "flow_steps.rrd").write_bytes(b"x")
    text = report.write_index(tmp_path, []).read_text()
    assert '<a href="runs/flow_steps.rrd">flow_steps.rrd</a>' in text
    assert "<code>make view RUN=flow_steps</code>" in text


def test_index_groups_figures_by_notebook_with_captions(tmp_path):
    png(tmp_path / "figures" / "fig02.png", 600, 400)
    png(tmp_path / "figures" / "fig30.png", 600, 400)
    (tmp_path / "figures" / "manifest.json").write_text(json.dumps({
        "fig02": {"notebook": "01-cv", "caption": "Cv against opening"},
        "fig30": {"notebook": "05-flow", "caption": "Flow steps"}}))
    pages = []
    for stem, title in (("01-cv", "01 · Cv"), ("05-flow", "05 · Flow")):
        (tmp_path / f"{stem}.html").write_text(f"<title>{title}</title>")
        pages.append(tmp_path / f"{stem}.html")
    text = report.write_index(tmp_path, pages).read_text()
    gallery = text[text.index("<h2>Figures</h2>"):]
    assert gallery.index("01 · Cv") < gallery.index("Cv against opening") \
        < gallery.index("05 · Flow") < gallery.index("Flow steps")


def test_index_gives_a_wide_figure_the_full_width_and_a_full_size_link(tmp_path):
    png(tmp_path / "figures" / "fig21.png", 2000, 600)
    png(tmp_path / "figures" / "fig02.png", 600, 400)
    text = report.write_index(tmp_path, []).read_text()
    assert '<figure class="fig wide"><a href="figures/fig21.png">' in text
    assert '<figure class="fig"><a href="figures/fig02.png">' in text
    assert '<a href="figures/fig21.png">full size</a>' in text


def test_index_loads_nothing_from_the_network(tmp_path):
    assert REMOTE.search(report.write_index(tmp_path, []).read_text()) is None


# ------------------------------------------------------------------- real notebooks


@pytest.mark.slow
def test_notebook_01_executes_and_writes_its_outputs(tmp_path):
    page = report.execute_notebook(NOTEBOOKS / "01-flow-coefficient.ipynb", tmp_path)
    text = page.read_text(encoding="utf-8")
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert {"a", "b", "x0", "p", "r_squared"} <= set(summary["cv_fit"])
    assert (tmp_path / "figures" / "fig02-cv-vs-opening.png").exists()
    assert (tmp_path / "figures" / "fig03-cv-fit.png").exists()
    assert "<title>01 · Flow coefficient" in text
    assert REMOTE.search(text) is None and str(ROOT) not in text and str(tmp_path) not in text


def test_design_index_lists_the_valves_numbers_and_fallbacks(tmp_path):
    summary = {"valve": {"name": "My DN100", "fallbacks": ["friction: datasheet"]},
               "valve_design": {"lam": 30.0, "eta": 60.0, "phi": 3.0,
                                "gain_margin_db": 7.08, "phase_margin_deg": 62.5}}
    (tmp_path / "summary.json").write_text(json.dumps(summary))
    text = report.write_index(tmp_path, [], valve=tmp_path / "my-dn100.toml").read_text()
    assert "<title>valvelib design report: My DN100</title>" in text
    assert "<li>friction: datasheet</li>" in text
    assert "30 1/s, 60 N·m, 3 rad/s" in text and "7.1 dB / 62°" in text
    assert "767.25" not in text                      # not the paper's table


@pytest.mark.slow
def test_design_report_of_an_example_valve_builds(tmp_path, capsys):
    valve = ROOT / "examples" / "valves" / "valmate-dn100.toml"
    assert report.build_report(NOTEBOOKS, tmp_path, valve=valve) == 0
    out = tmp_path / "valmate-dn100"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["valve"]["file"] == "valmate-dn100.toml"
    assert summary["valve_cv"]["r_squared"] < 0.999        # Eq. 2 describes it less well
    assert (out / "index.html").is_file() and (out / "07-valve-design.html").is_file()
    assert sorted(p.name for p in (out / "runs").glob("*.rrd")) == [
        "valve_flow_steps.rrd", "valve_position_step.rrd"]
    assert str(ROOT) not in (out / "07-valve-design.html").read_text(encoding="utf-8")


def test_a_valve_file_outside_the_checkout_is_named_by_its_file_name(tmp_path, monkeypatch):
    params = nbformat.v4.new_code_cell("VALVE = None")
    params.metadata["tags"] = ["parameters"]
    cells = [nbformat.v4.new_markdown_cell("# 07 · Design"), params,
             nbformat.v4.new_code_cell("print('name', open(VALVE).read().strip())")]
    nb_dir = tmp_path / "checkout" / "notebooks"
    nb_dir.mkdir(parents=True)
    write_notebook(nb_dir / "07-design.ipynb", cells)
    elsewhere = tmp_path / "plant" / "valves"
    elsewhere.mkdir(parents=True)
    (elsewhere / "mine.toml").write_text('name = "mine"\n')
    monkeypatch.setattr(report, "mathjax_source", lambda: fake_mathjax(tmp_path / "mj"))
    assert report.build_report(nb_dir, tmp_path / "out", valve=elsewhere / "mine.toml") == 0
    page = (report.valve_report_dir(tmp_path / "out", elsewhere / "mine.toml")
            / "07-design.html").read_text(encoding="utf-8")
    assert 'name name = "mine"' in page                  # read from the valve's own folder
    assert "mine.toml" in page and str(elsewhere) not in page
