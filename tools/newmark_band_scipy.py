#!/usr/bin/env python3
"""The time loop of a rocs run written with NumPy/SciPy, to compare the cost per step.

Needs python3 with numpy and scipy (`pip install numpy scipy`). Not used by the Rust code or
its tests. Usage: python3 tools/newmark_band_scipy.py [ELEMENTS_PER_SPAN] [STEPS]
(default 10 elements per span at Δt = 0.5 ms, the converged default; 8 = the paper's
discretisation, at Δt = 1 ms).

The same discretised model as rocs's reference case: 30 spans of 8 m, Euler-Bernoulli Hermite
beam elements (EI = 2.1e5 N m², ρA = 8.1 kg/m, consistent mass), a spring 8.45e4 N/m and mass
0.87 kg at each support, Rayleigh damping C = 0.0125 M + 1e-4 K, average-acceleration Newmark
at Δt = 0.5 ms (1 ms with 8 elements per span), and a 3-mass pantograph in penalty contact solved inside each step by
condensation, as rocs does. Per step: the predictor (two banded products), one banded Cholesky
solve of the rail (scipy.linalg.cho_solve_banded, factor computed once), the unit-load
response (a second solve: SciPy has no local solve), the contact force, and the update. It
prints the time per step and per run of 14 400 steps (120 km/h; 7 200 at 1 ms) so that it can be set beside
`cargo bench` (README, Performance).
"""
import sys
import time

import numpy as np
from scipy.linalg import cholesky_banded, cho_solve_banded
from scipy.sparse import csr_matrix

per = int(sys.argv[1]) if len(sys.argv) > 1 else 10
steps = int(sys.argv[2]) if len(sys.argv) > 2 else 4000
spans, L, EI, rhoA = 30, 8.0, 2.1e5, 8.1
ks, ms, alpha, beta = 8.45e4, 0.87, 0.0125, 1e-4
dt, v = 5e-4 if per != 8 else 1e-3, 120 / 3.6
n_el = spans * per
le = L / per
n = 2 * (n_el + 1)  # (w, θ) per node; half-bandwidth 3
K = np.zeros((n, n))
M = np.zeros((n, n))
k_e = EI / le**3 * np.array([[12, 6 * le, -12, 6 * le], [6 * le, 4 * le**2, -6 * le, 2 * le**2],
                             [-12, -6 * le, 12, -6 * le], [6 * le, 2 * le**2, -6 * le, 4 * le**2]])
m_e = rhoA * le / 420 * np.array([[156, 22 * le, 54, -13 * le], [22 * le, 4 * le**2, 13 * le, -3 * le**2],
                                   [54, 13 * le, 156, -22 * le], [-13 * le, -3 * le**2, -22 * le, 4 * le**2]])
for e in range(n_el):
    idx = slice(2 * e, 2 * e + 4)
    K[idx, idx] += k_e
    M[idx, idx] += m_e
for s in range(spans + 1):
    K[2 * s * per, 2 * s * per] += ks
    M[2 * s * per, 2 * s * per] += ms
C = alpha * M + beta * K
g, b = 0.5, 0.25
a0, a1, a2, a3, a4, a5 = 1 / (b * dt**2), g / (b * dt), 1 / (b * dt), 1 / (2 * b) - 1, g / b - 1, dt / 2 * (g / b - 2)
Kh = K + a0 * M + a1 * C
bw = 3
upper = np.zeros((bw + 1, n))
for d in range(bw + 1):
    upper[bw - d, d:] = np.diag(Kh, d)
factor = cholesky_banded(upper)
Ms, Cs = csr_matrix(M), csr_matrix(C)
gravity = -9.81 * (M @ np.tile([1.0, 0.0], n // 2))
F0, kc = 110.0, 5e4
standstill = gravity.copy()
standstill[0] += F0  # F0 up on the rail at x = 0, the node there
u = np.linalg.solve(K, standstill)
vel = np.zeros(n)
acc = np.zeros(n)
# Pantograph (3 masses) and contact, as rocs: f = max(0, (F0 + kc (z1* - w* + w0)) / (1 + kc (h + gc))).
mp = np.diag([10.31, 6.15, 15.3])
kk, cc = [53415.0, 6754.0, 40687.0], [29.6, 0.2, 1.14]
Kp = np.zeros((3, 3))
Cp = np.zeros((3, 3))
for i, (k, c) in enumerate(zip(kk, cc)):
    for mat, val in ((Kp, k), (Cp, c)):
        mat[i, i] += val
        if i + 1 < 3:
            mat[i + 1, i + 1] += val
            mat[i, i + 1] -= val
            mat[i + 1, i] -= val
Kph_inv = np.linalg.inv(Kp + a0 * mp + a1 * Cp)
h = Kph_inv[0, 0]
zp, vp, ap = np.zeros(3), np.zeros(3), np.zeros(3)
w0 = u[0]


def hermite(x):
    e = min(int(x / le), n_el - 1)
    xi = x / le - e
    N = np.array([1 - 3 * xi**2 + 2 * xi**3, le * (xi - 2 * xi**2 + xi**3), 3 * xi**2 - 2 * xi**3, le * (-xi**2 + xi**3)])
    return slice(2 * e, 2 * e + 4), N


start = time.perf_counter()
for step in range(1, steps + 1):
    x = v * step * dt
    rhs = gravity + Ms @ (a0 * u + a2 * vel + a3 * acc) + Cs @ (a1 * u + a4 * vel + a5 * acc)
    free = cho_solve_banded((factor, False), rhs)
    idx, N = hermite(x)
    unit = np.zeros(n)
    unit[idx] = N
    unit = cho_solve_banded((factor, False), unit)
    pan_rhs = np.array([F0, 0, 0]) + mp @ (a0 * zp + a2 * vp + a3 * ap) + Cp @ (a1 * zp + a4 * vp + a5 * ap)
    zfree = Kph_inv @ pan_rhs
    f = max(0.0, (F0 + kc * (zfree[0] - (N @ free[idx] - w0))) / (1 + kc * (h + N @ unit[idx])))
    new_u = free + f * unit
    new_z = zfree - f * Kph_inv[:, 0]
    for (dis, ve, ac, new) in ((u, vel, acc, new_u), (zp, vp, ap, new_z)):
        a_new = a0 * (new - dis) - a2 * ve - a3 * ac
        ve += dt * ((1 - g) * ac + g * a_new)
        ac[:] = a_new
        dis[:] = new
elapsed = time.perf_counter() - start
per_step = elapsed / steps
run_steps = int(240 / (v * dt))
print(f"SciPy/NumPy Newmark band loop: {n} unknowns, {per} elements per span, dt = {dt} s: "
      f"{per_step * 1e6:.1f} µs per step, {per_step * run_steps:.2f} s per run of {run_steps} steps "
      f"(last contact force {f:.2f} N)")
