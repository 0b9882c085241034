"""Balanced reduction: Hankel-norm bounds, DC gain of SPA, stability, python-control/SLICOT,
and the reassembled reduced models of the chain's plant (mass case 4)."""

import numpy as np
import pytest

from dzvload.aero.coupled import freqresp
from dzvload.aero.reduce import balanced_reduction, hankel_singular_values, reduce_keep


def _abcd(p):
    return p.A, p.B, p.C, p.D


def _stable(n=24, m=2, p=3, seed=0):
    rng = np.random.default_rng(seed)
    # lightly damped modes at spread frequencies, randomly mixed
    w = np.geomspace(1.0, 80.0, n // 2)
    blocks = [np.array([[-0.05 * wi, wi], [-wi, -0.05 * wi]]) for wi in w]
    a = np.zeros((n, n))
    for i, bl in enumerate(blocks):
        a[2 * i:2 * i + 2, 2 * i:2 * i + 2] = bl
    t = rng.normal(size=(n, n)) + 3 * np.eye(n)
    a = t @ a @ np.linalg.inv(t)
    return a, rng.normal(size=(n, m)), rng.normal(size=(p, n)), np.zeros((p, m))


def _hinf(a, b, c, d, w):
    g = freqresp(a, b, c, d, w)
    return max(np.linalg.svd(gi, compute_uv=False)[0] for gi in g)


@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("method", ["truncate", "spa"])
def test_error_between_hankel_bounds(method, seed):
    # sigma_{r+1} <= ||G - G_r||_inf <= 2 sum_{i>r} sigma_i   (Glover 1984; Liu & Anderson 1989 for SPA)
    a, b, c, d = _stable(seed=seed)
    r = 10
    ar, br, cr, dr, hsv = balanced_reduction(a, b, c, d, r, method)
    assert np.allclose(hsv, hankel_singular_values(a, b, c), rtol=1e-8, atol=1e-12 * hsv[0])
    # peaks lie at the modal frequencies: sample them densely
    w = np.unique(np.r_[np.geomspace(0.01, 500, 3000), np.geomspace(1.0, 80.0, 12)])
    ae = np.block([[a, np.zeros((a.shape[0], r))], [np.zeros((r, a.shape[0])), ar]])
    err = _hinf(ae, np.vstack([b, br]), np.hstack([c, -cr]), d - dr, w)
    assert err <= 2 * hsv[r:].sum() * (1 + 1e-9)
    assert err >= 0.5 * hsv[r]  # sampled lower bound (grid misses the exact peak slightly)


@pytest.mark.parametrize("w_max", [None, 5.0])
def test_spa_keeps_dc_gain(w_max):
    a, b, c, d = _stable(seed=2)
    ar, br, cr, dr, _ = balanced_reduction(a, b, c, d, 8, "spa", w_max)
    g0, g0r = freqresp(a, b, c, d, [0.0])[0], freqresp(ar, br, cr, dr, [0.0])[0]
    assert np.max(np.abs(g0 - g0r)) <= 1e-9 * np.max(np.abs(g0))


@pytest.mark.parametrize("seed", [3, 5, 7])
def test_band_limited_reduction_is_stable_at_every_order(seed, one_blas_thread):
    # one-sided |X| gramian: A S + S A^T + |X| = 0 in balanced coordinates -> stable ROMs
    a, b, c, d = _stable(n=30, seed=seed)
    for method in ("spa", "truncate"):
        for r in range(1, 30):
            ar = balanced_reduction(a, b, c, d, r, method, w_max=10.0)[0]
            assert np.max(np.linalg.eigvals(ar).real) < 0, (method, r)


def test_hankel_values_and_truncation_match_python_control():
    control = pytest.importorskip("control")
    pytest.importorskip("slycot")
    a, b, c, d = _stable(seed=4)
    sys = control.ss(a, b, c, d)
    assert np.allclose(hankel_singular_values(a, b, c), np.sort(control.hsvd(sys))[::-1], rtol=1e-6)
    ar, br, cr, dr, _ = balanced_reduction(a, b, c, d, 9, "truncate")
    red = control.balred(sys, 9, method="truncate")
    w = np.geomspace(0.1, 200, 200)
    g1 = freqresp(ar, br, cr, dr, w)
    g2 = freqresp(np.asarray(red.A), np.asarray(red.B), np.asarray(red.C), np.asarray(red.D), w)
    assert np.max(np.abs(g1 - g2)) < 1e-6 * np.max(np.abs(g1))


def test_band_limited_hsv_are_smaller_than_full_band():
    a, b, c, d = _stable(seed=6)
    full = hankel_singular_values(a, b, c)
    band = hankel_singular_values(a, b, c, w_max=5.0)
    assert np.all(band <= full * (1 + 1e-9))
    assert band[0] < 0.9 * full[0] or band[-1] < full[-1]


# ---- the chain's plant: 200 states, one unstable real pitch pole --------------------------

@pytest.fixture
def one_blas_thread():
    # ~200-state dense algebra: on the shared 2-core machine threaded BLAS is 10-25x slower
    threadpoolctl = pytest.importorskip("threadpoolctl")
    with threadpoolctl.threadpool_limits(1):
        yield


@pytest.fixture(scope="module")
def mc4(bwb_build):
    full = bwb_build(4, rfa="minimum_state").full     # 8 shared lag states, kept as they are
    keep = [s for s in full.states if not s.startswith("xi")]
    return full, keep


W_BAND = np.geomspace(0.1, 30.0, 300)


def test_chain_rom_stable_accurate_and_exact_at_dc(mc4, one_blas_thread):
    full, keep = mc4
    ev = np.linalg.eigvals(full.A)
    n_unst, re_max = int(np.sum(ev.real > 0)), ev.real.max()
    g0 = freqresp(*_abcd(full), [0.0])[0, :, 0]
    gf = freqresp(*_abcd(full), W_BAND)[:, :, 0]
    peak = np.abs(gf).max(axis=0)
    for n in range(29, 35):
        red = reduce_keep(full, keep, n, "spa").model
        assert red.n_states == n and red.states[:len(keep)] == tuple(keep)
        evr = np.linalg.eigvals(red.A)
        assert int(np.sum(evr.real > 0)) == n_unst, n           # no spurious unstable pole
        assert abs(evr.real.max() - re_max) < 0.01 * re_max, n  # the pitch pole itself
        err = np.max(np.abs(freqresp(*_abcd(red), W_BAND)[:, :, 0] - gf) / peak)   # = max of response_error
        # measured on bwb_fem.yaml with the minimum-state fit (8 lags): 0.5-0.7 % from 29 to 31 states,
        # 0.3-0.6 % from 32 on
        assert err < (0.02 if n < 32 else 0.013), (n, err)
        assert np.allclose(freqresp(*_abcd(red), [0.0])[0, :, 0], g0, rtol=1e-6, atol=1e-9 * np.abs(g0).max()), n


def test_chain_rom_independent_of_blas_threads(mc4):
    threadpoolctl = pytest.importorskip("threadpoolctl")
    full, keep = mc4
    peak = np.abs(freqresp(*_abcd(full), W_BAND)[:, :, 0]).max(axis=0)
    for n in (30,):
        g = []
        for threads in (1, 2):
            with threadpoolctl.threadpool_limits(threads):
                g.append(freqresp(*_abcd(reduce_keep(full, keep, n, "spa").model), W_BAND)[:, :, 0])
        assert np.max(np.abs(g[0] - g[1]) / peak) < 1e-6, n


def test_single_thread_limits_every_blas_library_even_one_loaded_later():
    """scipy's BLAS (loaded with scipy.linalg) and numpy's are both held to one thread inside
    ``single_thread``, in a fresh process where scipy.linalg was not imported before; else a
    lazy import inside a limited block runs on all cores and results depend on the core count."""
    import subprocess
    import sys

    code = (
        "import sys\n"
        "from dzvload.blas import single_thread\n"
        "assert 'scipy.linalg' not in sys.modules\n"
        "with single_thread():\n"
        "    import scipy.linalg\n"
        "    from threadpoolctl import threadpool_info\n"
        "    libs = [i for i in threadpool_info() if i.get('user_api') == 'blas']\n"
        "    print(len(libs), sorted({i['num_threads'] for i in libs}))\n"
    )
    env = {k: v for k, v in __import__("os").environ.items() if k not in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS")}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=60)
    assert out.returncode == 0, out.stderr
    n, threads = out.stdout.split(" ", 1)
    assert int(n) >= 1 and threads.strip() == "[1]", out.stdout


@pytest.mark.slow(reason="two builds of mass case 2 of the packaged BWB reduced to 60 states (about 30 s)")
def test_a_plant_is_the_same_bytes_whatever_numpys_global_random_state(bwb_chain):
    """scipy's matrix logarithm (the band-limited gramians) estimates 1-norms from random
    columns drawn from numpy's global generator. On mass case 2 the draws after seeds 0 and 1
    gave two balanced bases of one response, so a plant's bytes depended on what its process
    had computed before. The build is the same bytes after either, and leaves the caller's
    generator where it was."""
    from dzvload.aero.pipeline import build_case, select_cases
    from dzvload.blas import single_thread

    cfg, ac = bwb_chain
    case = select_cases(cfg, 2)[0]
    got = []
    for seed in (0, 1):
        np.random.seed(seed)
        before = np.random.get_state()
        with single_thread():
            red = build_case(ac, case, 60).reduced.model
        after = np.random.get_state()
        assert after[0] == before[0] and np.array_equal(after[1], before[1]) and after[2:] == before[2:]
        got.append([x.tobytes() for x in (red.A, red.B, red.C, red.D)])
    assert got[0] == got[1]


def test_an_unstable_elastic_block_is_refused_naming_its_mass_case_and_root(monkeypatch):
    """A balanced reduction needs a stable elastic block: the error gives the most unstable
    root and, from the chain, the mass case it belongs to (its YAML path)."""
    import yaml

    from dzvload.aero import config, pipeline
    from dzvload.aero.aircraft import build_aircraft
    from dzvload.aero.reduce import BalancedBasis
    from dzvload.errors import ModelError

    a = np.array([[-1.0, 0.0, 0.0], [0.0, 0.2, 3.0], [0.0, -3.0, 0.2]])   # roots -1 and 0.2 +- 3i
    b, c = np.ones((3, 1)), np.ones((1, 3))
    with pytest.raises(ModelError, match=r"^reduce: the elastic block is not stable: a root at 0\.2 \+- 3i 1/s"):
        BalancedBasis(a, b, c, np.zeros((1, 1)))

    def unstable(*args, **kwargs):
        return BalancedBasis(a, b, c, np.zeros((1, 1)))

    raw = yaml.safe_load(open(config.default_config_path()))
    raw["rfa"] = {"method": "minimum_state", "n_lag": 8}      # a state space in a second
    cfg = config.parse(raw)
    monkeypatch.setattr(pipeline, "reduce_keep", unstable)
    with pytest.raises(ModelError, match=r"^mass case 4 \(mass_cases\[3\]\): reduce: the elastic block is not stable: "
                                         r"a root at 0\.2 \+- 3i"):
        pipeline.build_case(build_aircraft(cfg), pipeline.select_cases(cfg, 4)[0], 30)
