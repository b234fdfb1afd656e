"""Bad input at every user-facing entry point: the exception type and the message.

One table per entry point; each row is (what is wrong, the call, the exception, the
message as a regular expression). docs/errors.md lists the same cases for users.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from stresscorr import Contacts, Sample
from stresscorr.config import ConfigError, load_config, load_preset, parse_config
from stresscorr.correlation import StressCorrelation
from stresscorr.domains import Rectangle, domain_from_description
from stresscorr.io.errors import DataFileNotFoundError, DataFormatError
from stresscorr.io.npz import SampleFileError, load_sample, save_sample
from stresscorr.io.readers import load_frames, open_frames
from stresscorr.samples.config import SimulationConfig
from stresscorr.analysis import analyze_samples
from stresscorr.errors import InputError
from stresscorr.screening import screen_tensile
from stresscorr.stress import contacts_from_forces, stress_from_contacts
from stresscorr.theory import ElasticTensor, stress_correlations, transverse_projector

P = np.array([[0.1, 0.2], [0.5, 0.5], [0.9, 0.3]])
S = np.zeros((3, 3))
BOX = (1.0, 1.0)
Z = np.zeros((1, 2))


def sample(**changes):
    args = {"positions": P, "stress": S, "box": BOX, **changes}
    return Sample(args.pop("positions"), args.pop("stress"), args.pop("box"), **args)


def contacts(**changes):
    args = {"i": [0], "j": [1], "force": Z, "branch_i": Z, "branch_j": Z, **changes}
    return Contacts(**args)


def check(call, exc, message):
    with pytest.raises(exc, match=message):
        call()


# ---------------------------------------------------------------- Sample
SAMPLE_CASES = [
    ("positions None", lambda: sample(positions=None), TypeError, r"^positions must be an array of numbers of shape \(N, 2\), got None$"),
    ("positions text", lambda: sample(positions="abc"), TypeError, r"^positions must be an array of numbers, got str"),
    ("positions ragged", lambda: sample(positions=[[0, 1], [2]]), TypeError, r"^positions must be a rectangular array of numbers, got a ragged list$"),
    ("positions complex", lambda: sample(positions=P + 1j), TypeError, r"^positions must hold real numbers, got complex values"),
    ("positions booleans", lambda: sample(positions=P > 0.3), TypeError, r"^positions must hold numbers, got booleans$"),
    ("positions shape", lambda: sample(positions=np.zeros((3, 3))), ValueError, r"^positions must have shape \(N, 2\) \(the box \(1\.0, 1\.0\) is 2D\), got \(3, 3\)$"),
    ("positions NaN", lambda: sample(positions=[[np.nan, 0.1]], stress=[[0, 0, 0]]), ValueError, r"^positions contains a non-finite value: positions\[0, 0\] = nan$"),
    ("empty sample", lambda: sample(positions=np.zeros((0, 2)), stress=np.zeros((0, 3))), ValueError, r"^a sample needs at least one particle \(positions is empty\)$"),
    ("outside the box", lambda: sample(positions=2 * P), ValueError, r"^positions of 1 particle\(s\) lie outside the box \[0, 1\) x \[0, 1\) \(origin \+ box\); first: index 2 at \(1.8, 0.6\); wrap periodic"),
    ("stress wrong N", lambda: sample(stress=np.zeros((2, 3))), ValueError, r"^stress must have shape \(3, 3\) \(N = 3 particles in positions\), got \(2, 3\)$"),
    ("stress inf", lambda: sample(stress=np.full((3, 3), np.inf)), ValueError, r"^stress contains a non-finite value: stress\[0, 0\] = inf$"),
    ("box negative", lambda: sample(box=(-1.0, 1.0)), ValueError, r"^box lengths must be > 0, got \(-1.0, 1.0\)$"),
    ("box zero", lambda: sample(box=(0.0, 1.0)), ValueError, r"^box lengths must be > 0, got \(0.0, 1.0\)$"),
    ("box NaN", lambda: sample(box=(np.nan, 1.0)), ValueError, r"^box contains a non-finite value: box\[0\] = nan$"),
    ("box scalar", lambda: sample(box=1.0), ValueError, r"^box must have shape \(2,\), got \(\)$"),
    ("box area underflows", lambda: sample(positions=P * 1e-300, box=(1e-299, 1e-299)), ValueError, r"^box area Lx \* Ly = 0.0 of box .* is not a usable float64 area"),
    ("areas zero", lambda: sample(areas=[1.0, 0.0, 1.0]), ValueError, r"^areas must be > 0; areas\[1\] = 0.0$"),
    ("areas negative", lambda: sample(areas=[1.0, -2.0, 1.0]), ValueError, r"^areas must be > 0; areas\[1\] = -2.0$"),
    ("areas NaN", lambda: sample(areas=[1.0, np.nan, 1.0]), ValueError, r"^areas contains a non-finite value: areas\[1\] = nan$"),
    ("areas shape", lambda: sample(areas=[1.0, 1.0]), ValueError, r"^areas must have shape \(3,\) \(N = 3 particles in positions\), got \(2,\)$"),
    ("areas overflow", lambda: sample(areas=[1e308, 1e308, 1e308]), ValueError, r"^areas are too large for float64: their sum overflows"),
    ("radii zero", lambda: sample(radii=[0.1, 0.0, 0.1]), ValueError, r"^radii must be > 0; radii\[1\] = 0.0$"),
    ("radii inf", lambda: sample(radii=[0.1, np.inf, 0.1]), ValueError, r"^radii contains a non-finite value: radii\[1\] = inf$"),
    ("origin NaN", lambda: sample(origin=(np.nan, 0.0)), ValueError, r"^origin contains a non-finite value: origin\[0\] = nan$"),
    ("periodic not bool", lambda: sample(periodic="no"), TypeError, r"^periodic must be True or False, got 'no'$"),
    ("metadata not dict", lambda: sample(metadata=[1, 2]), TypeError, r"^metadata must be a dict, got list$"),
    ("contacts wrong type", lambda: sample(contacts=[1, 2]), TypeError, r"^contacts must be a Contacts instance, got list$"),
    ("contact index >= N", lambda: sample(contacts=contacts(j=[5])), ValueError, r"^contact 0 \(0, 5\) refers to a particle index >= N = 3"),
]


@pytest.mark.parametrize("call, exc, message", [c[1:] for c in SAMPLE_CASES], ids=[c[0] for c in SAMPLE_CASES])
def test_sample(call, exc, message):
    check(call, exc, message)


# ---------------------------------------------------------------- Contacts
CONTACT_CASES = [
    ("indices None", lambda: contacts(i=None), TypeError, r"^contacts.i must be a 1D array of integers, got None$"),
    ("float indices", lambda: contacts(i=[0.0]), TypeError, r"^contacts.i must hold integers \(particle indices\), got dtype float64$"),
    ("2D indices", lambda: contacts(i=[[0]], j=[[1]]), ValueError, r"^contacts.i must be 1D, got shape \(1, 1\)$"),
    ("unequal lengths", lambda: contacts(j=[1, 2]), ValueError, r"^contacts.i and contacts.j must have equal lengths, got 1 and 2$"),
    ("negative i", lambda: contacts(i=[-1]), ValueError, r"^contact indices i must be >= 0; contacts.i\[0\] = -1$"),
    ("j below -1", lambda: contacts(j=[-2]), ValueError, r"^contact indices j must be >= -1 \(-1 = wall\); contacts.j\[0\] = -2$"),
    ("self contact", lambda: contacts(j=[0]), ValueError, r"^contact 0 joins particle 0 to itself"),
    ("force NaN", lambda: contacts(force=np.full((1, 2), np.nan)), ValueError, r"^contacts.force contains a non-finite value: contacts.force\[0, 0\] = nan$"),
    ("branch shape", lambda: contacts(branch_i=np.zeros((2, 2))), ValueError, r"^contacts.branch_i must have shape \(1, 2\), got \(2, 2\)$"),
]


@pytest.mark.parametrize("call, exc, message", [c[1:] for c in CONTACT_CASES], ids=[c[0] for c in CONTACT_CASES])
def test_contacts(call, exc, message):
    check(call, exc, message)


# ---------------------------------------------------------------- ElasticTensor and the theory
ET = ElasticTensor
TENSOR_CASES = [
    ("Mandel not numbers", lambda: ET("abc"), TypeError, r"^Mandel matrix must be an array of real numbers, got str$"),
    ("Mandel shape", lambda: ET(np.eye(2)), ValueError, r"^Mandel matrix must have shape \(3, 3\), got \(2, 2\)$"),
    ("Mandel NaN", lambda: ET(np.full((3, 3), np.nan)), ValueError, r"^elastic tensor has non-finite entries"),
    ("not symmetric", lambda: ET([[1, 0.5, 0], [0, 1, 0], [0, 0, 1]]), ValueError, r"^elastic tensor is not symmetric \(major symmetry"),
    ("not positive definite", lambda: ET(np.diag([1.0, -1.0, 1.0])), ValueError, r"^elastic tensor is not positive definite \(Mandel eigenvalues .*mechanically unstable$"),
    ("zero tensor", lambda: ET(np.zeros((3, 3))), ValueError, r"^elastic tensor is identically zero"),
    ("isotropic K < 0", lambda: ET.isotropic(-1, 1), ValueError, r"^K must be a finite number > 0, got -1.0$"),
    ("isotropic K text", lambda: ET.isotropic("a", 1), TypeError, r"^K must be a real number, got 'a'$"),
    ("isotropic K bool", lambda: ET.isotropic(True, 1), TypeError, r"^K must be a real number, got True$"),
    ("isotropic mu NaN", lambda: ET.isotropic(1, np.nan), ValueError, r"^mu must be a finite number > 0, got nan$"),
    ("square mu_s = 0", lambda: ET.square(1, 1, 0), ValueError, r"^mu_s must be a finite number > 0, got 0.0$"),
    ("rectangular text", lambda: ET.rectangular("a", 1, 0, 1), TypeError, r"^C11 must be a real number, got 'a'$"),
    ("rectangular unstable", lambda: ET.rectangular(1, 1, 2, 1), ValueError, r"^elastic tensor is not positive definite"),
    ("oblique NaN", lambda: ET.oblique(1, 1, 0, 1, np.nan, 0), ValueError, r"^C16 must be a finite real number, got nan$"),
    ("Lame K <= 0", lambda: ET.from_lame(-2, 1), ValueError, r"^Lame constants need lam \+ mu > 0 \(K > 0\), got lam=-2.0, mu=1.0$"),
    ("Young Poisson 1", lambda: ET.from_young(1, 1), ValueError, r"^a 2D Poisson ratio must lie in \(-1, 1\), got 1.0$"),
    ("Young Poisson text", lambda: ET.from_young(1, "a"), TypeError, r"^poisson must be a real number, got 'a'$"),
    ("unknown notation", lambda: ET.from_matrix(np.eye(3), notation="kelvin"), ValueError, r"^unknown notation 'kelvin'; choose one of 'mandel', 'voigt', 'tensor'$"),
    ("voigt shape", lambda: ET.from_matrix(np.eye(2), notation="voigt"), ValueError, r"^a 'voigt' matrix must have shape \(3, 3\), got \(2, 2\)$"),
    ("tensor symmetry", lambda: ET.from_matrix(np.arange(16.0).reshape(2, 2, 2, 2), notation="tensor"), ValueError, r"^elastic tensor is not symmetric \(minor symmetry"),
    ("rotated NaN", lambda: ET.isotropic(1, 1).rotated(np.nan), ValueError, r"^angle must be a finite real number, got nan$"),
    ("prediction: not a tensor", lambda: stress_correlations(np.eye(3), [1.0, 1.0]), TypeError, r"^tensor must be an ElasticTensor, got ndarray$"),
    ("prediction: g < 0", lambda: stress_correlations(ET.isotropic(1, 1), [1.0, 1.0], g=-1), ValueError, r"^the ensemble prefactor g must be a finite number > 0, got -1.0$"),
    ("prediction: g text", lambda: stress_correlations(ET.isotropic(1, 1), [1.0, 1.0], g="a"), TypeError, r"^the ensemble prefactor g must be a real number, got 'a'$"),
    ("prediction: q NaN", lambda: stress_correlations(ET.isotropic(1, 1), [[1.0, 1.0], [np.nan, 1.0]]), ValueError, r"^q must be finite; q\[1, 0\] = nan$"),
    ("prediction: q complex", lambda: stress_correlations(ET.isotropic(1, 1), [1j, 1.0]), TypeError, r"^q must be an array of real numbers, got dtype complex128$"),
    ("prediction: q shapes", lambda: stress_correlations(ET.isotropic(1, 1), np.ones((2, 3))), ValueError, r"^a 2D tensor takes wavevectors q of shape \(\.\.\., 2\), got \(2, 3\)$"),
    ("prediction: q of no dimension", lambda: stress_correlations(ET.isotropic(1, 1), np.ones((2, 4))), ValueError, r"^a 2D tensor takes wavevectors q of shape \(\.\.\., 2\), got \(2, 4\)$"),
    ("prediction: 3D tensor, 2D q", lambda: stress_correlations(ET.isotropic(1, 1, dim=3), np.ones((5, 2))), ValueError, r"^a 3D tensor takes wavevectors q of shape \(\.\.\., 3\), got \(5, 2\)$"),
    ("projector: q of no dimension", lambda: transverse_projector(np.ones(4)), ValueError, r"^q must have shape \(\.\.\., 2\) or \(\.\.\., 3\) \(the last axis the Cartesian components\), got \(4,\)$"),
]


@pytest.mark.parametrize("call, exc, message", [c[1:] for c in TENSOR_CASES], ids=[c[0] for c in TENSOR_CASES])
def test_elastic_tensor_and_theory(call, exc, message):
    check(call, exc, message)


# ---------------------------------------------------------------- StressCorrelation options
SC = StressCorrelation
OPTION_CASES = [
    ("n_modes float", lambda: SC(8.0), TypeError, r"^n_modes must be an integer, got 8.0$"),
    ("n_modes < 2", lambda: SC(1), ValueError, r"^n_modes must be >= 2, got 1$"),
    ("n_modes huge", lambda: SC(10**6), ValueError, r"^n_modes must be <= 16384, got 1000000 \(an \(M, M\) grid of statistics would take"),
    ("eps text", lambda: SC(8, eps="a"), TypeError, r"^eps must be a number in \[1e-15, 1e-1\], got 'a'$"),
    ("eps out of range", lambda: SC(8, eps=0.5), ValueError, r"^eps must lie in \[1e-15, 1e-1\], got 0.5$"),
    ("mean", lambda: SC(8, mean="x"), ValueError, r"^mean must be one of 'field', 'particle', got 'x'$"),
    ("source", lambda: SC(8, source="contacts"), ValueError, r"^source must be one of 'particles', 'bonds', got 'contacts'$"),
    ("window name", lambda: SC(8, window="box"), ValueError, r"^unknown window 'box'; choose None or one of 'hann', 'tukey'$"),
    ("window alpha", lambda: SC(8, window=("tukey", 0)), ValueError, r"^window parameter alpha must lie in \(0, 1\], got 0.0$"),
    ("window list", lambda: SC(8, window=["tukey", 0.3]), ValueError, r"^window must be None, a name or \(name, alpha\), got \['tukey', 0.3\]"),
    ("band reversed", lambda: SC(8, band=(1, 0)), ValueError, r"^band must satisfy 0 <= qa_min < qa_max \(finite\), got \(1, 0\)$"),
    ("band scalar", lambda: SC(8, band=1), ValueError, r"^band must be a pair \(qa_min, qa_max\), got 1$"),
    ("n_theta 0", lambda: SC(8, n_theta=0), ValueError, r"^n_theta must be an integer >= 1, got 0$"),
    ("rings negative", lambda: SC(8, rings=(-1,)), ValueError, r"^ring \|q\| a values must be finite and > 0, got -1.0 in rings=\(-1,\)$"),
    ("rings repeated", lambda: SC(8, rings=(0.5, 0.5)), ValueError, r"^rings must be distinct \(each ring is one q-cut\), got rings=\(0.5, 0.5\)$"),
    ("ring_half_width 0", lambda: SC(8, ring_half_width=0), ValueError, r"^ring_half_width must be a finite number > 0, got 0$"),
    ("finufft_opts list", lambda: SC(8, finufft_opts=[1]), TypeError, r"^finufft_opts must be a dict of finufft options, got list$"),
    ("finufft_opts isign", lambda: SC(8, finufft_opts={"isign": 1}), ValueError, r"^finufft_opts may not set \['isign'\]: the adapter fixes isign=-1, modeord=0$"),
    ("finufft_opts unknown", lambda: SC(8, finufft_opts={"bogus": 1}), ValueError, r"^unknown finufft option 'bogus' in finufft_opts; valid options: [a-z_]+(, [a-z_]+)*$"),
    ("finufft_opts type", lambda: SC(8, finufft_opts={"nthreads": "a"}), TypeError, r"^finufft option 'nthreads' must be an integer, got 'a'$"),
]


@pytest.mark.parametrize("call, exc, message", [c[1:] for c in OPTION_CASES], ids=[c[0] for c in OPTION_CASES])
def test_estimator_options(call, exc, message):
    check(call, exc, message)


# ---------------------------------------------------------------- StressCorrelation.compute and results
RNG = np.random.default_rng(20261213)
GOOD = Sample(RNG.uniform(0, 10, (50, 2)), RNG.normal(size=(50, 3)), (10.0, 10.0))
EDGE = Sample([[0.0, 0.0], [0.0, 5.0]], np.ones((2, 3)), (10.0, 10.0), periodic=False)
COMPUTE_CASES = [
    ("not a Sample", lambda: SC(8).compute(GOOD.positions), TypeError, r"^sample must be a stresscorr.Sample, got ndarray$"),
    ("reset not bool", lambda: SC(8).compute(GOOD, reset="no"), TypeError, r"^reset must be True or False, got 'no'$"),
    ("grid too coarse", lambda: SC(4, band=(0, 3)).compute(GOOD), ValueError, r"^the profile band/rings reach \|q\| a = 3 but n_modes=4 covers only .*use n_modes >= 9"),
    ("bonds without contacts", lambda: SC(8, source="bonds").compute(GOOD), ValueError, r"^source='bonds' needs a sample with contacts \(sample.contacts is None\)$"),
    ("other box", lambda: SC(8).compute(GOOD).compute(Sample(GOOD.positions, GOOD.stress, (11.0, 10.0)), reset=False), ValueError, r"^sample box \(11.0, 10.0\) differs from the ensemble's box \(10.0, 10.0\)"),
    ("C(q) overflows", lambda: SC(8).compute(Sample(GOOD.positions, GOOD.stress * 1e300, GOOD.box)), ValueError, r"^the stress field of this sample is too large for float64 .*rescale"),
    ("window zero everywhere", lambda: SC(8, window="hann", band=None, mean="particle").compute(EDGE), ValueError, r"^the window \('hann', 1.0\) is zero at every particle of this sample"),
    ("result before compute", lambda: SC(8).mean, RuntimeError, r"^no sample accumulated yet: call compute\(\) first$"),
    ("spectrum edges", lambda: SC(8).compute(GOOD).force_balance_spectrum(edges=[0, np.nan]), ValueError, r"^edges must be an increasing sequence of at least 2 values >= 0, got \[0, nan\]$"),
    ("merge wrong type", lambda: SC(8).merge(3), TypeError, r"^can only merge another StressCorrelation, got int$"),
    ("merge other settings", lambda: SC(8).merge(SC(10).compute(GOOD)), ValueError, r"^cannot merge estimators with different settings"),
]


@pytest.mark.parametrize("call, exc, message", [c[1:] for c in COMPUTE_CASES], ids=[c[0] for c in COMPUTE_CASES])
def test_estimator_compute(call, exc, message):
    check(call, exc, message)


# ---------------------------------------------------------------- readers
PEGS_POS = "1,1,10,10,10,0\n1,2,30,10,10,0\n1,3,50,10,10,0\n"
PEGS_ADJ = "1,1,2,0,1.0\n1,2,3,0,2.0\n"
GEN_PART = "id,x,y,radius\n1,0,0,1\n2,2,0,1\n"
GEN_CON = "id1,id2,fn,ft\n1,2,1.0,0\n"
DUMP = (
    "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS ff ff pp\n0 4\n0 2\n-0.5 0.5\n"
    "ITEM: ATOMS id x y radius c_s[1] c_s[2] c_s[4]\n1 1 1 0.5 -1 -1 0\n2 2 1 0.5 -1 -1 0\n"
)
LOCAL = "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ENTRIES\n1\nITEM: BOX BOUNDS ff ff pp\n0 4\n0 2\n-0.5 0.5\nITEM: ENTRIES a b fx fy\n1 2 -1 0\n"

# (what, format, {file name: text} (first the particles), options, exception, message with {a} = first path, {b} = second)
READER_CASES = [
    ("missing file", "pegs", {"p.txt": None, "a.txt": PEGS_ADJ}, {}, DataFileNotFoundError, r"^{a}: no such file$"),
    ("empty positions", "pegs", {"p.txt": "", "a.txt": PEGS_ADJ}, {}, DataFormatError, r"^{a}: no particle rows$"),
    ("truncated row", "pegs", {"p.txt": "1,1,10,10,10\n", "a.txt": ""}, {}, DataFormatError, r"^{a}:1: expected 6 fields \(frame, id, x, y, r, edge\), got 5: '1,1,10,10,10'$"),
    ("non-numeric field", "pegs", {"p.txt": "1,1,abc,10,10,0\n", "a.txt": ""}, {}, DataFormatError, r"^{a}:1: field 3 \(x\) is not a number: 'abc'$"),
    ("NaN", "pegs", {"p.txt": "1,1,nan,10,10,0\n", "a.txt": ""}, {}, DataFormatError, r"^{a}:1: field 3 \(x\) is not finite: 'nan'$"),
    ("absurd number", "pegs", {"p.txt": "1,1,1e300,10,10,0\n", "a.txt": ""}, {}, DataFormatError, r"^{a}:1: field 3 \(x\) is out of range: '1e300' \(\|value\| > 1e\+100\)$"),
    ("huge id", "pegs", {"p.txt": "1,99999999999999999999999,10,10,10,0\n", "a.txt": ""}, {}, DataFormatError, r"^{a}:1: id must be an integer of magnitude <= 2\*\*53"),
    ("radius <= 0", "pegs", {"p.txt": "1,1,10,10,0,0\n", "a.txt": ""}, {}, DataFormatError, r"^{a}:1: radius must be > 0, got 0.0$"),
    ("repeated id", "pegs", {"p.txt": "1,1,10,10,10,0\n1,1,30,10,10,0\n", "a.txt": ""}, {}, DataFormatError, r"^{a}:2: particle id 1 appears twice in frame 1$"),
    ("unknown id in a contact", "pegs", {"p.txt": PEGS_POS, "a.txt": "1,1,7,0,1.0\n"}, {}, DataFormatError, r"^{b}:1: contact refers to particle id 7, which is not in frame 1"),
    ("self contact", "pegs", {"p.txt": PEGS_POS, "a.txt": "1,2,2,0,1.0\n"}, {}, DataFormatError, r"^{b}:1: particle 2 in contact with itself$"),
    ("coincident partners", "pegs", {"p.txt": "1,1,10,10,10,0\n1,2,10,10,10,0\n", "a.txt": "1,1,2,0,1\n"}, {}, DataFormatError, r"^{b}:1: particles 1 and 2 of this contact are at the same position"),
    ("copies disagree", "pegs", {"p.txt": PEGS_POS, "a.txt": "1,1,2,0,1.0\n1,2,1,0,1.5\n"}, {}, DataFormatError, r"^{b}:2: the contact between particle 1 and particle 2 is listed twice with different values"),
    ("px_to_m <= 0", "pegs", {"p.txt": PEGS_POS, "a.txt": PEGS_ADJ}, {"px_to_m": 0}, ValueError, r"^px_to_m must be a finite number > 0, got 0$"),
    ("frames not a list", "pegs", {"p.txt": PEGS_POS, "a.txt": PEGS_ADJ}, {"frames": 1}, TypeError, r"^frames must be a list of integers, got 1$"),
    ("frames float", "pegs", {"p.txt": PEGS_POS, "a.txt": PEGS_ADJ}, {"frames": [1.5]}, TypeError, r"^frames must be a list of integers, got 1.5 in \[1.5\]$"),
    ("unknown frame", "pegs", {"p.txt": PEGS_POS, "a.txt": PEGS_ADJ}, {"frames": [7]}, ValueError, r"^frame\(s\) \[7\] not in {a}; available: 1..1 \(1 frames\)$"),
    ("duplicate_rtol text", "pegs", {"p.txt": PEGS_POS, "a.txt": PEGS_ADJ}, {"duplicate_rtol": "a"}, TypeError, r"^duplicate_rtol must be a number >= 0, got 'a'$"),
    ("generic: no header", "generic", {"g.csv": ""}, {}, DataFormatError, r"^{a}: the file is empty \(no header line\)$"),
    ("generic: missing column", "generic", {"g.csv": "id,x\n1,0\n"}, {}, DataFormatError, r"^{a}: missing column\(s\) \['y'\]; the header has \['id', 'x'\]$"),
    ("generic: no stress", "generic", {"g.csv": "id,x,y\n1,0,0\n"}, {}, DataFormatError, r"^{a}: no sxx, syy, sxy columns and no contacts file: no stress to read$"),
    ("generic: outside the box", "generic", {"g.csv": "# box = 1 1\nid,x,y,sxx,syy,sxy\n1,2,0,0,0,0\n"}, {}, DataFormatError, r"^{a}:3: particle id 1 at \(2.0, 0.0\) lies outside the box \[0, 1\) x \[0, 1\) of '# box = 1 1', '# origin = 0 0'$"),
    ("generic: zero-size box", "generic", {"g.csv": "id,x,y,sxx,syy,sxy\n1,0,0,0,0,0\n"}, {}, DataFormatError, r"^{a}: the bounding rectangle of the particles, 0.0 x 0.0, is not a box"),
    ("generic: bad periodic", "generic", {"g.csv": "# periodic = yes\nid,x,y,sxx,syy,sxy\n1,0,0,0,0,0\n"}, {}, DataFormatError, r"^{a}: metadata 'periodic' must be true or false, got 'yes'$"),
    ("generic: unknown id", "generic", {"g.csv": GEN_PART, "c.csv": "id1,id2,fn,ft\n1,9,1.0,0\n"}, {}, DataFormatError, r"^{b}:2: contact refers to particle id 9, which is not in frame 0$"),
    ("generic: wall without point", "generic", {"g.csv": GEN_PART, "c.csv": "id1,id2,fn,ft\n1,-1,1.0,0\n"}, {}, DataFormatError, r"^{b}:2: a wall contact \(id2 = -1\) needs cx, cy or bx, by$"),
    ("generic: duplicate_rtol < 0", "generic", {"g.csv": GEN_PART, "c.csv": GEN_CON}, {"duplicate_rtol": -1}, ValueError, r"^duplicate_rtol must be a finite number >= 0, got -1$"),
    ("dump: empty", "lammps-dump", {"d.atoms": ""}, {}, DataFormatError, r"^{a}: the file is empty$"),
    ("dump: truncated", "lammps-dump", {"d.atoms": DUMP.rsplit("\n", 2)[0] + "\n"}, {}, DataFormatError, r"^{a}:9: timestep 0: expected 2 rows, found 1 \(truncated file\?\)$"),
    ("dump: truncated row", "lammps-dump", {"d.atoms": DUMP.replace("2 2 1 0.5 -1 -1 0", "2 2 1 0.5")}, {}, DataFormatError, r"^{a}:11: expected 7 fields \(id, x, y, radius, c_s\[1\], c_s\[2\], c_s\[4\]\), got 4"),
    ("dump: atom outside the box", "lammps-dump", {"d.atoms": DUMP.replace("2 2 1 0.5", "2 9 1 0.5")}, {}, DataFormatError, r"^{a}:11: atom id 2 at \(9.0, 1.0\) lies outside the box \[0, 4\] x \[0, 2\] of timestep 0$"),
    ("dump: timestep twice", "lammps-dump", {"d.atoms": DUMP + DUMP}, {}, DataFormatError, r"^{a}:12: timestep 0 appears twice \(first at line 1\)"),
    ("dump: unknown atom in a contact", "lammps-dump", {"d.atoms": DUMP, "d.local": LOCAL.replace("1 2 -1 0", "1 5 -1 0")}, {}, DataFormatError, r"^{b}:10: contact refers to atom id 5, which is not at timestep 0$"),
    ("dump: no entries for a timestep", "lammps-dump", {"d.atoms": DUMP, "d.local": LOCAL.replace("\n0\n", "\n5\n", 1)}, {}, DataFormatError, r"^{b}: no contact entries for timestep 0 of {a}$"),
    ("dump: stress_columns string", "lammps-dump", {"d.atoms": DUMP}, {"stress_columns": "abc"}, TypeError, r"^stress_columns must be a sequence of column names, got 'abc'$"),
    ("dump: contact_columns count", "lammps-dump", {"d.atoms": DUMP, "d.local": LOCAL}, {"contact_columns": ("a", "b", "fx")}, ValueError, r"^contact_columns must name 4 or 6 columns, got 3"),
    ("dump: triclinic box tilted off z", "lammps-dump", {"d.atoms": DUMP.replace("BOUNDS ff ff pp\n0 4\n0 2\n-0.5 0.5", "BOUNDS xy xz yz ff ff pp\n0 4 0\n0 2 1\n-0.5 0.5 0")}, {}, DataFormatError, r"^{a}:1: timestep 0: a 2D reading of a triclinic box needs the tilts xz = yz = 0 \(the third edge along z\), got xz = 1.0, yz = 0.0"),
    ("dump: a timestep in two files", "lammps-dump", {"d.0.dump": DUMP, "e.0.dump": DUMP}, {}, DataFormatError, r"^{b}:1: timestep 0 appears twice \(first at line 1 of {a}\)"),
    ("dump: only dump local files", "lammps-dump", {"d.local": LOCAL}, {}, DataFormatError, r"^{a}: no atom dump \(ITEM: ATOMS\) among the 1 file\(s\): they are all dump local \(ITEM: ENTRIES\) files$"),
    ("dump: two stress computes", "lammps-dump", {"d.atoms": DUMP.replace("c_s[4]", "c_s[4] c_t[1] c_t[2] c_t[4]").replace("-1 -1 0\n", "-1 -1 0 0 0 0\n")}, {}, DataFormatError, r"^{a}:1: 2 per-atom stress computes in the header \(c_s, c_t\): name the ones to use"),
    ("dump: kinetic without mass", "lammps-dump", {"d.atoms": DUMP}, {"kinetic": True}, DataFormatError, r"^{a}:1: timestep 0: the kinetic stress needs the columns vx vy mass \(dump custom \.\.\. vx vy mass\); no mass vx vy in"),
    ("dump: a pattern matching nothing", "lammps-dump", {"snap.*.dump": None}, {}, DataFileNotFoundError, r"^{a}: no file matches this pattern$"),
]


@pytest.mark.parametrize(
    "fmt, files, options, exc, message", [c[1:] for c in READER_CASES], ids=[c[0] for c in READER_CASES]
)
def test_readers(tmp_path, fmt, files, options, exc, message):
    paths = []
    for name, text in files.items():
        path = tmp_path / name
        if text is not None:
            path.write_text(text)
        paths.append(path)
    where = {"a": re.escape(str(paths[0])), "b": re.escape(str(paths[-1]))}
    with pytest.raises(exc, match=message.format(**where)):
        load_frames(paths, format=fmt, **options)


READER_ARGUMENT_CASES = [
    ("unknown format", lambda: open_frames("x", format="xyz"), ValueError, r"^unknown format 'xyz'; valid formats: 'pegs', 'generic', 'lammps-dump', 'npz', 'gsd', 'extxyz'$"),
    ("paths None", lambda: open_frames(None, format="pegs"), TypeError, r"^paths must be a file path or a sequence of file paths \(str or os.PathLike\), got None$"),
    ("wrong number of paths", lambda: open_frames("a", format="pegs"), ValueError, r"^format 'pegs' takes 2 file\(s\) \(particle_positions, Adjacency_list\), got 1"),
]


@pytest.mark.parametrize("call, exc, message", [c[1:] for c in READER_ARGUMENT_CASES], ids=[c[0] for c in READER_ARGUMENT_CASES])
def test_reader_arguments(call, exc, message):
    check(call, exc, message)


# ---------------------------------------------------------------- data without stress, tensile contacts
def _analysis():
    return parse_config({"analysis": {"n_modes": 8, "q_band": [0.0, 1.0], "q_cuts": []}}).analysis


def _with_contact(fn):
    c = contacts_from_forces([0], [1], [fn], [0.0], P, [0.2, 0.2, 0.2])
    return sample(contacts=c, stress=stress_from_contacts(3, c, np.full(3, 1 / 3)), areas=np.full(3, 1 / 3))


SCREENING_CASES = [
    ("every sample without stress", lambda: analyze_samples([sample(), sample()], _analysis(), progress=False), InputError, r"^no sample left to analyse: 2 of 2 samples have all-zero stress: samples 0, 1$"),
    ("no sample at all", lambda: analyze_samples([], _analysis(), progress=False), ValueError, r"^no samples to analyse$"),
    ("tensile = 'error'", lambda: screen_tensile([_with_contact(1.0), _with_contact(-1.0)], "error", where="runs.toml: [data] tensile"), InputError, r"^1 tensile contact\(s\) \(fn < 0\) in 1 of 2 samples: sample 1 \(1\); runs.toml: \[data\] tensile = 'error' refuses them \(set it to 'keep' or 'drop'\)$"),
    ("unknown tensile policy", lambda: screen_tensile([_with_contact(1.0)], "ignore"), ValueError, r"^tensile must be one of 'keep', 'drop', 'error', got 'ignore'$"),
    ("reader option of another format", lambda: open_frames("x.csv", format="generic", px_to_m=2.7e-4), ValueError, r"^format 'generic' does not take the option 'px_to_m' \(its options are stress, duplicate_rtol\)$"),
]


@pytest.mark.parametrize("call, exc, message", [c[1:] for c in SCREENING_CASES], ids=[c[0] for c in SCREENING_CASES])
def test_screening(call, exc, message):
    check(call, exc, message)


# ---------------------------------------------------------------- sample files (.npz), domains, contact forces
def npz_with_header(tmp_path, header):
    path = tmp_path / "s.npz"
    np.savez(path, header=np.array(header))
    return path


HELPER_CASES = [
    ("npz: missing", lambda tmp: load_sample(tmp / "none.npz"), SampleFileError, r"none.npz: no such file$"),
    ("npz: truncated", lambda tmp: load_sample(truncated_npz(tmp)), SampleFileError, r"t.npz: not a readable .npz file \(truncated or corrupt\?\)"),
    ("npz: not a sample file", lambda tmp: load_sample(npz_with_header(tmp, "{not json")), SampleFileError, r"s.npz: corrupt header"),
    ("npz: header not an object", lambda tmp: load_sample(npz_with_header(tmp, "[1, 2]")), SampleFileError, r"s.npz: corrupt header: a JSON object was expected, got list$"),
    ("Rectangle text", lambda tmp: Rectangle("a", 0, 1, 1), TypeError, r"^xmin must be a number, got 'a'$"),
    ("Rectangle inverted", lambda tmp: Rectangle(1, 1, 0, 0), ValueError, r"^a Rectangle needs xmin < xmax and ymin < ymax, got \(1.0, 1.0, 0.0, 0.0\)$"),
    ("domain description key", lambda tmp: domain_from_description({"kind": "disc"}), ValueError, r"^a 'disc' domain description needs the key\(s\) \['centre', 'radius'\], got \['kind'\]$"),
    ("contact forces text", lambda tmp: contacts_from_forces([0], [1], ["a"], [0], P[:2], [0.1, 0.1]), TypeError, r"^normal_force and tangential_force must be arrays of numbers"),
]


def truncated_npz(tmp_path):
    whole = tmp_path / "whole.npz"
    save_sample(sample(), whole)
    cut = tmp_path / "t.npz"
    cut.write_bytes(whole.read_bytes()[:200])
    return cut


@pytest.mark.parametrize("call, exc, message", [c[1:] for c in HELPER_CASES], ids=[c[0] for c in HELPER_CASES])
def test_sample_files_domains_contacts(tmp_path, call, exc, message):
    check(lambda: call(tmp_path), exc, message)


# ---------------------------------------------------------------- SimulationConfig.from_dict
SIM_CASES = [
    ("negative temperature", {"temperature": -1}, ValueError, r"^temperature must be > 0 \(got -1\)$"),
    ("friction < 0", {"friction": -0.1}, ValueError, r"^friction must be >= 0 \(got -0.1\)$"),
    ("zero steps", {"n_steps": 0}, ValueError, r"^n_steps must be > 0 \(got 0\)$"),
    ("steps text", {"n_steps": "5"}, TypeError, r"^n_steps must be an integer \(got '5'\)$"),
    ("steps bool", {"n_steps": True}, TypeError, r"^n_steps must be an integer \(got True\)$"),
    ("steps 1e300", {"n_steps": 1e300}, TypeError, r"^n_steps must be an integer \(got 1e\+300\)$"),
    ("temperature text", {"temperature": "hot"}, TypeError, r"^temperature must be a number \(got 'hot'\)$"),
    ("temperature inf", {"temperature": float("inf")}, ValueError, r"^temperature must be finite \(got inf\)$"),
    ("contacts not bool", {"contacts": "yes"}, TypeError, r"^contacts must be true or false \(got 'yes'\)$"),
    ("unknown key", {"temp": 1.0}, ValueError, r"^unknown simulation key\(s\) 'temp'; allowed keys: system, n_x, "),
    ("unknown system", {"system": "hexagonal"}, ValueError, r"^system must be one of \['amorphous', 'amorphous-3d', 'fcc', 'square', 'triangular', 'walled-amorphous', 'walled-triangular'\] \(got 'hexagonal'\)$"),
    ("Poisson ratio", {"poisson_ratio": 0.5}, ValueError, r"^poisson_ratio must be in \(-1, 0.5\) \(got 0.5\)$"),
    ("odd triangular rows", {"n_y": 7}, ValueError, r"^n_y must be even for a periodic triangular lattice \(got 7\)$"),
    ("not a mapping", [1], TypeError, r"^simulation config must be a mapping \(got list\)$"),
]


@pytest.mark.parametrize("table, exc, message", [c[1:] for c in SIM_CASES], ids=[c[0] for c in SIM_CASES])
def test_simulation_config(table, exc, message):
    check(lambda: SimulationConfig.from_dict(table), exc, message)


def test_simulation_config_accepts_numpy_numbers():
    c = SimulationConfig.from_dict({"temperature": np.float32(0.5), "contacts": np.bool_(False), "n_steps": np.int64(20)})
    assert (c.temperature, c.contacts, c.n_steps) == (0.5, False, 20)
    assert type(c.temperature) is float and type(c.contacts) is bool and type(c.n_steps) is int


# ---------------------------------------------------------------- parse_config / load_config / load_preset
def config_error(raw, message):
    try:
        parse_config(raw, source="runs.toml")
    except ConfigError as err:
        assert re.search(message, str(err)), str(err)
        return
    raise AssertionError(f"no ConfigError for {raw!r}")


CONFIG_CASES = [
    pytest.param([1], r"^runs.toml: a configuration must be a table of tables$", id="not a table"),
    pytest.param({"runn": {}}, r"^runs.toml: unknown table \[runn\]; allowed: \[analysis\], \[data\], \[run\], \[simulation\], \[theory\]$", id="unknown table"),
    pytest.param({"run": {"nme": "x"}}, r"^runs.toml: \[run\] unknown key 'nme'; allowed: n_samples, name, seed, seeds, source, workers$", id="unknown key"),
    pytest.param({"run": 3}, r"^runs.toml: \[run\] must be a table \(got 3\)$", id="table not a table"),
    pytest.param({"run": {"n_samples": "3"}}, r"^runs.toml: \[run\] n_samples must be an integer >= 1 \(got '3'\)$", id="wrong type"),
    pytest.param({"run": {"workers": 100}}, r"^runs.toml: \[run\] workers must be an integer in \[1, 64\] \(got 100\)$", id="out of range"),
    pytest.param({"run": {"seeds": [1, 1]}}, r"^runs.toml: \[run\] seeds must be distinct \(got \[1, 1\]\)$", id="seeds repeated"),
    pytest.param({"run": {"source": "data"}}, r"^runs.toml: \[data\] paths must be given when \[run\] source = 'data'$", id="data without paths"),
    pytest.param({"data": {"format": "x"}}, r"^runs.toml: \[data\] format must be one of 'pegs', 'generic', 'lammps-dump', 'npz', 'gsd', 'extxyz' \(got 'x'\)$", id="unknown format"),
    pytest.param({"analysis": {"n_modes": 2}}, r"^runs.toml: \[analysis\] n_modes must be an integer in \[4, 4096\] \(got 2\)$", id="n_modes too small"),
    pytest.param({"analysis": {"q_band": [1, 0]}}, r"^runs.toml: \[analysis\] q_band must satisfy 0 <= low < high \(got \[1, 0\]\)$", id="q_band reversed"),
    pytest.param({"analysis": {"window": "x"}}, r"^runs.toml: \[analysis\] window must be one of 'auto', 'none', 'hann', 'tukey' \(got 'x'\)$", id="unknown window"),
    pytest.param({"theory": {"model": "hexagonal"}}, r"^runs.toml: \[theory\] model must be one of 'isotropic', 'square', 'general', 'cubic', 'misfit-isotropic', 'misfit-cubic', 'thermal', 'thermal_free' \(got 'hexagonal'\)$", id="unknown model"),
    pytest.param({"theory": {"model": "cubic+square"}}, r"^runs.toml: \[theory\] model must join models of one dimension \('cubic' 3D, 'square' 2D\) \(got 'cubic\+square'\)$", id="model of no dimension"),
    pytest.param({"simulation": {"temperature": -1}}, r"^runs.toml: \[simulation\] temperature must be > 0 \(got -1\)$", id="simulation: negative temperature"),
    pytest.param({"simulation": {"temp": 1}}, r"^runs.toml: \[simulation\] unknown simulation key\(s\) 'temp'", id="simulation: unknown key"),
    pytest.param({"simulation": {"n_steps": "x"}}, r"^runs.toml: \[simulation\] n_steps must be an integer \(got 'x'\)$", id="simulation: wrong type"),
    # gaps found in config.py by this table, now fixed
    pytest.param({"run": {"seed": 2**70}}, r"^runs.toml: \[run\] seed must be an integer in \[0, 9223372036854775807\]", id="seed beyond int64"),
    pytest.param({"analysis": {"eps": 1.0}}, r"^runs.toml: \[analysis\] eps must be <= 0.1 \(got 1.0\)$", id="eps beyond the estimator's range"),
    pytest.param({"analysis": {"q_band": [0, float("inf")]}}, r"^runs.toml: \[analysis\] q_band must be two finite numbers \(got \[0, inf\]\)$", id="q_band infinite"),
    pytest.param({"analysis": {"q_cuts": [float("nan")]}}, r"^runs.toml: \[analysis\] q_cuts must contain only finite numbers \(got \[nan\]\)$", id="q_cuts NaN"),
    pytest.param({"run": {"seeds": []}}, r"^runs.toml: \[run\] seeds must be a non-empty list of integers in \[0, 9223372036854775807\] \(got \[\]\)$", id="seeds empty"),
    pytest.param({"data": {"frames": []}}, r"^runs.toml: \[data\] frames must be a non-empty list of integers \(got \[\]\)$", id="frames empty"),
    # options a format does not take, refused before any file is read
    pytest.param({"data": {"format": "generic", "px_to_m": 2.7e-4}}, r"^runs.toml: \[data\] px_to_m = 0.00027: format 'generic' does not take the option 'px_to_m' \(its options are stress, duplicate_rtol\)$", id="px_to_m of a format without pixels"),
    pytest.param({"data": {"format": "npz", "frames": [1]}}, r"^runs.toml: \[data\] frames = \[1\]: format 'npz' does not take the option 'frames' \(it takes no options\)$", id="frames of npz"),
    pytest.param({"data": {"tensile": "ignore"}}, r"^runs.toml: \[data\] tensile must be one of 'keep', 'drop', 'error' \(got 'ignore'\)$", id="unknown tensile policy"),
]


@pytest.mark.parametrize("raw, message", CONFIG_CASES)
def test_parse_config(raw, message):
    config_error(raw, message)


def test_load_config_and_presets(tmp_path):
    check(lambda: load_config(tmp_path / "nope.toml"), ConfigError, r"nope.toml: no such configuration file$")
    check(lambda: load_config(tmp_path), ConfigError, r": cannot read: Is a directory$")
    bad = tmp_path / "bad.toml"
    bad.write_text("[run\nx=")
    check(lambda: load_config(bad), ConfigError, r"bad.toml: not valid TOML: Expected ']'")
    unknown = tmp_path / "unknown.toml"
    unknown.write_text("[analysis]\nn_mode = 8\n")
    check(lambda: load_config(unknown), ConfigError, r"^unknown.toml: \[analysis\] unknown key 'n_mode'; allowed: ")
    check(lambda: load_preset("nope"), ConfigError, r"^unknown preset 'nope'; choose one of amorphous-3d, demo, demo-3d, ")
    check(lambda: load_config(3), TypeError, r"^path must be a str or pathlib.Path, got int$")


def test_load_config_binary_file(tmp_path):
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b"\xff\xfe\x00")
    try:
        load_config(binary)
    except ConfigError as err:
        assert "binary.toml" in str(err)
        return
    except UnicodeDecodeError:
        raise AssertionError("UnicodeDecodeError, not ConfigError") from None


# ---------------------------------------------------------------- the shared helpers (stresscorr.validation)
def test_helper_message_forms():
    from stresscorr import validation as v

    check(lambda: v.check_integer("n_theta", 0, minimum=1), ValueError, r"^n_theta must be an integer >= 1, got 0$")
    check(lambda: v.check_integer("", 100, minimum=1, maximum=64, template=v.SETTING), ValueError, r"^must be an integer in \[1, 64\] \(got 100\)$")
    check(lambda: v.check_integer("k", True, minimum=1, must="be a positive integer"), ValueError, r"^k must be a positive integer, got True$")
    check(lambda: v.check_choice("mean", "x", ("field", "particle")), ValueError, r"^mean must be one of 'field', 'particle', got 'x'$")
    check(lambda: v.check_flag("reset", "no"), TypeError, r"^reset must be True or False, got 'no'$")
    check(lambda: v.check_type("sample", [1], Sample, must="be a stresscorr.Sample"), TypeError, r"^sample must be a stresscorr.Sample, got list$")
    check(lambda: v.require_all(np.array([1.0, 0.0]) > 0, "areas", np.array([1.0, 0.0]), must="be > 0"), ValueError, r"^areas must be > 0; areas\[1\] = 0.0$")
    assert v.check_integer("n", np.int64(3)) == 3 and type(v.check_integer("n", np.int64(3))) is int
    check(lambda: v.check_integer("n", np.int64(3), numpy=False), ValueError, r"^n must be an integer, got np.int64\(3\)$")


@pytest.mark.parametrize(
    "accept, good, bad",
    [
        ("number", [1, 2.5, np.float32(1.5), np.int64(2)], [True, "1", np.array(1.0), None]),
        ("python", [1, 2.5, np.float64(2.0)], [True, np.int64(2), np.float32(1.5), "1"]),
        ("real", [1, np.array(2.0), np.float32(1.5)], [True, "1", b"1", np.ones(2), None]),
        ("any", [1, "2.5", True, np.array(2.0)], [None, "x", [1.0]]),
    ],
)
def test_helper_number_kinds(accept, good, bad):
    from stresscorr.validation import to_float

    for value in good:
        assert to_float("x", value, must="be a number", accept=accept) == float(value)
    for value in bad:
        with pytest.raises(TypeError, match=r"^x must be a number, got "):
            to_float("x", value, must="be a number", accept=accept)


def test_n_modes_has_one_definition():
    """The estimator and ``[analysis] n_modes`` check M with one function; the run's range lies inside the adapter's."""
    from stresscorr.config import N_MODES_RANGE
    from stresscorr.correlation.fourier import MAX_MODES, MIN_MODES, check_n_modes
    from stresscorr.validation import SETTING

    assert MIN_MODES <= N_MODES_RANGE[0] <= N_MODES_RANGE[1] <= MAX_MODES
    assert check_n_modes(3) == 3
    check(lambda: check_n_modes(3, limits=N_MODES_RANGE, template=SETTING), ValueError, r"^must be an integer in \[4, 4096\] \(got 3\)$")
    check(lambda: check_n_modes(8, limits=(1, 8)), ValueError, r"^n_modes limits must lie within \[2, 16384\], got \(1, 8\)$")
    assert parse_config({"analysis": {"n_modes": 4096}}).analysis["n_modes"] == 4096
    config_error({"analysis": {"n_modes": 4097}}, r"^runs.toml: \[analysis\] n_modes must be an integer in \[4, 4096\] \(got 4097\)$")
    config_error({"analysis": {"n_modes": 8.0}}, r"^runs.toml: \[analysis\] n_modes must be an integer in \[4, 4096\] \(got 8.0\)$")
