"""Box: the value, its geometry, and how Sample, the estimator, the Fourier adapter and the domains use it."""

from __future__ import annotations

import dataclasses
import pickle
import subprocess
import sys

import numpy as np
import pytest

from stresscorr import Box, Sample
from stresscorr.correlation import FourierTransform, StressCorrelation, direct_sum, wavevectors
from stresscorr.domains import Disc, Rectangle, bond_orientational_order, subset

RNG = np.random.default_rng(20261213)


# ---------------------------------------------------------------- the value
def test_defaults_and_stored_types():
    box = Box((2, 3))
    assert box.lengths == (2.0, 3.0) and all(type(v) is float for v in box.lengths)
    assert box.origin == (0.0, 0.0) and box.periodic is True
    assert box.dim == 2 and box.volume == 6.0 and box.area == 6.0
    assert box.upper == (2.0, 3.0)
    np.testing.assert_array_equal(box.edges, np.diag([2.0, 3.0]))
    assert Box([1.0, 2.0, 4.0], origin=(1, 1, 1), periodic=np.bool_(False)).periodic is False


def test_equality_hash_frozen_pickle():
    a = Box((1.0, 2.0), origin=(0.5, 0.0), periodic=False)
    b = Box([1, 2], origin=np.array([0.5, 0.0]), periodic=False)
    assert a == b and hash(a) == hash(b)
    assert a != Box((1.0, 2.0), origin=(0.5, 0.0))
    with pytest.raises(dataclasses.FrozenInstanceError):
        a.lengths = (3.0, 3.0)
    assert pickle.loads(pickle.dumps(a)) == a


def test_three_dimensional_geometry_is_defined():
    """A 3D box is only geometry (no 3D physics yet): volume, images, containment."""
    box = Box((1.0, 2.0, 4.0))
    assert box.dim == 3 and box.volume == 8.0
    with pytest.raises(ValueError, match=r"^a 3D box has a volume, not an area; use Box.volume$"):
        box.area
    np.testing.assert_allclose(box.minimum_image([[0.9, -1.5, 3.0]]), [[-0.1, 0.5, -1.0]])
    assert box.contains([[0.5, 1.0, 3.9], [0.5, 1.0, 4.1]]).tolist() == [True, False]


BOX_CASES = [
    ("negative length", lambda: Box((-1.0, 1.0)), ValueError, r"^box lengths must be > 0, got \(-1.0, 1.0\)$"),
    ("NaN length", lambda: Box((np.nan, 1.0)), ValueError, r"^box contains a non-finite value: box\[0\] = nan$"),
    ("scalar", lambda: Box(1.0), ValueError, r"^box must have shape \(2,\) or \(3,\), got \(\)$"),
    ("four lengths", lambda: Box((1, 1, 1, 1)), ValueError, r"^box must have shape \(2,\) or \(3,\), got \(4,\)$"),
    ("ragged", lambda: Box([[1], [1, 2]]), ValueError, r"^box must have shape \(2,\) or \(3,\), got a ragged sequence$"),
    ("text", lambda: Box(["a", "b"]), TypeError, r"^box must be an array of numbers, got list of dtype <U1$"),
    ("area underflows", lambda: Box((1e-200, 1e-200)), ValueError, r"^box area Lx \* Ly = 0.0 of box \(1e-200, 1e-200\) is not a usable float64 area; rescale the lengths$"),
    ("volume overflows", lambda: Box((1e200, 1e200, 1.0)), ValueError, r"^box volume Lx \* Ly \* Lz = inf of box .* is not a usable float64 volume"),
    ("periodic text", lambda: Box((1, 1), periodic="yes"), TypeError, r"^periodic must be True or False, got 'yes'$"),
    ("origin shape", lambda: Box((1, 1), origin=(0, 0, 0)), ValueError, r"^origin must have shape \(2,\), got \(3,\)$"),
    ("origin NaN", lambda: Box((1, 1), origin=(0, np.nan)), ValueError, r"^origin contains a non-finite value: origin\[1\] = nan$"),
]


@pytest.mark.parametrize("call, exc, message", [c[1:] for c in BOX_CASES], ids=[c[0] for c in BOX_CASES])
def test_box_refuses(call, exc, message):
    with pytest.raises(exc, match=message):
        call()


# ---------------------------------------------------------------- geometry
def test_contains_allows_rounding_on_both_faces():
    box = Box((1.0, 2.0), origin=(-1.0, 0.0))
    points = [[-1.0, 0.0], [0.0, 2.0], [-1.0 - 1e-12, 1.0], [0.0 + 1e-12, 1.0], [-1.1, 1.0], [-0.5, 2.1], [np.nan, 1.0]]
    assert box.contains(points).tolist() == [True, True, True, True, False, False, False]


def test_relative_wrap_and_fractional():
    box = Box((2.0, 4.0), origin=(1.0, -1.0))
    p = np.array([[1.5, 0.0], [3.5, -2.0], [-0.5, 7.0]])
    np.testing.assert_allclose(box.relative(p), p - [1.0, -1.0])
    np.testing.assert_allclose(box.relative(p, wrap=True), [[0.5, 1.0], [0.5, 3.0], [0.5, 0.0]])
    np.testing.assert_allclose(box.wrap(p), [[1.5, 0.0], [1.5, 2.0], [1.5, -1.0]])
    np.testing.assert_allclose(box.fractional(p), [[0.25, 0.25], [1.25, -0.25], [-0.75, 2.0]])
    # mod may round up to exactly L: wrapped to 0, never to L
    tiny = Box((1.0, 1.0))
    wrapped = tiny.relative([[-1e-20, 0.5]], wrap=True)
    assert wrapped[0, 0] == 0.0 and np.all(wrapped < 1.0)


def test_minimum_image_only_when_periodic():
    d = np.array([[0.9, -0.6], [-2.2, 0.1]])
    np.testing.assert_allclose(Box((1.0, 1.0)).minimum_image(d), [[-0.1, 0.4], [-0.2, 0.1]])
    np.testing.assert_array_equal(Box((1.0, 1.0), periodic=False).minimum_image(d), d)


def test_extent_text():
    assert Box((1.0, 2.5), origin=(-1, 0)).extent_text() == "[-1, 0) x [0, 2.5)"


# ---------------------------------------------------------------- Sample
P = np.array([[0.5, 0.5], [1.5, 1.0], [0.1, 1.9]])
S = RNG.normal(size=(3, 3))


def test_sample_from_a_box_equals_sample_from_lengths():
    by_tuple = Sample(P + 1.0, S, (2.0, 2.0), periodic=False, origin=(1.0, 1.0))
    by_box = Sample(P + 1.0, S, Box((2.0, 2.0), origin=(1.0, 1.0), periodic=False))
    for s in (by_tuple, by_box):
        assert s.box == (2.0, 2.0) and s.origin == (1.0, 1.0) and s.periodic is False
        assert s.cell == Box((2.0, 2.0), origin=(1.0, 1.0), periodic=False)
        assert s.dim == 2 and s.box_area == 4.0
    np.testing.assert_array_equal(by_tuple.areas, by_box.areas)
    assert by_tuple.spacing == by_box.spacing


def test_sample_defaults_without_a_box_value():
    s = Sample(P, S, (2.0, 2.0))
    assert s.cell == Box((2.0, 2.0)) and s.origin == (0.0, 0.0) and s.periodic is True


def test_sample_box_must_agree_with_origin_and_periodic():
    cell = Box((2.0, 2.0), origin=(1.0, 1.0), periodic=False)
    assert Sample(P + 1.0, S, cell, origin=(1, 1), periodic=False).cell == cell  # agreeing: fine
    with pytest.raises(ValueError, match=r"^origin = \(0.0, 0.0\) disagrees with the box given, Box\(lengths=\(2.0, 2.0\), origin=\(1.0, 1.0\), periodic=False\); give the origin in the Box only$"):
        Sample(P + 1.0, S, cell, origin=(0.0, 0.0))
    with pytest.raises(ValueError, match=r"^periodic = True disagrees with the box given"):
        Sample(P + 1.0, S, cell, periodic=True)


def test_a_3d_sample_on_a_3d_box():
    pos = RNG.uniform(0.0, 2.0, (5, 3))
    s = Sample(pos, RNG.normal(size=(5, 6)), (2.0, 2.0, 4.0))
    assert s.dim == 3 and s.cell == Box((2.0, 2.0, 4.0)) and s.origin == (0.0, 0.0, 0.0)
    assert s.box_area == 16.0 and s.spacing == pytest.approx((16.0 / 5) ** (1 / 3))
    np.testing.assert_array_equal(s.volumes, np.full(5, 16.0 / 5))
    assert s.volumes is s.areas
    v = RNG.uniform(1.0, 2.0, 5)
    by_volumes, by_areas = Sample(pos, s.stress, s.cell, volumes=v), Sample(pos, s.stress, s.cell, areas=v)
    np.testing.assert_array_equal(by_volumes.areas, by_areas.volumes)
    assert by_volumes.replace(stress=2 * s.stress).volumes is not None
    np.testing.assert_array_equal(by_volumes.replace(areas=2 * v).volumes, 2 * v)
    np.testing.assert_array_equal(by_areas.replace(volumes=3 * v).areas, 3 * v)
    with pytest.raises(ValueError, match=r"^give areas or volumes, not both"):
        Sample(pos, s.stress, s.cell, areas=v, volumes=2 * v)
    with pytest.raises(ValueError, match=r"^volumes must be > 0"):
        Sample(pos, s.stress, s.cell, volumes=-v)
    # the shapes follow from the box: (N, 3) positions and (N, 6) Voigt stresses
    with pytest.raises(ValueError, match=r"^stress must have shape \(5, 6\)"):
        Sample(pos, RNG.normal(size=(5, 3)), (2.0, 2.0, 4.0))
    with pytest.raises(ValueError, match=r"^positions must have shape \(N, 3\)"):
        Sample(P, S, (1.0, 1.0, 1.0))
    # lengths of an unsupported dimension: the box check names the shapes it expects
    with pytest.raises(ValueError, match=r"^box must have shape \(2,\), got \(4,\)$"):
        Sample(P, S, (1.0, 1.0, 1.0, 1.0))


def test_replace_with_a_box_brings_its_origin():
    s = Sample(P, S, (2.0, 2.0), metadata={"k": 1})
    moved = s.replace(positions=P + 5.0, box=Box((2.0, 2.0), origin=(5.0, 5.0), periodic=False))
    assert moved.origin == (5.0, 5.0) and moved.periodic is False and moved.metadata == {"k": 1}
    assert s.replace(stress=2 * S).cell == s.cell  # other changes keep the box
    assert s.replace(box=(3.0, 3.0)).cell == Box((3.0, 3.0))


def test_select_keeps_the_box_and_subset_is_select():
    s = Sample(P + 1.0, S, Box((2.0, 2.0), origin=(1.0, 1.0), periodic=False), metadata={"ids": [7, 8, 9]})
    keep = np.array([True, False, True])
    a, b = s.select(keep, reason="test"), subset(s, keep, reason="test")
    for t in (a, b):
        assert t.cell == s.cell and t.metadata["ids"] == [7, 9]
        np.testing.assert_array_equal(t.positions, s.positions[keep])
    assert a.metadata == b.metadata


def test_sample_module_does_not_import_domains():
    """The subset logic lives with Sample: importing it does not load stresscorr.domains (no cycle)."""
    code = "import sys, stresscorr.sample; assert 'stresscorr.domains' not in sys.modules, sorted(sys.modules)"
    subprocess.run([sys.executable, "-c", code], check=True)


# ---------------------------------------------------------------- estimator, Fourier adapter, domains
def test_fourier_adapter_takes_a_box():
    r = RNG.uniform(0.0, 3.0, (40, 2)) + [2.0, -1.0]
    w = RNG.normal(size=(40, 3))
    cell = Box((3.0, 3.0), origin=(2.0, -1.0), periodic=False)
    ft = FourierTransform(8, eps=1e-12, finufft_opts={"nthreads": 1})  # one thread: a deterministic sum
    np.testing.assert_array_equal(ft(r, w, cell), ft(r, w, cell.lengths, cell.origin))
    np.testing.assert_array_equal(ft(r, w, cell, (2.0, -1.0)), ft(r, w, cell))  # a repeated, equal origin
    with pytest.raises(ValueError, match=r"^origin \(0.0, 0.0\) differs from the origin of the Box given, \(2.0, -1.0\)"):
        ft(r, w, cell, (0.0, 0.0))
    # a 3D box: the same adapter, finufft's type 1 in 3D
    r3 = RNG.uniform(0.0, 2.0, (30, 3)) + [1.0, 0.0, -1.0]
    w3 = RNG.normal(size=(30, 6))
    cell3 = Box((2.0, 2.0, 2.0), origin=(1.0, 0.0, -1.0))
    ft3 = FourierTransform(5, n_trans=6, eps=1e-12, finufft_opts={"nthreads": 1})
    f3 = ft3(r3, w3, cell3)
    assert f3.shape == (6, 5, 5, 5)
    np.testing.assert_allclose(f3, direct_sum(r3, w3, *wavevectors(cell3, 5)), rtol=1e-10, atol=1e-10)
    with pytest.raises(ValueError, match=r"^box must be three finite lengths > 0, got \(1.0, 1.0, -1.0\)$"):
        ft3(r3, w3, (1.0, 1.0, -1.0))
    for got, want in zip(wavevectors(cell, 7), wavevectors((3.0, 3.0), 7)):
        np.testing.assert_array_equal(got, want)


def test_estimator_reports_the_box():
    s = Sample(P, S, Box((2.0, 2.0)))
    assert StressCorrelation(6).dim is None  # the dimension is the first sample's
    est = StressCorrelation(6, band=None, finufft_opts={"nthreads": 1}).compute(s)
    assert est.box == (2.0, 2.0) and est.cell == s.cell and est.dim == 2
    qx, qy = est.wavevectors
    np.testing.assert_array_equal(qx, est.qx)
    np.testing.assert_array_equal(qy, est.qy)
    # the same sample given by lengths: the same map, bit for bit
    same = StressCorrelation(6, band=None, finufft_opts={"nthreads": 1}).compute(Sample(P, S, (2.0, 2.0)))
    np.testing.assert_array_equal(est.mean, same.mean)


def test_domain_cell_and_periodic_box_for_psi():
    assert Rectangle(0, 1, 2, 4).cell == Box((2.0, 3.0), origin=(0.0, 1.0), periodic=False)
    assert Disc((1.0, 1.0), 1.0).cell == Box((2.0, 2.0), origin=(0.0, 0.0), periodic=False)
    x, y = np.meshgrid(np.arange(6.0), np.arange(6.0), indexing="ij")
    grid = np.stack([x.ravel(), y.ravel()], axis=1)
    by_box = bond_orientational_order(grid, k=4, cutoff=1.1, box=Box((6.0, 6.0)))
    np.testing.assert_array_equal(by_box, bond_orientational_order(grid, k=4, cutoff=1.1, box=(6.0, 6.0)))
    np.testing.assert_allclose(np.abs(by_box), 1.0)  # a periodic square grid: |psi_4| = 1 everywhere
    with pytest.raises(ValueError, match=r"^box must be a periodic box \(for minimum images\)"):
        bond_orientational_order(grid, k=4, cutoff=1.1, box=Box((6.0, 6.0), periodic=False))


# ---------------------------------------------------------------- tilted (triclinic) cells
TILTED = Box((4.0, 3.0), origin=(1.0, -1.0), tilt=(1.5,))
TILTED_3D = Box((4.0, 3.0, 5.0), tilt=(1.0, -0.5, 2.0))


def test_a_tilted_box_is_its_edge_matrix():
    assert TILTED.tilted and not Box((4.0, 3.0)).tilted and Box((4.0, 3.0), tilt=0.0) == Box((4.0, 3.0))
    np.testing.assert_array_equal(TILTED.matrix, [[4.0, 1.5], [0.0, 3.0]])  # columns a = (lx, 0), b = (xy, ly)
    np.testing.assert_array_equal(TILTED.edges, TILTED.matrix.T)
    np.testing.assert_array_equal(TILTED_3D.matrix, [[4.0, 1.0, -0.5], [0.0, 3.0, 2.0], [0.0, 0.0, 5.0]])
    for box in (TILTED, TILTED_3D):
        np.testing.assert_allclose(box.inverse @ box.matrix, np.eye(box.dim), atol=1e-15)
        np.testing.assert_allclose(box.matrix.T @ box.reciprocal, 2 * np.pi * np.eye(box.dim), atol=1e-14)
        assert box.volume == pytest.approx(np.linalg.det(box.matrix))
        np.testing.assert_allclose(box.edge_lengths, np.linalg.norm(box.matrix, axis=0))
        # heights: the volume over the area of the opposite face
        faces = [np.linalg.norm(np.cross(*np.delete(box.matrix, k, axis=1).T)) if box.dim == 3
                 else np.linalg.norm(np.delete(box.matrix, k, axis=1)) for k in range(box.dim)]
        np.testing.assert_allclose(box.heights, box.volume / np.array(faces))
    assert repr(TILTED) == "Box(lengths=(4.0, 3.0), origin=(1.0, -1.0), periodic=True, tilt=(1.5,))"
    assert repr(Box((4.0, 3.0))) == "Box(lengths=(4.0, 3.0), origin=(0.0, 0.0), periodic=True)"
    assert TILTED.extent_text() == "[1, 5) x [-1, 2) tilted by xy = 1.5"
    assert pickle.loads(pickle.dumps(TILTED_3D)) == TILTED_3D and hash(TILTED) != hash(Box((4.0, 3.0), origin=(1.0, -1.0)))


def test_tilted_coordinates_wrap_images_and_containment():
    rng = np.random.default_rng(2)
    for box in (TILTED, TILTED_3D):
        s = rng.uniform(0.0, 1.0, (200, box.dim))
        r = box.cartesian(s)
        np.testing.assert_allclose(box.fractional(r), s, atol=1e-14)
        shifts = rng.integers(-3, 4, (200, box.dim))
        images = r + shifts @ box.edges  # whole edge vectors
        np.testing.assert_allclose(box.wrap(images), r, atol=1e-12)
        assert box.contains(r).all() and not box.contains(r + 1.01 * box.edges[0]).any()
        # minimum images: the shortest image of every separation shorter than half the smallest height
        d = rng.normal(size=(200, box.dim))
        d *= (0.49 * min(box.heights) * rng.uniform(0, 1, 200) / np.linalg.norm(d, axis=1))[:, None]
        np.testing.assert_allclose(box.minimum_image(d + shifts @ box.edges), d, atol=1e-12)
    assert Box((4.0, 3.0), tilt=1.0, periodic=False).minimum_image([[3.0, 0.0]]).tolist() == [[3.0, 0.0]]
    # rounding beyond a face is inside; NaN is not
    on_face = TILTED.cartesian(np.array([[1.0 + 1e-12, 0.5], [0.5, -1e-12], [np.nan, 0.5]]))
    assert TILTED.contains(on_face).tolist() == [True, True, False]


def test_tilted_box_from_a_matrix_and_refusals():
    assert Box.from_matrix(TILTED_3D.matrix) == TILTED_3D
    assert Box.from_matrix([[4.0, 1.5], [0.0, 3.0]], origin=(1.0, -1.0)) == TILTED
    with pytest.raises(ValueError, match=r"not in LAMMPS' form .*rotate the cell \(and the stresses\)"):
        Box.from_matrix([[4.0, 0.0], [1.0, 3.0]])
    with pytest.raises(ValueError, match=r"^tilt must have shape \(3,\) \(xy, xz, yz of a 3D box\), got \(1,\)$"):
        Box((1.0, 1.0, 1.0), tilt=(0.5,))
    with pytest.raises(ValueError, match=r"^tilt contains a non-finite value"):
        Box((1.0, 1.0), tilt=np.inf)


def test_a_sample_keeps_its_tilted_cell():
    rng = np.random.default_rng(3)
    r = TILTED.cartesian(rng.uniform(0, 1, (10, 2)))
    s = Sample(r, rng.normal(size=(10, 3)), TILTED)
    assert s.cell == TILTED and s.box == (4.0, 3.0) and s.box_area == 12.0
    assert s.replace(stress=2 * s.stress).cell == TILTED
    moved = s.replace(positions=r + 1.0, origin=(2.0, 0.0))
    assert moved.cell == Box((4.0, 3.0), origin=(2.0, 0.0), tilt=1.5)
    assert s.select(np.arange(10) < 5).cell == TILTED
    with pytest.raises(ValueError, match=r"lie outside the box \[1, 5\) x \[-1, 2\) tilted by xy = 1.5"):
        Sample(r + [[1.9, 0.0]], s.stress, TILTED)


def test_a_tilted_sample_file_keeps_its_tilt(tmp_path):
    from stresscorr.io.npz import load_sample, save_sample

    rng = np.random.default_rng(4)
    s = Sample(TILTED.cartesian(rng.uniform(0, 1, (10, 2))), rng.normal(size=(10, 3)), TILTED)
    back = load_sample(save_sample(s, tmp_path / "s.npz"))
    assert back.cell == TILTED
    np.testing.assert_array_equal(back.positions, s.positions)
    flat = load_sample(save_sample(s.replace(box=Box((4.0, 3.0), origin=(1.0, -1.0)), positions=Box((4.0, 3.0), origin=(1.0, -1.0)).wrap(s.positions)), tmp_path / "o.npz"))
    assert not flat.cell.tilted
