"""Rational function approximation (Eq. 10): exact recovery of known rational functions."""

import numpy as np
import pytest

from dzvload.aero.rfa import RationalApprox, default_lags, fit_error, fit_rows, minimum_state_fit, roger_fit
from dzvload.errors import InputError

KS = np.r_[0.0, np.geomspace(0.01, 2.0, 24)]


def _known(seed=1, nr=9, nc=10, lags=(0.08, 0.3, 0.7, 1.4)):
    rng = np.random.default_rng(seed)
    lags = np.asarray(lags)
    a0, a1, a2 = rng.normal(size=(3, nr, nc))
    d, e = rng.normal(size=(nr, len(lags))), rng.normal(size=(len(lags), nc))
    dc = np.ones(nc, bool)
    dc[-1] = False
    a1[:, ~dc] = 0.0
    a2[:, ~dc] = 0.0
    return RationalApprox(lags, a0, a1, a2, d, e, dc), dc


def test_minimum_state_recovers_a_minimum_state_function():
    true, dc = _known()
    q = true.evaluate(KS)
    fit = minimum_state_fit(KS, q, true.lags, dc)
    err = fit_error(fit, KS, q)
    assert err.total < 1e-10 and err.worst < 1e-8
    assert np.allclose(fit.a0, true.a0) and np.allclose(fit.a1, true.a1) and np.allclose(fit.a2, true.a2)
    p = 1j * KS[3]
    lag_fit = fit.d @ np.diag(p / (p + fit.lags)) @ fit.e
    assert np.allclose(lag_fit, true.d @ np.diag(p / (p + true.lags)) @ true.e, atol=1e-8)


def test_roger_recovers_a_roger_function_and_is_a_minimum_state_special_case():
    rng = np.random.default_rng(3)
    lags = np.array([0.2, 0.9])
    nr, nc = 4, 5
    a0, a1, a2 = rng.normal(size=(3, nr, nc))
    al = rng.normal(size=(2, nr, nc))
    p = 1j * KS
    q = (a0 + p[:, None, None] * a1 + (p * p)[:, None, None] * a2
         + sum(al[j] * (p / (p + lags[j]))[:, None, None] for j in range(2)))
    fit = roger_fit(KS, q, lags)
    assert fit_error(fit, KS, q).worst < 1e-10
    assert np.allclose(fit.d[:, :nc], al[0]) and np.allclose(fit.d[:, nc:], al[1])
    assert fit.n_lag == 2 * nc


def test_extra_rows_share_lags_and_e():
    true, dc = _known(seed=5)
    rng = np.random.default_rng(7)
    extra = RationalApprox(true.lags, rng.normal(size=(3, 10)), rng.normal(size=(3, 10)) * dc,
                           rng.normal(size=(3, 10)) * dc, rng.normal(size=(3, 4)), true.e, dc)
    fit = minimum_state_fit(KS, true.evaluate(KS), true.lags, dc)
    rows = fit_rows(fit, KS, extra.evaluate(KS))
    assert fit_error(rows, KS, extra.evaluate(KS)).worst < 1e-8


def test_fit_of_theodorsen_like_data_is_small_but_not_exact():
    from dzvload.aero.strip import section_matrix

    ks = np.r_[0.0, np.geomspace(0.02, 1.5, 20)]
    q = np.array([section_matrix(k, -0.2)[:, :2] for k in ks])
    # R. T. Jones' lag roots for C(k) (NACA Report 681, 1940): 0.0455 and 0.3
    fit = minimum_state_fit(ks, q, [0.0455, 0.3])
    err = fit_error(fit, ks, q)
    assert 1e-4 < err.total < 0.015  # C(k) is not rational: small, never exact


def test_bad_input():
    with pytest.raises(InputError):
        minimum_state_fit([0.0, 0.1], np.zeros((3, 2, 2)), [0.1])
    with pytest.raises(InputError):
        default_lags(1.0, 0)


def test_weighted_roger_fit_is_the_weighted_least_squares_solution_entry_by_entry():
    """roger_fit(weights=w) against a weighted least-squares problem set up directly for one
    entry (real and imaginary parts of Q(ik) - Q(0) on the basis p, p^2, p/(p + gamma_j),
    each row times w(k)) and solved by numpy: the same coefficients. Unweighted, the
    solution differs (the data are not a Roger function), so the weights are applied."""
    rng = np.random.default_rng(11)
    ks = np.r_[0.0, np.geomspace(0.005, 2.5, 18)]
    lags = np.array([0.05, 0.3, 1.1])
    p = 1j * ks
    base = rng.normal(size=(2, 3)) + 1j * rng.normal(size=(2, 3))
    # not a Roger function: Theodorsen-like k log k and a resonance-like bump
    q = (base[None] * (1.0 + p[:, None, None] * np.log(ks + 1e-3)[:, None, None])
         + (p * p)[:, None, None] * rng.normal(size=(2, 3))
         + (0.3 / (1.0 + 25.0 * (ks - 0.8) ** 2))[:, None, None])
    q[0] = q[0].real
    w = rfa_weights(ks)
    fit = roger_fit(ks, q, lags, weights=w)
    plain = roger_fit(ks, q, lags)
    basis = np.column_stack([p, p * p] + [p / (p + g) for g in lags])
    for r in range(2):
        for c in range(3):
            y = q[:, r, c] - q[0, r, c].real
            a = np.vstack([basis.real * w[:, None], basis.imag * w[:, None]])
            b = np.r_[y.real * w, y.imag * w]
            coef = np.linalg.lstsq(a, b, rcond=None)[0]
            got = np.r_[fit.a1[r, c], fit.a2[r, c], [fit.d[r, j * 3 + c] for j in range(3)]]
            assert np.allclose(got, coef, rtol=1e-9, atol=1e-9 * np.max(np.abs(coef)))
            assert fit.a0[r, c] == q[0, r, c].real
    assert not np.allclose(fit.d, plain.d, rtol=1e-3)


def rfa_weights(ks):
    from dzvload.aero.rfa import relative_weights

    return relative_weights(ks, 0.05)


def test_relative_weights_are_one_below_the_floor_and_floor_over_k_above():
    w = rfa_weights([0.0, 0.01, 0.05, 0.1, 2.5])
    assert np.array_equal(w, [1.0, 1.0, 1.0, 0.5, 0.02])
    from dzvload.aero.rfa import relative_weights

    assert np.array_equal(relative_weights([0.0, 0.01, 0.1, 0.2, 2.5], 0.05, 0.3), [1.0, 1.0, 0.5, 0.3, 0.3])
    with pytest.raises(InputError, match="weight_k_floor"):
        relative_weights([0.0, 0.1], 0.0)
    with pytest.raises(InputError, match="weight_min"):
        relative_weights([0.0, 0.1], 0.05, 1.5)


def test_rigid_body_weights_add_floor_over_k_above_the_floor():
    from dzvload.aero.rfa import rigid_body_weights

    assert np.allclose(rigid_body_weights([0.0, 0.01, 0.05, 0.1, 0.2, 2.5], 0.05, 0.3),
                       [1.0, 1.0, 1.0, 0.25, 0.075, 0.006])


def test_rigid_body_weights_fit_a_translation_column_relative_to_its_size_at_small_k():
    """A translation column ``Q = ik S(k)``, its quasi-steady slope fixed, with Theodorsen's
    lift of a plunge velocity in ``S`` and a high-k part no 12 lags represent: weighed like
    the other columns the fit leaves 5 % of ``S`` at the tabulated k of 0.01-0.05 (the flight
    mechanics) to fit the largest k; with the translation weights it is within 1 % there
    (measured 5.3 % and 0.7 %), for a larger error at the largest k (1.7 % and 3.9 %)."""
    import scipy.special as sp

    from dzvload.aero.rfa import relative_weights, rigid_body_weights

    def s_of(k):
        k = np.asarray(k, float)
        c = np.ones(k.shape, complex)
        kk = k[k > 0]
        h1, h0 = sp.hankel2(1, kk), sp.hankel2(0, kk)
        c[k > 0] = h1 / (h1 + 1j * h0)
        return -2 * np.pi * c + 2.0 * (1j * k) ** 2 * np.exp(-k)

    ks = np.r_[0.0, 0.01, 0.02, 0.05, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5, 0.65, 0.8, 1.0, 1.25, 1.5, 2.0, 2.5]
    q = (1j * ks * s_of(ks))[:, None, None]
    low, high = ks[1:4], ks[-3:]
    got = []
    for rw in (None, rigid_body_weights(ks, 0.05, 0.3)):
        fit = roger_fit(ks, q, default_lags(2.5, 12), np.array([True]), slope0=np.array([[-2 * np.pi]]),
                        weights=relative_weights(ks, 0.05, 0.3), rigid_weights=rw, rigid_cols=[0])
        s_fit = fit.evaluate(low)[:, 0, 0] / (1j * low)
        got.append((np.max(np.abs(s_fit - s_of(low)) / np.abs(s_of(low))),
                    np.max(np.abs(fit.evaluate(high)[:, 0, 0] - q[-3:, 0, 0]) / np.abs(q[-3:, 0, 0]))))
    (plain_low, plain_high), (w_low, w_high) = got
    assert plain_low > 0.04 and w_low < 0.01
    assert w_high > plain_high
