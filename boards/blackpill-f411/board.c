/* The STM32F411 "Black Pill" board: the device program (firmware/app) on the chip, with
 *   USB full speed through the OTG_FS port (hal/stm32/otgfs.c, PA11/PA12),
 *   the IMU on I2C1 (PB6 SCL, PB7 SDA, 400 kHz; MPU-6050/6500, ICM-42688-P at 0x68 or
 *   LSM6DSO at 0x6A/0x6B, whichever answers), sampled on time (DWT cycle counter),
 *   the LED on PC13 (active low: lit while the pose is outside the model), the KEY button on
 *   PA0 (to ground: tare), the model in two 16 KiB flash sectors (hal/store), and the
 *   independent watchdog (500 ms). docs/boards/blackpill.md. */
#include <stdint.h>
#include <string.h>

#include "app.h"
#include "board.h"
#include "f411.h"
#include "flashstore.h"
#include "w25q.h"
#include "imu.h"
#include "otgfs.h"
#include "qtrack/hal.h"
#include "qtrack/err.h"
#include "usbd.h"

static app_t app;
static usbd_t usb;
static otgfs_t otg;
static imu_dev_t imu;
static int imu_ok;
static uint32_t rate_hz = 100, next_us;
static int boot_pending;
static uint32_t boot_at_us;
static char serial[25];

/* ---- time: the DWT cycle counter, 96 per microsecond, widened in software ---- */
static uint32_t cyc_last, us_acc, cyc_rem;
uint32_t hal_time_us(void)
{
    uint32_t c = DWT_CYCCNT, d = c - cyc_last + cyc_rem;
    cyc_last = c;
    us_acc += d / (HCLK_HZ / 1000000u), cyc_rem = d % (HCLK_HZ / 1000000u);
    return us_acc;
}

static void delay_ms(uint32_t ms)
{
    uint32_t t0 = hal_time_us();
    while (hal_time_us() - t0 < ms * 1000u) hal_watchdog_kick();
}

__attribute__((noreturn)) void board_reset(void)
{
    SCB_AIRCR = 0x05FA0004u; /* VECTKEY, SYSRESETREQ */
    for (;;) {
    }
}

/* ---- watchdog: LSI ~32 kHz / 32 = 1 kHz ticks ---- */
static void iwdg_start(uint32_t ms)
{
    IWDG_KR = 0x5555u; /* unlock PR and RLR */
    IWDG_PR = 3u;
    IWDG_RLR = ms > 4095u ? 4095u : ms;
    IWDG_KR = 0xCCCCu; /* start: from here only a reset stops it */
    IWDG_KR = 0xAAAAu;
}
void hal_watchdog_kick(void) { IWDG_KR = 0xAAAAu; }

/* ---- GPIO ---- */
static void gpio_mode(uint32_t port, uint32_t pin, uint32_t mode, uint32_t af)
{
    GPIO_MODER(port) = (GPIO_MODER(port) & ~(3u << (2u * pin))) | mode << (2u * pin);
    if (mode == 2u) {
        volatile uint32_t *afr = pin < 8u ? &GPIO_AFRL(port) : &GPIO_AFRH(port);
        uint32_t sh = 4u * (pin & 7u);
        *afr = (*afr & ~(0xFu << sh)) | af << sh;
    }
}

static void gpio_init(void)
{
    RCC_AHB1ENR |= 7u; /* GPIOA, B, C */
    gpio_mode(PORTC, 13, 1, 0);            /* LED */
    GPIO_BSRR(PORTC) = 1u << 13;           /* off (high) */
    gpio_mode(PORTA, 0, 0, 0);             /* KEY */
    GPIO_PUPDR(PORTA) = (GPIO_PUPDR(PORTA) & ~3u) | 1u; /* pull-up: pressed reads 0 */
    gpio_mode(PORTA, 11, 2, 10), gpio_mode(PORTA, 12, 2, 10); /* OTG_FS DM, DP */
    GPIO_OSPEEDR(PORTA) |= (3u << 22) | (3u << 24);
    gpio_mode(PORTB, 6, 2, 4), gpio_mode(PORTB, 7, 2, 4); /* I2C1 SCL, SDA: open drain */
    GPIO_OTYPER(PORTB) |= (1u << 6) | (1u << 7);
    GPIO_PUPDR(PORTB) = (GPIO_PUPDR(PORTB) & ~(0xFu << 12)) | (5u << 12); /* weak pull-ups besides the breakout's */
}

void hal_led(int on) { GPIO_BSRR(PORTC) = on ? 1u << (13 + 16) : 1u << 13; }
int hal_button(void) { return !(GPIO_IDR(PORTA) & 1u); }

/* ---- I2C1 master, polled, every wait bounded ---- */
static int i2c_wait(uint32_t bit)
{
    for (uint32_t g = 0; g < 20000u; g++) {
        uint32_t sr = I2C1_SR1;
        if (sr & ((1u << 10) | (1u << 8) | (1u << 9))) { /* AF, BERR, ARLO */
            I2C1_SR1 = 0, I2C1_CR1 |= 1u << 9;
            return QT_EIO;
        }
        if (sr & bit) return 0;
    }
    I2C1_CR1 |= 1u << 9;
    return QT_ETIMEDOUT;
}

static void i2c_init(void)
{
    RCC_APB1ENR |= 1u << 21;
    I2C1_CR1 = 1u << 15, I2C1_CR1 = 0; /* software reset */
    I2C1_CR2 = 48u;                    /* APB1 MHz */
    I2C1_CCR = (1u << 15) | 40u;       /* fast mode, duty 2: 48 MHz / (3 x 40) = 400 kHz */
    I2C1_TRISE = 48u * 300u / 1000u + 1u; /* 300 ns maximum rise time */
    I2C1_CR1 = 1u;
}

static int i2c_start(uint8_t addr, int rd)
{
    I2C1_CR1 |= 1u << 8;
    if (i2c_wait(1u << 0)) return QT_EIO;
    I2C1_DR = (uint32_t)(addr << 1 | (rd ? 1 : 0));
    if (i2c_wait(1u << 1)) return QT_EIO;
    return 0;
}

typedef struct {
    uint8_t addr;
} i2c_dev_t;

static int bus_write(void *ctx, uint8_t reg, uint8_t v)
{
    const i2c_dev_t *d = ctx;
    if (i2c_start(d->addr, 0)) return QT_EIO;
    (void)I2C1_SR2;
    I2C1_DR = reg;
    if (i2c_wait(1u << 7)) return QT_EIO;
    I2C1_DR = v;
    if (i2c_wait(1u << 2)) return QT_EIO;
    I2C1_CR1 |= 1u << 9;
    return 0;
}

/* RM0383 18.3.3 "Master receiver": ACK cleared before the last byte, STOP after ADDR for one */
static int bus_read(void *ctx, uint8_t reg, uint8_t *buf, uint32_t n)
{
    const i2c_dev_t *d = ctx;
    if (!n) return 0;
    if (i2c_start(d->addr, 0)) return QT_EIO;
    (void)I2C1_SR2;
    I2C1_DR = reg;
    if (i2c_wait(1u << 2)) return QT_EIO;
    I2C1_CR1 |= 1u << 10; /* ACK */
    if (i2c_start(d->addr, 1)) return QT_EIO;
    if (n == 1) I2C1_CR1 &= ~(1u << 10);
    (void)I2C1_SR2;
    if (n == 1) I2C1_CR1 |= 1u << 9;
    for (uint32_t i = 0; i < n; i++) {
        if (i == n - 2u && n >= 2u) {
            if (i2c_wait(1u << 6)) return QT_EIO;
            buf[i] = (uint8_t)I2C1_DR;
            I2C1_CR1 = (I2C1_CR1 & ~(1u << 10)) | (1u << 9); /* NACK and STOP for the last */
            continue;
        }
        if (i2c_wait(1u << 6)) return QT_EIO;
        buf[i] = (uint8_t)I2C1_DR;
    }
    return 0;
}

static i2c_dev_t imu_addr, imu2_addr;
static const imu_bus_t imu_bus = {bus_read, bus_write, &imu_addr}, imu2_bus = {bus_read, bus_write, &imu2_addr};
/* a second IMU on the same bus at the first one's other address (AD0 / SA0 the other way):
 * the reference segment's (docs/boards/blackpill.md, "Two IMUs") */
static imu_dev_t imu2;
static int imu2_ok, mov_due; /* the moving sample of the instant whose reference sample went out */
static uint32_t tick_us;

static void imu_probe(void)
{
    for (unsigned i = 0; i < imu_ncandidates && !imu_ok; i++) {
        imu_addr.addr = imu_candidates[i].addr;
        imu_ok = imu_init(&imu, imu_candidates[i].chip, &imu_bus, rate_hz) == QT_OK;
    }
    for (unsigned i = 0; i < imu_ncandidates && imu_ok && !imu2_ok; i++) {
        if (imu_candidates[i].addr != (imu_addr.addr ^ 1u)) continue;
        imu2_addr.addr = imu_candidates[i].addr;
        imu2_ok = imu_init(&imu2, imu_candidates[i].chip, &imu2_bus, rate_hz) == QT_OK;
    }
}

/* ---- hal.h: IMU, sampled when its period is due (the reference's sample of an instant first) ---- */
int hal_imu_read(hal_imu_sample_t *s)
{
    if (!imu_ok) return 0;
    memset(s, 0, sizeof *s);
    if (!mov_due) {
        uint32_t now = hal_time_us();
        if ((int32_t)(now - next_us) < 0) return 0;
        next_us += 1000000u / rate_hz;
        if ((int32_t)(now - next_us) > 0) next_us = now; /* fell behind: no burst of old samples */
        tick_us = now;
        /* a reference that does not answer: the moving sample still comes (the app flags it lost) */
        if (imu2_ok && imu_read(&imu2, s) == QT_OK) {
            s->t_us = tick_us, s->sensor = HAL_IMU_REF, mov_due = 1;
            return 1;
        }
        memset(s, 0, sizeof *s);
    }
    mov_due = 0;
    if (imu_read(&imu, s) != QT_OK) return QT_EIO;
    s->t_us = tick_us;
    return 1;
}

int hal_imu_count(void) { return imu2_ok ? 2 : 1; }

int hal_imu_set_rate(uint32_t hz)
{
    if (!imu_ok || hz < 1 || hz > 1000u || imu_init(&imu, imu.chip, &imu_bus, hz) != QT_OK) return 0;
    if (imu2_ok && imu_init(&imu2, imu2.chip, &imu2_bus, hz) != QT_OK) return 0; /* one rate for the pair */
    rate_hz = imu.rate_hz;
    return (int)rate_hz;
}
const char *hal_imu_name(void) { return imu_ok ? imu_chip_name(imu.chip) : "none"; }

/* ---- bootloader: after the SET_REPORT's status stage, so the host sees it accepted ---- */
void hal_enter_bootloader(void) { boot_pending = 1, boot_at_us = hal_time_us(); }
const char *hal_board_name(void) { return "blackpill-f411"; }
const char *hal_serial(void) { return serial; }

/* ---- model store: flash sectors 1 and 2, erased and programmed from RAM ---- */
extern const uint8_t _store0[], _store1[];

__attribute__((section(".ramfunc"), noinline)) static int flash_wait(void)
{
    while (FLASH_SR & (1u << 16)) IWDG_KR = 0xAAAAu; /* a 16 KiB erase takes up to 0.5 s */
    uint32_t err = FLASH_SR & 0xF2u;
    FLASH_SR = err | 1u;
    return err ? -1 : 0;
}

__attribute__((section(".ramfunc"), noinline)) static int flash_erase_sector(uint32_t sector)
{
    FLASH_KEYR = FLASH_KEY1, FLASH_KEYR = FLASH_KEY2;
    FLASH_CR = (2u << 8) | (1u << 1) | (sector << 3); /* x32, SER, the sector */
    FLASH_CR |= 1u << 16;
    int rc = flash_wait(); /* a 128 KiB sector: 1-2 s (4 s at most), the watchdog kicked meanwhile */
    FLASH_CR = 1u << 31; /* lock */
    return rc;
}

/* n words at addr, each assembled from 4 bytes (no library call from RAM code) */
__attribute__((section(".ramfunc"), noinline)) static int flash_program(uintptr_t addr, const uint8_t *b, uint32_t n)
{
    int rc = 0;
    FLASH_KEYR = FLASH_KEY1, FLASH_KEYR = FLASH_KEY2;
    FLASH_CR = (2u << 8) | 1u; /* x32, PG */
    for (uint32_t i = 0; i < n && !rc; i++, b += 4) {
        *(volatile uint32_t *)(addr + 4u * i) = (uint32_t)b[0] | (uint32_t)b[1] << 8 | (uint32_t)b[2] << 16 | (uint32_t)b[3] << 24;
        rc = flash_wait();
    }
    FLASH_CR = 1u << 31;
    return rc;
}

static int f_erase(void *ctx, int slot) { return (void)ctx, flash_erase_sector(1u + (uint32_t)slot); }
static int f_program(void *ctx, int slot, uint32_t off, uint32_t w)
{
    (void)ctx;
    uint8_t b[4] = {(uint8_t)w, (uint8_t)(w >> 8), (uint8_t)(w >> 16), (uint8_t)(w >> 24)};
    return flash_program((slot ? (uintptr_t)_store1 : (uintptr_t)_store0) + off, b, 1);
}

static const fstore_t store = {NULL, 16384u, {_store0, _store1}, f_erase, f_program};
int hal_store_write(const uint8_t *d, uint32_t len) { return fstore_write(&store, d, len); }
uint32_t hal_store_read(uint8_t *d, uint32_t cap) { return fstore_read(&store, d, cap); }

/* ---- the sample log: a W25Q chip on the WeAct footprint (SPI1: PA4 CS, PA5 SCK, PA6 MISO,
 * PA7 MOSI; mode 0, 24 MHz), else flash sectors 6 and 7 (2 x 128 KiB) ---- */
extern const uint8_t _logflash[];

static int spi_byte(uint8_t out, uint8_t *in)
{
    uint32_t g = 0;
    while (!(SPI1_SR & 2u))
        if (++g > 10000u) return QT_ETIMEDOUT;
    *(volatile uint8_t *)&SPI1_DR = out;
    while (!(SPI1_SR & 1u))
        if (++g > 20000u) return QT_ETIMEDOUT;
    *in = *(volatile uint8_t *)&SPI1_DR;
    return 0;
}

static int spi_xfer(void *ctx, const uint8_t *tx, uint32_t ntx, uint8_t *rx, uint32_t nrx)
{
    (void)ctx;
    uint8_t d;
    int rc = 0;
    GPIO_BSRR(PORTA) = 1u << (4 + 16); /* CS low */
    for (uint32_t i = 0; i < ntx && !rc; i++) rc = spi_byte(tx[i], &d);
    for (uint32_t i = 0; i < nrx && !rc; i++) rc = spi_byte(0xFF, &rx[i]);
    while (SPI1_SR & (1u << 7)) {
    }
    GPIO_BSRR(PORTA) = 1u << 4; /* CS high: at least 50 ns before the next command (tSHSL) */
    for (volatile int k = 0; k < 8; k++) {
    }
    return rc;
}

static void spi_delay_us(void *ctx, uint32_t us)
{
    (void)ctx;
    uint32_t t0 = hal_time_us();
    while (hal_time_us() - t0 < us) {
    }
}

static const w25q_bus_t spi_bus = {spi_xfer, spi_delay_us, NULL};
static w25q_t chip;

static int ext_read(void *c, uint32_t a, uint8_t *b, uint32_t n) { return (void)c, w25q_read(&chip, a, b, n); }
static int ext_program(void *c, uint32_t a, const uint8_t *d, uint32_t n) { return (void)c, w25q_program(&chip, a, d, n); }
static int ext_erase(void *c, uint32_t s) { return (void)c, w25q_erase_sector(&chip, s * W25Q_SECTOR); }

static int int_read(void *c, uint32_t a, uint8_t *b, uint32_t n) { return (void)c, memcpy(b, _logflash + a, n), 0; }
static int int_program(void *c, uint32_t a, const uint8_t *d, uint32_t n)
{
    (void)c;
    return n % 4u ? QT_EINVAL : flash_program((uintptr_t)_logflash + a, d, n / 4u);
}
static int int_erase(void *c, uint32_t s) { return (void)c, s > 1u ? QT_EINVAL : flash_erase_sector(6u + s); }

const qt_log_flash_t *hal_log_flash(void)
{
    static qt_log_flash_t fl;
    static int probed;
    if (!probed) {
        probed = 1;
        RCC_APB2ENR |= 1u << 12; /* SPI1 */
        GPIO_BSRR(PORTA) = 1u << 4, gpio_mode(PORTA, 4, 1, 0); /* CS, high */
        gpio_mode(PORTA, 5, 2, 5), gpio_mode(PORTA, 6, 2, 5), gpio_mode(PORTA, 7, 2, 5);
        GPIO_OSPEEDR(PORTA) |= (3u << 8) | (3u << 10) | (3u << 14);
        GPIO_PUPDR(PORTA) = (GPIO_PUPDR(PORTA) & ~(3u << 12)) | (1u << 12); /* MISO pulled up: no chip reads FF */
        SPI1_CR1 = (1u << 2) | (1u << 3) | (1u << 8) | (1u << 9); /* master, /4 (24 MHz), software CS */
        SPI1_CR1 |= 1u << 6;
        if (w25q_init(&chip, &spi_bus) == 0)
            fl = (qt_log_flash_t){NULL, W25Q_SECTOR, chip.size / W25Q_SECTOR, ext_read, ext_program, ext_erase};
        else
            fl = (qt_log_flash_t){NULL, 128u * 1024u, 2u, int_read, int_program, int_erase};
    }
    return &fl;
}

/* ---- USB: interface 0 carries the protocol's reports, interface 1 the HID sensor ---- */
int hal_link_send_input(const uint8_t *r, uint16_t len) { return usbd_send_report(&usb, 0, r, len); }

static uint32_t sensor_last_us;
static int hid_get(void *a, uint8_t iface, uint8_t type, uint8_t id, uint8_t *buf, uint16_t cap)
{
    (void)a;
    if (cap < QT_PROTO_REPORT_LEN) return QT_ENOMEM;
    if (iface == 0 && type == USBD_REPORT_FEATURE) return app_get_feature(&app, id, buf);
    if (iface == 1 && id == QT_PROTO_SENSOR_FEATURE_ID && type == USBD_REPORT_FEATURE) return app_sensor_get_feature(&app, buf);
    if (iface == 1 && id == QT_PROTO_SENSOR_INPUT_ID && type == USBD_REPORT_INPUT) return app_sensor_input(&app, buf, 1);
    return QT_ENOENT;
}

static int hid_set(void *a, uint8_t iface, uint8_t type, uint8_t id, const uint8_t *d, uint16_t n)
{
    (void)a;
    if (iface == 0 && type == USBD_REPORT_FEATURE) return app_set_feature(&app, d, n) == 0 ? 0 : QT_EINVAL;
    if (iface == 1 && id == QT_PROTO_SENSOR_FEATURE_ID && type == USBD_REPORT_FEATURE) return app_sensor_set_feature(&app, d, n);
    return QT_ENOENT;
}

static const usbd_hid_app_t hid_app = {NULL, hid_get, hid_set, NULL};

static void serial_from_uid(void)
{
    static const char hex[] = "0123456789ABCDEF";
    const volatile uint8_t *uid = (const volatile uint8_t *)UID_BASE;
    for (int i = 0; i < 12; i++) serial[2 * i] = hex[uid[i] >> 4], serial[2 * i + 1] = hex[uid[i] & 15u];
    serial[24] = '\0';
}

int main(void)
{
    DEMCR |= 1u << 24, DWT_CYCCNT = 0, DWT_CTRL |= 1u;
    iwdg_start(500);
    gpio_init();
    serial_from_uid();
    i2c_init();
    imu_probe();
    /* no magnetometer on these chips; stored settings (qtrack config) win */
    /* a second IMU found: the relative pose by default (qtrack config --ref off for the one) */
    const qt_proto_config_t c0 = {100, QT_PROTO_MODE_6D, QT_PROTO_STREAM_ORIENT, QT_PROTO_MOUNT_IDENTITY, 0,
                                  (uint8_t)imu2_ok, QT_PROTO_MOUNT_IDENTITY, {0}};
    app_init(&app, &c0);
    RCC_AHB2ENR |= 1u << 7; /* OTG_FS, 48 MHz from PLLQ */
    otgfs_init(&otg, &usb, delay_ms);
    usbd_init(&usb, &otg.port, &hid_app, serial);
    next_us = hal_time_us();
    for (;;) {
        otgfs_poll(&otg);
        (void)app_poll(&app); /* kicks the watchdog */
        uint32_t now = hal_time_us();
        app_button(&app, hal_button(), now);
        if (usb.state == USBD_CONFIGURED && now - sensor_last_us >= app.sensor_interval_ms * 1000u) {
            uint8_t sr[QT_PROTO_SENSOR_INPUT_LEN];
            if (!app_sensor_input(&app, sr, 0) || usbd_send_report(&usb, 1, sr, sizeof sr) == 0) sensor_last_us = now;
        }
        if (boot_pending && now - boot_at_us > 50000u) { /* 50 ms: the status stage is long done */
            board_boot_request = BOARD_BOOT_MAGIC;
            board_reset();
        }
    }
}
