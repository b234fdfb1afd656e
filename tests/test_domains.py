"""Bounded domains, wall fits, interior masks and bond-orientational order."""

from pathlib import Path

import numpy as np
import pytest

from stresscorr import Sample
from stresscorr.domains import (
    Annulus,
    Disc,
    Polygon,
    Rectangle,
    bond_orientational_order,
    boundary_taper,
    crystalline_mask,
    fit_annulus,
    fit_circle,
    interior_mask,
    select_crystalline,
    select_interior,
    subset,
    voronoi_areas,
)
from stresscorr.stress import contacts_from_forces

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "rigidlibrary-annulus10"


def triangular_lattice(nx, ny, d=1.0, angle=0.0):
    x = np.array([((k + 0.5 * (m % 2)) * d, m * d * np.sqrt(3) / 2) for m in range(ny) for k in range(nx)])
    c, s = np.cos(angle), np.sin(angle)
    return x @ np.array([[c, s], [-s, c]])


class TestShapes:
    def test_rectangle(self):
        r = Rectangle(1.0, 2.0, 4.0, 6.0)
        assert r.area == 12.0
        assert r.bounds == (1.0, 2.0, 4.0, 6.0)
        assert r.origin == (1.0, 2.0) and r.box == (3.0, 4.0)
        pts = np.array([[2.0, 3.0], [0.0, 3.0], [4.0, 6.0], [3.5, 5.9]])
        np.testing.assert_array_equal(r.contains(pts), [True, False, True, True])
        np.testing.assert_allclose(r.distance_to_boundary(pts), [1.0, -1.0, 0.0, 0.1], atol=1e-12)
        np.testing.assert_allclose(r.boundary_normal([[1.5, 4.0], [3.9, 4.0], [2.5, 2.1], [2.5, 5.8]]),
                                   [[-1, 0], [1, 0], [0, -1], [0, 1]])

    def test_disc(self):
        d = Disc((1.0, -1.0), 2.0)
        assert d.area == pytest.approx(4 * np.pi)
        assert d.bounds == (-1.0, -3.0, 3.0, 1.0)
        pts = np.array([[1.0, 0.0], [4.0, -1.0]])
        np.testing.assert_array_equal(d.contains(pts), [True, False])
        np.testing.assert_allclose(d.distance_to_boundary(pts), [1.0, -1.0])
        np.testing.assert_allclose(d.boundary_normal(pts), [[0, 1], [1, 0]])

    def test_annulus(self):
        a = Annulus((0.0, 0.0), 1.0, 3.0)
        assert a.area == pytest.approx(8 * np.pi)
        assert a.bounds == (-3.0, -3.0, 3.0, 3.0)
        pts = np.array([[0.5, 0.0], [0.0, 1.5], [-2.5, 0.0], [3.5, 0.0]])
        np.testing.assert_array_equal(a.contains(pts), [False, True, True, False])
        np.testing.assert_allclose(a.distance_to_boundary(pts), [-0.5, 0.5, 0.5, -0.5])
        # near the inner ring the wall is towards the centre; near the outer ring outwards
        np.testing.assert_allclose(a.boundary_normal(pts[1:3]), [[0, -1], [-1, 0]], atol=1e-15)

    def test_polygon_square_agrees_with_rectangle(self):
        rng = np.random.default_rng(0)
        pts = rng.uniform(-1, 5, size=(2000, 2))
        r = Rectangle(0.0, 1.0, 3.0, 4.0)
        for verts in ([[0, 1], [3, 1], [3, 4], [0, 4]], [[0, 1], [0, 4], [3, 4], [3, 1]]):
            p = Polygon(np.array(verts, dtype=float))
            assert p.area == pytest.approx(r.area)
            assert p.bounds == r.bounds
            np.testing.assert_array_equal(p.contains(pts), r.contains(pts))
            np.testing.assert_allclose(p.distance_to_boundary(pts), r.distance_to_boundary(pts), atol=1e-12)
            inside = r.contains(pts)
            np.testing.assert_allclose(p.boundary_normal(pts[inside]), r.boundary_normal(pts[inside]), atol=1e-12)

    def test_polygon_l_shape(self):
        p = Polygon(np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]], dtype=float))
        assert p.area == pytest.approx(3.0)
        np.testing.assert_array_equal(p.contains([[0.5, 0.5], [1.5, 1.5], [0.5, 1.5], [1.5, 0.5]]),
                                      [True, False, True, True])
        # Monte-Carlo area agrees
        rng = np.random.default_rng(1)
        pts = rng.uniform(0, 2, size=(20000, 2))
        assert 4 * p.contains(pts).mean() == pytest.approx(3.0, abs=0.05)

    def test_describe_is_plain_data(self):
        assert Annulus((1, 2), 1, 2).describe() == {"kind": "annulus", "centre": [1.0, 2.0],
                                                    "inner_radius": 1.0, "outer_radius": 2.0}
        assert Polygon([[0, 0], [1, 0], [0, 1]]).describe()["kind"] == "polygon"

    @pytest.mark.parametrize(
        "make, message",
        [
            (lambda: Rectangle(0, 0, 0, 1), r"xmin < xmax and ymin < ymax, got \(0.0, 0.0, 0.0, 1.0\)"),
            (lambda: Disc((0, 0), -1.0), "radius must be finite and > 0, got -1.0"),
            (lambda: Disc((0, 0, 0), 1.0), r"centre must be two finite numbers, got \(0, 0, 0\)"),
            (lambda: Annulus((0, 0), 2.0, 1.0), "outer_radius must exceed inner_radius, got 1.0 <= 2.0"),
            (lambda: Polygon([[0, 0], [1, 1]]), r"shape \(K >= 3, 2\), got \(2, 2\)"),
            (lambda: Polygon([[0, 0], [1, 1], [2, 2]]), "enclose no area"),
        ],
    )
    def test_errors(self, make, message):
        with pytest.raises(ValueError, match=message):
            make()

    def test_points_shape_error(self):
        with pytest.raises(ValueError, match=r"points must have shape \(N, 2\), got \(3, 3\)"):
            Disc((0, 0), 1).contains(np.zeros((3, 3)))


class TestFits:
    def test_fit_circle_recovers_noisy_circle(self):
        rng = np.random.default_rng(2)
        phi = rng.uniform(0, 2 * np.pi, 400)
        pts = np.column_stack([3 + 7 * np.cos(phi), -2 + 7 * np.sin(phi)]) + rng.normal(0, 0.05, (400, 2))
        centre, radius, rms = fit_circle(pts)
        np.testing.assert_allclose(centre, (3, -2), atol=0.02)
        assert radius == pytest.approx(7, abs=0.02)
        assert rms == pytest.approx(0.05 / np.sqrt(1), rel=0.3)

    def test_fit_annulus_recovers_walls_exactly(self):
        rng = np.random.default_rng(3)
        centre, r_in, r_out = np.array([10.0, 20.0]), 15.0, 40.0
        radii = rng.choice([1.0, 1.4], size=300)
        phi = rng.uniform(0, 2 * np.pi, 300)
        flags = np.repeat([-1, 1, 0], 100)
        rho = np.where(flags == -1, r_in + radii, np.where(flags == 1, r_out - radii, 25.0))
        pos = centre + rho[:, None] * np.column_stack([np.cos(phi), np.sin(phi)])
        fit = fit_annulus(pos, radii, flags)
        np.testing.assert_allclose(fit.centre, centre, atol=1e-6)
        assert fit.inner_radius == pytest.approx(r_in, abs=1e-6)
        assert fit.outer_radius == pytest.approx(r_out, abs=1e-6)
        assert fit.inner_rms < 1e-6 and fit.outer_rms < 1e-6
        assert (fit.n_inner, fit.n_outer) == (100, 100)
        assert fit.annulus.contains(pos).all()
        assert "outer wall 40.0" in fit.report()

    def test_fit_annulus_needs_flags(self):
        with pytest.raises(ValueError, match=r"needs >= 3 particles flagged -1 \(inner ring\), got 0; flags present: \[0, 1\]"):
            fit_annulus(np.zeros((4, 2)), np.ones(4), [0, 1, 1, 1])

    @pytest.mark.skipif(not DATA.is_dir(), reason=f"real data folder {DATA} is absent")
    def test_fit_annulus_on_real_data(self):
        table = np.loadtxt(DATA / "particle_positions.txt", delimiter=",")
        fit = fit_annulus(table[:, 2:4], table[:, 4], table[:, 5].astype(int))
        # README: centre near (3111, 3170) px, rings near 1482 and 2977 px
        np.testing.assert_allclose(fit.centre, (3111, 3170), atol=3)
        assert fit.inner_radius == pytest.approx(1482, abs=3)
        assert fit.outer_radius == pytest.approx(2977, abs=3)


class TestMasks:
    def test_interior_mask(self):
        rect = Rectangle(0, 0, 10, 10)
        pts = np.array([[5.0, 5.0], [0.5, 5.0], [1.5, 5.0], [11.0, 5.0], [5.0, 9.0]])
        np.testing.assert_array_equal(interior_mask(pts, rect), [True, True, True, False, True])
        np.testing.assert_array_equal(interior_mask(pts, rect, margin=1.0), [True, False, True, False, True])
        np.testing.assert_array_equal(interior_mask(pts, rect, margin=1.0, radii=np.full(5, 0.6)),
                                      [True, False, False, False, False])
        np.testing.assert_array_equal(interior_mask(pts, rect, edge_flags=[1, 0, 0, 0, 0]),
                                      [False, True, True, False, True])

    def test_boundary_taper(self):
        a = Annulus((0.0, 0.0), 1.0, 5.0)
        pts = np.array([[0.5, 0], [1.0, 0], [1.5, 0], [3.0, 0], [4.5, 0], [6.0, 0]])
        np.testing.assert_allclose(boundary_taper(pts, a, 1.0), [0, 0, 0.5, 1, 0.5, 0], atol=1e-12)
        with pytest.raises(ValueError, match="width must be finite and > 0, got 0"):
            boundary_taper(pts, a, 0)

    def test_voronoi_areas_of_a_lattice(self):
        g = np.stack(np.meshgrid(np.arange(10.0) + 0.5, np.arange(6.0) + 0.5), -1).reshape(-1, 2)
        areas = voronoi_areas(g, Rectangle(0, 0, 10, 6))
        np.testing.assert_allclose(areas, 1.0, rtol=0.05)
        assert areas.sum() == pytest.approx(60.0, rel=1e-3)

    def test_voronoi_areas_are_clipped_to_an_annulus(self):
        # two particles on either side of the hole share the annulus: half each
        a = Annulus((0.0, 0.0), 1.0, 2.0)
        areas = voronoi_areas([[-1.5, 0.0], [1.5, 0.0]], a, resolution=0.01)
        np.testing.assert_allclose(areas, a.area / 2, rtol=0.01)
        with pytest.raises(ValueError, match="resolution must be finite and > 0, got -1"):
            voronoi_areas([[0.0, 0.0]], a, resolution=-1)

    def test_interior_mask_errors(self):
        with pytest.raises(TypeError, match="got tuple"):
            interior_mask(np.zeros((1, 2)), (0, 0, 1, 1))
        with pytest.raises(ValueError, match="margin must be finite and >= 0, got -1"):
            interior_mask(np.zeros((1, 2)), Rectangle(0, 0, 1, 1), margin=-1)


class TestBondOrder:
    def test_perfect_lattice_delaunay(self):
        angle = 0.1
        x = triangular_lattice(14, 16, angle=angle)
        psi = bond_orientational_order(x)
        centre = x.mean(axis=0)
        inner = np.hypot(*(x - centre).T) < 4
        assert inner.sum() > 30
        np.testing.assert_allclose(np.abs(psi[inner]), 1.0, atol=1e-12)
        # the phase is 6 x the lattice orientation (bonds at angle + k pi/3)
        np.testing.assert_allclose(psi[inner], np.exp(6j * angle), atol=1e-12)

    def test_periodic_lattice_with_cutoff(self):
        nx, ny = 8, 6
        x = triangular_lattice(nx, ny)
        psi = bond_orientational_order(x, cutoff=1.1, box=(nx, ny * np.sqrt(3) / 2))
        np.testing.assert_allclose(np.abs(psi), 1.0, atol=1e-12)

    def test_square_lattice_psi4(self):
        g = np.stack(np.meshgrid(np.arange(10.0), np.arange(10.0)), -1).reshape(-1, 2)
        psi4 = bond_orientational_order(g, k=4, cutoff=1.1)
        np.testing.assert_allclose(psi4, 1.0, atol=1e-12)
        assert np.abs(bond_orientational_order(g, k=6, cutoff=1.1)[45]) < 1e-12

    def test_random_gas_is_disordered(self):
        rng = np.random.default_rng(4)
        x = rng.uniform(0, 30, (900, 2))
        psi = np.abs(bond_orientational_order(x))
        inner = interior_mask(x, Rectangle(0, 0, 30, 30), margin=3)
        assert psi[inner].mean() < 0.45
        assert crystalline_mask(x)[inner].mean() < 0.1

    def test_crystalline_mask_finds_the_crystal(self):
        rng = np.random.default_rng(5)
        crystal = triangular_lattice(12, 12)
        gas = rng.uniform(0, 11, (150, 2)) + [14.0, 0.0]
        x = np.concatenate([crystal, gas])
        mask = crystalline_mask(x, threshold=0.9)
        core = np.hypot(*(crystal - crystal.mean(0)).T) < 3.5
        assert mask[: len(crystal)][core].all()
        assert mask[len(crystal):].mean() < 0.05

    def test_errors(self):
        with pytest.raises(ValueError, match="give a cutoff for a periodic box"):
            bond_orientational_order(np.zeros((5, 2)), box=(1, 1))
        with pytest.raises(ValueError, match="k must be a positive integer, got 0"):
            bond_orientational_order(np.zeros((5, 2)), k=0)
        with pytest.raises(ValueError, match="cutoff must be finite and > 0, got -1"):
            bond_orientational_order(np.zeros((5, 2)), cutoff=-1)
        with pytest.raises(ValueError, match=r"threshold must be in \[0, 1\], got 2"):
            crystalline_mask(np.zeros((5, 2)), threshold=2)


def small_sample():
    x = np.array([[1.0, 2.0], [3.0, 2.0], [5.0, 2.0], [7.0, 2.0]])
    r = np.ones(4)
    c = contacts_from_forces([0, 1, 2, 3], [1, 2, 3, -1], [1.0, 2.0, 3.0, 4.0], [0, 0, 0, 0], x, r,
                             wall_normals=np.tile([1.0, 0.0], (4, 1)))
    return Sample(x, np.arange(12.0).reshape(4, 3), (8.0, 4.0), radii=r, contacts=c, periodic=False,
                  metadata={"ids": [10, 11, 12, 13], "edge_flags": [1, 0, 0, 1], "files": ["a", "b", "c", "d"],
                            "domain": Rectangle(0, 0, 8, 4).describe()})


class TestSubsets:
    def test_subset_reindexes_contacts_and_metadata(self):
        s = subset(small_sample(), np.array([False, True, True, True]), reason="test")
        assert s.metadata["ids"] == [11, 12, 13]
        assert s.metadata["files"] == ["a", "b", "c", "d"]
        assert s.metadata["selections"] == [{"reason": "test", "kept": 3, "of": 4}]
        np.testing.assert_array_equal(s.stress, np.arange(3.0, 12.0).reshape(3, 3))
        # contact 0-1 dropped (0 removed); 1-2, 2-3 and the wall contact of 3 kept
        np.testing.assert_array_equal(s.contacts.i, [0, 1, 2])
        np.testing.assert_array_equal(s.contacts.j, [1, 2, -1])
        np.testing.assert_allclose(s.contacts.force[:, 0], [-2.0, -3.0, -4.0])

    def test_select_interior_uses_metadata(self):
        s = select_interior(small_sample())
        assert s.metadata["ids"] == [11, 12]
        s = select_interior(small_sample(), exclude_flagged=False, margin=0.0)
        assert s.metadata["ids"] == [10, 11, 12, 13]  # discs touch but do not cross the walls
        s = select_interior(small_sample(), exclude_flagged=False, margin=0.5)
        assert s.metadata["ids"] == [11, 12]

    def test_select_crystalline(self):
        x = triangular_lattice(10, 10)
        rng = np.random.default_rng(8)
        gas = rng.uniform(0, 8, (80, 2)) + [12.0, 0.0]
        pos = np.concatenate([x, gas])
        sample = Sample(pos - pos.min(0), np.zeros((len(pos), 3)), tuple(np.ptp(pos, axis=0) + 1e-9), periodic=False)
        kept = select_crystalline(sample, threshold=0.9)
        assert 40 < kept.n_particles < 100 + 5
        assert kept.metadata["selections"][0]["reason"] == "|psi_6| >= 0.9"

    def test_errors(self):
        with pytest.raises(ValueError, match="removes every particle"):
            subset(small_sample(), np.zeros(4, bool), reason="nothing")
        with pytest.raises(ValueError, match=r"boolean array of shape \(4,\), got int64 \(4,\)"):
            subset(small_sample(), np.zeros(4, int))
        bare = Sample(np.zeros((3, 2)), np.zeros((3, 3)), (1.0, 1.0))
        with pytest.raises(ValueError, match=r"no metadata\['domain'\]; pass domain="):
            select_interior(bare)
        with pytest.raises(ValueError, match="a periodic sample needs a neighbour cutoff"):
            select_crystalline(bare)
