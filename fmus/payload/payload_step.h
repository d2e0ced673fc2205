/* The trolley-payload unit's state and model in C (model.py's PayloadState and PayloadModel),
 * shared by trolley_payload.c (the FMU's model calls) and payload_step.c (the step: integrator.py's
 * advance with the buffer contacts, model.py's check, corrected, dynamic_stiffness, look_ahead,
 * start_sensitivity). */
#ifndef PAYLOAD_STEP_H
#define PAYLOAD_STEP_H

#include "model.h"

#define PI 3.14159265358979323846
#define SWITCH_TOLERANCE 1e-9    /* s: hosts keep time in integer nanoseconds */
#define AXIAL_RESOLUTION 0.3     /* omega h of an internal RK4 step on the cable's stretching modes */
#define UNRESOLVED_AXIAL 1.0     /* omega h of one where the communication step does not resolve them */
#define SWING_RESOLUTION 0.1     /* omega h of one on the swing with the trolley rolling along */
#define STIFFNESS_PROBE 1e-3     /* m/s2: model.STIFFNESS_PROBE */
#define SENSITIVITY_PROBE 0.1    /* m/s2: model.SENSITIVITY_PROBE */
enum { INPUT = 0, BANG_BANG = 1, HARMONIC = 2 };

typedef struct {                 /* the latest end-buffer contact */
    double start, side, peak, released;
} Contact;

typedef struct {                 /* the latest step's start (PayloadState.before) */
    double y[10], girder[12], f_input, contacts;
    Contact last;
    double t, h, taken;
} Start;

typedef struct {                 /* everything a step changes, as doubles (the FMU state) */
    double y[10];                /* x_T, theta, phi, delta, their rates, drive work, buffer work */
    double girder[12];           /* the girder point held over the step: s, sd, a0, slope */
    double anchor[6];            /* the girder point (s, sd) the state refers to */
    double f_input, f_drive;
    double datum[2];             /* heights of trolley and payload in the first configuration */
    double started, contacts, reported;
    Contact last;
    Start before;
    double stiffness[3];         /* the latest step's dynamic stiffness K_yy, K_yz, K_zz (0 before it) */
    double time;                 /* the time the state holds for */
    double ahead[8], has_ahead;  /* model.look_ahead: x_T, xd_T, xdd_T, load (3), s_ref (v, w) */
    double ending[6], has_ending; /* model.extrapolated: the girder's a0 and slope at the step's end */
    double sensitivity[6], has_sensitivity; /* model.start_sensitivity: Ks (3), Cs (3) of the prediction */
} State;

struct Model {
    double p[9];                 /* kernel.c's parameters: m_T, m_p, l_p, k, g, x_min, x_max, k_b, c_b */
    double theta0, phi0, delta0, x_T0, height, max_step;
    int profile;
    double bb_distance, bb_start, bb_pulse, hm_amplitude, hm_ratio;
    State state;
    char released[4][160];       /* contacts that ended during the step being taken, to report */
    int n_released;
};

double trolley_bang_bang(const Model *m, double t);
double trolley_omega_n(const Model *m);
double trolley_advance(Model *m, State *s, double *y, double t, double H);
int trolley_refused(const Model *m, Instance *inst, const double *y, double t);
void trolley_predict(const double *g, const double *y0, const double *y, double h, double *anchor);
int trolley_correct(Model *m, Instance *inst, State *s, const double *girder);
void trolley_dynamic_stiffness(Model *m, State *s);
int trolley_extrapolated(const Start *prior, const double *girder, double ahead, double *out);
void trolley_look_ahead(Model *m, State *s, double h, const double *ending);
void trolley_start_sensitivity(Model *m, State *s, const double *ending);

#endif
