#!/usr/bin/env python3
"""Issue 6's maximum-height jump by direct collocation (CasADi + IPOPT): an
independent reference optimum for `jumper optimize`.

The problem is the one of `jumper/src/optimize/problem.rs`, written out again:

- decision variables: the 40 control nodes (10 per curve, equally spaced on
  [0, duration]); the torque at any time is the not-a-knot cubic spline
  through them, which is linear in the nodes, so the controls are exactly
  `jumper simulate`'s: T(t) = B(t) n with B(t) the splines of the unit
  vectors (scipy `CubicSpline(bc_type="not-a-knot")`, which the Rust spline
  reproduces);
- dynamics: the SymPy (KanesMethod) equations of `sympy_jumper.py`,
  M(q) u' = forcing(q, u, T + T_passive), lambdified into CasADi, with the
  passive torques of `jumper/src/passive.rs` (ground contact and/or ligaments
  by flag); initial state the settings' pose at rest (toe 0, speeds 0);
  Legendre-Gauss-Radau collocation of degree `--degree` on a mesh that
  splits each of the 9 spline intervals into `--intervals` equal pieces (the
  controls are one cubic on each piece);
- constraints at t = 0 and at every collocation point: each joint's actuator
  torque inside its torque-angular-velocity envelope (`envelope.rs`
  defaults, both branches), F_N >= 0, |F_T| <= 0.8 F_N, the joint ranges of
  `summary.rs` `JOINT_RANGES` (the toe <= 0 limit only with the ground
  torque off), and F_N(tf) = F_T(tf) = 0;
- objective: maximize H_max = H(tf) + sign(Hdot) Hdot^2 / (2 g) - H_standing
  (seed Eq. 4, `Jumper::jump_height`).

By default the constraints are strict (zero tolerance); `--relaxed` uses the
Rust tolerances instead (1 N, 1 N m, 0.005 degrees).  Each optimum is written
as a jumper-settings/1 file and re-simulated with `jumper simulate` (Radau,
rtol 1e-8); its 1 ms time series is checked against the same constraints.

Run (from the repository root, after `cargo build --release -p jumper`):
    python3 bench/python/casadi_jump.py --ground --ligament --starts 4 \
        --out bench/python/results/both.toml
    python3 bench/python/casadi_jump.py --ground --ligament --free knee,hip
"""
import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
import tomllib
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
import sympy as sm
from scipy.interpolate import CubicSpline

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from sympy_jumper import PARAMS, com_terms, derive  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
JUMPER = os.path.join(REPO, "target", "release", "jumper")

JOINTS = ("toe", "ankle", "knee", "hip")
NODES = 10
G = PARAMS["g"]
M_TOTAL = sum(PARAMS["m_" + s] for s in "BCDE")
BODY_WEIGHT = M_TOTAL * G

# Passive torques (jumper-model.md; passive.rs GroundContact::BOBBERT_VAN_SOEST
# and Ligaments::ANDERSON_PANDY_1999, legs = 2, no joint damping).
K_GROUND, C_GROUND = 30000.0, 300.0  # N m/rad, N m s/rad
LEGS = 2.0
# (offset, (amplitude, rate, angle) of the flexion stop, of the extension stop)
LIGAMENTS = {
    1: (-0.4926, (4.0, 8.0, 0.2618), (-1.0, -22.0, -0.4712)),
    2: (0.0, (11.03, 11.33, 2.40), (-6.09, -33.94, -0.13)),
    3: (0.0, (2.44, 5.05, 1.81), (-1.51, -21.88, -0.47)),
}

# Envelopes per joint: extension T0 (N m), extension w_max (rad/s), flexion
# T0, flexion w_max; the shape (k, E, r) below is shared by both tables.
# ENVELOPE_DEFAULT mirrors envelope.rs `Envelopes::DEFAULT` (the values cited
# in jumper/src/optimize/SOURCES.md); ENVELOPE_PREVIOUS mirrors
# `Envelopes::PREVIOUS` (the defaults before commit 830b67c, which the
# results/ files without "-default-envelopes" in their name solve).
ENVELOPE_DEFAULT = {
    "toe": (300.0, 20.0, 60.0, 20.0),
    "ankle": (280.0, 30.8, 96.0, 17.3),
    "knee": (470.0, 20.0, 250.0, 26.6),
    "hip": (470.0, 9.0, 330.0, 9.2),
}
ENVELOPE_PREVIOUS = {
    "toe": (300.0, 20.0, 60.0, 20.0),
    "ankle": (400.0, 25.0, 100.0, 20.0),
    "knee": (500.0, 20.0, 250.0, 20.0),
    "hip": (500.0, 18.0, 300.0, 18.0),
}
ENVELOPE_TABLES = {"default": ENVELOPE_DEFAULT, "previous": ENVELOPE_PREVIOUS}
# The table in use, chosen by --envelopes in main().
ENVELOPE = ENVELOPE_DEFAULT
CURVATURE = 0.3          # Hill k = a / T0
ECCENTRIC_RATIO = 1.4    # E: eccentric asymptote / T0
ECCENTRIC_SLOPE = 4.3    # r: eccentric / concentric slope at w = 0

# Joint ranges (summary.rs JOINT_RANGES), degrees: (hyperextension, flexion).
JOINT_RANGES = [(-70.0, 0.0), (-50.0, 45.0), (0.0, 145.0), (0.0, 130.0)]

# The Rust tolerances (OptimizeSettings::default) and the friction coefficient.
MU = 0.8
TOL_FORCE, TOL_FINAL, TOL_TORQUE, TOL_ANGLE_DEG = 1.0, 1.0, 1.0, 0.005
# summary.rs LIMIT_TOLERANCE_DEG: a crossing the simulation reports counts at
# least this much in problem.rs.
LIMIT_TOLERANCE_DEG = 0.01


# ---------------------------------------------------------------- the model
@dataclass
class Model:
    """CasADi functions of the SymPy equations (numbers substituted)."""
    eom: ca.Function      # (q, u, T) -> (M, forcing): M u' = forcing
    com: ca.Function      # (q, u) -> (com, J, Jdot u)
    standing_height: float


def casadi_model():
    """Derive the equations with sympy_jumper.derive() and lambdify them
    into CasADi SX functions."""
    model = com_terms(derive())
    values = dict(zip(model["p"], PARAMS.values()))
    q, u, T = model["q"], model["u"], model["T"]
    funcs = [{"sin": ca.sin, "cos": ca.cos}, "math"]
    M = model["M"].xreplace(values)
    f = model["f"].xreplace(values)
    eom_py = sm.lambdify((q, u, T), list(M) + list(f), modules=funcs, cse=True)
    outs = [model["com"], model["J"], model["Jdot_u"]]
    flat = [e.xreplace(values) for m in outs for e in m]
    com_py = sm.lambdify((q, u), flat, modules=funcs, cse=True)
    qs, us, Ts = (ca.SX.sym(n, 4) for n in ("q", "u", "T"))
    args = ([qs[i] for i in range(4)], [us[i] for i in range(4)])
    e = eom_py(*args, [Ts[i] for i in range(4)])
    Mx = ca.reshape(ca.vertcat(*e[:16]), 4, 4).T  # row-major list
    eom = ca.Function("eom", [qs, us, Ts], [Mx, ca.vertcat(*e[16:])])
    c = com_py(*args)
    com = ca.Function("com", [qs, us], [ca.vertcat(*c[0:2]),
                                         ca.reshape(ca.vertcat(*c[2:10]), 4, 2).T,
                                         ca.vertcat(*c[10:12])])
    standing = float(com(np.zeros(4), np.zeros(4))[0][1])
    return Model(eom, com, standing)


def passive_torques(q, u, ground, ligament, smoothing=None):
    """passive.rs Passive::torque for CasADi symbols (extension positive).

    With `smoothing = (eps_T, eps_q)` the ground torque's two kinks are
    rounded for IPOPT: max(0, z) becomes the softplus eps_T log(1 + e^(z /
    eps_T)) (at most 0.7 eps_T N m above it) and the switch q1 > 0 the
    logistic step of width eps_q rad.  The solve ends with tiny widths and
    the re-simulation uses the exact torque."""
    T = [0, 0, 0, 0]
    if ground and smoothing is not None:
        eps_t, eps_q = smoothing[0], smoothing[1]
        z = K_GROUND * q[0] + C_GROUND * u[0]
        softplus = ca.fmax(z, 0) + eps_t * ca.log1p(ca.exp(-ca.fabs(z) / eps_t))
        T[0] = softplus * 0.5 * (1 + ca.tanh(q[0] / (2 * eps_q)))
    elif ground:
        T[0] = ca.if_else(q[0] > 0, ca.fmax(0, K_GROUND * q[0] + C_GROUND * u[0]), 0)
    if ligament:
        for j, (offset, flex, ext) in LIGAMENTS.items():
            term = lambda a: a[0] * ca.exp(a[1] * (q[j] - a[2]))  # noqa: E731
            T[j] = LEGS * (offset + term(flex) + term(ext))
    return ca.vertcat(*T)


def envelope_torque(t0, w_max, w):
    """envelope.rs Envelopes::torque: the largest torque magnitude at speed w
    in the torque's own direction (w > 0 concentric).  Each branch is
    evaluated at a clipped speed so the other branch's pole never enters."""
    k, e, r = CURVATURE, ECCENTRIC_RATIO, ECCENTRIC_SLOPE
    w_e = (e - 1.0) * w_max / (r * (1.0 + 1.0 / k))
    x = ca.fmin(ca.fmax(w, 0), w_max) / w_max
    concentric = t0 * (1 - x) / (1 + x / k)
    eccentric = t0 * (e - (e - 1.0) * w_e / (w_e - ca.fmin(w, 0)))
    return ca.if_else(w < 0, eccentric, concentric)


def envelope_torque_np(t0, w_max, w):
    """The same, in plain Python (for checking re-simulations)."""
    k, e, r = CURVATURE, ECCENTRIC_RATIO, ECCENTRIC_SLOPE
    if w >= w_max:
        return 0.0
    if w >= 0:
        x = w / w_max
        return t0 * (1 - x) / (1 + x / k)
    w_e = (e - 1.0) * w_max / (r * (1.0 + 1.0 / k))
    return t0 * (e - (e - 1.0) * w_e / (w_e - w))


def spline_basis(times, duration):
    """B[i, k]: the not-a-knot spline through the k-th unit vector at times[i]."""
    knots = np.linspace(0.0, duration, NODES)
    return CubicSpline(knots, np.eye(NODES), bc_type="not-a-knot")(times)


# ---------------------------------------------------------------- the NLP
@dataclass
class Problem:
    ground: bool
    ligament: bool
    free: tuple
    pose_deg: tuple = (30.0, 80.0, 90.0)
    duration: float = 0.5
    intervals: int = 8     # mesh pieces per spline interval
    degree: int = 3        # Radau collocation points per piece
    relaxed: bool = False  # Rust tolerances instead of strict constraints
    locked: dict = field(default_factory=dict)  # curve -> 10 nodes

    @property
    def q0(self):
        return np.radians([0.0, *self.pose_deg])


# Rounding widths (eps_T N m, eps_q rad) of the ground torque's kinks, one
# IPOPT solve each (see passive_torques); the last is far below every tolerance.
GROUND_STAGES = [(10.0, 1e-3), (1.0, 1e-4), (0.01, 1e-6)]
MU_STRATEGY = os.environ.get("CASADI_JUMP_MU", "adaptive")


class NLP:
    """Direct collocation transcription.  Variables: the free nodes (scaled
    by 100 N m), then the states at the collocation points of every mesh
    piece (Radau: the last point is the piece's end, so continuity is built
    in)."""

    NODE_SCALE = 100.0
    DYN_SCALE = 100.0   # N m, of the M u' = forcing residuals

    def __init__(self, model, prob):
        self.model, self.prob = model, prob
        d, n_mesh = prob.degree, prob.intervals * (NODES - 1)
        self.h = prob.duration / n_mesh
        tau = np.array([0.0] + ca.collocation_points(d, "radau"))
        self.tau = tau
        # C[r, j]: derivative at tau_j of the Lagrange basis polynomial r.
        C = np.zeros((d + 1, d + 1))
        for r in range(d + 1):
            coeff = np.poly1d([1.0])
            for s in range(d + 1):
                if s != r:
                    coeff *= np.poly1d([1.0, -tau[s]]) / (tau[r] - tau[s])
            dp = np.polyder(coeff)
            C[r] = [dp(t) for t in tau]
        self.C = C
        self.times = np.array([k * self.h + self.h * tau[j]
                               for k in range(n_mesh) for j in range(1, d + 1)])
        self.times[-1] = prob.duration
        self.B = spline_basis(np.concatenate(([0.0], self.times)), prob.duration)
        self.n_mesh = n_mesh
        self.free_idx = [JOINTS.index(c) for c in prob.free]
        self._build()

    # -- variables
    def _nodes(self, xs):
        """The 10 x 4 node matrix: free columns from the variables."""
        cols = []
        k = 0
        for j, name in enumerate(JOINTS):
            if j in self.free_idx:
                cols.append(xs[k * NODES:(k + 1) * NODES] * self.NODE_SCALE)
                k += 1
            else:
                cols.append(ca.DM(self.prob.locked[name]))
        return ca.horzcat(*cols)

    def _build(self):
        prob, model, d = self.prob, self.model, self.prob.degree
        n_free = NODES * len(self.free_idx)
        n_pts = self.n_mesh * d
        x = ca.SX.sym("x", n_free + 8 * n_pts)
        smooth = ca.SX.sym("smoothing", 2)  # ground-torque rounding, a parameter
        nodes = self._nodes(x[:n_free])
        X = ca.reshape(x[n_free:], 8, n_pts)
        torque = ca.mtimes(ca.DM(self.B), nodes)  # (1 + n_pts) x 4: exactly linear
        g, lbg, ubg = [], [], []

        def add(expr, lo, hi):
            g.append(expr)
            lbg.extend([lo] * expr.numel())
            ubg.extend([hi] * expr.numel())

        tol_f = TOL_FORCE if prob.relaxed else 0.0
        tol_tf = TOL_FINAL if prob.relaxed else 0.0
        tol_T = TOL_TORQUE if prob.relaxed else 0.0
        tol_a = math.radians(TOL_ANGLE_DEG) if prob.relaxed else 0.0

        def path(q, u, udot, T):
            """Envelope, ground-force and joint-range constraints at a point."""
            for j, name in enumerate(JOINTS):
                t0e, wme, t0f, wmf = ENVELOPE[name]
                add((T[j] - envelope_torque(t0e, wme, -u[j])) / 100, -ca.inf, tol_T / 100)
                add((-T[j] - envelope_torque(t0f, wmf, u[j])) / 100, -ca.inf, tol_T / 100)
            F = self.ground_force(q, u, udot)
            add(F[1] / BODY_WEIGHT, -tol_f / BODY_WEIGHT, ca.inf)
            add((F[0] - MU * F[1]) / BODY_WEIGHT, -ca.inf, tol_f / BODY_WEIGHT)
            add((-F[0] - MU * F[1]) / BODY_WEIGHT, -ca.inf, tol_f / BODY_WEIGHT)
            return F

        # t = 0: at rest in the pose; u' from M(q0) u' = forcing (linear in T).
        q0 = ca.DM(prob.q0)
        zero = ca.DM.zeros(4)
        T0 = torque[0, :].T
        Tp0 = passive_torques(q0, zero, prob.ground, prob.ligament, smooth)
        M0, f0 = model.eom(q0, zero, T0 + Tp0)
        path(q0, zero, ca.solve(M0, f0), T0)

        for k in range(self.n_mesh):
            start = ca.vertcat(q0, zero) if k == 0 else X[:, k * d - 1]
            pts = [start] + [X[:, k * d + j] for j in range(d)]
            for j in range(1, d + 1):
                xj = pts[j]
                q, u = xj[:4], xj[4:]
                xdot = sum(self.C[r, j] * pts[r] for r in range(d + 1)) / self.h
                T = torque[1 + k * d + j - 1, :].T
                Tp = passive_torques(q, u, prob.ground, prob.ligament, smooth)
                M, f = model.eom(q, u, T + Tp)
                add(xdot[:4] - u, 0, 0)
                add((ca.mtimes(M, xdot[4:]) - f) / self.DYN_SCALE, 0, 0)
                F = path(q, u, xdot[4:], T)
                for i, (lo, hi) in enumerate(JOINT_RANGES):
                    upper = math.radians(hi) + tol_a
                    if i == 0 and prob.ground:
                        upper = ca.inf  # the ground torque handles toe flexion
                    add(q[i], math.radians(lo) - tol_a, upper)
        # Take-off at tf (the last collocation point): both ground-force
        # components zero.
        add(F / BODY_WEIGHT, -tol_tf / BODY_WEIGHT, tol_tf / BODY_WEIGHT)

        q_end, u_end = X[:4, -1], X[4:, -1]
        self.objective_expr = self.jump_height(q_end, u_end)
        self.x, self.g, self.p = x, ca.vertcat(*g), smooth
        self.lbg, self.ubg = np.array(lbg), np.array(ubg)
        self.n_free = n_free
        self.nodes_f = ca.Function("nodes", [x], [nodes])
        self.states_f = ca.Function("states", [x], [X])
        self.height_f = ca.Function("height", [x], [self.objective_expr])
        self.g_f = ca.Function("g", [x, smooth], [self.g])

    def ground_force(self, q, u, udot):
        """F = m (J u' + Jdot u + g y): the pin's reaction on the foot."""
        _, J, Jdot_u = self.model.com(q, u)
        return M_TOTAL * (ca.mtimes(J, udot) + Jdot_u + ca.DM([0.0, G]))

    def jump_height(self, q, u):
        """Seed Eq. 4: H(tf) + sign(Hdot) Hdot^2 / (2 g) - H_standing."""
        com, J, _ = self.model.com(q, u)
        hdot = ca.mtimes(J, u)[1]
        return com[1] + hdot * ca.fabs(hdot) / (2 * G) - self.model.standing_height

    # -- solving
    def solver(self, max_iter, print_level):
        nlp = {"x": self.x, "p": self.p, "f": -10.0 * self.objective_expr, "g": self.g}
        opts = {"ipopt.max_iter": max_iter, "ipopt.tol": 1e-8,
                "ipopt.constr_viol_tol": 1e-9, "ipopt.print_level": print_level,
                "ipopt.mu_strategy": MU_STRATEGY, "print_time": False}
        return ca.nlpsol("jump", "ipopt", nlp, opts)

    def bounds(self):
        """Variable bounds: nodes inside the envelope peaks (E T0), angles
        boxed by +-3.2 rad, speeds below 40 rad/s."""
        lb, ub = [], []
        for j in self.free_idx:
            t0e, _, t0f, _ = ENVELOPE[JOINTS[j]]
            lb += [-ECCENTRIC_RATIO * t0f / self.NODE_SCALE] * NODES
            ub += [ECCENTRIC_RATIO * t0e / self.NODE_SCALE] * NODES
        box = [3.2] * 4 + [40.0] * 4
        for _ in range(self.n_mesh * self.prob.degree):
            lb += [-b for b in box]
            ub += box
        return np.array(lb), np.array(ub)

    def pack(self, nodes, states):
        """Variables from a 10 x 4 node matrix and 8 x n_pts states."""
        free = np.concatenate([nodes[:, j] for j in self.free_idx]) / self.NODE_SCALE
        return np.concatenate((free, np.asarray(states).ravel(order="F")))


# ---------------------------------------------------------------- guesses
def inverse_dynamics(model, prob, path, times):
    """Actuator torques that make the jumper follow q(t) = path(t): T =
    forcing(q, u, 0) - M u' - T_passive (forcing = -(c + g) - T)."""
    out = []
    for t in times:
        q, u, a = path(t)
        M, f0 = model.eom(q, u, np.zeros(4))
        Tp = passive_torques(ca.DM(q), ca.DM(u), prob.ground, prob.ligament)
        out.append(np.array(f0 - ca.mtimes(M, ca.DM(a)) - Tp, dtype=float).ravel())
    return np.array(out)


def angle_path(q0, q_end, tf, power, dip=0.0):
    """q(t) = q0 + (q_end - q0) s^p - dip sin(pi s) (q_end - q0), s = t / tf:
    an accelerating extension (p > 1), optionally with a countermovement."""
    dq = np.asarray(q_end) - q0

    def path(t):
        s = t / tf
        pos = s ** power - dip * math.sin(math.pi * s)
        vel = (power * s ** (power - 1) - dip * math.pi * math.cos(math.pi * s)) / tf
        acc = (power * (power - 1) * s ** max(power - 2, 0.0)
               + dip * math.pi ** 2 * math.sin(math.pi * s)) / tf ** 2
        return q0 + dq * pos, dq * vel, dq * acc
    return path


def initial_guesses(model, prob, nlp, static, count, seed):
    """(label, variables): static hold, an inverse-dynamics push-off, then
    random push-offs (random final pose, timing and countermovement)."""
    rng = np.random.default_rng(seed)
    knots = np.linspace(0.0, prob.duration, NODES)
    q0 = prob.q0
    guesses = []
    hold = np.tile(q0, (nlp.times.size, 1))
    states = np.vstack((hold.T, np.zeros((4, nlp.times.size))))
    guesses.append(("static", nlp.pack(np.tile(static, (NODES, 1)), states)))
    end = np.radians([-25.0, -15.0, 5.0, 5.0])
    specs = [("push-off", end, 3.0, 0.0)]
    for i in range(max(0, count - 2)):
        lo = np.radians([-50.0, -40.0, 0.0, 0.0])
        hi = np.radians([0.0, 30.0, 60.0, 60.0])
        specs.append((f"random-{i + 1}", rng.uniform(lo, hi), rng.uniform(1.5, 5.0),
                      rng.uniform(0.0, 0.15)))
    for label, q_end, power, dip in specs[:max(0, count - 1)]:
        path = angle_path(q0, q_end, prob.duration, power, dip)
        nodes = inverse_dynamics(model, prob, path, knots)
        for j, name in enumerate(JOINTS):
            if j not in nlp.free_idx:
                nodes[:, j] = prob.locked[name]
        qs = np.array([np.concatenate(path(t)[:2]) for t in nlp.times]).T
        guesses.append((label, nlp.pack(nodes, qs)))
    return guesses[:count]


def guess_from_file(path, prob, nlp):
    """A warm start from a settings file: its nodes (locked curves replaced
    by this problem's) and the states of its `jumper simulate` run."""
    with open(path, "rb") as fh:
        s = tomllib.load(fh)
    nodes = np.array([s["controls"][n] for n in JOINTS], dtype=float).T
    for j, name in enumerate(JOINTS):
        if j not in nlp.free_idx:
            nodes[:, j] = prob.locked[name]
    _, data, _, _ = resimulate(path, prob)
    states = np.array([np.interp(nlp.times, data["t"], data[f"{v}_{n}"])
                       for v in "qu" for n in JOINTS])
    return (f"file {os.path.basename(path)}", nlp.pack(nodes, states))


# ---------------------------------------------------------------- I/O
def jumper_init(prob, path):
    """`jumper init` at the pose with the passive switches: the static torques."""
    a, k, h = prob.pose_deg
    cmd = [JUMPER, "init", "--ankle", str(a), "--knee", str(k), "--hip", str(h), "-o", path]
    cmd += ["--ground"] * prob.ground + ["--ligament"] * prob.ligament
    subprocess.run(cmd, check=True, capture_output=True)
    with open(path, "rb") as fh:
        s = tomllib.load(fh)
    return np.array([s["controls"][name][0] for name in JOINTS])


def static_torques(model, prob):
    """The torques that hold the pose still, from our equations (u' = 0)."""
    T = inverse_dynamics(model, prob, lambda t: (prob.q0, np.zeros(4), np.zeros(4)), [0.0])
    return T[0]


def write_settings(path, prob, nodes, note):
    """A jumper-settings/1 file (floats in round-trip repr); with locked
    curves an [optimize] table naming the free ones."""
    lines = [f"# {line}" for line in note] + ['format = "jumper-settings/1"', "", "[pose]"]
    lines += [f"{n} = {v!r}" for n, v in zip(JOINTS[1:], prob.pose_deg)]
    lines += ["", "[passive]", f"ground = {str(prob.ground).lower()}",
              f"ligament = {str(prob.ligament).lower()}", "", "[controls]",
              f"duration = {prob.duration!r}"]
    lines += [f"{n:5} = [{', '.join(repr(float(x)) for x in nodes[:, j])}]"
              for j, n in enumerate(JOINTS)]
    if len(prob.free) < 4:
        lines += ["", "[optimize]",
                  f"free_curves = [{', '.join(json.dumps(c) for c in prob.free)}]"]
    tmp = path + ".tmp"
    with open(tmp, "w") as fh:
        fh.write("\n".join(lines) + "\n")
    os.replace(tmp, path)


def resimulate(path, prob):
    """`jumper simulate --json --out DIR` on the file; the violations of
    its 1 ms time series, computed as problem.rs `scan` does."""
    with tempfile.TemporaryDirectory(prefix="casadi_jump_") as out:
        run = subprocess.run([JUMPER, "simulate", "--settings", path, "--json", "--out", out],
                             check=True, capture_output=True, text=True)
        summary = json.loads(run.stdout)
        data = np.genfromtxt(os.path.join(out, "timeseries.csv"), delimiter=",", names=True)
    env = 0.0
    for name in JOINTS:
        t0e, wme, t0f, wmf = ENVELOPE[name]
        for u, T in zip(data["u_" + name], data["T_" + name]):
            hi = envelope_torque_np(t0e, wme, -u)
            lo = -envelope_torque_np(t0f, wmf, u)
            env = max(env, T - hi, lo - T)
    fn, ft = data["F_N"], data["F_T"]
    joint = 0.0
    for i, (lo, hi) in enumerate(JOINT_RANGES):
        qd = np.degrees(data["q_" + JOINTS[i]])
        joint = max(joint, float(np.max(lo - qd)))
        if not (i == 0 and prob.ground):
            joint = max(joint, float(np.max(qd - hi)))
    for v in summary["hyperextension"] + summary["hyperflexion"]:
        joint = max(joint, abs(v["extreme_deg"] - v["limit_deg"]), LIMIT_TOLERANCE_DEG)
    viol = {"envelope_Nm": max(env, 0.0), "pull_N": max(0.0, float(np.max(-fn))),
            "friction_N": max(0.0, float(np.max(np.abs(ft) - MU * fn))),
            "final_F_N": abs(float(fn[-1])), "final_F_T": abs(float(ft[-1])),
            "joint_range_deg": max(joint, 0.0)}
    tols = {"envelope_Nm": TOL_TORQUE, "pull_N": TOL_FORCE, "friction_N": TOL_FORCE,
            "final_F_N": TOL_FINAL, "final_F_T": TOL_FINAL, "joint_range_deg": TOL_ANGLE_DEG}
    feasible = all(viol[k] <= tols[k] for k in viol)
    return summary, data, viol, feasible


def force_shape(t, fn, h):
    """Whether the push-off has a countermovement: the mass centre dips
    below its start (more than 1 mm) and F_N falls below body weight
    (by more than 5 %) before its peak."""
    peak = int(np.argmax(fn))
    lowest = int(np.argmin(h))
    dip = float(h[0] - h[lowest])
    unweight = float(np.min(fn[:peak + 1]) / BODY_WEIGHT)
    counter = dip > 1e-3 and unweight < 0.95
    return {"countermovement": counter, "com_dip_m": dip,
            "lowest_com_time_s": float(t[lowest]),
            "min_F_N_before_peak_bw": unweight, "peak_time_s": float(t[peak])}


def resimulation_report(path, prob):
    """The numbers of the brief for a settings file: `jumper simulate`'s
    height and forces, the constraint violations, the force curve's shape."""
    summary, data, viol, feasible = resimulate(path, prob)
    return summary, data, {
        "settings": path, "max_jump_height": summary["max_jump_height"],
        "violations": viol, "feasible": feasible,
        "takeoff_time": summary["normal_force_zero_time"],
        "peak_F_N_bw": summary["max_normal_force"] / summary["body_weight"],
        "peak_F_N_time": summary["max_normal_force_time"],
        "final_F_N": summary["final_normal_force"],
        "final_F_T": summary["final_tangential_force"],
        "com_rise_at_tf_m": summary["final_height"] - summary["standing_height"],
        "final_vertical_velocity": summary["final_vertical_velocity"],
        "shape": force_shape(data["t"], data["F_N"], data["H"])}


def check_file(path):
    """`--check`: the re-simulation report of any settings file."""
    with open(path, "rb") as fh:
        s = tomllib.load(fh)
    pas = s.get("passive", {})
    pose = s.get("pose", {})
    prob = Problem(ground=bool(pas.get("ground", False)),
                   ligament=bool(pas.get("ligament", False)), free=JOINTS,
                   pose_deg=tuple(pose.get(n, d) for n, d in
                                  zip(JOINTS[1:], (30.0, 80.0, 90.0))))
    return resimulation_report(path, prob)[2]


# ---------------------------------------------------------------- main
def solve(model, prob, starts, seed, max_iter, verbose, guess_files=(), stages=None):
    with tempfile.TemporaryDirectory() as d:
        static_rust = jumper_init(prob, os.path.join(d, "init.toml"))
    static = static_torques(model, prob)
    assert np.allclose(static, static_rust, rtol=1e-9, atol=1e-9), (static, static_rust)
    prob.locked = {name: [float(static_rust[j])] * NODES for j, name in enumerate(JOINTS)}
    t_build = time.perf_counter()
    nlp = NLP(model, prob)
    solver = nlp.solver(max_iter, 5 if verbose else 0)
    t_build = time.perf_counter() - t_build
    lbx, ubx = nlp.bounds()
    runs = []
    guesses = [guess_from_file(f, prob, nlp) for f in guess_files]
    guesses += initial_guesses(model, prob, nlp, static_rust, starts, seed)
    # Ground torque on: a continuation over the rounding of its kinks (N m,
    # rad), warm-started stage by stage; the last is exact to 0.007 N m.
    stages = (stages or GROUND_STAGES) if prob.ground else [(1.0, 1.0)]  # unused without ground
    for label, x0 in guesses:
        t0 = time.perf_counter()
        x, lam_x, lam_g, iters, status = np.clip(x0, lbx, ubx), 0.0, 0.0, 0, []
        heights = []
        for k, stage in enumerate(stages):
            warm = {} if k == 0 else {"lam_x0": lam_x, "lam_g0": lam_g}
            sol = solver(x0=x, p=stage, lbx=lbx, ubx=ubx, lbg=nlp.lbg, ubg=nlp.ubg, **warm)
            st = solver.stats()
            x, lam_x, lam_g = sol["x"], sol["lam_x"], sol["lam_g"]
            iters += st["iter_count"]
            status.append(st["return_status"])
            heights.append(float(nlp.height_f(x)))
        wall = time.perf_counter() - t0
        x = np.array(x, dtype=float).ravel()
        gv = np.array(nlp.g_f(x, stages[-1]), dtype=float).ravel()
        infeas = float(np.max(np.concatenate((nlp.lbg - gv, gv - nlp.ubg, [0.0]))))
        runs.append({"start": label, "status": status[-1], "stage_status": status,
                     "stage_heights": heights,
                     "success": bool(st["success"]), "iterations": iters,
                     "seconds": wall, "height": float(nlp.height_f(x)),
                     "max_scaled_infeasibility": infeas, "x": x})
        print(f"  start {label:10s}: {status[-1]:28s} {iters:5d} it "
              f"{wall:6.1f} s  H_max {runs[-1]['height']:.5f} m", file=sys.stderr)
    return nlp, runs, t_build


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--ground", action="store_true", help="ground-contact torque on")
    ap.add_argument("--ligament", action="store_true", help="ligament torques on")
    ap.add_argument("--free", default="toe,ankle,knee,hip",
                    help="free curves (others locked at the static torques), e.g. knee,hip")
    ap.add_argument("--starts", type=int, default=3, help="initial guesses (static, "
                    "push-off, then random)")
    ap.add_argument("--seed", type=int, default=1, help="seed of the random guesses")
    ap.add_argument("--intervals", type=int, default=8, help="mesh pieces per spline interval")
    ap.add_argument("--degree", type=int, default=3, help="Radau points per piece")
    ap.add_argument("--relaxed", action="store_true",
                    help="Rust tolerances (1 N, 1 N m, 0.005 deg) instead of strict constraints")
    ap.add_argument("--guess", action="append", default=[], metavar="FILE",
                    help="also start from this settings file (its nodes and the states "
                    "of its simulation); repeatable")
    ap.add_argument("--max-iter", type=int, default=3000)
    ap.add_argument("--ground-stages", type=lambda v: [tuple(map(float, p.split(":")))
                                                       for p in v.split(",")],
                    metavar="T:Q,...", help="rounding widths of the ground torque's "
                    "kinks per continuation stage (N m:rad; default 10:1e-3,1:1e-4,0.01:1e-6)")
    ap.add_argument("--out", help="write the best optimum to this settings file "
                    "(and re-simulate it with target/release/jumper)")
    ap.add_argument("--json", help="write the run's numbers to this JSON file")
    ap.add_argument("--verbose", action="store_true", help="IPOPT's iteration log")
    ap.add_argument("--envelopes", choices=sorted(ENVELOPE_TABLES), default="default",
                    help="torque-velocity envelopes: envelope.rs Envelopes::DEFAULT "
                    "(default) or Envelopes::PREVIOUS")
    ap.add_argument("--check", metavar="FILE", help="only re-simulate FILE (any settings "
                    "file, e.g. a `jumper optimize` result) and check it")
    args = ap.parse_args()
    global ENVELOPE
    ENVELOPE = ENVELOPE_TABLES[args.envelopes]
    print(f"envelopes: {args.envelopes} (envelope.rs Envelopes::{args.envelopes.upper()})",
          file=sys.stderr)
    if args.check:
        print(json.dumps(check_file(args.check), indent=1))
        return
    free = tuple(c.strip() for c in args.free.split(",") if c.strip())
    if not free or any(c not in JOINTS for c in free):
        ap.error(f"--free: curve names from {', '.join(JOINTS)}")
    if not os.path.exists(JUMPER):
        ap.error(f"{JUMPER} missing: cargo build --release -p jumper")
    prob = Problem(ground=args.ground, ligament=args.ligament,
                   free=tuple(c for c in JOINTS if c in free),
                   intervals=args.intervals, degree=args.degree, relaxed=args.relaxed)
    t0 = time.perf_counter()
    model = casadi_model()
    t_model = time.perf_counter() - t0
    print(f"ground {prob.ground}, ligament {prob.ligament}, free {','.join(prob.free)}, "
          f"mesh {prob.intervals} x 9 pieces, Radau degree {prob.degree}, "
          f"{'relaxed' if prob.relaxed else 'strict'} constraints", file=sys.stderr)
    nlp, runs, t_build = solve(model, prob, args.starts, args.seed, args.max_iter,
                               args.verbose, args.guess, args.ground_stages)
    ok = [r for r in runs if r["success"]] or runs
    best = max(ok, key=lambda r: r["height"])
    nodes = np.array(nlp.nodes_f(best["x"]))
    report = {"envelopes": args.envelopes,
              "ground_stages": (args.ground_stages or GROUND_STAGES) if prob.ground else None,
              "ground": prob.ground, "ligament": prob.ligament, "free": list(prob.free),
              "intervals": prob.intervals, "degree": prob.degree, "relaxed": prob.relaxed,
              "variables": int(nlp.x.numel()), "constraints": int(nlp.g.numel()),
              "model_seconds": t_model, "build_seconds": t_build,
              "starts": [{k: v for k, v in r.items() if k != "x"} for r in runs],
              "best_start": best["start"], "collocation_height": best["height"],
              "nodes": {n: nodes[:, j].tolist() for j, n in enumerate(JOINTS)}}
    if args.out:
        note = [f"Direct-collocation optimum (bench/python/casadi_jump.py): ground "
                f"{prob.ground}, ligament {prob.ligament}, free {','.join(prob.free)},",
                f"Radau degree {prob.degree}, {prob.intervals} pieces per spline interval, "
                f"{'relaxed' if prob.relaxed else 'strict'} constraints, envelopes "
                f"{args.envelopes}; collocation "
                f"H_max {best['height']:.6f} m."]
        write_settings(args.out, prob, nodes, note)
        summary, data, resim = resimulation_report(args.out, prob)
        X = np.array(nlp.states_f(best["x"]))
        q_sim = np.array([np.interp(nlp.times, data["t"], data["q_" + n]) for n in JOINTS])
        resim["height_difference_m"] = summary["max_jump_height"] - best["height"]
        resim["max_angle_difference_deg"] = float(np.degrees(np.max(np.abs(q_sim - X[:4]))))
        report["resimulation"] = resim
    text = json.dumps(report, indent=1)
    if args.json:
        with open(args.json, "w") as fh:
            fh.write(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
