"""Elastic constants measured on a simulated sample, cached in ``DIR/elastic/elastic.json``.

The cache key is a digest of the ``[simulation]`` table, the seed and the strain
amplitudes: a rerun with the same inputs reads the file instead of re-running LAMMPS.
``[theory] elastic_simulation`` changes ``[simulation]`` keys for the measurement only (e.g. a
smaller copy of a crystal: the constants are intensive); it is part of the key and of the record.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Callable

from .config import RunConfig, elastic_simulation
from .results import digest, write_json

__all__ = ["copy_label", "load_elastic", "measured_elastic_tensor"]


def measured_elastic_tensor(config: RunConfig, out_dir: Path, seed: int, log: Callable[[str], None]):
    """Elastic constants of sample ``seed`` (cached in ``DIR/elastic/elastic.json``)."""
    from .samples.config import SimulationConfig
    from .samples.elastic import measure_elastic_constants
    from .theory import ElasticTensor

    path = out_dir / "elastic" / "elastic.json"
    amplitudes = list(config.theory["elastic_amplitudes"])
    overrides = dict(config.theory["elastic_simulation"])
    key = digest([config.simulation, seed, amplitudes] + ([overrides] if overrides else []))
    sim = SimulationConfig.from_dict(elastic_simulation(config)) if overrides else config.simulation_config()
    what = f" (with [theory] elastic_simulation {{{copy_label(overrides)}}})" if overrides else ""
    if sim.space.dim == 3:
        return _measured_3d(sim, out_dir, seed, log, path, amplitudes, key, overrides, what)
    try:
        cached = json.loads(path.read_text())
        if cached.get("key") == key:
            log(f"stresscorr: elastic constants up to date, reusing {path}")
            c = cached["constants"]
            return ElasticTensor.rectangular(c["C11"], c["C22"], c["C12"], c["C66"]), cached
    except (FileNotFoundError, json.JSONDecodeError, KeyError):
        pass
    log(f"stresscorr: measuring elastic constants of sample 0 (seed {seed}){what}, {len(amplitudes)} amplitude(s)")
    result = measure_elastic_constants(sim, seed, out_dir / "elastic", amplitudes=amplitudes)
    constants = {"C11": result.C11, "C22": result.C22, "C12": result.C12, "C66": result.C66}
    record = {
        "key": key,
        "seed": seed,
        "amplitudes": amplitudes,
        "simulation_overrides": overrides,
        "n_particles": sim.system_strategy.max_particles(sim),
        "constants": constants,
        "bulk_modulus": result.bulk_modulus,
        "mu_p": 0.5 * (result.C11 - result.C12),
        "mu_s": result.C66,
        "linearity": result.linearity(),
        "asymmetry": {str(k): v for k, v in result.asymmetry.items()},
        "control_stress": result.control_stress,
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    write_json(path, record)
    return ElasticTensor.rectangular(**constants), json.loads(path.read_text())


def load_elastic(out_dir: Path):
    """The elastic constants cached by an earlier run (2D or 3D), or None."""
    import numpy as np

    from .theory import ElasticTensor

    try:
        record = json.loads((out_dir / "elastic" / "elastic.json").read_text())
        if "voigt" in record:  # a 3D measurement: the whole Voigt matrix
            return ElasticTensor.from_matrix(np.array(record["voigt"]), notation="voigt"), record
        c = record["constants"]
        return ElasticTensor.rectangular(c["C11"], c["C22"], c["C12"], c["C66"]), record
    except (FileNotFoundError, json.JSONDecodeError, KeyError):
        return None


def copy_label(overrides: dict) -> str:
    """``n_x = 40, n_y = 36``: the ``[theory] elastic_simulation`` keys of a measurement."""
    return ", ".join(f"{k} = {v!r}" for k, v in overrides.items())


def _measured_3d(sim, out_dir: Path, seed: int, log: Callable[[str], None], path: Path,
                 amplitudes: list, key: str, overrides: dict, what: str):
    """The 3D measurement (six strains, both signs): the symmetrised 6 x 6 Voigt matrix."""
    import numpy as np

    from .samples.elastic import measure_elastic_constants
    from .theory import ElasticTensor

    try:
        cached = json.loads(path.read_text())
        if cached.get("key") == key:
            log(f"stresscorr: elastic constants up to date, reusing {path}")
            return ElasticTensor.from_matrix(np.array(cached["voigt"]), notation="voigt"), cached
    except (FileNotFoundError, json.JSONDecodeError, KeyError):
        pass
    log(f"stresscorr: measuring the 3D elastic constants of seed {seed}{what} (six strains, both signs), "
        f"{len(amplitudes)} amplitude(s)")
    result = measure_elastic_constants(sim, seed, out_dir / "elastic", amplitudes=amplitudes)
    tensor = result.tensor()
    record = {"key": key, "seed": seed, "amplitudes": amplitudes, "simulation_overrides": overrides,
              "n_particles": sim.system_strategy.max_particles(sim), "voigt": result.voigt[result.amplitudes[0]],
              "asymmetry": {str(k): v for k, v in result.asymmetry.items()}, "linearity": result.linearity(),
              "control_stress": result.control_stress}
    if tensor.is_cubic or _nearly_cubic(tensor.voigt):
        v = tensor.voigt
        c11, c12, c44 = (float(np.mean(np.diag(v)[:3])), float(np.mean([v[0, 1], v[0, 2], v[1, 2]])),
                         float(np.mean(np.diag(v)[3:])))
        record["cubic"] = {"C11": c11, "C12": c12, "C44": c44, "zener_ratio": 2 * c44 / (c11 - c12)}
    path.parent.mkdir(parents=True, exist_ok=True)
    write_json(path, record)
    return tensor, json.loads(path.read_text())


def _nearly_cubic(v, rtol: float = 0.02) -> bool:
    import numpy as np

    scale = float(np.max(np.abs(v)))
    d, o = np.diag(v), v[[0, 0, 1], [1, 2, 2]]
    rest = v.copy()
    rest[np.diag_indices(6)] = 0
    rest[[0, 0, 1, 1, 2, 2], [1, 2, 0, 2, 0, 1]] = 0
    return bool(np.ptp(d[:3]) < rtol * scale and np.ptp(d[3:]) < rtol * scale and np.ptp(o) < rtol * scale
                and np.max(np.abs(rest)) < rtol * scale)
