"""Estimators of stress-stress correlations from particle data, in 2D and 3D.

:class:`StressCorrelation` is the compute object (maps, angular profiles, q-cuts, 3D
planar cuts, force-balance diagnostic), written once for every dimension;
:mod:`.geometry` holds what differs by dimension (a table keyed by ``d``);
:mod:`.weights` what a sample contributes (source, mean, window, the measure ``A``);
:mod:`.fourier` owns the Fourier convention; :mod:`.modes` which grid modes a stored map
keeps; :mod:`.profiles` the angular reductions (circle, sphere, planes); :mod:`.bonds` the
bond-resolved stress; :mod:`.windows` the tapers for bounded samples; :mod:`.statistics`
the streaming ensemble statistics; :mod:`.structure` the pair distribution function.
"""

from .bonds import bond_points, bond_segments, bond_transform_direct
from .estimator import NotComputedError, StressCorrelation
from .fourier import FourierTransform, direct_sum, mode_numbers, wavevectors
from .modes import ModeLayout, mode_layout
from .profiles import (
    AngularBinning,
    AngularProfile,
    ForceBalance,
    PlanarBinning,
    SphericalBinning,
    SphericalProfile,
    force_balance_spectrum,
    force_balance_sums,
    force_balance_terms,
    plane_axes,
)
from .statistics import RunningStats
from .structure import PairDistribution, pair_distribution
from .windows import WINDOWS, window_weights

__all__ = [
    "WINDOWS",
    "AngularBinning",
    "AngularProfile",
    "ForceBalance",
    "FourierTransform",
    "ModeLayout",
    "NotComputedError",
    "PairDistribution",
    "PlanarBinning",
    "RunningStats",
    "SphericalBinning",
    "SphericalProfile",
    "StressCorrelation",
    "bond_points",
    "bond_segments",
    "bond_transform_direct",
    "direct_sum",
    "force_balance_spectrum",
    "force_balance_sums",
    "force_balance_terms",
    "mode_layout",
    "mode_numbers",
    "pair_distribution",
    "plane_axes",
    "wavevectors",
    "window_weights",
]
