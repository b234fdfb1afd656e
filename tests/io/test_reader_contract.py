"""The contract every particle-data reader passes, 2D and 3D (MDAnalysis-style reader tests).

Two small physical data sets, each of 2 frames labelled 10 and 20, each written in every format
that holds it: :class:`Discs`, 4 touching disks in a bounded 2D box with their contact forces
(PeGS, generic, LAMMPS dumps, LAMMPS dumps one file per frame), and :class:`TriclinicCell`, 4
particles in a triclinic periodic 3D cell with their stress x volume (a 3D LAMMPS dump, a HOOMD
GSD file, an extended XYZ file). Every reader must give its data set's frames, particles, cell
and stresses (as a_p sigma_p: stress x area in 2D, x volume in the Voigt order xx, yy, zz, yz,
xz, xy in 3D; these do not depend on the reader's choice of areas or volumes), and a bad file
must raise DataFormatError naming the file (and the line, in a text file). The optional formats
are skipped when their package is missing.
"""

from pathlib import Path

import numpy as np
import pytest

from stresscorr import Sample
from stresscorr.io import FORMATS
from stresscorr.io.errors import DataFileNotFoundError, DataFormatError
from stresscorr.io.readers import open_frames
from stresscorr.stress import contacts_from_forces, stress_from_contacts

FRAME_LABELS = (10, 20)

# ---------------------------------------------------------------------- 2D: four touching disks
IDS = np.array([3, 1, 4, 2])  # file order; positions below are by id 1..4
XY = {1: (0.0, 0.0), 2: (2.0, 0.0), 3: (0.0, 2.0), 4: (2.0, 2.0)}
RADIUS = 1.0
# (id1, id2, fn, ft) per frame
CONTACTS = [
    [(1, 2, 1.0, 0.1), (1, 3, 2.0, -0.2), (2, 4, 0.5, 0.0), (3, 4, 1.5, 0.05)],
    [(1, 2, 1.2, 0.0), (1, 3, 1.8, 0.1), (2, 4, 0.7, -0.1), (3, 4, 1.1, 0.0)],
]
BOUNDS = (-1.0, -1.0, 3.0, 3.0)  # bounding rectangle of the discs


def expected_moment(frame: int) -> dict[int, np.ndarray]:
    """a_p sigma_p by particle id, from the stress module on the same contacts."""
    ids = np.array([1, 2, 3, 4])
    xy = np.array([XY[k] for k in ids])
    c = np.array(CONTACTS[frame])
    contacts = contacts_from_forces(c[:, 0].astype(int) - 1, c[:, 1].astype(int) - 1, c[:, 2], c[:, 3], xy, np.full(4, RADIUS))
    moment = stress_from_contacts(4, contacts, 1.0)
    return {int(k): moment[k - 1] for k in ids}


def force_on(id1: int, id2: int, fn: float, ft: float) -> np.ndarray:
    n = np.subtract(XY[id2], XY[id1]) / 2.0
    return -fn * n + ft * np.array([-n[1], n[0]])


class Discs:
    """What a reader of the 2D data set gives: the bounding rectangle as the box, the discs by id,
    a_p sigma_p from the stress module, the four contacts."""

    dim = 2
    n_particles = 4
    periodic = False

    def check_cell(self, s: Sample) -> None:
        np.testing.assert_allclose(s.origin, BOUNDS[:2])
        np.testing.assert_allclose(s.box, (BOUNDS[2] - BOUNDS[0], BOUNDS[3] - BOUNDS[1]))

    def check_frame(self, s: Sample, frame: int) -> None:
        ids = s.metadata["ids"]
        assert sorted(ids) == [1, 2, 3, 4]
        moment = expected_moment(frame)
        for p, k in enumerate(ids):
            np.testing.assert_allclose(s.positions[p], XY[k])
            np.testing.assert_allclose(s.radii[p], RADIUS)
            np.testing.assert_allclose(s.areas[p] * s.stress[p], moment[k], atol=1e-12)
        assert len(s.contacts) == 4


class Pegs:
    format = "pegs"
    data = Discs()
    single_file = False
    delimiter = ","
    id2_field = 2

    def write(self, tmp: Path):
        pos, adj = ["# frame, id, x, y, r, edge"], []
        where = {}
        for f, label in enumerate(FRAME_LABELS):
            for k in IDS:
                pos.append(f"{label},{k},{XY[k][0]},{XY[k][1]},{RADIUS},0")
            where.setdefault("particle", (0, len(pos)))
            for id1, id2, fn, ft in CONTACTS[f]:
                adj.append(f"{label},{id1},{id2},{ft},{fn}")
                adj.append(f"{label},{id2},{id1},{ft},{fn}")  # listed twice, as in the real data
        where["contact"] = (1, 1)
        (tmp / "particle_positions.txt").write_text("\n".join(pos) + "\n")
        (tmp / "Adjacency_list.txt").write_text("\n".join(adj) + "\n")
        return [tmp / "particle_positions.txt", tmp / "Adjacency_list.txt"], where


class Generic:
    format = "generic"
    data = Discs()
    single_file = False
    delimiter = ","
    id2_field = 2

    def write(self, tmp: Path):
        part = ["# box = 4 4", "# origin = -1 -1", "frame,id,x,y,radius"]
        con = ["frame,id1,id2,fn,ft"]
        where = {}
        for f, label in enumerate(FRAME_LABELS):
            for k in IDS:
                part.append(f"{label},{k},{XY[k][0]},{XY[k][1]},{RADIUS}")
            where.setdefault("particle", (0, len(part)))
            for id1, id2, fn, ft in CONTACTS[f]:
                con.append(f"{label},{id1},{id2},{fn},{ft}")
        where["contact"] = (1, 2)
        (tmp / "particles.csv").write_text("\n".join(part) + "\n")
        (tmp / "contacts.csv").write_text("\n".join(con) + "\n")
        return [tmp / "particles.csv", tmp / "contacts.csv"], where


class LammpsDump:
    format = "lammps-dump"
    data = Discs()
    single_file = False
    delimiter = None
    id2_field = 1

    def write(self, tmp: Path):
        atoms, local = [], []
        where = {}
        for f, label in enumerate(FRAME_LABELS):
            moment = expected_moment(f)
            atoms += [
                "ITEM: TIMESTEP", str(label), "ITEM: NUMBER OF ATOMS", "4",
                "ITEM: BOX BOUNDS ff ff pp", "-1 3", "-1 3", "-0.5 0.5",
                "ITEM: ATOMS id type x y radius c_s[1] c_s[2] c_s[3] c_s[4]",
            ]
            for k in IDS:
                s = moment[int(k)]
                atoms.append(f"{k} 1 {XY[k][0]} {XY[k][1]} {RADIUS} {float(s[0])!r} {float(s[1])!r} 0 {float(s[2])!r}")
            where.setdefault("particle", (0, len(atoms)))
            local += [
                "ITEM: TIMESTEP", str(label), "ITEM: NUMBER OF ENTRIES", str(len(CONTACTS[f])),
                "ITEM: BOX BOUNDS ff ff pp", "-1 3", "-1 3", "-0.5 0.5",
                "ITEM: ENTRIES c_pa[1] c_pa[2] c_pf[1] c_pf[2]",
            ]
            where.setdefault("contact", (1, len(local) + 1))
            for id1, id2, fn, ft in CONTACTS[f]:
                fx, fy = force_on(id1, id2, fn, ft)
                local.append(f"{id1} {id2} {float(fx)!r} {float(fy)!r}")
        (tmp / "dump.atoms").write_text("\n".join(atoms) + "\n")
        (tmp / "dump.local").write_text("\n".join(local) + "\n")
        return [tmp / "dump.atoms", tmp / "dump.local"], where


class LammpsPerFrame(LammpsDump):
    """The same dumps written one file per frame (``dump ... snap.*.dump``), given in a
    mixed order: contact dumps and atom dumps are told apart by their headers."""

    def write(self, tmp: Path):
        (atoms_path, local_path), _ = super().write(tmp)
        paths = {}
        for path, stem in ((atoms_path, "snap"), (local_path, "contacts")):
            lines = path.read_text().splitlines()
            starts = [k for k, line in enumerate(lines) if line == "ITEM: TIMESTEP"] + [len(lines)]
            for a, b in zip(starts, starts[1:]):
                name = tmp / f"{stem}.{lines[a + 1]}.dump"
                name.write_text("\n".join(lines[a:b]) + "\n")
                paths[stem, int(lines[a + 1])] = name
            path.unlink()
        order = [("contacts", 10), ("snap", 20), ("snap", 10), ("contacts", 20)]
        where = {"particle": (2, 10), "contact": (0, 10)}  # first row of each frame-10 file
        return [paths[k] for k in order], where


# ---------------------------------------------------------------------- 3D: a triclinic periodic cell
LENGTHS = (4.0, 3.0, 2.0)
TILT = (0.75, 0.5, -0.5)  # LAMMPS' xy xz yz (exact in float32, and as HOOMD's fractions)
FRAC = np.array([[0.125, 0.25, 0.5], [0.5, 0.625, 0.25], [0.875, 0.125, 0.75], [0.375, 0.875, 0.875]])
N = len(FRAC)


def matrix():
    lx, ly, lz = LENGTHS
    xy, xz, yz = TILT
    return np.array([[lx, xy, xz], [0, ly, yz], [0, 0, lz]])


def moment(frame: int) -> np.ndarray:
    """Stress x volume (Voigt, tension positive) of each particle in ``frame``."""
    return np.random.default_rng(frame).normal(size=(N, 6)).round(6)


class TriclinicCell:
    """What a reader of the 3D data set gives: the cell's lengths and tilt (the origin is each
    format's own), the fractional positions, stress x volume in the Voigt order."""

    dim = 3
    n_particles = N
    periodic = True

    def check_cell(self, s: Sample) -> None:
        np.testing.assert_allclose(s.cell.lengths, LENGTHS, rtol=1e-7)
        np.testing.assert_allclose(s.cell.tilt, TILT, rtol=1e-7, atol=1e-7)
        np.testing.assert_allclose(s.cell.fractional(s.positions), FRAC, atol=1e-6)

    def check_frame(self, s: Sample, frame: int) -> None:
        np.testing.assert_allclose(s.volumes * s.stress.T, moment(frame).T, rtol=1e-12, atol=1e-12)


# ---------------------------------------------------------------------- the formats
# Each adapter writes its data set (``data``): ``write(tmp) -> (paths, where)``, ``where`` the
# (file index, line) of a particle row of frame 10 ("particle") and of a contact row ("contact")
# in the text formats; the binary one is spoilt when written (``write(tmp, spoil=True)``).
class LammpsDump3D:
    format = "lammps-dump"
    data = TriclinicCell()
    single_file = True
    delimiter = None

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
        return [path], {"particle": (0, 11)}  # the second atom row of frame 10 (a stress value last)


class Gsd:
    format = "gsd"
    data = TriclinicCell()
    single_file = True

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
        return [path], {}  # binary: spoilt when written (spoil=True)


class Extxyz:
    format = "extxyz"
    data = TriclinicCell()
    single_file = True
    delimiter = None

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
        return [path], {"particle": (0, 3)}  # the first atom's row (its last field a virial value)


ADAPTERS_2D = [Pegs(), Generic(), LammpsDump(), LammpsPerFrame()]
ADAPTERS_3D = [LammpsDump3D(), Gsd(), Extxyz()]
ADAPTERS = ADAPTERS_2D + ADAPTERS_3D


def _adapter_id(a) -> str:
    suffix = "-per-frame" if isinstance(a, LammpsPerFrame) else "-triclinic" if isinstance(a, LammpsDump3D) else ""
    return a.format + suffix


@pytest.fixture(params=ADAPTERS, ids=_adapter_id)
def adapter(request):
    return request.param


@pytest.fixture(params=[a for a in ADAPTERS if isinstance(a.data, Discs)], ids=_adapter_id)
def contact_adapter(request):
    """The formats of the 2D data set: text files of particles and of contacts."""
    return request.param


@pytest.fixture(params=[a for a in ADAPTERS if a.single_file], ids=_adapter_id)
def single_file_adapter(request):
    return request.param


def rewrite_line(path: Path, lineno: int, edit) -> None:
    lines = path.read_text().splitlines()
    lines[lineno - 1] = edit(lines[lineno - 1])
    path.write_text("\n".join(lines) + "\n")


def split(line: str, delimiter):
    return line.split(delimiter)


def join(fields, delimiter):
    return (delimiter or " ").join(fields)


class TestReaderContract:
    def test_frames_and_particles(self, adapter, tmp_path):
        paths, _ = adapter.write(tmp_path)
        data = adapter.data
        reader = open_frames(paths, format=adapter.format)
        assert len(reader) == 2
        assert reader.frames == FRAME_LABELS
        samples = list(reader)
        assert len(samples) == 2 and all(isinstance(s, Sample) for s in samples)
        for s in samples:
            assert s.dim == data.dim and s.n_particles == data.n_particles
            assert s.periodic is data.periodic
            data.check_cell(s)
        assert [s.metadata["frame"] for s in samples] == list(FRAME_LABELS)
        assert all(s.metadata["format"] == adapter.format for s in samples)

    def test_content_of_each_frame(self, adapter, tmp_path):
        paths, _ = adapter.write(tmp_path)
        for frame, s in enumerate(open_frames(paths, format=adapter.format)):
            adapter.data.check_frame(s, frame)

    def test_frames_by_index(self, adapter, tmp_path):
        paths, _ = adapter.write(tmp_path)
        reader = open_frames(paths, format=adapter.format)
        adapter.data.check_frame(reader[0], 0)
        adapter.data.check_frame(reader[-1], 1)  # the second frame differs
        with pytest.raises(IndexError, match="frame index 2 out of range for 2 frame"):
            reader[2]

    def test_missing_file(self, adapter, tmp_path):
        paths, _ = adapter.write(tmp_path)  # skips when the optional package is missing
        paths[0] = tmp_path / "nope.txt"
        with pytest.raises(DataFileNotFoundError, match=r"nope\.txt: no such file"):
            open_frames(paths, format=adapter.format)

    def test_a_nan_names_the_file(self, adapter, tmp_path):
        """A non-finite particle value: the file, and in a text file the line."""
        paths, where = adapter.write(tmp_path)
        if "particle" in where:
            file_index, lineno = where["particle"]
            rewrite_line(paths[file_index], lineno, lambda line: join(split(line, adapter.delimiter)[:-1] + ["nan"],
                                                                      adapter.delimiter))
        else:  # a binary file, written with the NaN
            (file_index, lineno), (paths, _) = (0, None), adapter.write(tmp_path, spoil=True)
        path = paths[file_index]
        with pytest.raises(DataFormatError, match=r"not finite") as info:
            open_frames(paths, format=adapter.format)
        assert info.value.path == str(path) and str(info.value).startswith(str(path))
        assert isinstance(info.value, ValueError)
        if lineno is not None:
            assert info.value.line == lineno

    @pytest.mark.parametrize(
        "kind, target, message",
        [
            ("truncated", "particle", r"expected \d+ fields .*got \d+"),
            ("non-numeric", "particle", r"is not a number: 'abc'"),
            ("nan", "particle", r"is not finite: 'nan'"),
            ("truncated", "contact", r"expected \d+ fields .*got \d+"),
            ("nan", "contact", r"is not finite: 'nan'"),
            ("unknown-id", "contact", r"refers to (particle|atom) id 999"),
        ],
    )
    def test_bad_files(self, contact_adapter, tmp_path, kind, target, message):
        adapter = contact_adapter
        paths, where = adapter.write(tmp_path)
        file_index, lineno = where[target]
        d = adapter.delimiter

        def edit(line):
            fields = split(line, d)
            if kind == "truncated":
                return join(fields[:-1], d)
            if kind == "non-numeric":
                return join(fields[:-1] + ["abc"], d)
            if kind == "nan":
                return join(fields[:-1] + ["nan"], d)
            fields[adapter.id2_field] = "999"
            return join(fields, d)

        rewrite_line(paths[file_index], lineno, edit)
        with pytest.raises(DataFormatError, match=message) as info:
            open_frames(paths, format=adapter.format)
        assert info.value.path == str(paths[file_index])
        assert info.value.line == lineno
        assert str(info.value).startswith(f"{paths[file_index]}:{lineno}: ")
        assert isinstance(info.value, ValueError)

    def test_not_the_format(self, single_file_adapter, tmp_path):
        single_file_adapter.write(tmp_path)  # skips when the optional package is missing
        junk = tmp_path / "junk.dat"
        junk.write_bytes(b"\x00\x01 not data\n")
        with pytest.raises(DataFormatError) as info:
            open_frames(junk, format=single_file_adapter.format)
        assert info.value.path == str(junk)


def test_unknown_format_lists_the_valid_ones(tmp_path):
    with pytest.raises(ValueError, match="unknown format 'xyz'; valid formats: 'pegs', 'generic', 'lammps-dump'"):
        open_frames(tmp_path / "a", format="xyz")


def test_wrong_number_of_paths(tmp_path):
    with pytest.raises(ValueError, match=r"format 'pegs' takes 2 file\(s\) \(particle_positions, Adjacency_list\), got 1"):
        open_frames(tmp_path / "a", format="pegs")


def test_errors_pickle_and_carry_their_location():
    import pickle

    e = pickle.loads(pickle.dumps(DataFormatError("a.txt", 3, "bad")))
    assert (e.path, e.line, e.message, str(e)) == ("a.txt", 3, "bad", "a.txt:3: bad")
    f = pickle.loads(pickle.dumps(DataFileNotFoundError("b.txt")))
    assert isinstance(f, FileNotFoundError) and str(f) == "b.txt: no such file" and f.line is None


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
