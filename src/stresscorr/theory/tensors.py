"""Two-dimensional elastic tensors.

An :class:`ElasticTensor` is an immutable value: a symmetric, positive-definite
linear map from strain to stress, ``sigma_ij = E_ijkl u_kl``. It is stored once, as
its Mandel matrix (see :mod:`stresscorr.theory.notation`), and converted on demand.

The 2D moduli used throughout are the *area* moduli of a 2D solid (stress is force
per length):

* bulk (area compression) modulus ``K``: ``sigma_kk / 2 = K u_kk`` under dilation,
* shear moduli: ``mu`` for an isotropic solid (also the triangular lattice), and
  ``mu_p`` (pure shear along the axes, ``u_xx = -u_yy``) and ``mu_s`` (simple shear
  ``u_xy``) for a square lattice,

so that the free energy density of a square lattice reads
``f = K/2 (u_xx + u_yy)^2 + mu_p/2 (u_xx - u_yy)^2 + 2 mu_s u_xy^2``
(isotropic: ``mu_p = mu_s = mu``), which is the paper's Eq. for the square lattice.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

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


@dataclass(frozen=True, eq=False, repr=False)
class ElasticTensor(_Stiffness):
    """A 2D elastic (stiffness) tensor, validated and immutable.

    Build one with a named constructor (:meth:`isotropic`, :meth:`square`,
    :meth:`rectangular`, :meth:`oblique`, :meth:`from_lame`, :meth:`from_young`)
    or from a matrix with :meth:`from_matrix`.

    Parameters
    ----------
    mandel : array_like, shape (3, 3)
        The Mandel matrix (shear entry ``2 mu`` for an isotropic solid). It must be
        finite, symmetric and positive definite; otherwise ``ValueError`` says why.
    """

    mandel: np.ndarray = field(repr=False)

    #: The dimension (a class constant; :class:`~stresscorr.theory.ElasticTensor3D` has 3).
    dim: ClassVar[int] = 2

    def __post_init__(self) -> None:
        object.__setattr__(self, "mandel", _validated_mandel(self.mandel, self.dim))

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_matrix(cls, matrix: np.ndarray, notation: str = "mandel") -> "ElasticTensor":
        """Build from a matrix in one of the notations ``"mandel"``, ``"voigt"``, ``"tensor"``.

        ``"mandel"`` is 3x3 with shear weighted by sqrt(2) (isotropic shear entry
        ``2 mu``, the paper's tilde-E); ``"voigt"`` is 3x3 acting on engineering
        shear strain (shear entry ``mu``); ``"tensor"`` is the (2, 2, 2, 2) array.
        """
        return cls(_mandel_from(matrix, notation, 2))

    @classmethod
    def isotropic(cls, K: float, mu: float) -> "ElasticTensor":
        """Isotropic solid (and the triangular lattice) from bulk ``K`` and shear ``mu``."""
        return cls.square(K, mu, mu, _names=("K", "mu", "mu"))

    triangular = isotropic

    @classmethod
    def square(
        cls, K: float, mu_p: float, mu_s: float, *, _names: tuple[str, str, str] = ("K", "mu_p", "mu_s")
    ) -> "ElasticTensor":
        """Square-lattice solid: bulk ``K``, pure-shear ``mu_p`` and simple-shear ``mu_s`` moduli."""
        K = _check_positive(_names[0], K)
        mu_p = _check_positive(_names[1], mu_p)
        mu_s = _check_positive(_names[2], mu_s)
        voigt = np.array([[K + mu_p, K - mu_p, 0.0], [K - mu_p, K + mu_p, 0.0], [0.0, 0.0, mu_s]])
        return cls.from_matrix(voigt, notation="voigt")

    @classmethod
    def rectangular(cls, C11: float, C22: float, C12: float, C66: float) -> "ElasticTensor":
        """Orthotropic (rectangular lattice) solid from Voigt constants.

        ``C11 = E_xxxx``, ``C22 = E_yyyy``, ``C12 = E_xxyy``, ``C66 = E_xyxy``.
        """
        return cls.oblique(C11, C22, C12, C66, 0.0, 0.0)

    orthotropic = rectangular

    @classmethod
    def oblique(
        cls, C11: float, C22: float, C12: float, C66: float, C16: float, C26: float
    ) -> "ElasticTensor":
        """General (oblique lattice) solid: the six independent Voigt constants.

        ``C16 = E_xxxy`` and ``C26 = E_yyxy`` couple normal and shear components.
        """
        C11, C22, C12, C66, C16, C26 = (
            _nt.real_number(v, name)
            for v, name in zip((C11, C22, C12, C66, C16, C26), ("C11", "C22", "C12", "C66", "C16", "C26"))
        )
        voigt = np.array([[C11, C12, C16], [C12, C22, C26], [C16, C26, C66]], dtype=float)
        return cls.from_matrix(voigt, notation="voigt")

    @classmethod
    def from_lame(cls, lam: float, mu: float) -> "ElasticTensor":
        """Isotropic solid from the 2D Lame constants: ``K = lam + mu``."""
        mu = _check_positive("mu", mu)
        lam = _nt.real_number(lam, "lam")
        if lam + mu <= 0.0:
            raise ValueError(f"Lame constants need lam + mu > 0 (K > 0), got lam={lam!r}, mu={mu!r}")
        return cls.isotropic(lam + mu, mu)

    @classmethod
    def from_young(cls, young: float, poisson: float) -> "ElasticTensor":
        """Isotropic solid from the 2D Young's modulus and Poisson ratio.

        In 2D, ``Y = 4 K mu / (K + mu)`` and ``nu = (K - mu) / (K + mu)``, so
        ``K = Y / (2 (1 - nu))`` and ``mu = Y / (2 (1 + nu))``; stability needs
        ``-1 < nu < 1``.
        """
        young = _check_positive("young", young)
        poisson = _nt.real_number(poisson, "poisson")
        if not (-1.0 < poisson < 1.0):
            raise ValueError(f"a 2D Poisson ratio must lie in (-1, 1), got {poisson!r}")
        return cls.isotropic(young / (2.0 * (1.0 - poisson)), young / (2.0 * (1.0 + poisson)))

    # ------------------------------------------------------------------ rotation
    def rotated(self, angle: float) -> "ElasticTensor":
        """The material rotated counter-clockwise by ``angle`` radians.

        ``E'_ijkl = R_ia R_jb R_kc R_ld E_abcd``.
        """
        R = _nt.rotation_matrix(_nt.real_number(angle, "angle"))
        t = np.einsum("ia,jb,kc,ld,abcd->ijkl", R, R, R, R, self.tensor)
        return ElasticTensor.from_matrix(t, notation="tensor")

    # ------------------------------------------------------------------ moduli
    def _square_symmetric(self, rtol: float = 1e-9) -> bool:
        v = self.voigt
        scale = np.max(np.abs(v))
        return (
            abs(v[0, 0] - v[1, 1]) <= rtol * scale
            and abs(v[0, 2]) <= rtol * scale
            and abs(v[1, 2]) <= rtol * scale
        )

    @property
    def bulk_modulus(self) -> float:
        """Area bulk modulus ``K = (C11 + C22 + 2 C12) / 4``.

        Defined (raises ``ValueError`` otherwise) when a dilation produces an
        isotropic stress, i.e. for square symmetry or higher in this frame.
        """
        if not self._square_symmetric():
            raise ValueError(
                "the bulk modulus is defined here only for tensors of square or higher "
                "symmetry in this frame (C11 == C22, C16 == C26 == 0)"
            )
        v = self.voigt
        return float((v[0, 0] + v[1, 1] + 2.0 * v[0, 1]) / 4.0)

    @property
    def shear_moduli(self) -> tuple[float, float]:
        """``(mu_p, mu_s)``: pure-shear ``(C11 - C12) / 2`` and simple-shear ``C66`` moduli."""
        if not self._square_symmetric():
            raise ValueError(
                "shear moduli (mu_p, mu_s) are defined only for tensors of square or higher "
                "symmetry in this frame (C11 == C22, C16 == C26 == 0)"
            )
        v = self.voigt
        return float((v[0, 0] - v[0, 1]) / 2.0), float(v[2, 2])

    @property
    def is_isotropic(self) -> bool:
        """True when ``mu_p == mu_s`` (to 1e-9) in a square-symmetric frame."""
        if not self._square_symmetric():
            return False
        mu_p, mu_s = self.shear_moduli
        return abs(mu_p - mu_s) <= 1e-9 * max(abs(mu_p), abs(mu_s))

    @property
    def shear_modulus(self) -> float:
        """Shear modulus ``mu`` of an isotropic tensor."""
        if not self.is_isotropic:
            raise ValueError(
                "the shear modulus is defined only for an isotropic tensor; "
                "use shear_moduli for a square lattice"
            )
        return self.shear_moduli[0]

    def __repr__(self) -> str:
        v = np.array2string(self.voigt, precision=6, separator=", ")
        return f"ElasticTensor(voigt={v})"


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


