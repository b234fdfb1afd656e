"""Elastic constants from affine velocity-field strains."""

import numpy as np
import pytest

from stresscorr.samples.config import SimulationConfig
from stresscorr.samples.elastic import elastic_input, measure_elastic_constants

SMALL = SimulationConfig(n_x=8, n_y=8, relax_steps=500, polydispersity=0.0)


def test_strain_is_applied_as_a_velocity_field():
    cmds = elastic_input(SMALL, (0.0, 0.0, 2e-4), ramp_steps=200)
    assert "change_box all triclinic" in cmds
    rate = 2e-4 / (200 * 0.001)  # gamma over the ramp time
    (deform,) = [c for c in cmds if c.startswith("fix strain")]
    assert deform == f"fix strain all deform 1 xy erate {rate!r} remap v"
    assert "velocity all set v_vxa v_vya NULL" in cmds
    (spin,) = [c for c in cmds if c.startswith("set group all omega") and not c.endswith(" 0.0 0.0 0.0")]
    assert spin == f"set group all omega 0.0 0.0 {-rate / 2!r}"  # vorticity of v_x = rate * y
    assert not any("change_box all x" in c or "displace_atoms" in c for c in cmds)
    control = elastic_input(SMALL, (0.0, 0.0, 0.0))
    assert not any(c.startswith("fix strain") for c in control)
    with pytest.raises(ValueError, match=r"ramp_steps must be an integer >= 1 \(got 0\)"):
        elastic_input(SMALL, (1e-4, 0, 0), ramp_steps=0)


@pytest.mark.lammps
def test_perfect_triangular_lattice_is_isotropic_and_linear(tmp_path):
    r = measure_elastic_constants(SMALL, 1, tmp_path, amplitudes=(1e-4, 2e-4),
                                  ramp_steps=200, settle_steps=500, average_steps=200)
    # hexagonal symmetry: C11 = C22 and C66 = (C11 - C12)/2 (2D elastic isotropy)
    assert r.C11 == pytest.approx(r.C22, rel=1e-4)
    assert r.C66 == pytest.approx((r.C11 - r.C12) / 2, rel=1e-3)
    assert r.C11 > 0 and r.C66 > 0 and r.bulk_modulus > 0
    assert r.linearity() < 1e-3
    assert max(r.asymmetry[1e-4].values()) < 1e-2
    # the control keeps the prepared pre-stress (compressed lattice, P ~ +182)
    assert -r.control_stress[:2].mean() == pytest.approx(182.5, abs=2)
    t = r.tensor()
    np.testing.assert_allclose(t.voigt[2, 2], r.C66)


def test_bad_amplitudes(tmp_path):
    with pytest.raises(ValueError, match=r"amplitudes must be strains in \(0, 0.01\] \(got \[0.1\]\)"):
        measure_elastic_constants(SMALL, 1, tmp_path, amplitudes=(0.1,))


@pytest.mark.lammps
def test_shared_preparation_equals_separate_preparations(tmp_path):
    poly = SMALL.replace(polydispersity=0.01)  # frictional contacts carry tangential history
    kw = dict(amplitudes=(1e-4,), ramp_steps=100, settle_steps=200, average_steps=100)
    shared = measure_elastic_constants(poly, 3, tmp_path / "shared", **kw)
    separate = measure_elastic_constants(poly, 3, tmp_path / "separate", share_preparation=False, **kw)
    for name, stress in separate.responses.items():
        np.testing.assert_allclose(shared.responses[name], stress, rtol=1e-10, atol=1e-9)
    assert (tmp_path / "shared" / "prepared" / "prepared.restart").exists()
