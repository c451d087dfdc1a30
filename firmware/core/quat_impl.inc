/* Body of the quaternion algebra, included by quat.c once per scalar type.
 * The includer defines: R (scalar), Q, V, M (types), F(name) (quaternion function name),
 * FV(name) (vector function name), SQRT, SIN, COS, ATAN2, FABS, HYPOT, EPS (unit roundoff),
 * PI, and QT_DEF / QT_LOCAL (storage of the public and the helper functions: empty and
 * static in quat.c; static inline in a module that wants private inlinable copies). */

QT_DEF V FV(make)(R x, R y, R z) { V v = {x, y, z}; return v; }
QT_DEF V FV(add)(V a, V b) { return FV(make)(a.x + b.x, a.y + b.y, a.z + b.z); }
QT_DEF V FV(sub)(V a, V b) { return FV(make)(a.x - b.x, a.y - b.y, a.z - b.z); }
QT_DEF V FV(scale)(V a, R s) { return FV(make)(a.x * s, a.y * s, a.z * s); }
QT_DEF R FV(dot)(V a, V b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
QT_DEF V FV(cross)(V a, V b)
{
    return FV(make)(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
}
QT_DEF R FV(norm)(V a) { return SQRT(FV(dot)(a, a)); }
QT_DEF V FV(normalize)(V a)
{
    R n = FV(norm)(a);
    if (!(n > (R)0)) return FV(make)(1, 0, 0);
    return FV(scale)(a, (R)1 / n);
}

QT_DEF Q F(make)(R w, R x, R y, R z) { Q q = {w, x, y, z}; return q; }
QT_DEF Q F(identity)(void) { return F(make)(1, 0, 0, 0); }

QT_DEF Q F(mul)(Q a, Q b)
{
    return F(make)(a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z,
                   a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
                   a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
                   a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w);
}

QT_DEF Q F(conj)(Q q) { return F(make)(q.w, -q.x, -q.y, -q.z); }
QT_DEF Q F(neg)(Q q) { return F(make)(-q.w, -q.x, -q.y, -q.z); }
QT_DEF R F(dot)(Q a, Q b) { return a.w * b.w + a.x * b.x + a.y * b.y + a.z * b.z; }
QT_DEF R F(norm)(Q q) { return SQRT(F(dot)(q, q)); }

QT_DEF Q F(inv)(Q q)
{
    R n2 = F(dot)(q, q);
    if (!(n2 > (R)0)) return F(identity)();
    R s = (R)1 / n2;
    return F(make)(q.w * s, -q.x * s, -q.y * s, -q.z * s);
}

QT_DEF Q F(normalize)(Q q)
{
    R n = F(norm)(q);
    if (!(n > (R)0)) return F(identity)();
    R s = (R)1 / n;
    return F(make)(q.w * s, q.x * s, q.y * s, q.z * s);
}

QT_DEF Q F(hemi)(Q q, Q ref) { return F(dot)(q, ref) < (R)0 ? F(neg)(q) : q; }

QT_LOCAL V F(vec)(Q q) { return FV(make)(q.x, q.y, q.z); }

QT_DEF V F(rotate)(Q q, V v)
{
    /* v' = v + w t + u x t with t = 2 u x v: 15 multiplies, no matrix. */
    V u = F(vec)(q);
    V t = FV(scale)(FV(cross)(u, v), (R)2);
    return FV(add)(FV(add)(v, FV(scale)(t, q.w)), FV(cross)(u, t));
}

QT_DEF M F(to_mat)(Q q)
{
    R xx = q.x * q.x, yy = q.y * q.y, zz = q.z * q.z;
    R xy = q.x * q.y, xz = q.x * q.z, yz = q.y * q.z;
    R wx = q.w * q.x, wy = q.w * q.y, wz = q.w * q.z;
    M m;
    m.m[0][0] = 1 - 2 * (yy + zz); m.m[0][1] = 2 * (xy - wz);     m.m[0][2] = 2 * (xz + wy);
    m.m[1][0] = 2 * (xy + wz);     m.m[1][1] = 1 - 2 * (xx + zz); m.m[1][2] = 2 * (yz - wx);
    m.m[2][0] = 2 * (xz - wy);     m.m[2][1] = 2 * (yz + wx);     m.m[2][2] = 1 - 2 * (xx + yy);
    return m;
}

QT_DEF V F(mat_apply)(M m, V v)
{
    return FV(make)(m.m[0][0] * v.x + m.m[0][1] * v.y + m.m[0][2] * v.z,
                    m.m[1][0] * v.x + m.m[1][1] * v.y + m.m[1][2] * v.z,
                    m.m[2][0] * v.x + m.m[2][1] * v.y + m.m[2][2] * v.z);
}

QT_DEF Q F(from_mat)(M m)
{
    /* Shepperd: build 4|c| * q from the largest of w, x, y, z so that no component is
     * obtained by dividing by a small number, then normalize (no square root of a
     * difference, so it is exact to rounding at 0 and at pi). */
    R t = m.m[0][0] + m.m[1][1] + m.m[2][2];
    Q q;
    if (t >= m.m[0][0] && t >= m.m[1][1] && t >= m.m[2][2]) {
        q = F(make)(1 + t, m.m[2][1] - m.m[1][2], m.m[0][2] - m.m[2][0], m.m[1][0] - m.m[0][1]);
    } else if (m.m[0][0] >= m.m[1][1] && m.m[0][0] >= m.m[2][2]) {
        q = F(make)(m.m[2][1] - m.m[1][2], 1 + m.m[0][0] - m.m[1][1] - m.m[2][2],
                    m.m[0][1] + m.m[1][0], m.m[0][2] + m.m[2][0]);
    } else if (m.m[1][1] >= m.m[2][2]) {
        q = F(make)(m.m[0][2] - m.m[2][0], m.m[0][1] + m.m[1][0],
                    1 + m.m[1][1] - m.m[0][0] - m.m[2][2], m.m[1][2] + m.m[2][1]);
    } else {
        q = F(make)(m.m[1][0] - m.m[0][1], m.m[0][2] + m.m[2][0], m.m[1][2] + m.m[2][1],
                    1 + m.m[2][2] - m.m[0][0] - m.m[1][1]);
    }
    if (q.w < 0) q = F(neg)(q);
    return F(normalize)(q);
}

/* sin(x)/x, accurate at every x including 0 (series below the point where the direct
 * quotient loses digits). */
QT_LOCAL R F(sinc)(R x)
{
    R x2 = x * x;
    if (FABS(x) < (R)1e-2) return 1 - x2 / 6 * (1 - x2 / 20 * (1 - x2 / 42));
    return SIN(x) / x;
}

QT_DEF Q F(exp)(V v)
{
    R n = FV(norm)(v);
    R s = F(sinc)(n);
    return F(make)(COS(n), v.x * s, v.y * s, v.z * s);
}

QT_DEF V F(log)(Q q)
{
    /* theta = atan2(|u|, w) and u * theta / |u|; theta/|u| -> 1/w as |u| -> 0
     * (series), so tiny rotations keep full relative precision. */
    V u = F(vec)(q);
    R n = FV(norm)(u);
    R f;
    if (n < (R)1e-2 * FABS(q.w) && q.w > 0) {
        R r2 = (n / q.w) * (n / q.w); /* atan(r)/r = 1 - r^2/3 + r^4/5 - r^6/7 ... */
        f = (1 - r2 * ((R)1 / 3 - r2 * ((R)1 / 5 - r2 * ((R)1 / 7 - r2 / 9)))) / q.w;
    } else if (n > 0) {
        f = ATAN2(n, q.w) / n;
    } else {
        f = 0; /* q = -1 (or 0): no defined axis; log taken as 0 */
    }
    return FV(scale)(u, f);
}

QT_DEF Q F(from_rotvec)(V r) { return F(exp)(FV(scale)(r, (R)0.5)); }

QT_DEF V F(to_rotvec)(Q q)
{
    if (q.w < 0) q = F(neg)(q);
    return FV(scale)(F(log)(q), (R)2);
}

QT_DEF Q F(from_axis_angle)(V axis, R angle)
{
    return F(from_rotvec)(FV(scale)(FV(normalize)(axis), angle));
}

QT_DEF R F(to_axis_angle)(Q q, V *axis)
{
    if (q.w < 0) q = F(neg)(q);
    V u = F(vec)(q);
    R n = FV(norm)(u);
    if (axis) *axis = n > 0 ? FV(scale)(u, (R)1 / n) : FV(make)(1, 0, 0);
    return 2 * ATAN2(n, q.w);
}

QT_DEF R F(angle)(Q q) { return 2 * ATAN2(FV(norm)(F(vec)(q)), FABS(q.w)); }

QT_DEF R F(dist)(Q a, Q b) { return F(angle)(F(mul)(F(conj)(a), b)); }

QT_DEF Q F(slerp)(Q a, Q b, R t)
{
    /* a (a* b)^t along the shorter arc, via log/exp: both are exact at tiny angles, so
     * no sin(theta) denominator appears. */
    Q d = F(mul)(F(conj)(a), b);
    if (d.w < 0) d = F(neg)(d);
    return F(normalize)(F(mul)(a, F(exp)(FV(scale)(F(log)(d), t))));
}

QT_DEF Q F(from_reflections)(V a, V b)
{
    a = FV(normalize)(a);
    b = FV(normalize)(b);
    V c = FV(cross)(a, b);
    return F(make)(FV(dot)(a, b), c.x, c.y, c.z);
}

QT_DEF Q F(from_two_vectors)(V from, V to)
{
    /* angle = atan2(|a x b|, a.b) about a x b. Unlike (1 + a.b, a x b) this has no
     * cancellation as a -> -b; there only the axis is ill-determined (by the inputs), and
     * at |a x b| = 0 any axis normal to a serves. */
    V a = FV(normalize)(from), b = FV(normalize)(to);
    V c = FV(cross)(a, b);
    R n = FV(norm)(c), d = FV(dot)(a, b);
    if (n == 0 && d < 0) {
        /* pick the coordinate axis least aligned with a */
        V e = FABS(a.x) <= FABS(a.y) && FABS(a.x) <= FABS(a.z) ? FV(make)(1, 0, 0)
              : FABS(a.y) <= FABS(a.z)                       ? FV(make)(0, 1, 0)
                                                               : FV(make)(0, 0, 1);
        V u = FV(normalize)(FV(cross)(a, e));
        return F(make)(0, u.x, u.y, u.z);
    }
    if (n == 0) return F(identity)();
    R h = ATAN2(n, d) / 2, s = SIN(h) / n;
    return F(make)(COS(h), c.x * s, c.y * s, c.z * s);
}

QT_LOCAL Q F(axis_rot)(unsigned axis, R angle)
{
    R h = angle / 2, s = SIN(h);
    Q q = F(make)(COS(h), 0, 0, 0);
    if (axis == 0) q.x = s;
    else if (axis == 1) q.y = s;
    else q.z = s;
    return q;
}

QT_DEF Q F(from_euler)(qt_euler_seq_t seq, const R e[3])
{
    Q q0 = F(axis_rot)(seq.axis[0], e[0]);
    Q q1 = F(axis_rot)(seq.axis[1], e[1]);
    Q q2 = F(axis_rot)(seq.axis[2], e[2]);
    if (seq.intrinsic) return F(mul)(F(mul)(q0, q1), q2);
    return F(mul)(F(mul)(q2, q1), q0);
}

QT_LOCAL R F(comp)(Q q, unsigned i) { return i == 0 ? q.x : i == 1 ? q.y : q.z; }

QT_LOCAL R F(wrap_pi)(R a)
{
    if (a < -PI) a += 2 * PI;
    else if (a > PI) a -= 2 * PI;
    return a;
}

QT_DEF int F(to_euler)(Q q, qt_euler_seq_t seq, R e[3])
{
    /* Bernardes & Viollet (2022), "Quaternion to Euler angles conversion: a direct,
     * general and computationally efficient method": one formula for all 12 orders.
     * Written for extrinsic order; an intrinsic sequence is the reversed extrinsic one. */
    unsigned i, j, k;
    int extrinsic = !seq.intrinsic;
    if (extrinsic) { i = seq.axis[0]; j = seq.axis[1]; k = seq.axis[2]; }
    else { i = seq.axis[2]; j = seq.axis[1]; k = seq.axis[0]; }
    int proper = i == k;
    if (proper) k = 3 - i - j;
    int sign = ((int)i - (int)j) * ((int)j - (int)k) * ((int)k - (int)i) / 2; /* +-1 */
    R a, b, c, d;
    if (proper) {
        a = q.w; b = F(comp)(q, i); c = F(comp)(q, j); d = F(comp)(q, k) * sign;
    } else {
        a = q.w - F(comp)(q, j);
        b = F(comp)(q, i) + F(comp)(q, k) * sign;
        c = F(comp)(q, j) + q.w;
        d = F(comp)(q, k) * sign - F(comp)(q, i);
    }
    R ang[3];
    ang[1] = 2 * ATAN2(HYPOT(c, d), HYPOT(a, b));
    /* Degenerate when the middle angle is 0 or pi (before the Tait-Bryan shift):
     * only the sum or difference of the outer angles is defined. */
    /* Only at (numerically) exact lock: snapping earlier would move the rotation by the
     * distance to lock, while the general formula stays exact next to it. */
    R tol = 8 * EPS;
    int lock = 0;
    if (FABS(ang[1]) <= tol) lock = 1;
    else if (FABS(ang[1] - PI) <= tol) lock = 2;
    R hs = ATAN2(b, a), hd = ATAN2(d, c);
    if (!lock) {
        ang[0] = hs - hd;
        ang[2] = hs + hd;
    } else if (extrinsic) {
        /* only ang0 + ang2 = 2 hs (lock 1) or ang2 - ang0 = 2 hd (lock 2) is defined: the
         * caller's third angle is set to 0 */
        ang[2] = 0;
        ang[0] = lock == 1 ? 2 * hs : -2 * hd;
    } else {
        ang[0] = 0; /* becomes the caller's third angle after the reversal below */
        ang[2] = lock == 1 ? 2 * hs : 2 * hd;
    }
    if (!proper) {
        ang[2] *= sign;
        ang[1] -= PI / 2;
    }
    if (!extrinsic) { R t = ang[0]; ang[0] = ang[2]; ang[2] = t; } /* undo the reversal */
    for (int n = 0; n < 3; n++) e[n] = F(wrap_pi)(ang[n]);
    return lock ? 1 : 0;
}
