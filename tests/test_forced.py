"""The forced-response kernel (`rotorjax.forced`): its node-by-node block solve against an
independent dense scipy solve of the same dynamic stiffness, with and without housings (and
the dense path of a model the block solve does not take), its factorisation, products and
w-derivatives, and gradients of a solve against central finite differences."""

from __future__ import annotations

import copy

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.linalg as sla
from test_machines import CASES

import rotorjax as rj
from rotorjax import forced

#: per frequency, the normwise backward error ||D Q - F|| / (||D||_2 ||Q||) of the kernel's
#: solve, D assembled independently: reached 2e-16 (scipy's own LU: 4e-17), a stable solve
BACKWARD = 1e-15
#: per frequency, ||Q - Q_scipy|| / ||Q_scipy|| over cond(D) eps (two backward-stable solves
#: differ by up to ~cond(D) eps): reached 0.03, at cond(D) 1e6 to 1.3e8 on these damped
#: models through their resonances (the largest difference 4.7e-10; 1e-12 off resonance)
FORWARD = 0.2
EPS = np.finfo(float).eps


def machine(name, edit=None):
    d = copy.deepcopy(CASES[name]["model"])
    if edit:
        edit(d)
    return rj.rotor_from_dict(d)


def _table_into_housing(d):
    """The housing case with a speed table on the bearing into the housing: not bordered."""
    b = d["bearing"][1]
    b.update(rpm=[0.0, 1500.0, 3000.0], kxx=[2e8, 2.3e8, 2.6e8], kyy=[2e8, 2.2e8, 2.4e8])


def dynamic_stiffness(rotor, w, spin):
    """D at every (w, spin), assembled by `rj.assemble` at the spin speed (tables there) in
    numpy: independent of the kernel's layouts."""
    out = []
    for k in range(len(w)):
        s = rj.assemble(rotor, spin[k] * 30.0 / np.pi)
        K, M, C, G = (np.asarray(x) for x in (s.K, s.M, s.C, s.G))
        out.append(K - w[k] ** 2 * M + 1j * w[k] * C + 1j * spin[k] * w[k] * G)
    return np.stack(out)


def scipy_reference(rotor, w, spin, F):
    """Q with D Q = F at every (w, spin) by scipy's pivoted dense LU."""
    return np.stack([sla.solve(D, f) for D, f in zip(dynamic_stiffness(rotor, w, spin), F)])


def loads(rotor, S, R=3, seed=0):
    rng = np.random.default_rng(seed)
    return rng.standard_normal((S, rotor.n_dof, R)) + 1j * rng.standard_normal((S, rotor.n_dof, R))


CASES_FORCED = {
    # no housings: anisotropic, cross-coupled, damped speed tables on both bearings
    "no housings": dict(rotor=lambda: machine("table_cross_coupled"), banded=True),
    # a bearing into a damped, cross-coupled housing (the border) and a speed table elsewhere
    "housing": dict(rotor=lambda: machine("housing"), banded=True),
    # the table on the bearing into the housing: the dense path
    "table into housing": dict(rotor=lambda: machine("housing", _table_into_housing), banded=False),
}


@pytest.mark.parametrize("name", list(CASES_FORCED))
def test_kernel_matches_dense_scipy_solve(name):
    case = CASES_FORCED[name]
    rotor = case["rotor"]()
    fs = forced.forced_system(rotor)
    assert fs.banded is case["banded"] and forced.is_bordered(rotor) is case["banded"]
    assert (rotor.n_housings > 0) is (name != "no housings")
    # through the first resonances (the models' first forward critical speeds lie near 40-70 rad/s)
    w = np.concatenate([np.linspace(2.0, 120.0, 24), np.linspace(150.0, 900.0, 8)])
    spin = 0.6 * w
    F = loads(rotor, len(w))
    Q = np.asarray(fs.operator(jnp.asarray(w), jnp.asarray(spin)).solve(jnp.asarray(F)))
    D = dynamic_stiffness(rotor, w, spin)
    ref = np.stack([sla.solve(d, f) for d, f in zip(D, F)])
    norm_D = np.linalg.norm(D, 2, axis=(1, 2))
    backward = np.linalg.norm(D @ Q - F, axis=(1, 2)) / (norm_D * np.linalg.norm(Q, axis=(1, 2)))
    forward = np.linalg.norm(Q - ref, axis=(1, 2)) / np.linalg.norm(ref, axis=(1, 2))
    assert np.max(backward) < BACKWARD, np.max(backward)
    assert np.max(forward / (np.linalg.cond(D) * EPS)) < FORWARD, np.max(forward / (np.linalg.cond(D) * EPS))


@pytest.mark.parametrize("name", list(CASES_FORCED))
def test_factor_matvec_and_derivative_agree(name):
    """`factor().solve` is the one-shot solve; `matvec` applies D; the jacfwd of an operator in w
    (what the run-up peak's Newton steps use, speed tables included) is its central difference."""
    rotor = CASES_FORCED[name]["rotor"]()
    fs = forced.forced_system(rotor)
    w = jnp.asarray([30.0, 61.0, 400.0])
    F = jnp.asarray(loads(rotor, 3, R=2, seed=1))
    op = fs.operator(w, w)
    Q = op.solve(F)
    np.testing.assert_allclose(op.factor().solve(F), Q, rtol=0, atol=1e-13 * float(jnp.max(jnp.abs(Q))))
    D = dynamic_stiffness(rotor, np.asarray(w), np.asarray(w))
    DQ = np.einsum("sij,sjr->sir", D, np.asarray(Q))
    scale = np.linalg.norm(D, 2, axis=(1, 2)) * np.linalg.norm(np.asarray(Q), axis=(1, 2))
    assert np.max(np.linalg.norm(np.asarray(op.matvec(Q)) - DQ, axis=(1, 2)) / scale) < 1e-15
    dD = jax.jacfwd(lambda w: fs.operator(w, w).matvec(Q[:1]))(w[:1])[..., 0]  # (1, N, R) d/dw
    h = 1e-3 * w[0]
    fd = (fs.operator(w[:1] + h, w[:1] + h).matvec(Q[:1]) - fs.operator(w[:1] - h, w[:1] - h).matvec(Q[:1])) / (2 * h)
    np.testing.assert_allclose(dD, fd, rtol=0, atol=1e-7 * float(jnp.max(jnp.abs(fd))))


def test_banded_and_dense_paths_agree_on_a_bordered_model():
    rotor = machine("housing")
    w = jnp.linspace(5.0, 600.0, 9)
    F = jnp.asarray(loads(rotor, 9, R=1, seed=2))
    Qb, Qd = (forced.solve(rotor, w, 0.7 * w, F, banded=b) for b in (True, False))
    np.testing.assert_allclose(Qb, Qd, rtol=0, atol=1e-10 * float(jnp.max(jnp.abs(Qd))))
    with pytest.raises(ValueError, match="is_bordered"):
        forced.forced_system(machine("housing", _table_into_housing), banded=True)


def test_public_analyses_use_the_kernel():
    """`unbalance_response` and `frf` on the housing model (block solve with a border) equal the
    scipy solve of their own dynamic stiffness."""
    rotor = machine("housing")
    rpm = np.linspace(100.0, 3000.0, 12)
    r = rj.unbalance_response(rotor, (1.2, 1e-3, 30.0), rpm)
    U = np.asarray(rj.analyses.unbalance_force(rotor, jnp.array([1.2]), jnp.array([1e-3]), jnp.array([30.0])))
    w = rpm * np.pi / 30.0
    ref = scipy_reference(rotor, w, w, (w**2)[:, None, None] * U[None, :, None])[..., 0]
    np.testing.assert_allclose(r.q, ref, rtol=0, atol=1e-10 * np.max(np.abs(ref)))
    hz = np.linspace(1.0, 80.0, 10)
    f = rj.frf(rotor, 1200.0, hz, inputs=[(1.2, "x")], outputs=[(0.45, "y"), (1.2, "x")])
    E = np.zeros((len(hz), rotor.n_dof, 1))
    E[:, 2 * int(np.argmin(np.abs(np.asarray(rotor.node_positions()) - 1.2))), 0] = 1.0
    Q = scipy_reference(rotor, 2 * np.pi * hz, np.full(hz.shape, 1200.0 * np.pi / 30.0), E)
    pos = np.asarray(rotor.node_positions())
    rows = [rotor.plane_size + 2 * int(np.argmin(np.abs(pos - 0.45))), 2 * int(np.argmin(np.abs(pos - 1.2)))]
    np.testing.assert_allclose(f.receptance, Q[:, rows, :], rtol=0, atol=1e-10 * np.max(np.abs(Q)))


def test_gradient_of_a_kernel_solve_matches_central_differences():
    """d/dp of the response amplitude and phase at the housing model's probes, through the block
    solve with its border and a speed table: reverse mode against central differences in the
    bearing into the housing, the housing's mass and damping, and the excitation frequency."""
    base = machine("housing")
    paths = {"bearing.lower.kxx": 2e8, "housing.lower_housing.mx": 80.0, "housing.lower_housing.cxx": 4000.0}
    F = jnp.asarray(loads(base, 1, R=1, seed=3))
    pos = np.asarray(base.node_positions())
    dofs = [2 * int(np.argmin(np.abs(pos - 0.45))), *forced.housing_order(base)[:1]]

    def out(x):
        rotor = rj.replace_values(base, dict(zip(paths, x[:3])))
        w = x[3:4]
        q = forced.solve(rotor, w, 0.8 * w, F)[0, dofs, 0]
        return jnp.concatenate([jnp.log(jnp.abs(q)), jnp.angle(q)])

    x0 = jnp.asarray([*paths.values(), 150.0])
    J = jax.jacrev(out)(x0)
    for j in range(x0.shape[0]):
        h = 1e-5 * x0[j]
        e = jnp.zeros_like(x0).at[j].set(h)
        fd = (out(x0 + e) - out(x0 - e)) / (2 * h)
        np.testing.assert_allclose(J[:, j], fd, rtol=1e-6, atol=1e-8 * float(jnp.max(jnp.abs(fd))))
