/* Devices from the tool's side: open by URI, read input reports, GET/SET feature reports.
 *   sim:SCENARIO[,OPTION=VALUE...]  starts qtrack-sim-board as a child (stdin/stdout)
 *   serial:PATH                     a UART (QEMU boards, boards without USB), 115200 8N1
 *   hid:VID:PID[:SERIAL]            USB HID (needs the tool built with hidapi)
 * Byte-stream transports use the COBS frames of docs/protocol.md. Prefix host_. */
#ifndef QTRACK_HOST_LINK_H
#define QTRACK_HOST_LINK_H

#include <stdint.h>
#include <sys/types.h>

#include "qtrack/proto.h"

typedef struct host_link host_link_t;

/* The -d DEVICE paragraph of every device command's help page. */
#define HOST_DEVICE_HELP                                                                          \
    "  -d DEVICE      hid:VID:PID[:SERIAL] a USB device (default: the first qtrack device found);\n" \
    "                 serial:PATH a UART, or the pty of a QEMU board (-serial pty);\n"               \
    "                 sim:NAME a simulated board that stays up (qtrack sim-device start), else\n"    \
    "                 sim:SCENARIO[,--option=value...] a one-shot simulated board for this\n"       \
    "                 command (faster than real time; the end of its scenario ends a stream;\n"     \
    "                 ,--fixed the integer firmware; ,--start-paused waits for the tool)\n"


typedef struct {
    char path[256], serial[64], product[128];
    unsigned vid, pid;
} host_hid_info_t;

/* qtrack devices on USB (their vendor interface): the number found, QT_EIO if hidapi fails. */
int host_hid_list(host_hid_info_t *out, int max);

/* Opens uri (NULL: the first qtrack device on USB); NULL with a message naming the device
 * and what to do. */
host_link_t *host_link_open(const char *uri, char *msg, size_t msglen);
void host_link_close(host_link_t *l);
/* After the link closed: 1 when it was a one-shot simulated board that ran its scenario to
 * the end (exit 0), i.e. a normal end, not a device that went away. */
int host_link_sim_ended(host_link_t *l);
/* The simulated devices that stay up (qtrack sim-device): their folder ($XDG_RUNTIME_DIR/qtrack
 * or /tmp/qtrack-UID, holding NAME.pid, NAME.pty, NAME.log), whether NAME runs (its pid, and
 * its terminal's path in pty; 0 when not), and the sim board program beside this tool. */
void host_sim_dir(char *out, size_t n);
int host_sim_running(const char *name, char *pty, size_t n);
void host_sim_board_path(char *out, size_t n, int fixed);

/* host_link_open for command `cmd`: NULL after "qtrack CMD: why" on stderr, with the exit
 * code in *exit_code (2 for a malformed name or a path that is no serial port, else 1). */
host_link_t *host_link_open_for(const char *cmd, const char *uri, int *exit_code);
/* Next input report (64 bytes) within timeout_ms (-1 forever): 1, 0 timeout, QT_EIO link
 * closed or failed (host_link_error). */
int host_link_input(host_link_t *l, uint8_t *rep, int timeout_ms);
/* GET_REPORT(feature id) into rep: 0, or QT_EIO (refused, timeout, link error). Input reports
 * arriving meanwhile are kept for host_link_input. */
int host_link_get(host_link_t *l, uint8_t id, uint8_t *rep);
/* SET_REPORT(feature): 0 accepted, 1 refused by the device, QT_EIO link error (no answer). */
int host_link_set(host_link_t *l, const uint8_t *rep);
const char *host_link_error(const host_link_t *l);
/* The fusion mode of an INFO or CONFIG report: "gyro", "6D", "9D". */
const char *host_mode_name(uint8_t mode);
/* Frames dropped by the byte-stream transports before they could be read as a report or an
 * answer (broken COBS, a wrong length or kind); the reports' own CRC failures are counted
 * where they are decoded (host_stream_report). */
unsigned long host_link_dropped(const host_link_t *l);

#endif
