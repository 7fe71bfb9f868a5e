/*
 * A plain C implementation of Model 1 of "Modelling and control of a flapping-wing micro air vehicle
 * in hover" (eq. 2.6, with the quasi-steady wing loads of eqs. 2.30-2.40), integrated by classical RK4 on
 * the phase-locked grid hawkmoth uses: the yardstick of hawkmoth's benchmarks ("how fast would a careful
 * native implementation be on this machine"), and an independent check of its Model 1 field.
 *
 * Two fields, each stepped by the same RK4 loop:
 * - hm_model1_run: written from the equations, not from hawkmoth's code: the wing's kinematics and frames
 *   are computed once per half-step phase of the beat, the field does the rest at every stage;
 * - hm_model1_run_reduced: the field reduced at each phase to what the state still changes (the algebra of
 *   hawkmoth's model::slot, for Model 1): the velocity across and along the chord affine in (u, w, q), one
 *   square root and one division side by side, the loads as two fixed vectors. The careful native
 *   implementation of the same arithmetic, against which hawkmoth's compiled code is measured.
 * Compiled with -O3 -march=native -fno-math-errno by the crate's build script.
 */
#include <math.h>
#include <stdlib.h>

#include "model1.h"

/* The wing at one phase: rates, pitch sine and cosine, the frames' unit vectors in body axes. */
typedef struct {
    double phi_dot, alpha_dot, ca, sa;
    double ez[3], ex1[3], ey1[3], exw[3];
} phase_t;

static void kinematics(const hm_model1 *p, double tau, phase_t *k) {
    double s = sin(p->omega * tau), c = cos(p->omega * tau);
    double th = tanh(p->pitch_sharpness * c);
    double phi = p->flap_offset - p->flap_amplitude * s;
    double a = p->pitch_amplitude - M_PI_2;
    double alpha = a * th + p->pitch_offset + M_PI_2;
    double sp = sin(phi), cp = cos(phi), sa = sin(alpha), ca = cos(alpha);
    k->phi_dot = -p->flap_amplitude * p->omega * c;
    k->alpha_dot = a * (1.0 - th * th) * (-p->pitch_sharpness * p->omega * s);
    k->ca = ca;
    k->sa = sa;
    /* Stroke plane normal z_sp, the flapping frame's x' and y' (= span), and the chord x_w. */
    double ez[3] = {p->sin_beta, 0.0, p->cos_beta};
    double ex1[3] = {cp * p->cos_beta, sp, -cp * p->sin_beta};
    double ey1[3] = {-sp * p->cos_beta, cp, sp * p->sin_beta};
    for (int i = 0; i < 3; i++) {
        k->ez[i] = ez[i];
        k->ex1[i] = ex1[i];
        k->ey1[i] = ey1[i];
        k->exw[i] = ex1[i] * ca - ez[i] * sa;
    }
}

static inline void field(const hm_model1 *p, const phase_t *k, const double x[4], double dx[4]) {
    double u = x[0], w = x[1], theta = x[2], q = x[3];
    double qb = q * p->body_rate_gain;
    /* Centre of pressure relative to the hinge, and the wing's angular velocity. */
    double arm[3], om[3];
    for (int i = 0; i < 3; i++) {
        arm[i] = k->exw[i] * p->cp_chord + k->ey1[i] * p->cp_span;
        om[i] = k->ez[i] * k->phi_dot + k->ey1[i] * (k->alpha_dot * p->pitch_rate_gain);
    }
    om[1] += qb;
    /* eq. 2.34: V_b + omega_b x R_h + Omega_w x R_ac (R_h = (hx, hy, 0), omega_b = (0, qb, 0)). */
    double v[3] = {
        u + om[1] * arm[2] - om[2] * arm[1],
        om[2] * arm[0] - om[0] * arm[2],
        w - qb * p->hinge_x + om[0] * arm[1] - om[1] * arm[0],
    };
    double ux = v[0] * k->ex1[0] + v[1] * k->ex1[1] + v[2] * k->ex1[2];
    double uz = v[0] * k->ez[0] + v[1] * k->ez[1] + v[2] * k->ez[2];
    double fx = 0.0, fz = 0.0, my = 0.0;
    double speed = sqrt(ux * ux + uz * uz);
    if (speed != 0.0) {
        /* Angle of attack from U to the chord (cos a, -sin a) in the (x', z') plane; eqs. 2.37-2.38. */
        double sn = (-ux * k->sa - uz * k->ca) / speed;
        double cs = (ux * k->ca - uz * k->sa) / speed;
        double cn = 3.4 * sn, c2 = cs * cs - sn * sn, ct = 0.4 * c2 * c2;
        double cl = cn * cs - ct * sn, cd = cn * sn + ct * cs;
        double kk = speed * p->half_rho_area;
        double f1 = kk * (-cl * uz - cd * ux), f3 = kk * (cl * ux - cd * uz);
        double F[3];
        for (int i = 0; i < 3; i++) F[i] = k->ex1[i] * f1 + k->ez[i] * f3;
        double px = p->hinge_x + arm[0], pz = arm[2];
        /* Both wings: twice the right wing's longitudinal loads; M = (R_h + R_ac) x F. */
        fx = 2.0 * F[0];
        fz = 2.0 * F[2];
        my = 2.0 * (pz * F[0] - px * F[2]);
    }
    dx[0] = fx / p->body_mass - sin(theta) * p->gravity - q * w;
    dx[1] = fz / p->body_mass + cos(theta) * p->gravity + q * u;
    dx[2] = q;
    dx[3] = my / p->body_inertia_y;
}

/* The reduced field at one phase: S = |U| sin a, C = |U| cos a as [1, u, w, q] . these; the rates per unit
 * of N = |U| S and T = (C^2 - S^2)^2 / |U|^2. */
typedef struct {
    double s[4], c[4], n[3], t[3];
} reduced_t;

static void reduce(const hm_model1 *p, const phase_t *k, reduced_t *r) {
    double arm[3], om[3], own[3];
    for (int i = 0; i < 3; i++) {
        arm[i] = k->exw[i] * p->cp_chord + k->ey1[i] * p->cp_span;
        om[i] = k->ez[i] * k->phi_dot + k->ey1[i] * (k->alpha_dot * p->pitch_rate_gain);
    }
    own[0] = om[1] * arm[2] - om[2] * arm[1];
    own[1] = om[2] * arm[0] - om[0] * arm[2];
    own[2] = om[0] * arm[1] - om[1] * arm[0];
    double rate[3] = {arm[2] * p->body_rate_gain, 0.0, -(p->hinge_x + arm[0]) * p->body_rate_gain};
    const double *e[2] = {k->ex1, k->ez};
    double u[2][4];
    for (int j = 0; j < 2; j++) {
        u[j][0] = own[0] * e[j][0] + own[1] * e[j][1] + own[2] * e[j][2];
        u[j][1] = e[j][0];
        u[j][2] = e[j][2];
        u[j][3] = rate[0] * e[j][0] + rate[2] * e[j][2];
    }
    double cx = k->ca, cz = -k->sa;
    for (int i = 0; i < 4; i++) {
        r->s[i] = u[0][i] * cz - u[1][i] * cx;
        r->c[i] = u[0][i] * cx + u[1][i] * cz;
    }
    double px = p->hinge_x + arm[0], pz = arm[2], kk = 2.0 * p->half_rho_area;
    double load[2][3];
    for (int j = 0; j < 2; j++) {
        load[j][0] = e[j][0] * kk / p->body_mass;
        load[j][1] = e[j][2] * kk / p->body_mass;
        load[j][2] = (pz * e[j][0] - px * e[j][2]) * kk / p->body_inertia_y;
    }
    for (int i = 0; i < 3; i++) {
        r->n[i] = 3.4 * (-cz * load[0][i] + cx * load[1][i]);
        r->t[i] = -0.4 * (cx * load[0][i] + cz * load[1][i]);
    }
}

static inline void field_reduced(const hm_model1 *p, const reduced_t *r, const double x[4], double dx[4]) {
    double u = x[0], w = x[1], theta = x[2], q = x[3];
    double s = (r->s[0] + r->s[1] * u) + (r->s[2] * w + r->s[3] * q);
    double c = (r->c[0] + r->c[1] * u) + (r->c[2] * w + r->c[3] * q);
    double sp2 = s * s + c * c, n = 0.0, t = 0.0;
    if (sp2 != 0.0) {
        double d = c * c - s * s;
        n = sqrt(sp2) * s;
        t = d * d / sp2;
    }
    dx[0] = (r->n[0] * n + r->t[0] * t) - (sin(theta) * p->gravity + q * w);
    dx[1] = (r->n[1] * n + r->t[1] * t) + (cos(theta) * p->gravity + q * u);
    dx[2] = q;
    dx[3] = r->n[2] * n + r->t[2] * t;
}

/* The RK4 loop on the phase-locked grid, over a table of `slots` per-phase entries of type T and field F. */
#define RK4_LOOP(T, F)                                                                                         \
    double k1[4], k2[4], k3[4], k4[4], y[4];                                                                  \
    int j = 0;                                                                                                 \
    for (long s = 0; s < steps; s++) {                                                                         \
        const T *a = &k[2 * j], *m = &k[2 * j + 1], *b = &k[j + 1 == steps_per_beat ? 0 : 2 * j + 2];       \
        F(p, a, x, k1);                                                                                        \
        for (int i = 0; i < 4; i++) y[i] = x[i] + 0.5 * h * k1[i];                                             \
        F(p, m, y, k2);                                                                                        \
        for (int i = 0; i < 4; i++) y[i] = x[i] + 0.5 * h * k2[i];                                             \
        F(p, m, y, k3);                                                                                        \
        for (int i = 0; i < 4; i++) y[i] = x[i] + h * k3[i];                                                   \
        F(p, b, y, k4);                                                                                        \
        int finite = 1;                                                                                        \
        for (int i = 0; i < 4; i++) {                                                                          \
            x[i] = x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);                               \
            finite &= isfinite(x[i]);                                                                          \
        }                                                                                                      \
        if (!finite) {                                                                                         \
            free(k);                                                                                           \
            return 1;                                                                                          \
        }                                                                                                      \
        j = j + 1 == steps_per_beat ? 0 : j + 1;                                                               \
    }                                                                                                          \
    free(k);                                                                                                   \
    return 0;

/* The reduced field at each of the 2 steps_per_beat half-step phases of a grid of step h (NULL without memory). */
static reduced_t *reduced_table(const hm_model1 *p, int steps_per_beat, double h) {
    int slots = 2 * steps_per_beat;
    reduced_t *k = malloc(sizeof(reduced_t) * (size_t)slots);
    if (!k) return NULL;
    for (int i = 0; i < slots; i++) {
        phase_t ph;
        kinematics(p, (i / 2) * h + (i % 2 ? 0.5 * h : 0.0), &ph);
        reduce(p, &ph, &k[i]);
    }
    return k;
}

int hm_model1_run_reduced(const hm_model1 *p, int steps_per_beat, long steps, double x[4]) {
    double h = 2.0 * M_PI / p->omega / steps_per_beat;
    reduced_t *k = reduced_table(p, steps_per_beat, h);
    if (!k) return -1;
    RK4_LOOP(reduced_t, field_reduced)
}

int hm_model1_run(const hm_model1 *p, int steps_per_beat, long steps, double x[4]) {
    int slots = 2 * steps_per_beat;
    double h = 2.0 * M_PI / p->omega / steps_per_beat;
    phase_t *k = malloc(sizeof(phase_t) * (size_t)slots);
    if (!k) return -1;
    for (int i = 0; i < slots; i++) kinematics(p, (i / 2) * h + (i % 2 ? 0.5 * h : 0.0), &k[i]);
    RK4_LOOP(phase_t, field)
}

/* ---- A batch: LANES vehicles with the same constants and controls from their own starts, side by side. ----
 * The reduced field over structure-of-arrays lanes, written so that gcc vectorises every loop over the
 * lanes (AVX2 under -march=native): sin and cos of theta by Cody-Waite reduction and Taylor polynomials
 * (glibc's sin and cos do not vectorise), the quadrant chosen without branches. */
#define LANES 8

static inline void sin_cos_lane(double x, double *s_out, double *c_out) {
    const double shift = 6755399441055744.0;
    double big = x * M_2_PI + shift;
    double n = big - shift;
    double y = ((x - n * 1.5707963267341256) - n * 6.077100506303966e-11) - n * 2.0222662487959506e-21;
    double z = y * y, z2 = z * z, z4 = z2 * z2;
    double p = ((-1.0 / 6.0 + z / 120.0) + z2 * (-1.0 / 5040.0 + z / 362880.0)) +
               z4 * ((-1.0 / 39916800.0 + z / 6227020800.0) + z2 * (-1.0 / 1307674368000.0 + z / 355687428096000.0));
    double s = y + (y * z) * p;
    double q = ((1.0 / 24.0 - z / 720.0) + z2 * (1.0 / 40320.0 - z / 3628800.0)) +
               z4 * ((1.0 / 479001600.0 - z / 87178291200.0) + z2 * (1.0 / 20922789888000.0));
    double hz = 0.5 * z, w = 1.0 - hz;
    double c = w + (((1.0 - w) - hz) + z2 * q);
    unsigned long long quadrant, sb, cb;
    __builtin_memcpy(&quadrant, &big, 8);
    quadrant &= 3;
    __builtin_memcpy(&sb, &s, 8);
    __builtin_memcpy(&cb, &c, 8);
    unsigned long long swap = -(quadrant & 1);
    unsigned long long rs = ((cb & swap) | (sb & ~swap)) ^ ((quadrant >> 1) << 63);
    unsigned long long rc = ((sb & swap) | (cb & ~swap)) ^ (((quadrant ^ (quadrant >> 1)) & 1) << 63);
    __builtin_memcpy(s_out, &rs, 8);
    __builtin_memcpy(c_out, &rc, 8);
}

static inline void field_lanes(const hm_model1 *p, const reduced_t *r, const double x[4][LANES],
                               double dx[4][LANES]) {
    for (int l = 0; l < LANES; l++) {
        double u = x[0][l], w = x[1][l], q = x[3][l], st, ct;
        sin_cos_lane(x[2][l], &st, &ct);
        double s = (r->s[0] + r->s[1] * u) + (r->s[2] * w + r->s[3] * q);
        double c = (r->c[0] + r->c[1] * u) + (r->c[2] * w + r->c[3] * q);
        /* Both computed, then chosen: no control flow, so the loop vectorises. */
        double sp2 = s * s + c * c, d = c * c - s * s;
        double n1 = sqrt(sp2) * s, t1 = d * d / sp2;
        double n = sp2 != 0.0 ? n1 : 0.0, t = sp2 != 0.0 ? t1 : 0.0;
        dx[0][l] = (r->n[0] * n + r->t[0] * t) - (st * p->gravity + q * w);
        dx[1][l] = (r->n[1] * n + r->t[1] * t) + (ct * p->gravity + q * u);
        dx[2][l] = q;
        dx[3][l] = r->n[2] * n + r->t[2] * t;
    }
}

int hm_model1_run_batch(const hm_model1 *p, int steps_per_beat, long steps, double x[4][LANES]) {
    double h = 2.0 * M_PI / p->omega / steps_per_beat;
    reduced_t *k = reduced_table(p, steps_per_beat, h);
    if (!k) return -1;
    double k1[4][LANES], k2[4][LANES], k3[4][LANES], k4[4][LANES], y[4][LANES];
    int j = 0, rc = 0;
    for (long s = 0; s < steps && !rc; s++) {
        const reduced_t *a = &k[2 * j], *m = &k[2 * j + 1], *b = &k[j + 1 == steps_per_beat ? 0 : 2 * j + 2];
        field_lanes(p, a, x, k1);
        for (int i = 0; i < 4; i++)
            for (int l = 0; l < LANES; l++) y[i][l] = x[i][l] + 0.5 * h * k1[i][l];
        field_lanes(p, m, (const double(*)[LANES])y, k2);
        for (int i = 0; i < 4; i++)
            for (int l = 0; l < LANES; l++) y[i][l] = x[i][l] + 0.5 * h * k2[i][l];
        field_lanes(p, m, (const double(*)[LANES])y, k3);
        for (int i = 0; i < 4; i++)
            for (int l = 0; l < LANES; l++) y[i][l] = x[i][l] + h * k3[i][l];
        field_lanes(p, b, (const double(*)[LANES])y, k4);
        int finite = 1;
        for (int i = 0; i < 4; i++)
            for (int l = 0; l < LANES; l++) {
                x[i][l] = x[i][l] + h / 6.0 * (k1[i][l] + 2.0 * k2[i][l] + 2.0 * k3[i][l] + k4[i][l]);
                finite &= isfinite(x[i][l]);
            }
        rc = !finite;
        j = j + 1 == steps_per_beat ? 0 : j + 1;
    }
    free(k);
    return rc;
}
