#!/usr/bin/env python3
"""Reference solutions of AᵀP + PA − PBR⁻¹BᵀP + Q = 0 for tests/riccati.rs.

Independent of `solve_care` (sign function + Newton–Kleinman in f64): scipy's
`solve_continuous_are` (QZ on the extended pencil, which never inverts R), then Newton steps
in 40-digit arithmetic (mpmath) from scipy's P until the step is below 1e-30 relative. The
stored P is that extended-precision solution rounded to f64: the exact stabilizing solution
for the stored f64 data, whatever the conditioning of R. scipy's own distance from it is
stored too, to show what a good f64 solver reaches on each case.

Every matrix is stored row-major as the u64 bit patterns of its f64 entries, so that the data
the test reads are exactly the data solved here.

    python3 -m pip install numpy scipy mpmath
    python3 tests/data/care_reference.py tests/data/care_reference.json
"""
import json
import struct
import sys

import mpmath as mp
import numpy as np
from scipy.linalg import solve_continuous_are

mp.mp.dps = 40


def bits(m):
    return [struct.unpack("<Q", struct.pack("<d", float(x)))[0] for x in np.asarray(m).ravel()]


def random_system(rng):
    a = rng.standard_normal((12, 12)) * 0.5
    b = rng.standard_normal((12, 3))
    c = rng.standard_normal((12, 12))
    q = c.T @ c * 0.1 + np.eye(12) * 1e-3
    return a, b, (q + q.T) / 2


def to_mp(m):
    return mp.matrix(np.asarray(m).tolist())


def lyapunov_mp(acl, c):
    """X with AclᵀX + X·Acl = C, in the n²×n² Kronecker form, solved by mp LU."""
    n = acl.rows
    k = mp.zeros(n * n, n * n)
    for j in range(n):
        for i in range(n):
            for l in range(n):
                k[j * n + i, j * n + l] += acl[l, i]
                k[j * n + i, l * n + i] += acl[l, j]
    rhs = mp.matrix([c[i, j] for j in range(n) for i in range(n)])
    x = mp.lu_solve(k, rhs)
    out = mp.zeros(n, n)
    for j in range(n):
        for i in range(n):
            out[i, j] = x[j * n + i]
    return (out + out.T) / 2


def residual_mp(a, b, q, rinv, p):
    return a.T * p + p * a - p * b * rinv * b.T * p + q


def fro(m):
    return mp.sqrt(sum(m[i, j] ** 2 for i in range(m.rows) for j in range(m.cols)))


def refine(a, b, q, r, p0):
    """Newton on the CARE from p0: (A − BK)ᵀΔ + Δ(A − BK) = −Res(P), K = R⁻¹BᵀP."""
    a, b, q, r = to_mp(a), to_mp(b), to_mp(q), to_mp(r)
    rinv = mp.inverse(r)
    p = to_mp(p0)
    for step in range(12):
        res = residual_mp(a, b, q, rinv, p)
        acl = a - b * rinv * b.T * p
        delta = lyapunov_mp(acl, -res)
        p = p + delta
        change = fro(delta) / fro(p)
        if change < mp.mpf("1e-30"):
            break
    else:
        raise RuntimeError("Newton did not converge")
    res = residual_mp(a, b, q, rinv, p)
    acl = a - b * rinv * b.T * p
    # Stabilizing: every eigenvalue of the closed loop in the open left half plane.
    eig = np.linalg.eigvals(np.array(acl.tolist(), dtype=float))
    assert eig.real.max() < 0, eig.real.max()
    return np.array(p.tolist(), dtype=float), float(fro(res) / fro(p)), step + 1


def cases():
    rng = np.random.default_rng(1968)
    for k in range(3):
        a, b, q = random_system(rng)
        rr = rng.standard_normal((3, 3))
        yield f"random {k}", a, b, q, rr @ rr.T + np.eye(3)
    a, b, q = random_system(rng)
    yield "R = 1e-6 I", a, b, q, np.eye(3) * 1e-6
    for cond in [1e8, 1e10]:
        for k in range(3):
            a, b, q = random_system(rng)
            yield f"cond(R) = {cond:.0e}, diagonal {k}", a, b, q, np.diag(
                [1.0, cond ** -0.5, 1.0 / cond]
            )
    # Badly conditioned and not diagonal: R = U diag(1, 1e-5, 1e-10) Uᵀ, U a random rotation.
    for k in range(2):
        a, b, q = random_system(rng)
        u, _ = np.linalg.qr(rng.standard_normal((3, 3)))
        r = u @ np.diag([1.0, 1e-5, 1e-10]) @ u.T
        yield f"cond(R) = 1e10, rotated {k}", a, b, q, (r + r.T) / 2
    # An unstable mode (λ = 0.5), decoupled from the others' dynamics, that the inputs reach
    # only through a coupling ε.
    for eps in [1e-3, 1e-4]:
        a, b, q = random_system(rng)
        a[0, :] = 0.0
        a[0, 0] = 0.5
        b[0, :] *= eps
        yield f"coupling {eps:.0e}", a, b, q, np.eye(3)


def main(path):
    out = []
    for label, a, b, q, r in cases():
        p_scipy = solve_continuous_are(a, b, q, r)
        p, rel_res, steps = refine(a, b, q, r, p_scipy)
        scipy_diff = float(np.linalg.norm(p_scipy - p) / np.linalg.norm(p))
        print(
            f"{label:32s} cond(R) {np.linalg.cond(r):8.1e}  scipy vs 40-digit {scipy_diff:8.1e}"
            f"  Newton steps {steps}  40-digit residual {rel_res:8.1e}"
        )
        out.append(
            {
                "label": label,
                "n": 12,
                "m": 3,
                "a": bits(a),
                "b": bits(b),
                "q": bits(q),
                "r": bits(r),
                "p": bits(p),
                "scipy_relative_difference": scipy_diff,
            }
        )
    with open(path, "w") as f:
        json.dump(out, f)
        f.write("\n")


if __name__ == "__main__":
    main(sys.argv[1])
