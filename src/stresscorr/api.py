"""The notebook entry point: ``stresscorr.analyze(paths, format=...)`` -> :class:`Result`.

::

    import stresscorr
    result = stresscorr.analyze("snap.*.dump", format="lammps-dump")
    result.n_samples, result.comparison.r2         # the measurement and its comparison
    result.plot_profiles()                          # a matplotlib Figure; Jupyter shows it

It runs what ``stresscorr analyze`` runs (the reader of ``format``, the screening of the
frames, the ensemble estimator, the theory comparison) and keeps the results in memory:
nothing is written unless ``out`` is given, in which case the whole pipeline runs in that
directory, exactly as ``stresscorr analyze FILES --format F --out DIR`` (``results.h5``,
figures, ``report.html``; rerunning reuses what is up to date).

Options are the keys of the configuration's ``[data]`` table (the reader options among
them: ``px_to_m``, ``frames``, ``stress_columns``, ``area``, ``kinetic``), ``[analysis]``
(``n_modes``, ``q_band``, ...) and ``[theory]`` (``model``, ``noise``, ``kT``, ...), by
name, checked as the configuration checks them. Warnings about the data (frames left out,
tensile contacts) are :class:`~stresscorr.screening.DataWarning` s.

Figures are built with :mod:`stresscorr.plotting` (no pyplot, no display needed) and
returned as :class:`matplotlib.figure.Figure` objects with a ``_repr_png_``, which is what
Jupyter displays (also ``IPython.display.display(fig)``), so they show without
``%matplotlib`` and without pyplot; ``fig.savefig(...)`` writes one where you choose.
"""

from __future__ import annotations

import io
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from .analysis import AnalysisResult, analyze_samples
from .comparison import Comparison, compare_with_theory
from .config import SCHEMA, RunConfig, check_for_dimension, parse_config
from .figures import FIGURES, make_figures
from .io.readers import expand_paths
from .pipeline import load_data_frames, run_pipeline, theory_context
from .screening import Screening

__all__ = ["NotebookFigure", "Result", "analyze"]

#: The configuration tables whose keys ``analyze`` takes as options.
_TABLES = ("data", "analysis", "theory")
_NOT_OPTIONS = ("format", "paths")


def _option_tables() -> dict[str, str]:
    """Option name -> its configuration table."""
    return {key: table for table in _TABLES for key in SCHEMA[table] if key not in _NOT_OPTIONS}


def _plain(value: Any) -> Any:
    """A Python value as the configuration takes it (TOML types): tuples and arrays as lists,
    numpy scalars as Python numbers."""
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    return value


def analyze(
    paths: str | os.PathLike | Sequence[str | os.PathLike],
    format: str,
    *,
    out: str | os.PathLike | None = None,
    name: str | None = None,
    progress: bool = False,
    **options: Any,
) -> Result:
    """Correlations of the frames in ``paths`` and their comparison with elasticity theory.

    Parameters
    ----------
    paths : path, pattern or sequence of them
        The data files, as ``stresscorr analyze`` takes them; a pattern (``"snap.*.dump"``)
        stands for the files it matches.
    format : str
        A reader's name (:data:`stresscorr.io.FORMATS`): ``"lammps-dump"``, ``"pegs"``,
        ``"generic"``, ``"npz"``.
    out : path, optional
        Run the whole pipeline in this directory (``results.h5``, figures, report) as the
        command line does. Default: nothing is written.
    name : str, optional
        The name shown in titles (default: the folder of the first file).
    progress : bool
        A progress bar over the frames.
    **options
        Keys of the ``[data]``, ``[analysis]`` and ``[theory]`` tables (module docstring).

    Returns
    -------
    Result

    Raises
    ------
    TypeError
        For an option that is not a key of those tables.
    stresscorr.config.ConfigError, stresscorr.io.DataFormatError, ValueError
        For a bad option value or a bad file, with the key or the file and line.
    """
    tables = _option_tables()
    unknown = sorted(set(options) - set(tables))
    if unknown:
        raise TypeError(
            f"analyze() got unknown option(s) {', '.join(map(repr, unknown))}; its options are the keys of the "
            f"[data], [analysis] and [theory] tables: {', '.join(sorted(tables))}"
        )
    files = [str(Path(p).resolve()) for p in expand_paths(paths)]
    raw: dict[str, dict[str, Any]] = {table: {} for table in _TABLES}
    for key, value in options.items():
        raw[tables[key]][key] = _plain(value)
    raw["data"].update(format=format, paths=files)
    if name is None:
        name = (Path(files[0]).parent.name if files else "") or "data"
    raw["run"] = {"name": name, "source": "data"}
    config = parse_config(raw, source="stresscorr.analyze")
    if out is not None:
        from .results import read_tree

        out = Path(out)
        run_pipeline(config, out, progress=progress)
        res = AnalysisResult.from_tree(read_tree(out / "results.h5"))
    else:
        screening = Screening()
        frames = load_data_frames(config, screening=screening)
        res = analyze_samples(frames, config.analysis, n_total=len(frames), progress=progress, screening=screening)
    check_for_dimension(config, res.dim)
    cmp = compare_with_theory(res, config.theory, context=theory_context(config, None))
    return Result(analysis=res, comparison=cmp, config=config, files=tuple(files), out=out)


class NotebookFigure(Figure):
    """A :class:`matplotlib.figure.Figure` that Jupyter displays without pyplot (it asks an
    object for ``_repr_png_``)."""

    def _repr_png_(self) -> bytes:
        buffer = io.BytesIO()
        self.savefig(buffer, format="png")
        return buffer.getvalue()


def _notebook(fig: Figure) -> NotebookFigure:
    """``fig`` as a :class:`NotebookFigure`: the same object and state, one method more."""
    if not isinstance(fig, NotebookFigure):
        fig.__class__ = NotebookFigure
    return fig


class _Drawn(Exception):
    """The figure asked for is drawn: stop drawing the others."""


@dataclass(frozen=True)
class Result:
    """What :func:`analyze` measured and compared.

    Attributes
    ----------
    analysis : AnalysisResult
        The ensemble's maps, profiles, q-cuts, force balance, g(r) (what ``results.h5``
        holds: ``analysis.qx``, ``analysis.qy``, ``analysis.mean`` ...).
    comparison : Comparison
        The theory comparison: ``r2``, ``r2_mean``, the fit, the model selection.
    config : RunConfig
        The configuration it ran with (every option, checked).
    files : tuple of str
        The files read, patterns expanded.
    out : Path or None
        The output directory when one was given.
    """

    analysis: AnalysisResult
    comparison: Comparison
    config: RunConfig
    files: tuple[str, ...]
    out: Path | None = None

    @property
    def n_samples(self) -> int:
        """Samples (frames) in the ensemble."""
        return self.analysis.n_samples

    @property
    def r2(self) -> dict[str, float]:
        """R^2 of the six angular profiles against the fitted theory (``summary.json theory_r2``)."""
        return dict(self.comparison.r2)

    def figures(self) -> dict[str, NotebookFigure]:
        """Every figure of a run (the keys of :data:`stresscorr.figures.FIGURES`), as Figures;
        nothing is written."""
        return self._figures()

    def _figures(self, wanted: str | None = None) -> dict[str, NotebookFigure]:
        """The figures :func:`stresscorr.figures.make_figures` draws, kept instead of saved;
        with ``wanted``, drawing stops once that one is drawn."""
        keys = {figure.stem: key for key, figure in FIGURES.items()}
        figures: dict[str, NotebookFigure] = {}

        def keep(fig: Figure, stem: Path) -> list[Path]:
            key = keys[Path(stem).name]
            figures[key] = _notebook(fig)
            if key == wanted:
                raise _Drawn
            return []

        try:
            make_figures(self.analysis, self.comparison, Path("figures"), title=self.config.run["name"], save=keep)
        except _Drawn:
            pass
        return figures

    def _plot(self, key: str) -> NotebookFigure:
        figures = self._figures(key)
        if key not in figures:
            raise ValueError(f"no {key} figure for this result (q-cuts: [analysis] q_cuts is empty; the 2D figures "
                             "(maps, profiles, q-cuts, real space) and the 3D ones (slices, sphere, planar cuts) are of "
                             "their dimension)")
        return figures[key]

    def plot_profiles(self) -> NotebookFigure:
        """The six angular profiles with their errors against the fitted theory (a Figure)."""
        return self._plot("profiles")

    def plot_maps(self) -> NotebookFigure:
        """The six measured maps C_ijkl(q) (a Figure)."""
        return self._plot("maps")

    def plot_theory_maps(self) -> NotebookFigure:
        """The fitted prediction on the same q grid (a Figure)."""
        return self._plot("theory_maps")

    def plot_structure(self) -> NotebookFigure:
        """g(r) and a snapshot of the first sample (a Figure)."""
        return self._plot("structure")

    def plot_qcuts(self) -> NotebookFigure:
        """C_xyxy at fixed |q| a against theory (a Figure)."""
        return self._plot("qcuts")

    def plot_amplitude_shells(self) -> NotebookFigure:
        """The fitted amplitude per |q| shell (a Figure)."""
        return self._plot("amplitude_shells")

    def plot_real_space(self) -> NotebookFigure:
        """The correlations in real space, measured and predicted (a Figure; 2D)."""
        return self._plot("real_space")

    def plot_slices(self) -> NotebookFigure:
        """Slices through the 3D q grid, measured and fitted (a Figure; 3D)."""
        return self._plot("slices")

    def plot_sphere(self) -> NotebookFigure:
        """The band's bins on the sphere, measured and fitted (a Figure; 3D)."""
        return self._plot("sphere")

    def plot_planar_cuts(self) -> NotebookFigure:
        """The band on the planar cuts (001), (110), (111) against the fit (a Figure; 3D)."""
        return self._plot("planar_cuts")

    def __repr__(self) -> str:
        a, c = self.analysis, self.comparison
        where = f", written to {self.out}" if self.out is not None else ""
        return (f"<stresscorr Result: {a.n_samples} samples of {a.n_particles} particles from {len(self.files)} file(s); "
                f"R^2 vs {c.model.label}: mean {c.r2_mean:.3f}; force-balance ratio {a.force_balance:.3g}{where}>")
