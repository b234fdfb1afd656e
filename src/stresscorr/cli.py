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

__all__ = ["main"]


class CLIError(Exception):
    """A user error, reported as one line with exit status 2."""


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

    tensor = _tensor_from_args(args)
    if args.g <= 0:
        raise CLIError(f"--g must be > 0 (got {args.g})")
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


# ---------------------------------------------------------------------- demo
def _cmd_demo(args: argparse.Namespace) -> int:
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for lattice, params in (("isotropic", ["--K", "2", "--mu", "1"]), ("square", ["--K", "2", "--mu-p", "1", "--mu-s", "0.3"])):
        ns = build_parser().parse_args(["theory", "--lattice", lattice, *params, "--out", str(out / f"theory_{lattice}.png")])
        _cmd_theory(ns)
    return 0


def _add_demo_parser(sub) -> None:
    p = sub.add_parser("demo", help="the main job on a small built-in default")
    p.add_argument("--out", default="demo-out", help="output directory")
    p.set_defaults(func=_cmd_demo)


# ---------------------------------------------------------------------- main
_REGISTRARS: list[Callable] = [_add_theory_parser, _add_demo_parser]


def build_parser() -> argparse.ArgumentParser:
    from . import __version__

    parser = argparse.ArgumentParser(prog="stresscorr", description="Stress-stress correlations in 2D solids.")
    parser.add_argument("--version", action="version", version=f"stresscorr {__version__}")
    parser.add_argument("--traceback", action="store_true", help="show the full traceback on errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for register in _REGISTRARS:
        register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("stresscorr: interrupted", file=sys.stderr)
        return 130
    except (CLIError, ValueError, TypeError, FileNotFoundError, OSError) as exc:
        if args.traceback:
            raise
        print(f"stresscorr: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
