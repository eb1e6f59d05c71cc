"""The package's layers import one way, the namespace is curated, the code speaks of its subject."""

import ast
import re
from pathlib import Path

import valvelib as vl

PACKAGE = Path(vl.__file__).resolve().parent

#: Layers from the bottom, with their rank; a module may import only its own layer and
#: layers of lower rank. rigs, controllers and io share a rank: none imports another.
RANK = {"core": 0, "models": 1, "rigs": 2, "controllers": 2, "io": 2, "analysis": 3, "sim": 4,
        "studies": 5, "plots": 6, "report": 7, "cli": 8}


def _layer(module: str) -> str | None:
    parts = module.split(".")
    if parts[0] != "valvelib" or len(parts) < 2:
        return None
    return parts[1] if parts[1] in RANK else None


def _module_name(path: Path) -> str:
    rel = path.relative_to(PACKAGE.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _imports(path: Path, lazy: bool):
    """(line, imported module) of the module-level imports (lazy: also those in functions)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    here = _module_name(path)
    package = here if path.name == "__init__.py" else here.rsplit(".", 1)[0]
    nodes = ast.walk(tree) if lazy else tree.body
    for node in nodes:
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            yield node.lineno, mod
        elif isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name


def _modules():
    return [p for p in PACKAGE.rglob("*.py") if "__pycache__" not in p.parts]


def test_every_module_is_in_a_layer():
    loose = [p.name for p in PACKAGE.glob("*.py")
             if p.stem not in ("__init__", "__main__", "cli")]
    assert loose == []


def test_imports_run_one_way():
    """No module-level import goes up a layer or across from rigs to controllers."""
    bad = []
    for path in _modules():
        own = _layer(_module_name(path))
        if own is None:
            continue
        for line, mod in _imports(path, lazy=False):
            target = _layer(mod)
            if target is None or target == own:
                continue
            if RANK[target] > RANK[own] or (RANK[target] == RANK[own]):
                bad.append(f"{path.relative_to(PACKAGE)}:{line} imports {mod}")
    assert bad == []


def test_lazy_upward_imports_are_only_plots_or_the_package_version():
    """Inside functions, a lower layer may reach up only for a figure (``.plot()``)."""
    bad = []
    for path in _modules():
        own = _layer(_module_name(path))
        if own is None:
            continue
        for line, mod in _imports(path, lazy=True):
            target = _layer(mod)
            if target is None or target == own or RANK[target] <= RANK[own]:
                continue
            if target != "plots":
                bad.append(f"{path.relative_to(PACKAGE)}:{line} imports {mod}")
    assert bad == []


def test_models_import_nothing_above_them():
    for path in (PACKAGE / "models").rglob("*.py"):
        for _, mod in _imports(path, lazy=True):
            assert _layer(mod) in (None, "core", "models", "plots"), (path.name, mod)


def test_controllers_and_analysis_read_no_rig():
    """Truth stays in the rig: controllers, estimators and identification import no rig."""
    for sub in ("controllers", "analysis"):
        for path in (PACKAGE / sub).rglob("*.py"):
            for _, mod in _imports(path, lazy=True):
                assert _layer(mod) != "rigs", (path.name, mod)


def test_namespace_is_curated():
    names = [n for n in dir(vl) if not n.startswith("_")]
    assert len(names) <= 100
    assert not [n for n in names if re.fullmatch(r"[A-Z]{1,3}_[A-Z0-9_]+", n)
                and n not in ("PAPER_CV", "PAPER_R_SQUARED", "BUTTERFLY_FL", "CANUDAS_1995",
                              "VALVE_DN100_FRICTION", "THETA_FULL_OPEN", "DN100_SHAFT_INERTIA")]
    assert "PackageNotFoundError" not in names
    for sub in ("core", "models", "rigs", "controllers", "analysis", "sim", "studies", "plots",
                "report"):
        assert getattr(vl, sub).__name__ == f"valvelib.{sub}"
    assert callable(vl.simulate) and callable(vl.montecarlo)


def test_the_public_names_keep_working():
    for name in ("LogisticCv", "PAPER_CV", "cv_from_measurement", "flow_from_cv", "cv_to_kv",
                 "kv_to_cv", "r_squared", "LuGre", "CANUDAS_1995", "identify_lugre",
                 "ValveActuator", "SlidingModeController", "PIDController", "AngleSensor",
                 "StepReference", "ConstantReference", "simulate", "CvTestBench", "PipeLoop",
                 "SensorlessFlowController", "simulate_flow", "run_scenario", "scenario_names",
                 "montecarlo", "record_run", "read_recording", "Recording"):
        assert hasattr(vl, name), name


def test_the_code_speaks_of_its_subject():
    pattern = re.compile(r"\bissue[s]?[ -]?#?[0-9]+|\bthe issue\b|_issue_|issue/"
                         r"|\bhonest chain\b", re.IGNORECASE)
    root_dir = PACKAGE.parent
    roots = [PACKAGE, root_dir / "notebooks", root_dir / "benchmarks", root_dir / "tests"]
    files = [p for root in roots for p in root.rglob("*")] + [root_dir / "pyproject.toml"]
    this = Path(__file__).resolve()  # holds the pattern itself
    hits = []
    for path in files:
        if (path.suffix not in (".py", ".ipynb", ".toml") or "__pycache__" in path.parts
                or path.resolve() == this):
            continue
        for i, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            if pattern.search(line) and "python-control issue" not in line:
                hits.append(f"{path.name}:{i}")
    assert hits == []
