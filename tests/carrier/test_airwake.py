"""The carrier air wake (MIL-F-8785C 3.7.4): spectra, closed forms, tables, switches, frames."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numba import njit
from scipy.signal import welch

from aftc_jsb.carrier import airwake as aw
from aftc_jsb.errors import AftcError

WOD = 40.0  # ft/s wind over deck
V = 220.0  # ft/s true airspeed
X_HOLD = -1200.0  # ft (1200 ft aft of the centre of pitch): sigma_u4 and tau_u4 both large


@njit(cache=True)
def _run(X, V_fps, wod, dt, flags, noise, theta, omega, phase, state):
    """Drive airwake_step with X held (or X[k] per frame when X has n entries)."""
    n = noise.shape[0]
    y = np.empty((n, 3))
    out = np.zeros(3)
    for k in range(n):
        x = X[k] if X.shape[0] == n else X[0]
        at, deck_pitch = (x, V_fps, wod), (theta, omega, phase)
        aw.airwake_step(at, deck_pitch, k * dt, dt, noise[k], flags, state, out)
        y[k, 0] = out[0]
        y[k, 1] = out[1]
        y[k, 2] = out[2]
    return y


def run(flags, n, dt, seed=7, X=X_HOLD, V_fps=V, wod=WOD, ship=(0.0, 0.6, 0.3), state=None):
    """(n, 3) outputs; the state starts at zeros unless given."""
    noise = aw.airwake_noise(aw.AirwakeSettings(), n, seed)
    st = np.zeros(aw.AW_STATE_SIZE) if state is None else state.copy()
    xs = np.atleast_1d(np.asarray(X, dtype=float))
    return _run(xs, V_fps, wod, dt, flags, noise, *ship, st)


def first_order_psd(f, sigma, tau):
    """One-sided PSD per Hz of a first-order process: sigma^2 4 tau / (1 + (tau w)^2)."""
    return sigma**2 * 4.0 * tau / (1.0 + (tau * 2.0 * math.pi * f) ** 2)


def band_ratios(x, dt, model, f_lo, f_hi, n_bands=6):
    """Welch PSD over the model, averaged in log-spaced bands of [f_lo, f_hi]."""
    f, p = welch(x, fs=1.0 / dt, nperseg=8192)
    edges = np.geomspace(f_lo, f_hi, n_bands + 1)
    bands = [(f >= a) & (f < b) for a, b in zip(edges[:-1], edges[1:], strict=True)]
    return np.array([np.mean(p[s] / model(f[s])) for s in bands])


def assert_spectrum(x, dt, model, wrong, f_lo, f_hi, tol=0.1):
    """Every band within tol of the model; the wrong model misses by over 3 tol somewhere."""
    r = band_ratios(x, dt, model, f_lo, f_hi)
    assert np.all(np.abs(r - 1.0) < tol), r
    assert np.max(np.abs(band_ratios(x, dt, wrong, f_lo, f_hi) - 1.0)) > 3 * tol


# --- spectra (X held at X_HOLD; the variance tolerance is over 3 standard errors) ---------
@pytest.mark.parametrize(
    ("col", "sigma", "L"), [(0, aw.SIGMA_U1, aw.U1_L), (2, aw.SIGMA_W1, aw.W1_L)]
)
def test_free_air_first_order_variance_and_psd(col, sigma, L):
    dt, n = 0.02, 600_000
    st = aw.airwake_initial_state(aw.AirwakeSettings(), X_HOLD, V, WOD, 3)
    x = run(aw.AW_FREE_AIR, n, dt, state=st)[:, col]
    assert x.var() == pytest.approx(sigma**2, rel=0.03)
    tau = L / V
    fc = 1.0 / (2.0 * math.pi * tau)
    model = lambda f: first_order_psd(f, sigma, tau)  # noqa: E731
    wrong = lambda f: first_order_psd(f, sigma, 2 * tau)  # noqa: E731  (tau doubled)
    assert_spectrum(x, dt, model, wrong, fc / 5, fc * 5)


def test_free_air_v_matches_the_spec_spectrum():
    dt, n = 0.05, 1_500_000
    st = aw.airwake_initial_state(aw.AirwakeSettings(), X_HOLD, V, WOD, 4)
    v = run(aw.AW_FREE_AIR, n, dt, state=st)[:, 1]
    assert v.var() == pytest.approx(aw.SIGMA_V1**2, rel=0.04)
    model = lambda f: 2 * math.pi * aw.free_air_psd("v", 2 * math.pi * f, V)  # noqa: E731
    slow = lambda f: 2 * math.pi * aw.free_air_psd("v", 2 * math.pi * f, V / 2)  # noqa: E731
    assert_spectrum(v, dt, model, slow, 0.01, 1.0)


def test_v1_spec_variance_is_its_spectrum_integral():
    om = np.linspace(0.0, 400.0, 2_000_001)
    phi = aw.free_air_psd("v", om, V)
    assert np.trapezoid(phi, om) == pytest.approx(aw.SIGMA_V1**2, rel=2e-3)
    assert pytest.approx(math.sqrt(math.pi)) == aw.SIGMA_U1
    assert pytest.approx(4.2415, abs=1e-4) == aw.SIGMA_V1


@pytest.mark.slow
@pytest.mark.parametrize(("white", "k"), [(True, 1.0), (False, 0.5)])
def test_burble_u4_variance_and_psd(white, k):
    """u4: sigma(X), tau(X) from Figure 13; the spec's Input halves the variance."""
    dt, n = 0.02, 1_500_000
    flags = aw.AW_BURBLE | (aw.AW_BURBLE_WHITE if white else 0)
    u = run(flags, n, dt)[3000:, 0]
    sigma = float(aw.burble_sigma(X_HOLD, WOD))
    tau = float(aw.burble_time_constant(X_HOLD))
    assert sigma > 1.0 and tau > 0.9
    assert u.var() == pytest.approx(k * sigma**2, rel=0.03)
    fc = 1.0 / (2.0 * math.pi * tau)
    model = lambda f: k * first_order_psd(f, sigma, tau)  # noqa: E731
    wrong = lambda f: k * first_order_psd(f, sigma, 2 * tau)  # noqa: E731
    assert_spectrum(u, dt, model, wrong, fc / 5, fc * 5)


@pytest.mark.slow
def test_burble_v4_w4_variance_and_psd():
    dt, n = 0.05, 1_500_000
    y = run(aw.AW_BURBLE | aw.AW_BURBLE_WHITE, n, dt)[2000:]
    sigma, tau = aw.VW4_SIGMA_RATIO * WOD, aw.VW4_TAU
    fc = 1.0 / (2.0 * math.pi * tau)
    model = lambda f: first_order_psd(f, sigma, tau)  # noqa: E731
    wrong = lambda f: first_order_psd(f, sigma, 2 * tau)  # noqa: E731
    for col in (1, 2):
        assert y[:, col].var() == pytest.approx(sigma**2, rel=0.04)
        assert_spectrum(y[:, col], dt, model, wrong, fc / 4, fc * 5)
    assert abs(np.corrcoef(y[:, 1], y[:, 2])[0, 1]) < 0.05  # independent inputs


# --- deterministic parts ---------------------------------------------------------------------
def test_periodic_equals_the_spec_closed_form_along_an_approach():
    dt, n, X0 = 0.01, 2000, -2400.0
    theta, omega, P = 0.02, 0.5, 1.1
    t = np.arange(n) * dt
    X = X0 + (V - WOD) * t
    y = run(aw.AW_PERIODIC, n, dt, X=X, ship=(theta, omega, P))
    C = np.cos(omega * (t * (1 + (V - WOD) / (0.85 * WOD)) + X0 / (0.85 * WOD)) + P)
    u3 = np.where(X >= -2236.0, theta * WOD * (2.22 + 0.0009 * X) * C, 0.0)
    w3 = np.where(X >= -2536.0, theta * WOD * (4.98 + 0.0018 * X) * C, 0.0)
    np.testing.assert_allclose(y[:, 0], u3, atol=1e-9)
    np.testing.assert_allclose(y[:, 2], w3, atol=1e-9)
    assert np.all(y[:, 1] == 0.0)
    assert y[0, 0] == 0.0 and y[0, 2] != 0.0 and y[-1, 0] != 0.0  # crosses the u cut-off
    ru, rw = aw.periodic_wake([-2300.0, -2600.0], WOD, 0.0, theta, omega, P)
    assert ru[0] == 0.0 and rw[0] != 0.0 and ru[1] == 0.0 and rw[1] == 0.0


def test_steady_wake_matches_the_digitised_figure_12():
    u2, w2 = aw.steady_wake(aw.FIG12_X, WOD)
    np.testing.assert_allclose(u2, WOD * aw.FIG12_U)
    _, w2 = aw.steady_wake(aw.FIG12_WX, WOD)
    np.testing.assert_allclose(w2, WOD * aw.FIG12_W)
    # the figure's landmarks: no wake far aft, the upwash peak, the headwind deficit peak
    u, w = aw.steady_wake([-2800.0, -2191.0, -412.0, -100.0], 1.0)
    np.testing.assert_allclose(u, [0.0, 0.0, 0.148, 0.0])
    np.testing.assert_allclose(w[:2], [0.0, -0.086])
    assert w.min() >= -0.09 and u.max() <= 0.15
    # outside the figure the end values are held
    u, w = aw.steady_wake([-9000.0, 9000.0], WOD)
    np.testing.assert_allclose(u, [0.0, 0.0])
    np.testing.assert_allclose(w, [0.0, -0.006 * WOD])
    assert aw.burble_time_constant(-9000.0) == pytest.approx(1.029)
    assert aw.burble_sigma(-9000.0, WOD) == 0.0 and aw.burble_sigma(9000.0, WOD) == 0.0
    y = run(aw.AW_STEADY, 1, 0.01, X=-500.0)
    u2, w2 = aw.steady_wake(-500.0, WOD)
    np.testing.assert_allclose(y[0], [u2, 0.0, w2])


# --- seeds and switches -------------------------------------------------------------------
def test_same_seed_same_noise_and_outputs():
    s = aw.AirwakeSettings()
    np.testing.assert_array_equal(aw.airwake_noise(s, 50, 3), aw.airwake_noise(s, 50, 3))
    assert not np.array_equal(aw.airwake_noise(s, 50, 3), aw.airwake_noise(s, 50, 4))
    all_on = s.flags()
    np.testing.assert_array_equal(run(all_on, 400, 0.01, seed=5), run(all_on, 400, 0.01, seed=5))
    assert not np.array_equal(run(all_on, 400, 0.01, seed=5), run(all_on, 400, 0.01, seed=6))


@pytest.mark.parametrize("bit", [aw.AW_FREE_AIR, aw.AW_BURBLE, aw.AW_PERIODIC, aw.AW_STEADY])
def test_switching_off_removes_exactly_its_contribution(bit):
    full = aw.AW_FREE_AIR | aw.AW_BURBLE | aw.AW_PERIODIC | aw.AW_STEADY
    X = np.linspace(-2500.0, -300.0, 2000)
    both = run(full, 2000, 0.01, X=X, ship=(0.02, 0.6, 0.4))
    without = run(full & ~bit, 2000, 0.01, X=X, ship=(0.02, 0.6, 0.4))
    alone = run(bit, 2000, 0.01, X=X, ship=(0.02, 0.6, 0.4))
    np.testing.assert_allclose(both - without, alone, atol=1e-10)
    assert np.abs(alone).max() > 0.1


def test_settings_flags_and_active():
    s = aw.AirwakeSettings()
    assert s.flags() == 15 and s.active
    off = aw.AirwakeSettings(free_air=False, burble=False, periodic=False, steady=False)
    assert off.flags() == 0 and not off.active
    assert aw.AirwakeSettings(burble_input="white").flags() == 15 | aw.AW_BURBLE_WHITE
    assert aw.AirwakeSettings(seed=4).to_dict()["seed"] == 4


# --- frames ---------------------------------------------------------------------------------
def test_wind_ned_rotation():
    assert aw.wind_ned(3.0, 1.0, 2.0, 0.0) == pytest.approx((3.0, 1.0, 2.0))
    assert aw.wind_ned(3.0, 1.0, 2.0, math.pi / 2) == pytest.approx((-1.0, 3.0, 2.0))
    n, e, d = aw.wind_ned(10.0, 0.0, -1.0, math.radians(30.0))
    assert (n, e, d) == pytest.approx((10 * math.cos(math.pi / 6), 5.0, -1.0))


# --- parsing ---------------------------------------------------------------------------------
def test_parse_airwake_accepts_and_refuses():
    s = aw.parse_airwake({"burble": False, "seed": 9, "burble_input": "white"}, "carrier.airwake")
    assert s == aw.AirwakeSettings(burble=False, seed=9, burble_input="white")
    with pytest.raises(AftcError, match=r"carrier\.airwake.*sigma_u"):
        aw.parse_airwake({"sigma_u": 1.0}, "carrier.airwake")
    with pytest.raises(AftcError, match=r"carrier\.airwake\.steady"):
        aw.parse_airwake({"steady": 1}, "carrier.airwake")
    with pytest.raises(AftcError, match=r"carrier\.airwake\.seed"):
        aw.parse_airwake({"seed": "3"}, "carrier.airwake")
    with pytest.raises(AftcError, match=r"carrier\.airwake\.burble_input"):
        aw.parse_airwake({"burble_input": "pink"}, "carrier.airwake")


def test_draw_phase_is_reproducible_and_in_range():
    assert aw.draw_phase(1) == aw.draw_phase(1) != aw.draw_phase(2)
    assert 0.0 <= aw.draw_phase(5) < 2 * math.pi
