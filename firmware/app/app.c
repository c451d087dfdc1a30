/* The device program (app.h). */
#include "app.h"

#include <math.h>
#include <string.h>

#include "qtrack/crc.h"
#include "qtrack/hal.h"
#include "qtrack/le.h"
#include "qtrack/err.h"

#define FW_MAJOR 0
#define FW_MINOR 1
#define FW_PATCH 0

/* the pose this configuration reports: one sensor's orientation (tared), or with two the
 * moving segment relative to the reference */
static uint8_t pose_kind(const app_t *a) { return a->cfg.ref ? QT_QVOL_POSE_RELATIVE : QT_QVOL_POSE_SENSOR; }

/* a model this device can check now: a model of another pose (its description says which)
 * is refused */
static qt_err_t model_fits(const app_t *a, const uint8_t *blob, uint32_t len, qt_qvol_t *m, uint8_t *pose)
{
    qt_qvol_meta_t d;
    qt_err_t e = qt_qvol_load(m, blob, len);
    *pose = QT_QVOL_POSE_SENSOR;
    if (e == QT_OK && qt_qvol_meta(m, &d) == 0) *pose = d.pose;
    if (e == QT_OK && *pose != pose_kind(a)) e = QT_E_MODEL_POSE;
    return e;
}

/* a stored model is kept whatever its pose (the settings may change back); it is checked only
 * while its pose is the one reported */
static void load_model(app_t *a, const uint8_t *blob, uint32_t len)
{
    qt_qvol_t m;
    uint8_t pose;
    qt_err_t e = len > HAL_MODEL_MAX ? QT_E_LEN : model_fits(a, blob, len, &m, &pose);
    if (e != QT_OK && e != QT_E_MODEL_POSE) return;
    memcpy(a->model, blob, len);
    a->model_len = len;
    a->model_crc = qt_crc32(0, a->model, len);
    (void)qt_qvol_load(&a->qvol, a->model, len); /* the view points into a->model */
    a->model_loaded = 1, a->model_pose = pose;
    a->model_ok = e == QT_OK;
}

/* the calibration (proto.h CALIB units) in the float settings */
static void calib_float(const qt_proto_calib_t *c, qt_fusion_settings_t *s)
{
    for (int i = 0; i < 3; i++) {
        if (c->parts & QT_PROTO_CAL_GYRO) s->gyro_bias[i] = (float)c->gyro_bias[i] * (float)QT_PROTO_CAL_BIAS_LSB;
        if (c->parts & QT_PROTO_CAL_ACC) {
            s->acc_offset[i] = (float)c->acc_offset[i] * (float)QT_PROTO_CAL_OFFSET_LSB;
            s->acc_scale[i] = 1.0f + (float)c->acc_scale[i] * (float)QT_PROTO_CAL_SCALE_LSB;
        }
        if (c->parts & QT_PROTO_CAL_MAG) s->mag_calib[i] = (float)c->mag_hard[i] * (float)QT_PROTO_CAL_HARD_LSB;
        if (c->parts & QT_PROTO_CAL_AXES) {
            s->gyro_matrix[4 * i] = 1.0f + (float)c->gyro_diag[i] * (float)QT_PROTO_CAL_SCALE_LSB;
            s->acc_cross[i] = (float)c->acc_cross[i] * (float)QT_PROTO_CAL_AXIS_LSB;
        }
    }
    if (c->parts & QT_PROTO_CAL_AXES) {
        for (int k = 0; k < 6; k++)
            s->gyro_matrix[qt_proto_cal_gyro_off[k]] = (float)c->gyro_off[k] * (float)QT_PROTO_CAL_AXIS_LSB;
    }
    if (c->parts & QT_PROTO_CAL_MAG)
        for (int i = 0; i < 9; i++) s->mag_calib[3 + i] = (float)c->mag_soft[i] / (float)QT_PROTO_CAL_SOFT_ONE;
}

/* ---- the filter and quaternion arithmetic of the chosen path ---- */
#if defined(APP_FIXED) && APP_FIXED
#define APP_IS_FIXED 1
#else
#define APP_IS_FIXED 0
#endif
/* corrections at rest so far (both filters count them): a gyro bias is known */
static uint32_t filter_rest_n(const app_seg_t *g) { return g->fusion.rest_n; }
#if defined(APP_FIXED) && APP_FIXED
static app_quat_t q_identity(void) { return qt_qfix_identity(); }
/* the calibration in the fixed filter's formats: through the float settings (calib_float) and
 * the core's one conversion, as `qtrack fuse --fixed` does */
static void calib_settings(const qt_proto_calib_t *c, qt_fusionx_settings_t *x)
{
    qt_fusion_settings_t s;
    qt_fusion_defaults(&s);
    calib_float(c, &s);
    qt_fusion_settings_fixed(&s, x);
}
static void filter_init(app_seg_t *g, qt_fusion_mode_t m)
{
    qt_fusionx_settings_t s;
    calib_settings(&g->cal, &s);
    qt_fusionx_init(&g->fusion, m, &s);
}
/* a new calibration into the running filter: its orientation goes on */
static void filter_calib(app_seg_t *g)
{
    qt_fusionx_settings_t s;
    calib_settings(&g->cal, &s);
    qt_fusionx_calibrate(&g->fusion, &s, (g->cal.parts & QT_PROTO_CAL_GYRO) != 0);
}
static app_quat_t filter_quat(const app_seg_t *g) { return qt_fusionx_quat(&g->fusion); }
static app_quat_t q_tare(app_quat_t tare, app_quat_t q) { return qt_qfix_mul(qt_qfix_conj(tare), q); }
static app_quat_t q_hemi(app_quat_t q, app_quat_t ref) { return qt_qfix_hemi(q, ref); }
static app_quat_t q_mul(app_quat_t a, app_quat_t b) { return qt_qfix_mul(a, b); }
static app_quat_t q_from30(const int32_t q[4]) { return (qt_qfix_t){q[0], q[1], q[2], q[3]}; }
/* the part of q that turns about the world's vertical (its twist about z), unit; identity when
 * q has none (a half turn about a horizontal axis) */
static app_quat_t q_twist_z(app_quat_t q)
{
    qt_qfix_t t = {q.w, 0, 0, q.z}, u;
    return qt_qfix_normalize(t, &u) == 0 ? u : qt_qfix_identity();
}
static int32_t q30(app_quat_t q, int i) { return i == 0 ? q.w : i == 1 ? q.x : i == 2 ? q.y : q.z; }
/* the joint constraint runs in float (qtrack/joint.h) */
static qt_quat_t q_to_f(app_quat_t q)
{
    const float k = 1.0f / 1073741824.0f;
    return qt_quat_make((float)q.w * k, (float)q.x * k, (float)q.y * k, (float)q.z * k);
}
static app_quat_t q_from_f(qt_quat_t q)
{
    return (qt_qfix_t){(int32_t)lrintf(q.w * 1073741824.0f), (int32_t)lrintf(q.x * 1073741824.0f),
                       (int32_t)lrintf(q.y * 1073741824.0f), (int32_t)lrintf(q.z * 1073741824.0f)};
}
static qt_vec3_t bias_f(const app_seg_t *g)
{
    const float k = 1.0f / 16777216.0f; /* Q7.24 */
    return qt_vec3_make((float)g->fusion.bias[0] * k, (float)g->fusion.bias[1] * k, (float)g->fusion.bias[2] * k);
}
static int16_t q14(app_quat_t q, int i)
{
    int32_t v = (int32_t)(((int64_t)q30(q, i) + (1 << 15)) >> 16); /* Q1.30 -> Q1.14, rounded */
    return (int16_t)(v > 32767 ? 32767 : v < -32768 ? -32768 : v);
}
/* SI float -> fixed; 0 when not finite or beyond lim (the reading is refused) */
static int to_fix(const float v[3], float scale, float lim, int32_t out[3])
{
    for (int i = 0; i < 3; i++) {
        if (!(v[i] <= lim && v[i] >= -lim)) return 0;
        out[i] = (int32_t)lrintf(v[i] * scale);
    }
    return 1;
}
/* 0, or -1 for a refused reading (the estimate is held) */
static int filter_step(app_seg_t *f, const hal_imu_sample_t *s, int use_mag, uint32_t dt_us, int first)
{
    int32_t g[3], acc[3], m[3];
    if (!to_fix(s->g, 16777216.0f, 127.0f, g) || !to_fix(s->a, 65536.0f, 32000.0f, acc) ||
        (use_mag && !to_fix(s->m, 65536.0f, 32000.0f, m)))
        return QT_EINVAL;
    if (first) return qt_fusionx_align(&f->fusion, acc, use_mag ? m : NULL), 0;
    return qt_fusionx_update(&f->fusion, g, acc, use_mag ? m : NULL, dt_us) != 0 ? -1 : 0;
}
static int limit_check(const app_t *a, app_quat_t q, int16_t *margin_64ths)
{
    int32_t mg = 0;
    int in = qt_qvol_checkx(&a->qvol, q, &mg);
    *margin_64ths = (int16_t)(mg > 32767 ? 32767 : mg < -32768 ? -32768 : mg);
    return in;
}
#else
static app_quat_t q_identity(void) { return qt_quat_identity(); }
static void filter_init(app_seg_t *g, qt_fusion_mode_t m)
{
    qt_fusion_settings_t s;
    qt_fusion_defaults(&s);
    calib_float(&g->cal, &s);
    qt_fusion_init(&g->fusion, m, &s);
}
static void filter_calib(app_seg_t *g)
{
    qt_fusion_settings_t s;
    qt_fusion_defaults(&s);
    calib_float(&g->cal, &s);
    qt_fusion_calibrate(&g->fusion, &s, (g->cal.parts & QT_PROTO_CAL_GYRO) != 0);
}
static app_quat_t filter_quat(const app_seg_t *g) { return qt_fusion_quat(&g->fusion); }
static app_quat_t q_tare(app_quat_t tare, app_quat_t q) { return qt_quat_mul(qt_quat_conj(tare), q); }
static app_quat_t q_hemi(app_quat_t q, app_quat_t ref) { return qt_quat_hemi(q, ref); }
static app_quat_t q_mul(app_quat_t a, app_quat_t b) { return qt_quat_mul(a, b); }
static app_quat_t q_from30(const int32_t q[4])
{
    return qt_quat_normalize(qt_quat_make((float)q[0], (float)q[1], (float)q[2], (float)q[3]));
}
static app_quat_t q_twist_z(app_quat_t q)
{
    float n = sqrtf(q.w * q.w + q.z * q.z);
    return n > 1e-6f ? qt_quat_make(q.w / n, 0, 0, q.z / n) : qt_quat_identity();
}
static qt_quat_t q_to_f(app_quat_t q) { return q; }
static app_quat_t q_from_f(qt_quat_t q) { return q; }
static qt_vec3_t bias_f(const app_seg_t *g) { return g->fusion.bias; }
static float qf(app_quat_t q, int i) { return i == 0 ? q.w : i == 1 ? q.x : i == 2 ? q.y : q.z; }
static int32_t q30(app_quat_t q, int i) { return (int32_t)lrintf(qf(q, i) * 1073741824.0f); }
static int16_t q14(app_quat_t q, int i)
{
    float s = qf(q, i) * 16384.0f;
    s = s > 32767 ? 32767 : s < -32768 ? -32768 : s;
    return (int16_t)lrintf(s);
}
static int filter_step(app_seg_t *f, const hal_imu_sample_t *s, int use_mag, uint32_t dt_us, int first)
{
    qt_vec3_t g = qt_vec3_make(s->g[0], s->g[1], s->g[2]), acc = qt_vec3_make(s->a[0], s->a[1], s->a[2]);
    qt_vec3_t m = qt_vec3_make(s->m[0], s->m[1], s->m[2]);
    if (first) return qt_fusion_align(&f->fusion, acc, use_mag ? &m : NULL), 0;
    return qt_fusion_update(&f->fusion, g, acc, use_mag ? &m : NULL, (float)dt_us * 1e-6f) != 0 ? -1 : 0;
}
static int limit_check(const app_t *a, app_quat_t q, int16_t *margin_64ths)
{
    float margin = 0;
    int in = qt_qvol_check(&a->qvol, q, &margin);
    float mg = margin * 64.0f;
    *margin_64ths = (int16_t)(mg > 32767 ? 32767 : mg < -32768 ? -32768 : mg);
    return in;
}
#endif

static qt_fusion_mode_t fusion_mode(uint8_t m)
{
    return m == QT_PROTO_MODE_GYRO ? QT_FUSION_GYRO : m == QT_PROTO_MODE_6D ? QT_FUSION_6D : QT_FUSION_9D;
}

static const qt_proto_calib_t no_calib = {QT_PROTO_CALIB_VERSION, 0, {0}, {0}, {0}, {0}, {0}, 0, 0, {0}, {0}, {0}};

/* the store image (app.h) of the active model and settings, built in the stage */
static int persist(app_t *a)
{
    if (a->up.receiving) return a->persist_pending = 1, 0; /* the stage is in use: after the upload */
    a->persist_pending = 0;
    uint8_t *p = a->stage, *set = p + APP_STORE_HEADER + a->model_len;
    memcpy(p, "QTS1", 4);
    qt_le_put16(p + 4, (uint16_t)a->model_len), qt_le_put16(p + 6, APP_STORE_SETTINGS);
    memcpy(p + APP_STORE_HEADER, a->model, a->model_len);
    qt_proto_config_t cf = a->cfg;
    cf.stream = QT_PROTO_STREAM_ORIENT; /* what to stream is the session's, not a setting */
    (void)qt_proto_enc_config(&cf, set);
    for (int k = 0; k < 2; k++) {
        qt_proto_calib_t c = a->seg[k].cal;
        c.last_error = 0, c.sensor = (uint8_t)k;
        (void)qt_proto_enc_calib(&c, set + QT_PROTO_REPORT_LEN * (1 + k));
    }
    qt_le_put32(p + 8, qt_crc32(0, set, APP_STORE_SETTINGS));
    return hal_store_write(p, APP_STORE_HEADER + a->model_len + APP_STORE_SETTINGS);
}

/* the stored image: model, and the settings where they pass every check (else the defaults stand) */
static void load_store(app_t *a, uint32_t n, qt_proto_config_t *cfg)
{
    const uint8_t *p = a->stage;
    if (n < APP_STORE_HEADER || memcmp(p, "QTS1", 4)) { /* a bare model */
        if (n) load_model(a, p, n);
        return;
    }
    uint32_t ml = qt_le_get16(p + 4), sl = qt_le_get16(p + 6);
    /* 2 reports: firmware before two sensors (the moving sensor's calibration only) */
    if ((sl != APP_STORE_SETTINGS && sl != 2 * QT_PROTO_REPORT_LEN) || APP_STORE_HEADER + ml + sl != n) return;
    const uint8_t *set = p + APP_STORE_HEADER + ml;
    qt_proto_config_t c;
    qt_proto_calib_t k[2] = {no_calib, no_calib};
    int bad = qt_le_get32(p + 8) != qt_crc32(0, set, sl) || qt_proto_dec_config(set, QT_PROTO_REPORT_LEN, &c);
    for (uint32_t i = 0; !bad && i + 1 < sl / QT_PROTO_REPORT_LEN; i++)
        bad = qt_proto_dec_calib(set + QT_PROTO_REPORT_LEN * (1 + i), QT_PROTO_REPORT_LEN, &k[i]) || k[i].sensor != i;
    if (!bad) {
        *cfg = c;
        a->cfg.ref = c.ref; /* the model's pose is judged against the stored configuration */
        for (int i = 0; i < 2; i++) a->seg[i].cal = k[i], a->seg[i].cal.last_error = 0;
    }
    if (ml) load_model(a, p + APP_STORE_HEADER, ml);
}

static int gyro_known(const app_seg_t *g) { return (g->cal.parts & QT_PROTO_CAL_GYRO) || filter_rest_n(g); }

static void seg_restart(app_seg_t *g, qt_fusion_mode_t fm)
{
    filter_init(g, fm);
    g->started = g->seen = g->ok_seen = 0;
    g->q = g->head = q_identity();
}

static int apply_config(app_t *a, const qt_proto_config_t *c)
{
    if (c->ref && hal_imu_count() < 2) return QT_E_FIELD; /* no reference IMU on this board */
    int got = hal_imu_set_rate(c->rate_hz);
    if (got <= 0) return QT_E_RATE;
    qt_fusion_mode_t fm = fusion_mode(c->mode);
    int first = !a->cfg.rate_hz, ref_changed = c->ref != a->cfg.ref;
    int restart = first || fm != a->seg[0].fusion.mode || memcmp(c->mount, a->cfg.mount, sizeof c->mount);
    int restart_ref = first || ref_changed || fm != a->seg[1].fusion.mode ||
                      memcmp(c->ref_mount, a->cfg.ref_mount, sizeof c->ref_mount);
    a->cfg = *c;
    a->cfg.rate_hz = (uint16_t)got;
    a->log.wrap = (c->log & QT_PROTO_LOG_WRAP) != 0;
    a->period_us = 1000000u / (uint32_t)got;
    if (restart) seg_restart(&a->seg[0], fm); /* another mode or body frame: align anew */
    if (restart_ref) seg_restart(&a->seg[1], fm);
    if (restart || restart_ref) a->t0_set = 0;
    int jon = 0;
    for (int i = 0; i < 6; i++) jon |= c->joint_mm[i] != 0;
    a->joint_on = jon && c->ref;
    if (a->joint_on) { /* the evidence starts again from the heading held */
        qt_joint_settings_t js;
        const int16_t *m = c->joint_mm;
        qt_joint_defaults(&js, qt_vec3_make(m[0] * 1e-3f, m[1] * 1e-3f, m[2] * 1e-3f), qt_vec3_make(m[3] * 1e-3f, m[4] * 1e-3f, m[5] * 1e-3f));
        qt_joint_init(&a->joint, &js);
        a->joint.h = q_to_f(a->seg[HAL_IMU_REF].head); /* and it acquires from there */
    }
    if (ref_changed || first) { /* another pose reported: the tare and the model's fit with it */
        a->tare = q_identity(), a->tared = 0, a->have_last = 0;
        a->model_ok = a->model_loaded && a->model_pose == pose_kind(a);
    }
    return 0;
}

/* recording on (a session marker first: what the samples after it were checked and
 * calibrated with) or off (the pending block written) */
static void record(app_t *a, int on)
{
    if (on && !a->recording) {
        qt_log_session_t ss = {a->model_ok ? a->model_crc : 0, a->cfg.rate_hz, a->cfg.mode, a->seg[0].cal.parts};
        if (a->log_ok) (void)qt_log_session(&a->log, &ss, hal_time_us());
    } else if (!on && a->recording && a->log_ok) {
        (void)qt_log_flush(&a->log);
    }
    a->recording = on;
}

void app_init(app_t *a, const qt_proto_config_t *board_defaults)
{
    memset(a, 0, sizeof *a);
    qt_proto_config_t c = {100, QT_PROTO_MODE_9D, QT_PROTO_STREAM_ORIENT, QT_PROTO_MOUNT_IDENTITY, 0, 0, {0}, {0}};
    if (board_defaults) {
        c = *board_defaults;
        if (!qt_proto_mount_ok(c.mount)) memset(c.mount, 0, sizeof c.mount), c.mount[0] = c.mount[4] = c.mount[8] = 1;
    }
    a->seg[0].cal = a->seg[1].cal = no_calib;
    a->seg[1].cal.sensor = 1;
    a->tare = q_identity();
    a->sensor_interval_ms = 10;
    a->sensor_reporting = QT_PROTO_SENSOR_REPORT_ALL, a->sensor_power = QT_PROTO_SENSOR_POWER_D0;
    a->led = -1;
    const qt_log_flash_t *fl = hal_log_flash();
    a->log_ok = fl && qt_log_open(&a->log, fl, 0) == 0; /* stop when full: never lose the oldest silently */
    qt_proto_upload_init(&a->up, a->stage, HAL_MODEL_MAX);
    if (c.ref && !qt_proto_mount_ok(c.ref_mount)) memset(c.ref_mount, 0, 9), c.ref_mount[0] = c.ref_mount[4] = c.ref_mount[8] = 1;
    load_store(a, hal_store_read(a->stage, sizeof a->stage), &c);
    a->cfg.ref = 0; /* apply_config sets it, with the model's fit */
    if (apply_config(a, &c) != 0 && board_defaults) (void)apply_config(a, board_defaults); /* a stored rate the IMU lost */
    if (a->cfg.log & QT_PROTO_LOG_POWERUP) record(a, 1); /* a session without a host */
}

/* the reading in the body frame: body = mount chip, a signed permutation (each output one
 * input axis, negated or not: exact, and a NaN stays on its axis) */
static void mount(const int8_t m[9], const float in[3], float out[3])
{
    for (int i = 0; i < 3; i++) {
        const int8_t *r = m + 3 * i;
        int j = r[0] ? 0 : r[1] ? 1 : 2;
        out[i] = r[j] < 0 ? -in[j] : in[j];
    }
}

static void flush_raw(app_t *a)
{
    if (!a->raw.count) return;
    uint8_t buf[QT_PROTO_REPORT_LEN];
    if (qt_proto_enc_raw(&a->raw, buf) == QT_PROTO_REPORT_LEN && hal_link_send_input(buf, sizeof buf) != 0)
        a->st.c[QT_PROTO_ST_OVERRUNS]++;
    a->raw.count = 0;
}

static int16_t raw16(float v, float per_unit) /* v in steps of 1 / per_unit */
{
    float k = v * per_unit; /* a product, not a quotient: soft-float division is dear on the M0 */
    if (!(k > -32768.0f)) return k == k ? -32768 : 0; /* a NaN reads as 0 (the sample carries BADIN) */
    return k >= 32767.0f ? 32767 : (int16_t)lrintf(k);
}

static const float raw_lsb[3] = {(float)(QT_PROTO_RAW_GYRO_DPS * QT_RAD_PER_DEG),
                                  (float)(QT_PROTO_RAW_ACCEL_G * QT_PROTO_G0), (float)QT_PROTO_RAW_MAG_UT};
static const float raw_per[3] = {(float)(1 / (QT_PROTO_RAW_GYRO_DPS * QT_RAD_PER_DEG)),
                                  (float)(1 / (QT_PROTO_RAW_ACCEL_G * QT_PROTO_G0)), (float)(1 / QT_PROTO_RAW_MAG_UT)};

/* The reading on the raw report's grid (proto.h units: 0.061 deg/s, 0.49 mg, 0.1 uT, at or
 * below the supported chips' own resolution at their full scales): the filter fuses these
 * numbers, so that a raw log replays the device (qtrack fuse) to the report's resolution. */
static void to_grid(hal_imu_sample_t *s, int16_t k[9])
{
    float *v[3] = {s->g, s->a, s->m};
    for (int c = 0; c < 3; c++)
        for (int i = 0; i < 3; i++) {
            if (c == 2 && !(s->flags & HAL_IMU_MAG)) {
                k[6 + i] = 0;
                continue;
            }
            float x = v[c][i];
            k[3 * c + i] = raw16(x, raw_per[c]);
            if (x == x) v[c][i] = (float)k[3 * c + i] * raw_lsb[c]; /* a NaN stays one: the filter refuses it */
        }
}

/* the raw report: the body-frame reading in its units (proto.h), calibration not applied */
static void add_raw(app_t *a, const hal_imu_sample_t *s, const int16_t k[9])
{
    if (a->raw.count && (uint32_t)(s->t_us - a->raw.t0_us) > 65535u) flush_raw(a);
    if (a->raw.count && (uint16_t)(s->t_us - a->raw.t0_us) <= a->raw.s[a->raw.count - 1].dt_us) flush_raw(a);
    if (!a->raw.count) a->raw.seq = a->seq, a->raw.t0_us = s->t_us;
    int n = a->raw.count;
    a->raw.s[n].dt_us = (uint16_t)(s->t_us - a->raw.t0_us);
    for (int i = 0; i < 3; i++) a->raw.s[n].g[i] = k[i], a->raw.s[n].a[i] = k[3 + i], a->raw.s[n].m[i] = k[6 + i];
    if (++a->raw.count == QT_PROTO_RAW_MAX) flush_raw(a);
}

static void flush_segments(app_t *a)
{
    if (!a->segs.count) return;
    uint8_t buf[QT_PROTO_REPORT_LEN];
    if (qt_proto_enc_segments(&a->segs, buf) == QT_PROTO_REPORT_LEN && hal_link_send_input(buf, sizeof buf) != 0)
        a->st.c[QT_PROTO_ST_OVERRUNS]++;
    a->segs.count = 0;
}

static void flush_report(app_t *a)
{
    flush_segments(a); /* the segments of an instant go out before its relative pose */
    if (!a->rep.count) return;
    uint8_t buf[QT_PROTO_REPORT_LEN];
    int gyro_cal = gyro_known(&a->seg[0]) && (!a->cfg.ref || gyro_known(&a->seg[1]));
    a->rep.status = (uint16_t)((a->recording ? QT_PROTO_S_RECORDING : 0) | (a->tared ? QT_PROTO_S_TARED : 0) |
                               (a->up.receiving ? QT_PROTO_S_UPLOADING : 0) | (gyro_cal ? QT_PROTO_S_GYRO_CAL : 0) |
                               (a->cfg.ref ? QT_PROTO_S_RELATIVE : 0) | a->lost);
    if (qt_proto_enc_samples(&a->rep, buf) == QT_PROTO_REPORT_LEN && hal_link_send_input(buf, sizeof buf) != 0)
        a->st.c[QT_PROTO_ST_OVERRUNS]++;
    a->rep.count = 0;
}

/* One sensor's sample through its mount and filter; returns its sensor flags. */
static uint8_t seg_step(app_t *a, app_seg_t *g, const hal_imu_sample_t *in, const int8_t mnt[9], int raw)
{
    hal_imu_sample_t body = *in;
    const hal_imu_sample_t *s = &body;
    mount(mnt, in->g, body.g);
    mount(mnt, in->a, body.a);
    mount(mnt, in->m, body.m);
    int16_t k[9];
    to_grid(&body, k);
    if (raw) add_raw(a, s, k);
    uint8_t flags = 0;
    if (s->flags & HAL_IMU_GSAT) flags |= QT_PROTO_F_GSAT, a->st.c[QT_PROTO_ST_GSAT]++;
    if (s->flags & HAL_IMU_ASAT) flags |= QT_PROTO_F_ASAT, a->st.c[QT_PROTO_ST_ASAT]++;
    int use_mag = a->cfg.mode == QT_PROTO_MODE_9D && (s->flags & HAL_IMU_MAG);
    uint32_t dt = s->t_us - g->last_t_us; /* wraps correctly */
    if (g->started && a->period_us && dt > a->period_us + a->period_us / 2) {
        flags |= QT_PROTO_F_GAP;
        a->st.c[QT_PROTO_ST_DROPPED] += dt / a->period_us - 1;
    }
    if (filter_step(g, s, use_mag, dt, !g->started) != 0) {
        flags |= QT_PROTO_F_BADIN; /* held: the previous estimate is reported again */
        a->st.c[QT_PROTO_ST_BADIN]++;
    } else {
        g->started = 1, g->ok_seen = 1, g->ok_t_us = s->t_us;
    }
    if (!a->t0_set) a->t0_us = s->t_us, a->t0_set = 1;
    g->last_t_us = s->t_us, g->seen = 1;
    g->q = filter_quat(g);
    if (!(flags & QT_PROTO_F_BADIN))
        g->w = qt_vec3_sub(qt_vec3_make(s->g[0], s->g[1], s->g[2]), bias_f(g)), g->f = qt_vec3_make(s->a[0], s->a[1], s->a[2]);
    g->flags = flags;
    return flags;
}

/* two sensors: one without an accepted reading for APP_SEG_LOST_PERIODS periods at t */
static int seg_lost(const app_t *a, const app_seg_t *g, uint32_t t_us)
{
    return t_us - (g->ok_seen ? g->ok_t_us : a->t0_us) > APP_SEG_LOST_PERIODS * a->period_us;
}

/* the pose reported, before the tare: one sensor's orientation, or the moving segment in the
 * reference's frame (each segment's q read out of its filter once, by seg_step) */
static app_quat_t pose_now(const app_t *a)
{
    const app_seg_t *r = &a->seg[HAL_IMU_REF], *m = &a->seg[HAL_IMU_MOVING];
    return a->cfg.ref ? q_tare(q_mul(r->head, r->q), m->q) : m->q;
}

static void add_segments(app_t *a, uint32_t t_us)
{
    qt_proto_segments_t *r = &a->segs;
    if (r->count && ((uint32_t)(t_us - r->t0_us) > 65535u || (uint16_t)(t_us - r->t0_us) <= r->s[r->count - 1].dt_us))
        flush_segments(a);
    if (!r->count) r->seq = a->seq, r->t0_us = t_us;
    int n = r->count;
    r->s[n].dt_us = (uint16_t)(t_us - r->t0_us);
    app_quat_t qr = q_mul(a->seg[1].head, a->seg[1].q); /* in the moving sensor's world: q = qr* q_mov */
    for (int i = 0; i < 4; i++) r->s[n].q_ref[i] = q14(qr, i), r->s[n].q_mov[i] = q14(a->seg[0].q, i);
    uint8_t lr = a->lost & QT_PROTO_S_REF_LOST ? QT_PROTO_F_SEGLOST : 0, lm = a->lost & QT_PROTO_S_MOV_LOST ? QT_PROTO_F_SEGLOST : 0;
    r->s[n].flags_ref = (uint8_t)(a->seg[1].flags | lr), r->s[n].flags_mov = (uint8_t)(a->seg[0].flags | lm);
    if (++r->count == QT_PROTO_SEGMENTS_MAX) flush_segments(a);
}

/* The output of an instant: the pose tared, hemisphere-chained, checked, logged, packed. */
static void output(app_t *a, uint32_t t_us, uint8_t flags)
{
    a->st.c[QT_PROTO_ST_SAMPLES]++;
    if (a->cfg.ref) {
        a->lost = (uint8_t)((seg_lost(a, &a->seg[1], t_us) ? QT_PROTO_S_REF_LOST : 0) |
                            (seg_lost(a, &a->seg[0], t_us) ? QT_PROTO_S_MOV_LOST : 0));
        if (a->lost) flags |= QT_PROTO_F_SEGLOST, a->st.c[QT_PROTO_ST_SEGLOST]++;
    } else {
        a->lost = 0;
    }
    app_quat_t q = q_tare(a->tare, pose_now(a));
    if (a->have_last) q = q_hemi(q, a->last);
    a->last = q, a->have_last = 1;
    int16_t margin = 0; /* 1/64 deg */
    if (a->model_ok && !(flags & QT_PROTO_F_SEGLOST)) { /* no pose of the joint, no verdict on it */
        flags |= QT_PROTO_F_MODEL;
        if (limit_check(a, q, &margin)) flags |= QT_PROTO_F_INSIDE;
        else if (!a->violation) a->st.c[QT_PROTO_ST_VIOLATIONS]++;
        a->violation = !(flags & QT_PROTO_F_INSIDE);
    }
    if (a->led != a->violation) a->led = a->violation, hal_led(a->led);
    const int16_t qr[4] = {q14(q, 0), q14(q, 1), q14(q, 2), q14(q, 3)}; /* the report's and the log's */
    if (a->recording && a->log_ok) { /* the numbers the stream carries; the log counts its failures */
        qt_log_sample_t ls = {t_us, a->seq, {qr[0], qr[1], qr[2], qr[3]}, margin, flags};
        (void)qt_log_append(&a->log, &ls);
    }
    if (!(a->cfg.stream & QT_PROTO_STREAM_ORIENT)) { /* seq counts samples, streamed or not */
        a->seq++;
        return;
    }
    if (a->cfg.ref && (a->cfg.stream & QT_PROTO_STREAM_SEGMENTS)) add_segments(a, t_us);
    /* pack: a sample whose offset from the report's first would not fit starts a new report */
    if (a->rep.count && (uint32_t)(t_us - a->rep.t0_us) > 65535u) flush_report(a);
    qt_proto_sample_t *ps = &a->rep.s[a->rep.count];
    if (!a->rep.count) a->rep.seq = a->seq, a->rep.t0_us = t_us;
    ps->dt_us = (uint16_t)(t_us - a->rep.t0_us);
    if (a->rep.count && ps->dt_us <= a->rep.s[a->rep.count - 1].dt_us) { /* clock went backwards */
        flush_report(a);
        a->rep.seq = a->seq, a->rep.t0_us = t_us, ps = &a->rep.s[0], ps->dt_us = 0;
    }
    memcpy(ps->q, qr, sizeof qr);
    ps->margin = margin;
    ps->flags = flags;
    a->seq++;
    uint32_t period_us = a->cfg.rate_hz ? 1000000u / a->cfg.rate_hz : 0;
    if (++a->rep.count == QT_PROTO_SAMPLES_MAX || (uint32_t)ps->dt_us + period_us >= APP_REPORT_WAIT_US) flush_report(a);
}

void app_sample(app_t *a, const void *hs)
{
    const hal_imu_sample_t *in = hs;
    app_seg_t *mv = &a->seg[HAL_IMU_MOVING], *rf = &a->seg[HAL_IMU_REF];
    if (in->sensor == HAL_IMU_REF && a->cfg.ref) {
        uint8_t fr = seg_step(a, rf, in, a->cfg.ref_mount, 0);
        /* the moving sensor silent: the reference's samples carry the stream on (its last
         * estimate stands in, flagged) */
        uint32_t since = in->t_us - (mv->seen ? mv->last_t_us : a->t0_us);
        if (since > APP_SEG_LOST_PERIODS * a->period_us) output(a, in->t_us, fr);
        return;
    }
    if (in->sensor != HAL_IMU_MOVING) return; /* a reference's sample with one sensor configured */
    uint8_t f = seg_step(a, mv, in, a->cfg.mount, (a->cfg.stream & QT_PROTO_STREAM_RAW) != 0);
    if (a->cfg.ref) f |= rf->flags & (uint8_t)~QT_PROTO_F_GAP; /* the reference's state of this instant */
    /* the joint's evidence: both sensors' samples of this instant, their gyro biases known (a
     * filter that drifts at its turn-on bias turns its world faster than the joint can tell) */
    if (a->joint_on && rf->seen && rf->last_t_us == in->t_us && rf->started && mv->started && gyro_known(rf) &&
        gyro_known(mv) &&
        !((f | rf->flags) & (QT_PROTO_F_BADIN | QT_PROTO_F_GAP)) &&
        qt_joint_update(&a->joint, q_to_f(rf->q), q_to_f(mv->q), rf->w, mv->w, rf->f, mv->f, (float)a->period_us * 1e-6f))
        rf->head = q_from_f(qt_joint_heading(&a->joint));
    output(a, in->t_us, f);
}

void app_flush(app_t *a) { flush_report(a), flush_raw(a); }

void app_button(app_t *a, int pressed, uint32_t now_us)
{
    if (pressed && !a->button_was) a->button_down_us = now_us, a->button_long = 0;
    uint32_t held = now_us - a->button_down_us;
    if (pressed && a->button_was && !a->button_long && held >= APP_BUTTON_LONG_US) {
        a->button_long = 1; /* at 2 s, not at the release: the LED answers while it is held */
        record(a, !a->recording);
    }
    if (!pressed && a->button_was && !a->button_long && held >= 30000u) {
        uint8_t rep[QT_PROTO_REPORT_LEN];
        qt_proto_tare_t t = {QT_PROTO_TARE_NOW, {0, 0, 0, 0}};
        qt_proto_enc_tare(&t, rep);
        (void)app_set_feature(a, rep, sizeof rep);
    }
    a->button_was = pressed;
}

int app_sensor_input(app_t *a, uint8_t out[QT_PROTO_SENSOR_INPUT_LEN], int poll)
{
    int16_t q[4];
    int moved = 0;
    for (int i = 0; i < 4; i++) {
        q[i] = q14(a->last, i);
        /* 1e-4 of a component in Q1.14 steps: sens * 16384 / 10000 */
        int d = q[i] - a->sensor_sent[i];
        if ((int32_t)(d < 0 ? -d : d) * 10000 >= (int32_t)a->sensor_sensitivity * 16384) moved = 1;
    }
    if (!poll && (a->sensor_reporting == QT_PROTO_SENSOR_REPORT_NONE || a->sensor_power != QT_PROTO_SENSOR_POWER_D0 ||
                  (a->sensor_sensitivity && !moved)))
        return 0;
    if (!poll) memcpy(a->sensor_sent, q, sizeof q);
    return qt_proto_enc_sensor_input(q, QT_PROTO_SENSOR_STATE_READY,
                                     poll ? QT_PROTO_SENSOR_EV_POLL_RESPONSE : QT_PROTO_SENSOR_EV_DATA_UPDATED, out);
}

int app_sensor_get_feature(const app_t *a, uint8_t *buf)
{
    memset(buf, 0, QT_PROTO_SENSOR_FEATURE_LEN);
    buf[0] = QT_PROTO_SENSOR_FEATURE_ID;
    buf[1] = a->sensor_reporting, buf[2] = a->sensor_power, buf[3] = QT_PROTO_SENSOR_STATE_READY;
    qt_le_put32(buf + 4, a->sensor_interval_ms);
    qt_le_put32(buf + 8, QT_PROTO_SENSOR_MIN_INTERVAL_MS);
    qt_le_put16(buf + 12, a->sensor_sensitivity);
    return QT_PROTO_SENSOR_FEATURE_LEN;
}

int app_sensor_set_feature(app_t *a, const uint8_t *d, uint16_t n)
{
    if (n < QT_PROTO_SENSOR_FEATURE_LEN || d[0] != QT_PROTO_SENSOR_FEATURE_ID || d[1] < 1 ||
        d[1] > QT_PROTO_SENSOR_REPORT_MAX || d[2] < 1 || d[2] > QT_PROTO_SENSOR_POWER_D4_OFF)
        return QT_EINVAL;
    uint32_t iv = qt_le_get32(d + 4);
    uint16_t sens = qt_le_get16(d + 12);
    if (sens > 10000u) return QT_EINVAL;
    a->sensor_reporting = d[1], a->sensor_power = d[2], a->sensor_sensitivity = sens;
    /* the interrupt endpoint polls every 4 ms; the sensor state and the minimum are read-only */
    a->sensor_interval_ms = iv < QT_PROTO_SENSOR_MIN_INTERVAL_MS ? QT_PROTO_SENSOR_MIN_INTERVAL_MS : iv > 1000u ? 1000u : iv;
    return 0;
}

int app_poll(app_t *a)
{
    hal_imu_sample_t s;
    int n = 0;
    while (hal_imu_read(&s) == 1) app_sample(a, &s), n++;
    hal_watchdog_kick();
    return n;
}

/* GET LOG: the summary, or the next piece of the blocks the last READ asked for */
static int log_get(app_t *a, uint8_t *buf)
{
    qt_proto_log_t r;
    memset(&r, 0, sizeof r);
    qt_log_t *l = &a->log;
    const qt_log_flash_t *fl = l->fl;
    if (a->log_ok && a->log_view == QT_PROTO_LOGV_BLOCK) {
        uint32_t off = QT_PROTO_LOG_PART * a->log_part;
        uint32_t n = a->log_part == QT_PROTO_LOG_PARTS - 1 ? QT_LOG_BLOCK - off : QT_PROTO_LOG_PART;
        r.view = QT_PROTO_LOGV_BLOCK, r.index = a->log_idx, r.part = a->log_part;
        if (fl->read(fl->ctx, a->log_idx * QT_LOG_BLOCK + off, r.data, n) == 0) {
            if (++a->log_part == QT_PROTO_LOG_PARTS) a->log_part = 0, a->log_idx = (a->log_idx + 1) % l->nblocks;
            return qt_proto_enc_log(&r, buf);
        }
        a->log_err = QT_EIO, a->log_view = QT_PROTO_LOGV_INFO; /* answered with the summary, naming it */
    } else if (a->log_ok && a->log_view == QT_PROTO_LOGV_HEADERS) {
        uint8_t b[QT_LOG_BLOCK];
        r.view = QT_PROTO_LOGV_HEADERS, r.index = a->log_idx, r.n = 2;
        int ok = 1;
        for (int k = 0; k < 2 && ok; k++) {
            qt_log_block_t h;
            ok = fl->read(fl->ctx, a->log_idx * QT_LOG_BLOCK, b, QT_LOG_BLOCK) == 0;
            int e = qt_log_block_check(b, &h), blank = 1;
            for (uint32_t i = 0; i < QT_LOG_BLOCK && blank; i++) blank = b[i] == 0xFF;
            r.data[21 * k] = (uint8_t)(int8_t)(blank ? 1 : e);
            memcpy(r.data + 21 * k + 1, b, QT_PROTO_LOG_HDR);
            a->log_idx = (a->log_idx + 1) % l->nblocks;
        }
        if (ok) return qt_proto_enc_log(&r, buf);
        a->log_err = QT_EIO, a->log_view = QT_PROTO_LOGV_INFO;
        memset(&r, 0, sizeof r);
    }
    r.view = QT_PROTO_LOGV_INFO, r.last_error = a->log_err;
    r.flags = (uint8_t)((a->recording ? QT_PROTO_LOGF_RECORDING : 0) | (a->log.wrap ? QT_PROTO_LOGF_WRAP : 0));
    if (a->log_ok) {
        r.flags |= QT_PROTO_LOGF_PRESENT;
        r.nblocks = l->nblocks, r.used = l->used, r.samples = l->samples, r.oldest = l->oldest, r.next = l->next;
        r.newest_seq = qt_log_newest_seq(l), r.refused = l->refused, r.errors = l->errors;
        uint8_t b[QT_LOG_BLOCK];
        qt_log_block_t h;
        if (l->used && fl->read(fl->ctx, l->oldest * QT_LOG_BLOCK, b, QT_LOG_BLOCK) == 0 && qt_log_block_check(b, &h) == 0)
            r.first_session = h.session, r.last_session = l->session;
    }
    return qt_proto_enc_log(&r, buf);
}

/* SET LOG: 0, or the refusal (kept for the summary's last error) */
static int log_set(app_t *a, const qt_proto_log_req_t *q)
{
    int e = 0;
    if (q->op == QT_PROTO_LOG_INFO) return a->log_view = QT_PROTO_LOGV_INFO, 0; /* the last refusal stays readable */
    if (!a->log_ok) e = QT_E_LOG_NONE;
    else if (q->op == QT_PROTO_LOG_READ && q->index >= a->log.nblocks) e = QT_E_LOG_RANGE;
    else if (q->op == QT_PROTO_LOG_READ)
        a->log_view = q->what ? QT_PROTO_LOGV_HEADERS : QT_PROTO_LOGV_BLOCK, a->log_idx = q->index, a->log_part = 0;
    else if (a->recording) e = QT_E_LOG_BUSY;
    else if (q->newest_seq != qt_log_newest_seq(&a->log) || q->used != a->log.used) e = QT_E_LOG_STALE;
    else e = qt_log_erase(&a->log) ? QT_EIO : 0, a->log_view = QT_PROTO_LOGV_INFO;
    a->log_err = (int8_t)e;
    return e;
}

int app_get_feature(app_t *a, uint8_t id, uint8_t *buf)
{
    switch (id) {
    case QT_PROTO_ID_INFO: {
        qt_proto_info_t in;
        memset(&in, 0, sizeof in);
        in.proto = QT_PROTO_VERSION, in.fw[0] = FW_MAJOR, in.fw[1] = FW_MINOR, in.fw[2] = FW_PATCH;
        in.mode = a->cfg.mode, in.stream = a->cfg.stream, in.rate_hz = a->cfg.rate_hz, in.max_rate_hz = QT_PROTO_MAX_RATE_HZ;
        in.flags = (uint8_t)((APP_IS_FIXED ? QT_PROTO_INFO_FIXED : 0) | (hal_imu_count() > 1 ? QT_PROTO_INFO_TWO_IMU : 0));
        strncpy(in.board, hal_board_name(), 16), strncpy(in.imu, hal_imu_name(), 12), strncpy(in.serial, hal_serial(), 16);
        return qt_proto_enc_info(&in, buf);
    }
    case QT_PROTO_ID_CONFIG: return qt_proto_enc_config(&a->cfg, buf);
    case QT_PROTO_ID_TARE: {
        qt_proto_tare_t t = {0, {q30(a->tare, 0), q30(a->tare, 1), q30(a->tare, 2), q30(a->tare, 3)}};
        return qt_proto_enc_tare(&t, buf);
    }
    case QT_PROTO_ID_MODEL: {
        qt_proto_model_state_t ms = {a->up.receiving ? QT_PROTO_UP_RECEIVING : QT_PROTO_UP_IDLE, a->up.received,
                                     a->up.receiving ? a->up.expected : a->up.received,
                                     a->model_ok ? a->model_crc : 0, a->model_ok ? a->model_len : 0, a->up.last_error};
        return qt_proto_enc_model_state(&ms, buf);
    }
    case QT_PROTO_ID_RECORD: {
        qt_proto_record_t r = {0, (uint8_t)a->recording, a->log_ok ? a->log.samples : 0,
                               a->log_ok ? a->log.nblocks * QT_LOG_PER_BLOCK : 0};
        return qt_proto_enc_record(&r, buf);
    }
    case QT_PROTO_ID_CALIB: {
        qt_proto_calib_t c = a->seg[a->cal_view].cal;
        c.last_error = a->cal_err;
        return qt_proto_enc_calib(&c, buf);
    }
    case QT_PROTO_ID_LOG: return log_get(a, buf);
    case QT_PROTO_ID_STATUS:
        a->st.c[QT_PROTO_ST_UPTIME_MS] = hal_time_us() / 1000u;
        a->st.c[QT_PROTO_ST_BADUPLOAD] = a->up.bad;
        return qt_proto_enc_status(&a->st, buf);
    }
    return QT_ENOENT;
}

static int bad(app_t *a)
{
    a->st.c[QT_PROTO_ST_BADREPORT]++;
    return QT_EINVAL;
}

int app_set_feature(app_t *a, const uint8_t *r, uint16_t len)
{
    if (!r || len != QT_PROTO_REPORT_LEN) return bad(a);
    switch (r[0]) {
    case QT_PROTO_ID_CONFIG: {
        qt_proto_config_t c;
        if (qt_proto_dec_config(r, len, &c)) return bad(a);
        int same = c.rate_hz == a->cfg.rate_hz && c.mode == a->cfg.mode && !memcmp(c.mount, a->cfg.mount, 9) &&
                   c.log == a->cfg.log;
        if (apply_config(a, &c)) return bad(a);
        if (!same) (void)persist(a); /* settings, not the stream bits (no flash write per session) */
        return 0;
    }
    case QT_PROTO_ID_CALIB: {
        qt_proto_calib_t c;
        int e = qt_proto_dec_calib(r, len, &c);
        if (!e && c.last_error) e = QT_E_FIELD; /* get-only */
        a->cal_err = (int8_t)e;
        if (!e && c.sensor == HAL_IMU_REF && hal_imu_count() < 2) e = QT_E_FIELD; /* no such sensor */
        a->cal_err = (int8_t)e;
        if (e) return bad(a), e; /* the calibration in force stays */
        a->seg[c.sensor].cal = c, a->cal_view = c.sensor;
        filter_calib(&a->seg[c.sensor]);
        (void)persist(a); /* a board without storage keeps it until power-off */
        return 0;
    }
    case QT_PROTO_ID_TARE: {
        qt_proto_tare_t t;
        if (qt_proto_dec_tare(r, len, &t) || t.op == 0) return bad(a);
        app_seg_t *rs = &a->seg[HAL_IMU_REF];
        if (t.op == QT_PROTO_TARE_HEADING) {
            if (!a->cfg.ref) return bad(a); /* one sensor: its heading is the world's */
            /* (h q_ref)* q_mov = q_cal wants h = q_mov (q_ref q_cal)*: its turn about the vertical */
            rs->head = q_twist_z(q_mul(a->seg[HAL_IMU_MOVING].q, q_tare(q_mul(rs->q, q_from30(t.q)), q_identity())));
            if (a->joint_on) qt_joint_set_heading(&a->joint, q_to_f(rs->head));
        } else if (t.op == QT_PROTO_TARE_NOW) {
            a->tare = pose_now(a), a->tared = 1;
        } else {
            a->tare = rs->head = q_identity(), a->tared = 0;
            if (a->joint_on) qt_joint_init(&a->joint, &a->joint.set); /* it acquires the heading again */
        }
        a->have_last = 0;
        return 0;
    }
    case QT_PROTO_ID_MODEL: {
        qt_proto_model_t m;
        if (qt_proto_dec_model(r, len, &m)) return bad(a);
        int rc = qt_proto_upload_step(&a->up, &m);
        if (rc < 0) {
            if (!a->up.receiving && a->persist_pending) (void)persist(a);
            return rc; /* counted by the upload itself */
        }
        if (rc == 1) {
            qt_qvol_t v;
            uint8_t pose;
            qt_err_t e = model_fits(a, a->stage, a->up.expected, &v, &pose);
            if (e != QT_OK) {
                a->up.last_error = (int8_t)e, a->up.bad++;
                if (a->persist_pending) (void)persist(a);
                return e; /* the previous model stays active */
            }
            load_model(a, a->stage, a->up.expected);
            (void)persist(a);
        } else if (!a->up.receiving && a->persist_pending) {
            (void)persist(a); /* settings set during an upload that ended */
        }
        return 0;
    }
    case QT_PROTO_ID_RECORD: {
        qt_proto_record_t c;
        if (qt_proto_dec_record(r, len, &c) || c.op == 0) return bad(a);
        if (c.op == QT_PROTO_REC_CLEAR) return bad(a); /* erasing is LOG ERASE's, after a verified copy */
        record(a, c.op == QT_PROTO_REC_START);
        return 0;
    }
    case QT_PROTO_ID_LOG: {
        qt_proto_log_req_t q;
        if (qt_proto_dec_log_req(r, len, &q)) return bad(a);
        int e = log_set(a, &q);
        if (e) a->st.c[QT_PROTO_ST_BADREPORT]++;
        return e;
    }
    case QT_PROTO_ID_BOOT:
        if (qt_proto_dec_boot(r, len)) return bad(a);
        flush_report(a);
        hal_enter_bootloader();
        return 0;
    }
    return bad(a);
}

int app_link_frame(app_t *a, const uint8_t *f, uint32_t n, app_frame_out_t out)
{
    /* a SET of the wrong length (a frame cut short, a host that died mid-frame) is malformed:
     * counted below and not answered, so that no host takes its refusal for the answer to
     * a request of its own */
    if (n == 1 + QT_PROTO_REPORT_LEN && f[0] == QT_FRAME_SET) {
        uint8_t ack[2] = {f[1], 0};
        int rc = app_set_feature(a, f + 1, QT_PROTO_REPORT_LEN);
        if (rc != 0) ack[1] = 1;
        out(QT_FRAME_ACK, ack, 2);
        return rc == 0 && f[1] == QT_PROTO_ID_CONFIG;
    }
    if (n == 2 && f[0] == QT_FRAME_GET) {
        uint8_t rep[QT_PROTO_REPORT_LEN];
        int len = app_get_feature(a, f[1], rep);
        if (len > 0) out(QT_FRAME_FEAT, rep, (uint32_t)len);
        else {
            uint8_t nak[2] = {f[1], 1};
            out(QT_FRAME_ACK, nak, 2);
        }
        return 0;
    }
    a->st.c[QT_PROTO_ST_BADREPORT]++;
    return 0;
}

void app_imu_rec_enc(const hal_imu_sample_t *s, uint8_t out[APP_IMU_REC_LEN])
{
    const float *v[3] = {s->g, s->a, s->m};
    qt_le_put32(out, s->t_us);
    for (int k = 0; k < 3; k++)
        for (int i = 0; i < 3; i++) {
            uint32_t b;
            memcpy(&b, &v[k][i], 4);
            qt_le_put32(out + 4 + 12 * k + 4 * i, b);
        }
    qt_le_put32(out + 40, (uint32_t)s->flags | (uint32_t)s->sensor << 8);
}

void app_imu_rec_dec(const uint8_t in[APP_IMU_REC_LEN], hal_imu_sample_t *s)
{
    float *v[3] = {s->g, s->a, s->m};
    s->t_us = qt_le_get32(in);
    for (int k = 0; k < 3; k++)
        for (int i = 0; i < 3; i++) {
            uint32_t b = qt_le_get32(in + 4 + 12 * k + 4 * i);
            memcpy(&v[k][i], &b, 4);
        }
    uint32_t f = qt_le_get32(in + 40);
    s->flags = (uint8_t)f, s->sensor = (uint8_t)(f >> 8);
}

int app_link_rx(app_t *a, app_rx_t *rx, const uint8_t *bytes, uint32_t n, app_frame_out_t out)
{
    int configured = 0;
    for (uint32_t i = 0; i < n; i++) {
        if (bytes[i]) {
            if (rx->discarding) continue;
            if (rx->len == sizeof rx->buf) {
                rx->discarding = 1, rx->len = 0, a->st.c[QT_PROTO_ST_BADREPORT]++;
                continue;
            }
            rx->buf[rx->len++] = bytes[i];
            continue;
        }
        if (!rx->discarding && rx->len) { /* a lone delimiter only resynchronizes */
            uint8_t dec[APP_RX_MAX];
            long d = qt_frame_cobs_dec(rx->buf, rx->len, dec, sizeof dec);
            if (d < 1) a->st.c[QT_PROTO_ST_BADREPORT]++;
            else configured |= app_link_frame(a, dec, (uint32_t)d, out);
        }
        rx->len = 0, rx->discarding = 0;
    }
    return configured;
}
