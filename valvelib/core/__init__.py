"""Foundations every layer uses: results, declared-once kernel records, compiled kernels.

* :mod:`~valvelib.core.results`: :class:`RunResult`, the shape of every simulation result;
* :mod:`~valvelib.core.blocks`: :class:`Block`, the named layouts of kernel records;
* :mod:`~valvelib.core.kernels`: the numba cache keyed by the source, and the
  specialisation of kernel templates for pluggable models and controllers;
* :mod:`~valvelib.core.borrow`: array views without reference counts for the engines' loops;
* :mod:`~valvelib.core.memory`: the C heap kept for runs that allocate their logs in turn;
* :mod:`~valvelib.core.plotting`: how results find their figure functions by name;
* :mod:`~valvelib.core.tables`: cubic Hermite tables (a characteristic, C_t) for kernels;
* :mod:`~valvelib.core.validate`: argument checks whose errors name the argument.
"""

import lazy_loader as _lazy

__getattr__, __dir__, __all__ = _lazy.attach(
    __name__,
    submodules=["blocks", "borrow", "kernels", "memory", "plotting", "results", "tables",
                "validate"],
)
