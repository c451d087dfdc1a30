/* qtrack drift correction: gyro bias, gravity and magnetometer on top of Tait's integrator.
 *
 * The estimate is split into three rotations (after Laidig & Seel's VQF):
 *   q = q_mag  q_acc  q_gyr
 *   q_gyr  body -> an inertial frame I: the gyro integrated (bias removed);
 *   q_acc  I -> a frame E' whose z is up: the inclination correction;
 *   q_mag  E' -> ENU: a rotation about up (heading), from the magnetometer in 9D.
 * The accelerometer is rotated into I and low-pass filtered there (time constant tau_acc):
 * in a frame that does not turn with the body, linear accelerations average out while
 * gravity stays put, so q_acc can align the filtered vector with up at every step without
 * following the motion. The magnetometer's horizontal direction in E' corrects the heading
 * with time constant tau_mag, skipped while the field's norm or dip differs from the
 * learned reference (a magnetic disturbance). The gyro bias is estimated at rest (gyro and
 * accelerometer steady for rest_time) from the low-passed gyro, and while moving from the
 * inclination corrections that the bias causes. An accelerometer sample that is no gravity at
 * all -- its largest axis below acc_min g (a zero reading, free fall) or above acc_max g (a
 * saturated axis, an impact) -- is left out of its window's mean; a window with none left
 * steers nothing (the low-pass holds), and the filter aligns at the first usable one (a zero
 * reading at power-up does not align it). In 9D a field that is constant in the body (a
 * magnet fixed to the sensor) is learned from pairs of views the gyro relates, and taken off.
 *
 * Cost: q itself is the state (q_gyr is never stored; the corrections turn q from the left),
 * kept unit at every sample, so reading it costs nothing; the correction from each window of
 * samples runs in stages, one per sample during the next window, so that no sample costs more
 * than about twice the mean (docs/fusion.md). The float path uses only IEEE-exact operations
 * (no libm): every core computes the same bits.
 *
 * Units: s, rad/s, m/s^2, uT (any unit for the magnetometer: only its direction and the
 * ratio to the learned norm are used). Float (qt_fusion_*) with no allocation. Prefix
 * qt_fusion_.
 */
#ifndef QTRACK_FUSION_H
#define QTRACK_FUSION_H

#include <stdint.h>

#include "qtrack/qfix.h"
#include "qtrack/quat.h"

typedef enum { QT_FUSION_GYRO = 0, QT_FUSION_6D, QT_FUSION_9D } qt_fusion_mode_t;

#define QT_FUSION_G 9.81 /* 1 g, m/s^2 (docs/conventions.md): the unit of acc_min and acc_max */
#define QT_FUSION_G_Q16 642908 /* QT_FUSION_G in Q16.16, for the fixed path */
#define QT_FUSION_GYRO_MAX 70  /* rad/s, gyro_max's default (4000 deg/s: beyond any MEMS gyro's range) */

typedef struct {
    float tau_acc;          /* s, low-pass of the inertial-frame accelerometer (3) */
    float tau_mag;          /* s, heading correction time constant (9) */
    float tau_bias;         /* s, time constant of the motion bias estimate (60; the fixed path) */
    /* the float path's bias is a Kalman estimate (after VQF): a random walk with this prior
     * and drift, measured at rest (the low-passed gyro) and in motion (the inclination
     * corrections it causes, through the same low-pass as the accelerometer) */
    float bias_sigma0;      /* rad/s, prior std of each component at the start (0.2 = 11 deg/s) */
    float bias_drift;       /* rad/s per sqrt(s), how fast the bias may wander (0.001) */
    float bias_sigma_rest;  /* rad/s, noise of the rest measurement (0.005) */
    float bias_sigma_motion; /* rad/s, noise of the motion measurement (0.1: linear accelerations
                               steer the corrections too, correlated over the low-pass) */
    float bias_max;         /* rad/s, largest bias believed, a norm (0.6: 20 deg/s on each axis, the
                               MPU-6050's initial zero-rate tolerance, is 0.605) */
    float rest_gyro;        /* rad/s, rest: gyro within this of its low-pass (0.035 = 2 deg/s) */
    float rest_acc;         /* m/s^2, rest: accelerometer within this of its low-pass (0.5) */
    float rest_time;        /* s, rest lasts this long before its bias is used (1.5) */
    float rest_tau;         /* s, low-pass of gyro and accelerometer that rest is judged against (0.5) */
    float mag_norm_tol;     /* fraction, field norm off by more = disturbed (0.1) */
    float mag_dip_tol;      /* rad, dip angle off by more = disturbed (0.175 = 10 deg) */
    float mag_new_time;     /* s, a steady new field is accepted as the reference after (20) */
    float mag_ref_tau;      /* s, the reference field's norm and dip follow an undisturbed field (30) */
    /* the residual hard iron learned in motion (9D): a magnet fixed to the sensor (fusion.c) */
    float hi_sigma;         /* uT, noise of one view-pair equation (1: noise and field gradients) */
    float hi_sigma0;        /* uT, std of the estimate at the start (5: after a calibration) */
    float hi_sigma_new;     /* uT, its std after a change is detected (100; 0: never learned) */
    float hi_turn;          /* rad, the body turns this much between the two views of an equation
                               (0.35; at most 1.5) */
    float corr_rate;        /* Hz, the corrections run at about this rate on the mean of the
                               samples in between (25): the cost per sample stays small */
    float gyro_max;         /* rad/s, a gyro reading beyond is refused like a NaN (70 = 4000 deg/s,
                               beyond every MEMS gyro's full scale) */
    float acc_min, acc_max; /* g (9.81 m/s^2), an accelerometer sample whose largest axis is
                               outside is no gravity (0.02, 8: a zero reading; saturation or
                               an impact) */
    float mag_calib[12];    /* hard iron (3, uT) then soft iron (3x3 row-major): m = S (raw - h) */
    float acc_offset[3];    /* m/s^2 (0) and */
    float acc_scale[3];     /* scale (1) of the accelerometer: a = A (raw - offset), A symmetric */
    float acc_cross[3];     /* with acc_scale on its diagonal and these off it: xy, xz, yz (0) */
    float gyro_bias[3];     /* rad/s, the gyro bias known at the start (0: learned at rest or in
                               motion), of the raw reading: w = G (raw - bias) */
    float gyro_matrix[9];   /* G, row-major (identity): the gyro's scale and axes in the
                               accelerometer's frame (qtrack calibrate-acc, docs/fusion.md) */
} qt_fusion_settings_t;

void qt_fusion_defaults(qt_fusion_settings_t *s);

/* What a closed correction window hands to the stages that correct from it (fusion.c). */
typedef struct {
    qt_vec3_t sum;               /* m/s^2, the accelerometer summed (acc_sum) */
    qt_quat_t q;                 /* the estimate at the window's end */
    uint16_t n, out;             /* samples, of them left out */
    float dt;                    /* s, the window's length */
    qt_vec3_t mag;               /* the magnetometer at the window's last sample (9D) */
    /* worked out by the stages */
    qt_vec3_t ai, ab;            /* m/s^2: the mean accelerometer in frame I, in the body */
    qt_quat_t qg;                /* q_gyr (body -> I) at the window's end */
    uint16_t used;               /* accelerometer samples in the mean */
    uint8_t ok, impact, has_mag; /* all finite; a sample left out; a magnetometer given */
    uint8_t settled;             /* a rest was just established */
    uint8_t nmeas;               /* scalar bias measurements queued (rest 3, motion 2) */
    qt_quat_t qc;                /* the inclination turn, in E' */
    qt_vec3_t corr;              /* rad, its rotation vector */
    qt_vec3_t me;                /* the field in E' (9D) */
    qt_vec3_t mb;                /* the field in the body, the static calibration applied (9D) */
    qt_quat_t hd;                /* a pair of views of it: the turn from the first to the second */
    qt_vec3_t hm0;               /* and the first view */
    float ht;                    /* s between them */
    float hnis, hnis0;           /* their normalized innovations summed; the same for hi = 0 */
    float in[8];                 /* the motion measurement's low-pass inputs, then outputs */
    float h[3][3], y[3], r[3];   /* the queued measurements y = h . b, noise variance r; before
                                    them the hard iron's equations h . hi = y (uT) */
} qt_fusion_window_t;

typedef struct {
    qt_fusion_settings_t set;
    qt_fusion_mode_t mode;
    int started;
    /* q = q_mag q_acc q_gyr, body -> ENU, kept ready: each sample turns it by the gyro
     * (q_gyr is never stored: it is (q_mag q_acc)* q), each correction turns it from the
     * left, so reading the orientation costs nothing */
    qt_quat_t q, q_acc, q_mag;
    qt_vec3_t bias;              /* rad/s */
    float bias_P[6];             /* its covariance, (rad/s)^2: xx, yy, zz, xy, xz, yz */
    /* second-order Butterworth low-passes (tau_acc), run at the correction rate as state-
     * variable filters (two integrator states each: no pole near 1 in the arithmetic, so
     * float rounding is not amplified as a direct form's would be at this low a cut-off) */
    float lp_g[3];               /* coefficients a1, a2, a3 for the interval lp_dt */
    float lp_dt;                 /* s */
    float lp_s[3][2];            /* the inertial-frame accelerometer's states (m/s^2) */
    float lpR_s[8][2];           /* rows x, y of body -> E' (6) and of R bias (2, rad/s) */
    int lpR_on;                  /* those low-passes started */
    qt_vec3_t acc_sum;           /* accelerometer summed since the window began, in the frame
                                    q_mag q_acc maps I to (turned with it when it changes); in
                                    the body in gyro mode (rest detection only) */
    qt_quat_t q_win;             /* q_gyr at the start of the window */
    float sum_dt;                /* s summed */
    uint16_t sum_n, corr_every;  /* samples summed; samples per correction */
    uint16_t sum_out;            /* of them, accelerometer samples left out (acc_min, acc_max) */
    /* the correction of the last window, in stages spread over the next window's samples:
     * stage (0 = none pending), stages_per_sample; close_skip: none runs on the closing
     * sample (its own work is the window's close) when the others hold them at that rate */
    uint8_t stage, per_sample, close_skip;
    uint8_t axes;                /* acc_cross or gyro_matrix other than zero and identity */
    uint8_t acc_cal;             /* the accelerometer's calibration: 0 none (offset 0, scale 1), 1 its
                                    diagonal, 2 with its cross terms */
    qt_fusion_window_t w;
    float acc_lo, acc_hi;        /* m/s^2, acc_min and acc_max */
    qt_vec3_t acc_lp;            /* the low-pass's output, m/s^2, frame I */
    /* rest detection */
    qt_vec3_t rest_g, rest_a;    /* first-order low-passes of gyro and accelerometer */
    float rest_t;                /* s at rest so far */
    /* magnetometer reference */
    float mag_norm, mag_dip;     /* learned field norm and dip (rad) */
    float mag_dist_t, mag_new_norm, mag_new_dip;
    int mag_ref;                 /* reference learned */
    int mag_settled;             /* 0 after a start in motion, while the dip reference follows the
                                    settling inclination (mag_judge) */
    /* residual hard iron (9D): m - hi is the field a world-fixed field turns into */
    qt_vec3_t hi;                /* uT, body */
    float hi_P[6];               /* its covariance, uT^2: xx, yy, zz, xy, xz, yz */
    qt_vec3_t hi_m0;             /* the anchor view: field in the body (static calibration applied) */
    qt_quat_t hi_q0;             /* and q_gyr there */
    float hi_t;                  /* s since the anchor */
    float hi_nis;                /* the equations' normalized innovation, low-passed (3 expected) */
    float hi_nis0;               /* the same had hi been 0 */
    int hi_anchor;               /* an anchor view is held */
    int hi_learning;             /* hi is being learned (a change was seen); else it is the calibration's 0 */
    uint32_t hi_resets;          /* changes detected (a magnet attached or moved) */
    uint32_t mag_disturbed;      /* samples judged disturbed */
    uint32_t n;                  /* updates */
    uint32_t nc;                 /* corrections */
    uint32_t bad_windows;        /* correction windows dropped for a non-finite accelerometer or magnetometer */
    uint32_t acc_out;            /* accelerometer samples left out (no gravity) */
    uint32_t rest_n;             /* corrections at rest that measured the bias */
} qt_fusion_t;

void qt_fusion_init(qt_fusion_t *f, qt_fusion_mode_t mode, const qt_fusion_settings_t *s);
/* A new calibration (s's acc_*, gyro_*, mag_calib) into a running filter: its orientation goes
 * on; its bias estimate is set to the calibration's when set_bias. */
void qt_fusion_calibrate(qt_fusion_t *f, const qt_fusion_settings_t *s, int set_bias);
/* Initial alignment from the first sample: inclination from the accelerometer, heading
 * from the magnetometer (9D). Optional: without it the first update aligns. */
void qt_fusion_align(qt_fusion_t *f, qt_vec3_t acc, const qt_vec3_t *mag);
/* One sample: gyro (rad/s) over the interval dt (s) that ends now, accelerometer, and
 * magnetometer (may be NULL outside 9D). A non-finite gyro, one beyond gyro_max, or a dt
 * outside (0, 1) s is ignored (returns QT_EINVAL); a non-finite accelerometer or magnetometer
 * drops that correction window (counted in bad_windows). */
int qt_fusion_update(qt_fusion_t *f, qt_vec3_t gyr, qt_vec3_t acc, const qt_vec3_t *mag, float dt);
/* body -> ENU: the state itself, kept unit at every step */
qt_quat_t qt_fusion_quat(const qt_fusion_t *f);

/* ---- fixed point (qt_fusionx_*): the same algorithm, integer only ----
 * Formats: gyro Q7.24 rad/s, accelerometer Q16.16 m/s^2, magnetometer Q16.16 uT, dt in
 * microseconds; quaternions Q1.30; angles Q3.29 rad. */
typedef struct {
    uint32_t tau_acc_us, tau_mag_us, tau_bias_us; /* 3 s, 9 s, 60 s */
    int32_t bias_max_q24;       /* rad/s, Q7.24 (0.6) */
    int32_t rest_gyro_q24;      /* rad/s, Q7.24 (0.035) */
    int32_t rest_acc_q16;       /* m/s^2, Q16.16 (0.5) */
    uint32_t rest_time_us;      /* 1.5 s */
    uint32_t rest_tau_us;       /* 0.5 s, the rest detector's low-pass */
    int32_t mag_norm_tol_q16;   /* fraction, Q16.16 (0.1) */
    int32_t mag_dip_tol_q29;    /* rad, Q3.29 (0.175) */
    uint32_t mag_new_time_us;   /* 20 s */
    uint32_t corr_interval_us;  /* 40000: 25 Hz */
    int32_t acc_min_q16, acc_max_q16; /* m/s^2, Q16.16 (0.02 g, 8 g) */
    int32_t gyro_max_q24;       /* rad/s, Q7.24 (70): a reading beyond is refused */
    int32_t mag_calib_q16[12];  /* hard iron (uT) then soft iron, Q16.16 */
    int32_t acc_offset_q16[3];  /* m/s^2, Q16.16 (0) */
    int32_t acc_scale_q30[3];   /* Q2.30 (1): a = A (raw - offset), A's diagonal */
    int32_t acc_cross_q30[3];   /* Q2.30 (0): A off its diagonal, xy xz yz */
    int32_t gyro_bias_q24[3];   /* rad/s, Q7.24: the bias known at the start (0), of the raw reading */
    int32_t gyro_matrix_q30[9]; /* Q2.30 (identity): w = G (raw - bias) */
    /* the bias's Kalman filter, variances in (rad/s)^2 Q0.32 (as the float path's sigmas) */
    int32_t bias_var0_q32;       /* prior, 0.2^2 (171798692) */
    int32_t bias_drift2_q32;     /* growth per second, 0.001^2 (4295) */
    int32_t bias_var_rest_q32;   /* rest measurement, 0.005^2 (107374) */
    int32_t bias_var_motion_q32; /* motion measurement, 0.1^2 (42949673) */
    /* the residual hard iron (fusion.c), variances in uT^2 Q16 */
    int32_t hi_var_q16;          /* one equation's noise, 1^2 (65536) */
    int32_t hi_var0_q16;         /* at the start, 0.1^2 (655) */
    int32_t hi_var_new_q16;      /* after a change, 100^2 (655360000) */
    int32_t hi_turn_q30;         /* sin of half the turn between the views, Q30 (0.174: 0.35 rad) */
} qt_fusionx_settings_t;

/* The fixed path's closed window (qt_fusion_window_t's fields in integers). */
typedef struct {
    int64_t sum[3];              /* m/s^2, Q16.16 sums (acc_sum) */
    qt_qfix_t q;                 /* the estimate at the window's end, Q1.30 */
    uint16_t n, out;
    uint32_t dt_us;
    int32_t mag[3];              /* uT, Q16.16 */
    int64_t ai[3], ab[3];        /* m/s^2, Q16.16: mean in I, in the body */
    qt_qfix_t qg;                /* q_gyr at the window's end, Q1.30 */
    uint16_t used;
    uint8_t impact, has_mag, settled, nmeas;
    qt_qfix_t qc;                /* the inclination turn, Q1.30 */
    int64_t corr[2];             /* rad, Q30: its rotation vector, x and y of E' */
    qt_vfix_t me;                /* the field in E', Q16.16 */
    qt_vfix_t mb;                /* the field in the body, the static calibration applied, Q16.16 */
    qt_qfix_t hd;                /* a pair of views: the turn between them, Q1.30 */
    qt_vfix_t hm0;               /* and the first view, Q16.16 */
    uint32_t ht_us;              /* between them */
    int64_t hnis, hnis0;         /* their normalized innovations, Q16 */
    int64_t in[8];               /* the motion measurement's low-pass inputs, then outputs, Q30 */
    int64_t h[3][3], y[3], r[3]; /* queued measurements: h Q30, y rad/s Q24, r (rad/s)^2 Q32; before
                                    them the hard iron's equations (y uT Q16) */
} qt_fusionx_window_t;

typedef struct {
    qt_fusionx_settings_t set;
    qt_fusion_mode_t mode;
    int started;
    qt_qfix_t q, q_acc, q_mag, q_win;      /* Q1.30; q = q_mag q_acc q_gyr kept ready (float path) */
    int32_t bias[3];                       /* rad/s, Q7.24 */
    int64_t bias_P[6];                     /* its covariance, (rad/s)^2 Q0.32: xx, yy, zz, xy, xz, yz */
    int32_t lp_g[3];                       /* the state-variable low-pass's a1, a2, a3, Q2.30 */
    uint32_t lp_dt_us;
    int64_t lp_s[3][2];                    /* m/s^2, Q.24 */
    int64_t lpR_s[8][2];                   /* the float path's lpR, Q30 */
    int lpR_on;
    int64_t acc_sum[3];                    /* m/s^2, Q16.16 sums: ENU as the frame stands (body in gyro mode) */
    uint32_t sum_us;
    uint16_t sum_n, corr_every;
    uint16_t sum_out;                      /* accelerometer samples left out of the window */
    uint8_t stage, per_sample, close_skip; /* the staged correction (fusion.c) */
    uint8_t axes;                          /* acc_cross or gyro_matrix other than zero and identity */
    uint8_t acc_cal;                       /* 0 none, 1 the diagonal, 2 with the cross terms */
    qt_fusionx_window_t w;
    int32_t rest_g[3];                     /* Q7.24 */
    int32_t rest_a[3];                     /* Q16.16 */
    uint32_t rest_us;
    int32_t mag_norm, mag_dip, mag_new_norm, mag_new_dip; /* Q16.16 uT, Q3.29 rad */
    uint32_t mag_dist_us;
    int mag_ref;
    int mag_settled; /* as the float path's */
    int32_t hi[3];                         /* the residual hard iron, uT Q16.16 (fusion.c) */
    int64_t hi_P[6];                       /* uT^2 Q16 */
    qt_vfix_t hi_m0;                       /* the anchor view, Q16.16 */
    qt_qfix_t hi_q0;
    uint32_t hi_us;
    int64_t hi_nis, hi_nis0;               /* Q16 */
    int hi_anchor, hi_learning;
    uint32_t hi_resets;
    uint32_t mag_disturbed, n, nc;
    uint32_t acc_out;                      /* accelerometer samples left out (no gravity) */
    uint32_t rest_n;                       /* corrections at rest that measured the bias */
} qt_fusionx_t;

void qt_fusionx_defaults(qt_fusionx_settings_t *s);
/* The float settings in the fixed path's formats (rounded, saturated): one conversion for the
 * host's `fuse --fixed` and the fixed-point device's calibration. In fusion.c: it uses floats,
 * and an image that links only the fixed path (tests/cross/fixonly.c) does not need it. */
void qt_fusion_settings_fixed(const qt_fusion_settings_t *s, qt_fusionx_settings_t *x);
void qt_fusionx_init(qt_fusionx_t *f, qt_fusion_mode_t mode, const qt_fusionx_settings_t *s);
void qt_fusionx_calibrate(qt_fusionx_t *f, const qt_fusionx_settings_t *s, int set_bias);
void qt_fusionx_align(qt_fusionx_t *f, const int32_t acc_q16[3], const int32_t *mag_q16);
/* dt_us in (0, 1 s); -1 refused. */
int qt_fusionx_update(qt_fusionx_t *f, const int32_t gyr_q24[3], const int32_t acc_q16[3], const int32_t *mag_q16,
                      uint32_t dt_us);
qt_qfix_t qt_fusionx_quat(const qt_fusionx_t *f);

#endif
