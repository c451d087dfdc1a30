/* qtrack learn / check / eval-limits: quaternion-volume joint limits on the host. */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cmd.h"
#include "learn.h"
#include "link.h"
#include "session.h"
#include "opt.h"
#include "out.h"
#include "poses.h"
#include "stream.h"
#include "qtrack/crc.h"
#include "qtrack/err.h"

static const char learn_help[] =
    "usage: qtrack learn POSES.csv... [--kind field|grid|cone|implicit] [--reference w,x,y,z]\n"
    "                    [--columns qw,qx,qy,qz] [--axis x|y|z] [--pose P] [--name NAME]\n"
    "                    [-o MODEL.qvol] [kind options]\n"
    "       qtrack learn -d DEVICE --session shoulder|joystick [-o MODEL.qvol] [--poses POSES.csv]\n"
    "                    [--duration S] [--settle S] [--no-upload] [kind options]\n"
    "\n"
    "Learns a joint-limit model (a closed volume of orientations) from pose samples: the\n"
    "qw,qx,qy,qz columns of every file (other columns ignored; empty fields skipped). The\n"
    "samples are first made hemisphere-consistent (each into the hemisphere of its predecessor,\n"
    "the first into that of --reference). Writes the binary model (docs/model-format.md).\n"
    "\n"
    "  --kind K         field (default): the grid made smooth, its swing boundary's distance and\n"
    "                   twist range at the cube map's cell corners, interpolated: a smooth\n"
    "                   boundary and a continuous margin in degrees, cheap on the device;\n"
    "                   grid: swing-twist occupancy grid, a cube map of the body axis's\n"
    "                   direction times 32 twist bins, dilated to generalize;\n"
    "                   cone: elliptical swing cone plus a twist range (the baseline);\n"
    "                   implicit: Herda-style field of K ellipsoidal primitives and a threshold\n"
    "  --reference Q    reference orientation (w,x,y,z); default: the axis's mean direction\n"
    "  --columns C      the four quaternion columns (e.g. rw,rx,ry,rz for qtrack sim shoulder)\n"
    "  --axis A         twist axis of the body (default: the axis whose direction varies least)\n"
    "  --pose P         what the poses are, written into the model's description: sensor (one\n"
    "                   sensor's orientation, what a one-sensor device checks), arm-thorax (the\n"
    "                   upper arm relative to the thorax), stick-base; default: arm-thorax for\n"
    "                   columns r.. (qtrack sim shoulder's rw..rz), else sensor\n"
    "  --name NAME      a name in the description (32 characters; qtrack info MODEL.qvol shows it)\n"
    "  -o MODEL.qvol    output (default model.qvol)\n"
    "session:  --session shoulder streams the device (the sensor on the upper arm) and guides a\n"
    "          range-of-motion session: hold still with the arm hanging (the neutral pose), then\n"
    "          flexion (its plane gives the thorax's frame), extension, abduction, adduction,\n"
    "          horizontal adduction and abduction, external and internal rotation, circumduction\n"
    "          each way (circles drawn), each prompted when the one before stops growing\n"
    "          (--settle S, default 8 s of device time; passed over after 60 s without growing)\n"
    "          with a coverage bar; then prints the ranges beside normal ones, learns a model\n"
    "          from the session's poses (the sensor's orientation, what the device checks) and\n"
    "          uploads it (--no-upload: only the file). --poses keeps the poses (t,qw,qx,qy,qz);\n"
    "          --duration S ends it after S s of device time; Ctrl-C ends it early and learns\n"
    "          from what there is. --session joystick: the sensor on the stick; it rests upright\n"
    "          (neutral), forward is where it is first pushed; then back, left, right and the twist\n"
    "          either way; a cone (--kind to choose another)\n"
    HOST_DEVICE_HELP
    "field, grid: --max-share F (0.29): grow the dilation through a fixed schedule, up to this share\n"
    "          of rotation space, to generalize to new people; or set it yourself with\n"
    "          --dilate DEG, --pool DEG (twist ranges pooled over neighbours), --twist-margin BINS;\n"
    "          --fill-share F (0.2975): then fill the notches of the boundary up to this share (0: no)\n"
    "          --cells N (10) per cube-face edge. A field is learned as a grid, then made smooth;\n"
    "          its fill budget is moved by the difference so that the field holds --fill-share\n"
    "field:    --twist-slope K (0: off): the twist bounds change by at most K degrees of twist a\n"
    "          degree of the arm's direction (widened where they change faster, the budget above\n"
    "          kept by a tighter grid): a margin much nearer the distance 5-30 deg inside (K = 1:\n"
    "          worst 21 -> 7 deg, docs/limits.md), a few new poses fewer held (cmu005: 0.9890)\n"
    "cone:     --coverage F (0.999)\n"
    "implicit: --primitives K (32), --growth F (1.0), --coverage F (0.999)\n";

static const char check_help[] =
    "usage: qtrack check MODEL.qvol POSES.csv [--columns C] [--any-columns] [--fixed] [-o OUT.csv]\n"
    "\n"
    "Checks every pose against the model as the device does; writes t,inside,margin_deg per\n"
    "row (margin: approximate degrees to the boundary, positive inside; t is the row number\n"
    "when the file has none) and prints the fraction inside. --fixed runs the Q1.30 check.\n"
    "The poses are read from the columns the model was learned on (its description; qw..qz for\n"
    "a version-1 model); --columns other than those is refused unless --any-columns.\n";

static const char eval_help[] =
    "usage: qtrack eval-limits MODEL.qvol HELDOUT.csv... [--columns C] [--any-columns] [--random N]\n"
    "\n"
    "Prints the true-positive rate on the held-out poses, the accepted fraction of N uniformly\n"
    "random rotations (default 200000: the model's share of rotation space, smaller is\n"
    "tighter; for a grid or a field also the exact share, from solid angles), the model's\n"
    "size, the check's time, and how often the fixed-point check agrees with the float one (on\n"
    "the held-out poses and on random rotations). Columns as qtrack check reads them.\n";

/* a model file for check and eval-limits: 0, or the exit code (1 unreadable, 2 not a model) */
static int read_model(const char *path, uint8_t *buf, size_t cap, qt_qvol_t *m, const char *who)
{
    size_t n;
    int e = host_qvol_read(path, buf, cap, &n, m, 0, who);
    return e == 0 ? 0 : e == QT_EIO ? 1 : 2;
}

/* The columns to check a model on: the ones it was learned from (its description) unless
 * --columns says otherwise, which is refused unless --any-columns (other poses than the
 * model's would be judged); a version-1 model has no description: qw..qz, said so. 0 or 2. */
static int model_columns(const qt_qvol_t *m, const char *path, const char *cols_s, int any, char colbuf[4][32],
                         const char *cols[4], const char *who)
{
    qt_qvol_meta_t d;
    if (qt_qvol_meta(m, &d) != 0) {
        if (!cols_s)
            fprintf(stderr, "%s: %s is a version-1 model and does not say which poses it checks: the columns %s,%s,%s,%s\n",
                    who, path, cols[0], cols[1], cols[2], cols[3]);
        return 0;
    }
    if (!cols_s) {
        if (host_parse_cols(d.columns, colbuf, cols)) {
            fprintf(stderr, "%s: %s: its description names the columns '%s', not four names\n", who, path, d.columns);
            return 2;
        }
        return 0;
    }
    char given[4 * 33];
    snprintf(given, sizeof given, "%s,%s,%s,%s", cols[0], cols[1], cols[2], cols[3]);
    if (strcmp(given, d.columns) && !any) {
        fprintf(stderr, "%s: %s was learned on the columns %s (%s); --columns %s would judge other poses against it "
                        "(--any-columns to do it anyway)\n", who, path, d.columns, host_qvol_pose_text(&d), given);
        return 2;
    }
    return 0;
}

int cmd_learn(int argc, char **argv)
{
    host_learn_opts_t o;
    host_learn_defaults(&o);
    const char *out = "model.qvol", *cols[4] = {"qw", "qx", "qy", "qz"};
    char colbuf[4][32];
    const char *files[256], *kind_s = NULL, *cols_s = NULL, *axis_s = NULL, *pose_s = NULL;
    int nf = 0, have_ref = 0, g_dilate = 0, g_pool = 0, g_twist = 0, no_upload = 0;
    const char *dev = NULL, *session = NULL, *poses_out = NULL;
    double duration = 0, settle = 8;
    double ref[4];
    const host_opt_t opts[] = {
        HOST_STR("--kind", NULL, &kind_s), HOST_STR("--output", "-o", &out),
        HOST_LIST("--reference", ref, 4, 4, &have_ref), HOST_STR("--columns", NULL, &cols_s),
        HOST_STR("--axis", NULL, &axis_s),
        HOST_INT("--cells", &o.grid_n, 1, QT_QVOL_GRID_MAX_N), HOST_NUM("--max-share", &o.max_share, 0, 1),
        HOST_NUM("--fill-share", &o.fill_share, 0, 1), HOST_NUM("--twist-slope", &o.twist_slope, 0, 100),
        {.name = "--dilate", .type = HOST_OPT_NUM, .dst = &o.dilate_deg, .lo = 0, .hi = 180, .given = &g_dilate},
        {.name = "--pool", .type = HOST_OPT_NUM, .dst = &o.pool_deg, .lo = 0, .hi = 180, .given = &g_pool},
        {.name = "--twist-margin", .type = HOST_OPT_INT, .dst = &o.twist_margin, .lo = 0, .hi = 16, .given = &g_twist},
        HOST_NUM_GT("--coverage", &o.coverage, 0, 1), HOST_INT("--primitives", &o.k, 1, QT_QVOL_IMPLICIT_MAX_K),
        HOST_NUM_GT("--growth", &o.growth, 0, 100), HOST_STR("--name", NULL, &o.name), HOST_STR("--pose", NULL, &pose_s),
        HOST_STR("--device", "-d", &dev), HOST_STR("--session", NULL, &session), HOST_STR("--poses", NULL, &poses_out),
        HOST_NUM_GT("--duration", &duration, 0, 1e7), HOST_NUM_GT("--settle", &settle, 0, 3600),
        HOST_FLAG("--no-upload", NULL, &no_upload), HOST_OPT_END};
    host_cmd_t c = {.cmd = "learn", .help = learn_help, .opts = opts, .pos = files, .pos_max = 256, .npos = &nf};
    int prc = host_opt_parse(&c, argc, argv);
    if (prc) return prc == HOST_OPT_HELP ? 0 : prc;
    if (kind_s && host_qvol_kind_parse(kind_s, &o.kind)) {
        fprintf(stderr, "qtrack learn: --kind wants field, grid, cone or implicit, not '%s'\n", kind_s);
        return 2;
    }
    if (have_ref) {
        if (host_quat_fields(ref, &o.ref)) { /* the same test and normalization as every reader's */
            fprintf(stderr, "qtrack learn: --reference wants w,x,y,z, not zero\n");
            return 2;
        }
        o.have_ref = 1;
    }
    if (cols_s && host_parse_cols(cols_s, colbuf, cols)) {
        fprintf(stderr, "qtrack learn: --columns wants four different names, e.g. rw,rx,ry,rz, not '%s'\n", cols_s);
        return 2;
    }
    char joined[4 * 33];
    snprintf(joined, sizeof joined, "%s,%s,%s,%s", cols[0], cols[1], cols[2], cols[3]);
    if (strlen(joined) > 16) {
        fprintf(stderr, "qtrack learn: --columns %s: the model's description holds 16 characters of column names\n", joined);
        return 2;
    }
    o.columns = joined;
    if (pose_s && (o.pose = host_pose_kind_parse(pose_s)) < 0) {
        fprintf(stderr, "qtrack learn: --pose wants sensor, arm-thorax or stick-base, not '%s'\n", pose_s);
        return 2;
    }
    if (o.name && (strlen(o.name) > 32 || strspn(o.name, " !\"#$%&'()*+,-./0123456789:;<=>?@ABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                                   "[\\]^_`abcdefghijklmnopqrstuvwxyz{|}~") != strlen(o.name))) {
        fprintf(stderr, "qtrack learn: --name: at most 32 printable ASCII characters\n");
        return 2;
    }
    if (axis_s) {
        if (strlen(axis_s) != 1 || axis_s[0] < 'x' || axis_s[0] > 'z') {
            fprintf(stderr, "qtrack learn: --axis wants x, y or z, not '%s'\n", axis_s);
            return 2;
        }
        o.axis = axis_s[0] - 'x';
    }
    if (g_dilate || g_pool || g_twist) o.max_share = 0; /* set by hand: no schedule */
    if (o.dilate_deg > o.pool_deg) {
        /* a cell is kept with the twist range pooled within --pool: beyond it there is none */
        fprintf(stderr, "qtrack learn: --dilate %g is wider than --pool %g: cells beyond the pool have no twist range "
                        "to keep; raise --pool too\n", o.dilate_deg, o.pool_deg);
        return 2;
    }
    if (session || dev) {
        if (!session || (strcmp(session, "shoulder") && strcmp(session, "joystick"))) {
            fprintf(stderr, "qtrack learn: %s\n", !session ? "-d DEVICE is for a guided session (--session shoulder)"
                                                             : "--session wants shoulder or joystick");
            return 2;
        }
        if (nf) {
            fprintf(stderr, "qtrack learn: --session learns from the device, not from files (%s)\n", files[0]);
            return 2;
        }
        if (cols_s) {
            fprintf(stderr, "qtrack learn: --session learns the device's orientations: no --columns\n");
            return 2;
        }
        if (host_out_check(out, NULL, 0, "qtrack learn") || (poses_out && host_out_check(poses_out, NULL, 0, "qtrack learn")))
            return 2;
        int joy = !strcmp(session, "joystick");
        host_session_opts_t so = {dev, out, poses_out, duration, settle, !no_upload, joy, o};
        if (!o.name) so.learn.name = joy ? "joystick session" : "shoulder session";
        if (joy && !kind_s) so.learn.kind = QT_QVOL_CONE; /* the joystick's solid cone, its twist bounded */
        so.learn.pose = HOST_POSE_SENSOR;
        return host_session_run(&so);
    }
    if (poses_out || duration > 0 || no_upload) {
        fprintf(stderr, "qtrack learn: --poses, --duration and --no-upload belong to a session (-d DEVICE --session shoulder)\n");
        return 2;
    }
    if (host_out_check(out, files, nf, "qtrack learn")) return 2;
    if (!nf) {
        fprintf(stderr, "qtrack learn: no pose files\n\n%s", learn_help);
        return 2;
    }
    host_poses_t p = {0};
    for (int k = 0; k < nf; k++) {
        size_t before = p.n;
        int rc = host_poses_read(&p, files[k], cols, 0, "qtrack learn");
        if (rc) {
            host_poses_free(&p);
            return rc;
        }
        if (p.n == before) {
            fprintf(stderr, "qtrack learn: %s: no poses (a header only, or every %s..%s field empty)\n", files[k],
                    cols[0], cols[3]);
            host_poses_free(&p);
            return 2;
        }
        /* each file's chain starts in the reference's (or the first file's) hemisphere */
        qt_quatd_t r0 = o.have_ref ? o.ref : p.q[0];
        host_hemi_chain(p.q + before, p.n - before, &r0);
    }
    if (p.n == 0) {
        fprintf(stderr, "qtrack learn: no poses in the input\n");
        host_poses_free(&p);
        return 2;
    }
    static uint8_t blob[QT_QVOL_HEADER_LEN + QT_QVOL_MAX_LEN];
    char msg[200];
    long len = host_learn(p.q, p.n, &o, blob, sizeof blob, msg, sizeof msg);
    if (len < 0) {
        fprintf(stderr, "qtrack learn: %s\n", msg);
        host_poses_free(&p);
        return 2;
    }
    qt_qvol_t m;
    qt_err_t e = qt_qvol_load(&m, blob, (size_t)len);
    if (e != QT_OK) {
        fprintf(stderr, "qtrack learn: internal error: the model does not load: %s\n", qt_err_str(e));
        host_poses_free(&p);
        return 1;
    }
    size_t in = 0;
    for (size_t i = 0; i < p.n; i++) in += (size_t)qt_qvol_check(&m, host_pose_f(p.q[i]), NULL);
    host_out_t f;
    if (host_out_open(&f, out) != 0) {
        host_poses_free(&p);
        return 1;
    }
    fwrite(blob, 1, (size_t)len, f.f);
    int rc = host_out_commit(&f) == 0 ? 0 : 1;
    if (rc == 0)
        printf("%s: %s model, %ld bytes, from %zu poses in %d file(s)%s; holds %.2f%% of them; axis %c%s%s\n", out,
               host_qvol_kind_name(o.kind), len, p.n, nf, p.skipped ? " (empty rows skipped)" : "",
               100.0 * (double)in / (double)p.n, 'x' + m.axis, msg[0] ? "; " : "", msg);
    host_poses_free(&p);
    return rc;
}

int cmd_check(int argc, char **argv)
{
    const char *files[2] = {0}, *out = NULL, *cols[4] = {"qw", "qx", "qy", "qz"};
    char colbuf[4][32];
    const char *cols_s = NULL;
    int nf = 0, fixed = 0, any = 0;
    const host_opt_t opts[] = {HOST_FLAG("--fixed", NULL, &fixed), HOST_STR("--output", "-o", &out),
                               HOST_STR("--columns", NULL, &cols_s), HOST_FLAG("--any-columns", NULL, &any), HOST_OPT_END};
    host_cmd_t c = {.cmd = "check", .help = check_help, .opts = opts, .pos = files, .pos_max = 2, .npos = &nf};
    int prc = host_opt_parse(&c, argc, argv);
    if (prc) return prc == HOST_OPT_HELP ? 0 : prc;
    if (cols_s && host_parse_cols(cols_s, colbuf, cols)) {
        fprintf(stderr, "qtrack check: --columns wants four different names, e.g. rw,rx,ry,rz, not '%s'\n", cols_s);
        return 2;
    }
    if (nf != 2) {
        fprintf(stderr, "qtrack check: need MODEL.qvol and POSES.csv\n\n%s", check_help);
        return 2;
    }
    if (host_out_check(out, files, 2, "qtrack check")) return 2;
    static uint8_t blob[QT_QVOL_HEADER_LEN + QT_QVOL_MAX_LEN];
    qt_qvol_t m;
    int rc = read_model(files[0], blob, sizeof blob, &m, "qtrack check");
    if (rc) return rc;
    if ((rc = model_columns(&m, files[0], cols_s, any, colbuf, cols, "qtrack check")) != 0) return rc;
    host_poses_t p = {0};
    if ((rc = host_poses_read(&p, files[1], cols, 0, "qtrack check")) != 0) return rc;
    if (p.n == 0) {
        fprintf(stderr, "qtrack check: %s: no poses (a header only, or every %s..%s field empty)\n", files[1], cols[0],
                cols[3]);
        return 2;
    }
    host_out_t f;
    if (host_out_open(&f, out) != 0) {
        host_poses_free(&p);
        return 1;
    }
    fprintf(f.f, "t,inside,margin_deg\n");
    size_t in = 0;
    for (size_t i = 0; i < p.n; i++) {
        float mg;
        int ins;
        if (fixed) {
            int32_t m64;
            ins = qt_qvol_checkx(&m, host_pose_q30(p.q[i]), &m64);
            mg = (float)m64 / 64.0f;
        } else {
            ins = qt_qvol_check(&m, host_pose_f(p.q[i]), &mg);
        }
        in += (size_t)ins;
        fprintf(f.f, "%.17g,%d,%.9g\n", p.t[i], ins, (double)mg);
    }
    rc = host_out_commit(&f) == 0 ? 0 : 1;
    if (rc == 0 && out) printf("%s: ", out);
    if (rc == 0)
        fprintf(out ? stdout : stderr, "%zu of %zu poses inside (%.2f%%)\n", in, p.n, p.n ? 100.0 * (double)in / (double)p.n : 0);
    host_poses_free(&p);
    return rc;
}

volatile int host_check_sink;

int cmd_eval_limits(int argc, char **argv)
{
    const char *files[256], *cols[4] = {"qw", "qx", "qy", "qz"};
    char colbuf[4][32];
    const char *cols_s = NULL;
    int nf = 0, nr = 200000, any = 0;
    const host_opt_t opts[] = {HOST_STR("--columns", NULL, &cols_s), HOST_INT("--random", &nr, 1000, 1e8),
                               HOST_FLAG("--any-columns", NULL, &any), HOST_OPT_END};
    host_cmd_t c = {.cmd = "eval-limits", .help = eval_help, .opts = opts, .pos = files, .pos_max = 256, .npos = &nf};
    int prc = host_opt_parse(&c, argc, argv);
    if (prc) return prc == HOST_OPT_HELP ? 0 : prc;
    if (cols_s && host_parse_cols(cols_s, colbuf, cols)) {
        fprintf(stderr, "qtrack eval-limits: --columns wants four different names, e.g. rw,rx,ry,rz, not '%s'\n", cols_s);
        return 2;
    }
    long nrand = nr;
    if (nf < 2) {
        fprintf(stderr, "qtrack eval-limits: need MODEL.qvol and at least one HELDOUT.csv\n\n%s", eval_help);
        return 2;
    }
    static uint8_t blob[QT_QVOL_HEADER_LEN + QT_QVOL_MAX_LEN];
    qt_qvol_t m;
    int rc = read_model(files[0], blob, sizeof blob, &m, "qtrack eval-limits");
    if (rc) return rc;
    if ((rc = model_columns(&m, files[0], cols_s, any, colbuf, cols, "qtrack eval-limits")) != 0) return rc;
    host_poses_t p = {0};
    for (int k = 1; k < nf; k++)
        if ((rc = host_poses_read(&p, files[k], cols, 0, "qtrack eval-limits")) != 0) {
            host_poses_free(&p);
            return rc;
        }
    if (p.n == 0) {
        fprintf(stderr, "qtrack eval-limits: no held-out poses in the files (a header only, or every %s..%s field "
                        "empty)\n", cols[0], cols[3]);
        return 2;
    }
    size_t in = 0, agree = 0;
    for (size_t i = 0; i < p.n; i++) {
        int a = qt_qvol_check(&m, host_pose_f(p.q[i]), NULL), b = qt_qvol_checkx(&m, host_pose_q30(p.q[i]), NULL);
        in += (size_t)a;
        agree += a == b;
    }
    double acc = host_qvol_accept_fraction(&m, nrand, 2024), agree_r = host_qvol_fixed_agreement(&m, nrand / 4, 2025);
    long near_n = 0;
    double agree_near = host_qvol_fixed_agreement_near(&m, 2000, 2.0, 2026, &near_n);
    /* time per check over the held-out poses, repeated to at least 0.2 s */
    double t0 = host_mono_s(), t1;
    long reps = 0;
    do {
        for (size_t i = 0; i < p.n; i++) host_check_sink += qt_qvol_check(&m, host_pose_f(p.q[i]), NULL);
        reps++;
        t1 = host_mono_s();
    } while (t1 - t0 < 0.2 && p.n);
    /* the file's CRC-32, the number upload, info and the device show (not the header's CRC
     * field, which covers the contents for the loader) */
    printf("model: %s, %u bytes (CRC %08x)\n", host_qvol_kind_name(m.kind), m.len, qt_crc32(0, blob, m.len));
    printf("held-out poses: %zu, true-positive rate %.4f\n", p.n, p.n ? (double)in / (double)p.n : 0);
    printf("random rotations: %ld, accepted fraction %.4f (+- %.4f)\n", nrand, acc, sqrt(acc * (1 - acc) / (double)nrand));
    if (m.kind == QT_QVOL_GRID) /* uniform rotations: swing direction uniform on S^2, twist uniform and independent */
        printf("exact share of rotation space (cells' solid angles x allowed twist): %.4f\n", host_qvol_grid_share(&m));
    else if (m.kind == QT_QVOL_FIELD)
        printf("exact share of rotation space (the field as the check interpolates it, 64 parts a cell: solid angles x "
               "allowed twist): %.4f\n", host_qvol_field_share(&m));
    printf("check: %.0f ns per pose (float, this host; instructions in make bench); fixed point agrees on %.4f of the "
           "held-out poses, %.4f of %ld random rotations, %.4f of %ld within 2 deg of the boundary\n",
           p.n ? 1e9 * (t1 - t0) / ((double)reps * (double)p.n) : 0, p.n ? (double)agree / (double)p.n : 1, agree_r,
           nrand / 4, agree_near, near_n);
    host_poses_free(&p);
    return 0;
}
