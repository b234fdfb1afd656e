"""The convergence trace of a sample run with ``stop_when_converged``, read back for its metadata.

LAMMPS does the checking (:func:`~stresscorr.samples.lammps_input.converged_relax_commands`,
:func:`~stresscorr.samples.lammps_input.converged_average_commands`): at every checkpoint
(``converge_every`` steps) ``fix print`` appends one line to ``convergence.txt``::

    # stage step ke erot max_force stress_change pressure
    relax 500 3.1e-05 2.2e-05 0.0108 0.0231 183.2
    ...
    # relax end 2500
    nve 0 ...
    # nve end 3000

and ``fix halt ... error continue`` ends the stage when the stopping rule holds. The driver only
reads this file (:func:`read_trace`): the steps each stage used and the checkpoints, stored in the
sample's metadata (and from there in ``summary.json``) and drawn by
:func:`stresscorr.plotting.plot_convergence`.

Stage ``relax`` is the damped relaxation; ``nve`` the NVE stage (its ``stress_change`` is that of
the running time average when ``average_steps > 0``). The line at step 0 of a stage compares with
nothing, nor does the first block of a running average (their ``stress_change`` is reported as NaN).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from .config import SimulationConfig
from .lammps_input import TRACE_COLUMNS

__all__ = ["read_trace", "steps_used"]

_STAGES = ("relax", "nve")


def read_trace(path: str | Path, config: SimulationConfig) -> dict[str, Any]:
    """The checkpoints and the steps used of each stage, from ``convergence.txt``.

    Returns
    -------
    dict
        ``{"relax": stage, "nve": stage}`` (``relax`` absent when ``relax_steps`` is 0); each
        stage is ``{"steps": steps used, "max_steps", "converged": bool, "checkpoints":
        {column: list}}`` with the columns of :data:`~stresscorr.samples.lammps_input.TRACE_COLUMNS`.
        ``converged`` says whether the stopping rule held at the last checkpoint (for the NVE
        stage without a time average, which has no rule, it is None).

    Raises
    ------
    ValueError
        For a missing or malformed file, or a stage without its end line.
    """
    path = Path(path)
    stages: dict[str, dict[str, Any]] = {}
    try:
        text = path.read_text()
    except OSError as exc:
        raise ValueError(f"{path}: cannot read the convergence trace ({exc})") from exc
    for number, line in enumerate(text.splitlines(), 1):
        words = line.split()
        if not words:
            continue
        if words[0] == "#":
            if len(words) == 4 and words[2] == "end" and words[1] in _STAGES:
                stages.setdefault(words[1], _empty())["steps"] = int(float(words[3]))
            continue
        if words[0] not in _STAGES or len(words) != 1 + len(TRACE_COLUMNS):
            raise ValueError(f"{path}:{number}: not a checkpoint line: {line!r}")
        try:
            values = [float(w) for w in words[1:]]
        except ValueError:
            raise ValueError(f"{path}:{number}: not a checkpoint line: {line!r}") from None
        stage = stages.setdefault(words[0], _empty())
        if stage["steps"] is not None:
            continue  # a bare rerun appended to an old trace: keep the first complete stage
        checkpoints = stage["checkpoints"]
        step = int(values[0])
        if checkpoints["step"] and step <= checkpoints["step"][-1]:
            continue  # the setup of the run prints the first checkpoint's line again
        for name, value in zip(TRACE_COLUMNS, values):
            checkpoints[name].append(step if name == "step" else value)
        if step == 0 or (words[0] == "nve" and config.average_steps > 0 and step <= config.converge_every):
            checkpoints["stress_change"][-1] = math.nan  # nothing to compare with yet
    expected = _STAGES if config.relax_steps > 0 else ("nve",)
    for name in expected:
        if name not in stages or stages[name]["steps"] is None:
            raise ValueError(f"{path}: no end line of the {name} stage (the run did not finish it)")
    for name, stage in stages.items():
        stage["max_steps"] = config.relax_steps if name == "relax" else config.n_steps
        rule = _converged(name, stage["checkpoints"], config)
        # LAMMPS stopped it early only because the rule held (the check here reads the printed,
        # rounded values: at the last step of a stage it may differ at the tolerance's edge)
        stage["converged"] = rule if rule is None else bool(rule or stage["steps"] < stage["max_steps"])
    return {name: stages[name] for name in expected}


def steps_used(config: SimulationConfig, trace: dict[str, Any] | None) -> tuple[int, int]:
    """``(relax steps, NVE steps)`` actually run: the trace's, or the fixed counts without one."""
    if trace is None:
        return config.relax_steps, config.n_steps
    relax = trace["relax"]["steps"] if "relax" in trace else 0
    return relax, trace["nve"]["steps"]


def _empty() -> dict[str, Any]:
    return {"steps": None, "checkpoints": {name: [] for name in TRACE_COLUMNS}}


def _converged(stage: str, checkpoints: dict[str, list], c: SimulationConfig) -> bool | None:
    """Whether the stage's stopping rule (the one LAMMPS applied) holds at its last checkpoint."""
    if not checkpoints["step"]:
        return False
    last = {name: values[-1] for name, values in checkpoints.items()}
    if stage == "relax":
        return bool(last["step"] > 0 and last["ke"] < c.relax_kinetic_tolerance
                    and last["max_force"] < c.relax_force_tolerance
                    and last["stress_change"] < c.relax_stress_tolerance)
    if c.average_steps == 0:
        return None
    return bool(last["step"] >= 2 * c.converge_every
                and last["stress_change"] < c.average_tolerance)
