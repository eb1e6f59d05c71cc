"""The C heap kept for runs that allocate their logs one after another.

Every run of an engine allocates its logs (a 10 s position run about 2 MB) and frees them
with its result. glibc returns freed memory at the top of its heap to the kernel as soon as
it exceeds the trim threshold, so the next run faults the same amount in again, page by
page; on a virtual machine that costs about as much as the run itself (a 10 s position
run: 1.3 ms of page faults beside 1.1 ms of simulation on the benchmark machine).
:func:`retain_freed_heap` asks glibc to keep a padding at the top of its heap
(``mallopt(M_TOP_PAD)``), which the engines call before their first run: the process then
keeps up to that much freed memory for the next run instead of returning it. glibc then
stops adapting its mmap threshold (it stays where the process's allocations had moved it).
The setting is the whole process's; ``VALVELIB_KEEP_HEAP=0`` in the environment leaves the
C library as it is.
"""

from __future__ import annotations

import ctypes
import os
import sys
import threading

__all__ = ["TOP_PAD_BYTES", "retain_freed_heap"]

#: Freed heap glibc keeps at the top of its heap for the next run [bytes] (8 MiB: the logs
#: of several runs of 10 s).
TOP_PAD_BYTES = 8 << 20
_M_TOP_PAD = -2  # glibc's malloc.h
_STATE: list[bool] = []
_LOCK = threading.Lock()


def retain_freed_heap(nbytes: int = TOP_PAD_BYTES) -> bool:
    """Ask the C library to keep ``nbytes`` of freed heap for the next allocation.

    Once per process (later calls return the first answer). Linux with glibc only
    (``mallopt(M_TOP_PAD, nbytes)``); elsewhere, or with ``VALVELIB_KEEP_HEAP=0``, nothing
    is changed.

    Parameters
    ----------
    nbytes : int
        Padding kept at the top of the heap, in [0, 2**31) [bytes] (outside it nothing is
        changed).

    Returns
    -------
    bool
        True if the C library accepted the setting.
    """
    if _STATE:
        return _STATE[0]
    with _LOCK:
        if not _STATE:
            _STATE.append(_set_top_pad(int(nbytes)))
    return _STATE[0]


def _set_top_pad(nbytes: int) -> bool:
    if os.environ.get("VALVELIB_KEEP_HEAP", "1") == "0":
        return False
    if not sys.platform.startswith("linux") or not 0 <= nbytes < 2**31:
        return False
    try:
        libc = ctypes.CDLL(None)
        if not hasattr(libc, "gnu_get_libc_version"):
            return False  # not glibc (musl's mallopt does nothing)
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
    mallopt.restype = ctypes.c_int
    return bool(mallopt(_M_TOP_PAD, nbytes))
