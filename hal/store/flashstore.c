/* Two-slot model store (flashstore.h). */
#include "flashstore.h"

#include <string.h>

#include "qtrack/crc.h"
#include "qtrack/le.h"
#include "qtrack/err.h"


/* a slot's sequence number if it holds a whole model, else -1 (in *ok 0) */
static uint32_t valid(const fstore_t *f, int s, int *ok)
{
    const uint8_t *p = f->slot[s];
    uint32_t len = qt_le_get32(p + 8);
    *ok = qt_le_get32(p) == FSTORE_MAGIC && len <= f->slot_size - FSTORE_HEADER &&
          qt_crc32(0, p + FSTORE_HEADER, len) == qt_le_get32(p + 12);
    return qt_le_get32(p + 4);
}

int fstore_newest(const fstore_t *f)
{
    int ok0, ok1;
    uint32_t s0 = valid(f, 0, &ok0), s1 = valid(f, 1, &ok1);
    if (ok0 && ok1) return (int32_t)(s1 - s0) > 0 ? 1 : 0;
    return ok0 ? 0 : ok1 ? 1 : -1;
}

uint32_t fstore_read(const fstore_t *f, uint8_t *out, uint32_t cap)
{
    int s = fstore_newest(f);
    if (s < 0) return 0;
    uint32_t len = qt_le_get32(f->slot[s] + 8);
    if (len > cap) return 0;
    memcpy(out, f->slot[s] + FSTORE_HEADER, len);
    return len;
}

int fstore_write(const fstore_t *f, const uint8_t *data, uint32_t len)
{
    if (len > f->slot_size - FSTORE_HEADER) return QT_ENOSPC;
    int cur = fstore_newest(f), dst = cur == 0 ? 1 : 0;
    int ok;
    uint32_t seq = cur < 0 ? 1u : valid(f, cur, &ok) + 1u;
    if (f->erase(f->ctx, dst)) return QT_EIO;
    for (uint32_t off = 0; off < len; off += 4) {
        uint8_t w[4] = {0xFF, 0xFF, 0xFF, 0xFF};
        memcpy(w, data + off, len - off < 4 ? len - off : 4);
        if (f->program(f->ctx, dst, FSTORE_HEADER + off, qt_le_get32(w))) return QT_EIO;
    }
    if (f->program(f->ctx, dst, 4, seq) || f->program(f->ctx, dst, 8, len) ||
        f->program(f->ctx, dst, 12, qt_crc32(0, data, len)))
        return QT_EIO;
    if (f->program(f->ctx, dst, 0, FSTORE_MAGIC)) return QT_EIO; /* the commit */
    return memcmp(f->slot[dst] + FSTORE_HEADER, data, len) == 0 && fstore_newest(f) == dst ? 0 : -1;
}
