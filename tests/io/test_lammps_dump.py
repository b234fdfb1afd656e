"""LAMMPS text dumps: stress / area, coordinates, periodicity, dump local contacts, errors,
and a real LAMMPS run whose stress/atom must equal the stress from its own contacts."""

import ctypes
import glob
import os
import sys

import numpy as np
import pytest

from stresscorr.io.errors import DataFormatError
from stresscorr.io.lammps_dump import LammpsDumpReader, granular_contacts, read_dump_frame, read_lammps_dump
from stresscorr.stress import contact_virial, stress_from_contacts


def frame(timestep, rows, columns="id type x y radius c_s[1] c_s[2] c_s[3] c_s[4]", bounds="pp pp pp",
          box=((0, 4), (0, 2), (-0.5, 0.5)), item="ATOMS"):
    count = "NUMBER OF ATOMS" if item == "ATOMS" else "NUMBER OF ENTRIES"
    lines = ["ITEM: TIMESTEP", str(timestep), f"ITEM: {count}", str(len(rows)), f"ITEM: BOX BOUNDS {bounds}"]
    lines += [" ".join(map(str, bound)) for bound in box]
    lines.append(f"ITEM: {item} {columns}")
    return lines + rows


ATOMS = ["2 1 3.0 1.0 0.5 -4 -2 0 1", "1 1 1.0 1.0 0.5 -8 -6 0 0.5"]


def dump(tmp_path, lines, name="dump.atoms"):
    path = tmp_path / name
    path.write_text("\n".join(lines) + "\n")
    return path


def test_stress_divided_by_area_and_sorted_by_id(tmp_path):
    s = read_lammps_dump(dump(tmp_path, frame(0, ATOMS)))[0]
    assert s.metadata["ids"] == [1, 2]
    np.testing.assert_allclose(s.positions, [[1, 1], [3, 1]])
    np.testing.assert_allclose(s.areas, 4.0)  # box area 8 / 2 atoms
    np.testing.assert_allclose(s.stress, [[-2, -1.5, 0.125], [-1, -0.5, 0.25]])
    assert s.periodic and s.box == (4.0, 2.0)
    assert s.metadata["stress_columns"] == ["c_s[1]", "c_s[2]", "c_s[4]"]


def test_area_column_and_explicit_stress_columns(tmp_path):
    rows = ["1 1.0 1.0 -8 -6 0.5 2.0", "2 3.0 1.0 -4 -2 1 4.0"]
    path = dump(tmp_path, frame(0, rows, columns="id x y v_a v_b v_c c_vor[1]"))
    s = read_lammps_dump(path, stress_columns=("v_a", "v_b", "v_c"), area="c_vor[1]")[0]
    np.testing.assert_allclose(s.areas, [2, 4])
    np.testing.assert_allclose(s.stress, [[-4, -3, 0.25], [-1, -0.5, 0.25]])


def test_scaled_and_unwrapped_coordinates(tmp_path):
    scaled = dump(tmp_path, frame(0, ["1 0.25 0.5 0 0 0", "2 0.75 0.5 0 0 0"], columns="id xs ys c_s[1] c_s[2] c_s[4]"))
    np.testing.assert_allclose(read_lammps_dump(scaled)[0].positions, [[1, 1], [3, 1]])
    unwrapped = dump(tmp_path, frame(0, ["1 5.0 -1.0 0 0 0", "2 3.0 1.0 0 0 0"], columns="id xu yu c_s[1] c_s[2] c_s[4]"))
    np.testing.assert_allclose(read_lammps_dump(unwrapped)[0].positions, [[1, 1], [3, 1]])


def test_bounded_box_and_frames(tmp_path):
    lines = frame(100, ATOMS, bounds="ff ff ff") + frame(200, ATOMS[::-1], bounds="ff ff ff")
    reader = LammpsDumpReader(dump(tmp_path, lines))
    assert reader.frames == (100, 200)
    assert [s.periodic for s in reader] == [False, False]
    np.testing.assert_array_equal(reader[0].stress, reader[1].stress)


def local(tmp_path, rows, timestep=0, columns="c_pa[1] c_pa[2] c_pf[1] c_pf[2]"):
    return dump(tmp_path, frame(timestep, rows, columns=columns, item="ENTRIES"), "dump.local")


def test_local_contacts_periodic_and_duplicates(tmp_path):
    # atoms 1 (x=0.5) and 2 (x=3.5) touch across the periodic x boundary (box 4)
    atoms = dump(tmp_path, frame(0, ["1 0.5 1.0 0.5", "2 3.5 1.0 0.5"], columns="id x y radius"))
    rows = ["1 2 1.0 0.0", "2 1 -1.0 0.0"]  # the force on 1 by 2 pushes 1 along +x; copy reversed
    s = read_lammps_dump(atoms, local(tmp_path, rows))[0]
    assert len(s.contacts) == 1
    np.testing.assert_allclose(s.contacts.branch_i, [[-0.5, 0.0]])
    np.testing.assert_allclose(s.contacts.branch_j, [[0.5, 0.0]])
    np.testing.assert_allclose(s.areas * s.stress[:, 0], [-0.5, -0.5])  # compressive
    with pytest.raises(DataFormatError, match=r"dump.local:11: .*listed twice with different values.*fx 1.0 vs 1.0"):
        read_lammps_dump(atoms, local(tmp_path, ["1 2 1.0 0.0", "2 1 1.0 0.0"]))


@pytest.mark.parametrize(
    "lines, message",
    [
        (frame(0, ATOMS, bounds="xy xz yz pp pp pp"), r":6: expected two finite box bounds and a tilt factor"),
        (frame(0, ATOMS, bounds="xy xz yz pp pp pp", box=((0, 4, 0.1), (0, 2, 0.2), (-0.5, 0.5, 0))),
         r":1: timestep 0: a 2D reading of a triclinic box needs the tilts xz = yz = 0"),
        (frame(0, ATOMS, bounds="pp ff pp"), r"mixed periodicity \('pp', 'ff'\) is not supported"),
        (frame(0, ATOMS)[:-1], r"timestep 0: expected 2 rows, found 1 \(truncated file\?\)"),
        (frame(0, ATOMS) + ["ITEM: TIMESTEP"], r"file ends where the timestep was expected"),
        (["ITEM: TIMESTEP", "x"], r":2: the timestep is not a number: 'x'"),
        (["hello"], r":1: expected 'ITEM: TIMESTEP', got 'hello'"),
        (frame(0, ["1 1 0.5 0.5 0 0"], columns="id type x y c_s[1] c_s[2]"), r"no per-atom stress columns"),
        ([], r"the file is empty"),
        (frame(0, ["2 1 3.0 1.0 0.5 -4 -2 0 1"] * 2), r":11: atom id 2 appears twice at timestep 0"),
    ],
)
def test_bad_dumps(tmp_path, lines, message):
    with pytest.raises(DataFormatError, match=message):
        LammpsDumpReader(dump(tmp_path, lines))


def test_local_errors(tmp_path):
    atoms = dump(tmp_path, frame(0, ["1 0.5 1.0 0.5", "2 3.5 1.0 0.5"], columns="id x y radius"))
    with pytest.raises(DataFormatError, match=r"no contact entries for timestep 0"):
        LammpsDumpReader(atoms, local(tmp_path, ["1 2 1.0 0.0"], timestep=5))
    with pytest.raises(DataFormatError, match=r"contact columns \('a', 'b', 'c', 'd'\)"):
        LammpsDumpReader(atoms, local(tmp_path, ["1 2 1.0 0.0"]), contact_columns=("a", "b", "c", "d"))
    with pytest.raises(DataFormatError, match=r"no area column 'c_v\[1\]'"):
        LammpsDumpReader(atoms, local(tmp_path, ["1 2 1.0 0.0"]), area="c_v[1]")


GRANULAR = "c_cpair[1] c_cpair[2] c_cforce[1] c_cforce[2] c_cforce[3] c_cforce[4] c_cforce[5]"


def test_granular_contact_layout_by_construction(tmp_path):
    """id1 id2 fn ftx fty dx dy: force on 1 = fn n + ft, n = d/|d|, LAMMPS' contact point."""
    # discs 1 (R 0.5, x 1.0) and 2 (R 0.6, x 2.0): |d| = 1, overlap 0.1; disc 3 only a neighbour
    rows = ["1 2 2.0 0.0 0.3 -1.0 0.0", "1 3 0 0 0 -2.0 0.0", "2 1 2.0 0.0 -0.3 1.0 0.0"]
    entries = read_dump_frame(local(tmp_path, rows, columns=GRANULAR), "ENTRIES")
    c = granular_contacts(entries, np.array([1, 2, 3]), np.array([0.5, 0.6, 0.5]))
    assert len(c) == 1 and (c.i[0], c.j[0]) == (0, 1)  # the copy from another rank dropped
    np.testing.assert_allclose(c.force, [[-2.0, 0.3]])  # repulsive: pushes disc 1 towards -x
    np.testing.assert_allclose(c.branch_i, [[0.45, 0.0]])  # x1 - n (R1 - delta/2) = 1.45
    np.testing.assert_allclose(c.branch_j, [[-0.55, 0.0]])  # the same point seen from disc 2
    np.testing.assert_allclose(c.branch_i - c.branch_j, [[1.0, 0.0]])  # = x_j - x_i


@pytest.mark.parametrize(
    "rows, columns, message",
    [
        (["1 2 2.0 0.0 0.3 -1.0 0.0", "2 1 2.0 0.0 0.3 1.0 0.0"], GRANULAR,
         r"dump.local:11: the contact between particle 1 and particle 2 is listed twice with different values"),
        (["1 9 2.0 0.0 0.3 -1.0 0.0"], GRANULAR, r"dump.local:10: contact refers to atom id 9, which is not in the atom dump"),
        (["1 2 2.0 0.0 0.3 0.0 0.0"], GRANULAR, r"dump.local:10: the two centres of this contact coincide"),
        (["1 2 2.0 0.0"], "c_pa[1] c_pa[2] c_pf[1] c_pf[2]", r"dump.local:1: expected the 7 columns id1 id2 fn ftx fty dx dy"),
    ],
)
def test_granular_contact_errors(tmp_path, rows, columns, message):
    entries = read_dump_frame(local(tmp_path, rows, columns=columns), "ENTRIES")
    with pytest.raises(DataFormatError, match=message):
        granular_contacts(entries, np.array([1, 2, 3]), np.full(3, 0.5))


def test_read_dump_frame_wants_one_frame(tmp_path):
    fr = read_dump_frame(dump(tmp_path, frame(7, ATOMS)))
    assert fr.timestep == 7 and fr.table.names[:2] == ("id", "type") and fr.flags == ("pp", "pp")
    np.testing.assert_array_equal(fr.bounds, [[0, 4], [0, 2]])
    with pytest.raises(DataFormatError, match=r"dump.atoms:12: expected one frame, found a second \(timestep 5\)"):
        read_dump_frame(dump(tmp_path, frame(0, ATOMS) + frame(5, ATOMS)))
    with pytest.raises(ValueError, match=r"item must be 'ATOMS' or 'ENTRIES' \(got 'BONDS'\)"):
        read_dump_frame(dump(tmp_path, frame(0, ATOMS)), "BONDS")


def _lammps():
    try:
        lib = glob.glob(os.path.join(sys.prefix, "lib", "libmpi.so.12*"))
        if lib:
            ctypes.CDLL(lib[0], mode=ctypes.RTLD_GLOBAL)
        from lammps import lammps
    except (ImportError, OSError) as exc:  # pragma: no cover - environment dependent
        pytest.skip(f"LAMMPS Python module not usable: {exc}")
    return lammps


@pytest.mark.lammps
@pytest.mark.parametrize("bidisperse", [False, True])
def test_real_lammps_stress_atom_equals_contact_stress(tmp_path, bidisperse):
    """LAMMPS stress/atom (virial, half of each pair to each atom; xy = r_x f_y) against
    the stress from the dumped pair forces (pair/local fx fy = normal part, p1 p2 =
    tangential part): xx, yy equal per atom for equal radii and in sum always; the
    symmetric xy equals LAMMPS' xy minus half the contact torque."""
    lammps = _lammps()
    lmp = lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    d = "set type 2 diameter 1.15" if bidisperse else ""
    script = f"""
    units lj
    dimension 2
    boundary p p p
    atom_style sphere
    comm_modify vel yes
    newton off
    lattice sq 1.0
    region box block 0 5 0 4 -0.5 0.5
    create_box 2 box
    create_atoms 1 box
    set group all diameter 1.05
    set type 1 type/fraction 2 0.5 7
    {d}
    set group all density/disc 1.0
    displace_atoms all random 0.03 0.03 0 42
    pair_style granular
    pair_coeff * * hooke 1000.0 0.0 tangential linear_history 500.0 0.0 0.5
    fix integ all nve/sphere disc
    fix e2d all enforce2d
    velocity all create 0.01 5
    timestep 0.001
    compute s all stress/atom NULL virial
    compute pa all property/local patom1 patom2
    compute pf all pair/local fx fy p1 p2
    run 50
    dump d1 all custom 1 {tmp_path}/atoms.dump id x y radius c_s[1] c_s[2] c_s[4]
    dump_modify d1 format float %.17g
    dump d2 all local 1 {tmp_path}/local.dump c_pa[1] c_pa[2] c_pf[1] c_pf[2] c_pf[3] c_pf[4]
    dump_modify d2 format float %.17g
    run 0
    """
    try:
        for line in script.strip().splitlines():
            lmp.command(line.strip())
    finally:
        lmp.close()
    from_atoms = read_lammps_dump(tmp_path / "atoms.dump")[0]
    c = read_lammps_dump(tmp_path / "atoms.dump", tmp_path / "local.dump")[0].contacts
    assert len(c) > 20
    lammps_moment = from_atoms.stress * from_atoms.areas[:, None]
    assert lammps_moment[:, 0].sum() < 0 and lammps_moment[:, 1].sum() < 0  # compressed
    n = from_atoms.n_particles
    mine = stress_from_contacts(n, c, 1.0)
    torque = np.zeros(n)  # sum_c (r x f) per particle, r the branch to the midpoint
    branch = 0.5 * (c.branch_i - c.branch_j)
    cross = branch[:, 0] * c.force[:, 1] - branch[:, 1] * c.force[:, 0]
    np.add.at(torque, c.i, cross)
    np.add.at(torque, c.j, cross)
    scale = np.abs(lammps_moment).max()
    if bidisperse:
        np.testing.assert_allclose(mine.sum(0)[:2], lammps_moment.sum(0)[:2], rtol=1e-10)
        np.testing.assert_allclose(contact_virial(c)[:2], lammps_moment.sum(0)[:2], rtol=1e-10)
        np.testing.assert_allclose(contact_virial(c)[2], (lammps_moment[:, 2] - 0.5 * torque).sum(), atol=1e-10 * scale)
    else:
        np.testing.assert_allclose(mine[:, :2], lammps_moment[:, :2], atol=1e-10 * scale)
        np.testing.assert_allclose(mine[:, 2], lammps_moment[:, 2] - 0.5 * torque, atol=1e-10 * scale)
        assert np.abs(torque).max() > 1e-3 * scale  # tangential forces are really there
