/* Fuzz target for the drift-correction filters (firmware/core/fusion.c, fusionx.c), float and
 * fixed point, 6D and 9D. The input is a run of samples as a broken sensor sends them: each
 * 8 bytes choose, per channel, a good reading (the body at rest under a tilt) or an
 * adversarial one -- NaN, an infinity, zero, a denormal, a huge value, a full-scale value,
 * any bit pattern -- and the sample interval (good, zero, negative, a jump, beyond a second).
 * Properties: no undefined behaviour and no read outside anything (the sanitizers), the
 * orientation is always finite and unit, and after the fault, 2 s of good readings bring the
 * inclination within 2 deg of the truth. Built as a libFuzzer target with the `fuzz` preset;
 * built without libFuzzer it is a replay driver that `make test` runs on random inputs. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "qtrack/fusion.h"
#include "qtrack/quat.h"
#include "qtrack/rng.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static void fail(const char *what, double v)
{
    fprintf(stderr, "fuzz_fusion: %s (%g)\n", what, v);
    abort();
}

/* the truth: at rest, tilted 25 deg about x then turned 40 deg about z; field 49 uT at 66 deg */
static qt_quat_t truth;
static float g_good[3], a_good[3], m_good[3];

static void setup(void)
{
    qt_quatd_t q = qt_quatd_mul(qt_quatd_from_axis_angle(qt_vec3d_make(0, 0, 1), 40 * QT_RAD_PER_DEG),
                                qt_quatd_from_axis_angle(qt_vec3d_make(1, 0, 0), 25 * QT_RAD_PER_DEG));
    truth = qt_quat_make((float)q.w, (float)q.x, (float)q.y, (float)q.z);
    qt_vec3d_t a = qt_quatd_rotate(qt_quatd_conj(q), qt_vec3d_make(0, 0, 9.81));
    double i = 66 * QT_RAD_PER_DEG;
    qt_vec3d_t m = qt_quatd_rotate(qt_quatd_conj(q), qt_vec3d_make(0, 49 * cos(i), -49 * sin(i)));
    a_good[0] = (float)a.x, a_good[1] = (float)a.y, a_good[2] = (float)a.z;
    m_good[0] = (float)m.x, m_good[1] = (float)m.y, m_good[2] = (float)m.z;
    g_good[0] = g_good[1] = g_good[2] = 0;
}

/* One channel's value as a broken sensor sends it: code chooses NaN, an infinity, zero, a
 * denormal, a huge value, a saturated axis (16 g), or a bit pattern made non-physical
 * (exponent forced beyond 2^40 or below 2^-40). Valid readings of a wrong motion are not
 * faults: the filter cannot tell them from motion. */
static float bad_value(uint8_t code, uint8_t b1, uint8_t b2, float good)
{
    uint32_t bits = (uint32_t)b1 << 24 | (uint32_t)b2 << 16 | (uint32_t)b1 << 8 | b2;
    uint32_t e = (bits >> 23) & 0xFF;
    if (e > 87 && e < 167) bits ^= 0x40000000u; /* |v| in [2^-40, 2^40): flip to far outside */
    float any;
    memcpy(&any, &bits, 4);
    (void)good;
    switch (code % 8) {
    case 0: return NAN;
    case 1: return INFINITY;
    case 2: return -INFINITY;
    case 3: return 0;
    case 4: return 1e-40f; /* denormal */
    case 5: return 3e38f;
    case 6: return -16 * 9.80665f; /* a saturated accelerometer axis */
    default: return any;
    }
}

static double incl_err(qt_quat_t e)
{
    qt_quat_t d = qt_quat_mul(e, qt_quat_conj(truth));
    return 2 * acos(fmin(1, sqrt((double)d.w * d.w + (double)d.z * d.z))) / QT_RAD_PER_DEG;
}

static void check_q(qt_quat_t q, const char *what)
{
    double n = sqrt((double)q.w * q.w + (double)q.x * q.x + (double)q.y * q.y + (double)q.z * q.z);
    if (!(fabs(n - 1) < 1e-3)) fail(what, n);
}

static int32_t to_q(float v, float scale, float lim)
{
    if (!(v <= lim && v >= -lim)) return 0; /* the device refuses it before the filter (app.c) */
    return (int32_t)lrintf(v * scale);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (!truth.w) setup();
    for (int mode = QT_FUSION_6D; mode <= QT_FUSION_9D; mode++) {
        qt_fusion_t f;
        qt_fusionx_t x;
        qt_fusion_init(&f, (qt_fusion_mode_t)mode, NULL);
        qt_fusionx_init(&x, (qt_fusion_mode_t)mode, NULL);
        qt_vec3_t a0 = qt_vec3_make(a_good[0], a_good[1], a_good[2]), m0 = qt_vec3_make(m_good[0], m_good[1], m_good[2]);
        int32_t a0q[3], m0q[3];
        for (int i = 0; i < 3; i++) a0q[i] = to_q(a_good[i], 65536, 32000), m0q[i] = to_q(m_good[i], 65536, 32000);
        /* the fault from power-up: the first sample too may be bad */
        if (size >= 1 && data[0] & 1) {
            float a[3];
            for (int i = 0; i < 3; i++) a[i] = bad_value(data[0] >> 1, size > 1 ? data[1] : 0, (uint8_t)i, a_good[i]);
            qt_vec3_t av = qt_vec3_make(a[0], a[1], a[2]);
            qt_fusion_align(&f, av, &m0);
            int32_t aq[3] = {to_q(a[0], 65536, 32000), to_q(a[1], 65536, 32000), to_q(a[2], 65536, 32000)};
            qt_fusionx_align(&x, aq, m0q);
        } else {
            qt_fusion_align(&f, a0, &m0);
            qt_fusionx_align(&x, a0q, m0q);
        }
        for (size_t k = 0; k + 8 <= size && k < 8 * 4000; k += 8) {
            const uint8_t *p = data + k;
            float g[3], a[3], m[3];
            for (int i = 0; i < 3; i++) {
                /* a gyro fault: never a valid reading of a wrong rate (that is motion): codes 3, 4 are
                 * zero at rest, 6 is -157 rad/s, beyond any gyro */
                g[i] = p[0] & (1u << i) ? bad_value(p[3 + i], p[6], p[7], g_good[i]) : g_good[i];
                a[i] = p[1] & (1u << i) ? bad_value(p[4], p[6], (uint8_t)(p[7] + i), a_good[i]) : a_good[i];
                /* an axis stuck near zero beside good ones is a valid reading of a wrong
                 * direction, not a fault the filter could see: near-zero faults take every axis */
                if ((p[1] & 7) && fabsf(bad_value(p[4], p[6], (uint8_t)(p[7] + i), 0)) < 1e-3f)
                    a[i] = bad_value(p[4], p[6], (uint8_t)(p[7] + i), 0);
                m[i] = p[1] & (8u << i) ? bad_value(p[5], p[7], (uint8_t)(p[6] + i), m_good[i]) : m_good[i];
            }
            float dt = 0.01f;
            switch (p[2] % 8) {
            case 0: dt = 0; break;
            case 1: dt = -0.01f; break;
            case 2: dt = 0.3f; break;
            case 3: dt = 1.5f; break;
            case 4: dt = NAN; break;
            case 5: dt = 1e-7f; break;
            default: break;
            }
            qt_vec3_t gv = qt_vec3_make(g[0], g[1], g[2]), av = qt_vec3_make(a[0], a[1], a[2]), mv = qt_vec3_make(m[0], m[1], m[2]);
            (void)qt_fusion_update(&f, gv, av, mode == QT_FUSION_9D ? &mv : NULL, dt);
            check_q(qt_fusion_quat(&f), "float orientation not finite and unit");
            int32_t gq[3], aq[3], mq[3];
            int ok = 1;
            for (int i = 0; i < 3; i++) {
                gq[i] = to_q(g[i], 16777216.0f, 127), aq[i] = to_q(a[i], 65536, 32000), mq[i] = to_q(m[i], 65536, 32000);
                ok &= (g[i] <= 127 && g[i] >= -127) && (a[i] <= 32000 && a[i] >= -32000) &&
                      (mode != QT_FUSION_9D || (m[i] <= 32000 && m[i] >= -32000));
            }
            uint32_t dt_us = dt > 0 && dt < 4000 ? (uint32_t)lrintf(dt * 1e6f) : 0;
            if (ok) (void)qt_fusionx_update(&x, gq, aq, mode == QT_FUSION_9D ? mq : NULL, dt_us);
            qt_qfix_t qx = qt_fusionx_quat(&x);
            check_q(qt_quat_make(qx.w / 1073741824.0f, qx.x / 1073741824.0f, qx.y / 1073741824.0f, qx.z / 1073741824.0f),
                    "fixed orientation not finite and unit");
        }
        /* the fault ends: 2 s of good readings at 100 Hz */
        qt_vec3_t g0 = qt_vec3_make(0, 0, 0);
        int32_t g0q[3] = {0, 0, 0};
        for (int k = 0; k < 200; k++) {
            (void)qt_fusion_update(&f, g0, a0, mode == QT_FUSION_9D ? &m0 : NULL, 0.01f);
            (void)qt_fusionx_update(&x, g0q, a0q, mode == QT_FUSION_9D ? m0q : NULL, 10000);
        }
        qt_quat_t qf = qt_fusion_quat(&f);
        qt_qfix_t qx = qt_fusionx_quat(&x);
        double ef = incl_err(qf), ex = incl_err(qt_quat_make(qx.w / 1073741824.0f, qx.x / 1073741824.0f, qx.y / 1073741824.0f,
                                                              qx.z / 1073741824.0f));
        if (!(ef <= 2)) fail("float inclination 2 s after the fault, deg", ef);
        if (!(ex <= 2)) fail("fixed inclination 2 s after the fault, deg", ex);
    }
    return 0;
}

#ifndef QTRACK_LIBFUZZER
int main(int argc, char **argv)
{
    long iters = argc > 1 ? atol(argv[1]) : 2000;
    uint64_t r = 7;
    static uint8_t buf[8 * 400];
    for (long it = 0; it < iters; it++) {
        size_t n = 8 * (1 + qt_rng_next(&r) % 400);
        /* mostly good samples with bursts of bad ones, as a failing sensor sends them */
        for (size_t k = 0; k < n; k++) buf[k] = (uint8_t)qt_rng_next(&r);
        int burst = (int)(qt_rng_next(&r) % 4);
        for (size_t k = 0; k < n; k += 8)
            if (burst == 0 || (k / 8) % (1 + burst * 7) != 0) buf[k] &= 0x00, buf[k + 1] &= 0x00, buf[k + 2] |= 0x06;
        LLVMFuzzerTestOneInput(buf, n);
    }
    printf("fuzz_fusion: %ld runs of bad sensor values, float and fixed, 6D and 9D: no NaN out, every one recovered to "
           "<= 2 deg within 2 s\n", iters);
    return 0;
}
#endif
