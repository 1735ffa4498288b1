"""Reduced-order models (`rotorjax.reduction`) against the full model and an independent dense
reference: Campbell diagrams, modes and critical speeds within the requested tolerance on the
three solver paths, honest error estimates, convergence in the basis size, jit, bad input.

Reference: the inverse state-space form mu = 1 / lambda, (mu^2 K + mu D + M) x = 0, built with
numpy from `rotorjax.assembly.assemble` and solved by `scipy.linalg.eigvals` (balanced geev),
nothing from `rotorjax.eigen` or `rotorjax.reduction`. The lowest modes are its largest
eigenvalues, so their relative accuracy does not depend on the mesh (two time scalings agree
to 5e-15 on these models). Against it the full rotorjax model itself is accurate to 1e-11 on
the 24-element ACWW model and, on the 96-element one, to 6e-10 (isotropic, Hermitian) and
5e-9 (general path): the general first-order solver loses eps cond(K) on finer meshes.
"""

import functools
import tomllib

import jax
import numpy as np
import pytest
import scipy.linalg as sl

import rotorjax as rj
from rotorjax.assembly import assemble
from rotorjax.examples import EXAMPLES

RPM = np.linspace(0.0, 10000.0, 21)
SUPPORTS = {
    "isotropic": {},
    "hermitian": {"kyy": 0.7e8},  # 30 % anisotropic bearings
    "general": {"kyy": 0.7e8, "cxx": 2e3, "cyy": 3e3, "kxy": 1e7, "kyx": -1e7},  # damped, cross-coupled
}
#: accuracy of the full rotorjax model against the reference (measured, see the module doc)
FULL_ACCURACY = {24: 1e-10, 96: 1e-8}


def acww(elements, **bearing):
    """The ACWW model with `elements` equal elements (24: the example itself)."""
    d = tomllib.loads(EXAMPLES["acww1000"].read_text())
    d["shaft"][0]["elements"] = elements
    for b in d["bearing"]:
        b.update(bearing)
    return rj.rotor_from_dict(d)


@functools.cache
def model(elements, support):
    r = acww(elements, **SUPPORTS[support])
    assert r.structure == support
    return r


@functools.cache
def reference(elements, support, rpm):
    return reference_hz(model(elements, support), rpm)


def reference_hz(rotor, rpm):
    """All damped natural frequencies (Hz, ascending) of the inverse state-space form."""
    s = assemble(rotor)
    M, C, G, K = (np.asarray(a) for a in (s.M, s.C, s.G, s.K))
    N = M.shape[0]
    A = np.block(
        [[np.zeros((N, N)), np.eye(N)], [-np.linalg.solve(K, M), -np.linalg.solve(K, C + rpm * np.pi / 30 * G)]]
    )
    lam = 1.0 / sl.eigvals(A)
    return np.sort(lam.imag[lam.imag > 0]) / (2 * np.pi)


RPM_96 = np.array([0.0, 3000.0, 5000.0])  # 96 elements: few speeds (the full solves cost)


def grid(elements):
    return RPM if elements == 24 else RPM_96


@functools.cache
def full_campbell(elements, support):
    c = rj.campbell(model(elements, support), grid(elements), count=6, reduction="full")
    assert c.method == "full" and float(c.error_estimate) == 0.0
    return c


@functools.cache
def full_critical(elements, support):
    k = rj.critical_speeds(model(elements, support), reduction="full")
    assert k.method == "full" and float(k.error_estimate) == 0.0
    return k


@functools.cache
def full_modes(support):
    m = rj.modes(model(24, support), 3000.0, count=6, reduction="full")
    assert m.method == "full" and float(m.error_estimate) == 0.0
    return m


def rel(a, b):
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape and np.all(np.isfinite(a)) and np.all(np.isfinite(b))
    return float(np.max(np.abs(a - b) / np.abs(b)))


def nearest_rel(f, ref):
    """Max over f of the relative distance to the nearest reference frequency."""
    f = np.ravel(np.asarray(f))
    return float(np.max(np.min(np.abs(f[:, None] - ref[None, :]), axis=1) / f))


def check_honest(estimate, true, tol, floor=0.0, factor=4.0):
    """The estimate admits no more than `tol` and is within `factor` of the error it estimates
    (measured: within 2.2x on every Campbell diagram and set of modes here), or, when it is
    pessimistic, no more than `floor`: the noise of the comparison basis's own solve (the
    general first-order path reaches ~1e-10 relative on the 24-element model, so a (12, 12)
    basis 1e-10 from the full model is estimated at 9.6e-10 against (24, 24))."""
    assert true <= tol, (true, tol)
    assert estimate <= tol, (estimate, tol)
    assert true / factor <= estimate <= max(factor * true, floor), (estimate, true)


# ============================================================================ against full
TOLERANCES = (1e-6, 1e-9)
#: the general path's own noise (~1e-10 at 24 elements) leaves no basis certified at 1e-9
#: (the full model is used there); 1e-8 reduces, to (12, 12). At 96 elements the full general
#: solver is only good to 5e-9: there the general path is checked at 1e-6 only
GENERAL_TOLERANCES = (1e-6, 1e-8)
#: noise floor of the general path's estimate (its (24, 24) comparison basis, measured 9.6e-10)
GENERAL_ESTIMATE_FLOOR = 2e-9


@pytest.mark.parametrize(
    "elements, support", [(24, "isotropic"), (24, "hermitian"), (24, "general"), (96, "isotropic"), (96, "general")]
)
def test_reduced_campbell_agrees_with_full_model(elements, support):
    """Campbell, "auto" (the ACWW model, 100 DOFs, is reduced), at the default tolerance 1e-6
    and at 1e-9 (general path: 1e-8), always reduced: whirl labels identical, frequencies within
    the tolerance of the full model, the estimate honest (measured true errors 3e-12 .. 1e-10,
    estimates within 2.2x of them; the general path's at 1e-8, 9.6e-10 for a true 9.9e-11, is
    its comparison basis's noise). The full general solver at 96 elements is only accurate to
    5e-9: below that the reduced general model is judged by the reference at its speeds."""
    r, rpm = model(elements, support), grid(elements)
    fc = full_campbell(elements, support)
    if elements == 96:  # the floor the full model itself reaches (RPM_96[1] = 3000 rpm)
        err_full = nearest_rel(fc.frequency_hz[1], reference(96, support, 3000.0)[:20])
        assert err_full <= FULL_ACCURACY[96] and (support == "general" or err_full < 1e-9), err_full
    floor = FULL_ACCURACY[elements] if support == "general" else 0.0
    tols = TOLERANCES if support != "general" else GENERAL_TOLERANCES if elements == 24 else GENERAL_TOLERANCES[:1]
    for tol in tols:
        c = rj.campbell(r, rpm, count=6, tolerance=tol)
        # every path really reduces (the general path at 1e-9 would fall back to the full model)
        assert c.method.startswith("reduced(m=") and c.solver == fc.solver == support, c.method
        np.testing.assert_array_equal(c.whirl, fc.whirl)
        np.testing.assert_array_equal(c.branch_whirl, fc.branch_whirl)
        true = rel(c.frequency_hz, fc.frequency_hz)
        if floor > tol:
            assert true <= floor, true
            true = max(
                nearest_rel(c.frequency_hz[i], reference(elements, support, rpm[i])[:20]) for i in range(len(rpm))
            )
        print(elements, support, tol, c.method, float(c.error_estimate), true)
        check_honest(float(c.error_estimate), true, tol, floor=GENERAL_ESTIMATE_FLOOR if support == "general" else 0.0)


@pytest.mark.parametrize("elements, support", [(24, "isotropic"), (96, "hermitian")])
def test_reduced_critical_speeds_agree_with_full_model(elements, support):
    """Critical speeds (reduced on request; "auto" solves these sizes in full): the 6 lowest
    within the tolerance, same whirl (measured 1.5e-11 .. 3.4e-10, estimates within 6x). The
    general model's critical speeds are those of its undamped symmetric-stiffness (Hermitian)
    model: the same path as the Hermitian case."""
    r = model(elements, support)
    fk = full_critical(elements, support)
    for tol in TOLERANCES:
        k = rj.critical_speeds(r, reduction="reduced", tolerance=tol)
        assert k.method.startswith("reduced(m=") and k.solver == fk.solver, k.method
        np.testing.assert_array_equal(k.whirl[:6], fk.whirl[:6])
        print(elements, support, tol, k.method, float(k.error_estimate), rel(k.rpm[:6], fk.rpm[:6]))
        # at 96 elements the full model's own error (~3e-10) is most of "true": 5.5x measured
        check_honest(float(k.error_estimate), rel(k.rpm[:6], fk.rpm[:6]), tol, factor=8.0 if elements == 96 else 4.0)


@pytest.mark.parametrize("support", ["general"])  # isotropic: test_error_decreases_with_basis_size
def test_reduced_modes_agree_with_full_model(support):
    r = model(24, support)
    fm = full_modes(support)
    for tol in TOLERANCES:
        m = rj.modes(r, 3000.0, count=6, reduction="reduced", tolerance=tol)
        assert m.method.startswith("reduced(m=") and m.solver == fm.solver, m.method
        np.testing.assert_array_equal(m.whirl, fm.whirl)
        true = rel(m.frequency_hz, fm.frequency_hz)
        np.testing.assert_allclose(m.damping_ratio, fm.damping_ratio, rtol=1e-6, atol=1e-12)
        print(support, tol, m.method, float(m.error_estimate), true)
        check_honest(float(m.error_estimate), true, tol, floor=1e-9)


# ============================================================================ convergence
def test_error_decreases_with_basis_size():
    """Isotropic ACWW model at 3000 rpm: the error falls monotonically with the basis size m
    (measured 0.17, 1.3e-6, 1.1e-11 for m = 2, 4, 6), down to the full model's accuracy."""
    r = model(24, "isotropic")
    ref = full_modes("isotropic").frequency_hz
    errs = []
    for m in (2, 4, 6):
        f = jax.jit(lambda rot, m=m: rj.modes(rot, 3000.0, count=6, reduction=m).frequency_hz)(r)
        errs.append(rel(f, ref))
    assert errs[0] > 1e-2 and 1e-8 < errs[1] < 1e-4 and errs[2] < 1e-10, errs
    # the estimate (basis m against 2m) of an unconverged basis follows the true error
    est = float(rj.modes(r, 3000.0, count=6, reduction=4).error_estimate)
    assert errs[1] / 100 <= est <= 100 * errs[1], (est, errs[1])


# ============================================================================ method, jit, errors
def test_full_reduction_reports_full():
    r = model(24, "isotropic")
    for res in (
        rj.campbell(r, RPM, reduction="full"),
        rj.modes(r, 3000.0, reduction="full"),
        rj.critical_speeds(r, reduction="full"),
    ):
        assert res.method == "full" and float(res.error_estimate) == 0.0
    # "auto" solves the single-speed analyses of small models (< 600 DOFs) in full, and
    # Campbell diagrams from 64 DOFs reduced
    assert rj.modes(r, 3000.0).method == "full"
    assert rj.critical_speeds(r).method == "full"
    # 6 branches come from 3 plane modes: 5 rest modes and the corrections of the lowest 3
    assert rj.campbell(r, RPM).method == "reduced(m=5,q=3)"
    assert rj.campbell(model(8, "isotropic"), RPM).method == "full"  # 36 DOFs


def test_fixed_basis_size_under_jit():
    r = model(24, "isotropic")
    eager = rj.campbell(r, RPM, count=6, reduction=6)
    assert eager.method == "reduced(m=6)" and 0 < float(eager.error_estimate) < 1e-9
    jitted = jax.jit(lambda rot: rj.campbell(rot, RPM, count=6, reduction=6))(r)
    assert jitted.method == "reduced(m=6)" and np.isnan(float(jitted.error_estimate))  # no estimate under tracing
    np.testing.assert_allclose(jitted.frequency_hz, eager.frequency_hz, rtol=1e-12)
    np.testing.assert_array_equal(jitted.whirl, eager.whirl)
    pair = rj.campbell(r, RPM, count=6, reduction=(5, 3))
    assert pair.method == "reduced(m=5,q=3)" and 0 < float(pair.error_estimate) < 1e-6
    assert rj.campbell(r, RPM, count=6, reduction=(4, 4)).method == "reduced(m=4)"

    # traced model values: a jitted function of a bearing stiffness, against the full model
    k0 = float(rj.get_value(r, "bearing.lower.kxx"))

    def f(k, reduction):
        rot = rj.replace_values(r, {"bearing.lower.kxx": k, "bearing.lower.kyy": k})
        return rj.modes(rot, 3000.0, count=6, reduction=reduction).frequency_hz

    red = jax.jit(lambda k: f(k, 6))(1.5 * k0)
    np.testing.assert_allclose(red, f(1.5 * k0, "full"), rtol=1e-9)
    assert rel(red, f(k0, "full")) > 1e-3  # the traced value really changed the model
    crit = jax.jit(lambda rot: rj.critical_speeds(rot, reduction=6).rpm[:6])(r)
    np.testing.assert_allclose(crit, full_critical(24, "isotropic").rpm[:6], rtol=1e-9)


@pytest.mark.parametrize("support", ["isotropic", "hermitian", "general"])
def test_frozen_basis(support):
    """A `FrozenBasis` built from the model reproduces the rebuilt basis of the same size on
    that model (measured 2-4e-12); on a changed model it is the projection on the old basis
    (the lower bearing twice as stiff: 1e-3 to 2e-7 from the full model, worse without the
    attachment modes of the Hermitian path), and its derivative is that of the frozen
    projection: equal to a central difference of the same call (measured 8e-9), not to the
    full model's."""
    from rotorjax.reduction import FrozenBasis, frozen_basis

    r = model(24, support)
    W = frozen_basis(r, r.structure, 6)
    assert isinstance(W, FrozenBasis) and W.size == 6 and W.solver == support
    frozen = rj.modes(r, 3000.0, count=6, reduction=W)
    assert frozen.method == "frozen" and np.isnan(float(frozen.error_estimate))
    assert rel(frozen.frequency_hz, rj.modes(r, 3000.0, count=6, reduction=6).frequency_hz) < 1e-10
    np.testing.assert_array_equal(frozen.whirl, full_modes(support).whirl)
    k0 = float(rj.get_value(r, "bearing.lower.kxx"))
    anisotropy = 1.0 if support == "isotropic" else 0.7

    def f(k, reduction):
        rot = rj.replace_values(r, {"bearing.lower.kxx": k, "bearing.lower.kyy": anisotropy * k})
        return rj.modes(rot, 3000.0, count=6, reduction=reduction).frequency_hz

    moved = rel(f(2 * k0, W), f(2 * k0, "full"))
    assert 1e-9 < moved < 3e-3, moved  # really frozen, and still a good basis
    # the same basis under vmap over speeds
    per_speed = jax.vmap(lambda s: rj.modes(r, s, count=6, reduction=W).frequency_hz)(np.array([0.0, 3000.0]))
    np.testing.assert_allclose(per_speed[1], frozen.frequency_hz, rtol=1e-12)
    if support == "isotropic":
        return  # a traced stiffness takes the Hermitian path: the basis does not fit (below)
    J = jax.jacfwd(lambda k: f(k, W))(2 * k0)
    h = 1e-4 * 2 * k0
    fd = (f(2 * k0 + h, W) - f(2 * k0 - h, W)) / (2 * h)
    assert float(np.max(np.abs(J - fd)) / np.max(np.abs(fd))) < 1e-6


def test_frozen_basis_bad_input():
    from rotorjax.reduction import FrozenBasis, frozen_basis

    r = model(24, "isotropic")
    W = frozen_basis(r, "isotropic", 3)
    with pytest.raises(
        rj.AnalysisError,
        match=r"^reduction: the frozen basis gives 12 modes on the isotropic path, fewer than count=14$",
    ):
        rj.modes(r, 100.0, count=14, reduction=W)
    with pytest.raises(
        rj.AnalysisError, match=r"^reduction: a frozen basis of shape \(7, 6\) does not fit this model \(50 rows"
    ):
        rj.modes(r, 100.0, reduction=FrozenBasis(np.zeros((7, 6)), 3, "isotropic"))
    aniso = model(24, "hermitian")
    with pytest.raises(
        rj.AnalysisError,
        match=r"^reduction: the frozen basis was built for the isotropic path; this model takes the hermitian path$",
    ):
        rj.modes(aniso, 100.0, reduction=W)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"reduction": 0}, "reduction: basis size must be 1..25, got 0"),
        ({"reduction": -2}, "reduction: basis size must be 1..25, got -2"),
        ({"reduction": 26}, "reduction: basis size must be 1..25, got 26"),
        (
            {"reduction": True},
            "reduction: must be 'auto', 'full', 'reduced', a basis size m or a pair (m, q), got True",
        ),
        ({"reduction": 6.0}, "reduction: must be 'auto', 'full', 'reduced', a basis size m or a pair (m, q), got 6.0"),
        (
            {"reduction": "fast"},
            "reduction: must be 'auto', 'full', 'reduced', a basis size m or a pair (m, q), got 'fast'",
        ),
        (
            {"reduction": 1, "count": 6},
            "reduction: basis size 1 gives 4 modes on the isotropic path, fewer than count=6",
        ),
        ({"reduction": (3, 4)}, "reduction: basis (m, q) needs 1 <= q <= m and m + q <= 50, got (3, 4)"),
        ({"reduction": (30, 21)}, "reduction: basis (m, q) needs 1 <= q <= m and m + q <= 50, got (30, 21)"),
        (
            {"reduction": (2, 1), "count": 7},
            "reduction: basis size (2, 1) gives 6 modes on the isotropic path, fewer than count=7",
        ),
        (
            {"reduction": (2, 1.0)},
            "reduction: must be 'auto', 'full', 'reduced', a basis size m or a pair (m, q), got (2, 1.0)",
        ),
        ({"tolerance": 0.0}, "tolerance: must be a number > 0, got 0.0"),
        ({"tolerance": -1e-6, "reduction": "full"}, "tolerance: must be a number > 0, got -1e-06"),
        ({"tolerance": float("nan")}, "tolerance: must be a number > 0, got nan"),
        ({"tolerance": "1e-6"}, "tolerance: must be a number > 0, got '1e-6'"),
    ],
)
def test_bad_reduction_arguments(kwargs, match):
    r = model(24, "isotropic")
    for call in (lambda: rj.campbell(r, RPM[:3], **kwargs), lambda: rj.modes(r, 100.0, **kwargs)):
        with pytest.raises(rj.AnalysisError) as e:
            call()
        assert "\n" not in str(e.value) and str(e.value).startswith(match), str(e.value)


def test_bad_reduction_arguments_other_paths():
    with pytest.raises(
        rj.AnalysisError,
        match=r"^reduction: no reduced basis reaches tolerance 1e-16 \(best estimate [0-9.e-]+\); use the full model$",
    ):
        rj.campbell(model(24, "isotropic"), RPM, reduction="reduced", tolerance=1e-16)
    r = model(24, "hermitian")
    with pytest.raises(rj.AnalysisError, match="basis size 2 gives 4 modes on the hermitian path, fewer than count=6"):
        rj.modes(r, 0.0, count=6, reduction=2)
    with pytest.raises(rj.AnalysisError, match=r"basis size must be 1\.\.50, got 51"):
        rj.critical_speeds(r, reduction=51)
    g = model(24, "general")  # 2 bearing nodes x (x, y) attachment modes: m = 1 gives 2 + 4 modes
    assert jax.jit(lambda rot: rj.modes(rot, 0.0, count=6, reduction=1).frequency_hz)(g).shape == (6,)
    with pytest.raises(rj.AnalysisError, match="basis size 1 gives 6 modes on the general path, fewer than count=7"):
        rj.modes(g, 0.0, count=7, reduction=1)
    with pytest.raises(rj.AnalysisError, match="'reduced' needs concrete model values"):
        jax.jit(lambda rot: rj.campbell(rot, RPM[:3], reduction="reduced").frequency_hz)(r)


def test_basis_name_round_trip():
    from rotorjax.reduction import basis_name, basis_of_method, basis_spec

    for m in (1, 6, (5, 3), (12, 12)):
        assert basis_spec(basis_of_method(basis_name(m))) == basis_spec(m)
    assert basis_name((6, 6)) == "reduced(m=6)" and basis_of_method("full") is None


# a stepped hollow shaft with a heavy overhung disk at z = 0: its 6th branch (a forward mode,
# 258 Hz at 5000 rpm) climbs above another mode (136 Hz), so at high speed it is not among the
# 6 lowest frequencies. Found by a random-model sweep: an estimate on the lowest frequencies
# at the check speeds passed basis (5, 3) at 5.6e-7 while that branch was 1.0e-5 off.
CLIMBING = {
    "name": "climbing branch",
    "beam": "rayleigh",
    "material": {"steel": {"E": 2.1e11, "rho": 7850.0, "nu": 0.3}},
    "shaft": [
        {
            "length": 0.6366987191167848,
            "od": 0.13990054738239147,
            "id": 0.041970164214717436,
            "material": "steel",
            "elements": 8,
        },
        {
            "length": 0.6288663099899514,
            "od": 0.06611651696161419,
            "id": 0.019834955088484256,
            "material": "steel",
            "elements": 6,
        },
        {
            "length": 0.6471224376219644,
            "od": 0.04464342685433686,
            "id": 0.013393028056301057,
            "material": "steel",
            "elements": 12,
        },
    ],
    "disk": [
        {"name": "d0", "at": 0.0, "mass": 148.7899015499504, "Id": 9.585164741238701, "Ip": 26.646340167339176},
        {
            "name": "d1",
            "at": 1.0559429257767523,
            "mass": 61.16236162871151,
            "Id": 1.3399933009762584,
            "Ip": 5.8929560928445195,
        },
    ],
    "bearing": [
        {"name": "b0", "at": 0.6366987191167848, "kxx": 215307578.30737484, "kyy": 215307578.30737484},
        {"name": "b1", "at": 1.8587605969268703, "kxx": 14556802.02087493, "kyy": 14556802.02087493},
    ],
}


def test_estimate_follows_the_tracked_branches():
    r = rj.rotor_from_dict(CLIMBING)
    rpm = np.linspace(0.0, 5000.0, 101)
    full = rj.campbell(r, rpm, count=6, reduction="full")
    f = np.asarray(full.frequency_hz)
    assert f[-1, 5] > 250.0 and np.sum(f[-1, :5] < 140.0) == 5  # branch 6 has climbed
    c = rj.campbell(r, rpm, count=6)
    true = float(np.max(np.abs(np.asarray(c.frequency_hz) - f) / f))
    print(c.method, float(c.error_estimate), true)
    assert c.method != "reduced(m=5,q=3)"  # (5, 3) is 1.0e-5 off on branch 6
    check_honest(float(c.error_estimate), true, 1e-6)
    fixed = rj.campbell(r, rpm, count=6, reduction=(5, 3))  # the estimate sees that branch
    true53 = float(np.max(np.abs(np.asarray(fixed.frequency_hz) - f) / f))
    assert true53 > 1e-6 and true53 / 10 <= float(fixed.error_estimate) <= 10 * true53, (
        float(fixed.error_estimate),
        true53,
    )


def _random_rotor(rng, kind):
    """A random supported rotor: 1-3 shaft sections (solid or hollow), 1-3 disks on nodes (ends
    or inside), two or three bearings on nodes; `kind` sets the solver path."""
    secs, z = [], 0.0
    for _ in range(rng.integers(1, 4)):
        L, od = rng.uniform(0.2, 0.8), rng.uniform(0.04, 0.15)
        secs.append(
            {
                "length": L,
                "od": od,
                "id": float(rng.choice([0.0, 0.3 * od])),
                "material": "steel",
                "elements": int(rng.integers(6, 16)),
            }
        )
        z += L
    nodes = np.concatenate(
        [[0.0]]
        + [
            sum(s["length"] for s in secs[:i]) + s["length"] * np.arange(1, s["elements"] + 1) / s["elements"]
            for i, s in enumerate(secs)
        ]
    )
    snap = lambda x: float(nodes[np.argmin(np.abs(nodes - x))])
    disks = []
    for j in range(rng.integers(1, 4)):
        m, rad = rng.uniform(5, 300), rng.uniform(0.1, 0.6)
        at = snap(float(rng.choice([0.0, z, z * rng.uniform(0.2, 0.8)])))
        disks.append(
            {
                "name": f"d{j}",
                "at": at,
                "mass": m,
                "Id": m * rad**2 / 4 * rng.uniform(0.5, 2),
                "Ip": m * rad**2 / 2 * rng.uniform(0.5, 2),
            }
        )
    at = sorted({snap(x) for x in rng.uniform(0, z, 2)} | ({snap(z)} if rng.random() < 0.3 else set()))
    if len(at) < 2:
        at = [0.0, snap(z)]
    bearings = []
    for j, a in enumerate(at):
        k = 10 ** rng.uniform(6.5, 9)
        b = {"name": f"b{j}", "at": a, "kxx": k, "kyy": k if kind == "isotropic" else k * rng.uniform(0.5, 2)}
        if kind == "general":
            b.update(cxx=rng.uniform(100, 5000), cyy=rng.uniform(100, 5000), kxy=0.1 * k, kyx=-0.1 * k)
        bearings.append(b)
    return {
        "name": f"random {kind}",
        "beam": str(rng.choice(["rayleigh", "timoshenko"])),
        "material": {"steel": {"E": 2.1e11, "rho": 7850.0, "nu": 0.3}},
        "shaft": secs,
        "disk": disks,
        "bearing": bearings,
    }


@pytest.mark.parametrize("seed", [3, 4])
def test_random_rotors_meet_the_default_tolerance(seed):
    """Models nobody tuned for: "auto" Campbell diagrams are within 1e-6 of the full model on
    every tracked branch with identical whirl labels, and the estimate is within 10x of the
    true error (a sweep of 60 such models: all within 1e-6, estimates within 4x)."""
    rng = np.random.default_rng(seed)
    for kind in ("isotropic", "hermitian", "general"):
        r = rj.rotor_from_dict(_random_rotor(rng, kind))
        rpm = np.linspace(0.0, float(rng.choice([5000.0, 10000.0, 20000.0])), 61)
        c = rj.campbell(r, rpm, count=6)
        f = rj.campbell(r, rpm, count=6, reduction="full")
        np.testing.assert_array_equal(c.whirl, f.whirl)
        true = float(
            np.max(np.abs(np.asarray(c.frequency_hz) - np.asarray(f.frequency_hz)) / np.asarray(f.frequency_hz))
        )
        est = float(c.error_estimate)
        print(kind, r.n_dof, c.method, est, true)
        assert true <= 1e-6, (kind, c.method, true)
        if c.method != "full":
            assert est <= 1e-6 and true <= max(10 * est, 1e-10), (kind, c.method, est, true)
