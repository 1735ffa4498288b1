"""Elastomer mounts: a housing's hysteretic `loss_factor` (complex stiffness K (1 + i eta)).

Checked against what the implementation does not use:

* frequency domain: at each frequency w the loss factor is exactly a viscous damping eta K / w
  (the same dynamic stiffness), so the FRF, the unbalance response and identification's
  node-by-node solve of the mount model equal, frequency by frequency, those of viscous models
  that have no loss factor;
* modes: a stiff rotor on mounts (all strain energy in the mounts) has eigenvalues
  i w0 sqrt(1 + i eta) (closed form; w0 the undamped frequency), and a flexible machine's modes
  equal numpy's dense eigenvalues of the complex-stiffness state matrix, with the hysteretic
  stiffness formed as eta (K - K without the mount springs);
* the loss factor as a value path: gradients against central differences, a noise-free run-up
  fit that recovers it, and one-line errors for a bad value.
"""

from __future__ import annotations

import copy
import dataclasses
import json
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import rotorjax as rj
import rotorjax.identify as rid
from rotorjax import forced
from rotorjax.assembly import assemble
from rotorjax.ross_import import model_toml

ROOT = Path(__file__).resolve().parent.parent
MACHINE = json.loads((ROOT / "tests" / "data" / "ross_machines.json").read_text())["cases"]["housing"]["model"]
ETA = 0.15
K_TERMS = ("kxx", "kyy", "kxy", "kyx")
C_OF = {"kxx": "cxx", "kyy": "cyy", "kxy": "cxy", "kyx": "cyx"}


def machine(eta=ETA, *, constant=True, elements=8):
    """The housing machine of ross_machines.json (lower bearing on a housing, kxy on it), its
    upper bearing's table at 1000 rpm when `constant`, with the housing's loss factor `eta`."""
    m = copy.deepcopy(MACHINE)
    m["shaft"][0]["elements"] = elements
    m["housing"][0]["loss_factor"] = eta
    r = rj.rotor_from_dict(m, source="machine")
    if constant:
        r = r.replace(bearings=(r.bearings[0].at_speed(1000.0), *r.bearings[1:]))
    return r


def viscous_twin(rotor, w):
    """The rotor with the mount's loss factor replaced by the viscous damping eta K / w."""
    h = rotor.housings[0]
    extra = {C_OF[k]: getattr(h, C_OF[k]) + h.loss_factor * getattr(h, k) / w for k in K_TERMS}
    return rotor.replace(housings=(dataclasses.replace(h, loss_factor=0.0, **extra),))


def test_a_loss_factor_is_read_and_makes_the_model_damped():
    r = machine()
    assert r.housings[0].loss_factor == ETA and r.structure == "general"
    assert float(rj.get_value(r, "housing.lower_housing.loss_factor")) == ETA
    s = assemble(r)
    s0 = assemble(machine(0.0))
    assert s0.H is None and s.H is not None
    # eta times the mount's springs, nothing else: K with them minus K without them
    springs = rj.replace_values(machine(0.0), {f"housing.lower_housing.{k}": 0.0 for k in K_TERMS})
    np.testing.assert_allclose(s.H, ETA * (s0.K - assemble(springs).K), rtol=0, atol=1e-6)


def test_frequency_domain_equals_the_viscous_equivalent_at_each_frequency():
    """FRF (dense solve), unbalance response and identification's bordered node-by-node solve of
    the mount model against viscous twins with c + eta k / w, one frequency at a time (reached
    ~1e-15 relative: the same dynamic stiffness)."""
    rotor = machine()
    hz = np.array([3.0, 17.0, 41.0, 90.0])
    H = np.asarray(rj.frf(rotor, 1000.0, hz, inputs=[(1.2, "x")], outputs=[(0.15, "y"), (0.45, "x")]).receptance)
    rpm = np.array([400.0, 1300.0, 2600.0])
    U = [(1.2, 0.01, 30.0)]
    q = np.asarray(rj.unbalance_response(rotor, U, rpm).q)
    assert forced.is_bordered(rotor)
    w_id = 2 * np.pi * hz
    F = np.zeros((hz.size, rotor.n_dof, 1), complex)
    F[:, 2 * int(rotor.disks[1].node), 0] = 1.0
    Q = np.asarray(forced.solve(rotor, jnp.asarray(w_id), jnp.asarray(0.5 * w_id), jnp.asarray(F), banded=True))
    for i, f in enumerate(hz):
        w = 2 * np.pi * f
        twin = viscous_twin(rotor, w)
        ref = np.asarray(rj.frf(twin, 1000.0, [f], inputs=[(1.2, "x")], outputs=[(0.15, "y"), (0.45, "x")]).receptance)
        np.testing.assert_allclose(H[i], ref[0], rtol=1e-11)
        ref_q = np.asarray(
            forced.solve(twin, jnp.asarray([w]), jnp.asarray([0.5 * w]), jnp.asarray(F[i : i + 1]), banded=True)[0]
        )
        np.testing.assert_allclose(Q[i], ref_q, rtol=0, atol=1e-11 * np.max(np.abs(ref_q)))
    for i, r in enumerate(rpm):
        twin = viscous_twin(rotor, r * np.pi / 30.0)
        ref = np.asarray(rj.unbalance_response(twin, U, [r]).q)[0]
        np.testing.assert_allclose(q[i], ref, rtol=0, atol=1e-11 * np.max(np.abs(ref)))
    # and it is not a no-op: without the loss factor the receptance moves
    H0 = np.asarray(rj.frf(machine(0.0), 1000.0, hz, inputs=[(1.2, "x")], outputs=[(0.15, "y")]).receptance)
    assert np.max(np.abs(H0[:, 0, 0] / H[:, 0, 0] - 1)) > 1e-2


def stiff_rotor_on_mounts(eta):
    """A near-rigid shaft (E x 1e4) on rigid bearings in two housings on isotropic mounts: its
    lowest modes (bounce, rock in each plane) strain only the mounts."""
    d = {
        "name": "stiff on mounts",
        "beam": "rayleigh",
        "material": {"steel": {"E": 2.1e15, "rho": 7800.0, "nu": 0.3}},
        "shaft": [{"length": 1.0, "od": 0.1, "id": 0.0, "elements": 4, "material": "steel"}],
        "disk": [{"name": "d", "at": 0.5, "mass": 50.0, "Id": 2.0, "Ip": 3.0}],
        "housing": [
            {"name": "a", "mass": 5.0, "kxx": 2e5, "kyy": 2e5, "loss_factor": eta},
            {"name": "b", "mass": 5.0, "kxx": 3e5, "kyy": 3e5, "loss_factor": eta},
        ],
        "bearing": [
            {"name": "left", "at": 0.0, "kxx": 1e13, "kyy": 1e13, "housing": "a"},
            {"name": "right", "at": 1.0, "kxx": 1e13, "kyy": 1e13, "housing": "b"},
        ],
    }
    return rj.rotor_from_dict(d, source="stiff")


def test_modes_of_mounts_alone_match_the_closed_form():
    """All strain energy in the mounts: K + i H = (1 + i eta) K, so each eigenvalue is
    i w0 sqrt(1 + i eta): frequency w0 Re sqrt(1 + i eta), damping ratio sin(atan(eta) / 2)
    (0.0745 for eta = 0.15, not eta / 2 = 0.075 exactly). Reached 1e-7 (the shaft's own strain
    energy, 1e-7 of the mounts')."""
    f0 = np.asarray(rj.modes(stiff_rotor_on_mounts(0.0), 0.0, count=4).frequency_hz)
    m = rj.modes(stiff_rotor_on_mounts(ETA), 0.0, count=4)
    root = np.sqrt(1 + 1j * ETA)
    np.testing.assert_allclose(m.frequency_hz, f0 * root.real, rtol=1e-6)
    np.testing.assert_allclose(m.damping_ratio, np.sin(np.arctan(ETA) / 2), rtol=1e-6)


def test_modes_of_a_flexible_machine_match_a_dense_complex_eigensolution():
    """The housing machine at 1500 rpm (gyroscopic, damped, cross-coupled): rotorjax's modes
    (full model, and the default reduced sweep) against numpy's eigenvalues of the state matrix
    [[0, I], [-M^-1 (K + i H), -M^-1 (C + Omega G)]] with H = eta (K - K without the mount
    springs); its N eigenvalues of largest imaginary part are the physical ones."""
    rotor = machine()
    s = assemble(machine(0.0))
    springs = rj.replace_values(machine(0.0), {f"housing.lower_housing.{k}": 0.0 for k in K_TERMS})
    Hk = ETA * (np.asarray(s.K) - np.asarray(assemble(springs).K))
    M, K, C, G = (np.asarray(x) for x in (s.M, s.K, s.C, s.G))
    Om = 1500.0 * np.pi / 30.0
    N = M.shape[0]
    A = np.block([[np.zeros((N, N)), np.eye(N)], [-np.linalg.solve(M, K + 1j * Hk), -np.linalg.solve(M, C + Om * G)]])
    lam = np.linalg.eigvals(A)
    lam = lam[np.argsort(-lam.imag)][:N]
    lam = lam[np.argsort(lam.imag)][:6]
    for reduction in ("full", None):
        m = rj.modes(rotor, 1500.0, count=6, **({"reduction": reduction} if reduction else {}))
        tol = 1e-9 if reduction == "full" else 1e-5
        np.testing.assert_allclose(np.asarray(m.frequency_hz), lam.imag / (2 * np.pi), rtol=tol)
        np.testing.assert_allclose(np.asarray(m.damping_ratio), -lam.real / np.abs(lam), rtol=0, atol=tol)


def test_gradients_in_the_loss_factor_match_central_differences():
    rotor = machine()
    path = "housing.lower_housing.loss_factor"

    def zeta(v):
        return rj.modes(rj.replace_values(rotor, {path: v}), 1500.0, count=3, reduction="full").damping_ratio

    def frf_abs(v):
        r = rj.frf(
            rj.replace_values(rotor, {path: v}), 1000.0, [20.0, 45.0], inputs=[(1.2, "x")], outputs=[(0.15, "y")]
        )
        return jnp.abs(r.receptance[:, 0, 0])

    for fn in (zeta, frf_abs):
        g = np.asarray(jax.jacfwd(fn)(jnp.asarray(ETA)))
        h = 1e-3 * ETA
        d = lambda h, fn=fn: (np.asarray(fn(ETA + h)) - np.asarray(fn(ETA - h))) / (2 * h)
        fd = (4 * d(h / 2) - d(h)) / 3
        assert np.all(np.abs(g) > 0)
        np.testing.assert_allclose(g, fd, rtol=1e-6)


def test_a_runup_fit_recovers_the_loss_factor(tmp_path):
    """Noise-free velocity run-up curves (x, y at the lower bearing) of the mount machine with
    eta = 0.12: the fit from eta = 0.05 (and the mount stiffness kxx from 0.7x) recovers both
    to 1e-4 with default settings."""
    truth = {"housing.lower_housing.loss_factor": 0.12, "housing.lower_housing.kxx": 4e7}
    m = copy.deepcopy(MACHINE)
    m["shaft"][0]["elements"] = 8
    m["housing"][0]["loss_factor"] = 0.05
    m["housing"][0]["kxx"] = 2.8e7
    start = rj.rotor_from_dict(m, source="start")
    true_rotor = rj.replace_values(start, truth)
    rpm = np.arange(300.0, 3001.0, 30.0)
    r = rj.unbalance_response(true_rotor, [(1.2, 0.01, 40.0)], rpm)
    meas = []
    for d in "xy":
        amp, ph = (np.asarray(f(0.45, d, kind="velocity")) for f in (r.amplitude, r.phase_deg))
        np.savetxt(
            tmp_path / f"{d}.csv",
            np.column_stack([rpm, amp, ph]),
            delimiter=",",
            header="rpm,amplitude,phase_deg",
            comments="",
            fmt="%.17g",
        )
        meas.append(
            {
                "name": f"v{d}",
                "kind": "response_curve",
                "file": f"{d}.csv",
                "probe": 0.45,
                "direction": d,
                "quantity": "velocity",
                "sigma_rel": 0.02,
                "sigma_phase_deg": 2.0,
            }
        )
    (tmp_path / "rotor.toml").write_text(model_toml(m), encoding="utf-8")
    study = rid.study_from_dict(
        {
            "model": "rotor.toml",
            "unbalance": [{"name": "separator", "at": 1.2, "kg_m": 0.01, "phase_deg": 40.0}],
            "measurement": meas,
            "parameter": [
                {"path": "housing.lower_housing.loss_factor", "lower": 0.001, "upper": 1.0, "scale": "log"},
                {"path": "housing.lower_housing.kxx", "lower": 1e6, "upper": 1e9, "scale": "log"},
            ],
        },
        base=tmp_path,
    )
    res = rid.identify(study, quiet=True)
    got = {p.path: float(v) for p, v in zip(study.parameters, np.asarray(res.values))}
    for path, v in truth.items():
        assert abs(got[path] / v - 1) < 1e-4, (path, got[path])


@pytest.mark.parametrize(
    "value, message",
    [(-0.1, "housing[0].loss_factor: must be in [0, 2)"), (2.5, "housing[0].loss_factor: must be in [0, 2)")],
)
def test_a_bad_loss_factor_is_one_line(value, message):
    m = copy.deepcopy(MACHINE)
    m["housing"][0]["loss_factor"] = value
    with pytest.raises(rj.ModelError) as info:
        rj.rotor_from_dict(m, source="model")
    assert "\n" not in str(info.value) and message in str(info.value), str(info.value)
