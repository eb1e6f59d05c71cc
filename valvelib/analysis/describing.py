"""Frequency-domain analysis of the disk-angle loop: margins and SMC chattering.

Beyond the paper. The sliding-mode controller's switching term (module
:mod:`valvelib.controllers.position`) is ``−η·sat(s/φ)`` (boundary layer φ) or, for
φ → 0, a relay ``−η·sign(s)``. Inside the layer the whole law is linear
(``controller.linear_equivalent()``), but the lags the rigid-body design ignores
(the drive's torque loop, the sample-and-hold, the backward-difference velocity
and its filter) make a thin layer chatter: a limit cycle of the sliding variable
``s = ė + λ·e``. This module predicts it with describing functions
(``ct.describing_function_response``), chooses the smallest boundary layer φ*
free of it, and measures limit cycles in runs of the nonlinear sampled-data simulation
(:func:`measure_limit_cycle`; :mod:`valvelib.studies.chattering` runs them).

The loop seen by the switching term
-----------------------------------
With the reference held (e = θ − θ_ref, ė from the filtered velocity), split the
controller's linear equivalent C(s) (from e_r = θ_ref − θ to τ) into the
switching part ``(η/φ)·(λ + D(s))`` and the rest ``C_rest(s)`` (equivalent
control ``(J·λ − B)·D`` plus, with compensation, the linearized LuGre observer),
``D(s) = s/(τ_f·s + 1)`` the velocity filter. ``C_rest`` is
``linear_equivalent()`` of the same controller with an infinitely wide layer. With
``P(s)`` the linearized actuator with its drive lag (presliding by default,
:meth:`~valvelib.models.actuator.ValveActuator.presliding_tf`) and ``E(s)`` a Padé model
of the loop delay, the switching term sees

.. math::

    s = -G_{sw}(s)\\,w, \\qquad
    G_{sw} = \\frac{(\\lambda + D)\\,P\\,E}{1 + P\\,E\\,C_{rest}}, \\qquad
    w = \\eta\\,\\mathrm{sat}(s/\\varphi) = \\frac{\\eta}{\\varphi}\\,\\mathrm{sat}_\\varphi(s).

So ``H = (η/φ)·G_sw`` against ``ct.saturation_nonlinearity(φ)`` (unit slope,
limits ±φ), or ``H = G_sw`` against :class:`RelayNonlinearity` ``(η)``. A limit
cycle needs ``H(jω)·N(A) = −1``: at a phase crossover ω_pc of G_sw with
``N(A) = φ/(η·|G_sw(jω_pc)|)``. Since N(A) <= 1, no limit cycle exists at ω_pc
once ``φ >= η·|G_sw(jω_pc)|``; hence

.. math::

    \\varphi^* = \\eta\\,\\max_{\\text{stable crossings}} |G_{sw}(j\\omega_{pc})|.

Delay model: the zero-order hold delays the command by Ts/2 on average, and the
backward difference (y_k − y_{k−1})/Ts estimates the velocity half a sample late;
near the chattering frequency the law is dominated by its velocity terms, so the
loop delay is modelled as ``E = pade(Ts + computation_delay)`` at the plant input
(the engine applies each command in the period it is computed, computation delay
0).

A crossing's limit cycle is *stable* (a sustained oscillation: chattering) when
the loop with the effective gain K = (η/φ)·N(A) slightly below its critical value
1/|G_sw(jω_pc)| is stable (a larger amplitude decays back) and slightly above
it unstable (a smaller amplitude grows): the Loeb criterion, checked on the
closed-loop poles of ``feedback(K·G_sw, 1)``. It does not depend on φ.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import NamedTuple

import control as ct
import numpy as np

from ..core.plotting import figure
from ..core.validate import check_int_at_least, check_nonnegative, check_positive

__all__ = [
    "RelayNonlinearity",
    "delay_model",
    "actuator_model",
    "loop_transfer",
    "LoopMargins",
    "margins_at_rest",
    "switching_loop",
    "phase_crossovers",
    "ChatteringPrediction",
    "predict_chattering",
    "critical_boundary_layer",
    "SimulatedLimitCycle",
    "measure_limit_cycle",
]


# =====================================================================================
# Nonlinearity
# =====================================================================================
class RelayNonlinearity(ct.DescribingFunctionNonlinearity):
    """Ideal relay ``y = η·sign(x)`` (the SMC's switching term for φ → 0).

    Describing function N(A) = 4·η/(π·A).

    Parameters
    ----------
    eta : float
        Relay level η [output unit, N·m for the SMC]; > 0.

    Examples
    --------
    >>> F = RelayNonlinearity(2.0)
    >>> float(F(-0.1)), round(F.describing_function(1.0), 6)
    (-2.0, 2.546479)
    """

    def __init__(self, eta):
        super().__init__()
        self.eta = float(check_positive(eta, "eta"))

    def __call__(self, x):
        return self.eta * np.sign(x)

    def _isstatic(self):
        return True

    def describing_function(self, A):
        """N(A) = 4η/(πA) for an input sinusoid of amplitude ``A`` > 0 [input unit]."""
        if A <= 0:
            raise ValueError("A must be > 0 for the relay's describing function")
        return 4.0 * self.eta / (math.pi * A)


# =====================================================================================
# Linear models of the loop
# =====================================================================================
def delay_model(Ts, computation_delay=0.0, order=4):
    """Padé model of the loop delay Ts (hold Ts/2 + backward difference Ts/2) + computation.

    Parameters
    ----------
    Ts : float
        Controller sample time [s]; > 0.
    computation_delay : float
        Extra delay between sampling and applying the command [s]; >= 0.
    order : int
        Padé order, >= 1.

    Returns
    -------
    control.TransferFunction
        E(s) ≈ exp(−s·(Ts + computation_delay)) [1].
    """
    Ts = float(check_positive(Ts, "Ts", "[s]"))
    computation_delay = float(check_nonnegative(computation_delay, "computation_delay", "[s]"))
    order = check_int_at_least(order, "order", 1)
    num, den = ct.pade(Ts + computation_delay, order)
    return ct.tf(num, den)


def actuator_model(actuator, regime="presliding", v0=None, theta0=math.pi / 4, dp=0.0):
    """Linearized actuator θ/τ_cmd with its drive lag, in one friction regime.

    Parameters
    ----------
    actuator : ValveActuator
        The plant.
    regime : {"presliding", "sliding", "rigid"}
        LuGre regime (see :meth:`~valvelib.models.actuator.ValveActuator.presliding_tf`,
        :meth:`~valvelib.models.actuator.ValveActuator.sliding_tf`), or ``"rigid"``: the
        friction perfectly compensated, 1/(J·s² + B·s) with the drive lag (what an
        exact friction compensation leaves of the sliding plant).
    v0 : float, optional
        Sliding velocity for ``regime="sliding"`` [rad/s].
    theta0 : float
        Operating angle (hydrodynamic stiffness) [rad].
    dp : float
        Pressure drop [Pa].

    Returns
    -------
    control.TransferFunction
        P(s) [rad/(N·m)].
    """
    if regime == "presliding":
        return actuator.presliding_tf(drive=True, theta0=theta0, dp=dp)
    if regime == "sliding":
        if v0 is None:
            raise ValueError("v0 [rad/s] is needed for regime='sliding'")
        return actuator.sliding_tf(v0, drive=True)
    if regime == "rigid":
        G = ct.tf([1.0], [actuator.inertia, actuator.damping, 0.0]) * ct.tf(
            [1.0], [actuator.drive_time_constant, 1.0])
        return ct.tf(G.num, G.den, inputs="tau", outputs="theta", name="rigid")
    raise ValueError(f"regime must be 'presliding', 'sliding' or 'rigid' (got {regime!r})")


def loop_transfer(actuator, controller, *, regime="presliding", v0=None, theta0=math.pi / 4,
                  dp=0.0, computation_delay=0.0, pade_order=4):
    """Loop transfer function L(s) = C(s)·E(s)·P(s) of a controller's linear equivalent.

    Parameters
    ----------
    actuator : ValveActuator
        The plant.
    controller : SlidingModeController or PIDController
        Its ``linear_equivalent()`` (e_r → τ) is C(s); ``Ts`` sets the delay model.
    regime, v0, theta0, dp
        Operating point of the plant (see :func:`actuator_model`).
    computation_delay : float
        Extra delay [s].
    pade_order : int
        Order of the delay's Padé approximation.

    Returns
    -------
    control.TransferFunction
        L(s) [1], input 'e', output 'theta'; use with ``ct.stability_margins``.
    """
    P = actuator_model(actuator, regime, v0, theta0, dp)
    E = delay_model(controller.Ts, computation_delay, pade_order)
    L = ct.tf(P) * E * ct.tf(controller.linear_equivalent())
    return ct.tf(L.num, L.den, inputs="e", outputs="theta", name=f"L_{controller.name}")


class LoopMargins(NamedTuple):
    """Gain and phase margins of a loop (:func:`margins_at_rest`).

    ``gain_margin`` [dB] and ``phase_margin`` [deg] (inf: no crossing), and where they are
    read, ``phase_crossover`` and ``gain_crossover`` [rad/s] (NaN: no crossing).
    """

    gain_margin: float
    phase_margin: float
    phase_crossover: float
    gain_crossover: float


def margins_at_rest(actuator, controller, *, theta0=math.pi / 4, dp=0.0, **loop_kw):
    """Gain and phase margins of ``controller`` on ``actuator`` at rest.

    ``ct.stability_margins`` of :func:`loop_transfer` in the presliding regime: the
    actuator's friction as the spring σ0 and damper σ1 + σ2 of its bristles at ``theta0``
    (a plant's TRUE friction, e.g. a :class:`~valvelib.models.friction.ValveShaftFriction`,
    or a commissioned model's LuGre), with its drive lag and the loop delay.

    Parameters
    ----------
    actuator : ValveActuator
        The plant the margins are taken on (the true actuator, or a model).
    controller : SlidingModeController or PIDController
        The controller (its linear equivalent).
    theta0 : float
        Disk angle [rad] (default mid travel).
    dp : float
        Pressure drop across the valve [Pa] (default 0: no hydrodynamic stiffness).
    **loop_kw
        Further :func:`loop_transfer` arguments (``computation_delay``, ``pade_order``).

    Returns
    -------
    LoopMargins
        GM [dB], PM [deg] and their crossovers [rad/s].

    Examples
    --------
    >>> from valvelib.controllers.sliding_mode import SlidingModeController
    >>> from valvelib.models.actuator import ValveActuator
    >>> from valvelib.models.friction import DN100_LUGRE
    >>> model = ValveActuator(friction=DN100_LUGRE)
    >>> m = margins_at_rest(ValveActuator(), SlidingModeController(model=model))
    >>> round(m.gain_margin, 1), round(m.phase_margin)   # the true valve: [dB], [deg]
    (7.3, 61)
    """
    gm, pm, _, wpc, wgc, _ = ct.stability_margins(
        loop_transfer(actuator, controller, theta0=theta0, dp=dp, **loop_kw))
    gm_db = 20.0 * math.log10(gm) if np.isfinite(gm) and gm > 0 else float("inf")
    pm = float(pm) if np.isfinite(pm) else float("inf")
    return LoopMargins(float(gm_db), pm, float(wpc), float(wgc))


def _velocity_filter(smc):
    return ct.tf([1.0, 0.0], [smc.filter_time_constant, 1.0])


def switching_loop(actuator, smc, *, regime="presliding", v0=None, theta0=math.pi / 4,
                   dp=0.0, computation_delay=0.0, pade_order=4):
    """G_sw(s): the linear loop seen by the SMC's switching term, s = −G_sw·w.

    ``w = η·sat(s/φ)`` is the switching torque [N·m]; see the module docstring.

    Parameters
    ----------
    actuator : ValveActuator
        The plant.
    smc : SlidingModeController
        The controller (its λ, the velocity filter, and the rest of its law).
    regime, v0, theta0, dp
        Plant operating point (see :func:`actuator_model`).
    computation_delay : float
        Extra delay [s].
    pade_order : int
        Padé order of the delay model.

    Returns
    -------
    control.TransferFunction
        G_sw(s) [rad/s per N·m], input 'w', output 's'.
    """
    from ..controllers.sliding_mode import SlidingModeController

    if not isinstance(smc, SlidingModeController):
        raise TypeError("smc must be a SlidingModeController")
    P = ct.tf(actuator_model(actuator, regime, v0, theta0, dp))
    E = delay_model(smc.Ts, computation_delay, pade_order)
    wide = dataclasses.replace(smc, phi=smc.eta * 1e15)   # η/φ → 0: the law without switching
    c_rest = ct.tf(wide.linear_equivalent())
    G = (smc.lam + _velocity_filter(smc)) * ct.feedback(P * E, c_rest)
    G = ct.minreal(G, tol=1e-9, verbose=False)
    return ct.tf(G.num, G.den, inputs="w", outputs="s", name="G_sw")


def phase_crossovers(G, w_min=1.0, w_max=None, n=4000):
    """Frequencies where G(jω) crosses the negative real axis, with |G| there.

    Parameters
    ----------
    G : control.LTI
        Continuous-time transfer function.
    w_min, w_max : float
        Search band [rad/s] (w_max default 1e4).
    n : int
        Grid points (log-spaced), refined by bisection.

    Returns
    -------
    list of (float, float)
        (ω_pc [rad/s], |G(jω_pc)|), ascending in ω.
    """
    w_max = 1e4 if w_max is None else float(w_max)
    w = np.logspace(math.log10(w_min), math.log10(w_max), n)
    H = G(1j * w)
    tf = G if isinstance(G, ct.TransferFunction) else ct.tf(G)
    num, den = (np.asarray(c[0][0], dtype=float) for c in (tf.num, tf.den))

    def value(wi):   # G(jω) as G(1j*ω) computes it, without its per-call overhead
        return complex(np.polyval(num, 1j * wi) / np.polyval(den, 1j * wi))

    out = []
    for i in np.nonzero(np.sign(H.imag[:-1]) != np.sign(H.imag[1:]))[0]:
        lo, hi = w[i], w[i + 1]
        side = np.sign(value(lo).imag)   # lo keeps its side of the axis as it moves
        for _ in range(60):
            mid = math.sqrt(lo * hi)
            if np.sign(value(mid).imag) == side:
                lo = mid
            else:
                hi = mid
        wc = math.sqrt(lo * hi)
        val = value(wc)
        if val.real < 0:
            out.append((wc, abs(val)))
    return out


def _solve_amplitude(F, target, a0):
    """A > 0 with N(A) = target for a DF decreasing in A (saturation, relay), or None."""
    lo, hi = a0, a0
    for _ in range(200):
        if F.describing_function(lo) > target:
            break
        lo *= 0.5
    for _ in range(200):
        if F.describing_function(hi) < target:
            break
        hi *= 2.0
    if not F.describing_function(lo) >= target >= F.describing_function(hi):
        return None
    for _ in range(200):
        mid = math.sqrt(lo * hi)
        if F.describing_function(mid) > target:
            lo = mid
        else:
            hi = mid
    return math.sqrt(lo * hi)


def _crossing_is_stable_cycle(G, magnitude, rel=0.02):
    """Loeb criterion at a crossing: stable below the critical gain, unstable above."""
    k_c = 1.0 / magnitude

    def stable(k):
        return bool(np.all(ct.feedback(k * G, 1).poles().real < 0))

    return stable(k_c * (1 - rel)) and not stable(k_c * (1 + rel))


# =====================================================================================
# Prediction
# =====================================================================================
@dataclass
class ChatteringPrediction:
    """Describing-function prediction of the SMC's switching limit cycle.

    Attributes
    ----------
    H : control.TransferFunction
        Linear part against ``F`` [1]: (η/φ)·G_sw for the saturation, G_sw/g_ref for
        the relay (g_ref = the largest |G_sw| at a phase crossover).
    F : control.DescribingFunctionNonlinearity
        ``ct.saturation_nonlinearity(φ)`` or :class:`RelayNonlinearity` ``(η·g_ref)``.
    response : control.DescribingFunctionResponse
        The result of ``ct.describing_function_response(H, F, amplitudes, omega)``.
    intersections : list of (float, float)
        (A [rad/s], ω [rad/s]) of every intersection below the Nyquist frequency.
    stable : list of bool
        Whether each intersection is a stable limit cycle (Loeb criterion).
    frequency : float
        ω of the predicted chattering (the stable cycle of largest ω) [rad/s], NaN if none.
    amplitude : float
        Its amplitude of the sliding variable s (first harmonic) [rad/s], NaN if none.
    amplitude_theta : float
        The corresponding first-harmonic amplitude of the disk angle [rad].
    """

    H: object
    F: object
    response: object
    intersections: list
    stable: list
    frequency: float
    amplitude: float
    amplitude_theta: float
    G_sw: object = field(repr=False, default=None)

    @property
    def chatters(self) -> bool:
        """True if a stable limit cycle is predicted."""
        return bool(np.isfinite(self.frequency))

    def plot(self, label: str = "prediction"):
        """H(jω) against −1/N(A) (:func:`valvelib.plots.describing.plot_describing_function`)."""
        return figure("plot_describing_function", {label: self})


def predict_chattering(actuator, smc, *, nonlinearity="saturation", amplitudes=None,
                       omega=None, G_sw=None, **loop_kw):
    """Predict the chattering limit cycle with ``ct.describing_function_response``.

    Parameters
    ----------
    actuator : ValveActuator
        The plant.
    smc : SlidingModeController
        The controller; its φ and η set the nonlinearity.
    nonlinearity : {"saturation", "relay"}
        Boundary layer (η·sat(s/φ)) or ideal switching (η·sign(s)).
    amplitudes : array_like, optional
        Amplitudes of s to scan [rad/s] (default φ·[1, 1e3] log-spaced, or
        η·|G_sw|·[1e-3, 10] for the relay).
    omega : array_like, optional
        Frequencies [rad/s] (default 1 rad/s to just below the Nyquist
        frequency π/Ts).
    G_sw : control.TransferFunction, optional
        ``switching_loop(actuator, smc, **loop_kw)`` if the caller has it already (it does
        not depend on φ or η, so a scan of either computes it once).
    **loop_kw
        Passed to :func:`switching_loop` (regime, v0, theta0, dp, computation_delay,
        pade_order).

    Returns
    -------
    ChatteringPrediction

    See Also
    --------
    critical_boundary_layer : the thinnest layer without a limit cycle.
    valvelib.studies.chattering.simulate_limit_cycle : the simulated limit cycle.

    References
    ----------
    .. [1] A. Gelb, W. E. Vander Velde, Multiple-Input Describing Functions and Nonlinear System
       Design, McGraw-Hill, 1968.
    .. [2] J.-J. E. Slotine, W. Li, Applied Nonlinear Control, Prentice Hall, 1991, chapter 7
       (sliding control, the boundary layer).
    """
    G = switching_loop(actuator, smc, **loop_kw) if G_sw is None else G_sw
    w_nyq = math.pi / smc.Ts
    if omega is None:
        omega = np.logspace(0.0, math.log10(0.98 * w_nyq), 500)
    omega = np.asarray(check_positive(omega, "omega", "[rad/s]"), dtype=float)
    if nonlinearity == "saturation":
        H = (smc.eta / smc.phi) * G
        F = ct.saturation_nonlinearity(smc.phi)
        if amplitudes is None:
            amplitudes = smc.phi * np.logspace(1e-6, 3.0, 150)
    elif nonlinearity == "relay":
        # H·N(A) = G·4η/(πA) is kept, but normalised (H = G/g_ref, relay level η·g_ref)
        # so that |H| ~ 1 near the crossings: python-control's intersection test skips
        # segment pairs whose cross product is below 1e-8, which the raw |G| ~ 1e-3
        # would trip.
        mags = [m for _, m in phase_crossovers(G, 1.0, 0.98 * w_nyq)] or [1e-3]
        g_ref = max(mags)
        H = G / g_ref
        F = RelayNonlinearity(smc.eta * g_ref)
        if amplitudes is None:
            amplitudes = smc.eta * np.geomspace(0.1 * min(mags), 10 * max(mags), 150)
    else:
        raise ValueError(f"nonlinearity must be 'saturation' or 'relay' (got {nonlinearity!r})")
    amplitudes = np.asarray(check_positive(amplitudes, "amplitudes", "[rad/s]"), dtype=float)
    resp = ct.describing_function_response(H, F, amplitudes, omega, warn_nyquist=False,
                                           refine=False)
    # Both nonlinearities are odd and memoryless, so N(A) is real and every
    # intersection lies on a phase crossover of H: refine each coarse one exactly
    # there (ω_pc by bisection, then N(A) = 1/|H(jω_pc)| by bisection in A).
    crossings = phase_crossovers(H, float(omega.min()), float(omega.max()))
    inter = []
    for a0, w0 in resp.intersections:
        if not crossings or not 0 < w0 < w_nyq:
            continue
        wc, mag = min(crossings, key=lambda c: abs(math.log(c[0] / w0)))
        a = _solve_amplitude(F, 1.0 / mag, float(a0))
        if a is not None and (a, wc) not in inter:
            inter.append((a, wc))
    stable = []
    for _a, w in inter:
        stable.append(_crossing_is_stable_cycle(G, abs(complex(G(1j * w)))))
    cycles = [iw for iw, st in zip(inter, stable, strict=True) if st]
    if cycles:
        a, w = max(cycles, key=lambda aw: aw[1])
        sel = complex((smc.lam + _velocity_filter(smc))(1j * w))
        a_theta = a / abs(sel)
    else:
        a = w = a_theta = float("nan")
    return ChatteringPrediction(H, F, resp, inter, stable, w, a, a_theta, G)


def critical_boundary_layer(actuator, smc, **loop_kw):
    """Smallest boundary layer φ* [rad/s] for which no chattering limit cycle is predicted.

    φ* = η·max |G_sw(jω_pc)| over the phase crossovers ω_pc below the Nyquist
    frequency whose limit cycle would be stable; φ >= φ* leaves −1/N(A) <= −1
    outside the Nyquist curve of (η/φ)·G_sw there.

    Parameters
    ----------
    actuator : ValveActuator
        The plant.
    smc : SlidingModeController
        The controller (φ itself is irrelevant; η, λ, filter and the rest count).
    **loop_kw
        Passed to :func:`switching_loop`.

    Returns
    -------
    float
        φ* [rad/s] (0.0 if no crossing gives a stable cycle).
    """
    G = switching_loop(actuator, smc, **loop_kw)
    crossings = phase_crossovers(G, 1.0, 0.98 * math.pi / smc.Ts)
    mags = [m for _, m in crossings if _crossing_is_stable_cycle(G, m)]
    return smc.eta * max(mags) if mags else 0.0


# =====================================================================================
# Simulation side
# =====================================================================================
@dataclass(frozen=True)
class SimulatedLimitCycle:
    """Limit cycle measured in a simulated run (first harmonic of the dominant frequency).

    Attributes
    ----------
    frequency : float
        Dominant angular frequency of s [rad/s].
    amplitude : float
        First-harmonic amplitude of s at that frequency [rad/s].
    amplitude_theta : float
        First-harmonic amplitude of the disk angle [rad].
    peak_to_peak : float
        Peak-to-peak of s in the window [rad/s].
    chatters : bool
        amplitude > threshold (a sustained switching limit cycle).
    """

    frequency: float
    amplitude: float
    amplitude_theta: float
    peak_to_peak: float
    chatters: bool


def _first_harmonic(t, y, w):
    M = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t)])
    c, *_ = np.linalg.lstsq(M, y, rcond=None)
    return float(math.hypot(c[0], c[1]))


def measure_limit_cycle(result, skip, threshold):
    """Measure the oscillation of ``control/s`` in a run after ``skip`` seconds.

    The dominant frequency is the largest peak of the windowed spectrum, refined
    by maximising the first-harmonic least-squares amplitude around it.

    Parameters
    ----------
    result : PositionResult
        An SMC run (it has ``control/s``).
    skip : float
        Transient to discard [s]; >= 0.
    threshold : float
        First-harmonic amplitude of s above which the run counts as chattering
        [rad/s] (e.g. φ/2); >= 0.

    Returns
    -------
    SimulatedLimitCycle
    """
    skip = float(check_nonnegative(skip, "skip", "[s]"))
    threshold = float(check_nonnegative(threshold, "threshold", "[rad/s]"))
    t = result.time
    m = t >= skip
    if np.count_nonzero(m) < 16:
        raise ValueError("skip leaves fewer than 16 samples to analyse")
    tt, s, th = t[m] - t[m][0], result["control/s"][m], result["position/theta"][m]
    s0 = s - s.mean()
    dt = tt[1] - tt[0]
    spec = np.abs(np.fft.rfft(s0 * np.hanning(s0.size), 8 * s0.size))
    f = np.fft.rfftfreq(8 * s0.size, dt)
    k = int(np.argmax(spec[1:]) + 1)
    w0 = 2 * math.pi * f[k]
    grid = w0 * np.linspace(0.98, 1.02, 41) if w0 > 0 else [w0]
    amps = [_first_harmonic(tt, s0, w) for w in grid]
    j = int(np.argmax(amps))
    w = float(grid[j])
    a = float(amps[j])
    a_th = _first_harmonic(tt, th - th.mean(), w)
    return SimulatedLimitCycle(w, a, a_th, float(np.ptp(s)), bool(a > threshold))
