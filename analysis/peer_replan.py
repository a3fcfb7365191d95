#!/usr/bin/env python3
"""An independent solve of captured replan problems, to tell a planner failure from a target out
of reach.

Reads the JSON lines of `cargo run --release --example capture_replans` and solves each chosen
problem again by another transcription and another solver: the same 12-state model (eqs. 1-2 of
the paper, the six coefficient factors of eq. 12, the three moments as controls), collocated
on a Legendre-Gauss mesh of S segments x N nodes and solved by CasADi + IPOPT (exact sparse
derivatives), warm-started from the problem's own guess. The cost is the same J_GPM2 (squared
miss in km^2) plus a small moment regularization (the mean squared moment over the nodes,
relative to its bound: it only picks among plans of equal miss); the terminal speed and flight-path angle,
the flow-angle, rate and moment bounds are hard; the path limits (logarithmic, less the
margins) are elastic inside the recovery window and hard after it (an exact penalty).

The optimum of J_GPM2 is the nearest reachable plan: a miss of metres means the target is
reachable and a replan that stalled on it is the planner's failure; a miss of kilometres means
the target is out of reach from that state with those factors and limits.

    python3 -m venv V && V/bin/pip install casadi numpy
    V/bin/python analysis/peer_replan.py FILE.jsonl --run 53 --replan 1
    V/bin/python analysis/peer_replan.py FILE.jsonl --all --heat-margin 0 --q-margin 0

Prints one JSON object per problem: IPOPT's status, the miss, the final altitude, longitude and
latitude, the largest path excess after the recovery window (% over the margined limit) and
inside it.
"""
import argparse
import json
import math
import sys
import time

import casadi as ca
import numpy as np

DEG = math.pi / 180
HEATING_K_Q = 9.4369e-5  # Q = K_Q sqrt(rho) V^3.15, W/m^2 (docs/vehicle.md)


def lg_points(n):
    """Legendre-Gauss nodes and weights on [-1, 1], and the differentiation matrix of the
    Lagrange basis on the segment start plus the nodes (n x (n + 1))."""
    tau, w = np.polynomial.legendre.leggauss(n)
    pts = np.concatenate(([-1.0], tau))
    bary = np.array([1.0 / np.prod([pts[j] - pts[k] for k in range(n + 1) if k != j]) for j in range(n + 1)])
    d = np.zeros((n, n + 1))
    for i in range(n):
        row = i + 1
        for j in range(n + 1):
            if j != row:
                d[i, j] = (bary[j] / bary[row]) / (tau[i] - pts[j])
        d[i, row] = -sum(d[i, j] for j in range(n + 1) if j != row)
    return tau, w, d


class Model:
    """The 12-state right-hand side in nondimensional units (R0, sqrt(g0 R0), sqrt(R0/g0))."""

    def __init__(self, problem, heat_margin, q_margin):
        v = problem["vehicle"]
        self.eta, self.aero, earth, self.limits = problem["eta"], v["aero"], v["earth"], v["limits"]
        self.r0 = earth["radius_m"]
        g0 = earth["mu_m3_s2"] / self.r0**2
        self.vs, self.ts = math.sqrt(g0 * self.r0), math.sqrt(self.r0 / g0)
        self.omega = earth["omega_rad_s"] * self.ts
        self.mass, self.s_ref, self.g0 = v["mass_kg"], v["s_ref_m2"], g0
        self.rho0, self.hs = v["atmosphere"]["rho0_kg_m3"], v["atmosphere"]["scale_height_m"]
        self.inertia = (v["ixx_kg_m2"], v["iyy_kg_m2"], v["izz_kg_m2"])
        self.moment_scale = self.mass * g0 * self.r0
        lim = self.limits
        self.heat_max = lim["heat_rate_max_w_m2"] * (1 - heat_margin)
        self.q_max = lim["dynamic_pressure_max_pa"] * (1 - q_margin)
        self.n_max = lim["load_factor_max"]

    def nondimensional(self, x):
        return [x[0] / self.r0, x[1], x[2], x[3] / self.vs] + list(x[4:9]) + [w * self.ts for w in x[9:12]]

    def rhs(self, x, u):
        """F(x, u) and the three path quantities' logarithms less their margined limits."""
        r, th, ph, v, ga, ps, al, be, si, wx, wy, wz = [x[i] for i in range(12)]
        e, a = self.eta, self.aero
        vd = v * self.vs
        rho = self.rho0 * ca.exp(-(r * self.r0 - self.r0) / self.hs)
        q = 0.5 * rho * vd**2
        cl = e["l0"] * a["cl0"] + e["l1"] * a["cl1_per_rad"] * al + e["l2"] * a["cl2"] * ca.exp(a["cl3_s_per_m"] * vd)
        cd = e["d0"] * a["cd0"] + e["d1"] * a["cd1_per_rad2"] * al**2 + e["d2"] * a["cd2"] * ca.exp(a["cd3_s_per_m"] * vd)
        lift = q * self.s_ref * cl / self.mass / self.g0
        drag = q * self.s_ref * cd / self.mass / self.g0
        g, w = 1 / r**2, self.omega
        dr = v * ca.sin(ga)
        dth = v * ca.cos(ga) * ca.sin(ps) / (r * ca.cos(ph))
        dph = v * ca.cos(ga) * ca.cos(ps) / r
        dv = -drag - g * ca.sin(ga) + w**2 * r * ca.cos(ph) * (ca.sin(ga) * ca.cos(ph) - ca.cos(ga) * ca.sin(ph) * ca.cos(ps))
        dga = (lift * ca.cos(si) + (v**2 / r - g) * ca.cos(ga) + 2 * w * v * ca.cos(ph) * ca.sin(ps)
               + w**2 * r * ca.cos(ph) * (ca.cos(ga) * ca.cos(ph) + ca.sin(ga) * ca.cos(ps) * ca.sin(ph))) / v
        dps = (lift * ca.sin(si) / ca.cos(ga) + v**2 / r * ca.cos(ga) * ca.sin(ps) * ca.tan(ph)
               - 2 * w * v * (ca.tan(ga) * ca.cos(ps) * ca.cos(ph) - ca.sin(ph))
               + w**2 * r / ca.cos(ga) * ca.sin(ph) * ca.cos(ph) * ca.sin(ps)) / v
        dal = wy - ca.tan(be) * (wx * ca.cos(al) + wz * ca.sin(al)) + (g * ca.cos(ga) * ca.cos(si) - lift) / (v * ca.cos(be))
        dbe = wx * ca.sin(al) - wz * ca.cos(al) + g * ca.cos(ga) * ca.sin(si) / v
        dsi = ((wx * ca.cos(al) + wz * ca.sin(al)) / ca.cos(be)
               + (-g * ca.cos(ga) * ca.cos(si) * ca.tan(be) + lift * (ca.tan(ga) * ca.sin(si) + ca.tan(be))) / v)
        ixx, iyy, izz = self.inertia
        t2, ts, ms = self.ts**2, self.ts, self.moment_scale
        dwx = (u[0] * ms - (izz - iyy) * (wy / ts) * (wz / ts)) / ixx * t2
        dwy = (u[1] * ms - (ixx - izz) * (wx / ts) * (wz / ts)) / iyy * t2
        dwz = (u[2] * ms - (iyy - ixx) * (wx / ts) * (wy / ts)) / izz * t2
        heat = HEATING_K_Q * ca.sqrt(rho) * vd**3.15
        load = ca.sqrt(lift**2 + drag**2)
        path = [ca.log(heat / self.heat_max), ca.log(q / self.q_max), ca.log(load / self.n_max)]
        return ca.vertcat(dr, dth, dph, dv, dga, dps, dal, dbe, dsi, dwx, dwy, dwz), path


def solve(record, segments, nodes, heat_margin, q_margin, recovery_s, recovery_weight, moment_weight,
          eta=None, speed_mps=None):
    p = dict(record["problem"])
    if eta is not None:
        p["eta"] = {**p["eta"], **eta}
    if speed_mps is not None:
        p["terminal"] = {**p["terminal"], "speed_mps": speed_mps}
    m = Model(p, heat_margin, q_margin)
    lim = m.limits
    tau, wq, dmat = lg_points(nodes)
    acc = lim["angular_accel_max_deg_s2"]
    u_max = [m.inertia[j] * acc[j] * DEG / m.moment_scale for j in range(3)]
    w_max = [r * DEG * m.ts for r in lim["body_rate_max_deg_s"]]
    t0 = p["t0_s"]
    guess = p["guess"]
    g_t = np.array(guess["times_s"]) - t0
    g_x = np.array([m.nondimensional(x) for x in guess["states"]]).T
    duration_guess = g_t[-1]

    opti = ca.Opti()
    tf = opti.variable()
    starts = [opti.variable(12) for _ in range(segments + 1)]
    opti.subject_to(starts[0] == m.nondimensional(p["x0"]))
    states, controls, fractions, slacks = [], [], [], []
    for k in range(segments):
        xk, uk = opti.variable(12, nodes), opti.variable(3, nodes)
        half = tf / segments / 2
        support = ca.horzcat(starts[k], xk)
        quadrature = 0
        for i in range(nodes):
            f, path = m.rhs(xk[:, i], uk[:, i])
            opti.subject_to(ca.mtimes(support, dmat[i, :].reshape((nodes + 1, 1))) == half * f)
            quadrature = quadrature + wq[i] * f
            s = (k + (tau[i] + 1) / 2) / segments
            fractions.append(s)
            slack = opti.variable(3)
            opti.subject_to(slack >= 0)
            for c in range(3):
                opti.subject_to(path[c] <= slack[c])
            slacks.append((s * duration_guess < recovery_s, slack))
        opti.subject_to(starts[k + 1] == starts[k] + half * quadrature)
        for j in range(3):
            opti.subject_to(opti.bounded(-u_max[j], uk[j, :], u_max[j]))
            opti.subject_to(opti.bounded(-w_max[j], xk[9 + j, :], w_max[j]))
        opti.subject_to(opti.bounded(lim["alpha_min_deg"] * DEG, xk[6, :], lim["alpha_max_deg"] * DEG))
        opti.subject_to(opti.bounded(-lim["beta_max_deg"] * DEG, xk[7, :], lim["beta_max_deg"] * DEG))
        opti.subject_to(opti.bounded(-lim["bank_max_deg"] * DEG, xk[8, :], lim["bank_max_deg"] * DEG))
        states.append(xk)
        controls.append(uk)
    xf = starts[-1]
    term = p["terminal"]
    opti.subject_to(xf[3] == term["speed_mps"] / m.vs)
    opti.subject_to(xf[4] == term["flight_path_deg"] * DEG)
    cost = p["cost"]
    r_t, lon_t, lat_t = (m.r0 + cost["altitude_m"]) / m.r0, cost["longitude_deg"] * DEG, cost["latitude_deg"] * DEG
    miss_sq_km2 = (((xf[0] - r_t) * m.r0) ** 2 + ((xf[1] - lon_t) * m.r0 * math.cos(lat_t)) ** 2
                   + ((xf[2] - lat_t) * m.r0) ** 2) / 1e6
    effort = sum(ca.sumsqr(u / np.array(u_max).reshape(3, 1)) for u in controls) / (segments * nodes)
    # Elastic inside the recovery window at the planner's price, an exact penalty after it.
    excess = sum((recovery_weight if early else 1e4) * ca.sum1(sl) for early, sl in slacks)
    opti.minimize(miss_sq_km2 + moment_weight * effort + excess)
    lo, hi = p["final_time_s"]
    opti.subject_to(opti.bounded((lo - t0) / m.ts, tf, (hi - t0) / m.ts))
    at = lambda s: [float(np.interp(s * duration_guess, g_t, g_x[j])) for j in range(12)]
    for k in range(segments):
        for i in range(nodes):
            opti.set_initial(states[k][:, i], at(fractions[k * nodes + i]))
    for k in range(segments + 1):
        opti.set_initial(starts[k], at(k / segments))
    opti.set_initial(tf, duration_guess / m.ts)
    opti.solver("ipopt", {"print_time": False}, {"max_iter": 3000, "print_level": 0, "tol": 1e-7, "sb": "yes"})
    started = time.perf_counter()
    try:
        sol = opti.solve()
    except RuntimeError:
        sol = opti.debug
    wall = time.perf_counter() - started
    end = sol.value(xf)
    worst = lambda early: max([float(np.max(sol.value(sl))) for e, sl in slacks if e == early] + [0.0])
    return {
        "run_id": record["run_id"],
        "replan": record["replan"],
        "flight_status": record.get("flight_status"),
        "ipopt_status": sol.stats().get("return_status"),
        "iterations": sol.stats().get("iter_count"),
        "wall_s": round(wall, 2),
        "miss_m": round(math.sqrt(max(float(sol.value(miss_sq_km2)), 0.0)) * 1000, 1),
        "final_time_s": round(float(sol.value(tf)) * m.ts + t0, 1),
        "final_altitude_m": round((end[0] - 1) * m.r0),
        "final_longitude_deg": round(end[1] / DEG, 4),
        "final_latitude_deg": round(end[2] / DEG, 4),
        "path_excess_after_window_pct": round(math.expm1(worst(False)) * 100, 3),
        "path_excess_in_window_pct": round(math.expm1(worst(True)) * 100, 3),
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("file", help="JSON lines of capture_replans")
    ap.add_argument("--run", type=int, help="run id")
    ap.add_argument("--replan", type=int, help="replan index within the run")
    ap.add_argument("--all", action="store_true", help="every problem of the file")
    ap.add_argument("--not-converged", action="store_true", help="every problem whose flight's planner did not converge")
    ap.add_argument("--segments", type=int, default=15)
    ap.add_argument("--nodes", type=int, default=6, help="LG nodes per segment")
    ap.add_argument("--heat-margin", type=float, default=0.12, help="fraction of the heating limit kept (the campaign's)")
    ap.add_argument("--q-margin", type=float, default=0.12, help="fraction of the dynamic-pressure limit kept")
    ap.add_argument("--recovery-s", type=float, default=60.0, help="window in which the path limits are elastic, s")
    ap.add_argument("--recovery-weight", type=float, default=10.0, help="price of a path excess in that window")
    ap.add_argument("--moment-weight", type=float, default=1e-3)
    ap.add_argument("--eta", help='factors to plan with instead of the captured estimates, as JSON '
                    '(e.g. the truth from the run table: \'{"l0": 1.16, "l1": 0.89}\'; missing ones kept)')
    ap.add_argument("--terminal-speed", type=float, help="terminal speed instead of the problem's, m/s")
    a = ap.parse_args()
    if not (1 <= a.segments <= 100 and 1 <= a.nodes <= 30):
        sys.exit("peer_replan: --segments must lie within 1..100 and --nodes within 1..30")
    if not all(0.0 <= x < 1.0 for x in (a.heat_margin, a.q_margin)) or a.recovery_s < 0 or a.recovery_weight <= 0:
        sys.exit("peer_replan: margins must lie within [0, 1), the window be >= 0 and its weight > 0")
    eta = None
    if a.eta is not None:
        try:
            eta = {k: float(v) for k, v in json.loads(a.eta).items()}
        except (ValueError, AttributeError, TypeError) as e:
            sys.exit(f"peer_replan: --eta must be a JSON object of numbers ({e})")
        unknown = set(eta) - {"d0", "d1", "d2", "l0", "l1", "l2"}
        if unknown or not all(0.1 < v < 10 and math.isfinite(v) for v in eta.values()):
            sys.exit("peer_replan: --eta takes d0, d1, d2, l0, l1, l2 within 0.1..10")
    if a.terminal_speed is not None and not 100 <= a.terminal_speed <= 8000:
        sys.exit("peer_replan: --terminal-speed must lie within 100..8000 m/s")
    chosen = 0
    with open(a.file) as f:
        for line_no, line in enumerate(f, 1):
            try:
                rec = json.loads(line)
            except json.JSONDecodeError as e:
                sys.exit(f"peer_replan: {a.file}:{line_no}: not a JSON line ({e})")
            pick = a.all or (a.not_converged and rec.get("flight_status") != "converged") or (
                rec.get("run_id") == a.run and rec.get("replan") == a.replan)
            if not pick:
                continue
            chosen += 1
            out = solve(rec, a.segments, a.nodes, a.heat_margin, a.q_margin, a.recovery_s,
                        a.recovery_weight, a.moment_weight, eta, a.terminal_speed)
            print(json.dumps(out), flush=True)
    if chosen == 0:
        sys.exit("peer_replan: no problem of the file matches (give --run and --replan, --all or --not-converged)")


if __name__ == "__main__":
    try:
        main()
    except BrokenPipeError:
        sys.exit(0)
    except OSError as e:
        sys.exit(f"peer_replan: {e}")
