"""Three-dimensional elastic tensors.

An :class:`ElasticTensor3D` is the 3D sibling of :class:`~stresscorr.theory.ElasticTensor`:
an immutable, validated, symmetric positive-definite map from strain to stress,
``sigma_ij = E_ijkl u_kl``, stored once as its ``6 x 6`` Mandel matrix and converted on
demand. The notations are those of :func:`stresscorr.theory.notation.notation` for
``dim = 3``: plain components in the Voigt order ``(xx, yy, zz, yz, xz, xy)``; the
``"voigt"`` matrix acts on the engineering strain ``(u_xx, u_yy, u_zz, 2 u_yz, 2 u_xz,
2 u_xy)`` (an isotropic solid has shear entries ``mu``), the ``"mandel"`` matrix on the
orthonormal vector with ``sqrt(2)`` weights (shear entries ``2 mu``), ``"tensor"`` is the
``(3, 3, 3, 3)`` array. The validation is the 2D one (finite, minor and major symmetry,
positive definite), written once in :mod:`stresscorr.theory.tensors`.

Moduli are those of a 3D solid (stress is force per area):

* isotropic: bulk modulus ``K`` (``sigma_kk / 3 = K u_kk``) and shear modulus ``mu``;
  Voigt ``C11 = K + 4 mu / 3``, ``C12 = K - 2 mu / 3``, ``C44 = mu``; Lame
  ``lambda = K - 2 mu / 3``; Young's modulus ``E = 9 K mu / (3 K + mu)``, Poisson ratio
  ``nu = (3 K - 2 mu) / (2 (3 K + mu))``;
* cubic (axes along the cube edges): ``C11 = E_xxxx``, ``C12 = E_xxyy``, ``C44 = E_yzyz``, so
  that ``f = C11/2 (u_xx^2 + u_yy^2 + u_zz^2) + C12 (u_xx u_yy + u_yy u_zz + u_zz u_xx)
  + 2 C44 (u_yz^2 + u_xz^2 + u_xy^2)``; stable when ``C11 - C12 > 0``, ``C11 + 2 C12 > 0``
  and ``C44 > 0``; isotropic when the Zener ratio ``2 C44 / (C11 - C12)`` is 1.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from . import notation as _nt
from .tensors import _check_positive, _check_rotation, _mandel_from, _Stiffness, _validated_mandel

__all__ = ["ElasticTensor3D"]

_RTOL = 1e-9


@dataclass(frozen=True, eq=False, repr=False)
class ElasticTensor3D(_Stiffness):
    """A 3D elastic (stiffness) tensor, validated and immutable.

    Build one with :meth:`isotropic`, :meth:`cubic`, :meth:`from_lame`,
    :meth:`from_young` or from a matrix with :meth:`from_matrix`; :meth:`rotated` turns
    the material.

    Parameters
    ----------
    mandel : array_like, shape (6, 6)
        The Mandel matrix (shear entries ``2 mu`` for an isotropic solid). It must be
        finite, symmetric and positive definite; otherwise ``ValueError`` says why.
    """

    mandel: np.ndarray = field(repr=False)

    #: The dimension (a class constant).
    dim: ClassVar[int] = 3

    def __post_init__(self) -> None:
        object.__setattr__(self, "mandel", _validated_mandel(self.mandel, self.dim))

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_matrix(cls, matrix: np.ndarray, notation: str = "mandel") -> "ElasticTensor3D":
        """Build from a matrix in one of the notations ``"mandel"``, ``"voigt"``, ``"tensor"``.

        ``"mandel"`` is 6x6 with the shear rows and columns weighted by sqrt(2) (isotropic
        shear entries ``2 mu``); ``"voigt"`` is 6x6 acting on the engineering strain (shear
        entries ``mu``); ``"tensor"`` is the (3, 3, 3, 3) array with minor and major
        symmetries.
        """
        return cls(_mandel_from(matrix, notation, 3))

    @classmethod
    def isotropic(cls, K: float, mu: float) -> "ElasticTensor3D":
        """Isotropic solid from the bulk modulus ``K`` and the shear modulus ``mu`` (both > 0)."""
        K = _check_positive("K", K)
        mu = _check_positive("mu", mu)
        return cls._cubic_voigt(K + 4.0 * mu / 3.0, K - 2.0 * mu / 3.0, mu)

    @classmethod
    def cubic(cls, C11: float, C12: float, C44: float) -> "ElasticTensor3D":
        """Cubic solid, axes along the cube edges, from its three Voigt constants.

        Stability, ``C11 - C12 > 0``, ``C11 + 2 C12 > 0`` and ``C44 > 0``, is the check of
        positive definiteness (its eigenvalues).
        """
        C11, C12, C44 = (_nt.real_number(v, name) for v, name in zip((C11, C12, C44), ("C11", "C12", "C44")))
        return cls._cubic_voigt(C11, C12, C44)

    @classmethod
    def _cubic_voigt(cls, c11: float, c12: float, c44: float) -> "ElasticTensor3D":
        voigt = np.zeros((6, 6))
        voigt[:3, :3] = c12
        voigt[range(3), range(3)] = c11
        voigt[range(3, 6), range(3, 6)] = c44
        return cls.from_matrix(voigt, notation="voigt")

    @classmethod
    def from_lame(cls, lam: float, mu: float) -> "ElasticTensor3D":
        """Isotropic solid from the Lame constants: ``K = lam + 2 mu / 3`` (must be > 0)."""
        mu = _check_positive("mu", mu)
        lam = _nt.real_number(lam, "lam")
        if lam + 2.0 * mu / 3.0 <= 0.0:
            raise ValueError(f"Lame constants need lam + 2 mu / 3 > 0 (K > 0), got lam={lam!r}, mu={mu!r}")
        return cls.isotropic(lam + 2.0 * mu / 3.0, mu)

    @classmethod
    def from_young(cls, young: float, poisson: float) -> "ElasticTensor3D":
        """Isotropic solid from Young's modulus and the Poisson ratio (``-1 < nu < 1/2``).

        ``K = E / (3 (1 - 2 nu))``, ``mu = E / (2 (1 + nu))``.
        """
        young = _check_positive("young", young)
        poisson = _nt.real_number(poisson, "poisson")
        if not (-1.0 < poisson < 0.5):
            raise ValueError(f"a 3D Poisson ratio must lie in (-1, 1/2), got {poisson!r}")
        return cls.isotropic(young / (3.0 * (1.0 - 2.0 * poisson)), young / (2.0 * (1.0 + poisson)))

    # ------------------------------------------------------------------ rotation
    def rotated(self, R: np.ndarray) -> "ElasticTensor3D":
        """The material turned by the rotation matrix ``R`` (3x3, orthogonal, det +1).

        ``E'_ijkl = R_ia R_jb R_kc R_ld E_abcd``: a material direction ``n`` becomes
        ``R n``. (:func:`stresscorr.theory.notation.axis_rotation` builds ``R`` from an
        axis and an angle.)
        """
        R = _check_rotation(R, 3)
        t = np.einsum("ia,jb,kc,ld,abcd->ijkl", R, R, R, R, self.tensor)
        return ElasticTensor3D.from_matrix(t, notation="tensor")

    # ------------------------------------------------------------------ moduli
    @property
    def is_cubic(self) -> bool:
        """True when the tensor has cubic (or higher) symmetry with the cube edges along x, y, z."""
        v = self.voigt
        scale = np.max(np.abs(v))
        expected = np.zeros((6, 6))
        expected[:3, :3] = v[0, 1]
        expected[range(3), range(3)] = v[0, 0]
        expected[range(3, 6), range(3, 6)] = v[3, 3]
        return bool(np.max(np.abs(v - expected)) <= _RTOL * scale)

    @property
    def cubic_constants(self) -> tuple[float, float, float]:
        """``(C11, C12, C44)`` of a tensor of cubic symmetry in this frame."""
        if not self.is_cubic:
            raise ValueError(
                "cubic constants are defined only for tensors of cubic or higher symmetry in this frame "
                "(C11 == C22 == C33, C12 == C13 == C23, C44 == C55 == C66, no other entries)"
            )
        v = self.voigt
        return float(v[0, 0]), float(v[0, 1]), float(v[3, 3])

    @property
    def is_isotropic(self) -> bool:
        """True for a cubic tensor with ``C11 - C12 == 2 C44`` (to 1e-9)."""
        if not self.is_cubic:
            return False
        c11, c12, c44 = self.cubic_constants
        return abs(c11 - c12 - 2.0 * c44) <= _RTOL * max(abs(c11 - c12), abs(2.0 * c44))

    @property
    def bulk_modulus(self) -> float:
        """Bulk modulus ``K = (C11 + 2 C12) / 3`` of a tensor of cubic or higher symmetry."""
        c11, c12, _ = self.cubic_constants
        return (c11 + 2.0 * c12) / 3.0

    @property
    def shear_modulus(self) -> float:
        """Shear modulus ``mu = C44`` of an isotropic tensor."""
        if not self.is_isotropic:
            raise ValueError(
                "the shear modulus is defined only for an isotropic tensor; use cubic_constants for a cubic one"
            )
        return self.cubic_constants[2]

    def __repr__(self) -> str:
        v = np.array2string(self.voigt, precision=6, separator=", ")
        return f"ElasticTensor3D(voigt={v})"
