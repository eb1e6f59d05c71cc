"""Sliding-mode disk-angle controller with LuGre friction compensation (paper Section 4).

Sliding-mode law (``SlidingModeController``)
--------------------------------------------
With the nominal model J·θ̈ = τ − B·θ̇ − F (J inertia, B viscous damping, F the
LuGre friction of Eq. 5):

.. math::

    s = \\dot e + \\lambda e, \\qquad
    \\tau = \\underbrace{J(\\ddot\\theta_{ref} - \\lambda\\dot e)
    + B\\hat\\omega}_{\\text{equivalent control}}
    + \\hat F + \\hat d - \\eta\\,\\mathrm{sat}(s/\\phi)

so that J·ṡ = −η·sat(s/φ) + (F̂ − F) + (d̂ − T_load): outside the boundary layer
|s| <= φ the state reaches it in finite time if η exceeds the mismatch. ``d̂`` is a
load-torque estimate (the water's torque on the disk, unknown to a positioner that
measures only the angle): d̂' = −γ·s (``load_gain`` γ), with back-calculation
anti-windup. ``F̂`` is the LuGre compensation, built on the observer of Canudas de
Wit, Olsson, Åström and Lischinsky (1995, IEEE TAC 40(3), Sec. V):

.. math::

    \\dot{\\hat z} = \\hat\\omega - \frac{|\\hat\\omega|}{g(\\hat\\omega)}\\hat z - k\\,e, \\qquad
    \\dot z_r = \\dot\theta_{ref} - \frac{|\\dot\theta_{ref}|}{g(\\dot\theta_{ref})} z_r,

    \\hat F = \\kappa\\,(\\sigma_0\\hat z + \\sigma_1\\dot{\\hat z})
            + (1 - \\kappa)\\,(\\sigma_0 z_r + \\sigma_1 \\dot z_r) + \\sigma_2\\hat\\omega

(Eqs. 5-7 with the observer correction −k·e; ``k = observer_gain``). Only the fraction
κ (``kappa``, default 0.5) of the bristle force comes from the observer, which follows
the measured motion; the rest comes from the bristle state z_r of the *reference* motion
(a feedforward, no feedback). The reason is the loop at rest: there ẑ follows θ, so the
observer's σ0·ẑ cancels the presliding spring σ0 of the plant. Cancelled exactly (κ = 1)
the loop keeps about 0.6 dB of gain margin, and a plant whose σ0 is 15-20 % below the model's
is left with a net negative stiffness: the disk hunts. With κ = 0.5 the plant keeps
σ0 − κ·σ̂0 >= 0.3·σ̂0 of its spring for any σ0 down to 0.8·σ̂0 (0.2·σ̂0 at 0.7·σ̂0), the
nominal loop has about 7 dB and 60° of margin, and while the reference moves z_r
supplies the other half of the Coulomb and Stribeck torque, so the tracking keeps the
benefit of the full compensation. ẑ is projected on the LuGre invariant set
|ẑ| <= Fs/σ0 (the correction fades out near the bound, so the load torque cannot hide in
the bristle estimate; it goes to d̂ instead). The
discrete update is the exact solution of this linear-in-ẑ equation over one
period with ω̂ and e held, built from :func:`valvelib.models.friction.lugre_step`; the
compensation held over the period uses the period's mean bristle rate
(ẑ⁺ − ẑ)/Ts and mean deflection (ẑ + ẑ⁺)/2 (and the same for z_r). (An explicit ẑ̇ from
the start of the period, with a·Ts = |ω̂|·Ts/g(ω̂) of order 1 in sliding, makes the σ1·ẑ̇
term a destabilising velocity feedback at 1 ms.) Inside the boundary layer the law is
linear, a PD (plus the load adaptation's and, with compensation, the observer's integral
action), which is what :meth:`SlidingModeController.linear_equivalent` returns.

The controller is a :class:`~valvelib.controllers.position.PositionController`: its
kernel :func:`smc_update` runs in the engines; :meth:`SlidingModeController.nlsys` is its
continuous-time twin for python-control.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from ..core.blocks import Block, fields
from ..core.validate import check_finite, check_nonnegative, check_positive, check_scalar
from ..models.friction import FrictionModel, LuGre, lugre_zdot
from ..models.friction.cores import eq5_bristle, eq6_relaxation_fast, eq6_relaxed
from ..models.instruments import AngleSensor
from .position import (
    COMMON_MEMORY,
    COMMON_PARAMETERS,
    PositionController,
    check_ts_cutoff,
    clip_torque,
    finish,
    measure,
    nominal_parameters,
)

if TYPE_CHECKING:  # python-control is imported where it is used
    import control as ct

__all__ = ["SlidingModeController", "SMC_PARAMETERS", "SMC_MEMORY", "smc_update",
           "smc_compensation"]

#: Parameter record of :func:`smc_update`: gains, the nominal model and its LuGre friction.
SMC_PARAMETERS = Block("SlidingModeController parameters", [*COMMON_PARAMETERS, *fields("""
    lam            1/s        sliding-surface slope λ
    eta            N·m        switching gain η
    phi            rad/s      boundary-layer width φ
    inertia        kg·m²      nominal J
    damping        N·m·s/rad  nominal B
    compensation   1          1.0: LuGre observer compensation on
    observer_gain  1/s        observer correction gain k
    kappa          1          fraction κ of the bristle force compensated from the observer
    load_gain      N·m/rad    load-torque adaptation gain γ
    sigma0         N·m/rad    nominal σ0
    sigma1         N·m·s/rad  nominal σ1
    sigma2         N·m·s/rad  nominal σ2
    fc             N·m        nominal Fc
    fs             N·m        nominal Fs
    vs             rad/s      nominal vs
""")])

#: Memory record of :func:`smc_update`: the common fields, the sliding variable, the
#: observer's bristle state and compensation torque, the load estimate.
SMC_MEMORY = Block("SlidingModeController memory", [*COMMON_MEMORY, *fields("""
    s     rad/s  sliding variable s = ė + λ·e
    zhat  rad    observer bristle state ẑ
    zref  rad    bristle state of the reference motion
    fhat  N·m    friction compensation F̂
    dhat  N·m    load-torque estimate d̂
""")])


@njit(cache=True, inline="always")
def smc_compensation(kappa, zh, zhd, zr, zrd, w, sigma0, sigma1, sigma2):
    """The LuGre compensation F̂ = κ·(σ0·ẑ + σ1·ẑ̇) + (1 − κ)·(σ0·z_r + σ1·ż_r) + σ2·ω̂ [N·m].

    Eq. 5 (:func:`valvelib.models.friction.cores.eq5_bristle` for its bristle part) on the
    observer's bristle state ``zh``, ``zhd`` and on that of the reference motion ``zr``,
    ``zrd`` [rad, rad/s], blended by the fraction ``kappa`` [-], with the viscous part at
    the velocity estimate ``w`` [rad/s]; σ0, σ1, σ2 the nominal LuGre parameters. The
    discrete kernel :func:`smc_update` passes the period's means, the continuous
    :meth:`SlidingModeController.nlsys` the instantaneous states.
    """
    return (kappa * eq5_bristle(zh, zhd, sigma0, sigma1)
            + (1.0 - kappa) * eq5_bristle(zr, zrd, sigma0, sigma1) + sigma2 * w)


@njit(cache=True)
def smc_update(y, r, rd, rdd, p, m):
    """One period of the SMC: the torque command [N·m] (finite, within ±torque_limit).

    Parameters
    ----------
    y : float
        Measured disk angle [rad]; a non-finite value is held (last valid).
    r, rd, rdd : float
        Reference [rad], its velocity [rad/s] and acceleration [rad/s²].
    p : numpy.ndarray
        ``SlidingModeController.params()``.
    m : numpy.ndarray
        ``SlidingModeController.initial_memory()``, updated in place.

    Returns
    -------
    float
        Torque command [N·m]; ``m`` holds the period's s, ẑ, F̂, d̂.
    """
    c = p[0]
    q = m[0]
    valid = measure(y, c.ts, c.alpha, m)
    if not valid and q.init == 0.0:
        q.s = 0.0
        return finish(0.0, 0.0, m)   # nothing measured yet: zero torque, wait
    w = q.omega
    e = q.y_last - r  # measured minus reference [rad]
    ed = w - rd
    lam = c.lam
    s = ed + lam * e
    x = s / c.phi
    if x > 1.0:
        x = 1.0
    elif x < -1.0:
        x = -1.0
    u = c.inertia * (rdd - lam * ed) + c.damping * w - c.eta * x
    fhat = 0.0
    if c.compensation > 0.0:
        zh = q.zhat
        ts = c.ts
        # Exact solution over the period of ż = (ω̂ − k·e) − a·ẑ, a = |ω̂|/g(ω̂),
        # with ω̂ and e held: lugre_step gives the homogeneous part and the
        # ω̂-forced part; the correction enters through ∫₀^Ts e^(−a·t) dt = φ1.
        if w != 0.0:
            zss, em1 = eq6_relaxation_fast(w, ts, c.sigma0, 1.0 / c.sigma0, c.fc, c.fs - c.fc,
                                   1.0 / c.vs)
            phi1 = -zss * em1 / w           # = lugre_step(0, ω̂, Ts)/ω̂
            zfree = eq6_relaxed(zh, zss, em1)  # = lugre_step(ẑ, ω̂, Ts)
        else:
            phi1 = ts
            zfree = zh
        # Projection on the LuGre invariant set |z| <= Fs/σ0 (Canudas de Wit et al.
        # 1995, Property 1): the correction −k·e fades out as it pushes ẑ towards the
        # bound, so the estimate stays a physical bristle deflection and a load
        # torque cannot hide in it (that is d̂'s job). Eq. 6 alone keeps |ẑ| <= Fs/σ0.
        zmax = c.fs / c.sigma0
        corr = -c.observer_gain * e
        if corr * zh > 0.0:
            rel = zh / zmax
            corr *= max(0.0, 1.0 - rel * rel)
        zn = zfree + corr * phi1
        if zn > zmax:
            zn = zmax
        elif zn < -zmax:
            zn = -zmax
        # Compensation held over the period: its mean bristle rate and the
        # trapezoidal mean deflection (→ Eq. 5 with ẑ, ẑ̇ as Ts → 0).
        zhd = (zn - zh) / ts
        # the bristle state of the reference motion (Eq. 6 driven by θ̇_ref, exact step)
        zr = q.zref
        if rd != 0.0:
            zss_r, em1_r = eq6_relaxation_fast(rd, ts, c.sigma0, 1.0 / c.sigma0, c.fc, c.fs - c.fc,
                                       1.0 / c.vs)
            zrn = zr - (zss_r - zr) * em1_r
        else:
            zrn = zr
        zrd = (zrn - zr) / ts
        # F̂: the fraction κ of the bristle force from the observer, the rest from the
        # reference motion, and the viscous part at the measured velocity
        kap = c.kappa
        fhat = smc_compensation(kap, 0.5 * (zh + zn), zhd, 0.5 * (zr + zrn), zrd, w,
                                c.sigma0, c.sigma1, c.sigma2)
        if valid:
            q.zhat = zn
            q.zref = zrn
    dh = q.dhat
    u += fhat + dh
    tau, sat = clip_torque(u, c.torque_limit)
    gam = c.load_gain
    if valid and gam > 0.0:
        # load-torque adaptation d̂' = −γ·s + λ·(τ_sat − τ) (back-calculation anti-windup
        # with tracking time 1/λ)
        q.dhat = dh + c.ts * (-gam * s + lam * (tau - u))
    q.s = s
    q.fhat = fhat
    return finish(tau, sat, m)


@dataclass(frozen=True)
class SlidingModeController(PositionController):
    """Discrete sliding-mode disk-angle controller with LuGre observer compensation.

    s = ė + λ·e with e = θ_m − θ_ref; τ = J(θ̈_ref − λ·ė) + B·ω̂ + F̂ + d̂ − η·sat(s/φ), clipped
    to ±torque_limit; d̂' = −γ·s the load-torque adaptation; F̂ from the bristle observer of
    Canudas de Wit et al. (1995) on the
    paper's LuGre model (Eqs. 5-7), see the module docstring. J, B and the LuGre
    parameters are the *nominal* ones of ``model`` (the controller's belief, which may
    differ from the plant it is run on).

    The defaults are tuned for the DN100 actuator (J ≈ 0.103 kg·m², 2 ms drive lag) at
    Ts = 1 ms: inside the layer the law is a PD with kd ≈ η/φ = 20 N·m·s/rad, i.e. a
    velocity-loop crossover ≈ (η/φ)/J ≈ 190 rad/s, where the drive lag, the 70 Hz
    velocity filter and the sample-and-hold together take 56° of phase (a thinner
    layer chatters, see notebook 03); λ = 30 1/s sits well below that crossover; η = 60
    N·m exceeds the break-away torque Fs = 42 N·m; k = 30 1/s makes the observer's
    integral action fast enough to remove the residual friction error within ~0.1 s, and
    with the 70 Hz filter (less encoder noise in ω̂, less dither of the held disk) keeps
    the creep of a held disk within 4 encoder counts on slow drives too (a population of
    plants with 1-8 ms drives: 10 1/s and 100 Hz left 6.9 counts at the 95th percentile);
    γ = 1200 N·m/rad (an integral gain γ·λ = 36000 N·m/(rad·s)) rejects the hydrodynamic
    torque and settles the creep of the bristles at a held reference within ~2 s;
    κ = 0.5 (see the module docstring) keeps the loop at rest robust to ±30 % of friction
    mismatch.

    Parameters
    ----------
    lam : float
        Sliding-surface slope λ, > 0 [1/s].
    eta : float
        Switching gain η, > 0 [N·m] (must exceed the unmodelled torque).
    phi : float
        Boundary-layer width φ of the saturation, > 0 [rad/s].
    Ts : float
        Sample time, > 0 [s].
    friction_compensation : bool
        Add the observer-based LuGre compensation F̂ (False: the plain-SMC baseline).
    observer_gain : float
        Observer correction gain k of ẑ̇ = ω̂ − |ω̂|/g(ω̂)·ẑ − k·e, >= 0 [1/s].
    kappa : float
        Fraction κ of the bristle force compensated from the observer, in (0, 1] [-]; the
        rest comes from the reference motion.
    load_gain : float
        Load-torque adaptation gain γ of d̂' = −γ·s, >= 0 (0 = off) [N·m/rad]; inside the
        layer an integral action of gain γ·λ.
    model : ValveActuator or dict
        Nominal model, required: inertia [kg·m²], damping [N·m·s/rad], friction (a
        :class:`~valvelib.models.friction.FrictionModel`; the compensation needs one that
        offers the observer's terms, :meth:`~valvelib.models.friction.FrictionModel.observer_terms`,
        as LuGre does), torque_limit [N·m]; for the paper's valve its commissioned model,
        :func:`valvelib.sim.commissioning.commissioned_actuator` (J and B from its drive
        test, the LuGre identified on its torque rig), never the plant's truth. There is no
        default: without it the controller raises a TypeError that says what to pass.
    torque_limit : float, optional
        Command saturation, > 0 [N·m]; default the model's.
    velocity_filter_cutoff : float
        Cut-off of the velocity filter, below 1/(2·Ts) [Hz].
    angle_sensor : AngleSensor
        The encoder the controller reads (used by :func:`valvelib.sim.position.simulate`).

    Raises
    ------
    ValueError
        If a gain is not positive and finite, ``Ts <= 0``, or the cut-off is not below
        Nyquist; TypeError if ``model`` is missing or lacks the nominal parameters.

    See Also
    --------
    valvelib.controllers.pid.PIDController : the baseline.
    valvelib.analysis.design.design_position_loop : its gains for a valve file.
    valvelib.analysis.describing.predict_chattering : its boundary layer.

    References
    ----------
    .. [1] "Flow control system design without flow meter sensor", Sensors and Actuators A:
       Physical, 2012, Section 4 (sliding-mode position control with LuGre compensation).
    .. [2] J.-J. E. Slotine, W. Li, Applied Nonlinear Control, Prentice Hall, 1991, chapter 7
       (sliding control, the boundary layer).
    .. [3] C. Canudas de Wit, H. Olsson, K. J. Åström, P. Lischinsky, "A new model for control of
       systems with friction", IEEE Transactions on Automatic Control 40(3), 419-425, 1995,
       Section V (the friction observer).

    Examples
    --------
    >>> from valvelib.models.friction import DN100_LUGRE
    >>> nominal = {"inertia": 0.05, "damping": 0.5, "torque_limit": 150.0,
    ...            "friction": DN100_LUGRE}
    >>> smc = SlidingModeController(lam=30.0, eta=60.0, phi=0.5, model=nominal,
    ...                             friction_compensation=False)
    >>> tau, mem = smc.step(y=0.0, r=0.01)   # s = λ·e = −0.3 rad/s, inside the layer
    >>> round(tau, 6)                          # −η·s/φ
    36.0
    >>> from valvelib.sim.commissioning import commissioned_actuator
    >>> smc = SlidingModeController(model=commissioned_actuator(0))   # the commissioned J, B
    >>> kp, kd = smc.pd_gains()
    >>> round(kp, 1), round(kd, 1)
    (600.0, 22.6)
    """

    lam: float = 30.0
    eta: float = 60.0
    phi: float = 3.0
    Ts: float = 1e-3
    friction_compensation: bool = True
    observer_gain: float = 30.0
    load_gain: float = 1200.0
    kappa: float = 0.5
    model: object = field(default=None, repr=False, compare=False)
    torque_limit: float | None = None
    velocity_filter_cutoff: float = 70.0
    angle_sensor: AngleSensor = field(default_factory=AngleSensor)
    inertia: float = field(init=False)
    damping: float = field(init=False)
    friction: FrictionModel | None = field(init=False)
    observer: LuGre | None = field(init=False, repr=False, compare=False)

    PARAMETERS = SMC_PARAMETERS
    MEMORY = SMC_MEMORY
    update = staticmethod(smc_update)

    def __post_init__(self):
        set_ = object.__setattr__
        set_(self, "lam", check_scalar(self.lam, "lam", check_positive, "[1/s]"))
        set_(self, "eta", check_scalar(self.eta, "eta", check_positive, "[N·m]"))
        set_(self, "phi", check_scalar(self.phi, "phi", check_positive, "[rad/s]"))
        set_(self, "observer_gain",
             check_scalar(self.observer_gain, "observer_gain", check_nonnegative, "[1/s]"))
        set_(self, "load_gain",
             check_scalar(self.load_gain, "load_gain", check_nonnegative, "[N·m/rad]"))
        kappa = check_scalar(self.kappa, "kappa", check_finite, "[-]")
        if not 0.0 < kappa <= 1.0:
            raise ValueError(f"kappa must be within (0, 1] [-] (got {kappa:g})")
        set_(self, "kappa", kappa)
        ts, fc = check_ts_cutoff(self.Ts, self.velocity_filter_cutoff)
        set_(self, "Ts", ts)
        set_(self, "velocity_filter_cutoff", fc)
        set_(self, "friction_compensation", bool(self.friction_compensation))
        j, b, fr, lim = nominal_parameters(self.model, "SlidingModeController")
        terms = fr.observer_terms() if isinstance(fr, FrictionModel) else None
        if self.friction_compensation:
            if fr is None:
                raise ValueError("friction_compensation=True needs model.friction, a friction "
                                 "model that offers the observer's terms")
            if terms is None:
                raise TypeError(f"friction_compensation=True needs a model.friction that offers "
                                f"the observer's terms (FrictionModel.observer_terms(): the "
                                f"LuGre parameters of Eqs. 5-7); {type(fr).__name__} offers "
                                f"none")
        elif terms is None:
            fr = None  # the plain SMC does not use the model's friction
        set_(self, "inertia", j)
        set_(self, "damping", b)
        set_(self, "friction", fr)
        set_(self, "observer", None if terms is None else LuGre(*terms))
        if self.torque_limit is None:
            set_(self, "torque_limit", lim)
        else:
            set_(self, "torque_limit", check_scalar(self.torque_limit, "torque_limit",
                                                    check_positive, "[N·m]"))
        self._check_sensor()

    @property
    def name(self) -> str:
        """Short label, ``"SMC+LuGre"`` or ``"SMC"``."""
        return "SMC+LuGre" if self.friction_compensation else "SMC"

    @property
    def boundary_layer_gain(self) -> float:
        """Gain of the switching term inside the boundary layer, η/φ [N·m·s/rad]."""
        return self.eta / self.phi

    def params(self) -> np.ndarray:
        """The kernel's :data:`SMC_PARAMETERS` record [SI] (LuGre fields 1.0 without a model)."""
        fr = self.observer
        lug = ({k: getattr(fr, k) for k in ("sigma0", "sigma1", "sigma2", "fc", "fs", "vs")}
               if fr is not None else dict.fromkeys(
                   ("sigma0", "sigma1", "sigma2", "fc", "fs", "vs"), 1.0))
        return SMC_PARAMETERS.pack(
            **self.common_parameters(), lam=self.lam,
            eta=self.eta, phi=self.phi, inertia=self.inertia, damping=self.damping,
            compensation=1.0 if self.friction_compensation else 0.0,
            observer_gain=self.observer_gain, load_gain=self.load_gain, kappa=self.kappa,
            **lug)

    def signals(self) -> dict:
        """Velocity estimate, sliding variable, load estimate and (with compensation) the
        observer's bristle state and compensation torque."""
        out = {**super().signals(), "s": ("control/s", "rad/s", "sliding variable"),
               "dhat": ("control/load_estimate", "N·m", "load-torque estimate")}
        if self.friction_compensation:
            out["zhat"] = ("friction/z_hat", "rad", "observed bristle deflection")
            out["fhat"] = ("friction/torque_hat", "N·m", "friction compensation")
        return out

    def as_dict(self) -> dict:
        """JSON-able parameters [SI]."""
        return {
            "controller": self.name,
            "lam": self.lam, "eta": self.eta, "phi": self.phi, "Ts": self.Ts,
            "friction_compensation": self.friction_compensation,
            "observer_gain": self.observer_gain,
            "load_gain": self.load_gain,
            "kappa": self.kappa,
            "torque_limit": self.torque_limit,
            "velocity_filter_cutoff": self.velocity_filter_cutoff,
            "nominal_inertia": self.inertia, "nominal_damping": self.damping,
            "nominal_friction": None if self.friction is None else self.friction.as_dict(),
            "angle_sensor": self.angle_sensor.as_dict(),
        }

    def pd_gains(self) -> tuple[float, float]:
        """Inside the boundary layer, without compensation: τ_fb = kp·e_r + kd·ė_r.

        Returns
        -------
        tuple of float
            kp = λ·η/φ [N·m/rad], kd = J·λ + η/φ − B [N·m·s/rad].
        """
        g = self.eta / self.phi
        return self.lam * g, self.inertia * self.lam + g - self.damping

    def linear_equivalent(self, include_compensation: bool | None = None) -> ct.TransferFunction:
        """Feedback part of the law inside the boundary layer, e_r = θ_ref − θ [rad] to τ [N·m].

        With D(s) = s/(τf·s + 1) the velocity filter and (kp, kd) from :meth:`pd_gains`:

        * without compensation: C(s) = kp + kd·D(s) (a PD plus filter), plus the load
          adaptation γ·(D + λ)/s when ``load_gain`` > 0;
        * with compensation, the observer linearized at ω̂ = 0, ẑ = 0 (where the
          |ω̂|·ẑ term of Eq. 6 is of second order): ẑ = (D − k)/s·θ, and F̂ adds
          C_F(s) = −[κ·σ0·(D − k)/s + κ·σ1·(D − k) + σ2·D], i.e. a cancellation of the
          fraction κ of the presliding spring and bristle damper of Eq. 5, of the
          viscous σ2, plus the observer's integral action κ·σ0·k/s (the reference's
          bristle state z_r is feedforward, not feedback).

        The feedforward J·θ̈_ref + B·θ̇_ref − J·λ·θ̇_ref... terms are not feedback and are
        left out; the sample-and-hold is not in it (add ``ct.pade(Ts/2)``).

        Parameters
        ----------
        include_compensation : bool, optional
            Default: ``friction_compensation``.

        Returns
        -------
        control.TransferFunction
            Named input ``'e'`` and output ``'tau'``.
        """
        import control as ct
        if include_compensation is None:
            include_compensation = self.friction_compensation
        kp, kd = self.pd_gains()
        tf, lam, gam = self.filter_time_constant, self.lam, self.load_gain
        # every term over the common denominator s·(τf·s + 1)
        if include_compensation:
            if self.observer is None:
                raise ValueError("include_compensation=True needs the model's friction")
            fr, k = self.observer, self.observer_gain
            # (kp + σ1·k) + (kd − σ1 − σ2)·D − σ0/(τf·s + 1) + σ0·k/s
            s0, s1 = self.kappa * fr.sigma0, self.kappa * fr.sigma1
            a = kp + s1 * k
            num = np.array([a * tf + kd - s1 - fr.sigma2, a - s0 + s0 * k * tf, s0 * k])
        else:
            num = np.array([kp * tf + kd, kp, 0.0])  # kp + kd·D
        # load adaptation d̂ = −γ·s_var/s with s_var = (D + λ)·e: γ/(τf·s + 1) + γ·λ/s
        num = num + np.array([0.0, gam * (1.0 + lam * tf), gam * lam])
        den = np.array([tf, 1.0, 0.0])
        if num[-1] == 0.0:  # no integral action: cancel the common s
            num, den = num[:-1], den[:-1]
        return ct.tf(num, den, inputs=["e"], outputs=["tau"], name="smc_linear")

    def linear_parts(self) -> tuple:
        """(C, C_r) inside the boundary layer, the compensation assumed to cancel the
        friction: C = :meth:`linear_equivalent` without compensation, and the part acting
        on the position error only, λ·η/φ + γ·λ/s [N·m/rad]."""
        import control as ct
        kp = self.pd_gains()[0]
        ki = self.load_gain * self.lam
        cr = ct.tf([kp, ki], [1.0, 0.0]) if ki > 0 else ct.tf([kp], [1.0])
        return self.linear_equivalent(include_compensation=False), cr

    def nlsys(self, name: str = "smc") -> ct.NonlinearIOSystem:
        """Continuous-time SMC as a python-control ``NonlinearIOSystem``.

        Inputs ``['theta_ref', 'omega_ref', 'alpha_ref', 'theta']`` [rad, rad/s, rad/s², rad];
        states ``['theta_f', 'dhat']`` (velocity filter, ω̂ = (θ − θ_f)/τf [rad]; load-torque
        estimate [N·m]) plus ``['zhat', 'zref']`` with compensation (observer bristle state,
        projected on |ẑ| <= Fs/σ0, and the bristle state of the reference motion [rad]);
        output ``['tau']`` [N·m] (saturated). Same law as the discrete kernel with Ts → 0.
        Start at :meth:`initial_state`.

        Returns
        -------
        control.NonlinearIOSystem
        """
        import control as ct
        tfc, lam, eta, phi = self.filter_time_constant, self.lam, self.eta, self.phi
        j, b, lim, k = self.inertia, self.damping, self.torque_limit, self.observer_gain
        gam, kap = self.load_gain, self.kappa
        comp = self.friction_compensation
        obs = self.observer
        p = obs.params() if obs is not None else None
        zmax = obs.fs / obs.sigma0 if obs is not None else 0.0

        def parts(x, u):
            r, rd, rdd, th = u[0], u[1], u[2], u[3]
            w = (th - x[0]) / tfc
            e = th - r
            ed = w - rd
            sv = ed + lam * e
            v = j * (rdd - lam * ed) + b * w - eta * min(max(sv / phi, -1.0), 1.0) + x[1]
            zhd = zrd = 0.0
            if comp:
                zh, zr = x[2], x[3]
                corr = -k * e
                if corr * zh > 0.0:  # fading correction: projection on |ẑ| <= Fs/σ0
                    corr *= max(0.0, 1.0 - (zh / zmax) ** 2)
                zhd = lugre_zdot(w, zh, p) + corr
                zrd = lugre_zdot(rd, zr, p)
                fr = obs
                v += smc_compensation(kap, zh, zhd, zr, zrd, w,
                                      fr.sigma0, fr.sigma1, fr.sigma2)
            tau = min(max(v, -lim), lim)
            dd = -gam * sv + lam * (tau - v) if gam > 0.0 else 0.0
            return w, dd, zhd, zrd, tau

        def upd(t, x, u, params):
            w, dd, zhd, zrd, _ = parts(x, u)
            return np.array([w, dd, zhd, zrd]) if comp else np.array([w, dd])

        def out(t, x, u, params):
            return np.array([parts(x, u)[4]])

        return ct.nlsys(
            upd, out, inputs=["theta_ref", "omega_ref", "alpha_ref", "theta"],
            states=["theta_f", "dhat", "zhat", "zref"] if comp else ["theta_f", "dhat"],
            outputs=["tau"], name=name,
        )

    def initial_state(self, theta0: float) -> np.ndarray:
        """Initial state of :meth:`nlsys` at rest at ``theta0`` [rad] (d̂ = 0, ẑ = ẑ_r = 0)."""
        x0 = [float(theta0), 0.0, 0.0, 0.0] if self.friction_compensation \
            else [float(theta0), 0.0]
        return np.array(x0)
