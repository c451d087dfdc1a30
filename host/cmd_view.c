/* qtrack view: the live page (view.h, docs/view.md). */
#include <stdio.h>
#include <string.h>

#include "cmd.h"
#include "link.h"
#include "opt.h"
#include "view.h"

static const char help[] =
    "usage: qtrack view [-d DEVICE]... [LOG.csv] [--model MODEL.qvol] [--port N] [--listen ADDR]\n"
    "                   [--no-open] [--record-dir DIR] [--duration S] [--relative]\n"
    "\n"
    "Serves a page that shows the stream live and opens it in the browser (or prints its URL):\n"
    "the body turning with the device over the world's axes (ENU); the quaternion as the course\n"
    "notes draw it, its vector part (qx, qy, qz) in the unit ball with a trail coloured by time,\n"
    "the frame strip along it and the crossings of w = 0 marked, and the (q0, qx, qz) view; the\n"
    "limit model's boundary in the same ball, the pose inside or outside, the margin in degrees\n"
    "and the violations counted; rate, lost, rejected, device time, fusion mode and calibration;\n"
    "the components or Euler angles (any sequence) over the last seconds. Its controls: tare,\n"
    "upload a model, record to CSV, pause, view presets. Several -d show several devices side by\n"
    "side (two: also as one skeleton, the first the thorax). A LOG.csv (qtrack stream's columns)\n"
    "plays at its real speed instead, with a scrubber.\n"
    "Every file the page needs is served by the tool (three.js from libjs-three): no network.\n"
    "The first page opened has the controls; later ones watch. A one-shot simulated board\n"
    "(sim:SCENARIO, no board of that name running) runs in real time here.\n"
    "  --model FILE    a model to draw, to upload from the page, and to check the poses against\n"
    "                  on the host while the device has none\n"
    "  --port N        the HTTP port (default 8700)\n"
    "  --listen ADDR   the address to serve on (default 127.0.0.1: this computer only; 0.0.0.0\n"
    "                  shares the page with the network, e.g. from a board's Linux)\n"
    "  --no-open       print the URL, start no browser\n"
    "  --record-dir D  where the page's recordings go (default: the current folder), one CSV a\n"
    "                  source, qtrack stream's columns, every sample\n"
    "  --duration S    end after S seconds (default: at Ctrl-C)\n"
    "  --relative      two devices, one joint: a third row shows the second device's pose\n"
    "                  relative to the first's (the arm to the thorax; paired as qtrack stream\n"
    "                  --relative does), checked against --model on the host\n"
    "  --assets DIR    the page's files (default: installed beside the tool, else the sources')\n"
    "\n" HOST_DEVICE_HELP;

static int more_devices(void *ctx, const char *opt, const char *arg)
{
    host_view_opts_t *o = ctx;
    if (strcmp(opt, "-d") && strcmp(opt, "--device")) return -1;
    if (!arg) {
        fprintf(stderr, "qtrack view: %s wants a device\n", opt);
        return -2;
    }
    if (o->ndev == HOST_VIEW_MAX_SRC) {
        fprintf(stderr, "qtrack view: at most %d devices\n", HOST_VIEW_MAX_SRC);
        return -2;
    }
    o->dev[o->ndev++] = arg;
    return 1;
}

int cmd_view(int argc, char **argv)
{
    host_view_opts_t o = {.port = 8700, .open = 1};
    const char *pos[1] = {NULL};
    int np = 0, no_open = 0, port = 8700;
    const host_opt_t opts[] = {HOST_STR("--model", NULL, &o.model),     HOST_INT("--port", &port, 1, 65535),
                               HOST_STR("--listen", NULL, &o.listen),   HOST_FLAG("--no-open", NULL, &no_open),
                               HOST_STR("--record-dir", NULL, &o.rec_dir), HOST_NUM_GT("--duration", &o.duration, 0, 1e7),
                               HOST_STR("--assets", NULL, &o.assets),   HOST_FLAG("--relative", NULL, &o.relative),
                               HOST_OPT_END};
    host_cmd_t c = {.cmd = "view", .help = help, .opts = opts, .pos = pos, .pos_max = 1, .npos = &np,
                    .extra = more_devices, .extra_ctx = &o};
    int prc = host_opt_parse(&c, argc, argv);
    if (prc) return prc == HOST_OPT_HELP ? 0 : prc;
    o.port = port, o.open = !no_open, o.replay = pos[0];
    /* a one-shot simulated board runs as fast as it can: a live view wants it in real time */
    static char rt[HOST_VIEW_MAX_SRC][300];
    for (int i = 0; i < o.ndev; i++) {
        const char *u = o.dev[i];
        char pty[256];
        if (strncmp(u, "sim:", 4) || strstr(u, "--realtime") || strstr(u, "--speed") ||
            (!strchr(u, ',') && strlen(u + 4) < 64 && host_sim_running(u + 4, pty, sizeof pty)))
            continue;
        snprintf(rt[i], sizeof rt[i], "%s,--realtime", u);
        o.dev[i] = rt[i];
    }
    if (o.replay && o.ndev) {
        fprintf(stderr, "qtrack view: a log or devices, not both\n");
        return 2;
    }
    return host_view_run(&o);
}
