/* qtrack quaternion algebra, float and double.
 *
 * Conventions (docs/conventions.md): Hamilton product, scalar first (w, x, y, z).
 * A unit quaternion q maps body to world: v_world = q (0, v_body) q*.
 * Matrices are row-major and act on column vectors: v_world = M v_body (the matrix of
 * the course notes). Angles in radians.
 *
 * Every function exists twice with one body (firmware/core/quat_impl.inc):
 *   float : qt_quat_*,  qt_vec3_*,  types qt_quat_t,  qt_vec3_t,  qt_mat3_t
 *   double: qt_quatd_*, qt_vec3d_*, types qt_quatd_t, qt_vec3d_t, qt_mat3d_t
 * Pure functions on values; no state, no allocation, no I/O.
 */
#ifndef QTRACK_QUAT_H
#define QTRACK_QUAT_H

#ifdef __cplusplus
extern "C" {
#endif

typedef struct { float w, x, y, z; } qt_quat_t;   /* unitless; unit for rotations */
typedef struct { float x, y, z; } qt_vec3_t;      /* units of the quantity it holds */
typedef struct { float m[3][3]; } qt_mat3_t;      /* m[row][col], rotation matrix */

typedef struct { double w, x, y, z; } qt_quatd_t;
typedef struct { double x, y, z; } qt_vec3d_t;
typedef struct { double m[3][3]; } qt_mat3d_t;

/* Euler angle sequence: three axes (0 = x, 1 = y, 2 = z), consecutive axes differ.
 * intrinsic = 1: rotations about the moving (body) axes, q = q_a0(e0) q_a1(e1) q_a2(e2)
 *               (scipy "XYZ"; the notes' R(theta,x) R(phi,y) R(psi,z) is {0,1,2} intrinsic).
 * intrinsic = 0: about the fixed (world) axes,  q = q_a2(e2) q_a1(e1) q_a0(e0) (scipy "xyz").
 * 6 Tait-Bryan (a0 != a2) and 6 proper Euler (a0 == a2) orders, each either way. */
typedef struct {
    unsigned char axis[3];
    unsigned char intrinsic;
} qt_euler_seq_t;

/* Parse "XYZ" (intrinsic) / "xyz" (extrinsic) style names; 0 or -EINVAL (QT_EINVAL). */
int qt_euler_seq_parse(const char *name, qt_euler_seq_t *seq);

#define QT_QUAT_API(R, Q, V, M, P, VP)                                                   \
    Q P##identity(void);                                                                 \
    Q P##make(R w, R x, R y, R z);                                                       \
    Q P##mul(Q a, Q b);                       /* Hamilton product a b */                 \
    Q P##conj(Q q);                                                                      \
    Q P##inv(Q q);                            /* q* / |q|^2; identity for q = 0 */       \
    R P##dot(Q a, Q b);                                                                  \
    R P##norm(Q q);                                                                      \
    Q P##normalize(Q q);                      /* identity for q = 0 */                   \
    Q P##neg(Q q);                                                                       \
    Q P##hemi(Q q, Q ref);                    /* q or -q, whichever has q.ref >= 0 */    \
    V P##rotate(Q q, V v);                    /* q v q* for unit q */                    \
    M P##to_mat(Q q);                         /* rotation matrix of unit q */            \
    Q P##from_mat(M m);                       /* robust at every angle; w >= 0 */        \
    Q P##from_axis_angle(V axis, R angle);    /* axis need not be unit; 0 -> identity */ \
    R P##to_axis_angle(Q q, V *axis);         /* angle in [0, pi]; axis x for angle 0 */ \
    Q P##exp(V v);                            /* exp of the pure quaternion (0, v) */     \
    V P##log(Q q);                            /* vector part of log q, unit q */         \
    Q P##from_rotvec(V r);                    /* exp(r / 2): angle |r| about r */        \
    V P##to_rotvec(Q q);                      /* |r| in [0, pi] */                       \
    R P##angle(Q q);                          /* rotation angle in [0, pi] */            \
    R P##dist(Q a, Q b);                      /* angle of a* b: rotation distance [0,pi] */\
    Q P##slerp(Q a, Q b, R t);                /* shortest arc, t in [0,1] */             \
    Q P##from_reflections(V a, V b);          /* (a.b, a x b), a,b normalized: 2x angle */\
    Q P##from_two_vectors(V from, V to);      /* shortest arc taking from to to */       \
    Q P##from_euler(qt_euler_seq_t seq, const R e[3]);                                   \
    int P##to_euler(Q q, qt_euler_seq_t seq, R e[3]); /* 1 at gimbal lock: an outer angle 0 */ \
    V VP##make(R x, R y, R z);                                                           \
    V VP##add(V a, V b);                                                                 \
    V VP##sub(V a, V b);                                                                 \
    V VP##scale(V a, R s);                                                               \
    R VP##dot(V a, V b);                                                                 \
    V VP##cross(V a, V b);                                                               \
    R VP##norm(V a);                                                                     \
    V VP##normalize(V a);                     /* x axis for a = 0 */                     \
    V P##mat_apply(M m, V v);

QT_QUAT_API(float, qt_quat_t, qt_vec3_t, qt_mat3_t, qt_quat_, qt_vec3_)
QT_QUAT_API(double, qt_quatd_t, qt_vec3d_t, qt_mat3d_t, qt_quatd_, qt_vec3d_)

#ifdef __cplusplus
}
#endif
#endif
