"""Synthetic samples with a known answer, shared by the tests."""

import numpy as np

from stresscorr import Sample


def airy_samples(tensor, L=48, n=4, g=1.0, seed=0, jitter=0.0):
    """Gaussian transverse stress fields with C = g A A / (A.S.A), sampled on an L x L grid (a = 1)."""
    rng = np.random.default_rng(seed)
    q = 2 * np.pi * np.fft.fftfreq(L)
    qx, qy = np.meshgrid(q, q, indexing="ij")
    A = np.stack([qy**2, qx**2, -qx * qy])
    D = np.einsum("iab,ij,jab->ab", A, tensor.compliance("voigt"), A)
    D[0, 0] = np.inf
    x, y = np.meshgrid(np.arange(L) + 0.5, np.arange(L) + 0.5, indexing="ij")
    out = []
    for _ in range(n):
        psi = np.fft.fft2(rng.normal(size=(L, L))) * np.sqrt(g / D)
        stress = np.stack([np.fft.ifft2(A[k] * psi).real for k in range(3)], axis=-1) - 50.0 * np.array([1, 1, 0])
        pos = np.stack([x.ravel(), y.ravel()], axis=1) + jitter * rng.normal(size=(L * L, 2))
        out.append(Sample(np.mod(pos, L), stress.reshape(-1, 3), (L, L)))
    return out
