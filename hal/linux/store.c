/* Model file (store.h). */
#define _POSIX_C_SOURCE 200809L
#include "store.h"

#include <fcntl.h>
#include <libgen.h>
#include <stdio.h>
#include <string.h>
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
