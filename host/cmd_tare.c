/* qtrack tare: the current pose becomes the device's reference (or the reference is cleared). */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cmd.h"
#include "link.h"
#include "opt.h"
#include "qtrack/err.h"

static const char tare_help[] =
    "usage: qtrack tare [-d DEVICE] [--clear]\n"
    "\n"
    "Makes the device's current pose its reference: from then on it streams and checks its\n"
    "orientation relative to that pose (q_tare* q). --clear goes back to the world frame.\n"
    "\n" HOST_DEVICE_HELP;

int cmd_tare(int argc, char **argv)
{
    const char *dev = NULL;
    int clear = 0;
    const host_opt_t opts[] = {HOST_STR("--device", "-d", &dev), HOST_FLAG("--clear", NULL, &clear), HOST_OPT_END};
    host_cmd_t c = {.cmd = "tare", .help = tare_help, .opts = opts};
    int prc = host_opt_parse(&c, argc, argv);
    if (prc) return prc == HOST_OPT_HELP ? 0 : prc;
    int orc;
    host_link_t *l = host_link_open_for("tare", dev, &orc);
    if (!l) return orc;
    uint8_t rep[QT_PROTO_REPORT_LEN];
    qt_proto_tare_t t = {clear ? QT_PROTO_TARE_CLEAR : QT_PROTO_TARE_NOW, {0, 0, 0, 0}};
    qt_proto_enc_tare(&t, rep);
    int r = host_link_set(l, rep), rc = r == 0 ? 0 : 1;
    if (r < 0) fprintf(stderr, "qtrack tare: %s\n", host_link_error(l));
    else if (r > 0) fprintf(stderr, "qtrack tare: the device refused the tare\n");
    else printf("%s\n", clear ? "tare cleared" : "tared: the current pose is the reference");
    host_link_close(l);
    return rc;
}
