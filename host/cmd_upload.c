/* qtrack upload: a limit model to the device, its CRC read back. */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cmd.h"
#include "link.h"
#include "opt.h"
#include "qtrack/err.h"
#include "qtrack/qvol.h"
#include "learn.h"
#include "stream.h"

static const char upload_help[] =
    "usage: qtrack upload MODEL.qvol [-d DEVICE] [--unchecked]\n"
    "\n"
    "Uploads a joint-limit model (qtrack learn) in chunks; the device checks it (CRC-32, format,\n"
    "sizes) and only then replaces its active model, which it keeps through any failure.\n"
    "Prints the size and CRC read back, or the device's reason for refusing it.\n"
    "  --unchecked   send the file even if it does not load here (to test a device's own checks)\n"
    "\n" HOST_DEVICE_HELP;

int cmd_upload(int argc, char **argv)
{
    const char *dev = NULL, *file = NULL;
    int unchecked = 0, np = 0;
    const host_opt_t opts[] = {HOST_STR("--device", "-d", &dev), HOST_FLAG("--unchecked", NULL, &unchecked),
                               HOST_OPT_END};
    host_cmd_t c = {.cmd = "upload", .help = upload_help, .opts = opts, .pos = &file, .pos_max = 1, .npos = &np};
    int prc = host_opt_parse(&c, argc, argv);
    if (prc) return prc == HOST_OPT_HELP ? 0 : prc;
    if (!file) {
        fprintf(stderr, "qtrack upload: which model? (qtrack upload MODEL.qvol)\n");
        return 2;
    }
    static uint8_t blob[QT_QVOL_HEADER_LEN + QT_QVOL_MAX_LEN];
    size_t n;
    qt_qvol_t m;
    if (host_qvol_read(file, blob, sizeof blob, &n, &m, unchecked, "qtrack upload")) return 2;
    int orc;
    host_link_t *l = host_link_open_for("upload", dev, &orc);
    if (!l) return orc;
    char msg[300];
    int rc = 0;
    if (host_upload(l, blob, (uint32_t)n, msg, sizeof msg)) {
        fprintf(stderr, "qtrack upload: %s\n", msg);
        rc = 1;
    } else {
        printf("uploaded %s: %s\n", file, msg);
    }
    host_link_close(l);
    return rc;
}
