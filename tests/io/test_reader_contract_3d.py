"""The reader contract in 3D: one triclinic periodic data set written as a 3D LAMMPS dump,
a HOOMD GSD file (gsd) and an extended XYZ file (ASE); every reader gives the same
particles, cell (lengths and tilt; the origin is each format's own), stress x volume in the
Voigt order (xx, yy, zz, yz, xz, xy), and frames, and a bad value raises DataFormatError
naming the file. The optional formats are skipped when their package is missing."""

from pathlib import Path

import numpy as np
import pytest

from stresscorr import Sample
from stresscorr.io import FORMATS
from stresscorr.io.errors import DataFileNotFoundError, DataFormatError
from stresscorr.io.readers import open_frames

LENGTHS = (4.0, 3.0, 2.0)
TILT = (0.75, 0.5, -0.5)  # LAMMPS' xy xz yz (exact in float32, and as HOOMD's fractions)
FRAC = np.array([[0.125, 0.25, 0.5], [0.5, 0.625, 0.25], [0.875, 0.125, 0.75], [0.375, 0.875, 0.875]])
FRAME_LABELS = (10, 20)
N = len(FRAC)


def matrix():
    lx, ly, lz = LENGTHS
    xy, xz, yz = TILT
    return np.array([[lx, xy, xz], [0, ly, yz], [0, 0, lz]])


def moment(frame: int) -> np.ndarray:
    """Stress x volume (Voigt, tension positive) of each particle in ``frame``."""
    return np.random.default_rng(frame).normal(size=(N, 6)).round(6)


class LammpsDump3D:
    format = "lammps-dump"

    def write(self, tmp: Path):
        lx, ly, lz = LENGTHS
        xy, xz, yz = TILT
        lines = []
        for f, label in enumerate(FRAME_LABELS):
            m = moment(f)
            lines += ["ITEM: TIMESTEP", str(label), "ITEM: NUMBER OF ATOMS", str(N), "ITEM: BOX BOUNDS xy xz yz pp pp pp",
                      f"{min(0, xy, xz, xy + xz)} {lx + max(0, xy, xz, xy + xz)} {xy}", f"{min(0, yz)} {ly + max(0, yz)} {xz}",
                      f"0 {lz} {yz}", "ITEM: ATOMS id type x y z c_s[1] c_s[2] c_s[3] c_s[4] c_s[5] c_s[6]"]
            pos = FRAC @ matrix().T
            for p in (2, 0, 3, 1):  # any order: sorted by id
                c = m[p][[0, 1, 2, 5, 4, 3]]  # LAMMPS' xx yy zz xy xz yz
                lines.append(" ".join([str(p + 1), "1", *map(repr, pos[p].tolist()), *map(repr, c.tolist())]))
        path = tmp / "d.dump"
        path.write_text("\n".join(lines) + "\n")
        return path, (11, "c_s[1]")  # line of a stress value to spoil, and the message's field


class Gsd:
    format = "gsd"

    def write(self, tmp: Path, spoil=False):
        gsd_hoomd = pytest.importorskip("gsd.hoomd")
        lx, ly, lz = LENGTHS
        xy, xz, yz = TILT
        path = tmp / "t.gsd"
        with gsd_hoomd.open(str(path), mode="w") as traj:
            for f, label in enumerate(FRAME_LABELS):
                fr = gsd_hoomd.Frame()
                fr.configuration.step = label
                fr.configuration.box = [lx, ly, lz, xy / ly, xz / lz, yz / lz]
                fr.particles.N = N
                fr.particles.position = ((FRAC - 0.5) @ matrix().T).astype(np.float32)
                w = -moment(f)[:, [0, 5, 4, 1, 3, 2]]  # HOOMD's xx xy xz yy yz zz, pressure-like
                if spoil and f == 0:
                    w[0, 0] = np.nan
                fr.log["particles/md/pair/LJ/virials"] = w
                traj.append(fr)
        return path, None


class Extxyz:
    format = "extxyz"

    def write(self, tmp: Path, spoil=False):
        pytest.importorskip("ase")
        import ase
        import ase.io

        frames = []
        for f, label in enumerate(FRAME_LABELS):
            a = ase.Atoms(["Ar"] * N, positions=FRAC @ matrix().T, cell=matrix().T, pbc=True)
            a.arrays["virial"] = -moment(f)  # the virial, -stress x volume
            a.info["step"] = label
            frames.append(a)
        path = tmp / "f.xyz"
        ase.io.write(path, frames, format="extxyz")
        return path, (3, "virial")


ADAPTERS = [LammpsDump3D(), Gsd(), Extxyz()]


@pytest.fixture(params=ADAPTERS, ids=lambda a: a.format)
def adapter(request):
    return request.param


def test_frames_cell_positions_and_stress(adapter, tmp_path):
    path, _ = adapter.write(tmp_path)
    reader = open_frames(path, format=adapter.format)
    assert len(reader) == 2 and reader.frames == FRAME_LABELS
    for f, s in enumerate(reader):
        assert isinstance(s, Sample) and s.dim == 3 and s.periodic and s.n_particles == N
        np.testing.assert_allclose(s.cell.lengths, LENGTHS, rtol=1e-7)
        np.testing.assert_allclose(s.cell.tilt, TILT, rtol=1e-7, atol=1e-7)
        np.testing.assert_allclose(s.cell.fractional(s.positions), FRAC, atol=1e-6)
        np.testing.assert_allclose(s.volumes * s.stress.T, moment(f).T, rtol=1e-12, atol=1e-12)
        assert s.metadata["frame"] == FRAME_LABELS[f] and s.metadata["format"] == adapter.format
    with pytest.raises(IndexError, match="frame index 2 out of range for 2 frame"):
        reader[2]


def test_missing_file(adapter, tmp_path):
    adapter.write(tmp_path)  # skips when the optional package is missing
    with pytest.raises(DataFileNotFoundError, match=r"nope\.x: no such file"):
        open_frames(tmp_path / "nope.x", format=adapter.format)


def test_a_nan_names_the_file(adapter, tmp_path):
    path, where = adapter.write(tmp_path)
    if where is None:
        path, _ = adapter.write(tmp_path, spoil=True)
    else:
        lineno, _ = where
        lines = path.read_text().splitlines()
        fields = lines[lineno - 1].split()
        fields[-1] = "nan"
        lines[lineno - 1] = " ".join(fields)
        path.write_text("\n".join(lines) + "\n")
    with pytest.raises(DataFormatError, match=r"not finite") as info:
        open_frames(path, format=adapter.format)
    assert info.value.path == str(path) and str(info.value).startswith(str(path))
    assert isinstance(info.value, ValueError)
    if where is not None:
        assert info.value.line == where[0]


def test_not_the_format(adapter, tmp_path):
    adapter.write(tmp_path)
    junk = tmp_path / "junk.dat"
    junk.write_bytes(b"\x00\x01 not data\n")
    with pytest.raises(DataFormatError) as info:
        open_frames(junk, format=adapter.format)
    assert info.value.path == str(junk)


@pytest.mark.parametrize("fmt, module", [("gsd", "gsd.hoomd"), ("extxyz", "ase.io")])
def test_a_missing_optional_package_says_what_to_install(fmt, module, tmp_path, monkeypatch):
    import importlib

    real = importlib.import_module

    def fake(name, *args, **kwargs):
        if name == module:
            raise ImportError(f"No module named {name!r}")
        return real(name, *args, **kwargs)

    monkeypatch.setattr(importlib, "import_module", fake)
    (tmp_path / "x").write_text("")
    with pytest.raises(ImportError, match=rf"format '{fmt}' needs the package .* pip install stresscorr\[formats\]"):
        open_frames(tmp_path / "x", format=fmt)


@pytest.mark.parametrize("fmt, module, package", [("gsd", "gsd.hoomd", "gsd"), ("extxyz", "ase.io", "ase")])
def test_the_cli_prints_a_missing_optional_package_in_one_line_and_exits_2(fmt, module, package, tmp_path, monkeypatch,
                                                                            capsys):
    """A missing package is under the package's root (the CLI's one line, exit 2: the fix is the user's
    install) and still an ImportError."""
    import importlib

    from stresscorr.cli import main
    from stresscorr.errors import InputError, StresscorrError
    from stresscorr.io import MissingDependencyError

    assert issubclass(MissingDependencyError, StresscorrError) and issubclass(MissingDependencyError, ImportError)
    assert not issubclass(MissingDependencyError, ValueError) and MissingDependencyError.exit_status == InputError.exit_status == 2
    real = importlib.import_module

    def fake(name, *args, **kwargs):
        if name == module:
            raise ImportError(f"No module named {name!r}")
        return real(name, *args, **kwargs)

    monkeypatch.setattr(importlib, "import_module", fake)
    (tmp_path / "x").write_text("")
    assert main(["analyze", str(tmp_path / "x"), "--format", fmt, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err == (f"stresscorr: error: format '{fmt}' needs the package '{package}', which is not installed: "
                   f"pip install stresscorr[formats] (or pip install {package})\n")


def test_new_formats_are_registered_after_the_builtin_ones():
    assert list(FORMATS)[4:6] == ["gsd", "extxyz"]
