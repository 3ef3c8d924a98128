"""Your own law (``run --law FILE.py:FACTORY``, ``run(law=factory)``): loading the factory,
checking what it makes before any flight, and the words for a law that fails mid-run.

A factory is called ``factory(scenario, gains, m)`` once per plant and must return an
:class:`aftc_jsb.law.ControlLaw`. Everything that can go wrong before the first frame (the
file does not compile, raises or calls ``sys.exit`` at import; the factory is missing, takes
other arguments, raises, returns None or no law) is one :class:`AftcError` naming the file,
the factory and the cause. Mid-run, a law that raises or returns a wrong or non-finite u stops
its plant with a termination made here (:func:`law_raised`, :func:`output_failure`).
"""

from __future__ import annotations

import importlib
import importlib.util
import inspect
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any

import numpy as np

from aftc_jsb.errors import AftcError
from aftc_jsb.loop.wall_clock import WALL_CLOCK_WORDS

if TYPE_CHECKING:  # imported where a law is checked: loading a file needs no compiler
    from aftc_jsb.loop.law import ControlLaw

LAW_FAILURE_WORDS = ("law raised ", "law returned ")  # how a law failure's termination starts
MESSAGE_MAX = 300  # characters of an exception's message kept in a termination


@dataclass(frozen=True)
class NamedFactory:
    """A law factory with the name it was given by (``mylaw.py:half_gain``).

    Parameters
    ----------
    factory : callable
        ``(scenario, gains, m) -> ControlLaw``.
    label : str
        How error messages name it.
    """

    factory: Callable[..., Any]
    label: str

    def __call__(self, scenario: Any, gains: Any, m: int) -> Any:
        return self.factory(scenario, gains, m)


def one_line(exc: BaseException) -> str:
    """An exception's message on one line, at most MESSAGE_MAX characters ('' if none)."""
    try:
        text = " ".join(str(exc).split())
    except Exception:  # a message that cannot be made
        text = ""
    return text if len(text) <= MESSAGE_MAX else text[: MESSAGE_MAX - 3] + "..."


def _caught(exc: BaseException) -> str:
    """``TypeName: message`` (or the type name alone)."""
    msg = one_line(exc)
    return f"{type(exc).__name__}: {msg}" if msg else type(exc).__name__


def load_law_factory(spec: str) -> NamedFactory:
    """``FILE.py:FACTORY`` or ``MODULE:FACTORY`` -> the factory, named by ``spec``.

    Parameters
    ----------
    spec : str
        A Python file (or an importable module) and the factory's name, joined by ``:``.

    Returns
    -------
    NamedFactory
        The callable found.

    Raises
    ------
    AftcError
        The file is missing, does not compile, raises or exits at import, or has no
        callable of that name.
    """
    source, _, attr = spec.partition(":")
    if not source or not attr:
        raise AftcError(f"--law must be MODULE:FUNCTION (or FILE.py:FUNCTION), got {spec!r}")
    module = _import_law_module(source, spec)
    factory = getattr(module, attr, None)
    if not callable(factory):
        raise AftcError(f"--law {spec}: {source} has no callable {attr!r}")
    return NamedFactory(factory, spec)


def _import_law_module(source: str, spec: str) -> ModuleType:
    """The module ``source`` names (a .py file or a module), its import errors in one line."""
    is_file = source.endswith(".py")
    if is_file and not Path(source).is_file():
        raise AftcError(f"--law {spec}: file {source} not found")
    try:
        return _exec_file(Path(source)) if is_file else importlib.import_module(source)
    except SyntaxError as exc:
        where = f" (line {exc.lineno})" if exc.lineno else ""
        raise AftcError(
            f"--law {spec}: {exc.filename or source} does not compile: {exc.msg}{where}"
        ) from None
    except SystemExit as exc:
        raise AftcError(f"--law {spec}: importing {source} called sys.exit({exc.code!r})") from None
    except ImportError as exc:
        raise AftcError(f"--law {spec}: cannot import {source}: {one_line(exc)}") from None
    except Exception as exc:
        raise AftcError(f"--law {spec}: importing {source} raised {_caught(exc)}") from None


def _exec_file(path: Path) -> ModuleType:
    """Execute a Python file as a module named after it."""
    mod_spec = importlib.util.spec_from_file_location(path.stem, path)
    if mod_spec is None or mod_spec.loader is None:
        raise ImportError(f"{path} is not a Python module")
    module = importlib.util.module_from_spec(mod_spec)
    mod_spec.loader.exec_module(module)
    return module


def factory_label(factory: Callable[..., Any]) -> str:
    """How messages name a factory: its ``--law`` spec, else ``FILE:NAME`` or ``MODULE.NAME``."""
    if isinstance(factory, NamedFactory):
        return factory.label
    name = getattr(factory, "__qualname__", None) or type(factory).__qualname__
    code = getattr(factory, "__code__", None)
    if code is not None:
        return f"{code.co_filename}:{name}"
    return f"{getattr(factory, '__module__', '?')}.{name}"


def make_user_laws(
    factory: Callable[..., Any], scenario: Any, gains: Any, plants: tuple[str, ...], m: int
) -> dict[str, ControlLaw]:
    """One law per plant from ``factory(scenario, gains, m)``, each checked to be a law.

    Parameters
    ----------
    factory : callable
        The user's factory.
    scenario : Scenario
        The scenario flown.
    gains : LawInputs or None
        The learned K_t and R schedule (None for ``law.kind = "none"``).
    plants : tuple of str
        The plants that fly.
    m : int
        The number of inputs.

    Returns
    -------
    dict
        Plant name -> its law.

    Raises
    ------
    AftcError
        The factory cannot be called with these arguments, raises, or returns no law.
    """
    where = f"law {factory_label(factory)}"
    if not callable(factory):
        raise AftcError(f"{where}: not callable (a factory (scenario, gains, m) -> ControlLaw)")
    _check_signature(factory, where)
    return {p: _checked_law(_call_factory(factory, scenario, gains, m, where), m, where)
            for p in plants}  # fmt: skip


def _check_signature(factory: Callable[..., Any], where: str) -> None:
    """Refuse a factory that cannot take (scenario, gains, m)."""
    target = factory.factory if isinstance(factory, NamedFactory) else factory
    try:
        sig = inspect.signature(target)
    except (TypeError, ValueError):  # no signature to read (a builtin): the call will tell
        return
    try:
        sig.bind(None, None, 0)
    except TypeError as exc:
        raise AftcError(
            f"{where}: the factory must take (scenario, gains, m), its signature is "
            f"{sig} ({one_line(exc)})"
        ) from None


def _call_factory(
    factory: Callable[..., Any], scenario: Any, gains: Any, m: int, where: str
) -> Any:
    """``factory(scenario, gains, m)``, a raise (or sys.exit) in it as one AftcError."""
    try:
        return factory(scenario, gains, m)
    except AftcError as exc:
        raise AftcError(f"{where}: the factory raised: {exc}") from None
    except (Exception, SystemExit) as exc:
        raise AftcError(f"{where}: the factory raised {_caught(exc)}") from None


def _checked_law(law: Any, m: int, where: str) -> ControlLaw:
    """``law`` if it is a ControlLaw with callable compute and advance for m inputs."""
    from aftc_jsb.loop.law import ControlLaw

    if law is None:
        raise AftcError(f"{where}: the factory returned None, not a ControlLaw (a missing return?)")
    if not isinstance(law, ControlLaw):
        raise AftcError(
            f"{where}: the factory returned a {type(law).__name__}, not an "
            "aftc_jsb.law.ControlLaw (compute(t, x, out), advance(t, x, dt))"
        )
    for method in ("compute", "advance"):
        if not callable(getattr(law, method, None)):
            raise AftcError(f"{where}: its {type(law).__name__} has no callable {method}")
    law_m = getattr(law, "m", None)
    if isinstance(law_m, int) and not isinstance(law_m, bool) and law_m != m:
        raise AftcError(f"{where}: its {type(law).__name__} has m = {law_m} inputs, the "
                        f"aircraft has {m}")  # fmt: skip
    return law


def law_raised(exc: BaseException, t: float) -> str:
    """The termination of a plant whose law raised ``exc`` at time ``t``."""
    text = f"law raised {type(exc).__name__} at t = {t:.3f} s"
    msg = one_line(exc)
    return f"{text}: {msg}" if msg else text


def output_failure(ret: Any, u: np.ndarray, t: float) -> str | None:
    """Why what ``compute`` gave at ``t`` is no u (None: it is; a returned array of the right
    shape other than ``u`` is copied into it).

    Parameters
    ----------
    ret : object
        What ``compute`` returned (``u`` itself, None, or an array).
    u : numpy.ndarray
        The ``out`` buffer it was given, filled with NaN before the call.
    t : float
        The time, s.

    Returns
    -------
    str or None
        The termination, or None for a finite u of the right size.
    """
    m = u.shape[0]
    if ret is not None and ret is not u:
        try:
            arr = np.asarray(ret, dtype=float)
        except (TypeError, ValueError):
            return f"law returned a {type(ret).__name__} at t = {t:.3f} s, expected {m} values"
        if arr.shape != u.shape:
            n = arr.size
            got = f"{n} value{'s' if n != 1 else ''}" if arr.ndim <= 1 else f"shape {arr.shape}"
            return f"law returned {got} at t = {t:.3f} s, expected {m}"
        u[:] = arr
    if not all(map(math.isfinite, u.tolist())):
        return f"law returned non-finite u at t = {t:.3f} s"
    return None


def ended_early(terminations: Mapping[str, str]) -> dict[str, str]:
    """The plants (and their terminations) that a law failure or the wall-clock limit ended."""
    starts = (*LAW_FAILURE_WORDS, WALL_CLOCK_WORDS)
    return {p: t for p, t in terminations.items() if t.startswith(starts)}
