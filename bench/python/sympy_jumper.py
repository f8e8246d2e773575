#!/usr/bin/env python3
"""The four-segment planar jumper in sympy.physics.mechanics (KanesMethod).

Conventions and data: shared/reference/jumper-model.md.  Foot B pinned at the
toe O, relative joint angles positive in flexion, joint torques T positive in
extension (generalized force -T on its own coordinate), so the equations are

    M(q) u' + c(q, u) + g(q) = -T          (q' = u)

SymPy's KanesMethod gives M u' = forcing, forcing = -(c + g) - T.

Run:  python3 sympy_jumper.py [--runs N] [--no-trigsimp] [--no-c]
Prints timings, operation counts and (as JSON) M, c, g, the mass centre and its
Jacobian at two fixed states, for comparison with `jumper eom --json`.
"""
import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np
import sympy as sm
import sympy.physics.mechanics as me
from sympy.core.cache import clear_cache

# Default data of jumper-model.md (both legs lumped).
PARAMS = {
    "g": 9.81, "phi_B0": 2.743,
    "l_B": 0.165, "d_B": 0.120, "m_B": 2.468, "I_B": 0.020,
    "l_C": 0.458, "d_C": 0.2597, "m_C": 7.074, "I_C": 0.136,
    "l_D": 0.485, "d_D": 0.2750, "m_D": 16.944, "I_D": 0.418,
    "d_E": 0.2922, "m_E": 55.767, "I_E": 3.902,
}


def derive():
    """Build the model and run Kane's method.  Returns a dict of the results."""
    q = me.dynamicsymbols("q1:5")
    u = me.dynamicsymbols("u1:5")
    T = sm.symbols("T_O T_A T_K T_H")  # toe, ankle, knee, hip; + in extension
    p = {name: sm.Symbol(name) for name in PARAMS}
    g, phi_B0 = p["g"], p["phi_B0"]

    # Frames: x axis of each body frame along its segment line (proximal to
    # distal).  Each frame is oriented relative to its parent by the joint.
    N = me.ReferenceFrame("N")
    B = N.orientnew("B", "Axis", (phi_B0 + q[0], N.z))           # phi_B
    C = B.orientnew("C", "Axis", (sm.pi / 2 - phi_B0 - q[1], B.z))  # phi_C = pi/2 + q1 - q2
    D = C.orientnew("D", "Axis", (q[2], C.z))                    # phi_D = phi_C + q3
    E = D.orientnew("E", "Axis", (-q[3], D.z))                   # phi_E = phi_D - q4
    B.set_ang_vel(N, u[0] * N.z)
    C.set_ang_vel(B, -u[1] * B.z)
    D.set_ang_vel(C, u[2] * C.z)
    E.set_ang_vel(D, -u[3] * D.z)

    # Points: toe O (fixed), ankle A, knee K, hip H; mass centres on the lines.
    O = me.Point("O")
    O.set_vel(N, 0)
    A = O.locatenew("A", p["l_B"] * B.x)
    K = A.locatenew("K", p["l_C"] * C.x)
    H = K.locatenew("H", p["l_D"] * D.x)
    G = [O.locatenew("G_B", p["d_B"] * B.x), A.locatenew("G_C", p["d_C"] * C.x),
         K.locatenew("G_D", p["d_D"] * D.x), H.locatenew("G_E", p["d_E"] * E.x)]
    A.v2pt_theory(O, N, B)
    K.v2pt_theory(A, N, C)
    H.v2pt_theory(K, N, D)
    for Gi, Fi, Pi in zip(G, (B, C, D, E), (O, A, K, H)):
        Gi.v2pt_theory(Pi, N, Fi)

    frames = (B, C, D, E)
    masses = [p["m_" + s] for s in "BCDE"]
    bodies = [me.RigidBody("body_" + s, Gi, Fi, mi, (me.inertia(Fi, 0, 0, p["I_" + s]), Gi))
              for s, Gi, Fi, mi in zip("BCDE", G, frames, masses)]

    # Loads: gravity, and the joint torques as action/reaction pairs whose
    # generalized force on their own coordinate is -T (extension positive).
    loads = [(Gi, -mi * g * N.y) for Gi, mi in zip(G, masses)]
    loads += [(B, -T[0] * N.z),
              (B, -T[1] * N.z), (C, T[1] * N.z),
              (C, T[2] * N.z), (D, -T[2] * N.z),
              (D, -T[3] * N.z), (E, T[3] * N.z)]

    kane = me.KanesMethod(N, q_ind=q, u_ind=u,
                          kd_eqs=[qi.diff() - ui for qi, ui in zip(q, u)])
    kane.kanes_equations(bodies, loads)
    M = kane.mass_matrix
    f = kane.forcing

    return dict(q=q, u=u, T=T, p=[p[k] for k in PARAMS], M=M, f=f, kane=kane,
                N=N, O=O, G=G, masses=masses)


def com_terms(model):
    """Whole-body mass centre (x, y), its Jacobian J (v_com = J u) and the
    Jacobian-rate term Jdot u, from the mass centres' kinematics in N."""
    N, O, G, masses, q, u = (model[k] for k in ("N", "O", "G", "masses", "q", "u"))
    m_tot = sum(masses)

    def mean(vecs):
        v = sum((mi * vi for mi, vi in zip(masses, vecs)), sm.S(0) * N.x) / m_tot
        return sm.Matrix([v.dot(N.x), v.dot(N.y)])
    com = mean([Gi.pos_from(O) for Gi in G])
    J = mean([Gi.vel(N) for Gi in G]).jacobian(u)
    udot0 = {ui.diff(): 0 for ui in u}
    qdot_u = {qi.diff(): ui for qi, ui in zip(q, u)}
    Jdot_u = mean([Gi.acc(N) for Gi in G]).xreplace(udot0).xreplace(qdot_u)
    model.update(com=com, J=J, Jdot_u=Jdot_u)
    return model


def count(exprs, model):
    """Operation count (sympy.count_ops) of a list of expressions after cse;
    q(t), u(t) are replaced by plain symbols so they do not count as calls."""
    plain = {x: sm.Symbol(x.func.__name__) for x in model["q"] + model["u"]}
    repl, red = sm.cse([e.xreplace(plain) for e in exprs])
    total = sum(sm.count_ops(e) for _, e in repl) + sum(sm.count_ops(e) for e in red)
    visual = sum((sm.count_ops(e, visual=True) for _, e in repl), sm.S(0)) + \
        sum((sm.count_ops(e, visual=True) for e in red), sm.S(0))
    return total, str(visual), len(repl)


def lambdified(model, M=None, f=None, modules="numpy"):
    """eom(q, u, p, T) -> (M, forcing), generated with cse as a user would."""
    M = model["M"] if M is None else M
    f = model["f"] if f is None else f
    args = (model["q"], model["u"], model["p"], model["T"])
    return sm.lambdify(args, (M, f), modules=modules, cse=True)


def numeric_terms(eom, com_f, q, u):
    """M, c, g, com, J at (q, u) in the form M q'' + c + g = -T."""
    p = list(PARAMS.values())
    zero = [0.0] * 4
    M, f = eom(q, u, p, zero)
    _, f0 = eom(q, zero, p, zero)
    f, f0 = np.asarray(f, float).ravel(), np.asarray(f0, float).ravel()
    com, J = com_f(q, u, p)
    return {
        "q": list(q), "u": list(u),
        "mass_matrix": np.asarray(M, float).tolist(),
        "coriolis": (-(f - f0)).tolist(),   # the part of -forcing with u
        "gravity": (-f0).tolist(),          # the part of -forcing with g
        "com": np.asarray(com, float).ravel().tolist(),
        "com_jacobian": np.asarray(J, float).tolist(),
    }


def dump_json(values):
    """JSON, one key per line."""
    return "[\n" + ",\n".join(
        " {" + ",\n  ".join(f"{json.dumps(k)}: {json.dumps(v)}" for k, v in d.items()) + "}"
        for d in values) + "\n]"


def time_call(fn, args, repeat=7, number=2000):
    """Median time per call (s) over `repeat` batches of `number` calls:
    (wall clock, process CPU time; the latter excludes time other processes
    on the shared cores hold the CPU)."""
    wall, cpu = [], []
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        for _ in range(number):
            fn(*args)
        wall.append((time.perf_counter() - t0) / number)
        cpu.append((time.process_time() - c0) / number)
    return statistics.median(wall), statistics.median(cpu)


C_HARNESS = r"""
#include <stdio.h>
#include <time.h>
void eom(const double *q, const double *u, const double *p, const double *T,
         double *M, double *f);
int main(void) {
    double q[4] = {-0.05, 0.52, 1.40, 1.57}, u[4] = {-1, 2, -4, 3}, T[4] = {0};
    double p[] = {@P@};
    double M[16], f[4], sink = 0, best = 1e30;
    const int n = 200000;
    for (int r = 0; r < 9; r++) {
        struct timespec t0, t1, c0, c1;
        clock_gettime(CLOCK_MONOTONIC, &t0);
        clock_gettime(CLOCK_THREAD_CPUTIME_ID, &c0);
        for (int i = 0; i < n; i++) {
            q[1] += 1e-9; /* the inputs change, so no call can be hoisted */
            eom(q, u, p, T, M, f);
            sink += M[0] + f[3];
        }
        clock_gettime(CLOCK_THREAD_CPUTIME_ID, &c1);
        clock_gettime(CLOCK_MONOTONIC, &t1);
        printf("%.2f %.2f\n", ((t1.tv_sec - t0.tv_sec) * 1e9 + (t1.tv_nsec - t0.tv_nsec)) / n,
               ((c1.tv_sec - c0.tv_sec) * 1e9 + (c1.tv_nsec - c0.tv_nsec)) / n);
    }
    fprintf(stderr, "%g\n", sink);
    return 0;
}
"""


def c_benchmark(model, M, f, label):
    """Generate C for M and forcing with sympy.cse + sympy.printing.c, compile
    with gcc -O2 (separate translation unit, no inlining into the loop) and
    return the median ns per call of 9 batches."""
    q, u, p, T = model["q"], model["u"], model["p"], model["T"]
    subs = {}
    for i in range(4):
        subs[q[i]] = sm.Symbol(f"q[{i}]")
        subs[u[i]] = sm.Symbol(f"u[{i}]")
        subs[T[i]] = sm.Symbol(f"T[{i}]")
    for i, s in enumerate(p):
        subs[s] = sm.Symbol(f"p[{i}]")
    outs = [M[i, j].xreplace(subs) for i in range(4) for j in range(4)] + \
           [f[i].xreplace(subs) for i in range(4)]
    repl, red = sm.cse(outs)
    lines = ["#include <math.h>",
             "void eom(const double *q, const double *u, const double *p, const double *T,",
             "         double *M, double *f) {"]
    lines += [f"    const double {s} = {sm.ccode(e)};" for s, e in repl]
    lines += [f"    M[{k}] = {sm.ccode(e)};" for k, e in enumerate(red[:16])]
    lines += [f"    f[{k}] = {sm.ccode(e)};" for k, e in enumerate(red[16:])]
    lines.append("}")
    d = tempfile.mkdtemp(prefix="jumper_c_")
    with open(os.path.join(d, "eom.c"), "w") as fh:
        fh.write("\n".join(lines) + "\n")
    with open(os.path.join(d, "main.c"), "w") as fh:
        fh.write(C_HARNESS.replace("@P@", ", ".join(repr(v) for v in PARAMS.values())))
    exe = os.path.join(d, "bench")
    subprocess.run(["gcc", "-O2", "-o", exe, os.path.join(d, "main.c"),
                    os.path.join(d, "eom.c"), "-lm"], check=True)
    out = subprocess.run([exe], check=True, capture_output=True, text=True).stdout
    wall, cpu = zip(*(map(float, line.split()) for line in out.split("\n") if line))
    ns = statistics.median(wall)
    print(f"C ({label}, gcc -O2): M + forcing {ns:.1f} ns/call wall, "
          f"{statistics.median(cpu):.1f} ns/call thread CPU time (medians of 9 x 200000; "
          f"min wall {min(wall):.1f})  [source: {d}/eom.c]")
    return ns


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=5, help="derivation runs (median)")
    ap.add_argument("--no-trigsimp", action="store_true", help="skip the (slow) trigsimp")
    ap.add_argument("--no-c", action="store_true", help="skip the gcc benchmark")
    args = ap.parse_args()
    print(f"python {sys.version.split()[0]}, sympy {sm.__version__}, numpy {np.__version__}")
    results = {}

    # (a) derivation time; the cache is cleared so each run derives from scratch.
    times = []
    for _ in range(args.runs):
        clear_cache()
        t0 = time.perf_counter()
        model = derive()
        times.append(time.perf_counter() - t0)
    results["derivation_s"] = statistics.median(times)
    print(f"(a) derivation (frames, points, bodies, loads, KanesMethod, M, forcing), "
          f"cache cleared: median {results['derivation_s']:.3f} s of {args.runs} "
          f"[{', '.join(f'{t:.3f}' for t in times)}]")
    t0 = time.perf_counter()
    com_terms(model)
    results["com_terms_s"] = time.perf_counter() - t0
    print(f"    mass centre, its Jacobian and Jdot u (once): {results['com_terms_s']:.3f} s")
    M, f = model["M"], model["f"]
    T0 = {Ti: 0 for Ti in model["T"]}
    f_noT = f.xreplace(T0)

    # Check the torque map: forcing with u = 0, g = 0 is exactly -T.
    g_sym = model["p"][0]
    zero_u = {ui: 0 for ui in model["u"]}
    assert sm.simplify(f.xreplace(zero_u).xreplace({g_sym: 0}) + sm.Matrix(model["T"])) \
        == sm.zeros(4, 1), "torque map is not -identity"

    # (b) operation counts.
    n, vis, nrep = count(list(M) + list(f), model)
    print(f"(b) count_ops, cse only: M + forcing (with T) = {n}  ({nrep} temporaries)\n"
          f"      {vis}")
    n2, vis2, _ = count(list(M) + list(f_noT), model)
    print(f"    count_ops, cse only: M + forcing (T = 0, i.e. c + g) = {n2}")
    results.update(ops_cse=n, ops_cse_noT=n2)
    if not args.no_trigsimp:
        t0 = time.perf_counter()
        Ms = M.applyfunc(sm.trigsimp)
        fs = f.applyfunc(sm.trigsimp)
        results["trigsimp_s"] = time.perf_counter() - t0
        n3, vis3, nrep3 = count(list(Ms) + list(fs), model)
        n4, _, _ = count(list(Ms) + list(fs.xreplace(T0)), model)
        print(f"    trigsimp of M and forcing (elementwise): {results['trigsimp_s']:.1f} s")
        print(f"    count_ops, trigsimp + cse: M + forcing (with T) = {n3}  ({nrep3} temporaries)\n"
              f"      {vis3}")
        print(f"    count_ops, trigsimp + cse: M + forcing (T = 0) = {n4}")
        results.update(ops_trigsimp_cse=n3, ops_trigsimp_cse_noT=n4)

    # (c) numbers at two fixed states.
    eom = lambdified(model)
    com_f = sm.lambdify((model["q"], model["u"], model["p"]), (model["com"], model["J"]),
                        cse=True)
    states = [([0.0, math.radians(30), math.radians(80), math.radians(90)], [0.0] * 4),
              ([-0.05, 0.52, 1.40, 1.57], [-1.0, 2.0, -4.0, 3.0])]
    values = [numeric_terms(eom, com_f, qv, uv) for qv, uv in states]
    if not args.no_trigsimp:  # the simplified equations give the same numbers
        eom_s = lambdified(model, Ms, fs)
        for (qv, uv), v in zip(states, values):
            vs = numeric_terms(eom_s, com_f, qv, uv)
            for key in ("mass_matrix", "coriolis", "gravity"):
                assert np.allclose(vs[key], v[key], rtol=1e-12, atol=1e-12), key
    print("(c) M q'' + c + g = -T at two states (SI units, rad):")
    print(dump_json(values))

    # (d) evaluation time of the generated code.
    p = list(PARAMS.values())
    qv, uv = states[1]
    T = [0.0] * 4
    t_np, c_np = time_call(eom, (qv, uv, p, T))
    eom_math = sm.lambdify((model["q"], model["u"], model["p"], model["T"]),
                           list(M) + list(f), modules="math", cse=True)
    t_math, c_math = time_call(eom_math, (qv, uv, p, T))
    assert np.allclose(eom_math(qv, uv, p, T)[:16], np.ravel(eom(qv, uv, p, T)[0]))
    print(f"(d) lambdify(cse=True), numpy, M and forcing as Matrix -> ndarray: "
          f"{t_np * 1e6:.2f} us/call wall, {c_np * 1e6:.2f} us CPU (medians)")
    print(f"    lambdify(cse=True), math, M and forcing as one flat list:    "
          f"{t_math * 1e6:.2f} us/call wall, {c_math * 1e6:.2f} us CPU (medians)")
    results.update(lambdify_numpy_us=t_np * 1e6, lambdify_math_us=t_math * 1e6)
    if not args.no_c:
        results["c_cse_ns"] = c_benchmark(model, M, f, "cse only")
        if not args.no_trigsimp:
            results["c_trigsimp_cse_ns"] = c_benchmark(model, Ms, fs, "trigsimp + cse")
    print("summary:", json.dumps(results))


if __name__ == "__main__":
    main()
