"""The forced-response kernel (`rotorjax.forced`) against an independent dense scipy solve of the
assembled matrices (`rj.assemble` at the spin speed, K + i H written out here), on a bearing
model, a speed-table model, a housing model (extra DOFs, the border) and a loss-factor model;
its block path against its dense path; the speed derivatives of a synchronous solve; jit, vmap
and gradients through it against central finite differences."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.linalg as sla

import rotorjax as rj
from rotorjax import forced

CASES = json.loads((Path(__file__).parent / "data" / "ross_machines.json").read_text())["cases"]
#: per frequency, the normwise backward error ||D Q - F|| / (||D||_2 ||Q||) of the kernel's
#: solve, D assembled independently (a backward-stable solve: a few unit roundoffs)
BACKWARD = 1e-15
#: per frequency, ||Q - Q_scipy|| / ||Q_scipy|| over cond(D) eps: two backward-stable solves
#: differ by up to ~cond(D) eps
FORWARD = 0.2
#: away from the resonances (cond(D) < WELL; these unscaled D, metres against radians, have
#: cond(D) 7e5 at best) two solves agree per point to PATHS relative; through the resonances,
#: cond(D) up to 2e8, the bound is FORWARD (block against dense path reached 5e-13 to 6.5e-10,
#: 0.03 cond(D) eps)
PATHS = 1e-10
WELL = 1e7
#: roundoff of a solve in the gradient test's outputs (log-amplitudes and phases): a central
#: difference with step h carries ~ROUND / h of it
ROUND = 1e-11
EPS = np.finfo(float).eps


def assert_solves_agree(Q, ref, D):
    """Per point s: ||Q - ref|| / ||ref|| below FORWARD cond(D_s) eps (two backward-stable
    solves of D_s), and below PATHS where cond(D_s) < WELL; Q, ref (S, N[, R]), D (S, N, N)."""
    Q, ref = np.asarray(Q).reshape(len(D), D.shape[1], -1), np.asarray(ref).reshape(len(D), D.shape[1], -1)
    rel = np.linalg.norm(Q - ref, axis=(1, 2)) / np.linalg.norm(ref, axis=(1, 2))
    cond = np.linalg.cond(D)
    assert np.max(rel / (cond * EPS)) < FORWARD, np.max(rel / (cond * EPS))
    well = cond < WELL
    assert np.any(well) and np.max(rel[well]) < PATHS, np.max(rel[well])


def machine(name, edit=None):
    d = copy.deepcopy(CASES[name]["model"])
    if edit:
        edit(d)
    return rj.rotor_from_dict(d)


def constant(rotor, rpm=1000.0):
    """The rotor with every bearing's table at `rpm` (no speed-dependent supports left)."""
    return rotor.replace(bearings=tuple(b.at_speed(rpm) for b in rotor.bearings))


def _loss_factor(d):
    d["housing"][0]["loss_factor"] = 0.15


def _table_into_housing(d):
    """A speed table on the bearing into the housing: not bordered (the dense path)."""
    d["bearing"][1].update(rpm=[0.0, 1500.0, 3000.0], kxx=[2e8, 2.3e8, 2.6e8], kyy=[2e8, 2.2e8, 2.4e8])


MODELS = {
    # anisotropic, cross-coupled, damped bearings to the ground (block tridiagonal)
    "bearings": lambda: constant(machine("table_cross_coupled")),
    # the same with the speed tables on both bearings (blocks added per spin speed)
    "speed table": lambda: machine("table_cross_coupled"),
    # a bearing into a damped, cross-coupled housing (the border) and a speed table elsewhere
    "housing": lambda: machine("housing"),
    # the housing as an elastomer mount: hysteretic loss factor (K + i H)
    "loss factor": lambda: machine("housing", _loss_factor),
    # the table on the bearing into the housing: the dense path only
    "table into housing": lambda: machine("housing", _table_into_housing),
}
BORDERED = {"bearings": True, "speed table": True, "housing": True, "loss factor": True, "table into housing": False}


def dynamic_stiffness(rotor, w, spin):
    """D at every (w, spin) in numpy, from `rj.assemble` at the spin speed (the tables there):
    independent of the kernel's layouts and of `complex_stiffness`."""
    out = []
    for k in range(len(w)):
        s = rj.assemble(rotor, spin[k] * 30.0 / np.pi)
        K, M, C, G = (np.asarray(x) for x in (s.K, s.M, s.C, s.G))
        if s.H is not None:
            K = K + 1j * np.asarray(s.H)
        out.append(K - w[k] ** 2 * M + 1j * w[k] * C + 1j * spin[k] * w[k] * G)
    return np.stack(out)


def loads(rotor, S, R=3, seed=0):
    rng = np.random.default_rng(seed)
    return rng.standard_normal((S, rotor.n_dof, R)) + 1j * rng.standard_normal((S, rotor.n_dof, R))


#: through the first resonances (these models' first critical speeds lie near 40-70 rad/s)
W = np.concatenate([np.linspace(2.0, 120.0, 24), np.linspace(150.0, 900.0, 8)])


@pytest.mark.parametrize("name", list(MODELS))
def test_kernel_matches_dense_scipy_solve(name):
    rotor = MODELS[name]()
    assert forced.is_bordered(rotor) is BORDERED[name]
    assert rotor.speed_dependent is (name != "bearings")
    spin = 0.6 * W
    F = loads(rotor, len(W))
    D = dynamic_stiffness(rotor, W, spin)
    ref = np.stack([sla.solve(d, f) for d, f in zip(D, F)])
    norm_D = np.linalg.norm(D, 2, axis=(1, 2))
    cond = np.linalg.cond(D)
    for banded in (True, False) if BORDERED[name] else (False,):
        fs = forced.forced_system(rotor, banded=banded)
        assert fs.uses_banded(len(W)) is banded
        Q = np.asarray(fs.operator(jnp.asarray(W), jnp.asarray(spin)).solve(jnp.asarray(F)))
        backward = np.linalg.norm(D @ Q - F, axis=(1, 2)) / (norm_D * np.linalg.norm(Q, axis=(1, 2)))
        forward = np.linalg.norm(Q - ref, axis=(1, 2)) / np.linalg.norm(ref, axis=(1, 2))
        assert np.max(backward) < BACKWARD, (banded, np.max(backward))
        assert np.max(forward / (cond * EPS)) < FORWARD, (banded, np.max(forward / (cond * EPS)))


@pytest.mark.parametrize("name", [n for n in MODELS if BORDERED[n]])
def test_block_path_equals_dense_path(name):
    rotor = MODELS[name]()
    w = jnp.asarray(W)
    F = jnp.asarray(loads(rotor, len(W), R=2, seed=2))
    Qb, Qd = (np.asarray(forced.solve(rotor, w, 0.7 * w, F, banded=b)) for b in (True, False))
    assert_solves_agree(Qb, Qd, dynamic_stiffness(rotor, W, 0.7 * W))


def test_default_path_from_the_structure_and_the_points():
    """Node by node where the model is bordered and there is work to save (a grid of speeds on
    a model of `BANDED_MIN_NODES` nodes or more), dense at a single speed of a small model and
    wherever the structure does not allow the block path; forcing it there is an error."""
    fs = forced.forced_system(MODELS["housing"]())
    assert fs.n_nodes >= forced.BANDED_MIN_NODES and fs.n_nodes < forced.BANDED_MIN_NODES_ONE
    assert fs.uses_banded(forced.BANDED_MIN_POINTS) and not fs.uses_banded(1)
    assert isinstance(fs.operator(jnp.asarray(W), jnp.asarray(W)), forced.Banded)
    assert isinstance(fs.operator(jnp.asarray(W[:1]), jnp.asarray(W[:1])), forced.Dense)
    assert not forced.forced_system(MODELS["table into housing"]()).uses_banded(1000)
    with pytest.raises(ValueError, match="is_bordered"):
        forced.forced_system(MODELS["table into housing"](), banded=True)


@pytest.mark.parametrize("name", ["speed table", "loss factor", "table into housing"])
def test_factor_and_matvec(name):
    """`factor().solve` is the one-shot solve and `matvec` applies D (the independent D)."""
    rotor = MODELS[name]()
    w = jnp.asarray([30.0, 61.0, 400.0])
    F = jnp.asarray(loads(rotor, 3, R=2, seed=1))
    D = dynamic_stiffness(rotor, np.asarray(w), np.asarray(w))
    for banded in (True, False) if BORDERED[name] else (False,):
        op = forced.forced_system(rotor, banded=banded).operator(w, w)
        Q = op.solve(F)
        scale = float(jnp.max(jnp.abs(Q)))
        np.testing.assert_allclose(op.factor().solve(F), Q, rtol=0, atol=1e-12 * scale)
        DQ = np.einsum("sij,sjr->sir", D, np.asarray(Q))
        norm = np.linalg.norm(D, 2, axis=(1, 2)) * np.linalg.norm(np.asarray(Q), axis=(1, 2))
        assert np.max(np.linalg.norm(np.asarray(op.matvec(Q)) - DQ, axis=(1, 2)) / norm) < 1e-15


@pytest.mark.parametrize("name", ["bearings", "speed table", "loss factor"])
def test_synchronous_derivatives_match_central_differences(name):
    """Q' and Q'' of D(w, w) Q = w^2 U (closed-form D', D''; the tables' blocks by forward
    mode) against central differences of Q and Q' (h = 1e-5 w: truncation ~1e-10, roundoff
    ~1e-11 of |Q'|; reached 5e-6 relative through the resonance at 61 rad/s)."""
    rotor = MODELS[name]()
    U = jnp.asarray(loads(rotor, 1, R=1, seed=4)[0, :, 0])
    w = jnp.asarray([30.0, 61.0, 400.0])
    h = 1e-5 * w
    for banded in (True, False):
        fs = forced.forced_system(rotor, banded=banded)
        Q, Q1, Q2 = forced.synchronous_derivatives(fs, w, U)
        D = dynamic_stiffness(rotor, np.asarray(w), np.asarray(w))
        ref = np.stack([sla.solve(d, w[k] ** 2 * np.asarray(U)) for k, d in enumerate(D)])
        assert_solves_agree(Q, ref, D)
        (Qp, Q1p, _), (Qm, Q1m, _) = (forced.synchronous_derivatives(fs, w + s * h, U) for s in (1.0, -1.0))
        for got, fd in ((Q1, (Qp - Qm) / (2 * h[:, None])), (Q2, (Q1p - Q1m) / (2 * h[:, None]))):
            err = jnp.max(jnp.abs(got - fd), axis=1) / jnp.max(jnp.abs(got), axis=1)
            assert float(jnp.max(err)) < 5e-5, (banded, err)


def test_jit_vmap_and_gradient_through_the_block_path():
    """jit and vmap (over a model value) give the eager solve; jax.jacrev of the response's
    log-amplitude and phase at a shaft node and the housing, through the block solve with its
    border, a speed table and a loss factor, against central differences in the bearing into
    the housing, the housing's mass and loss factor, and the excitation frequency."""
    base = MODELS["loss factor"]()
    w = jnp.linspace(20.0, 400.0, 24)
    F = jnp.asarray(loads(base, 1, R=1, seed=3))
    Q = forced.solve(base, w, 0.8 * w, F)
    np.testing.assert_allclose(jax.jit(forced.solve)(base, w, 0.8 * w, F), Q, rtol=0, atol=1e-13 * jnp.max(jnp.abs(Q)))
    ks = jnp.asarray([1.5e8, 2e8, 3e8])
    at = lambda k: forced.solve(rj.replace_values(base, {"bearing.lower.kxx": k}), w, 0.8 * w, F)
    batched = jax.vmap(at)(ks)
    for i, k in enumerate(ks):
        np.testing.assert_allclose(batched[i], at(k), rtol=0, atol=1e-13 * float(jnp.max(jnp.abs(batched[i]))))

    paths = {"bearing.lower.kxx": 2e8, "housing.lower_housing.mx": 80.0, "housing.lower_housing.loss_factor": 0.15}
    pos = np.asarray(base.node_positions())
    dofs = [2 * int(np.argmin(np.abs(pos - 0.45))), int(forced.housing_order(base)[0])]

    def out(x):
        rotor = rj.replace_values(base, dict(zip(paths, x[:3])))
        ws = x[3] * jnp.linspace(0.8, 1.2, forced.BANDED_MIN_POINTS)  # enough points: the block path
        q = forced.solve(rotor, ws, 0.8 * ws, F)[:, dofs, 0]
        return jnp.concatenate([jnp.log(jnp.abs(q)), jnp.angle(q)], axis=None)

    assert forced.forced_system(base).uses_banded(forced.BANDED_MIN_POINTS)
    x0 = jnp.asarray([*paths.values(), 150.0])
    J = jax.jacrev(out)(x0)
    for j in range(x0.shape[0]):
        h = 1e-5 * x0[j]
        e = jnp.zeros_like(x0).at[j].set(h)
        fd = (out(x0 + e) - out(x0 - e)) / (2 * h)
        np.testing.assert_allclose(J[:, j], fd, rtol=1e-6, atol=ROUND / float(h))


def test_public_analyses_equal_the_scipy_solve():
    """`unbalance_response` and `frf` on the loss-factor housing model (block solve with a
    border: more than `BANDED_MIN_POINTS` points) equal the scipy solve of their own dynamic
    stiffness."""
    rotor = MODELS["loss factor"]()
    rpm = np.linspace(100.0, 3000.0, 40)
    r = rj.unbalance_response(rotor, (1.2, 1e-3, 30.0), rpm)
    U = np.asarray(rj.analyses.unbalance_force(rotor, jnp.array([1.2]), jnp.array([1e-3]), jnp.array([30.0])))
    w = rpm * np.pi / 30.0
    D = dynamic_stiffness(rotor, w, w)
    assert_solves_agree(r.q, np.stack([sla.solve(d, w[k] ** 2 * U) for k, d in enumerate(D)]), D)
    hz = np.linspace(1.0, 80.0, 30)
    f = rj.frf(rotor, 1200.0, hz, inputs=[(1.2, "x")], outputs=[(0.45, "y"), (1.2, "x")])
    pos = np.asarray(rotor.node_positions())
    node = lambda z: int(np.argmin(np.abs(pos - z)))
    D = dynamic_stiffness(rotor, 2 * np.pi * hz, np.full(hz.shape, 1200.0 * np.pi / 30.0))
    e = np.zeros(rotor.n_dof)
    e[2 * node(1.2)] = 1.0
    Q = np.stack([sla.solve(d, e) for d in D])
    rows = [rotor.plane_size + 2 * node(0.45), 2 * node(1.2)]
    rel = np.max(np.abs(np.asarray(f.receptance[..., 0]) - Q[:, rows]), axis=1) / np.max(np.abs(Q[:, rows]), axis=1)
    assert np.max(rel / (np.linalg.cond(D) * EPS)) < FORWARD
