/* Byte-stream framing (frame.h). */
#include "qtrack/frame.h"
#include "qtrack/err.h"

#include <string.h>

uint32_t qt_frame_enc(uint8_t kind, const uint8_t *p, uint32_t n, uint8_t out[QT_FRAME_MAX])
{
    uint8_t raw[1 + QT_FRAME_PAYLOAD_MAX];
    if (n > QT_FRAME_PAYLOAD_MAX) n = QT_FRAME_PAYLOAD_MAX;
    raw[0] = kind;
    if (n) memcpy(raw + 1, p, n);
    return (uint32_t)qt_frame_cobs_enc(raw, n + 1, out);
}

size_t qt_frame_cobs_enc(const uint8_t *in, size_t n, uint8_t *out)
{
    size_t o = 1, code_at = 0;
    uint8_t code = 1;
    for (size_t i = 0; i < n; i++) {
        if (in[i] == 0) {
            out[code_at] = code, code_at = o++, code = 1;
        } else {
            out[o++] = in[i];
            if (++code == 0xFF) out[code_at] = code, code_at = o++, code = 1;
        }
    }
    out[code_at] = code;
    out[o++] = 0;
    return o;
}

long qt_frame_cobs_dec(const uint8_t *in, size_t n, uint8_t *out, size_t cap)
{
    size_t i = 0, o = 0;
    while (i < n) {
        uint8_t code = in[i++];
        if (code == 0) return QT_EINVAL;
        for (uint8_t k = 1; k < code; k++) {
            if (i >= n || in[i] == 0 || o >= cap) return QT_EINVAL;
            out[o++] = in[i++];
        }
        if (code != 0xFF && i < n) {
            if (o >= cap) return QT_EINVAL;
            out[o++] = 0;
        }
    }
    return (long)o;
}
