/* The fake OTG_FS core (otgfs_fake.h). Offsets and bits are typed in here from RM0383
 * section 22.16, not shared with the port. */
#include "otgfs_fake.h"

#include <stdio.h>
#include <string.h>

/* RM0383 22.16 register map (offsets from 0x5000 0000) */
enum {
    R_GAHBCFG = 0x008, R_GUSBCFG = 0x00C, R_GRSTCTL = 0x010, R_GINTSTS = 0x014, R_GINTMSK = 0x018,
    R_GRXSTSR = 0x01C, R_GRXSTSP = 0x020, R_GRXFSIZ = 0x024, R_DIEPTXF0 = 0x028, R_GCCFG = 0x038,
    R_DIEPTXF1 = 0x104, R_DCFG = 0x800, R_DCTL = 0x804, R_DSTS = 0x808, R_DIEPMSK = 0x810,
    R_DOEPMSK = 0x814, R_DAINT = 0x818, R_DAINTMSK = 0x81C, R_DIEPCTL0 = 0x900, R_DOEPCTL0 = 0xB00,
    R_PCGCCTL = 0xE00
};
#define EPSTRIDE 0x20u
#define O_CTL 0x0u
#define O_INT 0x8u
#define O_TSIZ 0x10u
#define O_TXFSTS 0x18u /* IN only */

#define NEP 4
#define RXCAP 512 /* words */

static struct {
    uint32_t reg[0xE04 / 4];
    uint32_t rx[RXCAP];  /* RX FIFO: status words and data words, in order */
    int rx_head, rx_n;
    int rx_kind[RXCAP];  /* 1 status entry, 0 data */
    int data_owed;       /* data words the port must read before the next pop */
    uint32_t tx[NEP][64]; /* TX FIFO words per IN endpoint */
    int tx_n[NEP];
    uint8_t addr, host_addr;
    int set_address_status; /* an SET_ADDRESS whose status stage is to come */
    uint8_t new_addr;
    int violations;
    char last[200];
    uint32_t grstctl_reads;
} K;

static void violation(const char *what, uint32_t v)
{
    K.violations++;
    snprintf(K.last, sizeof K.last, "%s (0x%x)", what, (unsigned)v);
    fprintf(stderr, "otgfs fake: %s\n", K.last);
}

int fk_violations(void) { return K.violations; }
const char *fk_last_violation(void) { return K.last; }
uint8_t fk_address(void) { return K.addr; }
void fk_set_host_address(uint8_t a) { K.host_addr = a; }

static uint32_t *R(uint32_t off) { return &K.reg[off / 4]; }
static uint32_t *EPI(int n, uint32_t o) { return R(R_DIEPCTL0 + EPSTRIDE * (uint32_t)n + o); }
static uint32_t *EPO(int n, uint32_t o) { return R(R_DOEPCTL0 + EPSTRIDE * (uint32_t)n + o); }

void fk_init(void)
{
    memset(&K, 0, sizeof K);
    *R(R_GRSTCTL) = 1u << 31;            /* AHBIDL */
    *R(R_GUSBCFG) = 0x00000A00u;         /* reset value */
    *R(R_DCTL) = 1u << 1;                /* SDIS: soft-disconnected after reset */
    *R(R_GRXFSIZ) = 0x200, *R(R_DIEPTXF0) = 0x02000200u;
}

static uint32_t tx_depth(int n)
{
    uint32_t f = n == 0 ? *R(R_DIEPTXF0) : *R(R_DIEPTXF1 + 4u * (uint32_t)(n - 1));
    return f >> 16;
}

/* DAINT and the summary bits of GINTSTS follow the endpoint interrupt registers */
static void update(void)
{
    uint32_t daint = 0;
    for (int n = 0; n < NEP; n++) {
        if (*EPI(n, O_INT) & *R(R_DIEPMSK)) daint |= 1u << n;
        if (*EPO(n, O_INT) & *R(R_DOEPMSK)) daint |= 1u << (16 + n);
    }
    *R(R_DAINT) = daint;
    uint32_t g = *R(R_GINTSTS) & ~((1u << 4) | (1u << 18) | (1u << 19));
    if (K.rx_n) g |= 1u << 4;                        /* RXFLVL */
    if (daint & *R(R_DAINTMSK) & 0xFFFFu) g |= 1u << 18; /* IEPINT */
    if (daint & *R(R_DAINTMSK) & 0xFFFF0000u) g |= 1u << 19; /* OEPINT */
    *R(R_GINTSTS) = g;
}

static void rx_push(uint32_t w, int kind)
{
    if (K.rx_n == RXCAP) return violation("RX FIFO overflow (the port stopped popping)", 0);
    int i = (K.rx_head + K.rx_n++) % RXCAP;
    K.rx[i] = w, K.rx_kind[i] = kind;
}

static uint32_t status(int ep, uint32_t bcnt, uint32_t pktsts)
{
    return (uint32_t)ep | bcnt << 4 | pktsts << 17; /* DPID left 0 */
}

uint32_t otgfs_rd(uint32_t off)
{
    if (off >= 0x1000u && off < 0x1000u * (NEP + 1)) { /* any FIFO address pops the RX FIFO */
        if (!K.data_owed) {
            violation("RX FIFO data read without a status entry owing it", off);
            return 0;
        }
        if (!K.rx_n || K.rx_kind[K.rx_head]) return violation("RX FIFO data word missing", off), 0;
        uint32_t v = K.rx[K.rx_head];
        K.rx_head = (K.rx_head + 1) % RXCAP, K.rx_n--, K.data_owed--;
        update();
        return v;
    }
    if (off == R_GRXSTSP || off == R_GRXSTSR) {
        if (K.data_owed) violation("status popped before the previous entry's data was read", (uint32_t)K.data_owed);
        if (!K.rx_n) return violation("GRXSTSP read with the RX FIFO empty (RXFLVL clear)", 0), 0;
        uint32_t v = K.rx[K.rx_head];
        if (off == R_GRXSTSR) return v;
        K.rx_head = (K.rx_head + 1) % RXCAP, K.rx_n--;
        K.data_owed = (int)(((v >> 4) & 0x7FFu) + 3u) / 4;
        uint32_t pk = (v >> 17) & 0xFu;
        /* 22.17.6: the SETUP-done and OUT-done entries raise STUP and XFRC when popped */
        if (pk == 4u) *EPO(0, O_INT) |= 1u << 3, *EPO(0, O_CTL) &= ~(1u << 31);
        if (pk == 3u) *EPO(v & 0xFu, O_INT) |= 1u << 0;
        update();
        return v;
    }
    if (off == R_GRSTCTL) { /* reset and flush bits clear themselves, after a few reads */
        uint32_t v = *R(R_GRSTCTL);
        if (++K.grstctl_reads > 2) *R(R_GRSTCTL) &= ~((1u << 0) | (1u << 4) | (1u << 5));
        return v;
    }
    if (off >= 0x900u && off < 0x900u + EPSTRIDE * NEP && (off & 0x1Fu) == O_TXFSTS) {
        int n = (int)((off - 0x900u) / EPSTRIDE);
        return tx_depth(n) - (uint32_t)K.tx_n[n];
    }
    if (off / 4 >= sizeof K.reg / 4) return violation("read outside the register map", off), 0;
    return K.reg[off / 4];
}

void otgfs_wr(uint32_t off, uint32_t v)
{
    if (off >= 0x1000u && off < 0x1000u * (NEP + 1)) { /* push into TX FIFO n */
        int n = (int)(off / 0x1000u) - 1;
        if (!(*EPI(n, O_CTL) & (1u << 31)))
            violation("TX FIFO written before DIEPTSIZ/EPENA were programmed (22.17.6)", (uint32_t)n);
        if ((uint32_t)K.tx_n[n] >= tx_depth(n)) return violation("TX FIFO overfilled", (uint32_t)n);
        K.tx[n][K.tx_n[n]++] = v;
        return;
    }
    if (off / 4 >= sizeof K.reg / 4) return violation("write outside the register map", off);
    switch (off) {
    case R_GINTSTS: /* rc_w1 bits; the summaries are read-only */
        *R(R_GINTSTS) &= ~(v & ~((1u << 4) | (1u << 18) | (1u << 19)));
        break;
    case R_GRSTCTL:
        K.grstctl_reads = 0;
        if (v & (1u << 5)) { /* TX FIFO flush: TXFNUM 0x10 = all */
            uint32_t num = (v >> 6) & 0x1Fu;
            for (int n = 0; n < NEP; n++)
                if (num == 0x10u || num == (uint32_t)n) K.tx_n[n] = 0;
        }
        if (v & (1u << 4)) K.rx_n = 0, K.data_owed = 0;
        *R(R_GRSTCTL) = (v & 0x31u) | (1u << 31);
        break;
    case R_DAINT:
        violation("DAINT is read-only", v);
        break;
    case R_GRXSTSP:
    case R_GRXSTSR:
        violation("GRXSTSP/R are read-only", v);
        break;
    default:
        if (off >= 0x900u && off < 0xB00u + EPSTRIDE * NEP) {
            int in = off < 0xB00u;
            int n = (int)((off - (in ? 0x900u : 0xB00u)) / EPSTRIDE);
            uint32_t o = (off - (in ? 0x900u : 0xB00u)) % EPSTRIDE;
            uint32_t *ctl = in ? EPI(n, O_CTL) : EPO(n, O_CTL);
            if (o == O_INT) { /* rc_w1 */
                *(in ? EPI(n, O_INT) : EPO(n, O_INT)) &= ~v;
                break;
            }
            if (o == O_CTL) {
                uint32_t keep = v & ~((1u << 26) | (1u << 27) | (1u << 28) | (1u << 17));
                if (v & (1u << 27)) keep |= 1u << 17;             /* SNAK -> NAKSTS */
                else if (v & (1u << 26)) keep &= ~(1u << 17);     /* CNAK */
                else keep |= *ctl & (1u << 17);
                if (n == 0) keep |= 1u << 15;                     /* EP0 is always active */
                *ctl = keep;
                break;
            }
            if (o == O_TXFSTS && in) {
                violation("DTXFSTS is read-only", v);
                break;
            }
        }
        K.reg[off / 4] = v;
    }
    update();
}

void fk_bus_reset(void)
{
    K.addr = 0, K.host_addr = 0, K.set_address_status = 0;
    *R(R_GINTSTS) |= 1u << 12; /* USBRST */
    *R(R_DSTS) = 0;
    update();
}

void fk_enum_done(void)
{
    *R(R_DSTS) = 3u << 1; /* ENUMSPD: full speed on the 48 MHz PHY */
    *R(R_GINTSTS) |= 1u << 13;
    update();
}

static int addressed(void) { return K.host_addr == K.addr; }

int fk_setup(const uint8_t s[8])
{
    if (!addressed()) return FK_NOANSWER;
    if (*R(R_GINTSTS) & (1u << 12)) violation("SETUP while the reset is not handled", 0);
    uint32_t tsiz = *EPO(0, O_TSIZ);
    if (((tsiz >> 29) & 3u) == 0) violation("SETUP received with DOEPTSIZ0.STUPCNT = 0", tsiz);
    else *EPO(0, O_TSIZ) = (tsiz & ~(3u << 29)) | ((((tsiz >> 29) & 3u) - 1u) << 29);
    /* 22.17.6: a SETUP clears the STALL of EP0 in both directions */
    *EPI(0, O_CTL) &= ~(1u << 21), *EPO(0, O_CTL) &= ~(1u << 21);
    uint32_t w0 = (uint32_t)s[0] | (uint32_t)s[1] << 8 | (uint32_t)s[2] << 16 | (uint32_t)s[3] << 24;
    uint32_t w1 = (uint32_t)s[4] | (uint32_t)s[5] << 8 | (uint32_t)s[6] << 16 | (uint32_t)s[7] << 24;
    rx_push(status(0, 8, 6), 1), rx_push(w0, 0), rx_push(w1, 0);
    rx_push(status(0, 0, 4), 1);
    K.set_address_status = s[0] == 0x00 && s[1] == 0x05; /* SET_ADDRESS: its status comes */
    K.new_addr = s[2] & 0x7Fu;
    update();
    return FK_ACK;
}

int fk_in(uint8_t ep, uint8_t *buf, uint16_t *len)
{
    *len = 0;
    if (!addressed()) return FK_NOANSWER;
    uint32_t *ctl = EPI(ep, O_CTL);
    if (*ctl & (1u << 21)) return FK_STALL;
    if (!(*ctl & (1u << 31)) || (*ctl & (1u << 17))) return FK_NAK;
    uint32_t tsiz = *EPI(ep, O_TSIZ);
    uint32_t size = ep == 0 ? tsiz & 0x7Fu : tsiz & 0x7FFFFu, pkts = (tsiz >> 19) & (ep == 0 ? 3u : 0x3FFu);
    uint32_t mps = ep == 0 ? 64u : (*ctl & 0x7FFu);
    if (pkts == 0) return violation("IN endpoint enabled with PKTCNT 0", tsiz), FK_NAK;
    uint32_t n = size < mps ? size : mps;
    uint32_t words = (n + 3u) / 4u;
    if ((uint32_t)K.tx_n[ep] < words) return FK_NAK; /* not in the FIFO yet */
    for (uint32_t w = 0; w < words; w++)
        for (uint32_t b = 0; b < 4u && 4u * w + b < n; b++) buf[4u * w + b] = (uint8_t)(K.tx[ep][w] >> (8u * b));
    memmove(K.tx[ep], K.tx[ep] + words, (size_t)(K.tx_n[ep] - (int)words) * 4u);
    K.tx_n[ep] -= (int)words;
    *len = (uint16_t)n;
    size -= n, pkts--;
    *EPI(ep, O_TSIZ) = (tsiz & ~(ep == 0 ? 0x7Fu | (3u << 19) : 0x7FFFFu | (0x3FFu << 19))) | size | pkts << 19;
    if (pkts == 0) {
        *ctl &= ~(1u << 31);
        *EPI(ep, O_INT) |= 1u << 0; /* XFRC */
        if (ep == 0 && n == 0 && K.set_address_status) {
            /* the status stage of SET_ADDRESS: the core has taken the new address from DCFG.DAD */
            uint8_t dad = (uint8_t)((*R(R_DCFG) >> 4) & 0x7Fu);
            if (dad != K.new_addr) violation("DCFG.DAD not the new address at the SET_ADDRESS status stage", dad);
            K.addr = dad;
            K.set_address_status = 0;
        }
    }
    update();
    return FK_ACK;
}

int fk_out(uint8_t ep, const uint8_t *data, uint16_t len)
{
    if (!addressed()) return FK_NOANSWER;
    uint32_t *ctl = EPO(ep, O_CTL);
    if (*ctl & (1u << 21)) return FK_STALL;
    if (!(*ctl & (1u << 31)) || (*ctl & (1u << 17))) return FK_NAK;
    uint32_t tsiz = *EPO(ep, O_TSIZ);
    if (len > 64u || len > (tsiz & 0x7Fu)) violation("OUT packet larger than DOEPTSIZ.XFRSIZ", tsiz);
    rx_push(status(ep, len, 2), 1);
    for (uint32_t w = 0; w < (len + 3u) / 4u; w++) {
        uint32_t v = 0;
        for (uint32_t b = 0; b < 4u && 4u * w + b < len; b++) v |= (uint32_t)data[4u * w + b] << (8u * b);
        rx_push(v, 0);
    }
    rx_push(status(ep, 0, 3), 1);
    /* one packet armed at a time: the core disables the endpoint and NAKs until re-armed */
    *ctl = (*ctl & ~(1u << 31)) | (1u << 17);
    *EPO(ep, O_TSIZ) = tsiz & ~((1u << 19) | 0x7Fu);
    update();
    return FK_ACK;
}

uint32_t fk_reg(uint32_t off) { return K.reg[off / 4]; }

int fk_ep_configured(uint8_t n, uint16_t *mps, uint8_t *type, uint8_t *txfnum)
{
    uint32_t c = *EPI(n, O_CTL);
    *mps = (uint16_t)(c & 0x7FFu), *type = (uint8_t)((c >> 18) & 3u), *txfnum = (uint8_t)((c >> 22) & 0xFu);
    return (c >> 15) & 1u;
}
