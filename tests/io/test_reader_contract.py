"""The contract every particle-data reader passes (MDAnalysis-style reader tests).

One small physical data set (4 touching disks, 2 frames) is written in each format;
every reader must give the same particles, box, stresses (as a_p sigma_p, which does
not depend on the reader's choice of areas) and frames, and every kind of bad file
must raise DataFormatError naming the file and the line.
"""

from pathlib import Path

import numpy as np
import pytest

from stresscorr import Sample
from stresscorr.io.errors import DataFileNotFoundError, DataFormatError
from stresscorr.io.readers import open_frames
from stresscorr.stress import contacts_from_forces, stress_from_contacts

IDS = np.array([3, 1, 4, 2])  # file order; positions below are by id 1..4
XY = {1: (0.0, 0.0), 2: (2.0, 0.0), 3: (0.0, 2.0), 4: (2.0, 2.0)}
RADIUS = 1.0
# (id1, id2, fn, ft) per frame
CONTACTS = [
    [(1, 2, 1.0, 0.1), (1, 3, 2.0, -0.2), (2, 4, 0.5, 0.0), (3, 4, 1.5, 0.05)],
    [(1, 2, 1.2, 0.0), (1, 3, 1.8, 0.1), (2, 4, 0.7, -0.1), (3, 4, 1.1, 0.0)],
]
FRAME_LABELS = (10, 20)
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


class Pegs:
    format = "pegs"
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


ADAPTERS = [Pegs(), Generic(), LammpsDump(), LammpsPerFrame()]


@pytest.fixture(params=ADAPTERS, ids=lambda a: a.format + ("-per-frame" if isinstance(a, LammpsPerFrame) else ""))
def adapter(request):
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
        reader = open_frames(paths, format=adapter.format)
        assert len(reader) == 2
        assert reader.frames == FRAME_LABELS
        samples = list(reader)
        assert len(samples) == 2 and all(isinstance(s, Sample) for s in samples)
        for s in samples:
            assert s.n_particles == 4
            assert s.periodic is False
            np.testing.assert_allclose(s.origin, BOUNDS[:2])
            np.testing.assert_allclose(s.box, (BOUNDS[2] - BOUNDS[0], BOUNDS[3] - BOUNDS[1]))
        assert [s.metadata["frame"] for s in samples] == list(FRAME_LABELS)

    def test_first_frame_content(self, adapter, tmp_path):
        paths, _ = adapter.write(tmp_path)
        first = open_frames(paths, format=adapter.format)[0]
        ids = first.metadata["ids"]
        assert sorted(ids) == [1, 2, 3, 4]
        moment = expected_moment(0)
        for p, k in enumerate(ids):
            np.testing.assert_allclose(first.positions[p], XY[k])
            np.testing.assert_allclose(first.radii[p], RADIUS)
            np.testing.assert_allclose(first.areas[p] * first.stress[p], moment[k], atol=1e-12)
        assert len(first.contacts) == 4

    def test_second_frame_differs(self, adapter, tmp_path):
        paths, _ = adapter.write(tmp_path)
        reader = open_frames(paths, format=adapter.format)
        last = reader[-1]
        moment = expected_moment(1)
        for p, k in enumerate(last.metadata["ids"]):
            np.testing.assert_allclose(last.areas[p] * last.stress[p], moment[k], atol=1e-12)
        with pytest.raises(IndexError, match="frame index 2 out of range for 2 frame"):
            reader[2]

    def test_missing_file(self, adapter, tmp_path):
        paths, _ = adapter.write(tmp_path)
        paths[0] = tmp_path / "nope.txt"
        with pytest.raises(DataFileNotFoundError, match=r"nope\.txt: no such file"):
            open_frames(paths, format=adapter.format)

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
    def test_bad_files(self, adapter, tmp_path, kind, target, message):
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
