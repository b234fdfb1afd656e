"""A real full disk (a 2 MB tmpfs): the run stops at the first failed write with one line naming
the file and DIR (exit 1, no traceback, no crash), keeps what was finished, and after space is
freed (the tmpfs remounted larger) the same command finishes with the numbers of a run that
never failed.

Needs a tmpfs mount (root, or a user namespace that allows it): skipped with the reason where
the platform refuses it. The mocked ENOSPC of tests/test_faults.py covers the rest.
"""

from __future__ import annotations

import json
import subprocess
import sys
import uuid
from pathlib import Path

import pytest

from stresscorr.theory import ElasticTensor

from synthetic import airy_samples

EXE = str(Path(sys.executable).with_name("stresscorr"))


def write_dumps(samples, directory):
    for t, s in enumerate(samples):
        moment = s.stress * s.areas[:, None]
        lines = ["ITEM: TIMESTEP", str(100 * (t + 1)), "ITEM: NUMBER OF ATOMS", str(s.n_particles), "ITEM: BOX BOUNDS pp pp pp",
                 f"0 {s.box[0]!r}", f"0 {s.box[1]!r}", "-0.5 0.5", "ITEM: ATOMS id x y radius c_s[1] c_s[2] c_s[4]"]
        lines += [f"{k + 1} {x!r} {y!r} 0.5 {a!r} {b!r} {c!r}"
                  for k, ((x, y), (a, b, c)) in enumerate(zip(s.positions.tolist(), moment.tolist()))]
        (directory / f"snap_{t}.dump").write_text("\n".join(lines) + "\n")


@pytest.fixture
def tiny(tmp_path):
    mount = tmp_path / f"tiny-{uuid.uuid4().hex[:6]}"
    mount.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=2m", "tmpfs", str(mount)], capture_output=True, text=True)
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here ({(done.stderr or done.stdout).strip() or 'mount failed'})")
    try:
        yield mount
    finally:
        subprocess.run(["umount", str(mount)], capture_output=True)


def _analyze(dumps: Path, out: Path):
    return subprocess.run([EXE, "analyze", str(dumps / "snap_*.dump"), "--format", "lammps-dump", "--out", str(out),
                           "--force", "--config", str(dumps / "analysis.toml")], capture_output=True, text=True, timeout=300)


NUMBERS = ("theory_r2", "theory_r2_mean", "theory_r2_stderr", "force_balance_ratio", "elastic_parameters", "models")


def test_a_full_disk_stops_with_one_line_and_the_rerun_finishes_with_the_same_numbers(tmp_path, tiny):
    dumps = tmp_path / "dumps"
    dumps.mkdir()
    write_dumps(airy_samples(ElasticTensor.isotropic(2.0, 1.0), L=24, n=6, seed=9), dumps)
    (dumps / "analysis.toml").write_text("[analysis]\nn_modes = 64\nq_band = [0.0, 1.0]\n[theory]\nselection = false\n")
    reference = _analyze(dumps, tmp_path / "reference")
    assert reference.returncode == 0, reference.stderr
    out = tiny / "DIR"  # 2 MB: less than results.h5, the figures and the report together
    failed = _analyze(dumps, out)
    assert failed.returncode == 1, (failed.returncode, failed.stderr)  # not 139: no crash
    lines = failed.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in failed.stderr, failed.stderr
    assert lines[0].startswith(f"stresscorr: error: {out}: no space left on the device while writing {out}/")
    assert "finished samples and stages are kept" in lines[0]
    assert not [p for p in out.rglob("*.tmp")], "a temporary file was left behind"
    # free space: the same file system, grown to 32 MB
    grown = subprocess.run(["mount", "-o", "remount,size=32m", str(tiny)], capture_output=True, text=True)
    assert grown.returncode == 0, grown.stderr
    again = _analyze(dumps, out)
    assert again.returncode == 0, again.stderr
    a = json.loads((tmp_path / "reference" / "summary.json").read_text())
    b = json.loads((out / "summary.json").read_text())
    for key in NUMBERS:
        assert a[key] == b[key], key
