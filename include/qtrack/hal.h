/* qtrack hardware abstraction: the one interface a board implements, a plain set of
 * functions per concern, chosen at link time: each board (boards/) implements it, with the
 * chip drivers, controller ports and stores of hal/. The device program (firmware/app) calls
 * only these. Prefix hal_. Fallible calls return 0 or a negative qt_err_t (err.h).
 * Units: SI (rad/s, m/s^2, uT), time in microseconds (uint32, wrapping). */
#ifndef QTRACK_HAL_H
#define QTRACK_HAL_H

#include <stdint.h>

#include "qtrack/log.h"

/* ---- IMU ---- */
#define HAL_IMU_GSAT 0x01 /* a gyro axis at full scale */
#define HAL_IMU_ASAT 0x02 /* an accelerometer axis at full scale */
#define HAL_IMU_MAG 0x04  /* m holds a magnetometer reading */

typedef struct {
    uint32_t t_us;   /* sample time, device clock */
    float g[3];      /* rad/s, body frame */
    float a[3];      /* m/s^2, specific force */
    float m[3];      /* uT (valid with HAL_IMU_MAG) */
    uint8_t flags;   /* HAL_IMU_* */
    uint8_t sensor;  /* HAL_IMU_MOVING (the one IMU of a one-sensor board) or HAL_IMU_REF */
} hal_imu_sample_t;
#define HAL_IMU_MOVING 0 /* the moving segment's IMU: the upper arm, a joystick's stick */
#define HAL_IMU_REF 1    /* the reference segment's: the thorax, the stick's base */

/* 1: a sample was read (of either sensor: s->sensor says which; a board with two reads the
 * reference's sample of an instant before the moving one's); 0: none ready; < 0: bus error
 * (counted by the caller). */
int hal_imu_read(hal_imu_sample_t *s);
/* How many IMUs the board has: 1, or 2 with a reference IMU (the device program's relative
 * pose, CONFIG ref; docs/boards.md says on which bus and address). */
int hal_imu_count(void);
/* The IMU's sample rate in Hz; 0 on failure. */
int hal_imu_set_rate(uint32_t hz);
const char *hal_imu_name(void);

/* ---- clock, LED, button, watchdog ---- */
uint32_t hal_time_us(void);
void hal_led(int on);
int hal_button(void); /* 1 pressed */
void hal_watchdog_kick(void);
void hal_enter_bootloader(void);

/* ---- link to the host ---- */
/* Sends an input report (proto.h, 64 bytes); 0, or QT_EBUSY when the link is busy (a negative qt_err_t on failure). */
int hal_link_send_input(const uint8_t *report, uint16_t len);
/* Board identity for the INFO report. */
const char *hal_board_name(void);
const char *hal_serial(void);

/* ---- persistent store (the limit model, settings and calibration) ---- */
/* The largest limit model the board keeps, bytes: the device program's buffers and the
 * store are this size. Boards with little RAM set it smaller (QTRACK_APP_DEFS). */
#ifndef HAL_MODEL_MAX
#define HAL_MODEL_MAX 4096
#endif
/* What the store holds: the model and the device's settings and calibration (app.h). */
#define HAL_STORE_MAX (HAL_MODEL_MAX + 224)
/* 0 stored, or a negative qt_err_t (the previous contents stay valid). */
int hal_store_write(const uint8_t *data, uint32_t len);
/* Length read (0 if empty), at most cap bytes. */
uint32_t hal_store_read(uint8_t *data, uint32_t cap);

/* ---- the sample log's flash (qtrack/log.h) ---- */
/* The erase units the device's own sample log lives in, or NULL where the board has none
 * (recording then only marks the stream). */
const qt_log_flash_t *hal_log_flash(void);

#endif
