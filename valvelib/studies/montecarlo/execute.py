"""Running a Monte Carlo batch: the base case, picklable chunks, executors, the progress bar.

:func:`montecarlo` draws the design (:mod:`~valvelib.studies.montecarlo.design`), cuts it
into :class:`ChunkTask` chunks that any :class:`concurrent.futures.Executor` runs
(:func:`run_chunk`: the flow-loop kernel and the metric kernel per run, the case rebuilt
once per worker process from the scenario's name), and assembles the
:class:`~valvelib.studies.montecarlo.result.MonteCarloResult`.
"""

from __future__ import annotations

import itertools
import math
import os
import threading
import time
from collections import OrderedDict
from concurrent.futures import Executor, ProcessPoolExecutor, ThreadPoolExecutor, as_completed
from dataclasses import dataclass

import numpy as np

from ...core.validate import check_in_range, check_int_at_least, check_nonnegative, check_positive
from ...sim.flow import FlowRun, invalid_mask
from .design import DESIGNS, parse_variations, random_design, sobol_design, variation_groups
from .metrics import (
    HOLD_AFTER,
    HOLD_BAND,
    METRICS,
    MONTECARLO_METRICS,
    N_SUB,
    SLIP_VELOCITY,
    comparisons,
    run_metrics,
)
from .result import MonteCarloResult

__all__ = ["montecarlo", "ChunkTask", "run_chunk", "flow_case",
           "progress_bar", "default_workers"]


def progress_bar(total, desc="", progress=None, unit="run", **kwargs):
    """A ``tqdm.auto`` progress bar (a text bar on a terminal, a widget in Jupyter).

    Parameters
    ----------
    total : int
        Number of items, >= 0.
    desc : str
        Text before the bar.
    progress : bool or None
        True: always drawn; False: never; None (auto): off when the environment variable
        ``CI`` is set or the output is not a terminal (a Jupyter kernel draws its widget),
        and shown only once the work has lasted 1 s.
    unit : str
        Name of one item.
    **kwargs
        Passed to ``tqdm`` (e.g. ``file=``, ``mininterval=``).

    Returns
    -------
    tqdm.auto.tqdm
        Call ``update(k)`` and ``close()`` (or use it as a context manager).

    Examples
    --------
    >>> import io
    >>> buf = io.StringIO()
    >>> with progress_bar(4, "runs", progress=True, file=buf) as bar:
    ...     bar.update(4)
    >>> "4/4" in buf.getvalue()
    True
    """
    from tqdm.auto import tqdm

    total = check_int_at_least(total, "total", 0)
    if progress is None:
        disable = True if os.environ.get("CI") else None
        kwargs.setdefault("delay", 1.0)
    elif isinstance(progress, bool | np.bool_):
        disable = not bool(progress)
    else:
        raise TypeError(f"progress must be True, False or None (got {progress!r})")
    return tqdm(total=total, desc=desc, unit=unit, disable=disable, **kwargs)


# --------------------------------------------------------------------------- case
@dataclass
class _Case:
    run: FlowRun
    full_scale: float
    name: str
    duration: float

    @property
    def friction(self):
        """The plant's (nominal true) friction model, which the friction group perturbs."""
        return self.run.actuator.friction


def flow_case(scenario, duration=None, seed=0, plant=None):
    """The flow-loop configuration of ``scenario`` as the Monte Carlo base case.

    Parameters
    ----------
    scenario : str or FlowRun
        A flow scenario name of :mod:`valvelib.sim.scenarios`, or a prepared
        :class:`valvelib.sim.flow.FlowRun` (then its ``params`` must hold
        ``"full_scale_flow"`` [m³/s], or the default rig's full-scale flow is used).
    duration : float, optional
        Simulated time [s] (default: the scenario's).
    seed : int
        Seed of the base instruments' calibration and commissioning, >= 0.
    plant : Plant, optional
        The installation the scenario runs on, commissioned with ``seed`` (default
        ``Plant()``; a named scenario only).

    Returns
    -------
    _Case
        ``run`` (FlowRun), ``full_scale`` [m³/s], ``name``, ``duration`` [s].

    Raises
    ------
    ValueError
        Unknown scenario name, or a position-only scenario (no flow loop).
    """
    if isinstance(scenario, FlowRun):
        if plant is not None:
            raise ValueError("plant applies to a named scenario (a FlowRun is prepared on its "
                             "plant already)")
        run = scenario
        fs = run.params.get("full_scale_flow")
        if fs is None:
            from ...rigs.pipe_loop import PipeLoop

            fs = PipeLoop().full_scale_flow()
        dur = (run.setpoint.size - 1) * run.ts
        return _Case(run, float(fs), str(run.params.get("scenario", "")), dur)
    from ...sim import scenarios as sc

    return _case_from_scenarios(sc, str(scenario), duration, seed, plant)


def _case_from_scenarios(sc, name, duration, seed, plant=None):
    run, full_scale, dur = sc.prepare_scenario_run(name, duration=duration, seed=seed,
                                                   plant=plant)
    return _Case(run, float(full_scale), name, float(dur))


#: Tasks per worker of a batch's default chunking: enough that the last tasks, which
#: leave the other workers idle, are short (1000 runs of 10 s on 2 workers: 21 runs,
#: about 0.1 s, a task; 8 a worker left up to 0.3 s of one core idle at the end).
TASKS_PER_WORKER = 24


# Cases by key in this process: the batch's own case while it runs locally, and the cases
# a worker process rebuilt from a task's (scenario, duration, seed).
_CASES: OrderedDict = OrderedDict()


_CASES_LOCK = threading.Lock()


_CASES_KEEP = 8


_TOKENS = itertools.count()


def _cached_case(key, spec):
    with _CASES_LOCK:
        case = _CASES.get(key)
        if case is not None:
            _CASES.move_to_end(key)
            return case
        if spec is None:
            raise RuntimeError(
                "this worker has no copy of the batch's FlowRun (its compiled kernels do "
                "not pickle); pass the scenario name to montecarlo to run on this executor")
        case = flow_case(spec[0], duration=spec[1], seed=spec[2],
                         plant=spec[3] if len(spec) > 3 else None)
        _CASES[key] = case
        while len(_CASES) > _CASES_KEEP:
            _CASES.popitem(last=False)
        return case


# --------------------------------------------------------------------------- chunks
@dataclass(frozen=True)
class ChunkTask:
    """One chunk of a batch: everything a worker needs, all picklable.

    Attributes
    ----------
    key : tuple
        The case's key in the worker's cache.
    spec : tuple or None
        ``(scenario, duration [s], seed)`` or ``(scenario, duration [s], seed, plant)`` to
        rebuild the case where it is not cached (None for a prepared FlowRun, which runs
        only in this process or its forks).
    variations : dict[str, numpy.ndarray]
        The chunk's value of every variable (:func:`variation_groups`).
    keys : numpy.ndarray
        The chunk's noise keys.
    seed : int
        Master seed (entropy of every run's ``SeedSequence``).
    dp_min : float
        Valid region of Eq. 4 [Pa].
    skip : float
        Start-up time left out of the metrics [s].
    window : int
        Logged rows per flow-meter window.
    n_sub : int
        Actuator substeps per control period.
    """

    key: tuple
    spec: tuple | None
    variations: dict
    keys: np.ndarray
    seed: int
    dp_min: float
    skip: float
    window: int
    n_sub: int = N_SUB

    def __len__(self):
        return int(self.keys.size)


def _variant(case: _Case, var: dict, i: int) -> dict:
    """Run i's records: the perturbed friction in the plant, cv_scale, biased meters."""
    run = case.run
    ap, _, ct_table = run.plant
    friction = case.friction.perturbed(**{name: var[f"friction_{name}"][i]
                                          for name in case.friction.uncertain})
    rig = run.rig_p.copy()
    rig["cv_scale"] *= var["cv_scale"][i]
    m1 = run.m1_p.copy()
    m2 = run.m2_p.copy()
    m1["offset_error"] += var["p1_bias"][i]
    m2["offset_error"] += var["p2_bias"][i]
    m1["noise_std"] *= var["pressure_noise"][i]
    m2["noise_std"] *= var["pressure_noise"][i]
    return {"rig_p": rig, "plant": (ap, friction.params(), ct_table), "m1_p": m1, "m2_p": m2}


def run_chunk(task: ChunkTask) -> np.ndarray:
    """Run one chunk (the task every executor runs) and return its metric records.

    Returns
    -------
    numpy.ndarray
        ``len(task)`` :data:`MONTECARLO_METRICS` records, in the chunk's order.
    """
    case = _cached_case(task.key, task.spec)
    run = case.run
    res = MONTECARLO_METRICS.empty(len(task))
    logs = run.empty_logs()
    mask = invalid_mask(run.flag_names)
    for i in range(len(task)):
        seq = np.random.SeedSequence(task.seed, spawn_key=(int(task.keys[i]),))
        log, xlog, _, _, nrows = run.run(np.random.default_rng(seq), out=logs,
                                         n_sub=task.n_sub, **_variant(case, task.variations, i))
        ok = comparisons(log, nrows, task.skip, task.dp_min, mask, task.window)
        run_metrics(log, np.ascontiguousarray(xlog[:, 0]), np.ascontiguousarray(xlog[:, 1]),
                    nrows, ok, task.skip, case.full_scale, HOLD_AFTER, HOLD_BAND,
                    SLIP_VELOCITY, res[i:i + 1])
    return res


def _open_executor(executor, workers):
    """(executor, owned, name): an owned pool is shut down after the batch."""
    if isinstance(executor, Executor):
        return executor, False, type(executor).__name__
    if executor == "thread":
        return ThreadPoolExecutor(max_workers=workers), True, "thread"
    import multiprocessing as mp

    if "fork" not in mp.get_all_start_methods():  # pragma: no cover - Windows/macOS
        raise ValueError("executor='process' needs the POSIX 'fork' start method")
    # the forked workers inherit this process's case cache, so a FlowRun works too
    return (ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("fork")),
            True, "process")


def _check_executor(executor):
    if isinstance(executor, str):
        if executor not in ("thread", "process"):
            raise ValueError("executor must be 'thread', 'process' or a "
                             f"concurrent.futures.Executor (got {executor!r})")
    elif not isinstance(executor, Executor):
        raise TypeError("executor must be 'thread', 'process' or a "
                        f"concurrent.futures.Executor (got {type(executor).__name__})")


def _run_tasks(tasks, executor, workers, bar):
    """Metric records of every task, in task order."""
    results = [None] * len(tasks)
    if workers == 1 and isinstance(executor, str):
        for j, task in enumerate(tasks):
            results[j] = run_chunk(task)
            bar.update(len(task))
        return results, "serial"
    pool, owned, name = _open_executor(executor, workers)
    futures = {}
    try:
        futures = {pool.submit(run_chunk, task): j for j, task in enumerate(tasks)}
        for fut in as_completed(futures):
            j = futures[fut]
            results[j] = fut.result()
            bar.update(len(tasks[j]))
    except BaseException:
        for fut in futures:
            fut.cancel()
        raise
    finally:
        if owned:
            pool.shutdown(wait=True, cancel_futures=True)
    return results, name


# --------------------------------------------------------------------------- batch
def montecarlo(scenario="flow_steps", n=1000, variations=None, seed=0, workers=2, progress=None,
               duration=None, skip=0.5, dp_min_fraction=0.1, chunk=None, executor="thread",
               design="random", second_order=False, n_sub=N_SUB, plants=None):
    """Run variants of a flow-control scenario and collect per-run metrics.

    Parameters
    ----------
    scenario : str or FlowRun
        Flow scenario name (:mod:`valvelib.sim.scenarios`) or a prepared
        :class:`~valvelib.sim.flow.FlowRun` (see :func:`flow_case`; then ``executor``
        must share this process: ``"thread"``, ``"process"`` or a thread pool).
    n : int
        ``design="random"``: number of runs, >= 1. ``design="sobol"``: base samples N
        of the Saltelli design, a power of 2 >= 2 (``N·(k + 2)`` runs for k factors).
    variations : None, sequence of str, or dict
        Which uncertainties to vary (see the module docstring): names of
        :data:`VARIATION_DEFAULTS`, or a dict name -> half-range (``friction``, ``cv``,
        ``pressure_noise`` relative [1]; ``pressure_bias`` [Pa]; ``seed`` on/off). None:
        all, defaults.
    seed : int
        Master seed, >= 0 (variation values or Sobol' sequence, noise seeds, base
        instruments, bootstrap of the indices).
    workers : int
        Threads or processes of a ``"thread"`` / ``"process"`` executor, >= 1 (2 uses
        both cores of this machine); with an Executor it only sizes the default chunks.
    progress : bool or None
        Progress bar (:func:`progress_bar`): True always, False never, None (default)
        when the batch lasts more than 1 s on a terminal or in Jupyter and ``CI`` is unset.
    duration : float, optional
        Simulated time per run [s] (default the scenario's).
    skip : float
        Start-up time left out of the metrics, >= 0 [s].
    dp_min_fraction : float
        Valid region of the prediction error: Δp >= this fraction of the pressure
        meters' span [1].
    chunk : int, optional
        Runs per task, >= 1 (default: the runs split in about :data:`TASKS_PER_WORKER`
        tasks per worker).
    executor : {"thread", "process"} or concurrent.futures.Executor
        Thread pool over the ``nogil`` kernels (default), a ``fork`` process pool, or any
        Executor, e.g. ``dask.distributed.Client(...).get_executor()`` for a cluster
        (valvelib importable on every worker; a named scenario is rebuilt once per
        worker process). An Executor passed in is not shut down.
    design : {"random", "sobol"}
        Independent random runs, or Saltelli's design for Sobol' indices
        (:meth:`MonteCarloResult.sensitivity`).
    second_order : bool
        Sobol' design only: also sample for second-order indices (``N·(2k + 2)`` runs;
        :attr:`SobolIndices.S2`). First and total order need only ``N·(k + 2)``.
    n_sub : int
        Actuator substeps per 1 ms control period, >= 1 (default :data:`N_SUB`, the
        fewest that meet the accuracy bar of the module docstring; 10 is the engine's
        default for single runs).
    plants : sequence of Plant, optional
        Run the batch over these installations (:class:`~valvelib.rigs.plant.Plant`, e.g.
        :func:`valvelib.rigs.population.population`): each plant is commissioned with
        ``seed`` and is the base case of ``n`` runs (random design only), ``n`` times the
        number of plants in all; :attr:`MonteCarloResult.plant_index` says whose run is
        whose. ``variations=()`` runs each plant as it is, with its own noise per run.

    Returns
    -------
    MonteCarloResult

    Raises
    ------
    ValueError
        Unknown variation name, scenario or design, a half-range out of range, ``n < 1``
        (or not a power of 2 for a Sobol' design), ``workers < 1``, unknown ``executor``.
    TypeError
        ``executor`` neither a name nor an Executor, or a FlowRun with an executor that
        does not share this process.

    See Also
    --------
    valvelib.studies.montecarlo.result.MonteCarloResult.sensitivity : the Sobol' indices.

    References
    ----------
    .. [1] A. Saltelli et al., "Variance based sensitivity analysis of model output. Design and
       estimator for the total sensitivity index", Computer Physics Communications 181(2),
       259-270, 2010.
    .. [2] J. Herman, W. Usher, "SALib: An open-source Python library for sensitivity analysis",
       Journal of Open Source Software 2(9), 97, 2017.

    Examples
    --------
    >>> import valvelib as vl
    >>> mc = vl.montecarlo("flow_steps", n=4, duration=2.0, seed=1, workers=1, progress=False)
    >>> mc.metrics["flow_prediction_rms_pct"].shape
    (4,)
    >>> sob = vl.montecarlo("flow_steps", n=4, duration=1.0, variations={"cv": 0.1},
    ...                     design="sobol", workers=1, progress=False)
    >>> sob.n, sob.factors, sob.dominant("flow_prediction_bias_pct")
    (12, ('cv',), 'cv')
    """
    n = check_int_at_least(n, "n", 1)
    seed = check_int_at_least(seed, "seed", 0)
    workers = check_int_at_least(workers, "workers", 1)
    n_sub = check_int_at_least(n_sub, "n_sub", 1)
    skip = float(check_nonnegative(skip, "skip", "s"))
    dp_min_fraction = float(check_in_range(dp_min_fraction, "dp_min_fraction", 0.0, 1.0))
    _check_executor(executor)
    if design not in DESIGNS:
        raise ValueError(f"design must be one of {list(DESIGNS)} (got {design!r})")
    if design == "sobol" and (n < 2 or n & (n - 1)):
        raise ValueError(f"n must be a power of 2 >= 2 for design='sobol' (got {n}): the "
                         "balance properties of Sobol' points need it")
    if duration is not None:
        duration = float(check_positive(duration, "duration", "s"))
    if isinstance(scenario, FlowRun) and isinstance(executor, Executor) \
            and not isinstance(executor, ThreadPoolExecutor):
        raise TypeError("executor: a prepared FlowRun holds compiled kernels that do not "
                        "pickle; pass the scenario name to run on this executor")
    if plants is not None:
        return _over_plants(scenario, n, variations, seed, workers, progress, duration, skip,
                            dp_min_fraction, chunk, executor, design, n_sub, plants)
    case = flow_case(scenario, duration=duration, seed=seed)
    run = case.run
    span = float(run.m1_p[0]["span_hi"] - run.m1_p[0]["span_lo"])
    bias_default = 0.0025 * span  # accuracy class of the Sensys PSH meters: 0.25 % of span
    ranges = parse_variations(variations, bias_default)
    groups = variation_groups(case.friction)
    problem = None
    if design == "random":
        var, keys = random_design(groups, ranges, n, seed)
    else:
        problem, var, keys = sobol_design(groups, ranges, n, seed, bool(second_order))
    runs = keys.size
    dp_min = dp_min_fraction * span
    window = max(1, int(round(run.mf_every / run.log_every)))
    if chunk is None:
        chunk = max(1, math.ceil(runs / (TASKS_PER_WORKER * workers)))
    chunk = check_int_at_least(chunk, "chunk", 1)
    if isinstance(scenario, FlowRun):
        key, spec = ("run", next(_TOKENS)), None
    else:
        spec = (case.name, case.duration, seed)
        key = ("scenario", *spec)
    tasks = [ChunkTask(key, spec, {v: a[i:i + chunk] for v, a in var.items()},
                       keys[i:i + chunk], seed, dp_min, skip, window, n_sub)
             for i in range(0, runs, chunk)]
    metrics, used, wall = _run_cases({key: case}, tasks, executor, workers, progress,
                                     f"montecarlo {case.name or 'run'}")
    return MonteCarloResult(scenario=case.name, n=runs, duration=case.duration, seed=seed,
                            ranges=ranges, variations=var, metrics=metrics, run_seeds=keys,
                            wall_time=wall, workers=workers, groups=groups, design=design,
                            n_base=n if design == "sobol" else 0, problem=problem,
                            second_order=bool(second_order) and design == "sobol",
                            executor=used, n_sub=n_sub)


def default_workers() -> int:
    """Cores available to this process (``os.sched_getaffinity`` where it exists)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _run_cases(cases, tasks, executor, workers, progress, desc):
    """Run ``tasks`` with ``cases`` (key -> case) in this process's cache meanwhile:
    (metric name -> values of every run in task order, executor name, wall time [s])."""
    with _CASES_LOCK:
        _CASES.update(cases)
    t0 = time.perf_counter()
    try:
        with progress_bar(sum(len(t) for t in tasks), desc, progress) as bar:
            results, used = _run_tasks(tasks, executor, workers, bar)
    finally:
        with _CASES_LOCK:
            for key in cases:
                _CASES.pop(key, None)
    wall = time.perf_counter() - t0
    table = np.concatenate(results)
    metrics = {name: np.ascontiguousarray(table[name]) for name in METRICS}
    metrics["n_valid"] = metrics["n_valid"].astype(np.int64)
    return metrics, used, wall


def _over_plants(scenario, n, variations, seed, workers, progress, duration, skip,
                 dp_min_fraction, chunk, executor, design, n_sub, plants):
    """:func:`montecarlo` over ``plants``: ``n`` runs on each plant's own case."""
    from ...rigs.plant import Plant

    plants = tuple(plants)
    if not plants or not all(isinstance(p, Plant) for p in plants):
        raise TypeError("plants must be a non-empty sequence of valvelib.Plant")
    if design != "random":
        raise ValueError("plants: a batch over plants has the random design only (got "
                         f"design={design!r})")
    if isinstance(scenario, FlowRun):
        raise ValueError("plants applies to a named scenario (a FlowRun is prepared on its "
                         "plant already)")
    cases = [flow_case(scenario, duration=duration, seed=seed, plant=p) for p in plants]
    base = cases[0]
    span = float(base.run.m1_p[0]["span_hi"] - base.run.m1_p[0]["span_lo"])
    ranges = parse_variations(variations, 0.0025 * span)
    groups = variation_groups(base.friction)
    if any(variation_groups(c.friction) != groups for c in cases):
        raise ValueError("plants: every plant's friction model must declare the same "
                         "uncertain parameters (one design for all)")
    runs = n * len(plants)
    var, keys = random_design(groups, ranges, runs, seed)
    window = max(1, int(round(base.run.mf_every / base.run.log_every)))
    chunk = max(1, math.ceil(runs / (TASKS_PER_WORKER * workers))) if chunk is None else \
        check_int_at_least(chunk, "chunk", 1)
    chunk = min(chunk, n)
    keyed, tasks = {}, []
    for j, (plant, case) in enumerate(zip(plants, cases, strict=True)):
        spec = (case.name, case.duration, seed, plant)
        key = ("plant", case.name, case.duration, seed, plant.digest())
        keyed[key] = case
        dp_min = dp_min_fraction * float(case.run.m1_p[0]["span_hi"] - case.run.m1_p[0]["span_lo"])
        for i in range(j * n, (j + 1) * n, chunk):
            stop = min(i + chunk, (j + 1) * n)
            tasks.append(ChunkTask(key, spec, {v: a[i:stop] for v, a in var.items()},
                                   keys[i:stop], seed, dp_min, skip, window, n_sub))
    metrics, used, wall = _run_cases(keyed, tasks, executor, workers, progress,
                                     f"montecarlo {base.name} over {len(plants)} plants")
    return MonteCarloResult(scenario=base.name, n=runs, duration=base.duration, seed=seed,
                            ranges=ranges, variations=var, metrics=metrics, run_seeds=keys,
                            wall_time=wall, workers=workers, groups=groups, design="random",
                            executor=used, n_sub=n_sub,
                            plants=tuple(p.name for p in plants),
                            plant_index=np.repeat(np.arange(len(plants)), n))
