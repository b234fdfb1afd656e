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


def pegs_lattice(directory, frames=(1, 2, 3), n=8, *, tensile=None, empty=(), seed=0):
    """PeGS files of an n x n square lattice of touching disks (radius 10 px), one per frame.

    Centres are jittered by up to 1 px (so that every stress component fluctuates); nearest
    neighbours are in contact once, with ``fn`` uniform in [1, 2) and a small random ``ft``. ``tensile`` maps a
    frame to the number of its contacts made tensile (``fn`` negated, the first ones listed);
    frames in ``empty`` list no contacts. Returns the two paths.
    """
    rng = np.random.default_rng(seed)
    tensile = dict(tensile or {})
    pos, adj = [], []
    for f in frames:
        ids = np.arange(1, n * n + 1).reshape(n, n)
        xy = 20.0 * np.stack(np.meshgrid(np.arange(n), np.arange(n), indexing="ij"), axis=-1) + 10.0
        xy += rng.uniform(-1, 1, size=xy.shape)
        for a in range(n):
            for b in range(n):
                pos.append(f"{f},{ids[a, b]},{float(xy[a, b, 0])!r},{float(xy[a, b, 1])!r},10,0")
        if f in empty:
            continue
        pairs = [(ids[a, b], ids[a + 1, b]) for a in range(n - 1) for b in range(n)]
        pairs += [(ids[a, b], ids[a, b + 1]) for a in range(n) for b in range(n - 1)]
        fn = 1.0 + rng.random(len(pairs))
        ft = 0.1 * rng.normal(size=len(pairs))
        fn[: tensile.get(f, 0)] *= -1
        adj += [f"{f},{i},{j},{float(t)!r},{float(v)!r}" for (i, j), t, v in zip(pairs, ft, fn)]
    p, a = directory / "particle_positions.txt", directory / "Adjacency_list.txt"
    p.write_text("\n".join(pos) + "\n")
    a.write_text("\n".join(adj) + "\n")
    return p, a


def thermal_samples(tensor, L=48, n=4, kT=1.0, seed=0, white=0.0):
    """Gaussian thermal stress fields, C = kT V B (B^T V B)^-1 B^T V, on an L x L grid (a = 1).

    The displacement u(q) is complex Gaussian with <u u^dagger> / A = kT D(q)^-1 (equipartition,
    D = B^T V B); the stress is s = i V B u. ``white`` adds independent per-particle noise of that
    standard deviation to every component (a flat white^2 in C).
    """
    rng = np.random.default_rng(seed)
    q = 2 * np.pi * np.fft.fftfreq(L)
    qx, qy = np.meshgrid(q, q, indexing="ij")
    zero = np.zeros_like(qx)
    B = np.stack([np.stack([qx, zero], -1), np.stack([zero, qy], -1), np.stack([qy, qx], -1)], -2)  # (L, L, 3, 2)
    V = tensor.voigt
    D = np.einsum("...ji,jk,...kl->...il", B, V, B)
    D[0, 0] = np.eye(2)
    chol = np.linalg.cholesky(np.linalg.inv(D) * kT)
    x, y = np.meshgrid(np.arange(L) + 0.5, np.arange(L) + 0.5, indexing="ij")
    out = []
    for _ in range(n):
        xi = np.stack([np.fft.fft2(rng.normal(size=(L, L))) for _ in range(2)], axis=-1) / L  # <|xi|^2> = 1
        u = np.einsum("...ij,...j->...i", chol, xi) * L  # <u u^dagger> = kT D^-1 L^2 (A = L^2)
        u[0, 0] = 0.0
        s = 1j * np.einsum("ij,...jk,...k->...i", V, B, u)
        stress = np.stack([np.fft.ifft2(s[..., k]).real for k in range(3)], axis=-1) - 50.0 * np.array([1, 1, 0])
        stress = stress.reshape(-1, 3) + white * rng.normal(size=(L * L, 3))
        pos = np.stack([x.ravel(), y.ravel()], axis=1)
        out.append(Sample(pos, stress, (L, L)))
    return out
