"""Harmonic FE of a free-free steel cylinder against closed-form rod and Timoshenko-beam theory,
and the observed convergence under mesh refinement (verification ladder rung 1)."""
import numpy as np
import pytest
from scipy.linalg import expm
from scipy.optimize import brentq
from skfem import MeshQuad1

from fe_import.harmonic import assemble_harmonic_operators
from fe_import.meridian import STEEL, MeridianMesh
from fe_import.modes import solve_harmonic

L = 1.0  # m
A_RAD = 0.05  # m, L/d = 10
E, NU, RHO = STEEL.youngs_modulus_pa, STEEL.poisson_ratio, STEEL.density_kg_m3
G_SHEAR = E / (2 * (1 + NU))


def cylinder(nr, ny):
    m = MeshQuad1.init_tensor(np.linspace(0, A_RAD, nr + 1), np.linspace(-L / 2, L / 2, ny + 1))
    return MeridianMesh(mesh=m, material_index=np.zeros(m.t.shape[1], dtype=int), materials=(STEEL,))


def flexible_hz(nr, ny, n, k=6):
    ops = assemble_harmonic_operators(cylinder(nr, ny), with_prestress=False)
    w, _ = solve_harmonic(ops, n, k + 2)
    f = np.sqrt(np.abs(w)) / (2 * np.pi)
    return f[f > 1.0]


def torsion_exact(k):
    # u_theta = r cos(k pi y / L) solves 3-D elasticity exactly with free faces: f = k c_T / 2L
    return k / (2 * L) * np.sqrt(G_SHEAR / RHO)


def axial_love(k):
    # Rayleigh-Love rod (lateral inertia): omega = omega_0 / sqrt(1 + nu^2 (k pi / L)^2 J/A),
    # J/A = a^2 / 2; its error against Pochhammer-Chree is O((k pi a / L)^4 nu^4) ~ 1e-7 here
    w0 = k * np.pi / L * np.sqrt(E / RHO)
    return w0 / np.sqrt(1 + NU ** 2 * (k * np.pi / L) ** 2 * A_RAD ** 2 / 2) / (2 * np.pi)


def timoshenko_free_free(n_modes):
    """Free-free Timoshenko beam frequencies (Hz) from the 4x4 transfer matrix of
    EI psi'' + kGA (w' - psi) + rho I w^2 psi = 0, kGA (w'' - psi') + rho A w^2 w = 0,
    with M = EI psi' = 0 and Q = kGA (w' - psi) = 0 at both ends. Cowper's shear coefficient
    for a solid circle k = 6(1+nu)/(7+6nu)."""
    area = np.pi * A_RAD ** 2
    inertia = np.pi * A_RAD ** 4 / 4
    kap = 6 * (1 + NU) / (7 + 6 * NU)
    kGA = kap * G_SHEAR * area
    EI = E * inertia

    def det(f):
        om = 2 * np.pi * f
        # state s = (w, w', psi, psi')
        Am = np.array([[0, 1, 0, 0],
                       [-RHO * area * om ** 2 / kGA, 0, 0, 1],
                       [0, 0, 0, 1],
                       [0, -kGA / EI, kGA / EI - RHO * inertia * om ** 2 / EI, 0]])
        Tm = expm(Am * L)
        # at x = 0: psi' = 0, w' = psi -> s0 = a (1, 0, 0, 0) + b (0, 1, 1, 0)
        S0 = np.array([[1, 0], [0, 1], [0, 1], [0, 0]], dtype=float)
        sL = Tm @ S0
        B = np.array([sL[3], sL[1] - sL[2]])  # psi'(L), w'(L) - psi(L)
        return np.linalg.det(B)

    fs = np.linspace(5, 3000, 600)  # roots ~700 Hz apart: 5 Hz grid brackets each once
    d = np.array([det(f) for f in fs])
    roots = [brentq(det, fs[i], fs[i + 1]) for i in range(len(fs) - 1) if np.sign(d[i]) != np.sign(d[i + 1])]
    return np.array(roots[:n_modes])


def test_torsion_and_axial_against_rod_theory():
    f0 = flexible_hz(4, 40, 0, k=8)
    tors = np.array([torsion_exact(k) for k in (1, 2, 3)])
    ax = np.array([axial_love(k) for k in (1, 2)])
    # n = 0 spectrum contains both families: find the nearest FE frequency to each
    near = lambda f: f0[np.argmin(np.abs(f0 - f))]
    for ft in tors:
        # torsion is exact in 3-D: only the FE error remains (h = L/40, Q2: ~h^4 -> < 1e-5)
        assert near(ft) == pytest.approx(ft, rel=2e-5)
    for fa in ax:
        # Rayleigh-Love is accurate to ~1e-6 here; FE error < 1e-5 -> 1e-4 leaves margin for the
        # Poisson-ratio-dependent radial inertia terms Love's theory lumps
        assert near(fa) == pytest.approx(fa, rel=1e-4)


def test_bending_against_timoshenko():
    f1 = flexible_hz(4, 40, 1, k=4)
    ft = timoshenko_free_free(3)
    # Timoshenko theory (Cowper k) differs from 3-D elasticity by O((a/L)^2 x shear-coefficient
    # error) ~ 0.1-0.3 % for the first free-free modes at L/d = 10: 0.5 % tolerance
    np.testing.assert_allclose(f1[:3], ft, rtol=5e-3)
    # and they must agree better than Euler-Bernoulli, which ignores shear and rotary inertia
    beta = np.array([4.730041, 7.853205, 10.995608])
    feb = beta ** 2 / (2 * np.pi * L ** 2) * np.sqrt(E * np.pi * A_RAD ** 4 / 4 / (RHO * np.pi * A_RAD ** 2))
    assert np.all(np.abs(f1[:3] - ft) < np.abs(feb - ft))


def test_convergence_rate_torsion_and_bending():
    # Q2 elements: eigenvalue (and frequency) error ~ h^4 for smooth modes
    ft = torsion_exact(2)
    err = []
    for ny in (5, 10, 20):
        f0 = flexible_hz(2, ny, 0, k=6)
        err.append(abs(f0[np.argmin(np.abs(f0 - ft))] - ft) / ft)
    rates = np.log2(np.array(err[:-1]) / np.array(err[1:]))
    assert np.all(rates > 3.5), rates  # theory 4; 3.5 allows pre-asymptotic behaviour
    # bending (n = 1), first mode, against the finest mesh (Richardson-style observed rate)
    fb = [flexible_hz(nr, ny, 1, k=3)[0] for nr, ny in ((1, 5), (2, 10), (4, 20))]
    rate = np.log2(abs(fb[0] - fb[1]) / abs(fb[1] - fb[2]))
    assert rate > 3.0, (fb, rate)


def test_rigid_and_axis_conditions_give_exact_zero_modes():
    # n = 0: axial translation and spin; n = 1: translation and rotation: exactly two zero
    # eigenvalues each (|omega| < 1e-3 rad/s relative to omega_1 ~ 1e3); n = 2: none
    ops = assemble_harmonic_operators(cylinder(2, 10), with_prestress=False)
    for n, nz in ((0, 2), (1, 2), (2, 0)):
        w, _ = solve_harmonic(ops, n, 4)
        f = np.sqrt(np.abs(w)) / (2 * np.pi)
        assert np.sum(f < 1e-2) == nz, (n, f)
