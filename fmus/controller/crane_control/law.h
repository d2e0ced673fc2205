/* The anti-sway control law in C (law.py is the reference; tests/test_native.py holds the two
 * equal): the discrete LQR gain of the rigid trolley-pendulum and the shaped reference move. */
#ifndef CRANE_CONTROL_LAW_H
#define CRANE_CONTROL_LAW_H

typedef struct {
    double m_T, m_p, l, g, x_start, x_target, t_start, move_time;
    int shaping, sway_feedback;
    double max_position_error, max_speed_error, max_swing, max_swing_rate, f_max, design_step;
} ControllerParameters;

typedef struct {
    ControllerParameters p;
    double gain[4];                /* K on [x - r, xd - v, theta, theta_d] */
    double a;                      /* the unshaped move's acceleration [m/s2] */
    double times[3], weights[3];   /* the shaper's impulses */
    int impulses;
} AntiSwayLaw;

/* The law for p; 0, or non-zero when the Riccati equation has no stabilising solution. */
int law_init(AntiSwayLaw *law, const ControllerParameters *p);
/* The reference r, rate v and acceleration at t [s]. */
void law_reference(const AntiSwayLaw *law, double t, double *r, double *v, double *acc);
/* The saturated force [N] to hold over [t, t + h]; *r and *wanted: the reference and the
 * force before saturation. */
double law_force(const AntiSwayLaw *law, double t, double h, double x, double xd, double theta, double theta_d,
                 double *r, double *wanted);

#endif
