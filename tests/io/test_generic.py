"""Generic CSV format: write/read round trips, contact location options, errors."""

import numpy as np
import pytest

from stresscorr import Contacts, Sample
from stresscorr.io.errors import DataFormatError
from stresscorr.io.generic import GenericReader, read_generic, write_generic
from stresscorr.stress import contacts_from_forces, stress_from_contacts


def packing(rng, periodic, n=40, box=(10.0, 8.0)):
    x = rng.uniform(0, 1, (n, 2)) * box
    r = rng.uniform(0.3, 0.6, n)
    i = rng.integers(0, n, 80)
    j = (i + rng.integers(1, n, 80)) % n
    pairs = np.unique(np.sort(np.column_stack([i, j]), axis=1), axis=0)
    i, j = pairs[:, 0], pairs[:, 1].copy()
    j[:3] = -1  # three wall contacts
    m = len(i)
    c = contacts_from_forces(i, j, rng.normal(size=m), rng.normal(size=m), x, r, box=box, periodic=periodic,
                             wall_normals=rng.normal(size=(m, 2)))
    areas = rng.uniform(1, 2, n)
    return Sample(x, stress_from_contacts(n, c, areas), box, areas=areas, radii=r, contacts=c, periodic=periodic,
                  metadata={"frame": 5, "ids": list(range(100, 100 + n))})


@pytest.mark.parametrize("periodic", [False, True])
def test_round_trip(tmp_path, periodic):
    rng = np.random.default_rng(7)
    samples = [packing(rng, periodic), packing(rng, periodic)]
    samples[1] = Sample(samples[1].positions, samples[1].stress, samples[1].box, areas=samples[1].areas,
                        radii=samples[1].radii, contacts=samples[1].contacts, periodic=periodic,
                        metadata={"frame": 6, "ids": samples[0].metadata["ids"]})
    pp, cp = tmp_path / "p.csv", tmp_path / "c.csv"
    write_generic(samples, pp, cp)
    for stress in ("file", "contacts"):
        back = read_generic(pp, cp, stress=stress)
        assert [s.metadata["frame"] for s in back] == [5, 6]
        for a, b in zip(samples, back):
            assert b.periodic is periodic and b.box == a.box and b.origin == a.origin
            np.testing.assert_array_equal(b.positions, a.positions)
            np.testing.assert_array_equal(b.radii, a.radii)
            np.testing.assert_array_equal(b.areas, a.areas)
            np.testing.assert_allclose(b.stress, a.stress, rtol=1e-9, atol=1e-12)
            np.testing.assert_allclose(b.contacts.force, a.contacts.force, atol=1e-12)
            np.testing.assert_allclose(b.contacts.branch_i, a.contacts.branch_i, atol=1e-12)
            pair = a.contacts.j >= 0
            np.testing.assert_allclose(b.contacts.branch_j[pair], a.contacts.branch_j[pair], atol=1e-12)
            np.testing.assert_array_equal(b.contacts.j, a.contacts.j)


def test_branch_columns_and_line_of_centres_agree(tmp_path):
    part = tmp_path / "p.csv"
    part.write_text("id,x,y,radius\n1,0,0,1\n2,3,0,2\n")
    variants = {
        "point": "id1,id2,fn,ft,cx,cy\n1,2,1.0,0.5,1,0\n",
        "branch": "id1,id2,fn,ft,bx,by\n1,2,1.0,0.5,1,0\n",
        "centres": "id1,id2,fn,ft\n1,2,1.0,0.5\n",
        "twice": "id1,id2,fn,ft\n1,2,1.0,0.5\n2,1,1.0,0.5\n",
    }
    results = {}
    for name, text in variants.items():
        (tmp_path / f"{name}.csv").write_text(text)
        results[name] = read_generic(part, tmp_path / f"{name}.csv")[0]
    for s in results.values():
        np.testing.assert_allclose(s.contacts.force, [[-1.0, 0.5]])
        np.testing.assert_allclose(s.contacts.branch_i, [[1.0, 0.0]])
        np.testing.assert_allclose(s.contacts.branch_j, [[-2.0, 0.0]])
        # no box metadata: bounding rectangle of the discs
        assert s.origin == (-1.0, -2.0) and s.box == (6.0, 4.0)


def test_wall_contact_needs_a_point(tmp_path):
    part = tmp_path / "p.csv"
    part.write_text("id,x,y,radius\n1,0,0,1\n2,3,0,2\n")
    con = tmp_path / "c.csv"
    con.write_text("id1,id2,fn,ft\n1,2,1.0,0.5\n1,-1,1.0,0\n")
    with pytest.raises(DataFormatError, match=r"c.csv:3: a wall contact \(id2 = -1\) needs cx, cy or bx, by"):
        GenericReader(part, con)


@pytest.mark.parametrize(
    "particles, message",
    [
        ("x,y\n0,0\n", r"p.csv: missing column\(s\) \['id'\]; the header has \['x', 'y'\]"),
        ("id,x,y,radius\n1,0,0,-1\n", r"p.csv:2: radius must be > 0, got -1.0"),
        ("id,x,y\n1.5,0,0\n", r"p.csv:2: id must be an integer, got 1.5"),
        ("id,x,y\n1,0,0\n1,1,1\n", r"p.csv:3: particle id 1 appears twice in frame 0"),
        ("# periodic = yes\nid,x,y\n1,0,0\n", r"metadata 'periodic' must be true or false, got 'yes'"),
        ("# periodic = true\nid,x,y\n1,0,0\n", r"periodic = true needs '# box = Lx Ly'"),
        ("# box = 1\nid,x,y\n1,0,0\n", r"metadata 'box' must be 2 finite numbers, got '1'"),
        ("", r"p.csv: the file is empty \(no header line\)"),
    ],
)
def test_bad_particle_files(tmp_path, particles, message):
    (tmp_path / "p.csv").write_text(particles)
    (tmp_path / "c.csv").write_text("id1,id2,fn,ft\n")
    with pytest.raises(DataFormatError, match=message):
        GenericReader(tmp_path / "p.csv", tmp_path / "c.csv")


def test_no_stress_source(tmp_path):
    (tmp_path / "p.csv").write_text("id,x,y\n1,0,0\n")
    with pytest.raises(DataFormatError, match="no sxx, syy, sxy columns and no contacts file"):
        GenericReader(tmp_path / "p.csv")
    with pytest.raises(ValueError, match=r"stress must be one of \('auto', 'file', 'contacts'\), got 'x'"):
        GenericReader(tmp_path / "p.csv", stress="x")


def test_stress_only_file(tmp_path):
    (tmp_path / "p.csv").write_text("# box = 2 2\nid,x,y,sxx,syy,sxy\n1,0.5,0.5,-1,-2,0.1\n2,1.5,1.5,-3,-4,0.2\n")
    s = read_generic(tmp_path / "p.csv")[0]
    np.testing.assert_allclose(s.stress, [[-1, -2, 0.1], [-3, -4, 0.2]])
    np.testing.assert_allclose(s.areas, 2.0)
    assert s.contacts is None


def test_writer_checks(tmp_path):
    rng = np.random.default_rng(1)
    a = packing(rng, False)
    b = Sample(a.positions, a.stress, (11.0, 8.0))
    with pytest.raises(ValueError, match="must share box, origin and periodic"):
        write_generic([a, b], tmp_path / "p.csv")
    with pytest.raises(TypeError, match="non-empty sequence of Sample"):
        write_generic([], tmp_path / "p.csv")
    empty = Contacts(np.zeros(0, int), np.zeros(0, int), np.zeros((0, 2)), np.zeros((0, 2)), np.zeros((0, 2)))
    s = Sample(a.positions, np.zeros_like(a.stress), a.box, contacts=empty)
    write_generic(s, tmp_path / "p.csv", tmp_path / "c.csv")
    back = read_generic(tmp_path / "p.csv", tmp_path / "c.csv", stress="contacts")[0]
    assert len(back.contacts) == 0 and back.metadata["ids"][:2] == [1, 2]
