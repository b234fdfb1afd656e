"""Extended XYZ files written with ASE and read back."""

import numpy as np
import pytest

ase = pytest.importorskip("ase")
import ase.io  # noqa: E402
from ase.calculators.singlepoint import SinglePointCalculator  # noqa: E402

from stresscorr.box import Box  # noqa: E402
from stresscorr.io.errors import DataFormatError  # noqa: E402
from stresscorr.io.readers import open_frames  # noqa: E402

LATTICE = np.array([[4.0, 0.0, 0.0], [0.5, 3.0, 0.0], [0.3, -0.2, 2.0]])  # rows a, b, c: LAMMPS' form


def atoms(n=4, seed=0, lattice=LATTICE, pbc=True, step=None):
    rng = np.random.default_rng(seed)
    frac = rng.uniform(0.05, 0.95, (n, 3))
    a = ase.Atoms(["Cu"] * n, positions=frac @ lattice, cell=lattice, pbc=pbc)
    if step is not None:
        a.info["step"] = step
    return a, frac


def test_triclinic_cell_positions_and_voigt_stress(tmp_path):
    frames = []
    for k, step in enumerate((10, 20)):
        a, _ = atoms(seed=k, step=step)
        a.arrays["stress"] = np.random.default_rng(10 + k).normal(size=(4, 6))
        a.arrays["vol"] = np.array([5.0, 6.0, 7.0, 6.0])
        frames.append(a)
    path = tmp_path / "f.xyz"
    ase.io.write(path, frames, format="extxyz")
    reader = open_frames(path, format="extxyz")
    assert reader.frames == (10, 20)
    s = reader[1]
    assert s.cell == Box((4.0, 3.0, 2.0), tilt=(0.5, 0.3, -0.2))
    np.testing.assert_allclose(s.positions, frames[1].positions, atol=1e-7)
    np.testing.assert_allclose(s.stress, frames[1].arrays["stress"], atol=1e-7)  # ASE's order is the package's Voigt order
    np.testing.assert_allclose(s.volumes, np.full(4, 24.0 / 4))
    assert s.metadata["stress_kind"] == "stress"
    (v, _) = open_frames(path, format="extxyz", volume_key="vol", stress_kind="stress_volume")
    np.testing.assert_allclose(v.volumes, [5.0, 6.0, 7.0, 6.0])
    np.testing.assert_allclose(v.stress * v.volumes[:, None], frames[0].arrays["stress"], atol=1e-7)


def test_nine_components_virial_and_wrapping(tmp_path):
    a, frac = atoms(n=3)
    a.positions = a.positions + LATTICE[2]  # one cell up along c: wrapped back
    t = np.random.default_rng(3).normal(size=(3, 3, 3))
    t = t + t.transpose(0, 2, 1)
    a.arrays["virial"] = t.reshape(3, 9)
    path = tmp_path / "v.xyz"
    ase.io.write(path, a, format="extxyz")
    (s,) = open_frames(path, format="extxyz")
    np.testing.assert_allclose(s.positions, frac @ LATTICE, atol=1e-7)
    voigt = np.stack([t[:, 0, 0], t[:, 1, 1], t[:, 2, 2], t[:, 1, 2], t[:, 0, 2], t[:, 0, 1]], axis=1)
    assert s.metadata["stress_kind"] == "virial"
    np.testing.assert_allclose(s.stress * s.volumes[:, None], -voigt, atol=1e-7)  # virial = -stress x volume
    assert s.metadata["frame"] == 0


def test_ase_calculator_stresses_are_shares_of_the_cell_stress(tmp_path):
    a, _ = atoms(n=4)
    shares = np.random.default_rng(5).normal(size=(4, 6))
    a.calc = SinglePointCalculator(a, stresses=shares, energy=0.0)
    path = tmp_path / "c.xyz"
    ase.io.write(path, a, format="extxyz")
    (s,) = open_frames(path, format="extxyz")
    assert s.metadata["stress_key"] == "stresses" and s.metadata["stress_kind"] == "share"
    np.testing.assert_allclose(np.sum(s.stress * s.volumes[:, None], axis=0) / 24.0, shares.sum(axis=0), atol=1e-7)


def test_refusals_name_the_file(tmp_path):
    a, _ = atoms(pbc=[True, True, False])
    a.arrays["stress"] = np.zeros((4, 6))
    path = tmp_path / "np.xyz"
    ase.io.write(path, a, format="extxyz")
    with pytest.raises(DataFormatError, match=r"frame 0: pbc = \[True, True, False\]") as info:
        open_frames(path, format="extxyz")
    assert info.value.path == str(path) and info.value.line == 2
    rotated = np.array([[0.0, 4.0, 0.0], [-3.0, 0.0, 0.0], [0.0, 0.0, 2.0]])
    b, _ = atoms(lattice=rotated)
    b.arrays["stress"] = np.zeros((4, 6))
    ase.io.write(tmp_path / "r.xyz", b, format="extxyz")
    with pytest.raises(DataFormatError, match=r"not in LAMMPS' form"):
        open_frames(tmp_path / "r.xyz", format="extxyz")
    c, _ = atoms()
    c.arrays["stress"] = np.zeros((4, 6))
    c.arrays["virial"] = np.zeros((4, 6))
    ase.io.write(tmp_path / "two.xyz", c, format="extxyz")
    with pytest.raises(DataFormatError, match=r"2 per-atom stress arrays \(stress, virial\)"):
        open_frames(tmp_path / "two.xyz", format="extxyz")
    (one,) = open_frames(tmp_path / "two.xyz", format="extxyz", stress_key="virial")
    assert one.metadata["stress_kind"] == "virial"
    d, _ = atoms()
    ase.io.write(tmp_path / "none.xyz", d, format="extxyz")
    with pytest.raises(DataFormatError, match=r"no per-atom stress array"):
        open_frames(tmp_path / "none.xyz", format="extxyz")
    (tmp_path / "junk.xyz").write_text("3\nLattice=\"1 0 0 0 1 0 0 0 1\"\nabc\n")
    with pytest.raises(DataFormatError, match=r"junk\.xyz:1: not a readable extended XYZ file: frame 0 has an atom "
                       r"count of 3, but 1 line\(s\) follow"):
        open_frames(tmp_path / "junk.xyz", format="extxyz")
    (tmp_path / "junk2.xyz").write_text("1\nLattice=\"1 0 0 0 1 0 0 0 1\"\nabc\n")
    with pytest.raises(DataFormatError, match=r"junk2\.xyz: not a readable extended XYZ file: "):  # ASE's reason
        open_frames(tmp_path / "junk2.xyz", format="extxyz")
    with pytest.raises(ValueError, match="stress_kind must be one of"):
        open_frames(tmp_path / "two.xyz", format="extxyz", stress_kind="pressure")


def test_an_atom_count_past_the_end_is_refused_before_ase_reads_it(tmp_path):
    # ASE skips the counted lines one by one: 1e23 would hang it (found by the fuzz pass)
    a, _ = atoms()
    a.arrays["stress"] = np.ones((4, 6))
    path = tmp_path / "c.xyz"
    ase.io.write(path, [a, a], format="extxyz")
    lines = path.read_text().splitlines()
    for count, line in (("99999999999999999999999", 7), ("7", 7), ("11", 1)):
        bad = list(lines)
        bad[line - 1] = count
        path.write_text("\n".join(bad) + "\n")
        left = len(lines) - line - 1
        with pytest.raises(DataFormatError, match=rf"c\.xyz:{line}: not a readable extended XYZ file: frame "
                           rf"{0 if line == 1 else 1} has an atom count of {count}, but {left} line\(s\) follow") as info:
            open_frames(path, format="extxyz")
        assert info.value.line == line
    path.write_text("\n".join(lines[:6] + ["-1"] + lines[7:]) + "\n")
    with pytest.raises(DataFormatError, match=r"c\.xyz:7: not a readable extended XYZ file: frame 1 has a negative "
                       r"atom count, -1$"):
        open_frames(path, format="extxyz")
    path.write_text("\n".join(lines[:6] + ["4", "VEC1 1 0 0"] + lines[6:]) + "\n")
    with pytest.raises(DataFormatError, match="not a readable extended XYZ file"):  # ASE's own error, not a hang
        open_frames(path, format="extxyz")


def test_nan_names_the_line(tmp_path):
    frames = []
    for k in range(2):
        a, _ = atoms(seed=k)
        a.arrays["stress"] = np.ones((4, 6))
        frames.append(a)
    path = tmp_path / "n.xyz"
    ase.io.write(path, frames, format="extxyz")
    lines = path.read_text().splitlines()
    lines[8] = " ".join(lines[8].split()[:-1] + ["nan"])  # line 9: frame 1 (lines 7..12), its atom 0
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(DataFormatError, match=r"atom 0: stress is not finite: 'nan'") as info:
        open_frames(path, format="extxyz")
    assert info.value.line == 9
