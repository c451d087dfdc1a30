/* libFuzzer on the messages a page sends qtrack view (host_view_parse, host/view.c): whatever
 * it accepts keeps its ranges. `make fuzz`; in every build tests/host/test_view.c replays
 * randomly edited messages under ASan/UBSan instead. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>

#include "view.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    host_view_msg_t m;
    uint8_t blob[256];
    char err[200];
    if (host_view_parse((const char *)data, size, 3, &m, blob, sizeof blob, err, sizeof err) == 0) {
        if (m.dev < 0 || m.dev >= 3 || !isfinite(m.s) || m.s < 0 || m.len > sizeof blob) abort();
        if (m.op < HOST_VIEW_TARE || m.op > HOST_VIEW_SEEK) abort();
    }
    return 0;
}
