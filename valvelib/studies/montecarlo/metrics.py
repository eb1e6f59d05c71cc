"""The metrics of one flow-loop run of a batch, computed in a numba kernel (``nogil``),
and the substeps at which a batch integrates the actuator (:data:`N_SUB`).

:func:`run_metrics` fills one :data:`MONTECARLO_METRICS` record from the engine's log:
the prediction error of Eq. 4 against the flow meter, the disk's tracking error, the flow
tracking and the hunting in holds.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ...core.blocks import Block, Field
from ...sim.flow import eq4_comparisons

__all__ = ["N_SUB", "N_SUB_TOLERANCE", "METRICS", "MONTECARLO_METRICS", "HOLD_AFTER",
           "SLIP_VELOCITY", "HOLD_BAND", "run_metrics", "comparisons"]


#: Metrics per run, in column order of the metric kernel, with units.
METRICS = {
    "flow_prediction_rms_pct": "% of reading",
    "flow_prediction_max_pct": "% of reading",
    "flow_prediction_bias_pct": "% of reading",
    "position_rms": "rad",
    "position_max": "rad",
    "flow_tracking_rms_pct_fs": "% of full scale",
    "hold_p2p": "rad",
    "hold_slips": "1",
    "hold_time": "s",
    "n_valid": "1",
}


#: A row is in a hold once the set point has been constant this long [s]; a slip there is
#: the disk's velocity relative to its reference rising above :data:`SLIP_VELOCITY` [rad/s]
#: (2.5·vs: gross sliding).
HOLD_AFTER = 2.0


SLIP_VELOCITY = 0.05


#: ... and while the reference stays within one encoder count (16 bit) over 0.2 s [rad].
HOLD_BAND = 2.0 * math.pi / 65536


#: The metric record of one run, filled by :func:`run_metrics`.
MONTECARLO_METRICS = Block("Monte Carlo metrics", [Field(k, u) for k, u in METRICS.items()])


# --------------------------------------------------------------------------- metric kernel
def comparisons(log, nrows, skip, dp_min, invalid_mask, window) -> np.ndarray:
    """The rows of a run's log that are valid comparisons of Eq. 4 with the flow meter:
    :func:`valvelib.sim.flow.eq4_comparisons`, the selection of
    :meth:`~valvelib.sim.flow.FlowResult.prediction_errors`, on the log's columns.

    Parameters
    ----------
    log : numpy.ndarray
        The engine's :data:`~valvelib.sim.flow.FLOW_LOG` records.
    nrows : int
        Rows filled.
    skip : float
        Start-up time left out [s].
    dp_min : float
        Valid region of Eq. 4: measured Δp (meter window) >= dp_min [Pa].
    invalid_mask : int
        Bit mask of the flow controller's flags that invalidate a sample
        (:func:`valvelib.sim.flow.invalid_mask`).
    window : int
        Logged rows per flow-meter window (a flag anywhere in it invalidates the sample).

    Returns
    -------
    numpy.ndarray of bool
        One entry per row.
    """
    rows = log[:nrows]
    ok = np.empty(nrows, dtype=np.bool_)
    eq4_comparisons(rows["t"], rows["meter_new"] > 0.5, rows["q_meter"], rows["q_pred_win"],
                    rows["dp_meas_win"], (rows["flags"].astype(np.int64) & invalid_mask) != 0,
                    float(skip), float(dp_min), int(window), ok)
    return ok


@njit(cache=True, nogil=True)
def run_metrics(log, theta, omega, nrows, ok, skip, full_scale, hold_after, hold_band,
                slip_velocity, res):
    """Metrics of one flow-loop run (its :data:`~valvelib.sim.flow.FLOW_LOG` rows).

    Parameters
    ----------
    log : numpy.ndarray
        The engine's log records.
    theta, omega : numpy.ndarray
        True disk angle [rad] and velocity [rad/s] of each row (the plant state's first
        two columns).
    nrows : int
        Rows filled.
    ok : numpy.ndarray of bool
        The rows that are valid comparisons of Eq. 4 with the flow meter
        (:func:`comparisons`: the selection of the flow result's own statistics).
    skip : float
        Start-up time left out of every metric [s].
    full_scale : float
        Full-scale flow of the loop [m³/s], > 0.
    hold_after : float
        A row is in a hold once the set point has been constant this long [s] ...
    hold_band : float
        ... and the disk-angle reference (which the flow controller keeps trimming) has
        stayed within this band over the last 0.2 s [rad].
    slip_velocity : float
        A slip is |ω| rising above this in a hold [rad/s].
    res : numpy.ndarray
        One :data:`MONTECARLO_METRICS` record, filled: RMS, max |·| and mean of the
        prediction error [% of reading], RMS and max |θ − θ_ref| [rad], RMS flow tracking
        error [% of full scale], the largest peak-to-peak of θ − θ_ref over a hold [rad],
        the slips in the holds (hunting) and the time spent in holds [s], number of valid
        samples. NaN where no valid sample.
    """
    hp2p = 0.0
    slips = 0
    n_hold = 0
    q_last = math.nan
    t_change = 0.0
    lo = math.inf
    hi = -math.inf
    moving = False
    s2 = 0.0
    smax = 0.0
    ssum = 0.0
    nv = 0
    p2 = 0.0
    pmax = 0.0
    q2 = 0.0
    nk = 0
    for i in range(nrows):
        o = log[i]
        if o.t < skip:
            continue
        e = theta[i] - o.theta_ref
        p2 += e * e
        if abs(e) > pmax:
            pmax = abs(e)
        if o.q_ref != q_last:          # a new set point: no hold yet
            q_last = o.q_ref
            t_change = o.t
        # a hold: the set point held for hold_after and the reference (which the flow
        # controller keeps trimming) still within one encoder count over the last 0.2 s
        still = o.t - t_change >= hold_after
        j = i
        # (the sample 0.2 s back counts: 1e-9 s for the float times)
        while still and j > 0 and o.t - log[j - 1].t <= 0.2 + 1e-9:
            j -= 1
            if abs(log[j].theta_ref - o.theta_ref) > hold_band:
                still = False
        if still:
            n_hold += 1
            lo = min(lo, e)
            hi = max(hi, e)
            hp2p = max(hp2p, hi - lo)
            fast = abs(omega[i]) > slip_velocity
            if fast and not moving:
                slips += 1
            moving = fast
        else:
            lo = math.inf
            hi = -math.inf
            moving = False
        d = (o.q - o.q_ref) / full_scale * 100.0
        q2 += d * d
        nk += 1
        if not ok[i]:
            continue
        qm = o.q_meter
        err = (o.q_pred_win - qm) / qm * 100.0
        s2 += err * err
        ssum += err
        if abs(err) > smax:
            smax = abs(err)
        nv += 1
    r = res[0]
    if nv > 0:
        r.flow_prediction_rms_pct = math.sqrt(s2 / nv)
        r.flow_prediction_max_pct = smax
        r.flow_prediction_bias_pct = ssum / nv
    else:
        r.flow_prediction_rms_pct = math.nan
        r.flow_prediction_max_pct = math.nan
        r.flow_prediction_bias_pct = math.nan
    if nk > 0:
        r.position_rms = math.sqrt(p2 / nk)
        r.position_max = pmax
        r.flow_tracking_rms_pct_fs = math.sqrt(q2 / nk)
    else:
        r.position_rms = math.nan
        r.position_max = math.nan
        r.flow_tracking_rms_pct_fs = math.nan
    r.hold_p2p = hp2p
    r.hold_slips = slips
    r.hold_time = n_hold * (log[1].t - log[0].t) if nrows > 1 else 0.0
    r.n_valid = nv


#: Actuator substeps per control period of a batch (see "Substeps" in the module
#: docstring) [1].
N_SUB = 1


#: Largest per-run difference of each metric between a batch at :data:`N_SUB` and one at
#: 10 substeps that counts as agreement (same seed and variations): twice what 10 and 20
#: substeps differ by over 1000 runs of ``flow_steps`` (largest of the seeds 0 and 1) [unit
#: of the metric]. For comparison, the metrics' spread over the runs (standard deviation):
#: 2.8, 3.4 and 5.8 % of reading, 2.2e-4 and 3.1e-3 rad, 0.42 % of full scale, 1.0e-4 rad,
#: 0.45 s.
N_SUB_TOLERANCE = {
    "flow_prediction_rms_pct": 0.018,
    "flow_prediction_max_pct": 0.21,
    "flow_prediction_bias_pct": 0.017,
    "position_rms": 8.5e-4,
    "position_max": 0.017,
    "flow_tracking_rms_pct_fs": 0.22,
    "hold_p2p": 2.3e-3,
    "hold_slips": 0.0,
    "hold_time": 3.2,
    "n_valid": 2.0,
}


# --------------------------------------------------------------------------- progress
