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
