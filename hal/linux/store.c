/* Model file (store.h). */
#define _POSIX_C_SOURCE 200809L
#include "store.h"

#include <fcntl.h>
#include <libgen.h>
#include <stdio.h>
#include <string.h>
#include <errno.h>
#include <sys/stat.h>
#include <unistd.h>

#include "qtrack/err.h"

int lx_store_write(const char *path, const uint8_t *data, uint32_t len)
{
    char tmp[4096 + 8], dir[4096];
    if (strlen(path) >= sizeof dir) return QT_EINVAL;
    snprintf(tmp, sizeof tmp, "%s.new", path);
    int fd = open(tmp, O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd < 0) return QT_EIO;
    ssize_t n = write(fd, data, len);
    if (n != (ssize_t)len || fsync(fd) != 0) {
        close(fd), unlink(tmp);
        return QT_EIO;
    }
    if (close(fd) != 0 || rename(tmp, path) != 0) return unlink(tmp), -1;
    snprintf(dir, sizeof dir, "%s", path);
    int dfd = open(dirname(dir), O_RDONLY | O_DIRECTORY);
    if (dfd >= 0) fsync(dfd), close(dfd); /* the rename itself on the disk */
    return 0;
}

uint32_t lx_store_read(const char *path, uint8_t *data, uint32_t cap)
{
    FILE *f = fopen(path, "rb");
    if (!f) return 0;
    size_t n = fread(data, 1, cap, f);
    int more = fgetc(f) != EOF;
    fclose(f);
    return more ? 0 : (uint32_t)n;
}

static int log_read(void *ctx, uint32_t a, uint8_t *b, uint32_t n)
{
    const lx_log_t *lg = ctx;
    return pread(lg->fd, b, n, (off_t)a) == (ssize_t)n ? 0 : QT_EIO;
}

static int log_program(void *ctx, uint32_t a, const uint8_t *d, uint32_t n)
{
    const lx_log_t *lg = ctx;
    return pwrite(lg->fd, d, n, (off_t)a) == (ssize_t)n && fdatasync(lg->fd) == 0 ? 0 : QT_EIO;
}

static int log_erase(void *ctx, uint32_t s)
{
    const lx_log_t *lg = ctx;
    uint8_t ff[4096];
    memset(ff, 0xFF, sizeof ff);
    return pwrite(lg->fd, ff, sizeof ff, (off_t)s * 4096) == (ssize_t)sizeof ff ? 0 : QT_EIO;
}

int lx_log_open(lx_log_t *lg, const char *path, uint32_t mib, char *msg, size_t msglen)
{
    lg->fd = open(path, O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    struct stat st;
    off_t want = (off_t)mib << 20;
    if (lg->fd < 0 || fstat(lg->fd, &st) != 0 || (st.st_size < want && ftruncate(lg->fd, want) != 0)) {
        snprintf(msg, msglen, "%s: %s", path, strerror(errno));
        if (lg->fd >= 0) close(lg->fd), lg->fd = -1;
        return QT_EIO;
    }
    const qt_log_flash_t fl = {lg, 4096, mib * 256u, log_read, log_program, log_erase};
    lg->fl = fl;
    return 0;
}
