/* STM32F4 USB OTG_FS in device mode: the port of the portable USB stack (hal/usb/usbd.h)
 * for the STM32F411 (RM0383 chapter 22), polled from the main loop, no DMA (the FS core has
 * none), dedicated FIFOs: RX 128 words shared, TX 16 words (64 bytes) for each of EP0, EP1
 * and EP2. Prefix otgfs_.
 *
 * Register access goes through otgfs_rd / otgfs_wr: volatile accesses at 0x50000000 on the
 * chip; with OTGFS_FAKE defined (the host tests) they are functions of a fake register block
 * (tests/unit/otgfs_fake.c) that acts out the reference manual's sequences. */
#ifndef QTRACK_OTGFS_H
#define QTRACK_OTGFS_H

#include <stdint.h>

#include "usbd.h"

#ifdef OTGFS_FAKE
uint32_t otgfs_rd(uint32_t off);
void otgfs_wr(uint32_t off, uint32_t v);
#else
#define OTGFS_BASE 0x50000000u
static inline uint32_t otgfs_rd(uint32_t off) { return *(volatile uint32_t *)(OTGFS_BASE + off); }
static inline void otgfs_wr(uint32_t off, uint32_t v) { *(volatile uint32_t *)(OTGFS_BASE + off) = v; }
#endif

typedef struct {
    usbd_t *d;
    usbd_port_t port;
    uint8_t setup[8];    /* the last SETUP packet (RX status 6), handed over at DOEPINT0.STUP */
    uint8_t out[64];     /* EP0 OUT data (RX status 2), handed over at DOEPINT0.XFRC */
    uint16_t out_len;
    uint32_t resets, setups, rx_bad; /* counters; rx_bad: RX status entries that made no sense */
} otgfs_t;

/* Core reset, device mode, full speed on the internal PHY, VBUS sensing off (the Black Pill
 * does not wire VBUS to PA9), soft connect. The board has enabled the clock (AHB2ENR.OTGFSEN,
 * 48 MHz from PLLQ) and put PA11/PA12 on AF10. delay_ms waits (the core wants 25 ms after
 * forcing device mode). */
void otgfs_init(otgfs_t *o, usbd_t *d, void (*delay_ms)(uint32_t ms));
/* Handles what the core flags (GINTSTS): reset, enumeration done, RX FIFO, IN/OUT endpoint
 * interrupts. Call often (each main-loop turn), or from the OTG_FS interrupt. */
void otgfs_poll(otgfs_t *o);

#endif
