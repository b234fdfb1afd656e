"""Elastic constants measured on a simulated sample, cached in ``DIR/elastic/elastic.json``.

The cache key is a digest of the ``[simulation]`` table, the seed and the strain
amplitudes: a rerun with the same inputs reads the file instead of re-running LAMMPS.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Callable

from .config import RunConfig
from .results import digest, write_json

__all__ = ["load_elastic", "measured_elastic_tensor"]


def measured_elastic_tensor(config: RunConfig, out_dir: Path, seed: int, log: Callable[[str], None]):
    """Elastic constants of sample ``seed`` (cached in ``DIR/elastic/elastic.json``)."""
    from .samples.elastic import measure_elastic_constants
    from .theory import ElasticTensor

    path = out_dir / "elastic" / "elastic.json"
    amplitudes = list(config.theory["elastic_amplitudes"])
    key = digest([config.simulation, seed, amplitudes])
    try:
        cached = json.loads(path.read_text())
        if cached.get("key") == key:
            log(f"stresscorr: elastic constants up to date, reusing {path}")
            c = cached["constants"]
            return ElasticTensor.rectangular(c["C11"], c["C22"], c["C12"], c["C66"]), cached
    except (FileNotFoundError, json.JSONDecodeError, KeyError):
        pass
    log(f"stresscorr: measuring elastic constants of sample 0 (seed {seed}), {len(amplitudes)} amplitude(s)")
    result = measure_elastic_constants(config.simulation_config(), seed, out_dir / "elastic", amplitudes=amplitudes)
    constants = {"C11": result.C11, "C22": result.C22, "C12": result.C12, "C66": result.C66}
    record = {
        "key": key,
        "seed": seed,
        "amplitudes": amplitudes,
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
    """The elastic constants cached by an earlier run, or None."""
    from .theory import ElasticTensor

    try:
        record = json.loads((out_dir / "elastic" / "elastic.json").read_text())
        c = record["constants"]
        return ElasticTensor.rectangular(c["C11"], c["C22"], c["C12"], c["C66"]), record
    except (FileNotFoundError, json.JSONDecodeError, KeyError):
        return None
