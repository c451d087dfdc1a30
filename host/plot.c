/* qtrack plot: the course notes' quaternion pictures of a log or a simulation, with cairo.
 *   top left   the path of the vector part (x, y, z) inside the unit ball, in an oblique
 *              projection with depth cues (nearer is larger and darker), coloured by time;
 *              samples with w < 0 (the other hemisphere) drawn hollow
 *   top right  the (q0, qx, qz) view of the same path
 *   bottom     the components against time, and the Euler angles (intrinsic ZYX) with the
 *              limit margin when the log has one
 * With --model, samples outside are drawn yellow (Okabe & Ito's colour-blind safe palette:
 * one colour, one meaning, in every panel), and the model's region is shaded in both views. --primitives FILE lists what
 * was drawn (ticks, markers, arrows, colours and their meanings) for tests to read. */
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
    "usage: qtrack plot LOG.csv [--model MODEL.qvol] [--columns qw,qx,qy,qz] [--raw] [--euler SEQ]\n"
    "                   [--view AZ,EL] [--components A,T,U] [--panel P] [--size WxH] [--font-scale F]\n"
    "                   [--gimbal-surface SWEEP] [--tube CURVE.csv] [--primitives FILE] -o FILE.png|svg|pdf\n"
    "\n"
    "Draws the quaternion pictures of the course notes from t,qw,qx,qy,qz (a qtrack stream log,\n"
    "a qtrack sim output, a fuse result): the vector part's path in the unit ball (depth cues,\n"
    "coloured by time with a colour bar, the w < 0 hemisphere hollow, start, end, q0 and -q0\n"
    "marked, the w = 0 crossings ringed, arrows along the path), the (q0, qx, qz) view, the\n"
    "components and the Euler angles against time (ticks at round values). Colours are Okabe &\n"
    "Ito's colour-blind-safe set, one meaning each.\n"
    "  --model M      samples outside the model yellow, and the model's region shaded (its\n"
    "                 outline darker) in both views\n"
    "  --raw          the samples as given; by default each is put in its predecessor's\n"
    "                 hemisphere (the caption says how many were flipped)\n"
    "  --euler SEQ    the Euler sequence of the angle panel, intrinsic, e.g. ZYX (default; XYZ for\n"
    "                 a log with the gimbal scenario's theta_deg, phi_deg, psi_deg), XYZ, ZXZ\n"
    "  --view AZ,EL   the ball's viewing direction, degrees (default 35,20)\n"
    "  --components A,T,U  the second view's three components: across, as the tick, up\n"
    "                 (default q0,qx,qz; any three of q0, qx, qy, qz)\n"
    "  --panel P      one panel only: ball, view, components or euler (default all)\n"
    "  --size WxH     the output's size in pixels (PNG) or points (SVG, PDF); default 1400x1000,\n"
    "                 a panel its part of it\n"
    "  --font-scale F text larger or smaller (0.2..5, default 1)\n"
    "  --gimbal-surface SWEEP  behind the path, the surfaces R(theta,x) R(phi,y) R(psi,z),\n"
    "                 theta and psi within +-SWEEP deg, at phi = 0, 30, 60, 80 and 90 deg, where\n"
    "                 the surface collapses to a curve (gimbal lock; qtrack sim gimbal: 60)\n"
    "  --tube CURVE.csv  LOG.csv holds frames of the curve in CURVE.csv (qtrack frame's input and\n"
    "                 output): the second view shows the curve as a ribbon along each frame's y\n"
    "                 axis, striped so that its twist shows, beside the frames' path in the ball\n"
    "  --primitives F list what was drawn, a line each (for tests)\n";

/* Okabe & Ito (2008), the colour-blind-safe set; each colour has one meaning in every panel */
static const double OI_BLACK[3] = {0, 0, 0}, OI_ORANGE[3] = {0.902, 0.624, 0}, OI_SKY[3] = {0.337, 0.706, 0.914},
                    OI_GREEN[3] = {0, 0.620, 0.451}, OI_YELLOW[3] = {0.941, 0.894, 0.259},
                    OI_BLUE[3] = {0, 0.447, 0.698}, OI_VERMILLION[3] = {0.835, 0.369, 0},
                    OI_PURPLE[3] = {0.800, 0.475, 0.655};

static FILE *prim; /* --primitives: what was drawn, a line each */

static void prim_colour(const double c[3], const char *meaning)
{
    if (prim) fprintf(prim, "colour %.3f,%.3f,%.3f %s\n", c[0], c[1], c[2], meaning);
}

/* time colour: viridis, sampled (perceptually even, readable without red/green) */
static void hue(double u, double *r, double *g, double *b)
{
    static const double v[9][3] = {{0.267, 0.005, 0.329}, {0.283, 0.141, 0.458}, {0.254, 0.265, 0.530},
                                   {0.207, 0.372, 0.553}, {0.164, 0.471, 0.558}, {0.128, 0.567, 0.551},
                                   {0.135, 0.659, 0.518}, {0.478, 0.821, 0.318}, {0.993, 0.906, 0.144}};
    u = u < 0 ? 0 : u > 1 ? 1 : u;
    double x = u * 8;
    int i = (int)x;
    if (i > 7) i = 7;
    double f = x - i;
    *r = v[i][0] + f * (v[i + 1][0] - v[i][0]), *g = v[i][1] + f * (v[i + 1][1] - v[i][1]);
    *b = v[i][2] + f * (v[i + 1][2] - v[i][2]);
}

/* Path thinning to the figure's resolution: a point is drawn only when it is at least min
 * pixels from the last one drawn (a 12k-row log no longer makes a 5.7 MB SVG). */
typedef struct {
    double x, y;
    int have;
} thin_t;
static int thin_keep(thin_t *t, double x, double y, double min)
{
    if (t->have && fabs(x - t->x) < min && fabs(y - t->y) < min) return 0;
    t->x = x, t->y = y, t->have = 1;
    return 1;
}

/* Round tick steps (1, 2 or 5 times a power of ten) for [lo, hi], about n of them; the
 * number of ticks, their values in v, the decimals their labels need in *dec. */
static int nice_ticks(double lo, double hi, int n, double *v, int max, int *dec)
{
    double span = hi > lo ? hi - lo : 1, raw = span / n, p = pow(10, floor(log10(raw))), step = p;
    if (raw > 5 * p) step = 10 * p;
    else if (raw > 2 * p) step = 5 * p;
    else if (raw > p) step = 2 * p;
    *dec = step >= 1 ? 0 : (int)ceil(-log10(step) - 1e-9);
    int k = 0;
    for (double x = ceil(lo / step - 1e-9) * step; x <= hi + step * 1e-9 && k < max; x += step)
        v[k++] = fabs(x) < step * 1e-9 ? 0 : x;
    return k;
}

/* --view, --font-scale, --components: how the figure is drawn */
static double view_az = 35, view_el = 20, font_scale = 1;
static int vcomp[3] = {0, 1, 3}; /* the second view: across, the tick, up (0 w, 1 x, 2 y, 3 z) */
static const char *comp_name[4] = {"q0", "qx", "qy", "qz"};
static double comp(qt_quatd_t q, int i) { return i == 0 ? q.w : i == 1 ? q.x : i == 2 ? q.y : q.z; }

/* SVG: text as text. cairo's SVG surface writes glyph outlines, which no one can select,
 * search or restyle; for .svg the labels are collected here and written as <text> elements
 * into the file after cairo has finished it. */
typedef struct {
    double x, y, size, angle; /* device units, degrees */
    double rgb[3];
    int center;
    char s[200];
} svg_text_t;
static svg_text_t *svgt;
static size_t svgt_n, svgt_cap;
static int svg_mode;
static double svg_w, svg_h;

static void svg_add(cairo_t *c, double x, double y, double size, const char *s, int center, double angle)
{
    double dx = x, dy = y, sx = size, sy = 0;
    cairo_user_to_device(c, &dx, &dy);
    cairo_user_to_device_distance(c, &sx, &sy);
    if (dx < -50 || dy < 0 || dx > svg_w + 50 || dy > svg_h + 20) return; /* another panel's */
    if (svgt_n == svgt_cap) {
        size_t cap = svgt_cap ? 2 * svgt_cap : 64;
        void *q = realloc(svgt, cap * sizeof *svgt);
        if (!q) return;
        svgt = q, svgt_cap = cap;
    }
    svg_text_t *t = &svgt[svgt_n++];
    double a = 1;
    t->x = dx, t->y = dy, t->size = hypot(sx, sy), t->angle = angle, t->center = center;
    if (cairo_pattern_get_rgba(cairo_get_source(c), &t->rgb[0], &t->rgb[1], &t->rgb[2], &a) != CAIRO_STATUS_SUCCESS)
        t->rgb[0] = t->rgb[1] = t->rgb[2] = 0;
    snprintf(t->s, sizeof t->s, "%s", s);
}

/* the collected labels into the finished SVG, before its closing tag: 0, or -1 */
static int svg_inject(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f) return -1;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *buf = n > 0 ? malloc((size_t)n + 1) : NULL;
    if (!buf || fread(buf, 1, (size_t)n, f) != (size_t)n) return fclose(f), free(buf), -1;
    fclose(f);
    buf[n] = '\0';
    char *end = strstr(buf, "</svg>");
    if (!end) return free(buf), -1;
    if (!(f = fopen(path, "wb"))) return free(buf), -1;
    fwrite(buf, 1, (size_t)(end - buf), f);
    fputs("<g font-family=\"DejaVu Sans, Bitstream Vera Sans, sans-serif\">\n", f);
    for (size_t i = 0; i < svgt_n; i++) {
        const svg_text_t *t = &svgt[i];
        fprintf(f, "<text x=\"%.1f\" y=\"%.1f\" font-size=\"%.1f\" fill=\"rgb(%d,%d,%d)\"%s", t->x, t->y, t->size,
                (int)(t->rgb[0] * 255 + 0.5), (int)(t->rgb[1] * 255 + 0.5), (int)(t->rgb[2] * 255 + 0.5),
                t->center ? " text-anchor=\"middle\"" : "");
        if (t->angle != 0) fprintf(f, " transform=\"rotate(%.0f %.1f %.1f)\"", t->angle, t->x, t->y);
        fputc('>', f);
        for (const char *q = t->s; *q; q++)
            if (*q == '&') fputs("&amp;", f);
            else if (*q == '<') fputs("&lt;", f);
            else if (*q == '>') fputs("&gt;", f);
            else fputc(*q, f);
        fputs("</text>\n", f);
    }
    fputs("</g>\n", f);
    fputs(end, f);
    free(buf);
    return fclose(f) == 0 ? 0 : -1;
}

static void text(cairo_t *c, double x, double y, double size, const char *s, int center)
{
    if (svg_mode) {
        svg_add(c, x, y, size * font_scale, s, center, 0);
        return;
    }
    cairo_new_path(c);
    cairo_set_font_size(c, size * font_scale);
    cairo_text_extents_t e;
    cairo_text_extents(c, s, &e);
    cairo_move_to(c, center ? x - e.width / 2 : x, y);
    cairo_show_text(c, s);
    cairo_new_path(c);
}

/* oblique projection of the ball: azimuth 35 deg, elevation 20 deg (--view); returns depth (+near) */
static double project(double x, double y, double z, double cx, double cy, double r, double *px, double *py)
{
    const double az = view_az * QT_PI / 180, el = view_el * QT_PI / 180;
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
    if (svg_mode) {
        svg_add(c, x - 52, y + h / 2, 15 * font_scale, ylabel, 1, -90);
    } else {
        cairo_save(c);
        cairo_move_to(c, x - 52, y + h / 2);
        cairo_rotate(c, -QT_PI / 2);
        cairo_set_font_size(c, 15 * font_scale);
        cairo_text_extents_t e;
        cairo_text_extents(c, ylabel, &e);
        cairo_rel_move_to(c, -e.width / 2, 0);
        cairo_show_text(c, ylabel);
        cairo_restore(c);
    }
    char b[32];
    double tv[24];
    int dec, nt = nice_ticks(t0, t1, 6, tv, 24, &dec);
    for (int k = 0; k < nt; k++) {
        double xv = x + w * (tv[k] - t0) / (t1 > t0 ? t1 - t0 : 1);
        snprintf(b, sizeof b, "%.*f", dec, tv[k]);
        text(c, xv, y + h + 18, 13, b, 1);
        cairo_move_to(c, xv, y + h), cairo_line_to(c, xv, y + h + 5);
        cairo_stroke(c);
        if (prim) fprintf(prim, "tick time %s\n", b);
    }
    if (hi - lo == 360) { /* angles: the quarter turns */
        nt = 5, dec = 0;
        for (int k = 0; k < 5; k++) tv[k] = lo + 90 * k;
    } else {
        nt = nice_ticks(lo, hi, 4, tv, 24, &dec);
    }
    for (int k = 0; k < nt; k++) {
        double yv = y + h - h * (tv[k] - lo) / (hi - lo);
        snprintf(b, sizeof b, "%.*f", dec, tv[k]);
        cairo_text_extents_t te;
        cairo_set_font_size(c, 13 * font_scale);
        cairo_text_extents(c, b, &te);
        text(c, x - 8 - te.width, yv + 4, 13, b, 0);
        cairo_set_source_rgba(c, 0, 0, 0, 0.12);
        cairo_move_to(c, x, yv), cairo_line_to(c, x + w, yv);
        cairo_stroke(c);
        cairo_set_source_rgb(c, 0, 0, 0);
        if (prim) fprintf(prim, "tick %s %s\n", ylabel, b);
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
    const char *cols_s = NULL, *pos[1], *comps_s = NULL, *panel_s = NULL, *size_s = NULL;
    int np = 0;
    const host_opt_t opts[] = {HOST_STR("--output", "-o", &o->out), HOST_STR("--model", NULL, &o->model),
                               HOST_STR("--columns", NULL, &cols_s), HOST_FLAG("--raw", NULL, &o->raw),
                               HOST_STR("--euler", NULL, &o->euler), HOST_STR("--primitives", NULL, &o->primitives),
                               HOST_LIST("--view", o->view, 2, 2, &o->view_set), HOST_STR("--components", NULL, &comps_s),
                               HOST_STR("--panel", NULL, &panel_s), HOST_STR("--size", NULL, &size_s),
                               HOST_NUM_GT("--font-scale", &o->font_scale, 0.2, 5),
                               HOST_NUM_GT("--gimbal-surface", &o->gimbal, 0, 90), HOST_STR("--tube", NULL, &o->tube),
                               HOST_OPT_END};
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
    if (o->view_set && !(o->view[1] >= -90 && o->view[1] <= 90 && fabs(o->view[0]) <= 360)) {
        fprintf(stderr, "qtrack plot: --view AZ,EL: azimuth within +-360 deg, elevation within +-90\n");
        return 2;
    }
    if (comps_s) { /* three of q0 (or qw), qx, qy, qz: across, the tick, up */
        char buf[64];
        snprintf(buf, sizeof buf, "%s", comps_s);
        int n = 0, seen = 0;
        for (char *t = strtok(buf, ","); t; t = strtok(NULL, ","), n++) {
            int k = !strcmp(t, "q0") || !strcmp(t, "qw") ? 0 : !strcmp(t, "qx") ? 1 : !strcmp(t, "qy") ? 2 : !strcmp(t, "qz") ? 3 : -1;
            if (k < 0 || n >= 3 || (seen >> k & 1)) n = 9;
            else o->comps[n] = k, seen |= 1 << k;
        }
        if (n != 3) {
            fprintf(stderr, "qtrack plot: --components %s: three different of q0, qx, qy, qz (across, tick, up)\n", comps_s);
            return 2;
        }
        o->comps_set = 1;
    }
    if (panel_s) {
        static const char *names[5] = {"all", "ball", "view", "components", "euler"};
        o->panel = -1;
        for (int k = 0; k < 5; k++)
            if (!strcmp(panel_s, names[k])) o->panel = k;
        if (o->panel < 0) {
            fprintf(stderr, "qtrack plot: --panel %s: all, ball, view, components or euler\n", panel_s);
            return 2;
        }
    }
    if (size_s) {
        char *e;
        long w = strtol(size_s, &e, 10), h = *e == 'x' ? strtol(e + 1, &e, 10) : 0;
        if (*e || w < 100 || h < 100 || w > 10000 || h > 10000) {
            fprintf(stderr, "qtrack plot: --size %s: WxH in pixels (points for SVG and PDF), 100..10000 each\n", size_s);
            return 2;
        }
        o->width = (double)w, o->height = (double)h;
    }
    qt_euler_seq_t seq;
    if (o->euler && qt_euler_seq_parse(o->euler, &seq)) {
        fprintf(stderr, "qtrack plot: --euler %s: three axes such as ZYX, XYZ or ZXZ\n", o->euler);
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
    const char *ins[3] = {o.in, o.model, o.tube};
    if (host_out_check(o.out, ins, 3, "qtrack plot")) return 2;
    return host_plot_run(&o);
}

/* --tube: the framed curve beside its frames' quaternion path (the notes' part II): the
 * curve of CURVE.csv (t,x,y,z, the rows of the frames' file) in the same oblique view as the
 * ball, fitted to the panel, with a ribbon along the frames' y axis, shaded by how it faces
 * the viewer and striped across every few samples so that its twist shows. */
typedef struct {
    double depth, x[4], y[4], shade;
    int stripe;
} quad_t;
static int quad_cmp(const void *a, const void *b)
{
    double d = ((const quad_t *)a)->depth - ((const quad_t *)b)->depth;
    return d < 0 ? -1 : d > 0;
}

static int draw_tube(cairo_t *c, const char *path, const host_poses_t *p, double cx, double cy, double r)
{
    host_csv_t f;
    if (host_csv_open(&f, path)) {
        fprintf(stderr, "qtrack plot: --tube %s: %s\n", path, f.err);
        return 2;
    }
    int col[3] = {host_csv_col(&f, "x"), host_csv_col(&f, "y"), host_csv_col(&f, "z")}, rc = 0;
    if (col[0] < 0 || col[1] < 0 || col[2] < 0) rc = host_csv_fail(&f, -1, "need columns x,y,z");
    double (*pt)[3] = malloc((p->n + 1) * sizeof *pt);
    size_t n = 0;
    while (rc == 0 && pt && (rc = host_csv_next(&f)) == 1) {
        rc = 0;
        for (int i = 0; i < 3 && rc == 0; i++) rc = host_csv_num(&f, col[i], &pt[n][i], 0);
        if (rc == 0 && ++n > p->n) rc = host_csv_fail(&f, -1, "more rows than the frames' file");
    }
    if (rc < 0 || !pt || n != p->n) {
        fprintf(stderr, "qtrack plot: --tube %s: %s\n", path,
                !pt ? "out of memory" : rc < 0 ? f.err : "not as many rows as the frames' file (qtrack frame's input)");
        host_csv_close(&f), free(pt);
        return 2;
    }
    host_csv_close(&f);
    double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300}, mid[3], rad = 0;
    for (size_t i = 0; i < n; i++)
        for (int k = 0; k < 3; k++) lo[k] = fmin(lo[k], pt[i][k]), hi[k] = fmax(hi[k], pt[i][k]);
    for (int k = 0; k < 3; k++) mid[k] = (lo[k] + hi[k]) / 2;
    for (size_t i = 0; i < n; i++)
        rad = fmax(rad, sqrt(pow(pt[i][0] - mid[0], 2) + pow(pt[i][1] - mid[1], 2) + pow(pt[i][2] - mid[2], 2)));
    if (!(rad > 0)) rad = 1;
    double width = 0.09 * rad; /* the ribbon's half width */
    size_t step = n > 400 ? n / 400 : 1, nq = 0;
    quad_t *qd = malloc((n / step + 2) * sizeof *qd);
    if (!qd) return free(pt), 1;
    const double az = view_az * QT_PI / 180, el = view_el * QT_PI / 180;
    qt_vec3d_t view = qt_vec3d_make(sin(az) * cos(el), -cos(az) * cos(el), sin(el)); /* toward the viewer */
    double ex[2][2], prevd = 0;
    int have = 0;
    for (size_t i = 0; i < n; i += step) {
        qt_quatd_t q = p->q[i];
        qt_vec3d_t yv = qt_quatd_rotate(q, qt_vec3d_make(0, 1, 0)), zv = qt_quatd_rotate(q, qt_vec3d_make(0, 0, 1));
        double e[2][2], d = 0;
        for (int sd = 0; sd < 2; sd++) {
            double sgn = sd ? 1 : -1, u[3] = {pt[i][0] - mid[0] + sgn * width * yv.x, pt[i][1] - mid[1] + sgn * width * yv.y,
                                              pt[i][2] - mid[2] + sgn * width * yv.z};
            d += project(u[0] / rad * 0.85, u[1] / rad * 0.85, u[2] / rad * 0.85, cx, cy, r, &e[sd][0], &e[sd][1]) / 2;
        }
        if (have) {
            quad_t *o = &qd[nq++];
            o->x[0] = ex[0][0], o->y[0] = ex[0][1], o->x[1] = ex[1][0], o->y[1] = ex[1][1];
            o->x[2] = e[1][0], o->y[2] = e[1][1], o->x[3] = e[0][0], o->y[3] = e[0][1];
            o->depth = (d + prevd) / 2, o->stripe = (int)((i / step) % 8 == 0);
            double facing = fabs(zv.x * view.x + zv.y * view.y + zv.z * view.z);
            o->shade = 0.45 + 0.5 * facing;
        }
        memcpy(ex, e, sizeof e), prevd = d, have = 1;
    }
    qsort(qd, nq, sizeof *qd, quad_cmp); /* far ones first */
    long stripes = 0;
    for (size_t k = 0; k < nq; k++) {
        const quad_t *o = &qd[k];
        double g = o->stripe ? 0.15 : o->shade;
        stripes += o->stripe;
        cairo_set_source_rgb(c, g * OI_SKY[0], g * OI_SKY[1], g * OI_SKY[2]);
        cairo_move_to(c, o->x[0], o->y[0]);
        for (int j = 1; j < 4; j++) cairo_line_to(c, o->x[j], o->y[j]);
        cairo_close_path(c);
        cairo_fill_preserve(c);
        cairo_set_line_width(c, 0.4);
        cairo_stroke(c);
    }
    if (prim) fprintf(prim, "tube quads %zu stripes %ld\n", nq, stripes);
    prim_colour(OI_SKY, "the framed ribbon");
    free(qd), free(pt);
    return 0;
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
    size_t flipped = po->raw ? 0 : host_hemi_chain(p.q, p.n, NULL);
    size_t crossings = 0;
    for (size_t i = 1; i < p.n; i++) crossings += (p.q[i].w < 0) != (p.q[i - 1].w < 0);
    if (po->primitives && !(prim = fopen(po->primitives, "w"))) {
        fprintf(stderr, "qtrack plot: --primitives %s: cannot write\n", po->primitives);
        host_poses_free(&p);
        return 1;
    }
    qt_euler_seq_t seq;
    const char *seqname = po->euler ? po->euler : "ZYX";
    if (!po->euler) { /* a log that carries its own angles (the gimbal scenario's R(theta,x) R(phi,y)
                       * R(psi,z): intrinsic XYZ) is drawn in its own sequence */
        host_csv_t hc;
        if (host_csv_open(&hc, in) == 0) {
            if (host_csv_col(&hc, "theta_deg") >= 0 && host_csv_col(&hc, "phi_deg") >= 0 && host_csv_col(&hc, "psi_deg") >= 0)
                seqname = "XYZ";
            host_csv_close(&hc);
        }
    }
    (void)qt_euler_seq_parse(seqname, &seq);
    /* the figure is laid out on W x H; a panel is its quarter, scaled to --size */
    static const double panels[5][4] = {{0, 0, W, H}, {0, 40, W / 2.0, 530}, {W / 2.0, 40, W / 2.0, 530},
                                        {0, 545, W / 2.0, 410}, {W / 2.0, 545, W / 2.0, 410}};
    const double *pr = panels[po->panel];
    double ow = po->width > 0 ? po->width : pr[2], oh = po->height > 0 ? po->height : pr[3];
    view_az = po->view_set ? po->view[0] : 35, view_el = po->view_set ? po->view[1] : 20;
    font_scale = po->font_scale > 0 ? po->font_scale : 1;
    for (int k = 0; k < 3; k++) vcomp[k] = po->comps_set ? po->comps[k] : (int[]){0, 1, 3}[k];
    cairo_surface_t *surf = !strcmp(ext, ".png")   ? cairo_image_surface_create(CAIRO_FORMAT_RGB24, (int)ow, (int)oh)
                            : !strcmp(ext, ".svg") ? cairo_svg_surface_create(out, ow, oh)
                                                   : cairo_pdf_surface_create(out, ow, oh);
    cairo_t *c = cairo_create(surf);
    svg_mode = !strcmp(ext, ".svg"), svgt_n = 0, svg_w = ow, svg_h = oh;
    cairo_set_source_rgb(c, 1, 1, 1);
    cairo_paint(c);
    cairo_scale(c, ow / pr[2], oh / pr[3]);
    cairo_translate(c, -pr[0], -pr[1]);
    cairo_rectangle(c, pr[0], pr[1], pr[2], pr[3]);
    cairo_clip(c); /* nothing of the next panel */
    if (prim) fprintf(prim, "figure %.0f %.0f panel %d\n", ow, oh, po->panel);
    cairo_select_font_face(c, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
    double t0 = p.t[0], t1 = p.t[p.n - 1];
    char title[200];
    snprintf(title, sizeof title, "%s: %zu orientations over %.1f s", in, p.n, t1 - t0);
    cairo_set_source_rgb(c, 0, 0, 0);
    if (!po->panel) text(c, W / 2.0, 30, 22, title, 1); /* a single panel has its own title only */
    char cap[200];
    if (po->raw) snprintf(cap, sizeof cap, "samples as given (--raw): %zu crossings of w = 0", crossings);
    else snprintf(cap, sizeof cap, "hemisphere-continuous: %zu of %zu samples flipped into their predecessor's hemisphere "
                  "(--raw draws them as given); %zu crossings of w = 0", flipped, p.n, crossings);
    if (!po->panel) text(c, W / 2.0, H - 22, 14, cap, 1);
    if (prim) fprintf(prim, "caption %s\n", cap);

    /* the model's region: accepted random rotations, faint */
    const double bx = 330, by = 290, br = 200, vx = 1020, vy = 290, vr = 200;
    const char *lab3[3] = {"qx", "qy", "qz"}, *labv[3] = {comp_name[vcomp[0]], "", comp_name[vcomp[2]]};
    ball_frame(c, bx, by, br, "vector part (qx, qy, qz) in the unit ball", lab3, 1);
    char vt[96];
    snprintf(vt, sizeof vt, "the (%s, %s, %s) view: %s across, %s up", comp_name[vcomp[0]], comp_name[vcomp[1]],
             comp_name[vcomp[2]], comp_name[vcomp[0]], comp_name[vcomp[2]]);
    if (po->tube) {
        cairo_set_source_rgb(c, 0, 0, 0);
        text(c, vx, vy - vr - 28, 20, "the framed curve: a ribbon along each frame's y axis", 1);
        text(c, vx, vy + vr + 30, 13, "striped every 8th sample: the ribbon's twist is the frames'", 1);
        int trc = draw_tube(c, po->tube, &p, vx, vy, vr);
        if (trc) {
            cairo_destroy(c), cairo_surface_destroy(surf), host_poses_free(&p);
            if (prim) fclose(prim), prim = NULL;
            return trc;
        }
    } else {
        ball_frame(c, vx, vy, vr, vt, labv, 0);
    }
    qt_quatd_t mean = qt_quatd_make(0, 0, 0, 0);
    for (size_t i = 0; i < p.n; i++) mean = qt_quatd_make(mean.w + p.q[i].w, mean.x + p.q[i].x, mean.y + p.q[i].y, mean.z + p.q[i].z);
    if (have_model) {
        /* the model's region in both views: 60000 random rotations checked, the accepted
         * ones' projections rasterized on a 5 px grid and closed (dilated, then eroded: the
         * sampling's holes filled); the occupied cells shaded, and those beside an empty one
         * (the region's outline as seen) drawn darker */
        enum { G = 80 };
        static unsigned char occ[2][G][G], tmpg[G][G];
        memset(occ, 0, sizeof occ);
        uint64_t rng = 3;
        for (int k = 0; k < 60000; k++) {
            qt_quatd_t q = qt_rng_rotation(&rng);
            if (!qt_qvol_check(&m, qt_quat_make((float)q.w, (float)q.x, (float)q.y, (float)q.z), NULL)) continue;
            q = qt_quatd_hemi(q, mean); /* the data's hemisphere, so that the two overlay */
            double px, py;
            project(q.x, q.y, q.z, 0, 0, 1, &px, &py);
            double ux = comp(q, vcomp[0]), uy = -comp(q, vcomp[2]);
            int i0 = (int)((px + 1) / 2 * G), j0 = (int)((py + 1) / 2 * G), i1 = (int)((ux + 1) / 2 * G), j1 = (int)((uy + 1) / 2 * G);
            if (i0 >= 0 && i0 < G && j0 >= 0 && j0 < G) occ[0][j0][i0] = 1;
            if (i1 >= 0 && i1 < G && j1 >= 0 && j1 < G) occ[1][j1][i1] = 1;
        }
        for (int v = 0; v < 2; v++)
            for (int op = 0; op < 2; op++) { /* 0 dilate, 1 erode, over the 3 x 3 neighbourhood */
                for (int j = 0; j < G; j++)
                    for (int i = 0; i < G; i++) {
                        int any = 0, all = 1;
                        for (int dj = -1; dj <= 1; dj++)
                            for (int di = -1; di <= 1; di++) {
                                int jj = j + dj, ii = i + di, o = jj >= 0 && jj < G && ii >= 0 && ii < G && occ[v][jj][ii];
                                any |= o, all &= o;
                            }
                        tmpg[j][i] = (unsigned char)(op ? all : any);
                    }
                memcpy(occ[v], tmpg, sizeof tmpg);
            }
        long cells = 0, edge = 0;
        for (int v = 0; v < 2; v++) {
            double cx = v ? vx : bx, cy = v ? vy : by, r = v ? vr : br, cs = 2 * r / G;
            for (int pass = 0; pass < 2; pass++) {
                cairo_set_source_rgba(c, 0.45, 0.45, 0.45, pass ? 0.55 : 0.18);
                for (int j = 0; j < G; j++)
                    for (int i = 0; i < G; i++) {
                        if (!occ[v][j][i]) continue;
                        int border = i == 0 || j == 0 || i == G - 1 || j == G - 1 || !occ[v][j][i - 1] ||
                                     !occ[v][j][i + 1] || !occ[v][j - 1][i] || !occ[v][j + 1][i];
                        if (pass && !border) continue;
                        cairo_rectangle(c, cx - r + i * cs, cy - r + j * cs, cs + 0.2, cs + 0.2);
                        if (!pass) cells++;
                        else edge++;
                    }
                cairo_fill(c);
            }
        }
        if (prim) fprintf(prim, "region cells %ld outline %ld\n", cells, edge);
    }
    /* the paths */
    /* --gimbal-surface: the notes' gimbal-lock figure behind the path: q(theta, psi) =
     * R(theta, x) R(phi, y) R(psi, z) over theta, psi in +-sweep at fixed phi, a mesh for each
     * phi, grey from light to dark as phi grows; at phi = 90 deg the surface collapses onto a
     * curve (only theta - psi matters there): the lock, drawn thick */
    if (po->gimbal > 0) {
        static const double phis[5] = {0, 30, 60, 80, 90};
        double sw = po->gimbal * QT_PI / 180;
        for (int f = 0; f < 5; f++) {
            double g = 0.82 - 0.16 * f, phi = phis[f] * QT_PI / 180;
            cairo_set_source_rgb(c, g, g, g);
            cairo_set_line_width(c, f == 4 ? 3.0 : 0.7);
            for (int dir = 0; dir < 2; dir++)
                for (int l = 0; l <= 6; l++) {
                    double fixed = -sw + 2 * sw * l / 6;
                    for (int k = 0; k <= 30; k++) {
                        double run = -sw + 2 * sw * k / 30, th = dir ? fixed : run, ps = dir ? run : fixed;
                        qt_quatd_t q = qt_quatd_mul(qt_quatd_mul(qt_quatd_from_axis_angle(qt_vec3d_make(1, 0, 0), th),
                                                                 qt_quatd_from_axis_angle(qt_vec3d_make(0, 1, 0), phi)),
                                                    qt_quatd_from_axis_angle(qt_vec3d_make(0, 0, 1), ps));
                        if (q.w < 0) q = qt_quatd_neg(q);
                        double px, py;
                        project(q.x, q.y, q.z, bx, by, br, &px, &py);
                        if (k) cairo_line_to(c, px, py);
                        else cairo_move_to(c, px, py);
                    }
                    cairo_stroke(c);
                }
            /* labelled at the corner theta = psi = +sweep: apart for each phi */
            qt_quatd_t qc = qt_quatd_mul(qt_quatd_mul(qt_quatd_from_axis_angle(qt_vec3d_make(1, 0, 0), sw),
                                                      qt_quatd_from_axis_angle(qt_vec3d_make(0, 1, 0), phi)),
                                         qt_quatd_from_axis_angle(qt_vec3d_make(0, 0, 1), -sw));
            if (qc.w < 0) qc = qt_quatd_neg(qc);
            double px, py;
            project(qc.x, qc.y, qc.z, bx, by, br, &px, &py);
            char lb[48];
            snprintf(lb, sizeof lb, f == 4 ? "phi = 90: gimbal lock" : "phi = %.0f", phis[f]);
            cairo_set_source_rgb(c, 0.25, 0.25, 0.25);
            text(c, px + 8, py - 6, 12, lb, 0);
            if (prim) fprintf(prim, "surface phi %.0f%s\n", phis[f], f == 4 ? " lock" : "");
        }
        double gl[3] = {0.5, 0.5, 0.5};
        prim_colour(gl, "gimbal surfaces (grey, darker as phi grows)");
    }
    /* the paths: the dots thinned to the figure's resolution and drawn in runs of one colour
     * (time in 48 steps, depth in 3), each run one path: a 12k-row log makes a small SVG */
    for (int panel = 0; panel < (po->tube ? 1 : 2); panel++) {
        thin_t th = {0, 0, 0};
        int key = -1, hollow = 0;
        double kr = 0, kg = 0, kb = 0;
        for (size_t i = 0; i <= p.n; i++) {
            int k = -2, hemi = 0;
            double px = 0, py = 0, size = 1.8, r = 0, g = 0, b = 0, shade = 1;
            if (i < p.n) {
                qt_quatd_t q = p.q[i];
                double u = (p.t[i] - t0) / (t1 - t0 > 0 ? t1 - t0 : 1);
                int ub = (int)(u * 47.999), sb = 2;
                hue((ub + 0.5) / 48, &r, &g, &b);
                int outside = have_model && !qt_qvol_check(&m, qt_quat_make((float)q.w, (float)q.x, (float)q.y, (float)q.z), NULL);
                if (outside) r = OI_YELLOW[0], g = OI_YELLOW[1], b = OI_YELLOW[2], ub = 48;
                hemi = panel == 0 && q.w < 0;
                if (panel == 0) {
                    double depth = project(q.x, q.y, q.z, bx, by, br, &px, &py);
                    sb = (int)((depth + 1) / 2 * 2.999);
                    shade = 0.65 + 0.35 * (sb + 0.5) / 3, size = 1.6 + 1.4 * (sb + 0.5) / 3;
                } else {
                    px = vx + vr * comp(q, vcomp[0]), py = vy - vr * comp(q, vcomp[2]);
                }
                if (!thin_keep(&th, px, py, 1.2) && i + 1 < p.n) continue;
                k = (ub * 3 + sb) * 2 + hemi;
            }
            if (k != key && key != -1) { /* the run ends */
                cairo_set_source_rgb(c, kr, kg, kb);
                if (hollow) cairo_set_line_width(c, 0.8), cairo_stroke(c);
                else cairo_fill(c);
            }
            if (i == p.n) break;
            if (k != key) key = k, hollow = hemi, kr = r * shade, kg = g * shade, kb = b * shade, cairo_new_path(c);
            cairo_rectangle(c, px - size, py - size, 2 * size, 2 * size);
        }
        if (panel == 1) { /* qx as the third coordinate of that view: short ticks, one path */
            thin_t tq = {0, 0, 0};
            cairo_set_source_rgba(c, 0, 0, 0, 0.35);
            cairo_set_line_width(c, 0.6);
            for (size_t i = 0; i < p.n; i++) {
                double px = vx + vr * comp(p.q[i], vcomp[0]), py = vy - vr * comp(p.q[i], vcomp[2]), t3 = comp(p.q[i], vcomp[1]);
                if (!thin_keep(&tq, px, py, 3)) continue;
                cairo_move_to(c, px, py), cairo_rel_line_to(c, 6 * t3, -6 * t3);
            }
            cairo_stroke(c);
        }
    }
    /* the landmarks: q0 and -q0 (the start and its antipode: the belt's 360 deg ends there),
     * start and end, the w = 0 crossings, arrows along the path */
    {
        qt_quatd_t q0 = p.q[0], qe = p.q[p.n - 1];
        double px, py;
        cairo_set_source_rgb(c, 0, 0, 0);
        cairo_set_line_width(c, 2);
        project(q0.x, q0.y, q0.z, bx, by, br, &px, &py); /* start: a triangle */
        cairo_move_to(c, px, py - 9), cairo_line_to(c, px - 8, py + 6), cairo_line_to(c, px + 8, py + 6), cairo_close_path(c);
        cairo_stroke(c);
        text(c, px + 10, py - 8, 13, "start, q0", 0);
        if (prim) fprintf(prim, "marker start %.4f %.4f %.4f\nmarker q0 %.4f %.4f %.4f\n", q0.x, q0.y, q0.z, q0.x, q0.y, q0.z);
        project(-q0.x, -q0.y, -q0.z, bx, by, br, &px, &py); /* -q0: a ring with a cross */
        cairo_new_sub_path(c), cairo_arc(c, px, py, 7, 0, 2 * QT_PI), cairo_stroke(c);
        cairo_move_to(c, px - 5, py - 5), cairo_line_to(c, px + 5, py + 5), cairo_move_to(c, px + 5, py - 5),
            cairo_line_to(c, px - 5, py + 5), cairo_stroke(c);
        text(c, px + 10, py + 14, 13, "-q0", 0);
        if (prim) fprintf(prim, "marker -q0 %.4f %.4f %.4f\n", -q0.x, -q0.y, -q0.z);
        project(qe.x, qe.y, qe.z, bx, by, br, &px, &py); /* end: a square */
        cairo_rectangle(c, px - 6, py - 6, 12, 12), cairo_stroke(c);
        text(c, px + 10, py + 4, 13, "end", 0);
        if (prim) fprintf(prim, "marker end %.4f %.4f %.4f\n", qe.x, qe.y, qe.z);
        cairo_set_source_rgb(c, 0.45, 0.45, 0.45);
        cairo_set_line_width(c, 1.2);
        for (size_t i = 1; i < p.n; i++)
            if ((p.q[i].w < 0) != (p.q[i - 1].w < 0)) { /* w = 0: the ball's surface, a grey ring */
                project(p.q[i].x, p.q[i].y, p.q[i].z, bx, by, br, &px, &py);
                cairo_new_sub_path(c), cairo_arc(c, px, py, 6, 0, 2 * QT_PI), cairo_stroke(c);
                if (prim) fprintf(prim, "marker crossing %.4f %.4f %.4f\n", p.q[i].x, p.q[i].y, p.q[i].z);
            }
        /* arrows: every eighth of the path's length in the projection, pointing along it */
        double len = 0, next = 0, qx0 = 0, qy0 = 0;
        project(p.q[0].x, p.q[0].y, p.q[0].z, bx, by, br, &qx0, &qy0);
        double total = 0, ax = qx0, ay = qy0;
        for (size_t i = 1; i < p.n; i++) {
            double x1, y1;
            project(p.q[i].x, p.q[i].y, p.q[i].z, bx, by, br, &x1, &y1);
            total += hypot(x1 - ax, y1 - ay), ax = x1, ay = y1;
        }
        next = total / 8, ax = qx0, ay = qy0;
        cairo_set_source_rgb(c, 0, 0, 0);
        for (size_t i = 1; i < p.n && total > 20; i++) {
            double x1, y1;
            project(p.q[i].x, p.q[i].y, p.q[i].z, bx, by, br, &x1, &y1);
            double d = hypot(x1 - ax, y1 - ay);
            len += d;
            if (len >= next && d > 0) {
                double ux = (x1 - ax) / d, uy = (y1 - ay) / d;
                cairo_move_to(c, x1, y1), cairo_line_to(c, x1 - 11 * ux + 5 * uy, y1 - 11 * uy - 5 * ux);
                cairo_line_to(c, x1 - 11 * ux - 5 * uy, y1 - 11 * uy + 5 * ux), cairo_close_path(c);
                cairo_fill(c);
                if (prim) fprintf(prim, "arrow %.1f %.1f %.3f %.3f\n", x1, y1, ux, uy);
                next += total / 8;
            }
            ax = x1, ay = y1;
        }
        /* the time colour bar */
        const double cbx = 40, cby = 470, cbw = 220, cbh = 12;
        for (int k = 0; k < 110; k++) {
            double r, g, b;
            hue(k / 109.0, &r, &g, &b);
            cairo_set_source_rgb(c, r, g, b);
            cairo_rectangle(c, cbx + cbw * k / 110, cby, cbw / 110 + 0.6, cbh);
            cairo_fill(c);
        }
        cairo_set_source_rgb(c, 0, 0, 0);
        char tb[48];
        snprintf(tb, sizeof tb, "%.3g s", t0);
        text(c, cbx, cby + 28, 12, tb, 0);
        snprintf(tb, sizeof tb, "%.3g s", t1);
        text(c, cbx + cbw - 30, cby + 28, 12, tb, 0);
        text(c, cbx + cbw / 2, cby - 6, 13, "time", 1);
        if (prim) fprintf(prim, "colourbar time %.6g %.6g\n", t0, t1);
        text(c, cbx, cby + 50, 13, "hollow: the w < 0 hemisphere; grey ring: a w = 0 crossing", 0);
        if (have_model) {
            const char *nm[2] = {"outside the model", "model region, its outline darker"};
            const double col[2][3] = {{OI_YELLOW[0], OI_YELLOW[1], OI_YELLOW[2]}, {0.6, 0.6, 0.6}};
            legend(c, 40, cby + 72, nm, col, 2);
            prim_colour(OI_YELLOW, "outside");
        }
    }

    /* components and Euler angles against time */
    const double sx = 100, sy = 600, sw = 520, sh = 300;
    series_frame(c, sx, sy, sw, sh, t0, t1, -1, 1, "quaternion components", "component");
    const double ccol[4][3] = {{OI_BLACK[0], OI_BLACK[1], OI_BLACK[2]}, {OI_VERMILLION[0], OI_VERMILLION[1], OI_VERMILLION[2]},
                               {OI_GREEN[0], OI_GREEN[1], OI_GREEN[2]}, {OI_PURPLE[0], OI_PURPLE[1], OI_PURPLE[2]}};
    const double ecol[3][3] = {{OI_ORANGE[0], OI_ORANGE[1], OI_ORANGE[2]}, {OI_SKY[0], OI_SKY[1], OI_SKY[2]},
                               {OI_BLUE[0], OI_BLUE[1], OI_BLUE[2]}};
    for (int k = 0; k < 4; k++) {
        cairo_set_source_rgb(c, ccol[k][0], ccol[k][1], ccol[k][2]);
        cairo_set_line_width(c, 1.4);
        thin_t tl = {0, 0, 0};
        for (size_t i = 0; i < p.n; i++) {
            double v = k == 0 ? p.q[i].w : k == 1 ? p.q[i].x : k == 2 ? p.q[i].y : p.q[i].z;
            double x = sx + sw * (p.t[i] - t0) / (t1 - t0), y = sy + sh * (1 - (v + 1) / 2);
            if (i == 0) cairo_move_to(c, x, y), thin_keep(&tl, x, y, 0.5);
            else if (thin_keep(&tl, x, y, 0.5) || i == p.n - 1) cairo_line_to(c, x, y);
        }
        cairo_stroke(c);
    }
    const char *cn[4] = {"qw", "qx", "qy", "qz"};
    legend(c, sx + sw + 8, sy + 10, cn, ccol, 4);
    for (int k = 0; k < 4; k++) prim_colour(ccol[k], cn[k]);
    const double ex = 790, ew = 460; /* room for the legend on the right */
    char etitle[64];
    snprintf(etitle, sizeof etitle, "Euler angles (intrinsic %s)", seqname);
    series_frame(c, ex, sy, ew, sh, t0, t1, -180, 180, etitle, "degrees");
    for (int k = 0; k < 3; k++) {
        cairo_set_source_rgb(c, ecol[k][0], ecol[k][1], ecol[k][2]);
        cairo_set_line_width(c, 1.2);
        double prev = 0;
        thin_t tl = {0, 0, 0};
        for (size_t i = 0; i < p.n; i++) {
            double e[3];
            qt_quatd_to_euler(p.q[i], seq, e);
            double v = e[k] * 180 / QT_PI, x = ex + ew * (p.t[i] - t0) / (t1 - t0), y = sy + sh * (1 - (v + 180) / 360);
            if (i == 0 || fabs(v - prev) > 180) cairo_move_to(c, x, y), tl.have = 0, thin_keep(&tl, x, y, 0.5); /* no line across a wrap */
            else if (thin_keep(&tl, x, y, 0.5) || i == p.n - 1) cairo_line_to(c, x, y);
            prev = v;
        }
        cairo_stroke(c);
    }
    char enb[3][24];
    const char *en[3];
    for (int k = 0; k < 3; k++) {
        snprintf(enb[k], sizeof enb[k], "%d: about %c", k + 1, seqname[k] | 0x20);
        en[k] = enb[k];
        prim_colour(ecol[k], en[k]);
    }
    legend(c, ex + ew + 8, sy + 10, en, ecol, 3);

    int wrc = 0;
    cairo_destroy(c);
    if (!strcmp(ext, ".png")) wrc = cairo_surface_write_to_png(surf, out) != CAIRO_STATUS_SUCCESS;
    cairo_surface_finish(surf);
    if (cairo_surface_status(surf) != CAIRO_STATUS_SUCCESS) wrc = 1;
    cairo_surface_destroy(surf);
    if (svg_mode && !wrc && svg_inject(out)) wrc = 1;
    svg_mode = 0;
    free(svgt), svgt = NULL, svgt_n = svgt_cap = 0;
    host_poses_free(&p);
    if (prim && fclose(prim) != 0) wrc = 1;
    prim = NULL;
    if (wrc) {
        fprintf(stderr, "qtrack plot: cannot write %s\n", out);
        return 1;
    }
    printf("%s\n", out);
    return 0;
}
