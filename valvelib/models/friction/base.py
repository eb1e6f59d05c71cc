"""The friction-model protocol the actuator, the engines, the rigs and the controllers use.

A friction model is a :class:`FrictionModel` subclass (see its docstring for the three
kernels and the Python methods); :func:`check_friction_model` tells an author what their
class lacks.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ...core.conformance import hashable_by_value, kernel_problem, raise_problems

__all__ = ["FrictionModel", "BristleTerms", "LUGRE_FIELDS", "check_friction_model"]


#: The six parameters of Eqs. 5-7, in their order everywhere (records, tuples, tables).
LUGRE_FIELDS = ("sigma0", "sigma1", "sigma2", "fc", "fs", "vs")

#: The parameters of the LuGre bristle model (Eqs. 5-7) an observer of a friction runs:
#: what a model-based compensation needs (:meth:`FrictionModel.observer_terms`): σ0
#: [N·m/rad], σ1 and σ2 [N·m·s/rad], Fc and Fs [N·m], vs [rad/s], all > 0, Fs >= Fc.
BristleTerms = NamedTuple("BristleTerms", [(name, float) for name in LUGRE_FIELDS])


class FrictionModel:
    """Friction torque of the valve shaft: the base class of the models the engines run.

    A model has a state vector (``state_names``, e.g. LuGre's bristle deflection ``z``),
    a parameter record (:meth:`params`, a :class:`~valvelib.core.blocks.Block` record) and
    three numba kernels, module-level ``@njit`` functions assigned as static methods, which
    the actuator's engine calls through :func:`valvelib.core.kernels.specialise`:

    ``advance(s, p, theta, omega, dp, h, inv_h) -> f``
        Advance the state ``s`` IN PLACE over a step ``h`` [s] (``inv_h`` = 1/h) with the
        velocity ``omega`` [rad/s] held, at disk angle ``theta`` [rad] and pressure drop
        ``dp`` [Pa] (the water's load on the bearings); return the step's mean friction
        torque WITHOUT its viscous part [N·m]. Must be stable for any h the engines use.
    ``viscous(p) -> c``
        The friction's part linear in velocity, c·ω [N·m·s/rad]; the engines treat it
        implicitly (trapezoidal), so stiff viscous friction stays stable.
    ``rates(s, p, theta, omega, dp, ds) -> F``
        Continuous time (python-control, Radau references): write ds/dt into ``ds`` and
        return the friction torque F [N·m], viscous part included.

    The engines pass their kernels borrowed array views (:mod:`valvelib.core.borrow`):
    a kernel computes on its array arguments and never returns nor stores them.

    The friction opposes motion: it enters J·ω̇ = τ − F. Python methods give what linear
    analysis, tuning and the rigs need: :meth:`breakaway_torque`, :meth:`steady_state_force`
    (the Stribeck curve), :meth:`rest_state`, :meth:`sliding_state` and
    :meth:`velocity_admittance` (the small-signal δF/δω). ``theta`` and ``dp`` default to
    None and 0: a model that depends on them uses a documented default angle.

    A model that a position controller may compensate offers the terms of the bristle
    observer (:meth:`observer_terms`, the LuGre parameters of Eqs. 5-7 that best describe
    it); the sliding-mode controller's compensation needs nothing else of it.

    Models must be **hashable by value** (two models with the same parameters equal and
    hash alike; a frozen dataclass is): the engines compile and cache the plant per model
    with ``functools.lru_cache``. :func:`check_friction_model` tells an author what a class
    lacks.

    Examples
    --------
    >>> from valvelib.models.friction import DN100_LUGRE
    >>> DN100_LUGRE.state_names, DN100_LUGRE.n_states
    (('z',), 1)
    >>> DN100_LUGRE.breakaway_torque()
    42.0
    """

    #: Names of the state variables, in the order of the state vector.
    state_names: tuple = ()
    #: Their units.
    state_units: tuple = ()
    #: Parameters that a robustness study may vary (names of :meth:`perturbed` keywords).
    uncertain: tuple = ()
    advance = None
    viscous = None
    rates = None

    @property
    def n_states(self) -> int:
        """Length of the state vector."""
        return len(self.state_names)

    def params(self) -> np.ndarray:  # pragma: no cover - abstract
        """The kernels' parameter record (one-record structured array) [SI]."""
        raise NotImplementedError

    def initial_state(self) -> np.ndarray:
        """State at rest with no load, float64[n_states] (zeros)."""
        return np.zeros(self.n_states)

    def breakaway_torque(self, theta=None, dp=0.0) -> float:  # pragma: no cover
        """Torque that starts sliding from rest [N·m] (the Stribeck curve at v → 0⁺)."""
        raise NotImplementedError

    def steady_state_force(self, v, theta=None, dp=0.0):  # pragma: no cover
        """Friction in steady sliding at velocity ``v`` [rad/s] (the Stribeck curve) [N·m]."""
        raise NotImplementedError

    def rest_state(self, torque, theta=None, dp=0.0) -> np.ndarray:  # pragma: no cover
        """State in which the friction at rest carries ``torque`` [N·m]."""
        raise NotImplementedError

    def sliding_state(self, v, theta=None, dp=0.0) -> np.ndarray:  # pragma: no cover
        """State of steady sliding at velocity ``v`` ≠ 0 [rad/s]."""
        raise NotImplementedError

    def velocity_admittance(self, v0=0.0, theta=None, dp=0.0):  # pragma: no cover
        """Small-signal δF/δω(s) about rest (``v0 = 0``) or steady sliding at ``v0``.

        Returns
        -------
        control.TransferFunction
            [N·m·s/rad]: the friction's linear response to a velocity perturbation.
        """
        raise NotImplementedError

    def perturbed(self, **factors) -> "FrictionModel":  # pragma: no cover
        """A copy with each named parameter of :attr:`uncertain` multiplied by its factor."""
        raise NotImplementedError

    def observer_terms(self) -> BristleTerms | None:
        """The LuGre parameters (Eqs. 5-7) of the bristle observer that compensates this
        friction (:class:`BristleTerms`), or None if the model offers none (then a
        controller cannot compensate it: the plain SMC or a PID still runs on it)."""
        return None

    def force(self, v, state, theta=0.0, dp=0.0) -> float:
        """Friction torque [N·m] at velocity ``v`` [rad/s] and ``state`` (the rates kernel)."""
        s = np.ascontiguousarray(state, dtype=np.float64).reshape(self.n_states)
        ds = np.empty(self.n_states)
        return float(type(self).rates(s, self.params(), float(theta), float(v), float(dp), ds))

    def as_dict(self) -> dict:  # pragma: no cover - abstract
        """JSON-able parameters, with ``"model"`` naming the class."""
        raise NotImplementedError


def check_friction_model(obj):
    """Check that ``obj`` is a friction model the engines, rigs and controllers can use;
    return it.

    Checks the three kernels (numba ``advance``, ``viscous``, ``rates``), the state
    (``state_names`` and ``state_units`` of one length, :meth:`~FrictionModel.initial_state`
    of that length), the parameter record (:meth:`~FrictionModel.params`, one structured
    record), the Python methods (a finite break-away torque > 0, a finite Stribeck curve, a
    rest state), :meth:`~FrictionModel.perturbed` for every name of ``uncertain`` (unit
    factors give an equal model), the observer terms if offered, the rates kernel on a
    sample state, and that the model is hashable by value.

    Raises
    ------
    valvelib.core.conformance.ConformanceError
        (a ``TypeError``) naming everything the model lacks, in one message.

    Examples
    --------
    >>> from valvelib.models.friction import DN100_LUGRE
    >>> check_friction_model(DN100_LUGRE).observer_terms().fs
    42.0
    """
    if not isinstance(obj, FrictionModel):
        raise_problems("friction model", obj,
                       ["it is not a valvelib.models.friction.FrictionModel subclass"])
    cls = type(obj)
    out = [kernel_problem(cls, k) for k in ("advance", "viscous", "rates")]
    names, units = tuple(cls.state_names), tuple(cls.state_units)
    if not names or len(names) != len(units):
        out.append("state_names and state_units must name every state, one unit each")

    def attempt(what, call, test=None, why=""):
        try:
            value = call()
        except NotImplementedError:
            out.append(f"it does not implement {what}")
            return None
        except Exception as exc:  # noqa: BLE001 - reported to the author
            out.append(f"{what} raises {type(exc).__name__}: {exc}")
            return None
        if test is not None and not test(value):
            out.append(f"{what} {why}")
        return value

    p = attempt("params()", obj.params,
                lambda r: isinstance(r, np.ndarray) and r.shape == (1,) and r.dtype.names,
                "must return one structured record (a valvelib.core.blocks.Block's pack())")
    s0 = attempt("initial_state()", obj.initial_state,
                 lambda x: np.shape(x) == (len(names),), f"must have {len(names)} entries")
    attempt("breakaway_torque()", obj.breakaway_torque,
            lambda f: math.isfinite(float(f)) and float(f) > 0, "must be finite and > 0 [N·m]")
    attempt("steady_state_force(0.1)", lambda: obj.steady_state_force(0.1),
            lambda f: math.isfinite(float(f)), "must be finite [N·m]")
    attempt("rest_state(0.0)", lambda: obj.rest_state(0.0),
            lambda x: np.shape(x) == (len(names),), f"must have {len(names)} entries")
    if cls.uncertain:
        attempt("perturbed(<each of uncertain> = 1.0)",
                lambda: obj.perturbed(**dict.fromkeys(cls.uncertain, 1.0)),
                lambda m: m == obj, "must give a model equal to the original")
    terms = attempt("observer_terms()", obj.observer_terms,
                    lambda t: t is None or (isinstance(t, BristleTerms)
                                            and all(math.isfinite(v) and v > 0 for v in t)
                                            and t.fs >= t.fc),
                    "must be None or BristleTerms, all > 0, fs >= fc")
    del terms
    if p is not None and s0 is not None and not any(out):
        attempt("the rates kernel", lambda: cls.rates(
            np.ascontiguousarray(s0, dtype=np.float64), p, 0.5, 0.01, 0.0,
            np.empty(len(names))), lambda f: math.isfinite(float(f)),
            "must return a finite torque [N·m]")
    out.append(hashable_by_value(obj))
    raise_problems("friction model", obj, out)
    return obj
