/* Model 1 in plain C (model1.c): its constants, and RK4 on the phase-locked grid. */
#ifndef HM_MODEL1_H
#define HM_MODEL1_H

typedef struct {
    /* Stroke: omega (rad/s), phi_m, pitch sharpness k, sin and cos of the stroke plane angle, the controls. */
    double omega, flap_amplitude, pitch_sharpness, sin_beta, cos_beta;
    double flap_offset, pitch_amplitude, pitch_offset;
    /* Wing: rho A / 2, hinge (x, y), the centre of pressure's chordwise and spanwise offsets. */
    double half_rho_area, hinge_x, hinge_y, cp_chord, cp_span;
    /* Body, and the switches of the pitch and body rates in the wing's velocity (1 or 0). */
    double body_mass, body_inertia_y, gravity;
    double pitch_rate_gain, body_rate_gain;
} hm_model1;

/* `steps` RK4 steps of `steps_per_beat` per beat from `x` (overwritten): 0, 1 if the state turned
 * non-finite (x is then the first non-finite state), -1 without memory. */
int hm_model1_run(const hm_model1 *p, int steps_per_beat, long steps, double x[4]);

/* The same with the field reduced at each phase (model1.c's header comment). */
int hm_model1_run_reduced(const hm_model1 *p, int steps_per_beat, long steps, double x[4]);

/* The reduced field of 8 vehicles with the same constants side by side (x[i][l]: component i of vehicle l),
 * vectorised over the vehicles; returns as hm_model1_run does (1 if any vehicle's state turned non-finite). */
int hm_model1_run_batch(const hm_model1 *p, int steps_per_beat, long steps, double x[4][8]);

#endif
