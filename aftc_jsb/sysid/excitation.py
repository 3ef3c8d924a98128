"""Exploration signals for data collection: multisines and PRBS, precomputed and seeded.

Signals are in the inputs' paper units (de, dc in deg; dp in % throttle) and are deviations from
trim.  Frame k of the result is the input HELD over [t_k, t_{k+1}) (zero-order hold), t_k = k dt.

Multisine: the record of T = n_frames dt seconds holds whole periods of every tone (tones lie on
the grid k / T, k >= 1).  The grid lines inside the band are interleaved over the inputs (line j
of the band goes to input j % m), so the inputs have DISJOINT frequency lines and are exactly
uncorrelated over the record.  Each input keeps at most ``n_tones`` of its lines (log- or
linearly spaced), with Schroeder or seeded random phases, scaled so its PEAK equals its amplitude.

PRBS: seeded random +-amplitude levels, switching only on bit boundaries, independent per input.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np

from aftc_jsb.errors import AftcError
from aftc_jsb.validate import check_keys, integer, positive, require_keys

if TYPE_CHECKING:
    from _typeshed import DataclassInstance

    _Spec = TypeVar("_Spec", bound=DataclassInstance)

DEFAULT_DT = 1.0 / 120.0
# Phugoid ~0.03 Hz and short period ~0.2-0.3 Hz both inside; well below the ~4.8 Hz (30 rad/s)
# where the learner's 120 Hz interval integrals stop being accurate.
DEFAULT_BAND_HZ: tuple[float, float] = (0.005, 1.5)
DEFAULT_AMPLITUDE: dict[str, float] = {"de": 1.0, "dc": 2.0, "dp": 4.0}
DEFAULT_N_TONES = 32
PHASES = ("schroeder", "random")
SPACINGS = ("log", "linear")
NYQUIST_FRACTION = 0.2  # highest usable frequency: Nyquist / 5
MAX_SCAN_FRAMES = 5_000_000

Band = tuple[float, float]


# --------------------------------------------------------------------------- validation helpers


def _amplitudes(value: Any) -> tuple[float, ...]:
    if isinstance(value, int | float | np.number) or value is None:
        raise AftcError("amplitude must be a sequence with one peak value per input")
    amps = tuple(positive(f"amplitude[{i}]", a) for i, a in enumerate(value))
    if not amps:
        raise AftcError("amplitude is empty: give one peak value per input")
    return amps


def _band(value: Any, label: str) -> Band:
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise AftcError(f"{label} must be a pair (low_hz, high_hz), got {value!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi)) or lo <= 0.0 or hi <= lo:
        raise AftcError(f"{label} = ({lo}, {hi}) must satisfy 0 < low_hz < high_hz")
    return lo, hi


def _bands(value: Any) -> Band | tuple[Band, ...]:
    seq = list(value) if isinstance(value, Sequence | np.ndarray) else None
    if seq is None:
        raise AftcError(f"band_hz must be (low_hz, high_hz) or one such pair per input: {value!r}")
    if seq and all(isinstance(v, Sequence | np.ndarray) for v in seq):
        return tuple(_band(v, f"band_hz[{i}]") for i, v in enumerate(seq))
    return _band(seq, "band_hz")


def _check_dt(dt: float) -> float:
    return positive("dt", dt)


def _check_frames(n_frames: int) -> int:
    if isinstance(n_frames, bool) or int(n_frames) != n_frames or n_frames < 1:
        raise AftcError(f"n_frames = {n_frames} must be a positive integer")
    return int(n_frames)


def _check_seed(seed: Any) -> int:
    return integer("seed", seed, minimum=0)


# --------------------------------------------------------------------------- specs


@dataclass(frozen=True)
class MultisineSpec:
    """Sum of cosines on the record's grid k / T, disjoint lines per input, peak = amplitude."""

    amplitude: tuple[float, ...]
    band_hz: Band | tuple[Band, ...] = DEFAULT_BAND_HZ
    n_tones: int = DEFAULT_N_TONES
    phases: str = "schroeder"
    seed: int = 0
    spacing: str = "log"

    def __post_init__(self) -> None:
        amps = _amplitudes(self.amplitude)
        bands = _bands(self.band_hz)
        if isinstance(bands[0], tuple) and len(bands) != len(amps):
            raise AftcError(
                f"band_hz has {len(bands)} bands for {len(amps)} inputs (amplitude entries)"
            )
        if isinstance(self.n_tones, bool) or int(self.n_tones) != self.n_tones or self.n_tones < 1:
            raise AftcError(f"n_tones = {self.n_tones} must be a positive integer")
        if self.phases not in PHASES:
            raise AftcError(f"phases = {self.phases!r} unknown: use one of {PHASES}")
        if self.spacing not in SPACINGS:
            raise AftcError(f"spacing = {self.spacing!r} unknown: use one of {SPACINGS}")
        object.__setattr__(self, "amplitude", amps)
        object.__setattr__(self, "band_hz", bands)
        object.__setattr__(self, "n_tones", int(self.n_tones))
        object.__setattr__(self, "seed", _check_seed(self.seed))

    @property
    def n_inputs(self) -> int:
        """Number of input channels m."""
        return len(self.amplitude)

    def bands(self) -> tuple[Band, ...]:
        """One (low_hz, high_hz) band per input."""
        if isinstance(self.band_hz[0], tuple):
            return self.band_hz
        return (self.band_hz,) * self.n_inputs

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready dict."""
        return asdict(self)

    @classmethod
    def from_dict(cls, raw: Mapping[str, Any]) -> MultisineSpec:
        """Inverse of :meth:`to_dict`."""
        return _build(cls, raw)


@dataclass(frozen=True)
class PrbsSpec:
    """Seeded random +-amplitude levels switching only every ``bit_time_s`` (whole frames)."""

    amplitude: tuple[float, ...]
    bit_time_s: float = 0.5
    seed: int = 0

    def __post_init__(self) -> None:
        amps = _amplitudes(self.amplitude)
        bit = positive("bit_time_s", self.bit_time_s)
        object.__setattr__(self, "amplitude", amps)
        object.__setattr__(self, "bit_time_s", bit)
        object.__setattr__(self, "seed", _check_seed(self.seed))

    @property
    def n_inputs(self) -> int:
        """Number of input channels m."""
        return len(self.amplitude)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready dict."""
        return asdict(self)

    @classmethod
    def from_dict(cls, raw: Mapping[str, Any]) -> PrbsSpec:
        """Inverse of :meth:`to_dict`."""
        return _build(cls, raw)


SignalSpec = MultisineSpec | PrbsSpec
_KINDS: dict[str, type[SignalSpec]] = {"multisine": MultisineSpec, "prbs": PrbsSpec}


@dataclass(frozen=True)
class ExcitationSpec:
    """A signal spec plus the record it is generated for (duration, frame interval, names)."""

    signal: SignalSpec
    duration_s: float
    dt: float = DEFAULT_DT
    input_names: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not isinstance(self.signal, MultisineSpec | PrbsSpec):
            raise AftcError(f"signal must be a MultisineSpec or PrbsSpec, got {self.signal!r}")
        dur = positive("duration_s", self.duration_s)
        object.__setattr__(self, "duration_s", dur)
        object.__setattr__(self, "dt", _check_dt(self.dt))
        names = tuple(str(n) for n in self.input_names)
        if names and len(names) != self.signal.n_inputs:
            raise AftcError(
                f"input_names has {len(names)} names for {self.signal.n_inputs} amplitudes"
            )
        if len(set(names)) != len(names):
            raise AftcError(f"input_names {names} has duplicates")
        object.__setattr__(self, "input_names", names)
        if self.n_frames < 1:
            raise AftcError(f"duration_s = {dur} is shorter than one frame (dt = {self.dt})")
        validate(self.signal, self.n_frames, self.dt)

    @property
    def kind(self) -> str:
        """'multisine' or 'prbs'."""
        return "multisine" if isinstance(self.signal, MultisineSpec) else "prbs"

    @property
    def n_frames(self) -> int:
        """Frames in the record: round(duration_s / dt)."""
        return int(round(self.duration_s / self.dt))

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready dict (the signal is tagged with its kind)."""
        return {
            "kind": self.kind,
            "signal": self.signal.to_dict(),
            "duration_s": self.duration_s,
            "dt": self.dt,
            "input_names": list(self.input_names),
        }

    @classmethod
    def from_dict(cls, raw: Mapping[str, Any]) -> ExcitationSpec:
        """Inverse of :meth:`to_dict`; AftcError naming a missing or unknown field."""
        if not isinstance(raw, Mapping):
            raise AftcError(f"excitation spec must be a mapping, got {type(raw).__name__}")
        require_keys("excitation spec", raw, ("kind", "signal", "duration_s"))
        kind = raw["kind"]
        if kind not in _KINDS:
            raise AftcError(f"excitation kind {kind!r} unknown: use one of {tuple(_KINDS)}")
        check_keys("excitation spec", raw, ("kind", "signal", "duration_s", "dt", "input_names"))
        signal = _build(_KINDS[kind], raw["signal"])
        return cls(
            signal=signal,
            duration_s=raw["duration_s"],
            dt=raw.get("dt", DEFAULT_DT),
            input_names=tuple(raw.get("input_names", ())),
        )


def _build(cls: type[_Spec], raw: Mapping[str, Any]) -> _Spec:
    if not isinstance(raw, Mapping):
        raise AftcError(f"{cls.__name__} must be a mapping, got {type(raw).__name__}")
    fields = set(cls.__dataclass_fields__)
    extra = set(raw) - fields
    if extra:
        raise AftcError(f"{cls.__name__} has unknown field(s) {sorted(extra)}")
    try:
        return cls(**raw)
    except TypeError as exc:
        raise AftcError(f"{cls.__name__}: {exc}") from None


# --------------------------------------------------------------------------- multisine grid


def _first_line(bands: Sequence[Band], T: float) -> int:
    return max(1, math.ceil(min(b[0] for b in bands) * T - 1e-9))


def _input_lines(bands: Sequence[Band], T: float) -> list[np.ndarray]:
    """Grid indices k (frequency k / T) owned by each input: band lines, interleaved."""
    m = len(bands)
    k0 = _first_line(bands, T)
    out = []
    for i, (lo, hi) in enumerate(bands):
        k_lo = max(1, math.ceil(lo * T - 1e-9))
        k_hi = math.floor(hi * T + 1e-9)
        k = np.arange(k_lo, k_hi + 1)
        out.append(k[(k - k0) % m == i])
    return out


def _has_lines(bands: Sequence[Band], n: np.ndarray, dt: float) -> np.ndarray:
    """For record lengths n (frames), whether every input owns at least one line."""
    T = n * dt
    m = len(bands)
    k0 = np.maximum(1, np.ceil(min(b[0] for b in bands) * T - 1e-9))
    ok = np.ones(n.shape, dtype=bool)
    for i, (lo, hi) in enumerate(bands):
        k_lo = np.maximum(1, np.ceil(lo * T - 1e-9))
        k_hi = np.floor(hi * T + 1e-9)
        first = k_lo + np.mod(k0 + i - k_lo, m)  # first k >= k_lo with (k - k0) % m == i
        ok &= first <= k_hi
    return ok


def min_duration_s(spec: MultisineSpec, dt: float = DEFAULT_DT) -> float:
    """Shortest duration (s) from which this and every longer record give each input a line.

    (Line existence is not monotone in T: a slightly longer record can lose a line that sat on
    a band edge, so this is the end of the last failing length, not the first working one.)
    """
    dt = _check_dt(dt)
    bands = spec.bands()
    m = len(bands)
    # Sufficient for every T above it: each band spans >= m consecutive lines k >= 1.
    t_suff = max(max(m / (hi - lo), (m + 1) / hi) for lo, hi in bands)
    n_suff = int(math.ceil(t_suff / dt)) + 1
    if n_suff > MAX_SCAN_FRAMES:
        return float(n_suff * dt)
    n = np.arange(1, n_suff + 1)
    bad = np.flatnonzero(~_has_lines(bands, n, dt))
    return float((n[bad[-1]] + 1) * dt) if bad.size else float(dt)


def _select(lines: np.ndarray, n_tones: int, spacing: str) -> np.ndarray:
    """At most n_tones of the lines, log- or linearly spaced, strictly increasing."""
    size = lines.size
    if size <= n_tones:
        return lines
    if spacing == "log":
        target = np.geomspace(lines[0], lines[-1], n_tones)
    else:
        target = np.linspace(lines[0], lines[-1], n_tones)
    idx = np.clip(np.searchsorted(lines, target), 0, size - 1)
    lower = np.clip(idx - 1, 0, size - 1)
    idx = np.where(np.abs(lines[lower] - target) < np.abs(lines[idx] - target), lower, idx)
    for j in range(1, n_tones):
        idx[j] = max(idx[j], idx[j - 1] + 1)
    idx[-1] = min(idx[-1], size - 1)
    for j in range(n_tones - 2, -1, -1):
        idx[j] = min(idx[j], idx[j + 1] - 1)
    return lines[idx]


def multisine_lines(spec: MultisineSpec, n_frames: int, dt: float) -> list[np.ndarray]:
    """Frequencies (Hz) of each input's tones for this record (validates the spec first)."""
    validate(spec, n_frames, dt)
    T = n_frames * dt
    lines = _input_lines(spec.bands(), T)
    return [_select(k, spec.n_tones, spec.spacing) / T for k in lines]


def _phases(spec: MultisineSpec, sizes: Sequence[int]) -> list[np.ndarray]:
    if spec.phases == "schroeder":
        out = []
        for K in sizes:
            k = np.arange(1, K + 1)
            out.append(-np.pi * k * (k - 1) / K)
        return out
    rng = np.random.default_rng(spec.seed)
    return [rng.uniform(0.0, 2.0 * np.pi, K) for K in sizes]


def _multisine(spec: MultisineSpec, n_frames: int, dt: float) -> np.ndarray:
    T = n_frames * dt
    lines = [_select(k, spec.n_tones, spec.spacing) for k in _input_lines(spec.bands(), T)]
    phases = _phases(spec, [k.size for k in lines])
    t_idx = np.arange(n_frames)
    U = np.empty((n_frames, spec.n_inputs))
    for i, (k, ph) in enumerate(zip(lines, phases, strict=True)):
        cyc = np.mod(np.outer(t_idx, k), n_frames) / n_frames  # exact phase on the grid
        s = np.cos(2.0 * np.pi * cyc + ph).sum(axis=1)
        U[:, i] = s * (spec.amplitude[i] / np.max(np.abs(s)))
    return U


def _bit_frames(spec: PrbsSpec, dt: float) -> int:
    return max(1, int(round(spec.bit_time_s / dt)))


def _prbs(spec: PrbsSpec, n_frames: int, dt: float) -> np.ndarray:
    nb = _bit_frames(spec, dt)
    n_bits = -(-n_frames // nb)
    rng = np.random.default_rng(spec.seed)
    levels = np.where(rng.integers(0, 2, size=(n_bits, spec.n_inputs)) == 1, 1.0, -1.0)
    return np.repeat(levels, nb, axis=0)[:n_frames] * np.asarray(spec.amplitude)


# --------------------------------------------------------------------------- public API


def validate(spec: SignalSpec, n_frames: int, dt: float) -> None:
    """AftcError (naming the field) unless ``spec`` can be generated for this record."""
    n_frames = _check_frames(n_frames)
    dt = _check_dt(dt)
    f_max = NYQUIST_FRACTION * 0.5 / dt
    if isinstance(spec, MultisineSpec):
        for i, (_, hi) in enumerate(spec.bands()):
            if hi > f_max:
                raise AftcError(
                    f"band_hz[{i}] upper edge {hi} Hz is above Nyquist/5 = {f_max:g} Hz "
                    f"for dt = {dt:g} s"
                )
        if not _has_lines(spec.bands(), np.array([n_frames]), dt)[0]:
            need = min_duration_s(spec, dt)
            raise AftcError(
                f"band_hz {spec.band_hz} holds no grid line k/T for every input with "
                f"T = {n_frames * dt:g} s: need duration_s >= {need:g}"
            )
    elif isinstance(spec, PrbsSpec):
        if 1.0 / spec.bit_time_s > f_max:
            raise AftcError(
                f"bit_time_s = {spec.bit_time_s} switches above Nyquist/5 = {f_max:g} Hz: "
                f"use bit_time_s >= {1.0 / f_max:g}"
            )
        if n_frames < 2 * _bit_frames(spec, dt):
            raise AftcError(
                f"bit_time_s = {spec.bit_time_s} leaves fewer than 2 bits in "
                f"{n_frames * dt:g} s: need duration_s >= {2 * spec.bit_time_s:g}"
            )
    else:
        raise AftcError(f"unknown excitation spec {type(spec).__name__}")


def generate(
    spec: SignalSpec | ExcitationSpec, n_frames: int | None = None, dt: float | None = None
) -> np.ndarray:
    """Input deviations (n_frames, m) in paper units; deterministic for a seed.

    With an ExcitationSpec, ``n_frames`` and ``dt`` default to the spec's own record.
    """
    if isinstance(spec, ExcitationSpec):
        n_frames = spec.n_frames if n_frames is None else n_frames
        dt = spec.dt if dt is None else dt
        spec = spec.signal
    if n_frames is None or dt is None:
        raise AftcError("n_frames and dt are required for a bare MultisineSpec/PrbsSpec")
    validate(spec, n_frames, dt)
    if isinstance(spec, MultisineSpec):
        return _multisine(spec, int(n_frames), float(dt))
    return _prbs(spec, int(n_frames), float(dt))


def default_excitation(
    input_names: Sequence[str], duration_s: float, seed: int = 0, dt: float = DEFAULT_DT
) -> ExcitationSpec:
    """Our approach defaults: 0.005-1.5 Hz Schroeder multisine, de 1 deg, dc 2 deg, dp 4 %."""
    names = tuple(input_names)
    unknown = [n for n in names if n not in DEFAULT_AMPLITUDE]
    if not names or unknown:
        raise AftcError(
            f"no default amplitude for input(s) {unknown or names}: "
            f"known inputs are {tuple(DEFAULT_AMPLITUDE)}"
        )
    signal = MultisineSpec(
        amplitude=tuple(DEFAULT_AMPLITUDE[n] for n in names),
        band_hz=DEFAULT_BAND_HZ,
        n_tones=DEFAULT_N_TONES,
        phases="schroeder",
        seed=seed,
    )
    return ExcitationSpec(signal=signal, duration_s=duration_s, dt=dt, input_names=names)


def excitation_report(
    U: np.ndarray,
    dt: float,
    input_names: Sequence[str] | None = None,
    rel_floor: float = 1e-3,
) -> dict[str, dict[str, float]]:
    """Per input: RMS, peak, mean, and the band covered (FFT lines >= rel_floor x the largest)."""
    U = np.asarray(U, dtype=float)
    if U.ndim != 2 or U.shape[0] < 2:
        raise AftcError(f"U must be (n_frames >= 2, m), got shape {U.shape}")
    if not np.all(np.isfinite(U)):
        row = int(np.flatnonzero(~np.isfinite(U).all(axis=1))[0])
        raise AftcError(f"U has NaN/inf at row {row}")
    dt = _check_dt(dt)
    names = list(input_names) if input_names is not None else [f"u{i}" for i in range(U.shape[1])]
    if len(names) != U.shape[1]:
        raise AftcError(f"input_names has {len(names)} names for {U.shape[1]} columns of U")
    freqs = np.fft.rfftfreq(U.shape[0], dt)
    return {name: _channel_report(U[:, i], freqs, rel_floor) for i, name in enumerate(names)}


def _channel_report(u: np.ndarray, freqs: np.ndarray, rel_floor: float) -> dict[str, float]:
    power = np.abs(np.fft.rfft(u - u.mean())) ** 2
    power[0] = 0.0
    top = power.max()
    lines = np.flatnonzero(power >= rel_floor * top) if top > 0.0 else np.array([], dtype=int)
    lo = float(freqs[lines[0]]) if lines.size else 0.0
    hi = float(freqs[lines[-1]]) if lines.size else 0.0
    return {
        "rms": float(np.sqrt(np.mean(u**2))),
        "peak": float(np.max(np.abs(u))),
        "mean": float(u.mean()),
        "band_low_hz": lo,
        "band_high_hz": hi,
        "n_lines": int(lines.size),
    }
