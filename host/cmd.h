/* Subcommands of the qtrack tool, one file each (cmd_<name>.c; stream and record share one,
 * so do list and info), each parse -> run. Each returns the process exit code:
 * 0 success, 1 failure of the work (I/O, device), 2 bad usage or bad input. */
#ifndef QTRACK_HOST_CMD_H
#define QTRACK_HOST_CMD_H

int cmd_integrate(int argc, char **argv);
int cmd_demo(int argc, char **argv);
int cmd_sim(int argc, char **argv);
int cmd_learn(int argc, char **argv);
int cmd_check(int argc, char **argv);
int cmd_eval_limits(int argc, char **argv);
int cmd_descriptor(int argc, char **argv);
int cmd_flash(int argc, char **argv);
int cmd_fuse(int argc, char **argv);
int cmd_eval_orientation(int argc, char **argv);
int cmd_calibrate_mag(int argc, char **argv);
int cmd_calibrate_gyro(int argc, char **argv);
int cmd_calibrate_acc(int argc, char **argv);
int cmd_calibrate(int argc, char **argv);
int cmd_config(int argc, char **argv);
int cmd_plot(int argc, char **argv);
int cmd_list(int argc, char **argv);
int cmd_info(int argc, char **argv);
int cmd_stream(int argc, char **argv);
int cmd_record(int argc, char **argv);
int cmd_tare(int argc, char **argv);
int cmd_upload(int argc, char **argv);
int cmd_download(int argc, char **argv);
int cmd_sim_device(int argc, char **argv);
int cmd_frame(int argc, char **argv);
int cmd_view(int argc, char **argv);

#endif
