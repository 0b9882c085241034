"""Time and frequency responses of shapers against second methods (quadrature, interpolation)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from dzvload.shapers import SHAPERS, cascade, design, from_impulses, from_params, identity

W0, W1 = 5.94, 12.58


def _signal(seed: int = 0, n: int = 60, t_end: float = 3.0, uniform: bool = True):
    rng = np.random.default_rng(seed)
    if uniform:
        t = np.linspace(0.0, t_end, n)
    else:
        t = np.sort(np.concatenate([[0.0, t_end], rng.uniform(0, t_end, n - 2)]))
    u = np.cumsum(rng.normal(size=n))
    return t, u


def _interp(t, u):
    return lambda x: np.interp(x, t, u, left=u[0])  # at rest at u[0] before t[0]


def _distributed_by_quadrature(f, ufun, tk, brk):
    """A u(t) + c * integral_{alpha T}^{T} u(t - eta) d eta by adaptive quadrature."""
    c = f.B / f.L
    lo, hi = f.alpha * f.T, f.T
    pts = [tk - b for b in brk if lo < tk - b < hi]
    val, _ = quad(lambda eta: ufun(tk - eta), lo, hi, points=pts or None, limit=400, epsabs=1e-13, epsrel=1e-13)
    return f.A * ufun(tk) + c * val


@pytest.mark.parametrize("alpha", [0.0, 0.25, 0.7])
@pytest.mark.parametrize("uniform", [True, False])
def test_apply_distributed_matches_quadrature(alpha, uniform):
    # T = 0.812... s is no multiple of the step: the delays fall between samples
    t, u = _signal(1, uniform=uniform)
    s = design("dzv", W0, 0.1, alpha=alpha)
    y = s.apply(t, u)
    ufun = _interp(t, u)
    ref = [_distributed_by_quadrature(s.factors[0], ufun, tk, t) for tk in t]
    assert np.allclose(y, ref, rtol=0, atol=1e-10)


@pytest.mark.parametrize("kind", ["zv", "zvd", "zvdd", "ei", "ei2", "ei3"])
def test_apply_lumped_matches_interpolation(kind):
    t, u = _signal(2, uniform=False)
    s = design(kind, W0, 0.07)
    ufun = _interp(t, u)
    ref = sum(a * ufun(t - d) for a, d in zip(s.impulses["amplitudes"], s.impulses["times"]))
    assert np.allclose(s.apply(t, u), ref, rtol=0, atol=1e-12)


def test_apply_cascade_matches_nested_quadrature():
    # two distributed delays in series: terms up to 1/s^2, checked by nested quadrature
    t, u = _signal(3, n=40, t_end=2.5)
    s1, s2 = design("dzv", W0, 0.1), design("dzv", W1, 0.05, alpha=0.0)
    y = cascade(s1, s2).apply(t, u)
    ufun = _interp(t, u)
    f1, f2 = s1.factors[0], s2.factors[0]

    def w(x: float) -> float:  # S2 u at any time
        return _distributed_by_quadrature(f2, ufun, x, t)

    # kinks of w: at the samples shifted by the delays of S2
    kinks = np.concatenate([t + d for d in (0.0, f2.alpha * f2.T, f2.T)])
    for k in (0, 7, 19, 33, 39):
        c = f1.B / f1.L
        lo, hi = f1.alpha * f1.T, f1.T
        pts = [t[k] - x for x in kinks if lo < t[k] - x < hi]
        val, _ = quad(lambda eta, k=k: w(t[k] - eta), lo, hi, points=pts or None, limit=400, epsabs=1e-12)
        ref = f1.A * w(t[k]) + c * val
        assert y[k] == pytest.approx(ref, abs=1e-9)


def test_apply_keeps_constants_and_batches():
    t = np.linspace(0, 2, 201)
    s = cascade(design("dzv", W0, 0.1), design("zvd", W1, 0.05))
    assert np.allclose(s.apply(t, np.full(t.size, 3.5)), 3.5, atol=1e-12)
    _, u1 = _signal(4, n=201)
    _, u2 = _signal(5, n=201)
    both = s.apply(t, np.stack([u1, u2]))
    assert np.array_equal(both[0], s.apply(t, u1)) and np.array_equal(both[1], s.apply(t, u2))
    assert np.array_equal(identity().apply(t, u1), u1)


def test_step_closed_forms():
    # ZV: A, then 1 after T; D^alpha ZV: A, ramp of slope (1-A)/((1-alpha)T) on [alpha T, T], then 1
    zv = design("zv", W0, 0.1)
    (A, _), (_, T) = zv.impulses["amplitudes"], zv.impulses["times"]
    t = np.array([-0.1, 0.0, 0.5 * T, T - 1e-9, T, 2 * T])
    assert np.allclose(zv.step(t), [0, A, A, A, 1, 1], atol=1e-15)
    d = design("dzv", W0, 0.1, alpha=0.25)
    f = d.factors[0]
    t = np.linspace(-0.2, 1.2, 141)
    ref = np.where(t < 0, 0.0, f.A + f.B * np.clip((t - 0.25 * f.T) / (0.75 * f.T), 0.0, 1.0))
    assert np.allclose(d.step(t), ref, atol=1e-14)


@pytest.mark.parametrize("name", sorted(SHAPERS))
def test_step_of_every_nonnegative_shaper_is_monotone(name):
    s = cascade(design(name, W0, 0.1), design("dzv", W1, 0.03))
    assert s.is_nonnegative
    y = s.step(np.linspace(-0.1, s.duration + 0.5, 4001))
    assert np.all(np.diff(y) >= -1e-14)
    assert y[0] == 0 and y[-1] == pytest.approx(1.0, abs=1e-15)


def test_impulse_response_integrates_to_one():
    s = cascade(design("dzv", W0, 0.1), design("dzv", W1, 0.05, alpha=0.5))
    brk = sorted({d for _, d, _ in s.terms})
    total, _ = quad(s.impulse, 0, s.duration, points=brk, limit=200, epsabs=1e-13)
    assert total + sum(s.impulses["amplitudes"]) == pytest.approx(1.0, abs=1e-11)


@pytest.mark.parametrize("w", [0.7, W0, 23.0])
def test_freqresp_matches_fourier_integral(w):
    s = cascade(design("dzv", W0, 0.1), design("ei", W1, 0.05))
    brk = sorted({d for _, d, _ in s.terms})
    re, _ = quad(lambda x: s.impulse(x) * math.cos(w * x), 0, s.duration, points=brk, limit=400, epsabs=1e-13)
    im, _ = quad(lambda x: -s.impulse(x) * math.sin(w * x), 0, s.duration, points=brk, limit=400, epsabs=1e-13)
    lumped = sum(a * np.exp(-1j * w * d) for a, d in zip(s.impulses["amplitudes"], s.impulses["times"]))
    assert s.freqresp(w) == pytest.approx(lumped + complex(re, im), abs=1e-10)


def test_freqresp_is_stable_near_zero():
    s = design("dzv", W0, 0.1, alpha=0.25)
    f = s.factors[0]
    mean_delay = f.B * (1 + 0.25) * f.T / 2  # first moment of the kernel
    for w in (1e-300, 1e-12, 1e-8, 1e-5):
        val = complex(s.freqresp(w))
        assert abs(val - (1 - 1j * w * mean_delay)) <= 1e-15 + (w * f.T) ** 2  # next Taylor term
    assert s.freqresp(0.0) == 1.0


@settings(max_examples=25, deadline=None)
@given(
    amps=st.lists(st.floats(0.01, 1.0), min_size=1, max_size=5),
    gaps=st.lists(st.floats(0.003, 0.4), min_size=5, max_size=5),
    seed=st.integers(0, 10),
)
def test_property_apply_impulses_any_delays(amps, gaps, seed):
    times = np.concatenate([[0.0], np.cumsum(gaps)])[: len(amps)]
    amps = np.asarray(amps) / np.sum(amps)
    s = from_impulses(amps, times)
    t, u = _signal(seed, n=50, t_end=2.0, uniform=seed % 2 == 0)
    ufun = _interp(t, u)
    ref = sum(a * ufun(t - d) for a, d in zip(amps, times))
    assert np.allclose(s.apply(t, u), ref, atol=1e-12)


@settings(max_examples=15, deadline=None)
@given(A=st.floats(0.0, 1.0), T=st.floats(0.05, 2.0), alpha=st.floats(0.0, 0.999))
def test_property_apply_distributed_any_parameters(A, T, alpha):
    t, u = _signal(7, n=30, t_end=2.0, uniform=False)
    s = from_params(A, T, alpha)
    ufun = _interp(t, u)
    ref = [_distributed_by_quadrature(s.factors[0], ufun, tk, t) for tk in t]
    assert np.allclose(s.apply(t, u), ref, atol=1e-9 * max(1.0, 1.0 / ((1 - alpha) * T)))
