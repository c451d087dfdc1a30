/* Uses every fixed-point entry point of the core; linked with -nostdlib on Cortex-M0. */
#include "qtrack/qfix.h"
#include "qtrack/fusion.h"
#include "qtrack/qvol.h"
#include "qtrack/tait.h"

void fixonly_entry(void);

/* A freestanding C implementation must still supply these (C11 4p6; GCC emits calls to them
 * for struct copies and clears): minimal versions, so that libc stays out of the check. */
void *memset(void *d, int c, unsigned int n);
void *memcpy(void *d, const void *s, unsigned int n);
void *memset(void *d, int c, unsigned int n)
{
    unsigned char *p = d;
    while (n--) *p++ = (unsigned char)c;
    return d;
}
void *memcpy(void *d, const void *s, unsigned int n)
{
    unsigned char *p = d;
    const unsigned char *q = s;
    while (n--) *p++ = *q++;
    return d;
}
volatile int32_t fixonly_sink;
/* a model blob arrives at run time (upload); here a buffer the linker cannot see through */
volatile uint8_t fixonly_model[4096];

void fixonly_entry(void)
{
    qt_qfix_t q = qt_qfix_identity(), r;
    qt_vfix_t v = {1 << 20, 2 << 20, 3 << 20};
    qt_taitx_t s;
    for (int m = QT_TAIT_FIRST; m < QT_TAIT_METHOD_COUNT; m++) {
        (void)qt_taitx_init(&s, (qt_tait_method_t)m, q);
        qt_taitx_update_inc(&s, v);
        qt_taitx_update_rate(&s, v, 1000);
        q = qt_qfix_mul(q, s.q);
    }
    (void)qt_qfix_normalize(q, &r);
    (void)qt_qfix_from_rotvec(v, &r);
    r = qt_qfix_from_mat(qt_qfix_to_mat(qt_qfix_hemi(r, qt_qfix_conj(q))));
    v = qt_qfix_rotate(r, v);
    fixonly_sink = v.x + (int32_t)qt_fix_isqrt64((uint64_t)qt_qfix_dot(q, r)) + qt_fix_mul30(r.w, q.w);
    static qt_fusionx_t fx;
    const int32_t g3[3] = {1000, -2000, 3000}, a3[3] = {0, 0, 642908}, m3[3] = {0, 1300000, -2900000};
    for (int mode = QT_FUSION_GYRO; mode <= QT_FUSION_9D; mode++) {
        qt_fusionx_init(&fx, (qt_fusion_mode_t)mode, 0);
        qt_fusionx_align(&fx, a3, m3);
        for (int k = 0; k < 10; k++) (void)qt_fusionx_update(&fx, g3, a3, m3, 10000);
        q = qt_qfix_mul(q, qt_fusionx_quat(&fx));
    }
    qt_qvol_t m;
    int32_t margin;
    if (qt_qvol_load(&m, (const uint8_t *)fixonly_model, sizeof fixonly_model) == QT_OK)
        fixonly_sink += qt_qvol_checkx(&m, q, &margin) + margin;
    for (;;) {
    }
}
