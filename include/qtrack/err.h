/* qtrack error codes: the one numbering of every layer. A call that can fail returns 0
 * (QT_OK) or one of these negative codes; the device reports them in the same numbers
 * (the MODEL state's last_error byte carries qt_err_t as an int8_t), and the host prints
 * qt_err_str() of them. Generic codes equal Linux errno values (negated), so that a POSIX
 * caller can pass them on; the specific ones sit below -63, clear of errno's common range.
 * Own numbers, so that the core needs no <errno.h>. Prefix qt_/QT_E. */
#ifndef QTRACK_ERR_H
#define QTRACK_ERR_H

typedef enum {
    QT_OK = 0,
    /* generic (= -errno) */
    QT_ENOENT = -2,      /* no such thing (report ID, scenario, key) */
    QT_EIO = -5,         /* transport or device failure */
    QT_ENOMEM = -12,     /* a buffer too small, or out of memory */
    QT_EBUSY = -16,      /* the peripheral or the state does not allow it now */
    QT_EINVAL = -22,     /* malformed argument or input */
    QT_ENOSPC = -28,     /* no room left (store full, too many knots) */
    QT_ERANGE = -34,     /* value outside the representable or allowed range */
    QT_ETIMEDOUT = -110, /* the hardware did not answer in time */
    /* link reports (proto.h) */
    QT_E_LEN = -64,      /* a report not QT_PROTO_REPORT_LEN bytes */
    QT_E_ID = -65,       /* not the report ID asked for */
    QT_E_CRC = -66,      /* report CRC-16 mismatch */
    QT_E_FIELD = -67,    /* a field out of range or a reserved byte not zero */
    /* model upload (proto.h, qt_proto_upload_step) */
    QT_E_UP_STATE = -70,      /* chunk or commit without BEGIN */
    QT_E_UP_SIZE = -71,       /* total beyond the device's buffer, or chunk beyond the total */
    QT_E_UP_ORDER = -72,      /* chunk not at the next offset */
    QT_E_UP_INCOMPLETE = -73, /* commit before every byte arrived */
    QT_E_UP_CRC = -74,        /* the bytes received do not have the CRC-32 BEGIN announced */
    /* limit models (qvol.h, qt_qvol_load) */
    QT_E_MODEL_SHORT = -80,   /* shorter than the header, or than its payload length */
    QT_E_MODEL_MAGIC = -81,   /* not a limit model */
    QT_E_MODEL_VERSION = -82, /* a model format version this build does not read */
    QT_E_MODEL_KIND = -83,    /* unknown kind */
    QT_E_MODEL_SIZE = -84,    /* payload length does not match the kind's parameters */
    QT_E_MODEL_CRC = -85,     /* model CRC-32 mismatch (corrupt) */
    QT_E_MODEL_PARAM = -86,   /* a parameter out of range (N, K, axis, reference, reserved) */
    QT_E_MODEL_POSE = -87,    /* the model checks a pose this device does not measure */
    /* IMU chips (hal/imu) */
    QT_E_BUS = -90,           /* the bus failed (NACK, timeout) */
    QT_E_CHIPID = -91,        /* WHO_AM_I is not the chip's */
    QT_E_RATE = -92,          /* the chip has no such output rate */
    /* calibration (proto.h, CALIB) */
    QT_E_CAL_VERSION = -100,  /* a calibration format version this build does not read */
    QT_E_CAL_RANGE = -101,    /* a calibration value out of its range */
    /* the sample log (log.h, proto.h LOG) */
    QT_E_LOG_NONE = -120,     /* the board has no sample log */
    QT_E_LOG_RANGE = -121,    /* a block index past the log's end */
    QT_E_LOG_BUSY = -122,     /* recording: the log cannot be erased now */
    QT_E_LOG_STALE = -123,    /* the log changed since the host read it: not erased */
} qt_err_t;

/* A short English sentence for any code (for host messages; "unknown error -N" else). */
const char *qt_err_str(int e);

#endif
