/* Byte-stream framing of the link protocol (UART, pipe, pty; docs/protocol.md "Byte
 * streams"), shared by the firmware and the host: a frame is COBS(kind byte + payload)
 * followed by one 0x00 delimiter; the payload is at most one report. Prefix qt_frame_. */
#ifndef QTRACK_FRAME_H
#define QTRACK_FRAME_H

#include <stddef.h>
#include <stdint.h>

#include "qtrack/proto.h"

/* Frame kinds (the first decoded byte). */
#define QT_FRAME_INPUT 0x01 /* device -> host: an input report (QT_PROTO_REPORT_LEN bytes) */
#define QT_FRAME_SET 0x02   /* host -> device: a feature report to apply */
#define QT_FRAME_GET 0x03   /* host -> device: [report ID] */
#define QT_FRAME_FEAT 0x04  /* device -> host: the feature report asked for */
#define QT_FRAME_ACK 0x05   /* device -> host: [ID][0 accepted | 1 refused] */

/* Largest payload, and a buffer that holds any encoded frame with its delimiter (COBS
 * needs n + n/254 + 2 bytes for n; this leaves room to spare). */
#define QT_FRAME_PAYLOAD_MAX QT_PROTO_REPORT_LEN
#define QT_FRAME_MAX (2 * (1 + QT_FRAME_PAYLOAD_MAX) + 4)

/* Encodes kind + payload (n bytes, cut to QT_FRAME_PAYLOAD_MAX) with its delimiter into
 * out; returns the frame's length. */
uint32_t qt_frame_enc(uint8_t kind, const uint8_t *payload, uint32_t n, uint8_t out[QT_FRAME_MAX]);

/* COBS: qt_frame_cobs_enc writes the encoding of in[0..n) and the final 0 into out and
 * returns its length (at most n + n/254 + 2); qt_frame_cobs_dec decodes one frame without
 * its 0 into out (cap bytes) and returns the decoded length, or QT_EINVAL for a malformed frame
 * (a 0 inside, a code past the end, more than cap bytes). */
size_t qt_frame_cobs_enc(const uint8_t *in, size_t n, uint8_t *out);
long qt_frame_cobs_dec(const uint8_t *in, size_t n, uint8_t *out, size_t cap);

#endif
