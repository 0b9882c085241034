"""D^alpha ZV shapers (Eq. 1, 2, 6): exact zero placement, paper values, limits, branches."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dzvload.errors import InputError
from dzvload.shapers import dazv, dazv_normalised, design, design_graph, from_params, lumped

W0 = 5.94


def _pole(omega: float, zeta: float) -> complex:
    return complex(-zeta * omega, omega * math.sqrt(1 - zeta**2))


def _G(sigma: complex, alpha: float) -> complex:
    """Eq. 6 delay at s = sigma / T, written out directly (no library code)."""
    if alpha == 1:
        return np.exp(-sigma)
    return (np.exp(-alpha * sigma) - np.exp(-sigma)) / ((1 - alpha) * sigma)


def test_paper_gain_eq18():
    # Eq. 18: A = 0.4254 for zeta = 0.1, alpha = 0.25 (A depends on zeta and alpha only)
    A, T = dazv(W0, 0.1, 0.25)
    assert round(A, 4) == 0.4254
    A2, T2 = dazv(12.58, 0.1, 0.25)
    assert A2 == A and T2 * 12.58 == pytest.approx(T * W0, rel=1e-14)


def test_limits_at_zero_damping():
    # Fig. 1 / section 2: zeta = 0 gives A = 0.5, T w0 = pi for ZV and A = 0, T w0 = 2 pi for DZV
    A, B, tau = dazv_normalised(0.0, 1.0)
    assert (A, B) == (0.5, 0.5) and tau == pytest.approx(math.pi, rel=1e-15)
    A, B, tau = dazv_normalised(0.0, 0.0)
    assert (A, B) == (0.0, 1.0) and tau == pytest.approx(2 * math.pi, rel=1e-15)


@pytest.mark.parametrize("alpha", [0.1, 0.25, 0.5, 0.75, 0.9])
def test_undamped_closed_form(alpha):
    # at zeta = 0: G(j tau) = exp(-j (1+alpha) tau/2) * 2 sin((1-alpha) tau/2) / ((1-alpha) tau),
    # real negative first at tau = 2 pi / (1 + alpha), so A = |G| / (1 + |G|)
    tau = 2 * math.pi / (1 + alpha)
    g = 2 * math.sin((1 - alpha) * tau / 2) / ((1 - alpha) * tau)
    A, B, t = dazv_normalised(0.0, alpha)
    assert t == pytest.approx(tau, rel=1e-14)
    assert A == pytest.approx(g / (1 + g), rel=1e-13)


@pytest.mark.parametrize("zeta", [0.0, 0.05, 0.1, 0.5, 0.9, 0.999])
def test_alpha_one_is_exactly_zv(zeta):
    A, T = dazv(W0, zeta, 1.0)
    (a1, a2), (t1, t2) = lumped.zv(W0, zeta)
    assert A == pytest.approx(a1, rel=1e-13) and T == pytest.approx(t2, rel=1e-13)
    s = design("dzv", W0, zeta, alpha=1.0)
    assert s.impulses["amplitudes"] == pytest.approx([a1, a2], rel=1e-12)


@pytest.mark.parametrize("zeta", [0.0, 0.1, 0.6])
def test_alpha_to_one_is_continuous(zeta):
    A1, T1 = dazv(W0, zeta, 1.0)
    for eps in (1e-3, 1e-5):
        A, T = dazv(W0, zeta, 1.0 - eps)
        assert A == pytest.approx(A1, abs=2 * eps) and T == pytest.approx(T1, rel=2 * eps)
    s = design("dzv", W0, zeta, alpha=1.0 - 1e-5)
    assert abs(s.evaluate(_pole(W0, zeta))) < 1e-10


ZETAS = [0.0, 1e-6, 0.01, 0.1, 0.3, 0.5, 0.7, 0.9, 0.99, 0.9999]
ALPHAS = [0.0, 0.1, 0.25, 0.5, 0.75, 0.9, 0.999999, 1.0]


@pytest.mark.parametrize("alpha", ALPHAS)
def test_zero_placement_residual_grid(alpha):
    for zeta in ZETAS:
        A, B, tau = dazv_normalised(zeta, alpha)
        assert 0.0 <= A <= 1.0 and B == pytest.approx(1 - A, abs=1e-15)
        sigma = tau * complex(-zeta, math.sqrt(1 - zeta**2))
        assert abs(A + B * _G(sigma, alpha)) <= 1e-10, (zeta, alpha)
        # the same through the Shaper object at the physical pole
        s = design("dzv", W0, zeta, alpha=alpha)
        assert abs(s.evaluate(_pole(W0, zeta))) <= 1e-10


@pytest.mark.parametrize("alpha", [0.0, 0.25, 0.5, 0.75, 1.0])
def test_placed_zero_is_the_dominant_one(alpha):
    # the zero on the pole is the first zero found by the independent zero search
    for zeta in [0.0, 0.02, 0.1, 0.4, 0.8, 0.95]:
        s = design("dzv", W0, zeta, alpha=alpha)
        first = s.zeros(1)[0]
        assert first == pytest.approx(_pole(W0, zeta), rel=1e-9, abs=1e-9)
        mode = s.cancelled_mode()
        assert mode.omega == pytest.approx(W0, rel=1e-9) and mode.zeta == pytest.approx(zeta, abs=1e-9)


def test_branch_matches_fig1_and_is_continuous():
    rows = design_graph(zetas=np.linspace(0, 0.95, 191))
    for alpha in (0.0, 0.25, 0.5, 0.75, 1.0):
        sel = [r for r in rows if r["alpha"] == alpha]
        A = np.array([r["A"] for r in sel])
        tau = np.array([r["T_omega0"] for r in sel])
        theta = tau * np.sqrt(1 - np.array([r["zeta"] for r in sel]) ** 2)
        assert np.all(np.diff(A) > 0)  # gain grows with damping (Fig. 1)
        # one continuous branch: no jumps between neighbouring zetas (step 0.005) ...
        assert np.all(np.abs(np.diff(A)) < 0.05) and np.all(np.abs(np.diff(theta[4:])) < 0.08)
        # ... and continuous at zeta = 0 (DZV approaches A = 0, theta = 2 pi like sqrt(zeta))
        A0, _, t0 = dazv_normalised(0.0, alpha)
        for z in (1e-6, 1e-9, 1e-12):
            Az, _, tz = dazv_normalised(z, alpha)
            assert abs(Az - A0) < 2e3 * math.sqrt(z) and abs(tz - t0) < 2e3 * math.sqrt(z)
        assert np.all(theta >= math.pi - 1e-12) and np.all(theta <= 2 * math.pi + 1e-12)
        assert np.all(np.diff(tau[len(tau) // 2 :]) > 0)  # T w0 grows towards zeta -> 1
    # zeta -> 1: A -> 1 and T w0 -> inf for every alpha
    for alpha in (0.0, 0.5, 1.0):
        A, B, tau = dazv_normalised(0.9999, alpha)
        assert B < 1e-90 and tau > 200


def test_dzv_zeros_against_lambert_w():
    # alpha = 0: A sigma + (1-A)(1 - e^-sigma) = 0  <=>  sigma = W_k(c e^c) - c, c = (1-A)/A, k != 0
    from scipy.special import lambertw

    zeta = 0.1
    s = design("dzv", W0, zeta, alpha=0.0)
    f = s.factors[0]
    c = f.B / f.A
    sig = [complex(lambertw(c * math.exp(c), k)) - c for k in range(-8, 9) if k != 0]
    expected = sorted((z / f.T for z in sig if z.imag > 0), key=lambda z: z.imag)[:6]
    assert np.allclose(s.zeros(6), expected, rtol=1e-10)


def test_eq18_printed_delay_cancels_another_mode():
    # docs/paper-notes.md, item 2: the printed T = 0.4020 s does not cancel 5.94 rad/s.
    A, T = dazv(W0, 0.1, 0.25)
    assert T == pytest.approx(0.8121, abs=1e-4)
    s18 = from_params(0.4254, 0.4020, 0.25)
    mode = s18.cancelled_mode()
    # T w0 is fixed by (zeta, alpha): w0 = tau / T with tau = 4.8238 (zeta ~ 0.1)
    assert mode.zeta == pytest.approx(0.1, abs=1e-3)
    assert mode.omega == pytest.approx(4.82375 / 0.4020, rel=2e-3)
    assert abs(s18.evaluate(mode.root)) < 1e-10
    assert abs(s18.evaluate(_pole(W0, 0.1))) > 0.5


def test_eq18_transfer_function_coefficients():
    # Eq. 18 prints 0.4254 + 1.9058 (e^-0.1005 s - e^-0.4020 s)/s for the printed (A, T, alpha)
    f = from_params(0.4254, 0.4020, 0.25).factors[0]
    assert f.density == pytest.approx(1.9058, abs=1e-4)
    assert f.alpha * f.T == pytest.approx(0.1005, abs=1e-4)


def test_input_errors():
    for kwargs, where in [({"alpha": 1.2}, "alpha"), ({"alpha": -0.1}, "alpha"), ({"alpha": "x"}, "alpha")]:
        with pytest.raises(InputError) as err:
            design("dzv", W0, 0.1, **kwargs)
        assert err.value.where == where
    with pytest.raises(InputError):
        dazv_normalised(1.0, 0.25)
    with pytest.raises(InputError):
        from_params(1.2, 0.4, 0.25)
    with pytest.raises(InputError):
        from_params(0.4, -0.4, 0.25)


@settings(max_examples=40, deadline=None)
@given(zeta=st.floats(0.0, 0.995), alpha=st.floats(0.0, 1.0), omega=st.floats(0.05, 500.0))
def test_property_exact_zero_placement(zeta, alpha, omega):
    s = design("dzv", omega, zeta, alpha=alpha)
    A, T = s.to_dict(n_zeros=0)["A"], s.duration
    assert 0.0 <= A <= 1.0 and T > 0
    assert abs(s.evaluate(_pole(omega, zeta))) <= 1e-10
    assert s.dc_gain == pytest.approx(1.0, abs=1e-14)
