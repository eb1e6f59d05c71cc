"""Cubic Hermite tables: one interpolation, its slope and its inverse, for Python and numba.

A table is a float64 array of shape (3, n): node abscissae (strictly increasing), node
values and node slopes. Between nodes the curve is the cubic Hermite polynomial through
the two nodes with their slopes; with the Fritsch-Carlson (PCHIP) slopes of scipy's
``PchipInterpolator`` (the default of :func:`cubic_table`) a monotone data set gives a
monotone, C¹ curve, and :func:`table_inverse` is its inverse to rounding.

The engines evaluate a valve's characteristic Cv(opening) (any
:class:`~valvelib.models.cv.CvCharacteristic`, tabulated densely) and the disk's
dynamic-torque coefficient C_t(θ) with these kernels; outside the nodes a table keeps its
end values.

Examples
--------
>>> import numpy as np
>>> tab = cubic_table([0.0, 1.0, 2.0], [0.0, 1.0, 4.0])
>>> round(table_value(tab, 1.5), 6), round(table_inverse(tab, table_value(tab, 1.5)), 12)
(2.1875, 1.5)
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .kernels import register_cache_locator

register_cache_locator()  # numba's cache of the package, before any kernel is defined

#: Machine epsilon of float64.
_EPS = 2.220446049250313e-16

__all__ = ["cubic_table", "table_value", "table_slope", "table_inverse", "table_values",
           "table_segment", "segment_value"]


def cubic_table(x, y, slopes=None) -> np.ndarray:
    """A (3, n) table [x; y; dy/dx] for the kernels of this module.

    Parameters
    ----------
    x : array_like
        Node abscissae, strictly increasing, at least 2 [unit of x].
    y : array_like
        Node values [unit of y].
    slopes : array_like, optional
        Node slopes [unit of y / unit of x]; default the PCHIP (Fritsch-Carlson) slopes.

    Returns
    -------
    numpy.ndarray
        float64, shape (3, n), C-contiguous.

    Raises
    ------
    ValueError
        Fewer than 2 nodes, lengths that differ, non-finite values, or x not increasing.
    """
    x = np.asarray(x, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    if x.size < 2 or y.shape != x.shape:
        raise ValueError("x and y must be 1-D of equal length >= 2")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise ValueError("x and y must be finite")
    if np.any(np.diff(x) <= 0):
        raise ValueError("x must be strictly increasing")
    if slopes is None:
        from scipy.interpolate import PchipInterpolator

        m = PchipInterpolator(x, y).derivative()(x)
    else:
        m = np.asarray(slopes, dtype=float).ravel()
        if m.shape != x.shape or not np.all(np.isfinite(m)):
            raise ValueError("slopes must be finite, one per node")
    return np.ascontiguousarray(np.vstack([x, y, m]))


@njit(cache=True, inline="always")
def _segment(tab, row, v):
    """Index i of the segment holding v in row ``row`` (0: abscissae, 1: values).

    First the segment a uniform spacing would give (exact for an evenly spaced table,
    such as a characteristic's kernel table), then bisection.
    """
    n = tab.shape[1]
    first = tab[row, 0]
    span = tab[row, n - 1] - first
    i = int((v - first) / span * (n - 1)) if span > 0.0 else 0
    if i < 0:
        i = 0
    elif i > n - 2:
        i = n - 2
    if tab[row, i] <= v < tab[row, i + 1]:
        return i
    lo = 0
    hi = n - 1
    while hi - lo > 1:
        mid = (lo + hi) >> 1
        if v >= tab[row, mid]:
            lo = mid
        else:
            hi = mid
    return lo


@njit(cache=True, inline="always")
def _hermite(tab, i, x):
    """Value of segment i's cubic at x."""
    x0 = tab[0, i]
    dx = tab[0, i + 1] - x0
    t = (x - x0) / dx
    t1 = 1.0 - t
    h00 = (1.0 + 2.0 * t) * t1 * t1
    h10 = t * t1 * t1
    h01 = t * t * (3.0 - 2.0 * t)
    h11 = -t * t * t1
    return (h00 * tab[1, i] + h10 * dx * tab[2, i]
            + h01 * tab[1, i + 1] + h11 * dx * tab[2, i + 1])


@njit(cache=True, inline="always")
def _hermite_slope(tab, i, x):
    """Slope of segment i's cubic at x."""
    x0 = tab[0, i]
    dx = tab[0, i + 1] - x0
    t = (x - x0) / dx
    d00 = 6.0 * t * (t - 1.0)
    d10 = (1.0 - t) * (1.0 - 3.0 * t)
    d11 = t * (3.0 * t - 2.0)
    return ((tab[1, i + 1] - tab[1, i]) * (-d00) / dx
            + d10 * tab[2, i] + d11 * tab[2, i + 1])


@njit(cache=True)
def table_value(tab, x):
    """Value of the table at x (the end values outside the nodes) [unit of y].

    Parameters
    ----------
    tab : numpy.ndarray
        (3, n) table from :func:`cubic_table`.
    x : float
        Abscissa [unit of x].

    Returns
    -------
    float
        Cubic Hermite interpolation [unit of y].
    """
    n = tab.shape[1]
    if x <= tab[0, 0]:
        return tab[1, 0]
    if x >= tab[0, n - 1]:
        return tab[1, n - 1]
    return segment_value(tab, table_segment(tab, x), x)


@njit(cache=True, inline="always")
def table_segment(tab, x):
    """Index i of the segment [x_i, x_{i+1}) holding x, within 0..n-2 [-].

    The one search of :func:`table_value`, for a kernel that reads several rows of a
    table at one abscissa (:func:`segment_value` for the cubic, a linear row beside it).

    Parameters
    ----------
    tab : numpy.ndarray
        (r, n) table, r >= 3, abscissae in row 0.
    x : float
        Abscissa within the nodes [unit of x].

    Returns
    -------
    int
        Segment index [-].
    """
    return _segment(tab, 0, x)


@njit(cache=True, inline="always")
def segment_value(tab, i, x):
    """The cubic Hermite value of segment ``i`` (:func:`table_segment`) at x [unit of y].

    Parameters
    ----------
    tab : numpy.ndarray
        (r, n) table, r >= 3 (abscissae, values, slopes).
    i : int
        Segment index, 0..n-2 [-].
    x : float
        Abscissa [unit of x].

    Returns
    -------
    float
        Value [unit of y]; :func:`table_value` is this at its segment inside the nodes.
    """
    return _hermite(tab, i, x)


@njit(cache=True)
def table_slope(tab, x):
    """dy/dx of the table at x (0 outside the nodes) [unit of y / unit of x].

    Parameters
    ----------
    tab : numpy.ndarray
        (3, n) table.
    x : float
        Abscissa [unit of x].

    Returns
    -------
    float
        Slope of the cubic Hermite interpolation.
    """
    n = tab.shape[1]
    if x < tab[0, 0] or x > tab[0, n - 1]:
        return 0.0
    i = min(_segment(tab, 0, x), n - 2)
    return _hermite_slope(tab, i, x)


@njit(cache=True)
def table_inverse(tab, y):
    """The x at which a monotone increasing table passes y (its ends outside) [unit of x].

    The node values give the segment; on it the Hermite cubic is written in powers of
    the segment's own abscissa t = (x − x_i)/(x_{i+1} − x_i),
    y(t) = y_i + t·(m_i + t·(3Δy − 2m_i − m_{i+1} + t·(m_i + m_{i+1} − 2Δy))) with the
    slopes m scaled to the segment, and Newton steps in t, safeguarded by bisection,
    solve it until the cubic meets y within a few ulps of y (or the step is below 1e-14
    of the segment): the inverse of :func:`table_value` for a monotone table (PCHIP of
    increasing data) to rounding.

    Parameters
    ----------
    tab : numpy.ndarray
        (3, n) table with increasing values.
    y : float
        Value [unit of y].

    Returns
    -------
    float
        Abscissa [unit of x], within [x_0, x_{n-1}].
    """
    n = tab.shape[1]
    if y <= tab[1, 0]:
        return tab[0, 0]
    if y >= tab[1, n - 1]:
        return tab[0, n - 1]
    i = _segment(tab, 1, y)
    a = tab[0, i]
    b = tab[0, i + 1]
    ya = tab[1, i]
    dy = tab[1, i + 1] - ya
    if dy <= 0.0:
        return a
    dx = b - a
    c1 = dx * tab[2, i]
    m1 = dx * tab[2, i + 1]
    c2 = 3.0 * dy - 2.0 * c1 - m1
    c3 = c1 + m1 - 2.0 * dy
    target = y - ya
    # solved once the cubic meets y within a few ulps of y (closer is below rounding)
    ftol = 4.0 * _EPS * abs(y)
    t = target / dy
    lo = 0.0
    hi = 1.0
    for _ in range(60):
        f = t * (c1 + t * (c2 + t * c3)) - target
        if abs(f) <= ftol:
            break
        if f > 0.0:
            hi = t
        else:
            lo = t
        d = c1 + t * (2.0 * c2 + 3.0 * c3 * t)
        tn = t - f / d if d > 0.0 else 0.5 * (lo + hi)
        if not (lo < tn < hi):
            # a Newton step past the bracket goes to its nearer end (a root at a node is
            # then found at once, not by halving); bisection if t is already there
            tn = min(max(tn, lo), hi)
            if tn == t:
                tn = 0.5 * (lo + hi)
        if abs(tn - t) <= 1e-14:
            t = tn
            break
        t = tn
    return min(max(a + t * dx, a), b)


def table_values(tab, x) -> np.ndarray:
    """:func:`table_value` at every element of ``x`` (array in, array out)."""
    xs = np.asarray(x, dtype=float)
    out = np.array([table_value(tab, float(v)) for v in xs.ravel()])
    return out.reshape(xs.shape)
