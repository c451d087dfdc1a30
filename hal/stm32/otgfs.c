/* STM32F4 OTG_FS device port (otgfs.h). Register offsets and bits from RM0383 (STM32F411)
 * section 22.16; the sequences from 22.17 "OTG_FS programming model". */
#include "otgfs.h"

#include <stddef.h>
#include "qtrack/err.h"

/* core global */
#define GAHBCFG 0x008u
#define GUSBCFG 0x00Cu
#define GRSTCTL 0x010u
#define GINTSTS 0x014u
#define GINTMSK 0x018u
#define GRXSTSP 0x020u
#define GRXFSIZ 0x024u
#define DIEPTXF0 0x028u
#define GCCFG 0x038u
#define DIEPTXF(n) (0x104u + 4u * ((n) - 1u))
/* device */
#define DCFG 0x800u
#define DCTL 0x804u
#define DIEPMSK 0x810u
#define DOEPMSK 0x814u
#define DAINT 0x818u
#define DAINTMSK 0x81Cu
#define DIEPCTL(n) (0x900u + 0x20u * (n))
#define DIEPINT(n) (0x908u + 0x20u * (n))
#define DIEPTSIZ(n) (0x910u + 0x20u * (n))
#define DTXFSTS(n) (0x918u + 0x20u * (n))
#define DOEPCTL(n) (0xB00u + 0x20u * (n))
#define DOEPINT(n) (0xB08u + 0x20u * (n))
#define DOEPTSIZ(n) (0xB10u + 0x20u * (n))
#define PCGCCTL 0xE00u
#define FIFO(n) (0x1000u + 0x1000u * (n))

#define GAHBCFG_GINTMSK (1u << 0)
#define GUSBCFG_PHYSEL (1u << 6)
#define GUSBCFG_TRDT(x) ((uint32_t)(x) << 10)
#define GUSBCFG_FDMOD (1u << 30)
#define GRSTCTL_CSRST (1u << 0)
#define GRSTCTL_RXFFLSH (1u << 4)
#define GRSTCTL_TXFFLSH (1u << 5)
#define GRSTCTL_TXFNUM_ALL (0x10u << 6)
#define GRSTCTL_AHBIDL (1u << 31)
#define GINT_RXFLVL (1u << 4)
#define GINT_USBSUSP (1u << 11)
#define GINT_USBRST (1u << 12)
#define GINT_ENUMDNE (1u << 13)
#define GINT_IEPINT (1u << 18)
#define GINT_OEPINT (1u << 19)
#define GINT_WKUP (1u << 31)
#define GCCFG_PWRDWN (1u << 16)
#define GCCFG_NOVBUSSENS (1u << 21)
#define DCFG_DSPD_FS (3u << 0)
#define DCFG_DAD_MASK (0x7Fu << 4)
#define DCTL_SDIS (1u << 1)
#define DCTL_CGINAK (1u << 8)
#define EP_MPSIZ(x) ((uint32_t)(x))
#define EP_USBAEP (1u << 15)
#define EP_TYPE_INT (3u << 18)
#define EP_STALL (1u << 21)
#define EP_TXFNUM(n) ((uint32_t)(n) << 22)
#define EP_CNAK (1u << 26)
#define EP_SNAK (1u << 27)
#define EP_SD0PID (1u << 28)
#define EP_EPENA (1u << 31)
#define EPINT_XFRC (1u << 0)
#define EPINT_STUP (1u << 3)
#define TSIZ_PKTCNT1 (1u << 19)
#define TSIZ_STUPCNT3 (3u << 29)
/* GRXSTSP fields */
#define RX_EPNUM(s) ((s) & 0xFu)
#define RX_BCNT(s) (((s) >> 4) & 0x7FFu)
#define RX_PKTSTS(s) (((s) >> 17) & 0xFu)
#define PKTSTS_OUT_DATA 2u
#define PKTSTS_OUT_DONE 3u
#define PKTSTS_SETUP_DONE 4u
#define PKTSTS_SETUP_DATA 6u

#define NUM_IN 3 /* EP0, EP1 (vendor reports), EP2 (HID sensor) */
#define RX_WORDS 128u
#define TX_WORDS 16u

static void flush_fifos(void)
{
    otgfs_wr(GRSTCTL, GRSTCTL_TXFFLSH | GRSTCTL_TXFNUM_ALL);
    for (int g = 0; g < 100000 && (otgfs_rd(GRSTCTL) & GRSTCTL_TXFFLSH); g++) {
    }
    otgfs_wr(GRSTCTL, GRSTCTL_RXFFLSH);
    for (int g = 0; g < 100000 && (otgfs_rd(GRSTCTL) & GRSTCTL_RXFFLSH); g++) {
    }
}

/* EP0 OUT ready for SETUP packets (up to three back to back) and one data packet */
static void ep0_out_arm(void *ctx)
{
    (void)ctx;
    otgfs_wr(DOEPTSIZ(0), TSIZ_STUPCNT3 | TSIZ_PKTCNT1 | 64u);
    otgfs_wr(DOEPCTL(0), otgfs_rd(DOEPCTL(0)) | EP_EPENA | EP_CNAK);
}

/* 22.17.6 "Writing the transmit FIFO": size and packet count, then enable, then the words */
static int write_in(uint8_t n, const uint8_t *data, uint16_t len)
{
    uint32_t words = (len + 3u) / 4u;
    if ((otgfs_rd(DTXFSTS(n)) & 0xFFFFu) < words) return QT_EBUSY;
    otgfs_wr(DIEPTSIZ(n), TSIZ_PKTCNT1 | len);
    otgfs_wr(DIEPCTL(n), otgfs_rd(DIEPCTL(n)) | EP_EPENA | EP_CNAK);
    for (uint32_t w = 0; w < words; w++) {
        uint32_t v = 0;
        for (uint32_t b = 0; b < 4u && 4u * w + b < len; b++) v |= (uint32_t)data[4u * w + b] << (8u * b);
        otgfs_wr(FIFO(n), v);
    }
    return 0;
}

static void ep0_in(void *ctx, const uint8_t *data, uint16_t len)
{
    (void)ctx;
    (void)write_in(0, data, len); /* EP0's FIFO holds one 64-byte packet and is empty here */
}

static void ep0_stall(void *ctx)
{
    (void)ctx; /* the core clears both at the next SETUP */
    otgfs_wr(DIEPCTL(0), otgfs_rd(DIEPCTL(0)) | EP_STALL);
    otgfs_wr(DOEPCTL(0), otgfs_rd(DOEPCTL(0)) | EP_STALL);
}

/* DCFG.DAD at SETUP time: the core answers the status stage at the old address and then
 * switches (22.17.5, "the application must program the new address before the status") */
static void set_address(void *ctx, uint8_t addr)
{
    (void)ctx;
    otgfs_wr(DCFG, (otgfs_rd(DCFG) & ~DCFG_DAD_MASK) | ((uint32_t)addr << 4));
}

static void ep_open(void *ctx, uint8_t ep, uint16_t mps, uint8_t interval)
{
    (void)ctx, (void)interval; /* the interval is the descriptor's business */
    uint8_t n = ep & 0x7Fu;
    if (n == 0 || n >= NUM_IN || !(ep & 0x80u)) return;
    otgfs_wr(DIEPCTL(n), EP_MPSIZ(mps) | EP_USBAEP | EP_TYPE_INT | EP_TXFNUM(n) | EP_SD0PID | EP_SNAK);
    otgfs_wr(DAINTMSK, otgfs_rd(DAINTMSK) | (1u << n));
}

static int ep_in(void *ctx, uint8_t ep, const uint8_t *data, uint16_t len)
{
    (void)ctx;
    uint8_t n = ep & 0x7Fu;
    if (n == 0 || n >= NUM_IN || len > 64u) return QT_EINVAL;
    uint32_t ctl = otgfs_rd(DIEPCTL(n));
    if (!(ctl & EP_USBAEP) || (ctl & (EP_EPENA | EP_STALL))) return QT_EBUSY; /* closed, busy or halted */
    return write_in(n, data, len);
}

static void ep_stall(void *ctx, uint8_t ep, int on)
{
    (void)ctx;
    uint8_t n = ep & 0x7Fu;
    if (n == 0 || n >= NUM_IN) return;
    uint32_t ctl = otgfs_rd(DIEPCTL(n));
    otgfs_wr(DIEPCTL(n), on ? ctl | EP_STALL : (ctl & ~EP_STALL) | EP_SD0PID); /* DATA0 after a halt */
}

/* 22.17.5 "Initialization on USB reset" */
static void on_reset(otgfs_t *o)
{
    for (uint8_t n = 0; n < NUM_IN; n++) {
        otgfs_wr(DOEPCTL(n), EP_SNAK);
        otgfs_wr(DIEPCTL(n), n ? 0u : EP_SNAK);
        otgfs_wr(DIEPINT(n), 0xFFu), otgfs_wr(DOEPINT(n), 0xFFu);
    }
    otgfs_wr(DAINTMSK, (1u << 16) | 1u); /* EP0 OUT and IN */
    otgfs_wr(DOEPMSK, EPINT_STUP | EPINT_XFRC);
    otgfs_wr(DIEPMSK, EPINT_XFRC);
    otgfs_wr(GRXFSIZ, RX_WORDS);
    otgfs_wr(DIEPTXF0, (TX_WORDS << 16) | RX_WORDS);
    for (uint32_t n = 1; n < NUM_IN; n++) otgfs_wr(DIEPTXF(n), (TX_WORDS << 16) | (RX_WORDS + n * TX_WORDS));
    flush_fifos();
    otgfs_wr(DCFG, otgfs_rd(DCFG) & ~DCFG_DAD_MASK);
    ep0_out_arm(o);
    o->resets++;
    usbd_reset(o->d);
}

/* one RX FIFO status entry and its data (22.17.6 "Reading the receive FIFO") */
static void rx_pop(otgfs_t *o)
{
    uint32_t st = otgfs_rd(GRXSTSP);
    uint32_t n = RX_BCNT(st), words = (n + 3u) / 4u, pk = RX_PKTSTS(st);
    uint8_t *dst = NULL;
    uint32_t cap = 0;
    if (RX_EPNUM(st) == 0 && pk == PKTSTS_SETUP_DATA && n == 8u) dst = o->setup, cap = 8;
    else if (RX_EPNUM(st) == 0 && pk == PKTSTS_OUT_DATA) dst = o->out, cap = sizeof o->out, o->out_len = (uint16_t)n;
    else if (n) o->rx_bad++; /* data nobody asked for: read out and dropped */
    for (uint32_t w = 0; w < words; w++) {
        uint32_t v = otgfs_rd(FIFO(0));
        for (uint32_t b = 0; b < 4u; b++)
            if (dst && 4u * w + b < n && 4u * w + b < cap) dst[4u * w + b] = (uint8_t)(v >> (8u * b));
    }
    if (dst == o->out && n > cap) o->out_len = (uint16_t)cap, o->rx_bad++;
}

void otgfs_poll(otgfs_t *o)
{
    uint32_t st = otgfs_rd(GINTSTS) & otgfs_rd(GINTMSK);
    if (st & GINT_USBRST) {
        otgfs_wr(GINTSTS, GINT_USBRST);
        on_reset(o);
    }
    if (st & GINT_ENUMDNE) { /* full speed: EP0 max packet 64 (MPSIZ 0), clear the global IN NAK */
        otgfs_wr(GINTSTS, GINT_ENUMDNE);
        otgfs_wr(DIEPCTL(0), otgfs_rd(DIEPCTL(0)) & ~3u);
        otgfs_wr(DCTL, otgfs_rd(DCTL) | DCTL_CGINAK);
    }
    if (st & (GINT_USBSUSP | GINT_WKUP)) otgfs_wr(GINTSTS, st & (GINT_USBSUSP | GINT_WKUP));
    for (int g = 0; g < 16 && (otgfs_rd(GINTSTS) & GINT_RXFLVL); g++) rx_pop(o);
    uint32_t daint = otgfs_rd(DAINT) & otgfs_rd(DAINTMSK);
    if (daint & (1u << 16)) {
        uint32_t i = otgfs_rd(DOEPINT(0)) & otgfs_rd(DOEPMSK);
        otgfs_wr(DOEPINT(0), i);
        if (i & EPINT_XFRC) usbd_ep0_out(o->d, o->out, o->out_len), o->out_len = 0;
        if (i & EPINT_STUP) {
            o->setups++;
            otgfs_wr(DOEPTSIZ(0), TSIZ_STUPCNT3 | TSIZ_PKTCNT1 | 64u); /* room for the next SETUPs */
            usbd_setup(o->d, o->setup);
        }
    }
    for (uint8_t n = 0; n < NUM_IN; n++) {
        if (!(daint & (1u << n))) continue;
        uint32_t i = otgfs_rd(DIEPINT(n)) & otgfs_rd(DIEPMSK);
        otgfs_wr(DIEPINT(n), i);
        if ((i & EPINT_XFRC) && n == 0) usbd_ep0_in_done(o->d); /* interrupt EPs: EPENA clear = free */
    }
}

void otgfs_init(otgfs_t *o, usbd_t *d, void (*delay_ms)(uint32_t ms))
{
    o->d = d;
    o->port = (usbd_port_t){o, ep0_in, ep0_stall, ep0_out_arm, set_address, ep_open, ep_in, ep_stall, 1};
    o->out_len = 0, o->resets = o->setups = o->rx_bad = 0;
    for (int g = 0; g < 100000 && !(otgfs_rd(GRSTCTL) & GRSTCTL_AHBIDL); g++) {
    }
    otgfs_wr(GRSTCTL, GRSTCTL_CSRST);
    for (int g = 0; g < 100000 && (otgfs_rd(GRSTCTL) & GRSTCTL_CSRST); g++) {
    }
    /* TRDT 6 for an AHB at 32 MHz or more (RM0383 table 133) */
    otgfs_wr(GUSBCFG, GUSBCFG_FDMOD | GUSBCFG_PHYSEL | GUSBCFG_TRDT(6));
    if (delay_ms) delay_ms(25);
    otgfs_wr(GCCFG, GCCFG_PWRDWN | GCCFG_NOVBUSSENS);
    otgfs_wr(PCGCCTL, 0);
    otgfs_wr(DCFG, DCFG_DSPD_FS);
    otgfs_wr(GINTSTS, 0xFFFFFFFFu);
    otgfs_wr(GINTMSK, GINT_USBRST | GINT_ENUMDNE | GINT_RXFLVL | GINT_IEPINT | GINT_OEPINT | GINT_USBSUSP | GINT_WKUP);
    otgfs_wr(GAHBCFG, GAHBCFG_GINTMSK);
    otgfs_wr(DCTL, otgfs_rd(DCTL) & ~DCTL_SDIS); /* connect: pull-up on D+ */
}
