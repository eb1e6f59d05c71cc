"""Borrowed array views of the engines' loops: the same memory, no reference counts."""

import numpy as np
import pytest
from numba import njit
from numba.core.errors import TypingError

from valvelib.core.borrow import borrowed, keep_alive


@njit
def _scaled_in_place(a, k):
    v = borrowed(a)
    for i in range(v.size):
        v[i] *= k
    return v.sum()


@njit
def _local_sum(n):
    mem = np.arange(n, dtype=np.float64)
    v = borrowed(mem)
    s = 0.0
    for i in range(v.size):
        s += v[i]
    keep_alive(mem)
    return s


@njit
def _row_of(a, i):
    v = borrowed(a)
    return v[i, :].sum(), v.shape[0], v.strides[0]


def test_a_borrowed_view_reads_and_writes_the_arrays_memory():
    a = np.arange(5.0)
    assert _scaled_in_place(a, 2.0) == pytest.approx(20.0)
    assert a.tolist() == [0.0, 2.0, 4.0, 6.0, 8.0]


def test_a_borrowed_view_keeps_shape_and_strides():
    a = np.arange(12.0).reshape(3, 4)[:, ::2]
    total, rows, stride = _row_of(a, 1)
    assert (total, rows, stride) == (4.0 + 6.0, 3, a.strides[0])


def test_keep_alive_emits_no_code_that_changes_the_result():
    assert _local_sum(1000) == pytest.approx(999 * 1000 / 2)


def test_borrowed_takes_arrays_only():
    @njit
    def bad(x):
        return borrowed(x)

    with pytest.raises(TypingError):
        bad(1.0)
