/* qtrack tare: the current pose becomes the device's reference (or the reference is cleared). */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cmd.h"
#include "link.h"
#include "opt.h"
#include "qtrack/err.h"

static const char tare_help[] =
    "usage: qtrack tare [-d DEVICE] [--clear | --heading W,X,Y,Z]\n"
    "\n"
    "Makes the device's current pose its reference: from then on it streams and checks its\n"
    "orientation relative to that pose (q_tare* q). --clear goes back to the world frame (and\n"
    "clears the heading below).\n"
    "  --heading Q   a device with two sensors, held in a calibration pose whose relative pose Q\n"
    "                is known (w,x,y,z; the arm hanging at the side: 0.7071,0,0,-0.7071 in the\n"
    "                shoulder frames of docs/simulator.md): the reference's heading is turned so\n"
    "                that the joint's heading is Q's, its elevation and twist stay measured. Two\n"
    "                6D sensors start each at a heading of their own: this sets their difference\n"
    "\n" HOST_DEVICE_HELP;

int cmd_tare(int argc, char **argv)
{
    const char *dev = NULL;
    int clear = 0, nh = 0;
    double hq[4];
    const host_opt_t opts[] = {HOST_STR("--device", "-d", &dev), HOST_FLAG("--clear", NULL, &clear),
                               HOST_LIST("--heading", hq, 4, 4, &nh), HOST_OPT_END};
    host_cmd_t c = {.cmd = "tare", .help = tare_help, .opts = opts};
    int prc = host_opt_parse(&c, argc, argv);
    if (prc) return prc == HOST_OPT_HELP ? 0 : prc;
    double n = nh ? sqrt(hq[0] * hq[0] + hq[1] * hq[1] + hq[2] * hq[2] + hq[3] * hq[3]) : 1;
    if (nh && (clear || !(fabs(n - 1) < 0.01))) {
        fprintf(stderr, "qtrack tare: --heading wants a unit quaternion w,x,y,z (|q| = %.4f)%s\n", n,
                clear ? ", and not with --clear" : "");
        return 2;
    }
    int orc;
    host_link_t *l = host_link_open_for("tare", dev, &orc);
    if (!l) return orc;
    uint8_t rep[QT_PROTO_REPORT_LEN];
    qt_proto_tare_t t = {clear ? QT_PROTO_TARE_CLEAR : nh ? QT_PROTO_TARE_HEADING : QT_PROTO_TARE_NOW, {0, 0, 0, 0}};
    for (int i = 0; i < 4 && nh; i++) t.q[i] = (int32_t)lrint(hq[i] / n * 1073741824.0);
    qt_proto_enc_tare(&t, rep);
    int r = host_link_set(l, rep), rc = r == 0 ? 0 : 1;
    if (r < 0) fprintf(stderr, "qtrack tare: %s\n", host_link_error(l));
    else if (r > 0)
        fprintf(stderr, "qtrack tare: the device refused the %s\n",
                nh ? "heading (a device with one sensor has the world's: qtrack config --ref on for two)" : "tare");
    else
        printf("%s\n", clear ? "tare cleared" : nh ? "heading set: the joint's heading is the calibration pose's"
                                                   : "tared: the current pose is the reference");
    host_link_close(l);
    return rc;
}
