"""Analyses against closed forms and an independent dense reference: modes and critical speeds
of a spinning simply supported shaft, mesh convergence, Campbell tracking through crossings,
gradients against finite differences, jit and vmap."""

import tomllib

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from test_eigen import dense_modes, orbit_direction

import rotorjax as rj
from rotorjax.examples import EXAMPLES

RPM = np.pi / 30.0

# ============================================================================ closed form
# Uniform solid Rayleigh shaft, simply supported: u = sin(k z), k = n pi / L. In complex
# coordinates r = ux + i uy, r = R e^{i w t} with w > 0 forward (the orbit turns with the spin):
#     EI k^4 - (rho A + rho I k^2) w^2 + 2 rho I k^2 Omega w = 0,
# the gyroscopic term stiffens forward whirl. Critical speeds (w = +-Omega):
#     forward  Omega^2 = EI k^4 / (rho A - rho I k^2),  backward  Omega^2 = EI k^4 / (rho A + 3 rho I k^2).
E, RHO, LEN, D = 2.1e11, 7850.0, 1.0, 0.1
AREA, I2 = np.pi * D**2 / 4, np.pi * D**4 / 64
KB = 1e17  # N/m: a bearing constrains displacement only, i.e. simple support when rigid
HIGH_RPM = 60000.0  # ~5x the first critical speed: gyroscopic splitting ~3%


def whirl_closed_form(n, omega):
    """(forward, backward) whirl frequencies (rad/s) of mode n at spin omega (rad/s)."""
    k = n * np.pi / LEN
    a, b, c = RHO * AREA + RHO * I2 * k**2, 2 * RHO * I2 * k**2 * omega, E * I2 * k**4
    s = np.sqrt(b**2 + 4 * a * c)
    return (b + s) / (2 * a), (s - b) / (2 * a)


def critical_closed_form(n):
    k = n * np.pi / LEN
    return np.sqrt(E * I2 * k**4 / (RHO * AREA - RHO * I2 * k**2)), np.sqrt(
        E * I2 * k**4 / (RHO * AREA + 3 * RHO * I2 * k**2)
    )


def support_flexibility(n, kb):
    """First-order relative frequency drop from springs kb in series at both ends. The end
    reaction of a Rayleigh beam, R = EI k^3 - rho I w^2 k = EI k^3 (1 - beta) with
    beta = rho I k^2 / (rho A + rho I k^2), stores 2 R^2 / (2 kb) against the modal strain
    energy EI k^4 L / 4: d(w^2)/w^2 = -4 EI k^2 (1 - beta)^2 / (kb L), dw/w half that."""
    k = n * np.pi / LEN
    beta = RHO * I2 * k**2 / (RHO * AREA + RHO * I2 * k**2)
    return 2 * E * I2 * k**2 * (1 - beta) ** 2 / (kb * LEN)


def simply_supported(elements, kb=KB):
    return rj.rotor_from_dict(
        {
            "beam": "rayleigh",
            "material": {"steel": {"E": E, "rho": RHO, "nu": 0.3}},
            "shaft": [{"length": LEN, "od": D, "elements": elements}],
            "bearing": [{"at": 0.0, "kxx": kb, "kyy": kb}, {"at": LEN, "kxx": kb, "kyy": kb}],
        }
    )


def reference_pairs(rpm):
    """Closed-form (frequency rad/s, whirl) of the first three modes, ascending."""
    out = []
    for n in (1, 2, 3):
        f, b = whirl_closed_form(n, rpm * RPM)
        out += [(b, -1), (f, 1)]
    return sorted(out)


@pytest.fixture(scope="module")
def meshes():
    """Relative errors (count 6, at 0 and HIGH_RPM) of 20, 40 and 80 element meshes."""
    out = {}
    for ne in (20, 40, 80):
        rotor = simply_supported(ne)
        errs = []
        for rpm in (0.0, HIGH_RPM):
            m = rj.modes(rotor, rpm, count=6)
            ref = reference_pairs(rpm)
            w = np.asarray(m.frequency_hz) * 2 * np.pi
            errs.append((w - [r for r, _ in ref]) / [r for r, _ in ref])
            if rpm > 0:
                assert [int(x) for x in m.whirl] == [s for _, s in ref]
            else:
                assert np.all(np.asarray(m.whirl) == 0)
        out[ne] = np.array(errs)  # (2 speeds, 6 modes)
    return out


def test_simply_supported_shaft_matches_closed_form(meshes):
    # support flexibility of KB is negligible: <= 2e-9 relative for mode 3
    assert support_flexibility(3, KB) < 2e-9
    err = meshes[80]
    assert np.abs(err).max() < 1e-6, err  # measured 1.3e-7 (mode 3), 1.4e-9 (mode 1)
    # the fixture checked the labels at HIGH_RPM against the closed form (the higher of each
    # pair forward); the split there is far above the error, so the labels are unambiguous
    f, b = whirl_closed_form(1, HIGH_RPM * RPM)
    assert f / b - 1 > 1e4 * np.abs(err).max()


def test_support_flexibility_estimate_holds():
    """The bearing stiffness shifts frequencies by the first-order estimate (so KB's share of
    the error above is known, not assumed)."""
    soft, stiff = simply_supported(80, kb=1e15), simply_supported(80)
    d = (
        np.asarray(rj.modes(soft, 0.0, count=6).frequency_hz) / np.asarray(rj.modes(stiff, 0.0, count=6).frequency_hz)
        - 1
    )
    est = -np.array([support_flexibility(n, 1e15) - support_flexibility(n, KB) for n in (1, 1, 2, 2, 3, 3)])
    np.testing.assert_allclose(d, est, rtol=0.02)  # measured within 1.5%


def test_mesh_convergence_is_fourth_order(meshes):
    """Cubic Hermite elements: frequency error ~ h^4. The (known, tiny) support-flexibility
    share is removed first; observed orders for each refinement 20 -> 40 -> 80."""
    flex = -np.array([support_flexibility(n, KB) for n in (1, 1, 2, 2, 3, 3)])
    e = {ne: meshes[ne] - flex for ne in meshes}
    for coarse, fine in ((20, 40), (40, 80)):
        assert np.all(e[fine] > 0)  # consistent mass: frequencies converge from above
        order = np.log2(e[coarse] / e[fine])
        assert np.all(np.abs(order - 4.0) < 0.3), (coarse, fine, order)


def test_critical_speeds_match_closed_form():
    c = rj.critical_speeds(simply_supported(80), max_rpm=150000.0)
    got = c.listed()
    fwd = [r * RPM for r, w in got if w == "forward"][:3]
    bwd = [r * RPM for r, w in got if w == "backward"][:3]
    ref_f, ref_b = zip(*(critical_closed_form(n) for n in (1, 2, 3)))
    np.testing.assert_allclose(fwd, ref_f, rtol=1e-6)  # measured 1.3e-7 (third)
    np.testing.assert_allclose(bwd, ref_b, rtol=1e-6)
    assert len(got) == 6  # nothing else below 150000 rpm


# ============================================================================ ACWW, coarse mesh
def acww8(two_sections=False, **bearing):
    """The ACWW model with 8 elements (bearings and disks stay on nodes: 0.15 m spacing)."""
    d = tomllib.loads(EXAMPLES["acww1000"].read_text())
    sec = d["shaft"][0]
    if two_sections:
        d["shaft"] = [dict(sec, length=0.45, elements=3), dict(sec, length=0.75, elements=5)]
    else:
        sec["elements"] = 8
    for b in d["bearing"]:
        b.update(bearing)
    return rj.rotor_from_dict(d)


# ============================================================================ Campbell tracking
CAMPBELL_RPM = np.linspace(0.0, 7500.0, 16)


def reference_branches(rotor):
    """Per speed > 0: dense-reference frequencies (Hz) split by orbit direction, each sorted."""
    out = []
    for rpm in CAMPBELL_RPM[1:]:
        lam, V = dense_modes(rotor, rpm)
        d = np.array([orbit_direction(rotor, V[:, j]) for j in range(len(lam))])
        f = lam.imag / (2 * np.pi)
        assert np.all(d != 0)
        out.append({+1: np.sort(f[d > 0]), -1: np.sort(f[d < 0])})
    return out


@pytest.fixture(scope="module")
def campbell_models():
    iso = acww8()
    aniso = acww8(kyy=0.95e8)  # 5% anisotropy: the 2nd forward still crosses the 3rd backward
    return {"isotropic": (iso, reference_branches(iso)), "anisotropic": (aniso, reference_branches(aniso))}


@pytest.mark.parametrize(
    "model, solver",
    [("isotropic", "isotropic"), ("isotropic", "hermitian"), ("isotropic", "general"), ("anisotropic", "hermitian")],
)
def test_campbell_tracks_branches_through_crossings(campbell_models, model, solver):
    rotor, ref = campbell_models[model]
    c = rj.campbell(rotor, CAMPBELL_RPM, count=6, solver=solver)
    f, w = np.asarray(c.frequency_hz), np.asarray(c.whirl)
    assert f.shape == w.shape == (16, 6) and c.solver == solver
    # the crossing is real: sorting by frequency would swap branches 4 (forward) and 5 (backward)
    assert f[1, 3] < f[1, 4] and f[-1, 3] > f[-1, 4]
    np.testing.assert_array_equal(c.branch_whirl, [-1, 1, -1, 1, -1, 1])
    for j in range(6):
        label = int(c.branch_whirl[j])
        assert np.all(w[:, j] == label), j  # whirl label constant through the crossing
        # the branch IS one reference curve of its whirl direction at every speed
        idx = [int(np.argmin(np.abs(r[label] - f[i + 1, j]))) for i, r in enumerate(ref)]
        assert len(set(idx)) == 1, (j, idx)
        curve = np.array([r[label][idx[0]] for r in ref])
        np.testing.assert_allclose(f[1:, j], curve, rtol=1e-9)


# ============================================================================ gradients
# Central differences, 4-point stencil, relative step 1e-3: truncation ~ H^4 ~ 1e-12; the
# eigensolvers' ~1e-13 relative noise gives ~1e-10 of the output. (The 2-point stencil at 1e-4
# has the same truncation but 10x the noise: 2e-7 .. 6e-7 against these Jacobians.)
H = 1e-3


def central(fun, x, dx):
    """(8 (f(x+dx) - f(x-dx)) - (f(x+2dx) - f(x-2dx))) / 12 for a step dx of norm H."""
    f = lambda y: np.asarray(fun(y))
    return (8 * (f(x + dx) - f(x - dx)) - (f(x + 2 * dx) - f(x - 2 * dx))) / (12 * H)


def make_rotor(base, theta, linked):
    """Model with relative multipliers theta = [k_upper, Id, Ip, section-0 length]."""
    k = theta[0] * get(base, "bearing.upper.kxx")
    vals = {"bearing.upper.kxx": k}
    if linked:
        vals["bearing.upper.kyy"] = k  # the same object: an isotropic model stays isotropic
    vals.update(
        {
            "disk.separator.Id": theta[1] * get(base, "disk.separator.Id"),
            "disk.separator.Ip": theta[2] * get(base, "disk.separator.Ip"),
            "shaft.0.length": theta[3] * get(base, "shaft.0.length"),
        }
    )
    return rj.replace_values(base, vals)


def get(rotor, path):
    return float(rj.get_value(rotor, path))


def outputs(base, theta, linked):
    """Frequencies (Hz) at rest and at 3000 rpm, and the 4 lowest 1X critical speeds (rpm)."""
    r = make_rotor(base, theta, linked)
    f0 = rj.modes(r, 0.0, count=6).frequency_hz
    f1 = rj.modes(r, 3000.0, count=6).frequency_hz
    cr = rj.critical_speeds(r).rpm[:4]
    return jnp.concatenate([f0, f1, cr])


def fd_jacobian(fun, n):
    return np.stack([central(fun, np.ones(n), H * np.eye(n)[i]) for i in range(n)], axis=1)


def check_jacobian(J, Jfd, values):
    """Relative error per entry; entries smaller than 1e-3 of the output (per unit relative
    change of the parameter) are compared against that floor instead."""
    scale = np.maximum(np.abs(Jfd), 1e-3 * np.abs(values)[:, None])
    err = np.abs(J - Jfd) / scale
    assert np.all(np.isfinite(J))
    assert err.max() < 1e-6, (err.max(), np.unravel_index(err.argmax(), err.shape))
    return err.max()


@pytest.mark.parametrize("case", ["isotropic, linked kxx = kyy", "anisotropic, kxx alone"])
def test_gradients_match_finite_differences(case):
    linked = case.startswith("isotropic")
    base = acww8(two_sections=True) if linked else acww8(two_sections=True, kyy=0.5e8)
    assert base.structure == ("isotropic" if linked else "hermitian")
    fun = lambda th: outputs(base, th, linked)
    theta = jnp.ones(4)
    values = np.asarray(fun(theta))
    assert np.all(np.isfinite(values))
    J = np.asarray(jax.jacfwd(fun)(theta))
    check_jacobian(J, fd_jacobian(fun, 4), values)
    # every parameter matters somewhere (Ip only when spinning): the check is not vacuous
    assert np.all(np.abs(J).max(axis=0) > 1e-3 * np.abs(values).max())
    assert np.abs(J[:6, 2]).max() == 0.0  # Ip does nothing at rest
    # reverse mode agrees with forward mode (a scalar mixing frequencies and critical speeds)
    wts = np.linspace(1.0, 2.0, len(values)) / np.abs(values)
    g = np.asarray(jax.grad(lambda th: fun(th) @ wts)(theta))
    np.testing.assert_allclose(g, wts @ J, rtol=1e-10)


@pytest.mark.parametrize("path", ["hermitian", "general"])
def test_no_nan_gradient_at_degenerate_pairs_at_rest(path):
    """Isotropic model at rest solved by the eigenvector-based paths: each frequency is a
    degenerate pair; its derivative along isotropy-preserving changes is still exact."""
    base = acww8()
    f = lambda k: (
        rj.modes(make_rotor(base, jnp.stack([k, 1.0, 1.0, 1.0]), True), 0.0, count=6, solver=path).frequency_hz
    )
    J = np.asarray(jax.jacfwd(f)(1.0))
    Jfd = central(f, 1.0, H)
    assert np.all(np.isfinite(J))
    np.testing.assert_allclose(J, Jfd, rtol=1e-6)
    np.testing.assert_allclose(J[0::2], J[1::2], rtol=1e-9)  # the pair moves together


# ============================================================================ jit and vmap
def test_vmap_and_jit_over_models_and_speeds():
    base = acww8()
    ks = jnp.array([0.5e8, 1e8, 3e8])

    def model(k):
        return rj.replace_values(base, {"bearing.upper.kxx": k, "bearing.upper.kyy": k})

    loop = np.stack([np.asarray(rj.modes(model(float(k)), 3000.0).frequency_hz) for k in ks])
    batched = jax.jit(jax.vmap(lambda k: rj.modes(model(k), 3000.0).frequency_hz))(ks)
    np.testing.assert_allclose(batched, loop, rtol=1e-12)
    assert np.ptp(loop[:, 0]) > 0.1  # the batch really differs

    crit_loop = np.stack([np.asarray(rj.critical_speeds(model(float(k))).rpm[:4]) for k in ks])
    crit = jax.vmap(lambda k: rj.critical_speeds(model(k)).rpm[:4])(ks)
    np.testing.assert_allclose(crit, crit_loop, rtol=1e-12)

    rpms = jnp.array([0.0, 1800.0, 7000.0])
    by_speed = jax.vmap(lambda r: rj.modes(base, r).frequency_hz)(rpms)
    np.testing.assert_allclose(
        by_speed, np.stack([np.asarray(rj.modes(base, float(r)).frequency_hz) for r in rpms]), rtol=1e-12
    )

    grid = jnp.linspace(0.0, 3000.0, 4)
    camp = jax.vmap(lambda k: rj.campbell(model(k), grid, count=4).frequency_hz)(ks)
    camp_loop = np.stack([np.asarray(rj.campbell(model(float(k)), grid, count=4).frequency_hz) for k in ks])
    np.testing.assert_allclose(camp, camp_loop, rtol=1e-12)
    np.testing.assert_allclose(camp[:, -1, :], loop[:, :4], rtol=1e-12)  # Campbell point = modes
