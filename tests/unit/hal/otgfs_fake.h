/* A fake STM32F4 OTG_FS core in device mode (RM0383 chapter 22), written from the reference
 * manual independently of hal/stm32/otgfs.c: the registers the port touches, the shared RX
 * FIFO with its status entries, per-endpoint TX FIFOs, and a USB host driving transactions.
 * It counts every departure from the manual's sequences as a violation, with a message. */
#ifndef QTRACK_OTGFS_FAKE_H
#define QTRACK_OTGFS_FAKE_H

#include <stdint.h>

#define FK_ACK 0
#define FK_NAK 1
#define FK_STALL 2
#define FK_NOANSWER 3 /* not our address */

/* the port's register accessors (otgfs.h with OTGFS_FAKE) */
uint32_t otgfs_rd(uint32_t off);
void otgfs_wr(uint32_t off, uint32_t v);

void fk_init(void);
int fk_violations(void);
const char *fk_last_violation(void);
void fk_bus_reset(void);           /* reset signalling (GINTSTS.USBRST) */
void fk_enum_done(void);           /* then enumeration done at full speed (ENUMDNE) */
uint8_t fk_address(void);          /* the address the device answers to */
void fk_set_host_address(uint8_t a); /* the address the host sends tokens to */
int fk_setup(const uint8_t s[8]);  /* a SETUP transaction (always ACKed by a device) */
int fk_in(uint8_t ep, uint8_t *buf, uint16_t *len); /* an IN token: FK_ACK with data, FK_NAK, FK_STALL */
int fk_out(uint8_t ep, const uint8_t *data, uint16_t len); /* an OUT transaction */
uint32_t fk_reg(uint32_t off);     /* a register's raw value, for checks */
int fk_ep_configured(uint8_t n, uint16_t *mps, uint8_t *type, uint8_t *txfnum);

#endif
