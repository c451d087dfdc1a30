/* The HID report descriptors (proto.h, docs/protocol.md), item by item. */
#include "qtrack/proto.h"

/* Interface 0: the vendor collection. Every report is 63 opaque bytes after its ID; the
 * fields inside are those of proto.h, protected by their own CRC-16. */
#define VENDOR_REPORT(id, main) 0x85, id, 0x09, id, main, 0x02
const uint8_t qt_proto_hid_vendor_desc[] = {
    0x06, 0x00, 0xFF,       /* Usage Page (Vendor 0xFF00) */
    0x09, 0x01,             /* Usage (1) */
    0xA1, 0x01,             /* Collection (Application) */
    0x15, 0x00,             /*   Logical Minimum (0) */
    0x26, 0xFF, 0x00,       /*   Logical Maximum (255) */
    0x75, 0x08,             /*   Report Size (8) */
    0x95, 0x3F,             /*   Report Count (63) */
    VENDOR_REPORT(QT_PROTO_ID_SAMPLES, 0x81), /* Input (Data,Var,Abs) */
    VENDOR_REPORT(QT_PROTO_ID_RAW, 0x81),
    VENDOR_REPORT(QT_PROTO_ID_SEGMENTS, 0x81),
    VENDOR_REPORT(QT_PROTO_ID_INFO, 0xB1),    /* Feature (Data,Var,Abs) */
    VENDOR_REPORT(QT_PROTO_ID_CONFIG, 0xB1),
    VENDOR_REPORT(QT_PROTO_ID_TARE, 0xB1),
    VENDOR_REPORT(QT_PROTO_ID_MODEL, 0xB1),
    VENDOR_REPORT(QT_PROTO_ID_RECORD, 0xB1),
    VENDOR_REPORT(QT_PROTO_ID_STATUS, 0xB1),
    VENDOR_REPORT(QT_PROTO_ID_BOOT, 0xB1),
    VENDOR_REPORT(QT_PROTO_ID_CALIB, 0xB1),
    VENDOR_REPORT(QT_PROTO_ID_LOG, 0xB1),
    0xC0,                   /* End Collection */
};
const uint16_t qt_proto_hid_vendor_desc_len = sizeof qt_proto_hid_vendor_desc;

/* Interface 1: HID Sensor page, Device Orientation (0x20008A) as a physical collection,
 * which makes Linux bind hid-sensor-hub and then hid-sensor-rotation ("HID-SENSOR-20008a").
 * Every selector array has Logical Minimum 1: the value is 1 + the selector's index, which is
 * what the HID specification's array rule gives and what Linux's hid-sensor code writes
 * whatever the descriptor says (seen in tests/kernel: D0 = 2, D4 = 6 with a minimum of 0). */
#define SEL(lo, hi) 0x0A, lo, hi /* Usage (selector), 2-byte usage on page 0x20 */
const uint8_t qt_proto_hid_sensor_desc[] = {
    0x05, 0x20,                         /* Usage Page (Sensor) */
    0x09, 0x8A,                         /* Usage (Orientation: Device Orientation) */
    0xA1, 0x00,                         /* Collection (Physical) */
    /* ---- feature, report ID 1: the properties ---- */
    0x85, QT_PROTO_SENSOR_FEATURE_ID,   /*   Report ID (1) */
    0x0A, 0x16, 0x03,                   /*   Usage (Property: Reporting State) */
    0x15, 0x01, 0x25, 0x06, 0x75, 0x08, 0x95, 0x01, /* Logical 1..6, 8 bits, 1 */
    0xA1, 0x02,                         /*   Collection (Logical) */
    SEL(0x40, 0x08), SEL(0x41, 0x08), SEL(0x42, 0x08), /* no events, all events, threshold */
    SEL(0x43, 0x08), SEL(0x44, 0x08), SEL(0x45, 0x08), /* the same with wake */
    0xB1, 0x00,                         /*     Feature (Data,Array,Abs) */
    0xC0,                               /*   End Collection */
    0x0A, 0x19, 0x03,                   /*   Usage (Property: Power State) */
    0x15, 0x01, 0x25, 0x06, 0x75, 0x08, 0x95, 0x01,
    0xA1, 0x02,                         /*   Collection (Logical) */
    SEL(0x50, 0x08), SEL(0x51, 0x08), SEL(0x52, 0x08), /* undefined, D0 full power, D1 low */
    SEL(0x53, 0x08), SEL(0x54, 0x08), SEL(0x55, 0x08), /* D2 standby with wake, D3 sleep, D4 off */
    0xB1, 0x00,                         /*     Feature (Data,Array,Abs) */
    0xC0,                               /*   End Collection */
    0x0A, 0x01, 0x02,                   /*   Usage (Sensor State) */
    0x15, 0x01, 0x25, 0x07, 0x75, 0x08, 0x95, 0x01,
    0xA1, 0x02,                         /*   Collection (Logical) */
    SEL(0x00, 0x08), SEL(0x01, 0x08), SEL(0x02, 0x08), SEL(0x03, 0x08), /* unknown, ready, n/a, no data */
    SEL(0x04, 0x08), SEL(0x05, 0x08), SEL(0x06, 0x08),                  /* initializing, denied, error */
    0xB1, 0x00,                         /*     Feature (Data,Array,Abs) */
    0xC0,                               /*   End Collection */
    0x0A, 0x0E, 0x03,                   /*   Usage (Property: Report Interval), ms */
    0x15, 0x00, 0x27, 0xFF, 0xFF, 0xFF, 0x7F, /* Logical 0 .. 0x7FFFFFFF */
    0x75, 0x20, 0x95, 0x01,             /*   32 bits, 1 */
    0x55, 0x00,                         /*   Unit Exponent (0) */
    0xB1, 0x02,                         /*   Feature (Data,Var,Abs) */
    0x0A, 0x04, 0x03,                   /*   Usage (Property: Minimum Report Interval), ms */
    0xB1, 0x03,                         /*   Feature (Const,Var,Abs): read-only */
    0x0A, 0x83, 0x14,                   /*   Usage (Orientation Quaternion | Change Sensitivity Absolute) */
    0x15, 0x00, 0x26, 0x10, 0x27,       /*   Logical 0 .. 10000 */
    0x75, 0x10, 0x95, 0x01,             /*   16 bits, 1 */
    0x55, 0x0C,                         /*   Unit Exponent (-4) */
    0xB1, 0x02,                         /*   Feature (Data,Var,Abs) */
    /* ---- input, report ID 2: the reading ---- */
    0x85, QT_PROTO_SENSOR_INPUT_ID,     /*   Report ID (2) */
    0x0A, 0x01, 0x02,                   /*   Usage (Sensor State) */
    0x15, 0x01, 0x25, 0x07, 0x75, 0x08, 0x95, 0x01,
    0xA1, 0x02,                         /*   Collection (Logical) */
    SEL(0x00, 0x08), SEL(0x01, 0x08), SEL(0x02, 0x08), SEL(0x03, 0x08),
    SEL(0x04, 0x08), SEL(0x05, 0x08), SEL(0x06, 0x08),
    0x81, 0x00,                         /*     Input (Data,Array,Abs) */
    0xC0,                               /*   End Collection */
    0x0A, 0x02, 0x02,                   /*   Usage (Sensor Event) */
    0x15, 0x01, 0x25, 0x06, 0x75, 0x08, 0x95, 0x01,
    0xA1, 0x02,                         /*   Collection (Logical) */
    SEL(0x10, 0x02), SEL(0x11, 0x02), SEL(0x12, 0x02), /* unknown, state changed, property changed */
    SEL(0x13, 0x02), SEL(0x14, 0x02), SEL(0x15, 0x02), /* data updated, poll response, change sensitivity */
    0x81, 0x00,                         /*     Input (Data,Array,Abs) */
    0xC0,                               /*   End Collection */
    0x0A, 0x83, 0x04,                   /*   Usage (Data: Orientation Quaternion), x, y, z, w */
    0x17, 0x00, 0x1F, 0x0A, 0xFA,       /*   Logical Minimum (-100000000) */
    0x27, 0x00, 0xE1, 0xF5, 0x05,       /*   Logical Maximum (100000000) */
    0x75, 0x20, 0x95, 0x04,             /*   32 bits, 4 */
    0x55, 0x08,                         /*   Unit Exponent (-8) */
    0x81, 0x02,                         /*   Input (Data,Var,Abs) */
    0xC0,                               /* End Collection */
};
const uint16_t qt_proto_hid_sensor_desc_len = sizeof qt_proto_hid_sensor_desc;
