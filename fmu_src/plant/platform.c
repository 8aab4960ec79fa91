#include <math.h>
#include <stdint.h>
#include <string.h>

#include "platform.h"

static const double TWO_PI = 6.283185307179586;

static uint64_t splitmix64(uint64_t *state) {
    uint64_t z = (*state += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
}

/* Uniform in [0, 1) with 53 random bits. */
static double uniform(uint64_t *state) {
    return (double)(splitmix64(state) >> 11) * (1.0 / 9007199254740992.0);
}

double platform_hash_uniform(int seed, int trial, unsigned int index, unsigned int salt) {
    uint64_t state = ((uint64_t)(uint32_t)seed << 32) ^ (uint64_t)(uint32_t)trial ^
                     ((uint64_t)index * 0xD1B54A32D192ED03ULL) ^ ((uint64_t)salt << 48);
    return uniform(&state);
}

/* Standard normal (Box-Muller) from two uniforms. */
static double normal(uint64_t *state) {
    const double u1 = 1.0 - uniform(state), u2 = uniform(state);
    return sqrt(-2.0 * log(u1)) * cos(TWO_PI * u2);
}

static void draw_rocking(Platform *pf, int seed, int trial, const PlatformRocking *r) {
    /* A second stream: the salt in the top bits keeps it apart from the first one. */
    uint64_t state = (((uint64_t)(uint32_t)seed << 32) | (uint64_t)(uint32_t)trial) ^ 0x5BD1E9955BD1E995ULL;
    int j, k;
    pf->pivot_height = r->pivot_height;
    /* A random-phase multisine: ROCK_SINES sinusoids per axis on an evenly spaced grid of 2 ROCK_SINES
       frequencies f_min + i (f_max - f_min) / (2 ROCK_SINES), i = 0, 1, ... (axis x on the even i, axis y
       on the odd ones), phases drawn per trial. When the spacing is a multiple of 1 / (trial length), the
       sinusoids are orthogonal over the trial and the rocking has the same RMS in every trial: trials
       differ in the shape of the rocking, not in its size (random frequencies would beat, and the
       RMS of a trial would vary by the luck of the draw). */
    pf->rock_amplitude = r->rock_rms * sqrt(2.0 / ROCK_SINES);
    for (j = 0; j < 2; j++) {
        for (k = 0; k < ROCK_SINES; k++) {
            const double slot = (2.0 * k + j) / (2.0 * ROCK_SINES);
            pf->rock_frequency[j][k] = r->rock_f_min + (r->rock_f_max - r->rock_f_min) * slot;
            pf->rock_phase[j][k] = TWO_PI * uniform(&state);
        }
    }
    for (j = 0; j < N_JOINTS; j++) {
        const double factor = 1.0 + r->friction_variation * normal(&state);
        pf->friction_factor[j] = factor > 0.0 ? factor : 0.0;
    }
}

void platform_draw(Platform *pf, int seed, int trial, double accel_rms, double accel_rms_z, double f_min,
                   double f_max, double tilt_max, const PlatformRocking *rocking) {
    uint64_t state = ((uint64_t)(uint32_t)seed << 32) | (uint64_t)(uint32_t)trial;
    const double rms[3] = {accel_rms, accel_rms, accel_rms_z};
    int j, k;

    /* Tilt by theta about the horizontal axis u = (-sin psi, cos psi, 0): the base z axis leans towards
       azimuth psi. R_tilt is the transpose of that rotation (Rodrigues), mapping gravity into the base. */
    {
        const double theta = tilt_max * uniform(&state);
        const double psi = TWO_PI * uniform(&state);
        const double u[3] = {-sin(psi), cos(psi), 0.0};
        const double cos_t = cos(theta), sin_t = sin(theta);
        const double cross[3][3] = {{0.0, -u[2], u[1]}, {u[2], 0.0, -u[0]}, {-u[1], u[0], 0.0}};
        int r, c;
        for (r = 0; r < 3; r++) {
            for (c = 0; c < 3; c++) {
                pf->tilt[c][r] = (r == c ? cos_t : 0.0) + sin_t * cross[r][c] + (1.0 - cos_t) * u[r] * u[c];
            }
        }
    }

    for (j = 0; j < 3; j++) {
        pf->amplitude[j] = rms[j] * sqrt(2.0 / PLATFORM_SINES);
        for (k = 0; k < PLATFORM_SINES; k++) {
            pf->frequency[j][k] = f_min + (f_max - f_min) * uniform(&state);
            pf->phase[j][k] = TWO_PI * uniform(&state);
        }
    }
    draw_rocking(pf, seed, trial, rocking);
    pf->cached = 0;
    pf->ready = 1;
}

void platform_gravity(Platform *pf, const double g[3], double t, double g_eff[3], double a_base[3],
                      double alpha[2]) {
    double g_tilt[3], theta[2] = {0.0, 0.0};
    int j, k;
    if (pf->cached && t == pf->cached_t && g[0] == pf->cached_g[0] && g[1] == pf->cached_g[1] &&
        g[2] == pf->cached_g[2]) {
        memcpy(g_eff, pf->cached_g_eff, sizeof(pf->cached_g_eff));
        memcpy(a_base, pf->cached_a_base, sizeof(pf->cached_a_base));
        memcpy(alpha, pf->cached_alpha, sizeof(pf->cached_alpha));
        return;
    }
    for (j = 0; j < 3; j++) {
        double sum = 0.0;
        if (pf->amplitude[j] != 0.0) {
            for (k = 0; k < PLATFORM_SINES; k++) {
                sum += sin(TWO_PI * pf->frequency[j][k] * t + pf->phase[j][k]);
            }
        }
        a_base[j] = pf->amplitude[j] * sum;
    }
    alpha[0] = alpha[1] = 0.0;
    if (pf->rock_amplitude != 0.0) {
        for (j = 0; j < 2; j++) {
            for (k = 0; k < ROCK_SINES; k++) {
                const double w = TWO_PI * pf->rock_frequency[j][k];
                const double s = sin(w * t + pf->rock_phase[j][k]);
                theta[j] += pf->rock_amplitude * s;
                alpha[j] -= pf->rock_amplitude * w * w * s;
            }
        }
        /* The base origin sits pivot_height above the rocking axes: a_rock = alpha x (0, 0, h). */
        a_base[0] += alpha[1] * pf->pivot_height;
        a_base[1] -= alpha[0] * pf->pivot_height;
    }
    for (j = 0; j < 3; j++) {
        g_tilt[j] = pf->tilt[j][0] * g[0] + pf->tilt[j][1] * g[1] + pf->tilt[j][2] * g[2];
    }
    if (pf->rock_amplitude != 0.0) {
        /* Base frame = tilted frame turned by Rx(theta_x) Ry(theta_y); gravity seen from the base is
           the transpose applied: first Rx^T, then Ry^T. */
        const double cx = cos(theta[0]), sx = sin(theta[0]), cy = cos(theta[1]), sy = sin(theta[1]);
        const double y1 = cx * g_tilt[1] + sx * g_tilt[2], z1 = -sx * g_tilt[1] + cx * g_tilt[2];
        const double x1 = g_tilt[0];
        g_tilt[0] = cy * x1 - sy * z1;
        g_tilt[1] = y1;
        g_tilt[2] = sy * x1 + cy * z1;
    }
    for (j = 0; j < 3; j++) g_eff[j] = g_tilt[j] - a_base[j];
    pf->cached = 1;
    pf->cached_t = t;
    memcpy(pf->cached_g, g, sizeof(pf->cached_g));
    memcpy(pf->cached_g_eff, g_eff, sizeof(pf->cached_g_eff));
    memcpy(pf->cached_a_base, a_base, sizeof(pf->cached_a_base));
    memcpy(pf->cached_alpha, alpha, sizeof(pf->cached_alpha));
}
