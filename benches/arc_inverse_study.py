"""A study for a faster f32 arc-length solve (docs/benchmarks.md, "A plan
for 0.3"): on each panel, the speed's interpolant at the 8-node
Gauss-Legendre nodes, P (degree 7), and its integral S (degree 8), which
the f64 panels already have the speeds for. Newton's steps on S and P need
no square root, where the present solve takes six a step.

It measures, on hair-like Catmull-Rom strands (duplicated ends, as
`splajn::workload::groom` grows them):
- how far S is from the true arc length inside a panel (relative to the
  segment's length), with a panel halved once where P misses the speed at
  the 5-node rule's nodes by more than CHECK of the length;
- the f32 rounding of S by Horner's rule (separate multiplies and adds).

Run: python benches/arc_inverse_study.py [CHECK [STRANDS]] (NumPy only).
"""
import sys

import numpy as np

CHECK = float(sys.argv[1]) if len(sys.argv) > 1 else 1e-7
STRANDS = int(sys.argv[2]) if len(sys.argv) > 2 else 150
rng = np.random.default_rng(1)
X8, W8 = np.polynomial.legendre.leggauss(8)
X5, _ = np.polynomial.legendre.leggauss(5)
XR, WR = np.polynomial.legendre.leggauss(40)
NODES8, NODES5 = (X8 + 1) / 2, (X5 + 1) / 2
# P's monomial coefficients from its values at the 8 nodes.
FIT = np.linalg.inv(np.vander(NODES8, 8, increasing=True))


def strand(n=32):
    """A strand as the groom grows one: from a root on the upper hemisphere,
    bending down, with a little noise."""
    th, z = rng.random() * 2 * np.pi, rng.random() * 0.9 + 0.1
    r = np.sqrt(1 - z * z)
    p = np.array([r * np.cos(th), z, r * np.sin(th)])
    d, step, pts = p.copy(), (0.6 + 0.4 * rng.random()) / (n - 1), []
    for _ in range(n):
        pts.append(p.copy())
        d = d + np.array([0.05 * (rng.random() - 0.5), -0.25, 0.05 * (rng.random() - 0.5)])
        d /= np.linalg.norm(d)
        p = p + d * step
    return np.array(pts)


def segments(points):
    """Catmull-Rom segments with duplicated ends, as power coefficients."""
    q = np.vstack([points[:1], points, points[-1:]])
    for i in range(1, len(q) - 2):
        p0, p1, p2, p3 = q[i - 1], q[i], q[i + 1], q[i + 2]
        m1, m2 = (p2 - p0) / 2, (p3 - p1) / 2
        yield np.array([p1, m1, -3 * p1 + 3 * p2 - 2 * m1 - m2, 2 * p1 - 2 * p2 + m1 + m2])


def speed(c, t):
    t = np.atleast_1d(t)
    return np.linalg.norm(c[1][None, :] + np.outer(2 * t, c[2]) + np.outer(3 * t * t, c[3]), axis=1)


def length(c, t):
    """The arc length from 0 to t: 40-node rules on 8 pieces (exact here)."""
    e = np.linspace(0, t, 9)
    return sum((b - a) / 2 * np.dot(WR, speed(c, (a + b) / 2 + (b - a) / 2 * XR)) for a, b in zip(e[:-1], e[1:]))


def fit(c, a, b):
    """S's coefficients on the panel [a, b] in its own x in [0, 1]."""
    p = FIT @ (speed(c, a + (b - a) * NODES8) * (b - a))
    return np.concatenate([[0.0], p / np.arange(1, 9)]), p


def horner_f32(coefficients, x):
    x, r = np.float32(x), np.float32(coefficients[-1])
    for k in coefficients[-2::-1]:
        r = np.float32(np.float32(r * x) + np.float32(k))
    return float(r)


ts = np.linspace(0, 1, 33)
errors, roundings, halved, count = [], [], 0, 0
for _ in range(STRANDS):
    for c in segments(strand()):
        count += 1
        total = length(c, 1.0)
        _, p = fit(c, 0.0, 1.0)
        panels = [(0.0, 1.0)]
        if np.max(np.abs(np.polyval(p[::-1], NODES5) - speed(c, NODES5))) > CHECK * total:
            panels, halved = [(0.0, 0.5), (0.5, 1.0)], halved + 1
        worst = rounding = 0.0
        for a, b in panels:
            s, _ = fit(c, a, b)
            start = length(c, a)
            for t in ts[(ts >= a) & (ts <= b)]:
                x = (t - a) / (b - a)
                exact = np.polyval(s[::-1], x)
                worst = max(worst, abs(start + exact - length(c, t)) / total)
                rounding = max(rounding, abs(horner_f32(s / total, x) - exact / total))
        errors.append(worst)
        roundings.append(rounding)
e, r = np.array(errors), np.array(roundings)
print(f"{count} segments, check {CHECK:.0e}: {100 * halved / count:.1f} % halved")
print(f"S against the arc length (of the segment's): median {np.median(e):.1e}, 99th percentile {np.percentile(e, 99):.1e}, max {e.max():.1e}")
print(f"S's f32 Horner rounding (of the length): median {np.median(r):.1e}, max {r.max():.1e}; 2^-24 = {2.0**-24:.1e}")
