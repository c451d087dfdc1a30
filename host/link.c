/* Device links (link.h): the sim board as a child process, serial ports; COBS frames. */
#define _DEFAULT_SOURCE /* cfmakeraw */
#include "link.h"
#include "qtrack/frame.h"
#include "qtrack/err.h"

#include <errno.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <limits.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>
#include <wchar.h>

#include <hidapi/hidapi.h>

struct host_link {
    hid_device *hid; /* hid: transport; else the byte-stream fds */
    int rfd, wfd;
    pid_t child;
    uint8_t buf[8192];
    size_t len;
    /* input reports read while waiting for an answer: a ring that grows, so none is lost */
    uint8_t (*queue)[QT_PROTO_REPORT_LEN];
    size_t qhead, qn, qcap;
    uint8_t answer[1 + QT_PROTO_REPORT_LEN];
    int have_answer;
    uint8_t want_id; /* the report ID of the request waiting for its answer */
    int synced;      /* a frame read whole: before, a port opened mid-frame drops its first piece uncounted */
    unsigned long dropped; /* frames that were not a report nor an answer (bad COBS, length, kind) */
    char err[200];
};

const char *host_link_error(const host_link_t *l) { return l->err; }
const char *host_mode_name(uint8_t mode)
{
    return mode == QT_PROTO_MODE_GYRO ? "gyro" : mode == QT_PROTO_MODE_6D ? "6D" : "9D";
}
unsigned long host_link_dropped(const host_link_t *l) { return l->dropped; }

/* the sim board next to this tool (build tree or install), else on PATH */
void host_sim_board_path(char *out, size_t n, int fixed)
{
    const char *name = fixed ? "qtrack-sim-board-fixed" : "qtrack-sim-board";
    char self[PATH_MAX - 64];
    ssize_t k = readlink("/proc/self/exe", self, sizeof self - 1);
    if (k > 0) {
        self[k] = '\0';
        char *slash = strrchr(self, '/');
        if (slash) {
            *slash = '\0';
            const char *cand[] = {"%s/../boards/sim/%s", "%s/%s"};
            for (int i = 0; i < 2; i++) {
                snprintf(out, n, cand[i], self, name);
                if (access(out, X_OK) == 0) return;
            }
        }
    }
    snprintf(out, n, "%s", name);
}

void host_sim_dir(char *out, size_t n)
{
    const char *rt = getenv("XDG_RUNTIME_DIR");
    if (rt && *rt) snprintf(out, n, "%s/qtrack", rt);
    else snprintf(out, n, "/tmp/qtrack-%ld", (long)getuid());
}

int host_sim_running(const char *name, char *pty, size_t n)
{
    char dir[PATH_MAX - 64], p[PATH_MAX];
    host_sim_dir(dir, sizeof dir);
    snprintf(p, sizeof p, "%s/%s.pid", dir, name);
    FILE *f = fopen(p, "r");
    long pid = 0;
    if (!f) return 0;
    if (fscanf(f, "%ld", &pid) != 1) pid = 0;
    fclose(f);
    snprintf(pty, n, "%s/%s.pty", dir, name);
    return pid > 0 && kill((pid_t)pid, 0) == 0 && access(pty, F_OK) == 0 ? (int)pid : 0;
}

static host_link_t *open_sim(const char *spec, char *msg, size_t msglen)
{
    /* sim:SCENARIO[,--opt=value,...] -> qtrack-sim-board SCENARIO --opt value ...; the option
     * --fixed picks the integer firmware (qtrack-sim-board-fixed) */
    char *s = strdup(spec), *argv[40];
    int argc = 0;
    char path[PATH_MAX];
    host_sim_board_path(path, sizeof path, strstr(spec, ",--fixed") != NULL);
    argv[argc++] = path;
    for (char *tok = strtok(s, ","); tok && argc < 36; tok = strtok(NULL, ",")) {
        if (!strcmp(tok, "--fixed")) continue;
        char *eq = tok[0] == '-' ? strchr(tok, '=') : NULL;
        if (eq) *eq = '\0';
        argv[argc++] = tok;
        if (eq) argv[argc++] = eq + 1;
    }
    argv[argc] = NULL;
    int in[2], out[2];
    if (pipe(in) || pipe(out)) {
        snprintf(msg, msglen, "sim:%s: cannot make pipes: %s", spec, strerror(errno));
        free(s);
        return NULL;
    }
    pid_t pid = fork();
    if (pid == 0) {
        dup2(in[0], 0), dup2(out[1], 1);
        close(in[0]), close(in[1]), close(out[0]), close(out[1]);
        execvp(argv[0], argv);
        fprintf(stderr, "qtrack: cannot start %s: %s\n", argv[0], strerror(errno));
        _exit(127);
    }
    close(in[0]), close(out[1]);
    free(s);
    if (pid < 0) {
        snprintf(msg, msglen, "sim:%s: cannot start the simulated board: %s", spec, strerror(errno));
        return NULL;
    }
    host_link_t *l = calloc(1, sizeof *l);
    l->rfd = out[0], l->wfd = in[1], l->child = pid, l->synced = 1; /* it starts with us */
    signal(SIGPIPE, SIG_IGN);
    return l;
}

static host_link_t *open_serial(const char *path, char *msg, size_t msglen)
{
    int fd = open(path, O_RDWR | O_NOCTTY | O_NONBLOCK);
    if (fd < 0) {
        snprintf(msg, msglen, "serial:%s: cannot open: %s%s", path, strerror(errno),
                 errno == EACCES ? " (add yourself to the dialout group)" : "");
        return NULL;
    }
    /* only a terminal or a character device is a serial port: a regular file (a typo, a
     * log) must not be written to */
    struct stat st;
    if (fstat(fd, &st) != 0 || !S_ISCHR(st.st_mode)) {
        snprintf(msg, msglen, "serial:%s: not a serial port (a tty or a character device); nothing written to it", path);
        close(fd);
        return NULL;
    }
    int fl = fcntl(fd, F_GETFL);
    if (fl >= 0) fcntl(fd, F_SETFL, fl & ~O_NONBLOCK);
    struct termios t;
    if (tcgetattr(fd, &t) == 0) {
        cfmakeraw(&t);
        cfsetispeed(&t, B115200), cfsetospeed(&t, B115200);
        tcsetattr(fd, TCSANOW, &t);
    }
    /* what waited in the port before we came is stale (a board that stays up keeps sending
     * while no tool reads; its buffer may be full): dropped, so that answers have room */
    tcflush(fd, TCIFLUSH);
    /* a lone delimiter ends whatever a previous host left half-sent (docs/protocol.md) */
    if (write(fd, "", 1) != 1) {
        snprintf(msg, msglen, "serial:%s: cannot write: %s", path, strerror(errno));
        close(fd);
        return NULL;
    }
    host_link_t *l = calloc(1, sizeof *l);
    l->rfd = l->wfd = fd, l->child = -1;
    return l;
}

int host_hid_list(host_hid_info_t *out, int max)
{
    if (hid_init()) return QT_EIO;
    struct hid_device_info *all = hid_enumerate(QT_PROTO_USB_VID, QT_PROTO_USB_PID), *d;
    int n = 0;
    for (d = all; d && n < max; d = d->next) {
        if (d->interface_number != 0) continue; /* interface 1 is the HID sensor */
        snprintf(out[n].path, sizeof out[n].path, "%s", d->path);
        snprintf(out[n].serial, sizeof out[n].serial, "%ls", d->serial_number ? d->serial_number : L"");
        snprintf(out[n].product, sizeof out[n].product, "%ls", d->product_string ? d->product_string : L"");
        out[n].vid = d->vendor_id, out[n].pid = d->product_id;
        n++;
    }
    hid_free_enumeration(all);
    return n;
}

static host_link_t *open_hid(const char *spec, char *msg, size_t msglen)
{
    unsigned vid = 0, pid = 0;
    char serial[64] = "";
    if (sscanf(spec, "%x:%x:%63s", &vid, &pid, serial) < 2) {
        snprintf(msg, msglen, "hid:%s: want hid:VID:PID[:SERIAL] in hex (hid:1209:0001)", spec);
        return NULL;
    }
    if (hid_init()) {
        snprintf(msg, msglen, "hid: cannot initialize hidapi");
        return NULL;
    }
    struct hid_device_info *all = hid_enumerate((unsigned short)vid, (unsigned short)pid), *d;
    char path[512] = "";
    for (d = all; d; d = d->next) {
        char sn[64];
        snprintf(sn, sizeof sn, "%ls", d->serial_number ? d->serial_number : L"");
        if (d->interface_number == 0 && (!serial[0] || !strcmp(sn, serial))) {
            snprintf(path, sizeof path, "%s", d->path);
            break;
        }
    }
    hid_free_enumeration(all);
    if (!path[0]) {
        snprintf(msg, msglen, "hid:%s: no such device (plugged in? `qtrack list` shows what is there)", spec);
        return NULL;
    }
    hid_device *h = hid_open_path(path);
    if (!h) {
        snprintf(msg, msglen, "hid:%s: cannot open %s: permission denied? install the udev rule (sudo make install) "
                              "and replug", spec, path);
        return NULL;
    }
    host_link_t *l = calloc(1, sizeof *l);
    l->hid = h, l->rfd = l->wfd = -1, l->child = -1;
    return l;
}

host_link_t *host_link_open(const char *uri, char *msg, size_t msglen)
{
    if (!uri) {
        /* the first device found */
        host_hid_info_t d[1];
        if (host_hid_list(d, 1) == 1) {
            char u[128];
            snprintf(u, sizeof u, "%04x:%04x:%s", d[0].vid, d[0].pid, d[0].serial);
            return open_hid(u, msg, msglen);
        }
        snprintf(msg, msglen, "no qtrack device found on USB; name one with -d (sim:shoulder for the simulated "
                              "board, serial:/dev/ttyUSB0 for a UART)");
        return NULL;
    }
    if (!strncmp(uri, "sim:", 4)) {
        /* a simulated device that stays up (qtrack sim-device start) by that name, else a
         * one-shot board for this command */
        char pty[PATH_MAX];
        if (!strchr(uri + 4, ',') && strlen(uri + 4) < 64 && host_sim_running(uri + 4, pty, sizeof pty))
            return open_serial(pty, msg, msglen);
        return open_sim(uri + 4, msg, msglen);
    }
    if (!strncmp(uri, "serial:", 7)) return open_serial(uri + 7, msg, msglen);
    if (!strncmp(uri, "hid:", 4)) return open_hid(uri + 4, msg, msglen);
    snprintf(msg, msglen, "%s: unknown device (sim:SCENARIO, serial:PATH or hid:VID:PID[:SERIAL])", uri);
    return NULL;
}

/* Whether uri names a device at all: sim:NAME, serial:PATH of a character device, hid:VID:PID.
 * 0, or QT_EINVAL with msg (a usage error, before anything is opened). */
static int uri_check(const char *uri, char *msg, size_t msglen)
{
    unsigned vid, pid;
    char rest[2];
    struct stat st;
    if (!uri) return 0;
    if (!strncmp(uri, "sim:", 4) && uri[4] && uri[4] != ',') return 0;
    if (!strncmp(uri, "serial:", 7) && uri[7]) {
        if (stat(uri + 7, &st) != 0 || S_ISCHR(st.st_mode)) return 0; /* a missing port: open says so */
        snprintf(msg, msglen, "serial:%s: not a serial port (a tty or a character device); nothing written to it", uri + 7);
        return QT_EINVAL;
    }
    if (!strncmp(uri, "hid:", 4)) {
        int k = sscanf(uri + 4, "%x:%x%1s", &vid, &pid, rest);
        if (k >= 2 && vid <= 0xFFFF && pid <= 0xFFFF && (k == 2 || rest[0] == ':')) return 0;
        snprintf(msg, msglen, "-d %s: want hid:VID:PID[:SERIAL], VID and PID in hex (hid:1209:0001)", uri);
        return QT_EINVAL;
    }
    snprintf(msg, msglen, "-d %s: not a device name (sim:SCENARIO, serial:PATH or hid:VID:PID[:SERIAL])", uri);
    return QT_EINVAL;
}

host_link_t *host_link_open_for(const char *cmd, const char *uri, int *exit_code)
{
    char msg[300];
    *exit_code = 1;
    if (uri_check(uri, msg, sizeof msg)) {
        fprintf(stderr, "qtrack %s: %s\n", cmd, msg);
        *exit_code = 2; /* a usage error */
        return NULL;
    }
    host_link_t *l = host_link_open(uri, msg, sizeof msg);
    if (!l) fprintf(stderr, "qtrack %s: %s\n", cmd, msg);
    return l;
}

int host_link_sim_ended(host_link_t *l)
{
    if (!l || l->child <= 0) return 0;
    for (int k = 0; k < 200; k++) { /* the board closes its output just before it exits */
        int st;
        pid_t r = waitpid(l->child, &st, WNOHANG);
        if (r == l->child) {
            l->child = -1;
            return WIFEXITED(st) && WEXITSTATUS(st) == 0;
        }
        if (r < 0) return 0;
        struct timespec d = {0, 10000000};
        nanosleep(&d, NULL);
    }
    return 0;
}

void host_link_close(host_link_t *l)
{
    if (!l) return;
    if (l->hid) {
        hid_close(l->hid);
        free(l);
        return;
    }
    free(l->queue);
    if (l->wfd != l->rfd) close(l->wfd);
    close(l->rfd);
    if (l->child > 0) {
        kill(l->child, SIGTERM);
        waitpid(l->child, NULL, 0);
    }
    free(l);
}

static int queue_grow(host_link_t *l)
{
    size_t cap = l->qcap ? 2 * l->qcap : 256;
    uint8_t(*q)[QT_PROTO_REPORT_LEN] = malloc(cap * sizeof *q);
    if (!q) return QT_ENOMEM;
    for (size_t i = 0; i < l->qn; i++) memcpy(q[i], l->queue[(l->qhead + i) % l->qcap], QT_PROTO_REPORT_LEN);
    free(l->queue);
    l->queue = q, l->qcap = cap, l->qhead = 0;
    return 0;
}

static int64_t now_ms(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (int64_t)t.tv_sec * 1000 + t.tv_nsec / 1000000;
}

/* Reads and dispatches frames until one of kind `want` (0: an input report) is ready or
 * the timeout passes. 1 ready, 0 timeout, -1 closed. */
static int pump(host_link_t *l, int want, int timeout_ms)
{
    int64_t deadline = now_ms() + timeout_ms;
    for (;;) {
        if (want == 0 && l->qn) return 1;
        if (want && l->have_answer) return 1;
        /* a deadline is a deadline, however much arrives (a port that streams junk) */
        if (timeout_ms >= 0 && now_ms() >= deadline) return 0;
        /* complete frames in the buffer */
        uint8_t *z = memchr(l->buf, 0, l->len);
        if (z) {
            size_t n = (size_t)(z - l->buf);
            uint8_t dec[sizeof l->buf];
            long d = qt_frame_cobs_dec(l->buf, n, dec, sizeof dec);
            memmove(l->buf, z + 1, l->len - n - 1);
            l->len -= n + 1;
            if (d == 1 + QT_PROTO_REPORT_LEN && dec[0] == QT_FRAME_INPUT) {
                if (l->qn == l->qcap && queue_grow(l)) {
                    snprintf(l->err, sizeof l->err, "out of memory for the reports received");
                    return QT_EIO;
                }
                memcpy(l->queue[(l->qhead + l->qn) % l->qcap], dec + 1, QT_PROTO_REPORT_LEN);
                l->qn++;
            } else if (d >= 2 && (dec[0] == QT_FRAME_FEAT || dec[0] == QT_FRAME_ACK) && d <= (long)sizeof l->answer) {
                if (want && dec[1] == l->want_id) { /* else a late answer to an earlier request */
                    memcpy(l->answer, dec, (size_t)d);
                    l->have_answer = 1;
                }
            } else if (n && l->synced) {
                l->dropped++;
            } /* (before the first frame read whole: the tail of one we joined mid-way) */
            if (n) l->synced = 1;
            continue;
        }
        if (l->len == sizeof l->buf) l->len = 0; /* no delimiter in 8 KiB: resynchronize */
        int left = timeout_ms < 0 ? -1 : (int)(deadline - now_ms());
        if (timeout_ms >= 0 && left < 0) left = 0;
        struct pollfd p = {l->rfd, POLLIN, 0};
        int r = poll(&p, 1, left); /* the timeout is for the whole call, however much else arrives */
        if (r == 0) return 0;
        if (r < 0 && errno == EINTR) return 0;
        ssize_t k = r > 0 ? read(l->rfd, l->buf + l->len, sizeof l->buf - l->len) : -1;
        if (k <= 0) {
            snprintf(l->err, sizeof l->err, "the device closed the link");
            return QT_EIO;
        }
        l->len += (size_t)k;
    }
}

int host_link_input(host_link_t *l, uint8_t *rep, int timeout_ms)
{
    if (l->hid) {
        int n = hid_read_timeout(l->hid, rep, QT_PROTO_REPORT_LEN, timeout_ms);
        if (n < 0) {
            snprintf(l->err, sizeof l->err, "the device went away: %ls", hid_error(l->hid));
            return QT_EIO;
        }
        return n == QT_PROTO_REPORT_LEN ? 1 : 0;
    }
    int r = pump(l, 0, timeout_ms);
    if (r != 1) return r;
    memcpy(rep, l->queue[l->qhead], QT_PROTO_REPORT_LEN);
    l->qhead = (l->qhead + 1) % l->qcap, l->qn--;
    return 1;
}

static int send_frame(host_link_t *l, uint8_t kind, const uint8_t *payload, uint32_t n)
{
    uint8_t enc[QT_FRAME_MAX];
    size_t e = qt_frame_enc(kind, payload, n, enc);
    if (write(l->wfd, enc, e) != (ssize_t)e) {
        snprintf(l->err, sizeof l->err, "cannot write to the device: %s", strerror(errno));
        return QT_EIO;
    }
    return 0;
}

int host_link_get(host_link_t *l, uint8_t id, uint8_t *rep)
{
    if (l->hid) {
        rep[0] = id;
        int n = hid_get_feature_report(l->hid, rep, QT_PROTO_REPORT_LEN);
        if (n != QT_PROTO_REPORT_LEN) {
            snprintf(l->err, sizeof l->err, "GET_REPORT 0x%02x failed: %ls", id, hid_error(l->hid));
            return QT_EIO;
        }
        int zero = 1; /* no report is all zeros after its ID: its CRC-16 is not */
        for (int i = 1; i < QT_PROTO_REPORT_LEN; i++) zero &= rep[i] == 0;
        if (zero) {
            snprintf(l->err, sizeof l->err,
                     "GET_REPORT 0x%02x answered with zeros: a Linux gadget whose program is not running, "
                     "or whose f_hid answers itself (before 6.12; docs/boards/sbc.md)", id);
            return QT_EIO;
        }
        return 0;
    }
    l->have_answer = 0, l->want_id = id;
    /* a GET changes nothing, so it is asked again while unanswered: a UART that has just
     * been opened may lose the first answer (QEMU's pty notices a listener only within a
     * second; a board may be booting) */
    int r = 0;
    for (int k = 0; k < 8 && r == 0; k++) {
        if (send_frame(l, QT_FRAME_GET, &id, 1)) return QT_EIO;
        r = pump(l, 1, 250);
    }
    if (r != 1) {
        snprintf(l->err, sizeof l->err, "no answer to GET_REPORT 0x%02x", id);
        return QT_EIO;
    }
    if (l->answer[0] != QT_FRAME_FEAT || l->answer[1] != id) {
        snprintf(l->err, sizeof l->err, "GET_REPORT 0x%02x refused", id);
        return QT_EIO;
    }
    memcpy(rep, l->answer + 1, QT_PROTO_REPORT_LEN);
    return 0;
}

int host_link_set(host_link_t *l, const uint8_t *rep)
{
    if (l->hid) { /* a refused SET_REPORT is a stall: hidapi reports it as a failure */
        if (hid_send_feature_report(l->hid, rep, QT_PROTO_REPORT_LEN) != QT_PROTO_REPORT_LEN) return 1;
        /* A Linux USB gadget (f_hid without an OUT endpoint) completes a SET_REPORT before its
         * program has read it and keeps only the last one: a second SET overwrites the first
         * (an upload lost chunks, tests/kernel). A GET waits for the program, which reads a
         * pending SET before it answers; a microcontroller has applied it already. */
        uint8_t st[QT_PROTO_REPORT_LEN] = {QT_PROTO_ID_STATUS};
        (void)hid_get_feature_report(l->hid, st, sizeof st);
        return 0;
    }
    l->have_answer = 0, l->want_id = rep[0];
    if (send_frame(l, QT_FRAME_SET, rep, QT_PROTO_REPORT_LEN)) return QT_EIO;
    if (pump(l, 1, 2000) != 1 || l->answer[0] != QT_FRAME_ACK || l->answer[1] != rep[0]) {
        snprintf(l->err, sizeof l->err, "no answer to SET_REPORT 0x%02x", rep[0]);
        return QT_EIO;
    }
    return l->answer[2] ? 1 : 0;
}
