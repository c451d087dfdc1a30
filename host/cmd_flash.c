/* qtrack flash: a new firmware image onto a Black Pill through its ROM DFU bootloader with
 * dfu-util. A running qtrack device is first asked to start the bootloader (the BOOT feature
 * report), so that BOOT0 is not needed. The model store (flash sectors 1-2, 0x08004000-
 * 0x0800BFFF) is skipped: the image goes in two pieces, sector 0 and from sector 3 on, so
 * the uploaded limit model survives a firmware update. docs/boards/blackpill.md. */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "qtrack/err.h"
#include "cmd.h"
#include "link.h"
#include "opt.h"

#define DFU_ID "0483:df11" /* the STM32 system bootloader (AN2606) */
#define FLASH_BASE 0x08000000u
#define STORE_OFF 0x4000u  /* sectors 1 and 2 */
#define PROG_OFF 0xC000u   /* sector 3 on */
#define IMAGE_MAX (512u * 1024u)

static const char help[] =
    "usage: qtrack flash FILE.bin [-d DEVICE] [--dfu-util PATH]\n"
    "\n"
    "Writes a Black Pill firmware image (build/blackpill-f411/boards/blackpill-f411/\n"
    "qtrack-blackpill-f411.bin) through the STM32 ROM DFU bootloader with dfu-util.\n"
    "If no DFU device (" DFU_ID ") is there, the running qtrack device (DEVICE, default the\n"
    "first on USB) is asked to start its bootloader first; else hold BOOT0, tap NRST, release.\n"
    "The limit model in flash sectors 1-2 is kept: the image goes in two pieces.\n";

static int run(char *const argv[], int quiet, char *out, size_t outlen)
{
    int pfd[2];
    if (out && pipe(pfd)) return QT_EIO;
    pid_t p = fork();
    if (p == 0) {
        if (out) dup2(pfd[1], 1), dup2(pfd[1], 2), close(pfd[0]), close(pfd[1]);
        else if (quiet && !freopen("/dev/null", "w", stdout)) _exit(126);
        execvp(argv[0], argv);
        _exit(127);
    }
    size_t n = 0;
    if (out) {
        close(pfd[1]);
        ssize_t k;
        char rest[512];
        while (n < outlen - 1 && (k = read(pfd[0], out + n, outlen - 1 - n)) > 0) n += (size_t)k;
        while (read(pfd[0], rest, sizeof rest) > 0) { /* the rest, so the child never blocks on the pipe */
        }
        out[n] = '\0';
        close(pfd[0]);
    }
    int st;
    if (p < 0 || waitpid(p, &st, 0) < 0) return QT_EIO;
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

static int dfu_present(const char *dfu)
{
    char out[8192];
    char *argv[] = {(char *)dfu, "-l", NULL};
    return run(argv, 1, out, sizeof out) >= 0 && strstr(out, "[" DFU_ID "]") != NULL;
}

static int write_part(const char *path, const uint8_t *b, size_t n)
{
    FILE *f = fopen(path, "wb");
    int ok = f && fwrite(b, 1, n, f) == n;
    if (f && fclose(f)) ok = 0;
    return ok ? 0 : -1;
}

int cmd_flash(int argc, char **argv)
{
    const char *file = NULL, *dev = NULL, *dfu = "dfu-util";
    int np = 0;
    const host_opt_t opts[] = {HOST_STR("--device", "-d", &dev), HOST_STR("--dfu-util", NULL, &dfu), HOST_OPT_END};
    host_cmd_t c = {.cmd = "flash", .help = help, .opts = opts, .pos = &file, .pos_max = 1, .npos = &np};
    int prc = host_opt_parse(&c, argc, argv);
    if (prc) return prc == HOST_OPT_HELP ? 0 : prc;
    if (!file) {
        fprintf(stderr, "qtrack flash: which image?\n\n%s", help);
        return 2;
    }
    /* the image: a vector table whose stack is in the 128 KiB of RAM and whose reset
     * handler is in sector 0 (Thumb) */
    static uint8_t img[IMAGE_MAX + 1];
    FILE *f = fopen(file, "rb");
    size_t n = f ? fread(img, 1, sizeof img, f) : 0;
    if (f) fclose(f);
    if (!f) {
        fprintf(stderr, "qtrack flash: %s: %s\n", file, strerror(errno));
        return 2;
    }
    uint32_t sp = (uint32_t)img[0] | (uint32_t)img[1] << 8 | (uint32_t)img[2] << 16 | (uint32_t)img[3] << 24;
    uint32_t pc = (uint32_t)img[4] | (uint32_t)img[5] << 8 | (uint32_t)img[6] << 16 | (uint32_t)img[7] << 24;
    if (n > IMAGE_MAX || n <= PROG_OFF || sp < 0x20000000u || sp > 0x20020000u || !(pc & 1u) || pc < FLASH_BASE ||
        pc >= FLASH_BASE + STORE_OFF) {
        fprintf(stderr, "qtrack flash: %s is not a Black Pill image (%zu bytes; stack 0x%08x, reset 0x%08x): want the "
                        ".bin of the blackpill-f411 preset\n", file, n, sp, pc);
        return 2;
    }
    char probe[64];
    char *pv[] = {(char *)dfu, "--version", NULL};
    if (run(pv, 1, probe, sizeof probe) == 127) {
        fprintf(stderr, "qtrack flash: %s not found: install it (sudo apt-get install dfu-util) or name it with "
                        "--dfu-util PATH\n", dfu);
        return 1;
    }
    if (!dfu_present(dfu)) {
        char msg[300];
        host_link_t *l = host_link_open(dev, msg, sizeof msg);
        if (!l) {
            fprintf(stderr, "qtrack flash: no DFU device (" DFU_ID ") and %s\n"
                            "  either plug in the running board, or hold BOOT0, tap NRST, release BOOT0\n", msg);
            return 1;
        }
        uint8_t rep[QT_PROTO_REPORT_LEN];
        qt_proto_enc_boot(rep);
        int rc = host_link_set(l, rep);
        host_link_close(l);
        if (rc == 1) {
            fprintf(stderr, "qtrack flash: %s refused the BOOT request\n", dev ? dev : "the device");
            return 1;
        }
        fprintf(stderr, "qtrack flash: asked %s to start its bootloader; waiting for " DFU_ID "\n",
                dev ? dev : "the device");
        int found = 0;
        for (int t = 0; t < 50 && !found; t++) { /* re-enumeration takes about a second */
            struct timespec d = {0, 100000000L};
            nanosleep(&d, NULL);
            found = dfu_present(dfu);
        }
        if (!found) {
            fprintf(stderr, "qtrack flash: no DFU device appeared within 5 s: hold BOOT0, tap NRST, release BOOT0, "
                            "and run qtrack flash again\n");
            return 1;
        }
    }
    char p0[64], p1[64], s0[40], s1[40];
    snprintf(p0, sizeof p0, "/tmp/qtrack-flash-%d-0.bin", (int)getpid());
    snprintf(p1, sizeof p1, "/tmp/qtrack-flash-%d-1.bin", (int)getpid());
    if (write_part(p0, img, STORE_OFF) || write_part(p1, img + PROG_OFF, n - PROG_OFF)) {
        fprintf(stderr, "qtrack flash: cannot write the pieces in /tmp: %s\n", strerror(errno));
        return 1;
    }
    snprintf(s0, sizeof s0, "0x%08x", FLASH_BASE);
    snprintf(s1, sizeof s1, "0x%08x:leave", FLASH_BASE + PROG_OFF);
    char *a0[] = {(char *)dfu, "-d", DFU_ID, "-a", "0", "-s", s0, "-D", p0, NULL};
    char *a1[] = {(char *)dfu, "-d", DFU_ID, "-a", "0", "-s", s1, "-D", p1, NULL};
    fprintf(stderr, "qtrack flash: sector 0 (%u bytes), then %zu bytes from 0x%08x; the model in sectors 1-2 is kept\n",
            STORE_OFF, n - PROG_OFF, FLASH_BASE + PROG_OFF);
    int r0 = run(a0, 0, NULL, 0), r1 = r0 == 0 ? run(a1, 0, NULL, 0) : -1;
    unlink(p0), unlink(p1);
    if (r0 != 0 || r1 != 0) {
        fprintf(stderr, "qtrack flash: dfu-util failed (exit %d); the board stays in its bootloader: run qtrack flash "
                        "again\n", r0 != 0 ? r0 : r1);
        return 1;
    }
    printf("flashed %s (%zu bytes); the board restarts\n", file, n);
    return 0;
}
