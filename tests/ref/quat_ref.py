#!/usr/bin/python3
"""Reference vectors for the quaternion algebra, computed with scipy.spatial.transform.

Writes one case a line: `OP in1 in2 ... : out1 out2 ...` (numbers in %.17g), read by
tests/unit/test_quat.c (float and double) and tests/unit/test_qfix.c (ops starting
with "fix", whose inputs lie on the Q1.30 grid so the reference sees the exact values
the fixed-point code gets).

Quaternions are written scalar first (w, x, y, z), the project's order; scipy is scalar
last, so every conversion goes through wxyz()/xyzw(). Random and edge cases: angles at
and near 0 and pi, antipodal slerp ends, gimbal-lock Euler angles.

usage: quat_ref.py [-o FILE] [--seed N] [--n N]
"""
import argparse
import sys
import warnings

import numpy as np
from scipy.spatial.transform import Rotation as Rot
from scipy.spatial.transform import Slerp

Q30 = 2.0 ** 30


def wxyz(q):
    return np.array([q[3], q[0], q[1], q[2]])


def xyzw(q):
    return np.array([q[1], q[2], q[3], q[0]])


def rq(r):
    """scipy rotation -> scalar-first quaternion with w >= 0."""
    q = wxyz(r.as_quat())
    return -q if q[0] < 0 else q


def quant(x):
    return np.round(np.asarray(x, dtype=float) * Q30) / Q30


class Out:
    def __init__(self, f):
        self.f = f
        self.count = {}

    def put(self, op, ins, outs):
        ins = np.concatenate([np.ravel(np.asarray(a, dtype=float)) for a in ins]) if ins else []
        outs = np.concatenate([np.ravel(np.asarray(a, dtype=float)) for a in outs])
        self.f.write(op + " " + " ".join("%.17g" % v for v in ins) + " : " +
                     " ".join("%.17g" % v for v in outs) + "\n")
        self.count[op] = self.count.get(op, 0) + 1


def rand_quats(rng, n):
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1)[:, None]
    return q


def edge_angles():
    # near 0 and near pi, where naive formulas lose digits or divide by ~0
    return [0.0, 1e-12, 1e-9, 1e-6, 1e-4, 1e-2, 0.5, 1.0, 2.0, 3.0, np.pi - 1e-3,
            np.pi - 1e-6, np.pi - 1e-9, np.pi]


def unit(v):
    return v / np.linalg.norm(v)


def quats_with_edges(rng, n):
    qs = list(rand_quats(rng, n))
    for a in edge_angles():
        ax = unit(rng.normal(size=3))
        qs.append(rq(Rot.from_rotvec(ax * a)))
        qs.append(rq(Rot.from_rotvec(np.array([1.0, 0, 0]) * a)))
        qs.append(rq(Rot.from_rotvec(np.array([0, 0, 1.0]) * a)))
    return [np.array(q) for q in qs]


SEQS = ["xyz", "xzy", "yxz", "yzx", "zxy", "zyx", "xyx", "xzx", "yxy", "yzy", "zxz", "zyz"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("-o", "--output", default="-")
    ap.add_argument("--seed", type=int, default=20261214)
    ap.add_argument("--n", type=int, default=300, help="random cases per operation")
    a = ap.parse_args()
    warnings.filterwarnings("ignore", message="Gimbal lock")
    rng = np.random.default_rng(a.seed)
    f = sys.stdout if a.output == "-" else open(a.output, "w")
    o = Out(f)
    n = a.n

    qs = quats_with_edges(rng, n)
    # product, rotation of a vector, matrix both ways, rotation vector both ways, angle
    for i, q in enumerate(qs):
        p = qs[(i * 7 + 3) % len(qs)]
        r = Rot.from_quat(xyzw(q))
        o.put("mul", [q, p], [wxyz((r * Rot.from_quat(xyzw(p))).as_quat())])
        v = rng.normal(size=3) * 3
        o.put("rotate", [q, v], [r.apply(v)])
        o.put("to_mat", [q], [r.as_matrix()])
        o.put("from_mat", [r.as_matrix()], [rq(r)])
        o.put("to_rotvec", [q], [Rot.from_quat(xyzw(q)).as_rotvec()])
        o.put("angle", [q], [r.magnitude()])
        o.put("dist", [q, p], [(r.inv() * Rot.from_quat(xyzw(p))).magnitude()])
        o.put("conj", [q], [rq(r.inv()) * (1 if q[0] >= 0 else -1)])
    for ang in list(rng.uniform(0, np.pi, n)) + edge_angles():
        ax = rng.normal(size=3)
        rv = unit(ax) * ang
        ref = Rot.from_rotvec(rv)
        o.put("from_rotvec", [rv], [rq(ref)])
        o.put("from_axis_angle", [ax, [ang]], [rq(ref)])
        # exp of the pure quaternion (0, v) is the rotation by 2|v|; log is its inverse
        o.put("exp", [rv / 2], [rq(ref)])
        o.put("log", [rq(ref)], [ref.as_rotvec() / 2])
    # slerp: random pairs, tiny separations, and ends given in opposite hemispheres
    for i in range(n):
        qa, qb = rand_quats(rng, 2)
        kind = i % 4
        if kind == 1:
            qb = rq(Rot.from_quat(xyzw(qa)) * Rot.from_rotvec(unit(rng.normal(size=3)) * 10 ** rng.uniform(-9, -3)))
        elif kind == 2:
            qb = -rq(Rot.from_quat(xyzw(qa)) * Rot.from_rotvec(unit(rng.normal(size=3)) * rng.uniform(0, 3)))
        elif kind == 3:
            qb = -qa + rng.normal(size=4) * 1e-7  # antipodal end: the same rotation
            qb = qb / np.linalg.norm(qb)
        t = rng.uniform(0, 1) if i % 5 else float(i % 2)
        s = Slerp([0.0, 1.0], Rot.from_quat(np.array([xyzw(qa), xyzw(qb)])))
        o.put("slerp", [qa, qb, [t]], [rq(s(t))])
    # two-reflection form (A.B, A x B) and the shortest arc between two vectors
    for i in range(n):
        va, vb = rng.normal(size=3), rng.normal(size=3)
        if i % 10 == 1:
            vb = -va + rng.normal(size=3) * 1e-4  # nearly antiparallel: still unique
        if i % 10 == 2:
            vb = va * 2 + rng.normal(size=3) * 1e-8  # nearly parallel
        ua, ub = unit(va), unit(vb)
        th = np.arctan2(np.linalg.norm(np.cross(ua, ub)), np.dot(ua, ub))
        axis = unit(np.cross(ua, ub))
        o.put("from_reflections", [va, vb], [rq(Rot.from_rotvec(axis * 2 * th))])
        o.put("from_two_vectors", [va, vb], [rq(Rot.from_rotvec(axis * th))])
    # Euler angles, 12 orders each intrinsic (upper case) and extrinsic
    for seq in SEQS:
        proper = seq[0] == seq[2]
        for name in (seq, seq.upper()):
            for i in range(n // 6):
                q = rand_quats(rng, 1)[0]
                r = Rot.from_quat(xyzw(q))
                o.put("to_euler_" + name, [q], [r.as_euler(name)])
                ang = rng.uniform(-np.pi, np.pi, 3)
                ang[1] = rng.uniform(0, np.pi) if proper else rng.uniform(-np.pi / 2, np.pi / 2)
                o.put("from_euler_" + name, [ang], [rq(Rot.from_euler(name, ang))])
            # gimbal lock: middle angle at and next to its singular values, inside its
            # range. Near lock scipy 1.10's as_euler (matrix based) is good to ~1e-8 only,
            # so the reference angles are the generating ones (exact truth; at lock itself
            # the outer pair is not unique and the test judges the rotation).
            locks = [(0.0, 1), (np.pi, -1)] if proper else [(np.pi / 2, -1), (-np.pi / 2, 1)]
            for lk, inward in locks:
                for d in [0.0, 1e-9, 1e-7, 1e-5, 1e-3, 1e-2]:
                    ang = np.array([rng.uniform(-3, 3), lk + inward * d, rng.uniform(-3, 3)])
                    r = Rot.from_euler(name, ang)
                    o.put("from_euler_" + name, [ang], [rq(r)])
                    o.put("to_euler_" + name, [rq(r)], [ang])

    # fixed point: inputs on the Q1.30 grid; references from those exact values
    fq = [quant(q) for q in quats_with_edges(rng, n)]
    for i, q in enumerate(fq):
        p = fq[(i * 5 + 1) % len(fq)]
        nq, npn = np.linalg.norm(q), np.linalg.norm(p)
        r, rp = Rot.from_quat(xyzw(q)), Rot.from_quat(xyzw(p))
        # scipy normalizes; the product of the raw inputs is |q||p| times that of the units
        o.put("fixmul", [q, p], [wxyz((r * rp).as_quat()) * nq * npn])
        v = quant(rng.uniform(-1, 1, 3) * 0.9)
        o.put("fixrotate", [q, v], [r.apply(v)])
        o.put("fixto_mat", [q], [r.as_matrix()])
        m = quant(r.as_matrix())
        o.put("fixfrom_mat", [m], [rq(Rot.from_matrix(m))])
        raw = quant(q * rng.uniform(0.3, 1.9))
        o.put("fixnormalize", [raw], [wxyz(Rot.from_quat(xyzw(raw)).as_quat()) * (1 if raw @ wxyz(Rot.from_quat(xyzw(raw)).as_quat()) >= 0 else -1)])
    for ang in list(rng.uniform(0, 2, n)) + [0, 1e-9, 1e-6, 1e-3, 0.5, 1.0, 1.999]:
        rv = quant(unit(rng.normal(size=3)) * ang)
        o.put("fixfrom_rotvec", [rv], [rq(Rot.from_rotvec(rv))])
    if f is not sys.stdout:
        f.close()
    sys.stderr.write("quat_ref.py: %d cases (%s)\n" % (sum(o.count.values()), ", ".join(
        "%s %d" % kv for kv in sorted(o.count.items()) if not kv[0].startswith(("to_euler_", "from_euler_")))))


if __name__ == "__main__":
    main()
