/* GPIO lines of a Linux board through the character device (gpiochipN): the IMU's data-ready
 * line (rising edges, a file descriptor to poll), the status LED (output) and the button
 * (input, active low, a pull-up on the board). This is the HAL side; gpio_gpiod1.c implements
 * it with libgpiod 1.6 (Debian 12); a gpio_gpiod2.c can implement the same for libgpiod 2.x.
 * A line number < 0 means not wired. Prefix lx_. */
#ifndef QTRACK_LX_GPIO_H
#define QTRACK_LX_GPIO_H

#include <stddef.h>

typedef struct lx_gpio lx_gpio_t;

lx_gpio_t *lx_gpio_open(const char *chip, int drdy, int led, int button, char *msg, size_t msglen);
int lx_gpio_drdy_fd(lx_gpio_t *g);   /* -1 when not wired: use a timer */
int lx_gpio_drdy_ack(lx_gpio_t *g);  /* reads the pending edge events; their number */
void lx_gpio_led(lx_gpio_t *g, int on);
int lx_gpio_button(lx_gpio_t *g);    /* 1 pressed */
void lx_gpio_close(lx_gpio_t *g);

#endif
