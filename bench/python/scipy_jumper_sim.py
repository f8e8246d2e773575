#!/usr/bin/env python3
"""One 0.5 s jumper simulation with scipy's solve_ivp (Radau) on the SymPy
equations of sympy_jumper.py (lambdified with cse), both passive torques on.

Controls: each of the 4 net joint torques (N m, positive in extension) is a
not-a-knot cubic spline through 10 nodes equally spaced on [0, duration].  The
default case ("push-off") starts from the static torques of the pose ankle 30,
knee 80, hip 90 deg (toe 0), ligament torques included, and adds to the knee
and hip nodes 3..9 (0-based) the ramp 150 (i - 2) / 7 N m, i.e. +21.4 at node
3 up to +150 at node 9.

Run:  python3 scipy_jumper_sim.py [--runs N] [--write-toml pushoff.toml]
      python3 scipy_jumper_sim.py --settings FILE   # a jumper-settings/1 file
Prints the settings, the integrator statistics, the median wall time and the
summary as JSON, for comparison with `jumper simulate --settings FILE --json`.
"""
import argparse
import json
import math
import statistics
import time
import tomllib

import numpy as np
import sympy as sm
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline

from sympy_jumper import PARAMS, com_terms, derive

P = list(PARAMS.values())
G = PARAMS["g"]
M_TOTAL = sum(PARAMS["m_" + s] for s in "BCDE")
K_GROUND, C_GROUND = 30000.0, 300.0  # N m/rad, N m s/rad
JOINTS = ("toe", "ankle", "knee", "hip")


def passive_torques(q, u, ground=True, ligament=True):
    """Passive torques of jumper-model.md, positive in extension."""
    T = np.zeros(4)
    if ground and q[0] > 0:
        T[0] = max(0.0, K_GROUND * q[0] + C_GROUND * u[0])
    if ligament:
        T[1] = 2 * (-0.4926 + 4.0 * math.exp(8.0 * (q[1] - 0.2618))
                    - 1.0 * math.exp(-22.0 * (q[1] + 0.4712)))
        T[2] = 2 * (-6.09 * math.exp(-33.94 * (q[2] + 0.13))
                    + 11.03 * math.exp(11.33 * (q[2] - 2.40)))
        T[3] = 2 * (2.44 * math.exp(5.05 * (q[3] - 1.81))
                    - 1.51 * math.exp(-21.88 * (q[3] + 0.47)))
    return T


def pushoff_settings(eom):
    """The push-off case: static torques of the default pose plus a ramp."""
    pose = {"ankle": 30.0, "knee": 80.0, "hip": 90.0}
    q0 = np.radians([0.0, pose["ankle"], pose["knee"], pose["hip"]])
    _, f0 = eom(q0, np.zeros(4), P, np.zeros(4))   # f0 = -g(q0)
    static = np.ravel(f0) - passive_torques(q0, np.zeros(4))  # T = -g - T_passive
    nodes = {name: [float(static[j])] * 10 for j, name in enumerate(JOINTS)}
    for name in ("knee", "hip"):
        for i in range(3, 10):
            nodes[name][i] += 150.0 * (i - 2) / 7
    return {"format": "jumper-settings/1", "pose": pose,
            "passive": {"ground": True, "ligament": True},
            "controls": {"duration": 0.5, **nodes}}


def write_toml(settings, path):
    """Write settings in the schema of issue 4 (floats in round-trip repr)."""
    c = settings["controls"]
    lines = [f'format = "{settings["format"]}"', "", "[pose]"]
    lines += [f"{k} = {v!r}" for k, v in settings["pose"].items()]
    lines += ["", "[passive]"]
    lines += [f"{k} = {str(v).lower()}" for k, v in settings["passive"].items()]
    lines += ["", "[controls]", f"duration = {c['duration']!r}"]
    lines += [f"{name:5} = [{', '.join(repr(x) for x in c[name])}]" for name in JOINTS]
    with open(path, "w") as fh:
        fh.write("\n".join(lines) + "\n")


def simulate(settings, eom, com_f, rtol, atol, dt_out=1e-3):
    """Integrate the case; return (solution, (wall, CPU) time, summary dict)."""
    c, pas = settings["controls"], settings["passive"]
    tf = c["duration"]
    spline = CubicSpline(np.linspace(0.0, tf, 10), np.column_stack([c[n] for n in JOINTS]),
                         bc_type="not-a-knot")
    ground, ligament = pas["ground"], pas["ligament"]

    def accelerations(t, q, u):
        T = spline(t) + passive_torques(q, u, ground, ligament)
        M, f = eom(q, u, P, T)
        return np.linalg.solve(M, np.ravel(f))

    def rhs(t, x):
        return np.concatenate((x[4:], accelerations(t, x[:4], x[4:])))

    pose = settings["pose"]
    x0 = np.concatenate((np.radians([0.0, pose["ankle"], pose["knee"], pose["hip"]]),
                         np.zeros(4)))
    t_out = np.linspace(0.0, tf, int(round(tf / dt_out)) + 1)
    t0, c0 = time.perf_counter(), time.process_time()
    sol = solve_ivp(rhs, (0.0, tf), x0, method="Radau", rtol=rtol, atol=atol, t_eval=t_out)
    wall = (time.perf_counter() - t0, time.process_time() - c0)

    def ground_force_and_height(t, x):
        q, u = x[:4], x[4:]
        com, J, Jdot_u = (np.asarray(a, float) for a in com_f(q, u, P))
        J = J.reshape(2, 4)
        a_com = J @ accelerations(t, q, u) + np.ravel(Jdot_u)
        F = M_TOTAL * (a_com + np.array([0.0, G]))
        return F, float(np.ravel(com)[1]), float((J @ u)[1])

    # Ground reaction on the 1 ms output grid (dense output of Radau).
    F_N = [ground_force_and_height(t, x)[0][1] for t, x in zip(sol.t, sol.y.T)]
    F, H, Hdot = ground_force_and_height(sol.t[-1], sol.y[:, -1])
    H_standing = float(np.ravel(com_f(np.zeros(4), np.zeros(4), P)[0])[1])
    zero = next((float(t) for t, fn in zip(sol.t, F_N) if fn <= 0.0), None)
    i_min = int(np.argmin(F_N))
    summary = {
        "max_jump_height": H + math.copysign(Hdot ** 2 / (2 * G), Hdot) - H_standing,
        "final_normal_force": float(F[1]),
        "final_tangential_force": float(F[0]),
        "min_normal_force": float(F_N[i_min]),
        "min_normal_force_time": float(sol.t[i_min]),
        "normal_force_zero_time": zero,
        "final_com_height": H, "final_com_vertical_velocity": Hdot,
        "H_standing": H_standing,
        "final_q": sol.y[:4, -1].tolist(), "final_u": sol.y[4:, -1].tolist(),
    }
    return sol, wall, summary


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--settings", help="jumper-settings/1 TOML file (default: push-off case)")
    ap.add_argument("--write-toml", help="write the push-off case to this file")
    ap.add_argument("--runs", type=int, default=5, help="timed simulations (median)")
    ap.add_argument("--rtol", type=float, default=1e-6)
    ap.add_argument("--atol", type=float, default=1e-8)
    args = ap.parse_args()

    model = com_terms(derive())
    q, u, p, T = model["q"], model["u"], model["p"], model["T"]
    eom = sm.lambdify((q, u, p, T), (model["M"], model["f"]), cse=True)
    com_f = sm.lambdify((q, u, p), (model["com"], model["J"], model["Jdot_u"]), cse=True)

    if args.settings:
        with open(args.settings, "rb") as fh:
            settings = tomllib.load(fh)
    else:
        settings = pushoff_settings(eom)
    if args.write_toml:
        write_toml(settings, args.write_toml)
        with open(args.write_toml, "rb") as fh:
            assert tomllib.load(fh) == settings, "TOML round trip"
    print("settings:", json.dumps(settings))
    print(f"solve_ivp(method='Radau', rtol={args.rtol:g}, atol={args.atol:g}), "
          f"finite-difference Jacobian, t_eval every 1 ms")

    walls, cpus = [], []
    for _ in range(args.runs):
        sol, (wall, cpu), summary = simulate(settings, eom, com_f, args.rtol, args.atol)
        walls.append(wall)
        cpus.append(cpu)
    print(f"wall time per simulation: median {statistics.median(walls) * 1e3:.1f} ms of "
          f"{args.runs} [{', '.join(f'{w * 1e3:.1f}' for w in walls)}] ms; "
          f"CPU time median {statistics.median(cpus) * 1e3:.1f} ms")
    stats = {"status": sol.status, "message": sol.message, "nfev": sol.nfev,
             "njev": sol.njev, "nlu": sol.nlu, "rtol": args.rtol, "atol": args.atol,
             "median_wall_s": statistics.median(walls),
             "median_cpu_s": statistics.median(cpus)}
    print("result:", json.dumps({**summary, "integrator": stats}, indent=1))


if __name__ == "__main__":
    main()
