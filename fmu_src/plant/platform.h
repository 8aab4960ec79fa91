/* The non-repetitive disturbance: the robot stands on a wheeled mobile platform.
 *
 * The platform is not quite level (a static tilt drawn per trial) and moves (a band-limited random
 * acceleration of its base). Both enter the arm only through the effective gravity in the base frame:
 *
 *     g_eff(t) = R_tilt g - a_base(t),    a_base,j(t) = A_j sum_k sin(2 pi f_jk t + phi_jk)
 *
 * with f_jk uniform in [f_min, f_max], phi_jk uniform in [0, 2 pi) and A_j = rms_j sqrt(2 / N), so that
 * each axis has the requested RMS. Everything is drawn from splitmix64 seeded by (seed, trial).
 *
 * The platform also rocks on its tyres: rotation angles theta_x, theta_y about horizontal axes through
 * a point `pivot_height` below the base, each a sum of N / 2 sinusoids with RMS `rock_rms` at evenly
 * spaced, interleaved frequencies in [rock_f_min, rock_f_max] and phases drawn per trial. The rocking
 * rotates gravity into the base frame, accelerates the base (alpha x r, r from the pivot to the base)
 * and turns it with alpha = theta'' (the base_alpha parameters of the dynamics). Per trial, each
 * joint's friction is scaled by a factor 1 + variation N(0, 1) (at least 0). These draws come from a
 * second stream, so that they leave the draws above unchanged.
 */
#ifndef PLATFORM_H
#define PLATFORM_H

#include "internal_names.h"
#include "variables.h"

#define platform_draw INTERNAL_NAME(platform_draw)
#define platform_gravity INTERNAL_NAME(platform_gravity)
#define platform_hash_uniform INTERNAL_NAME(platform_hash_uniform)

#define ROCK_SINES (PLATFORM_SINES / 2) /* sinusoids per rocking axis */

typedef struct {
    int ready;                           /* 0: parameters changed since the last draw */
    double tilt[3][3];                   /* R_tilt: gravity frame to the tilted base frame */
    double amplitude[3];                 /* per sinusoid, m/s2, base x, y, z */
    double frequency[3][PLATFORM_SINES]; /* Hz */
    double phase[3][PLATFORM_SINES];     /* rad */
    double rock_amplitude;               /* per sinusoid, rad */
    double rock_frequency[2][ROCK_SINES];
    double rock_phase[2][ROCK_SINES];
    double pivot_height;                 /* m */
    double friction_factor[N_JOINTS];    /* this trial's factor on damping and Coulomb friction */
    /* The last platform_gravity result and its (t, g): RK4's two mid-step stages, and each sub-step's
       last stage and the next one's first, ask for the same time; drawing clears it. */
    int cached;
    double cached_t, cached_g[3], cached_g_eff[3], cached_a_base[3], cached_alpha[2];
} Platform;

typedef struct {
    double rock_rms, rock_f_min, rock_f_max, pivot_height, friction_variation;
} PlatformRocking;

void platform_draw(Platform *pf, int seed, int trial, double accel_rms, double accel_rms_z, double f_min,
                   double f_max, double tilt_max, const PlatformRocking *rocking);

/* Effective gravity, base acceleration and base angular acceleration (about x, y) at time t for the
   gravity vector g (all in the base frame). Asked again for the same t and g, it returns the values it
   computed then, which are the same to the bit. */
void platform_gravity(Platform *pf, const double g[3], double t, double g_eff[3], double a_base[3],
                      double alpha[2]);

/* Uniform in [0, 1) from (seed, trial, index, salt): reproducible draws that need no stored state. */
double platform_hash_uniform(int seed, int trial, unsigned int index, unsigned int salt);

#endif
