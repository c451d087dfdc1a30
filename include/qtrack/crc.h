/* CRC-32 (IEEE 802.3, reflected, poly 0xEDB88320, init and final xor 0xFFFFFFFF: the
 * zlib/PNG CRC; "123456789" -> 0xCBF43926). Bytewise with a 16-entry table (64 bytes of
 * flash). qt_crc32(0, p, n) for one buffer; feed the result back in to continue. */
#ifndef QTRACK_CRC_H
#define QTRACK_CRC_H

#include <stddef.h>
#include <stdint.h>

uint32_t qt_crc32(uint32_t crc, const void *data, size_t len);

#endif
