"""Zeros, cancelled modes, residual vibration, insensitivity, descriptions."""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dzvload.errors import InputError
from dzvload.shapers import (
    DCGainWarning,
    ImpulseTrain,
    analysis,
    cascade,
    datasheet,
    design,
    from_impulses,
    from_params,
    identity,
    insensitivity_band,
    sensitivity,
)

W0, W1 = 5.94, 12.58


def test_undamped_zv_and_zvd_sensitivity_closed_forms():
    # undamped ZV: V(r) = |cos(pi r / 2)|; ZVD = ZV^2: V(r) = cos^2(pi r / 2)
    r = np.linspace(0.0, 3.0, 301)
    assert np.allclose(sensitivity(design("zv", W0, 0.0), r, 0.0), np.abs(np.cos(np.pi * r / 2)), atol=1e-13)
    assert np.allclose(sensitivity(design("zvd", W0, 0.0), r, 0.0), np.cos(np.pi * r / 2) ** 2, atol=1e-13)
    assert np.allclose(sensitivity(identity(), r, 0.0, omega0=W0), 1.0)


@pytest.mark.parametrize("vtol", [0.05, 0.1])
def test_undamped_insensitivity_bands_closed_form(vtol):
    band = insensitivity_band(design("zv", W0, 0.0), vtol)
    lo = 2 / math.pi * math.acos(vtol)
    assert band["low"] == pytest.approx(lo, abs=1e-10) and band["high"] == pytest.approx(2 - lo, abs=1e-10)
    band = insensitivity_band(design("zvd", W0, 0.0), vtol)
    lo = 2 / math.pi * math.acos(math.sqrt(vtol))
    assert band["width"] == pytest.approx(2 - 2 * lo, abs=1e-10)


def test_damped_sensitivity_is_singer_seering_definition():
    # V = exp(-zeta w t_N) sqrt(C^2 + S^2), C, S = sum A_i exp(zeta w t_i) (cos, sin)(w_d t_i)
    zeta = 0.15
    s = design("zvd", W0, zeta)
    A, t = np.array(s.impulses["amplitudes"]), np.array(s.impulses["times"])
    for r in (0.5, 0.9, 1.3, 2.2):
        w = r * W0
        wd = w * math.sqrt(1 - zeta**2)
        C = np.sum(A * np.exp(zeta * w * t) * np.cos(wd * t))
        S = np.sum(A * np.exp(zeta * w * t) * np.sin(wd * t))
        assert float(sensitivity(s, r, zeta)) == pytest.approx(math.exp(-zeta * w * t[-1]) * math.hypot(C, S), rel=1e-12)


def test_insensitivity_grows_zv_zvd_zvdd_and_ei_family():
    widths = [insensitivity_band(design(k, W0, 0.1), 0.05)["width"] for k in ("zv", "zvd", "zvdd")]
    assert widths[0] < widths[1] < widths[2]
    widths = [insensitivity_band(design(k, W0, 0.1), 0.05)["width"] for k in ("ei", "ei2", "ei3")]
    assert widths[0] < widths[1] < widths[2]


def test_generic_zero_search_reproduces_eq5():
    # the argument-principle search (normally bypassed for two impulses) against Eq. 5
    zv = design("zv", W0, 0.2).factors[0]
    found = analysis._factor_zeros_search(zv, 6)
    assert np.allclose(found, zv.closed_form_zeros(6), rtol=1e-12)


def test_generic_zero_search_on_explicit_zvd_double_zeros():
    zvd = design("zvd", W0, 0.1)
    explicit = from_impulses(zvd.impulses["amplitudes"], zvd.impulses["times"])
    zv_zeros = design("zv", W0, 0.1).zeros(3)
    assert np.allclose(explicit.zeros(6), [z for z in zv_zeros for _ in range(2)], rtol=1e-9)


@settings(max_examples=20, deadline=None)
@given(
    amps=st.lists(st.floats(0.05, 1.0), min_size=3, max_size=5),
    steps=st.lists(st.integers(1, 3), min_size=4, max_size=4),
    dt=st.floats(0.05, 1.0),
)
def test_property_zeros_of_commensurate_trains_match_polynomial_roots(amps, steps, dt):
    # times n_k dt: S = p(z) with z = exp(-s dt); zeros s = -(log z + 2 pi j m) / dt
    n = np.concatenate([[0], np.cumsum(steps)])[: len(amps)]
    coeffs = np.zeros(n[-1] + 1)
    coeffs[n] = amps
    roots = np.roots(coeffs[::-1])
    cands = [-(np.log(complex(z)) + 2j * math.pi * m) / dt for z in roots for m in range(-12, 13)]
    scale = 2 * math.pi / (n[-1] * dt)
    key = lambda c: (round(c.imag / scale, 6), c.real)  # noqa: E731 - ties by real part
    cands = sorted((complex(c.real, max(c.imag, 0.0)) for c in cands if c.imag >= -1e-9 * scale), key=key)
    k = 6
    got = sorted(from_impulses(np.asarray(amps) / sum(amps), n * dt).zeros(k), key=key)
    # compare all but possibly a last zero that ties with the next candidate
    assert np.allclose(got[: k - 1], cands[: k - 1], rtol=0, atol=1e-8 * scale)


def test_cascade_cancels_both_aircraft_modes():
    s = cascade(design("dzv", W0, 0.1), design("dzv", W1, 0.05))
    modes = s.cancelled_modes()
    assert [m.omega for m in modes] == pytest.approx([W0, W1], rel=1e-9)
    assert [m.zeta for m in modes] == pytest.approx([0.1, 0.05], abs=1e-9)
    assert s.cancelled_mode().omega == pytest.approx(W0)
    assert s.duration == pytest.approx(sum(c.duration for c in s.components))
    for w, z in ((W0, 0.1), (W1, 0.05)):
        assert abs(s.evaluate(complex(-z * w, w * math.sqrt(1 - z * z)))) < 1e-10
    zs = s.zeros(4)
    assert sorted(zs, key=lambda z: z.imag) == zs


def test_cascade_and_identity_structure():
    a = design("zv", W0, 0.1)
    assert cascade(a) is a
    assert cascade().kind == "none" and cascade(identity(), identity()).kind == "none"
    c = cascade(a, cascade(a, identity()))
    assert c.kind == "cascade" and len(c.components) == 2
    assert identity().zeros(3) == [] and identity().cancelled_mode() is None
    assert identity().duration == 0.0 and identity().dc_gain == 1.0
    with pytest.raises(InputError):
        cascade(a, "zv")


def test_from_impulses_warns_on_dc_gain_and_validates():
    with pytest.warns(DCGainWarning):
        s = from_impulses([0.5, 0.4], [0.0, 0.3])
    assert s.dc_gain == pytest.approx(0.9)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        from_impulses([0.5, 0.5], [0.0, 0.3])
    for amps, times in (([0.5, 0.5], [0.3, 0.3]), ([0.5], [0.0, 0.1]), ([0.5, 0.5], [-0.1, 0.2]), (["a"], [0.0])):
        with pytest.raises(InputError):
            from_impulses(amps, times)


def test_describe_is_json_and_has_the_keys():
    keys = {"type", "omega", "zeta", "alpha", "A", "T", "impulses", "zeros", "cancelled_mode", "duration"}
    for s in (design("dzv", W0, 0.1), design("zvd", W0, 0.1), from_params(0.4254, 0.402, 0.25),
              cascade(design("dzv", W0, 0.1), design("ei", W1, 0.05)), identity()):
        d = json.loads(json.dumps(s.to_dict()))
        assert keys <= set(d)
    d = design("zv", W0, 0.1).to_dict()
    assert d["T"] is None and d["alpha"] is None and d["A"] == pytest.approx(d["impulses"]["amplitudes"][0])
    d = cascade(design("dzv", W0, 0.1), design("dzv", W1, 0.05)).to_dict()
    assert d["omega"] == [W0, W1] and len(d["components"]) == 2


def test_datasheet_reads_like_a_datasheet():
    text = datasheet(design("dzv", W0, 0.1))
    for piece in ("A                     0.425421", "T                     0.812079 s", "S(s) = 0.4254 + 0.9434",
                  "cancelled pole", "-0.5940 +- j5.9102", "duration", "band V<=0.05"):
        assert piece in text


def test_sensitivity_input_errors():
    s = design("zv", W0, 0.1)
    with pytest.raises(InputError):
        sensitivity(s, 1.0, zeta=1.0)
    with pytest.raises(InputError):
        insensitivity_band(s, 1.5)
    assert insensitivity_band(from_params(0.4254, 0.402, 0.25), 0.05, zeta=0.1, omega0=W0) is None
    with pytest.raises(InputError):
        ImpulseTrain((1.0, 0.0), (0.0, 1.0))


def test_describe_parameters_of_given_and_limit_shapers():
    d = design("dzv", W0, 0.1, alpha=1.0).to_dict()
    zv = design("zv", W0, 0.1)
    assert d["alpha"] == 1.0 and d["A"] == pytest.approx(zv.impulses["amplitudes"][0])
    assert d["T"] == pytest.approx(zv.duration)
    d = from_params(0.0, 0.5, 1.0).to_dict()  # a pure delay written as (A, T, alpha)
    assert (d["A"], d["T"], d["alpha"]) == (0.0, 0.5, 1.0)
    assert d["zeros"] == [] and d["cancelled_mode"] is None  # a pure delay has no zeros
