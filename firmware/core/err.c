/* Messages of the error codes (err.h). Linked only where used (the host tool, tests). */
#include "qtrack/err.h"

const char *qt_err_str(int e)
{
    switch ((qt_err_t)e) {
    case QT_OK: return "ok";
    case QT_ENOENT: return "no such item";
    case QT_EIO: return "input/output error";
    case QT_ENOMEM: return "out of memory or buffer too small";
    case QT_EBUSY: return "busy";
    case QT_EINVAL: return "invalid argument or input";
    case QT_ENOSPC: return "no space left";
    case QT_ERANGE: return "value out of range";
    case QT_ETIMEDOUT: return "timed out";
    case QT_E_LEN: return "wrong report length";
    case QT_E_ID: return "unexpected report ID";
    case QT_E_CRC: return "report CRC mismatch";
    case QT_E_FIELD: return "report field out of range or reserved byte set";
    case QT_E_UP_STATE: return "upload step without BEGIN";
    case QT_E_UP_SIZE: return "upload larger than the device takes (or a chunk beyond its total)";
    case QT_E_UP_ORDER: return "upload chunk out of order";
    case QT_E_UP_INCOMPLETE: return "upload committed before it was complete";
    case QT_E_UP_CRC: return "the uploaded bytes do not match the CRC-32 announced at BEGIN";
    case QT_E_MODEL_SHORT: return "model truncated (shorter than its header or payload length)";
    case QT_E_MODEL_MAGIC: return "not a limit model (bad magic)";
    case QT_E_MODEL_VERSION: return "unknown model format version";
    case QT_E_MODEL_KIND: return "unknown model kind";
    case QT_E_MODEL_SIZE: return "model payload size does not match its parameters";
    case QT_E_MODEL_CRC: return "model CRC mismatch (corrupt model)";
    case QT_E_MODEL_PARAM: return "model parameter out of range";
    case QT_E_MODEL_POSE: return "the model checks another pose than the device reports (one sensor's orientation, or with two sensors the relative pose): learn it with --pose to match";
    case QT_E_BUS: return "IMU bus error";
    case QT_E_CHIPID: return "IMU chip ID (WHO_AM_I) is not the expected chip's";
    case QT_E_RATE: return "the IMU has no such output rate";
    case QT_E_CAL_VERSION: return "a calibration format version this firmware does not read";
    case QT_E_CAL_RANGE: return "a calibration value out of its range (bias, offset, scale or iron)";
    case QT_E_LOG_NONE: return "this board has no sample log";
    case QT_E_LOG_RANGE: return "a block index past the end of the sample log";
    case QT_E_LOG_BUSY: return "the device is recording: stop it before erasing its log";
    case QT_E_LOG_STALE: return "the sample log changed since it was read: nothing erased";
    }
    return "unknown error";
}
