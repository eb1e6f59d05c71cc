"""Flow controllers of the valve: the protocol they share, and what commissioning gives them.

The paper (Section 4) sets the flow from two pressure meters and the fitted Cv curve
(:class:`~valvelib.controllers.sensorless.SensorlessFlowController`); a loop on a flow
meter is the baseline a plant would otherwise install. Both are :class:`FlowController`
subclasses, and the flow-loop engine (:mod:`valvelib.sim.flow`) is compiled for each
controller class with :func:`valvelib.core.kernels.specialise`: a new flow controller is
one new class, run by the engine with no edit to it.

The protocol
------------
A :class:`FlowController` declares its parameter record ``PARAMETERS`` and memory record
``MEMORY`` (:class:`~valvelib.core.blocks.Block`; the memory holds the fields of
:data:`FLOW_COMMON_MEMORY`), the instruments it reads (:attr:`FlowController.instruments`,
names of :data:`READINGS`), the names of its fault flags (:attr:`FlowController.flag_names`,
bit k of the memory's ``flags`` word is flag k) and one numba kernel, a module-level
``@njit`` function assigned as the static method ``update``::

    theta_ref = update(q_ref, r, p, m, tab)

with the flow set point ``q_ref`` [m³/s], ``r`` one :data:`READINGS` record (the
readings of this sample), ``p = controller.params()``, the memory
``m = controller.initial_memory(theta0)`` (updated in place) and ``tab`` the kernel table
of the controller's fitted characteristic (:func:`valvelib.models.cv.cv_table` of
``controller.cv_model``); it returns the disk-angle reference [rad], finite.

**Instruments.** The engine hands every controller the same record: ``p1`` and ``p2``
(the two pressure meters [Pa, gauge]), ``theta`` (the encoder's last valid angle [rad])
and ``q_meter`` (the installed flow meter's latest reading [m³/s]). Each field the
controller did not declare in ``instruments`` is NaN (:func:`mask_readings`), so a
controller that does not declare the flow meter cannot see it, whatever the meter reads:
the sensorless controller declares ``("p1", "p2", "theta")``.

Besides the kernel, a flow controller has the attributes the engine reads: ``cv_model``
(the fitted characteristic), ``dp_zero`` [Pa] and ``specific_gravity`` [-] (the loop's
Eq. 4 prediction, logged beside the loop for verification), ``sample_time`` [s] (a whole
multiple of the position loop's period), and the methods :meth:`FlowController.params`,
:meth:`~FlowController.initial_memory`, :meth:`~FlowController.opening_estimate` (the first
opening of a run), :meth:`~FlowController.signals` (memory fields recorded as signals) and
:meth:`~FlowController.as_dict`. :func:`check_flow_controller` says what a class lacks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numba import njit

from ..core.blocks import Block, fields
from ..core.conformance import hashable_by_value, kernel_problem, raise_problems, record_problem
from ..core.validate import check_in_range
from ..models.cv import as_characteristic, cv_table, eq4_flow

__all__ = [
    "FlowController",
    "check_flow_controller",
    "READINGS",
    "INSTRUMENTS",
    "FLOW_COMMON_MEMORY",
    "mask_readings",
    "readings_mask",
    "decode_flags",
    "Commissioning",
    "characteristic_table",
]

#: The readings the flow-loop engine hands a flow controller each sample (one record);
#: an instrument the controller did not declare reads NaN.
READINGS = Block("flow-controller readings", fields("""
    p1       Pa    upstream pressure meter (gauge)
    p2       Pa    downstream pressure meter (gauge)
    theta    rad   disk angle, the encoder's last valid reading
    q_meter  m³/s  the installed flow meter's latest reading
"""))
#: Names of the instruments a flow controller may declare.
INSTRUMENTS = READINGS.names

#: Memory fields every flow controller keeps: the bit word of its flags this sample
#: (bit k is ``flag_names[k]``; the engine ORs it into its log).
FLOW_COMMON_MEMORY = fields("""
    flags  1  bit word of the controller's flag_names, this sample
""")


def readings_mask(instruments) -> np.ndarray:
    """A :data:`READINGS` record with 1.0 for each declared instrument, 0.0 for the rest.

    Raises
    ------
    ValueError
        An instrument that is not one of :data:`INSTRUMENTS`.
    """
    names = tuple(instruments)
    unknown = [n for n in names if n not in INSTRUMENTS]
    if unknown:
        raise ValueError(f"instruments must be names of {', '.join(INSTRUMENTS)} "
                         f"(got {', '.join(map(repr, unknown))})")
    return READINGS.pack(**{n: 1.0 if n in names else 0.0 for n in INSTRUMENTS})


@njit(cache=True, inline="always")
def mask_readings(r, use, p1, p2, theta, q_meter):
    """Write this sample's readings into the record ``r``, NaN for every instrument
    ``use`` (a :func:`readings_mask` record) does not declare."""
    q = r[0]
    u = use[0]
    q.p1 = p1 if u.p1 > 0.0 else math.nan
    q.p2 = p2 if u.p2 > 0.0 else math.nan
    q.theta = theta if u.theta > 0.0 else math.nan
    q.q_meter = q_meter if u.q_meter > 0.0 else math.nan


def decode_flags(bits, names) -> dict:
    """Split flag words (int or int array) into ``{name: bool array}``, bit k being
    ``names[k]``."""
    words = np.asarray(bits).astype(np.int64)
    return {name: (words & (1 << k)) != 0 for k, name in enumerate(names)}


@lru_cache(maxsize=32)
def _table_cached(characteristic):
    tab = cv_table(characteristic)
    tab.flags.writeable = False
    return tab


def characteristic_table(characteristic) -> np.ndarray:
    """The kernel table of a characteristic (:func:`valvelib.models.cv.cv_table`), cached
    for characteristics that are hashable by value."""
    try:
        return _table_cached(characteristic)
    except TypeError:  # an unhashable characteristic: tabulate every time
        return cv_table(characteristic)


class FlowController:
    """Base class of the flow controllers the flow-loop engine runs (module docstring).

    Subclasses define ``PARAMETERS``, ``MEMORY`` (including :data:`FLOW_COMMON_MEMORY`),
    the kernel ``update``, :attr:`instruments`, :attr:`flag_names`, :meth:`params` and
    :meth:`initial_memory`, and carry ``cv_model``, ``dp_zero``, ``specific_gravity`` and
    ``sample_time``. Like every model the engines cache, a controller must be hashable by
    value (a frozen dataclass is). The engines pass their kernels borrowed array views
    (:mod:`valvelib.core.borrow`): a kernel computes on its array arguments and never
    returns nor stores them.
    """

    PARAMETERS = None
    MEMORY = None
    update = None
    #: Instruments the controller reads (names of :data:`INSTRUMENTS`); the others read NaN.
    instruments: tuple = ()
    #: Names of the fault flags, bit k of the memory's ``flags`` word being name k.
    flag_names: tuple = ()

    @property
    def name(self) -> str:
        """Short label for tables and legends."""
        return type(self).__name__

    def params(self) -> np.ndarray:  # pragma: no cover - abstract
        """The kernel's parameter record (one ``PARAMETERS`` record) [SI]."""
        raise NotImplementedError

    def initial_memory(self, theta0: float = 0.0) -> np.ndarray:  # pragma: no cover
        """Fresh memory record for a run starting with the disk at ``theta0`` [rad]."""
        raise NotImplementedError

    def cv_table(self) -> np.ndarray:
        """The kernel table of :attr:`cv_model` (the kernel's ``tab``)."""
        return characteristic_table(as_characteristic(self.cv_model, "cv_model"))

    def opening_estimate(self, setpoint: float) -> float:
        """The opening [%] this controller expects to pass ``setpoint`` [m³/s]: where a
        run starts. Default: fully open (100 %)."""
        return 100.0

    def signals(self) -> dict:
        """Memory fields recorded as signals of a run: ``{field: (path, unit, label)}``."""
        return {}

    def readings_mask(self) -> np.ndarray:
        """The :data:`READINGS` mask of :attr:`instruments` (:func:`readings_mask`)."""
        return readings_mask(self.instruments)

    def as_dict(self) -> dict:  # pragma: no cover - abstract
        """JSON-able parameters [SI], with ``"controller"`` naming it."""
        raise NotImplementedError

    def flags(self, memory) -> list[str]:
        """Names of the flags raised in the last update of ``memory``."""
        word = int(memory[0]["flags"])
        return [n for k, n in enumerate(self.flag_names) if word & (1 << k)]


def _engine_problems(obj) -> list:
    """What the flow-loop engine needs of a flow controller and ``obj`` lacks."""
    if not isinstance(obj, FlowController):
        return ["it is not a valvelib.controllers.flow.FlowController subclass"]
    cls = type(obj)
    out = [kernel_problem(cls, "update")]
    for name in ("PARAMETERS", "MEMORY"):
        if not isinstance(getattr(cls, name, None), Block):
            out.append(f"{name} must be a valvelib.core.blocks.Block")
    if isinstance(cls.MEMORY, Block) and "flags" not in cls.MEMORY:
        out.append("MEMORY lacks the common field flags (include "
                   "valvelib.controllers.flow.FLOW_COMMON_MEMORY)")
    bad = [n for n in tuple(obj.instruments) if n not in INSTRUMENTS]
    if bad:
        out.append(f"instruments {bad} are not among {', '.join(INSTRUMENTS)}")
    names = tuple(obj.flag_names)
    if not all(isinstance(n, str) for n in names) or len(set(names)) != len(names):
        out.append("flag_names must be distinct strings")
    if len(names) > 52:
        out.append("flag_names must hold at most 52 names (bits of a float64 flag word)")
    for attr in ("cv_model", "dp_zero", "specific_gravity", "sample_time"):
        if not hasattr(obj, attr):
            out.append(f"it has no {attr} attribute")
    if hasattr(obj, "cv_model"):
        try:
            as_characteristic(obj.cv_model, "cv_model")
        except TypeError as exc:
            out.append(str(exc))
    return [p for p in out if p]


def check_flow_controller(obj, *, full: bool = True):
    """Check that ``obj`` is a flow controller the engine can run; return it.

    Checks the class (a :class:`FlowController` with a numba ``update`` kernel,
    ``PARAMETERS`` and ``MEMORY`` blocks with :data:`FLOW_COMMON_MEMORY`, known
    ``instruments``, distinct ``flag_names``), its attributes (``cv_model``, ``dp_zero``,
    ``specific_gravity``, ``sample_time``), that :meth:`~FlowController.params` and
    :meth:`~FlowController.initial_memory` give one record of their blocks, and that it is
    hashable by value.

    Parameters
    ----------
    obj : FlowController
        The controller.
    full : bool
        Also call ``params()`` and ``initial_memory()`` and test the hash by value (what an
        author checks); False checks only what the engine reads (its own check).

    Raises
    ------
    valvelib.core.conformance.ConformanceError
        A ``TypeError`` whose message lists all that the controller lacks.

    Examples
    --------
    >>> from valvelib.controllers.sensorless import SensorlessFlowController
    >>> from valvelib.models.logistic import PAPER_CV
    >>> check_flow_controller(SensorlessFlowController(PAPER_CV)).instruments
    ('p1', 'p2', 'theta')
    >>> check_flow_controller(object())  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    valvelib.core.conformance.ConformanceError: object is not a valid flow controller: ...
    """
    problems = _engine_problems(obj)
    if full and not problems:
        cls = type(obj)
        problems.append(record_problem("params()", obj.params, cls.PARAMETERS))
        problems.append(record_problem("initial_memory(0.0)", lambda: obj.initial_memory(0.0),
                                       cls.MEMORY))
        problems.append(hashable_by_value(obj))
    raise_problems("flow controller", obj, problems)
    return obj


# --------------------------------------------------------------------------- commissioning
@dataclass(frozen=True)
class Commissioning:
    """What commissioning the loop with its pressure meters gives a flow controller.

    Parameters
    ----------
    dp_zero : float
        Differential zero: p1 − p2 read at zero flow (pump stopped) [Pa].
    p_back : float
        Downstream pressure at zero flow, from the regression p2 = p_back + k_down·Q̂² [Pa].
    k_down : float
        Downstream system coefficient of that regression [Pa/(m³/s)²].
    p_head : float
        Upstream pressure extrapolated to zero flow, from p1 = p_head − k_up·Q̂² [Pa].
    k_up : float
        Upstream system coefficient (pump curve and upstream losses) [Pa/(m³/s)²].
    q_min : float
        Smallest Q̂ of the survey [m³/s] (0: unknown): below it the system curves are
        extrapolated.
    """

    dp_zero: float
    p_back: float
    k_down: float
    p_head: float = 0.0
    k_up: float = 0.0
    q_min: float = 0.0

    @property
    def system_slope(self) -> float:
        """B = k_up + k_down: the loop's available Δp falls as Δp_sys(Q) = A − B·Q² [Pa/(m³/s)²]."""
        return self.k_up + self.k_down

    @property
    def head(self) -> float:
        """A = p_head − p_back, the Δp available at zero flow [Pa]."""
        return self.p_head - self.p_back

    @classmethod
    def from_survey(cls, survey, openings, cv_model, specific_gravity) -> "Commissioning":
        """The system curves from a survey's readings, the MEASURED disk openings and the
        FITTED characteristic (no flow meter, no truth).

        1. Pump stopped: p1 − p2 of the two meters is the differential zero (as the Cv
           bench does, IEC 60534-2-3).
        2. At each surveyed position: Q̂ from Eq. 4 with the fitted ``cv_model`` at the
           encoder's opening; the least-squares lines p2 = p_back + k_down·Q̂² and
           p1 = p_head − k_up·Q̂² are the downstream and upstream system curves, identified
           from the smallest surveyed Q̂ (``q_min``) up.

        Parameters
        ----------
        survey : Survey
            The meters' readings (:meth:`valvelib.rigs.pipe_loop.PipeLoop.survey`).
        openings : array_like
            Openings the encoder read at each surveyed position [%].
        cv_model : CvCharacteristic
            The fitted characteristic [US Cv].
        specific_gravity : float
            G of the water [-].
        """
        x = np.atleast_1d(check_in_range(openings, "openings", 0.0, 100.0, "%")).astype(float)
        p1 = np.asarray(survey.p1, dtype=float)
        p2 = np.asarray(survey.p2, dtype=float)
        if not (x.shape == p1.shape == p2.shape) or x.size < 2:
            raise ValueError("openings must give one opening per surveyed point (at least 2)")
        model = as_characteristic(cv_model, "cv_model")
        dp_zero = float(survey.static_p1 - survey.static_p2)
        dp = np.maximum(p1 - p2 - dp_zero, 0.0)
        q_hat = np.array([eq4_flow(float(model.cv(xi)), float(d), float(specific_gravity))
                          for xi, d in zip(x, dp, strict=True)])
        a = np.vstack([np.ones(x.size), q_hat**2]).T
        (p_back, k_down), *_ = np.linalg.lstsq(a, p2, rcond=None)
        (p_head, minus_k_up), *_ = np.linalg.lstsq(a, p1, rcond=None)
        return cls(dp_zero=dp_zero, p_back=float(p_back), k_down=float(k_down),
                   p_head=float(p_head), k_up=float(-minus_k_up), q_min=float(q_hat.min()))
