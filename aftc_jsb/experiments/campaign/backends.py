"""Where the runs execute: one run in a worker (:func:`execute_run`, never raises), worker
start-up (one BLAS thread, Ctrl-C left to the parent, a short warm-up run), a local process
pool that survives worker crashes, and a Dask cluster.

Tasks and results are plain dicts (JSBSim objects are not picklable); a task holds
``run_id``, ``scenario`` (the raw dict), ``plant``, ``source``, ``log_dir`` and ``timeout_s``;
a result ``run_id``, ``status``, ``error``, ``summary``, ``landing`` and ``wall_s``.

Wall-clock limits (``timeout_s``): in a pool worker, :func:`run_limited` arms SIGALRM and the
run stops within a frame of the limit; a worker that does not answer (stuck in compiled code)
is killed after ``2 timeout_s + HANG_GRACE_S`` from submission and the pool replaced. On Dask
(tasks run in threads: no SIGALRM) the limit is a timeout on the future, from submission plus
``DASK_START_GRACE_S``, with at most one run per worker thread in flight; the future is
cancelled and its worker restarted (best effort).
"""

from __future__ import annotations

import contextlib
import copy
import importlib
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any

from threadpoolctl import ThreadpoolController

from aftc_jsb.atomic import write_text_atomic
from aftc_jsb.errors import AftcError

BLAS_ENV = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
Task = dict[str, Any]
Result = dict[str, Any]
OnResult = Callable[[Result], None]

_BUNDLES: dict[str, Any] = {}
HANG_GRACE_S = 30.0  # pool: a worker silent this long past twice the limit is killed


class RunTimeout(BaseException):
    """A run's wall-clock limit passed (raised by SIGALRM in a pool worker). Not an
    Exception, so that nothing on the way up mistakes it for the run's own failure."""


def timeout_result(task: Task, elapsed_s: float | None = None, note: str = "") -> Result:
    """The failed row of a run stopped at its wall-clock limit."""
    res = failed_result(
        task, f"run exceeded the wall-clock limit run_timeout_s = {task['timeout_s']:g} s{note}"
    )
    res["wall_s"] = elapsed_s
    return res


def one_line(exc: BaseException) -> str:
    """An exception's message on one line (its type name if it has none)."""
    text = " ".join(str(exc).split())
    return text or type(exc).__name__


def failed_result(task: Task, error: str) -> Result:
    """The result of a run that did not come back from its worker."""
    return {
        "run_id": task["run_id"],
        "status": "failed",
        "error": error,
        "summary": None,
        "landing": None,
    }


# ---------------------------------------------------------------------------------------------
# inside a worker


def _bundle(directory: Path) -> Any:
    """The model bundle, opened once per worker process."""
    from aftc_jsb.learning.bundle import ModelBundle

    key = str(directory.resolve())
    if key not in _BUNDLES:
        _BUNDLES[key] = ModelBundle.open(directory)
    return _BUNDLES[key]


def execute_run(task: Task) -> Result:
    """Validate and fly one run; never raises: failures come back as ``status = "failed"``.

    ``task`` holds plain data only: ``run_id``, ``scenario`` (the raw dict), ``plant``,
    ``source`` and ``log_dir`` (None or a folder to save the run in). The result's
    ``landing`` is the run's :attr:`~aftc_jsb.loop.runner.RunResult.landing` (JSON-ready;
    None without a ship, without the 6-DOF, or when the run failed).
    """
    from aftc_jsb.analysis.metrics import run_summary
    from aftc_jsb.loop.runner import fault_onset, run
    from aftc_jsb.scenario.parse import parse_scenario

    t0 = time.perf_counter()
    out: Result = {
        "run_id": task["run_id"],
        "status": "failed",
        "error": None,
        "summary": None,
        "landing": None,
    }
    log_dir = Path(task["log_dir"]) if task.get("log_dir") else None
    try:
        scenario = parse_scenario(
            task["scenario"], source=task.get("source", ""), default_name=task["run_id"]
        )
        result = run(
            scenario, plant=task["plant"], bundle=_bundle(scenario.models_dir()),
            track=bool(task.get("acmi")),
        )  # fmt: skip
        out["summary"] = run_summary(
            result.log,
            result.plants,
            scenario.input_names,
            fault_onset(scenario),
            result.terminations,
            float(result.info["dt"]),
        )
        out["landing"] = result.landing
        out["status"] = "ok"
        if log_dir is not None:
            out["error"] = _saved_outputs(result, log_dir)
            if out["error"] is not None:  # flown, but its folder is not the whole set
                out["status"] = "failed"
    except AftcError as exc:
        out["error"] = one_line(exc)
    except Exception as exc:
        out["error"] = f"{type(exc).__name__}: {one_line(exc)}"
    if log_dir is not None and out["status"] == "failed":
        with contextlib.suppress(OSError):
            write_text_atomic(log_dir / "error.txt", out["error"] + "\n")
    out["wall_s"] = time.perf_counter() - t0
    return out


def _saved_outputs(result: Any, log_dir: Path) -> str | None:
    """Write a run's files into ``log_dir``; None when every one was written, else the one
    line that says which were not (the row then counts as failed, its metrics kept)."""
    from aftc_jsb.analysis.run_files import save_run

    try:
        saved = save_run(result, log_dir)
    except Exception as exc:  # the log itself could not be written (a full disk)
        return f"outputs not saved: {one_line(exc)}"
    if saved.complete:
        return None
    return "outputs not all written: " + "; ".join(saved.failure_lines())


def _on_alarm(signum: int, frame: Any) -> None:
    raise RunTimeout()


def run_limited(task: Task) -> Result:
    """:func:`execute_run` under the task's ``timeout_s`` (SIGALRM; only in a process's main
    thread, elsewhere the caller enforces the limit). Never raises."""
    limit = task.get("timeout_s")
    usable = hasattr(signal, "setitimer") and threading.current_thread() is threading.main_thread()
    if not limit or not usable:
        return execute_run(task)
    t0 = time.perf_counter()
    previous = signal.signal(signal.SIGALRM, _on_alarm)
    try:
        signal.setitimer(signal.ITIMER_REAL, float(limit))
        try:
            return execute_run(task)
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0.0)
    except RunTimeout:
        return timeout_result(task, time.perf_counter() - t0)
    finally:
        signal.signal(signal.SIGALRM, previous)


def limit_blas_threads(n: int = 1) -> list[str]:
    """Set the thread count of every BLAS loaded in this process (numpy's and scipy's own
    copies) through threadpoolctl; returns the paths of the libraries changed.

    Needed in forked workers: the environment variables are read when OpenBLAS loads, which
    happened in the parent. An idle OpenBLAS thread spins after each call, so with the default
    (one thread per core) every run keeps a second core busy and workers only compete."""
    blas = ThreadpoolController().select(user_api="blas")
    blas.limit(limits=n)
    return [str(lib["filepath"]) for lib in blas.info()]


def warm_up(scenario: dict[str, Any] | None = None, plant: str = "both") -> int:
    """Pay a worker's one-time costs (imports, compiled-kernel loading, first JSBSim load) with a
    0.1 s fault-free run of ``scenario``, so that they do not land on the first real run.
    Errors are ignored: the real runs report them. Returns the process id."""
    from aftc_jsb.loop.runner import run
    from aftc_jsb.scenario.parse import parse_scenario

    if scenario is not None:
        raw = copy.deepcopy(scenario)
        raw["duration_s"] = 0.1
        raw.pop("faults", None)
        if isinstance(raw.get("law"), dict):
            raw["law"].pop("R_switch", None)
        with contextlib.suppress(Exception):
            sc = parse_scenario(raw, source="warm-up", default_name="warm-up")
            run(sc, plant=plant, bundle=_bundle(sc.models_dir()))
    return os.getpid()


def _warm_worker(*warm: Any) -> int:
    """Worker warm-up: the imports, one BLAS thread in every library now loaded, a short run."""
    importlib.import_module("aftc_jsb.analysis.run_files")  # a run and its files; loads OpenBLAS
    with contextlib.suppress(Exception):
        limit_blas_threads(1)
    return warm_up(*warm)


def _init_worker() -> None:
    """Worker start-up: leave Ctrl-C to the parent, SIGTERM ends the worker (not the
    parent's handler, inherited by fork), one BLAS thread per process."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    for name in BLAS_ENV:
        os.environ.setdefault(name, "1")
    with contextlib.suppress(Exception):
        limit_blas_threads(1)


# ---------------------------------------------------------------------------------------------
# the local process pool


def default_start_method() -> str:
    """``fork`` where available and the process is single-threaded (fast start), else spawn."""
    methods = multiprocessing.get_all_start_methods()
    if "fork" in methods and sys.platform.startswith("linux") and threading.active_count() == 1:
        return "fork"
    return "spawn"


@contextlib.contextmanager
def _single_thread_blas_env() -> Iterator[None]:
    """BLAS/OpenMP thread counts of 1 in the environment the workers are started with."""
    saved = {k: os.environ.get(k) for k in BLAS_ENV}
    for k in BLAS_ENV:
        os.environ.setdefault(k, "1")
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _start_pool(ctx: Any, n: int, warm: tuple[Any, ...]) -> ProcessPoolExecutor:
    """A pool of ``n`` started, warmed-up workers (BLAS single-threaded, Ctrl-C left to the
    parent)."""
    if ctx.get_start_method() == "fork":  # children inherit the imports
        importlib.import_module("aftc_jsb.analysis.metrics")
        importlib.import_module("aftc_jsb.analysis.run_files")
    with _single_thread_blas_env():
        pool = ProcessPoolExecutor(max_workers=n, mp_context=ctx, initializer=_init_worker)
        try:
            for fut in [pool.submit(_warm_worker, *warm) for _ in range(n)]:
                fut.result()
        except Exception as exc:  # BrokenProcessPool: the workers cannot even start
            pool.shutdown(wait=True, cancel_futures=True)
            hint = ""
            if ctx.get_start_method() != "fork":
                hint = (
                    " (with spawn, a script must call run_campaign under if __name__ == '__main__')"
                )
            raise AftcError(
                f"campaign worker processes failed to start: {type(exc).__name__}: "
                f"{one_line(exc)}{hint}"
            ) from None
    return pool


def _kill_workers(pool: ProcessPoolExecutor) -> None:
    """Kill the pool's worker processes (the pool breaks; its futures fail)."""
    for proc in list((getattr(pool, "_processes", None) or {}).values()):
        with contextlib.suppress(Exception):
            proc.kill()


def _poll_s(started: dict[Future, tuple[Task, float]]) -> float | None:
    """Seconds until the first in-flight run is overdue (None: no limits)."""
    deadlines = [
        t0 + 2.0 * task["timeout_s"] + HANG_GRACE_S
        for task, t0 in started.values()
        if task.get("timeout_s")
    ]
    return max(0.01, min(deadlines) - time.monotonic()) if deadlines else None


def _settle(fut: Future, task: Task, on_result: OnResult) -> bool:
    """Report a finished future's result; False if its worker died (the run is lost)."""
    try:
        res = fut.result()
    except BrokenProcessPool:
        return False
    except Exception as exc:  # e.g. a result that does not unpickle
        res = failed_result(task, f"{type(exc).__name__}: {one_line(exc)}")
    on_result(res)
    return True


def _drain(
    pool: ProcessPoolExecutor, pending: deque[Task], limit: int, on_result: OnResult
) -> list[Task]:
    """Feed ``pending`` to ``pool`` (at most ``limit`` in flight) until done or the pool breaks;
    returns the runs that were in flight when it broke (empty if it did not). A run silent
    past its hard deadline is a failed row and the pool is killed (see the module doc)."""
    inflight: dict[Future, tuple[Task, float]] = {}
    while pending or inflight:
        while pending and len(inflight) < limit:
            task = pending.popleft()
            try:
                inflight[pool.submit(run_limited, task)] = (task, time.monotonic())
            except BrokenProcessPool:
                pending.appendleft(task)
                return [t for t, _ in inflight.values()]
        done, _ = wait(inflight, timeout=_poll_s(inflight), return_when=FIRST_COMPLETED)
        if not done and _expire(pool, inflight, on_result):
            wait(inflight, timeout=10.0)  # the broken pool fails the rest
            return [t for f, (t, _) in inflight.items() if not _settle(f, t, on_result)]
        lost = [inflight[f][0] for f in done if not _settle(f, inflight[f][0], on_result)]
        for fut in done:
            del inflight[fut]
        if lost:
            return lost + [t for t, _ in inflight.values()]
    return []


def _expire(
    pool: ProcessPoolExecutor, inflight: dict[Future, tuple[Task, float]], on_result: OnResult
) -> bool:
    """Fail the runs past their hard deadline and kill the pool; whether there were any."""
    now = time.monotonic()
    hung = [
        f
        for f, (task, t0) in inflight.items()
        if task.get("timeout_s") and now >= t0 + 2.0 * task["timeout_s"] + HANG_GRACE_S
    ]
    if not hung:
        return False
    for fut in hung:
        task, t0 = inflight.pop(fut)
        on_result(
            timeout_result(task, now - t0, note="; the worker did not stop it and was killed")
        )
    _kill_workers(pool)
    return True


def run_pool(
    tasks: list[Task],
    workers: int,
    start_method: str,
    on_result: OnResult,
    timing: dict[str, float],
) -> None:
    """Run on a local process pool, at most two runs per worker in flight.

    If a worker dies (a crash inside JSBSim), the runs that were in flight are retried one by
    one in a fresh single-worker pool, so only a run that crashes by itself is marked failed;
    the rest of the campaign goes on in a new pool.
    """
    ctx = multiprocessing.get_context(start_method)
    warm = (tasks[0]["scenario"], tasks[0]["plant"]) if tasks else ()
    pending = deque(tasks)
    t0 = time.perf_counter()
    stalls = 0
    while pending:
        before = len(pending)
        pool = _start_pool(ctx, workers, warm)
        timing.setdefault("pool_start_s", time.perf_counter() - t0)
        try:
            lost = _drain(pool, pending, 2 * workers, on_result)
        except KeyboardInterrupt:  # SIGINT/SIGTERM: the runs in flight are dropped at once
            _kill_workers(pool)
            raise
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
        stalls = stalls + 1 if not lost and len(pending) == before else 0
        if stalls >= 2:
            raise AftcError("campaign worker processes keep dying before taking a run")
        for task in lost:
            single = _start_pool(ctx, 1, warm)
            try:
                if _drain(single, deque([task]), 1, on_result):
                    on_result(failed_result(task, "worker process died during this run"))
            except KeyboardInterrupt:
                _kill_workers(single)
                raise
            finally:
                single.shutdown(wait=True, cancel_futures=True)
    timing["execute_s"] = time.perf_counter() - t0


# ---------------------------------------------------------------------------------------------
# Dask
