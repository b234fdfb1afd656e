"""stresscorr.analyze, the notebook entry point: the pipeline's numbers in memory, options by
name, nothing written without ``out``, figures that Jupyter displays without pyplot."""

from __future__ import annotations

import subprocess
import sys
import warnings

import numpy as np
import pytest
from matplotlib.figure import Figure

import stresscorr
from stresscorr.api import NotebookFigure, Result
from stresscorr.config import ConfigError
from stresscorr.figures import FIGURES
from stresscorr.io.errors import DataFileNotFoundError
from stresscorr.screening import DataWarning
from stresscorr.theory import ElasticTensor

from synthetic import airy_samples

# small and quick: the model selection (fits of every model) is the theory's own business
#: The figures of 3D runs alone (FIGURES is one registry for every dimension).
THREE_D_FIGURES = {"slices", "sphere", "planar_cuts"}

OPTIONS = {"n_modes": 16, "q_band": (0.0, 1.5), "q_cuts": [1.0], "gr_rmax": 2.0, "selection": False}


def write_dumps(samples, directory, timesteps):
    """Each sample as one LAMMPS atom dump ``snap.<timestep>.dump`` (stress x area columns)."""
    for s, t in zip(samples, timesteps):
        moment = s.stress * s.areas[:, None]
        lines = ["ITEM: TIMESTEP", str(t), "ITEM: NUMBER OF ATOMS", str(s.n_particles), "ITEM: BOX BOUNDS pp pp pp",
                 f"0 {s.box[0]!r}", f"0 {s.box[1]!r}", "-0.5 0.5", "ITEM: ATOMS id x y radius c_s[1] c_s[2] c_s[4]"]
        lines += [f"{k + 1} {x!r} {y!r} 0.5 {a!r} {b!r} {c!r}"
                  for k, ((x, y), (a, b, c)) in enumerate(zip(s.positions.tolist(), moment.tolist()))]
        (directory / f"snap.{t}.dump").write_text("\n".join(lines) + "\n")


@pytest.fixture(scope="module")
def dumps(tmp_path_factory):
    directory = tmp_path_factory.mktemp("dumps")
    write_dumps(airy_samples(ElasticTensor.isotropic(2.0, 1.0), L=16, n=3, seed=4), directory, (500, 1000, 1500))
    return directory


@pytest.fixture(scope="module")
def result(dumps):
    return stresscorr.analyze(str(dumps / "snap.*.dump"), format="lammps-dump", **OPTIONS)


def test_analyze_gives_the_pipelines_numbers_in_memory_and_writes_nothing(dumps, result, tmp_path, monkeypatch):
    assert isinstance(result, Result) and result.n_samples == 3
    assert [p.rsplit("/", 1)[-1] for p in result.files] == ["snap.1000.dump", "snap.1500.dump", "snap.500.dump"]
    assert result.config.analysis["n_modes"] == 16 and result.config.analysis["q_band"] == [0.0, 1.5]
    assert result.analysis.mean.shape == (16, 16, 3, 3) and set(result.r2) == {"xxxx", "yyyy", "xyxy", "xxyy", "xxxy", "yyxy"}
    assert result.analysis.force_balance < 1e-12  # a transverse (Airy) field by construction
    assert sorted(p.name for p in dumps.iterdir()) == ["snap.1000.dump", "snap.1500.dump", "snap.500.dump"]
    assert "3 samples of 256 particles from 3 file(s)" in repr(result)
    # out=: the command line's run in that directory, the same numbers (its figures are the
    # command line's, tested there and in test_tutorial.py; drawing them here would only cost time)
    import stresscorr.pipeline

    monkeypatch.setattr(stresscorr.pipeline, "make_figures", lambda *args, **kwargs: [])
    monkeypatch.chdir(tmp_path)
    written = stresscorr.analyze(sorted(dumps.glob("*.dump")), format="lammps-dump", out="run", **OPTIONS)
    assert (tmp_path / "run" / "results.h5").is_file() and (tmp_path / "run" / "report.html").is_file()
    assert str(written.out) == "run" and (tmp_path / "run" / "summary.json").is_file()
    np.testing.assert_array_equal(written.analysis.mean, result.analysis.mean)
    np.testing.assert_array_equal(written.analysis.stderr, result.analysis.stderr)
    assert written.r2 == result.r2


def test_figures_are_figures_that_render_to_png_without_pyplot(result, dumps):
    figures = result.figures()
    # every figure of a 2D run but the convergence traces (no simulation here) and the time correlations
    # (frames without times); the 3D ones are of 3D runs
    assert set(figures) == set(FIGURES) - {"convergence", "time_correlations"} - THREE_D_FIGURES
    for fig in figures.values():
        assert isinstance(fig, Figure) and isinstance(fig, NotebookFigure)
        assert fig.canvas.manager is None  # not a pyplot figure: nothing to close, nothing shown twice
    for name in ("profiles", "maps", "theory_maps", "structure", "qcuts", "amplitude_shells", "real_space"):
        assert callable(getattr(result, f"plot_{name}"))
    profiles = result.plot_profiles()
    assert [ax.get_title() for ax in profiles.axes] == [ax.get_title() for ax in figures["profiles"].axes]
    png = profiles._repr_png_()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    assert isinstance(result.plot_real_space(), NotebookFigure)  # the last one drawn
    assert sorted(p.name for p in dumps.iterdir()) == ["snap.1000.dump", "snap.1500.dump", "snap.500.dump"]


def test_options_are_the_configuration_keys_checked_as_the_configuration_checks_them(dumps):
    pattern = str(dumps / "snap.*.dump")
    with pytest.raises(TypeError, match=r"analyze\(\) got unknown option\(s\) 'n_mode'; its options are the keys of "
                                        r"the \[data\], \[analysis\] and \[theory\] tables: .*n_modes"):
        stresscorr.analyze(pattern, format="lammps-dump", n_mode=16)
    with pytest.raises(ConfigError, match=r"^stresscorr.analyze: \[analysis\] n_modes must be an integer in \[4, 4096\]"):
        stresscorr.analyze(pattern, format="lammps-dump", n_modes=2)
    with pytest.raises(ConfigError, match=r"\[data\] px_to_m = 2.0: format 'lammps-dump' does not take the option 'px_to_m'"):
        stresscorr.analyze(pattern, format="lammps-dump", px_to_m=2.0)
    with pytest.raises(DataFileNotFoundError, match=r"nothing\*\.dump: no file matches this pattern"):
        stresscorr.analyze(str(dumps / "nothing*.dump"), format="lammps-dump")


def test_data_warnings_are_warnings(tmp_path):
    samples = airy_samples(ElasticTensor.isotropic(2.0, 1.0), L=16, n=3, seed=5)
    samples[1] = samples[1].replace(stress=np.zeros_like(samples[1].stress))
    write_dumps(samples, tmp_path, (0, 10, 20))
    with pytest.warns(DataWarning, match=r"1 of 3 timesteps has all-zero stress and is left out of the averages: timestep 10 of snap\.10\.dump"):
        res = stresscorr.analyze(str(tmp_path / "snap.*.dump"), format="lammps-dump", **OPTIONS)
    assert res.n_samples == 2


def test_import_stresscorr_stays_light():
    code = "import sys, stresscorr; assert 'stresscorr.api' not in sys.modules and 'matplotlib' not in sys.modules"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    assert stresscorr.analyze is stresscorr.api.analyze
    with pytest.raises(AttributeError, match="module 'stresscorr' has no attribute 'nope'"):
        stresscorr.nope  # noqa: B018
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert stresscorr.Result is Result
