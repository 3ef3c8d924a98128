"""Stream collection on the 6-DOF: exact round trip, envelope stops keep the log."""

from __future__ import annotations

import numpy as np
import pytest

from aftc_jsb.errors import AftcError
from aftc_jsb.plant.trim import TrimPoint
from aftc_jsb.sysid.streams import Envelope, collect, load, save


def _sines(n: int, m: int, amp: float = 1.0) -> np.ndarray:
    t = np.arange(n) / 120.0
    return np.stack([amp * np.sin(2 * np.pi * (0.1 + 0.07 * j) * t) for j in range(m)], axis=1)


def test_streams_round_trip_exactly(cvf_trim: TrimPoint, tmp_path) -> None:
    streams = collect(cvf_trim, _sines(600, 3), description={"kind": "test sines"})
    assert streams.termination == "completed"
    save(streams, tmp_path)
    again = load(tmp_path)
    assert again.metadata["parquet"]["size"] == (tmp_path / "streams.parquet").stat().st_size
    assert again.frame.equals(streams.frame)
    for a, b in zip(again.arrays(), streams.arrays(), strict=True):
        assert np.array_equal(a, b)
    assert again.metadata["units"]["dv"] == "m/s"
    assert again.metadata["trim_point"]["aircraft"] == "cvf"
    assert "jsbsim" in again.metadata["versions"]


def test_applied_inputs_follow_commands_through_the_actuators(cvf_trim: TrimPoint) -> None:
    frame = collect(cvf_trim, _sines(600, 3)).frame
    lag = np.abs(frame["u_de"] - frame["ucmd_de"]).max()
    assert 0.0 < lag < 0.2  # first-order 30 rad/s actuator on a 0.1 Hz, 1 deg sine
    assert np.array_equal(frame["t"].to_numpy(), np.arange(600) * cvf_trim.dt)


def test_leaving_the_envelope_stops_with_the_reason_and_keeps_the_log(cvf_trim) -> None:
    streams = collect(cvf_trim, _sines(1200, 3, amp=1.0), envelope=Envelope(max_abs_dalpha_deg=0.1))
    assert "dalpha" in streams.termination
    assert 0 < len(streams.frame) < 1200
    info = streams.partial()
    assert info["planned_frames"] == 1200 and info["frames"] == len(streams.frame)
    with pytest.raises(AftcError, match=r"stopped early: .*dalpha.* of 1200 frames"):
        streams.check_complete()


def test_wrong_excitation_shape_is_refused(cvf_trim: TrimPoint) -> None:
    with pytest.raises(AftcError, match=r"excitation must be \(frames, 3\)"):
        collect(cvf_trim, np.zeros((10, 2)))
