/* GET_REPORT through hidraw, as a kernel driver's synchronous read does it (HIDIOCGINPUT,
 * HIDIOCGFEATURE): the guest's tool for the tests under tests/kernel.
 * usage: hidraw_get /dev/hidrawN input|feature ID LEN  -> the report's bytes in hex, ID first */
#include <errno.h>
#include <fcntl.h>
#include <linux/hidraw.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <unistd.h>

int main(int argc, char **argv)
{
    if (argc != 5 || (strcmp(argv[2], "input") && strcmp(argv[2], "feature")))
        return fprintf(stderr, "usage: hidraw_get /dev/hidrawN input|feature ID LEN\n"), 2;
    int id = atoi(argv[3]), len = atoi(argv[4]);
    if (id < 1 || id > 255 || len < 1 || len > 64) return fprintf(stderr, "hidraw_get: ID 1..255, LEN 1..64\n"), 2;
    int fd = open(argv[1], O_RDWR);
    if (fd < 0) return fprintf(stderr, "hidraw_get: %s: %s\n", argv[1], strerror(errno)), 1;
    unsigned char buf[64] = {(unsigned char)id};
    int n = ioctl(fd, argv[2][0] == 'i' ? HIDIOCGINPUT(len) : HIDIOCGFEATURE(len), buf);
    if (n < 0) return fprintf(stderr, "hidraw_get: GET_REPORT %s %d: %s\n", argv[2], id, strerror(errno)), 1;
    for (int i = 0; i < n; i++) printf("%02x%s", buf[i], i + 1 < n ? " " : "\n");
    close(fd);
    return 0;
}
