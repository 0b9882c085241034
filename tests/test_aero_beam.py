"""Beam finite elements and modal data (dzvload.aero.beam) against closed forms."""

import numpy as np
import pytest

from dzvload.aero.beam import (
    BeamElement,
    BeamModel,
    PointMass,
    constrained_modes,
    mass_properties,
    modal_analysis,
    read_modal_csv,
    write_modal_csv,
)
from dzvload.errors import InputError


def _straight(n=20, length=2.0, ei=1e4, gj=5e3, m=3.0, ip=0.2, free_end_masses=()):
    nodes = np.column_stack([np.zeros(n + 1), np.linspace(0, length, n + 1), np.zeros(n + 1)])
    els = [BeamElement((i, i + 1), np.array([0, 0, 1.0]), ea=1e9, gj=gj, ei2=ei, ei3=100 * ei, mass=m,
                       inertia=(ip, 0, 0)) for i in range(n)]
    return BeamModel(nodes, els, list(free_end_masses))


def test_cantilever_bending_and_torsion_match_closed_form():
    # Euler-Bernoulli cantilever: omega_n = (beta_n L)^2 sqrt(EI / (m L^4)), beta_n L = 1.8751, 4.6941, 7.8548
    # uniform torsion: omega_n = (2n - 1) pi / (2 L) sqrt(GJ / I_p)   (Meirovitch, Elements of Vibration Analysis)
    length, ei, gj, m, ip = 2.0, 1e4, 5e3, 3.0, 0.2
    bm = _straight(20, length, ei, gj, m, ip)
    lam, _ = constrained_modes(bm.stiffness(), bm.mass(), np.arange(6))
    w = np.sqrt(lam)
    bend = np.array([1.8751041, 4.6940911, 7.8547574]) ** 2 * np.sqrt(ei / (m * length**4))
    tors = np.array([1, 3]) * np.pi / (2 * length) * np.sqrt(gj / ip)
    for target, rtol in zip(np.r_[bend, tors], (1e-6, 1e-5, 1e-4, 1e-3, 5e-3)):
        assert np.min(np.abs(w - target) / target) < rtol


def test_free_free_beam_has_rigid_modes_and_bending_4730():
    # free-free beam: beta L = 4.7300 (first elastic bending)
    length, ei, m = 2.0, 1e4, 3.0
    bm = _straight(24, length, ei, 5e3, m, 0.2)
    lam, vec = constrained_modes(bm.stiffness(), bm.mass(), [])
    assert np.sum(lam < 1e-3) == 6
    w = np.sqrt(lam[lam > 1e-3])
    target = 4.7300408**2 * np.sqrt(ei / (m * length**4))
    assert np.min(np.abs(w - target)) / target < 1e-5
    # mass-normalised shapes
    mm = vec.T @ bm.mass() @ vec
    assert np.allclose(mm, np.eye(len(lam)), atol=1e-8)


def test_mass_properties_and_offset_point_mass():
    bm = _straight(10, 2.0, m=3.0, free_end_masses=[PointMass(10, 4.0, (0.5, 0.0, 0.2))])
    total, cg = mass_properties(bm.mass(), bm.nodes)
    assert total == pytest.approx(3.0 * 2.0 + 4.0, rel=1e-12)
    # CG: beam (6 kg at y=1) + 4 kg at (0.5, 2, 0.2)
    assert cg == pytest.approx([4 * 0.5 / 10, (6 * 1 + 4 * 2) / 10, 4 * 0.2 / 10], abs=1e-12)


def _half_model():
    # two beams meeting on the symmetry plane: a spine along x and a wing along y
    nodes = [[0, 0, 0], [2, 0, 0], [4, 0, 0]] + [[2, y, 0] for y in (1, 2, 3, 4)]
    nodes = np.array(nodes, float)
    conn = [(0, 1), (1, 2), (1, 3), (3, 4), (4, 5), (5, 6)]
    els = [BeamElement(c, np.array([0, 0, 1.0]), 1e9, 1e5, 1e5, 1e6, mass=10.0, cg=(0.1, 0.0), inertia=(1.0, 0, 1.0))
           for c in conn]
    return BeamModel(nodes, els, [], symmetric_nodes=(0, 1, 2))


def test_free_half_model_modes_are_mass_orthogonal_to_rigid_modes():
    modal = modal_analysis(_half_model(), 0.0, n_elastic=6, damping=0.01)
    m = modal.mass_matrix
    gm = modal.phi.T @ m @ modal.phi
    assert np.allclose(gm, np.diag(modal.modal_mass), atol=1e-7 * np.max(np.abs(gm)))
    assert modal.modal_mass[0] == pytest.approx(modal.total_mass)  # Tx of 1 m
    assert modal.rigid_names == ("Tx", "Tz", "Ry")


def test_modal_csv_round_trip(tmp_path):
    modal = modal_analysis(_half_model(), 0.0, n_elastic=5)
    # CONM2-like grid masses (rigid bodies with offsets) for the masses file
    from dzvload.aero.beam import rigid_mass_matrix

    lumped = np.zeros_like(modal.mass_matrix)
    for i in range(len(modal.grid_xyz)):
        lumped[6 * i:6 * i + 6, 6 * i:6 * i + 6] = rigid_mass_matrix(2.0 + i, (0.1 * i, 0.0, -0.05), (1.0, 2.0, 3.0 + i))
    modal.mass_matrix = lumped
    f = [tmp_path / n for n in ("modes.csv", "shapes.csv", "masses.csv")]
    write_modal_csv(modal, *f)
    back = read_modal_csv(*f)
    assert np.array_equal(back.phi, modal.phi)
    assert np.allclose(back.omega, modal.omega, rtol=1e-15)
    assert np.allclose(back.mass_matrix, lumped, atol=1e-9)
    assert back.total_mass == pytest.approx(mass_properties(lumped, modal.grid_xyz)[0])


def test_modal_csv_errors_name_file_and_line(tmp_path):
    p = tmp_path / "modes.csv"
    p.write_text("mode,frequency_hz,generalized_mass,damping_ratio\n1,0,1,0\n2,0,1,0\n3,0,1,0\n4,abc,1,0.02\n")
    s = tmp_path / "shapes.csv"
    s.write_text("mode,grid,x,y,z,T1,T2,T3,R1,R2,R3\n")
    with pytest.raises(InputError, match=r"modes.csv:5"):
        read_modal_csv(p, s)
