"""Test-session settings.

One BLAS thread: the fits' small SVDs gain nothing from threads, and with LAMMPS children or
other processes on the same two cores a threaded OpenBLAS spins and runs them up to 100x slower
(measured). Set before numpy is first imported (pytest loads this file before the test modules).

Property tests (hypothesis) are deterministic by default: the profile ``ci`` derandomises the
search (each test draws the same cases on every run of the same commit, on any machine) and
keeps no example database, so a CI run fails only for a change, never for the luck of a draw.
Every defect a search ever found is pinned as an explicit ``@example`` beside its test. The
deep search is run by hand (and before a release)::

    STRESSCORR_HYPOTHESIS_SCALE=20 python -m pytest -m fuzz

which selects the profile ``fuzz``: random draws (a new search each run, the failures kept in
hypothesis' local database) and 20 times the examples (``examples(n)`` of the property tests).
``STRESSCORR_HYPOTHESIS_PROFILE`` names a profile explicitly.
"""

import os

for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")

from hypothesis import HealthCheck, settings  # noqa: E402

settings.register_profile("ci", derandomize=True, database=None, print_blob=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("fuzz", derandomize=False, print_blob=True, suppress_health_check=[HealthCheck.too_slow])
_scale = float(os.environ.get("STRESSCORR_HYPOTHESIS_SCALE", "1"))
settings.load_profile(os.environ.get("STRESSCORR_HYPOTHESIS_PROFILE", "fuzz" if _scale > 1 else "ci"))
