"""Travel of the quarter-turn valve: opening [%] and disk angle [rad], and their one source."""

import ast
import math
from pathlib import Path

import numpy as np
import pytest

import valvelib
from valvelib.models.travel import (
    THETA_FULL_OPEN,
    angle_from_opening,
    angle_of_opening,
    opening_from_angle,
    opening_of_angle,
)

PACKAGE = Path(valvelib.__file__).resolve().parent


def test_array_forms_are_the_scalar_cores():
    x = np.linspace(0.0, 100.0, 11)
    theta = np.asarray(angle_from_opening(x))
    assert np.array_equal(theta, [angle_of_opening(v) for v in x])
    assert np.array_equal(opening_from_angle(theta), [opening_of_angle(t) for t in theta])
    assert angle_from_opening(100.0) == THETA_FULL_OPEN == math.pi / 2


@pytest.mark.parametrize("bad", [150.0, -1.0, [50.0, 100.5], math.nan])
def test_angle_from_opening_rejects_openings_off_the_travel(bad):
    with pytest.raises(ValueError, match=r"opening must be (within \[0, 100\] %|finite)"):
        angle_from_opening(bad)


@pytest.mark.parametrize("bad", [2.0, -0.1, [0.5, THETA_FULL_OPEN + 1e-9]])
def test_opening_from_angle_rejects_angles_off_the_travel(bad):
    with pytest.raises(ValueError, match=r"theta must be within \[0, π/2\] rad"):
        opening_from_angle(bad)


def test_only_the_travel_module_does_arithmetic_on_the_full_open_angle():
    """Every other module converts through the travel functions."""
    hits = []
    for path in PACKAGE.rglob("*.py"):
        if path.name == "travel.py" or "__pycache__" in path.parts:
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.BinOp) and any(
                    isinstance(side, ast.Name) and side.id == "THETA_FULL_OPEN"
                    for side in (node.left, node.right)):
                hits.append(f"{path.relative_to(PACKAGE)}:{node.lineno}")
    assert hits == []
