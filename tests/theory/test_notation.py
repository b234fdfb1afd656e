"""The notation keyed on the dimension: the 2D instance is the module's constants; 3D is consistent."""

from __future__ import annotations

import dataclasses
import pickle

import numpy as np
import pytest
from theory_cases import plain_of, random_rotations

from stresscorr.theory import notation as nt


def test_module_constants_are_the_2d_notation():
    two = nt.notation(2)
    assert nt.PAIRS == two.pairs == ((0, 0), (1, 1), (0, 1))
    assert nt.COMPONENTS == dict(two.correlations)
    assert list(nt.COMPONENTS) == ["xxxx", "yyyy", "xyxy", "xxyy", "xxxy", "yyxy"]
    assert nt.COMPONENTS == {"xxxx": (0, 0), "yyyy": (1, 1), "xyxy": (2, 2), "xxyy": (0, 1), "xxxy": (0, 2), "yyxy": (1, 2)}
    assert nt.COMPONENT_LABELS == two.correlation_labels and nt.COMPONENT_LABELS["xyxy"] == r"$C_{xyxy}$"
    np.testing.assert_array_equal(nt.MANDEL_WEIGHTS, [1.0, 1.0, np.sqrt(2.0)])
    np.testing.assert_array_equal(two.mandel_weights, nt.MANDEL_WEIGHTS)
    assert two.component_names == ("xx", "yy", "xy")
    assert (two.dim, two.n_components, two.n_correlations) == (2, 3, 6)


def test_3d_definitions():
    three = nt.notation(3)
    assert three.component_names == ("xx", "yy", "zz", "yz", "xz", "xy")  # Voigt order
    assert three.pairs == ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))
    np.testing.assert_array_equal(three.mandel_weights, [1, 1, 1, np.sqrt(2), np.sqrt(2), np.sqrt(2)])
    assert (three.n_components, three.n_correlations) == (6, 21)
    assert three.correlation_names[:7] == ("xxxx", "yyyy", "zzzz", "yzyz", "xzxz", "xyxy", "xxyy")
    assert three.correlation_names[-1] == "xzxy"


@pytest.mark.parametrize("dim", nt.DIMENSIONS)
def test_internal_consistency(dim):
    n = nt.notation(dim)
    assert n is nt.notation(dim) and pickle.loads(pickle.dumps(n)) is n
    assert n.n_components == dim * (dim + 1) // 2 and n.n_correlations == n.n_components * (n.n_components + 1) // 2
    # every unordered pair of axes once, i <= j, named by its axes
    assert sorted(n.pairs) == [(i, j) for i in range(dim) for j in range(i, dim)]
    assert n.component_names == tuple("xyz"[i] + "xyz"[j] for i, j in n.pairs)
    for a, (i, j) in enumerate(n.pairs):
        assert n.component(i, j) == n.component(j, i) == a
        assert n.mandel_weights[a] == (1.0 if i == j else np.sqrt(2.0))
    # correlations: each entry of the upper triangle once, diagonal first, named by its two components
    pairs = n.correlation_pairs
    assert len(set(pairs)) == len(pairs) and all(a <= b for a, b in pairs)
    assert pairs[: n.n_components] == tuple((a, a) for a in range(n.n_components))
    assert n.correlation_names == tuple(n.component_names[a] + n.component_names[b] for a, b in pairs)
    # the Mandel weights make the basis orthonormal: |t|_F^2 = sum (w_a t_a)^2 for a symmetric t
    rng = np.random.default_rng(dim)
    t = rng.normal(size=(dim, dim))
    t = t + t.T
    plain = np.array([t[i, j] for i, j in n.pairs])
    assert np.isclose(np.sum((n.mandel_weights * plain) ** 2), np.sum(t * t))
    with pytest.raises(dataclasses.FrozenInstanceError):
        n.dim = 5


@pytest.mark.parametrize("dim", nt.DIMENSIONS)
def test_conversions_invert_each_other(dim):
    rng = np.random.default_rng(7 + dim)
    k = nt.notation(dim).n_components
    b = rng.normal(size=(k, k))
    voigt = b @ b.T
    tensor = nt.voigt_to_tensor(voigt, dim=dim)
    assert tensor.shape == (dim,) * 4
    np.testing.assert_array_equal(tensor, np.transpose(tensor, (1, 0, 2, 3)))  # minor symmetry
    np.testing.assert_array_equal(tensor, np.transpose(tensor, (2, 3, 0, 1)))  # major symmetry
    np.testing.assert_array_equal(nt.tensor_to_voigt(tensor, dim=dim), voigt)
    np.testing.assert_allclose(nt.mandel_to_voigt(nt.voigt_to_mandel(voigt, dim=dim), dim=dim), voigt, rtol=1e-15)
    np.testing.assert_allclose(nt.mandel_to_tensor(nt.tensor_to_mandel(tensor, dim=dim), dim=dim), tensor, rtol=1e-14)


def test_symmetric_part_matches_the_matrix_form():
    rng = np.random.default_rng(3)
    for dim in nt.DIMENSIONS:
        r, f = rng.normal(size=(5, dim)), rng.normal(size=(5, dim))
        got = nt.symmetric_part(r, f)
        for m in range(5):
            sym = 0.5 * (np.outer(r[m], f[m]) + np.outer(f[m], r[m]))
            np.testing.assert_allclose(got[m], [sym[i, j] for i, j in nt.notation(dim).pairs], rtol=1e-15)


def test_unknown_dimension():
    with pytest.raises(ValueError, match=r"^dim must be one of 2, 3, got 4$"):
        nt.notation(4)
    with pytest.raises(ValueError, match=r"^dim must be one of 2, 3, got True$"):
        nt.notation(True)
    with pytest.raises(ValueError, match=r"^voigt matrix must have shape \(6, 6\), got \(3, 3\)$"):
        nt.voigt_to_mandel(np.eye(3), dim=3)


def test_axis_rotation_and_stress_transformation():
    R = nt.axis_rotation([1.0, 1.0, 1.0], 2 * np.pi / 3)  # cyclic x -> y -> z
    np.testing.assert_allclose(R, [[0, 0, 1], [1, 0, 0], [0, 1, 0]], atol=1e-15)
    for R in random_rotations(3, 5, seed=8):
        a = np.random.default_rng(0).normal(size=(3, 3))
        sigma = a + a.T
        np.testing.assert_allclose(nt.stress_transformation(R) @ plain_of(sigma), plain_of(R @ sigma @ R.T), rtol=1e-12, atol=1e-14)
    for phi in (0.3, -2.0):
        np.testing.assert_allclose(nt.stress_transformation(nt.rotation_matrix(phi)), nt.stress_rotation_matrix(phi), atol=1e-15)
    with pytest.raises(ValueError, match=r"axis must be a finite non-zero 3-vector, got \[0.0, 0.0, 0.0\]"):
        nt.axis_rotation([0, 0, 0], 1.0)
    with pytest.raises(ValueError, match=r"rotation matrix must have shape \(2, 2\) or \(3, 3\), got \(4, 4\)"):
        nt.stress_transformation(np.eye(4))
