"""Index conventions for 2D symmetric tensors and elastic tensors.

This module owns every convention about how a symmetric 2x2 tensor and a 2D elastic
tensor are written as vectors and matrices. Nothing else in the package repeats
these factors.

Component order
    Stress-like vectors are always ordered ``(xx, yy, xy)``; the ``(3, 3)`` correlation
    matrices of the package use this order for both index pairs, with the *plain*
    components (no weights): ``C[..., 0, 2]`` is ``<sigma_xx sigma_xy>``.

The three notations of an elastic tensor E_ijkl (sigma_ij = E_ijkl u_kl)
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

import numpy as np

__all__ = [
    "COMPONENTS",
    "COMPONENT_LABELS",
    "MANDEL_WEIGHTS",
    "PAIRS",
    "mandel_to_tensor",
    "mandel_to_voigt",
    "rotation_matrix",
    "stress_rotation_matrix",
    "tensor_to_mandel",
    "tensor_to_voigt",
    "voigt_to_mandel",
    "voigt_to_tensor",
]

#: Index pairs (i, j) of the components xx, yy, xy in the package's order.
PAIRS: tuple[tuple[int, int], ...] = ((0, 0), (1, 1), (0, 1))

#: The six independent correlation components and their (row, column) in a (3, 3) matrix.
COMPONENTS: dict[str, tuple[int, int]] = {
    "xxxx": (0, 0),
    "yyyy": (1, 1),
    "xyxy": (2, 2),
    "xxyy": (0, 1),
    "xxxy": (0, 2),
    "yyxy": (1, 2),
}

#: LaTeX labels of the six components, for figures.
COMPONENT_LABELS: dict[str, str] = {name: rf"$C_{{{name}}}$" for name in COMPONENTS}

#: Mandel weights of the (xx, yy, xy) components.
MANDEL_WEIGHTS = np.array([1.0, 1.0, np.sqrt(2.0)])


def real_array(value: object, name: str, shape: tuple[int, ...] | None = None) -> np.ndarray:
    """``value`` as a float64 array (of ``shape`` if given).

    ``TypeError`` names ``name`` for what is not an array of real numbers (None, strings,
    booleans, complex values); ``ValueError`` for a wrong shape. NaN is left to the caller.
    """
    if value is None or isinstance(value, (str, bytes)):
        raise TypeError(f"{name} must be an array of real numbers, got {type(value).__name__}")
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as exc:  # ragged nested lists
        raise TypeError(f"{name} must be a rectangular array of real numbers, got a ragged {type(value).__name__}") from exc
    if raw.dtype.kind not in "iuf":
        raise TypeError(f"{name} must be an array of real numbers, got dtype {raw.dtype}")
    arr = raw.astype(float)
    if shape is not None and arr.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
    return arr


def real_number(value: object, name: str) -> float:
    """``value`` as a finite float; ``TypeError`` for a non-number (bool, str, array), ``ValueError`` for NaN/inf."""
    if isinstance(value, (bool, np.bool_, str, bytes)) or np.ndim(value) != 0:
        raise TypeError(f"{name} must be a real number, got {value!r}")
    try:
        out = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a real number, got {value!r}") from None
    if isinstance(value, complex) or not np.isfinite(out):
        raise ValueError(f"{name} must be a finite real number, got {value!r}")
    return out


def _as_matrix(matrix: np.ndarray, name: str) -> np.ndarray:
    return real_array(matrix, name, (3, 3))


def voigt_to_mandel(voigt: np.ndarray) -> np.ndarray:
    """Convert a Voigt stiffness (shear entry mu) to Mandel form (shear entry 2 mu)."""
    v = _as_matrix(voigt, "voigt matrix")
    return v * np.outer(MANDEL_WEIGHTS, MANDEL_WEIGHTS)


def mandel_to_voigt(mandel: np.ndarray) -> np.ndarray:
    """Convert a Mandel matrix (shear entry 2 mu) to Voigt stiffness (shear entry mu)."""
    m = _as_matrix(mandel, "mandel matrix")
    return m / np.outer(MANDEL_WEIGHTS, MANDEL_WEIGHTS)


def tensor_to_voigt(tensor: np.ndarray) -> np.ndarray:
    """Read the Voigt stiffness off a (2, 2, 2, 2) elastic tensor (no weights)."""
    t = real_array(tensor, "elastic tensor", (2, 2, 2, 2))
    out = np.empty((3, 3))
    for a, (i, j) in enumerate(PAIRS):
        for b, (k, l) in enumerate(PAIRS):
            out[a, b] = t[i, j, k, l]
    return out


def voigt_to_tensor(voigt: np.ndarray) -> np.ndarray:
    """Expand a Voigt stiffness to the full (2, 2, 2, 2) tensor with minor symmetries."""
    v = _as_matrix(voigt, "voigt matrix")
    out = np.empty((2, 2, 2, 2))
    for a, (i, j) in enumerate(PAIRS):
        for b, (k, l) in enumerate(PAIRS):
            for ii, jj in {(i, j), (j, i)}:
                for kk, ll in {(k, l), (l, k)}:
                    out[ii, jj, kk, ll] = v[a, b]
    return out


def tensor_to_mandel(tensor: np.ndarray) -> np.ndarray:
    """Mandel matrix of a (2, 2, 2, 2) elastic tensor."""
    return voigt_to_mandel(tensor_to_voigt(tensor))


def mandel_to_tensor(mandel: np.ndarray) -> np.ndarray:
    """Full (2, 2, 2, 2) tensor of a Mandel matrix."""
    return voigt_to_tensor(mandel_to_voigt(mandel))


def rotation_matrix(angle: float) -> np.ndarray:
    """Counter-clockwise rotation of vectors by ``angle`` radians."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


def stress_rotation_matrix(angle: float) -> np.ndarray:
    """Matrix ``T`` with ``s' = T s`` for plain stress vectors s = (xx, yy, xy).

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
