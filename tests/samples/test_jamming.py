"""The amorphous preparation in LAMMPS against the numpy reference (harmonic forces)."""

import re

import numpy as np
import pytest

from stresscorr.samples.config import SimulationConfig
from stresscorr.samples.jamming import jam_with_lammps, jamming_input, quench_input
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


def test_quench_input_as_data():
    cmds = quench_input(120.5, 1.0, 1.4, jamming_pressure=1e-4, extra_compression=0.02, step_tol=1e-6)
    assert "pair_style harmonic/cut" in cmds and "min_style fire" in cmds
    assert "variable qa equal 0.87" in cmds and "label quench" in cmds and "label unjammed" in cmds
    assert "change_box all x scale $(sqrt(v_phi/v_qa)) y scale $(sqrt(v_phi/v_qa)) remap" in cmds
    (qf,) = [c for c in cmds if c.startswith("variable qf equal $(v_phij/")]
    assert float(qf[len("variable qf equal $(v_phij/"):-1]) == pytest.approx(0.98**2, rel=1e-15)  # lengths -2%
    mins = [c for c in cmds if c.startswith("minimize")]
    assert len(mins) == 4 and all(" 1e-06 " in c for c in mins[:-1]) and " 1e-10 " in mins[-1]
    three = quench_input(80.0, 1.0, 1.4, jamming_pressure=1e-4, extra_compression=0.02, dim=3)
    assert "variable qa equal 0.675" in three and "fix e2d all enforce2d" not in three
    assert "change_box all x scale $((v_phi/v_qa)^(1.0/3.0)) y scale $((v_phi/v_qa)^(1.0/3.0)) " \
           "z scale $((v_phi/v_qa)^(1.0/3.0)) remap" in three
    (qf,) = [c for c in three if c.startswith("variable qf equal $(v_phij/")]
    assert float(qf[len("variable qf equal $(v_phij/"):-1]) == pytest.approx(0.98**3, rel=1e-15)


def test_quench_needs_the_lammps_engine():
    with pytest.raises(ValueError, match="jamming_protocol must be 'stepwise' with jamming_engine = 'numpy'"):
        SimulationConfig(system="amorphous", jamming_protocol="quench", jamming_engine="numpy")
    with pytest.raises(ValueError, match="jamming_protocol must be one of"):
        SimulationConfig(system="amorphous", jamming_protocol="slow")


@pytest.mark.lammps
def test_lammps_quench_jams_on_the_pressure_line(tmp_path):
    config = SimulationConfig(system="amorphous", n_particles=120, extra_compression=0.02,
                              jamming_protocol="quench", jamming_step_tolerance=1e-8)
    p = jam_with_lammps(config, np.random.default_rng(5), tmp_path)
    log = (tmp_path / "log.lammps").read_text()
    (line,) = re.findall(r"^quench: (.*)$", log, flags=re.M)
    phis, pressures = np.array([float(v) for v in line.split()[1::4]]), np.array([float(v) for v in line.split()[3::4]])
    assert np.all(np.diff(phis) < 0) and np.all(np.diff(pressures) < 0) and pressures[-1] > 1e-4
    (phi_j,) = [float(v) for v in re.findall(r"^jammed: phi (\S+) P 0", log, flags=re.M)]
    # the zero of the line through the last two packings
    assert phi_j == pytest.approx(phis[2] - pressures[2] * (phis[1] - phis[2]) / (pressures[1] - pressures[2]), rel=1e-12)
    assert 0.82 < phi_j < phis[2]
    assert p.area_fraction() == pytest.approx(phi_j / 0.98**2, rel=1e-9)
    forces, pressure = harmonic_forces(p.positions, p.diameters, p.box)
    assert np.max(np.abs(forces)) < 1e-8 and pressure > 0  # the final FIRE to 1e-10, jammed


@pytest.mark.lammps
def test_lammps_quench_in_3d(tmp_path):
    # the amorphous-3d preset's preparation: quenched at 0.675, phi_J from the pressure line
    config = SimulationConfig(system="amorphous-3d", n_particles=150, extra_compression=0.02, contacts=False,
                              jamming_protocol="quench", jamming_step_tolerance=1e-8)
    p = jam_with_lammps(config, np.random.default_rng(6), tmp_path)
    assert p.dim == 3 and p.n_particles == 150
    log = (tmp_path / "log.lammps").read_text()
    (line,) = re.findall(r"^quench: (.*)$", log, flags=re.M)
    phis, pressures = np.array([float(v) for v in line.split()[1::4]]), np.array([float(v) for v in line.split()[3::4]])
    assert phis[0] > 0.675 - 1e-9 and np.all(np.diff(phis) < 0) and np.all(np.diff(pressures) < 0) and pressures[-1] > 1e-4
    (phi_j,) = [float(v) for v in re.findall(r"^jammed: phi (\S+) P 0", log, flags=re.M)]
    assert phi_j == pytest.approx(phis[2] - pressures[2] * (phis[1] - phis[2]) / (pressures[1] - pressures[2]), rel=1e-12)
    assert 0.60 < phi_j < phis[2]  # random close packing of spheres: about 0.64
    assert p.packing_fraction() == pytest.approx(phi_j / 0.98**3, rel=1e-9)  # 2% in length, three axes
    (final_p,) = [float(v) for v in re.findall(r"^compressed beyond jamming: phi \S+ P (\S+)", log, flags=re.M)]
    assert final_p > pressures[2]  # denser than the last packing: more pressure


@pytest.mark.lammps
def test_lammps_quench_too_dilute_is_an_error(tmp_path, monkeypatch):
    from stresscorr.samples import jamming
    from stresscorr.samples.errors import SimulationError

    monkeypatch.setitem(jamming.QUENCH_FRACTION, 2, 0.60)  # quenched at 0.60, 0.615, 0.63: never jammed
    config = SimulationConfig(system="amorphous", n_particles=60, jamming_protocol="quench", jamming_step_tolerance=1e-6)
    with pytest.raises(SimulationError, match="did not jam the packing: not jammed after 3 quenches") as err:
        jam_with_lammps(config, np.random.default_rng(5), tmp_path)
    assert err.value.log_path == tmp_path / "log.lammps"
    assert len(re.findall(r"^unjammed: ", (tmp_path / "log.lammps").read_text(), flags=re.M)) == 3
