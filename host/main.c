/* qtrack: the host tool. */
#include <errno.h>
#include <stdio.h>
#include <string.h>

#include "cmd.h"

#ifndef QTRACK_VERSION
#define QTRACK_VERSION "0"
#endif

typedef struct {
    const char *name;
    int (*run)(int argc, char **argv);
    const char *summary;
} cmd_entry_t;

static const cmd_entry_t commands[] = {
    {"integrate", cmd_integrate, "integrate gyro rates or angle increments to orientations (Tait)"},
    {"sim", cmd_sim, "simulated IMU recordings with exact truth (scenarios, noise profiles)"},
    {"sim-device", cmd_sim_device, "a simulated board that stays up between commands (start, stop, list)"},
    {"fuse", cmd_fuse, "drift-corrected orientation (bias, gravity, magnetometer) from IMU data"},
    {"eval-orientation", cmd_eval_orientation, "orientation RMSE against a reference (BROAD definitions)"},
    {"calibrate-gyro", cmd_calibrate_gyro, "the gyro bias from a recording of the sensor lying still"},
    {"calibrate-acc", cmd_calibrate_acc, "accelerometer offset and scale from six still faces in a recording"},
    {"calibrate-mag", cmd_calibrate_mag, "fit magnetometer hard/soft iron from a recording"},
    {"calibrate", cmd_calibrate, "calibrate a device step by step (--gyro, --acc, --mag) and upload"},
    {"learn", cmd_learn, "learn a joint-limit model (quaternion volume) from poses"},
    {"check", cmd_check, "check poses against a joint-limit model"},
    {"eval-limits", cmd_eval_limits, "true positives on held-out poses, share of rotation space, size, cost"},
    {"list", cmd_list, "list qtrack devices on USB"},
    {"info", cmd_info, "show a device's board, IMU, firmware, rate and limit model"},
    {"stream", cmd_stream, "stream orientations from a device: live status line, CSV log"},
    {"tare", cmd_tare, "make the current pose the device's reference"},
    {"view", cmd_view, "a live page in the browser: the body, the quaternion ball, the limit, the stream"},
    {"config", cmd_config, "a device's rate, fusion mode, mount matrix and calibration"},
    {"record", cmd_record, "record training poses from a device for learn (t,qw,qx,qy,qz)"},
    {"download", cmd_download, "read back the sample log the device recorded on its own (sessions, CSV)"},
    {"upload", cmd_upload, "upload a joint-limit model to a device (CRC read back)"},
    {"frame", cmd_frame, "quaternion frames along a curve: Frenet, parallel transport, minimal twist"},
    {"plot", cmd_plot, "the quaternion pictures of a log (unit ball, q0-qx-qz view, time series)"},
    {"flash", cmd_flash, "write a Black Pill firmware image through its ROM DFU bootloader (dfu-util)"},
    {"descriptor", cmd_descriptor, "print the HID report descriptors the firmware sends"},
    {"demo", cmd_demo, "the main job on the simulated board: learn a limit, upload it, stream, plot"},
};

static void usage(FILE *f)
{
    fprintf(f, "usage: qtrack COMMAND [OPTIONS]   (qtrack COMMAND --help for each)\n\ncommands:\n");
    for (size_t i = 0; i < sizeof commands / sizeof commands[0]; i++)
        fprintf(f, "  %-16s %s\n", commands[i].name, commands[i].summary);
    fprintf(f, "\nConventions: quaternions (w,x,y,z), Hamilton, body -> ENU world; seconds, rad/s.\n"
               "Exit codes: 0 ok, 1 failure, 2 bad usage or bad input.\n");
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        usage(stderr);
        return 2;
    }
    if (!strcmp(argv[1], "-h") || !strcmp(argv[1], "--help") || !strcmp(argv[1], "help")) {
        usage(stdout);
        return 0;
    }
    if (!strcmp(argv[1], "--version")) {
        printf("qtrack %s\n", QTRACK_VERSION);
        return 0;
    }
    for (size_t i = 0; i < sizeof commands / sizeof commands[0]; i++)
        if (!strcmp(argv[1], commands[i].name)) {
            int rc = commands[i].run(argc - 1, argv + 1);
            /* a result printed on stdout that could not be written is a failure (a full disk,
             * /dev/full, a closed pipe), never exit 0 with the report lost */
            if (fflush(stdout) != 0 || ferror(stdout)) {
                fprintf(stderr, "qtrack %s: cannot write the output: %s\n", argv[1], strerror(errno ? errno : EIO));
                if (rc == 0) rc = 1;
            }
            return rc;
        }
    fprintf(stderr, "qtrack: unknown command '%s'\n\n", argv[1]);
    usage(stderr);
    return 2;
}
