"""A start for the activated optimizer: excitation nodes that make the
activated generators reproduce a torque-driven jump's torques, by inverting
the torque-velocity scaling (a = T / (P s(w)) along the jump) and seed Eq. 3
(x from a and a', the positive root of Eq. 3's quadratic in x).

Usage (from the repository root; prints a settings file with `[activation]`):

    jumper simulate -s FILE --out DIR
    python3 jumper/benches/activation_start.py DIR/timeseries.csv FILE > start.toml
    jumper optimize -s start.toml

Assumes the default envelopes (`Envelopes::DEFAULT`, jumper/src/optimize/
envelope.rs) and the default `[activation]` table (20 ms rise, 200 ms fall,
peaks E T0, torque-velocity on); NOTES.md (optimize, session 16) has what
it gave. Written when each activation started at its excitation at t = 0;
since session 18 the activations start at the levels that hold the pose,
so a jump whose first torques are far from static (an optimum's) starts
slower than its torque-driven model here assumes.
"""
import csv, sys, math, re
# Envelopes::DEFAULT: curvature, eccentric ratio, eccentric slope ratio.
K, E, R = 0.3, 1.4, 4.3
ENV = {  # joint: (ext T0, ext wmax, flex T0, flex wmax)
 'toe': (300, 20, 60, 20), 'ankle': (280, 30.8, 96, 17.3),
 'knee': (470, 20, 250, 26.6), 'hip': (470, 9.0, 330, 9.2)}
# ActivationDynamics::PANDY_2001_SLOW, s.
TR, TF = 0.020, 0.200
def hill(t0, wmax, w):
    if w >= wmax: return 0.0
    if w >= 0: x = w / wmax; return t0 * (1 - x) / (1 + x / K)
    we = (E - 1) * wmax / (R * (1 + 1 / K))
    return t0 * (E - (E - 1) * we / (we - w))
def excitation(a, adot):
    # a' = (x^2 - x a)/TR + (x - a)/TF  ->  x^2/TR + x (1/TF - a/TR) - (a/TF + a') = 0
    b = 1 / TF - a / TR; c = -(a / TF + adot)
    disc = b * b - 4 * c / TR
    if disc < 0: return 0.0
    x = (-b + math.sqrt(disc)) / (2 / TR)
    return min(max(x, 0.0), 1.0)
rows = list(csv.DictReader(open(sys.argv[1])))
t = [float(r['t']) for r in rows]
out = {}
for j, (e0, ew, f0, fw) in ENV.items():
    u = [float(r['u_' + j]) for r in rows]
    T = [float(r['T_' + j]) for r in rows]
    ae = [max(Ti, 0) / max(hill(e0, ew, -ui), 1e-9) for Ti, ui in zip(T, u)]
    af = [max(-Ti, 0) / max(hill(f0, fw, ui), 1e-9) for Ti, ui in zip(T, u)]
    ae = [min(a, 1.0) for a in ae]; af = [min(a, 1.0) for a in af]
    nodes = []
    for k in range(10):
        tk = k * t[-1] / 9
        i = min(range(len(t)), key=lambda n: abs(t[n] - tk))
        i0, i1 = max(i - 5, 0), min(i + 5, len(t) - 1)
        def rate(a): return (a[i1] - a[i0]) / (t[i1] - t[i0])
        xe = excitation(ae[i], rate(ae)); xf = excitation(af[i], rate(af))
        nodes.append(xe * e0 if xe >= xf else -xf * f0)
    out[j] = nodes
src = open(sys.argv[2]).read()
for j, nodes in out.items():
    src = re.sub(r'^%s = \[.*\]$' % j, '%s = [%s]' % (j, ', '.join('%.6f' % v for v in nodes)), src, flags=re.M)
print(src + '\n[activation]\n')
