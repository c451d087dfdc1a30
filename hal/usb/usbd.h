/* qtrack portable USB device stack (full speed, one configuration, two HID interfaces).
 *
 * The stack owns the descriptors and the control pipe (USB 2.0 chapter 9 and HID 1.11
 * class requests); a controller adds only a port (usbd_port_t): queue a packet on EP0,
 * stall EP0, arm EP0 OUT, set the address, open and write an interrupt endpoint. The port
 * calls back with usbd_reset / usbd_setup / usbd_ep0_out / usbd_ep0_in_done. No dynamic
 * memory; one usbd_t per device. Prefix usbd_.
 *
 * Interfaces: 0 vendor HID (proto.h reports, EP 0x81, 64 bytes, every 1 ms); 1 HID Sensor
 * Device Orientation (EP 0x82, 32 bytes, every 4 ms).
 */
#ifndef QTRACK_USBD_H
#define QTRACK_USBD_H

#include <stdint.h>
#include "qtrack/proto.h"

#define USBD_BCD_DEVICE 0x0100
#define USBD_EP0_SIZE 64
#define USBD_EP_VENDOR 0x81
#define USBD_EP_SENSOR 0x82
/* The interrupt endpoints: max packet size (bytes) and polling interval (ms), once for the
 * descriptors and for opening them. */
#define USBD_EP_VENDOR_MPS 64 /* one vendor report a packet */
#define USBD_EP_VENDOR_IVAL 1
#define USBD_EP_SENSOR_MPS 32 /* the HID sensor input report fits */
#define USBD_EP_SENSOR_IVAL 4
#define USBD_NUM_IFACES 2

/* Where a control transfer is (USB 2.0 chapter 8.5.3). */
typedef enum {
    USBD_STAGE_IDLE = 0,   /* waiting for a SETUP */
    USBD_STAGE_DATA_IN,    /* sending the data of a control read */
    USBD_STAGE_STATUS_OUT, /* control read done: the host's zero-length OUT ends it */
    USBD_STAGE_DATA_OUT,   /* receiving the data of a control write */
    USBD_STAGE_STATUS_IN,  /* control write (or no data) done: our zero-length IN ends it */
} usbd_stage_t;

typedef struct {
    void *ctx;
    /* queue one IN packet on EP0 (len <= USBD_EP0_SIZE; 0 is a zero-length packet) */
    void (*ep0_in)(void *ctx, const uint8_t *data, uint16_t len);
    void (*ep0_stall)(void *ctx);           /* stall both directions until the next SETUP */
    void (*ep0_out_arm)(void *ctx);         /* accept the next OUT packet (data or status) */
    void (*set_address)(void *ctx, uint8_t addr);
    void (*ep_open)(void *ctx, uint8_t ep, uint16_t mps, uint8_t interval);
    int (*ep_in)(void *ctx, uint8_t ep, const uint8_t *data, uint16_t len); /* 0 or -1 busy */
    void (*ep_stall)(void *ctx, uint8_t ep, int on);
    /* 1: the controller wants the new address at SETUP time and applies it itself after the
     * status stage (STM32 OTG_FS DCFG.DAD); 0: the stack sets it after the status stage */
    uint8_t address_at_setup;
} usbd_port_t;

/* HID report types (HID 1.11, 7.2.1) */
#define USBD_REPORT_INPUT 1
#define USBD_REPORT_OUTPUT 2
#define USBD_REPORT_FEATURE 3

typedef struct {
    void *app;
    /* GET_REPORT: fill buf (report ID first) and return its length, or < 0 to stall */
    int (*get_report)(void *app, uint8_t iface, uint8_t type, uint8_t id, uint8_t *buf, uint16_t cap);
    /* SET_REPORT: data includes the report ID; 0 accepted, < 0 stall */
    int (*set_report)(void *app, uint8_t iface, uint8_t type, uint8_t id, const uint8_t *data, uint16_t len);
    void (*configured)(void *app, uint8_t config);
} usbd_hid_app_t;

typedef enum { USBD_DEFAULT, USBD_ADDRESS, USBD_CONFIGURED } usbd_state_t;

typedef struct {
    const usbd_port_t *port;
    const usbd_hid_app_t *app;
    char serial[25];
    usbd_state_t state;
    uint8_t config, address, pending_address;
    uint8_t idle[USBD_NUM_IFACES];
    uint8_t halted_vendor, halted_sensor;
    /* control transfer in progress */
    uint8_t setup[8];
    uint8_t buf[256];
    uint16_t len, sent, out_len;
    usbd_stage_t stage;
    uint8_t zlp;
    uint32_t stalls;
} usbd_t;

void usbd_init(usbd_t *d, const usbd_port_t *port, const usbd_hid_app_t *app, const char *serial);
void usbd_reset(usbd_t *d);
void usbd_setup(usbd_t *d, const uint8_t setup[8]);
void usbd_ep0_out(usbd_t *d, const uint8_t *data, uint16_t len);
void usbd_ep0_in_done(usbd_t *d);
/* Sends an input report on the interface's interrupt endpoint: 0, or -1 (not configured,
 * halted or busy). */
int usbd_send_report(usbd_t *d, uint8_t iface, const uint8_t *report, uint16_t len);

/* The descriptors as sent (for tests and `qtrack descriptor`); length in *len. */
const uint8_t *usbd_device_desc(uint16_t *len);
const uint8_t *usbd_config_desc(uint16_t *len);

#endif
