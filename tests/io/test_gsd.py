"""HOOMD GSD trajectories written with the gsd package and read back."""

import numpy as np
import pytest

gsd_hoomd = pytest.importorskip("gsd.hoomd")

from stresscorr.box import Box  # noqa: E402
from stresscorr.io.errors import DataFormatError  # noqa: E402
from stresscorr.io.readers import open_frames  # noqa: E402

KEY = "particles/md/pair/LJ/virials"
HOOMD_BOX = [4.0, 3.0, 2.0, 0.25, -0.125, 0.375]  # Lx Ly Lz and HOOMD's fractional tilts xy xz yz (exact in float32)


def hoomd_positions(box, frac):
    """Positions H (s - 1/2) of HOOMD's centred box for fractional coordinates s."""
    lx, ly, lz, xy, xz, yz = box
    h = np.array([[lx, xy * ly, xz * lz], [0, ly, yz * lz], [0, 0, lz]])
    return (np.asarray(frac) - 0.5) @ h.T


def write(path, frames):
    with gsd_hoomd.open(str(path), mode="w") as traj:
        for step, box, pos, logs, extra in frames:
            f = gsd_hoomd.Frame()
            f.configuration.step = step
            f.configuration.box = box
            f.configuration.dimensions = 2 if box[2] == 0 else 3
            f.particles.N = len(pos)
            f.particles.position = np.asarray(pos, dtype=np.float32)
            for key, value in logs.items():
                f.log[key] = value
            for key, value in extra.items():
                setattr(f.particles, key, value)
            traj.append(f)
    return path


@pytest.fixture
def three_d(tmp_path):
    rng = np.random.default_rng(1)
    frac = rng.uniform(0.05, 0.95, (5, 3))
    pos = hoomd_positions(HOOMD_BOX, frac)
    w0, w1 = rng.normal(size=(5, 6)), rng.normal(size=(5, 6))
    path = write(tmp_path / "t.gsd", [(100, HOOMD_BOX, pos, {KEY: w0}, {"diameter": np.full(5, 0.8, np.float32)}),
                                      (200, HOOMD_BOX, pos, {KEY: w1}, {})])
    return path, frac, pos.astype(np.float32).astype(float), (w0, w1)


def test_tilted_3d_box_positions_and_virial_order(three_d):
    path, frac, pos, (w0, w1) = three_d
    reader = open_frames(path, format="gsd")
    assert reader.frames == (100, 200)
    s = reader[0]
    lx, ly, lz, xy, xz, yz = HOOMD_BOX
    tilt = (xy * ly, xz * lz, yz * lz)  # LAMMPS' tilts from HOOMD's fractional ones
    expected = Box((lx, ly, lz), origin=(-(lx + tilt[0] + tilt[1]) / 2, -(ly + tilt[2]) / 2, -lz / 2), tilt=tilt)
    assert s.cell == expected
    np.testing.assert_allclose(s.positions, pos, atol=1e-6)
    np.testing.assert_allclose(s.cell.fractional(s.positions), frac, atol=1e-6)
    np.testing.assert_allclose(s.volumes, np.full(5, lx * ly * lz / 5))
    # HOOMD (xx, xy, xz, yy, yz, zz), pressure-like -> Voigt (xx, yy, zz, yz, xz, xy), tension positive
    np.testing.assert_allclose(s.stress * s.volumes[:, None], -w0[:, [0, 3, 5, 4, 2, 1]], rtol=1e-12)
    np.testing.assert_allclose(s.radii, 0.4, rtol=1e-6)
    t = reader[1]
    np.testing.assert_allclose(t.stress * t.volumes[:, None], -w1[:, [0, 3, 5, 4, 2, 1]], rtol=1e-12)
    (plus, _) = open_frames(path, format="gsd", virial_sign=1)
    np.testing.assert_allclose(plus.stress, -s.stress)
    assert s.metadata["virial_keys"] == [KEY] and s.metadata["frame"] == 100


def test_two_d_file(tmp_path):
    box = [5.0, 4.0, 0.0, 0.375, 0.0, 0.0]
    frac = np.array([[0.1, 0.2, 0.5], [0.7, 0.9, 0.5], [0.5, 0.5, 0.5]])
    pos = hoomd_positions(box, frac)
    pos[:, 2] = 0.0
    w = np.arange(18.0).reshape(3, 6)
    (s,) = open_frames(write(tmp_path / "2d.gsd", [(0, box, pos, {KEY: w}, {})]), format="gsd")
    assert s.dim == 2
    assert s.cell == Box((5.0, 4.0), origin=(-(5.0 + 0.375 * 4.0) / 2, -2.0), tilt=(0.375 * 4.0,))
    np.testing.assert_allclose(s.positions, pos[:, :2], atol=1e-6)
    np.testing.assert_allclose(s.stress * s.areas[:, None], -w[:, [0, 3, 1]])
    assert s.radii is None


def test_virial_keys_added_and_named(tmp_path):
    pos = hoomd_positions(HOOMD_BOX, np.full((2, 3), 0.5))
    a, b = np.ones((2, 6)), 2 * np.ones((2, 6))
    path = write(tmp_path / "two.gsd", [(0, HOOMD_BOX, pos, {KEY: a, "particles/md/bond/Harmonic/virials": b}, {})])
    with pytest.raises(DataFormatError, match=r"2 per-particle virial log entries .*name the one to use") as info:
        open_frames(path, format="gsd")
    assert info.value.path == str(path)
    (one,) = open_frames(path, format="gsd", virial_key="log/" + KEY)
    (both,) = open_frames(path, format="gsd", virial_key=[KEY, "particles/md/bond/Harmonic/virials"])
    np.testing.assert_allclose(both.stress, 3 * one.stress)
    with pytest.raises(DataFormatError, match=r"no log entry 'nope'"):
        open_frames(path, format="gsd", virial_key="nope")


def test_no_virials_and_bad_values(tmp_path):
    pos = hoomd_positions(HOOMD_BOX, np.full((2, 3), 0.5))
    path = write(tmp_path / "none.gsd", [(0, HOOMD_BOX, pos, {}, {})])
    with pytest.raises(DataFormatError, match=r"no per-particle virial log entries .*log them") as info:
        open_frames(path, format="gsd")
    assert str(info.value).startswith(f"{path}: frame 0 (step 0)")
    w = np.ones((2, 6))
    w[1, 3] = np.nan
    bad = write(tmp_path / "nan.gsd", [(0, HOOMD_BOX, pos, {KEY: w}, {})])
    with pytest.raises(DataFormatError, match=r"frame 0 \(step 0\): log entry .* of particle 1 is not finite: 'nan'"):
        open_frames(bad, format="gsd")
    not_gsd = tmp_path / "x.gsd"
    not_gsd.write_text("hello")
    with pytest.raises(DataFormatError, match=r"x\.gsd: not a readable GSD file") as info:
        open_frames(not_gsd, format="gsd")
    assert info.value.path == str(not_gsd)
    with pytest.raises(ValueError, match="virial_sign must be -1"):
        open_frames(path, format="gsd", virial_sign=2)
