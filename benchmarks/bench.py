"""Benchmark: the sampled-data engine against python-control, Monte Carlo throughput, recording.

``valvelib bench --out reports/bench.json`` (``make bench``) runs, in one process
on one machine, the same closed loop: the DN100 :class:`~valvelib.models.actuator.ValveActuator`
with its true friction (LuGre bristles with seat, direction and bearing load), the
:class:`~valvelib.controllers.sliding_mode.SlidingModeController` on the commissioned model
with observer-based LuGre compensation (Eqs. 5-7), 10 s of a disk-angle step (0.4 -> 0.8 rad at
0.5 s) followed by a 0.5 Hz, 0.1 rad sine from 5 s (:func:`benchmark_loop`):

(a) ``valvelib.sim.position`` (1 ms control period) at the fewest plant substeps per
    period of :data:`SUBSTEP_LADDER` that reach the accuracy goal (the engine's
    accuracy-matched setting, as python-control gets its loosest accurate tolerance), and
    at the package's default of 10 substeps of 0.1 ms for comparison;
(b) python-control: ``ct.interconnect`` of ``actuator.nlsys()`` and the controller's
    continuous-time ``nlsys()`` (:func:`valvelib.sim.position.closed_loop_nlsys`), solved by
    ``ct.input_output_response`` with ``solve_ivp_method`` RK45, LSODA and BDF; each at
    the loosest tolerance of a ladder (rtol 1e-3, 1e-4, ..., atol = rtol times each
    state's typical magnitude, :func:`state_scales`) that reaches the accuracy goal;
(c) references, scipy Radau at rtol 1e-10 on each loop's own equations:
    :func:`sampled_data_reference` (the discrete controller kernel each period, the
    actuator's ``actuator_rhs`` integrated between samples with the torque held) for (a),
    :func:`continuous_reference` (the same ``nlsys`` update and
    output functions python-control calls, inputs interpolated exactly as
    ``input_output_response`` does) for (b).

Accuracy is the RMS angle error of each method against its own reference; a method
counts only if it is below 1e-4 rad (:data:`RMS_GOAL`). The speed figures (real-time
factor, ratio to python-control) compare the accuracy-matched settings of both. The
encoder of the benchmark loop is ideal (no noise, no quantization) so that both the
engine and its reference see the same measurements: the benchmark measures integration,
not sensor models.

Timing: wall-clock median of 5 runs for valvelib (after one warm-up run that loads the
numba cache), fewer for python-control when one run is slow (the choice is printed);
the numba compile time is measured separately in fresh interpreters with an empty and
with the populated cache (:func:`compile_times`). References are cached on disk (keyed
by the loop, the tolerance and the source of the model modules), so only the first
``make bench`` pays for them; they are computed on two processes in parallel before any
timing starts.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from valvelib.core.validate import (
    check_fits_in_memory,
    check_int_at_least,
    check_output_file,
    check_positive,
)

if TYPE_CHECKING:  # the engine is imported where it is used, after the options are checked
    from valvelib.controllers.references import StepThenSineReference
    from valvelib.controllers.sliding_mode import SlidingModeController
    from valvelib.models.actuator import ValveActuator

__all__ = [
    "RMS_GOAL",
    "TOLERANCE_LADDER",
    "SUBSTEP_LADDER",
    "GOALS",
    "BenchLoop",
    "benchmark_loop",
    "run_valvelib",
    "run_python_control",
    "sampled_data_reference",
    "continuous_reference",
    "continuous_loop_rhs",
    "state_scales",
    "references",
    "rms_error",
    "time_median",
    "compile_times",
    "startup_times",
    "MAX_DURATION",
    "check_options",
    "machine_info",
    "run_benchmark",
    "format_table",
    "main",
]

#: A method counts as accurate only if its RMS angle error is below this [rad].
RMS_GOAL = 1e-4
#: rtol values tried for each python-control method, loosest first [1]; atol = rtol·scales.
TOLERANCE_LADDER = (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8)
#: Methods of ``solve_ivp`` benchmarked through python-control.
PC_METHODS = ("RK45", "LSODA", "BDF")
#: Timed runs of the engine (their median) [1]: a run takes milliseconds, so 21 of them,
#: a median that one run preempted on a shared machine does not move (python-control's
#: runs of a second each: 5).
ENGINE_REPEAT = 21
#: Plant substeps per control period tried for the engine, fewest first [1].
SUBSTEP_LADDER = (1, 2, 3, 4, 5, 6, 8, 10, 20)
#: The figures ``make bench`` is judged by and their goals: real time [1] and ratio to
#: python-control's fastest accurate solver [1] at least, Monte Carlo wall time [s] and
#: ``record_run`` over rerun's own ``send_columns`` of the same data [1] at most.
GOALS = {"realtime_factor": (">=", 5000.0), "speedup_vs_python_control": (">=", 300.0),
         "montecarlo_1000x10s_wall_s": ("<=", 3.0), "recording_vs_rerun_floor": ("<=", 1.3),
         "soft_meter_rows_per_s_end_to_end": (">=", 1e6), "soft_meter_vs_pandas": (">=", 1.8),
         "soft_meter_peak_rss_mib": ("<=", 400.0),
         "explorer_position_update_ms": ("<=", 100.0), "explorer_flow_update_ms": ("<=", 100.0),
         "startup_s": ("<=", 0.3), "import_s": ("<=", 1.0)}
#: Longest simulated time of the loop and of a Monte Carlo run [s] (as ``valvelib simulate``).
MAX_DURATION = 3600.0
#: Memory a Monte Carlo run holds in the timing [bytes]: three batches (threads, processes,
#: the substep check) of at most 32 float64 metrics and variations each.
_MC_BYTES_PER_RUN = 3 * 32 * 8

#: Slider changes timed on each explorer, in this order (each a different setting, every
#: slider group touched): (name, value).
EXPLORER_CHANGES = {
    "position": [("phi", 2.0), ("phi", 1.0), ("phi", 0.5), ("phi", 0.3), ("phi", 0.2),
                 ("phi", 0.15), ("eta", 50.0), ("eta", 70.0), ("lam", 20.0), ("lam", 40.0),
                 ("observer_gain", 5.0), ("observer_gain", 15.0), ("fc", 25.0), ("fc", 35.0),
                 ("fs", 50.0), ("sigma0", 2e4), ("sigma0", 5e4), ("sigma1", 50.0),
                 ("sigma2", 4.0), ("vs", 0.03)],
    "flow": [("start", 35.0), ("start", 40.0), ("step", 15.0), ("step", 25.0), ("speed", 0.9),
             ("speed", 1.1), ("closed_loop_time", 0.3), ("closed_loop_time", 0.5),
             ("dp_filter_time", 0.03),
             ("head_filter_time", 0.5), ("max_opening_rate", 30.0), ("max_cv_rate", 3.0),
             ("cv_scale_error", 3.0), ("cv_scale_error", -3.0), ("cv_shape_error", 0.1),
             ("pressure_accuracy", 0.5), ("flow_accuracy", 0.8), ("lam", 25.0), ("phi", 2.0),
             ("fc", 35.0)],
}


@dataclass(frozen=True)
class BenchLoop:
    """The benchmark's closed loop.

    Parameters
    ----------
    actuator : ValveActuator
        The plant (the installed valve with its true friction).
    controller : SlidingModeController
        SMC with LuGre compensation on the commissioned model, ideal encoder.
    reference : StepThenSineReference
        Disk-angle reference [rad].
    duration : float
        Simulated time [s].
    dp : float
        Constant pressure drop across the valve (hydrodynamic torque) [Pa].
    n_sub : int
        Plant substeps per control period of the engine.
    """

    actuator: ValveActuator
    controller: SlidingModeController
    reference: StepThenSineReference
    duration: float = 10.0
    dp: float = 20e3
    n_sub: int = 10

    @cached_property
    def theta0(self) -> float:
        """Initial angle at rest [rad] (evaluated once, not in every timed run)."""
        return float(self.reference.value(0.0))

    @property
    def time(self) -> np.ndarray:
        """Control instants 0, Ts, ..., duration [s]."""
        ts = self.controller.Ts
        return np.arange(int(round(self.duration / ts)) + 1) * ts

    def as_dict(self) -> dict:
        """JSON-able description (also the cache key of the references)."""
        return {"actuator": self.actuator.as_dict(), "controller": self.controller.as_dict(),
                "reference": self.reference.as_dict(), "duration": self.duration,
                "dp": self.dp, "n_sub": self.n_sub}


def benchmark_loop(duration: float = 10.0, dp: float = 20e3, t_step: float = 0.5,
                   t_sine: float = 5.0) -> BenchLoop:
    """The benchmark loop (see the module docstring).

    Parameters
    ----------
    duration : float
        Simulated time, > 0 [s] (10 s in ``make bench``; shorter in the tests).
    dp : float
        Pressure drop across the valve [Pa] (its hydrodynamic torque is a disturbance).
    t_step : float
        Time of the 0.4 -> 0.8 rad step [s].
    t_sine : float
        Start of the 0.5 Hz, 0.1 rad sine, >= t_step [s].

    Returns
    -------
    BenchLoop

    Examples
    --------
    >>> loop = benchmark_loop(1.0)
    >>> loop.controller.Ts, loop.n_sub, loop.theta0
    (0.001, 10, 0.4)
    """
    from valvelib.controllers.references import StepThenSineReference
    from valvelib.controllers.sliding_mode import SlidingModeController
    from valvelib.models.actuator import ValveActuator
    from valvelib.models.instruments import AngleSensor
    from valvelib.sim.commissioning import commissioned_actuator

    duration = float(check_positive(duration, "duration", "[s]"))
    act = ValveActuator()
    # The positioner's own tuning on the commissioned model (the defaults notebook 04 and
    # the flow loop use); the plant is the true valve.
    smc = SlidingModeController(model=commissioned_actuator(), angle_sensor=AngleSensor.ideal())
    ref = StepThenSineReference(final=0.8, amplitude=0.1, frequency=0.5, initial=0.4,
                                t_step=t_step, t_sine=t_sine)
    return BenchLoop(act, smc, ref, duration, float(dp), 10)


# --------------------------------------------------------------------------- methods
def run_valvelib(loop: BenchLoop):
    """(a) The sampled-data engine, ``valvelib.sim.position``; returns its PositionResult."""
    from valvelib.sim.position import simulate

    return simulate(loop.actuator, loop.controller, loop.reference, loop.duration, dp=loop.dp,
                    n_sub=loop.n_sub, theta0=loop.theta0)


def _inputs(loop: BenchLoop):
    from valvelib.controllers.references import sample_reference

    t = loop.time
    r, rd, rdd = sample_reference(loop.reference, t)
    return t, np.vstack([r, rd, rdd, np.full_like(t, loop.dp)])


def _x0(loop: BenchLoop) -> np.ndarray:
    return np.concatenate([[loop.theta0, 0.0, 0.0, 0.0],
                           loop.controller.initial_state(loop.theta0)])


def run_python_control(loop: BenchLoop, method: str, rtol: float, atol: float | None = None):
    """(b) ``ct.input_output_response`` of the interconnected continuous-time loop.

    Parameters
    ----------
    loop : BenchLoop
        The loop.
    method : str
        ``solve_ivp`` method (RK45, LSODA, BDF, Radau ...).
    rtol : float
        Relative tolerance, > 0 [1].
    atol : float or array_like, optional
        Absolute tolerances [state units] (default ``rtol·state_scales(loop)``).

    Returns
    -------
    numpy.ndarray
        Disk angle at the control instants [rad].
    """
    import control as ct

    from valvelib.sim.position import closed_loop_nlsys

    rtol = float(check_positive(rtol, "rtol"))
    atol = rtol * state_scales(loop) if atol is None else check_positive(atol, "atol")
    sys_ = closed_loop_nlsys(loop.actuator, loop.controller)
    t, u = _inputs(loop)
    resp = ct.input_output_response(sys_, t, u, _x0(loop), solve_ivp_method=method,
                                    solve_ivp_kwargs={"rtol": rtol, "atol": atol})
    return np.asarray(resp.outputs[0], dtype=float)


def continuous_loop_rhs(loop: BenchLoop):
    """The continuous-time loop's right-hand side, without the interconnect machinery.

    State ``[theta, omega, z, tau_drive, theta_f, zhat]`` (actuator then controller, the
    order of :func:`valvelib.sim.position.closed_loop_nlsys`). It calls the SAME functions
    python-control calls, ``controller.nlsys().outfcn/updfcn`` and
    the actuator's ``actuator_rhs`` (``actuator.kernels``; the update function of
    ``actuator.nlsys()``),
    with the inputs interpolated linearly between the control instants exactly as
    ``ct.input_output_response`` does; the tests check it against the interconnected
    system's own ``_rhs``.

    Returns
    -------
    (callable, numpy.ndarray)
        ``f(t, x) -> dx/dt`` and the input function ``u(t)`` ([θ_ref, θ̇_ref, θ̈_ref, Δp]).
    """
    ctl = loop.controller.nlsys()
    plant = loop.actuator.plant()
    actuator_rhs = loop.actuator.kernels.actuator_rhs
    T, U = _inputs(loop)

    def ufun(t):
        idx = np.clip(np.searchsorted(T, t, side="left"), 1, len(T) - 1)
        dt = (t - T[idx - 1]) / (T[idx] - T[idx - 1])
        return U[..., idx - 1] * (1.0 - dt) + U[..., idx] * dt

    def rhs(t, x):
        u = ufun(t)
        xa = np.ascontiguousarray(x[:4], dtype=np.float64)
        xc = x[4:]
        uc = np.array([u[0], u[1], u[2], xa[0]])
        tau = ctl.outfcn(t, xc, uc, None)[0]
        return np.concatenate([actuator_rhs(xa, float(tau), float(u[3]), plant),
                               ctl.updfcn(t, xc, uc, None)])

    return rhs, ufun


#: Typical magnitude of each state, for the absolute tolerances atol = rtol·scale
#: [rad, rad/s, rad, N·m; controller: rad, N·m, rad].
_ACT_SCALES = (1.0, 10.0, 1e-3, 100.0)
_CTL_SCALES = {"theta_f": 1.0, "dhat": 100.0, "zhat": 1e-3}


def state_scales(loop: BenchLoop) -> np.ndarray:
    """Typical magnitude of each state of the continuous loop (actuator, then controller).

    The absolute tolerances are ``rtol·state_scales`` (the bristle deflection z is of
    order Fs/σ0 ≈ 1e-3 rad, the torques of order 100 N·m).
    """
    names = loop.controller.nlsys().state_labels
    return np.array([*_ACT_SCALES, *(_CTL_SCALES.get(n, 1.0) for n in names)])


def _radau_to(fun, t0, x0, t1, rtol, atol, first_step):
    """Radau from t0 to t1; returns (x(t1), last step size)."""
    from scipy.integrate import Radau

    solver = Radau(fun, t0, x0, t1, rtol=rtol, atol=atol,
                   first_step=min(first_step, t1 - t0) if first_step else None)
    h = first_step
    while solver.status == "running":
        msg = solver.step()
        if solver.status == "failed":
            raise RuntimeError(f"Radau failed at t = {solver.t:g} s: {msg}")
        h = solver.step_size or h
    return solver.y.copy(), h


def sampled_data_reference(loop: BenchLoop, rtol: float = 1e-10, atol=None):
    """(c) Reference of the sampled-data loop: scipy Radau between controller samples.

    Each control period: the encoder kernel :func:`~valvelib.models.instruments.sensor_measure`
    reads θ(t_k), the controller's kernel (``update``) computes the torque, and Radau
    integrates the actuator's ``actuator_rhs`` (``actuator.kernels``) over
    [t_k, t_k + Ts] with that torque held (the step size carried over between periods).

    Parameters
    ----------
    loop : BenchLoop
        The loop.
    rtol : float
        Radau relative tolerance [1].
    atol : float or array_like, optional
        Absolute tolerances [state units] (default ``rtol·state_scales[:4]``).

    Returns
    -------
    numpy.ndarray
        Disk angle at the control instants [rad].
    """
    from valvelib.controllers.references import sample_reference
    from valvelib.models.instruments import sensor_measure

    if atol is None:
        atol = rtol * np.array(_ACT_SCALES)
    t = loop.time
    r, rd, rdd = sample_reference(loop.reference, t)
    plant = loop.actuator.plant()
    actuator_rhs = loop.actuator.kernels.actuator_rhs
    update = type(loop.controller).update
    cp = loop.controller.params()
    sp = loop.controller.angle_sensor.params()
    cm = loop.controller.initial_memory()
    x = np.array([loop.theta0, 0.0, 0.0, 0.0])
    theta = np.empty(t.size)
    h = None
    dp = float(loop.dp)
    for k in range(t.size):
        theta[k] = x[0]
        if k == t.size - 1:
            break
        y = sensor_measure(x[0], sp, 0.0, False)
        tau = float(update(y, r[k], rd[k], rdd[k], cp, cm))

        def fun(_t, xx, tau=tau):
            return actuator_rhs(np.ascontiguousarray(xx), tau, dp, plant)

        x, h = _radau_to(fun, t[k], x, t[k + 1], rtol, atol, h)
    return theta


def continuous_reference(loop: BenchLoop, rtol: float = 1e-10, atol=None):
    """(c) Reference of the continuous-time loop: scipy Radau on :func:`continuous_loop_rhs`.

    Integrated period by period over the input's breakpoints (the control instants,
    where the linearly interpolated inputs have kinks), carrying the step size over.

    Returns
    -------
    numpy.ndarray
        Disk angle at the control instants [rad].
    """
    if atol is None:
        atol = rtol * state_scales(loop)
    rhs, _ = continuous_loop_rhs(loop)
    t = loop.time
    x = _x0(loop)
    theta = np.empty(t.size)
    h = None
    for k in range(t.size):
        theta[k] = x[0]
        if k == t.size - 1:
            break
        x, h = _radau_to(rhs, t[k], x, t[k + 1], rtol, atol, h)
    return theta


def rms_error(a, b) -> float:
    """RMS of a − b [unit of a]."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if a.shape != b.shape:
        raise ValueError(f"a and b must have the same shape (got {a.shape}, {b.shape})")
    return float(np.sqrt(np.mean((a - b) ** 2)))


def time_median(fn, repeat: int):
    """Run ``fn`` ``repeat`` times; return (median wall time [s], all times [s], last result)."""
    repeat = check_int_at_least(repeat, "repeat", 1)
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times)), times, out


# --------------------------------------------------------------------------- references cache
def _fingerprint(loop: BenchLoop) -> bytes:
    """Outputs of the loop's equations at fixed pseudo-random points (the cache key).

    The references depend on the equations, not on their source text: the actuator's
    ``actuator_rhs``, the controller kernel, the controller's continuous-time
    ``nlsys`` and the sampled reference. Editing a docstring keeps the cache; changing a
    model parameter or an equation invalidates it.
    """
    from valvelib.controllers.references import sample_reference

    rng = np.random.default_rng(12345)
    plant = loop.actuator.plant()
    actuator_rhs = loop.actuator.kernels.actuator_rhs
    parts = []
    for _ in range(16):
        x = np.array([rng.uniform(0.2, 1.2), rng.normal(0, 2), rng.normal(0, 1e-3),
                      rng.normal(0, 50)])
        parts.append(actuator_rhs(x, float(rng.normal(0, 80)), float(rng.uniform(0, 1e5)),
                                  plant))
    update = type(loop.controller).update
    cp = loop.controller.params()
    cm = loop.controller.initial_memory()
    for _ in range(50):
        parts.append([update(float(rng.uniform(0.3, 0.9)), float(rng.uniform(0.3, 0.9)),
                             float(rng.normal()), float(rng.normal()), cp, cm)])
    parts.append(cm.view(np.float64).copy())
    ctl = loop.controller.nlsys()
    nc = ctl.nstates
    for _ in range(16):
        xc = np.concatenate([[rng.uniform(0.3, 0.9)], rng.normal(0, 1e-3, nc - 1)])
        u = np.array([rng.uniform(0.3, 0.9), rng.normal(), rng.normal(), rng.uniform(0.3, 0.9)])
        parts.append(ctl.updfcn(0.0, xc, u, None))
        parts.append(ctl.outfcn(0.0, xc, u, None))
    parts.extend(sample_reference(loop.reference, loop.time))
    return b"".join(np.ascontiguousarray(np.asarray(v, dtype=np.float64)).tobytes()
                    for v in parts)


def _cache_key(loop: BenchLoop, kind: str, rtol: float) -> str:
    import control
    import scipy

    h = hashlib.sha256()
    h.update(json.dumps({"loop": loop.as_dict(), "kind": kind, "rtol": rtol,
                         "versions": [np.__version__, scipy.__version__, control.__version__]},
                        sort_keys=True, default=str).encode())
    h.update(_fingerprint(loop))
    return h.hexdigest()[:20]


def _cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "valvelib" / "bench"


def _reference_job(args):
    loop, kind, rtol = args
    t0 = time.perf_counter()
    fn = sampled_data_reference if kind == "sampled" else continuous_reference
    theta = fn(loop, rtol=rtol)
    return kind, theta, time.perf_counter() - t0


def references(loop: BenchLoop, rtol: float = 1e-10, cache: bool = True, workers: int = 2,
               log=print) -> dict:
    """Both references (``"sampled"``, ``"continuous"``), from the disk cache or computed.

    Returns
    -------
    dict
        ``{kind: {"theta": array [rad], "wall_s": float, "cached": bool}}``.
    """
    out, todo = {}, []
    for kind in ("sampled", "continuous"):
        path = _cache_dir() / f"ref-{kind}-{_cache_key(loop, kind, rtol)}.npz"
        if cache and path.exists():
            data = np.load(path)
            out[kind] = {"theta": data["theta"], "wall_s": float(data["wall_s"]),
                         "cached": True, "path": str(path)}
        else:
            todo.append((kind, path))
    if todo:
        log(f"computing {len(todo)} Radau reference(s) at rtol {rtol:g} "
            f"(cached afterwards in {_cache_dir()}) ...")
        from valvelib.studies.montecarlo import progress_bar

        jobs = [(loop, kind, rtol) for kind, _ in todo]
        with progress_bar(len(jobs), "Radau references", unit="reference") as bar:
            if workers > 1 and len(jobs) > 1:
                import multiprocessing as mp

                with ProcessPoolExecutor(max_workers=min(workers, len(jobs)),
                                         mp_context=mp.get_context("fork")) as pool:
                    done = []
                    for d in pool.map(_reference_job, jobs):
                        done.append(d)
                        bar.update(1)
            else:
                done = []
                for j in jobs:
                    done.append(_reference_job(j))
                    bar.update(1)
        for (kind, theta, wall), (_, path) in zip(done, todo, strict=True):
            out[kind] = {"theta": theta, "wall_s": wall, "cached": False, "path": str(path)}
            if cache:
                path.parent.mkdir(parents=True, exist_ok=True)
                np.savez(path, theta=theta, wall_s=wall)
    return out


# --------------------------------------------------------------------------- compile, machine
_COMPILE_SNIPPET = """
import time
t0 = time.perf_counter()
import valvelib
from bench import benchmark_loop, run_valvelib
t1 = time.perf_counter()
loop = benchmark_loop(0.05)
run_valvelib(loop)
t2 = time.perf_counter()
run_valvelib(loop)
t3 = time.perf_counter()
from valvelib.studies.montecarlo import montecarlo
from valvelib.sim.scenarios import prepare_scenario_run
prepare_scenario_run("flow_steps", duration=0.05)
t4 = time.perf_counter()
montecarlo("flow_steps", n=1, duration=0.05, workers=1, progress=False)
t5 = time.perf_counter()
montecarlo("flow_steps", n=1, duration=0.05, workers=1, progress=False)
t6 = time.perf_counter()
print(t1 - t0, t2 - t1, t3 - t2, t5 - t4, t6 - t5)
"""


def _fresh_interpreter(env_extra: dict) -> tuple[float, ...]:
    here = str(Path(__file__).resolve().parent)
    path = os.pathsep.join(p for p in (here, os.environ.get("PYTHONPATH", "")) if p)
    env = dict(os.environ, PYTHONPATH=path, **env_extra)
    proc = subprocess.run([sys.executable, "-c", _COMPILE_SNIPPET], env=env, check=True,
                          capture_output=True, text=True, timeout=600)
    return tuple(float(v) for v in proc.stdout.split()[-5:])


def compile_times() -> dict:
    """numba compile time of the engines, measured in fresh interpreters.

    One interpreter with an empty kernel cache (``VALVELIB_CACHE_DIR``, ``NUMBA_CACHE_DIR``:
    everything compiles), one with the
    normal cache (``cache=True`` kernels load from disk). Each imports valvelib, runs the
    position loop twice and a one-run Monte Carlo batch of the flow loop twice.

    Returns
    -------
    dict
        ``numba_compile_s`` (position loop: cold import + first run − warm ones) [s],
        ``numba_compile_flow_s`` (flow loop and metric kernels: cold − warm first batch) [s],
        ``numba_cache_load_s`` (warm first run − a second run) [s], ``import_s`` [s].
    """
    with tempfile.TemporaryDirectory(prefix="valvelib-numba-") as tmp:
        cold = _fresh_interpreter({"NUMBA_CACHE_DIR": tmp, "VALVELIB_CACHE_DIR": tmp})
    _fresh_interpreter({})  # make sure the normal cache is populated
    warm = _fresh_interpreter({})
    return {
        "numba_compile_s": (cold[0] + cold[1]) - (warm[0] + warm[1]),
        "numba_cache_load_s": warm[1] - warm[2],
        "import_s": warm[0],
        "cold_import_s": cold[0],
        "cold_first_run_s": cold[1],
        "numba_compile_flow_s": cold[3] - warm[3],
        "flow_cache_load_s": warm[3] - warm[4],
    }


def _wall(cmd: list[str], env: dict) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, env=env, check=True, capture_output=True, timeout=300)
    return time.perf_counter() - t0


def startup_times(repeat: int = 5) -> dict:
    """How long a user waits before valvelib answers, timed in fresh processes.

    Each command runs ``repeat`` times in a new process (wall clock from the start of the
    process to its end, interpreter start-up included), interleaved so that a burst of
    load on the machine touches each alike; the figures are the medians.

    Parameters
    ----------
    repeat : int
        Processes per command [1].

    Returns
    -------
    dict
        ``startup_s``: ``valvelib --version`` (the console script beside this interpreter,
        else ``python -m valvelib``) [s]; ``import_s``: ``python -c "import valvelib"`` [s];
        ``python_s``: ``python -c pass``, the interpreter alone, for reference [s];
        ``*_times_s``: every run [s]; ``repeat``.
    """
    repeat = check_int_at_least(repeat, "repeat", 1)
    script = Path(sys.executable).with_name("valvelib")
    cli = [str(script)] if script.is_file() else [sys.executable, "-m", "valvelib"]
    commands = {"startup": cli + ["--version"],
                "import": [sys.executable, "-c", "import valvelib"],
                "python": [sys.executable, "-c", "pass"]}
    env = dict(os.environ)
    times = {k: [] for k in commands}
    for _ in range(repeat):
        for key, cmd in commands.items():
            times[key].append(_wall(cmd, env))
    out = {f"{k}_s": float(np.median(v)) for k, v in times.items()}
    out.update({f"{k}_times_s": v for k, v in times.items()}, repeat=repeat)
    return out


def _cpu_model() -> str:
    """The processor's model name (``/proc/cpuinfo``, else ``lscpu``, else ``platform``)."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:  # pragma: no cover - not Linux
        pass
    try:
        lscpu = subprocess.run(["lscpu"], capture_output=True, text=True, timeout=10).stdout
        for line in lscpu.splitlines():
            if line.startswith("Model name:"):
                return line.split(":", 1)[1].strip()
    except (OSError, subprocess.SubprocessError):  # pragma: no cover - no lscpu
        pass
    return platform.processor() or "unknown processor"


def machine_info() -> dict:
    """Processor, core count and library versions of this machine.

    ``machine`` is the one-line description (processor model of ``/proc/cpuinfo`` and the
    cores this process may use) that bench.json puts beside every figure.
    """
    import control
    import numba
    import scipy

    model = _cpu_model()
    try:
        nproc = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        nproc = os.cpu_count()
    try:
        load = os.getloadavg()[0]
    except OSError:  # pragma: no cover
        load = math.nan
    from valvelib import __version__

    return {"machine": f"{model}, {nproc} cores", "cpu_model": model, "nproc": nproc,
            "platform": platform.platform(),
            "python": platform.python_version(), "numpy": np.__version__,
            "scipy": scipy.__version__, "numba": numba.__version__,
            "control": control.__version__, "valvelib": __version__,
            "load_average_1min_at_start": load}


# --------------------------------------------------------------------------- the benchmark
def _tune(loop, method, ref, ladder, log):
    """Loosest rtol of ``ladder`` that meets RMS_GOAL; returns (rtol, rms, wall, tries)."""
    tries = []
    for rtol in ladder:
        t0 = time.perf_counter()
        try:
            theta = run_python_control(loop, method, rtol)
            rms = rms_error(theta, ref)
        except Exception as exc:  # noqa: BLE001 - a failed solve just does not count
            rms, theta = math.inf, None
            log(f"  {method} rtol {rtol:g}: failed ({exc.__class__.__name__}: {exc})")
        wall = time.perf_counter() - t0
        tries.append({"rtol": rtol, "rms": rms, "wall_s": wall})
        log(f"  {method} rtol {rtol:g}: RMS {rms:.3g} rad, {wall:.2f} s")
        if rms < RMS_GOAL:
            return rtol, rms, wall, tries
    return None, math.inf, math.inf, tries


def _tune_substeps(loop, ref, ladder, log):
    """Fewest substeps of ``ladder`` that meet RMS_GOAL; returns (n_sub, rms, tries).

    None and the last error when none does.
    """
    tries = []
    rms = math.inf
    for n_sub in ladder:
        rms = rms_error(run_valvelib(replace(loop, n_sub=n_sub)).theta, ref)
        tries.append({"n_sub": n_sub, "rms": rms})
        log(f"  {n_sub} substeps: RMS {rms:.3g} rad")
        if rms < RMS_GOAL:
            return n_sub, rms, tries
    return None, rms, tries


def _engine_row(loop, ref, repeat, label, log):
    """Time the engine on ``loop`` (median of ``repeat`` after a warm-up) -> table row."""
    run_valvelib(loop)  # warm-up (numba cache load)
    wall, times, res = time_median(lambda: run_valvelib(loop), repeat)
    rms = rms_error(res.theta, ref)
    log(f"{label}, {loop.n_sub} substeps: median {wall * 1e3:.2f} ms of {repeat}, "
        f"RMS {rms:.3g} rad")
    return {"method": label, "tolerance": f"Ts 1 ms, {loop.n_sub} substeps",
            "n_sub": loop.n_sub, "wall_s": wall, "times_s": times, "repeat": repeat,
            "rms_rad": rms, "accurate": rms < RMS_GOAL,
            "reference": "sampled-data Radau 1e-10"}


def _montecarlo_timing(duration, n, workers, log, check_n_sub=10, repeats=3):
    """Time ``montecarlo("flow_steps", n)`` on threads and on processes (its defaults).

    Each executor runs the batch ``repeats`` times, the two interleaved; its figure is the
    median of them, and every time is kept. Also checks that both executors and every repeat give
    identical metrics, and for 10 s runs (what the tolerances were made for) compares the
    per-run metrics with a batch at ``check_n_sub`` substeps (the engine's default)
    against :data:`valvelib.studies.montecarlo.N_SUB_TOLERANCE`.

    Returns
    -------
    dict
        ``wall_s`` per executor (the median of its repeats) [s], ``wall_runs_s`` per executor
        (every repeat) [s], ``n_sub``, ``executors_agree``, and ``check``: the largest
        per-run difference of each metric from the ``check_n_sub`` batch, its tolerance
        and whether every metric is within it.
    """
    from valvelib.studies.montecarlo import N_SUB_TOLERANCE, montecarlo

    montecarlo("flow_steps", n=2, duration=duration, workers=1, progress=False)  # warm-up
    runs, batches = {"thread": [], "process": []}, {}
    agree = True
    for _ in range(repeats):
        for executor in runs:
            mc = montecarlo("flow_steps", n=n, duration=duration, workers=workers,
                            executor=executor, progress=None)
            runs[executor].append(mc.wall_time)
            first = batches.setdefault(executor, mc)
            agree &= all(np.array_equal(first.metrics[k], mc.metrics[k], equal_nan=True)
                         for k in mc.metrics)
            log(f"  montecarlo {n} x {duration:g} s, {workers} {executor} workers, "
                f"{mc.n_sub} substeps: {mc.wall_time:.2f} s (p95 flow prediction error "
                f"{mc.percentiles()['p95']:.2f} % of reading)")
    walls = {executor: float(np.median(times)) for executor, times in runs.items()}
    a, b = batches["thread"], batches["process"]
    agree &= all(np.array_equal(a.metrics[k], b.metrics[k], equal_nan=True) for k in a.metrics)
    out = {"wall_s": walls, "wall_runs_s": runs, "n_sub": a.n_sub, "executors_agree": agree}
    if a.n_sub != check_n_sub and duration == 10.0:
        ref = montecarlo("flow_steps", n=n, duration=duration, workers=workers,
                         n_sub=check_n_sub, progress=None)
        diffs = {}
        for k, tol in N_SUB_TOLERANCE.items():
            d = np.abs(a.metrics[k].astype(float) - ref.metrics[k].astype(float))
            diffs[k] = {"max_abs_diff": float(np.nanmax(d)), "tolerance": tol,
                        "within": bool(np.all(d[np.isfinite(d)] <= tol))}
        ok = all(v["within"] for v in diffs.values())
        out["check"] = {"n_sub": check_n_sub, "metrics": diffs, "within": ok}
        log(f"  per-run metrics at {a.n_sub} vs {check_n_sub} substeps: "
            f"{'within' if ok else 'OUTSIDE'} the tolerances "
            f"({', '.join(k for k, v in diffs.items() if not v['within']) or 'all metrics'})")
    return out


def _recording_overhead(duration, log, rounds: int = 25):
    """``record_run`` of a flow_steps run against rerun's floor for the same data.

    Timed in one process, interleaved round by round (one warm-up round first), each figure
    the median of ``rounds``:

    - ``record_run(res, path)``: what valvelib writes (styles, flags and their log,
      parameters, the blueprint);
    - ``record_run(res, path, blueprint=False)``: the same without the layout;
    - rerun's floor: a script-level recording of the same samples and nothing else: one
      ``rr.RecordingStream`` (batcher off, no log-time or log-tick timeline) to a memory
      sink, the ``sim_time`` duration column built once, the signals as ``rr.Scalars``
      columns in one ``send_columns`` call per entity of the run's layout (a call sends one
      entity, so the layout's grouping is the fewest calls that keep rerun's plots: the
      signals of one plot as the columns of one entity, the fault flags as the 0/1 columns
      of one), no static styles, no text, no blueprint; encoded and written to a file as
      ``record_run`` does (the memory sink's bytes written at once).

    ``recording_vs_rerun_floor`` is the first over the floor, and
    ``recording_without_layout_vs_rerun_floor`` the second over it; the overhead against
    the simulation's own wall time stays as information (``recording_overhead_pct``).
    """
    import rerun as rr

    from valvelib.report.rerun import record_run
    from valvelib.report.rerun.blueprint import Layout
    from valvelib.sim.scenarios import run_scenario

    run_scenario("flow_steps", duration=duration)  # warm-up
    sim_wall, _, res = time_median(lambda: run_scenario("flow_steps", duration=duration), 3)
    layout = Layout.of(res)
    groups = [[res.signals[m].values for m in members] for _, members in layout.entities]
    names = [entity for entity, _ in layout.entities]
    if res.flags:
        groups.append([res.flags[f] for f in sorted(res.flags)])
        names.append("faults/flags")

    def floor(path):
        rec = rr.RecordingStream("floor", recording_id="floor", send_properties=False,
                                 batcher_config=rr.ChunkBatcherConfig.NEVER())
        rec.set_log_time_enabled(False)
        rec.set_log_tick_enabled(False)
        memory = rec.memory_recording()
        ns = np.round(np.asarray(res.time, dtype=float) * 1e9).astype(np.int64)
        index = [rr.TimeColumn("sim_time", duration=ns.astype("timedelta64[ns]"))]
        for entity, columns in zip(names, groups, strict=True):
            values = np.column_stack(columns).astype(np.float64)
            rec.send_columns(entity, indexes=index, columns=rr.Scalars.columns(
                scalars=values if values.shape[1] > 1 else values[:, 0]))
        rec.flush()
        path.write_bytes(memory.storage.drain_as_bytes())
        rec.disconnect()

    with tempfile.TemporaryDirectory(prefix="valvelib-bench-") as tmp:
        paths = {k: Path(tmp) / f"{k}.rrd" for k in ("record", "data", "floor")}
        runs = {"record": lambda: record_run(res, paths["record"]),
                "data": lambda: record_run(res, paths["data"], blueprint=False),
                "floor": lambda: floor(paths["floor"])}
        times = {k: [] for k in runs}
        for i in range(rounds + 1):  # round 0 warms up: rerun's import, pyarrow, caches
            for k, fn in runs.items():
                t0 = time.perf_counter()
                fn()
                if i:
                    times[k].append(time.perf_counter() - t0)
        size = {k: p.stat().st_size for k, p in paths.items()}
    wall = {k: float(np.median(v)) for k, v in times.items()}
    ratio = wall["record"] / wall["floor"]
    data_ratio = wall["data"] / wall["floor"]
    pct = wall["record"] / sim_wall * 100.0
    log(f"  flow_steps {duration:g} s ({len(groups)} entities, {res.time.size} samples): "
        f"record_run {wall['record'] * 1e3:.1f} ms ({size['record'] / 1e6:.2f} MB), without "
        f"the layout {wall['data'] * 1e3:.1f} ms ({size['data'] / 1e6:.2f} MB), rerun's floor "
        f"{wall['floor'] * 1e3:.1f} ms ({size['floor'] / 1e6:.2f} MB): {ratio:.2f}x the floor "
        f"({data_ratio:.2f}x without the layout); simulate {sim_wall * 1e3:.1f} ms "
        f"(record_run {pct:.0f} % of it)")
    return {"simulation_wall_s": sim_wall, "record_wall_s": wall["record"],
            "rrd_bytes": size["record"], "record_without_layout_wall_s": wall["data"],
            "rrd_without_layout_bytes": size["data"], "rerun_floor_wall_s": wall["floor"],
            "rerun_floor_bytes": size["floor"], "rerun_floor_send_columns_calls": len(groups),
            "rounds": rounds, "recording_vs_rerun_floor": ratio,
            "recording_without_layout_vs_rerun_floor": data_ratio,
            "recording_overhead_pct": pct,
            "recording_without_layout_overhead_pct": wall["data"] / sim_wall * 100.0}


def explorer_timing(updates: int = 20, log=print) -> dict:
    """Wall time of ``PositionExplorer.update`` and ``FlowExplorer.update`` per slider change.

    Each explorer is built (its first run, the numba cache and the first full draw are not
    timed), then ``updates`` changes of :data:`EXPLORER_CHANGES` (cycled) are timed one by
    one: re-simulation, the position loop's frequency analysis, and the redraw with the PNG
    a notebook is sent.

    Returns
    -------
    dict
        Per explorer: ``median_ms``, ``p95_ms``, ``max_ms``, ``updates_ms`` (each change
        with its slider) and the explorer's own split of the last change (``last_timings``).
    """
    from valvelib.report.interactive import FlowExplorer, PositionExplorer

    out = {}
    for name, make in (("position", PositionExplorer), ("flow", FlowExplorer)):
        ex = make()
        changes = EXPLORER_CHANGES[name]
        rows = []
        for i in range(updates):
            slider, value = changes[i % len(changes)]
            t0, c0 = time.perf_counter(), time.process_time()
            ok = ex.update(**{slider: value})
            rows.append({"slider": slider, "value": value, "ms": (time.perf_counter() - t0) * 1e3,
                         "cpu_ms": (time.process_time() - c0) * 1e3, "ok": ok})
        ms = np.array([r["ms"] for r in rows])
        out[name] = {"median_ms": float(np.median(ms)), "p95_ms": float(np.percentile(ms, 95)),
                     "max_ms": float(ms.max()),
                     # this process's CPU time: what the change costs when no other process
                     # shares the core (wall time grows with the machine's load)
                     "median_cpu_ms": float(np.median([r["cpu_ms"] for r in rows])),
                     "updates_ms": rows, "last_timings": dict(ex.timings)}
        log(f"  {name} explorer: median {out[name]['median_ms']:.1f} ms, p95 "
            f"{out[name]['p95_ms']:.1f} ms over {updates} slider changes (CPU "
            f"{out[name]['median_cpu_ms']:.1f} ms)")
    return out


def run_benchmark(duration=10.0, repeat=ENGINE_REPEAT, pc_repeat=None, mc_runs=1000,
                  mc_duration=10.0, workers=2, budget=600.0, methods=PC_METHODS,
                  ladder=TOLERANCE_LADDER,
                  substeps=SUBSTEP_LADDER, cache=True, measure_compile=True,
                  explorer_updates=20, startup_repeat=5, soft_meter_rows=2_000_000,
                  soft_meter_repeat=5, log=print) -> dict:
    """Run the whole benchmark and return the report (what ``bench.json`` holds).

    Parameters
    ----------
    duration : float
        Simulated time of the loop [s].
    repeat : int
        Timed repetitions of valvelib (median) [1].
    pc_repeat : int, optional
        Timed repetitions of each python-control method; default 5, fewer when the time
        budget would not allow them (the choice is printed).
    mc_runs : int
        Monte Carlo runs timed (0 skips it) [1].
    mc_duration : float
        Simulated time of each Monte Carlo run [s].
    workers : int
        Threads/processes for the Monte Carlo timing and the references.
    budget : float
        Soft bound on the whole benchmark [s]: repetitions are cut to stay within it.
    methods : sequence of str
        python-control ``solve_ivp`` methods.
    ladder : sequence of float
        rtol values tried per method, loosest first.
    substeps : sequence of int
        Plant substeps per period tried for the engine, fewest first.
    cache : bool
        Use/keep the on-disk reference cache.
    measure_compile : bool
        Measure the numba compile time in fresh interpreters.
    explorer_updates : int
        Slider changes timed on each explorer (0 skips it) [1].
    startup_repeat : int
        Fresh processes per start-up figure (:func:`startup_times`; 0 skips them) [1].
    soft_meter_rows, soft_meter_repeat : int
        Rows of the soft meter's generated log (0 skips it) and timed runs of each process
        (:func:`soft_meter.soft_meter_figures`) [1].
    log : callable
        Progress printer.

    Returns
    -------
    dict
        See :func:`main` for the keys.
    """
    start = time.perf_counter()
    loop = benchmark_loop(duration)
    report = {"machine": machine_info(), "loop": loop.as_dict(), "rms_goal_rad": RMS_GOAL,
              "duration_s": duration, "startup_s": None, "import_s": None}
    if startup_repeat:
        log(f"start-up (fresh processes, median of {startup_repeat}) ...")
        report["startup"] = startup_times(startup_repeat)
        report["startup_s"] = report["startup"]["startup_s"]
        report["import_s"] = report["startup"]["import_s"]
        log(f"  valvelib --version {report['startup_s']:.3f} s, import valvelib "
            f"{report['import_s']:.3f} s (python alone {report['startup']['python_s']:.3f} s)")
    if measure_compile:
        log("numba compile time (fresh interpreters) ...")
        report["compile"] = compile_times()
        log(f"  compile {report['compile']['numba_compile_s']:.1f} s, cache load "
            f"{report['compile']['numba_cache_load_s']:.2f} s")
    refs = references(loop, cache=cache, workers=workers, log=log)
    report["references"] = {k: {"wall_s": v["wall_s"], "cached": v["cached"]}
                            for k, v in refs.items()}
    for k, v in refs.items():
        log(f"  reference {k}: {'cached' if v['cached'] else 'computed'} "
            f"({v['wall_s']:.1f} s to compute)")
    # (a) valvelib: the fewest substeps that meet the goal, and the package's default
    ref = refs["sampled"]["theta"]
    log("valvelib.sim.position: substep search ...")
    n_sub, _, sub_tries = _tune_substeps(loop, ref, substeps, log)
    matched = replace(loop, n_sub=n_sub if n_sub is not None else substeps[-1])
    rows = [_engine_row(matched, ref, repeat, "valvelib.sim.position", log)]
    rows[0]["tries"] = sub_tries
    if matched.n_sub != loop.n_sub:
        rows.append(_engine_row(loop, ref, repeat, "valvelib.sim.position (default)", log))
    vl_wall, vl_rms = rows[0]["wall_s"], rows[0]["rms_rad"]
    # (b) python-control
    for method in methods:
        log(f"python-control {method}: tolerance search ...")
        rtol, rms, wall, tries = _tune(loop, method, refs["continuous"]["theta"], ladder, log)
        row = {"method": f"python-control {method}", "tolerance": "none met the goal"
               if rtol is None else f"rtol {rtol:g}",
               "rtol": rtol, "tries": tries, "rms_rad": rms, "accurate": rtol is not None,
               "reference": "continuous Radau 1e-10"}
        if rtol is not None:
            left = len(methods) - methods.index(method)
            remaining = budget - (time.perf_counter() - start) - 60.0  # MC + recording
            if pc_repeat is not None:
                reps, why = pc_repeat, "as asked"
            else:
                reps = int(max(1, min(5, remaining / left / max(wall, 1e-9))))
                why = "median of 5" if reps == 5 else \
                    f"fewer than 5 to stay within the {budget:g} s budget"
            times = [wall]
            if reps > 1:
                _, more, _ = time_median(lambda m=method, r=rtol: run_python_control(loop, m, r),
                                         reps - 1)
                times += more
            row.update(wall_s=float(np.median(times)), times_s=times, repeat=len(times))
            log(f"  {method}: {len(times)} timed run(s) ({why}; the passing run of the "
                f"tolerance search is one of them), median {row['wall_s']:.2f} s")
        else:
            row.update(wall_s=math.inf, times_s=[], repeat=0)
        rows.append(row)
    for row in rows:
        row["sim_per_wall"] = duration / row["wall_s"] if row["wall_s"] > 0 else math.inf
        row["ratio_to_valvelib"] = row["wall_s"] / vl_wall
    accurate_pc = [r for r in rows if r["method"].startswith("python-control")
                   and r["accurate"]]
    best = min(accurate_pc, key=lambda r: r["wall_s"]) if accurate_pc else None
    report["methods"] = rows
    report["valvelib_wall_s"] = vl_wall
    report["valvelib_rms_rad"] = vl_rms
    report["valvelib_n_sub"] = matched.n_sub
    report["valvelib_default_n_sub"] = loop.n_sub
    report["realtime_factor"] = duration / vl_wall
    report["python_control_best_method"] = best["method"] if best else None
    report["python_control_best_wall_s"] = best["wall_s"] if best else None
    report["speedup_vs_python_control"] = best["wall_s"] / vl_wall if best else None
    # Monte Carlo
    if mc_runs:
        log("Monte Carlo throughput ...")
        timing = _montecarlo_timing(mc_duration, mc_runs, workers, log)
        mc = timing["wall_s"]
        best_ex = min(mc, key=mc.get)
        report["montecarlo"] = {"runs": mc_runs, "duration_s": mc_duration, "workers": workers,
                                "best_executor": best_ex, **timing}
        key = f"montecarlo_{mc_runs}x{mc_duration:g}s_wall_s"
        report[key] = mc[best_ex]
        report.setdefault("montecarlo_1000x10s_wall_s", None)
        if mc_runs == 1000 and mc_duration == 10.0:
            report["montecarlo_1000x10s_wall_s"] = mc[best_ex]
    else:
        report["montecarlo_1000x10s_wall_s"] = None
    log("recording against rerun's floor ...")
    rec = _recording_overhead(mc_duration if mc_runs else duration, log)
    report["recording"] = rec
    report["recording_vs_rerun_floor"] = rec["recording_vs_rerun_floor"]
    if soft_meter_rows:
        from soft_meter import soft_meter_figures

        report.update(soft_meter_figures(soft_meter_rows, soft_meter_repeat, log=log))
    else:
        report.update(soft_meter=None, soft_meter_rows_per_s_end_to_end=None,
                      soft_meter_vs_pandas=None, soft_meter_peak_rss_mib=None)
    if "compile" in report:
        report["numba_compile_s"] = report["compile"]["numba_compile_s"]
    if explorer_updates:
        log("explorers: one slider change each ...")
        report["explorers"] = explorer_timing(explorer_updates, log)
        report["explorer_position_update_ms"] = report["explorers"]["position"]["median_ms"]
        report["explorer_flow_update_ms"] = report["explorers"]["flow"]["median_ms"]
    report["goals"] = _goals(report)
    report["bench_wall_s"] = time.perf_counter() - start
    return report


def _goals(report: dict) -> dict:
    """Each figure of :data:`GOALS` with its goal, whether it is met and the machine."""
    machine = report["machine"]["machine"]
    out = {}
    for key, (op, goal) in GOALS.items():
        value = report.get(key)
        met = value is not None and (value >= goal if op == ">=" else value <= goal)
        out[key] = {"value": value, "goal": f"{op} {goal:g}", "met": bool(met),
                    "machine": machine}
    out["realtime_factor"].update(n_sub=report["valvelib_n_sub"],
                                  rms_rad=report["valvelib_rms_rad"])
    out["speedup_vs_python_control"].update(
        n_sub=report["valvelib_n_sub"], python_control=report["python_control_best_method"])
    if "montecarlo" in report:
        out["montecarlo_1000x10s_wall_s"].update(
            n_sub=report["montecarlo"]["n_sub"],
            executor=report["montecarlo"]["best_executor"],
            workers=report["montecarlo"]["workers"])
    return out


def format_table(report: dict) -> str:
    """The benchmark table as text (method, tolerance, wall, sim s / wall s, RMS, ratio)."""
    head = (f"{'method':<32} {'tolerance':<24} {'wall [s]':>10} {'runs':>4} "
            f"{'sim s/wall s':>12} {'RMS [rad]':>10} {'ok':>3} {'x valvelib':>10}")
    lines = [head, "-" * len(head)]
    for r in report["methods"]:
        wall = r["wall_s"]
        lines.append(
            f"{r['method']:<32} {r['tolerance']:<24} "
            f"{wall:>10.4g} {r.get('repeat', 0):>4d} {r['sim_per_wall']:>12.4g} "
            f"{r['rms_rad']:>10.2e} {'yes' if r['accurate'] else 'no':>3} "
            f"{r['ratio_to_valvelib']:>10.4g}")
    lines.append("")
    goals = report.get("goals", {})

    def goal(key):
        g = goals.get(key)
        return "" if g is None else f" (goal {g['goal']}: {'met' if g['met'] else 'NOT met'})"

    n_sub = report.get("valvelib_n_sub")
    sp = report.get("speedup_vs_python_control")
    lines.append(f"speed-up of valvelib.sim.position ({n_sub} substeps) vs python-control's "
                 f"fastest accurate solver ({report.get('python_control_best_method')}): "
                 f"{'n/a' if sp is None else f'{sp:.0f}x'}{goal('speedup_vs_python_control')}")
    lines.append(f"real-time factor of valvelib.sim.position ({n_sub} substeps, RMS "
                 f"{report['valvelib_rms_rad']:.2g} rad): {report['realtime_factor']:.0f}x"
                 f"{goal('realtime_factor')}")
    mc = report.get("montecarlo_1000x10s_wall_s")
    if mc is not None:
        m = report["montecarlo"]
        lines.append(f"Monte Carlo 1000 x 10 s ({m['n_sub']} substeps, {m['workers']} "
                     f"{m['best_executor']} workers): {mc:.2f} s wall, the median of "
                     f"{', '.join(f'{t:.2f}' for t in m['wall_runs_s'][m['best_executor']])}"
                     f"{goal('montecarlo_1000x10s_wall_s')}")
        check = m.get("check")
        if check is not None:
            lines.append(f"  per-run metrics vs {check['n_sub']} substeps: "
                         f"{'within' if check['within'] else 'OUTSIDE'} their tolerances; "
                         f"executors agree: {'yes' if m['executors_agree'] else 'NO'}")
    rec = report.get("recording") or {}
    lines.append(f"recording (record_run vs rerun's send_columns of the same data): "
                 f"{report['recording_vs_rerun_floor']:.2f}x the floor"
                 f"{goal('recording_vs_rerun_floor')}")
    if "rerun_floor_wall_s" in rec:
        lines.append(f"  record_run {rec['record_wall_s'] * 1e3:.1f} ms, without the layout "
                     f"{rec['record_without_layout_wall_s'] * 1e3:.1f} ms "
                     f"({rec['recording_without_layout_vs_rerun_floor']:.2f}x), rerun's floor "
                     f"{rec['rerun_floor_wall_s'] * 1e3:.1f} ms; record_run "
                     f"{rec['recording_overhead_pct']:.0f} % of the simulation")
    for key, label in (("explorer_position_update_ms", "position"),
                       ("explorer_flow_update_ms", "flow")):
        if report.get(key) is not None:
            e = report["explorers"][label]
            lines.append(f"{label} explorer, one slider change: median {report[key]:.1f} ms, "
                         f"p95 {e['p95_ms']:.1f} ms, CPU {e['median_cpu_ms']:.1f} ms "
                         f"({len(e['updates_ms'])} changes){goal(key)}")
    sm = report.get("soft_meter")
    if sm:
        ratio = report["soft_meter_vs_pandas"]
        lines.append(f"soft meter end to end ({sm['rows']} rows, median of {sm['repeat']}): "
                     f"{report['soft_meter_rows_per_s_end_to_end'] / 1e6:.2f} M rows/s"
                     f"{goal('soft_meter_rows_per_s_end_to_end')}; vs pandas "
                     f"{'n/a' if ratio is None else f'{ratio:.2f}x'}"
                     f"{goal('soft_meter_vs_pandas')}; peak "
                     f"{report['soft_meter_peak_rss_mib']:.0f} MiB"
                     f"{goal('soft_meter_peak_rss_mib')}")
    if report.get("startup_s") is not None:
        s = report["startup"]
        lines.append(f"start-up (median of {s['repeat']} fresh processes): valvelib --version "
                     f"{s['startup_s']:.3f} s{goal('startup_s')}, import valvelib "
                     f"{s['import_s']:.3f} s{goal('import_s')}; python alone "
                     f"{s['python_s']:.3f} s")
    if "compile" in report:
        c = report["compile"]
        lines.append(f"numba compile (empty cache): position loop {c['numba_compile_s']:.1f} s, "
                     f"flow loop {c['numba_compile_flow_s']:.1f} s; cache load: "
                     f"{c['numba_cache_load_s']:.2f} s")
    m = report["machine"]
    lines.append(f"machine: {m['cpu_model']}, {m['nproc']} cores, {m['platform']}, "
                 f"load {m['load_average_1min_at_start']:.2f} at start")
    return "\n".join(lines)


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    return obj


class _Parser(argparse.ArgumentParser):
    """Errors as one line ``<prog>: error: <what>`` and exit status 2 (no usage dump)."""

    def error(self, message):  # noqa: D401 - argparse API
        sys.stderr.write(f"{self.prog}: error: {' '.join(message.split())}\n")
        raise SystemExit(2)


def build_parser(prog: str = "python benchmarks/bench.py") -> argparse.ArgumentParser:
    """The benchmark's options (``valvelib bench`` passes ``prog="valvelib bench"``)."""
    ap = _Parser(prog=prog, description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="reports/bench.json",
                    help="JSON report path (its folders are created)")
    ap.add_argument("--duration", type=float, default=10.0,
                    help=f"simulated time [s], in (0, {MAX_DURATION:g}]")
    ap.add_argument("--repeat", type=int, default=ENGINE_REPEAT,
                    help=f"valvelib repetitions (median; default {ENGINE_REPEAT})")
    ap.add_argument("--pc-repeat", type=int, default=None,
                    help="python-control repetitions (default 5, fewer if over budget)")
    ap.add_argument("--mc-runs", type=int, default=1000, help="Monte Carlo runs (0: skip)")
    ap.add_argument("--mc-duration", type=float, default=10.0,
                    help=f"Monte Carlo run length [s], in (0, {MAX_DURATION:g}]")
    ap.add_argument("--workers", type=int, default=2, help="threads/processes")
    ap.add_argument("--budget", type=float, default=600.0, help="soft time bound [s]")
    ap.add_argument("--methods", default=",".join(PC_METHODS),
                    help="python-control solve_ivp methods, comma separated "
                         f"(of {', '.join(PC_METHODS)})")
    ap.add_argument("--substeps", default=",".join(map(str, SUBSTEP_LADDER)),
                    help="engine substeps per period tried, fewest first, comma separated")
    ap.add_argument("--startup-repeat", type=int, default=5,
                    help="fresh processes per start-up figure (median; 0 skips them)")
    ap.add_argument("--no-cache", action="store_true", help="recompute the Radau references")
    ap.add_argument("--no-compile", action="store_true", help="skip the compile-time runs")
    ap.add_argument("--explorer-updates", type=int, default=20,
                    help="slider changes timed on each explorer (0: skip)")
    ap.add_argument("--soft-meter-rows", type=int, default=2_000_000,
                    help="rows of the soft meter's log, timed end to end (0: skip)")
    ap.add_argument("--soft-meter-repeat", type=int, default=5,
                    help="timed runs of the soft meter and of its pandas reference (medians)")
    return ap


def check_options(args) -> dict:
    """The keyword arguments of :func:`run_benchmark` from parsed options, or ValueError
    naming the option: every size is checked (durations within an hour, run counts that fit
    in memory) and the output file can be written, before anything runs."""
    def duration(value, name):
        if not (math.isfinite(value) and 0 < value <= MAX_DURATION):
            raise ValueError(f"{name} must be a number of seconds in (0, {MAX_DURATION:g}] "
                             f"(got {value:g})")
        return value

    def at_least(value, name, lo):
        if value is None or value < lo:
            raise ValueError(f"{name} must be an integer >= {lo} (got {value})")
        return value

    methods = tuple(m for m in args.methods.split(",") if m)
    unknown = [m for m in methods if m not in PC_METHODS]
    if unknown or not methods:
        raise ValueError(f"--methods must name some of {', '.join(PC_METHODS)} "
                         f"(got {args.methods!r})")
    try:
        substeps = tuple(int(n) for n in args.substeps.split(",") if n)
    except ValueError:
        substeps = ()
    if not substeps or min(substeps) < 1:
        raise ValueError(f"--substeps must be integers >= 1, comma separated "
                         f"(got {args.substeps!r})")
    if args.pc_repeat is not None:
        at_least(args.pc_repeat, "--pc-repeat", 1)
    mc_runs = at_least(args.mc_runs, "--mc-runs", 0)
    check_fits_in_memory(mc_runs * _MC_BYTES_PER_RUN, "--mc-runs", f"{mc_runs} runs")
    if not (math.isfinite(args.budget) and args.budget > 0):
        raise ValueError(f"--budget must be a number of seconds > 0 (got {args.budget:g})")
    check_output_file(args.out, "--out")
    return dict(duration=duration(args.duration, "--duration"),
                repeat=at_least(args.repeat, "--repeat", 1), pc_repeat=args.pc_repeat,
                mc_runs=mc_runs, mc_duration=duration(args.mc_duration, "--mc-duration"),
                workers=at_least(args.workers, "--workers", 1), budget=args.budget,
                methods=methods, substeps=substeps, cache=not args.no_cache,
                measure_compile=not args.no_compile,
                explorer_updates=at_least(args.explorer_updates, "--explorer-updates", 0),
                startup_repeat=at_least(args.startup_repeat, "--startup-repeat", 0),
                soft_meter_rows=at_least(args.soft_meter_rows, "--soft-meter-rows", 0),
                soft_meter_repeat=at_least(args.soft_meter_repeat, "--soft-meter-repeat", 1))


def main(argv=None, prog: str = "python benchmarks/bench.py") -> int:
    """Command line: ``valvelib bench [--out reports/bench.json] [options]``.

    Every option is checked before the engine is imported or anything runs (a bad one is
    one line ``<prog>: error: ...`` and exit status 2); the report's folder is created.

    bench.json keys: ``valvelib_wall_s``, ``valvelib_n_sub`` (the engine's accuracy-matched
    substeps), ``valvelib_rms_rad``, ``python_control_best_wall_s``,
    ``speedup_vs_python_control``, ``realtime_factor``, ``montecarlo_1000x10s_wall_s``,
    ``recording_vs_rerun_floor`` (``record_run`` over rerun's own ``send_columns`` of the
    same data; ``recording`` holds both times and the overhead against the simulation),
    ``numba_compile_s``, ``explorer_position_update_ms`` and
    ``explorer_flow_update_ms`` (median wall time of one slider change, ``explorers`` holds
    each change), ``soft_meter_rows_per_s_end_to_end``, ``soft_meter_vs_pandas``,
    ``soft_meter_peak_rss_mib`` (``soft_meter``: every run), ``startup_s``
    (``valvelib --version``) and ``import_s`` (``import valvelib``), each the median of fresh
    processes, ``methods`` (one row per method with its tolerance or substep search),
    ``references``, ``compile``, ``startup``, ``montecarlo``, ``recording``, ``machine``,
    ``goals`` (each figure of :data:`GOALS` with its goal, whether it is met and the machine
    it was measured on).
    """
    ap = build_parser(prog)
    args = ap.parse_args(argv)
    try:
        options = check_options(args)
    except ValueError as exc:
        ap.error(str(exc))
    try:
        report = run_benchmark(**options, log=lambda s: print(s, file=sys.stderr, flush=True))
    except ValueError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    print(format_table(report))
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(_jsonable(report), indent=2, sort_keys=True) + "\n")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
