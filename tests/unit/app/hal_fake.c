/* The unit tests' board (hal_fake.h). */
#include "hal_fake.h"

#include <string.h>

#include "qtrack/hal.h"

hal_fake_t hal_fake = {100, 0, 0, 0, NULL, {0}, 0, {0}, 0, 0};

int hal_imu_read(hal_imu_sample_t *s) { return (void)s, 0; }
int hal_imu_set_rate(uint32_t hz) { return (int)(hal_fake.rate = hz); }
int hal_imu_count(void) { return hal_fake.nimu ? hal_fake.nimu : 1; }
const char *hal_imu_name(void) { return "fake"; }
uint32_t hal_time_us(void) { return hal_fake.t_us; }
void hal_led(int on) { hal_fake.led = on; }
int hal_button(void) { return 0; }
void hal_watchdog_kick(void) {}
void hal_enter_bootloader(void) { hal_fake.boot = 1; }
int hal_link_send_input(const uint8_t *r, uint16_t len)
{
    if (hal_fake.send) return hal_fake.send(r, len);
    memcpy(hal_fake.last, r, len < 64 ? len : 64), hal_fake.sent++;
    return 0;
}
const char *hal_board_name(void) { return "sbc-linux"; }
const char *hal_serial(void) { return "SN42"; }
int hal_store_write(const uint8_t *d, uint32_t len)
{
    if (len > sizeof hal_fake.store) return -1;
    memcpy(hal_fake.store, d, len), hal_fake.store_len = len;
    return 0;
}
uint32_t hal_store_read(uint8_t *d, uint32_t cap)
{
    if (hal_fake.store_len > cap) return 0;
    memcpy(d, hal_fake.store, hal_fake.store_len);
    return hal_fake.store_len;
}

