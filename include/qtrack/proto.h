/* qtrack link protocol: the reports the device and the host exchange, on every transport
 * (USB HID, UART with COBS framing, pipe). docs/protocol.md is the prose version.
 *
 * Every vendor report is QT_PROTO_REPORT_LEN = 64 bytes: byte 0 the report ID, bytes
 * 1..61 the fields below (little-endian), bytes 62..63 a CRC-16/CCITT-FALSE of bytes 0..61
 * (poly 0x1021, init 0xFFFF). On USB the report ID byte is the HID report ID, so one
 * report fills one 64-byte full-speed interrupt packet. A report that fails any check
 * (length, ID, CRC, reserved bytes, field ranges) is rejected with a reason and changes
 * nothing.
 *
 * Input reports (device -> host, interrupt IN):
 *   0x01 SAMPLES  up to 4 orientation samples
 *   0x02 RAW      up to 2 raw IMU samples
 *   0x03 SEGMENTS up to 2 samples of both segments' world orientations (two-sensor boards)
 * Feature reports (GET_REPORT / SET_REPORT on the control pipe):
 *   0x20 INFO     get: board, IMU, firmware, serial, rate, units
 *   0x21 CONFIG   get/set: rate, mode, what to stream
 *   0x22 TARE     set: tare now / clear; get: the tare quaternion
 *   0x23 MODEL    set: begin / chunk / commit / abort a limit-model upload; get: its state
 *   0x24 RECORD   set: start / stop / clear recording; get: its state
 *   0x25 STATUS   get: counters
 *   0x26 BOOT     set: jump to the bootloader (with a magic number)
 *   0x27 CALIB    get/set: the sensor calibration the device applies (gyro bias,
 *                 accelerometer offset and scale, magnetometer hard and soft iron)
 *   0x28 LOG      set: what the next GETs answer (the log's summary, its blocks or their
 *                 headers from an index), or erase a log the host has copied; get: that
 * Prefix qt_proto_.
 */
#ifndef QTRACK_PROTO_H
#define QTRACK_PROTO_H

#include <stddef.h>
#include <stdint.h>

#include "qtrack/err.h"

#define QT_PROTO_VERSION 1
/* USB IDs of every qtrack device (pid.codes open-source vendor ID and its test PID:
 * replace the PID for a product). */
#define QT_PROTO_USB_VID 0x1209
#define QT_PROTO_USB_PID 0x0001
#define QT_PROTO_REPORT_LEN 64
#define QT_PROTO_SAMPLES_MAX 4
#define QT_PROTO_RAW_MAX 2
#define QT_PROTO_CHUNK_MAX 48
/* 4 samples a report, one 64-byte report a millisecond on a full-speed interrupt
 * endpoint (bInterval 1): 4000 samples/s at most; the device streams 1 kHz at 25% load. */
#define QT_PROTO_MAX_RATE_HZ 4000

enum {
    QT_PROTO_ID_SAMPLES = 0x01,
    QT_PROTO_ID_RAW = 0x02,
    QT_PROTO_ID_SEGMENTS = 0x03,
    QT_PROTO_ID_INFO = 0x20,
    QT_PROTO_ID_CONFIG = 0x21,
    QT_PROTO_ID_TARE = 0x22,
    QT_PROTO_ID_MODEL = 0x23,
    QT_PROTO_ID_RECORD = 0x24,
    QT_PROTO_ID_STATUS = 0x25,
    QT_PROTO_ID_BOOT = 0x26,
    QT_PROTO_ID_CALIB = 0x27,
    QT_PROTO_ID_LOG = 0x28,
};

/* Why a report was rejected: QT_E_LEN, QT_E_ID, QT_E_CRC, QT_E_FIELD (err.h). */
uint16_t qt_proto_crc16(const uint8_t *p, size_t n);

/* Sample flags (qt_proto_sample_t.flags). */
#define QT_PROTO_F_INSIDE 0x01   /* pose inside the joint-limit model */
#define QT_PROTO_F_MODEL 0x02    /* a model is loaded: inside and margin are meaningful */
#define QT_PROTO_F_GSAT 0x04     /* gyro saturated at full scale */
#define QT_PROTO_F_ASAT 0x08     /* accelerometer saturated */
#define QT_PROTO_F_MAGDIST 0x10  /* magnetic disturbance detected: heading held */
#define QT_PROTO_F_BADIN 0x20    /* sensor value rejected (NaN, impossible): sample held */
#define QT_PROTO_F_GAP 0x40      /* samples were lost before this one (timestamp gap) */
#define QT_PROTO_F_SEGLOST 0x80  /* two sensors: one of them is missing or failing, q is not the
                                    joint's pose (the lost one's last estimate stands in); the
                                    model is not checked (MODEL and INSIDE clear) */

/* Report status (qt_proto_samples_t.status). */
#define QT_PROTO_S_RECORDING 0x0001
#define QT_PROTO_S_TARED 0x0002
#define QT_PROTO_S_UPLOADING 0x0004
#define QT_PROTO_S_GYRO_CAL 0x0008  /* the gyro bias is known (a rest seen, or a stored calibration);
                                       until then the orientation drifts at the turn-on bias */
#define QT_PROTO_S_RELATIVE 0x0010  /* two sensors: q is the moving segment relative to the reference */
#define QT_PROTO_S_REF_LOST 0x0020  /* the reference sensor sends nothing or only refused readings */
#define QT_PROTO_S_MOV_LOST 0x0040  /* the moving sensor sends nothing or only refused readings */

typedef struct {
    uint16_t dt_us;  /* time after t0_us, us */
    int16_t q[4];    /* orientation w, x, y, z, Q1.14 (body -> world, or -> tare) */
    int16_t margin;  /* approximate degrees to the limit boundary, 1/64 deg */
    uint8_t flags;   /* QT_PROTO_F_* */
} qt_proto_sample_t;

/* 0x01: off 1 count (1..4), 2 u16 seq of the first sample, 4 u32 t0_us, 8 u16 status,
 * 10 + 13 k: sample k (u16 dt_us, 4 x i16 q, i16 margin, u8 flags), 62 CRC. */
typedef struct {
    uint8_t count;
    uint16_t seq;    /* wraps; sample k has seq + k */
    uint32_t t0_us;  /* device time, us, wraps */
    uint16_t status; /* QT_PROTO_S_* */
    qt_proto_sample_t s[QT_PROTO_SAMPLES_MAX];
} qt_proto_samples_t;

/* Raw units: gyro 2000/32768 deg/s, accel 16/32768 g, mag 0.1 uT per LSB. */
#define QT_PROTO_RAW_GYRO_DPS (2000.0 / 32768.0)
#define QT_PROTO_RAW_ACCEL_G (16.0 / 32768.0)
#define QT_PROTO_RAW_MAG_UT 0.1
#define QT_PROTO_G0 9.80665 /* m/s^2 in the raw report's g */

/* 0x02: off 1 count (1..2), 2 u16 seq, 4 u32 t0_us, 8 + 20 k: u16 dt_us, 3 x i16 gyro,
 * 3 x i16 accel, 3 x i16 mag; 48..61 zero, 62 CRC. */
typedef struct {
    uint8_t count;
    uint16_t seq;
    uint32_t t0_us;
    struct {
        uint16_t dt_us;
        int16_t g[3], a[3], m[3];
    } s[QT_PROTO_RAW_MAX];
} qt_proto_raw_t;

/* 0x03 (two-sensor boards, with QT_PROTO_STREAM_SEGMENTS): off 1 count (1..2), 2 u16 seq
 * of the first sample (the SAMPLES report's seq of the same instant), 4 u32 t0_us,
 * 8 + 20 k: u16 dt_us, 4 x i16 q_ref, 4 x i16 q_mov (each segment's orientation, body ->
 * world, mount and calibration applied, not tared; Q1.14; the world the moving sensor's, the
 * reference's turned by the relative heading, so that the pose is q_ref* q_mov before the
 * tare), u8 flags_ref, u8 flags_mov
 * (QT_PROTO_F_* of that sensor: GSAT, ASAT, MAGDIST, BADIN, GAP, SEGLOST when it is the
 * lost one); 48..61 zero, 62 CRC. */
#define QT_PROTO_SEGMENTS_MAX 2
typedef struct {
    uint8_t count;
    uint16_t seq;
    uint32_t t0_us;
    struct {
        uint16_t dt_us;
        int16_t q_ref[4], q_mov[4]; /* Q1.14 */
        uint8_t flags_ref, flags_mov;
    } s[QT_PROTO_SEGMENTS_MAX];
} qt_proto_segments_t;

/* 0x20: off 1 proto version, 2 fw major, 3 minor, 4 patch, 5 mode, 6 u16 rate_hz,
 * 8 u16 max_rate_hz, 10 char board[16], 26 char imu[12], 38 char serial[16] (NUL
 * padded), 54 u8 stream, 55 u8 flags (QT_PROTO_INFO_*), 56..61 zero, 62 CRC. */
#define QT_PROTO_INFO_FIXED 0x01    /* the filter runs in fixed point */
#define QT_PROTO_INFO_TWO_IMU 0x02  /* the board has a reference IMU (CONFIG ref) */
typedef struct {
    uint8_t proto, fw[3], mode, stream, flags;
    uint16_t rate_hz, max_rate_hz;
    char board[17], imu[13], serial[17];
} qt_proto_info_t;

#define QT_PROTO_MODE_GYRO 0
#define QT_PROTO_MODE_6D 1
#define QT_PROTO_MODE_9D 2
#define QT_PROTO_STREAM_ORIENT 0x01
#define QT_PROTO_STREAM_RAW 0x02
#define QT_PROTO_STREAM_SEGMENTS 0x04 /* SEGMENTS reports too (with ref on) */
#define QT_PROTO_STREAM_ALL 0x07

/* 0x21: off 1 u16 rate_hz (1..QT_PROTO_MAX_RATE_HZ), 3 mode (0..2), 4 stream (bits 0..1),
 * 5 9 x i8 mount matrix, row-major (body = M chip; each row and column one +-1, det +1),
 * 14 u8 log (QT_PROTO_LOG_*), 15 u8 ref (0: one sensor; 1: two, the board's second IMU on
 * the reference segment, and the pose reported and checked is the moving sensor's relative
 * to it), 16 9 x i8 the reference IMU's mount matrix (as mount; all zero allowed with ref 0),
 * 25 3 x i16 r_ref, 31 3 x i16 r_mov: the joint centre from each sensor in its body frame, mm
 * (qtrack/joint.h: the relative heading kept by the joint; all zero: not used), 37..61 zero,
 * 62 CRC. */
#define QT_PROTO_MOUNT_IDENTITY {1, 0, 0, 0, 1, 0, 0, 0, 1}
#define QT_PROTO_LOG_WRAP 0x01    /* a full sample log erases its oldest sector (else it stops) */
#define QT_PROTO_LOG_POWERUP 0x02 /* recording starts at power-up */
typedef struct {
    uint16_t rate_hz;
    uint8_t mode, stream;
    int8_t mount[9];
    uint8_t log;     /* QT_PROTO_LOG_* */
    uint8_t ref;     /* 1: two sensors, the relative pose */
    int8_t ref_mount[9];
    int16_t joint_mm[6]; /* r_ref x y z, r_mov x y z, mm (0: the joint constraint off) */
} qt_proto_config_t;
/* 1 when m is a rotation among the axes (a signed permutation with determinant +1). */
int qt_proto_mount_ok(const int8_t m[9]);

/* 0x22: off 1 op (set: 1 tare now, 2 clear; get: 0), 2 4 x i32 q Q1.30 (get: the tare in
 * use), 18..61 zero, 62 CRC. */
typedef struct {
    uint8_t op;
    int32_t q[4];
} qt_proto_tare_t;
#define QT_PROTO_TARE_NOW 1
#define QT_PROTO_TARE_CLEAR 2 /* the tare and the heading (HEADING) cleared */
/* Two sensors: the joint is in pose q now (Q1.30, unit: a calibration pose the user takes,
 * e.g. the arm hanging): the reference's heading is turned about the vertical so that the
 * relative pose's heading matches q's; its elevation and twist stay measured. 6D sensors
 * start each at a heading of their own: this sets their difference. */
#define QT_PROTO_TARE_HEADING 3

/* 0x23 set: off 1 op; BEGIN: 2 u32 total length (1..QT_QVOL max), 6 u32 CRC-32 of the
 * whole model; CHUNK: 2 u32 offset, 6 u8 len (1..48), 7 data[48]; COMMIT, ABORT: nothing.
 * get: 1 state, 2 u32 received, 6 u32 expected, 10 u32 active model CRC-32, 14 u32 active
 * length, 18 i8 last error (qt_err_t or upload error), 19..61 zero, 62 CRC. */
typedef struct {
    uint8_t op;
    uint32_t total, crc32;      /* BEGIN */
    uint32_t offset;            /* CHUNK */
    uint8_t len;                /* CHUNK */
    uint8_t data[QT_PROTO_CHUNK_MAX];
} qt_proto_model_t;
#define QT_PROTO_MODEL_BEGIN 1
#define QT_PROTO_MODEL_CHUNK 2
#define QT_PROTO_MODEL_COMMIT 3
#define QT_PROTO_MODEL_ABORT 4

typedef struct {
    uint8_t state;              /* QT_PROTO_UP_* */
    uint32_t received, expected, active_crc, active_len;
    int8_t last_error;
} qt_proto_model_state_t;
#define QT_PROTO_UP_IDLE 0
#define QT_PROTO_UP_RECEIVING 1

/* 0x24 set: off 1 op (1 start, 2 stop, 3 clear); get: 1 state (0 idle, 1 recording),
 * 2 u32 stored samples, 6 u32 capacity, 10..61 zero, 62 CRC. */
typedef struct {
    uint8_t op, state;
    uint32_t stored, capacity;
} qt_proto_record_t;
#define QT_PROTO_REC_START 1
#define QT_PROTO_REC_STOP 2
#define QT_PROTO_REC_CLEAR 3

/* 0x28 LOG, reading the sample log back (qtrack/log.h, docs/log.md).
 * set: off 1 op; INFO: nothing; READ: 2 u32 block index (< nblocks), 6 u8 what (0 whole
 * blocks, 1 headers); ERASE: 2 u32 newest block seq, 6 u32 valid blocks, as the host read
 * them from INFO (refused, QT_E_LOG_STALE, when the log has changed since: nothing is erased
 * that the host has not had); 10..61 zero.
 * get, by the last SET: 1 view (QT_PROTO_LOGV_*);
 *   INFO: 2 u32 blocks, 6 u32 valid blocks, 10 u32 samples, 14 u32 oldest block's index,
 *   18 u32 next index written, 22 u32 newest block seq, 26 u16 oldest session, 28 u16 newest
 *   session, 30 u32 samples refused (full), 34 u32 flash errors, 38 u8 flags (QT_PROTO_LOGF_*),
 *   39 i8 the last refused LOG request (qt_err_t, 0 none), 40..61 zero;
 *   BLOCK: 2 u32 index, 6 u8 part (0..4), 7..58 the block's bytes part * 52 .. (the last part
 *   48 bytes, then zero); each GET the next part, after part 4 the next block (the ring wraps);
 *   HEADERS: 2 u32 index of the first, 6 u8 n (1..2), 7 + 21 k: i8 state (0 a valid block,
 *   1 erased, else its qt_err_t), 20 header bytes; each GET the next two blocks.
 * A board without a log answers INFO with flags 0 and refuses READ and ERASE (QT_E_LOG_NONE). */
#define QT_PROTO_LOG_INFO 1
#define QT_PROTO_LOG_READ 2
#define QT_PROTO_LOG_ERASE 3
#define QT_PROTO_LOGV_INFO 1
#define QT_PROTO_LOGV_BLOCK 2
#define QT_PROTO_LOGV_HEADERS 3
#define QT_PROTO_LOGF_PRESENT 0x01
#define QT_PROTO_LOGF_RECORDING 0x02
#define QT_PROTO_LOGF_WRAP 0x04
#define QT_PROTO_LOG_PART 52
#define QT_PROTO_LOG_PARTS 5
#define QT_PROTO_LOG_HDR 20
typedef struct {
    uint8_t op, what;
    uint32_t index;                  /* READ */
    uint32_t newest_seq, used;       /* ERASE */
} qt_proto_log_req_t;
typedef struct {
    uint8_t view;
    /* INFO */
    uint32_t nblocks, used, samples, oldest, next, newest_seq, refused, errors;
    uint16_t first_session, last_session;
    uint8_t flags;
    int8_t last_error;
    /* BLOCK, HEADERS */
    uint32_t index;
    uint8_t part, n;
    uint8_t data[QT_PROTO_LOG_PART];
} qt_proto_log_t;

/* 0x25 get: off 1 + 4 k: u32 counters in this order, 1 + 4 QT_PROTO_NSTATUS .. 61 zero. */
enum {
    QT_PROTO_ST_SAMPLES, QT_PROTO_ST_DROPPED, QT_PROTO_ST_GSAT, QT_PROTO_ST_ASAT, QT_PROTO_ST_BADIN,
    QT_PROTO_ST_BADREPORT, QT_PROTO_ST_BADUPLOAD, QT_PROTO_ST_VIOLATIONS, QT_PROTO_ST_UPTIME_MS,
    QT_PROTO_ST_OVERRUNS, QT_PROTO_ST_SEGLOST, QT_PROTO_NSTATUS
};
typedef struct {
    uint32_t c[QT_PROTO_NSTATUS];
} qt_proto_status_t;

/* 0x26 set: off 1 u32 magic QT_PROTO_BOOT_MAGIC, 5..61 zero. */
#define QT_PROTO_BOOT_MAGIC 0xB007B007u

/* 0x27 get/set: the calibration, in the body frame (after the mount matrix), applied before
 * the fusion: gyro - bias; accelerometer scale * (a - offset); magnetometer soft (m - hard).
 * off 1 u8 version (QT_PROTO_CALIB_VERSION), 2 u8 parts (QT_PROTO_CAL_*: which hold),
 * 3 3 x i16 gyro bias (1e-4 rad/s), 9 3 x i16 accelerometer offset (1e-3 m/s^2),
 * 15 3 x i16 accelerometer scale - 1 (1e-5), 21 3 x i16 hard iron (0.01 uT),
 * 27 9 x i16 soft iron row-major (Q2.13), 45 i8 get: the last refusal (qt_err_t, 0 none),
 * set: zero; 46 u8 sensor (HAL_IMU_MOVING 0, or HAL_IMU_REF 1 on a two-sensor board: whose
 * calibration this is; a GET answers for the sensor of the last SET);
 * part AXES: 47 3 x i16 the gyro matrix's diagonal - 1 (1e-5), 53 6 x i8 its off-diagonal
 * entries xy xz yx yz zx zy (4e-4), 59 3 x i8 the accelerometer matrix's cross terms xy xz yz
 * (4e-4; the matrix is symmetric, acc_scale its diagonal): w = G (raw - bias),
 * a = A (raw - offset); 62 CRC. A part not held is zero on the wire and not applied.
 * Ranges (else QT_E_CAL_RANGE): bias <= 0.35 rad/s a component, offset <= 2 m/s^2, scale
 * 0.8..1.2 (the gyro's diagonal too), hard iron <= 300 uT, the soft-iron matrix's determinant
 * 0.25..4 with entries within +-3.9; the i8 terms are within +-0.0508 by their width. */
#define QT_PROTO_CALIB_VERSION 1
#define QT_PROTO_CAL_GYRO 0x01
#define QT_PROTO_CAL_ACC 0x02
#define QT_PROTO_CAL_MAG 0x04
#define QT_PROTO_CAL_AXES 0x08 /* the gyro's matrix and the accelerometer's cross terms */
typedef struct {
    uint8_t version, parts;
    int16_t gyro_bias[3];  /* 1e-4 rad/s */
    int16_t acc_offset[3]; /* 1e-3 m/s^2 */
    int16_t acc_scale[3];  /* (scale - 1) in 1e-5 */
    int16_t mag_hard[3];   /* 0.01 uT */
    int16_t mag_soft[9];   /* Q2.13 */
    int8_t last_error;     /* get only */
    uint8_t sensor;        /* 0 the moving (or only) sensor, 1 the reference */
    int16_t gyro_diag[3];  /* (G_ii - 1) in 1e-5 */
    int8_t gyro_off[6];    /* G_xy G_xz G_yx G_yz G_zx G_zy in 4e-4 */
    int8_t acc_cross[3];   /* A_xy A_xz A_yz in 4e-4 */
} qt_proto_calib_t;
#define QT_PROTO_CAL_BIAS_LSB 1e-4
#define QT_PROTO_CAL_OFFSET_LSB 1e-3
#define QT_PROTO_CAL_SCALE_LSB 1e-5
#define QT_PROTO_CAL_HARD_LSB 0.01
#define QT_PROTO_CAL_SOFT_ONE 8192
#define QT_PROTO_CAL_AXIS_LSB 4e-4
/* where gyro_off's entries sit in the row-major gyro matrix (xy xz yx yz zx zy) */
extern const uint8_t qt_proto_cal_gyro_off[6];
/* The calibration's own checks (version, ranges): QT_OK, QT_E_CAL_VERSION or QT_E_CAL_RANGE. */
int qt_proto_calib_check(const qt_proto_calib_t *c);

/* Encoders fill out[QT_PROTO_REPORT_LEN] and return QT_PROTO_REPORT_LEN (or
 * QT_E_FIELD for values they cannot carry). Decoders return QT_OK or an
 * error and leave *r untouched on error. */
int qt_proto_enc_samples(const qt_proto_samples_t *r, uint8_t *out);
int qt_proto_dec_samples(const uint8_t *in, size_t len, qt_proto_samples_t *r);
int qt_proto_enc_raw(const qt_proto_raw_t *r, uint8_t *out);
int qt_proto_dec_raw(const uint8_t *in, size_t len, qt_proto_raw_t *r);
int qt_proto_enc_info(const qt_proto_info_t *r, uint8_t *out);
int qt_proto_dec_info(const uint8_t *in, size_t len, qt_proto_info_t *r);
int qt_proto_enc_segments(const qt_proto_segments_t *r, uint8_t *out);
int qt_proto_dec_segments(const uint8_t *in, size_t len, qt_proto_segments_t *r);
int qt_proto_enc_config(const qt_proto_config_t *r, uint8_t *out);
int qt_proto_dec_config(const uint8_t *in, size_t len, qt_proto_config_t *r);
int qt_proto_enc_tare(const qt_proto_tare_t *r, uint8_t *out);
int qt_proto_dec_tare(const uint8_t *in, size_t len, qt_proto_tare_t *r);
int qt_proto_enc_model(const qt_proto_model_t *r, uint8_t *out);
int qt_proto_dec_model(const uint8_t *in, size_t len, qt_proto_model_t *r);
int qt_proto_enc_model_state(const qt_proto_model_state_t *r, uint8_t *out);
int qt_proto_dec_model_state(const uint8_t *in, size_t len, qt_proto_model_state_t *r);
int qt_proto_enc_record(const qt_proto_record_t *r, uint8_t *out);
int qt_proto_dec_record(const uint8_t *in, size_t len, qt_proto_record_t *r);
int qt_proto_enc_log_req(const qt_proto_log_req_t *r, uint8_t *out);
int qt_proto_dec_log_req(const uint8_t *in, size_t len, qt_proto_log_req_t *r);
int qt_proto_enc_log(const qt_proto_log_t *r, uint8_t *out);
int qt_proto_dec_log(const uint8_t *in, size_t len, qt_proto_log_t *r);
int qt_proto_enc_status(const qt_proto_status_t *r, uint8_t *out);
int qt_proto_dec_status(const uint8_t *in, size_t len, qt_proto_status_t *r);
int qt_proto_enc_calib(const qt_proto_calib_t *r, uint8_t *out);
/* Decodes and checks (qt_proto_calib_check): the report's own errors, QT_E_CAL_VERSION or
 * QT_E_CAL_RANGE. */
int qt_proto_dec_calib(const uint8_t *in, size_t len, qt_proto_calib_t *r);
int qt_proto_enc_boot(uint8_t *out);
int qt_proto_dec_boot(const uint8_t *in, size_t len);

/* Model upload on the device: chunks are staged in a caller buffer; the active model is
 * replaced only by COMMIT of a complete upload whose CRC-32 matches and which loads
 * (qt_qvol_load). The previous model stays active through any failure. */
typedef struct {
    uint8_t *stage;            /* staging buffer, cap bytes */
    uint32_t cap;
    uint32_t expected, crc32, received;
    uint8_t receiving;
    int8_t last_error;
    uint32_t bad;              /* rejected upload steps */
} qt_proto_upload_t;


void qt_proto_upload_init(qt_proto_upload_t *u, uint8_t *stage, uint32_t cap);
/* Applies one MODEL set report. On a successful COMMIT returns 1 and the staged model is
 * ready (stage[0..expected)) for the caller to validate with qt_qvol_load and swap in;
 * 0 for an accepted step; a negative QT_PROTO_UPERR_* otherwise. */
int qt_proto_upload_step(qt_proto_upload_t *u, const qt_proto_model_t *m);

/* Byte streams (UART, pipe) carry these reports in COBS frames: qtrack/frame.h. */

/* The HID report descriptors the device sends (docs/protocol.md):
 * interface 0 (vendor collection, usage page 0xFF00) carries the reports above;
 * interface 1 (HID Sensor page 0x20, Device Orientation) the standard sensor, so that
 * Linux's hid-sensor-hub and hid-sensor-rotation bind it without claiming interface 0. */
extern const uint8_t qt_proto_hid_vendor_desc[];
extern const uint16_t qt_proto_hid_vendor_desc_len;
extern const uint8_t qt_proto_hid_sensor_desc[];
extern const uint16_t qt_proto_hid_sensor_desc_len;

/* HID sensor interface reports (interface 1), the properties Windows' sensor class driver
 * requires as features and its input fields. The input and the feature have their own report
 * IDs: a host's synchronous read of the input (GET_REPORT) must not be answered with the
 * feature, and a USB gadget (Linux f_hid) tells its user space only the ID asked for.
 * Feature (ID 1): u8 reporting state, u8 power state, u8 sensor state (selectors, 1-based),
 *   u32 report interval (ms), u32 minimum report interval (ms, read-only), u16 change
 *   sensitivity (absolute, of any quaternion component, units of 1e-4; 0: every interval).
 * Input (ID 2): u8 sensor state, u8 sensor event (selectors, 1-based), 4 x i32 quaternion
 *   x, y, z, w in units of 1e-8 (unit exponent -8). */
#define QT_PROTO_SENSOR_FEATURE_ID 1
#define QT_PROTO_SENSOR_INPUT_ID 2
#define QT_PROTO_SENSOR_INPUT_LEN 19
#define QT_PROTO_SENSOR_FEATURE_LEN 14
#define QT_PROTO_SENSOR_MIN_INTERVAL_MS 4 /* the interrupt endpoint's polling interval */
/* selector values on the wire: 1 + the selector's index (Logical Minimum 1) */
enum { QT_PROTO_SENSOR_REPORT_NONE = 1, QT_PROTO_SENSOR_REPORT_ALL = 2, QT_PROTO_SENSOR_REPORT_MAX = 6 };
enum { QT_PROTO_SENSOR_POWER_D0 = 2, QT_PROTO_SENSOR_POWER_D4_OFF = 6 };
enum { QT_PROTO_SENSOR_STATE_READY = 2 };
enum { QT_PROTO_SENSOR_EV_DATA_UPDATED = 4, QT_PROTO_SENSOR_EV_POLL_RESPONSE = 5 };
int qt_proto_enc_sensor_input(const int16_t q_q14[4], uint8_t state, uint8_t event, uint8_t *out);

#endif
