"""Command-line interface: ``stresscorr <command> ...``.

Every error a user can cause is reported as one line,
``stresscorr: error: <what and where>``, with exit status 2; ``--traceback`` shows the
full Python traceback instead.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from ._version import __version__
from .errors import InputError, StresscorrError

__all__ = ["main"]


class CLIError(InputError):
    """A user error, reported as one line with exit status 2."""


class _Parser(argparse.ArgumentParser):
    """argparse with the package's one-line error format (``stresscorr: error: ...``, exit 2)."""

    def error(self, message: str):
        command = self.prog.removeprefix("stresscorr").strip()
        where = f"{command}: " if command else ""
        self.exit(2, f"stresscorr: error: {where}{message} (see '{self.prog} --help')\n")


# ---------------------------------------------------------------------- theory
_LATTICE_PARAMS = {
    "isotropic": ("K", "mu"),
    "triangular": ("K", "mu"),
    "square": ("K", "mu_p", "mu_s"),
    "rectangular": ("C11", "C22", "C12", "C66"),
    "oblique": ("C11", "C22", "C12", "C66", "C16", "C26"),
}


def _tensor_from_args(args: argparse.Namespace):
    from .theory import ElasticTensor

    needed = _LATTICE_PARAMS[args.lattice]
    values = {}
    for name in needed:
        value = getattr(args, name)
        if value is None:
            flag = "--" + name.replace("_", "-")
            raise CLIError(f"--lattice {args.lattice} needs {', '.join('--' + n.replace('_', '-') for n in needed)} (missing {flag})")
        values[name] = value
    extra = [n for p in _LATTICE_PARAMS.values() for n in p if n not in needed and getattr(args, n) is not None]
    if extra:
        raise CLIError(f"--lattice {args.lattice} takes {', '.join('--' + n.replace('_', '-') for n in needed)}; unexpected --{extra[0].replace('_', '-')}")
    constructor = getattr(ElasticTensor, args.lattice)
    try:
        tensor = constructor(**values)
    except ValueError as exc:
        raise CLIError(str(exc)) from exc
    if args.rotate:
        tensor = tensor.rotated(np.deg2rad(args.rotate))
    return tensor


def _cmd_theory(args: argparse.Namespace) -> int:
    from .plotting import plot_theory, save_figure
    from .theory import angular_profiles

    if not (args.g > 0 and np.isfinite(args.g)):
        raise CLIError(f"--g must be a finite number > 0 (got {args.g})")
    tensor = _tensor_from_args(args)
    print(f"elastic tensor (Voigt, shear entry mu):\n{np.array2string(tensor.voigt, precision=6)}")
    if args.lattice in ("isotropic", "triangular") and not args.rotate:
        K, mu = args.K, args.mu
        Y = 4 * K * mu / (K + mu)
        print(f"2D Young's modulus Y = 4 K mu/(K + mu) = {Y:.6g}")
        print(f"<|psi(q)|^2>/A = g Y / q^4 with g Y = {args.g * Y:.6g}")
        print(f"C_xxxx = {args.g * Y:.6g} sin^4(theta);  paper's K_2D = (K+mu)/(4 K mu) = {1 / Y:.6g} = 1/Y")
    if args.lattice == "square" and not args.rotate:
        C_A = (args.K + args.mu_p) / (4 * args.K * args.mu_p)
        C_B = 1 / args.mu_s - 1 / args.mu_p
        print(f"square lattice: C_A = (K+mu_p)/(4 K mu_p) = {C_A:.6g}, C_B = 1/mu_s - 1/mu_p = {C_B:.6g}")
    theta = np.linspace(0, 2 * np.pi, 3601)
    prof = angular_profiles(tensor, theta, g=args.g)
    for name, values in prof.items():
        k = int(np.argmax(np.abs(values)))
        print(f"  max |C_{name}| = {abs(values[k]):.6g} at theta = {np.rad2deg(theta[k]):.1f} deg")
    title = f"{args.lattice} solid" + (f", rotated {args.rotate:g} deg" if args.rotate else "")
    fig = plot_theory(tensor, g=args.g, title=title)
    paths = save_figure(fig, Path(args.out).with_suffix(""))
    print("wrote " + ", ".join(str(p) for p in paths))
    return 0


def _add_theory_parser(sub) -> None:
    p = sub.add_parser("theory", help="predicted correlations for an elastic tensor (figure + prefactors)")
    p.add_argument("--lattice", choices=sorted(_LATTICE_PARAMS), default="isotropic")
    for name in ("K", "mu", "mu_p", "mu_s", "C11", "C22", "C12", "C66", "C16", "C26"):
        p.add_argument("--" + name.replace("_", "-"), dest=name, type=float, default=None)
    p.add_argument("--rotate", type=float, default=0.0, help="rotate the material by this angle (degrees, counter-clockwise)")
    p.add_argument("--g", type=float, default=1.0, help="ensemble prefactor (k_B T or angoricity)")
    p.add_argument("--out", default="theory.png", help="output figure (PNG; a PDF is written beside it)")
    p.set_defaults(func=_cmd_theory)


# ---------------------------------------------------------------------- run / demo
def _print_summary(summary: dict, out: Path) -> None:
    r2 = summary["theory_r2"]
    analysed = summary.get("n_particles_analysed", summary["n_particles"])
    particles = (f"{summary['n_particles']} particles" if analysed == summary["n_particles"]
                 else f"{analysed} of {summary['n_particles']} particles analysed")
    print(f"{summary['system']}: {particles}, {summary['n_samples']} samples"
          + (f" ({summary['n_failed']} failed)" if summary.get("n_failed") else "")
          + (f" ({summary['n_excluded']} left out: all-zero stress, see summary.json)" if summary.get("n_excluded") else ""))
    err = summary.get("theory_r2_stderr") or {}
    print("R^2 vs theory (" + summary["theory_model"] + "): "
          + ", ".join(f"{k} {v:.3f}" + (f" +- {err[k]:.3f}" if err.get(k) is not None else "") for k, v in r2.items())
          + f"; mean {summary['theory_r2_mean']:.3f}"
          + (f" +- {summary['theory_r2_mean_stderr']:.3f}" if summary.get("theory_r2_mean_stderr") is not None
             and np.isfinite(summary["theory_r2_mean_stderr"]) else ""))
    if summary.get("theory_r2_null_mean") is not None:
        print(f"null (stresses shuffled among particles): mean R^2 {summary['theory_r2_null_mean']:.3g}")
    if summary.get("theory_r2_excess_over_fne") is not None:
        ex = summary["theory_r2_excess_over_fne"]
        print(f"null (balanced random forces on the measured network): mean R^2 {summary['theory_r2_null_fne_mean']:.3f} "
              f"+- {summary['theory_r2_null_fne_spread']:.3f}; the data's excess {ex['value']:.3f} +- {ex['stderr']:.3f}")
    eb = summary.get("eb") or {}
    if eb.get("E_over_T_mean") is not None:
        print(f"force-balanced share E/T over the band {eb['E_over_T_mean']:.3f} (the geometry's ceiling "
              f"{eb['E_over_T_ceiling_mean']:.3f}); band {summary['q_band'][0]:g} < |q|a <= {summary['q_band'][1]:g}"
              + (" from the geometry" if str((summary.get("q_band_rule") or {}).get("rule", "")).startswith("bounded") else ""))
    sound = summary.get("sound_speeds_measured")
    if sound:
        pred = summary.get("sound_speeds_predicted") or {}
        parts = [f"{b} {sound[b]:.4g} +- {sound[b + '_stderr']:.2g}" + (f" (predicted {pred[b]:.4g})" if pred else "")
                 for b in ("longitudinal", "transverse")]
        r2t = summary.get("theory_time_r2_mean")
        print(f"sound speeds from the stress (|q|a <= {sound['qa_max']:.2f}): {', '.join(parts)}"
              + (f"; C(q, t) R^2 {r2t:.3f} (no free parameter)" if r2t is not None else ""))
    if summary.get("best_model"):
        # How far behind the purely frozen (or purely thermal) models are when the best is not one of them.
        best = summary.get("best_family") or ""
        rival = "thermal" if "frozen" in best.split("+") else "frozen"
        deltas = [m["delta_aic"] for m in summary.get("model_selection", []) if m.get("family") == rival]
        behind = f"; every purely {rival} model >= {min(deltas):.0f} AIC behind" if deltas else ""
        print(f"best model: {summary['best_model']} ({best}){behind}")
    reference = summary.get('force_balance_reference', 0.5)
    print(f"force-balance ratio {summary['force_balance_ratio']:.3g} (0 balanced, {reference:.2g} random)")
    for k, v in summary.get("elastic_parameters", {}).items():
        print(f"  {k}: {v:.6g}")
    print(f"wrote {out / 'summary.json'}, {out / 'results.h5'}, {out / 'report.html'}, {out / 'figures'}/")


def _load_run_config(args: argparse.Namespace):
    from .config import load_config, load_preset

    if args.preset and args.config:
        raise CLIError("give a CONFIG file or --preset, not both")
    if args.preset:
        return load_preset(args.preset)
    if not args.config:
        raise CLIError("give a CONFIG file or --preset NAME (see 'stresscorr presets')")
    return load_config(args.config)


def _override_workers(config, workers):
    if workers is None:
        return config
    if not 1 <= workers <= 64:
        raise CLIError(f"--workers must be an integer in [1, 64] (got {workers})")
    config.run["workers"] = workers
    return config


def _cmd_run(args: argparse.Namespace) -> int:
    from .pipeline import run_pipeline

    config = _override_workers(_load_run_config(args), args.workers)
    out = Path(args.out)
    _preflight(config, out, args)
    summary = run_pipeline(config, out, progress=None)
    _print_summary(summary, out)
    return 0


def _preflight(config, out: Path, args: argparse.Namespace, data_paths=()) -> None:
    """What the run needs against what the machine has, before anything is written (stresscorr.preflight)."""
    from .preflight import preflight

    preflight(config, out, force=args.force, data_paths=data_paths)


def _cmd_presets(args: argparse.Namespace) -> int:
    from .config import list_presets

    for name, text in list_presets().items():
        print(f"{name:20s} {text}")
    return 0


def _cmd_simulate(args: argparse.Namespace) -> int:
    from .samples.ensemble import run_ensemble

    config = _override_workers(_load_run_config(args), args.workers)
    if config.run["source"] != "simulation":
        raise CLIError(f"{config.source}: [run] source is {config.run['source']!r}: there is nothing to simulate")
    if args.scheduler and args.executor != "dask":
        raise CLIError("--scheduler needs --executor dask")
    sim = config.simulation_config()
    _preflight(config, Path(args.out), args)
    if args.lock_age is not None and not args.lock_age > 0:
        raise CLIError(f"--lock-age must be a number of seconds > 0, got {args.lock_age:g}")
    extra = {} if args.lock_age is None else {"lock_age": args.lock_age}
    result = run_ensemble(
        sim, config.seeds(), Path(args.out), select=args.samples, workers=config.run["workers"],
        executor=args.executor, scheduler_address=args.scheduler, progress=_tty(), **extra,
    )
    return 0 if result.ok else 1


def _tty() -> bool:
    return sys.stderr.isatty()


#: ``analyze``'s flags that are reader options: (flag, option).
_DATA_FLAGS = (("--px-to-m", "px_to_m"), ("--stress-columns", "stress_columns"), ("--area", "area"),
               ("--kinetic", "kinetic"))


def _check_data_flags(args: argparse.Namespace) -> dict:
    """``analyze``'s data flags, before any work: a bad value or an option the format does not
    take is reported against the flag (not against a ``--config`` file it is merged into).
    Returns the given ones as ``[data]`` keys."""
    from .io._options import check_column_names, check_positive
    from .io.readers import option_refusal

    given = {}
    for flag, option in _DATA_FLAGS:
        value = getattr(args, option)
        if value is None or value is False:
            continue
        refusal = option_refusal(args.format, option)
        if refusal:
            raise CLIError(f"{flag} does not apply to --format {args.format}: {refusal}")
        try:
            if option == "px_to_m":
                check_positive(flag, value)
            elif option == "stress_columns":
                value = list(check_column_names(flag, [v.strip() for v in value.split(",")], None))
        except ValueError as exc:
            raise CLIError(str(exc)) from None
        given[option] = value
    return given


def _cmd_analyze(args: argparse.Namespace) -> int:
    from .config import load_config, parse_config
    from .io.readers import expand_paths
    from .pipeline import run_pipeline

    data_flags = _check_data_flags(args)
    inputs = [str(p) for p in expand_paths(args.inputs)]  # quoted patterns: 'snap.*.dump'
    if args.config:
        base = load_config(args.config).to_dict()
    else:
        base = {}
    base.setdefault("run", {})
    parent = Path(inputs[0]).resolve().parent
    if parent.name == "samples":  # a run directory's sample files: name it after the run
        parent = parent.parent
    base["run"].update({"name": args.name or parent.name or "data", "source": "data"})
    base.pop("simulation", None)
    base["data"] = {**base.get("data", {}), "format": args.format, "paths": [str(Path(p).resolve()) for p in inputs],
                    **data_flags}
    if args.model:
        base.setdefault("theory", {})["model"] = args.model
    if args.balance:
        base["data"]["balance"] = args.balance
    config = parse_config(base, source=args.config or "command line")
    _check_export(args, config)
    out = Path(args.out)
    _preflight(config, out, args, data_paths=inputs)
    summary = run_pipeline(config, out, progress=None)
    _print_summary(summary, out)
    if args.export_balanced:
        from .io.pegs import write_adjacency
        from .pipeline import read_data_frames

        # the frames again, whole (before the [data] selections) and balanced as the run balanced them
        path = write_adjacency(args.export_balanced, read_data_frames(config, log=lambda message: None))
        print(f"wrote the balanced contact forces to {path}")
    return 0


def _check_export(args: argparse.Namespace, config) -> None:
    """``--export-balanced`` before any work: PeGS data, and a balance to export."""
    if not args.export_balanced:
        return
    if args.format != "pegs":
        raise CLIError(f"--export-balanced writes a PeGS Adjacency_list: it needs --format pegs (got {args.format})")
    if config.data["balance"] == "none":
        raise CLIError("--export-balanced needs a balance: --balance lsq or huber (or [data] balance in --config)")


def _cmd_report(args: argparse.Namespace) -> int:
    from .pipeline import report_from_directory

    out = Path(args.dir)
    summary = report_from_directory(out)
    _print_summary(summary, out)
    return 0


def _add_run_parsers(sub) -> None:
    from .io.readers import FORMATS
    from .theory.models import config_choices

    p = sub.add_parser("run", help="the main job: simulate (or read) -> correlations -> theory -> figures -> report")
    p.add_argument("config", nargs="?", help="TOML configuration file")
    p.add_argument("--preset", help="a built-in configuration instead (see 'stresscorr presets')")
    p.add_argument("--out", required=True, help="output directory (rerun to resume)")
    p.add_argument("--workers", type=int, default=None, help="samples simulated side by side")
    p.add_argument("--force", action="store_true", help="run even if the pre-flight estimate exceeds this machine's memory or free disk")
    p.set_defaults(func=_cmd_run)

    p = sub.add_parser("demo", help="the main job on a small built-in default (a few minutes on 2 cores)")
    p.add_argument("--out", default="demo-out", help="output directory")
    p.add_argument("--workers", type=int, default=None)
    p.add_argument("--force", action="store_true", help="run even if the pre-flight estimate exceeds this machine's memory or free disk")
    p.set_defaults(func=_cmd_run, preset="demo", config=None)

    p = sub.add_parser("presets", help="list the built-in configurations")
    p.set_defaults(func=_cmd_presets)

    p = sub.add_parser("simulate", help="simulate samples only (resumable; slices for job arrays)")
    p.add_argument("config", nargs="?")
    p.add_argument("--preset")
    p.add_argument("--out", required=True)
    p.add_argument("--samples", default=None, help="sample indices to run, e.g. '5-9' or '0,3,7'")
    p.add_argument("--workers", type=int, default=None)
    p.add_argument("--executor", choices=["local", "dask"], default="local")
    p.add_argument("--scheduler", default=None, help="dask scheduler address, e.g. tcp://host:8786")
    p.add_argument("--lock-age", type=float, default=None, metavar="SECONDS",
                   help="a sample lock written on another host this long ago is stale and taken over (default: a day)")
    p.add_argument("--force", action="store_true", help="run even if the pre-flight estimate exceeds this machine's memory or free disk")
    p.set_defaults(func=_cmd_simulate)

    p = sub.add_parser("analyze", help="correlations, theory comparison and report for data files")
    p.add_argument("inputs", nargs="+", help="input files or quoted patterns ('snap.*.dump'; pegs: particle_positions "
                   "Adjacency_list; lammps-dump: atom dumps and dump local files, one or one per frame; npz: sample files)")
    p.add_argument("--format", required=True, choices=list(FORMATS))
    p.add_argument("--out", required=True)
    p.add_argument("--config", default=None, help="TOML file for [analysis] and [theory] options")
    p.add_argument("--model", choices=config_choices(), default=None)
    p.add_argument("--px-to-m", dest="px_to_m", type=float, default=None, help="length per pixel (pegs)")
    p.add_argument("--stress-columns", dest="stress_columns", default=None,
                   help="lammps-dump: stress x area columns or computes, comma-separated; several are added "
                   "(e.g. c_sp,c_sf for a virial split into pair and fix parts)")
    p.add_argument("--area", default=None, help="lammps-dump: per-atom area column (e.g. c_vor[1] of voronoi/atom)")
    p.add_argument("--kinetic", action="store_true", default=None,
                   help="lammps-dump: add the kinetic stress -m v v (needs vx vy mass; off: the contact stress is "
                   "the force-balanced field of the theory)")
    p.add_argument("--name", default=None, help="name shown in the report")
    p.add_argument("--balance", choices=["none", "lsq", "huber"], default=None,
                   help="make the contact forces exactly balanced on the interior particles ([data] balance)")
    p.add_argument("--export-balanced", dest="export_balanced", default=None, metavar="FILE",
                   help="pegs: write the balanced contact forces as an Adjacency_list FILE (needs a balance)")
    p.add_argument("--force", action="store_true", help="run even if the pre-flight estimate exceeds this machine's memory or free disk")
    p.set_defaults(func=_cmd_analyze)

    p = sub.add_parser("report", help="redo the theory comparison, figures and report of a run directory")
    p.add_argument("dir")
    p.set_defaults(func=_cmd_report)


# ---------------------------------------------------------------------- main
_REGISTRARS: list[Callable] = [_add_theory_parser, _add_run_parsers]


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="stresscorr", description="Stress-stress correlations in 2D solids.")
    parser.add_argument("--version", action="version", version=f"stresscorr {__version__}")
    parser.add_argument("--traceback", action="store_true", help="show the full traceback on errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for register in _REGISTRARS:
        register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # usage errors (2), --help and --version (0)
        return int(exc.code or 0)
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("stresscorr: interrupted", file=sys.stderr)
        return 130
    except (StresscorrError, ValueError, TypeError, OSError, RuntimeError, ImportError) as exc:
        if args.traceback:
            raise
        message = " ".join(str(exc).split())  # one line, whatever the exception held
        print(f"stresscorr: error: {message}", file=sys.stderr)
        return exit_status(exc)


def exit_status(exc: BaseException) -> int:
    """2 for bad input or usage, 1 for a failure at run time (see :mod:`stresscorr.errors`).

    The package's own exceptions say which they are. Of the built-in ones, a bad value or
    type and a missing input file are the user's input; any other ``OSError`` (the disk
    full, an unwritable directory), ``RuntimeError`` or ``ImportError`` happened at run time.
    """
    if isinstance(exc, StresscorrError):
        return exc.exit_status
    if isinstance(exc, (ValueError, TypeError, FileNotFoundError, IsADirectoryError, NotADirectoryError)):
        return 2
    return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
