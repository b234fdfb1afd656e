"""SimulationConfig: defaults, validation messages, dict round trip."""

import pytest

from stresscorr.samples.config import SYSTEMS, SimulationConfig


def test_paper_defaults():
    c = SimulationConfig()
    assert (c.system, c.n_x, c.n_y, c.young_modulus) == ("triangular", 160, 140, 1e5)
    assert (c.poisson_ratio, c.surface_energy, c.normal_damping, c.friction) == (0.3, 50.0, 0.1, 0.5)
    assert (c.rolling_stiffness, c.rolling_damping, c.rolling_friction) == (1e3, 1e3, 0.1)
    assert (c.temperature, c.timestep, c.n_steps) == (0.001, 0.001, 10000)
    assert c.polydispersity == 0.01 and c.spacing == 0.97 and c.area_method == "lattice"
    sq = SimulationConfig(system="square")
    assert (sq.n_x, sq.n_y, sq.young_modulus) == (100, 100, 1e6)
    am = SimulationConfig(system="amorphous")
    assert am.area_method == "voronoi" and am.n_particles == 4065 and am.extra_compression == 0.035
    assert set(SYSTEMS) == {"triangular", "square", "fcc", "amorphous", "amorphous-3d", "walled-amorphous", "walled-triangular"}


def test_explicit_values_override_system_defaults():
    c = SimulationConfig(system="square", young_modulus=2e5, n_x=10, n_y=12)
    assert (c.young_modulus, c.n_x, c.n_y) == (2e5, 10, 12)


@pytest.mark.parametrize(
    ("kwargs", "exc", "message"),
    [
        ({"temperature": -1}, ValueError, r"^temperature must be > 0 \(got -1\)$"),
        ({"timestep": 0.0}, ValueError, r"^timestep must be > 0 \(got 0\)$"),
        ({"friction": -0.5}, ValueError, r"^friction must be >= 0 \(got -0.5\)$"),
        ({"poisson_ratio": 0.5}, ValueError, r"^poisson_ratio must be in \(-1, 0.5\) \(got 0.5\)$"),
        ({"n_y": 7}, ValueError, r"^n_y must be even for a periodic triangular lattice \(got 7\)$"),
        ({"n_x": 2.5}, TypeError, r"^n_x must be an integer \(got 2.5\)$"),
        ({"n_steps": "10"}, TypeError, r"^n_steps must be an integer \(got '10'\)$"),
        ({"young_modulus": float("nan")}, ValueError, r"^young_modulus must be finite \(got nan\)$"),
        ({"contacts": 1}, TypeError, r"^contacts must be true or false \(got 1\)$"),
        ({"system": "hexagonal"}, ValueError, r"^system must be one of \['amorphous', 'amorphous-3d', 'fcc', 'square', 'triangular', 'walled-amorphous', 'walled-triangular'\] \(got 'hexagonal'\)$"),
        ({"area_method": "cells"}, ValueError, r"^area_method must be one of \['lattice', 'voronoi'\] \(got 'cells'\)$"),
        ({"average_steps": 15, "average_every": 10}, ValueError, r"^average_steps must be a multiple of average_every = 10 \(got 15\)$"),
        ({"average_steps": 20000}, ValueError, r"^average_steps must be <= n_steps = 10000 \(got 20000\)$"),
        ({"vacancy_fraction": 0.01}, ValueError, r"cannot be used with vacancies .*use 'voronoi'"),
        ({"jamming_engine": "scipy"}, ValueError, r"^jamming_engine must be one of \['lammps', 'numpy'\] \(got 'scipy'\)$"),
        ({"spacing": 0.3}, ValueError, r"^spacing must be in \(0.5, 1.5\] \(units of the diameter\) \(got 0.3\)$"),
        ({"system": "amorphous", "area_method": "lattice"}, ValueError, r"^area_method must be 'voronoi' for an amorphous packing \(got 'lattice'\)$"),
    ],
)
def test_bad_values_are_named(kwargs, exc, message):
    with pytest.raises(exc, match=message):
        SimulationConfig(**kwargs)


def test_integral_floats_are_accepted_as_integers():
    assert SimulationConfig(n_steps=500.0, n_x=4, n_y=4).n_steps == 500


def test_from_dict_rejects_unknown_keys_and_lists_the_allowed_ones():
    with pytest.raises(ValueError, match=r"unknown simulation key\(s\) 'temp', 'steps'; allowed keys: system, n_x, .*n_mpi"):
        SimulationConfig.from_dict({"temp": 1.0, "steps": 3, "system": "square"})
    with pytest.raises(TypeError, match=r"must be a mapping \(got list\)"):
        SimulationConfig.from_dict([("system", "square")])


def test_dict_round_trip_and_replace():
    c = SimulationConfig(system="square", n_x=8, n_y=6, temperature=0.002, average_steps=100)
    d = c.to_dict()
    assert set(d) == set(SimulationConfig.allowed_keys())
    assert SimulationConfig.from_dict(d) == c
    t = c.replace(system="triangular")
    assert (t.young_modulus, t.n_x, t.temperature) == (1e5, 160, 0.002)
    with pytest.raises(ValueError, match=r"unknown simulation key\(s\) 'bogus'"):
        c.replace(bogus=1)
