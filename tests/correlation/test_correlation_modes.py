"""Which grid modes a stored map keeps (correlation.modes): the hermitian half grid of 3D maps and
the memory it saves."""

from __future__ import annotations

import numpy as np
import pytest
from corr_helpers import white_sample

from stresscorr.correlation import StressCorrelation
from stresscorr.correlation.modes import mode_layout

ONE = {"nthreads": 1}


@pytest.mark.parametrize("m", [4, 5, 6])
def test_hermitian_layout(m):
    layout = mode_layout(m, 3, "hermitian")
    c = m // 2
    extra = (m // 2 - 1) * (2 * m - 1) if m % 2 == 0 else 0
    assert layout.n_stored == (c + 1) * m * m + extra
    assert layout.multiplicity().sum() == m**3 and set(np.unique(layout.multiplicity())) <= {1, 2}
    # every mode reads the row of itself or of its mirror -q
    idx = np.array(np.unravel_index(np.arange(m**3), layout.shape)).T - c  # mode numbers
    first = np.full(layout.n_stored, -1)
    for flat, row in enumerate(layout.rows):
        if first[row] < 0:
            first[row] = flat
    owner = idx[first[layout.rows]]
    assert np.all(np.all(owner == idx, axis=1) | np.all(owner == -idx, axis=1))
    assert layout.rows[layout.zero_row] == layout.zero_row
    # a map with C(q) = C(-q) round trips through storage
    rng = np.random.default_rng(0)
    full = rng.normal(size=(m,) * 3 + (2,))
    stored = np.empty((layout.n_stored, 2))
    stored[layout.rows] = full.reshape(-1, 2)  # the last writer of a row wins: -q for mirrored rows
    back = layout.expand(stored)
    np.testing.assert_array_equal(layout.gather(stored, np.arange(m**3)), back.reshape(-1, 2))
    assert mode_layout(m, 2, "full").n_stored == m * m and mode_layout(m, 3, "hermitian") is layout

def test_memory_layout_of_the_statistics():
    """21 independent components, about half the modes: what keeps M = 128 under 2 GB."""
    rng = np.random.default_rng(3)
    est = StressCorrelation(8, band=None, finufft_opts=ONE).compute(white_sample(rng))
    assert est._map.shape == (5 * 64 + 3 * 15, 21)
    assert est._last_map.shape == est._map.shape
