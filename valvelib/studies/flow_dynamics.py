"""How fast the flow loop is, over seeds: set-point steps, a pump-speed step, a
supply-pressure step and start-ups.

Each seed is the whole commissioned chain (:func:`valvelib.sim.scenarios.run_scenario`);
each number is measured on the TRUE flow with the conventions of
:mod:`valvelib.analysis.loop_performance` (band ±2 % of the set point by default). Per
seed:

``settle_s``
    The slowest of the eight set-point steps of ``flow_steps`` (10 → 30 → 50 → 70 → 90 %
    of range) and ``flow_steps_down`` (90 → … → 10 %) [s]. A step that does not settle in
    its 4 s window counts as its window (a lower bound) and is counted in
    ``unsettled_steps``.
``overshoot_pct``
    The largest overshoot of those steps, % of the step size [%]
    (``overshoot_pct_of_setpoint``: % of the new set point).
``steady_error_pct``
    The largest steady error of those steps, |mean flow over the last 0.5 s of the step
    − set point| in % of the set point [%]: the loop's accuracy, which for the sensorless
    loop is that of its Cv model (``settled_error_pct``: the same over the steps that
    settled, the accuracy without the slowness).
``disturbance_peak_pct``, ``disturbance_settle_s``, ``disturbance_iae``
    The pump-speed step of ``flow_pump_disturbance`` (100 → 90 % speed at 3 s, the set
    point 50 %): the peak deviation [% of the set point], the time until the flow is back
    within the band for good [s] (an unrecovered one counts as its window) and the IAE
    ∫|Q − Q_ref| dt [m³]; ``ramp_*`` the same for the speed ramp that follows.
``supply_peak_pct``, ``supply_settle_s``, ``supply_iae``
    The supply-pressure steps of ``flow_supply_disturbance`` (+30 kPa at the pump
    suction at 3 s, back at 8 s, the set point 50 %): the same three measures, the
    worse of the two steps.
``startup_settle_s``, ``startup_undershoot_pct``
    The slowest start-up, and its largest excursion beyond the set point [% of the set
    point], over ``flow_startup`` with the valve left at each of ``STARTUP_OPENINGS``
    and each of ``STARTUP_SETPOINTS``.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from ..sim.scenarios import SCENARIOS, run_scenario
from .seeds import N_SEEDS, SeedStudy, _each, _seeds

__all__ = ["flow_dynamics_study", "seed_dynamics", "STARTUP_OPENINGS", "STARTUP_SETPOINTS",
           "DYNAMICS_UNITS", "loop_comparison", "fault_behaviour", "LOOP_INSTRUMENTS",
           "SUMMARY_METRICS", "FAULT_CASES"]

#: Openings the start-ups begin at [%].
STARTUP_OPENINGS = (10.0, 25.0, 40.0, 55.0, 70.0, 85.0, 100.0)
#: Set points of the start-ups [% of the loop's range].
STARTUP_SETPOINTS = (20.0, 50.0, 80.0)

#: Unit of every metric of :func:`flow_dynamics_study`.
DYNAMICS_UNITS = {
    "settle_s": "s", "unsettled_steps": "1", "overshoot_pct": "% of step",
    "overshoot_pct_of_setpoint": "% of set point", "steady_error_pct": "% of set point",
    "settled_error_pct": "% of set point",
    "disturbance_peak_pct": "% of set point",
    "disturbance_settle_s": "s", "disturbance_iae": "m³", "ramp_peak_pct": "% of set point",
    "ramp_settle_s": "s", "supply_peak_pct": "% of set point", "supply_settle_s": "s",
    "supply_iae": "m³", "startup_settle_s": "s", "startup_undershoot_pct": "% of set point",
}


def _time(response):
    t = response.settling_time if hasattr(response, "settling_time") \
        else response.recovery_time
    return response.window if np.isnan(t) else t


def seed_dynamics(seed: int, tolerance: float = 0.02, basis: str = "setpoint",
                  reference: str = "setpoint", startup_openings=STARTUP_OPENINGS,
                  startup_setpoints=STARTUP_SETPOINTS, run=None,
                  controller: str = "sensorless") -> dict:
    """The metrics of :func:`flow_dynamics_study` for one seed (module docstring).

    ``run(name, seed=...)`` runs a scenario (default :func:`run_scenario` with
    ``controller``, "sensorless" or "metered"); a start-up runs the scenario object
    ``dataclasses.replace(SCENARIOS["flow_startup"], ...)`` through its own
    ``run(seed=..., controller=...)``.
    """
    if run is None:
        run = functools.partial(run_scenario, controller=controller)
    steps = []
    for name in ("flow_steps", "flow_steps_down"):
        steps += run(name, seed=seed).dynamics(tolerance, basis, reference)["steps"]
    dist = run("flow_pump_disturbance", seed=seed).dynamics(tolerance, basis,
                                                           reference)["disturbances"]
    out = {
        "settle_s": max(_time(s) for s in steps),
        "unsettled_steps": float(sum(not s.settled for s in steps)),
        "overshoot_pct": max(s.overshoot_pct for s in steps),
        "overshoot_pct_of_setpoint": max(s.overshoot_pct_of_setpoint for s in steps),
        "steady_error_pct": max(abs(s.final_error_pct) for s in steps),
        "settled_error_pct": max((abs(s.final_error_pct) for s in steps if s.settled),
                                 default=float("nan")),
        "disturbance_peak_pct": dist[0].peak_deviation_pct,
        "disturbance_settle_s": _time(dist[0]),
        "disturbance_iae": dist[0].iae,
        "ramp_peak_pct": dist[1].peak_deviation_pct,
        "ramp_settle_s": _time(dist[1]),
    }
    supply = run("flow_supply_disturbance", seed=seed).dynamics(
        tolerance, basis, reference)["supply_disturbances"]
    out["supply_peak_pct"] = max(d.peak_deviation_pct for d in supply)
    out["supply_settle_s"] = max(_time(d) for d in supply)
    out["supply_iae"] = max(d.iae for d in supply)
    base = SCENARIOS["flow_startup"]
    starts = []
    if not (len(startup_setpoints) and len(startup_openings)):
        out["startup_settle_s"] = out["startup_undershoot_pct"] = float("nan")
        return out
    for sp in startup_setpoints:
        for x in startup_openings:
            sc = dataclasses.replace(base, setpoint=((0.0,), (float(sp),)),
                                     initial_opening=float(x))
            res = sc.run(seed=seed, controller=controller)
            starts.append(res.dynamics(tolerance, basis, reference)["startup"])
    out["startup_settle_s"] = max(_time(s) for s in starts)
    out["startup_undershoot_pct"] = max(s.overshoot_pct_of_setpoint for s in starts)
    return out


def flow_dynamics_study(n_seeds: int = N_SEEDS, tolerance: float = 0.02,
                        basis: str = "setpoint", reference: str = "setpoint", progress=None,
                        **kwargs) -> SeedStudy:
    """Settling, overshoot, disturbance rejection and start-up of the flow loop over seeds.

    Parameters
    ----------
    n_seeds : int
        Seeds 0 … n_seeds − 1, >= 1.
    tolerance : float
        Half-width of the band, fraction of its reference [-].
    basis : {"setpoint", "range"}
        What the band's half-width is a fraction of
        (:mod:`valvelib.analysis.loop_performance`).
    reference : {"setpoint", "final"}
        What the band is centred on.
    progress : bool, optional
        Show a progress bar (default: only in a terminal).
    **kwargs
        Passed to :func:`seed_dynamics` (``controller="metered"``: the metered loop).

    Returns
    -------
    SeedStudy
        The metrics of the module docstring, per seed.
    """
    seeds = _seeds(n_seeds)
    values = {k: np.empty(seeds.size) for k in DYNAMICS_UNITS}
    for i, s in enumerate(_each(seeds, "flow dynamics", progress)):
        for k, v in seed_dynamics(s, tolerance, basis, reference, **kwargs).items():
            values[k][i] = v
    loop = kwargs.get("controller", "sensorless")
    return SeedStudy(f"{loop} flow-loop dynamics (±{tolerance * 100:g} % of the {basis} around the "
                     f"{'set point' if reference == 'setpoint' else 'final value'})", seeds,
                     values, dict(DYNAMICS_UNITS))


#: The metrics of the loops' comparison in ``summary.json`` (``flow_dynamics``).
SUMMARY_METRICS = ("settle_s", "overshoot_pct", "disturbance_peak_pct", "disturbance_settle_s",
                   "disturbance_iae", "supply_peak_pct", "supply_settle_s", "supply_iae",
                   "startup_settle_s", "startup_undershoot_pct", "steady_error_pct")

#: What each loop needs installed: (instrument, what it is for).
LOOP_INSTRUMENTS = {
    "sensorless": (("p1 pressure meter", "Eq. 4 and the system curve"),
                   ("p2 pressure meter", "Eq. 4 and the drift test"),
                   ("disk-angle encoder", "the opening of Eq. 4 and the position loop"),
                   ("fitted Cv curve", "Eq. 2 from a Cv test (a model, not an instrument)")),
    "metered": (("flow meter", "the PI's measurement (magnetic, ±0.5 % of reading)"),
                ("disk-angle encoder", "the position loop")),
}

#: The instrument faults of the comparison: (scenario, the instrument, how it fails).
FAULT_CASES = (("flow_meter_failed", "flow meter", "fails (NaN)"),
               ("flow_meter_frozen", "flow meter", "freezes"),
               ("flow_pressure_nan", "p2 pressure meter", "fails (NaN)"),
               ("flow_pressure_frozen", "p1 pressure meter", "freezes"))


def loop_comparison(n_seeds: int = N_SEEDS, tolerance: float = 0.02, progress=None,
                    startup_openings=STARTUP_OPENINGS,
                    startup_setpoints=STARTUP_SETPOINTS) -> dict:
    """The sensorless and the metered loop over the same seeds: ``{loop: SeedStudy}``.

    Each with the metrics of :func:`seed_dynamics` (the set-point steps up and down over
    10-90 % of range, the pump-speed and the supply-pressure steps, the start-ups from
    each of ``startup_openings`` to each of ``startup_setpoints``), measured on the TRUE
    flow.

    Parameters
    ----------
    n_seeds : int
        Seeds 0 … n_seeds − 1, >= 1.
    tolerance : float
        Half-width of the settling band, fraction of the set point [-].
    progress : bool, optional
        Show progress bars.
    startup_openings, startup_setpoints : sequence of float
        Openings the start-ups begin at [%] and their set points [% of range] (empty:
        no start-ups, their metrics NaN).

    Returns
    -------
    dict
        ``{"sensorless": SeedStudy, "metered": SeedStudy}``.
    """
    return {loop: flow_dynamics_study(n_seeds, tolerance, progress=progress, controller=loop,
                                      startup_openings=startup_openings,
                                      startup_setpoints=startup_setpoints)
            for loop in ("sensorless", "metered")}


def fault_behaviour(seed: int = 0) -> list:
    """What each loop does under each instrument fault of :data:`FAULT_CASES`.

    Returns
    -------
    list of dict
        One row per (fault, loop): ``scenario``, ``instrument``, ``failure``, ``loop``,
        ``flags`` (raised, "holding" apart), ``held`` (the loop held its opening),
        ``finite`` (no NaN in the disk-angle reference) and ``flow_error_pct`` (the largest
        |true flow − set point| during the fault window, % of the set point) [%].
    """
    rows = []
    for name, instrument, failure in FAULT_CASES:
        fault = SCENARIOS[name].faults[0]
        for loop in ("sensorless", "metered"):
            res = run_scenario(name, seed=seed, controller=loop)
            raised = [f for f in res.fault_flags() if f != "holding"]
            win = (res.time >= fault.start) & (res.time < fault.end)
            sp = res["flow/setpoint"][win]
            err = np.abs(res["flow/true"][win] - sp) / np.maximum(sp, 1e-12) * 100.0
            rows.append({"scenario": name, "instrument": instrument, "failure": failure,
                         "loop": loop, "flags": raised,
                         "held": "holding" in res.raised_flags(),
                         "finite": bool(np.all(np.isfinite(res["position/theta_ref"]))),
                         "flow_error_pct": float(err.max())})
    return rows
