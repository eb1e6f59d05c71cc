"""The C heap kept for runs that allocate their logs one after another."""

import ctypes
import sys

import pytest

from valvelib.core import memory


def test_glibc_accepts_the_padding_once_per_process(monkeypatch):
    monkeypatch.setattr(memory, "_STATE", [])
    first = memory.retain_freed_heap()
    glibc = sys.platform.startswith("linux") and hasattr(ctypes.CDLL(None),
                                                         "gnu_get_libc_version")
    assert first is glibc
    monkeypatch.setattr(memory, "_set_top_pad", lambda nbytes: pytest.fail("asked twice"))
    assert memory.retain_freed_heap() is first


@pytest.mark.parametrize("nbytes", [-1, 2**31])
def test_a_padding_out_of_range_changes_nothing(nbytes):
    assert memory._set_top_pad(nbytes) is False


def test_a_position_run_keeps_the_freed_heap(monkeypatch):
    import valvelib as vl

    monkeypatch.setattr(memory, "_STATE", [])
    vl.simulate(vl.ValveActuator(), vl.SlidingModeController(model=vl.commissioned_actuator()),
                0.3, 0.01)
    assert memory._STATE != []


def test_keep_heap_0_leaves_the_c_library_alone(monkeypatch):
    monkeypatch.setenv("VALVELIB_KEEP_HEAP", "0")
    assert memory._set_top_pad(memory.TOP_PAD_BYTES) is False
