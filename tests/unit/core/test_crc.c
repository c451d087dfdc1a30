/* firmware/core/crc.c against the published check values of CRC-32/ISO-HDLC (the zlib,
 * PNG and Ethernet CRC). */
#include "check.h"
#include "qtrack/crc.h"

int main(void)
{
    CHECK(qt_crc32(0, "123456789", 9) == 0xCBF43926u, "check value %08x", qt_crc32(0, "123456789", 9));
    const char *fox = "The quick brown fox jumps over the lazy dog";
    CHECK(qt_crc32(0, fox, strlen(fox)) == 0x414FA339u, "fox %08x", qt_crc32(0, fox, strlen(fox)));
    CHECK(qt_crc32(0, "", 0) == 0, "empty");
    /* incremental equals one shot */
    CHECK(qt_crc32(qt_crc32(0, "1234", 4), "56789", 5) == 0xCBF43926u, "incremental");
    return check_report("test_crc");
}
