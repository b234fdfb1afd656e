"""LAMMPS dumps of 3D runs, stress x volume: six stress components (Voigt reordering), the
per-atom volume (or V/N), triclinic and orthogonal boxes, the dimension of a frame, 3D contacts.
(Dumps of 2D runs, stress x area: test_lammps_dump.py, test_lammps_triclinic.py, test_lammps_frames.py.)"""

from pathlib import Path

import numpy as np
import pytest

from stresscorr.box import Box
from stresscorr.io.errors import DataFormatError
from stresscorr.io.readers import open_frames

LO = (0.0, 0.0, 0.0)
HI = (4.0, 3.0, 2.0)
TILT = (0.5, 0.3, -0.2)  # xy xz yz
# id, (x, y, z), c_s[1..6] (LAMMPS order xx yy zz xy xz yz), volume
ATOMS = [
    (2, (1.0, 1.5, 0.5), (-1.0, -2.0, -3.0, 0.4, 0.5, 0.6), 7.5),
    (1, (0.5, 0.5, 1.5), (-4.0, -5.0, -6.0, 0.1, 0.2, 0.3), 8.0),
    (3, (3.0, 2.0, 1.0), (1.0, 2.0, 3.0, 4.0, 5.0, 6.0), 8.5),
]


def bounding_box(lo, hi, tilt):
    """LAMMPS' ``ITEM: BOX BOUNDS xy xz yz`` lines: the bounding box of the tilted cell and the tilts."""
    xy, xz, yz = tilt
    return [
        f"{lo[0] + min(0.0, xy, xz, xy + xz)!r} {hi[0] + max(0.0, xy, xz, xy + xz)!r} {xy!r}",
        f"{lo[1] + min(0.0, yz)!r} {hi[1] + max(0.0, yz)!r} {xz!r}",
        f"{lo[2]!r} {hi[2]!r} {yz!r}",
    ]


def write_dump(path: Path, *, tilt=TILT, flags="pp pp pp", columns="id type x y z c_vor[1] c_s[1] c_s[2] c_s[3] c_s[4] c_s[5] c_s[6]",
               timestep=100, atoms=ATOMS, positions=None) -> Path:
    head = "ITEM: BOX BOUNDS xy xz yz " + flags if tilt is not None else "ITEM: BOX BOUNDS " + flags
    bounds = bounding_box(LO, HI, tilt) if tilt is not None else [f"{a} {b}" for a, b in zip(LO, HI)]
    lines = ["ITEM: TIMESTEP", str(timestep), "ITEM: NUMBER OF ATOMS", str(len(atoms)), head, *bounds, "ITEM: ATOMS " + columns]
    for k, (i, xyz, s, v) in enumerate(atoms):
        if positions is not None:
            xyz = positions[k]
        lines.append(" ".join([str(i), "1", *(repr(float(c)) for c in xyz), repr(v), *(repr(c) for c in s)]))
    path.write_text("\n".join(lines) + "\n")
    return path


def by_id(sample):
    return {int(i): p for p, i in enumerate(sample.metadata["ids"])}


def test_triclinic_3d_dump_voigt_order_and_volumes(tmp_path):
    (s,) = open_frames(write_dump(tmp_path / "d.dump"), format="lammps-dump", volume="c_vor[1]")
    assert s.dim == 3 and s.periodic
    assert s.cell == Box(tuple(h - l for h, l in zip(HI, LO)), origin=LO, tilt=TILT)
    where = by_id(s)
    for i, xyz, c, v in ATOMS:
        p = where[i]
        np.testing.assert_allclose(s.positions[p], xyz, rtol=0, atol=1e-12)
        assert s.volumes[p] == v
        # Voigt (xx, yy, zz, yz, xz, xy) = LAMMPS [1] [2] [3] [6] [5] [4], divided by the volume
        np.testing.assert_allclose(s.stress[p], np.array([c[0], c[1], c[2], c[5], c[4], c[3]]) / v, rtol=1e-15)
    assert s.metadata["stress_columns"] == ["c_s[1]", "c_s[2]", "c_s[3]", "c_s[6]", "c_s[5]", "c_s[4]"]


def test_default_volume_is_box_volume_over_n_and_area_is_accepted(tmp_path):
    path = write_dump(tmp_path / "d.dump")
    (s,) = open_frames(path, format="lammps-dump")
    np.testing.assert_allclose(s.volumes, np.full(3, 4.0 * 3.0 * 2.0 / 3))
    (t,) = open_frames(path, format="lammps-dump", area="c_vor[1]")
    np.testing.assert_array_equal(t.volumes, [8.0, 7.5, 8.5])
    with pytest.raises(ValueError, match="give area or volume, not both"):
        open_frames(path, format="lammps-dump", area="c_vor[1]", volume="c_vor[1]")


def test_scaled_and_unwrapped_positions(tmp_path):
    cell = Box(tuple(h - l for h, l in zip(HI, LO)), origin=LO, tilt=TILT)
    xyz = np.array([a[1] for a in ATOMS])
    frac = cell.fractional(xyz)
    (s,) = open_frames(write_dump(tmp_path / "s.dump", columns="id type xs ys zs c_vor[1] c_s[1] c_s[2] c_s[3] c_s[4] c_s[5] c_s[6]",
                                  positions=frac), format="lammps-dump")
    where = by_id(s)
    for i, p, *_ in ATOMS:
        np.testing.assert_allclose(s.positions[where[i]], p, atol=1e-12)
    # unwrapped: one atom two cells away along c, one along -a: wrapped back
    shifted = xyz + np.array([[0, 0, 0], [2 * TILT[1], 2 * TILT[2], 2 * (HI[2] - LO[2])], [-(HI[0] - LO[0]), 0, 0]])
    (u,) = open_frames(write_dump(tmp_path / "u.dump", columns="id type xu yu zu c_vor[1] c_s[1] c_s[2] c_s[3] c_s[4] c_s[5] c_s[6]",
                                  positions=shifted), format="lammps-dump")
    where = by_id(u)
    for i, p, *_ in ATOMS:
        np.testing.assert_allclose(u.positions[where[i]], p, atol=1e-12)


def test_orthogonal_3d_and_explicit_voigt_columns(tmp_path):
    path = write_dump(tmp_path / "o.dump", tilt=None)
    (s,) = open_frames(path, format="lammps-dump")
    assert not s.cell.tilted and s.box == (4.0, 3.0, 2.0)
    explicit = ["c_s[1]", "c_s[2]", "c_s[3]", "c_s[6]", "c_s[5]", "c_s[4]"]
    (t,) = open_frames(path, format="lammps-dump", stress_columns=explicit)
    np.testing.assert_array_equal(s.stress, t.stress)
    # two parts added (a virial split into pair and fix parts)
    (two,) = open_frames(path, format="lammps-dump", stress_columns=["c_s", "c_s"])
    np.testing.assert_allclose(two.stress, 2 * s.stress)
    with pytest.raises(ValueError, match="in sixes"):
        open_frames(path, format="lammps-dump", stress_columns=explicit[:3])


def test_kinetic_3d(tmp_path):
    atoms = [(i, xyz, s, v) for i, xyz, s, v in ATOMS]
    path = write_dump(tmp_path / "k.dump", tilt=None, atoms=atoms,
                      columns="id type x y z c_vor[1] c_s[1] c_s[2] c_s[3] c_s[4] c_s[5] c_s[6]")
    lines = path.read_text().splitlines()
    lines[8] += " mass vx vy vz"
    for k in range(9, 12):
        lines[k] += " 2.0 1.0 2.0 3.0"
    path.write_text("\n".join(lines) + "\n")
    (plain,) = open_frames(path, format="lammps-dump")
    (kin,) = open_frames(path, format="lammps-dump", kinetic=True)
    v = np.array([1.0, 2.0, 3.0])
    kinetic = -2.0 * np.array([v[0] * v[0], v[1] * v[1], v[2] * v[2], v[1] * v[2], v[0] * v[2], v[0] * v[1]])
    np.testing.assert_allclose(kin.stress - plain.stress, np.tile(kinetic, (3, 1)) / plain.volumes[:, None])


def test_dimension_option(tmp_path):
    path = write_dump(tmp_path / "o.dump", tilt=None)
    (s,) = open_frames(path, format="lammps-dump", dimension=2)  # a 2D run that dumped z
    assert s.dim == 2 and s.stress.shape == (3, 3)
    flat = tmp_path / "flat.dump"
    flat.write_text(path.read_text().replace("id type x y z", "id type x y q"))
    with pytest.raises(DataFormatError, match=r"dimension=3 needs x y z") as info:
        open_frames(flat, format="lammps-dump", dimension=3)
    assert info.value.path == str(flat)
    with pytest.raises(ValueError, match="dimension must be None, 2 or 3"):
        open_frames(path, format="lammps-dump", dimension=4)


def test_frames_of_mixed_dimension_are_refused(tmp_path):
    a = write_dump(tmp_path / "a.dump", tilt=None, timestep=0)
    b = tmp_path / "b.dump"
    b.write_text(write_dump(tmp_path / "tmp.dump", tilt=None, timestep=5).read_text().replace("id type x y z", "id type x y q"))
    with pytest.raises(DataFormatError, match=r"timestep 5 is 2D .* but timestep 0 of .*a\.dump is 3D") as info:
        open_frames([a, b], format="lammps-dump")
    assert info.value.path == str(b)


@pytest.mark.parametrize("flags, message", [("pp pp ff", r"mixed periodicity \('pp', 'pp', 'ff'\)")])
def test_mixed_periodicity_refused(tmp_path, flags, message):
    path = write_dump(tmp_path / "d.dump", flags=flags)
    with pytest.raises(DataFormatError, match=message) as info:
        open_frames(path, format="lammps-dump")
    assert info.value.path == str(path) and info.value.line == 1


def test_bounded_3d_box_refuses_atoms_outside(tmp_path):
    path = write_dump(tmp_path / "d.dump", flags="ff ff ff", positions=[(1.0, 1.5, 0.5), (0.5, 0.5, 1.5), (3.0, 2.0, 9.0)])
    with pytest.raises(DataFormatError, match=r"atom id 3 at \(3.0, 2.0, 9.0\) lies outside the box") as info:
        open_frames(path, format="lammps-dump")
    assert info.value.line == 12
    ok = write_dump(tmp_path / "ok.dump", flags="ff ff ff")
    (s,) = open_frames(ok, format="lammps-dump")
    assert s.periodic is False and s.dim == 3


@pytest.mark.parametrize("edit, message, line", [
    (lambda ls: ls[:11] + [ls[11].rsplit(" ", 1)[0]], r"expected 12 fields", 12),
    (lambda ls: ls[:10] + [ls[10].replace("-4.0", "nan")] + ls[11:], r"is not finite: 'nan'", 11),
    (lambda ls: ls[:5] + ["0 4.8"] + ls[6:], r"expected two finite box bounds and a tilt factor", 6),
])
def test_bad_3d_dumps_name_file_and_line(tmp_path, edit, message, line):
    path = write_dump(tmp_path / "d.dump")
    path.write_text("\n".join(edit(path.read_text().splitlines())) + "\n")
    with pytest.raises(DataFormatError, match=message) as info:
        open_frames(path, format="lammps-dump")
    assert info.value.path == str(path) and info.value.line == line


def test_missing_stress_columns_3d(tmp_path):
    path = write_dump(tmp_path / "d.dump", columns="id type x y z c_vor[1] c_s[1] c_s[2] c_s[3] c_s[4] c_s[5] c_q[6]")
    with pytest.raises(DataFormatError, match=r"no per-atom stress columns \(c_<name>\[1\], \[2\], \[3\], \[4\], \[5\], \[6\]\)"):
        open_frames(path, format="lammps-dump")


# ----------------------------------------------------------------- 3D contacts
def contact_files(tmp_path: Path, with_stress: bool):
    """Two touching spheres across the periodic face along x, a third touching the first along z."""
    radius = 0.5
    xyz = {1: (0.2, 1.0, 1.0), 2: (3.4, 1.0, 1.0), 3: (0.2, 1.0, 1.9)}  # 2 is 0.8 from 1 through the face
    cols = "id type x y z radius" + (" c_s[1] c_s[2] c_s[3] c_s[4] c_s[5] c_s[6]" if with_stress else "")
    atoms = ["ITEM: TIMESTEP", "0", "ITEM: NUMBER OF ATOMS", "3", "ITEM: BOX BOUNDS pp pp pp", "0 4", "0 2", "0 2.5",
             "ITEM: ATOMS " + cols]
    for i, p in xyz.items():
        atoms.append(f"{i} 1 {p[0]} {p[1]} {p[2]} {radius}" + (" 0 0 0 0 0 0" if with_stress else ""))
    forces = [(1, 2, (1.0, 0.2, -0.1)), (1, 3, (0.05, 0.0, -2.0))]  # force on id1 by id2
    local = ["ITEM: TIMESTEP", "0", "ITEM: NUMBER OF ENTRIES", "3", "ITEM: BOX BOUNDS pp pp pp", "0 4", "0 2", "0 2.5",
             "ITEM: ENTRIES c_pa[1] c_pa[2] c_pf[1] c_pf[2] c_pf[3]"]
    for a, b, f in forces:
        local.append(f"{a} {b} {f[0]} {f[1]} {f[2]}")
    local.append(f"2 1 {-forces[0][2][0]} {-forces[0][2][1]} {-forces[0][2][2]}")  # listed twice (newton off)
    (tmp_path / "a.dump").write_text("\n".join(atoms) + "\n")
    (tmp_path / "c.dump").write_text("\n".join(local) + "\n")
    return [tmp_path / "a.dump", tmp_path / "c.dump"], forces


def test_3d_contacts_and_stress_from_them(tmp_path):
    paths, forces = contact_files(tmp_path, with_stress=False)
    (s,) = open_frames(paths, format="lammps-dump")
    c = s.contacts
    assert len(c) == 2 and c.dim == 3
    np.testing.assert_allclose(c.force, [f for *_, f in forces])
    # 1 -> 2 through the x face: separation (-0.8, 0, 0), contact point halfway (equal radii)
    np.testing.assert_allclose(c.branch_i[0], (-0.4, 0, 0), atol=1e-12)
    np.testing.assert_allclose(c.branch_j[0], (0.4, 0, 0), atol=1e-12)
    np.testing.assert_allclose(c.branch_i[1], (0, 0, 0.45), atol=1e-12)
    # sum of stress x volume = sum over contacts of sym(l (x) f), l = branch_i - branch_j
    total = np.sum(s.stress * s.volumes[:, None], axis=0)
    expected = np.zeros(6)
    for l, f in ((c.branch_i[k] - c.branch_j[k], c.force[k]) for k in range(2)):
        t = 0.5 * (np.outer(l, f) + np.outer(f, l))
        expected += [t[0, 0], t[1, 1], t[2, 2], t[1, 2], t[0, 2], t[0, 1]]
    np.testing.assert_allclose(total, expected, atol=1e-12)


def test_3d_contacts_bad_columns(tmp_path):
    paths, _ = contact_files(tmp_path, with_stress=True)
    with pytest.raises(DataFormatError, match=r"contact columns .* \(id1, id2, fx, fy, fz\[, tx, ty, tz\] of a 3D dump\)") as info:
        open_frames(paths, format="lammps-dump", contact_columns=["c_pa[1]", "c_pa[2]", "c_pf[1]", "c_pf[2]", "c_pf[9]"])
    assert info.value.path == str(paths[1])
    with pytest.raises(ValueError, match=r"^contact_columns must name 5 or 8 columns, got 4"):
        open_frames(paths, format="lammps-dump", contact_columns=["c_pa[1]", "c_pa[2]", "c_pf[1]", "c_pf[2]"])
