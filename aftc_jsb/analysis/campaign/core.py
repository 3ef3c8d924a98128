"""Campaigns: many runs of one base scenario over a parameter grid and/or seeded random samples,
executed in parallel (a local process pool or a Dask cluster), collected into one table.

A campaign spec is a TOML file::

    name = "loss-severity"
    base = "fault-loss"          # shipped scenario name, or a path relative to this file
    plant = "both"               # 6dof | linear | both
    seed = 0                     # seeds the random samples (same seed, same samples)
    duration_s = 30.0            # optional: overrides the base scenario's duration

    [overrides]                  # optional: set before expanding (may create keys)
    "disturbances.wind.turbulence_severity" = 3

    [grid]                       # full factorial, last key varying fastest
    "faults[0].rho" = [0.25, 0.5, 0.75]
    "faults[0].onset_s" = [5.0, 15.0]

    [random]                     # n samples, each crossed with every grid point
    n = 8
    "initial.x0[1]" = { uniform = [-1.5, 1.5] }   # also normal = [mu, sigma],
    "disturbances.wind.seed" = { integers = [1, 1000] }   # integers = [lo, hi] (inclusive),
    "faults[0].kind" = { choice = ["loss", "outage"] }    # choice = [...]

    [plot]                       # optional: what campaign.png shows
    metric = "6dof.dh.rms_after_fault"
    x = "faults[0].rho"
    y = "faults[0].onset_s"

Key paths address the scenario's TOML: table keys joined by dots, list items by ``[i]``. Grid and
random paths must exist in the base scenario (after the overrides) and keep the kind of value
found there (number, string, boolean, list, table). A malformed spec stops at once with an
:class:`AftcError` naming the file and the key; a combination the scenario validation rejects
becomes a failed row whose error is that validation message.

Outputs in the campaign folder: ``summary.parquet`` and ``summary.csv`` (one row per run, sorted
by run id; only ``wall_s`` varies between identical campaigns), ``campaign.png``,
``campaign.json`` (spec, counts, back end, timing, versions) and, with ``save_logs``,
``runs/<run id>/`` (the runner's log, summary and figures, or ``error.txt``).
"""

from __future__ import annotations

import contextlib
import copy
import ctypes
import itertools
import json
import math
import multiprocessing
import os
import re
import signal
import sys
import threading
import time
import tomllib
import zlib
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import numpy as np
import pandas as pd

from aftc_jsb.atomic import write_atomic, write_json_atomic, write_text_atomic
from aftc_jsb.errors import AftcError
from aftc_jsb.plant.coords import STATE_NAMES

PLANT_CHOICES = ("6dof", "linear", "both")
SPEC_KEYS = (
    "name",
    "description",
    "base",
    "plant",
    "seed",
    "duration_s",
    "overrides",
    "grid",
    "random",
    "plot",
)
DISTRIBUTIONS = ("uniform", "normal", "integers", "choice")
STATE_METRICS = (
    "rms_before_fault",
    "max_before_fault",
    "rms_after_fault",
    "max_after_fault",
    "final",
    "settling_time_after_fault_s",
)
INPUT_METRICS = (
    "rms_command",
    "max_command",
    "effort_integral_u2",
    "saturated_fraction",
    "total_variation_per_s",
)
ESTIMATE_METRICS = ("min", "max", "final")
VOLATILE_COLUMNS = ("wall_s",)  # differ between otherwise identical campaigns
MAX_RUNS = 100_000
BLAS_ENV = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
_EXPRESSION_PATHS = {("law", "gamma")}  # a number or an expression string
_SEGMENT = re.compile(r"([A-Za-z_][A-Za-z0-9_\-]*)((?:\[\d+\])*)")

Steps = tuple[str | int, ...]


# ---------------------------------------------------------------------------------------------
# key paths


def parse_key_path(text: str) -> Steps:
    """``"faults[0].rho"`` -> ``("faults", 0, "rho")``; ValueError if malformed."""
    if not isinstance(text, str) or not text:
        raise ValueError("empty key path")
    steps: list[str | int] = []
    for segment in text.split("."):
        m = _SEGMENT.fullmatch(segment)
        if m is None:
            raise ValueError(f"malformed key path {text!r} (expected e.g. 'faults[0].rho')")
        steps.append(m.group(1))
        steps.extend(int(i) for i in re.findall(r"\[(\d+)\]", m.group(2)))
    return tuple(steps)


def format_key_path(steps: Sequence[str | int]) -> str:
    """The inverse of :func:`parse_key_path`."""
    out = ""
    for s in steps:
        out += f"[{s}]" if isinstance(s, int) else (f".{s}" if out else s)
    return out


def _lookup(raw: Any, steps: Steps) -> Any:
    """The value at ``steps``; KeyError with the reason if it is not there."""
    node = raw
    for i, step in enumerate(steps):
        here = format_key_path(steps[:i]) or "the scenario"
        if isinstance(step, int):
            if not isinstance(node, list):
                raise KeyError(f"{here} is not a list")
            if step >= len(node):
                raise KeyError(f"{here} has {len(node)} item(s), no [{step}]")
        elif not isinstance(node, dict):
            raise KeyError(f"{here} is not a table")
        elif step not in node:
            raise KeyError(f"{here} has no key '{step}'")
        node = node[step]
    return node


def _assign(raw: dict[str, Any], steps: Steps, value: Any, create: bool = False) -> None:
    """Set the value at ``steps``; it must exist unless ``create`` (missing tables and a
    missing last key are then created; list items never are)."""
    node: Any = raw
    for i, step in enumerate(steps[:-1]):
        if create and isinstance(node, dict) and isinstance(step, str) and step not in node:
            node[step] = {} if isinstance(steps[i + 1], str) else []
        node = _lookup(raw, steps[: i + 1])
    last = steps[-1]
    if isinstance(last, int) or not create:
        _lookup(raw, steps)
    elif not isinstance(node, dict):
        raise KeyError(f"{format_key_path(steps[:-1]) or 'the scenario'} is not a table")
    node[last] = value


def _kind(value: Any) -> str:
    if isinstance(value, bool):
        return "boolean"
    if isinstance(value, int | float):
        return "number"
    if isinstance(value, str):
        return "string"
    if isinstance(value, list):
        return "list"
    if isinstance(value, dict):
        return "table"
    return type(value).__name__


def _compatible(steps: Steps, old: Any, new: Any) -> bool:
    a, b = _kind(old), _kind(new)
    if a == b:
        return True
    return tuple(steps) in _EXPRESSION_PATHS and {a, b} <= {"number", "string"}


# ---------------------------------------------------------------------------------------------
# the spec


@dataclass(frozen=True)
class Distribution:
    """One random parameter: ``uniform``/``normal``/``integers`` (two numbers) or ``choice``."""

    kind: str
    args: tuple[Any, ...]

    def sample(self, rng: np.random.Generator, n: int) -> list[Any]:
        """``n`` plain-Python draws."""
        if self.kind == "uniform":
            return [float(v) for v in rng.uniform(self.args[0], self.args[1], n)]
        if self.kind == "normal":
            return [float(v) for v in rng.normal(self.args[0], self.args[1], n)]
        if self.kind == "integers":
            return [int(v) for v in rng.integers(self.args[0], self.args[1] + 1, n)]
        return [copy.deepcopy(self.args[i]) for i in rng.integers(0, len(self.args), n)]


@dataclass(frozen=True)
class PlotSettings:
    """What ``campaign.png`` shows (defaults chosen from the spec when None)."""

    metric: str | None = None
    x: str | None = None
    y: str | None = None


@dataclass(frozen=True)
class CampaignSpec:
    """A validated campaign spec."""

    name: str
    description: str
    source: str
    base: str
    base_raw: dict[str, Any]
    plant: str
    seed: int
    duration_s: float | None
    grid: dict[str, list[Any]]
    random: dict[str, Distribution]
    n_random: int
    plot: PlotSettings = field(default_factory=PlotSettings)
    steps: dict[str, Steps] = field(default_factory=dict)

    @property
    def plants(self) -> tuple[str, ...]:
        """The plants each run flies."""
        return ("6dof", "linear") if self.plant == "both" else (self.plant,)

    @property
    def parameters(self) -> list[str]:
        """Every varied key path: grid first, then random, in spec order."""
        return [*self.grid, *self.random]

    @property
    def size(self) -> int:
        """Number of runs."""
        n = math.prod(len(v) for v in self.grid.values()) if self.grid else 1
        return n * (self.n_random if self.random else 1)

    def input_names(self) -> tuple[str, ...]:
        """The base aircraft's inputs (for the metric column names)."""
        from aftc_jsb.plant.sim import load_profile

        ac = self.base_raw.get("aircraft", {})
        name = ac.get("name", "cvf") if isinstance(ac, dict) else "cvf"
        try:
            return tuple(load_profile(str(name)).input_names)
        except AftcError:
            return ()

    def to_dict(self) -> dict[str, Any]:
        """The spec as plain data (for campaign.json)."""
        return {
            "name": self.name,
            "description": self.description,
            "source": self.source,
            "base": self.base,
            "plant": self.plant,
            "seed": self.seed,
            "duration_s": self.duration_s,
            "grid": self.grid,
            "random": {k: {d.kind: list(d.args)} for k, d in self.random.items()},
            "n_random": self.n_random if self.random else 0,
            "plot": self.plot.__dict__,
            "runs": self.size,
        }


@dataclass(frozen=True)
class RunSpec:
    """One expanded run: its id, the values of the varied parameters, the raw scenario."""

    run_id: str
    parameters: dict[str, Any]
    scenario: dict[str, Any]


def load_spec(path: str | Path) -> CampaignSpec:
    """Read and validate a campaign spec file."""
    p = Path(path)
    if not p.is_file():
        raise AftcError(f"campaign spec {p} not found")
    try:
        raw = tomllib.loads(p.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise AftcError(f"{p}: not valid TOML: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise AftcError(f"{p}: cannot read: {exc}") from None
    return parse_spec(raw, source=p)


def parse_spec(raw: dict[str, Any], source: str | Path | None = None) -> CampaignSpec:
    """Validate a spec given as a dict; a relative ``base`` is taken from ``source``'s folder."""
    where = str(source) if source is not None else "campaign"

    def fail(key: str, msg: str) -> AftcError:
        return AftcError(f"{where}: {key}: {msg}")

    if not isinstance(raw, dict):
        raise AftcError(f"{where}: expected a table")
    unknown = sorted(set(raw) - set(SPEC_KEYS))
    if unknown:
        raise AftcError(
            f"{where}: unknown key(s) {', '.join(unknown)} (allowed: {', '.join(SPEC_KEYS)})"
        )
    default_name = Path(source).stem if source is not None else "campaign"
    name = raw.get("name", default_name)
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z0-9_.\-]+", name):
        raise fail("name", f"expected a name of letters, digits, '-', '_', '.', got {name!r}")
    description = raw.get("description", "")
    if not isinstance(description, str):
        raise fail("description", f"expected a string, got {description!r}")
    plant = raw.get("plant", "both")
    if plant not in PLANT_CHOICES:
        raise fail("plant", f"must be one of {', '.join(PLANT_CHOICES)}, got {plant!r}")
    seed = raw.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise fail("seed", f"expected an integer >= 0, got {seed!r}")
    duration = raw.get("duration_s")
    if duration is not None and (
        isinstance(duration, bool)
        or not isinstance(duration, int | float)
        or not (math.isfinite(duration) and duration > 0)
    ):
        raise fail("duration_s", f"expected a number > 0, got {duration!r}")
    if "base" not in raw:
        raise fail("base", "missing (a scenario name or a path to a scenario TOML)")
    base_path = _resolve_base(raw["base"], source, fail)
    base_raw = _read_base(base_path, fail)
    if duration is not None:
        base_raw["duration_s"] = float(duration)
    _apply_overrides(base_raw, _table(raw, "overrides", fail), fail)

    steps: dict[str, Steps] = {}
    grid = _parse_grid(_table(raw, "grid", fail), base_raw, steps, fail)
    random_raw = _table(raw, "random", fail)
    n_random, random = _parse_random(random_raw, base_raw, steps, fail) if random_raw else (0, {})
    if not grid and not random:
        raise AftcError(f"{where}: nothing to vary: give a [grid] and/or a [random] table")
    _check_overlaps(steps, fail)
    spec = CampaignSpec(
        name=name,
        description=description,
        source=str(source) if source is not None else "",
        base=str(base_path),
        base_raw=base_raw,
        plant=plant,
        seed=seed,
        duration_s=float(duration) if duration is not None else None,
        grid=grid,
        random=random,
        n_random=n_random,
        steps=steps,
    )
    if spec.size > MAX_RUNS:
        raise AftcError(f"{where}: {spec.size} runs is more than the limit of {MAX_RUNS}")
    plot = _parse_plot(_table(raw, "plot", fail), spec, fail)
    return CampaignSpec(**{**spec.__dict__, "plot": plot})


def _table(raw: dict[str, Any], key: str, fail: Callable[[str, str], AftcError]) -> dict:
    value = raw.get(key, {})
    if not isinstance(value, dict):
        raise fail(key, f"expected a table, got {type(value).__name__}")
    return value


def _resolve_base(
    base: Any, source: str | Path | None, fail: Callable[[str, str], AftcError]
) -> Path:
    from aftc_jsb.scenario.parse import resolve_path

    if not isinstance(base, str) or not base:
        raise fail("base", f"expected a scenario name or path, got {base!r}")
    here = Path(source).parent if source is not None else Path.cwd()
    p = Path(base)
    for candidate in (here / p, here / f"{base}.toml"):
        if candidate.is_file():
            return candidate
    if p.suffix == ".toml" or "/" in base or os.sep in base:
        target = p if p.is_absolute() else here / p
        raise fail("base", f"scenario file {target} not found")
    try:
        return resolve_path(base)
    except AftcError as exc:
        raise fail("base", str(exc)) from None


def _read_base(path: Path, fail: Callable[[str, str], AftcError]) -> dict[str, Any]:
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise fail("base", f"{path}: not valid TOML: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise fail("base", f"{path}: cannot read: {exc}") from None


def _apply_overrides(
    base: dict[str, Any], overrides: dict[str, Any], fail: Callable[[str, str], AftcError]
) -> None:
    for key, value in overrides.items():
        label = f'overrides."{key}"'
        try:
            steps = parse_key_path(key)
        except ValueError as exc:
            raise fail(label, str(exc)) from None
        try:
            old = _lookup(base, steps)
        except KeyError:
            old = None
        try:
            if isinstance(old, dict) and isinstance(value, dict):
                _merge(old, value, steps, label, fail)
            else:
                if old is not None and not _compatible(steps, old, value):
                    raise fail(label, f"expected a {_kind(old)} like the base, got {value!r}")
                _assign(base, steps, copy.deepcopy(value), create=True)
        except KeyError as exc:
            raise fail(label, f"not in the base scenario: {exc.args[0]}") from None


def _merge(
    old: dict[str, Any],
    new: dict[str, Any],
    steps: Steps,
    label: str,
    fail: Callable[[str, str], AftcError],
) -> None:
    """Deep-merge table ``new`` into ``old`` (kinds of existing keys kept)."""
    for k, v in new.items():
        here = (*steps, k)
        if isinstance(old.get(k), dict) and isinstance(v, dict):
            _merge(old[k], v, here, label, fail)
            continue
        if k in old and not _compatible(here, old[k], v):
            path = format_key_path(here)
            raise fail(label, f"{path}: expected a {_kind(old[k])} like the base, got {v!r}")
        old[k] = copy.deepcopy(v)


def _parameter_steps(
    key: str,
    label: str,
    base: dict[str, Any],
    fail: Callable[[str, str], AftcError],
) -> tuple[Steps, Any]:
    try:
        steps = parse_key_path(key)
    except ValueError as exc:
        raise fail(label, str(exc)) from None
    try:
        return steps, _lookup(base, steps)
    except KeyError as exc:
        raise fail(label, f"not in the base scenario: {exc.args[0]}") from None


def _parse_grid(
    grid: dict[str, Any],
    base: dict[str, Any],
    steps: dict[str, Steps],
    fail: Callable[[str, str], AftcError],
) -> dict[str, list[Any]]:
    out: dict[str, list[Any]] = {}
    for key, values in grid.items():
        label = f'grid."{key}"'
        if isinstance(values, dict):
            raise fail(
                label,
                "expected a list of values, got a table (quote key paths with dots: "
                '"faults[0].rho" = [...])',
            )
        if not isinstance(values, list) or not values:
            raise fail(label, f"expected a non-empty list of values, got {values!r}")
        path, old = _parameter_steps(key, label, base, fail)
        for v in values:
            if not _compatible(path, old, v):
                raise fail(label, f"expected {_kind(old)} values like the base, got {v!r}")
        steps[key] = path
        out[key] = copy.deepcopy(values)
    return out


def _parse_random(
    table: dict[str, Any],
    base: dict[str, Any],
    steps: dict[str, Steps],
    fail: Callable[[str, str], AftcError],
) -> tuple[int, dict[str, Distribution]]:
    n = table.get("n")
    if n is None:
        raise fail("random.n", "missing (the number of samples)")
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise fail("random.n", f"expected an integer >= 1, got {n!r}")
    out: dict[str, Distribution] = {}
    for key, value in table.items():
        if key == "n":
            continue
        label = f'random."{key}"'
        if key in steps:
            raise fail(label, f'overlaps parameter "{key}" of [grid] (set the same value twice)')
        dist = _distribution(value, label, fail)
        path, old = _parameter_steps(key, label, base, fail)
        probes = list(dist.args) if dist.kind == "choice" else [0.0]
        for v in probes:
            if not _compatible(path, old, v):
                raise fail(label, f"draws {_kind(v)} values, the base has a {_kind(old)}")
        steps[key] = path
        out[key] = dist
    if not out:
        raise fail(
            "random", 'no parameters to sample (add e.g. "faults[0].rho" = {uniform=[0.2, 0.8]})'
        )
    return n, out


def _distribution(value: Any, label: str, fail: Callable[[str, str], AftcError]) -> Distribution:
    if not isinstance(value, dict) or len(value) != 1 or next(iter(value)) not in DISTRIBUTIONS:
        hint = ", ".join(f"{{{d} = [...]}}" for d in DISTRIBUTIONS)
        raise fail(label, f"expected one of {hint}, got {value!r}")
    kind, args = next(iter(value.items()))
    if not isinstance(args, list):
        raise fail(f"{label}.{kind}", f"expected a list, got {args!r}")
    if kind == "choice":
        if not args:
            raise fail(f"{label}.choice", "expected a non-empty list of values")
        kinds = {_kind(a) for a in args}
        if len(kinds) > 1:
            raise fail(f"{label}.choice", f"values of one kind expected, got {sorted(kinds)}")
        return Distribution("choice", tuple(copy.deepcopy(args)))
    numbers = all(isinstance(a, int | float) and not isinstance(a, bool) for a in args)
    if len(args) != 2 or not numbers or not all(math.isfinite(a) for a in args):
        raise fail(f"{label}.{kind}", f"expected two finite numbers, got {args!r}")
    lo, hi = args
    if kind == "integers" and not all(isinstance(a, int) for a in args):
        raise fail(f"{label}.integers", f"expected two integers [lo, hi], got {args!r}")
    if kind in ("uniform", "integers") and lo > hi:
        raise fail(f"{label}.{kind}", f"expected lo <= hi, got {args!r}")
    if kind == "normal" and hi < 0:
        raise fail(f"{label}.normal", f"sigma must be >= 0, got {hi!r}")
    return Distribution(kind, (lo, hi))


def _check_overlaps(steps: dict[str, Steps], fail: Callable[[str, str], AftcError]) -> None:
    items = list(steps.items())
    for i, (ka, a) in enumerate(items):
        for kb, b in items[i + 1 :]:
            short, long_ = (a, b) if len(a) <= len(b) else (b, a)
            if long_[: len(short)] == short:
                raise fail(f'"{kb}"', f'overlaps parameter "{ka}" (set the same value twice)')


def _parse_plot(
    table: dict[str, Any], spec: CampaignSpec, fail: Callable[[str, str], AftcError]
) -> PlotSettings:
    unknown = sorted(set(table) - {"metric", "x", "y"})
    if unknown:
        raise fail("plot", f"unknown key(s) {', '.join(unknown)} (allowed: metric, x, y)")
    for key in ("metric", "x", "y"):
        if key in table and not isinstance(table[key], str):
            raise fail(f"plot.{key}", f"expected a string, got {table[key]!r}")
    for key in ("x", "y"):
        if key in table and table[key] not in spec.parameters:
            raise fail(
                f"plot.{key}",
                f"{table[key]!r} is not a varied parameter ({', '.join(spec.parameters)})",
            )
    metric = table.get("metric")
    if metric is not None:
        allowed = set(metric_columns(spec.plants, spec.input_names())) - {
            f"{p}.termination" for p in spec.plants
        }
        if metric not in allowed:
            example = f"{spec.plants[0]}.final_norm, {spec.plants[0]}.dh.rms_after_fault"
            raise fail("plot.metric", f"unknown metric {metric!r} (e.g. {example})")
    return PlotSettings(metric=metric, x=table.get("x"), y=table.get("y"))


# ---------------------------------------------------------------------------------------------
# expansion


def sample_random(spec: CampaignSpec) -> list[dict[str, Any]]:
    """The ``n`` random samples; each parameter has its own stream seeded by (seed, key path)."""
    if not spec.random:
        return [{}]
    columns = {}
    for key, dist in spec.random.items():
        rng = np.random.default_rng([spec.seed, zlib.crc32(key.encode("utf-8"))])
        columns[key] = dist.sample(rng, spec.n_random)
    return [{k: v[i] for k, v in columns.items()} for i in range(spec.n_random)]


def expand(spec: CampaignSpec) -> list[RunSpec]:
    """Every run of the campaign, in a deterministic order (grid product x random samples)."""
    points = list(itertools.product(*spec.grid.values())) if spec.grid else [()]
    samples = sample_random(spec)
    total = len(points) * len(samples)
    width = max(4, len(str(total - 1)))
    runs = []
    for point, sample in itertools.product(points, samples):
        run_id = f"r{len(runs):0{width}d}"
        params = {**dict(zip(spec.grid, point, strict=True)), **sample}
        raw = copy.deepcopy(spec.base_raw)
        for key, value in params.items():
            _assign(raw, spec.steps[key], copy.deepcopy(value))
        raw["name"] = f"{spec.name}.{run_id}"
        runs.append(RunSpec(run_id, params, raw))
    return runs


# ---------------------------------------------------------------------------------------------
# one run (executes in a worker process)

_BUNDLES: dict[str, Any] = {}


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return text or type(exc).__name__


def _bundle(directory: Path) -> Any:
    """The model bundle, opened once per worker process."""
    from aftc_jsb.learning.bundle import ModelBundle

    key = str(directory.resolve())
    if key not in _BUNDLES:
        _BUNDLES[key] = ModelBundle.open(directory)
    return _BUNDLES[key]


def execute_run(task: dict[str, Any]) -> dict[str, Any]:
    """Validate and fly one run; never raises: failures come back as ``status = "failed"``.

    ``task`` holds plain data only (JSBSim objects are not picklable): ``run_id``, ``scenario``
    (the raw dict), ``plant``, ``source`` and ``log_dir`` (None or a folder to save the run in).
    """
    from aftc_jsb.analysis.metrics import run_summary
    from aftc_jsb.loop.runner import fault_onset, run, save_run
    from aftc_jsb.scenario.parse import parse_scenario

    t0 = time.perf_counter()
    out: dict[str, Any] = {"run_id": task["run_id"], "status": "failed", "error": None}
    out["summary"] = None
    log_dir = Path(task["log_dir"]) if task.get("log_dir") else None
    try:
        scenario = parse_scenario(
            task["scenario"], source=task.get("source", ""), default_name=task["run_id"]
        )
        result = run(scenario, plant=task["plant"], bundle=_bundle(scenario.models_dir()))
        out["summary"] = run_summary(
            result.log,
            result.plants,
            scenario.input_names,
            fault_onset(scenario),
            result.terminations,
            float(result.info["dt"]),
        )
        out["status"] = "ok"
        if log_dir is not None:
            try:
                save_run(result, log_dir)
            except Exception as exc:  # the run itself is fine
                out["error"] = f"log not saved: {type(exc).__name__}: {_one_line(exc)}"
    except AftcError as exc:
        out["error"] = _one_line(exc)
    except Exception as exc:
        out["error"] = f"{type(exc).__name__}: {_one_line(exc)}"
    if log_dir is not None and out["status"] == "failed":
        with contextlib.suppress(OSError):
            write_text_atomic(log_dir / "error.txt", out["error"] + "\n")
    out["wall_s"] = time.perf_counter() - t0
    return out


_BLAS_SETTERS = (
    "openblas_set_num_threads",
    "openblas_set_num_threads64_",
    "scipy_openblas_set_num_threads",
    "scipy_openblas_set_num_threads64_",
)


def limit_blas_threads(n: int = 1) -> list[str]:
    """Set the thread count of every OpenBLAS loaded in this process (numpy's and scipy's own
    copies); returns the libraries changed. Uses threadpoolctl when installed.

    Needed in forked workers: the environment variables are read when OpenBLAS loads, which
    happened in the parent. An idle OpenBLAS thread spins after each call, so with the default
    (one thread per core) every run keeps a second core busy and workers only compete."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        pass
    else:
        threadpool_limits(n, user_api="blas")
        return ["threadpoolctl"]
    try:
        maps = Path("/proc/self/maps").read_text()
    except OSError:
        return []
    libs = sorted({ln.split()[-1] for ln in maps.splitlines() if ".so" in ln and "openblas" in ln})
    changed = []
    for lib in libs:
        try:
            handle = ctypes.CDLL(lib)
        except OSError:
            continue
        for symbol in _BLAS_SETTERS:
            setter = getattr(handle, symbol, None)
            if setter is not None:
                setter(ctypes.c_int(n))
                changed.append(f"{Path(lib).name}:{symbol}")
                break
    return changed


def _warm_worker(*warm: Any) -> int:
    """Pool-worker warm-up: the imports, one BLAS thread in every library now loaded, a short
    run (:func:`warm_up`)."""
    import aftc_jsb.loop.runner  # noqa: F401  (loads scipy's OpenBLAS too)

    with contextlib.suppress(Exception):
        limit_blas_threads(1)
    return warm_up(*warm)


def _init_worker() -> None:
    """Worker start-up: leave Ctrl-C to the parent, one BLAS thread per process."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    for name in BLAS_ENV:
        os.environ.setdefault(name, "1")
    with contextlib.suppress(Exception):
        limit_blas_threads(1)


def warm_up(scenario: dict[str, Any] | None = None, plant: str = "both") -> int:
    """Pay a worker's one-time costs (imports, compiled-kernel loading, first JSBSim load) with a
    0.1 s fault-free run of ``scenario``, so that they do not land on the first real run.
    Errors are ignored: the real runs report them."""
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


# ---------------------------------------------------------------------------------------------
# the table


def metric_columns(plants: Sequence[str], input_names: Sequence[str]) -> list[str]:
    """The flattened per-plant metric columns, in table order."""
    cols = []
    for p in plants:
        cols += [f"{p}.termination", f"{p}.t_end_s", f"{p}.converged", f"{p}.final_norm"]
        cols += [f"{p}.{s}.{k}" for s in STATE_NAMES for k in STATE_METRICS]
        cols += [f"{p}.{u}.{k}" for u in input_names for k in INPUT_METRICS]
        cols += [f"{p}.{e}.{k}" for e in ("k4_hat", "k5_hat") for k in ESTIMATE_METRICS]
    return cols


def flatten_summary(summary: dict[str, Any]) -> dict[str, Any]:
    """``metrics.run_summary`` output -> one flat dict of ``<plant>.<...>`` columns."""
    row: dict[str, Any] = {}
    for p, s in summary.items():
        row[f"{p}.termination"] = s["termination"]
        row[f"{p}.t_end_s"] = s["t_end_s"]
        row[f"{p}.converged"] = bool(s["converged"])
        finals = [s["states"][n]["final"] for n in STATE_NAMES]
        ok = all(v is not None for v in finals)
        row[f"{p}.final_norm"] = float(np.linalg.norm(finals)) if ok else None
        for name in STATE_NAMES:
            for k in STATE_METRICS:
                row[f"{p}.{name}.{k}"] = s["states"][name][k]
        for name, d in s["inputs"].items():
            for k in INPUT_METRICS:
                row[f"{p}.{name}.{k}"] = d[k]
        for e in ("k4_hat", "k5_hat"):
            for k in ESTIMATE_METRICS:
                row[f"{p}.{e}.{k}"] = s[e][k]
    return row


def build_table(
    spec: CampaignSpec, runs: Sequence[RunSpec], results: dict[str, dict[str, Any]]
) -> pd.DataFrame:
    """One row per run (sorted by run id): id, status, error, parameters, metrics, wall_s."""
    metrics = metric_columns(spec.plants, spec.input_names())
    rows = []
    for r in runs:
        res = results.get(r.run_id) or {"status": "cancelled", "error": "campaign interrupted"}
        row: dict[str, Any] = {"run_id": r.run_id, "status": res["status"], "error": res["error"]}
        row.update(r.parameters)
        if res.get("summary"):
            flat = flatten_summary(res["summary"])
            metrics += [c for c in flat if c not in metrics]
            row.update(flat)
        row["wall_s"] = res.get("wall_s")
        rows.append(row)
    columns = ["run_id", "status", "error", *spec.parameters, *metrics, "wall_s"]
    df = pd.DataFrame.from_records(rows, columns=columns)
    for col in metrics:  # fixed dtypes: the same table whichever runs failed (and on re-read)
        if col.endswith(".termination"):
            df[col] = df[col].astype("str")
        elif col.endswith(".converged"):
            df[col] = df[col].astype("boolean")
        else:
            df[col] = pd.to_numeric(df[col], errors="coerce").astype("float64")
    df["wall_s"] = pd.to_numeric(df["wall_s"], errors="coerce").astype("float64")
    for col in ("run_id", "status", "error"):
        df[col] = df[col].astype("str")
    return df.sort_values("run_id", kind="stable").reset_index(drop=True)


def comparable(df: pd.DataFrame) -> pd.DataFrame:
    """The table without the columns that vary between identical campaigns (wall time)."""
    return df.drop(columns=[c for c in VOLATILE_COLUMNS if c in df.columns])


# ---------------------------------------------------------------------------------------------
# progress


class Progress:
    """done/total, failures and ETA on stderr; rewrites one line on a terminal."""

    def __init__(
        self, total: int, label: str, enabled: bool = True, stream: IO[str] | None = None
    ) -> None:
        self.total, self.label, self.enabled = total, label, enabled
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.done = self.failed = 0
        self.t0 = time.monotonic()
        self._last = -math.inf
        self._last_done = 0

    def line(self) -> str:
        """The current status line."""
        elapsed = time.monotonic() - self.t0
        eta = ""
        if 0 < self.done < self.total:
            eta = f", ETA {_duration(elapsed / self.done * (self.total - self.done))}"
        return (
            f"campaign {self.label}: {self.done}/{self.total} done, {self.failed} failed, "
            f"{_duration(elapsed)} elapsed{eta}"
        )

    def update(self, failed: bool) -> None:
        """One more run finished."""
        self.done += 1
        self.failed += int(failed)
        if not self.enabled:
            return
        now = time.monotonic()
        if self.tty:
            if now - self._last >= 0.2 or self.done == self.total:
                self.stream.write("\r" + self.line().ljust(79))
                self.stream.flush()
                self._last = now
            return
        step = max(1, self.total // 10)
        if self.done - self._last_done >= step or now - self._last >= 10.0:
            self.stream.write(self.line() + "\n")
            self.stream.flush()
            self._last, self._last_done = now, self.done

    def close(self) -> None:
        """The final line."""
        if not self.enabled:
            return
        if self.tty:
            self.stream.write("\r" + self.line().ljust(79) + "\n")
        elif self._last_done != self.done:
            self.stream.write(self.line() + "\n")
        self.stream.flush()


def _duration(s: float) -> str:
    if s < 60:
        return f"{s:.1f} s"
    if s < 3600:
        return f"{int(s // 60)} min {int(s % 60):02d} s"
    return f"{int(s // 3600)} h {int(s % 3600 // 60):02d} min"


# ---------------------------------------------------------------------------------------------
# back ends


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


def _failed(task: dict[str, Any], error: str) -> dict[str, Any]:
    return {"run_id": task["run_id"], "status": "failed", "error": error, "summary": None}


def _start_pool(ctx: Any, n: int, warm: tuple[Any, ...]) -> ProcessPoolExecutor:
    """A pool of ``n`` started, warmed-up workers (BLAS single-threaded, Ctrl-C left to the
    parent)."""
    if ctx.get_start_method() == "fork":  # children inherit the imports
        import aftc_jsb.analysis.metrics  # noqa: F401
        import aftc_jsb.loop.runner  # noqa: F401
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
                f"{_one_line(exc)}{hint}"
            ) from None
    return pool


def _drain(
    pool: ProcessPoolExecutor,
    pending: deque[dict[str, Any]],
    limit: int,
    on_result: Callable[[dict[str, Any]], None],
) -> list[dict[str, Any]]:
    """Feed ``pending`` to ``pool`` (at most ``limit`` in flight) until done or the pool breaks;
    returns the runs that were in flight when it broke (empty if it did not)."""
    inflight: dict[Future, dict[str, Any]] = {}
    while pending or inflight:
        while pending and len(inflight) < limit:
            task = pending.popleft()
            try:
                inflight[pool.submit(execute_run, task)] = task
            except BrokenProcessPool:
                pending.appendleft(task)
                return list(inflight.values())
        done, _ = wait(inflight, return_when=FIRST_COMPLETED)
        lost = []
        for fut in done:
            task = inflight.pop(fut)
            try:
                res = fut.result()
            except BrokenProcessPool:
                lost.append(task)
                continue
            except Exception as exc:  # e.g. a result that does not unpickle
                res = _failed(task, f"{type(exc).__name__}: {_one_line(exc)}")
            on_result(res)
        if lost:
            return lost + list(inflight.values())
    return []


def _run_pool(
    tasks: list[dict[str, Any]],
    workers: int,
    start_method: str,
    on_result: Callable[[dict[str, Any]], None],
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
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
        stalls = stalls + 1 if not lost and len(pending) == before else 0
        if stalls >= 2:
            raise AftcError("campaign worker processes keep dying before taking a run")
        for task in lost:
            single = _start_pool(ctx, 1, warm)
            try:
                if _drain(single, deque([task]), 1, on_result):
                    on_result(_failed(task, "worker process died during this run"))
            finally:
                single.shutdown(wait=True, cancel_futures=True)
    timing["execute_s"] = time.perf_counter() - t0


def _run_dask(
    tasks: list[dict[str, Any]],
    scheduler: Any,
    on_result: Callable[[dict[str, Any]], None],
    timing: dict[str, float],
) -> str:
    """Run on a Dask cluster: an address, a ``distributed.Client`` or a cluster object."""
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise AftcError(
            "a Dask scheduler needs dask.distributed: pip install 'aftc-jsb[cluster]'"
        ) from None
    t0 = time.perf_counter()
    own = not isinstance(scheduler, Client)
    if isinstance(scheduler, str):
        try:
            client = Client(scheduler, timeout="20s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise AftcError(
                f"cannot connect to the Dask scheduler {scheduler}: {_one_line(exc)}"
            ) from None
    elif isinstance(scheduler, Client):
        client = scheduler
    elif hasattr(scheduler, "scheduler_address"):
        client = Client(scheduler)
    else:
        raise AftcError(
            f"scheduler must be an address, a distributed.Client or a cluster, "
            f"not {type(scheduler).__name__}"
        )
    label = f"dask {client.scheduler.address}"
    if tasks:
        with contextlib.suppress(Exception):
            client.run(_warm_worker, tasks[0]["scenario"], tasks[0]["plant"])
    timing["pool_start_s"] = time.perf_counter() - t0
    futures = {}
    try:
        futures = {client.submit(execute_run, t, pure=False): t for t in tasks}
        for fut in as_completed(list(futures)):
            task = futures[fut]
            try:
                on_result(fut.result())
            except Exception as exc:  # KilledWorker, lost connection, ...
                on_result(_failed(task, f"dask: {type(exc).__name__}: {_one_line(exc)}"))
    finally:
        if futures:
            client.cancel(list(futures))
        if own:
            client.close()
    timing["execute_s"] = time.perf_counter() - t0
    return label


# ---------------------------------------------------------------------------------------------
# the campaign


def run_campaign(
    spec: str | Path | CampaignSpec,
    out_dir: str | Path,
    workers: int | None = None,
    scheduler: Any = None,
    progress: bool = True,
    save_logs: bool = False,
    plot: bool = True,
    start_method: str | None = None,
) -> pd.DataFrame:
    """Run every combination of the campaign; write the table, the figure and campaign.json.

    ``workers`` sizes the local process pool (default: the CPU count). ``scheduler`` sends the
    runs to a Dask cluster instead (an address such as ``tcp://host:8786``, a
    ``distributed.Client`` or a ``LocalCluster``); run its workers with one thread each. Runs
    that fail become ``status = "failed"`` rows; Ctrl-C writes the rows done so far (the rest
    marked ``cancelled``) and re-raises.
    """
    spec = spec if isinstance(spec, CampaignSpec) else load_spec(spec)
    if workers is not None and scheduler is not None:
        raise AftcError("workers sizes the local process pool; with a Dask scheduler leave it out")
    if workers is not None and (isinstance(workers, bool) or workers < 1):
        raise AftcError(f"workers must be >= 1, got {workers}")
    out = Path(out_dir)
    runs = expand(spec)
    tasks = [
        {
            "run_id": r.run_id,
            "scenario": r.scenario,
            "plant": spec.plant,
            "source": f"{spec.source or spec.name}#{r.run_id}",
            "log_dir": str((out / "runs" / r.run_id).resolve()) if save_logs else None,
        }
        for r in runs
    ]
    results: dict[str, dict[str, Any]] = {}
    bar = Progress(len(tasks), spec.name, enabled=progress)

    def on_result(res: dict[str, Any]) -> None:
        results[res["run_id"]] = res
        bar.update(res["status"] != "ok")

    timing: dict[str, float] = {}
    t0 = time.perf_counter()
    n = min(workers or os.cpu_count() or 1, len(tasks))
    method = start_method or default_start_method()
    backend = f"process pool ({n} worker{'s' if n > 1 else ''}, {method})"
    try:
        if scheduler is None:
            _run_pool(tasks, n, method, on_result, timing)
        else:
            backend = _run_dask(tasks, scheduler, on_result, timing)
    except KeyboardInterrupt:  # keep what was done
        bar.close()
        df = build_table(spec, runs, results)
        _write_outputs(spec, df, out, backend + " (interrupted)", timing, t0, plot=False)
        raise
    bar.close()
    df = build_table(spec, runs, results)
    _write_outputs(spec, df, out, backend, timing, t0, plot)
    return df


def _write_outputs(
    spec: CampaignSpec,
    df: pd.DataFrame,
    out: Path,
    backend: str,
    timing: dict[str, float],
    t0: float,
    plot: bool,
) -> None:
    from aftc_jsb.sysid.streams import package_versions

    t1 = time.perf_counter()
    try:
        write_atomic(out / "summary.parquet", lambda tmp: df.to_parquet(tmp, index=False))
        write_atomic(out / "summary.csv", lambda tmp: df.to_csv(tmp, index=False))
        timing["write_s"] = time.perf_counter() - t1
        if plot:
            t2 = time.perf_counter()
            plot_campaign(df, spec, out / "campaign.png")
            timing["plot_s"] = time.perf_counter() - t2
    except OSError as exc:
        raise AftcError(f"cannot write the campaign outputs in {out}: {_one_line(exc)}") from None
    timing["total_s"] = time.perf_counter() - t0
    status = df["status"].value_counts().to_dict()
    info = {
        "spec": spec.to_dict(),
        "base_scenario": spec.base_raw,
        "counts": {str(k): int(v) for k, v in status.items()},
        "backend": backend,
        "timing_s": timing,
        "runs_per_s": len(df) / timing["execute_s"] if timing.get("execute_s") else None,
        "versions": package_versions(),
    }
    try:
        write_json_atomic(out / "campaign.json", json.loads(json.dumps(info, default=str)))
    except OSError as exc:
        raise AftcError(f"cannot write {out / 'campaign.json'}: {_one_line(exc)}") from None


# ---------------------------------------------------------------------------------------------
# the figure


def default_metric(spec: CampaignSpec) -> str:
    """``6dof.final_norm`` (or ``linear.final_norm`` on a linear-only campaign)."""
    return f"{spec.plants[0]}.final_norm"


def plot_campaign(df: pd.DataFrame, spec: CampaignSpec, path: str | Path) -> Path:
    """A key metric over the campaign: heatmap (2-D grid), line (1-D grid), scatter (random).

    Failed runs are marked with a red x, runs whose plant stopped early (ground, envelope,
    divergence) with open markers, or with a triangle if the metric has no value."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    metric = spec.plot.metric or default_metric(spec)
    x = spec.plot.x or (spec.parameters[0] if spec.parameters else None)
    y = spec.plot.y
    if y is None and spec.plot.x is None and len(spec.grid) >= 2:
        y = list(spec.grid)[1]
    v = (
        pd.to_numeric(df[metric], errors="coerce").astype("float64").to_numpy()
        if metric in df.columns
        else np.full(len(df), np.nan)
    )
    ok = (df["status"] == "ok").to_numpy()
    term = df.get(f"{metric.split('.')[0]}.termination")
    stopped = ok & (term != "completed").to_numpy() if term is not None else np.zeros_like(ok)
    fig, ax = plt.subplots(figsize=(7.5, 5.0))
    if x is not None and y is not None and x in spec.grid and y in spec.grid:
        _heatmap(ax, fig, df, spec, v, ok, stopped, x, y, metric)
    elif x is not None:
        colour = y if y is not None and x not in spec.grid else None
        _points(ax, fig, df, spec, v, ok, stopped, x, colour, metric)
    ax.set_title(
        f"campaign {spec.name}: {metric}\n{len(df)} runs: {int((~ok).sum())} failed, "
        f"{int(stopped.sum())} stopped early (base {Path(spec.base).stem})"
    )
    fig.tight_layout()
    target = Path(path)
    write_atomic(target, lambda tmp: fig.savefig(tmp, format="png", dpi=110))
    plt.close(fig)
    return target


def _numeric(values: Sequence[Any]) -> bool:
    return all(isinstance(v, int | float) and not isinstance(v, bool) for v in values)


def _axis(column: pd.Series, levels: list[Any] | None) -> tuple[np.ndarray, list[str] | None]:
    """Positions of a parameter's values; tick labels when they are not numbers."""
    values = list(column)
    if _numeric(values):
        return np.array(values, dtype=float), None
    keys = [json.dumps(v) for v in (levels if levels is not None else values)]
    order = list(dict.fromkeys(keys if levels is not None else sorted(keys)))
    labels = [json.loads(k) if isinstance(json.loads(k), str) else k for k in order]
    return np.array([order.index(json.dumps(v)) for v in values], dtype=float), labels


def _heatmap(ax, fig, df, spec, v, ok, stopped, x, y, metric) -> None:  # noqa: ANN001
    """Mean of the metric per grid cell, with counts of failed and stopped runs."""
    xs, ys = spec.grid[x], spec.grid[y]
    ix = np.array([[json.dumps(a) for a in xs].index(json.dumps(b)) for b in df[x]])
    iy = np.array([[json.dumps(a) for a in ys].index(json.dumps(b)) for b in df[y]])
    cells = np.full((len(ys), len(xs)), np.nan)
    notes = [["" for _ in xs] for _ in ys]
    for j in range(len(ys)):
        for i in range(len(xs)):
            cell = (ix == i) & (iy == j)
            good = cell & ok & np.isfinite(v)
            if good.any():
                cells[j, i] = float(v[good].mean())
            extra = []
            if (cell & ~ok).any():
                extra.append(f"{int((cell & ~ok).sum())} failed")
            if (cell & stopped).any():
                extra.append(f"{int((cell & stopped).sum())} stopped")
            value = f"{cells[j, i]:.3g}" if np.isfinite(cells[j, i]) else ""
            notes[j][i] = "\n".join([value, *extra]).strip()
    image = ax.imshow(cells, origin="lower", aspect="auto", cmap="viridis")
    fig.colorbar(image, ax=ax, label=metric + (" (mean)" if spec.random else ""))
    finite = cells[np.isfinite(cells)]
    mid = (finite.min() + finite.max()) / 2 if finite.size else 0.0
    for j in range(len(ys)):
        for i in range(len(xs)):
            dark = not np.isfinite(cells[j, i]) or cells[j, i] < mid
            colour = "w" if dark and np.isfinite(cells[j, i]) else "k"
            ax.text(i, j, notes[j][i], ha="center", va="center", fontsize=8, color=colour)
    ax.set_xticks(range(len(xs)), [str(a) for a in xs])
    ax.set_yticks(range(len(ys)), [str(a) for a in ys])
    ax.set_xlabel(x)
    ax.set_ylabel(y)


def _points(ax, fig, df, spec, v, ok, stopped, x, colour, metric) -> None:  # noqa: ANN001
    """Metric against one parameter: every run, the per-level mean for a grid parameter."""
    from matplotlib.ticker import MaxNLocator

    pos, labels = _axis(df[x], spec.grid.get(x))
    finite = np.isfinite(v)
    done, late = ok & ~stopped & finite, stopped & finite
    kw: dict[str, Any] = {"s": 24}
    if colour is not None and _numeric(list(df[colour])):
        c = df[colour].to_numpy(dtype=float)
        kw.update(vmin=np.nanmin(c), vmax=np.nanmax(c), cmap="viridis")
        sc = ax.scatter(pos[done], v[done], c=c[done], label="completed", **kw)
        if late.any():
            ax.scatter(pos[late], v[late], c=c[late], marker="D", label="stopped early", **kw)
        fig.colorbar(sc, ax=ax, label=colour)
        kw = {"s": 24}
    else:
        ax.scatter(pos[done], v[done], color="C0", label="completed", **kw)
        if late.any():
            ax.scatter(
                pos[late], v[late], facecolors="none", edgecolors="C1", label="stopped early", **kw
            )
    if x in spec.grid and (spec.random or len(spec.grid) > 1):
        levels = np.unique(pos)
        means = [
            float(v[done & (pos == p)].mean()) if (done & (pos == p)).any() else np.nan
            for p in levels
        ]
        ax.plot(levels, means, "-", color="0.3", lw=1.2, label="mean of completed runs")
    elif x in spec.grid:
        order = np.argsort(pos[done])
        ax.plot(pos[done][order], v[done][order], "-", color="C0", lw=1.2)
    bottom = float(np.nanmin(v[finite])) if finite.any() else 0.0
    no_value = ok & ~finite
    if no_value.any():
        ax.scatter(
            pos[no_value],
            np.full(no_value.sum(), bottom),
            marker="v",
            color="C1",
            label="stopped, no value",
            **kw,
        )
    if (~ok).any():
        ax.scatter(
            pos[~ok], np.full((~ok).sum(), bottom), marker="x", color="C3", label="failed", **kw
        )
    if labels is not None:
        ax.set_xticks(range(len(labels)), labels)
    elif all(float(p).is_integer() for p in pos):
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel(x)
    ax.set_ylabel(metric)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
