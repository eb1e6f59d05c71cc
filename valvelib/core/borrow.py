"""Borrowed array views for the engines' inner loops (no reference counting).

numba counts the references to every array it binds to a variable: an atomic increment
and decrement of the array's meminfo each time a loop body slices the state, unpacks the
plant tuple or inlines a kernel that takes an array. In the engines' loops these atomics
cost more than the arithmetic (on the position loop, 70 % of its time before they were
removed). :func:`borrowed` returns a view of an array without a meminfo, which numba's
reference counting skips; an engine makes borrowed views of its arrays once, before its
loop, and computes on them only.

A borrowed view must not outlive the memory it views, so it is never returned nor
stored. An engine's arguments outlive it (its caller holds them); an array the engine
allocates itself must be passed to :func:`keep_alive` after the loop, else numba may free
it after its last use, the ``borrowed`` call.
"""

from __future__ import annotations

from numba.core import cgutils, types
from numba.extending import intrinsic

__all__ = ["borrowed", "keep_alive"]


@intrinsic
def borrowed(typingctx, arr):
    """View of the array ``arr`` without its meminfo (numba skips its reference counts).

    Parameters
    ----------
    arr : numpy.ndarray
        Any numba array (inside a kernel) [unit of its elements].

    Returns
    -------
    numpy.ndarray
        The same memory, shape, strides and type, with no owner: valid while ``arr``'s
        memory lives; never returned nor stored.
    """
    if not isinstance(arr, types.Array):
        return None

    def codegen(context, builder, sig, args):
        src = context.make_array(arr)(context, builder, value=args[0])
        dst = context.make_array(arr)(context, builder)
        for name in ("nitems", "itemsize", "data", "shape", "strides"):
            setattr(dst, name, getattr(src, name))
        dst.meminfo = cgutils.get_null_value(src.meminfo.type)
        dst.parent = cgutils.get_null_value(src.parent.type)
        return dst._getvalue()

    return arr(arr), codegen


@intrinsic
def keep_alive(typingctx, arr):
    """A use of ``arr`` that emits no code: its memory is kept at least until here.

    Parameters
    ----------
    arr : numpy.ndarray
        An array the kernel allocated and borrowed views of which it used before this call.
    """
    if not isinstance(arr, types.Array):
        return None

    def codegen(context, builder, sig, args):
        return context.get_dummy_value()

    return types.none(arr), codegen
