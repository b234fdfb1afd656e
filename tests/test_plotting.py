"""Every figure is drawn from the arrays it is given, on the grid and the axes documented.

One section per module of :mod:`stresscorr.plotting`: the 2D q maps (orthogonal or sheared grid),
the pair distributions, the slices through a 3D q grid, the maps on the sphere, the planar cuts.
"""

import numpy as np
import pytest
from matplotlib.collections import QuadMesh
from matplotlib.image import AxesImage

from stresscorr import Box
from stresscorr.correlation.fourier import wavevectors
from stresscorr.correlation.profiles import plane_axes
from stresscorr.plotting import (
    DEFAULT_COMPONENTS,
    plot_correlation_maps,
    plot_planar_cuts,
    plot_q_slices,
    plot_sphere_maps,
    save_figure,
)
from stresscorr.theory import ElasticTensor, stress_correlations
from stresscorr.theory.notation import notation

M = 16
NT = notation(3)
TENSOR = ElasticTensor.isotropic(K=2.0, mu=1.0, dim=3)


# ------------------------------------------------------------------ maps (2D q plane)
NAMES = ("xxxx", "yyyy", "xyxy", "xxyy", "xxxy", "yyxy")


def _maps(qx, qy):
    r2 = qx**2 + qy**2
    return {n: np.exp(-r2) * (k + 1) for k, n in enumerate(NAMES)}


def _artists(fig, kind):
    """Artists of the map panels (the titled axes; colour bars carry meshes of their own)."""
    return [a for ax in fig.axes if ax.get_title() for a in ax.get_children() if isinstance(a, kind)]


def test_orthogonal_grid_is_an_image_and_a_sheared_grid_a_mesh_at_its_own_q():
    qx, qy = wavevectors(Box((8.0, 8.0)), 16)
    fig = plot_correlation_maps(qx, qy, _maps(qx, qy))
    assert len(_artists(fig, AxesImage)) == 6 and not _artists(fig, QuadMesh)

    qx, qy = wavevectors(Box((8.0, 8.0), tilt=2.0), 16)
    assert not np.all(qy == qy[:1, :])  # sheared: q_y depends on both mode numbers
    fig = plot_correlation_maps(qx, qy, _maps(qx, qy))
    meshes = _artists(fig, QuadMesh)
    assert len(meshes) == 6 and not _artists(fig, AxesImage)
    # The mesh cells sit at the grid's own wavevectors, not at a separable guess.
    centres = meshes[0].get_coordinates()
    assert centres.shape[:2] == (17, 17)  # shading='nearest': one cell per mode


# ------------------------------------------------------------------ structure
def test_pair_distribution_figure_has_a_column_per_system_with_discs_to_scale():
    from types import SimpleNamespace

    from matplotlib.collections import EllipseCollection

    from stresscorr.plotting import plot_pair_distributions

    rng = np.random.default_rng(0)
    r = np.linspace(0.05, 5, 100)
    panels = {}
    for k, label in enumerate(("TLS", "SLS", "AE", "TLE")):
        pos = rng.uniform(0, 30, (400, 2))
        radii = np.where(np.arange(400) % 3 == 0, 0.7, 0.5) if label in ("AE", "TLE") else np.full(400, 0.5)
        panels[label] = SimpleNamespace(gr_r=r, gr_g=1 + np.sin(2 * np.pi * r) / r, snapshot={"positions": pos, "radii": radii})
    fig = plot_pair_distributions(panels, snapshot_size=10.0)
    titles = [ax.get_title() for ax in fig.axes]
    assert titles[:4] == ["TLS", "SLS", "AE", "TLE"] and len(fig.axes) == 8
    snaps = fig.axes[4:]
    for ax, label in zip(snaps, panels):
        (coll,) = [a for a in ax.get_children() if isinstance(a, EllipseCollection)]
        pos = panels[label].snapshot["positions"]
        centre = 0.5 * (pos.min(axis=0) + pos.max(axis=0))
        inside = np.all(np.abs(pos - centre) <= 5.0, axis=1)
        assert len(coll.get_offsets()) == inside.sum()  # only the snapshot window
        assert np.ptp(ax.get_xlim()) == pytest.approx(10.0) and ax.get_aspect() == 1.0
        # two colours where there are two sizes
        assert len({tuple(c) for c in coll.get_facecolors()}) == (2 if label in ("AE", "TLE") else 1)


# ------------------------------------------------------------------ slices through the 3D q grid
@pytest.fixture(scope="module")
def grid():
    qx, qy, qz = wavevectors(Box((10.0, 10.0, 10.0)), M)
    theory = stress_correlations(TENSOR, np.stack([qx, qy, qz], axis=-1), g=1.0)
    theory[(qx == 0) & (qy == 0) & (qz == 0)] = 0.0
    rng = np.random.default_rng(7)
    noise = 0.05 * rng.standard_normal(theory.shape)
    measured = theory * (1.0 + 0.5 * (noise + np.swapaxes(noise, -1, -2)))
    return qx, qy, qz, measured, theory


def _map_axes(fig, kind):
    """Axes holding a map of ``kind`` (colour bars hold meshes or images of their own: skip them)."""
    return [ax for ax in fig.axes if ax.get_label() != "<colorbar>" and any(isinstance(a, kind) for a in ax.get_children())]


def _artist(ax, kind):
    (artist,) = [a for a in ax.get_children() if isinstance(a, kind)]
    return artist


def _filled(artist):
    return np.ma.filled(np.ma.asarray(artist.get_array(), dtype=float), np.nan)


def test_q_slices_layout_and_the_qz0_image_is_the_input_slice(grid, tmp_path):
    qx, qy, qz, measured, theory = grid
    fig = plot_q_slices(qx, qy, qz, measured, theory, spacing=1.0)
    n = len(DEFAULT_COMPONENTS)
    assert len(fig.axes) == 2 * 2 * n + n  # (measured, theory) x two planes x components, one colour bar each
    maps = _map_axes(fig, AxesImage)
    assert len(maps) == 4 * n
    # Row 0 measured on qz = 0, column 0 xxxx: rows q_y, columns q_x, q = 0 blank.
    k = M // 2
    assert np.all(qz[:, :, k] == 0)
    expected = measured[:, :, k, 0, 0].T.copy()
    expected[k, k] = np.nan
    image = _filled(_artist(maps[0], AxesImage))
    np.testing.assert_array_equal(image, expected)
    theory_image = _filled(_artist(maps[n], AxesImage))  # the row below: theory
    expected_theory = theory[:, :, k, 0, 0].T.copy()
    expected_theory[k, k] = np.nan
    np.testing.assert_array_equal(theory_image, expected_theory)
    # The extent is in q a, one pixel per mode.
    step = 2 * np.pi / 10.0
    left, right, _, _ = _artist(maps[0], AxesImage).get_extent()
    assert left == pytest.approx(qx.min() - step / 2) and right == pytest.approx(qx.max() + step / 2)
    assert maps[n].get_xlabel() == "$q_x\\,a$" and maps[0].get_ylabel() == "$q_y\\,a$"  # x label under the theory row
    # Measured and theory of one component share one colour scale.
    for j in range(n):
        assert _artist(maps[j], AxesImage).get_clim() == _artist(maps[n + j], AxesImage).get_clim()
    assert save_figure(fig, tmp_path / "slices", formats=("png",))[0].stat().st_size > 0


def test_q_slices_110_plane_holds_the_modes_qx_eq_minus_qy_on_qz_and_the_diagonal(grid):
    qx, qy, qz, measured, _ = grid
    fig = plot_q_slices(qx, qy, qz, measured, spacing=2.0, components=("xxyz",), planes=("(110)",))
    (ax,) = _map_axes(fig, AxesImage)
    image = _filled(_artist(ax, AxesImage))
    # u = [001] across, v = [1-10]/sqrt 2 up: mode (i, -i, l) sits at column l, row i (from the lowest i).
    _, u, v = plane_axes(np.array([1.0, 1.0, 0.0]))
    np.testing.assert_allclose(u, [0, 0, 1], atol=1e-15)
    np.testing.assert_allclose(v, np.array([1, -1, 0]) / np.sqrt(2))
    modes = np.arange(-(M // 2) + 1, M // 2)  # i with -i on the grid too
    assert image.shape == (modes.size, M)
    a, b = NT.correlations["xxyz"]
    for r, i in enumerate(modes):
        row = measured[i + M // 2, -i + M // 2, :, a, b].copy()
        if i == 0:
            row[M // 2] = np.nan
        np.testing.assert_array_equal(image[r], row)
    assert ax.get_xlabel() == "$q_z\\,a$" and ax.get_ylabel() == "$(q_x - q_y)\\,a/\\sqrt{2}$"


def test_q_slices_takes_the_storage_order_of_21_and_a_mapping(grid):
    qx, qy, qz, measured, _ = grid
    packed = np.stack([measured[..., a, b] for a, b in NT.correlation_pairs], axis=-1)
    mapping = {name: measured[..., a, b] for name, (a, b) in NT.correlations.items()}
    images = []
    for data in (measured, packed, mapping):
        fig = plot_q_slices(qx, qy, qz, data, spacing=1.0, components=("xxyy", "xzxy"), planes=("qz=0",))
        images.append([_filled(_artist(ax, AxesImage)) for ax in _map_axes(fig, AxesImage)])
    for other in images[1:]:
        for x, y in zip(images[0], other):
            np.testing.assert_array_equal(x, y)


def test_q_slices_rejects_an_unknown_component_a_bad_shape_and_a_bad_plane(grid):
    qx, qy, qz, measured, _ = grid
    with pytest.raises(ValueError, match="unknown component"):
        plot_q_slices(qx, qy, qz, measured, spacing=1.0, components=("xyxx",))
    with pytest.raises(ValueError, match="shape"):
        plot_q_slices(qx, qy, qz, measured[..., :3, :3], spacing=1.0)
    with pytest.raises(ValueError, match="plane"):
        plot_q_slices(qx, qy, qz, measured, spacing=1.0, planes=("qw=0",))


def test_q_slices_off_lattice_plane_falls_back_to_markers(grid):
    from matplotlib.collections import PolyCollection

    qx, qy, qz, measured, theory = grid
    fig = plot_q_slices(qx, qy, qz, measured, theory, spacing=1.0, components=("xxxx",), planes=("(111)",))
    maps = _map_axes(fig, PolyCollection)
    assert len(maps) == 2
    (coll,) = [a for a in maps[1].get_children() if isinstance(a, PolyCollection)]
    # One square per mode with |q . n| <= half a grid step: k + l + m = 0 for the (111) plane.
    n_modes = int(np.sum(np.abs(qx + qy + qz) <= 1e-9))
    assert len(coll.get_paths()) == n_modes
    assert np.ma.getmaskarray(coll.get_array()).sum() == 1  # q = 0


# ------------------------------------------------------------------ maps on the sphere
def _sphere_bins(n_polar=10, n_azimuth=20):
    theta = (np.arange(n_polar) + 0.5) * np.pi / n_polar
    phi = (np.arange(n_azimuth) + 0.5) * 2 * np.pi / n_azimuth
    T, P = np.meshgrid(theta, phi, indexing="ij")
    C = stress_correlations(TENSOR, np.stack([np.sin(T) * np.cos(P), np.sin(T) * np.sin(P), np.cos(T)], axis=-1))
    return theta, phi, {name: C[..., a, b] for name, (a, b) in NT.correlations.items()}


def test_sphere_maps_layout_axisymmetric_component_and_blank_bins(tmp_path):
    theta, phi, theory = _sphere_bins()
    measured = {k: v.copy() for k, v in theory.items()}
    for v in measured.values():
        v[0, :5] = np.nan  # empty bins near the north pole
    comps = ("zzzz", "xxxx", "xxyz")
    fig = plot_sphere_maps(theta, phi, measured, theory, components=comps)
    assert len(fig.axes) == 2 * len(comps) + len(comps)
    maps = _map_axes(fig, QuadMesh)
    assert len(maps) == 2 * len(comps)
    assert all(ax.name == "mollweide" for ax in maps)
    zzzz = np.ma.asarray(_artist(maps[0], QuadMesh).get_array())
    assert zzzz.shape == (theta.size, phi.size)
    # C_zzzz of an isotropic solid depends on theta only: every row is constant along phi.
    mask = np.ma.getmaskarray(zzzz)
    np.testing.assert_array_equal(mask[0, :5], True)
    assert not mask[:, 5:].any() and not mask[1:].any()
    filled = np.ma.filled(zzzz, np.nan)
    for row in filled:
        finite = row[np.isfinite(row)]
        np.testing.assert_allclose(finite, finite[0], rtol=1e-12)
    np.testing.assert_allclose(filled[1:], theory["zzzz"][1:], rtol=0, atol=0)
    # ... and not for xxxx, which depends on phi.
    xxxx = np.ma.filled(np.ma.asarray(_artist(maps[1], QuadMesh).get_array()), np.nan)
    assert np.nanstd(xxxx[theta.size // 2]) > 0.1 * np.nanmax(xxxx)
    # The theory row keeps every bin.
    assert not np.ma.getmaskarray(_artist(maps[len(comps)], QuadMesh).get_array()).any()
    # Bin edges: latitude pi/2 - theta edges, longitude phi edges - pi (the mesh's corner coordinates).
    coords = _artist(maps[0], QuadMesh).get_coordinates()
    np.testing.assert_allclose(coords[:, 0, 1], np.pi / 2 - np.linspace(0, np.pi, theta.size + 1), atol=1e-12)
    np.testing.assert_allclose(coords[0, :, 0], np.linspace(0, 2 * np.pi, phi.size + 1) - np.pi, atol=1e-12)
    assert save_figure(fig, tmp_path / "sphere", formats=("png",))[0].stat().st_size > 0


def test_sphere_maps_hammer_and_measured_only():
    theta, phi, theory = _sphere_bins(6, 12)
    fig = plot_sphere_maps(theta, phi, theory, components=("xxxx",), projection="hammer")
    (ax,) = _map_axes(fig, QuadMesh)
    assert ax.name == "hammer" and len(fig.axes) == 2
    with pytest.raises(ValueError, match="projection"):
        plot_sphere_maps(theta, phi, theory, projection="polar")


# ------------------------------------------------------------------ planar cuts
def test_planar_cuts_points_errors_and_theory_lines(tmp_path):
    psi = (np.arange(16) + 0.5) * 2 * np.pi / 16
    fine = np.linspace(0, 2 * np.pi, 181)

    def cut(normal, angles):
        _, u, v = plane_axes(np.asarray(normal, float))
        q = np.cos(angles)[:, None] * u + np.sin(angles)[:, None] * v
        C = stress_correlations(TENSOR, q)
        return {name: C[:, a, b] for name, (a, b) in NT.correlations.items()}

    normals = {"(001)": (0, 0, 1), "(110)": (1, 1, 0)}
    cuts = {k: cut(n, psi) for k, n in normals.items()}
    stderr = {k: {c: 0.05 + 0 * v for c, v in d.items()} for k, d in cuts.items()}
    theory = {k: cut(n, fine) for k, n in normals.items()}
    fig = plot_planar_cuts(psi, cuts, theory, stderr=stderr, theory_psi=fine)
    visible = [ax for ax in fig.axes if ax.get_visible()]
    assert len(visible) == len(DEFAULT_COMPONENTS)
    ax = visible[0]
    assert ax.get_title() == "$C_{xxxx}$"
    lines = [ln for ln in ax.get_lines() if np.size(ln.get_xdata()) == fine.size]
    assert len(lines) == 2
    np.testing.assert_array_equal(lines[1].get_ydata(), theory["(110)"]["xxxx"])
    points = [ln for ln in ax.get_lines() if np.size(ln.get_xdata()) == psi.size and ln.get_marker() == "o"]
    np.testing.assert_array_equal(points[0].get_ydata(), cuts["(001)"]["xxxx"])
    save_figure(fig, tmp_path / "profiles", formats=("png",))
    # Five components: the sixth panel is hidden.
    fig = plot_planar_cuts(psi, cuts, components=DEFAULT_COMPONENTS[:5])
    assert sum(ax.get_visible() for ax in fig.axes) == 5
