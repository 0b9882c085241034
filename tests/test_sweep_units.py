"""Sweep building blocks against closed forms and second methods (no simulation).

Sampling (grid order, Monte Carlo draws from (seed, index), Latin hypercube strata),
study paths, the modal perturbation of a plant (eigenvalues and frequency response against
the partial-fraction form), gain errors, the equivalent delay of shapers and filters
(closed forms), the Parquet store (atomic writes, resume detection, chunk-independent
digest, readable by pandas and Dask) and the robustness summary.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import scipy.linalg as sl
import scipy.signal
import scipy.stats as st

from dzvload.errors import InputError, ModelError
from dzvload.sweep import paths as P
from dzvload.sweep import robust, sampling, store
from dzvload.sweepspec import SweepSpec, TuneSpec


def _spec(**kw) -> SweepSpec:
    return SweepSpec.model_validate(kw)


# ----------------------------------------------------------------------------- spec


def test_spec_rejects_bad_sections():
    with pytest.raises(ValueError, match="exactly one of values, grid, distribution"):
        _spec(parameters=[{"path": "a.b", "values": [1.0], "grid": {"low": 0, "high": 1, "num": 2}}])
    with pytest.raises(ValueError, match="unknown continuous distribution"):
        _spec(samples=2, parameters=[{"path": "a.b", "distribution": {"name": "nrm"}}])
    with pytest.raises(ValueError, match="samples is required"):
        _spec(parameters=[{"path": "a.b", "distribution": {"name": "norm"}}])
    with pytest.raises(ValueError, match="multiple of batch_points"):
        _spec(batch_points=4, chunk_points=6)
    with pytest.raises(ValueError, match="not a field path"):
        _spec(parameters=[{"path": "a..b", "values": [1.0]}])
    with pytest.raises(ValueError, match="extra"):
        _spec(seeed=3)
    with pytest.raises(ValueError, match="q is given exactly"):
        TuneSpec.model_validate({"controller": "DZV", "variables": [{"path": "controllers[DZV].omega", "low": 4, "high": 8}],
                                 "objective": {"statistic": "quantile"}})


# ----------------------------------------------------------------------------- sampling


def test_grid_is_full_factorial_first_parameter_slowest():
    s = _spec(parameters=[
        {"path": "a.x", "values": [1.0, 2.0]},
        {"path": "a.y", "grid": {"low": 0.0, "high": 1.0, "num": 3}},
    ])
    d = sampling.design(s)
    assert list(d["a.x"]) == [1.0, 1.0, 1.0, 2.0, 2.0, 2.0]
    assert list(d["a.y"]) == [0.0, 0.5, 1.0, 0.0, 0.5, 1.0]
    assert sampling.n_points(s) == 6 and list(d.index) == list(range(6))


def test_monte_carlo_draw_depends_only_on_seed_and_index():
    mk = lambda n, seed=11: _spec(method="random", samples=n, seed=seed, parameters=[  # noqa: E731
        {"path": "plant.modes[0].omega_scale", "distribution": {"name": "norm", "loc": 1.0, "scale": 0.05}},
        {"path": "plant.modes[0].zeta_scale", "distribution": {"name": "uniform", "loc": 0.5, "scale": 1.0}},
    ])
    d5, d9 = sampling.design(mk(5)), sampling.design(mk(9))
    # more draws append points: the first five are the same numbers
    pd.testing.assert_frame_equal(d5, d9.iloc[:5])
    # draw j is Generator(SeedSequence(seed, spawn_key=(j,))).random(d) through the inverse CDF
    u = np.random.default_rng(np.random.SeedSequence(entropy=11, spawn_key=(7,))).random(2)
    assert d9["plant.modes[0].omega_scale"].iat[7] == st.norm(1.0, 0.05).ppf(u[0])
    assert d9["plant.modes[0].zeta_scale"].iat[7] == 0.5 + u[1]
    assert not sampling.design(mk(5, seed=12)).equals(d5)


def test_latin_hypercube_has_one_draw_per_stratum_and_is_seeded():
    n = 40
    s = _spec(method="lhs", samples=n, seed=3, parameters=[
        {"path": "p.a", "distribution": {"name": "norm", "loc": 2.0, "scale": 0.3}},
        {"path": "p.b", "distribution": {"name": "truncnorm", "args": [-2.0, 2.0], "loc": 1.0, "scale": 0.1}},
        {"path": "p.c", "distribution": {"name": "uniform", "loc": -1.0, "scale": 2.0}},
    ])
    d = sampling.design(s)
    for path, dist in (("p.a", st.norm(2.0, 0.3)), ("p.b", st.truncnorm(-2.0, 2.0, loc=1.0, scale=0.1)), ("p.c", st.uniform(-1.0, 2.0))):
        strata = np.floor(dist.cdf(d[path].to_numpy()) * n + 1e-9).astype(int)
        assert sorted(strata) == list(range(n)), path
    pd.testing.assert_frame_equal(d, sampling.design(s))


def test_monte_carlo_uniform_passes_kolmogorov_smirnov():
    s = _spec(method="random", samples=2000, seed=5, parameters=[{"path": "p.a", "distribution": {"name": "uniform", "loc": 0.9, "scale": 0.2}}])
    x = sampling.design(s)["p.a"].to_numpy()
    assert x.min() >= 0.9 and x.max() <= 1.1
    assert st.kstest(x, st.uniform(0.9, 0.2).cdf).pvalue > 1e-3


def test_grid_cells_share_the_draws():
    s = _spec(method="lhs", samples=4, seed=1, parameters=[
        {"path": "controllers[DZV].omega", "values": [5.0, 6.0, 7.0]},
        {"path": "plant.modes[0].omega_scale", "distribution": {"name": "norm", "loc": 1.0, "scale": 0.05}},
    ])
    d = sampling.design(s)
    draws = d["plant.modes[0].omega_scale"].to_numpy().reshape(3, 4)
    assert (draws == draws[0]).all()
    assert list(d["cell"]) == [0] * 4 + [1] * 4 + [2] * 4 and list(d["draw"]) == list(range(4)) * 3


# ----------------------------------------------------------------------------- study paths


def test_set_path_by_index_and_label():
    data = {"controllers": [{"label": "none", "type": "none"}, {"label": "DZV", "omega": 5.94, "params": {}}], "maneuver": {"push_deg": -2.0}}
    out = P.set_path(data, "controllers[DZV].omega", 6.5)
    assert out["controllers"][1]["omega"] == 6.5 and data["controllers"][1]["omega"] == 5.94
    assert P.set_path(data, "controllers[1].params.alpha", 0.5)["controllers"][1]["params"] == {"alpha": 0.5}
    assert P.set_path(data, "maneuver.push_deg", -3.0)["maneuver"]["push_deg"] == -3.0
    with pytest.raises(InputError, match="controllers\\[DZW\\]"):
        P.set_path(data, "controllers[DZW].omega", 1.0)
    with pytest.raises(InputError, match="an index from 0 to 1"):
        P.set_path(data, "controllers[2].omega", 1.0)
    with pytest.raises(InputError, match="a field of the study"):
        P.set_path(data, "maneuver.pull", 1.0)
    with pytest.raises(InputError, match="numeric"):
        P.set_path(data, "controllers[0].label", 1.0)


def _study_data():
    return {
        "aircraft": {"builtin": "nacre_bwb_surrogate"},
        "controllers": [{"type": "none"}, {"type": "shaper", "label": "DZV", "kind": "dzv", "omega": 5.94, "zeta": 0.1, "params": {"alpha": 0.25}}],
        "maneuver": {"type": "push_pull", "push_deg": -2.0, "pull_deg": 2.0},
        "simulation": {"duration_s": 20.0, "dt_s": 0.01},
    }


def test_apply_study_values_revalidates_and_names_the_path():
    from dzvload.study import validate_data

    s0 = validate_data(_study_data())
    s1 = P.apply_study_values(s0, {"controllers[DZV].omega": 6.2, "actuator.elevator.rate_limit_deg_s": 20.0, "plant.modes[0].omega_scale": 1.1})
    assert s1.controllers[1].omega == 6.2 and s1.actuator.elevator.rate_limit_deg_s == 20.0
    assert s0.controllers[1].omega == 5.94
    with pytest.raises(InputError, match=r"controllers\[1\]\.zeta"):
        P.apply_study_values(s0, {"controllers[DZV].zeta": 1.5})


# ----------------------------------------------------------------------------- plant perturbation


def _osc(w, z):
    return np.array([[0.0, 1.0], [-w * w, -2.0 * z * w]])


def _coupled():
    """Rigid block (states 0, 1), elastic block (states 2-5, in non-modal coordinates), a lag state (6).

    Rigid and lag states drive the elastic block but are not driven by it (block
    triangular), so the aircraft's eigenvalues are those of the blocks: closed forms.
    """
    rng = np.random.default_rng(1)
    T = np.eye(4) + 0.2 * rng.standard_normal((4, 4))
    Aee = T @ sl.block_diag(_osc(5.94, 0.1), _osc(12.58, 0.05)) @ np.linalg.inv(T)
    A = np.zeros((7, 7))
    A[:2, :2] = [[-1.0, 2.0], [-3.0, -2.0]]
    A[2:6, 2:6] = Aee
    A[6, 6] = -20.0
    A[2:6, [0, 1, 6]] = rng.standard_normal((4, 3))
    elastic = np.array([0, 0, 1, 1, 1, 1, 0], dtype=bool)
    return A, elastic


def _pair(w, z):
    return w * complex(-z, math.sqrt(1 - z * z))


def test_mode_scales_move_exactly_the_targeted_eigenvalues():
    A, el = _coupled()
    assert [(round(m.omega, 10), round(m.zeta, 10)) for m in P.elastic_modes(A, el)] == [(5.94, 0.1), (12.58, 0.05)]
    A2 = P.scale_modes(A, el, {0: 1.1}, {1: 2.0})
    got = np.sort_complex(np.linalg.eigvals(A2))
    want = np.sort_complex(np.array([-1.5 + 1j * math.sqrt(5.75), -1.5 - 1j * math.sqrt(5.75),
                                     _pair(1.1 * 5.94, 0.1), np.conj(_pair(1.1 * 5.94, 0.1)),
                                     _pair(12.58, 0.1), np.conj(_pair(12.58, 0.1)), -20.0]))
    np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-10)
    # the rigid and lag states are not driven by the elastic ones: their rows do not change
    assert np.abs(A2[~el] - A[~el]).max() < 1e-12 * np.abs(A).max()
    assert P.scale_modes(A, el, {0: 1.0}, {}) is A


def test_elastic_modes_leave_out_heavily_damped_pairs():
    """A balanced plant mixes aerodynamic-lag pairs (heavily damped) into the states of its modes:
    plant.modes counts only the lightly damped pairs (zeta < 0.5), by frequency."""
    rng = np.random.default_rng(3)
    T = np.eye(6) + 0.2 * rng.standard_normal((6, 6))
    A = T @ sl.block_diag(_osc(3.65, 0.94), _osc(5.94, 0.1), _osc(12.58, 0.05)) @ np.linalg.inv(T)
    modes = P.elastic_modes(A, np.ones(6, dtype=bool))
    assert [(round(m.omega, 10), round(m.zeta, 10)) for m in modes] == [(5.94, 0.1), (12.58, 0.05)]


def test_mode_scale_keeps_residues_partial_fraction_check():
    A, el = _coupled()
    rng = np.random.default_rng(2)
    B = rng.standard_normal((7, 1))
    C = rng.standard_normal((2, 7))
    A2 = P.scale_modes(A, el, {-1: 0.9}, {0: 1.5})
    lam, V = np.linalg.eig(A)
    W = np.linalg.inv(V)
    new = lam.copy()
    for k, m in enumerate(P.elastic_modes(A, el)):
        p = _pair(0.9 * m.omega, (1.5 if k == 0 else 1.0) * m.zeta)
        new[m.index], new[m.conj_index] = p, np.conj(p)
    for w in (0.3, 5.0, 6.0, 12.0, 40.0):
        s = 1j * w
        direct = C @ np.linalg.solve(s * np.eye(7) - A2, B)
        pf = sum(np.outer(C @ V[:, i], W[i] @ B) / (s - new[i]) for i in range(7))
        np.testing.assert_allclose(direct, pf, rtol=1e-9)


def test_mode_errors_name_the_path():
    A, el = _coupled()
    with pytest.raises(ModelError, match=r"plant\.modes\[2\]"):
        P.scale_modes(A, el, {2: 1.1}, {})
    with pytest.raises(ModelError, match="damping ratio below 1"):
        P.scale_modes(A, el, {}, {0: 20.0})
    with pytest.raises(InputError, match="plant.modes"):
        P.plant_perturbation({"plant.mode[0].omega_scale": 1.0})
    with pytest.raises(InputError, match="> 0"):
        P.plant_perturbation({"plant.modes[0].omega_scale": -1.0})
    pert = P.plant_perturbation({"plant.modes[*].omega_scale": 1.2, "plant.modes[1].zeta_scale": 0.5, "plant.input_gain[elevator]": 0.9})
    assert pert.omega_scale == {-1: 1.2} and pert.zeta_scale == {1: 0.5} and pert.input_gain == {"elevator": 0.9}


def test_gain_errors_scale_columns_and_rows():
    B, C, D = np.ones((3, 2)), np.ones((2, 3)), np.ones((2, 2))
    b, c, d = P.apply_gains(B, C, D, ["elevator", "gust"], ["alpha", "Mx"], {"elevator": 0.8}, {"Mx": 1.1})
    np.testing.assert_array_equal(b, [[0.8, 1.0]] * 3)
    np.testing.assert_array_equal(c, [[1.0] * 3, [1.1] * 3])
    np.testing.assert_allclose(d, [[0.8, 1.0], [0.88, 1.1]])
    with pytest.raises(ModelError, match="input_gain"):
        P.apply_gains(B, C, D, ["elevator", "gust"], ["alpha", "Mx"], {"aileron": 1.0}, {})


# ----------------------------------------------------------------------------- equivalent delay


def test_equivalent_delay_closed_forms():
    from dzvload import shapers
    from dzvload.sweep.tune import equivalent_delay

    dz = shapers.design("dzv", 5.94, 0.1, alpha=0.25)
    f = dz.factors[0]
    assert equivalent_delay(dz, 5.94) == pytest.approx((1 - f.A) * (1 + f.alpha) * f.T / 2, rel=1e-9)
    # ZV (Eq. 4): amplitudes 1/(1+K), K/(1+K) at 0 and pi/omega_d, K = exp(-zeta pi / sqrt(1 - zeta^2))
    w, z = 12.58, 0.05
    K = math.exp(-z * math.pi / math.sqrt(1 - z * z))
    zv = shapers.design("zv", w, z)
    assert equivalent_delay(zv, w) == pytest.approx(K / (1 + K) * math.pi / (w * math.sqrt(1 - z * z)), rel=1e-9)
    # a cascade adds the delays
    both = shapers.cascade(dz, zv)
    assert equivalent_delay(both, 5.94) == pytest.approx(equivalent_delay(dz, 5.94) + equivalent_delay(zv, w), rel=1e-9)

    class Butterworth:  # Eq. 19 at w_p = 5.94: group delay sqrt(2)/w_p at w = 0
        def freqresp(self, w):
            return scipy.signal.freqs([5.94**2], [1.0, math.sqrt(2) * 5.94, 5.94**2], worN=np.asarray(w, float))[1]

    assert equivalent_delay(Butterworth(), 5.94) == pytest.approx(math.sqrt(2) / 5.94, rel=1e-9)


# ----------------------------------------------------------------------------- store


def _rows(points, paths=("p.a",)):
    cols = {k: [] for k in ("point", "mass_case", "controller", "signal", "metric", "value", "unit")}
    for p in paths:
        cols[p] = []
    for pt in points:
        for mc in ("1", "2"):
            for metric in ("peak", "peak_reduction"):
                cols["point"].append(pt)
                cols["mass_case"].append(mc)
                cols["controller"].append("DZV")
                cols["signal"].append("Mx")
                cols["metric"].append(metric)
                cols["value"].append(pt * 10.0 + int(mc) + (0.5 if metric == "peak" else 0.25))
                cols["unit"].append("N*m" if metric == "peak" else "%")
                for p in paths:
                    cols[p].append(1.0 + 0.01 * pt)
    return store.rows_table(cols, list(paths))


def _manifest(key="k1"):
    return {"key": key, "n_chunks": 3}


def test_chunks_atomic_resume_and_digest(tmp_path):
    import dask.dataframe as dd

    rs = store.ResultStore(tmp_path / "out")
    design = pd.DataFrame({"p.a": [1.0, 1.01, 1.02, 1.03, 1.04, 1.05]}, index=pd.RangeIndex(6, name="point"))
    rs.open(_manifest(), design)
    rs.write_chunk(0, _rows([0, 1]))
    rs.write_chunk(2, _rows([4, 5]))
    # a half-written temporary file of a dead run and a damaged chunk are not results
    (rs.results / ".chunk-000001.parquet.abc.tmp").write_bytes(b"PAR1 half")
    (rs.results / "chunk-000001.parquet").write_bytes(b"not parquet")
    assert rs.completed(3) == {0, 2}
    assert not (rs.results / "chunk-000001.parquet").exists()
    rs.open(_manifest(), design)  # resume: same key; temporary files removed
    assert not list(rs.results.glob(".*.tmp"))
    rs.write_chunk(1, _rows([2, 3]))
    whole = rs.load()
    assert list(whole["point"].unique()) == [0, 1, 2, 3, 4, 5]
    # the digest does not depend on how the rows were chunked
    other = store.ResultStore(tmp_path / "other")
    other.open(_manifest(), design)
    other.write_chunk(0, _rows([0, 1, 2]))
    other.write_chunk(1, _rows([3, 4, 5]))
    assert store.digest(other.load()) == store.digest(whole)
    # readable by pandas and by Dask as a dataset
    pd.testing.assert_frame_equal(pd.read_parquet(rs.results).sort_values(["point", "mass_case", "metric"]).reset_index(drop=True),
                                  whole.sort_values(["point", "mass_case", "metric"]).reset_index(drop=True))
    assert len(dd.read_parquet(str(rs.results)).compute()) == len(whole)
    # same rows, same bytes
    assert store.table_bytes(_rows([0, 1])) == (rs.results / "chunk-000000.parquet").read_bytes()
    with pytest.raises(InputError, match="--output"):
        rs.open(_manifest("k2"), design)


def test_atomic_write_leaves_nothing_on_failure(tmp_path, monkeypatch):
    target = tmp_path / "chunk-000000.parquet"

    def boom(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(OSError):
        store.atomic_write_bytes(target, b"x" * 100)
    assert list(tmp_path.iterdir()) == []


# ----------------------------------------------------------------------------- robustness summary


def test_summary_quantiles_and_worst_case():
    rng = np.random.default_rng(0)
    rows = []
    for pt in range(50):
        s = 1.0 + 0.002 * (pt - 25)
        for mc in ("1", "2", "3"):
            rows.append({"point": pt, "mass_case": mc, "controller": "DZV", "signal": "Mx", "metric": "peak_reduction",
                         "value": 20.0 - 400 * (s - 1) ** 2 + rng.normal(0, 0.1), "unit": "%", "plant.modes[0].omega_scale": s})
    df = pd.DataFrame(rows)
    red = robust.reductions(df)
    summ = robust.summary(red).iloc[0]
    v = df["value"].to_numpy()
    assert summ["worst"] == v.min() and summ["best"] == v.max() and summ["n"] == 150
    assert summ["q05"] == pytest.approx(np.quantile(v, 0.05)) and summ["mean"] == pytest.approx(v.mean())
    i = int(np.argmin(v))
    assert (summ["worst_point"], summ["worst_mass_case"]) == (rows[i]["point"], rows[i]["mass_case"])
    b = robust.binned(red, "plant.modes[0].omega_scale", bins=5)
    # frequency error in per cent on the x axis: bins centred within +-5 %
    assert b["x"].min() > -5.0 and b["x"].max() < 5.0 and b["n"].sum() == 150
    # the reduction falls off on both sides of the nominal frequency
    med = b.set_index("x")["median"]
    assert med.iloc[2] > med.iloc[0] and med.iloc[2] > med.iloc[-1]


def test_robustness_figure_draws_the_study_colours_and_labels_in_words(tmp_path, monkeypatch):
    """The robustness figure colours each controller as every run figure does and labels its axes in words."""
    import matplotlib.figure

    from dzvload.report.styles import KIND_COLOURS, study_styles
    from dzvload.study import load_study

    st, _ = load_study(Path(__file__).resolve().parents[1] / "studies" / "nacre_bwb_robustness.yaml")
    labels = [c.label for c in st.controllers]
    _, styles = study_styles(st.model_dump(mode="json"), labels)
    assert styles["DZV"].color == KIND_COLOURS["dzv"] and styles["Bessel"].color == KIND_COLOURS["bessel"]
    rows = [{"point": pt, "mass_case": "1", "controller": c, "signal": "Mx", "metric": "peak_total_reduction",
             "value": 10.0 + pt + i, "unit": "%", "plant.modes[0].omega_scale": 0.95 + 0.01 * pt}
            for pt in range(10) for i, c in enumerate(("Bessel", "DZV"))]
    seen = {}

    def capture(fig, path, **kw):
        seen["fig"] = fig

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", capture)
    robust.plot_vs_parameter(robust.reductions(pd.DataFrame(rows)), "plant.modes[0].omega_scale", "Mx",
                             "peak_total_reduction", tmp_path / "f.png", styles=styles)
    ax = seen["fig"].axes[0]
    legend = {t.get_text(): h.get_color() for t, h in zip(ax.get_legend().get_texts(), ax.get_legend().legend_handles)}
    assert legend == {styles["Bessel"].label: KIND_COLOURS["bessel"], styles["DZV"].label: KIND_COLOURS["dzv"]}
    assert ax.get_xlabel() == "frequency error of modes[0] [%]"
    assert ax.get_ylabel() == "reduction of the peak total load [%]"
    assert "peak_total_reduction" not in ax.get_title()
    assert robust.axis_label("actuator.elevator.tau_s")[0] == "actuator.elevator.tau_s [s]"


def test_shipped_robustness_study_plans_its_lhs_design():
    """studies/nacre_bwb_robustness.yaml: 64 LHS draws, one per stratum of each marginal, with
    the stated distributions (N(1, 0.05) frequency scale, U(0.5, 1.5) damping scale)."""
    from pathlib import Path

    import scipy.stats

    from dzvload.study import load_study
    from dzvload.sweep import execute

    path = Path(__file__).resolve().parents[1] / "studies" / "nacre_bwb_robustness.yaml"
    study, _ = load_study(path)
    plan = execute.plan(study, path.parent)
    assert plan.cases_per_point == 49 and len(plan.design) == 64
    u = {
        "plant.modes[0].omega_scale": scipy.stats.norm(1.0, 0.05).cdf(plan.design["plant.modes[0].omega_scale"]),
        "plant.modes[0].zeta_scale": scipy.stats.uniform(0.5, 1.0).cdf(plan.design["plant.modes[0].zeta_scale"]),
    }
    for col, p in u.items():  # Latin hypercube: exactly one draw in each of the 64 equal-probability bins
        assert sorted(np.floor(np.asarray(p) * 64).astype(int)) == list(range(64)), col
