/* qtrack plot: the course notes' quaternion pictures of a log or a simulation, with cairo.
 *   top left   the path of the vector part (x, y, z) inside the unit ball, in an oblique
 *              projection with depth cues (nearer is larger and darker), coloured by time;
 *              samples with w < 0 (the other hemisphere) drawn hollow
 *   top right  the (q0, qx, qz) view of the same path
 *   bottom     the components against time, and the Euler angles (intrinsic ZYX) with the
 *              limit margin when the log has one
 * With --model, samples are drawn green inside and red outside, and the model's accepted
 * region is sketched by the accepted ones of 20000 random rotations (grey). */
#define _POSIX_C_SOURCE 200809L
#include <cairo-pdf.h>
#include <cairo-svg.h>
#include <cairo.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cmd.h"
#include "csv.h"
#include "learn.h"
#include "opt.h"
#include "out.h"
#include "plot.h"
#include "poses.h"
#include "qtrack/qvol.h"
#include "qtrack/rng.h"
#include "qtrack/quat.h"
#include "qtrack/err.h"

#define W 1400
#define H 1000

static const char plot_help[] =
    "usage: qtrack plot LOG.csv [--model MODEL.qvol] [--columns qw,qx,qy,qz] -o FILE.png|svg|pdf\n"
    "\n"
    "Draws the quaternion pictures of the course notes from t,qw,qx,qy,qz (a qtrack stream log,\n"
    "a qtrack sim output, a fuse result): the vector part's path in the unit ball (depth cues,\n"
    "coloured by time, the w < 0 hemisphere hollow), the (q0, qx, qz) view, the components and\n"
    "the Euler angles against time. --model adds inside (green) / outside (red) and a sketch of\n"
    "the model's accepted region.\n";

static void hue(double u, double *r, double *g, double *b)
{
    /* time colour: blue -> cyan -> yellow -> red */
    u = u < 0 ? 0 : u > 1 ? 1 : u;
    *r = u < 0.5 ? 0.1 + 1.6 * u * u : 0.9 + 0.1 * u;
    *g = u < 0.5 ? 0.3 + 1.2 * u : 1.2 - 1.1 * u;
    *b = u < 0.5 ? 0.9 - 0.6 * u : 0.6 - 0.6 * u;
}

static void text(cairo_t *c, double x, double y, double size, const char *s, int center)
{
    cairo_new_path(c);
    cairo_set_font_size(c, size);
    cairo_text_extents_t e;
    cairo_text_extents(c, s, &e);
    cairo_move_to(c, center ? x - e.width / 2 : x, y);
    cairo_show_text(c, s);
    cairo_new_path(c);
}

/* oblique projection of the ball: azimuth 35 deg, elevation 20 deg; returns depth (+near) */
static double project(double x, double y, double z, double cx, double cy, double r, double *px, double *py)
{
    const double az = 35 * QT_PI / 180, el = 20 * QT_PI / 180;
    double x1 = x * cos(az) - y * sin(az), y1 = x * sin(az) + y * cos(az);
    double depth = y1 * cos(el) - z * sin(el), up = z * cos(el) + y1 * sin(el);
    *px = cx + r * x1, *py = cy - r * up;
    return -depth;
}

static void ball_frame(cairo_t *c, double cx, double cy, double r, const char *title, const char *labels[3], int persp)
{
    cairo_set_source_rgb(c, 0, 0, 0);
    text(c, cx, cy - r - 28, 20, title, 1);
    cairo_set_line_width(c, 1.5);
    cairo_new_path(c); /* no line from the title's end point */
    cairo_arc(c, cx, cy, r, 0, 2 * QT_PI);
    cairo_stroke(c);
    /* axes through the centre */
    double ax[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    for (int k = 0; k < 3; k++) {
        double x0, y0, x1, y1;
        if (persp) {
            project(-ax[k][0], -ax[k][1], -ax[k][2], cx, cy, r, &x0, &y0);
            project(ax[k][0], ax[k][1], ax[k][2], cx, cy, r, &x1, &y1);
        } else {
            x0 = cx - (k == 0) * r, y0 = cy + (k == 2) * r, x1 = cx + (k == 0) * r, y1 = cy - (k == 2) * r;
            if (k == 1) continue;
        }
        cairo_set_source_rgb(c, 0.55, 0.55, 0.55);
        cairo_set_line_width(c, 1);
        cairo_move_to(c, x0, y0), cairo_line_to(c, x1, y1);
        cairo_stroke(c);
        cairo_set_source_rgb(c, 0.2, 0.2, 0.2);
        text(c, x1 + 6, y1 - 4, 16, labels[k], 0);
    }
}

static void series_frame(cairo_t *c, double x, double y, double w, double h, double t0, double t1, double lo, double hi,
                         const char *title, const char *ylabel)
{
    cairo_set_source_rgb(c, 0, 0, 0);
    cairo_set_line_width(c, 1.2);
    cairo_rectangle(c, x, y, w, h);
    cairo_stroke(c);
    text(c, x + w / 2, y - 10, 18, title, 1);
    text(c, x + w / 2, y + h + 38, 15, "time (s)", 1);
    cairo_save(c);
    cairo_move_to(c, x - 48, y + h / 2);
    cairo_rotate(c, -QT_PI / 2);
    cairo_set_font_size(c, 15);
    cairo_text_extents_t e;
    cairo_text_extents(c, ylabel, &e);
    cairo_rel_move_to(c, -e.width / 2, 0);
    cairo_show_text(c, ylabel);
    cairo_restore(c);
    char b[32];
    for (int k = 0; k <= 4; k++) {
        double tv = t0 + (t1 - t0) * k / 4, xv = x + w * k / 4;
        snprintf(b, sizeof b, "%.0f", tv);
        text(c, xv, y + h + 18, 13, b, 1);
        double v = lo + (hi - lo) * k / 4, yv = y + h - h * k / 4;
        snprintf(b, sizeof b, "%g", v);
        text(c, x - 30, yv + 4, 13, b, 0);
        cairo_set_source_rgba(c, 0, 0, 0, 0.12);
        cairo_move_to(c, x, yv), cairo_line_to(c, x + w, yv);
        cairo_stroke(c);
        cairo_set_source_rgb(c, 0, 0, 0);
    }
}

static void legend(cairo_t *c, double x, double y, const char **names, const double (*col)[3], int n)
{
    for (int k = 0; k < n; k++) {
        cairo_set_source_rgb(c, col[k][0], col[k][1], col[k][2]);
        cairo_set_line_width(c, 3);
        cairo_move_to(c, x, y + 18 * k), cairo_line_to(c, x + 22, y + 18 * k);
        cairo_stroke(c);
        cairo_set_source_rgb(c, 0, 0, 0);
        text(c, x + 28, y + 18 * k + 5, 14, names[k], 0);
    }
}

static int plot_parse(int argc, char **argv, host_plot_opts_t *o)
{
    memset(o, 0, sizeof *o);
    const char *cols_s = NULL, *pos[1];
    int np = 0;
    const host_opt_t opts[] = {HOST_STR("--output", "-o", &o->out), HOST_STR("--model", NULL, &o->model),
                               HOST_STR("--columns", NULL, &cols_s), HOST_OPT_END};
    host_cmd_t c = {.cmd = "plot", .help = plot_help, .opts = opts, .pos = pos, .pos_max = 1, .npos = &np};
    int rc = host_opt_parse(&c, argc, argv);
    if (rc) return rc;
    if (np != 1) {
        fprintf(stderr, "qtrack plot: need LOG.csv\n\n%s", plot_help);
        return 2;
    }
    o->in = pos[0];
    if (cols_s && host_parse_cols(cols_s, o->colbuf, o->cols)) {
        fprintf(stderr, "qtrack plot: --columns wants four different names, e.g. rw,rx,ry,rz, not '%s'\n", cols_s);
        return 2;
    }
    if (!o->out) {
        fprintf(stderr, "qtrack plot: where to? (-o FILE.png, .svg or .pdf)\n");
        return 2;
    }
    const char *ext = strrchr(o->out, '.');
    if (!ext || (strcmp(ext, ".png") && strcmp(ext, ".svg") && strcmp(ext, ".pdf"))) {
        fprintf(stderr, "qtrack plot: -o %s: unsupported format '%s' (png, svg or pdf)\n", o->out, ext ? ext + 1 : "");
        return 2;
    }
    return 0;
}

int cmd_plot(int argc, char **argv)
{
    host_plot_opts_t o;
    int rc = plot_parse(argc, argv, &o);
    if (rc) return rc == HOST_OPT_HELP ? 0 : rc;
    const char *ins[2] = {o.in, o.model};
    if (host_out_check(o.out, ins, 2, "qtrack plot")) return 2;
    return host_plot_run(&o);
}

int host_plot_run(const host_plot_opts_t *po)
{
    const char *in = po->in, *out = po->out, *model = po->model;
    const char *const *cols = po->cols[0] ? po->cols : (const char *const[]){"qw", "qx", "qy", "qz"};
    const char *ext = out ? strrchr(out, '.') : NULL;
    if (!in || !ext || (strcmp(ext, ".png") && strcmp(ext, ".svg") && strcmp(ext, ".pdf"))) {
        fprintf(stderr, "qtrack plot: need LOG.csv and -o FILE.png, .svg or .pdf\n");
        return 2;
    }
    host_poses_t p = {0};
    int rc = host_poses_read(&p, in, cols, 1, "qtrack plot");
    if (rc) return rc;
    if (p.n < 2) {
        fprintf(stderr, "qtrack plot: %s: fewer than two orientations\n", in);
        host_poses_free(&p);
        return 2;
    }
    static uint8_t blob[QT_QVOL_HEADER_LEN + QT_QVOL_MAX_LEN];
    qt_qvol_t m;
    int have_model = 0;
    if (model) {
        size_t n;
        if (host_qvol_read(model, blob, sizeof blob, &n, &m, 0, "qtrack plot")) {
            host_poses_free(&p);
            return 2;
        }
        have_model = 1;
    }
    host_hemi_chain(p.q, p.n, NULL);
    cairo_surface_t *surf = !strcmp(ext, ".png")   ? cairo_image_surface_create(CAIRO_FORMAT_RGB24, W, H)
                            : !strcmp(ext, ".svg") ? cairo_svg_surface_create(out, W, H)
                                                   : cairo_pdf_surface_create(out, W, H);
    cairo_t *c = cairo_create(surf);
    cairo_set_source_rgb(c, 1, 1, 1);
    cairo_paint(c);
    cairo_select_font_face(c, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
    double t0 = p.t[0], t1 = p.t[p.n - 1];
    char title[200];
    snprintf(title, sizeof title, "%s: %zu orientations over %.1f s", in, p.n, t1 - t0);
    cairo_set_source_rgb(c, 0, 0, 0);
    text(c, W / 2.0, 30, 22, title, 1);

    /* the model's region: accepted random rotations, faint */
    const double bx = 330, by = 290, br = 200, vx = 1020, vy = 290, vr = 200;
    const char *lab3[3] = {"qx", "qy", "qz"}, *labv[3] = {"q0", "", "qz"};
    ball_frame(c, bx, by, br, "vector part (qx, qy, qz) in the unit ball", lab3, 1);
    ball_frame(c, vx, vy, vr, "the (q0, qx, qz) view: q0 across, qz up", labv, 0);
    qt_quatd_t mean = qt_quatd_make(0, 0, 0, 0);
    for (size_t i = 0; i < p.n; i++) mean = qt_quatd_make(mean.w + p.q[i].w, mean.x + p.q[i].x, mean.y + p.q[i].y, mean.z + p.q[i].z);
    if (have_model) {
        uint64_t rng = 3;
        cairo_set_source_rgba(c, 0.5, 0.5, 0.5, 0.25);
        for (int k = 0; k < 20000; k++) {
            qt_quatd_t q = qt_rng_rotation(&rng);
            if (!qt_qvol_check(&m, qt_quat_make((float)q.w, (float)q.x, (float)q.y, (float)q.z), NULL)) continue;
            q = qt_quatd_hemi(q, mean); /* the data's hemisphere, so that the two overlay */
            double px, py;
            project(q.x, q.y, q.z, bx, by, br, &px, &py);
            cairo_rectangle(c, px, py, 1.5, 1.5);
            cairo_fill(c);
        }
    }
    /* the paths */
    size_t step = p.n > 6000 ? p.n / 6000 : 1;
    for (size_t i = 0; i < p.n; i += step) {
        qt_quatd_t q = p.q[i];
        double r, g, b, u = (p.t[i] - t0) / (t1 - t0 > 0 ? t1 - t0 : 1);
        hue(u, &r, &g, &b);
        if (have_model) {
            int ins = qt_qvol_check(&m, qt_quat_make((float)q.w, (float)q.x, (float)q.y, (float)q.z), NULL);
            r = ins ? 0.1 : 0.85, g = ins ? 0.6 : 0.1, b = ins ? 0.2 : 0.1;
        }
        double px, py, depth = project(q.x, q.y, q.z, bx, by, br, &px, &py);
        double shade = 0.65 + 0.35 * (depth + 1) / 2, size = 1.6 + 1.4 * (depth + 1) / 2;
        cairo_set_source_rgb(c, r * shade, g * shade, b * shade);
        cairo_new_sub_path(c);
        cairo_arc(c, px, py, size, 0, 2 * QT_PI);
        if (q.w < 0) { /* the other hemisphere: hollow */
            cairo_set_line_width(c, 0.8);
            cairo_stroke(c);
        } else {
            cairo_fill(c);
        }
        cairo_set_source_rgb(c, r, g, b);
        cairo_arc(c, vx + vr * q.w, vy - vr * q.z, 1.8, 0, 2 * QT_PI);
        cairo_fill(c);
        /* qx as the third coordinate of that view: a short tick */
        cairo_set_line_width(c, 0.6);
        cairo_move_to(c, vx + vr * q.w, vy - vr * q.z), cairo_rel_line_to(c, 6 * q.x, -6 * q.x);
        cairo_stroke(c);
    }
    if (!have_model) {
        const char *nm[2] = {"start", "end"};
        const double col[2][3] = {{0.1, 0.3, 0.9}, {1.0, 0.1, 0.0}};
        legend(c, 40, 470, nm, col, 2);
        cairo_set_source_rgb(c, 0, 0, 0);
        text(c, 40, 520, 13, "colour: time; hollow: the w < 0 hemisphere", 0);
    } else {
        const char *nm[3] = {"inside the model", "outside", "model region (random)"};
        const double col[3][3] = {{0.1, 0.6, 0.2}, {0.85, 0.1, 0.1}, {0.6, 0.6, 0.6}};
        legend(c, 40, 470, nm, col, 3);
    }

    /* components and Euler angles against time */
    const double sx = 100, sy = 600, sw = 520, sh = 300;
    series_frame(c, sx, sy, sw, sh, t0, t1, -1, 1, "quaternion components", "component");
    const double ccol[4][3] = {{0, 0, 0}, {0.85, 0.1, 0.1}, {0.1, 0.6, 0.1}, {0.1, 0.2, 0.9}};
    for (int k = 0; k < 4; k++) {
        cairo_set_source_rgb(c, ccol[k][0], ccol[k][1], ccol[k][2]);
        cairo_set_line_width(c, 1.4);
        for (size_t i = 0; i < p.n; i += step) {
            double v = k == 0 ? p.q[i].w : k == 1 ? p.q[i].x : k == 2 ? p.q[i].y : p.q[i].z;
            double x = sx + sw * (p.t[i] - t0) / (t1 - t0), y = sy + sh * (1 - (v + 1) / 2);
            if (i == 0) cairo_move_to(c, x, y);
            else cairo_line_to(c, x, y);
        }
        cairo_stroke(c);
    }
    const char *cn[4] = {"qw", "qx", "qy", "qz"};
    legend(c, sx + sw + 8, sy + 10, cn, ccol, 4);
    const double ex = 810, ew = 480;
    series_frame(c, ex, sy, ew, sh, t0, t1, -180, 180, "Euler angles (intrinsic ZYX)", "degrees");
    qt_euler_seq_t seq;
    qt_euler_seq_parse("ZYX", &seq);
    for (int k = 0; k < 3; k++) {
        cairo_set_source_rgb(c, ccol[k + 1][0], ccol[k + 1][1], ccol[k + 1][2]);
        cairo_set_line_width(c, 1.2);
        double prev = 0;
        for (size_t i = 0; i < p.n; i += step) {
            double e[3];
            qt_quatd_to_euler(p.q[i], seq, e);
            double v = e[k] * 180 / QT_PI, x = ex + ew * (p.t[i] - t0) / (t1 - t0), y = sy + sh * (1 - (v + 180) / 360);
            if (i == 0 || fabs(v - prev) > 180) cairo_move_to(c, x, y); /* no line across a wrap */
            else cairo_line_to(c, x, y);
            prev = v;
        }
        cairo_stroke(c);
    }
    const char *en[3] = {"yaw z", "pitch y", "roll x"};
    legend(c, ex + ew + 8, sy + 10, en, &ccol[1], 3);

    int wrc = 0;
    cairo_destroy(c);
    if (!strcmp(ext, ".png")) wrc = cairo_surface_write_to_png(surf, out) != CAIRO_STATUS_SUCCESS;
    cairo_surface_finish(surf);
    if (cairo_surface_status(surf) != CAIRO_STATUS_SUCCESS) wrc = 1;
    cairo_surface_destroy(surf);
    host_poses_free(&p);
    if (wrc) {
        fprintf(stderr, "qtrack plot: cannot write %s\n", out);
        return 1;
    }
    printf("%s\n", out);
    return 0;
}
