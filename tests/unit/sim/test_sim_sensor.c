/* sim/sim_sensor.c: the noise of every profile from the Allan deviation at 1 s
 * against the profile's datasheet density, clipping at full scale, quantization to the
 * LSB, determinism, and the ideal profile's exact gravity and magnetic field. */
#include "check.h"
#include "sim_sensor.h"
#include "qtrack/quat.h"


/* Overlapping Allan deviation at tau = m samples of x[0..n). */
static double adev(const double *x, long n, long m)
{
    /* with the cumulative sum y: sigma^2 = sum (y[k+2m] - 2 y[k+m] + y[k])^2 / (2 m^2 (n - 2m)) */
    static double y[1300001];
    y[0] = 0;
    for (long k = 0; k < n; k++) y[k + 1] = y[k] + x[k];
    double s = 0;
    for (long k = 0; k + 2 * m <= n; k++) {
        double d = y[k + 2 * m] - 2 * y[k + m] + y[k];
        s += d * d;
    }
    return sqrt(s / (2.0 * m * m * (double)(n - 2 * m + 1)));
}

static void test_allan(void)
{
    static double gx[3][1200000];
    const double rate = 1000;
    const long n = 1200000; /* 20 minutes at rest */
    sim_mag_env_t env;
    sim_mag_env_default(&env);
    for (int i = 0; i < sim_noise_count(); i++) {
        const sim_noise_profile_t *p = sim_noise_profile(i);
        if (p->g_noise == 0) continue;
        sim_sensor_t s;
        sim_sensor_init(&s, p, &env, rate, 11);
        for (long k = 0; k < n; k++) {
            sim_reading_t r;
            sim_sensor_sample(&s, k / rate, qt_vec3d_make(0, 0, 0), qt_vec3d_make(0, 0, 0), qt_quatd_identity(),
                              qt_vec3d_make(0, 0, 0), &r);
            for (int a = 0; a < 3; a++) gx[a][k] = r.g[a];
        }
        double mean = 0;
        for (int a = 0; a < 3; a++) mean += adev(gx[a], n, (long)rate) / 3;
        double rel = mean / p->g_noise - 1;
        printf("%-9s gyro ADEV(1 s) %.5f deg/s, datasheet density %.5f deg/s/sqrt(Hz) (%+.1f%%)\n", p->name,
               mean / QT_RAD_PER_DEG, p->g_noise / QT_RAD_PER_DEG, 100 * rel);
        CHECK(fabs(rel) <= 0.10, "%s: ADEV at 1 s %.3g vs %.3g", p->name, mean, p->g_noise);
    }
}

static void test_saturation_and_lsb(void)
{
    const sim_noise_profile_t *p = sim_noise_find("mpu6050");
    sim_mag_env_t env;
    sim_mag_env_default(&env);
    sim_sensor_t s;
    sim_sensor_init(&s, p, &env, 100, 3);
    sim_reading_t r;
    /* 3000 deg/s about x, 20 g along z: beyond the 2000 deg/s and 16 g full scales */
    sim_sensor_sample(&s, 0, qt_vec3d_make(3000 * QT_RAD_PER_DEG, 0, 0), qt_vec3d_make(0, 0, 0), qt_quatd_identity(),
                      qt_vec3d_make(0, 0, 20 * 9.80665), &r);
    CHECK(r.g[0] == 2000 * QT_RAD_PER_DEG, "gyro clipped at full scale: %.9g", r.g[0]);
    CHECK(fabs(r.a[2] - 16 * 9.80665) < 1e-9, "accel clipped at 16 g: %.9g", r.a[2]);
    CHECK(s.g_sat >= 1 && s.a_sat >= 1, "clipping counted");
    /* readings are whole LSBs (16.4 LSB per deg/s) */
    double lsb = QT_RAD_PER_DEG / 16.4, q = r.g[1] / lsb;
    CHECK(fabs(q - nearbyint(q)) < 1e-6, "gyro y on the LSB grid: %.9g LSB", q);
}

static void test_ideal_and_determinism(void)
{
    sim_mag_env_t env;
    sim_mag_env_default(&env);
    sim_sensor_t s;
    sim_sensor_init(&s, sim_noise_find("ideal"), &env, 100, 1);
    sim_reading_t r;
    qt_quatd_t q = qt_quatd_from_axis_angle(qt_vec3d_make(1, 2, 3), 1.0);
    qt_vec3d_t w = qt_vec3d_make(0.1, -0.2, 0.3);
    sim_sensor_sample(&s, 0, w, qt_vec3d_make(1e-3, 2e-3, 3e-3), q, qt_vec3d_make(0, 0, 0), &r);
    CHECK(r.g[0] == w.x && r.g[1] == w.y && r.g[2] == w.z, "ideal gyro is the true rate");
    CHECK(r.inc[0] == 1e-3 && r.inc[2] == 3e-3, "ideal increment is the true increment");
    /* gravity and field in the body frame: rotate back and compare with ENU */
    qt_vec3d_t g = qt_quatd_rotate(q, qt_vec3d_make(r.a[0], r.a[1], r.a[2]));
    CHECK(fabs(g.x) < 1e-12 && fabs(g.y) < 1e-12 && fabs(g.z - 9.81) < 1e-12, "specific force up %.15g", g.z);
    qt_vec3d_t m = qt_quatd_rotate(q, qt_vec3d_make(r.m[0], r.m[1], r.m[2]));
    CHECK(fabs(qt_vec3d_norm(m) - 49) < 1e-12, "|B| = 49 uT");
    CHECK(fabs(atan2(-m.z, m.y) / QT_RAD_PER_DEG - 66) < 1e-9 && fabs(m.x) < 1e-12, "inclination 66 deg, north");
    /* a passing disturbance peaks at its centre */
    env.dist_t0 = 5, env.dist_dur = 2, env.dist_amp = 30;
    qt_vec3d_t b = sim_mag_world(&env, 5), b0 = sim_mag_world(&env, 0);
    CHECK(fabs(b.x - 30) < 1e-12 && fabs(b0.x) < 1e-9, "disturbance %.6g at the centre, %.3g far away", b.x, b0.x);
    /* same seed, same numbers; another seed, others */
    sim_sensor_t a1, a2, a3;
    sim_mag_env_default(&env);
    const sim_noise_profile_t *p = sim_noise_find("bmi270");
    sim_sensor_init(&a1, p, &env, 100, 9);
    sim_sensor_init(&a2, p, &env, 100, 9);
    sim_sensor_init(&a3, p, &env, 100, 10);
    int same = 1, differ = 0;
    for (int k = 0; k < 100; k++) {
        sim_reading_t x, y, z;
        sim_sensor_sample(&a1, k * 0.01, w, w, q, w, &x);
        sim_sensor_sample(&a2, k * 0.01, w, w, q, w, &y);
        sim_sensor_sample(&a3, k * 0.01, w, w, q, w, &z);
        same &= !memcmp(&x, &y, sizeof x);
        differ |= memcmp(&x, &z, sizeof x) != 0;
    }
    CHECK(same && differ, "deterministic per seed");
}

int main(void)
{
    test_ideal_and_determinism();
    test_saturation_and_lsb();
    test_allan();
    return check_report("test_sim_sensor");
}
