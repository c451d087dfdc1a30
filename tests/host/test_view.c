/* host/view.c: the page's messages and the model's boundary.
 * - base64 against RFC 4648's test vectors, and what it must refuse;
 * - host_view_parse on each op and on malformed messages, then N random edits of valid ones
 *   (under ASan/UBSan in host-asan): whatever it accepts keeps its ranges;
 * - host_view_mesh of learned models (cone, field): the faces close (every edge of the surface
 *   is shared by an even number of faces), a ray cast through the face list alone finds the
 *   same inside voxels, and the region they enclose, weighted by the rotation-space measure
 *   (dv / w over the ball of vector parts), is the model's share of rotation space as 400,000
 *   uniformly random rotations measure it.
 * usage: test_view [EDITS] */
#define _GNU_SOURCE /* M_PI */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "learn.h"
#include "poses.h"
#include "qtrack/err.h"
#include "view.h"

static uint64_t rs = 88172645463325252ull;
static uint64_t rnd(void)
{
    rs ^= rs << 13, rs ^= rs >> 7, rs ^= rs << 17;
    return rs;
}
static double unif(void) { return (double)(rnd() >> 11) / 9007199254740992.0; }

static void b64(void)
{
    static const char *plain[] = {"", "f", "fo", "foo", "foob", "fooba", "foobar"};
    static const char *enc[] = {"", "Zg==", "Zm8=", "Zm9v", "Zm9vYg==", "Zm9vYmE=", "Zm9vYmFy"};
    for (int i = 0; i < 7; i++) {
        uint8_t out[16];
        long n = host_view_b64dec(enc[i], strlen(enc[i]), out, sizeof out);
        CHECK(n == (long)strlen(plain[i]) && !memcmp(out, plain[i], (size_t)n), "RFC 4648 vector %s -> %ld", enc[i], n);
    }
    static const char *badv[] = {"Zg=", "Z===", "Zm9v!", "Zg==Zg==", "Zm=v", "=Zg=", "Zm9", "Zm 9v"};
    for (size_t i = 0; i < sizeof badv / sizeof badv[0]; i++) {
        uint8_t out[16];
        CHECK(host_view_b64dec(badv[i], strlen(badv[i]), out, sizeof out) == -1, "refuses \"%s\"", badv[i]);
    }
    uint8_t small[2];
    CHECK(host_view_b64dec("Zm9v", 4, small, sizeof small) == -1, "refuses more than cap bytes");
}

static int parse(const char *s, host_view_msg_t *m, char *err)
{
    static uint8_t blob[64];
    return host_view_parse(s, strlen(s), 2, m, blob, sizeof blob, err, 200);
}

static void messages(void)
{
    host_view_msg_t m;
    char err[200];
    CHECK(parse("{\"t\":\"tare\",\"d\":1}", &m, err) == 0 && m.op == HOST_VIEW_TARE && m.dev == 1, "tare d 1");
    CHECK(parse("{\"t\":\"untare\"}", &m, err) == 0 && m.op == HOST_VIEW_UNTARE && m.dev == 0, "untare, d defaults to 0");
    CHECK(parse("{\"t\":\"rec\",\"on\":true}", &m, err) == 0 && m.op == HOST_VIEW_REC && m.on == 1, "rec on");
    CHECK(parse("{\"t\":\"pause\",\"on\":false}", &m, err) == 0 && m.op == HOST_VIEW_PAUSE && m.on == 0, "pause off");
    CHECK(parse("{\"t\":\"seek\",\"s\":12.5}", &m, err) == 0 && m.op == HOST_VIEW_SEEK && m.s == 12.5, "seek 12.5");
    CHECK(parse("{\"t\":\"upload\",\"d\":0,\"model\":\"Zm9vYmFy\"}", &m, err) == 0 && m.op == HOST_VIEW_UPLOAD && m.len == 6,
          "upload of 6 bytes");
    static const char *bad[] = {"", "x", "[]", "1", "null", "{}", "{\"t\":1}", "{\"t\":\"fly\"}", "{\"t\":\"tare\",\"d\":2}",
                                "{\"t\":\"tare\",\"d\":-1}", "{\"t\":\"tare\",\"d\":0.5}", "{\"t\":\"tare\",\"d\":\"0\"}",
                                "{\"t\":\"tare\",\"x\":1}", "{\"t\":\"tare\",\"on\":true}", "{\"t\":\"rec\"}",
                                "{\"t\":\"rec\",\"on\":1}", "{\"t\":\"seek\"}", "{\"t\":\"seek\",\"s\":-1}",
                                "{\"t\":\"seek\",\"s\":1e300}", "{\"t\":\"seek\",\"s\":\"3\"}", "{\"t\":\"upload\",\"d\":0}",
                                "{\"t\":\"upload\",\"model\":\"Zm9\"}", "{\"t\":\"upload\",\"model\":\"\"}",
                                "{\"t\":\"upload\",\"model\":7}", "{\"t\":\"tare\"", "{\"t\":\"tare\"}x",
                                "{\"t\":\"tar\"}", "{\"t\":\"tareX\"}", "{\"t\":\"tare\",\"dd\":0}"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        err[0] = 0;
        int r = parse(bad[i], &m, err);
        CHECK(r == QT_EINVAL && err[0], "refuses %s (%d: %s)", bad[i], r, err);
    }
    /* the upload's cap: 64 bytes of blob here */
    char big[200] = "{\"t\":\"upload\",\"model\":\"";
    for (int i = 0; i < 88; i++) strcat(big, "A");
    strcat(big, "\"}");
    CHECK(parse(big, &m, err) == QT_EINVAL, "refuses a model over the cap: %s", err);
}

static void edits(long n)
{
    static const char *seeds[] = {"{\"t\":\"tare\",\"d\":1}", "{\"t\":\"rec\",\"on\":true}", "{\"t\":\"seek\",\"s\":12.5}",
                                  "{\"t\":\"upload\",\"d\":0,\"model\":\"Zm9vYmFy\"}", "{\"t\":\"pause\",\"on\":false}"};
    static const char alphabet[] = "{}[]\":,.0123456789-+eEtruefalsnd\\ \t\nxyz=/AZaz";
    long accepted = 0;
    for (long it = 0; it < n; it++) {
        char buf[256];
        size_t len = strlen(strcpy(buf, seeds[rnd() % 5]));
        int ne = 1 + (int)(rnd() % 4);
        for (int e = 0; e < ne; e++) {
            size_t at = len ? rnd() % len : 0;
            switch (rnd() % 3) {
            case 0: if (len) buf[at] = alphabet[rnd() % (sizeof alphabet - 1)]; break;
            case 1: if (len) memmove(buf + at, buf + at + 1, len - at), len--; break;
            default:
                if (len < sizeof buf - 2) memmove(buf + at + 1, buf + at, len - at + 1), buf[at] = alphabet[rnd() % (sizeof alphabet - 1)], len++;
            }
        }
        /* the parser gets exactly len bytes, not a C string: a copy without the terminator */
        char *exact = malloc(len ? len : 1);
        memcpy(exact, buf, len);
        host_view_msg_t m;
        uint8_t blob[64];
        char err[200];
        int r = host_view_parse(exact, len, 2, &m, blob, sizeof blob, err, sizeof err);
        free(exact);
        if (r == 0) {
            accepted++;
            CHECK(m.op >= HOST_VIEW_TARE && m.op <= HOST_VIEW_SEEK && m.dev >= 0 && m.dev < 2 && isfinite(m.s) && m.s >= 0 &&
                      m.len <= sizeof blob && (m.op != HOST_VIEW_UPLOAD || m.len > 0),
                  "an accepted edit keeps its ranges: op %d d %d s %g len %zu", m.op, m.dev, m.s, m.len);
        }
    }
    printf("host_view_parse: %ld random edits, %ld accepted, every one in range\n", n, accepted);
}

/* the mesh: closed, ray-cast consistent, its Haar-weighted volume the model's share */
static void mesh(qt_qvol_kind_t kind, double spread_deg)
{
    enum { NP = 4000 };
    static qt_quatd_t q[NP];
    for (int i = 0; i < NP; i++) { /* rotations within spread_deg of a tilted reference */
        double v[3] = {unif() * 2 - 1, unif() * 2 - 1, unif() * 2 - 1}, r = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
        double ang = spread_deg * M_PI / 180 * cbrt(unif()), s = sin(ang / 2) / (r > 1e-9 ? r : 1);
        qt_quatd_t d = {cos(ang / 2), v[0] * s, v[1] * s, v[2] * s}, ref = {cos(0.4), sin(0.4) * 0.6, 0, sin(0.4) * 0.8};
        q[i] = qt_quatd_mul(ref, d);
    }
    host_learn_opts_t o;
    host_learn_defaults(&o);
    o.kind = kind;
    static uint8_t blob[QT_QVOL_MAX_LEN];
    char msg[200];
    long len = host_learn(q, NP, &o, blob, sizeof blob, msg, sizeof msg);
    CHECK(len > 0, "learn: %s", msg);
    if (len <= 0) return;
    qt_qvol_t m;
    CHECK(qt_qvol_load(&m, blob, (size_t)len) == 0, "the learned model loads");
    const int n = HOST_VIEW_MESH_N;
    long nf = host_view_mesh(&m, n, NULL, 0);
    uint8_t *f = malloc((size_t)nf * 4 + 4);
    CHECK(host_view_mesh(&m, n, f, (size_t)nf) == nf && nf > 0, "mesh: %ld faces", nf);
    /* closed: count each edge (by its two end corners on the (n+1)^3 lattice) over all faces */
    long ncorner = (long)(n + 1) * (n + 1) * (n + 1);
    unsigned char *edge = calloc((size_t)ncorner * 3, 1); /* edge from corner c along axis a: parity */
    for (long k = 0; k < nf; k++) {
        int c[3] = {f[4 * k], f[4 * k + 1], f[4 * k + 2]}, d = f[4 * k + 3], ax = d >> 1;
        if (!(d & 1)) c[ax]++;
        int u = (ax + 1) % 3, w = (ax + 2) % 3;
        int e0[3] = {c[0], c[1], c[2]}, e1[3] = {c[0], c[1], c[2]};
        e1[u]++;
        int e2[3] = {c[0], c[1], c[2]};
        e2[w]++;
        /* the square's four edges: from c along u and w, from c+w along u, from c+u along w */
        const int *from[4] = {e0, e0, e2, e1};
        const int along[4] = {u, w, u, w};
        for (int i = 0; i < 4; i++)
            edge[((long)(from[i][0] * (n + 1) + from[i][1]) * (n + 1) + from[i][2]) * 3 + along[i]] ^= 1;
    }
    long odd = 0;
    for (long i = 0; i < ncorner * 3; i++) odd += edge[i];
    CHECK(odd == 0, "the boundary is closed: %ld edges on an odd number of faces", odd);
    free(edge);
    /* inside by a ray along +x through the faces alone: the -x faces of a run open it, its +x close it */
    signed char *cross = calloc((size_t)(n + 1) * n * n, 1);
    for (long k = 0; k < nf; k++)
        if (f[4 * k + 3] <= 1) {
            int i = f[4 * k] + (f[4 * k + 3] == 0);
            cross[((long)i * n + f[4 * k + 1]) * n + f[4 * k + 2]] ^= 1;
        }
    double h = 2.0 / n, share = 0;
    long agree = 0, total = 0;
    for (int j = 0; j < n; j++)
        for (int k = 0; k < n; k++) {
            int in = 0;
            for (int i = 0; i < n; i++) {
                in ^= cross[((long)i * n + j) * n + k];
                double v[3] = {-1 + (i + 0.5) * h, -1 + (j + 0.5) * h, -1 + (k + 0.5) * h};
                double r2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
                if (r2 >= 1) continue;
                float mg;
                qt_quatd_t qq = {sqrt(1 - r2), v[0], v[1], v[2]};
                int want = qt_qvol_check(&m, host_pose_f(qq), &mg) == 1;
                agree += in == want, total++;
                if (in) share += h * h * h / sqrt(1 - r2);
            }
        }
    free(cross);
    share /= M_PI * M_PI; /* the hemisphere's volume on S^3 */
    double mc = host_qvol_accept_fraction(&m, 400000, 5);
    CHECK(agree == total, "a ray cast through the faces finds the model's voxels: %ld of %ld", agree, total);
    CHECK(fabs(share - mc) <= 0.12 * mc + 0.002, "%s: the boundary encloses %.4f of rotation space, random rotations say %.4f",
          host_qvol_kind_name(kind), share, mc);
    printf("host_view_mesh %s: %ld faces, closed, encloses %.4f of rotation space (random rotations: %.4f)\n",
           host_qvol_kind_name(kind), nf, share, mc);
    free(f);
}

int main(int argc, char **argv)
{
    long n = argc > 1 ? atol(argv[1]) : 20000;
    b64();
    messages();
    edits(n);
    mesh(QT_QVOL_CONE, 40);
    mesh(QT_QVOL_FIELD, 50);
    return check_report("test_view");
}
