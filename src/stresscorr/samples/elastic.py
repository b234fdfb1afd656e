"""Elastic constants of a simulated sample from small affine strains.

Each strain is applied as an **affine velocity field** with ``fix deform ... remap v`` (and the
matching spin ``omega_z = -gamma_rate / 2`` for simple shear). Moving the particles without
velocities (``change_box ... remap``, ``displace_atoms``) would hide the strain from the Mindlin
tangential history, which is integrated from relative velocities, and the shear modulus would come
out too soft (field notes).

Protocol, one LAMMPS child process per strain case, all from the identical preparation of the
sample (its ``preparation`` protocol, then ``relax_steps`` of ``fix viscous``, stopped when
converged by the sample's own rule with ``stop_when_converged``; no thermal velocities):

1. prepare (triclinic box, so that simple shear can tilt it) once, ``write_restart``; every case
   starts with ``read_restart`` (the granular contact history is in the restart file),
2. ramp: affine velocities ``v = rate . (x - x_lo)``, box deformed at the same rate for
   ``ramp_steps`` (strain ``epsilon`` at the end),
3. stop all velocities and spins, relax with ``fix viscous`` for ``settle_steps``,
4. average the virial stress (``compute pressure NULL virial``, sign flipped: tension positive)
   over ``average_steps``.

Cases: a zero-strain control, uniaxial ``e_xx``, uniaxial ``e_yy`` and simple shear ``gamma_xy``
(engineering), each with both signs, at every amplitude. With ``d sigma`` the change from the
control, the Voigt constants (``sigma_xy = C66 gamma_xy``) are central differences
``C11 = [d sigma_xx(+e_xx) - d sigma_xx(-e_xx)] / (2 e)`` etc. Linearity is reported as the
relative asymmetry ``|d sigma(+) + d sigma(-)| / |d sigma(+) - d sigma(-)|`` and as the relative
change of each constant between amplitudes.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from .config import SimulationConfig
from .driver import prepare_sample
from .lammps_input import (
    RELAX_RULES,
    lammps_number,
    preparation_commands,
    relax_commands,
    setup_commands,
)
from .process import run_child
from .runner import INPUT_FILE

__all__ = ["ElasticResult", "ElasticResult3D", "elastic_input", "elastic_input_3d", "measure_elastic_constants",
           "preparation_input"]

STRESS_FILE = "stress_avg.txt"
RESTART_FILE = "prepared.restart"
#: strain cases: name -> (exx, eyy, gamma_xy) per unit amplitude
_DIRECTIONS = {"xx": (1.0, 0.0, 0.0), "yy": (0.0, 1.0, 0.0), "xy": (0.0, 0.0, 1.0)}


def _check_steps(ramp_steps: int, settle_steps: int, average_steps: int, average_every: int) -> None:
    """The step counts of a strain case: integers >= 1, the average a whole number of samples."""
    for name, n in (("ramp_steps", ramp_steps), ("settle_steps", settle_steps),
                    ("average_steps", average_steps), ("average_every", average_every)):
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ValueError(f"{name} must be an integer >= 1 (got {n!r})")
    if average_steps % average_every:
        raise ValueError(f"average_steps must be a multiple of average_every = {average_every} (got {average_steps})")


def elastic_input(
    config: SimulationConfig,
    strain: tuple[float, float, float],
    *,
    ramp_steps: int = 1000,
    settle_steps: int = 2000,
    average_steps: int = 1000,
    average_every: int = 10,
    restart: str | None = None,
) -> list[str]:
    """LAMMPS commands of one strain case ``(e_xx, e_yy, gamma_xy)`` (see the module docstring).

    With ``restart``, the case starts from that prepared (relaxed) state, written by
    :func:`preparation_input`, instead of preparing the sample itself.
    """
    _check_steps(ramp_steps, settle_steps, average_steps, average_every)
    exx, eyy, gxy = (float(s) for s in strain)
    tau = ramp_steps * config.timestep
    rxx, ryy, rxy = exx / tau, eyy / tau, gxy / tau
    cmds = [f"# stresscorr elastic case e_xx={exx!r} e_yy={eyy!r} gamma_xy={gxy!r}"]
    if restart is None:
        cmds += setup_commands(config, triclinic=True)
        cmds += _preparation(config)
    else:
        cmds += setup_commands(config, restart=restart)
    cmds += [
        "velocity all set 0.0 0.0 0.0",
        f"variable vxa atom {lammps_number(rxx)}*(x-xlo)+{lammps_number(rxy)}*(y-ylo)",
        f"variable vya atom {lammps_number(ryy)}*(y-ylo)",
        "velocity all set v_vxa v_vya NULL",
        f"set group all omega 0.0 0.0 {lammps_number(-rxy / 2)}",
    ]
    rates = (("x", rxx), ("y", ryy), ("xy", rxy))
    return cmds + _ramp_settle_average(config, rates, ramp_steps, settle_steps, average_steps, average_every,
                                       "c_pvir[1] c_pvir[2] c_pvir[4]")


def _ramp_settle_average(config: SimulationConfig, rates, ramp_steps: int, settle_steps: int, average_steps: int,
                         average_every: int, columns: str) -> list[str]:
    """The strain ramp (``fix deform`` at ``rates``, ``(dimension, rate)``), the damped settling and
    the average of the virial stress ``columns`` (``compute pressure``) into :data:`STRESS_FILE`."""
    n = lammps_number
    deform = [f"{dim} erate {n(rate)}" for dim, rate in rates if rate]
    cmds = []
    if deform:
        cmds.append("fix strain all deform 1 " + " ".join(deform) + " remap v")
    cmds.append(f"run {n(ramp_steps)}")
    if deform:
        cmds.append("unfix strain")
    return cmds + [
        "velocity all set 0.0 0.0 0.0",
        "set group all omega 0.0 0.0 0.0",
        f"fix settle all viscous {n(config.relax_gamma)}",
        f"run {n(settle_steps)}",
        # ave/time writes at multiples of Nfreq counted from step 0: restart the count so the
        # average is written whatever relax_steps + ramp_steps + settle_steps add up to.
        "reset_timestep 0",
        "compute pvir all pressure NULL virial",
        f"fix pav all ave/time {n(average_every)} {n(average_steps // average_every)} "
        f"{n(average_steps)} {columns} file {STRESS_FILE} format ' %.17g'",
        f"run {n(average_steps)}",
    ]


#: 3D strain cases: Voigt engineering strain (e_xx, e_yy, e_zz, g_yz, g_xz, g_xy) per unit amplitude.
_DIRECTIONS_3D = {name: tuple(float(k == i) for k in range(6)) for i, name in enumerate(("xx", "yy", "zz", "yz", "xz", "xy"))}
#: ``compute pressure`` columns in the Voigt order (LAMMPS: xx yy zz xy xz yz).
_PRESSURE_3D = "c_pvir[1] c_pvir[2] c_pvir[3] c_pvir[6] c_pvir[5] c_pvir[4]"


def elastic_input_3d(
    config: SimulationConfig,
    strain: Sequence[float],
    *,
    ramp_steps: int = 1000,
    settle_steps: int = 2000,
    average_steps: int = 1000,
    average_every: int = 10,
    restart: str | None = None,
) -> list[str]:
    """LAMMPS commands of one 3D strain case, Voigt engineering strain ``(e_xx, e_yy, e_zz, g_yz,
    g_xz, g_xy)``: the 2D protocol with the affine velocity field ``v = L (x - x_lo)`` of the upper
    triangular gradient of LAMMPS' tilts (``v_x = e_xx x + g_xy y + g_xz z``, ``v_y = e_yy y + g_yz z``,
    ``v_z = e_zz z``, rates over the ramp) and the matching spin ``omega = curl v / 2 =
    (-g_yz, g_xz, -g_xy) / 2`` per unit time; the stress average in the Voigt order."""
    _check_steps(ramp_steps, settle_steps, average_steps, average_every)
    e = [float(v) for v in strain]
    if len(e) != 6:
        raise ValueError(f"a 3D strain case has six Voigt components (got {strain!r})")
    tau = ramp_steps * config.timestep
    rxx, ryy, rzz, ryz, rxz, rxy = (v / tau for v in e)
    n = lammps_number
    cmds = [f"# stresscorr elastic case (3D) strain {e!r}"]
    if restart is None:
        cmds += setup_commands(config, triclinic=True) + _preparation(config)
    else:
        cmds += setup_commands(config, restart=restart)
    cmds += [
        "velocity all set 0.0 0.0 0.0",
        f"variable vxa atom {n(rxx)}*(x-xlo)+{n(rxy)}*(y-ylo)+{n(rxz)}*(z-zlo)",
        f"variable vya atom {n(ryy)}*(y-ylo)+{n(ryz)}*(z-zlo)",
        f"variable vza atom {n(rzz)}*(z-zlo)",
        "velocity all set v_vxa v_vya v_vza",
        f"set group all omega {n(-ryz / 2)} {n(rxz / 2)} {n(-rxy / 2)}",
    ]
    rates = (("x", rxx), ("y", ryy), ("z", rzz), ("yz", ryz), ("xz", rxz), ("xy", rxy))
    return cmds + _ramp_settle_average(config, rates, ramp_steps, settle_steps, average_steps, average_every,
                                       _PRESSURE_3D)


@dataclass(frozen=True)
class ElasticResult3D:
    """Voigt constants (6 x 6, symmetrised) of a 3D sample at each amplitude, with the asymmetry."""

    amplitudes: tuple[float, ...]
    voigt: dict  # amplitude -> (6, 6) array
    asymmetry: dict  # amplitude -> largest |C - C^T| / max |C|
    control_stress: np.ndarray
    responses: dict = field(repr=False)

    def tensor(self):
        """The 3D :class:`~stresscorr.theory.ElasticTensor` of the first amplitude."""
        from ..theory import ElasticTensor

        return ElasticTensor.from_matrix(self.voigt[self.amplitudes[0]], notation="voigt")

    def linearity(self) -> float:
        """Largest relative change of a constant between amplitudes, over ``max |C|`` (0 if one)."""
        base = self.voigt[self.amplitudes[0]]
        return max([float(np.max(np.abs(self.voigt[a] - base)) / np.max(np.abs(base))) for a in self.amplitudes[1:]],
                   default=0.0)


def preparation_input(config: SimulationConfig) -> list[str]:
    """The damped preparation shared by all strain cases, ending in ``write_restart``."""
    return (["# stresscorr elastic: shared preparation"] + setup_commands(config, triclinic=True)
            + _preparation(config) + [f"write_restart {RESTART_FILE}"])


def _preparation(config: SimulationConfig) -> list[str]:
    """The sample's preparation (``preparation``: e.g. the quasistatic compression from the
    expanded data file) and damped relaxation: fixed, or stopped when converged by the sample's
    own rule (``stop_when_converged``; its checkpoints go to ``convergence.txt`` in the case's
    folder)."""
    cmds = preparation_commands(config)
    if config.stop_when_converged:
        return cmds + RELAX_RULES[config.system_strategy.stopping_rules[0]](config, trace_file="convergence.txt")
    return cmds + relax_commands(config)


def _read_stress(path: Path, n: int = 3) -> np.ndarray:
    rows = [ln.split() for ln in path.read_text().splitlines() if ln.strip() and not ln.startswith("#")]
    return -np.array([float(v) for v in rows[-1][1:1 + n]])  # pressure -> tension-positive stress


@dataclass(frozen=True)
class ElasticResult:
    """Voigt elastic constants (force per length) measured at each strain amplitude.

    Attributes
    ----------
    amplitudes : tuple of float
    constants : dict
        ``{amplitude: {"C11", "C22", "C12", "C21", "C66"}}`` from central differences.
    asymmetry : dict
        ``{amplitude: {"xx", "yy", "xy"}}``: ``|ds(+) + ds(-)| / |ds(+) - ds(-)|`` of the
        driven component (0 for a linear response).
    control_stress : ndarray, shape (3,)
        Mean stress (xx, yy, xy) of the zero-strain control.
    responses : dict
        ``{case name: stress (3,)}`` for every case, e.g. ``"+xx@0.0001"``.
    """

    amplitudes: tuple[float, ...]
    constants: dict
    asymmetry: dict
    control_stress: np.ndarray
    responses: dict = field(repr=False)

    def _first(self, key: str) -> float:
        return float(self.constants[self.amplitudes[0]][key])

    @property
    def C11(self) -> float:
        return self._first("C11")

    @property
    def C22(self) -> float:
        return self._first("C22")

    @property
    def C12(self) -> float:
        """The symmetrised ``(C12 + C21) / 2``."""
        return 0.5 * (self._first("C12") + self._first("C21"))

    @property
    def C66(self) -> float:
        return self._first("C66")

    @property
    def bulk_modulus(self) -> float:
        """2D bulk modulus ``K = (C11 + C22 + 2 C12) / 4`` (= lambda + mu if isotropic)."""
        return 0.25 * (self.C11 + self.C22 + 2 * self.C12)

    @property
    def shear_modulus(self) -> float:
        """Simple-shear modulus ``C66``; compare ``(C11 - C12) / 2`` for isotropy."""
        return self.C66

    def linearity(self) -> float:
        """Largest relative change of C11, C22, C12, C66 between the amplitudes (0 if one)."""
        if len(self.amplitudes) < 2:
            return 0.0
        worst = 0.0
        base = self.constants[self.amplitudes[0]]
        for amp in self.amplitudes[1:]:
            for key in ("C11", "C22", "C12", "C66"):
                worst = max(worst, abs(self.constants[amp][key] / base[key] - 1.0))
        return worst

    def tensor(self):
        """The :class:`~stresscorr.theory.ElasticTensor` (rectangular symmetry)."""
        from ..theory import ElasticTensor

        return ElasticTensor.rectangular(self.C11, self.C22, self.C12, self.C66)


def measure_elastic_constants(
    config: SimulationConfig,
    seed: int,
    workdir: str | Path,
    *,
    amplitudes: Sequence[float] = (1e-4,),
    ramp_steps: int = 1000,
    settle_steps: int = 2000,
    average_steps: int = 1000,
    timeout: float | None = None,
    share_preparation: bool = True,
) -> ElasticResult:
    """Measure the elastic constants of sample ``seed`` of ``config`` (see the module docstring).

    Parameters
    ----------
    config : SimulationConfig
        The sample (its ``relax_steps`` / ``relax_gamma`` prepare it; temperature is not used).
    seed : int
    workdir : path
        One subfolder per strain case, with its ``in.lammps`` and ``log.lammps``.
    amplitudes : sequence of float
        Strain amplitudes (each in (0, 0.01]); two or more give :meth:`ElasticResult.linearity`.
    ramp_steps, settle_steps, average_steps : int
        Steps of the strain ramp, of the damped settling and of the stress average.
    timeout : float, optional
        Seconds per case.
    share_preparation : bool
        Prepare the sample once and start every case from its restart file (default; the
        granular contact history travels in the restart, results agree with separate
        preparations to 1e-12), or prepare it again in every case.

    Raises
    ------
    ValueError
        For a bad amplitude or step count.
    SimulationError
        If a case fails (seed and log path attached).
    """
    amps = tuple(float(a) for a in amplitudes)
    if not amps or any(not 0 < a <= 0.01 for a in amps):
        raise ValueError(f"amplitudes must be strains in (0, 0.01] (got {list(amplitudes)!r})")
    workdir = Path(workdir)
    three = config.space.dim == 3
    directions = _DIRECTIONS_3D if three else _DIRECTIONS
    case_input = elastic_input_3d if three else elastic_input
    cases: dict[str, tuple[float, ...]] = {"control": (0.0,) * len(next(iter(directions.values())))}
    for amp in amps:
        for name, direction in directions.items():
            for sign in (+1, -1):
                cases[f"{'+' if sign > 0 else '-'}{name}@{amp!r}"] = tuple(sign * amp * d for d in direction)
    responses: dict[str, np.ndarray] = {}
    restart = None
    if share_preparation:
        prep_dir = workdir / "prepared"
        prepare_sample(config, seed, prep_dir)
        (prep_dir / INPUT_FILE).write_text("\n".join(preparation_input(config)) + "\n")
        run_child(config, seed, prep_dir, timeout)
        restart = str((prep_dir / RESTART_FILE).resolve())
    for k, (name, strain) in enumerate(cases.items()):
        case_dir = workdir / f"case_{k:02d}"
        if restart is None:
            prepare_sample(config, seed, case_dir)
        else:
            case_dir.mkdir(parents=True, exist_ok=True)
        cmds = case_input(config, strain, ramp_steps=ramp_steps, settle_steps=settle_steps,
                          average_steps=average_steps, restart=restart)
        (case_dir / INPUT_FILE).write_text("\n".join(cmds) + "\n")
        run_child(config, seed, case_dir, timeout)
        responses[name] = _read_stress(case_dir / STRESS_FILE, 6 if three else 3)
    control = responses["control"]
    if three:
        voigt, asym = {}, {}
        for amp in amps:
            C = np.stack([(responses[f"+{n}@{amp!r}"] - responses[f"-{n}@{amp!r}"]) / (2 * amp) for n in directions], axis=1)
            asym[amp] = float(np.max(np.abs(C - C.T)) / np.max(np.abs(C)))
            voigt[amp] = 0.5 * (C + C.T)
        return ElasticResult3D(amps, voigt, asym, control, responses)
    constants, asymmetry = {}, {}
    index = {"xx": 0, "yy": 1, "xy": 2}
    for amp in amps:
        d = {n: (responses[f"+{n}@{amp!r}"] - control, responses[f"-{n}@{amp!r}"] - control) for n in _DIRECTIONS}
        slope = {n: (plus - minus) / (2 * amp) for n, (plus, minus) in d.items()}
        constants[amp] = {
            "C11": float(slope["xx"][0]), "C21": float(slope["xx"][1]),
            "C22": float(slope["yy"][1]), "C12": float(slope["yy"][0]),
            "C66": float(slope["xy"][2]),
        }
        asymmetry[amp] = {
            n: float(abs(plus[index[n]] + minus[index[n]]) / abs(plus[index[n]] - minus[index[n]]))
            for n, (plus, minus) in d.items()
        }
    return ElasticResult(amps, constants, asymmetry, control, responses)
