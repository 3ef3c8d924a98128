"""The ACMI writer against a small independent reader of the Tacview text format (header,
frames, object states with the "empty field = unchanged" rule, events)."""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from aftc_jsb.analysis import acmi
from aftc_jsb.analysis.acmi import AcmiEvent, AcmiObject, precision, write_acmi
from aftc_jsb.errors import AftcError

DT = 1.0 / 120.0
T_KEYS = ("lon_deg", "lat_deg", "alt_m", "roll_deg", "pitch_deg", "yaw_deg")


def read_acmi(path: Path) -> dict[str, Any]:
    """Parse an ACMI text file: globals, per-frame object states (carried forward), events."""
    lines = path.read_text(encoding="utf-8").split("\n")
    assert lines[0] == "FileType=text/acmi/tacview"
    assert re.fullmatch(r"FileVersion=2\.\d", lines[1])
    assert lines[-1] == ""  # the file ends with a newline
    out: dict[str, Any] = {"globals": {}, "frames": [], "events": []}
    state: dict[int, dict[str, Any]] = {}
    now: float | None = None
    for line in lines[2:-1]:
        if line.startswith("#"):
            now = float(line[1:])
            out["frames"].append((now, {}))
            continue
        head, rest = line.split(",", 1)
        if head == "0":
            key, value = rest.split("=", 1)
            if key == "Event":
                kind, obj, text = value.split("|", 2)
                out["events"].append((now, kind, int(obj, 16), text.replace("\\,", ",")))
            else:
                out["globals"][key] = value
            continue
        obj = state.setdefault(int(head, 16), {})
        for prop in re.split(r"(?<!\\),", rest):
            key, value = prop.split("=", 1)
            if key == "T":
                fields = value.split("|")
                assert len(fields) == 6
                for name, v in zip(T_KEYS, fields, strict=True):
                    if v != "":  # empty: unchanged
                        obj[name] = float(v)
            else:
                obj[key] = value.replace("\\,", ",")
        assert now is not None
        out["frames"][-1][1][int(head, 16)] = {k: v for k, v in obj.items()}
    # carry every object's state into the frames where it was not written
    carried: dict[int, dict[str, Any]] = {}
    for _, written in out["frames"]:
        for oid, s in written.items():
            carried[oid] = s
        written.update({oid: s for oid, s in carried.items() if oid not in written})
    return out


def make_objects(n: int) -> tuple[np.ndarray, AcmiObject, AcmiObject]:
    """An aircraft closing on a ship that steams slowly; deflections as extras."""
    t = np.arange(n) * DT
    rng = np.random.default_rng(3)
    wobble = 0.3 * np.sin(2.1 * t) + 0.01 * rng.standard_normal(n)
    aircraft = AcmiObject(
        object_id=0xA1,
        name="cvf, F-14A class",
        type="Air+FixedWing",
        lon_deg=-76.3 + 2.0e-4 * t,
        lat_deg=36.95 + 6.0e-4 * t + 1.0e-7 * np.sin(t),
        alt_m=300.0 - 3.6 * t,
        roll_deg=wobble,
        pitch_deg=2.0 + 0.5 * wobble,
        yaw_deg=np.full(n, 9.0),  # constant: written once
        extra={"Elevator": 0.2 * np.sin(t), "StabilatorDeg": -5.0 + 2.0 * np.cos(3.0 * t)},
        color="Blue",
    )
    ship = AcmiObject(
        object_id=0x200,
        name="CVN",
        type="Sea+Watercraft+AircraftCarrier",
        lon_deg=np.full(n, -76.29),
        lat_deg=36.96 + 1.0e-6 * t,
        alt_m=np.zeros(n),
        roll_deg=np.zeros(n),
        pitch_deg=0.3 * np.sin(0.8 * t),
        yaw_deg=np.full(n, 0.0),
    )
    return t, aircraft, ship


def assert_states_match(
    read: dict[str, Any], t: np.ndarray, objects: list[AcmiObject], every: int = 1
) -> None:
    """Every written frame read back equals the arrays at that time, to the written precision
    (frames that hold only events are skipped: their object states are the carried ones)."""
    written = [*range(0, t.shape[0], every), t.shape[0] - 1]
    checked = 0
    for stamp, states in read["frames"]:
        hits = [i for i in written if abs(t[i] - stamp) <= precision("t") + 1e-12]
        if not hits:
            continue
        i = hits[0]
        checked += 1
        for obj in objects:
            s = states[obj.object_id]
            for name in T_KEYS:
                want = float(getattr(obj, name)[i])
                assert abs(s[name] - want) <= precision(name) + 1e-12, (stamp, name)
            for key, values in obj.extra.items():
                assert abs(float(s[key]) - values[i]) <= precision(key) + 1e-12
    assert checked == len(set(written))


def test_round_trip_header_objects_and_unchanged_fields(tmp_path: Path) -> None:
    t, aircraft, ship = make_objects(241)
    path = tmp_path / "run.acmi"
    write_acmi(path, t, aircraft, [ship], reference_time="2026-03-04T05:06:07Z")
    read = read_acmi(path)
    assert read["globals"]["ReferenceTime"] == "2026-03-04T05:06:07Z"
    assert [f[0] for f in read["frames"]] == pytest.approx(list(t), abs=precision("t"))
    assert_states_match(read, t, [aircraft, ship])
    first = read["frames"][0][1][0xA1]
    assert first["Name"] == "cvf, F-14A class" and first["Type"] == "Air+FixedWing"
    assert first["Color"] == "Blue"
    text = path.read_text()
    t_lines = [ln.split("T=", 1)[1].split(",")[0] for ln in text.split("\n") if "a1,T=" in ln]
    yaws = [fields.split("|")[5] for fields in t_lines]
    assert yaws[0] == "9" and set(yaws[1:]) == {""}  # the constant yaw written once
    assert "Name=cvf\\, F-14A class" in text  # the comma escaped
    assert "\n200,T=|" in text  # the ship's constant longitude left empty after frame 0


def test_latitude_and_longitude_to_about_a_centimetre(tmp_path: Path) -> None:
    t, aircraft, ship = make_objects(50)
    write_acmi(tmp_path / "a.acmi", t, aircraft, [ship])
    read = read_acmi(tmp_path / "a.acmi")
    lat = np.array([states[0xA1]["lat_deg"] for _, states in read["frames"]])
    err_m = np.abs(lat - aircraft.lat_deg) * 111_320.0
    assert err_m.max() < 0.01  # 1e-7 deg: ~1.1 cm at most half of it
    assert precision("lat_deg") == 5e-8


def test_decimation_writes_every_kth_frame_and_the_last(tmp_path: Path) -> None:
    t, aircraft, ship = make_objects(241)
    write_acmi(tmp_path / "d.acmi", t, aircraft, [ship], every=25)
    read = read_acmi(tmp_path / "d.acmi")
    want = [*t[::25], t[-1]]
    assert [f[0] for f in read["frames"]] == pytest.approx(want, abs=precision("t"))
    assert_states_match(read, t, [aircraft, ship], every=25)


def test_events_are_written_at_their_exact_times(tmp_path: Path) -> None:
    t, aircraft, ship = make_objects(241)
    events = [
        AcmiEvent(1.2345678, 0xA1, "Message", "fault, elevator stuck"),  # between frames
        AcmiEvent(float(t[60]), 0x200, "Bookmark", "ramp"),  # on a frame
        AcmiEvent(0.0, 0xA1, "Message", "start"),
        AcmiEvent(float(t[-1]), 0xA1, "Landed", "trap, wire 3"),
    ]
    write_acmi(tmp_path / "e.acmi", t, aircraft, [ship], events=events, every=40)
    read = read_acmi(tmp_path / "e.acmi")
    got = sorted(read["events"])
    want = sorted((e.t, e.kind, e.object_id, e.text) for e in events)
    for (gt, gk, go, gx), (wt, wk, wo, wx) in zip(got, want, strict=True):
        assert abs(gt - wt) <= precision("t") and (gk, go, gx) == (wk, wo, wx)
    stamps = [f[0] for f in read["frames"]]
    assert stamps == sorted(stamps) and len(stamps) == len(set(stamps))  # merged, in order
    assert any(abs(s - 1.2345678) < 1e-6 for s in stamps)  # its own frame
    assert_states_match(read, t, [aircraft, ship], every=40)


def test_nan_input_is_refused_before_writing(tmp_path: Path) -> None:
    t, aircraft, ship = make_objects(20)
    alt = aircraft.alt_m.copy()
    alt[7] = math.nan
    bad = AcmiObject(0xA1, "cvf", "Air+FixedWing", aircraft.lon_deg, aircraft.lat_deg, alt,
                     aircraft.roll_deg, aircraft.pitch_deg, aircraft.yaw_deg)  # fmt: skip
    path = tmp_path / "n.acmi"
    with pytest.raises(AftcError, match="ACMI object 'cvf' alt_m must be finite"):
        write_acmi(path, t, bad, [ship])
    assert list(tmp_path.iterdir()) == []  # nothing, not even a temporary
    path.write_text("previous recording\n")
    with pytest.raises(AftcError):
        write_acmi(path, t, bad, [ship])
    assert path.read_text() == "previous recording\n"


def test_a_failure_mid_write_leaves_the_previous_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    t, aircraft, ship = make_objects(241)
    path = tmp_path / "m.acmi"
    path.write_text("previous recording\n")
    real, calls = acmi._fmt, {"n": 0}

    def failing(value: float, decimals: int) -> str:
        calls["n"] += 1
        if calls["n"] > 500:
            raise RuntimeError("disk on fire")
        return real(value, decimals)

    monkeypatch.setattr(acmi, "_fmt", failing)
    with pytest.raises(RuntimeError, match="disk on fire"):
        write_acmi(path, t, aircraft, [ship])
    assert path.read_text() == "previous recording\n"
    assert [p.name for p in tmp_path.iterdir()] == ["m.acmi"]


def test_event_text_with_separators_is_escaped_not_refused(tmp_path: Path) -> None:
    """A run's stop reason (``|dalpha| = 6.07 > 6``) carries the event separator; it is
    written with look-alike characters and the file still parses into three event fields."""
    t, aircraft, ship = make_objects(20)
    text = "6-DOF: |dalpha| = 6.07 > 6, wave-off\\now\nand then"
    events = [AcmiEvent(float(t[-1]), 0xA1, "Bookmark", text)]
    write_acmi(tmp_path / "p.acmi", t, aircraft, [ship], events=events)
    ((_, kind, obj, got),) = read_acmi(tmp_path / "p.acmi")["events"]
    assert (kind, obj) == ("Bookmark", 0xA1)
    assert got == "6-DOF: \u2223dalpha\u2223 = 6.07 > 6, wave-off\u29f5now / and then"
    assert "|" not in got and "\\" not in got.replace("\\,", "")


def test_bad_input_is_one_clear_error(tmp_path: Path) -> None:
    t, aircraft, ship = make_objects(20)
    path = tmp_path / "b.acmi"
    dup = AcmiObject(0xA1, "dup", "Sea+Watercraft", *(getattr(ship, k) for k in T_KEYS))
    cases = [
        (dict(others=[dup]), "ids must be unique"),
        (dict(events=[AcmiEvent(0.01, 0xA1, "LandingAt", "x")]), "unknown.*Landed"),
        (dict(events=[AcmiEvent(5.0, 0xA1, "Message", "x")]), "outside the recording"),
        (dict(events=[AcmiEvent(0.01, 0x999, "Message", "x")]), "not recorded"),
        (dict(every=0), "every must be >= 1"),
        (dict(reference_time="yesterday"), "reference_time must be ISO 8601"),
    ]
    for kwargs, message in cases:
        with pytest.raises(AftcError, match=message):
            write_acmi(path, t, aircraft, **({"others": [ship]} | kwargs))
    wrong = AcmiObject(0xB, "x", "Air+FixedWing", *(getattr(ship, k)[:5] for k in T_KEYS))
    with pytest.raises(AftcError, match="lon_deg must be a vector of length 20"):
        write_acmi(path, t, wrong)
    colour = AcmiObject(0xB, "x", "Air", *(getattr(ship, k) for k in T_KEYS), color="Pink")
    with pytest.raises(AftcError, match="color must be one of"):
        write_acmi(path, t, colour)
    reserved = AcmiObject(0xB, "x", "Air", *(getattr(ship, k) for k in T_KEYS), {"T": t})
    with pytest.raises(AftcError, match="extra property name 'T' is not allowed"):
        write_acmi(path, t, reserved)
    assert not path.exists()
