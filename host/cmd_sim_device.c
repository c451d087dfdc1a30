/* qtrack sim-device: simulated boards that stay up between commands, like a real one. */
#define _POSIX_C_SOURCE 200809L
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "cmd.h"
#include "link.h"
#include "opt.h"
#include "qtrack/err.h"
#include "stream.h"

static const char help[] =
    "usage: qtrack sim-device start SCENARIO [--name NAME] [--speed X] [--rate HZ] [--seed N]\n"
    "                                [--noise PROFILE] [--duration S] [--rest-start S] [--fixed]\n"
    "                                [--start-paused] [--hard-iron x,y,z] [--log-image FILE]\n"
    "                                [--power-cut-at N]\n"
    "       qtrack sim-device stop [NAME]\n"
    "       qtrack sim-device list\n"
    "\n"
    "A simulated board that stays up in the background, as a real one does: commands in\n"
    "sequence with -d sim:NAME (upload, info, tare, stream, record, ...) all talk to the same\n"
    "board, with one state. It runs in real time (--speed X: X times faster), streams its\n"
    "scenario (qtrack sim --list), then lies still in the last pose until it is stopped.\n"
    "NAME defaults to the scenario's name; sim:NAME with options (sim:shoulder,--seed=2) is\n"
    "always a one-shot board for one command. --fixed runs the integer firmware path;\n"
    "--rest-start S lies still for S seconds first (powered up on a table); --start-paused\n"
    "holds the scenario until the first tool sets its settings (stream, config, calibrate);\n"
    "--hard-iron puts iron near its magnetometer (uT), for qtrack calibrate --mag; --log-image\n"
    "FILE keeps its flash (the 2 MiB sample log) in FILE across starts, as a board's chip does;\n"
    "--power-cut-at N kills it during its N-th flash program or erase (the operation halfway).\n"
    "The boards live in $XDG_RUNTIME_DIR/qtrack (else /tmp/qtrack-UID): NAME.pid, NAME.pty (the\n"
    "board's terminal, also serial:PATH), NAME.log.\n";

static int start(int argc, char **argv)
{
    const char *name = NULL, *noise = NULL, *pos[1] = {NULL}, *hard = NULL, *log_image = NULL, *cut = NULL;
    double speed = 1, rate = 100, dur = 0, rest = 0;
    uint64_t seed = 1;
    int fixed = 0, np = 0, paused = 0;
    const host_opt_t opts[] = {HOST_STR("--name", NULL, &name), HOST_NUM_GT("--speed", &speed, 0, 1e4),
                               HOST_NUM("--rate", &rate, 1, 4000), HOST_U64("--seed", &seed),
                               HOST_STR("--noise", NULL, &noise), HOST_NUM_GT("--duration", &dur, 0, 1e7),
                               HOST_FLAG("--fixed", NULL, &fixed), HOST_NUM("--rest-start", &rest, 0, 1e6),
                               HOST_FLAG("--start-paused", NULL, &paused), HOST_STR("--hard-iron", NULL, &hard),
                               HOST_STR("--log-image", NULL, &log_image), HOST_STR("--power-cut-at", NULL, &cut),
                               HOST_OPT_END};
    host_cmd_t c = {.cmd = "sim-device start", .help = help, .opts = opts, .pos = pos, .pos_max = 1, .npos = &np};
    int prc = host_opt_parse(&c, argc, argv);
    if (prc) return prc == HOST_OPT_HELP ? 0 : prc;
    if (!pos[0]) {
        fprintf(stderr, "qtrack sim-device start: which scenario? (qtrack sim --list)\n");
        return 2;
    }
    if (!name) name = pos[0];
    for (const char *p = name; *p; p++)
        if (!(*p == '-' || *p == '_' || (*p >= '0' && *p <= '9') || (*p >= 'a' && *p <= 'z') || (*p >= 'A' && *p <= 'Z')) ||
            strlen(name) > 40) {
            fprintf(stderr, "qtrack sim-device start: --name %s: letters, digits, - and _ only (40 at most)\n", name);
            return 2;
        }
    char dir[PATH_MAX - 64], pty[PATH_MAX], pidf[PATH_MAX], logf[PATH_MAX], board[PATH_MAX];
    host_sim_dir(dir, sizeof dir);
    if (mkdir(dir, 0700) != 0 && errno != EEXIST) {
        fprintf(stderr, "qtrack sim-device: %s: %s\n", dir, strerror(errno));
        return 1;
    }
    int running = host_sim_running(name, pty, sizeof pty);
    if (running) {
        fprintf(stderr, "qtrack sim-device: sim:%s already runs (pid %d); qtrack sim-device stop %s first\n", name, running,
                name);
        return 1;
    }
    snprintf(pty, sizeof pty, "%s/%s.pty", dir, name);
    snprintf(pidf, sizeof pidf, "%s/%s.pid", dir, name);
    snprintf(logf, sizeof logf, "%s/%s.log", dir, name);
    host_sim_board_path(board, sizeof board, fixed);
    char sp[32], rt[32], sd[32], du[32], rs[32];
    snprintf(rs, sizeof rs, "%.9g", rest);
    snprintf(sp, sizeof sp, "%.9g", speed), snprintf(rt, sizeof rt, "%.9g", rate);
    snprintf(sd, sizeof sd, "%llu", (unsigned long long)seed), snprintf(du, sizeof du, "%.9g", dur);
    char *bargv[24];
    int n = 0;
    bargv[n++] = board, bargv[n++] = (char *)pos[0], bargv[n++] = "--listen", bargv[n++] = pty;
    bargv[n++] = "--speed", bargv[n++] = sp, bargv[n++] = "--rate", bargv[n++] = rt;
    bargv[n++] = "--seed", bargv[n++] = sd;
    if (noise) bargv[n++] = "--noise", bargv[n++] = (char *)noise;
    if (dur > 0) bargv[n++] = "--duration", bargv[n++] = du;
    if (rest > 0) bargv[n++] = "--rest-start", bargv[n++] = rs;
    if (paused) bargv[n++] = "--start-paused";
    if (hard) bargv[n++] = "--hard-iron", bargv[n++] = (char *)hard;
    if (log_image) bargv[n++] = "--log-image", bargv[n++] = (char *)log_image;
    if (cut) bargv[n++] = "--power-cut-at", bargv[n++] = (char *)cut;
    bargv[n] = NULL;
    (void)unlink(pty);
    pid_t pid = fork();
    if (pid < 0) {
        fprintf(stderr, "qtrack sim-device: cannot start the board: %s\n", strerror(errno));
        return 1;
    }
    if (pid == 0) { /* the board, detached: its own session, its output in NAME.log */
        setsid();
        int nul = open("/dev/null", O_RDONLY), lg = open(logf, O_WRONLY | O_CREAT | O_TRUNC, 0600);
        if (nul >= 0) dup2(nul, 0);
        if (lg >= 0) dup2(lg, 1), dup2(lg, 2);
        execv(board, bargv);
        execvp(board, bargv);
        fprintf(stderr, "qtrack sim-device: cannot run %s: %s\n", board, strerror(errno));
        _exit(127);
    }
    FILE *f = fopen(pidf, "w");
    if (!f || fprintf(f, "%ld\n", (long)pid) < 0 || fclose(f) != 0) {
        fprintf(stderr, "qtrack sim-device: %s: cannot write\n", pidf);
        kill(pid, SIGTERM);
        return 1;
    }
    /* up when its terminal is there; a board that refuses its options exits at once */
    double t0 = host_mono_s();
    int st;
    while (host_mono_s() - t0 < 10) {
        if (waitpid(pid, &st, WNOHANG) == pid) {
            char line[512] = "";
            FILE *l = fopen(logf, "r");
            if (l) {
                while (fgets(line, sizeof line, l)) {
                }
                fclose(l);
            }
            unlink(pidf);
            fprintf(stderr, "qtrack sim-device: the board did not start: %s", line[0] ? line : "(no message)\n");
            return WIFEXITED(st) && WEXITSTATUS(st) == 2 ? 2 : 1;
        }
        if (access(pty, F_OK) == 0) {
            printf("sim:%s is up (pid %ld): %s at %gx real time; -d sim:%s (or serial:%s); log %s\n", name, (long)pid,
                   pos[0], speed, name, pty, logf);
            return 0;
        }
        struct timespec d = {0, 20000000};
        nanosleep(&d, NULL);
    }
    kill(pid, SIGTERM);
    unlink(pidf);
    fprintf(stderr, "qtrack sim-device: the board did not come up within 10 s (log %s)\n", logf);
    return 1;
}

static int stop(const char *name)
{
    char pty[PATH_MAX], dir[PATH_MAX - 64], pidf[PATH_MAX];
    int pid = host_sim_running(name, pty, sizeof pty);
    host_sim_dir(dir, sizeof dir);
    snprintf(pidf, sizeof pidf, "%s/%s.pid", dir, name);
    if (!pid) {
        unlink(pidf);
        fprintf(stderr, "qtrack sim-device: no sim:%s runs\n", name);
        return 1;
    }
    kill(pid, SIGTERM);
    double t0 = host_mono_s();
    while (kill(pid, 0) == 0 && host_mono_s() - t0 < 5) {
        struct timespec d = {0, 20000000};
        nanosleep(&d, NULL);
    }
    if (kill(pid, 0) == 0) kill(pid, SIGKILL);
    unlink(pidf);
    unlink(pty);
    printf("sim:%s stopped\n", name);
    return 0;
}

/* the names of the running boards into names (up to max), their count */
static int running_names(char names[][64], int max)
{
    char dir[PATH_MAX - 64];
    host_sim_dir(dir, sizeof dir);
    DIR *d = opendir(dir);
    int n = 0;
    if (!d) return 0;
    struct dirent *e;
    while ((e = readdir(d)) && n < max) {
        size_t l = strlen(e->d_name);
        if (l < 5 || l > 60 || strcmp(e->d_name + l - 4, ".pid")) continue;
        char pty[PATH_MAX];
        snprintf(names[n], 64, "%.*s", (int)(l - 4), e->d_name);
        if (host_sim_running(names[n], pty, sizeof pty)) n++;
    }
    closedir(d);
    return n;
}

static int list(void)
{
    char names[64][64], pty[PATH_MAX];
    int n = running_names(names, 64);
    for (int i = 0; i < n; i++) {
        int pid = host_sim_running(names[i], pty, sizeof pty);
        printf("sim:%s  pid %d  %s\n", names[i], pid, pty);
    }
    if (!n) printf("no simulated device runs (qtrack sim-device start SCENARIO)\n");
    return 0;
}

int cmd_sim_device(int argc, char **argv)
{
    if (argc < 2 || !strcmp(argv[1], "-h") || !strcmp(argv[1], "--help")) {
        fputs(help, argc < 2 ? stderr : stdout);
        return argc < 2 ? 2 : 0;
    }
    if (!strcmp(argv[1], "start")) return start(argc - 1, argv + 1);
    if (!strcmp(argv[1], "stop")) {
        if (argc > 3) {
            fprintf(stderr, "qtrack sim-device stop: one name at most\n");
            return 2;
        }
        if (argc == 3) return stop(argv[2]);
        char names[8][64];
        int n = running_names(names, 8);
        if (n == 1) return stop(names[0]);
        fprintf(stderr, "qtrack sim-device stop: %s\n", n ? "several run: name one (qtrack sim-device list)" : "none runs");
        return n ? 2 : 1;
    }
    if (!strcmp(argv[1], "list")) return list();
    fprintf(stderr, "qtrack sim-device: '%s': start, stop or list\n\n%s", argv[1], help);
    return 2;
}
