"""The amorphous preparation in LAMMPS against the numpy reference (harmonic forces)."""

import re

import numpy as np
import pytest

from stresscorr.samples.config import SimulationConfig
from stresscorr.samples.jamming import jam_with_lammps, jamming_input
from stresscorr.samples.packings import harmonic_forces


def test_jamming_input_as_data():
    cmds = jamming_input(np.float64(120.5), 1.0, 1.4, jamming_pressure=1e-4, extra_compression=0.035)
    text = "\n".join(cmds)
    assert "np." not in text
    assert "pair_style harmonic/cut" in cmds and "min_style fire" in cmds
    assert "pair_coeff 1 2 0.5 1.2" in cmds and "pair_coeff 2 2 0.5 1.4" in cmds
    assert "variable phi equal 120.5/(lx*ly)" in cmds
    assert "change_box all x scale 0.965 y scale 0.965 remap" in cmds
    (overshoot,) = [c for c in cmds if c.startswith('if "$(v_P) > 0.0002')]
    assert "jump SELF compress" in overshoot and "variable step equal $(v_step/2.0)" in overshoot


@pytest.mark.lammps
def test_lammps_jamming_agrees_with_the_numpy_forces(tmp_path):
    config = SimulationConfig(system="amorphous", n_particles=60, jamming_pressure=1e-3, extra_compression=0.0)
    p = jam_with_lammps(config, np.random.default_rng(4), tmp_path)
    assert p.n_particles == 60 and np.sum(p.diameters == 1.0) == 40 and np.sum(p.diameters == 1.4) == 20
    forces, pressure = harmonic_forces(p.positions, p.diameters, p.box)
    log = (tmp_path / "log.lammps").read_text()
    (lammps_p,) = [float(v) for v in re.findall(r"^jammed: phi \S+ P (\S+)", log, flags=re.M)]
    assert pressure == pytest.approx(lammps_p, rel=1e-6)  # two implementations of one potential
    assert 1e-3 < pressure <= 2e-3
    assert np.max(np.abs(forces)) < 1e-8
    assert 0.78 < p.area_fraction() < 0.90


def test_jamming_input_in_3d_and_the_step_tolerance():
    two = jamming_input(120.5, 1.0, 1.4, jamming_pressure=1e-4, extra_compression=0.035)
    same = jamming_input(120.5, 1.0, 1.4, jamming_pressure=1e-4, extra_compression=0.035, step_tol=1e-10)
    assert same == two  # the default tolerance is the original protocol, line for line
    cmds = jamming_input(80.0, 1.0, 1.4, jamming_pressure=1e-4, extra_compression=0.035, dim=3, step_tol=1e-6)
    assert "dimension 3" in cmds and "fix e2d all enforce2d" not in cmds
    assert "variable phi equal 80.0/(lx*ly*lz)" in cmds
    assert "variable sc equal $((v_phi/(v_phi+v_step))^(1.0/3.0))" in cmds
    assert "change_box all x scale 0.965 y scale 0.965 z scale 0.965 remap" in cmds
    mins = [c for c in cmds if c.startswith("minimize")]
    assert all(" 1e-06 " in c for c in mins[:-1]) and " 1e-10 " in mins[-1]  # the last one stays strict
    assert cmds[-1].startswith("write_dump all custom jammed.dump id type x y z ")


@pytest.mark.lammps
def test_lammps_jamming_in_3d(tmp_path):
    config = SimulationConfig(system="amorphous-3d", n_particles=80, jamming_pressure=1e-3, extra_compression=0.0,
                              contacts=False, jamming_step_tolerance=1e-6)
    p = jam_with_lammps(config, np.random.default_rng(4), tmp_path)
    assert p.dim == 3 and p.n_particles == 80 and len(p.box) == 3
    log = (tmp_path / "log.lammps").read_text()
    (lammps_p,) = [float(v) for v in re.findall(r"^jammed: phi \S+ P (\S+)", log, flags=re.M)]
    assert 1e-3 < lammps_p <= 2e-3
    assert 0.55 < p.packing_fraction() < 0.72  # random close packing of spheres: about 0.64
