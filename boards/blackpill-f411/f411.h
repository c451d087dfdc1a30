/* STM32F411xC/E registers used by the Black Pill board (RM0383). Only what board.c and
 * startup.c touch; addresses and bits are from the reference manual's register maps. */
#ifndef QTRACK_F411_H
#define QTRACK_F411_H

#include <stdint.h>

#define REG(a) (*(volatile uint32_t *)(a))

/* RCC (6.3) */
#define RCC_CR REG(0x40023800u)      /* HSEON 16, HSERDY 17, PLLON 24, PLLRDY 25 */
#define RCC_PLLCFGR REG(0x40023804u) /* M [5:0], N [14:6], P [17:16], SRC 22, Q [27:24] */
#define RCC_CFGR REG(0x40023808u)    /* SW [1:0], SWS [3:2], HPRE [7:4], PPRE1 [12:10], PPRE2 [15:13] */
#define RCC_AHB1ENR REG(0x40023830u) /* GPIOA 0, GPIOB 1, GPIOC 2 */
#define RCC_AHB2ENR REG(0x40023834u) /* OTGFS 7 */
#define RCC_APB1ENR REG(0x40023840u) /* I2C1 21, PWR 28 */
#define RCC_APB2ENR REG(0x40023844u) /* SPI1 12, SYSCFG 14 */
#define RCC_CSR REG(0x40023874u)     /* LSION 0, LSIRDY 1 */
/* PWR (5.4): VOS [15:14] = 3, scale 1, for HCLK above 84 MHz */
#define PWR_CR REG(0x40007000u)
/* FLASH (3.8): ACR latency [3:0], PRFTEN 8, ICEN 9, DCEN 10 */
#define FLASH_ACR REG(0x40023C00u)
#define FLASH_KEYR REG(0x40023C04u)
#define FLASH_SR REG(0x40023C0Cu)    /* EOP 0, OPERR 1, WRPERR 4, PGAERR 5, PGPERR 6, PGSERR 7, BSY 16 */
#define FLASH_CR REG(0x40023C10u)    /* PG 0, SER 1, SNB [6:3], PSIZE [9:8], STRT 16, LOCK 31 */
#define FLASH_KEY1 0x45670123u
#define FLASH_KEY2 0xCDEF89ABu
/* SYSCFG: MEMRMP [1:0] = 1 maps the system memory (the ROM bootloader) at 0 */
#define SYSCFG_MEMRMP REG(0x40013800u)
/* GPIO (8.4), port x at 0x40020000 + 0x400 x */
#define GPIO_MODER(p) REG(0x40020000u + 0x400u * (p) + 0x00u)
#define GPIO_OTYPER(p) REG(0x40020000u + 0x400u * (p) + 0x04u)
#define GPIO_OSPEEDR(p) REG(0x40020000u + 0x400u * (p) + 0x08u)
#define GPIO_PUPDR(p) REG(0x40020000u + 0x400u * (p) + 0x0Cu)
#define GPIO_IDR(p) REG(0x40020000u + 0x400u * (p) + 0x10u)
#define GPIO_BSRR(p) REG(0x40020000u + 0x400u * (p) + 0x18u)
#define GPIO_AFRL(p) REG(0x40020000u + 0x400u * (p) + 0x20u)
#define GPIO_AFRH(p) REG(0x40020000u + 0x400u * (p) + 0x24u)
#define PORTA 0u
#define PORTB 1u
#define PORTC 2u
/* I2C1 (18.6) */
#define I2C1_CR1 REG(0x40005400u)   /* PE 0, START 8, STOP 9, ACK 10, SWRST 15 */
#define I2C1_CR2 REG(0x40005404u)   /* FREQ [5:0] MHz */
#define I2C1_DR REG(0x40005410u)
#define I2C1_SR1 REG(0x40005414u)   /* SB 0, ADDR 1, BTF 2, RXNE 6, TXE 7, BERR 8, ARLO 9, AF 10 */
#define I2C1_SR2 REG(0x40005418u)   /* BUSY 1 */
#define I2C1_CCR REG(0x4000541Cu)   /* F/S 15, CCR [11:0] */
#define I2C1_TRISE REG(0x40005420u)
/* IWDG (15.4), clocked by the LSI (~32 kHz) */
#define SPI1_CR1 REG(0x40013000u)   /* CPHA 0, CPOL 1, MSTR 2, BR [5:3], SPE 6, SSI 8, SSM 9 */
#define SPI1_SR REG(0x40013008u)    /* RXNE 0, TXE 1, BSY 7 */
#define SPI1_DR REG(0x4001300Cu)

#define IWDG_KR REG(0x40003000u)
#define IWDG_PR REG(0x40003004u)
#define IWDG_RLR REG(0x40003008u)
#define IWDG_SR REG(0x4000300Cu)
/* Cortex-M4 core */
#define SCB_AIRCR REG(0xE000ED0Cu)
#define SCB_CPACR REG(0xE000ED88u)
#define DEMCR REG(0xE000EDFCu)      /* TRCENA 24 */
#define DWT_CTRL REG(0xE0001000u)   /* CYCCNTENA 0 */
#define DWT_CYCCNT REG(0xE0001004u)
/* the 96-bit unique device ID (24.1) */
#define UID_BASE 0x1FFF7A10u
/* the ROM bootloader (AN2606: STM32F411 system memory) */
#define SYSMEM_BASE 0x1FFF0000u

#define HCLK_HZ 96000000u

#endif
