/* Sensor model of the simulator: turns true motion into IMU readings.
 *
 * gyro  = sat(quant(M_g (S_g w) + b_g + n_g))            rad/s
 * accel = sat(quant(M_a (S_a f) + b_a + n_a))            m/s^2, f = q* (a + g up) q
 * mag   = quant(soft (q* (B_earth + B_dist(t)) q) + hard + magnet(t) + n_m)  uT
 *         (magnet: a constant offset in the body frame from magnet_t0 on, a magnet fixed to the sensor)
 * with S a per-axis scale error, M a small axis misalignment, b = turn-on bias + a
 * Gauss-Markov bias (bias instability) + a random walk, n white noise whose Allan
 * deviation at 1 s is the profile's noise density (per-sample sigma = density sqrt(rate)).
 * quant rounds to the chip's LSB at its full scale; sat clips at the full scale.
 * Angle increments get the same errors (b and n integrated over the interval).
 * Figures per profile in docs/simulator.md. Deterministic for a seed. Prefix sim_.
 */
#ifndef QTRACK_SIM_SENSOR_H
#define QTRACK_SIM_SENSOR_H

#include <stdint.h>

#include "qtrack/quat.h"

#define SIM_GRAVITY 9.81 /* m/s^2, as docs/conventions.md */

typedef struct {
    const char *name;
    const char *source;        /* where the figures come from */
    /* gyroscope */
    double g_noise;            /* noise density, rad/s/sqrt(Hz) (= ADEV at 1 s) */
    double g_bias_inst;        /* bias instability (Gauss-Markov sigma), rad/s */
    double g_bias_tau;         /* its correlation time, s */
    double g_rrw;              /* rate random walk, rad/s/sqrt(s) */
    double g_turn_on;          /* turn-on bias sigma, rad/s */
    double g_scale;            /* scale error sigma, fraction */
    double g_misalign;         /* cross-axis sigma, fraction */
    double g_fs;               /* full scale, rad/s */
    double g_lsb;              /* rad/s per LSB */
    /* accelerometer */
    double a_noise;            /* m/s^2/sqrt(Hz) */
    double a_bias_inst;        /* m/s^2 */
    double a_turn_on;          /* m/s^2 */
    double a_scale, a_misalign;
    double a_fs, a_lsb;        /* m/s^2 */
    /* magnetometer (a separate chip beside the IMU) */
    double m_noise;            /* RMS per sample, uT */
    double m_lsb;              /* uT */
    double max_odr;            /* Hz: highest output data rate of the chip */
} sim_noise_profile_t;

int sim_noise_count(void);
const sim_noise_profile_t *sim_noise_profile(int i);
const sim_noise_profile_t *sim_noise_find(const char *name);

typedef struct {
    double field_ut;         /* Earth field magnitude, uT (default 49) */
    double incl_deg;         /* inclination, deg, positive down (default 66) */
    double decl_deg;         /* declination, deg east of north (default 0) */
    double hard[3];          /* hard iron, uT, body frame */
    double magnet[3];        /* a magnet attached to the sensor at magnet_t0 s: more hard iron, uT, body */
    double magnet_t0;
    double soft[3][3];       /* soft iron matrix (identity = none) */
    double dist_t0, dist_dur, dist_amp; /* passing disturbance: centre s, width s, peak uT */
    qt_vec3d_t dist_dir;     /* its direction in the world frame (unit) */
} sim_mag_env_t;

void sim_mag_env_default(sim_mag_env_t *e);
qt_vec3d_t sim_mag_world(const sim_mag_env_t *e, double t); /* field in ENU at t, uT */

typedef struct {
    const sim_noise_profile_t *p;
    sim_mag_env_t env;
    double rate;                  /* Hz */
    uint64_t rng;
    double g_scale[3], a_scale[3];
    double g_mis[3][3], a_mis[3][3];   /* I + small off-diagonal */
    double g_bias0[3], a_bias0[3];
    double g_gm[3], a_gm[3];           /* Gauss-Markov states */
    double g_rw[3];                    /* random-walk state */
    uint32_t g_sat, a_sat;             /* samples clipped at full scale */
} sim_sensor_t;

void sim_sensor_init(sim_sensor_t *s, const sim_noise_profile_t *p, const sim_mag_env_t *env, double rate,
                     uint64_t seed);

typedef struct {
    double g[3], a[3], m[3]; /* rad/s, m/s^2, uT */
    double inc[3];           /* rad, angle increment over the interval ending now */
} sim_reading_t;

/* One sample at t: true body rate w, true increment over (t - 1/rate, t], true
 * orientation q and the sensor's world acceleration acc. */
/* The matrix that undoes the gyro's drawn scale and axis errors: the gyro reads M diag(s) w + b, so
 * w = G (g - b) with G = (M diag(s))^-1 (qtrack sim --errors writes it as gyro_matrix). */
void sim_sensor_gyro_undo(const sim_sensor_t *s, double G[3][3]);
void sim_sensor_sample(sim_sensor_t *s, double t, qt_vec3d_t w, qt_vec3d_t inc, qt_quatd_t q, qt_vec3d_t acc,
                       sim_reading_t *out);

#endif
