"""Tacview ACMI 2.x text flight recordings of a run: the aircraft, the ship, events.

Format: Tacview's "Technical Reference - ACMI flight recordings" (2.2; this writer declares
2.1, whose text syntax it uses), https://www.tacview.net/documentation/acmi/en/ . In short:
two header lines (``FileType=text/acmi/tacview``, ``FileVersion=2.1``); global properties on
object ``0`` (``0,ReferenceTime=...``); ``#<seconds since ReferenceTime>`` opens a frame;
``<hex id>,T=lon|lat|alt|roll|pitch|yaw,Name=...,Type=...`` sets an object's state, an empty
``T`` field (or an omitted property) meaning unchanged; ``0,Event=<Kind>|<hex id>|<text>``.
Property names and units follow the reference (as mirrored by the ``tacview`` crate,
github.com/rkusa/tacview): ``Throttle``, ``Flaps``, ``Elevator``, ``Rudder`` ... are ratios,
``AOA`` is in degrees, ``IAS``/``TAS`` in m/s; any other name is kept as a custom property.

Every input is checked before a byte is written, and the file is written atomically
(:func:`aftc_jsb.atomic.write_atomic`): a failure leaves no partial file behind.
"""

from __future__ import annotations

import re
from collections.abc import Collection, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import TextIO

import numpy as np

from aftc_jsb.atomic import prepare_output_file, write_atomic
from aftc_jsb.errors import AftcError
from aftc_jsb.validate import finite, integer, vector

FILE_TYPE = "FileType=text/acmi/tacview"
FILE_VERSION = "FileVersion=2.1"
EVENT_KINDS = ("Message", "Bookmark", "Debug", "LeftArea", "Destroyed", "TakenOff", "Landed",
               "Timeout")  # fmt: skip
COLORS = ("Red", "Orange", "Green", "Blue", "Violet", "Grey")
# standard object properties this writer may be handed in ``extra`` (name: unit)
KNOWN_PROPERTIES = {
    "IAS": "m/s", "CAS": "m/s", "TAS": "m/s", "Mach": "ratio", "AOA": "deg", "AOS": "deg",
    "AGL": "m", "HDG": "deg", "Throttle": "ratio", "Afterburner": "ratio", "AirBrakes": "ratio",
    "Flaps": "ratio", "LandingGear": "ratio", "Tailhook": "ratio", "Elevator": "ratio",
    "Rudder": "ratio", "AileronLeft": "ratio", "AileronRight": "ratio",
    "PitchControlPosition": "ratio", "RollControlPosition": "ratio",
    "YawControlPosition": "ratio", "PitchTrimTab": "ratio", "VerticalGForce": "g",
    "LongitudinalGForce": "g", "LateralGForce": "g",
}  # fmt: skip
RESERVED = ("T", "Name", "Type", "Color", "Parent", "Next")  # written by the writer itself
T_FIELDS = ("lon_deg", "lat_deg", "alt_m", "roll_deg", "pitch_deg", "yaw_deg")
T_DECIMALS = (7, 7, 2, 2, 2, 2)  # 1e-7 deg of latitude is ~1 cm; 0.01 deg; 1 cm
EXTRA_DECIMALS = 4
TIME_DECIMALS = 6
_NAME_RE = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")
_TYPE_RE = re.compile(r"^[A-Za-z]+(\+[A-Za-z]+)*$")
_TIME_RE = re.compile(r"^\d{4}-\d{2}-\d{2}T\d{2}:\d{2}:\d{2}(\.\d+)?Z$")


@dataclass(frozen=True, eq=False)
class AcmiObject:
    """One object's track: position (deg, m) and attitude (deg) per frame, extra properties."""

    object_id: int  # written in hexadecimal; 0 is the recording itself
    name: str
    type: str  # Tacview tags, e.g. "Air+FixedWing", "Sea+Watercraft"
    lon_deg: np.ndarray
    lat_deg: np.ndarray
    alt_m: np.ndarray
    roll_deg: np.ndarray
    pitch_deg: np.ndarray
    yaw_deg: np.ndarray
    extra: Mapping[str, np.ndarray] = field(default_factory=dict)
    color: str = ""


@dataclass(frozen=True)
class AcmiEvent:
    """An event at time ``t`` (s, the recording's clock) about one object."""

    t: float
    object_id: int
    kind: str  # one of EVENT_KINDS
    text: str


def _fmt(value: float, decimals: int) -> str:
    """A number with ``decimals`` places, trailing zeros dropped (never "-0")."""
    text = f"{value:.{decimals}f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "", "-") else text


# Text is escaped, never refused: the reference defines ``\,`` for a comma inside a property
# and gives a line-ending backslash the meaning "the line goes on", and an event's fields are
# separated by ``|`` with no escape of its own. So a ``|`` in event text (``|dalpha| = 6.07 >
# 6``) is written as U+2223 DIVIDES, which Tacview shows as the same bar, a backslash as U+29F5
# REVERSE SOLIDUS OPERATOR, and line breaks as " / ".
TEXT_ESCAPES = {"|": "\u2223", "\\": "\u29f5", "\r\n": " / ", "\n": " / ", "\r": " / "}


def escape_text(value: str) -> str:
    """``value`` as one ACMI text field: separators and line breaks replaced, commas escaped
    (:data:`TEXT_ESCAPES`).

    Examples
    --------
    >>> escape_text("|dalpha| = 6.07 > 6, stop")
    '\u2223dalpha\u2223 = 6.07 > 6\\\\, stop'
    """
    for raw, written in TEXT_ESCAPES.items():
        value = value.replace(raw, written)
    return value.replace(",", "\\,")


def _text(what: str, value: str) -> str:
    """A text property or event text, escaped (:func:`escape_text`); only a non-string is
    refused."""
    if not isinstance(value, str):
        raise AftcError(f"{what} must be a string, got {type(value).__name__}")
    return escape_text(value)


def _check_object(obj: AcmiObject, n: int) -> dict[str, np.ndarray]:
    """The object's arrays (finite, length n, latitude and longitude in range), checked."""
    if not isinstance(obj, AcmiObject):
        raise AftcError(f"ACMI objects must be AcmiObject, got {type(obj).__name__}")
    label = f"ACMI object {obj.name!r}"
    integer(f"{label} object_id", obj.object_id, 1, 2**63 - 1, "0 is the recording")
    _text(f"{label} name", obj.name)
    if not isinstance(obj.type, str) or not _TYPE_RE.match(obj.type):
        raise AftcError(f"{label} type must be Tacview tags like 'Air+FixedWing', got {obj.type!r}")
    if obj.color and obj.color not in COLORS:
        raise AftcError(f"{label} color must be one of {', '.join(COLORS)}, got {obj.color!r}")
    arrays = {name: vector(f"{label} {name}", getattr(obj, name), n) for name in T_FIELDS}
    if np.any(np.abs(arrays["lat_deg"]) > 90.0) or np.any(np.abs(arrays["lon_deg"]) > 180.0):
        raise AftcError(f"{label}: latitude must be in [-90, 90], longitude in [-180, 180] deg")
    for key, values in obj.extra.items():
        if not isinstance(key, str) or not _NAME_RE.match(key) or key in RESERVED:
            raise AftcError(f"{label} extra property name {key!r} is not allowed")
        arrays[f"extra:{key}"] = vector(f"{label} {key}", values, n)
    return arrays


def _check_events(
    events: Sequence[AcmiEvent], ids: Collection[int | None], t: np.ndarray
) -> list[AcmiEvent]:
    """The events sorted by time, each checked (kind, object, time inside the recording)."""
    checked = []
    for e in events:
        if e.kind not in EVENT_KINDS:
            raise AftcError(f"ACMI event kind {e.kind!r} unknown (one of {', '.join(EVENT_KINDS)})")
        if e.object_id not in ids:
            raise AftcError(f"ACMI event {e.kind!r} names object {e.object_id}, not recorded")
        at = finite(f"ACMI event {e.kind!r} time", e.t)
        if not t[0] <= at <= t[-1]:
            span = f"[{t[0]}, {t[-1]}] s"
            raise AftcError(f"ACMI event at t = {at} s lies outside the recording {span}")
        _text(f"ACMI event {e.kind!r} text", e.text)
        checked.append(AcmiEvent(at, e.object_id, e.kind, e.text))
    return sorted(checked, key=lambda e: e.t)


class _ObjectWriter:
    """One object's lines, writing only what changed since its last line."""

    def __init__(self, obj: AcmiObject, arrays: dict[str, np.ndarray]) -> None:
        self.obj, self.arrays = obj, arrays
        self.hex = f"{obj.object_id:x}"
        self.last_t: list[str] | None = None
        self.last_extra: dict[str, str] = {}

    def line(self, i: int) -> str | None:
        """The object's line at frame i (None if nothing changed)."""
        now = [_fmt(self.arrays[f][i], d) for f, d in zip(T_FIELDS, T_DECIMALS, strict=True)]
        parts = []
        if self.last_t is None:
            parts.append("T=" + "|".join(now))
            parts.append(f"Name={_text('name', self.obj.name)}")
            parts.append(f"Type={self.obj.type}")
            if self.obj.color:
                parts.append(f"Color={self.obj.color}")
        elif now != self.last_t:
            fields = ["" if a == b else a for a, b in zip(now, self.last_t, strict=True)]
            parts.append("T=" + "|".join(fields))
        self.last_t = now
        for key in self.obj.extra:
            value = _fmt(self.arrays[f"extra:{key}"][i], EXTRA_DECIMALS)
            if self.last_extra.get(key) != value:
                parts.append(f"{key}={value}")
                self.last_extra[key] = value
        return f"{self.hex},{','.join(parts)}" if parts else None


def _frames(n: int, every: int) -> list[int]:
    """Every ``every``-th frame index, and the last one."""
    picked = list(range(0, n, every))
    if picked[-1] != n - 1:
        picked.append(n - 1)
    return picked


def _lines(
    t: np.ndarray,
    writers: list[_ObjectWriter],
    events: list[AcmiEvent],
    reference_time: str,
    every: int,
) -> Iterator[str]:
    """The file's lines: header, globals, then frames and events merged in time order."""
    yield FILE_TYPE
    yield FILE_VERSION
    yield f"0,ReferenceTime={reference_time}"
    yield "0,DataRecorder=aftc-jsb"
    stamps: dict[str, tuple[float, int | None, list[AcmiEvent]]] = {}
    for i in _frames(t.shape[0], every):
        stamp = _fmt(t[i], TIME_DECIMALS)
        if stamp in stamps:
            raise AftcError(f"ACMI frames closer than 1e-{TIME_DECIMALS} s at t = {t[i]}")
        stamps[stamp] = (float(t[i]), i, [])
    for e in events:
        stamps.setdefault(_fmt(e.t, TIME_DECIMALS), (e.t, None, []))[2].append(e)
    hexes = {w.obj.object_id: w.hex for w in writers}
    for stamp, (_, frame, here) in sorted(stamps.items(), key=lambda item: item[1][0]):
        yield f"#{stamp}"
        if frame is not None:  # else a time with events only
            for w in writers:
                line = w.line(frame)
                if line is not None:
                    yield line
        for e in here:
            yield f"0,Event={e.kind}|{hexes[e.object_id]}|{_text('event text', e.text)}"


def _check_reference_time(value: str) -> str:
    """An ISO 8601 UTC time like 2026-01-01T00:00:00Z."""
    ok = isinstance(value, str) and bool(_TIME_RE.match(value))
    if ok:
        try:
            datetime.fromisoformat(value.replace("Z", "+00:00"))
        except ValueError:
            ok = False
    if not ok:
        example = "2026-01-01T00:00:00Z"
        raise AftcError(f"reference_time must be ISO 8601 UTC like {example}, got {value!r}")
    return value


def write_acmi(
    path: Path,
    t: np.ndarray,
    aircraft: AcmiObject,
    others: Sequence[AcmiObject] = (),
    events: Sequence[AcmiEvent] = (),
    reference_time: str = "2026-01-01T00:00:00Z",
    every: int = 1,
) -> None:
    """Write a Tacview ACMI 2.1 text recording: every ``every``-th frame (and the last one),
    events at their exact times; all input checked first, the file written atomically."""
    times = vector("ACMI t", t)
    if times.shape[0] < 1 or np.any(np.diff(times) <= 0.0):
        raise AftcError("ACMI t must be a non-empty, strictly increasing time vector")
    step = integer("ACMI every", every, 1, None, "write every k-th frame")
    objects = [aircraft, *others]
    ids = [getattr(o, "object_id", None) for o in objects]
    if len(set(ids)) != len(ids):
        raise AftcError(f"ACMI object ids must be unique, got {ids}")
    checked = [_check_object(o, times.shape[0]) for o in objects]
    ordered = _check_events(list(events), set(ids), times)
    reference = _check_reference_time(reference_time)
    target = prepare_output_file(path, "ACMI file")

    def writer(tmp: Path) -> None:
        """Stream the lines into the temporary file."""
        writers = [_ObjectWriter(o, a) for o, a in zip(objects, checked, strict=True)]
        with open(tmp, "w", encoding="utf-8", newline="\n") as out:
            _write_lines(out, _lines(times, writers, ordered, reference, step))

    write_atomic(target, writer)


def _write_lines(out: TextIO, lines: Iterator[str]) -> None:
    """Write each line followed by a newline."""
    for line in lines:
        out.write(line)
        out.write("\n")


def precision(field_name: str) -> float:
    """Half the last written digit of a T field, an extra property or time (rounding bound)."""
    if field_name in T_FIELDS:
        return 0.5 * 10.0 ** -T_DECIMALS[T_FIELDS.index(field_name)]
    if field_name == "t":
        return 0.5 * 10.0**-TIME_DECIMALS
    return 0.5 * 10.0**-EXTRA_DECIMALS
