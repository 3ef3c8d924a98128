"""Exploration signals: determinism, peaks, disjoint multisine lines, PRBS bits, validation."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aftc_jsb.errors import AftcError
from aftc_jsb.sysid.excitation import (
    DEFAULT_BAND_HZ,
    ExcitationSpec,
    MultisineSpec,
    PrbsSpec,
    default_excitation,
    excitation_report,
    generate,
    min_duration_s,
    multisine_lines,
)

DT = 1.0 / 120.0
N = 7200  # 60 s
AMP = (1.0, 2.0, 4.0)


def _lines(u: np.ndarray, rel: float = 1e-9) -> set[int]:
    power = np.abs(np.fft.rfft(u)) ** 2
    return set(np.flatnonzero(power > rel * power.max()).tolist())


def test_multisine_is_deterministic_and_seeded() -> None:
    spec = MultisineSpec(amplitude=AMP, phases="random", seed=3)
    a, b = generate(spec, N, DT), generate(spec, N, DT)
    assert np.array_equal(a, b)
    other = generate(MultisineSpec(amplitude=AMP, phases="random", seed=4), N, DT)
    assert not np.allclose(a, other)


def test_prbs_is_deterministic_and_seeded() -> None:
    spec = PrbsSpec(amplitude=AMP, bit_time_s=0.25, seed=1)
    assert np.array_equal(generate(spec, N, DT), generate(spec, N, DT))
    assert not np.array_equal(generate(spec, N, DT), generate(PrbsSpec(AMP, 0.25, 2), N, DT))


@pytest.mark.parametrize("phases", ["schroeder", "random"])
def test_multisine_peak_equals_amplitude(phases: str) -> None:
    U = generate(MultisineSpec(amplitude=AMP, phases=phases), N, DT)
    assert U.shape == (N, 3)
    np.testing.assert_allclose(np.abs(U).max(axis=0), AMP, rtol=1e-12)


def test_multisine_inputs_have_disjoint_lines_and_no_correlation() -> None:
    U = generate(MultisineSpec(amplitude=AMP, n_tones=200), N, DT)
    sets = [_lines(U[:, i]) for i in range(3)]
    assert all(sets)
    for i in range(3):
        for j in range(i + 1, 3):
            assert not sets[i] & sets[j]
            corr = U[:, i] @ U[:, j] / math.sqrt((U[:, i] @ U[:, i]) * (U[:, j] @ U[:, j]))
            assert abs(corr) < 1e-10
    assert np.all(np.abs(U.mean(axis=0)) < 1e-12)


def test_multisine_lines_on_record_grid_and_energy_in_band() -> None:
    spec = MultisineSpec(amplitude=AMP, band_hz=(0.05, 1.5), n_tones=12)
    U = generate(spec, N, DT)
    T = N * DT
    freqs = np.fft.rfftfreq(N, DT)
    for i, f in enumerate(multisine_lines(spec, N, DT)):
        assert f.size == 12
        np.testing.assert_allclose(f * T, np.round(f * T), atol=1e-9)  # whole periods
        power = np.abs(np.fft.rfft(U[:, i])) ** 2
        inside = (freqs >= 0.05 - 1e-12) & (freqs <= 1.5 + 1e-12)
        assert power[inside].sum() / power.sum() > 1.0 - 1e-12
        assert _lines(U[:, i]) == set(np.round(f * T).astype(int).tolist())


def test_per_input_bands_stay_disjoint() -> None:
    spec = MultisineSpec(amplitude=(1.0, 4.0), band_hz=((0.02, 1.0), (0.01, 0.3)))
    U = generate(spec, N, DT)
    lines = multisine_lines(spec, N, DT)
    assert not set(np.round(lines[0] * N * DT)) & set(np.round(lines[1] * N * DT))
    assert lines[1].max() <= 0.3 and lines[0].min() >= 0.02
    assert abs(U[:, 0] @ U[:, 1]) < 1e-9 * np.linalg.norm(U[:, 0]) * np.linalg.norm(U[:, 1])


def test_prbs_switches_only_on_bit_boundaries() -> None:
    spec = PrbsSpec(amplitude=AMP, bit_time_s=0.25, seed=5)
    U = generate(spec, N, DT)
    nb = 30  # 0.25 s at 120 Hz
    for i, a in enumerate(AMP):
        assert set(np.unique(U[:, i])) <= {-a, a}
        switches = np.flatnonzero(np.diff(U[:, i]) != 0.0) + 1
        assert switches.size > 10
        assert np.all(switches % nb == 0)
    assert not np.array_equal(np.sign(U[:, 0]), np.sign(U[:, 1]))


def test_default_excitation_for_approach() -> None:
    spec = default_excitation(["de", "dc", "dp"], 120.0, seed=2)
    assert spec.signal.amplitude == (1.0, 2.0, 4.0)
    assert spec.signal.band_hz == DEFAULT_BAND_HZ
    U = generate(spec)
    assert U.shape == (14400, 3)
    report = excitation_report(U, spec.dt, spec.input_names)
    assert report["dp"]["peak"] == pytest.approx(4.0)
    assert all(r["band_high_hz"] <= 1.5 + 1e-12 for r in report.values())
    assert min(r["band_low_hz"] for r in report.values()) < 0.03  # phugoid reached
    two = default_excitation(["de", "dp"], 60.0)
    assert generate(two).shape == (7200, 2)
    with pytest.raises(AftcError, match="rudder"):
        default_excitation(["de", "rudder"], 60.0)


def test_spec_round_trips_through_json() -> None:
    for signal in (
        MultisineSpec(amplitude=AMP, band_hz=((0.01, 1.0), (0.02, 1.2), (0.01, 0.5)), seed=9),
        PrbsSpec(amplitude=(1.0, 4.0), bit_time_s=0.3, seed=2),
    ):
        names = ("de", "dc", "dp")[: signal.n_inputs]
        spec = ExcitationSpec(signal=signal, duration_s=60.0, input_names=names)
        back = ExcitationSpec.from_dict(json.loads(json.dumps(spec.to_dict())))
        assert back == spec
        assert np.array_equal(generate(back), generate(spec))


def test_report_measures_rms_peak_and_band() -> None:
    spec = MultisineSpec(amplitude=(2.0,), band_hz=(0.1, 0.5), n_tones=100)
    U = generate(spec, N, DT)
    rep = excitation_report(U, DT, ["de"])["de"]
    assert rep["peak"] == pytest.approx(2.0)
    assert rep["rms"] == pytest.approx(float(np.sqrt(np.mean(U**2))))
    assert 0.1 - 1e-9 <= rep["band_low_hz"] < 0.12 and 0.48 < rep["band_high_hz"] <= 0.5 + 1e-9
    with pytest.raises(AftcError, match="row 3"):
        excitation_report(np.where(np.arange(N)[:, None] == 3, np.nan, U), DT)


def test_min_duration_is_the_shortest_record() -> None:
    spec = MultisineSpec(amplitude=AMP, band_hz=(0.2, 0.3))
    need = min_duration_s(spec, DT)
    n = int(round(need / DT))
    assert generate(spec, n, DT).shape == (n, 3)
    with pytest.raises(AftcError, match="duration_s"):
        generate(spec, n - 1, DT)


@pytest.mark.parametrize(
    ("make", "field"),
    [
        (lambda: MultisineSpec(amplitude=(1.0, -2.0)), "amplitude"),
        (lambda: MultisineSpec(amplitude=(0.0,)), "amplitude"),
        (lambda: MultisineSpec(amplitude=1.0), "amplitude"),
        (lambda: MultisineSpec(amplitude=(1.0,), band_hz=(0.0, 1.0)), "band_hz"),
        (lambda: MultisineSpec(amplitude=(1.0,), band_hz=(1.0, 0.5)), "band_hz"),
        (lambda: MultisineSpec(amplitude=(1.0,), band_hz=(-1.0, 1.0)), "band_hz"),
        (lambda: MultisineSpec(amplitude=(1.0, 2.0), band_hz=((0.1, 1.0),)), "band_hz"),
        (lambda: MultisineSpec(amplitude=(1.0,), phases="chirp"), "phases"),
        (lambda: MultisineSpec(amplitude=(1.0,), n_tones=0), "n_tones"),
        (lambda: MultisineSpec(amplitude=(1.0,), seed=-1), "seed"),
        (lambda: PrbsSpec(amplitude=(1.0,), bit_time_s=0.0), "bit_time_s"),
        (lambda: PrbsSpec(amplitude=(-1.0,)), "amplitude"),
        (lambda: ExcitationSpec(MultisineSpec((1.0,)), duration_s=-5.0), "duration_s"),
        (lambda: ExcitationSpec(MultisineSpec((1.0,)), 60.0, input_names=("a", "b")), "names"),
    ],
)
def test_bad_specs_name_the_field(make, field: str) -> None:
    with pytest.raises(AftcError, match=field):
        make()


def test_record_dependent_checks() -> None:
    with pytest.raises(AftcError, match=r"band_hz.*Nyquist/5"):
        generate(MultisineSpec(amplitude=(1.0,), band_hz=(1.0, 13.0)), N, DT)
    with pytest.raises(AftcError, match=r"band_hz.*need duration_s >= "):
        generate(MultisineSpec(amplitude=AMP, band_hz=(0.005, 0.02)), 1200, DT)
    with pytest.raises(AftcError, match=r"band_hz.*need duration_s"):
        ExcitationSpec(MultisineSpec(AMP, band_hz=(0.005, 0.02)), duration_s=10.0)
    with pytest.raises(AftcError, match="bit_time_s"):
        generate(PrbsSpec(amplitude=(1.0,), bit_time_s=0.05), N, DT)
    with pytest.raises(AftcError, match="bit_time_s"):
        generate(PrbsSpec(amplitude=(1.0,), bit_time_s=5.0), 600, DT)
    with pytest.raises(AftcError, match="dt"):
        generate(MultisineSpec(amplitude=(1.0,)), N, 0.0)
    with pytest.raises(AftcError, match="n_frames"):
        generate(MultisineSpec(amplitude=(1.0,)), 0, DT)
    with pytest.raises(AftcError, match="unknown field"):
        ExcitationSpec.from_dict(
            {"kind": "prbs", "signal": {"amplitude": [1], "x": 1}, "duration_s": 10}
        )
    with pytest.raises(AftcError, match="kind"):
        ExcitationSpec.from_dict({"kind": "sweep", "signal": {}, "duration_s": 10})


@st.composite
def _specs(draw: st.DrawFn) -> tuple[MultisineSpec | PrbsSpec, int]:
    m = draw(st.integers(1, 3))
    amps = tuple(draw(st.floats(1e-3, 100.0)) for _ in range(m))
    seed = draw(st.integers(0, 2**31))
    if draw(st.booleans()):
        bit = draw(st.floats(0.1, 2.0))
        spec: MultisineSpec | PrbsSpec = PrbsSpec(amplitude=amps, bit_time_s=bit, seed=seed)
        n = int(math.ceil(2 * bit / DT)) + draw(st.integers(0, 5000))
        return spec, n
    lo = draw(st.floats(0.01, 2.0))
    hi = min(12.0, lo * draw(st.floats(2.0, 20.0)))
    spec = MultisineSpec(
        amplitude=amps,
        band_hz=(lo, hi),
        n_tones=draw(st.integers(1, 40)),
        phases=draw(st.sampled_from(["schroeder", "random"])),
        spacing=draw(st.sampled_from(["log", "linear"])),
        seed=seed,
    )
    n = int(round(min_duration_s(spec, DT) / DT)) + draw(st.integers(0, 5000))
    return spec, n


@settings(max_examples=60, deadline=None)
@given(_specs())
def test_random_valid_specs_give_bounded_finite_signals(case) -> None:
    spec, n = case
    U = generate(spec, n, DT)
    amps = np.asarray(spec.amplitude)
    assert U.shape == (n, spec.n_inputs)
    assert np.all(np.isfinite(U))
    assert np.all(np.abs(U) <= amps + 1e-12)
    np.testing.assert_allclose(np.abs(U).max(axis=0), amps, rtol=1e-12)
