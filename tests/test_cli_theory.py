"""`stresscorr theory`: figure, printed prefactors, one-line errors."""

import pytest

from stresscorr.cli import main


def test_theory_writes_figure_and_prints_prefactor(tmp_path, capsys):
    out = tmp_path / "iso.png"
    assert main(["theory", "--lattice", "isotropic", "--K", "2", "--mu", "1", "--out", str(out)]) == 0
    assert out.stat().st_size > 10_000
    assert out.with_suffix(".pdf").exists()
    text = capsys.readouterr().out
    # Y = 4 K mu / (K + mu) = 8/3 for K=2, mu=1.
    assert "C_xxxx = 2.66667 sin^4(theta)" in text


def test_theory_square_prints_coefficients(tmp_path, capsys):
    args = ["theory", "--lattice", "square", "--K", "2", "--mu-p", "1", "--mu-s", "0.5", "--out", str(tmp_path / "sq.png")]
    assert main(args) == 0
    text = capsys.readouterr().out
    assert "C_A = (K+mu_p)/(4 K mu_p) = 0.375, C_B = 1/mu_s - 1/mu_p = 1" in text


def test_theory_missing_parameter_is_one_line_error(tmp_path, capsys):
    assert main(["theory", "--lattice", "square", "--K", "2", "--mu", "1", "--out", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "stresscorr: error: --lattice square needs --K, --mu-p, --mu-s (missing --mu-p)"


def test_theory_negative_modulus_is_reported(tmp_path, capsys):
    assert main(["theory", "--K", "2", "--mu", "-1", "--out", str(tmp_path / "x.png")]) == 2
    assert "mu must be a finite number > 0, got -1.0" in capsys.readouterr().err


def test_traceback_flag_reraises(tmp_path):
    with pytest.raises(Exception, match="missing --mu"):
        main(["--traceback", "theory", "--K", "2", "--out", str(tmp_path / "x.png")])
