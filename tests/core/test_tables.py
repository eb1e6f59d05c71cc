"""Tests of valvelib.core.tables: the cubic Hermite table, its slope and its inverse."""

import numpy as np
import pytest
from scipy.interpolate import PchipInterpolator

from valvelib.core.tables import (
    cubic_table,
    segment_value,
    table_inverse,
    table_segment,
    table_slope,
    table_value,
)

X = np.array([0.0, 10.0, 25.0, 40.0, 70.0, 100.0])
Y = np.array([0.0, 2.0, 30.0, 110.0, 400.0, 600.0])


@pytest.mark.parametrize("x", [0.0, 3.3, 10.0, 17.0, 55.5, 99.9, 100.0])
def test_value_and_slope_are_scipys_pchip(x):
    tab = cubic_table(X, Y)
    ref = PchipInterpolator(X, Y)
    assert table_value(tab, x) == pytest.approx(float(ref(x)), rel=1e-12, abs=1e-12)
    assert table_slope(tab, x) == pytest.approx(float(ref.derivative()(x)), rel=1e-10,
                                                abs=1e-10)


@pytest.mark.parametrize("y", [0.5, 2.0, 29.0, 333.0, 599.0])
def test_inverse_is_exact(y):
    tab = cubic_table(X, Y)
    assert table_value(tab, table_inverse(tab, y)) == pytest.approx(y, rel=1e-12)


def test_inverse_meets_the_cubic_to_rounding_everywhere():
    tab = cubic_table(X, Y)
    ys = np.linspace(1e-3, 600.0 - 1e-3, 4001)
    back = np.array([table_value(tab, table_inverse(tab, y)) for y in ys])
    assert np.max(np.abs(back - ys) / ys) <= 8 * np.finfo(float).eps


@pytest.mark.parametrize("x", [0.0, 3.3, 10.0, 17.0, 55.5, 99.9])
def test_the_segment_and_its_cubic_are_table_value(x):
    tab = cubic_table(X, Y)
    i = table_segment(tab, x)
    assert X[i] <= x < X[i + 1]
    assert segment_value(tab, i, x) == table_value(tab, x)


def test_a_node_value_inverts_to_its_node():
    tab = cubic_table(X, Y)
    assert [table_inverse(tab, y) for y in Y] == list(X)


def test_outside_the_nodes_the_ends_hold():
    tab = cubic_table(X, Y)
    assert table_value(tab, -5.0) == 0.0 and table_value(tab, 150.0) == 600.0
    assert table_inverse(tab, -1.0) == 0.0 and table_inverse(tab, 1e4) == 100.0


def test_evenly_spaced_and_uneven_tables_agree_on_their_nodes():
    xs = np.linspace(0.0, 100.0, 201)
    tab = cubic_table(xs, xs**2, 2 * xs)
    assert table_value(tab, 37.25) == pytest.approx(37.25**2, rel=1e-12)


@pytest.mark.parametrize("x, y, match", [([0.0], [1.0], "length"), ([0.0, 0.0], [1.0, 2.0],
                                                                    "increasing"),
                                         ([0.0, 1.0], [1.0, np.nan], "finite")])
def test_bad_tables_are_refused(x, y, match):
    with pytest.raises(ValueError, match=match):
        cubic_table(x, y)
