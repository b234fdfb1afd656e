"""Index conventions for symmetric tensors and elastic tensors, keyed on the dimension.

This module owns every convention about how a symmetric ``d x d`` tensor and an elastic
tensor are written as vectors and matrices. Nothing else in the package repeats these
factors. As in jax-md's ``elasticity`` module, the conventions are a value per
dimension: :func:`notation` returns a frozen :class:`Notation` (component order, index
pairs, Mandel weights, component and correlation names); the module constants
(:data:`COMPONENTS`, :data:`PAIRS`, :data:`MANDEL_WEIGHTS`, :data:`COMPONENT_LABELS`)
are those of ``notation(2)``, kept as the 2D names they always were.

Component order
    2D: stress-like vectors are always ordered ``(xx, yy, xy)``; the ``(3, 3)``
    correlation matrices of the package use this order for both index pairs, with the
    *plain* components (no weights): ``C[..., 0, 2]`` is ``<sigma_xx sigma_xy>``.
    3D: Voigt order ``(xx, yy, zz, yz, xz, xy)``, plain components likewise.
Correlation components
    The independent entries of the symmetric ``(n, n)`` correlation matrix, named by
    their two component names: first the diagonal, then the upper triangle row by
    row. 2D: ``xxxx, yyyy, xyxy, xxyy, xxxy, yyxy`` (six); 3D: 21.

The three notations of an elastic tensor E_ijkl (sigma_ij = E_ijkl u_kl), written for 2D
(in ``d`` dimensions the matrices are ``n x n`` with ``n = d (d + 1) / 2`` and every
off-diagonal component carries the weight ``sqrt(2)``)
    ``"tensor"``
        the full ``(2, 2, 2, 2)`` array with minor and major symmetries.
    ``"voigt"``
        ``3 x 3`` stiffness acting on the *engineering* strain
        ``(u_xx, u_yy, 2 u_xy)`` and returning the plain stress
        ``(sigma_xx, sigma_yy, sigma_xy)``. Entries carry no weights:
        ``V[a, b] = E[i(a), j(a), k(b), l(b)]``, so an isotropic solid has
        ``V[2, 2] = mu``. Its matrix inverse is the Voigt compliance, whose
        quadratic form with the plain stress vector is the elastic energy:
        ``2 f = s^T V^-1 s`` with ``s = (sigma_xx, sigma_yy, sigma_xy)``.
    ``"mandel"``
        ``3 x 3`` matrix in the orthonormal basis of symmetric tensors,
        vectors ``(t_xx, t_yy, sqrt(2) t_xy)``:
        ``M[a, b] = w_a w_b V[a, b]`` with ``w = (1, 1, sqrt(2))``. An isotropic
        solid has ``M[2, 2] = 2 mu`` (this is the paper's tilde-E). Inversion and
        rotation are plain matrix operations in this basis, which is why
        :class:`~stresscorr.theory.ElasticTensor` stores it.

The paper (Bai et al., Eq. ss_corre) contracts its Mandel tilde-E with the plain
Airy vector ``(q_y^2, q_x^2, -q_x q_y)``; that mixes two notations and gives an
anisotropic denominator for an isotropic solid. The consistent pairings are the
Voigt compliance with the plain vector or the Mandel compliance with the weighted
vector ``(q_y^2, q_x^2, -sqrt(2) q_x q_y)``; both are used (and compared) in the
tests.
"""

from __future__ import annotations

import types
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..validation import real_array, real_number

__all__ = [
    "COMPONENTS",
    "COMPONENT_LABELS",
    "DIMENSIONS",
    "MANDEL_WEIGHTS",
    "PAIRS",
    "Notation",
    "axis_rotation",
    "mandel_to_tensor",
    "mandel_to_voigt",
    "notation",
    "notation_of_size",
    "rotation_matrix",
    "stored_components",
    "stress_rotation_matrix",
    "stress_transformation",
    "symmetric_part",
    "tensor_to_mandel",
    "tensor_to_voigt",
    "voigt_to_mandel",
    "voigt_to_tensor",
]

#: The dimensions whose notation is defined.
DIMENSIONS: tuple[int, ...] = (2, 3)

_AXES = "xyz"
#: Index pairs (i, j) of the components, in the package's order, per dimension.
_ORDER: dict[int, tuple[tuple[int, int], ...]] = {
    2: ((0, 0), (1, 1), (0, 1)),
    3: ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1)),  # Voigt
}


@dataclass(frozen=True, eq=False)
class Notation:
    """The component conventions of symmetric tensors in ``dim`` dimensions (see the module docstring).

    Build it with :func:`notation`; it pickles as a reference to that shared instance.

    Attributes
    ----------
    dim : int
    pairs : tuple of (int, int)
        Index pairs ``(i, j)``, ``i <= j``, of the ``n = dim (dim + 1) / 2`` components.
    component_names : tuple of str
        ``("xx", "yy", "xy")`` in 2D.
    mandel_weights : ndarray, shape (n,)
        1 for a diagonal component, ``sqrt(2)`` for an off-diagonal one (read-only).
    correlations : mapping name -> (int, int)
        The independent correlation components and their (row, column) in the ``(n, n)``
        matrix: the diagonal, then the upper triangle row by row.
    """

    dim: int
    pairs: tuple[tuple[int, int], ...]
    component_names: tuple[str, ...]
    mandel_weights: np.ndarray
    correlations: types.MappingProxyType

    def __reduce__(self):
        return (notation, (self.dim,))

    @property
    def n_components(self) -> int:
        """``n = dim (dim + 1) / 2``: 3 in 2D, 6 in 3D."""
        return len(self.pairs)

    @property
    def n_correlations(self) -> int:
        """``n (n + 1) / 2`` independent correlation components: 6 in 2D, 21 in 3D."""
        return len(self.correlations)

    @property
    def correlation_names(self) -> tuple[str, ...]:
        """The names of :attr:`correlations`, in storage order (``xxxx, yyyy, xyxy, ...`` in 2D)."""
        return tuple(self.correlations)

    @property
    def correlation_pairs(self) -> tuple[tuple[int, int], ...]:
        """(row, column) of each correlation component, in storage order."""
        return tuple(self.correlations.values())

    @property
    def correlation_labels(self) -> dict[str, str]:
        """LaTeX labels ``$C_{xxxx}$`` of the correlation components, for figures."""
        return {name: rf"$C_{{{name}}}$" for name in self.correlations}

    def component(self, i: int, j: int) -> int:
        """Index of the component ``(i, j)`` (either order) in the component vectors."""
        key = (min(i, j), max(i, j))
        if key not in self.pairs:
            raise ValueError(f"({i}, {j}) is not a pair of axes of a {self.dim}D tensor")
        return self.pairs.index(key)


def _build(dim: int) -> Notation:
    pairs = _ORDER[dim]
    names = tuple(_AXES[i] + _AXES[j] for i, j in pairs)
    weights = np.array([1.0 if i == j else np.sqrt(2.0) for i, j in pairs])
    weights.flags.writeable = False
    n = len(pairs)
    rows = [(a, a) for a in range(n)] + [(a, b) for a in range(n) for b in range(a + 1, n)]
    correlations = {names[a] + names[b]: (a, b) for a, b in rows}
    return Notation(dim, pairs, names, weights, types.MappingProxyType(correlations))


@lru_cache(maxsize=None)
def notation(dim: int) -> Notation:
    """The :class:`Notation` of ``dim`` dimensions (one shared instance per dimension)."""
    if isinstance(dim, bool) or not isinstance(dim, (int, np.integer)) or int(dim) not in DIMENSIONS:
        raise ValueError(f"dim must be one of {', '.join(map(str, DIMENSIONS))}, got {dim!r}")
    return _build(int(dim))


def notation_of_size(n_components: int) -> Notation:
    """The notation whose stress vectors have ``n_components`` plain components (3: 2D, 6: 3D)."""
    for dim in DIMENSIONS:
        if notation(dim).n_components == n_components:
            return notation(dim)
    raise ValueError(f"no dimension has {n_components} stress components (2D has 3, 3D has 6)")


def stored_components(C: np.ndarray) -> np.ndarray:
    """The independent components of ``(..., n, n)`` correlation matrices, ``(..., n_corr)`` in the
    storage order of their dimension (2D: the six of :data:`COMPONENTS`; 3D: 21)."""
    rows, cols = np.array(notation_of_size(C.shape[-1]).correlation_pairs).T
    return C[..., rows, cols]


_2D = notation(2)

#: Index pairs (i, j) of the components xx, yy, xy in the package's order.
PAIRS: tuple[tuple[int, int], ...] = _2D.pairs

#: The six independent correlation components and their (row, column) in a (3, 3) matrix.
COMPONENTS: dict[str, tuple[int, int]] = dict(_2D.correlations)

#: LaTeX labels of the six components, for figures.
COMPONENT_LABELS: dict[str, str] = _2D.correlation_labels

#: Mandel weights of the (xx, yy, xy) components.
MANDEL_WEIGHTS = np.array(_2D.mandel_weights)


def symmetric_part(r: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Plain components of ``sym(r (x) f) = (r f^T + f r^T) / 2`` for rows of vectors, shape ``(M, n)``.

    ``r`` and ``f`` are ``(M, d)``; in 2D the columns are ``(r_x f_x, r_y f_y,
    (r_x f_y + r_y f_x) / 2)``.
    """
    nt = notation(r.shape[1])
    return np.column_stack(
        [r[:, i] * f[:, i] if i == j else 0.5 * (r[:, i] * f[:, j] + r[:, j] * f[:, i]) for i, j in nt.pairs]
    )


def _as_matrix(matrix: np.ndarray, name: str, dim: int) -> np.ndarray:
    n = notation(dim).n_components
    return real_array(matrix, name, (n, n))


def _weights_outer(dim: int) -> np.ndarray:
    w = notation(dim).mandel_weights
    return np.outer(w, w)


def voigt_to_mandel(voigt: np.ndarray, *, dim: int = 2) -> np.ndarray:
    """Convert a Voigt stiffness (shear entry mu) to Mandel form (shear entry 2 mu)."""
    v = _as_matrix(voigt, "voigt matrix", dim)
    return v * _weights_outer(dim)


def mandel_to_voigt(mandel: np.ndarray, *, dim: int = 2) -> np.ndarray:
    """Convert a Mandel matrix (shear entry 2 mu) to Voigt stiffness (shear entry mu)."""
    m = _as_matrix(mandel, "mandel matrix", dim)
    return m / _weights_outer(dim)


def tensor_to_voigt(tensor: np.ndarray, *, dim: int = 2) -> np.ndarray:
    """Read the Voigt stiffness off a ``(d, d, d, d)`` elastic tensor (no weights)."""
    nt = notation(dim)
    t = real_array(tensor, "elastic tensor", (dim,) * 4)
    out = np.empty((nt.n_components, nt.n_components))
    for a, (i, j) in enumerate(nt.pairs):
        for b, (k, l) in enumerate(nt.pairs):
            out[a, b] = t[i, j, k, l]
    return out


def voigt_to_tensor(voigt: np.ndarray, *, dim: int = 2) -> np.ndarray:
    """Expand a Voigt stiffness to the full ``(d, d, d, d)`` tensor with minor symmetries."""
    nt = notation(dim)
    v = _as_matrix(voigt, "voigt matrix", dim)
    out = np.empty((dim,) * 4)
    for a, (i, j) in enumerate(nt.pairs):
        for b, (k, l) in enumerate(nt.pairs):
            for ii, jj in {(i, j), (j, i)}:
                for kk, ll in {(k, l), (l, k)}:
                    out[ii, jj, kk, ll] = v[a, b]
    return out


def tensor_to_mandel(tensor: np.ndarray, *, dim: int = 2) -> np.ndarray:
    """Mandel matrix of a ``(d, d, d, d)`` elastic tensor."""
    return voigt_to_mandel(tensor_to_voigt(tensor, dim=dim), dim=dim)


def mandel_to_tensor(mandel: np.ndarray, *, dim: int = 2) -> np.ndarray:
    """Full ``(d, d, d, d)`` tensor of a Mandel matrix."""
    return voigt_to_tensor(mandel_to_voigt(mandel, dim=dim), dim=dim)


def rotation_matrix(angle: float) -> np.ndarray:
    """Counter-clockwise rotation of 2D vectors by ``angle`` radians (2D only: one angle)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


def stress_rotation_matrix(angle: float) -> np.ndarray:
    """Matrix ``T`` with ``s' = T s`` for plain 2D stress vectors s = (xx, yy, xy) (2D only).

    It represents ``sigma' = R sigma R^T`` (R a counter-clockwise rotation by
    ``angle``) on the package's plain component vectors, so a correlation matrix
    transforms as ``C' = T C T^T``.
    """
    c, s = np.cos(angle), np.sin(angle)
    return np.array(
        [
            [c * c, s * s, -2.0 * s * c],
            [s * s, c * c, 2.0 * s * c],
            [s * c, -s * c, c * c - s * s],
        ]
    )


def stress_transformation(rotation: np.ndarray) -> np.ndarray:
    """Matrix ``T`` with ``s' = T s`` for plain stress vectors, for any ``d x d`` matrix ``R``.

    It represents ``sigma' = R sigma R^T`` on the plain components of the notation of
    ``d`` dimensions (``(xx, yy, xy)`` in 2D, Voigt order in 3D):
    ``T[a, b] = R[i, k] R[j, l] + R[i, l] R[j, k]`` for ``a = (i, j)``, ``b = (k, l)``,
    ``k < l``, and ``R[i, k] R[j, k]`` for ``k = l``. A correlation matrix transforms as
    ``C' = T C T^T``; in 2D, for a rotation by ``angle``, ``T`` is
    :func:`stress_rotation_matrix`.
    """
    R = real_array(rotation, "rotation matrix")
    if R.ndim != 2 or R.shape[0] != R.shape[1] or R.shape[0] not in DIMENSIONS:
        raise ValueError(f"rotation matrix must have shape (2, 2) or (3, 3), got {R.shape}")
    nt = notation(R.shape[0])
    n = nt.n_components
    out = np.empty((n, n))
    for a, (i, j) in enumerate(nt.pairs):
        for b, (k, l) in enumerate(nt.pairs):
            out[a, b] = R[i, k] * R[j, l] + (R[i, l] * R[j, k] if k != l else 0.0)
    return out


def axis_rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """The 3x3 rotation by ``angle`` radians about ``axis`` (right-handed; Rodrigues' formula)."""
    a = real_array(axis, "axis", (3,))
    norm = float(np.sqrt(a @ a))
    if not np.isfinite(norm) or norm == 0.0:
        raise ValueError(f"axis must be a finite non-zero 3-vector, got {a.tolist()}")
    x, y, z = a / norm
    angle = real_number(angle, "angle")
    K = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * (K @ K)
