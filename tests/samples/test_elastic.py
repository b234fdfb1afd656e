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


def _run_config(extra_theory=None):
    from stresscorr.config import parse_config

    raw = {"run": {"name": "el", "n_samples": 1, "seed": 2},
           "simulation": {"system": "triangular", "n_x": 8, "n_y": 8, "relax_steps": 500, "polydispersity": 0.0,
                          "stop_when_converged": False},
           "theory": {"measure_elastic": True, **(extra_theory or {})}}
    return parse_config(raw, source="el.toml")


def test_elastic_simulation_is_checked_against_the_simulation_table():
    from stresscorr.config import ConfigError, elastic_simulation, parse_config

    config = _run_config({"elastic_simulation": {"n_x": 4, "n_y": 4}})
    assert elastic_simulation(config)["n_x"] == 4 and config.simulation["n_x"] == 8  # the samples keep theirs
    with pytest.raises(ConfigError, match=r"el.toml: \[theory\] elastic_simulation: .*n_x"):
        _run_config({"elastic_simulation": {"n_x": -3}})
    with pytest.raises(ConfigError, match=r"\[theory\] elastic_simulation must be a table of \[simulation\] keys"):
        _run_config({"elastic_simulation": 8})
    with pytest.raises(ConfigError, match=r"elastic_simulation applies to simulated samples"):
        parse_config({"run": {"source": "data"}, "data": {"paths": ["a.dump"]},
                      "theory": {"elastic_simulation": {"n_x": 8}}}, source="d.toml")


@pytest.mark.lammps
def test_a_perfect_lattice_measured_on_a_smaller_copy_is_the_same(tmp_path):
    """The constants are intensive: a perfect 8 x 8 lattice and its 4 x 4 copy (one unit of its
    periodic replica) give the same numbers (to the 1e-5 of the damped settling); the record says
    which was measured."""
    from stresscorr.elastic_cache import measured_elastic_tensor

    messages = []
    full, rec_full = measured_elastic_tensor(_run_config(), tmp_path / "full", 2, messages.append)
    copy, rec_copy = measured_elastic_tensor(_run_config({"elastic_simulation": {"n_x": 4, "n_y": 4}}),
                                             tmp_path / "copy", 2, messages.append)
    np.testing.assert_allclose(copy.voigt, full.voigt, rtol=0, atol=1e-4 * np.abs(full.voigt).max())
    assert rec_full["n_particles"] == 64 and rec_full["simulation_overrides"] == {}
    assert rec_copy["n_particles"] == 16 and rec_copy["simulation_overrides"] == {"n_x": 4, "n_y": 4}
    assert "with [theory] elastic_simulation {n_x = 4, n_y = 4}" in messages[1]
    assert rec_copy["key"] != rec_full["key"]
