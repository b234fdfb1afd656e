"""Triclinic (sheared) LAMMPS dumps: the bounding box back to the cell, positions in it, contacts
across its tilted faces, the known answers through a dump, and a real sheared LAMMPS box."""

from __future__ import annotations

import numpy as np
import pytest

from stresscorr import Box
from stresscorr.correlation import StressCorrelation
from stresscorr.io.lammps_dump import LammpsDumpReader, read_lammps_dump

ONE = {"nthreads": 1}


def bounds_lines(cell: Box) -> list[str]:
    """LAMMPS' triclinic ``BOX BOUNDS`` lines of a 2D cell: its bounding box and the tilts (xz = yz = 0)."""
    (xlo, ylo), (lx, ly), (xy,) = cell.origin, cell.lengths, cell.tilt
    return [f"{xlo + min(0.0, xy)!r} {xlo + lx + max(0.0, xy)!r} {xy!r}", f"{ylo!r} {ylo + ly!r} 0.0", "-0.5 0.5 0.0"]


def triclinic_dump(path, cell: Box, frames, *, coords="x y", flags="pp pp pp"):
    """``frames``: ``(timestep, positions, stress x area (N, 3))``; ``coords``: the position columns written."""
    lines = []
    for timestep, positions, moment in frames:
        cols = positions if coords != "xs ys" else cell.fractional(positions)
        lines += ["ITEM: TIMESTEP", str(timestep), "ITEM: NUMBER OF ATOMS", str(len(positions)),
                  f"ITEM: BOX BOUNDS xy xz yz {flags}", *bounds_lines(cell),
                  f"ITEM: ATOMS id {coords} radius c_s[1] c_s[2] c_s[4]"]
        lines += [" ".join(repr(float(v)) for v in (k + 1, *p, 0.5, *m)) for k, (p, m) in enumerate(zip(cols, moment))]
    path.write_text("\n".join(lines) + "\n")
    return path


def lattice(cell: Box, n: int) -> np.ndarray:
    k = np.meshgrid(np.arange(n) / n, np.arange(n) / n, indexing="ij")
    return cell.cartesian(np.stack([c.ravel() for c in k], axis=1))


@pytest.mark.parametrize("xy", [2.5, -3.0])
def test_the_bounding_box_is_read_back_to_the_cell(tmp_path, xy):
    cell = Box((12.0, 10.0), origin=(-1.0, 2.0), tilt=(xy,))
    rng = np.random.default_rng(1)
    r = cell.cartesian(rng.uniform(0, 1, (50, 2)))
    moment = rng.normal(size=(50, 3))
    path = triclinic_dump(tmp_path / "d.dump", cell, [(0, r, moment)])
    (s,) = read_lammps_dump(path)
    assert s.cell == cell and s.periodic
    np.testing.assert_allclose(s.positions, r, atol=1e-12)
    np.testing.assert_allclose(s.stress * s.areas[:, None], moment, rtol=1e-12)
    np.testing.assert_allclose(s.areas, 120.0 / 50)  # box area / N: lx ly, whatever the tilt
    # scaled coordinates are the cell's fractional coordinates; unwrapped ones are wrapped back into it
    (scaled,) = read_lammps_dump(triclinic_dump(tmp_path / "s.dump", cell, [(0, r, moment)], coords="xs ys"))
    np.testing.assert_allclose(scaled.positions, r, atol=1e-12)
    images = r + rng.integers(-2, 3, (50, 2)) @ cell.edges
    (unwrapped,) = read_lammps_dump(triclinic_dump(tmp_path / "u.dump", cell, [(0, images, moment)], coords="xu yu"))
    np.testing.assert_allclose(unwrapped.positions, r, atol=1e-11)
    # a bounded triclinic box: atoms outside the cell are refused, naming the tilt
    outside = r.copy()
    outside[3] += 0.5 * cell.edges[0] + 0.6 * cell.edges[0]
    with pytest.raises(Exception, match=r"atom id 4 at .* lies outside the box \[-1, 11\) x \[2, 12\) tilted by xy"):
        read_lammps_dump(triclinic_dump(tmp_path / "b.dump", cell, [(0, outside, moment)], flags="ff ff pp"))


def test_a_zero_tilt_triclinic_dump_reads_as_the_orthogonal_dump(tmp_path):
    cell = Box((6.0, 5.0))
    rng = np.random.default_rng(2)
    r, m = cell.cartesian(rng.uniform(0, 1, (30, 2))), rng.normal(size=(30, 3))
    (tri,) = read_lammps_dump(triclinic_dump(tmp_path / "t.dump", Box((6.0, 5.0), tilt=0.0), [(0, r, m)]))
    text = (tmp_path / "t.dump").read_text().replace("BOX BOUNDS xy xz yz", "BOX BOUNDS")
    text = text.replace("0.0 6.0 0.0\n", "0.0 6.0\n").replace("0.0 5.0 0.0\n", "0.0 5.0\n").replace("-0.5 0.5 0.0\n", "-0.5 0.5\n")
    (tmp_path / "o.dump").write_text(text)
    (ortho,) = read_lammps_dump(tmp_path / "o.dump")
    assert tri.cell == ortho.cell == cell
    for name in ("positions", "stress", "areas"):
        np.testing.assert_array_equal(getattr(tri, name), getattr(ortho, name))


def test_contacts_across_a_tilted_face_take_the_minimum_image(tmp_path):
    cell = Box((4.0, 4.0), tilt=(1.0,))
    # atom 1 near the bottom face, atom 2 near the top: across y their images are shifted by b = (1, 4)
    r = np.array([[1.6, 0.2], [1.2 + 0.3 + 0.5, 3.8]])  # atom 2 - b = (1.0, -0.2): 0.63 from atom 1
    atoms = triclinic_dump(tmp_path / "a.dump", cell, [(0, r, np.zeros((2, 3)))])
    local = tmp_path / "c.dump"
    local.write_text("\n".join(["ITEM: TIMESTEP", "0", "ITEM: NUMBER OF ENTRIES", "1", "ITEM: BOX BOUNDS xy xz yz pp pp pp",
                                *bounds_lines(cell), "ITEM: ENTRIES c_pa[1] c_pa[2] c_pf[1] c_pf[2]", "1 2 0.3 -0.1"]) + "\n")
    (s,) = LammpsDumpReader(atoms, local)
    d = (r[1] - cell.edges[1]) - r[0]
    np.testing.assert_allclose(s.contacts.branch_i - s.contacts.branch_j, d[None], atol=1e-12)
    np.testing.assert_allclose(s.contacts.branch_i, 0.5 * d[None], atol=1e-12)  # equal radii: half way


def test_a_plane_wave_in_a_triclinic_dump_peaks_at_its_reciprocal_vector_with_its_amplitude(tmp_path):
    """The must-show of the sheared cells: sigma_xx = A cos(q0 . r), q0 = 2 pi H^-T (3, -2)."""
    cell = Box((30.0, 26.0), origin=(0.0, 0.0), tilt=(-2.6,))  # a 10% shear
    n, m, amp = 32, 24, 0.8
    r = lattice(cell, n)
    q0 = cell.reciprocal @ np.array([3, -2])
    area = cell.volume / len(r)
    moment = np.zeros((len(r), 3))
    moment[:, 0] = amp * np.cos(r @ q0) * area  # stress x area, as stress/atom writes it
    (s,) = read_lammps_dump(triclinic_dump(tmp_path / "w.dump", cell, [(0, r, moment)]))
    est = StressCorrelation(m, finufft_opts=ONE).compute(s)
    c = est.component("xxxx")[0]
    i, j = m // 2 + 3, m // 2 - 2
    assert np.unravel_index(np.argmax(c), c.shape) in ((i, j), (m - i, m - j))
    np.testing.assert_allclose([est.qx[i, j], est.qy[i, j]], q0, rtol=1e-12)
    assert c[i, j] / (amp**2 * cell.volume / 4) == pytest.approx(1.0, abs=1e-8)
    assert np.sort(c.ravel())[-3] < 1e-9 * c[i, j]  # nothing but +-q0


def test_white_noise_in_a_triclinic_dump_is_flat(tmp_path):
    cell = Box((30.0, 26.0), tilt=(-2.6,))
    rng = np.random.default_rng(3)
    n = 2000
    frames = [(t, cell.cartesian(rng.uniform(0, 1, (n, 2))), rng.normal(size=(n, 3)) * cell.volume / n) for t in range(4)]
    est = StressCorrelation(32, band=(0.0, 1.5), n_theta=8, finufft_opts=ONE)
    for s in read_lammps_dump(triclinic_dump(tmp_path / "n.dump", cell, frames)):
        est.compute(s, reset=False)
    c = est.component("xxxx")[0].ravel()
    c = np.delete(c, np.ravel_multi_index((16, 16), (32, 32)))
    assert c.mean() == pytest.approx(cell.volume / n, rel=0.05)  # (V / N) sigma^2, sigma = 1
    np.testing.assert_allclose(est.angular_profile()["xxxx"], cell.volume / n, rtol=0.2)


# ------------------------------------------------------------------ real LAMMPS
@pytest.mark.lammps
def test_real_lammps_sheared_box_reads_back_to_its_cell(tmp_path):
    """A box sheared by ``fix deform xy``: the reader's cell and positions agree with LAMMPS' own
    ``xs ys`` (fractional) and ``x y`` columns and with its ``lx ly xy``."""
    from stresscorr.samples.runner import load_lammps

    try:
        lammps = load_lammps()
    except ImportError as exc:  # pragma: no cover - environment dependent
        pytest.skip(f"LAMMPS Python module not usable: {exc}")
    lmp = lammps.lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    script = f"""
    units lj
    dimension 2
    boundary p p p
    atom_style atomic
    lattice hex 0.9
    region box prism 0 8 0 5 -0.5 0.5 0 0 0
    create_box 1 box
    create_atoms 1 box
    mass 1 1.0
    pair_style lj/cut 2.5
    pair_coeff 1 1 1.0 1.0
    displace_atoms all random 0.05 0.05 0 7
    compute s all stress/atom NULL virial
    fix integ all nve
    fix e2d all enforce2d
    fix shear all deform 1 xy erate -0.2 remap x
    timestep 0.005
    run 100
    dump d all custom 1 {tmp_path}/sheared.dump id x y xs ys c_s[1] c_s[2] c_s[4]
    dump_modify d format float %.17g sort id
    run 0
    """
    try:
        for line in script.strip().splitlines():
            lmp.command(line.strip())
        lx, ly, xy = (lmp.get_thermo(k) for k in ("lx", "ly", "xy"))
        xlo, ylo = lmp.get_thermo("xlo"), lmp.get_thermo("ylo")
    finally:
        lmp.close()
    assert xy < 0
    (s,) = read_lammps_dump(tmp_path / "sheared.dump")
    np.testing.assert_allclose(s.cell.lengths, (lx, ly), rtol=1e-12)
    np.testing.assert_allclose(s.cell.tilt, (xy,), rtol=1e-12)
    np.testing.assert_allclose(s.cell.origin, (xlo, ylo), atol=1e-12)
    text = (tmp_path / "sheared.dump").read_text().splitlines()
    rows = np.array([[float(v) for v in line.split()] for line in text[text.index(next(t for t in text if t.startswith("ITEM: ATOMS"))) + 1:]])
    np.testing.assert_allclose(s.cell.fractional(rows[:, 1:3]), rows[:, 3:5], atol=1e-9)  # LAMMPS' xs ys
    np.testing.assert_allclose(s.positions, s.cell.wrap(rows[:, 1:3]), atol=1e-12)
