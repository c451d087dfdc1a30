/* Quaternion algebra, float and double: one body (quat_impl.inc) instantiated twice. */
#include "qtrack/quat.h"
#include "qtrack/err.h"

#include <float.h>
#include <math.h>

int qt_euler_seq_parse(const char *name, qt_euler_seq_t *seq)
{
    if (!name || !seq) return QT_EINVAL;
    int upper = -1;
    for (int n = 0; n < 3; n++) {
        char c = name[n];
        int u;
        if (c >= 'X' && c <= 'Z') u = 1, c = (char)(c - 'X' + 'x');
        else if (c >= 'x' && c <= 'z') u = 0;
        else return QT_EINVAL;
        if (upper >= 0 && u != upper) return QT_EINVAL; /* mixed case */
        upper = u;
        seq->axis[n] = (unsigned char)(c - 'x');
    }
    if (name[3] != '\0') return QT_EINVAL;
    if (seq->axis[0] == seq->axis[1] || seq->axis[1] == seq->axis[2]) return QT_EINVAL;
    seq->intrinsic = (unsigned char)upper;
    return QT_OK;
}

#define QT_DEF
#define QT_LOCAL static

/* ---- float ---- */
#define R float
#define Q qt_quat_t
#define V qt_vec3_t
#define M qt_mat3_t
#define F(n) qt_quat_##n
#define FV(n) qt_vec3_##n
#define SQRT sqrtf
#define SIN sinf
#define COS cosf
#define ATAN2 atan2f
#define FABS fabsf
#define HYPOT hypotf
#define EPS FLT_EPSILON
#define PI QT_PI_F
#include "quat_impl.inc"
#undef R
#undef Q
#undef V
#undef M
#undef F
#undef FV
#undef SQRT
#undef SIN
#undef COS
#undef ATAN2
#undef FABS
#undef HYPOT
#undef EPS
#undef PI

/* ---- double ---- */
#define R double
#define Q qt_quatd_t
#define V qt_vec3d_t
#define M qt_mat3d_t
#define F(n) qt_quatd_##n
#define FV(n) qt_vec3d_##n
#define SQRT sqrt
#define SIN sin
#define COS cos
#define ATAN2 atan2
#define FABS fabs
#define HYPOT hypot
#define EPS DBL_EPSILON
#define PI QT_PI
#include "quat_impl.inc"
