"""The 3D system: the fcc lattice, its LAMMPS input (the 3D space), its config rules, one tiny run."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from stresscorr.samples.config import SimulationConfig
from stresscorr.samples.lammps_input import build_lammps_input, write_data_file
from stresscorr.samples.lattices import fcc_lattice
from stresscorr.samples.space import SPACES


def fcc_config(**kw):
    base = dict(system="fcc", n_x=3, n_y=3, n_z=3, contacts=False, stop_when_converged=True,
                relax_steps=2000, n_steps=1000, average_steps=500)
    return SimulationConfig(**{**base, **kw})


def test_fcc_lattice_geometry():
    p = fcc_lattice(3, 4, 5, spacing=0.97)
    assert p.n_particles == 4 * 60 and p.dim == 3
    tree = cKDTree(p.positions, boxsize=p.box)
    d, _ = tree.query(p.positions, k=13)
    np.testing.assert_allclose(d[:, 1:], 0.97, rtol=1e-12)  # twelve neighbours at the spacing
    assert np.prod(p.box) / p.n_particles == pytest.approx(p.cell_area) == pytest.approx(0.97**3 / np.sqrt(2))
    assert np.all(p.positions > 0) and np.all(p.positions < np.array(p.box))
    assert p.packing_fraction() == pytest.approx(np.pi / (3 * np.sqrt(2)) / 0.97**3)


def test_3d_input_reads_the_3d_space():
    c = fcc_config()
    text = "\n".join(build_lammps_input(c, 7))
    assert "dimension 3" in text and "enforce2d" not in text and "density/disc" not in text
    assert "set group all density 1" in text and "fix integ all nve/sphere\n" in text + "\n"
    voigt = "c_stress[1] c_stress[2] c_stress[3] c_stress[6] c_stress[5] c_stress[4]"
    assert f"write_dump all custom final.dump id type diameter x y z vx vy vz {voigt} " in text
    assert "f_avgstress[6]" in text and "fx fy fz" in text and "lx*ly*lz" in text
    assert "contacts.dump" not in text
    # the 2D input keeps its text
    two = "\n".join(build_lammps_input(SimulationConfig(n_x=4, n_y=4, stop_when_converged=True), 7))
    assert "dimension 2" in two and "fix e2d all enforce2d" in two and "c_stress[3]" not in two
    assert SPACES[3].stress_columns[3:] == ("c_stress[6]", "c_stress[5]", "c_stress[4]")  # yz xz xy


def test_3d_data_file(tmp_path):
    p = fcc_lattice(2, 2, 2)
    text = write_data_file(p, tmp_path / "d.data").read_text()
    assert f"0.0 {p.box[2]!r} zlo zhi" in text
    assert text.strip().splitlines()[-1].split()[-1] == repr(float(p.positions[-1, 2]))


@pytest.mark.parametrize("kw, message", [
    ({"contacts": True}, "contacts must be false for a 3D system"),
    ({"n_z": 1}, "n_z must be >= 2"),
    ({"preparation": "quasistatic"}, "built for the 2D lattices"),
])
def test_fcc_config_rules(kw, message):
    with pytest.raises(ValueError, match=message):
        fcc_config(**kw)


def test_2d_systems_refuse_n_z():
    with pytest.raises(ValueError, match="n_z must be 0 for the 2D triangular system"):
        SimulationConfig(system="triangular", n_z=3)


@pytest.mark.lammps
def test_tiny_fcc_sample_is_force_balanced(tmp_path):
    from stresscorr.correlation import StressCorrelation
    from stresscorr.samples.driver import run_sample

    c = fcc_config()
    s = run_sample(c, 3, tmp_path / "s")
    assert s.dim == 3 and s.n_particles == 108 and s.stress.shape == (108, 6)
    np.testing.assert_allclose(s.areas, 0.97**3 / np.sqrt(2))
    np.testing.assert_allclose(s.box, 3 * 0.97 * np.sqrt(2))
    # compressed lattice (spacing 0.97 d): positive pressure, equal normal stresses on average
    mean = s.mean_stress()
    assert s.metadata["pressure"] > 0 and np.allclose(mean[:3], mean[0], rtol=0.05)
    est = StressCorrelation(8, band=(0.0, 2.0), finufft_opts={"nthreads": 1}).compute(s)
    assert est.force_balance.value < 0.02  # frozen stresses are transverse (white noise: 1/3)


@pytest.mark.lammps
def test_elastic_constants_from_six_strains(tmp_path):
    """A cubic crystal: C11 = C22 = C33, C12 = C13 = C23, C44 = C55 = C66, nothing else, symmetric."""
    from stresscorr.samples.elastic import elastic_input_3d, measure_elastic_constants

    c = fcc_config(relax_steps=3000)
    text = "\n".join(elastic_input_3d(c, (0, 0, 0, 1e-4, 0, 0), ramp_steps=100, settle_steps=100, average_steps=100))
    assert "fix strain all deform 1 yz erate" in text and "set group all omega -0.0005 0.0 -0.0" in text
    r = measure_elastic_constants(c, 2, tmp_path, ramp_steps=300, settle_steps=600, average_steps=300)
    v = r.voigt[r.amplitudes[0]]
    scale = v[0, 0]
    assert r.asymmetry[r.amplitudes[0]] < 1e-3 and scale > 0
    np.testing.assert_allclose(np.diag(v)[:3], scale, rtol=0.02)
    np.testing.assert_allclose(np.diag(v)[3:], v[3, 3], rtol=0.02)
    np.testing.assert_allclose(v[[0, 0, 1], [1, 2, 2]], v[0, 1], atol=0.02 * scale)
    off = v.copy()
    off[:3, :3] = 0
    off[np.diag_indices(6)] = 0
    assert np.max(np.abs(off)) < 1e-3 * scale
    t = r.tensor()
    assert t.dim == 3 and np.all(np.linalg.eigvalsh(t.mandel) > 0)


def test_3d_strain_case_checks_its_step_counts():
    from stresscorr.samples.elastic import elastic_input_3d

    with pytest.raises(ValueError, match="ramp_steps must be an integer >= 1"):
        elastic_input_3d(fcc_config(), (1e-4, 0, 0, 0, 0, 0), ramp_steps=0)
    with pytest.raises(ValueError, match="six Voigt components"):
        elastic_input_3d(fcc_config(), (1e-4, 0, 0))
