"""The virtual pipe loop: pump, pipes, the DN100 butterfly valve, its instruments (paper Sec. 4).

A closed, horizontal water loop stands in for the paper's flow-control experiment::

    expansion tank (static pressure p_s)
        │
        ▼
    pump ──► upstream pipe (L_u, K_u) ──► [p1] ─ butterfly valve ─ [p2] ──► downstream pipe
    ▲                                            (true Cv, disk          (L_d, K_d) ──┐
    │                                             on the actuator)         [flow meter]│
    └──────────────────────────── back to the tank ◄──────────────────────────────────┘

Physics (SI, gauge pressures relative to the atmosphere; absolute = gauge + ``p_atm``):

* **pump**: head curve obeying the affinity laws, H(Q, s) = H₀·s² − k_p·Q·|Q| [m], with
  s = n/n_rated the speed input (disturbances); its pressure rise is ρ·g·H;
* **pipes**: Darcy-Weisbach, Δp = (f·L/D + K)·ρ·Q·|Q|/(2A²), with the friction factor f
  of the Swamee-Jain explicit approximation of Colebrook (checked against
  ``fluids.friction_factor`` in the tests; laminar 64/Re below Re = 2000, blended
  linearly up to 4000) and K the minor losses (bends, tee, strainer, entry/exit);
* **valve**: its TRUE characteristic (by default the paper's Eq. 2,
  :data:`valvelib.models.logistic.PAPER_CV`,
  optionally scaled by ``cv_scale`` for another vendor) with Eq. 1 read as the valve's law,
  Δp = G·(Q/(N·Cv))², N = GPM/√psi. Beyond the IEC 60534-2-1 choked limit
  Δp_ch = F_L²(p1 − F_F·p_v) the flow no longer grows with Δp: the valve law becomes
  Δp = Δp_ch·(Q/Q_ch)^20, a stiff but continuous approximation of the choked plateau;
* **water column**: the water in the pipes is one incompressible column of inertance
  M = ρ(L_u + L_d)/A, so M·dQ/dt = ρgH − Δp_u − Δp_v − Δp_d and the flow has transients
  (time constant ~0.5 s at mid range, a few ms with the valve nearly shut);
* **return**: the downstream pipe discharges into a tank ``static_lift`` [Pa] above the
  suction pressure (0 by default: one common tank); with a lift, a tripped pump lets the
  water flow back through the valve (reverse flow, negative Δp);
* **pressure taps**: p1 = p_s + ρgH − Δp_u − M_u·dQ/dt, p2 = p_s + p_lift + Δp_d + M_d·dQ/dt,
  so that p1 − p2 is exactly the valve's Δp.

Instruments (see :mod:`valvelib.models.instruments`): one Sensys PSH-class pressure meter
upstream and one downstream of the valve (0-500 kPa gauge, ±0.25 % of span, 100 Pa
noise, 16 bit, 1 kHz) and a Euromag MC308C-class flow meter (±0.4 % of reading,
10 Hz) used ONLY to verify the prediction. Each unit's calibration error is drawn
from the seeded generator (:meth:`PipeLoop.calibrate_instruments`).

Default loop (documented design): DN100 steel pipe (roughness 45 µm), 40 m upstream
(K = 4) and 60 m downstream (K = 6) of the valve, pump with 18 m shut-off head and
14.5 m at 0.025 m³/s (90 m³/h), tank pressurised to 250 kPa gauge, water at 20 °C.
With the valve fully open the loop passes ~0.025 m³/s with ~1.8 kPa across the
valve; with the valve nearly shut the valve takes the whole ~176 kPa of the pump.
Choking is outside the normal range at 250 kPa static pressure; lower it, or heat
the water, and the valve cavitates at small openings (a fault scenario).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit
from scipy.optimize import brentq

from ..core.blocks import Block, fields
from ..core.tables import cubic_table, table_inverse, table_value
from ..core.validate import check_in_range, check_nonnegative, check_positive
from ..models.cv import (
    P_ATM,
    WATER_PC,
    as_characteristic,
    choke_dp,
    critical_pressure_ratio,
    cv_table,
    eq4_flow,
    valve_dp,
)
from ..models.instruments import Instrument, flow_meter, pressure_meter
from ..models.pipe import GRAVITY, friction_factor_sj, pump_dp
from ..models.water import water_properties
from .dn100 import TRUE_FL_TABLE, true_characteristic

__all__ = [
    "PipeLoop",
    "PIPE_LOOP_PARAMETERS",
    "SteadyState",
    "RigInstruments",
    "Survey",
    "true_cv",
    "valve_law_dp",
    "loop_state",
    "hydraulic_step",
    "column_terms",
    "loop_state_at",
    "hydraulic_step_at",
]

#: Parameter record of the loop's kernels (``PipeLoop.params()``).
PIPE_LOOP_PARAMETERS = Block("PipeLoop parameters", fields("""
    rho       kg/m³      water density
    sg        1          specific gravity G
    mu        Pa·s       dynamic viscosity
    pv_ff     Pa         F_F·p_v of the water
    patm      Pa         atmospheric pressure
    pstatic   Pa         gauge pressure of the expansion tank
    h0        m          pump shut-off head at rated speed
    kp        m/(m³/s)²  pump head coefficient
    d         m          pipe inner diameter
    rough     m          wall roughness
    lu        m          upstream pipe length
    ku        1          upstream minor-loss coefficient
    ld        m          downstream pipe length
    kd        1          downstream minor-loss coefficient
    cv_scale  1          multiplier of the valve's true Cv
    lift      Pa         return-tank pressure above the suction tank
"""))

_CHOKE_EXPONENT = 20.0


# --------------------------------------------------------------------------- kernels
@njit(cache=True)
def true_cv(opening, r, tab):
    """True Cv of the rig's valve at ``opening`` [%]: cv_scale · characteristic [US Cv].

    ``tab`` is the true characteristic's kernel table (``PipeLoop.cv_table()``).
    """
    x = min(max(opening, 0.0), 100.0)
    return r[0].cv_scale * table_value(tab, x)


@njit(cache=True, inline="always")
def valve_law_dp(q, cv, fl, p1_abs, r):
    """Pressure drop across the valve at flow q [Pa]: Eq. 1 as the valve's law, choked beyond IEC.

    Δp = G (Q/(N Cv))² up to Δp_ch = F_L² (p1 − F_F p_v); above it Δp = Δp_ch (Q/Q_ch)^20.
    ``fl`` is the valve's F_L at its present opening.
    """
    c = r[0]
    cv = max(cv, 1e-9)
    qa = abs(q)
    dp = valve_dp(qa, cv, c.sg)
    dp_ch = max(choke_dp(p1_abs, c.pv_ff, fl), fl * fl)
    if dp > dp_ch:
        q_ch = eq4_flow(cv, dp_ch, c.sg)
        dp = dp_ch * (qa / q_ch) ** _CHOKE_EXPONENT
    return dp if q >= 0.0 else -dp


@njit(cache=True)
def column_terms(q, speed, r):
    """(pump rise, upstream pipe loss, downstream pipe loss) [Pa] at flow q [m³/s] and
    relative pump speed ``speed`` [-]: the loop's terms that do not depend on the valve.

    One evaluation serves :func:`loop_state_at` and :func:`hydraulic_step_at` of the same
    flow (the engines' period: the tap pressures, then the column's step).
    """
    c = r[0]
    area = 0.25 * math.pi * c.d ** 2
    rise = pump_dp(q, speed, c.h0, c.kp, c.rho)
    # both pipe sections share diameter, velocity and so the friction factor
    d = c.d
    v = q / area
    fric = friction_factor_sj(c.rho * abs(v) * d / c.mu, c.rough / d)
    dyn = 0.5 * c.rho * v * abs(v)
    loss_u = (fric * c.lu / d + c.ku) * dyn
    loss_d = (fric * c.ld / d + c.kd) * dyn
    return rise, loss_u, loss_d


@njit(cache=True, inline="always")
def _loop_terms(q, cv, fl, column, r):
    """(f, p1, p2, dp_valve, p1_abs_static, df/dq) of the loop at flow q with its
    :func:`column_terms` ``column`` (see loop_state)."""
    c = r[0]
    area = 0.25 * math.pi * c.d ** 2
    m_u = c.rho * c.lu / area
    m_d = c.rho * c.ld / area
    rise, loss_u, loss_d = column
    p1_static = c.pstatic + rise - loss_u
    dpv = valve_law_dp(q, cv, fl, p1_static + c.patm, r)
    f = rise - loss_u - dpv - loss_d - c.lift
    qdot = f / (m_u + m_d)
    p1 = p1_static - m_u * qdot
    p2 = c.pstatic + c.lift + loss_d + m_d * qdot
    # slope of f: every term is ~c·q|q| (2c|q|), the choked valve ~q^20
    qa = max(abs(q), 1e-9)
    dp_ch = max(choke_dp(p1_static + c.patm, c.pv_ff, fl), fl * fl)
    kv = _CHOKE_EXPONENT if abs(dpv) > dp_ch * (1.0 + 1e-12) else 2.0
    slope = -(2.0 * c.rho * GRAVITY * c.kp * qa
              + 2.0 * (abs(loss_u) + abs(loss_d)) / qa + kv * abs(dpv) / qa)
    return f, p1, p2, dpv, p1_static + c.patm, slope


@njit(cache=True)
def loop_state_at(q, cv, fl, column, r):
    """:func:`loop_state` with the loop's :func:`column_terms` at q given."""
    f, p1, p2, dpv, p1a, _ = _loop_terms(q, cv, fl, column, r)
    return f, p1, p2, dpv, p1a


@njit(cache=True)
def loop_state(q, cv, fl, speed, r):
    """Instantaneous state of the loop at flow q, the valve at ``cv`` and ``fl`` (its Cv
    and F_L at the present opening) and the pump at relative speed ``speed``.

    Returns
    -------
    (f, p1, p2, dp_valve, p1_abs_static)
        f = M·dQ/dt, the net driving pressure of the water column [Pa]; the gauge
        pressures at the taps p1, p2 [Pa] (inertia included); the valve's Δp [Pa];
        the absolute upstream pressure without the inertial term, used for the
        choked limit [Pa].
    """
    return loop_state_at(q, cv, fl, column_terms(q, speed, r), r)


@njit(cache=True)
def hydraulic_step_at(q, cv, fl, column, h, r):
    """:func:`hydraulic_step` with the loop's :func:`column_terms` at q given."""
    c = r[0]
    area = 0.25 * math.pi * c.d ** 2
    m = c.rho * (c.lu + c.ld) / area
    f0, _, _, _, _, dfdq = _loop_terms(q, cv, fl, column, r)
    return q + h * f0 / (m - h * dfdq)


@njit(cache=True)
def hydraulic_step(q, cv, fl, speed, h, r):
    """Advance the water column by h [s]: linearly implicit Euler, q_new = q + h·f/(M − h·f').

    f' is the analytic slope of the loop's quadratic resistances (pump, pipes, valve;
    the choked valve's steep law included), so the step is unconditionally stable for the
    loop's monotone resistance, also with the valve nearly shut where the column's time
    constant falls to milliseconds. Returns the new flow [m³/s].
    """
    return hydraulic_step_at(q, cv, fl, column_terms(q, speed, r), h, r)


# --------------------------------------------------------------------------- public face
@dataclass(frozen=True)
class SteadyState:
    """Steady operating point of the loop (from :meth:`PipeLoop.steady_state`).

    Parameters
    ----------
    opening : float
        Valve opening [% of travel].
    speed : float
        Relative pump speed [-].
    q : float
        Flow [m³/s].
    p1, p2 : float
        Gauge pressures upstream and downstream of the valve [Pa].
    dp : float
        Pressure drop across the valve [Pa].
    cv : float
        True Cv of the valve at this opening [US Cv].
    choked : bool
        True if the valve is beyond the IEC 60534-2-1 choked limit.
    """

    opening: float
    speed: float
    q: float
    p1: float
    p2: float
    dp: float
    cv: float
    choked: bool


@dataclass(frozen=True)
class RigInstruments:
    """The loop's instruments as built (calibrated units).

    Parameters
    ----------
    p1, p2 : Instrument
        Pressure meters upstream and downstream of the valve [Pa gauge].
    flow : Instrument
        Flow meter (verification only) [m³/s].
    """

    p1: Instrument
    p2: Instrument
    flow: Instrument


@dataclass(frozen=True)
class Survey:
    """What the loop's pressure meters read during a commissioning survey (readings only).

    Parameters
    ----------
    static_p1, static_p2 : float
        Mean readings of the two meters with the pump stopped [Pa] (the differential zero
        is their difference).
    p1, p2 : numpy.ndarray
        Mean readings at each surveyed disk position, pump at rated speed [Pa].
    flow : numpy.ndarray or None
        Mean readings of a temporary (clamp-on) flow meter there [m³/s], if one was used.
    """

    static_p1: float
    static_p2: float
    p1: np.ndarray
    p2: np.ndarray
    flow: np.ndarray | None = None


@dataclass(frozen=True)
class PipeLoop:
    """The virtual pipe loop (see the module docstring for the model and the defaults).

    Parameters
    ----------
    temperature : float
        Water temperature [K] (273.15-373.15); gives ρ, G, μ and p_v (:mod:`valvelib.models.water`).
    static_pressure : float
        Gauge pressure of the expansion tank at the pump suction [Pa], >= 0.
    atmospheric_pressure : float
        Ambient pressure [Pa], > 0 (gauge-to-absolute offset for the choked limit).
    pump_shutoff_head : float
        H₀, pump head at zero flow and rated speed [m], > 0.
    pump_head_coefficient : float
        k_p of H = H₀s² − k_p·Q|Q| [m/(m³/s)²], >= 0.
    pipe_diameter : float
        Inner diameter of the pipe [m], > 0 (DN100: 0.1 m).
    roughness : float
        Absolute wall roughness [m], >= 0 (commercial steel 45 µm).
    upstream_length, downstream_length : float
        Pipe length between pump and valve / valve and tank [m], > 0.
    upstream_k, downstream_k : float
        Minor-loss coefficients of those sections [-], >= 0.
    valve_cv : CvCharacteristic
        The valve's true characteristic [US Cv]: any
        :class:`~valvelib.models.cv.CvCharacteristic` (default the virtual DN100 valve's,
        :func:`valvelib.rigs.dn100.true_characteristic`).
    cv_scale : float
        Multiplier of the true Cv [-] (a valve of another vendor: 0.9-1.1), > 0.
    fl : float or tuple
        Liquid pressure-recovery factor of the valve [-], in (0, 1]: one value, or a table
        (openings [%], values) interpolated by PCHIP (default the virtual DN100 valve's,
        :data:`valvelib.rigs.dn100.TRUE_FL_TABLE`: F_L falls as the disk opens).
    static_lift : float
        Pressure of the return tank above the suction tank [Pa], >= 0.
    pressure : Instrument
        Model of the two pressure meters (gauge) [Pa].
    flow : Instrument
        Model of the verification flow meter [m³/s].

    Examples
    --------
    >>> loop = PipeLoop()
    >>> op = loop.steady_state(50.0)
    >>> round(op.q * 3600, 1), round(op.dp / 1e3, 1)   # m³/h, kPa
    (85.1, 18.7)
    """

    temperature: float = 293.15
    static_pressure: float = 250e3
    atmospheric_pressure: float = P_ATM
    pump_shutoff_head: float = 18.0
    pump_head_coefficient: float = 5600.0
    pipe_diameter: float = 0.1
    roughness: float = 4.5e-5
    upstream_length: float = 40.0
    upstream_k: float = 4.0
    downstream_length: float = 60.0
    downstream_k: float = 6.0
    valve_cv: object = field(default_factory=true_characteristic)
    cv_scale: float = 1.0
    fl: object = TRUE_FL_TABLE
    static_lift: float = 0.0
    pressure: Instrument = field(default_factory=pressure_meter)
    flow: Instrument = field(default_factory=flow_meter)

    def __post_init__(self):
        check_in_range(self.temperature, "temperature", 273.15, 373.15, "K")
        check_nonnegative(self.static_pressure, "static_pressure", "Pa")
        check_positive(self.atmospheric_pressure, "atmospheric_pressure", "Pa")
        check_positive(self.pump_shutoff_head, "pump_shutoff_head", "m")
        check_nonnegative(self.pump_head_coefficient, "pump_head_coefficient", "m/(m³/s)²")
        check_positive(self.pipe_diameter, "pipe_diameter", "m")
        check_nonnegative(self.roughness, "roughness", "m")
        check_positive(self.upstream_length, "upstream_length", "m")
        check_positive(self.downstream_length, "downstream_length", "m")
        check_nonnegative(self.upstream_k, "upstream_k")
        check_nonnegative(self.downstream_k, "downstream_k")
        object.__setattr__(self, "valve_cv", as_characteristic(self.valve_cv, "valve_cv"))
        check_positive(self.cv_scale, "cv_scale")
        if np.ndim(self.fl) == 0:
            object.__setattr__(self, "fl", float(check_in_range(self.fl, "fl", 1e-6, 1.0)))
        else:
            try:
                xs, vs = (tuple(float(v) for v in np.ravel(a)) for a in self.fl)
            except (TypeError, ValueError):
                raise ValueError("fl must be a value in (0, 1] or a table (openings [%], "
                                 "values)") from None
            check_in_range(xs, "fl openings", 0.0, 100.0, "%")
            check_in_range(vs, "fl", 1e-6, 1.0)
            object.__setattr__(self, "fl", (xs, vs))
        check_nonnegative(self.static_lift, "static_lift", "Pa")
        for name in ("pressure", "flow"):
            if not isinstance(getattr(self, name), Instrument):
                raise TypeError(f"{name} must be an Instrument")

    # ----------------------------------------------------------------- derived
    @property
    def water(self):
        """:class:`valvelib.models.water.WaterProperties` at the loop's temperature."""
        return water_properties(self.temperature)

    @property
    def area(self) -> float:
        """Flow area of the pipe [m²]."""
        return 0.25 * math.pi * self.pipe_diameter**2

    @property
    def inertance(self) -> float:
        """Inertance of the water column ρ·(L_u + L_d)/A [Pa·s²/m³]."""
        return self.water.density * (self.upstream_length + self.downstream_length) / self.area

    def params(self) -> np.ndarray:
        """The kernels' :data:`PIPE_LOOP_PARAMETERS` record [SI]."""
        w = self.water
        return PIPE_LOOP_PARAMETERS.pack(
            rho=w.density, sg=w.specific_gravity, mu=w.viscosity,
            pv_ff=critical_pressure_ratio(w.vapour_pressure, WATER_PC) * w.vapour_pressure,
            patm=self.atmospheric_pressure, pstatic=self.static_pressure,
            h0=self.pump_shutoff_head, kp=self.pump_head_coefficient, d=self.pipe_diameter,
            rough=self.roughness, lu=self.upstream_length, ku=self.upstream_k,
            ld=self.downstream_length, kd=self.downstream_k, cv_scale=self.cv_scale,
            lift=self.static_lift)

    def cv_table(self) -> np.ndarray:
        """Kernel table of the valve's true characteristic (without ``cv_scale``)."""
        return cv_table(self.valve_cv)

    def fl_table(self) -> np.ndarray:
        """Kernel table of F_L over opening [%, -] (a constant F_L: two equal nodes)."""
        if isinstance(self.fl, float):
            return cubic_table([0.0, 100.0], [self.fl, self.fl], [0.0, 0.0])
        return cubic_table(*self.fl)

    def fl_at(self, opening) -> float:
        """F_L of the valve at ``opening`` [%] [-]."""
        x = float(check_in_range(opening, "opening", 0.0, 100.0, "%"))
        return float(table_value(self.fl_table(), x))

    # ----------------------------------------------------------------- steady state
    def steady_state(self, opening: float, speed: float = 1.0) -> SteadyState:
        """Steady operating point with the valve at ``opening`` and the pump at ``speed``.

        Solves ρgH(Q, s) − Δp_u(Q) − Δp_v(Q) − Δp_d(Q) = 0 for Q (Brent's method).

        Parameters
        ----------
        opening : float
            Valve opening [% of travel], 0-100.
        speed : float
            Relative pump speed n/n_rated [-], 0-1.5.

        Returns
        -------
        SteadyState
        """
        x = float(check_in_range(opening, "opening", 0.0, 100.0, "%"))
        s = float(check_in_range(speed, "speed", 0.0, 1.5))
        p = self.params()
        cv = float(self.cv_scale * self.valve_cv.cv(x))
        fl = self.fl_at(x)

        def resid(qq):
            return loop_state(qq, cv, fl, s, p)[0]

        if resid(0.0) == 0.0:
            q = 0.0
        else:
            q_hi = 1e-3
            while resid(q_hi) > 0.0 or resid(-q_hi) < 0.0:
                q_hi *= 2.0
                if q_hi > 100.0:
                    raise ValueError("no steady state: the loop's resistance does not balance")
            q = brentq(resid, -q_hi, q_hi, xtol=1e-14, rtol=1e-12)
        _, p1, p2, dpv, p1_abs = loop_state(q, cv, fl, s, p)
        c = p[0]
        dp_ch = max(float(choke_dp(p1_abs, c["pv_ff"], fl)), fl**2)
        choked = bool(valve_dp(abs(q), max(cv, 1e-9), c["sg"]) > dp_ch * (1 + 1e-9))
        return SteadyState(x, s, float(q), float(p1), float(p2), float(dpv), cv, choked)

    def nlsys(self, name: str = "pipe_loop"):
        """The water column as a python-control ``NonlinearIOSystem``.

        Inputs ``['cv', 'speed']`` (the valve's true Cv [US Cv], relative pump speed [-]),
        state ``['q']`` [m³/s], outputs ``['q', 'p1', 'p2', 'dp']`` [m³/s, Pa, Pa, Pa]:
        M·dQ/dt = ρgH(Q, s) − Δp_u − Δp_v − Δp_d − p_lift (the kernels of this module), with
        F_L at the opening where the characteristic passes the input Cv.
        Works with ``ct.find_operating_point`` and ``ct.linearize`` (the column's time
        constant at an operating point is −1/pole).

        Examples
        --------
        >>> import control as ct
        >>> loop = PipeLoop()
        >>> sys = loop.nlsys()
        >>> op = ct.find_operating_point(sys, [0.02], [loop.valve_cv.cv(50.0), 1.0])
        >>> bool(abs(op.states[0] - loop.steady_state(50.0).q) < 1e-9)
        True
        """
        import control as ct

        p = self.params()
        m = self.inertance
        tab, fl_tab = self.cv_table(), self.fl_table()
        lo, hi = tab[1, 0] * self.cv_scale, tab[1, -1] * self.cv_scale

        def fl(cv):
            c = min(max(cv, lo), hi) / self.cv_scale
            return table_value(fl_tab, table_inverse(tab, c))

        def updfcn(t, x, u, params):
            return np.array([loop_state(float(x[0]), float(u[0]), fl(float(u[0])), float(u[1]),
                                        p)[0] / m])

        def outfcn(t, x, u, params):
            _, p1, p2, dpv, _ = loop_state(float(x[0]), float(u[0]), fl(float(u[0])),
                                           float(u[1]), p)
            return np.array([x[0], p1, p2, dpv])

        return ct.nlsys(updfcn, outfcn, inputs=["cv", "speed"], states=["q"],
                        outputs=["q", "p1", "p2", "dp"], name=name)

    def full_scale_flow(self, speed: float = 1.0) -> float:
        """Flow with the valve fully open, the top of the loop's range [m³/s]."""
        return self.steady_state(100.0, speed).q

    # ----------------------------------------------------------------- instruments
    def calibrate_instruments(self, rng: np.random.Generator) -> RigInstruments:
        """Build this loop's instruments: draw each unit's calibration error (p1, p2, flow).

        Parameters
        ----------
        rng : numpy.random.Generator
            Seeded generator.
        """
        return RigInstruments(
            p1=self.pressure.calibrate(rng),
            p2=self.pressure.calibrate(rng),
            flow=self.flow.calibrate(rng),
        )

    def survey(self, instruments: RigInstruments, openings, rng: np.random.Generator,
               averaging_time: float = 1.0, flow_meter: Instrument | None = None) -> Survey:
        """Read the pressure meters for commissioning: pump stopped, then with the disk at
        each of ``openings`` (the disk's TRUE positions, where the position loop put it).

        Parameters
        ----------
        instruments : RigInstruments
            The calibrated meters.
        openings : sequence of float
            True disk openings of the survey [%], at least 2.
        rng : numpy.random.Generator
            Seeded generator for the meter noise.
        averaging_time : float
            Averaging window per point [s], > 0.
        flow_meter : Instrument, optional
            A temporary flow meter (e.g. :func:`clamp_on_flow_meter`) strapped to the pipe
            for the survey; this unit's calibration error is drawn from ``rng``.

        Returns
        -------
        Survey
            Mean readings only (and the temporary meter's, if any): no true Cv.
        """
        check_positive(averaging_time, "averaging_time", "s")
        xs = np.atleast_1d(check_in_range(openings, "openings", 0.0, 100.0, "%")).astype(float)
        if xs.size < 2:
            raise ValueError("openings must hold at least 2 openings")
        n = max(1, int(round(averaging_time * self.pressure.sample_rate)))
        static = np.full(n, self.static_pressure)
        s1 = float(np.mean(instruments.p1.read(static, rng)))
        s2 = float(np.mean(instruments.p2.read(static, rng)))
        fm = None
        if flow_meter is not None:
            if not isinstance(flow_meter, Instrument):
                raise TypeError("flow_meter must be a valvelib Instrument")
            fm = flow_meter.calibrate(rng)
            n_q = max(1, int(round(averaging_time * flow_meter.sample_rate)))
        p1m, p2m, qm = [], [], []
        for x in xs:
            op = self.steady_state(float(x))
            p1m.append(float(np.mean(instruments.p1.read(np.full(n, op.p1), rng))))
            p2m.append(float(np.mean(instruments.p2.read(np.full(n, op.p2), rng))))
            if fm is not None:
                qm.append(float(np.mean(fm.read(np.full(n_q, op.q), rng))))
        return Survey(s1, s2, np.asarray(p1m), np.asarray(p2m),
                      np.asarray(qm) if fm is not None else None)
