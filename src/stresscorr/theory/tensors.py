"""Elastic tensors in two and three dimensions.

An :class:`ElasticTensor` is an immutable value: a symmetric, positive-definite linear map
from strain to stress, ``sigma_ij = E_ijkl u_kl``, in ``d = 2`` or 3 dimensions. It is stored
once, as its Mandel matrix (3 x 3 in 2D, 6 x 6 in 3D; see :mod:`stresscorr.theory.notation`),
whose size is its dimension, and converted on demand: ``"voigt"`` acts on the engineering
strain (isotropic shear entries ``mu``), ``"mandel"`` on the orthonormal vector with
``sqrt(2)`` weights (shear entries ``2 mu``), ``"tensor"`` is the ``(d, d, d, d)`` array.

Moduli are those of a solid of the tensor's dimension (stress is force per length in 2D,
per area in 3D):

* bulk modulus ``K`` (``sigma_kk / d = K u_kk`` under dilation) and shear modulus ``mu`` of an
  isotropic solid (also the triangular lattice in 2D): Voigt ``C11 = K + 2 mu (d - 1) / d``,
  ``C12 = K - 2 mu / d``; Lame ``lambda = K - 2 mu / d``; 2D Young's modulus
  ``Y = 4 K mu / (K + mu)`` and ``nu = (K - mu) / (K + mu)``, 3D ``E = 9 K mu / (3 K + mu)`` and
  ``nu = (3 K - 2 mu) / (2 (3 K + mu))``;
* 2D square lattice: ``K``, the pure-shear ``mu_p`` (``u_xx = -u_yy``) and simple-shear ``mu_s``
  (``u_xy``) moduli, ``f = K/2 (u_xx + u_yy)^2 + mu_p/2 (u_xx - u_yy)^2 + 2 mu_s u_xy^2``
  (the paper's Eq. for the square lattice);
* 3D cubic solid (axes along the cube edges): ``C11 = E_xxxx``, ``C12 = E_xxyy``,
  ``C44 = E_yzyz``; stable when ``C11 - C12 > 0``, ``C11 + 2 C12 > 0`` and ``C44 > 0``;
  isotropic when the Zener ratio ``2 C44 / (C11 - C12)`` is 1.

What differs by dimension (the isotropic Voigt matrix, the Lame and Young conversions, the
symmetry a bulk modulus needs, how a rotation is given) is in the table :data:`_SOLIDS`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import numpy as np

from . import notation as _nt

__all__ = ["ElasticTensor"]

_NOTATIONS = ("mandel", "voigt", "tensor")
_SYMMETRY_RTOL = 1e-9


def _check_positive(name: str, value: float) -> float:
    if isinstance(value, (bool, np.bool_, str, bytes)) or np.ndim(value) != 0:
        raise TypeError(f"{name} must be a real number, got {value!r}")
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a real number, got {value!r}") from None
    if not np.isfinite(value) or value <= 0.0:
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return value


def _validated_mandel(matrix: np.ndarray, dim: int) -> np.ndarray:
    """A read-only copy of a Mandel matrix of ``dim`` dimensions: finite, symmetric, positive definite.

    The one validation of every elastic tensor (2D and 3D); ``ValueError`` says what fails.
    """
    n = _nt.notation(dim).n_components
    m = np.array(_nt.real_array(matrix, "Mandel matrix", (n, n)), copy=True)
    if not np.all(np.isfinite(m)):
        raise ValueError(f"elastic tensor has non-finite entries: {m.tolist()}")
    scale = np.max(np.abs(m))
    if scale == 0.0:
        raise ValueError("elastic tensor is identically zero; it is not positive definite")
    asym = np.max(np.abs(m - m.T))
    if asym > _SYMMETRY_RTOL * scale:
        raise ValueError(
            "elastic tensor is not symmetric (major symmetry E_ijkl = E_klij violated: "
            f"max |M - M^T| = {asym:.3g} for entries of size {scale:.3g})"
        )
    m = 0.5 * (m + m.T)
    eigenvalues = np.linalg.eigvalsh(m)
    if eigenvalues[0] <= 1e-12 * scale:
        raise ValueError(
            "elastic tensor is not positive definite (Mandel eigenvalues "
            f"{np.array2string(eigenvalues, precision=4)}): the solid would be "
            "mechanically unstable"
        )
    m.flags.writeable = False
    return m


def _check_notation(notation: object) -> str:
    if not isinstance(notation, str) or notation not in _NOTATIONS:
        raise ValueError(
            f"unknown notation {notation!r}; choose one of {', '.join(map(repr, _NOTATIONS))}"
        )
    return notation


def _mandel_from(matrix: np.ndarray, notation: str, dim: int) -> np.ndarray:
    """The Mandel matrix of ``matrix`` given in ``notation`` (``"mandel"``, ``"voigt"``, ``"tensor"``)."""
    _check_notation(notation)
    n = _nt.notation(dim).n_components
    if notation == "mandel":
        return _nt.real_array(matrix, "a 'mandel' matrix", (n, n))
    if notation == "voigt":
        return _nt.voigt_to_mandel(_nt.real_array(matrix, "a 'voigt' matrix", (n, n)), dim=dim)
    t = _nt.real_array(matrix, "a 'tensor'", (dim,) * 4)
    if not np.all(np.isfinite(t)):
        raise ValueError(f"elastic tensor has non-finite entries: {_nt.tensor_to_mandel(t, dim=dim).tolist()}")
    _check_tensor_symmetries(t)
    return _nt.tensor_to_mandel(t, dim=dim)


class _Stiffness:
    """What every elastic tensor does, in any dimension: its notations, compliance, equality.

    A subclass is a frozen dataclass with the field ``mandel`` and a class attribute
    ``dim``; conventions are those of :mod:`stresscorr.theory.notation` for that ``dim``.
    """

    dim: int
    mandel: np.ndarray

    @property
    def voigt(self) -> np.ndarray:
        """Voigt stiffness, shear entries ``mu`` (a new array)."""
        return _nt.mandel_to_voigt(self.mandel, dim=self.dim)

    @property
    def tensor(self) -> np.ndarray:
        """Full ``(d, d, d, d)`` stiffness tensor (a new array)."""
        return _nt.mandel_to_tensor(self.mandel, dim=self.dim)

    def to(self, notation: str) -> np.ndarray:
        """The stiffness in ``"mandel"``, ``"voigt"`` or ``"tensor"`` notation."""
        _check_notation(notation)
        return np.array(self.mandel) if notation == "mandel" else getattr(self, notation)

    def compliance(self, notation: str = "voigt") -> np.ndarray:
        """Compliance ``S = E^-1``.

        ``"voigt"``: the inverse of the Voigt stiffness; ``s^T S s = 2 f`` for the plain
        stress vector ``s`` (2D ``(sigma_xx, sigma_yy, sigma_xy)``, 3D Voigt order).
        ``"mandel"``: the inverse of the Mandel matrix. ``"tensor"``: ``S_ijkl`` with
        ``u_ij = S_ijkl sigma_kl``.
        """
        s_mandel = np.linalg.inv(self.mandel)
        if notation == "mandel":
            return s_mandel
        if notation == "voigt":
            return np.linalg.inv(self.voigt)
        if notation == "tensor":
            return _nt.mandel_to_tensor(s_mandel, dim=self.dim)
        _check_notation(notation)
        raise AssertionError("unreachable")  # pragma: no cover

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        return bool(np.array_equal(self.mandel, other.mandel))

    def __hash__(self) -> int:
        return hash(self.mandel.tobytes())


def _check_rotation(rotation: np.ndarray, dim: int) -> np.ndarray:
    """``rotation`` as a proper ``dim x dim`` rotation matrix (orthogonal to 1e-9, det +1)."""
    R = _nt.real_array(rotation, "rotation matrix R", (dim, dim))
    if not np.all(np.isfinite(R)):
        raise ValueError(f"rotation matrix R has non-finite entries: {R.tolist()}")
    err = float(np.max(np.abs(R @ R.T - np.eye(dim))))
    if err > 1e-9:
        raise ValueError(f"R must be a rotation matrix: R R^T differs from the identity by {err:.3g} (tolerance 1e-9)")
    if np.linalg.det(R) < 0:
        raise ValueError("R must be a proper rotation (det R = +1), got det R = -1: a reflection")
    return R


def _dimension_of(matrix: object, name: str, square: bool = True) -> int:
    """The dimension a matrix (``square``: ``(n, n)``) or a tensor ``(d, d, d, d)`` is of."""
    shape = np.shape(matrix)
    if square:
        for dim in _SOLIDS:
            if shape == (_nt.notation(dim).n_components,) * 2:
                return dim
        return 2  # not of either size: the 2D shape check names what was expected
    for dim in _SOLIDS:
        if shape == (dim,) * 4:
            return dim
    return 2


@dataclass(frozen=True)
class _Solid:
    """What an elastic tensor's constructors and moduli need to know of its dimension."""

    dim: int
    #: The Lame constants' condition ``K = lambda + 2 mu / d > 0``, as the message writes it.
    lame_text: str
    #: The Poisson ratio's open interval of stability, and as the message writes it.
    poisson_range: tuple[float, float]
    poisson_text: str
    #: The frame symmetry that defines a bulk modulus ("square" in 2D, "cubic" in 3D).
    symmetry_text: str

    def isotropic_voigt(self, K: float, mu: float) -> np.ndarray:
        d = self.dim
        n = _nt.notation(d).n_components
        voigt = np.zeros((n, n))
        voigt[:d, :d] = K - 2.0 * mu / d
        voigt[range(d), range(d)] = K + 2.0 * mu * (d - 1) / d
        voigt[range(d, n), range(d, n)] = mu
        return voigt

    def from_young(self, young: float, poisson: float) -> tuple[float, float]:
        if self.dim == 2:
            return young / (2.0 * (1.0 - poisson)), young / (2.0 * (1.0 + poisson))
        return young / (3.0 * (1.0 - 2.0 * poisson)), young / (2.0 * (1.0 + poisson))


_SOLIDS = {
    2: _Solid(2, "lam + mu > 0", (-1.0, 1.0), "(-1, 1)", "square or higher symmetry in this frame (C11 == C22, C16 == C26 == 0)"),
    3: _Solid(3, "lam + 2 mu / 3 > 0", (-1.0, 0.5), "(-1, 1/2)",
              "cubic or higher symmetry in this frame (C11 == C22 == C33, C12 == C13 == C23, C44 == C55 == C66, "
              "no other entries)"),
}


@dataclass(frozen=True, eq=False, repr=False)
class ElasticTensor(_Stiffness):
    """An elastic (stiffness) tensor in 2D or 3D, validated and immutable.

    Build one with a named constructor (:meth:`isotropic`, :meth:`from_lame`,
    :meth:`from_young` in either dimension; :meth:`square`, :meth:`rectangular`,
    :meth:`oblique` in 2D; :meth:`cubic` in 3D) or from a matrix with :meth:`from_matrix`;
    :meth:`rotated` turns the material.

    Parameters
    ----------
    mandel : array_like, shape (3, 3) or (6, 6)
        The Mandel matrix (shear entries ``2 mu`` for an isotropic solid); its size is the
        dimension. It must be finite, symmetric and positive definite; otherwise
        ``ValueError`` says why.
    """

    mandel: np.ndarray = field(repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "mandel", _validated_mandel(self.mandel, _dimension_of(self.mandel, "mandel")))

    @property
    def dim(self) -> int:
        """The dimension, 2 or 3 (from the size of the Mandel matrix)."""
        return 2 if self.mandel.shape[0] == 3 else 3

    @property
    def _solid(self) -> _Solid:
        return _SOLIDS[self.dim]

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_matrix(cls, matrix: np.ndarray, notation: str = "mandel") -> "ElasticTensor":
        """Build from a matrix in one of the notations ``"mandel"``, ``"voigt"``, ``"tensor"``.

        ``"mandel"`` is 3x3 (2D) or 6x6 (3D) with the shear rows and columns weighted by
        sqrt(2) (isotropic shear entries ``2 mu``, the paper's tilde-E in 2D); ``"voigt"`` the
        same size acting on the engineering strain (shear entries ``mu``); ``"tensor"`` is the
        ``(d, d, d, d)`` array with minor and major symmetries. The size gives the dimension.
        """
        _check_notation(notation)
        return cls(_mandel_from(matrix, notation, _dimension_of(matrix, notation, square=notation != "tensor")))

    @classmethod
    def isotropic(cls, K: float, mu: float, *, dim: int = 2) -> "ElasticTensor":
        """Isotropic solid (and the 2D triangular lattice) from the bulk modulus ``K`` and the
        shear modulus ``mu`` of ``dim`` dimensions (both > 0)."""
        solid = _solid_of(dim)
        K = _check_positive("K", K)
        mu = _check_positive("mu", mu)
        return cls.from_matrix(solid.isotropic_voigt(K, mu), notation="voigt")

    @classmethod
    def triangular(cls, K: float, mu: float) -> "ElasticTensor":
        """The 2D triangular lattice: isotropic, bulk ``K`` and shear ``mu``."""
        return cls.square(K, mu, mu, _names=("K", "mu", "mu"))

    @classmethod
    def square(
        cls, K: float, mu_p: float, mu_s: float, *, _names: tuple[str, str, str] = ("K", "mu_p", "mu_s")
    ) -> "ElasticTensor":
        """2D square-lattice solid: bulk ``K``, pure-shear ``mu_p`` and simple-shear ``mu_s`` moduli."""
        K = _check_positive(_names[0], K)
        mu_p = _check_positive(_names[1], mu_p)
        mu_s = _check_positive(_names[2], mu_s)
        voigt = np.array([[K + mu_p, K - mu_p, 0.0], [K - mu_p, K + mu_p, 0.0], [0.0, 0.0, mu_s]])
        return cls.from_matrix(voigt, notation="voigt")

    @classmethod
    def rectangular(cls, C11: float, C22: float, C12: float, C66: float) -> "ElasticTensor":
        """2D orthotropic (rectangular lattice) solid from Voigt constants.

        ``C11 = E_xxxx``, ``C22 = E_yyyy``, ``C12 = E_xxyy``, ``C66 = E_xyxy``.
        """
        return cls.oblique(C11, C22, C12, C66, 0.0, 0.0)

    orthotropic = rectangular

    @classmethod
    def oblique(
        cls, C11: float, C22: float, C12: float, C66: float, C16: float, C26: float
    ) -> "ElasticTensor":
        """General 2D (oblique lattice) solid: the six independent Voigt constants.

        ``C16 = E_xxxy`` and ``C26 = E_yyxy`` couple normal and shear components.
        """
        C11, C22, C12, C66, C16, C26 = (
            _nt.real_number(v, name)
            for v, name in zip((C11, C22, C12, C66, C16, C26), ("C11", "C22", "C12", "C66", "C16", "C26"))
        )
        voigt = np.array([[C11, C12, C16], [C12, C22, C26], [C16, C26, C66]], dtype=float)
        return cls.from_matrix(voigt, notation="voigt")

    @classmethod
    def cubic(cls, C11: float, C12: float, C44: float) -> "ElasticTensor":
        """3D cubic solid, axes along the cube edges, from its three Voigt constants.

        Stability, ``C11 - C12 > 0``, ``C11 + 2 C12 > 0`` and ``C44 > 0``, is the check of
        positive definiteness (its eigenvalues).
        """
        C11, C12, C44 = (_nt.real_number(v, name) for v, name in zip((C11, C12, C44), ("C11", "C12", "C44")))
        voigt = np.zeros((6, 6))
        voigt[:3, :3] = C12
        voigt[range(3), range(3)] = C11
        voigt[range(3, 6), range(3, 6)] = C44
        return cls.from_matrix(voigt, notation="voigt")

    @classmethod
    def from_lame(cls, lam: float, mu: float, *, dim: int = 2) -> "ElasticTensor":
        """Isotropic solid from the Lame constants of ``dim`` dimensions: ``K = lam + 2 mu / d`` (> 0)."""
        solid = _solid_of(dim)
        mu = _check_positive("mu", mu)
        lam = _nt.real_number(lam, "lam")
        K = lam + 2.0 * mu / dim
        if K <= 0.0:
            raise ValueError(f"Lame constants need {solid.lame_text} (K > 0), got lam={lam!r}, mu={mu!r}")
        return cls.isotropic(K, mu, dim=dim)

    @classmethod
    def from_young(cls, young: float, poisson: float, *, dim: int = 2) -> "ElasticTensor":
        """Isotropic solid from Young's modulus and the Poisson ratio of ``dim`` dimensions.

        2D: ``Y = 4 K mu / (K + mu)``, ``nu = (K - mu) / (K + mu)``, so ``K = Y / (2 (1 - nu))``,
        ``mu = Y / (2 (1 + nu))``, stable for ``-1 < nu < 1``. 3D: ``K = E / (3 (1 - 2 nu))``,
        ``mu = E / (2 (1 + nu))``, ``-1 < nu < 1/2``.
        """
        solid = _solid_of(dim)
        young = _check_positive("young", young)
        poisson = _nt.real_number(poisson, "poisson")
        lo, hi = solid.poisson_range
        if not (lo < poisson < hi):
            raise ValueError(f"a {dim}D Poisson ratio must lie in {solid.poisson_text}, got {poisson!r}")
        K, mu = solid.from_young(young, poisson)
        return cls.isotropic(K, mu, dim=dim)

    # ------------------------------------------------------------------ rotation
    def rotated(self, rotation: float | np.ndarray) -> "ElasticTensor":
        """The material turned: by ``rotation`` radians counter-clockwise (2D), or by a rotation
        matrix (``d x d``, orthogonal, det +1; in 3D
        :func:`stresscorr.theory.notation.axis_rotation` builds one from an axis and an angle).

        ``E'_ijkl = R_ia R_jb R_kc R_ld E_abcd``: a material direction ``n`` becomes ``R n``.
        """
        if self.dim == 2 and np.ndim(rotation) == 0:
            R = _nt.rotation_matrix(_nt.real_number(rotation, "angle"))
        else:
            R = _check_rotation(rotation, self.dim)
        t = np.einsum("ia,jb,kc,ld,abcd->ijkl", R, R, R, R, self.tensor)
        return ElasticTensor.from_matrix(t, notation="tensor")

    # ------------------------------------------------------------------ symmetry and moduli
    def _frame_symmetric(self, rtol: float = 1e-9) -> bool:
        """Square (2D) or cubic (3D) symmetry with the axes along x, y (, z)."""
        v = self.voigt
        d = self.dim
        n = v.shape[0]
        scale = np.max(np.abs(v))
        expected = np.zeros((n, n))
        expected[:d, :d] = v[0, 1]
        expected[range(d), range(d)] = v[0, 0]
        expected[range(d, n), range(d, n)] = v[d, d]
        return bool(np.max(np.abs(v - expected)) <= rtol * scale)

    def _require_frame_symmetry(self, what: str) -> np.ndarray:
        if not self._frame_symmetric():
            raise ValueError(f"{what} defined here only for tensors of {self._solid.symmetry_text}")
        return self.voigt

    @property
    def bulk_modulus(self) -> float:
        """Bulk modulus ``K = sigma_kk / (d u_kk)`` under dilation: ``(C11 + C22 + 2 C12) / 4`` in 2D,
        ``(C11 + 2 C12) / 3`` in 3D.

        Defined (raises ``ValueError`` otherwise) when a dilation produces an isotropic
        stress, i.e. for square (2D) or cubic (3D) symmetry or higher in this frame.
        """
        v = self._require_frame_symmetry("the bulk modulus is")
        if self.dim == 2:
            return float((v[0, 0] + v[1, 1] + 2.0 * v[0, 1]) / 4.0)
        return (float(v[0, 0]) + 2.0 * float(v[0, 1])) / 3.0

    @property
    def shear_moduli(self) -> tuple[float, float]:
        """2D: ``(mu_p, mu_s)``, pure-shear ``(C11 - C12) / 2`` and simple-shear ``C66``; 3D:
        ``((C11 - C12) / 2, C44)``, the two shear moduli of a cubic solid."""
        v = self._require_frame_symmetry("shear moduli (mu_p, mu_s) are")
        d = self.dim
        return float((v[0, 0] - v[0, 1]) / 2.0), float(v[d, d])

    @property
    def is_cubic(self) -> bool:
        """True for a 3D tensor of cubic (or higher) symmetry with the cube edges along x, y, z."""
        return self.dim == 3 and self._frame_symmetric()

    @property
    def cubic_constants(self) -> tuple[float, float, float]:
        """``(C11, C12, C44)`` of a 3D tensor of cubic symmetry in this frame."""
        if not self.is_cubic:
            raise ValueError(
                "cubic constants are defined only for 3D tensors of cubic or higher symmetry in this frame "
                "(C11 == C22 == C33, C12 == C13 == C23, C44 == C55 == C66, no other entries)"
            )
        v = self.voigt
        return float(v[0, 0]), float(v[0, 1]), float(v[3, 3])

    @property
    def is_isotropic(self) -> bool:
        """True when the two shear moduli of the frame symmetry are equal (to 1e-9)."""
        if not self._frame_symmetric():
            return False
        mu_p, mu_s = self.shear_moduli
        return abs(mu_p - mu_s) <= 1e-9 * max(abs(mu_p), abs(mu_s))

    @property
    def shear_modulus(self) -> float:
        """Shear modulus ``mu`` of an isotropic tensor."""
        if not self.is_isotropic:
            other = "shear_moduli for a square lattice" if self.dim == 2 else "cubic_constants for a cubic one"
            raise ValueError(f"the shear modulus is defined only for an isotropic tensor; use {other}")
        return self.shear_moduli[0]

    def __repr__(self) -> str:
        v = np.array2string(self.voigt, precision=6, separator=", ")
        return f"ElasticTensor(voigt={v})"


def _solid_of(dim: object) -> _Solid:
    if isinstance(dim, bool) or dim not in _SOLIDS:
        raise ValueError(f"dim must be 2 or 3, got {dim!r}")
    return _SOLIDS[dim]


def _check_tensor_symmetries(t: np.ndarray) -> None:
    scale = np.max(np.abs(t)) or 1.0
    checks = {
        "minor symmetry E_ijkl = E_jikl": t - t.transpose(1, 0, 2, 3),
        "minor symmetry E_ijkl = E_ijlk": t - t.transpose(0, 1, 3, 2),
        "major symmetry E_ijkl = E_klij": t - t.transpose(2, 3, 0, 1),
    }
    for name, diff in checks.items():
        err = np.max(np.abs(diff))
        if err > _SYMMETRY_RTOL * scale:
            raise ValueError(f"elastic tensor is not symmetric ({name} violated by {err:.3g})")


