/* gpio.h on libgpiod 1.6 (the C API of Debian 12: gpiod_chip_open_lookup, gpiod_line_request_*). */
#include <errno.h>
#include <gpiod.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "gpio.h"

struct lx_gpio {
    struct gpiod_chip *chip;
    struct gpiod_line *drdy, *led, *button;
};

static struct gpiod_line *line(lx_gpio_t *g, int n, const char *what, char *msg, size_t msglen)
{
    struct gpiod_line *l = gpiod_chip_get_line(g->chip, (unsigned)n);
    if (!l) snprintf(msg, msglen, "GPIO line %d (%s): %s", n, what, strerror(errno));
    return l;
}

lx_gpio_t *lx_gpio_open(const char *chip, int drdy, int led, int button, char *msg, size_t msglen)
{
    lx_gpio_t *g = calloc(1, sizeof *g);
    if (!g) return NULL;
    if (drdy < 0 && led < 0 && button < 0) return g; /* nothing wired */
    g->chip = gpiod_chip_open_lookup(chip);
    if (!g->chip) {
        snprintf(msg, msglen, "%s: %s (is the user in the gpio group?)", chip, strerror(errno));
        free(g);
        return NULL;
    }
    if (drdy >= 0 && (!(g->drdy = line(g, drdy, "data ready", msg, msglen)) ||
                      gpiod_line_request_rising_edge_events(g->drdy, "qtrack-drdy") < 0))
        goto fail;
    if (led >= 0 && (!(g->led = line(g, led, "LED", msg, msglen)) || gpiod_line_request_output(g->led, "qtrack-led", 0) < 0))
        goto fail;
    if (button >= 0 && (!(g->button = line(g, button, "button", msg, msglen)) ||
                        gpiod_line_request_input_flags(g->button, "qtrack-button", GPIOD_LINE_REQUEST_FLAG_BIAS_PULL_UP) < 0))
        goto fail;
    return g;
fail:
    if (!msg[0]) snprintf(msg, msglen, "%s: cannot request the lines: %s (in use?)", chip, strerror(errno));
    lx_gpio_close(g);
    return NULL;
}

int lx_gpio_drdy_fd(lx_gpio_t *g) { return g->drdy ? gpiod_line_event_get_fd(g->drdy) : -1; }

int lx_gpio_drdy_ack(lx_gpio_t *g)
{
    if (!g->drdy) return 0;
    struct gpiod_line_event ev[16];
    int n = gpiod_line_event_read_multiple(g->drdy, ev, 16);
    return n < 0 ? 0 : n;
}

void lx_gpio_led(lx_gpio_t *g, int on)
{
    if (g->led) gpiod_line_set_value(g->led, on ? 1 : 0);
}

int lx_gpio_button(lx_gpio_t *g) { return g->button ? gpiod_line_get_value(g->button) == 0 : 0; }

void lx_gpio_close(lx_gpio_t *g)
{
    if (!g) return;
    if (g->chip) gpiod_chip_close(g->chip); /* releases the lines too */
    free(g);
}
