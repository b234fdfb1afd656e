"""Estimators of stress-stress correlations from particle data.

:class:`StressCorrelation` is the compute object (maps, angular profiles, q-cuts,
force-balance diagnostic); :mod:`.fourier` owns the Fourier convention; :mod:`.bonds`
the bond-resolved stress; :mod:`.windows` the tapers for bounded samples;
:mod:`.statistics` the streaming ensemble statistics; :mod:`.structure` the pair
distribution function.
"""

from .bonds import bond_points, bond_segments, bond_transform_direct
from .estimator import NotComputedError, StressCorrelation
from .fourier import FourierTransform, direct_sum, mode_numbers, wavevectors
from .profiles import AngularBinning, AngularProfile, ForceBalance, force_balance_spectrum, force_balance_sums
from .statistics import RunningStats
from .structure import PairDistribution, pair_distribution
from .windows import WINDOWS, window_weights

__all__ = [
    "WINDOWS",
    "AngularBinning",
    "AngularProfile",
    "ForceBalance",
    "FourierTransform",
    "NotComputedError",
    "PairDistribution",
    "RunningStats",
    "StressCorrelation",
    "bond_points",
    "bond_segments",
    "bond_transform_direct",
    "direct_sum",
    "force_balance_spectrum",
    "force_balance_sums",
    "mode_numbers",
    "pair_distribution",
    "wavevectors",
    "window_weights",
]
