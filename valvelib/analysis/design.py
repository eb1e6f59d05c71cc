"""Design of the disk-angle loop: the SMC's gains and boundary layer for an actuator model.

The tuned defaults of :class:`~valvelib.controllers.sliding_mode.SlidingModeController`
(λ = 30 1/s, η = 60 N·m, φ = 3 rad/s) were chosen by hand for the DN100 actuator of the
tuning point (:data:`TUNING_INERTIA`, :data:`TUNING_DRIVE_LAG`, :data:`TUNING_BREAKAWAY`).
Here the same rules choose them for another actuator and friction, and python-control
checks the result: :func:`design_position_controller` for a model (a commissioned one:
identified J, drive lag and LuGre, the datasheet's torque limit),
:func:`design_position_loop` for a valve file. A design reads only the model it is given,
or the valve file and the datasheet (:data:`~valvelib.models.datasheet.DN100_DATASHEET`);
never a plant.

1. **Velocity loop.** Inside the boundary layer the law is a PD whose derivative gain is
   about η/φ, so the velocity loop crosses over at ω_v ≈ (η/φ)/J. ω_v is placed where the
   drive's torque lag, the velocity filter and the loop delay (hold + backward
   difference, ``Ts``) take together the phase they take at the paper's crossover
   (:data:`PHASE_BUDGET`, 56.1° at 194 rad/s):
   atan(ω_v·T_d) + atan(ω_v·τ_f) + ω_v·Ts = 56.1°. A slower drive gets a lower crossover.
2. **Sliding surface.** λ = ω_v / :data:`CROSSOVER_OVER_LAMBDA` (6.46, the paper's
   194/30): well below the velocity loop.
3. **Switching gain.** η = :data:`ETA_OVER_BREAKAWAY` × F_s (1.43, the paper's 60/42:
   the break-away torque with 43 % for the friction the compensation misses, e.g. a
   plant 30 % off its model, and the load).
4. **Boundary layer.** φ = η/(ω_v·J), i.e. η/φ = ω_v·J. λ, η and φ are rounded to three
   significant figures. It must be at least
   :data:`PHI_OVER_CRITICAL` (5) times the critical layer φ*
   (:func:`~valvelib.analysis.describing.critical_boundary_layer`, the thinnest without a
   describing-function limit cycle); if it is not, φ is widened (the crossover lowered)
   until it is.
5. **The rest** keeps the defaults: the LuGre compensation with κ = 0.5, the observer gain
   30 1/s, Ts = 1 ms, the 70 Hz velocity filter; the load adaptation γ keeps its ratio to
   the PD, γ = :data:`LOAD_GAIN_OVER_KD` × η/φ (60 1/s: 1200 N·m/rad on the paper's valve).

For a valve file, the friction comes from the file: identified from its torque log
(:func:`~valvelib.analysis.friction_log.identify_friction_log`) when ``[friction].log`` is
given, else the datasheet break-away and running torques with the other LuGre parameters
from typical ratios (:func:`datasheet_lugre`), and the design says which. The checks on
that model: the loop's gain and phase margins at rest (``ct.stability_margins`` of
:func:`~valvelib.analysis.describing.loop_transfer`, the presliding plant), φ*, the
describing-function chattering prediction
(:func:`~valvelib.analysis.describing.predict_chattering`), and the drive's torque left
above η + F_s.

For the paper's valve file (``examples/valves/paper-dn100.toml``, the tuning point's
actuator) the rules give back the controller's defaults: λ = 30 1/s, η = 60 N·m,
φ = 3.0 rad/s, with 7.3 dB and 61° at rest and φ = 15·φ*.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

from ..controllers.sliding_mode import SlidingModeController
from ..core.plotting import figure
from ..core.validate import check_positive
from ..io.torque_log import read_torque_log
from ..io.valve_file import ValveSpec
from ..models.actuator import ValveActuator
from ..models.datasheet import DN100_DATASHEET
from ..models.friction import LuGre
from .describing import (
    critical_boundary_layer,
    loop_transfer,
    margins_at_rest,
    predict_chattering,
)
from .friction_log import FrictionLogFit, identify_friction_log

__all__ = ["PositionLoopDesign", "design_position_loop", "design_position_controller",
           "datasheet_lugre", "velocity_loop_crossover", "PHASE_BUDGET",
           "CROSSOVER_OVER_LAMBDA", "ETA_OVER_BREAKAWAY", "PHI_OVER_CRITICAL",
           "LOAD_GAIN_OVER_KD", "TUNING_INERTIA", "TUNING_DRIVE_LAG", "TUNING_BREAKAWAY",
           "PRESLIDING_DEFLECTION", "VISCOUS_SHARE", "BRISTLE_DAMPING_SHARE",
           "EDGE_STRIBECK_SPEED"]


def _default(name):
    return SlidingModeController.__dataclass_fields__[name].default


#: The tuning point: the actuator the controller's defaults were tuned on by hand, a
#: 200 W servo through an 80:1 gearbox (J [kg·m²]), a 2 ms torque loop (T_d [s]) and a
#: valve breaking away at 42 N·m (F_s [N·m]). The rules keep the tuning's ratios.
TUNING_INERTIA = 0.1032
TUNING_DRIVE_LAG = 2e-3
TUNING_BREAKAWAY = 42.0
_TUNING_CROSSOVER = _default("eta") / _default("phi") / TUNING_INERTIA      # 193.8 rad/s


def _phase_lag(omega, drive_time_constant, filter_time_constant, ts):
    """Phase lag [rad] of the drive lag, the velocity filter and the loop delay at ω."""
    return (math.atan(omega * drive_time_constant) + math.atan(omega * filter_time_constant)
            + omega * ts)


#: Phase taken at the velocity loop's crossover by the drive lag, the velocity filter and
#: the loop delay at the tuning point (its actuator and the SMC's defaults) [rad]: 56.1°.
PHASE_BUDGET = _phase_lag(_TUNING_CROSSOVER, TUNING_DRIVE_LAG,
                          1.0 / (2.0 * math.pi * _default("velocity_filter_cutoff")),
                          _default("Ts"))
#: Velocity-loop crossover over λ at the tuning point, 193.8/30 [-].
CROSSOVER_OVER_LAMBDA = _TUNING_CROSSOVER / _default("lam")
#: Switching gain over the break-away torque at the tuning point, 60/42 [-].
ETA_OVER_BREAKAWAY = _default("eta") / TUNING_BREAKAWAY
#: Smallest boundary layer in units of the critical one φ* [-].
PHI_OVER_CRITICAL = 5.0
#: Load-adaptation gain over the PD's derivative gain η/φ, 1200/20 [1/s].
LOAD_GAIN_OVER_KD = _default("load_gain") / (_default("eta") / _default("phi"))


def _significant(x, digits=3):
    """x to ``digits`` significant figures (29.97 → 30.0)."""
    return float(f"{x:.{digits - 1}e}")


def velocity_loop_crossover(drive_time_constant: float, velocity_filter_cutoff: float,
                            Ts: float) -> float:
    """Crossover ω_v of the velocity loop with the paper's phase budget [rad/s].

    Solves atan(ω·T_d) + atan(ω·τ_f) + ω·Ts = :data:`PHASE_BUDGET`, τ_f = 1/(2π·f_c).

    Parameters
    ----------
    drive_time_constant : float
        T_d of the drive's torque loop, > 0 [s].
    velocity_filter_cutoff : float
        f_c of the controller's velocity filter, > 0 [Hz].
    Ts : float
        Controller sample time, > 0 [s].

    Returns
    -------
    float
        ω_v [rad/s].

    Examples
    --------
    >>> round(velocity_loop_crossover(2e-3, 70.0, 1e-3), 1)   # the paper's valve
    193.8
    """
    td = float(check_positive(drive_time_constant, "drive_time_constant", "[s]"))
    fc = float(check_positive(velocity_filter_cutoff, "velocity_filter_cutoff", "[Hz]"))
    ts = float(check_positive(Ts, "Ts", "[s]"))
    tf = 1.0 / (2.0 * math.pi * fc)

    def gap(w):
        return _phase_lag(w, td, tf, ts) - PHASE_BUDGET

    hi = 1.0
    while gap(hi) < 0.0:
        hi *= 2.0
    return float(brentq(gap, 0.0, hi, xtol=1e-12, rtol=1e-12))


#: Presliding deflection F_s/σ0 of a valve shaft before gross sliding [rad]: seat and
#: shaft compliance of 0.08° (1.4 mrad).
PRESLIDING_DEFLECTION = 1.4e-3
#: Viscous torque at 1 rad/s as a fraction of the running torque [s/rad]: grease and
#: packing add ~20 % of F_c to a 90° stroke in 1.5 s.
VISCOUS_SHARE = 0.2
#: Damping ratio the bristle damper alone gives the bristle mode, σ1/(2·√(σ0·J)) [-]:
#: near critical (Canudas de Wit et al. 1995 recommend σ1 near critical damping).
BRISTLE_DAMPING_SHARE = 0.63
#: Stribeck velocity as a sliding speed at the disk's edge [m/s] (lubricated contacts:
#: 0.1-10 mm/s).
EDGE_STRIBECK_SPEED = 1e-3


def datasheet_lugre(breakaway: float, running: float,
                    inertia: float = DN100_DATASHEET.inertia,
                    disk_diameter: float = DN100_DATASHEET.disk_diameter) -> LuGre:
    """A LuGre from a datasheet's break-away and running torques and typical ratios.

    F_s and F_c are the datasheet's; the other parameters follow from ratios typical of
    valve shafts: σ0 from the presliding deflection F_s/σ0 (:data:`PRESLIDING_DEFLECTION`,
    1.4 mrad), σ2 from the viscous torque at 1 rad/s as a share of F_c
    (:data:`VISCOUS_SHARE`, 20 %), σ1 from the bristle damper's share σ1/(2·√(σ0·J)) of
    the damping ratio of the bristle mode on this actuator's inertia
    (:data:`BRISTLE_DAMPING_SHARE`, 0.63), and vs from the sliding speed at the disk's
    edge (:data:`EDGE_STRIBECK_SPEED`, 1 mm/s). The defaults of ``inertia`` and
    ``disk_diameter`` are the DN100 datasheet's.

    Parameters
    ----------
    breakaway : float
        Datasheet break-away torque F_s, > 0 [N·m].
    running : float
        Datasheet running torque F_c, in (0, F_s] [N·m].
    inertia : float
        J of the actuator at the shaft, > 0 [kg·m²].
    disk_diameter : float
        Disk diameter, > 0 [m].

    Returns
    -------
    LuGre

    Examples
    --------
    >>> f = datasheet_lugre(45.0, 32.0)       # the DN100 datasheet's torques [N·m]
    >>> round(f.sigma0), round(f.sigma1, 1), round(f.sigma2, 1), f.vs
    (32143, 71.4, 6.4, 0.02)
    """
    fs = float(check_positive(breakaway, "breakaway", "[N·m]"))
    fc = float(check_positive(running, "running", "[N·m]"))
    if fc > fs:
        raise ValueError(f"running must be <= breakaway = {fs:g} N·m (got {fc:g} N·m)")
    j = float(check_positive(inertia, "inertia", "[kg·m²]"))
    d = float(check_positive(disk_diameter, "disk_diameter", "[m]"))
    sigma0 = fs / PRESLIDING_DEFLECTION
    return LuGre(sigma0=sigma0, sigma1=2.0 * BRISTLE_DAMPING_SHARE * math.sqrt(sigma0 * j),
                 sigma2=VISCOUS_SHARE * fc, fc=fc, fs=fs, vs=EDGE_STRIBECK_SPEED / (0.5 * d))


@dataclass(frozen=True, eq=False)
class PositionLoopDesign:
    """Result of :func:`design_position_loop`.

    Parameters
    ----------
    valve : str
        The valve's name.
    actuator : ValveActuator
        The design model: the valve file's actuator with the friction below.
    friction_source : {"log", "datasheet", "commissioned"}
        Where the friction came from: identified from ``[friction].log``, the datasheet
        torques with typical ratios (:func:`datasheet_lugre`), or the torque rig of the
        valve's commissioning.
    controller : SlidingModeController
        The designed controller, on the design model.
    crossover : float
        Velocity-loop crossover ω_v = (η/φ)/J [rad/s].
    phase_lag : float
        Phase of drive lag, velocity filter and delay at ω_v [deg].
    gain_margin, phase_margin : float
        Margins of the loop at rest (presliding) [dB], [deg] (inf: no crossing).
    phase_crossover, gain_crossover : float
        Where they are read [rad/s] (NaN: no crossing).
    phi_star : float
        Critical boundary layer φ* [rad/s].
    chattering : ChatteringPrediction or None
        The describing-function check of the designed φ (None: not checked).
    torque_headroom : float
        Torque limit − (η + F_s): what the drive has left when the switching torque and
        the break-away torque add up [N·m].
    friction_fit : FrictionLogFit or None
        The identification, when the friction came from a log.
    notes : tuple of str
        What the design assumed or had to change.
    actuator_source : str
        "datasheet defaults" when the valve file gives no ``[actuator]`` keys (the DN100
        datasheet's nominal actuator), "valve file" (even where its values equal the
        defaults), or "commissioned" (identified J, B and drive lag; the datasheet's
        torque limit).
    path : str
        The valve file.
    """

    valve: str
    actuator: ValveActuator
    friction_source: str
    controller: SlidingModeController
    crossover: float
    phase_lag: float
    gain_margin: float
    phase_margin: float
    phase_crossover: float
    gain_crossover: float
    phi_star: float
    chattering: object
    torque_headroom: float
    friction_fit: FrictionLogFit | None = None
    notes: tuple = ()
    actuator_source: str = "datasheet defaults"
    path: str = field(default="", repr=False)

    @property
    def lam(self) -> float:
        """λ [1/s]."""
        return self.controller.lam

    @property
    def eta(self) -> float:
        """η [N·m]."""
        return self.controller.eta

    @property
    def phi(self) -> float:
        """φ [rad/s]."""
        return self.controller.phi

    @property
    def chatters(self) -> bool | None:
        """True if the describing function predicts a limit cycle at the designed φ (None
        if the design did not check)."""
        return None if self.chattering is None else bool(self.chattering.chatters)

    def loop(self):
        """L(s) of the designed loop at rest
        (:func:`~valvelib.analysis.describing.loop_transfer`) [1]."""
        return loop_transfer(self.actuator, self.controller)

    def plot(self):
        """Bode plot of the loop at rest with its margins
        (:func:`valvelib.plots.describing.plot_loop_margins`)."""
        return figure("plot_loop_margins", {f"SMC + LuGre, {self.valve}": self.loop()})

    def as_dict(self) -> dict:
        """JSON-able design [SI; margins in dB and degrees], the same keys for every valve
        (None where a number does not exist: no crossing, no limit cycle)."""
        c = self.controller
        ch = self.chattering
        return {
            "valve": self.valve,
            "path": self.path,
            "actuator_source": self.actuator_source,
            "actuator": {"inertia_kg_m2": self.actuator.inertia,
                         "damping_nm_s_per_rad": self.actuator.damping,
                         "torque_limit_nm": self.actuator.torque_limit,
                         "drive_time_constant_s": self.actuator.drive_time_constant},
            "friction_source": self.friction_source,
            "friction": self.actuator.friction.as_dict(),
            "friction_units": {"sigma0": "N·m/rad", "sigma1": "N·m·s/rad",
                               "sigma2": "N·m·s/rad", "fc": "N·m", "fs": "N·m", "vs": "rad/s"},
            "friction_fit": None if self.friction_fit is None else {
                "log": self.friction_fit.source, "stderr": dict(self.friction_fit.fit.stderr),
                "r_squared": self.friction_fit.fit.r_squared,
                "r_squared_dynamic": self.friction_fit.fit.r_squared_dynamic},
            "controller": {"lam_per_s": c.lam, "eta_nm": c.eta, "phi_rad_s": c.phi,
                           "kappa": c.kappa, "observer_gain_per_s": c.observer_gain,
                           "load_gain_nm_per_rad": c.load_gain, "ts_s": c.Ts,
                           "velocity_filter_cutoff_hz": c.velocity_filter_cutoff},
            "crossover_rad_s": self.crossover,
            "phase_lag_at_crossover_deg": self.phase_lag,
            "gain_margin_db": _number(self.gain_margin),
            "phase_margin_deg": _number(self.phase_margin),
            "phase_crossover_rad_s": _number(self.phase_crossover),
            "gain_crossover_rad_s": _number(self.gain_crossover),
            "phi_star_rad_s": self.phi_star,
            "phi_over_phi_star": self.phi / self.phi_star if self.phi_star > 0 else None,
            "chatters": self.chatters,
            "chattering_frequency_rad_s": None if ch is None else _number(ch.frequency),
            "chattering_amplitude_rad_s": None if ch is None else _number(ch.amplitude),
            "torque_headroom_nm": self.torque_headroom,
            "notes": list(self.notes),
        }

    def lines(self) -> list:
        """The design as printable lines (what ``valvelib design`` prints)."""
        c, a = self.controller, self.actuator
        f = a.friction
        ratio = (f"{self.phi / self.phi_star:.3g} × φ*" if self.phi_star > 0
                 else "no φ*: no crossing")
        ch = ("chattering not checked" if self.chattering is None else
              f"limit cycle predicted at {self.chattering.frequency:.4g} rad/s, amplitude "
              f"{self.chattering.amplitude:.3g} rad/s of s" if self.chatters
              else "no limit cycle predicted")
        src = {"log": "identified from the torque log",
               "datasheet": "datasheet torques, σ0, σ1, σ2, vs from typical ratios",
               "commissioned": "identified on the torque rig"}
        where = f" ({Path(self.path).name})" if self.path else ""
        out = [f"Position loop of {self.valve}{where}",
               f"  actuator ({self.actuator_source}): J = {a.inertia:.4g} kg·m², "
               f"B = {a.damping:.4g} N·m·s/rad, torque limit {a.torque_limit:.4g} N·m, "
               f"drive lag {a.drive_time_constant * 1e3:.3g} ms",
               f"  friction ({src[self.friction_source]}): Fs = {f.fs:.4g} N·m, "
               f"Fc = {f.fc:.4g} N·m, vs = {f.vs:.3g} rad/s, σ0 = {f.sigma0:.4g} N·m/rad, "
               f"σ1 = {f.sigma1:.4g} N·m·s/rad, σ2 = {f.sigma2:.4g} N·m·s/rad",
               "  sliding-mode controller (LuGre compensation, κ = "
               f"{c.kappa:g}, Ts = {c.Ts * 1e3:g} ms, velocity filter "
               f"{c.velocity_filter_cutoff:g} Hz):"]
        for sym, value, unit, why in (
                ("λ", c.lam, "1/s", f"velocity-loop crossover / {CROSSOVER_OVER_LAMBDA:.3g}"),
                ("η", c.eta, "N·m", f"{c.eta / f.fs:.3g} × Fs"),
                ("φ", c.phi, "rad/s", ratio),
                ("γ", c.load_gain, "N·m/rad",
                 f"load adaptation, {LOAD_GAIN_OVER_KD:.3g} 1/s × η/φ"),
                ("k", c.observer_gain, "1/s", "observer gain")):
            out.append(f"    {sym} = {f'{value:.4g} {unit}':<14} ({why})")
        out += [f"  velocity loop: (η/φ)/J = {self.crossover:.4g} rad/s, where drive lag, "
                f"filter and delay take {self.phase_lag:.3g}°",
                f"  at rest: gain margin {self.gain_margin:.3g} dB (at "
                f"{self.phase_crossover:.4g} rad/s), phase margin {self.phase_margin:.3g}° "
                f"(at {self.gain_crossover:.4g} rad/s)",
                f"  boundary layer: φ* = {self.phi_star:.3g} rad/s; {ch}",
                f"  torque: limit − (η + Fs) = {self.torque_headroom:.4g} N·m"]
        out += [f"  note: {n}" for n in self.notes]
        return out


def _number(x):
    """A finite float, or None (JSON has no NaN or inf)."""
    return float(x) if np.isfinite(x) else None


def design_position_controller(model: ValveActuator, *, Ts: float = _default("Ts"),
                               velocity_filter_cutoff: float = _default("velocity_filter_cutoff"),
                               name: str = "commissioned valve",
                               friction_source: str = "commissioned",
                               actuator_source: str = "commissioned", friction_fit=None,
                               notes=(), path: str = "",
                               check_chattering: bool = True) -> PositionLoopDesign:
    """Choose the SMC's λ, η, φ for an actuator model by the rules, and check them.

    Rules 1-5 of the module docstring applied to ``model`` alone (its J, drive lag,
    friction and torque limit): a commissioned model (identified J, T_d and LuGre, the
    datasheet's torque limit, :func:`valvelib.sim.commissioning.commission_valve`) or a
    valve file's (:func:`design_position_loop`).

    Parameters
    ----------
    model : ValveActuator
        The design model; its friction must offer the LuGre observer terms (its
        compensation) [SI].
    Ts : float
        Controller sample time, > 0 [s].
    velocity_filter_cutoff : float
        Cut-off of the controller's velocity filter, below 1/(2·Ts) [Hz].
    name : str
        The valve's name.
    friction_source, actuator_source : str
        Where the friction and the actuator came from (see :class:`PositionLoopDesign`).
    friction_fit : FrictionLogFit, optional
        The identification the friction came from, when from a log.
    notes : sequence of str
        What the model assumed; the design adds what it had to change.
    path : str
        The valve file, if any.
    check_chattering : bool
        Run the describing-function check of the designed φ (two thirds of the design's
        time; φ >= 5·φ* holds without it).

    Returns
    -------
    PositionLoopDesign

    Examples
    --------
    >>> from valvelib.models.friction import LuGre
    >>> m = ValveActuator(friction=LuGre(3e4, 70.0, 6.0, 30.0, 42.0, 0.02),
    ...                   drive_time_constant=6e-3)      # a slower drive
    >>> d = design_position_controller(m)
    >>> d.lam, d.eta, d.phi, round(d.gain_margin, 1), d.phi >= 5 * d.phi_star
    (17.9, 60.0, 5.03, 6.4, True)
    """
    if not isinstance(model, ValveActuator):
        raise TypeError("model must be a valvelib.ValveActuator (e.g. a commissioned model)")
    if model.friction.observer_terms() is None:
        raise TypeError("model.friction must offer LuGre observer terms (the compensation "
                        "needs them)")
    notes = list(notes)
    breakaway = float(model.friction.breakaway_torque())
    crossover = velocity_loop_crossover(model.drive_time_constant, velocity_filter_cutoff, Ts)
    eta = _significant(ETA_OVER_BREAKAWAY * breakaway)
    lam = _significant(crossover / CROSSOVER_OVER_LAMBDA)
    phi = _significant(eta / (crossover * model.inertia))

    def build(phi_, lam_):
        kd = eta / phi_
        return SlidingModeController(lam=lam_, eta=eta, phi=phi_, Ts=Ts,
                                     velocity_filter_cutoff=velocity_filter_cutoff,
                                     load_gain=_significant(LOAD_GAIN_OVER_KD * kd),
                                     model=model)

    smc = build(phi, lam)
    phi_star = critical_boundary_layer(model, smc)
    widened = False
    for _ in range(30):
        if phi >= PHI_OVER_CRITICAL * phi_star:
            break
        widened = True
        phi = _significant(PHI_OVER_CRITICAL * phi_star * 1.02)
        lam = _significant(eta / (phi * model.inertia) / CROSSOVER_OVER_LAMBDA)
        smc = build(phi, lam)
        phi_star = critical_boundary_layer(model, smc)
    if widened:
        notes.append(f"φ widened to {PHI_OVER_CRITICAL:g}·φ*: the crossover is lowered to "
                     f"{eta / (phi * model.inertia):.4g} rad/s")
    crossover = eta / (phi * model.inertia)
    lag = math.degrees(_phase_lag(crossover, model.drive_time_constant,
                                  smc.filter_time_constant, Ts))
    gm_db, pm, wpc, wgc = margins_at_rest(model, smc)
    chattering = predict_chattering(model, smc) if check_chattering else None
    headroom = model.torque_limit - (eta + breakaway)
    if headroom < 0:
        notes.append(f"η + Fs = {eta + breakaway:.4g} N·m exceeds the drive's torque limit "
                     f"{model.torque_limit:.4g} N·m: the switching torque saturates at "
                     "break-away")
    if chattering is not None and chattering.chatters:
        notes.append("the describing function predicts chattering at this φ")
    return PositionLoopDesign(
        valve=name, actuator=model, friction_source=friction_source, controller=smc,
        crossover=crossover, phase_lag=lag, gain_margin=gm_db, phase_margin=pm,
        phase_crossover=wpc, gain_crossover=wgc, phi_star=phi_star, chattering=chattering,
        torque_headroom=headroom, friction_fit=friction_fit, notes=tuple(notes),
        actuator_source=actuator_source, path=path)


def design_position_loop(valve: ValveSpec, *, Ts: float = _default("Ts"),
                         velocity_filter_cutoff: float = _default("velocity_filter_cutoff")
                         ) -> PositionLoopDesign:
    """Choose the SMC's λ, η, φ for a valve file's actuator and friction, and check them.

    The valve file's ``[actuator]`` (its defaults: the DN100 datasheet's nominal values)
    and its friction (identified from ``[friction].log``, or :func:`datasheet_lugre` of
    its datasheet torques) make the model of :func:`design_position_controller`.

    Parameters
    ----------
    valve : ValveSpec
        The valve file (:func:`valvelib.io.valve_file.load_valve`): its ``[actuator]``
        (or the datasheet's defaults) and its ``[friction]`` (a torque log, or the
        datasheet torques).
    Ts : float
        Controller sample time, > 0 [s].
    velocity_filter_cutoff : float
        Cut-off of the controller's velocity filter, below 1/(2·Ts) [Hz].

    Returns
    -------
    PositionLoopDesign

    Raises
    ------
    ValueError
        A torque log that cannot be read or identified (its message names the file), or
        a parameter out of range.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from valvelib.io.valve_file import load_valve
    >>> f = pathlib.Path(tempfile.mkdtemp()) / "v.toml"   # the datasheet's defaults
    >>> _ = f.write_text('name = "demo"\\n[cv]\\nmodel = "logistic"\\na = 767.25\\n'
    ...                  'b = 766.38\\nx0 = 68.75\\np = 2.67\\n[fluid]\\ntemperature_c = 20\\n')
    >>> d = design_position_loop(load_valve(f))
    >>> d.lam, d.eta, d.phi, d.friction_source, round(d.gain_margin, 1)
    (25.4, 64.3, 3.92, 'datasheet', 6.8)
    """
    if not isinstance(valve, ValveSpec):
        raise TypeError("valve must be a ValveSpec (from valvelib.load_valve)")
    act_kw = valve.actuator_params()
    default_actuator = not valve.actuator_keys  # no [actuator] keys in the file
    notes = []
    fp = valve.friction_params()
    fit = None
    if fp["log"] is not None:
        from ..io.csv_readers import CsvFormatError

        try:
            log = read_torque_log(fp["log"])
        except CsvFormatError as exc:
            raise ValueError(f"[friction].log: {exc}") from None
        try:
            fit = identify_friction_log(log.time, log.angle, log.torque,
                                        torque_bandwidth=fp["torque_bandwidth"],
                                        source=log.label)
        except ValueError as exc:
            raise ValueError(f"[friction].log: {fp['log']}: {exc}") from None
        lugre, source = fit.lugre, "log"
    else:
        lugre = datasheet_lugre(fp["fs"], fp["fc"], act_kw["inertia"], act_kw["disk_diameter"])
        source = "datasheet"
        notes.append("no [friction].log: the friction is the datasheet's break-away and "
                     "running torques with σ0, σ1, σ2 and vs from typical ratios, not this "
                     "valve's; identify it from a torque log (valvelib identify-friction) "
                     "before trusting the margins")
    if default_actuator:
        notes.append("the actuator (J, B, torque limit, drive lag) is the DN100 datasheet's "
                     "nominal one: the valve file gives no other values")
    return design_position_controller(
        ValveActuator(friction=lugre, **act_kw), Ts=Ts,
        velocity_filter_cutoff=velocity_filter_cutoff, name=valve.name,
        friction_source=source,
        actuator_source="datasheet defaults" if default_actuator else "valve file",
        friction_fit=fit, notes=notes, path=str(valve.path))
