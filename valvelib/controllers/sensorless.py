"""Flow control without a flow meter: the sensorless flow controller (Section 4, Eqs. 1, 2, 4).

:class:`SensorlessFlowController` sets the flow through the valve from two pressure
meters and the valve's fitted flow characteristic alone. Its inputs are, by
construction, only

* the flow set point Q_ref [m³/s],
* the measured gauge pressures p1 (upstream) and p2 (downstream) of the valve [Pa],
* the measured disk angle θ_m [rad];

there is no flow-meter argument anywhere, and as a
:class:`~valvelib.controllers.flow.FlowController` it declares only these instruments
(``instruments = ("p1", "p2", "theta")``), so the flow-loop engine hands it NaN for the
flow meter.

The control law: the water column, inverted
-------------------------------------------
The flow through the loop is a column of water of inertance M [Pa·s²/m³] driven by the
pump and braked by the pipes and the valve,

.. math::

    M\\,\\frac{dQ}{dt} = A - B\\,Q^2 - \\Delta p_v ,

with A the Δp the loop leaves at zero flow (pump head, tracked on line), B the system
slope (commissioning) and Δp_v the valve's pressure drop, set by its Cv through Eq. 1.
Eq. 4 gives the flow at every sample, so the valve can be made to take exactly the Δp
that moves the flow towards its set point with the time constant T_c
(``closed_loop_time``):

.. math::

    \\Delta p_v^* = \\hat A - B\\,\\hat Q^2 - \\hat M\\,\\frac{Q_{ref} - \\hat Q}{T_c},
    \\qquad C_v^* = \\frac{\\hat Q}{N}\\sqrt{G/\\Delta p_v^*}\\quad\\text{(Eq. 1)} .

Each sample (period ``sample_time``):

1. Δp = p1 − p2 − Δp₀ (Δp₀ the differential zero from commissioning); the flow of the
   sample, Eq. 4 at the measured opening x_m = 100·θ_m/θ_full with the FITTED
   characteristic Ĉv (Eq. 2 or any :class:`~valvelib.models.cv.CvCharacteristic`),
   Q̂ = N·Ĉv(x_m)·√(Δp/G), low-passed with ``dp_filter_time`` (the opening and Δp of the
   same sample: while the disk moves Δp jumps and Q̂ does not, the column's inertia
   holds the flow);
2. the column's acceleration d = s/(T_f·s + 1)·Q̂ and y = 1/(T_f·s + 1)·(Δp + B·Q̂²)
   (``acceleration_filter_time`` T_f), so that y = A − M·d holds in transients too;
3. A tracked on line, the low-pass (``head_filter_time``) of y + M̂·d: it follows the
   pump at once (a speed change shows as an acceleration), and it is the law's
   integral action, since at rest it equals Δp + B·Q̂² and the law's fixed point is
   Q̂ = Q_ref exactly (no integrator to wind up: A is a physical estimate, true also
   while the valve saturates);
4. the inertance M̂: a prior (``inertance``, or the upper estimate
   :func:`valvelib.models.pipe.column_inertance_bound` of B and the line size, which
   errs on the safe, slower side), then identified on the controller's own moves: for
   ``identification_time`` after each set-point change d is regressed on y
   (slope −1/M); an estimate is taken if y varied by more than
   ``identification_threshold`` RMS and the regression's r² is at least
   ``identification_fit``, within a factor ``inertance_span`` of the prior. The r² test
   matters: a small move near full open, where the Cv model's error moves Q̂ as much as
   the column does, fits with r² ≈ 0.86-0.92 and gives an inertance 23-46 % low, while a
   set-point step fits with r² > 0.99 within a few percent of the column's;
5. Δp_v* of the law, then Cv* = Q̂·√(G/Δp_v*)/N, kept within a factor ``cv_excursion``
   of the steady-state Cv of the set point (near full open a valve of little
   authority would otherwise swing end to end on the meters' noise);
6. the limits of Eq. 4 and of the meters. The valve never takes more than
   ``choke_margin`` of the IEC 60534-2-1 choked Δp, F_L²(p1 − F_F·p_v), unless the set
   point's own steady state needs more (p1 there from the downstream system curve): the
   deceleration of the column is bounded by the valve's valid Δp, not by a rate limit.
   At that limit the disk lags its reference by a fraction of a percent, which near
   closed is several percent of Cv; once the disk has caught up, the floor is trimmed
   on the measured Δp. While a meter is within ``span_guard`` of an end of its span
   (surge) the valve does not close further;
7. the opening x_ref = Ĉv⁻¹(Cv*) (the inverse of the characteristic on its dense
   kernel table :func:`valvelib.models.cv.cv_table`), moved towards at most
   ``max_opening_rate`` [%/s] and ``max_cv_rate`` [1/s] in ln Cv (what the position
   loop follows without overshoot), and the disk-angle reference of the SMC position
   loop, θ_ref = θ_full·x_ref/100 with θ_full = π/2.

Tuning: T_c and the inertance
-----------------------------
With Â the filtered y + M̂·d of step 3, the linearised loop is

.. math::

    \\left[M + H(s)F(s)\\,(\\hat M - M)\\right] s\\,Q = \\frac{\\hat M}{T_c}\\,(Q_{ref} - Q),

with H and F the low-passes of ``head_filter_time`` and T_f: a first-order loop of time
constant T_c when M̂ = M, whatever the filters. An inertance estimated low (M̂ < M)
overshoots (7.7 % at M̂ = 0.54·M, T_c = 0.2 s, the filters' 0.15 and 0.1 s), one
estimated high answers faster than T_c at first, by M̂/M, and then slower. Hence the
rule:

* T_c = ``closed_loop_time`` = 0.15 s once M̂ is identified: the sum of the time
  constants of the flow estimate's filters (the acceleration filter T_f = 0.1 s and the
  Δp filter, 0.05 s), so that the law is not asked to be faster than what it measures;
* the slower ``prior_closed_loop_time`` = 0.2 s while M̂ is the prior upper estimate
  (about 1.75 times the column's in the virtual loop), whose first answer is faster
  than T_c by M̂/M.

Measured on the set-point steps over 10-90 % of range, 20 seeds (p50 / p95 of each
seed's slowest step and largest overshoot): T_c = 0.10 s: 2.45 / 2.54 s, 4.4 / 5.1 %;
0.12 s: 2.52 / 2.63 s, 3.4 / 4.0 %; 0.15 s: 2.64 / 2.79 s, 2.2 / 2.8 %; 0.2 s:
2.92 / 3.17 s, 1.2 / 2.0 %. A smaller T_c buys little, since the step that settles last,
down to 10 % of range, spends most of its time decelerating the column at the
choked-Δp limit of step 6 (about 1.8 s of its 2.7 s).

The steady state is the paper's Eq. 1 at the measured Δp; the logged ``cv_req``,
``dp_pred`` and ``x_target`` are the set point's steady state, Δp* = Â − B·Q_ref².

Why not iterate Eq. 1 on the measured Δp every sample: the water column keeps the flow
nearly constant for a few hundred ms after the disk moves, so Δp ∝ 1/Cv² at once and
Q_ref·√(G/Δp) grows as fast as the opening itself. That iteration is an integrator of
gain 1 per sample (100 /s), far too fast for a loop whose column has a ~0.5 s time
constant: it oscillates. The law above has the column's model instead, so its speed is
T_c, not the sample rate.

Faults (each a named flag, never an exception, never a NaN in θ_ref)
--------------------------------------------------------------------
``setpoint_unreachable``
    The set point's steady-state Cv beyond the fitted Cv(100 %) at Δp* (or below Cv(0)
    for a set point below the leakage flow): the valve saturates fully open (shut).
``pressure_nan``, ``pressure_frozen``, ``pressure_dropout``, ``pressure_drift``
    A meter reads NaN; repeats exactly the same value for ``frozen_time`` (a live
    16-bit transmitter with noise never does); reads at or beyond an end of its span
    (signal lost: under-range of a live-zero loop, or saturated); or drifts. Drift is
    found by analytical redundancy: in steady state the downstream pressure must follow
    the downstream system curve identified at commissioning, p2 ≈ p_back + k_down·Q̂²;
    a residual above the threshold for ``drift_time`` latches the flag (judged only from
    the smallest surveyed flow up, where the curve was identified). A model error ε
    of the fitted Cv makes Q̂ off by ε and the residual by ≈ 2ε·k_down·Q̂², so the
    threshold is ``drift_threshold`` + k·2σ(x)·k_down·Q̂², σ(x) the model's stated 1-σ
    uncertainty at the present opening (``cv_uncertainty``), k = ``drift_sigmas``
    (:meth:`SensorlessFlowController.drift_threshold_at`). In all four
    the controller HOLDS THE LAST VALID OPENING (``holding`` is raised too).
``dp_low``, ``reverse_flow``
    Filtered Δp below ``dp_min`` (no usable pressure drop), or below −``dp_min`` (flow
    reversing): the controller does not divide by it and holds the last valid opening.
``choked``
    Δp beyond the IEC 60534-2-1 limit F_L²(p1 − F_F·p_v) (the same test as
    :func:`valvelib.models.cv.is_choked`, with F_F from fluids): Eq. 4 no longer holds and Q̂
    overpredicts. Flag only.
``angle_invalid``
    The disk-angle reading is not finite; Q̂ uses the commanded opening instead.
``setpoint_invalid``
    The set point is NaN or negative at run time; the last valid opening is held.

Numba kernel
------------
:func:`sensorless_update` (the protocol's ``update(q_ref, r, p, m, tab)``: parameter
record ``controller.params()``, :data:`FLOW_CONTROLLER_PARAMETERS`; memory record
``controller.initial_memory()``, :data:`FLOW_CONTROLLER_MEMORY`; the characteristic's
table ``controller.cv_table()``) runs inside the flow-loop engine
(:mod:`valvelib.sim.flow`); :meth:`SensorlessFlowController.update` calls the same kernel
from Python.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numba import njit

from ..core.blocks import Block, fields
from ..core.tables import segment_value, table_inverse, table_segment, table_value
from ..core.validate import check_finite, check_in_range, check_nonnegative, check_positive
from ..models.cv import (
    BUTTERFLY_FL,
    CHOKED,
    DP_LOW,
    EQ4_CHOKED,
    EQ4_DP_LOW,
    EQ4_REVERSE_FLOW,
    P_ATM,
    PRESSURE_FROZEN,
    REVERSE_FLOW,
    WATER_PC,
    as_characteristic,
    choke_dp,
    critical_pressure_ratio,
    cv_table,
    eq4_flow,
    eq4_validity,
)
from ..models.pipe import column_inertance_bound
from ..models.piping import Piping
from ..models.travel import angle_of_opening, opening_of_angle
from ..models.water import water_specific_gravity, water_vapour_pressure
from .flow import FLOW_COMMON_MEMORY, READINGS, FlowController

__all__ = [
    "SensorlessFlowController",
    "sensorless_update",
    "FLAG_NAMES",
    "FLAG_BITS",
    "FLOW_CONTROLLER_PARAMETERS",
    "FLOW_CONTROLLER_MEMORY",
]

#: Length of line whose column the law assumes without a system curve [m].
_FALLBACK_LENGTH = 300.0

#: Names of the controller's fault flags, in the order of their bits (Eq. 4's conditions and
#: a frozen meter in the words of :mod:`valvelib.models.cv`, as the soft meter names them).
FLAG_NAMES = (
    "setpoint_unreachable",
    "pressure_nan",
    PRESSURE_FROZEN,
    "pressure_dropout",
    "pressure_drift",
    DP_LOW,
    REVERSE_FLOW,
    CHOKED,
    "angle_invalid",
    "setpoint_invalid",
    "holding",
)
#: Bit of each flag in the memory field ``flags``.
FLAG_BITS = {name: 1 << i for i, name in enumerate(FLAG_NAMES)}
_B_UNREACH, _B_NAN, _B_FROZEN, _B_DROP, _B_DRIFT, _B_DPLOW, _B_REV, _B_CHOKE, _B_ANGLE, \
    _B_SPINV, _B_HOLD = (1 << i for i in range(len(FLAG_NAMES)))

#: Parameter record of :func:`sensorless_update` (``SensorlessFlowController.params()``).
FLOW_CONTROLLER_PARAMETERS = Block("SensorlessFlowController parameters", fields("""
    ts          s           sample time
    sg          1           specific gravity G
    dp_alpha    1           Δp and Q̂ filter pole exp(−Ts/T)
    dp_min      Pa          smallest usable Δp
    frozen_n    1           samples of an identical reading that count as frozen
    span_lo     Pa          lower end of the meters' span
    span_hi     Pa          upper end of the meters' span
    dp_zero     Pa          differential zero Δp₀
    p_back      Pa          downstream zero-flow pressure of the system curve
    k_down      Pa/(m³/s)²  downstream system coefficient
    drift_thr   Pa          drift residual threshold without a model error
    drift_k     1           coverage factor of the Cv model's uncertainty in the threshold
    drift_qmin  m³/s        smallest Q̂ at which drift is judged
    drift_n     1           samples the residual must persist
    slow_alpha  1           pole of the steady-state averages exp(−Ts/T_steady)
    steady_tol  1           relative band of the steady-state test
    steady_n    1           samples of steadiness before the drift test
    patm        Pa          gauge-to-absolute offset
    pv_ff       Pa          F_F·p_v of the water (choked limit)
    fl          1           liquid pressure-recovery factor F_L (datasheet)
    b_sys       Pa/(m³/s)²  system slope B of Δp_sys(Q) = A − B·Q²
    a_alpha     1           pole of the A estimate exp(−Ts/T_head)
    rate        %           largest opening change per sample
    cv_ratio    1           largest ratio of Cv per sample, exp(max_cv_rate·Ts)
    f_alpha     1           pole of the acceleration filter exp(−Ts/T_f)
    tf          s           time constant T_f of the acceleration filter
    tc          s           closed-loop time constant T_c of the flow (inertance identified)
    tc_prior    s           T_c while the inertance is the prior
    m0          Pa·s²/m³    prior inertance of the water column
    id_n        1           samples of identification after a set-point change (0: off)
    id_var      Pa²         variance of Δp + B·Q̂² a transient must reach to identify
    id_span     1           the identified inertance stays within [m0/id_span, m0·id_span]
    id_fit      1           smallest r² of the regression an estimate is taken from
    choke_frac  1           fraction of the choked Δp the valve may take in a transient
    span_guard  Pa          distance from the ends of the span where closing stops
    cv_exc      1           largest ratio of the commanded Cv to the steady-state Cv
    guard_gain  1           integral gain of the choke limit's trim per sample
"""))

#: Memory record of :func:`sensorless_update`.
FLOW_CONTROLLER_MEMORY = Block("SensorlessFlowController memory", [*FLOW_COMMON_MEMORY, *fields("""
    init         1         1.0 once a valid pair of readings was seen
    p1_last      Pa        last finite p1 reading
    p2_last      Pa        last finite p2 reading
    frozen1      1         samples p1 repeated exactly
    frozen2      1         samples p2 repeated exactly
    dpf          Pa        filtered Δp
    opening      %         opening reference
    open_valid   %         last valid opening (held in a fault)
    qhat         m³/s      Q̂ of Eq. 4
    qhat_slow    m³/s      slow average of Q̂ (steady-state test)
    p2_slow      Pa        slow average of p2
    drift_cnt    1         samples with a drift residual
    steady_cnt   1         samples of steady flow
    drift_latch  1         1.0 once drift was detected
    cv_req       US Cv     steady-state Cv at the set point, Eq. 1
    theta_ref    rad       disk-angle reference
    residual     Pa        drift residual p2 − (p_back + k_down·Q̂²)
    a_est        Pa        estimate of A
    dp_pred      Pa        Δp expected at the set point
    x_target     %         opening the steady-state Cv requirement asks for
    qc           m³/s      Q̂ of the control law (Eq. 4 per sample, filtered)
    qc_lp        m³/s      low-pass of qc with T_f (acceleration filter)
    y_lp         Pa        low-pass of Δp + B·qc² with T_f
    accel        m³/s²     dQ̂/dt through the acceleration filter
    m_hat        Pa·s²/m³  inertance of the water column in use
    id_left      1         samples left in the identification window
    sp_last      m³/s      set point of the last sample
    s0           1         identification: samples
    s_y          Pa        identification: sum of y
    s_d          m³/s²     identification: sum of dQ̂/dt
    s_yy         Pa²       identification: sum of y²
    s_dy         Pa·m³/s²  identification: sum of y·dQ̂/dt
    s_dd         m⁶/s⁴     identification: sum of (dQ̂/dt)²
    id_r2        1         r² of the last identification window's regression
    m_ident      1         1.0 once the inertance was identified
    guard_trim   1         ln Cv the choke limit's floor is lowered by (disk lag)
    drift_limit  Pa        drift threshold at the present opening and flow
""", initial={"p1_last": math.nan, "p2_last": math.nan})])


# --------------------------------------------------------------------------- kernels
@njit(cache=True)
def _check_meter(value, last, count, c):
    """Return (bits, new_count) for one pressure reading."""
    if not math.isfinite(value):
        return _B_NAN, 0.0
    if value <= c.span_lo or value >= c.span_hi:
        return _B_DROP, 0.0
    bits = 0
    count = count + 1.0 if value == last else 0.0
    if count >= c.frozen_n:
        bits |= _B_FROZEN
    return bits, count


@njit(cache=True)
def _row_at(tab, row, x):
    """Row ``row`` of the controller's table at opening x, linear between its nodes: row 3
    the model's stated 1-σ relative uncertainty [-], row 4 the F_L of the choked limit (the
    datasheet F_L, or F_LP/F_P between reducers) [-]."""
    n = tab.shape[1]
    if x <= tab[0, 0]:
        return tab[row, 0]
    if x >= tab[0, n - 1]:
        return tab[row, n - 1]
    i = table_segment(tab, x)
    return _between(tab, row, i, (x - tab[0, i]) / (tab[0, i + 1] - tab[0, i]))


@njit(cache=True, inline="always")
def _between(tab, row, i, w):
    """Row ``row`` of the table linear in segment i, at the fraction w of its width."""
    return tab[row, i] + w * (tab[row, i + 1] - tab[row, i])


@njit(cache=True, inline="always")
def _model_at(tab, x):
    """(Ĉv [US Cv], F_L [-], σ [-]) of the controller's table at opening x, one segment
    search for the three: the fitted Cv as :func:`~valvelib.core.tables.table_value`,
    rows 4 and 3 linear between the nodes as :func:`_row_at`."""
    n = tab.shape[1]
    if x <= tab[0, 0]:
        return tab[1, 0], tab[4, 0], tab[3, 0]
    if x >= tab[0, n - 1]:
        return tab[1, n - 1], tab[4, n - 1], tab[3, n - 1]
    i = table_segment(tab, x)
    w = (x - tab[0, i]) / (tab[0, i + 1] - tab[0, i])
    return segment_value(tab, i, x), _between(tab, 4, i, w), _between(tab, 3, i, w)


@njit(cache=True)
def _column_estimates(dp, cv_meas, dpf, q_ref, c, m):
    """Update the law's flow estimate, the column's acceleration, A and the inertance
    (``cv_meas``: the fitted Cv at the measured opening [US Cv])."""
    q_inst = eq4_flow(cv_meas, dp, c.sg)          # Eq. 4 this sample
    first = m.qc == 0.0 and m.qc_lp == 0.0
    if first:
        m.qc = q_inst
        m.qc_lp = q_inst
    else:
        m.qc += (1.0 - c.dp_alpha) * (q_inst - m.qc)
    y = dpf + c.b_sys * m.qc * m.qc
    m.qc_lp += (1.0 - c.f_alpha) * (m.qc - m.qc_lp)
    if first:
        m.y_lp = y
        m.a_est = y
        m.m_hat = c.m0
        m.sp_last = q_ref
        m.id_left = c.id_n
    m.y_lp += (1.0 - c.f_alpha) * (y - m.y_lp)
    # s/(T_f·s + 1) applied to Q̂, and 1/(T_f·s + 1) to y = Δp + B·Q̂²: the column's law
    # M·dQ/dt = A − B·Q² − Δp filtered alike, L[y] = A − M·d
    d = (m.qc - m.qc_lp) / c.tf
    m.accel = d
    # identification of M on the controller's own moves: a window opens at every
    # set-point change; d regressed on L[y] over the window, slope −1/M
    if c.id_n > 0.0:
        if abs(q_ref - m.sp_last) > 0.02 * max(q_ref, m.sp_last, 1e-9):
            m.id_left = c.id_n
            m.s0 = m.s_y = m.s_d = m.s_yy = m.s_dy = m.s_dd = 0.0
        if m.id_left > 0.0:
            m.id_left -= 1.0
            yl = m.y_lp
            m.s0 += 1.0
            m.s_y += yl
            m.s_d += d
            m.s_yy += yl * yl
            m.s_dy += yl * d
            m.s_dd += d * d
            if m.id_left <= 0.0:
                n = m.s0
                my = m.s_y / n
                var_y = m.s_yy / n - my * my
                cov = m.s_dy / n - my * m.s_d / n
                var_d = m.s_dd / n - (m.s_d / n) ** 2
                # the fit's r²: a window whose d and L[y] are not on one line (a small move
                # near full open, where the Cv model's error moves Q̂ as much as the column
                # does) gives an inertance biased low, and a low inertance makes the law
                # overshoot; such a window keeps the estimate in use
                m.id_r2 = cov * cov / max(var_y * var_d, 1e-300)
                if var_y > c.id_var and cov < 0.0 and m.id_r2 >= c.id_fit:
                    m.m_hat = min(max(-var_y / cov, c.m0 / c.id_span), c.m0 * c.id_span)
                    m.m_ident = 1.0
    m.sp_last = q_ref
    # A, the Δp the loop leaves at zero flow: L[y] + M·d holds in transients too
    m.a_est += (1.0 - c.a_alpha) * (m.y_lp + m.m_hat * d - m.a_est)


@njit(cache=True)
def _command(q_ref, p1, p2, dp, dpf, x_meas, fl_meas, c, m, tab):
    """The opening reference from the column's law; returns the flag bits it raises
    (``fl_meas``: the F_L of the choked limit at the measured opening ``x_meas`` [-])."""
    n_tab = tab.shape[1]
    cv_lo = tab[1, 0]
    cv_hi = tab[1, n_tab - 1]
    bits = 0
    # the steady state the set point asks for (Eq. 1 at Δp* = A − B·Q_ref²)
    dp_pred = m.a_est - c.b_sys * q_ref * q_ref
    m.dp_pred = dp_pred
    cv_ss = q_ref / eq4_flow(1.0, dp_pred, c.sg) if dp_pred >= c.dp_min else math.inf
    m.cv_req = min(cv_ss, 1e6)
    if cv_ss >= cv_hi:
        bits |= _B_UNREACH
        m.x_target = 100.0
    elif cv_ss <= cv_lo and q_ref > 0.0:
        bits |= _B_UNREACH
        m.x_target = 0.0
    else:
        m.x_target = table_inverse(tab, max(cv_ss, cv_lo))
    # the column's law: the valve takes the Δp that makes the flow approach the set point
    # with the time constant T_c, Δp_v = A − B·Q̂² − M·(Q_ref − Q̂)/T_c
    # with the prior inertance (an upper estimate) the column answers the law faster than
    # T_c, by M̂/M: the law takes the slower T_c of the prior until M̂ is identified
    qc = m.qc
    tc = c.tc if m.m_ident > 0.0 else c.tc_prior
    dp_des = m.a_est - c.b_sys * qc * qc - m.m_hat * (q_ref - qc) / tc
    # Eq. 4 validity in the transient: the valve never takes more than choke_frac of the
    # choked Δp (unless the set point itself needs more), and never closes further while
    # a meter is near an end of its span (surge)
    ceiling = c.choke_frac * choke_dp(p1 + c.patm, c.pv_ff, fl_meas)
    # p1 at the set point, from the downstream system curve: p2* + Δp*
    p1_ss = c.p_back + c.k_down * q_ref * q_ref + dp_pred if c.k_down > 0.0 else p1
    if dp_pred >= c.choke_frac * choke_dp(p1_ss + c.patm, c.pv_ff, _row_at(tab, 4, m.x_target)):
        ceiling = max(ceiling, dp_pred)
    if p1 >= c.span_hi - c.span_guard or p2 <= c.span_lo + c.span_guard:
        ceiling = min(ceiling, max(dpf, c.dp_min))
    cv_cmd = qc / eq4_flow(1.0, max(dp_des, c.dp_min), c.sg)          # Eq. 1
    if cv_ss >= cv_hi:
        cv_cmd = cv_hi                 # out of reach: fully open
    else:
        cv_cmd = min(max(cv_cmd, cv_ss / c.cv_exc), cv_ss * c.cv_exc)
    if math.isfinite(ceiling):
        cv_floor = qc / eq4_flow(1.0, ceiling, c.sg)
        trim = math.exp(-m.guard_trim) if m.guard_trim != 0.0 else 1.0
        if cv_cmd > cv_floor * trim:
            m.guard_trim = 0.0
            trim = 1.0
        elif abs(x_meas - m.opening) < 0.5:
            # at the limit the disk lags its reference (a fraction of a percent, yet near
            # closed that is several percent of Cv): once it has caught up with it, trim
            # the floor on the measured Δp
            m.guard_trim += c.guard_gain * 0.5 * math.log(max(ceiling, 1.0) / max(dp, 1.0))
            m.guard_trim = min(max(m.guard_trim, 0.0), 0.1)
            trim = math.exp(-m.guard_trim)
        cv_cmd = max(cv_cmd, cv_floor * trim)
    # rate limits: relative Cv [1/s] (before the one inversion), then opening [%/s]
    x_now = m.opening
    cv_now = max(table_value(tab, x_now), 1e-9)
    ratio = c.cv_ratio
    cv_cmd = min(max(cv_cmd, cv_now / ratio), cv_now * ratio)
    x_cmd = table_inverse(tab, min(max(cv_cmd, cv_lo), cv_hi))
    m.opening = min(max(x_cmd, x_now - c.rate), x_now + c.rate)
    return bits


@njit(cache=True, inline="always")
def _sensorless_step(q_ref, p1, p2, theta_m, fp, fm, tab):
    """Advance the sensorless flow controller by one sample; return the disk-angle reference.

    Parameters
    ----------
    q_ref : float
        Flow set point [m³/s].
    p1, p2 : float
        Measured gauge pressures upstream / downstream of the valve [Pa] (may be NaN).
    theta_m : float
        Measured disk angle [rad] (may be NaN).
    fp : numpy.ndarray
        ``SensorlessFlowController.params()`` (:data:`FLOW_CONTROLLER_PARAMETERS`).
    fm : numpy.ndarray
        Memory record (:data:`FLOW_CONTROLLER_MEMORY`), updated in place (start from
        ``initial_memory()``). After the call: ``flags`` (bit word of
        :data:`FLAG_NAMES`), ``qhat`` [m³/s], ``opening`` [%], ``cv_req`` [US Cv],
        ``dpf`` [Pa], ``residual`` [Pa].
    tab : numpy.ndarray
        The fitted characteristic's kernel table (``controller.cv_table()``) [%, US Cv].

    Returns
    -------
    float
        Disk-angle reference θ_ref [rad], always finite, within [0, θ_full].
    """
    c = fp[0]
    m = fm[0]
    bits = 0
    b1, m.frozen1 = _check_meter(p1, m.p1_last, m.frozen1, c)
    b2, m.frozen2 = _check_meter(p2, m.p2_last, m.frozen2, c)
    if math.isfinite(p1):
        m.p1_last = p1
    if math.isfinite(p2):
        m.p2_last = p2
    bits |= b1 | b2
    if m.drift_latch > 0.0:
        bits |= _B_DRIFT
    if not (math.isfinite(q_ref) and q_ref >= 0.0):
        bits |= _B_SPINV
    meters_ok = (bits & (_B_NAN | _B_FROZEN | _B_DROP | _B_DRIFT)) == 0
    hold = not meters_ok or (bits & _B_SPINV) != 0
    x_meas = m.opening
    if math.isfinite(theta_m):
        x_meas = opening_of_angle(theta_m)
    else:
        bits |= _B_ANGLE
    if meters_ok:
        dp = p1 - p2 - c.dp_zero
        if m.init == 0.0:
            m.dpf = dp
            m.p2_slow = p2
            m.init = 1.0
        else:
            m.dpf += (1.0 - c.dp_alpha) * (dp - m.dpf)
            m.p2_slow += (1.0 - c.slow_alpha) * (p2 - m.p2_slow)
        dpf = m.dpf
        # Eq. 4 validity (the soft meter's core): reverse flow below −dp_min, a Δp too low
        # to use, the IEC 60534-2-1 choked limit on the measured pressures
        # the fitted Cv, F_L (or F_LP/F_P between reducers) and σ at the measured opening
        cv_meas, fl, sigma = _model_at(tab, x_meas)
        valid = eq4_validity(dpf, choke_dp(p1 + c.patm, c.pv_ff, fl), c.dp_min, -c.dp_min)
        if valid & EQ4_CHOKED:
            bits |= _B_CHOKE
        if valid & (EQ4_REVERSE_FLOW | EQ4_DP_LOW):
            bits |= _B_REV if valid & EQ4_REVERSE_FLOW else _B_DPLOW
            hold = True
        qhat = eq4_flow(cv_meas, dpf, c.sg)          # Eq. 4
        m.qhat = qhat
        if m.qhat_slow == 0.0:
            m.qhat_slow = qhat
        m.qhat_slow += (1.0 - c.slow_alpha) * (qhat - m.qhat_slow)
        # drift detection: residual of the downstream system curve, in steady state only
        if c.k_down > 0.0:
            qs = m.qhat_slow
            if abs(qhat - qs) <= c.steady_tol * max(qs, 1e-4):
                m.steady_cnt += 1.0
            else:
                m.steady_cnt = 0.0
            res = m.p2_slow - c.p_back - c.k_down * qs * qs
            m.residual = res
            # a relative error ε of Q̂ moves the residual by 2ε·k_down·Q̂²: the threshold
            # covers the model's stated uncertainty σ(x) at this opening
            thr = c.drift_thr + c.drift_k * 2.0 * sigma * c.k_down * qs * qs
            m.drift_limit = thr
            if m.steady_cnt >= c.steady_n and qs >= c.drift_qmin:
                if abs(res) > thr:
                    m.drift_cnt += 1.0
                    if m.drift_cnt >= c.drift_n:
                        m.drift_latch = 1.0
                        bits |= _B_DRIFT
                        hold = True
                else:
                    m.drift_cnt = 0.0
        _column_estimates(dp, cv_meas, dpf, q_ref, c, m)
        if not hold:
            bits |= _command(q_ref, p1, p2, dp, dpf, x_meas, fl, c, m, tab)
            # the opening counts as valid unless the drift residual is already suspicious
            if not (c.k_down > 0.0 and abs(m.residual) > 0.5 * m.drift_limit):
                m.open_valid = m.opening
    if hold:
        bits |= _B_HOLD
        m.opening = m.open_valid
    m.flags = float(bits)
    theta_ref = angle_of_opening(m.opening)
    m.theta_ref = theta_ref
    return theta_ref


@njit(cache=True)
def sensorless_update(q_ref, r, fp, fm, tab):
    """The :class:`~valvelib.controllers.flow.FlowController` kernel of the sensorless
    controller: one sample from the readings record ``r`` (its ``p1``, ``p2`` and
    ``theta``; ``q_meter`` is not read) [m³/s, Pa, rad] → θ_ref [rad] (see
    :func:`_sensorless_step` for the law and the memory it leaves)."""
    q = r[0]
    return _sensorless_step(q_ref, q.p1, q.p2, q.theta, fp, fm, tab)


# --------------------------------------------------------------------------- public face
@dataclass(frozen=True)
class SensorlessFlowController(FlowController):
    """Flow controller from two pressure meters and the fitted Cv curve (no flow meter).

    See the module docstring for the control law (Eqs. 1, 2, 4) and the fault flags.

    Parameters
    ----------
    cv_model : CvCharacteristic
        The FITTED valve characteristic Ĉv(x) [US Cv]: Eq. 2 (a
        :class:`~valvelib.models.logistic.LogisticCv`) or any characteristic (e.g. from
        :class:`valvelib.rigs.cv_bench.CvTestBench` data); the rig's true curve may differ.
    sample_time : float
        Sample time of the flow controller [s], > 0 (default 1 ms: every sample of the
        1 kHz pressure meters, so their noise averages in the law's filters).
    specific_gravity : float
        G of the water, Eqs. 1 and 4 [-], > 0 (default: water at 20 °C).
    vapour_pressure : float
        p_v of the water for the choked-flow check [Pa], >= 0 (default: 20 °C).
    atmospheric_pressure : float
        Gauge-to-absolute offset of the pressure meters [Pa], > 0.
    fl : float
        Liquid pressure-recovery factor of the valve [-], (0, 1].
    dp_filter_time : float
        Time constant of the Δp low-pass filter [s], >= 0.
    system_slope : float
        B of the loop's Δp_sys(Q) = A − B·Q² [Pa/(m³/s)²], >= 0 (commissioning; 0: none).
    head : float
        A at commissioning, the Δp the loop leaves at zero flow [Pa], >= 0 (0: unknown;
        used for the first opening, :meth:`opening_estimate`; on line A is tracked).
    head_filter_time : float
        Time constant of the on-line estimate of A [s], > 0.
    closed_loop_time : float
        Time constant T_c with which the law moves the flow to its set point once the
        inertance is identified [s], > 0.
    prior_closed_loop_time : float
        T_c while the inertance is still the prior upper estimate [s], > 0 (at least
        ``closed_loop_time``).
    acceleration_filter_time : float
        Time constant T_f of the filter of the column's acceleration [s], > 0.
    inertance : float
        Prior inertance of the water column M̂ [Pa·s²/m³], >= 0 (0: the upper estimate
        :func:`valvelib.models.pipe.column_inertance_bound` of ``system_slope`` and
        ``pipe_bore``; without a system slope, that of 300 m of line).
    pipe_bore : float
        Inner diameter of the line, for the prior inertance [m], > 0.
    identification_time : float
        Window after each set-point change in which M̂ is identified [s], >= 0 (0: never).
    identification_threshold : float
        RMS variation of Δp + B·Q̂² a window must reach for an estimate [Pa], > 0.
    identification_fit : float
        Smallest r² of the window's regression an estimate is taken from [-], within
        [0, 1].
    inertance_span : float
        The identified M̂ stays within [prior/span, prior·span] [-], within [1, 1000].
    choke_margin : float
        Fraction of the choked Δp the valve may take in a transient [-], within [0.5, 1].
    span_guard : float
        Fraction of the meters' span from either end within which the valve stops
        closing (surge) [-], within [0, 0.25].
    cv_excursion : float
        Largest ratio of the commanded Cv to the set point's steady-state Cv, either way
        [-], within [1, 100].
    max_opening_rate : float
        Largest change of the opening reference [%/s], > 0.
    max_cv_rate : float
        Largest relative change of the commanded Cv, |d ln Cv/dt| [1/s], > 0: what the
        position loop follows without overshoot (near closed a small stroke changes Cv by
        a large factor).
    dp_min : float
        Smallest usable Δp [Pa], > 0; below it ``dp_low`` (or ``reverse_flow`` below −dp_min).
    frozen_time : float
        A meter repeating the identical value this long is ``pressure_frozen`` [s], > 0.
    span : tuple of float
        Span (lo, hi) of the pressure meters [Pa]; a reading at either end is a dropout.
    dp_zero : float
        Differential zero of the meter pair, subtracted from p1 − p2 [Pa].
    p_back : float
        Downstream zero-flow pressure of the system curve for drift detection [Pa].
    k_down : float
        Downstream system coefficient [Pa/(m³/s)²], >= 0; 0 switches drift detection off.
    drift_threshold : float
        Residual of the system curve that counts as drift with an exact Cv model [Pa], > 0
        (the meters' class and the system curve's own shape).
    cv_uncertainty : float, callable or (openings, fractions)
        The fitted model's stated 1-σ relative uncertainty of Cv [-], within [0, 0.5]: a
        constant, f(opening [%]), or a table interpolated linearly (default 1 %).
    drift_sigmas : float
        Coverage factor k of that uncertainty in the drift threshold, which is
        ``drift_threshold`` + k·2σ(x)·k_down·Q̂² [-], >= 0.
    drift_min_flow : float
        Drift is judged only at Q̂ at or above this flow, where the survey identified the
        downstream curve [m³/s], >= 0 (commissioning: the smallest surveyed Q̂; below it
        the regression's intercept carries part of the model error).
    piping : Piping, optional
        The valve's reducers (IEC 60534-2-1): Eq. 4 and Eq. 1's inverse use the installed
        F_P·Ĉv(x) (:attr:`installed_cv`; commission with the same curve), and the choked
        test F_LP/F_P at the opening's Cv in place of ``fl`` (as the soft meter does).
    drift_time : float
        Time the residual must persist (in steady state) before ``pressure_drift`` latches [s], > 0.
    steady_time : float
        Time Q̂ must stay within ``steady_tolerance`` of its slow average before the
        drift test runs [s], > 0; also the time constant of that average.
    steady_tolerance : float
        Relative band of the steady-state test [-], > 0.

    Raises
    ------
    ValueError
        A parameter outside its range, or a characteristic without an inverse over
        0-100 % (Cv(100) <= Cv(0)).

    See Also
    --------
    valvelib.analysis.soft_meter.SoftFlowMeter : Eq. 4 on logged data.
    valvelib.controllers.flow.FlowController : the protocol it implements.
    valvelib.controllers.metered.MeteredFlowController : the metered baseline.

    References
    ----------
    .. [1] "Flow control system design without flow meter sensor", Sensors and Actuators A:
       Physical, 2012, Section 4, with Eqs. 1, 2 and 4.
    .. [2] IEC 60534-2-1:2011, Industrial-process control valves, Part 2-1: Flow capacity, sizing
       equations for fluid flow under installed conditions, clause 6 (the choked-flow check).

    Examples
    --------
    >>> from valvelib.models.logistic import PAPER_CV
    >>> fc = SensorlessFlowController(PAPER_CV)
    >>> mem = fc.initial_memory(theta0=0.4)
    >>> theta_ref = fc.step(0.01, 300e3, 250e3, 0.4, mem)   # Q_ref, p1, p2 [Pa], θ_m [rad]
    >>> fc.flags(mem), round(float(mem[0]["x_target"]), 2)   # steady state at 26.92 %
    ([], 26.92)
    >>> import math
    >>> bool(theta_ref > 0.4)          # the flow of 25.5 % is below the set point: it opens
    True
    """

    cv_model: object
    sample_time: float = 0.001
    specific_gravity: float = float(water_specific_gravity(293.15))
    vapour_pressure: float = float(water_vapour_pressure(293.15))
    atmospheric_pressure: float = P_ATM
    fl: float = BUTTERFLY_FL
    dp_filter_time: float = 0.05
    system_slope: float = 0.0
    head: float = 0.0
    head_filter_time: float = 0.15
    closed_loop_time: float = 0.15
    prior_closed_loop_time: float = 0.2
    acceleration_filter_time: float = 0.1
    inertance: float = 0.0
    pipe_bore: float = 0.1
    identification_time: float = 3.0
    identification_threshold: float = 5e3
    identification_fit: float = 0.98
    inertance_span: float = 5.0
    choke_margin: float = 0.97
    span_guard: float = 0.05
    cv_excursion: float = 1.5
    max_opening_rate: float = 200.0
    max_cv_rate: float = 5.0
    dp_min: float = 1000.0
    frozen_time: float = 0.2
    span: tuple = (0.0, 500e3)
    dp_zero: float = 0.0
    p_back: float = 0.0
    k_down: float = 0.0
    drift_threshold: float = 3e3
    cv_uncertainty: object = 0.01
    drift_sigmas: float = 1.0
    drift_min_flow: float = 0.0
    piping: object = None
    drift_time: float = 1.0
    steady_time: float = 1.0
    steady_tolerance: float = 0.03

    PARAMETERS = FLOW_CONTROLLER_PARAMETERS
    MEMORY = FLOW_CONTROLLER_MEMORY
    update = staticmethod(sensorless_update)
    instruments = ("p1", "p2", "theta")
    flag_names = FLAG_NAMES

    def __post_init__(self):
        object.__setattr__(self, "cv_model", as_characteristic(self.cv_model, "cv_model"))
        lo, hi = self.cv_model.cv_min, self.cv_model.cv_max
        if not (math.isfinite(lo) and math.isfinite(hi) and hi > lo):
            raise ValueError(
                "cv_model must be invertible over 0-100 % (need Cv(100) > Cv(0); "
                f"got {lo:g} and {hi:g})")
        check_positive(self.sample_time, "sample_time", "s")
        check_positive(self.specific_gravity, "specific_gravity")
        check_nonnegative(self.vapour_pressure, "vapour_pressure", "Pa")
        check_positive(self.atmospheric_pressure, "atmospheric_pressure", "Pa")
        check_in_range(self.fl, "fl", 1e-6, 1.0)
        check_nonnegative(self.dp_filter_time, "dp_filter_time", "s")
        check_nonnegative(self.system_slope, "system_slope", "Pa/(m³/s)²")
        check_nonnegative(self.head, "head", "Pa")
        check_positive(self.head_filter_time, "head_filter_time", "s")
        check_positive(self.closed_loop_time, "closed_loop_time", "s")
        check_positive(self.prior_closed_loop_time, "prior_closed_loop_time", "s")
        check_positive(self.acceleration_filter_time, "acceleration_filter_time", "s")
        check_nonnegative(self.inertance, "inertance", "Pa·s²/m³")
        check_positive(self.pipe_bore, "pipe_bore", "m")
        check_nonnegative(self.identification_time, "identification_time", "s")
        check_positive(self.identification_threshold, "identification_threshold", "Pa")
        check_in_range(self.identification_fit, "identification_fit", 0.0, 1.0)
        check_in_range(self.inertance_span, "inertance_span", 1.0, 1e3)
        check_in_range(self.choke_margin, "choke_margin", 0.5, 1.0)
        check_in_range(self.span_guard, "span_guard", 0.0, 0.25)
        check_in_range(self.cv_excursion, "cv_excursion", 1.0, 100.0)
        check_positive(self.max_opening_rate, "max_opening_rate", "%/s")
        check_positive(self.max_cv_rate, "max_cv_rate", "1/s")
        check_positive(self.dp_min, "dp_min", "Pa")
        check_positive(self.frozen_time, "frozen_time", "s")
        if len(self.span) != 2 or not float(self.span[1]) > float(self.span[0]):
            raise ValueError("span must be (lo, hi) with hi > lo [Pa]")
        check_in_range(self.dp_zero, "dp_zero", -1e6, 1e6, "Pa")
        check_in_range(self.p_back, "p_back", -1e7, 1e7, "Pa")
        check_nonnegative(self.k_down, "k_down", "Pa/(m³/s)²")
        check_positive(self.drift_threshold, "drift_threshold", "Pa")
        object.__setattr__(self, "cv_uncertainty", _uncertainty_table(self.cv_uncertainty))
        check_nonnegative(self.drift_sigmas, "drift_sigmas")
        check_nonnegative(self.drift_min_flow, "drift_min_flow", "m³/s")
        if self.piping is not None and not isinstance(self.piping, Piping):
            raise TypeError("piping must be a valvelib.models.piping.Piping (or None)")
        check_positive(self.drift_time, "drift_time", "s")
        check_positive(self.steady_time, "steady_time", "s")
        check_positive(self.steady_tolerance, "steady_tolerance")

    @classmethod
    def from_commissioning(cls, cv_model, commissioning, **kwargs) -> "SensorlessFlowController":
        """Controller configured with a :class:`Commissioning`.

        Takes Δp₀, the downstream curve (p_back, k_down) and the smallest surveyed flow for
        drift detection, the system slope B = k_up + k_down and the zero-flow head A;
        ``kwargs`` are further parameters.
        """
        return cls(cv_model, dp_zero=commissioning.dp_zero, p_back=commissioning.p_back,
                   k_down=max(commissioning.k_down, 0.0), drift_min_flow=commissioning.q_min,
                   system_slope=max(commissioning.system_slope, 0.0),
                   head=max(commissioning.head, 0.0), **kwargs)

    def opening_estimate(self, setpoint: float) -> float:
        """The opening [%] this controller expects to pass ``setpoint`` [m³/s] in steady state.

        From its own models only: Δp* = A − B·Q² with the commissioned head A and slope B,
        Cv = Eq. 1 at Δp*, and the inverse of the fitted characteristic (0 or 100 % where
        the set point is out of reach). Without a commissioned head: fully open.
        """
        q = float(check_nonnegative(setpoint, "setpoint", "m³/s"))
        dp = self.head - self.system_slope * q * q
        if self.head <= 0.0 or dp <= self.dp_min:
            return 100.0
        cv = q / eq4_flow(1.0, dp, self.specific_gravity)
        tab = self.cv_table()
        return float(table_inverse(tab, min(max(cv, tab[1, 0]), tab[1, -1])))

    def params(self) -> np.ndarray:
        """The kernel's :data:`FLOW_CONTROLLER_PARAMETERS` record [SI]."""
        ts = float(self.sample_time)
        span = float(self.span[1]) - float(self.span[0])
        return FLOW_CONTROLLER_PARAMETERS.pack(
            ts=ts, sg=self.specific_gravity,
            dp_alpha=math.exp(-ts / self.dp_filter_time) if self.dp_filter_time > 0 else 0.0,
            dp_min=self.dp_min,
            frozen_n=max(1.0, round(self.frozen_time / ts)),
            span_lo=float(self.span[0]), span_hi=float(self.span[1]), dp_zero=self.dp_zero,
            p_back=self.p_back, k_down=self.k_down, drift_thr=self.drift_threshold,
            drift_k=self.drift_sigmas, drift_qmin=self.drift_min_flow,
            drift_n=max(1.0, round(self.drift_time / ts)),
            slow_alpha=math.exp(-ts / self.steady_time), steady_tol=self.steady_tolerance,
            steady_n=max(1.0, round(self.steady_time / ts)), patm=self.atmospheric_pressure,
            pv_ff=critical_pressure_ratio(self.vapour_pressure, WATER_PC) * self.vapour_pressure,
            fl=self.fl, b_sys=self.system_slope,
            a_alpha=math.exp(-ts / self.head_filter_time), rate=self.max_opening_rate * ts,
            cv_ratio=math.exp(self.max_cv_rate * ts),
            f_alpha=math.exp(-ts / self.acceleration_filter_time),
            tf=self.acceleration_filter_time, tc=self.closed_loop_time,
            tc_prior=max(self.prior_closed_loop_time, self.closed_loop_time),
            m0=self.prior_inertance,
            id_n=float(round(self.identification_time / ts)),
            id_var=self.identification_threshold**2, id_span=self.inertance_span,
            id_fit=self.identification_fit,
            choke_frac=self.choke_margin, span_guard=self.span_guard * span,
            cv_exc=self.cv_excursion, guard_gain=ts / 0.3)

    @property
    def prior_inertance(self) -> float:
        """The inertance the law starts from [Pa·s²/m³]: ``inertance`` if given, else the
        upper estimate :func:`valvelib.models.pipe.column_inertance_bound` of the system
        slope and the line size, else (no system curve) that of 300 m of line."""
        if self.inertance > 0.0:
            return float(self.inertance)
        if self.system_slope > 0.0:
            return column_inertance_bound(self.system_slope, self.pipe_bore)
        rho = 1000.0 * self.specific_gravity
        return rho * _FALLBACK_LENGTH / (0.25 * math.pi * self.pipe_bore**2)

    @property
    def installed_cv(self):
        """The characteristic Eq. 4 and the inverse of Eq. 1 use: the fitted one, or with
        ``piping`` the installed F_P·Ĉv(x) (:class:`valvelib.models.piping.InstalledCv`)."""
        return self.cv_model if self.piping is None else self.piping.installed(self.cv_model)

    def cv_table(self) -> np.ndarray:
        """The kernel table: the characteristic's (3, n) table (:attr:`installed_cv`,
        :func:`valvelib.models.cv.cv_table`: openings [%], Cv [US Cv], dCv/dx), a fourth
        row, the model's stated 1-σ relative uncertainty at those openings [-], and a fifth,
        the F_L of the choked limit there (``fl``, or F_LP/F_P with ``piping``) [-]."""
        return _table_of(self.installed_cv, self.cv_uncertainty, self.cv_model, self.fl,
                         self.piping)

    def uncertainty(self, opening) -> float:
        """The Cv model's stated 1-σ relative uncertainty at ``opening`` [%] [-]."""
        x = float(check_in_range(opening, "opening", 0.0, 100.0, "%"))
        xs, sig = self.cv_uncertainty
        return float(np.interp(x, xs, sig))

    def drift_threshold_at(self, opening, flow) -> float:
        """The drift threshold at ``opening`` [%] and ``flow`` Q̂ [m³/s] [Pa]:
        drift_threshold + drift_sigmas·2σ(x)·k_down·Q̂² (a relative error ε of Q̂ moves the
        system-curve residual by 2ε·k_down·Q̂²)."""
        q = float(check_nonnegative(flow, "flow", "m³/s"))
        return float(self.drift_threshold
                     + self.drift_sigmas * 2.0 * self.uncertainty(opening) * self.k_down * q * q)

    def as_dict(self) -> dict:
        """JSON-able parameters [SI]."""
        out = {k: getattr(self, k) for k in self.__dataclass_fields__ if k != "cv_model"}
        out["span"] = list(self.span)
        out["cv_model"] = self.cv_model.as_dict()
        out["piping"] = None if self.piping is None else self.piping.as_dict()
        out["cv_uncertainty"] = {"openings": list(self.cv_uncertainty[0]),
                                 "sigma": list(self.cv_uncertainty[1])}
        return out

    def initial_memory(self, theta0: float = 0.0) -> np.ndarray:
        """Fresh memory record; the held opening starts at the disk angle ``theta0`` [rad]."""
        m = FLOW_CONTROLLER_MEMORY.initial()
        x0 = float(opening_of_angle(float(theta0)))
        m["opening"] = m["open_valid"] = x0
        m["theta_ref"] = float(angle_of_opening(x0))
        return m

    def step(self, setpoint, p1, p2, theta, memory) -> float:
        """One sample of the controller from Python (the same kernel the engine runs).

        Parameters
        ----------
        setpoint : float
            Flow set point Q_ref [m³/s].
        p1, p2 : float
            Measured gauge pressures upstream and downstream of the valve [Pa].
        theta : float
            Measured disk angle [rad].
        memory : numpy.ndarray
            From :meth:`initial_memory`, updated in place.

        Returns
        -------
        float
            Disk-angle reference θ_ref [rad].
        """
        r = READINGS.pack(p1=p1, p2=p2, theta=theta, q_meter=math.nan)
        return float(sensorless_update(float(setpoint), r, self.params(), memory,
                                       self.cv_table()))

    @staticmethod
    def estimated_flow(memory) -> float:
        """Q̂ of Eq. 4 at the last update [m³/s]."""
        return float(memory[0]["qhat"])

    @classmethod
    def input_names(cls) -> tuple[str, ...]:
        """The controller's measured inputs: the set point and :attr:`instruments`."""
        return ("setpoint", *cls.instruments)

    def signals(self) -> dict:
        """The controller's Q̂, filtered Δp, opening reference, required Cv, expected Δp,
        drift residual and the inertance in use as signals of a run."""
        return {
            "qhat": ("flow/estimate", "m³/s", "controller's Q̂ (filtered Δp)"),
            "dpf": ("pressure/dp", "Pa", "Δp used by the controller (filtered)"),
            "opening": ("valve/opening_ref", "%", "opening reference"),
            "cv_req": ("valve/cv_required", "1", "required Cv (US), Eq. 1"),
            "dp_pred": ("pressure/dp_predicted", "Pa", "Δp expected at the set point (A − B·Q²)"),
            "residual": ("pressure/drift_residual", "Pa", "p2 − (p_back + k_down·Q̂²)"),
            "m_hat": ("flow/inertance", "Pa·s²/m³", "inertance of the water column in use"),
        }



def _uncertainty_table(value) -> tuple:
    """(openings [%], 1-σ fractions) from a constant, a callable of opening or a table."""
    if callable(value):
        xs = np.linspace(0.0, 100.0, 201)
        try:
            sig = np.array([float(value(float(x))) for x in xs])
        except (TypeError, ValueError):
            raise TypeError("cv_uncertainty must be a fraction, a callable f(opening [%]) -> "
                            "fraction, or a table (openings [%], fractions)") from None
    elif np.ndim(value) == 0:
        xs, sig = np.array([0.0, 100.0]), np.full(2, float(check_finite(value, "cv_uncertainty")))
    else:
        try:
            xs, sig = (np.asarray(v, dtype=float).ravel() for v in value)
        except (TypeError, ValueError):
            raise ValueError("cv_uncertainty must be a fraction, a callable f(opening [%]) "
                             "-> fraction, or a table (openings [%], fractions)") from None
        if xs.shape != sig.shape or xs.size < 2 or np.any(np.diff(xs) <= 0):
            raise ValueError("cv_uncertainty table needs >= 2 increasing openings [%], one "
                             "fraction each")
        check_in_range(xs, "cv_uncertainty openings", 0.0, 100.0, "%")
    check_in_range(sig, "cv_uncertainty", 0.0, 0.5)
    return tuple(float(v) for v in xs), tuple(float(v) for v in sig)


@lru_cache(maxsize=32)
def _table_cached(characteristic, uncertainty, fitted, fl, piping):
    tab = cv_table(characteristic)
    if piping is None or piping.is_line_size:
        fl_row = np.full(tab.shape[1], float(fl))
    else:  # IEC 60534-2-1: F_LP/F_P at the fitted Cv of each opening
        fl_row = np.asarray(piping.choked_fl(fitted.cv(tab[0]), fl), dtype=float)
    tab = np.ascontiguousarray(np.vstack([tab, np.interp(tab[0], *uncertainty), fl_row]))
    tab.flags.writeable = False
    return tab


def _table_of(characteristic, uncertainty, fitted, fl, piping):
    try:
        return _table_cached(characteristic, uncertainty, fitted, fl, piping)
    except TypeError:  # an unhashable characteristic: tabulate every time
        return _table_cached.__wrapped__(characteristic, uncertainty, fitted, fl, piping)
