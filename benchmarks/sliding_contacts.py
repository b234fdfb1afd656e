"""Contacts at the Coulomb limit during the preparation of one sample (docs/simulation.md,
"Preparation protocols").

The sample's own input (``prepare_sample``), with a ``dump local`` of the contact forces every
``--every`` steps from the start of the preparation (quasistatic compression, if any) to the end
of the damped relaxation (``relax_steps`` fixed, no convergence rule), then a short NVE stage. A
contact counts as sliding when ``|F_t| >= 0.99 mu |F_ne + 2 F_pulloff|`` (LAMMPS' JKR criterion,
``F_pulloff = 3 pi gamma R_eff``; the normal force of the dump stands for ``F_ne``, exact at rest).
Prints per variant: the largest fraction at the limit and its step, the contacts that were at the
limit at some dump, the contacts present at the first dump and at the end.

Usage::

    python benchmarks/sliding_contacts.py --out runs/sliding --every 2 --relax-steps 300
    python benchmarks/sliding_contacts.py --out runs/sliding --every 50 --relax-steps 3000 \\
        --set preparation=quasistatic --set friction=2.0

Each ``--set key=value`` (a TOML value) changes the base config: the 40 x 40 square lattice of
``paper-square`` (1% polydisperse), seed 2001025171 (sample 0 of base seed 2). Note that dumps
far apart undercount short sliding episodes: most happen in the first 10 steps of a sudden start.
"""

from __future__ import annotations

import argparse
import tomllib
from pathlib import Path

import numpy as np

from stresscorr.samples.config import SimulationConfig
from stresscorr.samples.driver import prepare_sample, read_contacts
from stresscorr.samples.process import run_child
from stresscorr.samples.runner import INPUT_FILE

BASE = {"system": "square", "n_x": 40, "n_y": 40, "polydispersity": 0.01, "n_steps": 10, "average_steps": 0}


def with_contact_dumps(cmds: list[str], every: int) -> list[str]:
    """``cmds`` with a contact dump from the first preparation fix to the ``velocity create``;
    without ``reset_timestep`` there, so that the dump's step numbers run on."""
    first = next(k for k, c in enumerate(cmds) if c.startswith(("fix qsrelax", "fix relax")))
    vel = next(k for k, c in enumerate(cmds) if c.startswith("velocity all create"))
    dump = [
        "compute spair all property/local patom1 patom2",
        "compute sforce all pair/local force p1 p2 p10 p11",
        f"dump sl all local {every} slide.*.dump c_spair[1] c_spair[2] c_sforce[1] c_sforce[2] "
        "c_sforce[3] c_sforce[4] c_sforce[5]",
        "dump_modify sl format float %.17g",
    ]
    middle = [c for c in cmds[first:vel] if c != "reset_timestep 0"]
    return cmds[:first] + dump + middle + ["undump sl"] + cmds[vel:]


def count(config: SimulationConfig, seed: int, workdir: Path, every: int) -> dict:
    packing = prepare_sample(config, seed, workdir)
    cmds = (workdir / INPUT_FILE).read_text().splitlines()
    (workdir / INPUT_FILE).write_text("\n".join(with_contact_dumps(cmds, every)) + "\n")
    run_child(config, seed, workdir, None)
    ids = np.arange(1, packing.n_particles + 1)
    d = packing.diameters
    pulloff = 3 * np.pi * config.surface_energy
    steps, fraction, slid, present = [], [], set(), []
    for path in sorted(workdir.glob("slide.*.dump"), key=lambda p: int(p.name.split(".")[1])):
        con = read_contacts(path, ids, d)
        n = -con.branch_i / np.linalg.norm(con.branch_i, axis=1)[:, None]
        fn = np.sum(con.force * n, axis=1)
        ft = np.linalg.norm(con.force - fn[:, None] * n, axis=1)
        ri, rj = d[con.i] / 2, d[con.j] / 2
        limit = config.friction * np.abs(fn + 2 * pulloff * ri * rj / (ri + rj))
        at_limit = ft >= 0.99 * limit
        pairs = list(zip(np.minimum(con.i, con.j).tolist(), np.maximum(con.i, con.j).tolist()))
        slid.update(p for p, s in zip(pairs, at_limit) if s)
        present.append(set(pairs))
        steps.append(int(path.name.split(".")[1]))
        fraction.append(float(at_limit.mean()))
        path.unlink()
    k = int(np.argmax(fraction))
    return {
        "dumps": len(steps), "max_fraction": fraction[k], "max_step": steps[k],
        "slid": len(slid), "contacts_end": len(present[-1]), "contacts_first": len(present[0]),
        "present_from_first": len(present[0] & present[-1]) / len(present[-1]),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--every", type=int, default=2)
    ap.add_argument("--relax-steps", type=int, default=300)
    ap.add_argument("--seed", type=int, default=2001025171)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = ap.parse_args()
    changes = {}
    for item in args.set:
        key, _, value = item.partition("=")
        try:
            changes[key] = tomllib.loads(f"v = {value}")["v"]
        except tomllib.TOMLDecodeError:  # a bare word: a string
            changes[key] = value
    config = SimulationConfig(**{**BASE, "relax_steps": args.relax_steps, **changes})
    r = count(config, args.seed, args.out, args.every)
    print(f"{changes or 'base'}: {r['dumps']} dumps every {args.every} steps; at the limit: at most "
          f"{r['max_fraction']:.2%} (step {r['max_step']}), {r['slid']} of {r['contacts_end']} contacts at some dump "
          f"({r['slid'] / r['contacts_end']:.1%}); contacts at the first dump {r['contacts_first']}, "
          f"present from then on {r['present_from_first']:.1%}")


if __name__ == "__main__":
    main()
