"""Free paths and transmittance from Python, checked against closed forms with scipy.

Each KS test runs at a fixed seed with false-alarm rate 1e-3."""

import numpy as np
import pytest
from scipy import stats

import kiri

ALPHA = 1e-3
TAU = 2.0

# A homogeneous medium far larger than the free paths: no flight escapes.
MEDIUM = {
    "box_min": [-500.0, -500.0, -500.0],
    "box_max": [500.0, 500.0, 500.0],
    "density": {"type": "constant", "value": TAU},
    "albedo": 0.5,
}


def survival(model, t, a=2.0):
    """Survival T(t) of a flight that starts at a real scattering event (age 0)."""
    x = TAU * t
    if model == "exponential":
        return np.exp(-x)
    if model == "gamma2":  # σ = τ²s/(τs + 1): ∫σ = τt − ln(1 + τt)
        return (1.0 + x) * np.exp(-x)
    if model == "davis":  # σ = τ/(1 + τs/a): ∫σ = a ln(1 + τt/a)
        return (1.0 + x / a) ** (-a)
    raise ValueError(model)


@pytest.mark.parametrize("model", ["exponential", "gamma2", "davis"])
@pytest.mark.parametrize("majorant", ["global", "grid-a", "grid-age", "auto"])
def test_free_paths_follow_the_law(model, majorant):
    medium = {**MEDIUM, "model": {"type": model}, "majorant": {"structure": majorant}}
    t, counters = kiri.sample_free_paths(medium, 20_000, origin=(0, 0, 0), direction=(0.3, -0.2, 1.0), seed=11)
    assert t.dtype == np.float32 and t.shape == (20_000,)
    assert np.isfinite(t).all(), "no flight escapes the large box"
    assert counters["majorant_violations"] == 0 and counters["flights"] == 20_000
    p = stats.kstest(t.astype(np.float64), lambda x: 1.0 - survival(model, x)).pvalue
    assert p > ALPHA, f"KS p = {p:.2e}"


def test_a_wrong_law_is_detected():
    medium = {**MEDIUM, "model": {"type": "gamma2"}}
    t, _ = kiri.sample_free_paths(medium, 20_000, origin=(0, 0, 0), seed=11)
    assert stats.kstest(t.astype(np.float64), lambda x: 1.0 - survival("exponential", x)).pvalue < ALPHA


def test_the_same_seed_gives_the_same_paths():
    medium = {**MEDIUM, "model": {"type": "gamma2"}}
    a, _ = kiri.sample_free_paths(medium, 1000, seed=3)
    b, _ = kiri.sample_free_paths(medium, 1000, seed=3)
    c, _ = kiri.sample_free_paths(medium, 1000, seed=4)
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_an_escape_is_infinite():
    thin = {"box_min": [0, 0, 0], "box_max": [1, 1, 1], "albedo": 0.5, "density": {"type": "constant", "value": 0.5}}
    thin["model"] = {"type": "gamma2"}
    t, _ = kiri.sample_free_paths(thin, 5000, origin=(0.5, 0.5, 0.0), direction=(0, 0, 1))
    escaped = np.isinf(t).mean()
    expected = survival("gamma2", 0.5 / TAU)  # survival across the unit box at τ = 0.5
    assert abs(escaped - expected) < 4 * np.sqrt(expected * (1 - expected) / 5000)


@pytest.mark.parametrize("model", ["exponential", "gamma2"])
def test_ratio_tracked_transmittance_is_unbiased(model):
    medium = {**MEDIUM, "model": {"type": model}, "majorant": {"structure": "global"}}
    n = 400
    origins = np.zeros((n, 3))
    directions = np.tile([0.0, 0.0, 1.0], (n, 1))
    t_max = np.linspace(0.05, 2.0, n)
    est, counters = kiri.transmittance(medium, origins, directions, t_max, estimates=64, seed=5)
    assert est.shape == (n,) and counters["transmittance_calls"] == n * 64
    exact = survival(model, t_max)
    # Each estimate lies in [0, 1]: the mean of 64 has a standard error of at most 1/16.
    z = (est.mean() - exact.mean()) / (0.5 / np.sqrt(64 * n))
    assert abs(z) < 4.0, f"z = {z:.2f}"
