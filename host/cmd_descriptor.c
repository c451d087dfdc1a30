/* qtrack descriptor: the HID report descriptors the firmware sends, as hex, or decoded
 * item by item (HID 1.11 section 6.2.2) to compare with what the OS reports. */
#include <stdio.h>
#include <string.h>

#include "cmd.h"
#include "opt.h"
#include "qtrack/proto.h"
#include "usbd.h"

static const char desc_help[] =
    "usage: qtrack descriptor [--items] [--interface 0|1] [--usb]\n"
    "\n"
    "Prints the HID report descriptors of interface 0 (vendor reports of docs/protocol.md)\n"
    "and interface 1 (HID Sensor page, Device Orientation) as hex bytes; --items decodes\n"
    "them item by item; --usb also prints the device and configuration descriptors.\n"
    "Compare with: sudo usbhid-dump -d 1209:0001, or /sys/bus/hid/devices/*/report_descriptor.\n";

static const char *main_name(int tag)
{
    switch (tag) {
    case 8: return "Input";
    case 9: return "Output";
    case 11: return "Feature";
    case 10: return "Collection";
    case 12: return "End Collection";
    }
    return "Main?";
}
static const char *global_name(int tag)
{
    static const char *n[] = {"Usage Page", "Logical Minimum", "Logical Maximum", "Physical Minimum",
                              "Physical Maximum", "Unit Exponent", "Unit", "Report Size", "Report ID",
                              "Report Count", "Push", "Pop"};
    return tag < 12 ? n[tag] : "Global?";
}
static const char *local_name(int tag)
{
    static const char *n[] = {"Usage", "Usage Minimum", "Usage Maximum"};
    return tag < 3 ? n[tag] : "Local";
}

static void print_items(const uint8_t *d, int n)
{
    int depth = 0;
    for (int i = 0; i < n;) {
        uint8_t pre = d[i];
        int size = (pre & 3) == 3 ? 4 : pre & 3, type = (pre >> 2) & 3, tag = pre >> 4;
        if (pre == 0xFE) { /* long item */
            printf("  %04x  long item\n", i);
            i += 3 + (i + 1 < n ? d[i + 1] : 0);
            continue;
        }
        if (i + 1 + size > n) {
            printf("  %04x  truncated item\n", i);
            return;
        }
        uint32_t u = 0;
        for (int k = 0; k < size; k++) u |= (uint32_t)d[i + 1 + k] << (8 * k);
        int32_t sv = size == 1 ? (int8_t)u : size == 2 ? (int16_t)u : (int32_t)u;
        if (type == 0 && tag == 12) depth--;
        printf("  %04x  ", i);
        for (int k = 0; k <= size; k++) printf("%02x ", d[i + k]);
        printf("%*s%*s", 3 * (5 - size), "", 2 * (depth > 0 ? depth : 0), "");
        const char *name = type == 0 ? main_name(tag) : type == 1 ? global_name(tag) : local_name(tag);
        int is_usage = (type == 2 && tag <= 2) || (type == 1 && tag == 0);
        if (!size) printf("%s\n", name);
        else if (is_usage) printf("%s (0x%04lx)\n", name, (unsigned long)u);
        else if (type == 1 && tag == 5) printf("%s (%d)\n", name, (int)(u & 8 ? (int)(u & 15) - 16 : (int)(u & 15)));
        else if (type == 1 && tag >= 1 && tag <= 4) printf("%s (%ld)\n", name, (long)sv);
        else if (type == 0 && tag != 10) printf("%s (%s,%s,%s)\n", name, u & 1 ? "Const" : "Data", u & 2 ? "Var" : "Array", u & 4 ? "Rel" : "Abs");
        else printf("%s (%lu)\n", name, (unsigned long)u);
        if (type == 0 && tag == 10) depth++;
        i += 1 + size;
    }
}

static void print_hex(const char *title, const uint8_t *d, int n)
{
    printf("%s (%d bytes):\n", title, n);
    for (int i = 0; i < n; i++) printf("%02x%s", d[i], (i % 16 == 15 || i == n - 1) ? "\n" : " ");
}

int cmd_descriptor(int argc, char **argv)
{
    int items = 0, iface = -1, usb = 0;
    const host_opt_t opts[] = {HOST_FLAG("--items", NULL, &items), HOST_FLAG("--usb", NULL, &usb),
                               HOST_INT("--interface", &iface, 0, 1), HOST_OPT_END};
    host_cmd_t c = {.cmd = "descriptor", .help = desc_help, .opts = opts};
    int prc = host_opt_parse(&c, argc, argv);
    if (prc) return prc == HOST_OPT_HELP ? 0 : prc;
    if (usb) {
        uint16_t n;
        const uint8_t *p = usbd_device_desc(&n);
        print_hex("device descriptor", p, n);
        p = usbd_config_desc(&n);
        print_hex("configuration descriptor", p, n);
    }
    for (int k = 0; k < 2; k++) {
        if (iface >= 0 && iface != k) continue;
        const uint8_t *d = k ? qt_proto_hid_sensor_desc : qt_proto_hid_vendor_desc;
        int n = k ? qt_proto_hid_sensor_desc_len : qt_proto_hid_vendor_desc_len;
        print_hex(k ? "interface 1 report descriptor (HID Sensor: Device Orientation)"
                    : "interface 0 report descriptor (vendor: qtrack reports)",
                  d, n);
        if (items) print_items(d, n);
    }
    return 0;
}
