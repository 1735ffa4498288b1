"""Every eigen-solver path against an independent dense reference, and the whirl convention.

The reference builds the first-order state matrix from `rotorjax.assembly.assemble`'s
M, C, G, K with numpy and solves it with `scipy.linalg.eig` (balanced LAPACK geev), nothing
from `rotorjax.eigen`. (Checked once, outside the suite, against a 30-digit mpmath solution of
the 48-DOF model below at 6000 rpm: 7e-14 relative. The unbalanced generalized form
scipy.linalg.eig(A, B) is worse, 2e-9, so it is not used.)
"""

import jax
import numpy as np
import pytest
import scipy.linalg as sl
from scipy.optimize import linear_sum_assignment

import rotorjax as rj
from rotorjax.assembly import assemble

RPM = np.pi / 30.0
_assemble = jax.jit(assemble)


# ----------------------------------------------------------------------------- reference
def system(rotor, undamped_symmetric=False):
    s = _assemble(rotor)
    M, C, G, K = (np.asarray(x) for x in (s.M, s.C, s.G, s.K))
    if undamped_symmetric:
        C, K = np.zeros_like(C), 0.5 * (K + K.T)
    return M, C, G, K


def dense_modes(rotor, rpm, undamped_symmetric=False, vectors=True):
    """Eigenvalues with Im > 0 (ascending Im) and displacement eigenvectors (N x modes)."""
    M, C, G, K = system(rotor, undamped_symmetric)
    N = M.shape[0]
    S = np.block([[np.zeros((N, N)), np.eye(N)], [-np.linalg.solve(M, K), -np.linalg.solve(M, C + rpm * RPM * G)]])
    if not vectors:
        lam = sl.eigvals(S)
        lam = lam[lam.imag > 0]
        return np.sort(lam.imag)
    lam, V = sl.eig(S)
    keep = lam.imag > 0
    lam, V = lam[keep], V[:N, keep]
    o = np.argsort(lam.imag)
    return lam[o], V[:, o]


def orbit_direction(rotor, v):
    """+1 counter-clockwise about +z (x towards y), -1 clockwise, 0 planar, at the node of
    largest orbit: the signed area swept by (ux(t), uy(t)) = Re(v e^{i theta}) over a period.
    Layout per `rotorjax.assembly`: ux of node i at 2 i, uy at 2 n_nodes + 2 i."""
    n1 = 2 * rotor.n_nodes
    ux, uy = v[0:n1:2], v[n1::2]
    j = np.argmax(np.abs(ux) ** 2 + np.abs(uy) ** 2)
    th = np.linspace(0, 2 * np.pi, 256, endpoint=False)
    x, y = np.real(ux[j] * np.exp(1j * th)), np.real(uy[j] * np.exp(1j * th))
    area = 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)
    size = np.pi * (np.abs(ux[j]) ** 2 + np.abs(uy[j]) ** 2)
    return 0 if abs(area) < 1e-6 * size else int(np.sign(area))


def matched(lam_lib, lam_ref):
    """Pair library and reference eigenvalues one-to-one by least relative distance."""
    cost = np.abs(lam_lib[:, None] - lam_ref[None, :]) / np.abs(lam_ref[None, :])
    r, c = linear_sum_assignment(cost)
    return r, c, cost[r, c]


# ----------------------------------------------------------------------------- models
def small_rotor(name="model", **bearing):
    """Stepped shaft (11 elements, 48 DOFs), two disks, two bearings with the given values."""
    b = dict(kxx=5e7, kyy=5e7)
    b.update(bearing)
    return rj.rotor_from_dict(
        {
            "name": name,
            "material": {"steel": {"E": 2.1e11, "rho": 7850.0, "nu": 0.3}},
            "shaft": [
                {"length": 0.3, "od": 0.06, "elements": 3},
                {"length": 0.6, "od": 0.05, "elements": 6},
                {"length": 0.2, "od": 0.04, "elements": 2},
            ],
            "disk": [
                {"name": "d1", "at": 0.3, "mass": 12.0, "Id": 0.05, "Ip": 0.09},
                {"name": "d2", "at": 1.1, "mass": 8.0, "Id": 0.08, "Ip": 0.12},
            ],
            "bearing": [dict(name="a", at=0.0, **b), dict(name="b", at=0.9, **b)],
        }
    )


CASES = {
    "isotropic": dict(),
    "anisotropic": dict(kyy=2e7),
    "cross-coupled": dict(kxy=1e7, kyx=-1e7),
    "damped": dict(cxx=2e3, cyy=1e3),
    "all": dict(kyy=3e7, kxy=1e7, kyx=-1e7, cxx=2e3, cyy=1e3, cxy=100.0),
}
EXPECTED_STRUCTURE = {"isotropic": "isotropic", "anisotropic": "hermitian"}
PATHS = ("isotropic", "hermitian", "general")


@pytest.fixture(scope="module")
def rotors():
    return {k: small_rotor(**v) for k, v in CASES.items()}


@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("rpm", [0.0, 6000.0])
def test_every_path_matches_dense_reference(rotors, case, rpm):
    rotor = rotors[case]
    assert rotor.structure == EXPECTED_STRUCTURE.get(case, "general")
    lam, V = dense_modes(rotor, rpm)
    n = rotor.n_dof
    assert len(lam) == n  # every mode oscillates (no overdamped pairs here)
    paths = PATHS[PATHS.index(rotor.structure) :]
    for path in paths:
        m = rj.modes(rotor, rpm, count=n, solver=path)
        assert m.solver == path
        f = np.asarray(m.frequency_hz) * 2 * np.pi
        assert np.all(np.diff(f) >= 0)
        ev = np.asarray(m.eigenvalue)
        r, c, err = matched(ev, lam)
        assert err.max() < 1e-9, (path, err.max())  # measured <= 5e-12
        np.testing.assert_allclose(f[r], lam.imag[c], rtol=1e-9)
        z, zr = np.asarray(m.damping_ratio)[r], (-lam.real / np.abs(lam))[c]
        # relative 1e-9 where zeta >= 1e-2; below, zeta's own conditioning (|d lambda| / |lambda|
        # ~ 1e-12) sets an absolute floor of 1e-11
        assert np.all(np.abs(z - zr) <= 1e-9 * np.maximum(np.abs(zr), 1e-2)), path
        if case == "damped":
            assert zr.max() > 1e-2  # the damping is real enough for the check to bite
        # whirl: none at rest; else the orbit direction (times spin sign) of the reference vector
        wh = np.asarray(m.whirl)[r]
        if rpm == 0.0:
            assert np.all(wh == 0)
        else:
            ref = np.array([orbit_direction(rotor, V[:, j]) for j in c])
            nonplanar = ref != 0
            assert nonplanar.sum() >= n - 2
            np.testing.assert_array_equal(wh[nonplanar], ref[nonplanar])


@pytest.mark.parametrize("case", ["isotropic", "anisotropic", "damped"])
def test_critical_speeds_are_crossings_of_the_dense_reference(rotors, case):
    """The k-th critical speed is the root of g_k(Omega) = w_(k)(Omega) - Omega, w_(k) the k-th
    smallest undamped reference frequency (sorted eigenvalues are continuous). One Newton step
    on the reference from the library's value (quadratic convergence) gives the reference root;
    the whirl is the orbit direction of the reference vector there."""
    rotor = rotors[case]
    max_rpm = 30000.0
    c = rj.critical_speeds(rotor, max_rpm=max_rpm)
    # the pencils are undamped: a damped model is solved on the hermitian path, and says so
    assert (c.solver, c.undamped) == (("isotropic", False) if case == "isotropic" else ("hermitian", case == "damped"))
    got = c.listed()
    # completeness: the 1X line crosses every branch once, so the number of reference
    # frequencies below the line at max_rpm counts the critical speeds below it
    assert len(got) == np.sum(dense_modes(rotor, max_rpm, True, vectors=False) < max_rpm * RPM) >= 7
    worst = 0.0
    for k, (r_lib, whirl) in enumerate(got):
        om = r_lib * RPM
        lam, V = dense_modes(rotor, r_lib, True)
        g0 = lam.imag[k] - om
        h = 1e-7 * om
        g1 = dense_modes(rotor, (om + h) / RPM, True, vectors=False)[k] - (om + h)
        root = om - g0 * h / (g1 - g0)
        assert g1 - g0 < 0  # a transversal crossing of the 1X line
        worst = max(worst, abs(om - root) / root)
        assert {1: "forward", -1: "backward"}[orbit_direction(rotor, V[:, k])] == whirl
    assert worst < 1e-9, worst


# ----------------------------------------------------------------------------- whirl convention
def overhung_disk(Ip):
    """A short stiff stub in two close bearings, a long thin overhang, one disk at the tip."""
    return rj.rotor_from_dict(
        {
            "material": {"steel": {"E": 2.1e11, "rho": 7850.0, "nu": 0.3}},
            "shaft": [{"length": 0.1, "od": 0.06, "elements": 2}, {"length": 0.5, "od": 0.03, "elements": 4}],
            "disk": [{"name": "disk", "at": 0.6, "mass": 15.0, "Id": 0.1, "Ip": Ip}],
            "bearing": [{"at": 0.0, "kxx": 1e9, "kyy": 1e9}, {"at": 0.1, "kxx": 1e9, "kyy": 1e9}],
        }
    )


@pytest.mark.parametrize("path", ["isotropic", "general"])  # sign-based / orbit-based labels
def test_whirl_convention_on_overhung_disk(path):
    rotor = overhung_disk(Ip=0.18)  # Ip > Id: gyroscopic stiffening of the forward branch
    rest = rj.modes(rotor, 0.0, count=2, solver=path)
    f0 = float(rest.frequency_hz[0])
    assert float(rest.frequency_hz[1]) == pytest.approx(f0, rel=1e-9)  # the isotropic pair
    m = rj.modes(rotor, 3000.0, count=2, solver=path)
    f = np.asarray(m.frequency_hz)
    assert m.whirl_labels() == ["backward", "forward"]
    assert f[0] < 0.97 * f0 and f[1] > 1.03 * f0  # backward falls, forward rises
    lam, V = dense_modes(rotor, 3000.0)
    for fi, wi in zip(f, np.asarray(m.whirl)):
        j = np.argmin(np.abs(lam.imag - 2 * np.pi * fi))
        assert abs(lam.imag[j] - 2 * np.pi * fi) < 1e-9 * lam.imag[j]
        assert orbit_direction(rotor, V[:, j]) == wi  # +1: orbit turns with the spin (+z)
    # spinning the other way swaps nothing but the labels' reference direction
    mneg = rj.modes(rotor, -3000.0, count=2, solver=path)
    np.testing.assert_allclose(mneg.frequency_hz, f, rtol=1e-12)
    assert mneg.whirl_labels() == ["backward", "forward"]


# ----------------------------------------------------------------------------- dtype promotion
def test_strict_dtype_promotion(rotors):
    """No implicit dtype promotion on the modes and critical-speed paths, their gradients
    included (promotion errors are raised while tracing, so tracing is enough)."""
    iso, gen = rotors["isotropic"], rotors["damped"]

    def freq(k, rotor, path):
        r = rj.replace_values(rotor, {"bearing.a.kxx": k, "bearing.a.kyy": k})
        return rj.modes(r, 3000.0, solver=path).frequency_hz[0]

    with jax.numpy_dtype_promotion("strict"):
        for p in PATHS:
            jax.eval_shape(jax.grad(lambda k, p=p: freq(k, iso, p)), 5e7)
        jax.eval_shape(jax.grad(lambda k: freq(k, gen, "general")), 5e7)
        jax.eval_shape(lambda: rj.critical_speeds(iso))
        jax.eval_shape(lambda: rj.critical_speeds(gen))


# ----------------------------------------------------------------------------- pencils
def _pencil_family(complex_a, seed=3, n=9):
    """A(t) Hermitian (real symmetric, or with a skew imaginary part like -i n G), B(t)
    positive definite; smooth in t."""
    rng = np.random.default_rng(seed)
    A0, A1, G0, G1, B0, B1 = (rng.standard_normal((n, n)) for _ in range(6))

    def at(t):
        A = (A0 + t * A1) + (A0 + t * A1).T
        if complex_a:
            G = (G0 + t * G1) - (G0 + t * G1).T
            A = A.astype(complex) - 1j * G
        B = (B0 + t * B1) @ (B0 + t * B1).T + n * np.eye(n)
        return jax.numpy.asarray(A), jax.numpy.asarray(B)

    return at


@pytest.mark.parametrize("complex_a", [False, True])
@pytest.mark.parametrize("top", [None, 3])
def test_eigh_pencil_values_and_derivatives(complex_a, top):
    """`eigh_pencil` against scipy's generalized eigh, and its perturbation-theory tangents
    (eigenvalues and the phase-free |Q_0j|^2, B-orthonormality kept) against central
    differences of the primal, with and without `top`."""
    from rotorjax.eigen import eigh_pencil

    at = _pencil_family(complex_a)
    A, B = at(0.3)
    mu, Q = eigh_pencil(A, B, top)
    ref = sl.eigh(np.asarray(A), np.asarray(B), eigvals_only=True)
    k = len(ref) if top is None else top
    np.testing.assert_allclose(np.asarray(mu), ref[len(ref) - k :], rtol=1e-12, atol=1e-12 * np.max(np.abs(ref)))
    np.testing.assert_allclose(np.conj(np.asarray(Q)).T @ np.asarray(B) @ np.asarray(Q), np.eye(k), atol=1e-12)

    def g(t):
        A, B = at(t)
        mu, Q = eigh_pencil(A, B, top)
        return mu, jax.numpy.abs(Q[0]) ** 2

    _, (dmu, dq) = jax.jvp(g, (0.3,), (1.0,))
    h = 1e-5
    (m1, q1), (m2, q2) = g(0.3 + h), g(0.3 - h)
    np.testing.assert_allclose(np.asarray(dmu), (np.asarray(m1) - np.asarray(m2)) / (2 * h), rtol=1e-7, atol=1e-8)
    np.testing.assert_allclose(np.asarray(dq), (np.asarray(q1) - np.asarray(q2)) / (2 * h), rtol=1e-6, atol=1e-8)


def test_rest_path_matches_the_hermitian_state_pencil_and_scipy():
    """An undamped anisotropic rotor at rest: `modes` solves the real pencil K q = w^2 M q
    (`solve_at_rest`) when the speed is a number; the traced speed takes the Hermitian state
    pencil. Frequencies agree to 1e-11, shapes by MAC, frequency derivatives to 1e-9, and both
    against scipy's symmetric-definite solve."""
    from rotorjax.model import replace_values

    r = replace_values(rj.examples.acww1000(), {"bearing.upper.kxx": 3e7, "bearing.lower.kyy": 2e8})
    assert r.structure == "hermitian"
    rest = rj.modes(r, 0.0, count=12, reduction="full")
    traced = jax.jit(lambda rr, s: rj.modes(rr, s, count=12, reduction="full"))(r, jax.numpy.asarray(0.0))
    np.testing.assert_allclose(np.asarray(rest.frequency_hz), np.asarray(traced.frequency_hz), rtol=1e-11)
    assert np.all(np.asarray(rest.whirl) == 0)
    a, b = np.asarray(rest.shape), np.asarray(traced.shape)
    mac = np.abs(np.sum(np.conj(a) * b, 1)) ** 2 / np.sum(np.abs(a) ** 2, 1) / np.sum(np.abs(b) ** 2, 1)
    assert mac.min() > 1 - 1e-9
    M, _, _, K = system(r, undamped_symmetric=True)
    ref = 1.0 / np.sqrt(sl.eigh(M, K, eigvals_only=True)[::-1][:12]) / (2 * np.pi)
    np.testing.assert_allclose(np.asarray(rest.frequency_hz), ref, rtol=1e-10)

    paths = ["bearing.upper.kxx", "disk.separator.Id", "shaft.0.od"]
    x0 = jax.numpy.array([3e7, 19.95, 0.07])
    f = lambda x, s: rj.modes(replace_values(r, dict(zip(paths, x))), s, count=8, reduction="full").frequency_hz
    J_rest = np.asarray(jax.jacfwd(f)(x0, 0.0))
    J_traced = np.asarray(jax.jit(jax.jacfwd(f))(x0, jax.numpy.asarray(0.0)))
    scale = np.max(np.abs(J_traced), axis=0)  # per parameter (units differ)
    np.testing.assert_allclose(J_rest / scale, J_traced / scale, rtol=1e-9, atol=1e-9)


def test_solver_paths_are_one_registry():
    """The solver paths are strategy objects in one registry (`SOLVER_PATHS`), one per model
    structure; the layers above ask the path object, never compare its name (checked on the
    source: no `solver == "..."` test outside `rotorjax/eigen.py`)."""
    import pathlib
    import re

    from rotorjax._errors import AnalysisError
    from rotorjax.eigen import SOLVER_PATHS, SolverPath, solver_path
    from rotorjax.model import STRUCTURES

    assert tuple(SOLVER_PATHS) == tuple(STRUCTURES)
    for name, path in SOLVER_PATHS.items():
        assert isinstance(path, SolverPath) and path.name == name and solver_path(name) is path
        assert path.critical_path in SOLVER_PATHS
    with pytest.raises(AnalysisError, match="solver: must be one of"):
        solver_path("sparse")
    root = pathlib.Path(rj.__file__).parent
    pattern = re.compile(r"""solver\s*[!=]=\s*["'](isotropic|hermitian|general)["']""")
    found = [
        f"{p.relative_to(root)}:{i + 1}"
        for p in root.rglob("*.py")
        if p.name != "eigen.py"
        for i, line in enumerate(p.read_text().splitlines())
        if pattern.search(line)
    ]
    assert not found, found
