"""Named scenarios: the paper's verification runs, the fault cases and the position-control runs.

``SCENARIOS`` maps a name to a :class:`FlowScenario` or a :class:`PositionScenario` (a one-line
description, a default duration and what it runs; :func:`register_scenario` adds one);
:func:`run_scenario` runs one and returns its :class:`~valvelib.core.results.RunResult`. The
command line (``valvelib simulate NAME``), the notebooks and the Monte Carlo study
(:func:`prepare_scenario_run`) use the same registry.

Every run of seed ``s`` on a plant (:class:`~valvelib.rigs.plant.Plant`, default
``Plant()``: the paper's virtual DN100 valve) is the commissioned chain of
:mod:`valvelib.sim.commissioning`, models built only from measurements: the plant
commissioned with seed ``s`` (its Cv bench → the Cv model, its torque rig → LuGre, its
drive test → J, B and the drive lag), the position controller the design rules give that
commissioned model (:meth:`~valvelib.sim.commissioning.ValveCommissioning.position_controller`),
the plant's installed actuator with its TRUE friction (``plant.installed_actuator()``) and
its pipe loop (``plant.pipe_loop()``) the truth the run simulates.

Flow scenarios run the sensorless flow loop (:func:`valvelib.sim.flow.simulate_flow`) on the
plant's pipe loop (:class:`valvelib.rigs.pipe_loop.PipeLoop`), commissioned by
:func:`valvelib.sim.commissioning.setup_flow_loop` (survey with the position loop); with
``controller="metered"`` the same scenario runs the metered baseline instead, a PI on the
magnetic flow meter installed in the loop
(:func:`~valvelib.models.instruments.magnetic_flow_meter`), tuned by SIMC on a bump test
(:func:`valvelib.sim.metered.setup_metered_loop`), in the same engine. The flow
controller uses the Cv model the bench's data gave (the improved test by default: the
model chosen by cross-validation, with its per-opening uncertainty; ``cv_model=`` names
another candidate, e.g. ``"logistic"`` for Eq. 2 on the same points; ``cv_test="paper"``
for the paper's 10 % steps and Eq. 2), never the rig's true curve. Set points are given
in % of the loop's range: the flow with the valve fully open at rated pump speed
(≈ 0.025 m³/s for the default loop).

Position scenarios run the disk-angle loop alone (:func:`valvelib.sim.position.simulate`) with
the SMC + LuGre compensation, the SMC without compensation and the PID baseline.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from ..controllers.pid import PIDController
from ..controllers.references import (
    RampReference,
    Reference,
    SineReference,
    StepReference,
    StepThenSineReference,
)
from ..controllers.sensorless import SensorlessFlowController
from ..core.validate import check_in_range, check_int_at_least, check_positive
from ..models.fitted_cv import FittedCv
from ..models.instruments import magnetic_flow_meter
from ..models.travel import angle_of_opening
from .commissioning import (
    CHOSEN,
    CV_TESTS,
    as_plant,
    commission_valve,
    default_position_controller,
    setup_flow_loop,
)
from .faults import MeterFault
from .flow import prepare_flow_run
from .flow import simulate_flow as _simulate_flow
from .metered import setup_metered_loop
from .position import simulate

__all__ = ["FlowScenario", "PositionScenario", "SCENARIOS", "POSITION_CONTROLLERS",
           "FLOW_CONTROLLERS", "register_scenario", "run_scenario", "fitted_cv",
           "prepare_scenario_run", "flow_scenario_names", "scenario_names", "staircase"]


#: Position controllers a :class:`PositionScenario` names, as factories of the nominal
#: (commissioned) model they are built for: the SMC with LuGre compensation the design
#: rules give that model (:func:`~valvelib.sim.commissioning.default_position_controller`),
#: the same SMC without the compensation, and the PID baselines.
POSITION_CONTROLLERS = {
    "smc_lugre": lambda model: default_position_controller(model),
    "smc": lambda model: dataclasses.replace(default_position_controller(model),
                                             friction_compensation=False),
    "pid": lambda model: PIDController(model=model),
    "pid_soft": lambda model: PIDController(model=model, kp=60.0, ki=300.0, kd=1.0),
}

_CONTROLLER_LABELS = {"smc_lugre": "SMC + LuGre compensation", "smc": "SMC without compensation",
                      "pid": "PID with anti-windup", "pid_soft": "soft positioner PID (3 Hz)"}


@dataclass(frozen=True)
class FlowScenario:
    """A named run of the sensorless flow loop.

    Parameters
    ----------
    name : str
        Registry key.
    description : str
        One line for ``valvelib scenarios``.
    duration : float
        Default simulated time [s].
    setpoint : tuple
        (times [s], set points [% of the loop's range]) piecewise linear (repeat a time
        for a step).
    speed : tuple or float
        Relative pump speed, constant or (times [s], speeds [-]).
    supply : tuple or float
        Change of the supply pressure at the pump suction, constant or (times [s],
        pressures [Pa]), 0 at t = 0 (:func:`~valvelib.sim.flow.simulate_flow`).
    faults : tuple of MeterFault
        Injected instrument faults.
    rig : dict
        :class:`PipeLoop` parameters that differ from the default loop.
    expected_flags : tuple of str
        Flags the scenario exists to raise in the sensorless loop (checked by the tests).
    metered_flags : tuple of str
        Flags it raises in the metered loop (``controller="metered"``).
    initial_opening : float, optional
        Opening the valve is left at when the controller takes over [%], within
        [0, 100]; the loop starts in its steady state there (default: the
        controller's own estimate for the first set point, so the run starts settled).
    """

    name: str
    description: str
    duration: float
    setpoint: tuple = ((0.0,), (50.0,))
    speed: object = 1.0
    faults: tuple = ()
    rig: dict = field(default_factory=dict)
    expected_flags: tuple = ()
    initial_opening: float | None = None
    metered_flags: tuple = ()
    supply: object = 0.0

    kind = "flow"

    def __post_init__(self):
        if self.initial_opening is not None:
            check_in_range(self.initial_opening, "initial_opening", 0.0, 100.0, "%")

    @property
    def theta0(self):
        """Initial disk angle [rad] (None: the controller's estimate)."""
        return None if self.initial_opening is None else \
            float(angle_of_opening(float(self.initial_opening)))

    def flags_for(self, controller: str = "sensorless") -> tuple:
        """The flags the scenario exists to raise with ``controller`` (:data:`FLOW_CONTROLLERS`)."""
        return self.metered_flags if _controller(controller) == "metered" \
            else self.expected_flags

    def run(self, duration=None, seed: int = 0, cv_test: str = "improved", kappa=None,
            plant=None, cv_model: str = CHOSEN, controller: str = "sensorless"):
        """Run it; returns its :class:`~valvelib.sim.flow.FlowResult` (see :func:`run_scenario`)."""
        seed = check_int_at_least(seed, "seed", 0)
        dur = _duration(self, duration)
        plant = as_plant(plant)
        setup = _flow_setup(self, seed, cv_test, kappa, plant, cv_model, controller)
        rig, fc, inst, setpoint, speed, full_scale, pos = setup
        res = _simulate_flow(rig, fc, setpoint, dur, speed=speed, supply=_table(self.supply),
                             faults=self.faults, seed=seed,
                             instruments=inst, actuator=plant.installed_actuator(),
                             position_controller=pos, scenario=self.name, theta0=self.theta0)
        valve = commission_valve(seed, cv_test, plant)
        res.params.update({
            "scenario_description": self.description,
            "plant": plant.name,
            "cv_model": cv_model,
            "commissioning": valve.as_dict(),
            "cv_fit": valve.as_dict()["cv_fit"],
            "setpoint_pct_of_range": [list(v) for v in self.setpoint],
            "expected_flags": list(self.flags_for(controller)),
            "range_full_scale_flow": full_scale,
            "controller": controller,
        })
        return res


@dataclass(frozen=True)
class PositionScenario:
    """A named run of the disk-angle loop alone: its reference, Δp and controller.

    Parameters
    ----------
    name : str
        Registry key.
    description : str
        One line for ``valvelib scenarios``.
    duration : float
        Default simulated time [s].
    reference : Reference
        Angle reference [rad] (:mod:`valvelib.controllers.references`).
    dp : float
        Pressure drop across the valve, for the hydrodynamic torque [Pa].
    controller : str or callable
        A key of :data:`POSITION_CONTROLLERS`, or a factory ``f(model) ->
        PositionController`` of the commissioned model.
    expected_flags : tuple of str
        Flags the scenario exists to raise.
    """

    name: str
    description: str
    duration: float
    reference: Reference
    dp: float = 0.0
    controller: object = "smc_lugre"
    expected_flags: tuple = ()

    kind = "position"

    def __post_init__(self):
        if not isinstance(self.reference, Reference):
            raise TypeError("reference must be a valvelib Reference (e.g. StepReference)")
        if isinstance(self.controller, str) and self.controller not in POSITION_CONTROLLERS:
            raise ValueError(f"controller must be one of {sorted(POSITION_CONTROLLERS)} or a "
                             f"factory f(model) (got {self.controller!r})")

    def position_controller(self, model):
        """The scenario's controller built on the nominal ``model``."""
        make = POSITION_CONTROLLERS.get(self.controller) if isinstance(self.controller, str) \
            else self.controller
        return make(model)

    def run(self, duration=None, seed: int = 0, cv_test: str = "improved", plant=None):
        """Run it and return its :class:`~valvelib.sim.position.PositionResult`: the
        controller on ``plant`` (default ``Plant()``) commissioned with ``seed``, the plant
        its installed actuator with its true friction."""
        seed = check_int_at_least(seed, "seed", 0)
        dur = _duration(self, duration)
        plant = as_plant(plant)
        valve = commission_valve(seed, cv_test, plant)
        res = simulate(plant.installed_actuator(), self.position_controller(valve.actuator),
                       self.reference, dur, dp=self.dp, seed=seed, scenario=self.name)
        res.params["scenario_description"] = self.description
        res.params["plant"] = plant.name
        res.params["commissioning"] = valve.as_dict()
        return res


def staircase(levels, hold, t0=0.0):
    """(times [s], values) of a staircase: each level held for ``hold`` seconds [s]."""
    times, vals = [], []
    t = t0
    for i, lv in enumerate(levels):
        if i:
            times.append(t)
            vals.append(levels[i - 1])
        times.append(t)
        vals.append(lv)
        t += hold
    times.append(t)
    vals.append(levels[-1])
    return tuple(times), tuple(vals)


#: The reference of the position scenarios: 0.2 -> 0.8 rad at 0.1 s, then a 0.5 Hz,
#: 0.1 rad sine from 2 s.
_STEP_SINE = StepThenSineReference(final=0.8, amplitude=0.1, frequency=0.5, initial=0.2,
                                   t_step=0.1, t_sine=2.0)

#: The reference of the hold scenarios: 0.2 -> 0.8 rad at 0.1 s, then held.
_STEP_HOLD = StepReference(final=0.8, initial=0.2, t_step=0.1)

_SCENARIO_LIST = [
    FlowScenario("flow_steps", "set-point steps 10-30-50-70-90 % of the loop's range, 4 s each",
                 20.0, setpoint=staircase((10.0, 30.0, 50.0, 70.0, 90.0), 4.0)),
    FlowScenario("flow_hold", "set point 40 % of the loop's range, held 20 s: does the disk hunt "
                 "once the flow has settled?", 20.0, setpoint=((0.0,), (40.0,))),
    FlowScenario("flow_steps_down", "set-point steps 90-70-50-30-10 % of range, 4 s each: closing "
                 "against the column's momentum, the valve's Δp held below its choked limit", 20.0,
                 setpoint=staircase((90.0, 70.0, 50.0, 30.0, 10.0), 4.0)),
    FlowScenario("flow_ramp", "set-point ramp 10 % -> 90 % of range over 10 s",
                 14.0, setpoint=((0.0, 2.0, 12.0, 14.0), (10.0, 10.0, 90.0, 90.0))),
    FlowScenario("flow_pump_disturbance",
                 "set point 50 %; pump speed steps to 90 % at 3 s, ramps to 105 % over 8-11 s",
                 15.0, setpoint=((0.0,), (50.0,)),
                 speed=((0.0, 3.0, 3.0, 8.0, 11.0, 15.0), (1.0, 1.0, 0.9, 0.9, 1.05, 1.05))),
    FlowScenario("flow_supply_disturbance",
                 "set point 50 %; the supply pressure at the pump suction steps +30 kPa at 3 s "
                 "(a tank head up 3 m, or a booster on the header), back to 0 at 8 s", 13.0,
                 setpoint=((0.0,), (50.0,)),
                 supply=((0.0, 3.0, 3.0, 8.0, 8.0, 13.0), (0.0, 0.0, 30e3, 30e3, 0.0, 0.0))),
    FlowScenario("flow_startup", "set point 50 % of range; the controller takes over a valve "
                 "left fully open (start-up)", 10.0, setpoint=((0.0,), (50.0,)),
                 initial_opening=100.0),
    FlowScenario("flow_unreachable", "set point 120 % of range from 3 s: valve saturates "
                 "fully open",
                 8.0, setpoint=((0.0, 3.0, 3.0), (50.0, 50.0, 120.0)),
                 expected_flags=("setpoint_unreachable",), metered_flags=("setpoint_unreachable",)),
    FlowScenario("flow_pressure_nan", "p2 meter reads NaN 3-6 s while the set point steps at 4 s",
                 9.0, setpoint=((0.0, 4.0, 4.0), (40.0, 40.0, 60.0)),
                 faults=(MeterFault("nan", "p2", 3.0, 6.0),), expected_flags=("pressure_nan",)),
    FlowScenario("flow_pressure_frozen", "p1 meter freezes 3-6 s while the set point steps at 4 s",
                 9.0, setpoint=((0.0, 4.0, 4.0), (40.0, 40.0, 60.0)),
                 faults=(MeterFault("freeze", "p1", 3.0, 6.0),),
                 expected_flags=("pressure_frozen",)),
    FlowScenario("flow_pressure_dropout", "p2 meter signal lost (reads 0 Pa) 3-6 s",
                 9.0, setpoint=((0.0, 4.0, 4.0), (40.0, 40.0, 60.0)),
                 faults=(MeterFault("dropout", "p2", 3.0, 6.0),),
                 expected_flags=("pressure_dropout",)),
    FlowScenario("flow_pressure_drift", "p1 meter drifts +5 kPa/s from 3 s (detected by the p2 "
                 "system-curve residual)", 14.0, setpoint=((0.0,), (60.0,)),
                 faults=(MeterFault("drift", "p1", 3.0, rate=5e3),),
                 expected_flags=("pressure_drift",)),
    FlowScenario("flow_meter_failed", "flow meter reads NaN 3-6 s while the set point steps "
                 "at 4 s (the metered loop's fault; the sensorless loop reads no flow meter)",
                 9.0, setpoint=((0.0, 4.0, 4.0), (40.0, 40.0, 60.0)),
                 faults=(MeterFault("nan", "flow", 3.0, 6.0),), metered_flags=("meter_nan",)),
    FlowScenario("flow_meter_frozen", "flow meter output freezes 3-6 s while the set point "
                 "steps at 4 s", 9.0, setpoint=((0.0, 4.0, 4.0), (40.0, 40.0, 60.0)),
                 faults=(MeterFault("freeze", "flow", 3.0, 6.0),),
                 metered_flags=("meter_frozen",)),
    FlowScenario("flow_pump_trip", "pump trips (speed -> 0 over 3-4 s): dp near zero",
                 14.0, setpoint=((0.0,), (50.0,)),
                 speed=((0.0, 3.0, 4.0, 14.0), (1.0, 1.0, 0.0, 0.0)),
                 expected_flags=("dp_low",)),
    FlowScenario("flow_reverse", "pump trips with a 30 kPa return-tank lift: flow reverses, dp < 0",
                 8.0, setpoint=((0.0,), (50.0,)),
                 speed=((0.0, 3.0, 4.0, 8.0), (1.0, 1.0, 0.0, 0.0)),
                 rig={"static_lift": 30e3}, expected_flags=("reverse_flow",)),
    FlowScenario("flow_choked", "hot water 80 °C at 40 kPa static pressure, set point 10 %: the "
                 "valve chokes (Eq. 4 invalid), flagged from the datasheet F_L", 6.0,
                 setpoint=((0.0,), (10.0,)),
                 rig={"temperature": 353.15, "static_pressure": 40e3}, expected_flags=("choked",)),
    PositionScenario("position_step_smc_lugre", "disk angle 0.2 -> 0.8 rad step then 0.5 Hz "
                     "sine, SMC + LuGre compensation, 50 kPa across the valve", 4.0,
                     _STEP_SINE, dp=50e3, controller="smc_lugre"),
    PositionScenario("position_step_smc", "the same step and sine, SMC without friction "
                     "compensation", 4.0, _STEP_SINE, dp=50e3, controller="smc"),
    PositionScenario("position_step_pid", "the same step and sine, PID with anti-windup "
                     "(baseline)", 4.0, _STEP_SINE, dp=50e3, controller="pid"),
    PositionScenario("position_hold_smc_lugre", "disk angle 0.2 -> 0.8 rad step, then held "
                     "8 s (hunting?), SMC + LuGre compensation, 50 kPa", 8.0, _STEP_HOLD,
                     dp=50e3, controller="smc_lugre"),
    PositionScenario("position_hold_smc", "the same step and hold, SMC without friction "
                     "compensation", 8.0, _STEP_HOLD, dp=50e3, controller="smc"),
    PositionScenario("position_hold_pid", "the same step and hold, PID with anti-windup",
                     8.0, _STEP_HOLD, dp=50e3, controller="pid"),
]

#: The tracking references of notebook 04: (reference, duration [s], description).
_TRACKING = {
    "step": (StepReference(final=0.9, initial=0.4, t_step=0.2), 3.0, "0.4 -> 0.9 rad step"),
    "ramp": (RampReference(final=1.2, initial=0.3, t_start=0.5, t_end=3.5), 5.0,
             "0.3 -> 1.2 rad ramp over 3 s"),
    "sine": (SineReference(offset=0.8, amplitude=0.3, frequency=0.5), 6.0,
             "0.8 ± 0.3 rad sine at 0.5 Hz"),
}
for _ref, (_r, _dur, _text) in _TRACKING.items():
    for _dp_name, _dp in (("dp0", 0.0), ("dp2bar", 2e5)):
        for _ctrl in ("smc_lugre", "smc", "pid"):
            _SCENARIO_LIST.append(PositionScenario(
                f"position_{_ref}_{_dp_name}_{_ctrl}",
                f"{_text}, Δp = {_dp / 1e5:g} bar, {_CONTROLLER_LABELS[_ctrl]}", _dur, _r,
                dp=_dp, controller=_ctrl))
#: The hunting test of notebook 04: a 50 mrad step, then the reference held 30 s.
_HUNT = StepReference(final=0.55, initial=0.5, t_step=0.1)
for _ctrl in ("pid_soft", "pid", "smc_lugre", "smc"):
    _SCENARIO_LIST.append(PositionScenario(
        f"position_hunting_{_ctrl}", f"0.5 -> 0.55 rad step, held 30 s (hunting?), "
        f"{_CONTROLLER_LABELS[_ctrl]}", 30.0, _HUNT, controller=_ctrl))

#: The registry: name -> :class:`FlowScenario` or :class:`PositionScenario`.
SCENARIOS = {s.name: s for s in _SCENARIO_LIST}


def register_scenario(scenario) -> None:
    """Add a scenario (a :class:`FlowScenario`, a :class:`PositionScenario`, or any object
    with ``name``, ``description``, ``duration``, ``kind`` and ``run(duration, seed)``).

    Raises
    ------
    ValueError
        If the name is taken.
    TypeError
        If ``scenario`` lacks the scenario attributes.
    """
    for attr in ("name", "description", "duration", "kind", "run"):
        if not hasattr(scenario, attr):
            raise TypeError(f"scenario must have a {attr!r} attribute (see FlowScenario)")
    if scenario.name in SCENARIOS:
        raise ValueError(f"scenario {scenario.name!r} is already registered")
    SCENARIOS[scenario.name] = scenario


def scenario_names() -> list[str]:
    """All scenario names, in registry order."""
    return list(SCENARIOS)


def flow_scenario_names() -> list[str]:
    """Names of the flow-loop scenarios."""
    return [n for n, s in SCENARIOS.items() if s.kind == "flow"]


def fitted_cv(seed: int = 0, cv_test: str = "improved", plant=None) -> FittedCv:
    """The Cv model fitted to the Cv test bench's measurements of the valve commissioned
    with ``seed`` [US Cv] (:func:`valvelib.sim.commissioning.commission_valve`; Eq. 2 for
    the paper's and the improved test, any registered model for a test that names one).

    Parameters
    ----------
    seed : int
        Seed of the commissioning, >= 0.
    cv_test : {"improved", "paper"}
        The Cv test.
    plant : Plant, optional
        The installation (default ``Plant()``).

    Returns
    -------
    FittedCv
        The fitted characteristic (the flow controller's Ĉv).
    """
    return commission_valve(seed, cv_test, plant).cv_model


def _get(name: str):
    try:
        return SCENARIOS[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown scenario {name!r}; known: {', '.join(SCENARIOS)}") from None


def _duration(sc, duration) -> float:
    return sc.duration if duration is None else float(check_positive(duration, "duration", "s"))


def _uncertainty_kwargs(uncertainty) -> dict:
    """The Cv model's stated uncertainty as a flow-controller parameter, where the
    controller takes one (``cv_uncertainty``: its drift test's threshold grows with it)."""
    fields = getattr(SensorlessFlowController, "__dataclass_fields__", {})
    if uncertainty is None or "cv_uncertainty" not in fields:
        return {}
    return {"cv_uncertainty": uncertainty}


#: The flow loops a flow scenario runs: the paper's sensorless controller and the metered
#: PI on a magnetic flow meter (the baseline a plant would otherwise install).
FLOW_CONTROLLERS = ("sensorless", "metered")


def _controller(controller: str) -> str:
    if controller not in FLOW_CONTROLLERS:
        raise ValueError(f"controller must be one of {', '.join(FLOW_CONTROLLERS)} "
                         f"(got {controller!r})")
    return controller


def _table(value):
    """A scenario's constant or (times, values) input as the engine takes it."""
    return value if np.ndim(value) == 0 else tuple(np.asarray(v, float) for v in value)


def _flow_setup(sc: FlowScenario, seed: int, cv_test: str = "improved", kappa=None,
                plant=None, cv_model: str = CHOSEN, controller: str = "sensorless"):
    if cv_test not in CV_TESTS:
        raise ValueError(f"cv_test must be one of {sorted(CV_TESTS)} (got {cv_test!r})")
    metered = _controller(controller) == "metered"
    plant = as_plant(plant)
    loop = plant.pipe_loop()
    rig = dataclasses.replace(loop, **({"flow": magnetic_flow_meter()} if metered else {}),
                              **sc.rig)
    full_scale = loop.full_scale_flow()
    times, pct = sc.setpoint
    setpoint = (np.asarray(times, float), np.asarray(pct, float) / 100.0 * full_scale)
    speed = _table(sc.speed)
    valve = commission_valve(seed, cv_test, plant)
    cv, uncertainty = valve.flow_cv(cv_model)
    pos = valve.position_controller()
    if kappa is not None:
        pos = dataclasses.replace(pos, kappa=kappa)
    if metered:
        fc, inst = setup_metered_loop(rig, cv, seed, actuator=plant.installed_actuator(),
                                      position_controller=pos)
    else:
        fc, inst = setup_flow_loop(rig, cv, seed, actuator=plant.installed_actuator(),
                                   position_controller=pos, **_uncertainty_kwargs(uncertainty))
    return rig, fc, inst, setpoint, speed, full_scale, pos


def prepare_scenario_run(name: str, duration=None, seed: int = 0, cv_test: str = "improved",
                         plant=None, cv_model: str = CHOSEN, controller: str = "sensorless"):
    """The kernel arrays of a flow scenario, for batch studies (:mod:`valvelib.studies.montecarlo`).

    The arguments are those of :func:`run_scenario`.

    Returns
    -------
    (FlowRun, float, float)
        The prepared run, the loop's full-scale flow [m³/s] and the duration [s].

    Raises
    ------
    ValueError
        Unknown scenario, or a position scenario (no flow loop).
    """
    sc = _get(name)
    if sc.kind != "flow":
        raise ValueError(f"scenario {name!r} is a position-control scenario (no flow loop)")
    seed = check_int_at_least(seed, "seed", 0)
    dur = _duration(sc, duration)
    plant = as_plant(plant)
    setup = _flow_setup(sc, seed, cv_test, None, plant, cv_model, controller)
    rig, fc, inst, setpoint, speed, full_scale, pos = setup
    run = prepare_flow_run(rig, fc, setpoint, dur, speed=speed, supply=_table(sc.supply),
                           faults=sc.faults, seed=seed,
                           instruments=inst, actuator=plant.installed_actuator(),
                           position_controller=pos, theta0=sc.theta0)
    run.params["scenario"] = name
    run.params["plant"] = plant.name
    return run, full_scale, dur


def run_scenario(name: str, duration=None, seed: int = 0, cv_test: str = "improved",
                 kappa=None, plant=None, cv_model: str = CHOSEN,
                 controller: str = "sensorless"):
    """Run the scenario ``name`` and return its result.

    Parameters
    ----------
    name : str
        A key of :data:`SCENARIOS`.
    duration : float, optional
        Simulated time [s], > 0 (default: the scenario's).
    seed : int
        Seed of everything random (the valve's commissioning: bench, torque rig, drive
        test; the loop's instrument calibration and survey; the run's noise), >= 0.
    cv_test : {"improved", "paper"}
        The Cv test whose model the flow controller uses.
    kappa : float, optional
        Flow scenarios: the fraction κ of the bristle force the disk's SMC takes from its
        LuGre observer, within (0, 1] (default: the controller's, 0.5) [-].
    plant : Plant, optional
        The installation, commissioned with ``seed`` and then run (default ``Plant()``,
        the paper's virtual DN100 valve): its actuator and pipe loop are the truth.
    cv_model : str
        Flow scenarios: the Cv model of the flow controller, ``"chosen"`` (the model
        cross-validation chose, default) or a candidate of the commissioning's selection
        (``"logistic"``: Eq. 2 on the same bench points; ``"pchip"``, ``"spline"``); the
        paper's test has Eq. 2 only.
    controller : {"sensorless", "metered"}
        Flow scenarios: the flow loop (:data:`FLOW_CONTROLLERS`), the paper's sensorless
        controller or the metered PI on a magnetic flow meter (default sensorless).

    Returns
    -------
    RunResult
        A :class:`valvelib.sim.flow.FlowResult` for flow scenarios, a
        :class:`valvelib.sim.position.PositionResult` for position scenarios.

    Raises
    ------
    ValueError
        Unknown scenario name, duration <= 0, a negative seed or an unknown ``cv_model``.
    TypeError
        ``plant`` not a :class:`~valvelib.rigs.plant.Plant`.

    Examples
    --------
    >>> res = run_scenario("flow_unreachable", duration=4.0)
    >>> "setpoint_unreachable" in res.raised_flags()
    True
    """
    sc = _get(name)
    _controller(controller)
    if kappa is not None and not isinstance(sc, FlowScenario):
        raise ValueError(f"kappa applies to flow scenarios only ({name!r} is not one)")
    if cv_model != CHOSEN and not isinstance(sc, FlowScenario):
        raise ValueError(f"cv_model applies to flow scenarios only ({name!r} is not one)")
    if controller != "sensorless" and not isinstance(sc, FlowScenario):
        raise ValueError(f"controller applies to flow scenarios only ({name!r} is not one)")
    if isinstance(sc, FlowScenario):
        return sc.run(duration=duration, seed=seed, cv_test=cv_test, kappa=kappa, plant=plant,
                      cv_model=cv_model, controller=controller)
    if isinstance(sc, PositionScenario):
        return sc.run(duration=duration, seed=seed, cv_test=cv_test, plant=plant)
    if plant is not None:
        return sc.run(duration=duration, seed=seed, plant=plant)
    return sc.run(duration=duration, seed=seed)
