"""docs/tutorial.md, run as written: its code blocks are the source of this test.

In an empty folder and in document order: a block whose first line is ``# file: NAME`` is
written to ``NAME``; ``bash`` blocks run in bash (``-e``, the venv's ``bin`` first on the
``PATH``: ``lmp`` and ``stresscorr``); ``python`` blocks run in one namespace. Other blocks
(``text``, ...) are not run. Then the must-show of the tutorial's analysis: one command
over a set of per-frame files gives ``n_samples`` = the number of files and the very numbers
of the same frames concatenated into one file; ``results.h5`` keeps its 2D layout.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

TUTORIAL = Path(__file__).resolve().parents[1] / "docs" / "tutorial.md"
BLOCK = re.compile(r"^```(\w*)\n(.*?)^```\s*$", re.MULTILINE | re.DOTALL)


def blocks(text: str) -> list[tuple[str, str]]:
    """``(info string, body)`` of each fenced block, in order."""
    return [(m.group(1), m.group(2)) for m in BLOCK.finditer(text)]


def test_the_tutorial_blocks_are_found():
    kinds = [kind for kind, _ in blocks(TUTORIAL.read_text())]
    assert kinds.count("lammps") == 1 and kinds.count("bash") >= 2 and kinds.count("python") >= 3


@pytest.fixture(scope="module")
def tutorial_run(tmp_path_factory):
    pytest.importorskip("lammps")
    from stresscorr.samples.runner import load_lammps

    try:
        load_lammps()
    except ImportError as exc:  # pragma: no cover - environment dependent
        pytest.skip(f"LAMMPS Python module not usable: {exc}")
    work = tmp_path_factory.mktemp("tutorial")
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}",
               MPLBACKEND="Agg")
    namespace: dict = {"__name__": "tutorial"}
    here = os.getcwd()
    os.chdir(work)
    try:
        for kind, body in blocks(TUTORIAL.read_text()):
            first = body.splitlines()[0] if body else ""
            if first.startswith("# file: "):
                (work / first.removeprefix("# file: ").strip()).write_text(body)
            elif kind == "bash":
                done = subprocess.run(["bash", "-e", "-c", body], cwd=work, env=env, capture_output=True, text=True,
                                      timeout=300, check=False)
                assert done.returncode == 0, f"tutorial block failed:\n{body}\n{done.stdout}\n{done.stderr}"
            elif kind == "python":
                exec(compile(body, f"{TUTORIAL.name} block", "exec"), namespace)  # noqa: S102
    finally:
        os.chdir(here)
    return work, namespace


@pytest.mark.slow
@pytest.mark.lammps
def test_the_tutorial_runs_and_its_set_of_files_is_one_ensemble(tutorial_run):
    work, namespace = tutorial_run
    snaps = sorted(work.glob("snap.*.dump"))
    assert len(snaps) == 11 and len(list(work.glob("contacts.*.dump"))) == 11
    summary = json.loads((work / "report" / "summary.json").read_text())
    assert summary["n_samples"] == len(snaps) == namespace["n_samples"]
    assert (work / "report" / "report.html").is_file()
    # results.h5, the documented 2D layout
    with h5py.File(work / "report" / "results.h5", "r") as f:
        qx, qy, mean = f["grid/qx"][...], f["grid/qy"][...], f["maps/mean"][...]
        box = f["grid/box"][...]
    m = qx.shape[0]
    assert qx.shape == qy.shape == (m, m) and mean.shape == (m, m, 3, 3)
    n = np.arange(-m // 2, m // 2)
    np.testing.assert_allclose(qx, np.broadcast_to(2 * np.pi * n[:, None] / box[0], (m, m)), rtol=1e-12)
    np.testing.assert_allclose(qy, np.broadcast_to(2 * np.pi * n[None, :] / box[1], (m, m)), rtol=1e-12)
    np.testing.assert_array_equal(namespace["C"], mean)
    # the notebook's result is the command line's
    result = namespace["result"]
    assert result.n_samples == len(snaps)
    np.testing.assert_array_equal(result.analysis.mean, mean)
    assert result.r2 == summary["theory_r2"]


@pytest.mark.slow
@pytest.mark.lammps
def test_per_frame_files_give_the_numbers_of_the_same_frames_in_one_file(tutorial_run):
    """The must-show: the same frames concatenated into one multi-frame dump (and one dump
    local) give the very same maps, errors, profiles and R^2 as the set of files."""
    import stresscorr

    work, _ = tutorial_run
    by_step = lambda p: int(p.name.split(".")[1])
    for stem, name in (("snap", "all.dump"), ("contacts", "all.local")):
        files = sorted(work.glob(f"{stem}.*.dump"), key=by_step)
        (work / name).write_text("".join(p.read_text() for p in files))
    one = stresscorr.analyze([work / "all.dump", work / "all.local"], format="lammps-dump")
    summary = json.loads((work / "report" / "summary.json").read_text())
    assert one.n_samples == summary["n_samples"] == 11
    with h5py.File(work / "report" / "results.h5", "r") as f:
        for key, value in (("grid/qx", one.analysis.qx), ("grid/qy", one.analysis.qy),
                           ("maps/mean", one.analysis.mean), ("maps/stderr", one.analysis.stderr),
                           ("profiles/xyxy/mean", one.analysis.profile["xyxy"])):
            np.testing.assert_array_equal(f[key][...], value, err_msg=key)
    assert one.r2 == summary["theory_r2"]
    assert one.analysis.force_balance == summary["force_balance_ratio"]
