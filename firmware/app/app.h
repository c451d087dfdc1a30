/* The device program: sample, fuse, tare, keep samples hemisphere-consistent, check the
 * joint-limit model, signal violations and stream reports; answer the host's feature
 * reports (proto.h). Board-independent: it talks to the board only through hal.h.
 * Prefix app_. */
#ifndef QTRACK_APP_H
#define QTRACK_APP_H

#include <stdint.h>

#include "qtrack/frame.h"
#include "qtrack/fusion.h"
#include "qtrack/joint.h"
#include "qtrack/hal.h"
#include "qtrack/proto.h"
#include "qtrack/qfix.h"
#include "qtrack/qvol.h"

/* Boards with little RAM shrink HAL_MODEL_MAX (hal.h; the micro:bit has 16 KiB). */

/* APP_FIXED (boards without an FPU, e.g. Cortex-M0): the filter, tare, hemisphere and
 * limit check run in integers (qt_fusionx_*, Q1.30 quaternions, qt_qvol_checkx); else in
 * float. The IMU samples stay SI floats at the HAL and are converted once. */
#if defined(APP_FIXED) && APP_FIXED
typedef qt_fusionx_t app_filter_t;
typedef qt_qfix_t app_quat_t; /* Q1.30 */
#else
typedef qt_fusion_t app_filter_t;
typedef qt_quat_t app_quat_t;
#endif

/* One IMU's state: its filter and calibration, and where its samples left it. A board with
 * two (cfg.ref) has the moving segment's in seg[HAL_IMU_MOVING] and the reference's in
 * seg[HAL_IMU_REF]; the output is then q_ref* q_mov, the moving segment in the reference's
 * frame. */
typedef struct {
    app_filter_t fusion;
    qt_proto_calib_t cal;    /* calibration in force (proto.h CALIB) */
    uint32_t last_t_us;      /* its last sample (device clock, us) */
    uint32_t ok_t_us;        /* its last reading the filter took */
    int started;             /* aligned: a usable first sample seen */
    int seen, ok_seen;       /* a sample / an accepted reading since the filter started */
    uint8_t flags;           /* its last sample's sensor flags (QT_PROTO_F_GSAT .. GAP) */
    app_quat_t q;            /* its orientation, body -> world */
    app_quat_t head;         /* the reference's: a turn about the vertical from its world to the
                                moving sensor's (TARE HEADING, then the joint constraint) */
    qt_vec3_t w, f;          /* its last body rate (bias removed), rad/s, and specific force, m/s^2 */
} app_seg_t;

/* Two sensors: one is lost (QT_PROTO_F_SEGLOST) once it has had no accepted reading for this
 * many sample periods, counted at the other's samples; a reference lost is replaced by its last
 * estimate, a moving sensor lost by its last estimate, output at the reference's samples. */
#define APP_SEG_LOST_PERIODS 3u

typedef struct {
    app_seg_t seg[2];        /* [HAL_IMU_MOVING], [HAL_IMU_REF] (cfg.ref) */
    qt_proto_config_t cfg;
    app_quat_t tare;         /* output = tare* q */
    int tared;
    app_quat_t last;         /* last output, for hemisphere continuity */
    int have_last;
    uint32_t period_us;      /* nominal sample period */
    /* limit model: active one and the upload staging area */
    uint8_t model[HAL_MODEL_MAX];
    uint32_t model_len;
    uint32_t model_crc;      /* CRC-32 of the whole blob, as the host computed it for BEGIN */
    qt_qvol_t qvol;
    int model_loaded;        /* a valid model is held (stored with the settings) */
    uint8_t model_pose;      /* the pose it checks (QT_QVOL_POSE_*) */
    int model_ok;            /* it is checked: loaded, and its pose the one this configuration
                                reports (one sensor's or the relative one) */
    uint8_t stage[HAL_STORE_MAX]; /* upload staging, and where the store image is built */
    qt_proto_upload_t up;
    /* the last refusal of a calibration, and which sensor's a GET CALIB answers (the last SET's) */
    int8_t cal_err;
    uint8_t cal_view;
    int persist_pending;     /* settings changed while an upload held the stage: store after it */
    /* recording: the sample log in the board's flash (qtrack/log.h), if it has one */
    qt_log_t log;
    int log_ok;
    int recording;
    /* reading it back (proto.h LOG): what the next GET answers, where it is, the last refusal */
    uint8_t log_view, log_part;
    uint32_t log_idx;
    int8_t log_err;
    /* reports being filled */
    qt_proto_samples_t rep;
    qt_proto_raw_t raw;
    uint16_t seq;
    qt_proto_status_t st;
    int violation;           /* current pose outside the model */
    int led;                 /* what the LED shows (-1 not set yet): written on a change only, a
                                line behind an I2C/USB bridge costs a transfer a write */
    uint8_t lost;            /* QT_PROTO_S_REF_LOST | QT_PROTO_S_MOV_LOST as of the last output */
    /* two sensors with the joint centre configured (cfg.joint_mm): the relative heading kept */
    qt_joint_t joint;
    int joint_on;
    uint32_t t0_us;          /* the first sample since the filters started (t0_set): a sensor
                                silent since then is lost after APP_SEG_LOST_PERIODS */
    int t0_set;
    qt_proto_segments_t segs; /* SEGMENTS report being filled (cfg.ref, QT_PROTO_STREAM_SEGMENTS) */
    /* USB boards' HID sensor interface (interface 1) */
    uint32_t sensor_interval_ms;
    uint8_t sensor_reporting, sensor_power; /* selector values the host set (proto.h) */
    uint16_t sensor_sensitivity;            /* change sensitivity, 1e-4 of a component */
    int16_t sensor_sent[4];                 /* the pose of the last input report, Q1.14 */
    /* the tare button: pressed since (us), 0 released */
    uint32_t button_down_us;
    int button_was;
    int button_long;  /* this press was held long enough to start or stop recording */
} app_t;

/* Starts the program: the stored model, settings and calibration; the board's own settings
 * (rate, mode, mount) where none are stored (NULL: 100 Hz, 9D, orientation, identity). */
void app_init(app_t *a, const qt_proto_config_t *board_defaults);
/* Reads every ready IMU sample and processes it; returns the number processed. */
int app_poll(app_t *a);
/* Processes one IMU sample (also for boards that push samples). */
void app_sample(app_t *a, const void *hal_sample);
/* Sends the report being filled (at the end of a run, or before a pause). */
void app_flush(app_t *a);
/* Feature reports: GET fills buf (64 bytes) and returns its length, or QT_ENOENT for an unknown
 * ID; SET applies a report: 0, or the qt_err_t of its refusal (counted, nothing changed). */
int app_get_feature(app_t *a, uint8_t id, uint8_t *buf);
int app_set_feature(app_t *a, const uint8_t *report, uint16_t len);

/* A SAMPLES report goes out once the next sample would make its first one wait this long (or
 * when it is full): at 100 Hz every sample alone, at 200 Hz two a report, at 1 kHz four. A live
 * view then gets each sample within one period, and the link carries at most 100 reports a
 * second below 400 Hz (a UART at 115200 baud has room for 170). */
#define APP_REPORT_WAIT_US 10000u

/* The board's button: call every loop turn with its state; a press held 30 ms or more and
 * released within 2 s tares (the pose becomes the reference), shorter ones are contact
 * bounce; one held 2 s starts recording into the sample log, or stops it (at the 2 s). */
#define APP_BUTTON_LONG_US 2000000u
void app_button(app_t *a, int pressed, uint32_t now_us);

/* The HID sensor interface of USB boards (proto.h, QT_PROTO_SENSOR_*): the input report of
 * the current pose, the feature report (reporting, power and sensor state, report interval,
 * change sensitivity) and its SET (0, or QT_EINVAL malformed). The board asks for an input
 * report every sensor_interval_ms (poll 0): its length when one is due, 0 when the host set
 * reporting off or a power state below D0, or the pose moved less than the change
 * sensitivity since the last one sent; a GET_REPORT of the input (poll 1) always answers. */
int app_sensor_input(app_t *a, uint8_t out[QT_PROTO_SENSOR_INPUT_LEN], int poll);
int app_sensor_get_feature(const app_t *a, uint8_t *buf); /* its length */
int app_sensor_set_feature(app_t *a, const uint8_t *d, uint16_t n);

/* Byte-stream links (UART, pipe; qtrack/frame.h): the device's side. */
typedef void (*app_frame_out_t)(uint8_t kind, const uint8_t *payload, uint32_t n);
int app_link_frame(app_t *a, const uint8_t *frame, uint32_t n, app_frame_out_t out);

/* The receiving side of a byte stream: bytes in any pieces; each complete frame goes to
 * app_link_frame; a bad frame, or a run that overflows buf before its 0x00, is counted once
 * (QT_PROTO_ST_BADREPORT) and dropped. */
#define APP_RX_MAX (2 * QT_FRAME_MAX)
typedef struct {
    uint8_t buf[APP_RX_MAX];
    uint32_t len;
    int discarding; /* an overflowed run: skip to the next delimiter */
} app_rx_t;
/* Returns 1 when a CONFIG report was applied among the frames. */
int app_link_rx(app_t *a, app_rx_t *rx, const uint8_t *bytes, uint32_t n, app_frame_out_t out);

/* The store's image (hal_store_*): "QTS1", u16 model length, u16 settings length (192; 128
 * from firmware before two sensors), u32 CRC-32 of the settings, the model, then the
 * settings: the CONFIG report and each sensor's CALIB report as the link carries them (each
 * with its CRC-16, the calibration with its version and sensor). An
 * image that does not begin with the magic is a bare model (firmware before the settings
 * were stored). A store whose settings fail any check keeps its model, and the board's
 * defaults stand. */
#define APP_STORE_HEADER 12
#define APP_STORE_SETTINGS (3 * QT_PROTO_REPORT_LEN)

/* Recorded IMU samples (replayed by boards without a sensor, e.g. in QEMU): 44 bytes,
 * little-endian: u32 t_us, f32 g[3] (rad/s), f32 a[3] (m/s^2), f32 m[3] (uT), u32 flags
 * (bits 0..7 HAL_IMU_*, bits 8..15 the sensor). */
#define APP_IMU_REC_LEN 44
void app_imu_rec_enc(const hal_imu_sample_t *s, uint8_t out[APP_IMU_REC_LEN]);
void app_imu_rec_dec(const uint8_t in[APP_IMU_REC_LEN], hal_imu_sample_t *s);

#endif
