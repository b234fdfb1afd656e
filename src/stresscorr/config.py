"""Run configuration: TOML files, built-in presets, validation.

A configuration has the tables ``[run]``, ``[simulation]`` (passed to
:class:`stresscorr.samples.config.SimulationConfig`), ``[data]`` (for experiments or
files instead of a simulation), ``[analysis]`` and ``[theory]``. Every key is checked:
an unknown key, a wrong type or an out-of-range value raises :class:`ConfigError`, whose
message names the file, the table, the key, the bad value and the allowed values, e.g.
``runs.toml: [analysis] n_modes must be an integer in [4, 4096] (got 2)``. The checkers are
those of :mod:`stresscorr.validation`, in its ``SETTING`` form.
"""

from __future__ import annotations

import copy
import math
import sys
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Callable

from .errors import InputError
from .validation import SETTING, check_choice, check_flag, check_integer, is_integer, is_real, require, to_float
from .io.readers import FORMATS, option_refusal
from .balance import BALANCE_METHODS
from .quality import BAD_FRAME_POLICIES
from .screening import TENSILE_POLICIES

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["ConfigError", "RunConfig", "given_tensor", "list_presets", "load_config", "load_preset", "parse_config"]


class ConfigError(InputError):
    """An invalid configuration; the message names the file, table and key."""


#: Seeds must fit in a signed 64-bit integer (JSON, numpy, LAMMPS).
MAX_SEED = 2**63 - 1

#: ``[analysis] n_modes`` of a run: a policy inside the Fourier adapter's own limits
#: (:func:`stresscorr.correlation.fourier.check_n_modes`, the one definition of a valid ``M``).
N_MODES_RANGE = (4, 4096)

# A schema entry: key -> (default, checker). A checker returns the normalised value or
# raises ValueError with the text after "<key> " (the SETTING form of stresscorr.validation).
# Values come from TOML: numbers are Python int/float (numpy scalars are not accepted).
Checker = Callable[[Any], Any]


def _require(condition: Any, value: Any, must: str) -> None:
    require(condition, "", value, must=must, template=SETTING)


def _int(minimum: int | None = None, maximum: int | None = None) -> Checker:
    def check(value):
        return check_integer("", value, minimum=minimum, maximum=maximum, numpy=False, template=SETTING)

    return check


def _n_modes(value):
    from .correlation.fourier import check_n_modes

    return check_n_modes(value, limits=N_MODES_RANGE, numpy=False, template=SETTING)


def _float(minimum: float | None = None, *, strict: bool = False, optional: bool = False,
           maximum: float | None = None) -> Checker:
    op = ">" if strict else ">="

    def check(value):
        if optional and value is None:
            return None
        must = f"be a number{'' if minimum is None else f' {op} {minimum:g}'}"
        value = to_float("", value, must=must, accept="python", exc=ValueError, template=SETTING)
        _require(math.isfinite(value), value, "be finite")
        if minimum is not None:
            _require(value > minimum if strict else value >= minimum, value, f"be {op} {minimum:g}")
        if maximum is not None:
            _require(value <= maximum, value, f"be <= {maximum:g}")
        return value

    return check


def _choice(*choices: str) -> Checker:
    def check(value):
        return check_choice("", value, choices, template=SETTING)

    return check


def _str(value):
    _require(isinstance(value, str), value, "be a string")
    return value


def _float_list(min_len: int = 0, positive: bool = True) -> Checker:
    def check(value):
        _require(isinstance(value, list) and len(value) >= min_len and all(is_real(v, numpy=False) for v in value),
                 value, f"be a list of at least {min_len} numbers")
        values = [float(v) for v in value]
        _require(all(math.isfinite(v) for v in values), value, "contain only finite numbers")
        _require(not positive or all(v > 0 for v in values), value, "contain only numbers > 0")
        return values

    return check


def _auto_or(check: Checker) -> Checker:
    def wrapped(value):
        return "auto" if value == "auto" else check(value)

    return wrapped


def _band(value):
    _require(isinstance(value, list) and len(value) == 2 and all(is_real(v, numpy=False) for v in value),
             value, "be a list [low, high] of two numbers")
    low, high = float(value[0]), float(value[1])
    _require(math.isfinite(low) and math.isfinite(high), value, "be two finite numbers")
    _require(0 <= low < high, value, "satisfy 0 <= low < high")
    return [low, high]


def _paths(value):
    if isinstance(value, str):
        value = [value]
    _require(isinstance(value, list) and all(isinstance(v, str) for v in value), value, "be a path or a list of paths")
    return value


def _name(value):
    _require(isinstance(value, str) and value.strip() and value == value.strip(), value, "be a column name")
    return value


def _names(value):
    _require(isinstance(value, list) and value and all(isinstance(v, str) and v.strip() and v == v.strip() for v in value),
             value, "be a non-empty list of column or compute names")
    return value


def _seeds(value):
    if value is None:
        return None
    _require(isinstance(value, list) and value and all(is_integer(v, numpy=False) and 0 <= v <= MAX_SEED for v in value),
             value, f"be a non-empty list of integers in [0, {MAX_SEED}]")
    return value


SCHEMA: dict[str, dict[str, tuple[Any, Checker]]] = {
    "run": {
        "name": ("run", _str),
        "source": ("simulation", _choice("simulation", "data")),
        "n_samples": (3, _int(1)),
        "seed": (20261213, _int(0, MAX_SEED)),
        "seeds": (None, _seeds),
        "workers": (1, _int(1, 64)),
    },
    "data": {
        "format": ("pegs", _choice(*FORMATS)),
        "paths": ([], _paths),
        "px_to_m": (None, _float(0.0, strict=True, optional=True)),
        "frames": (None, lambda v: v if v is None else _int_list(v)),
        "exclude_walls": (True, lambda v: _bool(v)),
        "wall_margin": (1.0, _float(0.0)),
        "crystal_threshold": (None, _float(0.0, optional=True)),
        # Contacts with fn < 0: counted per frame always; kept, dropped or refused (stresscorr.screening).
        "tensile": ("keep", _choice(*TENSILE_POLICIES)),
        # Frames whose contacts cannot be contacts of their particles: refused or left out (stresscorr.quality).
        "bad_frames": ("error", _choice(*BAD_FRAME_POLICIES)),
        # Contact forces made exactly balanced on the interior particles (stresscorr.balance), after the tensile
        # screening; with balance_torque the torques too.
        "balance": ("none", _choice("none", *BALANCE_METHODS)),
        "balance_torque": (False, lambda v: _bool(v)),
        # LAMMPS dumps (io.lammps_dump): stress x area columns or computes (added), area column, kinetic term.
        "stress_columns": (None, lambda v: None if v is None else _names(v)),
        "area": (None, lambda v: None if v is None else _name(v)),
        "kinetic": (None, lambda v: None if v is None else _bool(v)),
        # 3D LAMMPS dumps: the per-particle volume column, and the dimension forced (docs/formats.md).
        "volume": (None, lambda v: None if v is None else _name(v)),
        "dimension": (None, lambda v: None if v is None else _int(2, 3)(v)),
        # GSD (HOOMD-blue): the logged per-particle virial(s) and its sign convention.
        "virial_key": (None, lambda v: None if v is None else (_name(v) if isinstance(v, str) else _names(v))),
        "virial_sign": (None, _float(-1.0, maximum=1.0, optional=True)),
        # Extended XYZ (ASE): the per-atom stress array, what it holds, and a per-atom volume array.
        "stress_key": (None, lambda v: None if v is None else _name(v)),
        "stress_kind": (None, lambda v: None if v is None else _choice("stress", "stress_volume", "virial", "share")(v)),
        "volume_key": (None, lambda v: None if v is None else _name(v)),
        # Time per step of frames that carry a step number (LAMMPS dumps): the unit of C(q, t)'s lags.
        "timestep": (None, _float(0.0, strict=True, optional=True)),
    },
    "analysis": {
        "n_modes": (64, _n_modes),
        "eps": (1e-9, _float(0.0, strict=True, maximum=0.1)),
        # "auto": (0, 1] for periodic samples, from the geometry for bounded ones (stresscorr.split).
        "q_band": ("auto", _auto_or(_band)),
        "n_theta": (36, _int(4, 3600)),
        "q_cuts": ([0.25, 0.5, 1.0, 2.0], _float_list(0)),
        "q_cut_width": ("auto", _auto_or(_float(0.0, strict=True))),
        "mean": ("field", _choice("field", "particle")),
        "source": ("particles", _choice("particles", "bonds")),
        "window": ("auto", _choice("auto", "none", "hann", "tukey")),
        "gr_rmax": (5.0, _float(0.0, strict=True)),
        # Draws of the force-network-ensemble null for frames with contacts (stresscorr.fne); 0: none.
        "fne_draws": (10, _int(0, 1000)),
        # C(q, t) of the band modes over each trajectory's frames (stresscorr.dynamics): blocks of time
        # origins per trajectory for the errors, the longest lag in frames ("auto": half a block).
        "time_correlations": (False, lambda v: _bool(v)),
        "time_blocks": (4, _int(2, 1000)),
        "time_max_lag": ("auto", _auto_or(_int(1))),
    },
    "theory": {
        # The choices are the configurable models of the registry (stresscorr.theory.models),
        # or sums of them and 'noise' ("isotropic+thermal").
        "model": ("isotropic", lambda v: _model_name(v)),
        "noise": (False, lambda v: _bool(v)),
        "measure_elastic": (False, lambda v: _bool(v)),
        "elastic_amplitudes": ([1e-4], _float_list(1)),
        # [simulation] keys changed for the elastic measurement (e.g. a smaller copy of the system:
        # the constants are intensive), checked against [simulation] in parse_config.
        "elastic_simulation": ({}, lambda v: _table(v)),
        # k_B T of the thermal models for data (simulations: [simulation] temperature unless given).
        "kT": (None, _float(0.0, strict=True, optional=True)),
        # A given elastic tensor (Voigt, stress units) for the thermal models and 'scaled'.
        "elastic_constants": (None, lambda v: _elastic_constants(v)),
        # Fit and rank every applicable model (summary.json model_selection).
        "selection": (True, lambda v: _bool(v)),
        # The time correlations' prediction (stresscorr.sound): the mass density (mass per area or volume;
        # simulations: from the particles), and the velocity friction ("auto": the thermostat's 1 / damp).
        "density": (None, _float(0.0, strict=True, optional=True)),
        "damping": ("auto", _auto_or(_float(0.0))),
    },
}


#: ``[data]`` keys that are options of the format's reader (the others apply to every format).
READER_OPTIONS = ("px_to_m", "frames", "stress_columns", "area", "kinetic", "volume", "dimension", "virial_key",
                  "virial_sign", "stress_key", "stress_kind", "volume_key")


def _model_choices() -> tuple[str, ...]:
    from .theory.models import config_choices

    return config_choices()


def _model_name(value):
    from .theory.models import check_config_name

    return check_config_name(value)


_ELASTIC_KEYS = ("C11", "C22", "C12", "C66")
_ELASTIC_OPTIONAL = ("C16", "C26")


def _elastic_constants(value):
    if value is None:
        return None
    _require(isinstance(value, dict), value, f"be a table of {', '.join(_ELASTIC_KEYS)} (and optionally C16, C26)")
    unknown = sorted(set(value) - set(_ELASTIC_KEYS) - set(_ELASTIC_OPTIONAL))
    _require(not unknown, value, f"have only the keys {', '.join(_ELASTIC_KEYS + _ELASTIC_OPTIONAL)} (unknown: {', '.join(unknown)})")
    missing = [k for k in _ELASTIC_KEYS if k not in value]
    _require(not missing, value, f"give {', '.join(missing)}")
    out = {}
    for k in _ELASTIC_KEYS + _ELASTIC_OPTIONAL:
        if k in value:
            _require(is_real(value[k], numpy=False) and math.isfinite(float(value[k])), value, f"have a finite number for {k}")
            out[k] = float(value[k])
    from .theory.tensors import ElasticTensor

    try:
        ElasticTensor.oblique(out["C11"], out["C22"], out["C12"], out["C66"], out.get("C16", 0.0), out.get("C26", 0.0))
    except ValueError as exc:
        raise ValueError(f"must be a valid elastic tensor (got {value!r}): {exc}") from None
    return out


def given_tensor(theory: dict[str, Any]):
    """The :class:`~stresscorr.theory.tensors.ElasticTensor` of ``[theory] elastic_constants``, or None."""
    c = theory.get("elastic_constants")
    if not c:
        return None
    from .theory.tensors import ElasticTensor

    return ElasticTensor.oblique(c["C11"], c["C22"], c["C12"], c["C66"], c.get("C16", 0.0), c.get("C26", 0.0))


def _check_thermal_inputs(out: dict[str, dict[str, Any]], source: str) -> None:
    """A configured model with a thermal part needs its tensor (and ``thermal``, k_B T), said before any work."""
    th = out["theory"]
    parts = th["model"].split("+")
    where = f"{source}: [theory] model = {th['model']!r}"
    simulated = out["run"]["source"] == "simulation"
    if any(p in ("thermal", "thermal_free") for p in parts):
        if th["elastic_constants"] is None and not (th["measure_elastic"] and simulated):
            raise ConfigError(f"{where} needs an elastic tensor: set [theory] elastic_constants = {{C11 = ..., C22 = ..., "
                              "C12 = ..., C66 = ...}" + (" or measure_elastic = true" if simulated else ""))
    if "thermal" in parts and th["kT"] is None and not simulated:
        raise ConfigError(f"{where} needs k_B T: set [theory] kT (data have no [simulation] temperature)")


def check_for_dimension(config: "RunConfig", dim: int) -> None:
    """Refuse, before any work, a key the user set that cannot apply to ``dim``-dimensional samples
    (a model without a form there, a tensor of another dimension); defaults always apply.

    Raises :class:`ConfigError` naming the file, the table and key, and the dimension.
    """
    from .theory.models import applicable, config_choices

    th = config.theory
    name = th["model"] + ("+noise" if th.get("noise") and "noise" not in th["model"].split("+") else "")
    if not applicable(name, dim):
        raise ConfigError(f"{config.source}: [theory] model = {th['model']!r} does not apply to {dim}D data; "
                          f"choose one of {', '.join(map(repr, config_choices(dim)))}")
    tensor = given_tensor(th)
    if tensor is not None and tensor.dim != dim:
        raise ConfigError(f"{config.source}: [theory] elastic_constants gives a {tensor.dim}D tensor "
                          f"({', '.join(th['elastic_constants'])}); the data are {dim}D")


def _table(value):
    _require(isinstance(value, dict), value, "be a table of [simulation] keys (e.g. {n_x = 40, n_y = 36})")
    return dict(value)


def elastic_simulation(config: "RunConfig") -> dict[str, Any]:
    """The ``[simulation]`` table of the elastic measurement: ``[simulation]`` with
    ``[theory] elastic_simulation`` on top."""
    return {**config.simulation, **config.theory["elastic_simulation"]}


def _bool(value):
    return check_flag("", value, must="be true or false", exc=ValueError, template=SETTING, numpy=False)


def _int_list(value):
    _require(isinstance(value, list) and value and all(is_integer(v, numpy=False) for v in value),
             value, "be a non-empty list of integers")
    return value


@dataclass(frozen=True)
class RunConfig:
    """A validated configuration.

    ``simulation`` is the ``[simulation]`` table as given (what is written back to files);
    :meth:`simulation_config` is its typed, validated form, built once and shared by every
    stage (treat the tables as read-only once parsed).
    """

    run: dict[str, Any]
    analysis: dict[str, Any]
    theory: dict[str, Any]
    simulation: dict[str, Any] = field(default_factory=dict)
    data: dict[str, Any] = field(default_factory=dict)
    source: str = "<built-in>"
    _typed_simulation: Any = field(default=None, init=False, repr=False, compare=False)

    def to_dict(self) -> dict[str, Any]:
        return {
            "run": copy.deepcopy(self.run),
            "simulation": copy.deepcopy(self.simulation),
            "data": copy.deepcopy(self.data),
            "analysis": copy.deepcopy(self.analysis),
            "theory": copy.deepcopy(self.theory),
        }

    def simulation_config(self):
        """The :class:`~stresscorr.samples.config.SimulationConfig` of ``[simulation]``."""
        if self._typed_simulation is None:
            from .samples.config import SimulationConfig

            try:
                typed = SimulationConfig.from_dict(self.simulation)
            except (ValueError, TypeError) as exc:
                raise ConfigError(f"{self.source}: [simulation] {exc}") from exc
            object.__setattr__(self, "_typed_simulation", typed)
        return self._typed_simulation

    def seeds(self) -> list[int]:
        """The sample seeds: ``[run] seeds`` or ``n_samples`` seeds spawned from ``[run] seed``."""
        if self.run.get("seeds") is not None:
            return list(self.run["seeds"])
        from .samples.ensemble import derive_seeds

        return derive_seeds(self.run["seed"], self.run["n_samples"])


def parse_config(raw: dict[str, Any], *, source: str = "<config>") -> RunConfig:
    """Validate a configuration mapping (as read from TOML)."""
    if not isinstance(raw, dict):
        raise ConfigError(f"{source}: a configuration must be a table of tables")
    allowed_tables = set(SCHEMA) | {"simulation"}
    for table in raw:
        if table not in allowed_tables:
            raise ConfigError(
                f"{source}: unknown table [{table}]; allowed: {', '.join(f'[{t}]' for t in sorted(allowed_tables))}"
            )
    out: dict[str, dict[str, Any]] = {}
    for table, schema in SCHEMA.items():
        given = raw.get(table, {})
        if not isinstance(given, dict):
            raise ConfigError(f"{source}: [{table}] must be a table (got {given!r})")
        values = {}
        for key in given:
            if key not in schema:
                raise ConfigError(
                    f"{source}: [{table}] unknown key {key!r}; allowed: {', '.join(sorted(schema))}"
                )
        for key, (default, check) in schema.items():
            if key in given:
                try:
                    values[key] = check(given[key])
                except ValueError as exc:
                    raise ConfigError(f"{source}: [{table}] {key} {exc}") from None
            else:
                values[key] = copy.deepcopy(default)
        out[table] = values
    simulation = raw.get("simulation", {})
    if not isinstance(simulation, dict):
        raise ConfigError(f"{source}: [simulation] must be a table (got {simulation!r})")
    for key in READER_OPTIONS:
        refusal = None if out["data"][key] is None else option_refusal(out["data"]["format"], key)
        if refusal:  # refused here, before any work, rather than when the files are read
            raise ConfigError(f"{source}: [data] {key} = {out['data'][key]!r}: {refusal}")
    _check_thermal_inputs(out, source)
    if out["run"]["source"] == "data" and not out["data"]["paths"]:
        raise ConfigError(f"{source}: [data] paths must be given when [run] source = 'data'")
    if out["run"]["seeds"] is not None and len(out["run"]["seeds"]) != len(set(out["run"]["seeds"])):
        raise ConfigError(f"{source}: [run] seeds must be distinct (got {out['run']['seeds']!r})")
    config = RunConfig(
        run=out["run"], analysis=out["analysis"], theory=out["theory"], simulation=dict(simulation), data=out["data"], source=source
    )
    if config.run["source"] == "simulation":
        config.simulation_config()  # validate now, before any work
        if config.theory["elastic_simulation"]:
            from .samples.config import SimulationConfig

            try:
                SimulationConfig.from_dict(elastic_simulation(config))
            except (ValueError, TypeError) as exc:
                raise ConfigError(f"{source}: [theory] elastic_simulation: {exc}") from exc
    elif config.theory["elastic_simulation"]:
        raise ConfigError(f"{source}: [theory] elastic_simulation applies to simulated samples "
                          "([run] source = 'simulation'), not to data")
    return config


def load_config(path: str | Path) -> RunConfig:
    """Read and validate a TOML configuration file."""
    if not isinstance(path, (str, Path)):
        raise TypeError(f"path must be a str or pathlib.Path, got {type(path).__name__}")
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such configuration file") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: not a UTF-8 text file (byte {exc.start}): a TOML configuration is expected") from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read: {exc.strerror}") from None
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from None
    config = parse_config(raw, source=path.name)
    if config.run["source"] == "data":
        # Relative data paths are relative to the configuration file.
        resolved = [str((path.parent / p).resolve()) if not Path(p).is_absolute() else p for p in config.data["paths"]]
        config.data["paths"] = resolved
    return config


def list_presets() -> dict[str, str]:
    """Built-in presets: name -> first comment line (description)."""
    out = {}
    for entry in sorted(resources.files("stresscorr.presets").iterdir(), key=lambda e: e.name.removesuffix(".toml")):
        if entry.name.endswith(".toml"):
            first = entry.read_text(encoding="utf-8").splitlines()[0]
            out[entry.name[:-5]] = first.lstrip("# ").strip()
    return out


def load_preset(name: str) -> RunConfig:
    """A built-in configuration by name (see :func:`list_presets`)."""
    presets = list_presets()
    if name not in presets:
        raise ConfigError(f"unknown preset {name!r}; choose one of {', '.join(presets)}")
    text = resources.files("stresscorr.presets").joinpath(name + ".toml").read_text(encoding="utf-8")
    return parse_config(tomllib.loads(text), source=f"preset {name}")
