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

/* Constants shared by every layer (one definition each). */
#define QT_PI 3.14159265358979323846
#define QT_PI_F 3.14159265358979323846f
#define QT_RAD_PER_DEG (QT_PI / 180)   /* multiply degrees by it to get radians */
#define QT_DEG_PER_RAD (180 / QT_PI)   /* multiply radians by it to get degrees */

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

/* float */
qt_quat_t qt_quat_identity(void);
qt_quat_t qt_quat_make(float w, float x, float y, float z);
qt_quat_t qt_quat_mul(qt_quat_t a, qt_quat_t b); /* Hamilton product a b */
qt_quat_t qt_quat_conj(qt_quat_t q);
qt_quat_t qt_quat_inv(qt_quat_t q); /* q* / |q|^2; identity for q = 0 */
float qt_quat_dot(qt_quat_t a, qt_quat_t b);
float qt_quat_norm(qt_quat_t q);
qt_quat_t qt_quat_normalize(qt_quat_t q); /* identity for q = 0 */
qt_quat_t qt_quat_neg(qt_quat_t q);
qt_quat_t qt_quat_hemi(qt_quat_t q, qt_quat_t ref); /* q or -q, whichever has q.ref >= 0 */
qt_vec3_t qt_quat_rotate(qt_quat_t q, qt_vec3_t v); /* q v q* for unit q */
qt_mat3_t qt_quat_to_mat(qt_quat_t q); /* rotation matrix of unit q */
qt_quat_t qt_quat_from_mat(qt_mat3_t m); /* robust at every angle; w >= 0 */
qt_quat_t qt_quat_from_axis_angle(qt_vec3_t axis, float angle); /* axis need not be unit; 0 -> identity */
float qt_quat_to_axis_angle(qt_quat_t q, qt_vec3_t *axis); /* angle in [0, pi]; axis x for angle 0 */
qt_quat_t qt_quat_exp(qt_vec3_t v); /* exp of the pure quaternion (0, v) */
qt_vec3_t qt_quat_log(qt_quat_t q); /* vector part of log q, unit q */
qt_quat_t qt_quat_from_rotvec(qt_vec3_t r); /* exp(r / 2): angle |r| about r */
qt_vec3_t qt_quat_to_rotvec(qt_quat_t q); /* |r| in [0, pi] */
float qt_quat_angle(qt_quat_t q); /* rotation angle in [0, pi] */
float qt_quat_dist(qt_quat_t a, qt_quat_t b); /* angle of a* b: rotation distance [0,pi] */
qt_quat_t qt_quat_slerp(qt_quat_t a, qt_quat_t b, float t); /* shortest arc, t in [0,1] */
qt_quat_t qt_quat_from_reflections(qt_vec3_t a, qt_vec3_t b); /* (a.b, a x b), a,b normalized: 2x angle */
qt_quat_t qt_quat_from_two_vectors(qt_vec3_t from, qt_vec3_t to); /* shortest arc taking from to to */
qt_quat_t qt_quat_from_euler(qt_euler_seq_t seq, const float e[3]);
int qt_quat_to_euler(qt_quat_t q, qt_euler_seq_t seq, float e[3]); /* 1 at gimbal lock: an outer angle 0 */
qt_vec3_t qt_vec3_make(float x, float y, float z);
qt_vec3_t qt_vec3_add(qt_vec3_t a, qt_vec3_t b);
qt_vec3_t qt_vec3_sub(qt_vec3_t a, qt_vec3_t b);
qt_vec3_t qt_vec3_scale(qt_vec3_t a, float s);
float qt_vec3_dot(qt_vec3_t a, qt_vec3_t b);
qt_vec3_t qt_vec3_cross(qt_vec3_t a, qt_vec3_t b);
float qt_vec3_norm(qt_vec3_t a);
qt_vec3_t qt_vec3_normalize(qt_vec3_t a); /* x axis for a = 0 */
qt_vec3_t qt_quat_mat_apply(qt_mat3_t m, qt_vec3_t v);

/* double: the same functions */
qt_quatd_t qt_quatd_identity(void);
qt_quatd_t qt_quatd_make(double w, double x, double y, double z);
qt_quatd_t qt_quatd_mul(qt_quatd_t a, qt_quatd_t b); /* Hamilton product a b */
qt_quatd_t qt_quatd_conj(qt_quatd_t q);
qt_quatd_t qt_quatd_inv(qt_quatd_t q); /* q* / |q|^2; identity for q = 0 */
double qt_quatd_dot(qt_quatd_t a, qt_quatd_t b);
double qt_quatd_norm(qt_quatd_t q);
qt_quatd_t qt_quatd_normalize(qt_quatd_t q); /* identity for q = 0 */
qt_quatd_t qt_quatd_neg(qt_quatd_t q);
qt_quatd_t qt_quatd_hemi(qt_quatd_t q, qt_quatd_t ref); /* q or -q, whichever has q.ref >= 0 */
qt_vec3d_t qt_quatd_rotate(qt_quatd_t q, qt_vec3d_t v); /* q v q* for unit q */
qt_mat3d_t qt_quatd_to_mat(qt_quatd_t q); /* rotation matrix of unit q */
qt_quatd_t qt_quatd_from_mat(qt_mat3d_t m); /* robust at every angle; w >= 0 */
qt_quatd_t qt_quatd_from_axis_angle(qt_vec3d_t axis, double angle); /* axis need not be unit; 0 -> identity */
double qt_quatd_to_axis_angle(qt_quatd_t q, qt_vec3d_t *axis); /* angle in [0, pi]; axis x for angle 0 */
qt_quatd_t qt_quatd_exp(qt_vec3d_t v); /* exp of the pure quaternion (0, v) */
qt_vec3d_t qt_quatd_log(qt_quatd_t q); /* vector part of log q, unit q */
qt_quatd_t qt_quatd_from_rotvec(qt_vec3d_t r); /* exp(r / 2): angle |r| about r */
qt_vec3d_t qt_quatd_to_rotvec(qt_quatd_t q); /* |r| in [0, pi] */
double qt_quatd_angle(qt_quatd_t q); /* rotation angle in [0, pi] */
double qt_quatd_dist(qt_quatd_t a, qt_quatd_t b); /* angle of a* b: rotation distance [0,pi] */
qt_quatd_t qt_quatd_slerp(qt_quatd_t a, qt_quatd_t b, double t); /* shortest arc, t in [0,1] */
qt_quatd_t qt_quatd_from_reflections(qt_vec3d_t a, qt_vec3d_t b); /* (a.b, a x b), a,b normalized: 2x angle */
qt_quatd_t qt_quatd_from_two_vectors(qt_vec3d_t from, qt_vec3d_t to); /* shortest arc taking from to to */
qt_quatd_t qt_quatd_from_euler(qt_euler_seq_t seq, const double e[3]);
int qt_quatd_to_euler(qt_quatd_t q, qt_euler_seq_t seq, double e[3]); /* 1 at gimbal lock: an outer angle 0 */
qt_vec3d_t qt_vec3d_make(double x, double y, double z);
qt_vec3d_t qt_vec3d_add(qt_vec3d_t a, qt_vec3d_t b);
qt_vec3d_t qt_vec3d_sub(qt_vec3d_t a, qt_vec3d_t b);
qt_vec3d_t qt_vec3d_scale(qt_vec3d_t a, double s);
double qt_vec3d_dot(qt_vec3d_t a, qt_vec3d_t b);
qt_vec3d_t qt_vec3d_cross(qt_vec3d_t a, qt_vec3d_t b);
double qt_vec3d_norm(qt_vec3d_t a);
qt_vec3d_t qt_vec3d_normalize(qt_vec3d_t a); /* x axis for a = 0 */
qt_vec3d_t qt_quatd_mat_apply(qt_mat3d_t m, qt_vec3d_t v);

#ifdef __cplusplus
}
#endif
#endif
