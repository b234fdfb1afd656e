"""The LAMMPS input as data: read without running LAMMPS."""

import re

import numpy as np
import pytest

from stresscorr.samples.config import SimulationConfig
from stresscorr.samples.lammps_input import build_lammps_input, lammps_seed, write_data_file
from stresscorr.samples.lattices import Packing, triangular_lattice


def _script(**kw):
    return build_lammps_input(SimulationConfig(**kw), 12345)


def _find(cmds, prefix):
    hits = [c for c in cmds if c.startswith(prefix)]
    assert hits, f"no command starting with {prefix!r}"
    return hits


def test_contact_model_with_the_paper_parameters():
    cmds = _script()
    for line in ("units lj", "dimension 2", "boundary p p p", "atom_style sphere", "comm_modify vel yes",
                 "pair_style granular", "fix integ all nve/sphere disc", "fix e2d all enforce2d",
                 "timestep 0.001", "compute stress all stress/atom NULL virial",
                 "set group all density/disc 1.0", "read_data sample.data"):
        assert line in cmds
    (coeff,) = _find(cmds, "pair_coeff")
    assert coeff == ("pair_coeff * * jkr 100000.0 0.1 0.3 50.0 damping viscoelastic "
                     "tangential mindlin NULL 1.0 0.5 rolling sds 1000.0 1000.0 0.1")
    assert cmds.index("read_data sample.data") < cmds.index("set group all density/disc 1.0")


def test_parameters_are_substituted():
    cmds = _script(system="square", n_x=10, n_y=10, young_modulus=2.5e6, friction=0.3,
                   tangential_damping=0.7, timestep=0.0005, n_steps=800, relax_steps=300,
                   relax_gamma=4.0, temperature=0.002)
    text = "\n".join(cmds)
    assert "jkr 2500000.0 " in text and "mindlin NULL 0.7 0.3 " in text
    assert "timestep 0.0005" in cmds
    runs = _find(cmds, "run ")
    assert runs == ["run 300", "run 800"]
    assert "fix relax all viscous 4.0" in cmds
    (vel,) = _find(cmds, "velocity all create")
    assert vel == f"velocity all create 0.002 {lammps_seed(12345)} dist gaussian mom yes rot yes"
    # damping acts only in the preparation; reset_timestep precedes the NVE run
    assert cmds.index("unfix relax") < cmds.index(vel) < cmds.index("reset_timestep 0") < cmds.index("run 800")
    (halt,) = _find(cmds, "fix halt")
    assert halt.endswith("v_ekin > 100.0 error hard message yes")  # 1.0 per site x 100 sites


def test_no_relaxation_and_no_contacts():
    cmds = _script(relax_steps=0, contacts=False)
    assert not any("viscous" in c for c in cmds) and _find(cmds, "run ") == ["run 10000"]
    assert not any("pair/local" in c or "write_dump all local" in c for c in cmds)


def test_time_average_and_voronoi_outputs():
    cmds = _script(average_steps=2000, average_every=20, area_method="voronoi", vacancy_fraction=0.01)
    (ave,) = _find(cmds, "fix avgstress")
    assert ave == "fix avgstress all ave/atom 20 100 10000 c_stress[1] c_stress[2] c_stress[4]"
    last_run = max(k for k, c in enumerate(cmds) if c.startswith("run "))
    assert cmds.index("reset_timestep 0") < cmds.index(ave) < last_run
    assert "compute vor all voronoi/atom radius v_rad" in cmds
    (dump,) = _find(cmds, "write_dump all custom")
    assert "f_avgstress[1] f_avgstress[2] f_avgstress[3] c_vor[1]" in dump
    assert dump.endswith("modify sort id format float %.17g")
    # every compute a dump uses exists before the last run
    for name in re.findall(r"c_(\w+)", " ".join(_find(cmds, "write_dump"))):
        (k,) = [k for k, c in enumerate(cmds) if c.startswith(f"compute {name} ")]
        assert k < last_run


def test_numbers_are_plain_text():
    cmds = _script(temperature=np.float64(0.001), young_modulus=np.float64(1e5), n_steps=np.int64(100))
    text = "\n".join(cmds)
    assert "np." not in text and "float64" not in text and "int64" not in text
    assert "run 100" in cmds


def test_lammps_seed_is_deterministic_and_in_range():
    seeds = [lammps_seed(s) for s in range(200)]
    assert seeds == [lammps_seed(s) for s in range(200)]
    assert len(set(seeds)) == 200 and all(1 <= s < 2**31 - 1 for s in seeds)
    with pytest.raises(ValueError, match=r"seed must be a non-negative integer \(got -3\)"):
        lammps_seed(-3)
    with pytest.raises(TypeError, match=r"config must be a SimulationConfig \(got dict\)"):
        build_lammps_input({}, 1)


def test_data_file(tmp_path):
    p = triangular_lattice(4, 2, 0.97)
    p = Packing(p.positions, p.diameters * np.float64(1.01), (np.float64(p.box[0]), np.float64(p.box[1])), p.cell_area)
    text = write_data_file(p, tmp_path / "s.data", density=np.float64(1.0)).read_text()
    assert "np." not in text
    lines = text.splitlines()
    assert lines[2] == "8 atoms" and lines[3] == "1 atom types"
    assert lines[5] == f"0.0 {float(p.box[0])!r} xlo xhi" and lines[7] == "-0.5 0.5 zlo zhi"
    atoms = np.loadtxt(lines[lines.index("Atoms # sphere") + 2:])
    np.testing.assert_array_equal(atoms[:, 0], np.arange(1, 9))
    np.testing.assert_array_equal(atoms[:, 2], p.diameters)
    np.testing.assert_array_equal(atoms[:, 4:6], p.positions)
    with pytest.raises(ValueError, match=r"non-finite number \(nan\)"):
        write_data_file(Packing(p.positions, p.diameters, (np.nan, 1.0)), tmp_path / "bad.data")
