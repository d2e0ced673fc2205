/* TrolleyPayload as a native FMU: the unit of trolley_payload.py over crane_payload (model.py's
 * PayloadModel and step_state, integrator.py's advance and buffer contacts) in C, over the
 * same compiled RK4 (crane_payload/kernel.c). The Python is the reference; tests/test_native.py
 * holds the two equal. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "kernel.h"
#include "model.h"

/* the girder point's twelve inputs are read as one block s, sd, a0, slope (u, v, w each), in the
 * order trolley_payload.py declares them: a compile error if that order ever changes */
typedef char girder_inputs_in_one_block[VR_sd_u == VR_s_u + 3 && VR_a0_u == VR_s_u + 6 && VR_slope_u == VR_s_u + 9
                                        && VR_slope_w == VR_s_u + 11 ? 1 : -1];

#define PI 3.14159265358979323846
#define SWITCH_TOLERANCE 1e-9    /* s: hosts keep time in integer nanoseconds */
#define AXIAL_RESOLUTION 0.3     /* omega h of an internal RK4 step on the cable's stretching modes */
#define STIFFNESS_PROBE 1e-3     /* m/s2: model.STIFFNESS_PROBE */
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

static int check_parameters(Instance *inst)
{
    const double *v = inst->values;
    char a[32], b[32], c[32];
    const int positive[] = {VR_m_T, VR_m_p, VR_l_p, VR_k, VR_g};
    for (int i = 0; i < 5; i++)
        if (!(v[positive[i]] > 0))
            problem(inst, "%s = %s must be > 0", VARIABLES[positive[i]].name, repr(v[positive[i]], a));
    const int angles[] = {VR_theta0, VR_phi0};
    for (int i = 0; i < 2; i++)
        if (!(fabs(v[angles[i]]) < 1.5))
            problem(inst, "%s = %s rad must satisfy |%s| < 1.5 (angles are in rad)", VARIABLES[angles[i]].name,
                    repr(v[angles[i]], a), VARIABLES[angles[i]].name);
    const int profile = (int)v[VR_profile];
    if (profile < INPUT || profile > HARMONIC)
        problem(inst, "profile = %d must be 0 (input f_x), 1 (bang-bang) or 2 (harmonic)", profile);
    if (profile == BANG_BANG && !(v[VR_bb_pulse] > 0))
        problem(inst, "bb_pulse = %s must be > 0", repr(v[VR_bb_pulse], a));
    if (profile == BANG_BANG && !(v[VR_bb_start] >= 0))
        problem(inst, "bb_start = %s must be \xe2\x89\xa5 0", repr(v[VR_bb_start], a));
    if (profile == HARMONIC && !(v[VR_hm_ratio] > 0))
        problem(inst, "hm_ratio = %s must be > 0", repr(v[VR_hm_ratio], a));
    if (!(v[VR_x_max] > v[VR_x_min]))
        problem(inst, "x_max = %s must exceed x_min = %s", repr(v[VR_x_max], a), repr(v[VR_x_min], b));
    if (!(v[VR_x_min] - 0.1 <= v[VR_x_T0] && v[VR_x_T0] <= v[VR_x_max] + 0.1))
        problem(inst, "x_T0 = %s lies outside the girder [%s, %s]", repr(v[VR_x_T0], a), repr(v[VR_x_min], b),
                repr(v[VR_x_max], c));
    if (v[VR_k_b] < 0 || v[VR_c_b] < 0)
        problem(inst, "k_b = %s, c_b = %s must be \xe2\x89\xa5 0", repr(v[VR_k_b], a), repr(v[VR_c_b], b));
    if (v[VR_max_step] < 0)
        problem(inst, "max_step = %s must be \xe2\x89\xa5 0", repr(v[VR_max_step], a));
    return inst->problems[0] != '\0';
}

Model *model_new(Instance *inst)
{
    if (check_parameters(inst))
        return NULL;
    const double *v = inst->values;
    Model *m = calloc(1, sizeof *m);
    if (!m)
        return NULL;
    const double p[9] = {v[VR_m_T], v[VR_m_p], v[VR_l_p], v[VR_k], v[VR_g], v[VR_x_min], v[VR_x_max], v[VR_k_b],
                         v[VR_c_b]};
    memcpy(m->p, p, sizeof p);
    m->theta0 = v[VR_theta0], m->phi0 = v[VR_phi0], m->delta0 = v[VR_delta0], m->x_T0 = v[VR_x_T0];
    m->height = v[VR_H_F], m->max_step = v[VR_max_step], m->profile = (int)v[VR_profile];
    m->bb_distance = v[VR_bb_distance], m->bb_start = v[VR_bb_start], m->bb_pulse = v[VR_bb_pulse];
    m->hm_amplitude = v[VR_hm_amplitude], m->hm_ratio = v[VR_hm_ratio];
    return m;
}

void model_free(Model *model)
{
    free(model);
}

/* integrator.bang_bang: +F for bb_pulse from bb_start, -F for another, then 0 */
static double bang_bang(const Model *m, double t)
{
    const double force = m->bb_distance * (m->p[0] + m->p[1]) / (m->bb_pulse * m->bb_pulse);
    if (t < m->bb_start)
        return 0.0;
    if (t < m->bb_start + m->bb_pulse)
        return force;
    if (t < m->bb_start + 2.0 * m->bb_pulse)
        return -force;
    return 0.0;
}

static double omega_n(const Model *m)
{
    return sqrt(m->p[4] / m->p[2]);
}

/* PayloadModel.initial_force */
static double initial_force(const Model *m, double t, double f_input)
{
    if (m->profile == BANG_BANG)
        return bang_bang(m, t);
    if (m->profile == HARMONIC)
        return m->hm_amplitude * sin(m->hm_ratio * omega_n(m) * t);
    return f_input;
}

/* PayloadModel.start: the girder point taken as it is; heights measured from here */
static void start(const Model *m, State *s, const double *girder)
{
    memcpy(s->girder, girder, sizeof s->girder);
    memcpy(s->anchor, girder, 6 * sizeof(double));
    const double length = m->p[2] + s->y[3];
    s->datum[0] = m->height + girder[1];
    s->datum[1] = s->datum[0] + length * (-cos(s->y[1]) * cos(s->y[2]));
    s->started = 0.0;
}

int model_initialize(Model *m, Instance *inst)
{
    const double *v = inst->values;
    State *s = &m->state;
    memset(s, 0, sizeof *s);
    const double delta0 = m->delta0 < 0 ? m->p[1] * m->p[4] * cos(m->theta0) * cos(m->phi0) / m->p[3] : m->delta0;
    const double y[10] = {m->x_T0, m->theta0, m->phi0, delta0, 0, 0, 0, 0, 0, 0};
    memcpy(s->y, y, sizeof y);
    s->f_input = v[VR_f_x];
    s->f_drive = initial_force(m, 0.0, s->f_input);
    s->time = inst->start_time;
    start(m, s, &v[VR_s_u]);
    return 0;
}

/* Contacts.track, with each contact that ends kept for the report */
static void track(Model *m, State *s, double t, double x, int side)
{
    const double compression = side > 0 ? x - m->p[6] : m->p[5] - x;
    Contact *c = &s->last;
    if (side && (s->contacts == 0 || c->released != 0)) {
        s->contacts += 1;
        *c = (Contact){t, side, fmax(compression, 0.0), 0.0};
    } else if (side) {
        c->peak = fmax(c->peak, compression);
    } else if (s->contacts > 0 && c->released == 0) {
        c->released = 1.0;
        if (m->n_released < 4)
            snprintf(m->released[m->n_released++], sizeof m->released[0],
                     "trolley met the %s end buffer at t = %.6g s, peak compression %.3g mm",
                     c->side > 0 ? "right (x_max)" : "left (x_min)", c->start, c->peak * 1e3);
    }
}

/* integrator._switch_fraction: the largest fraction of the step that stays in mode */
static double switch_fraction(const Model *m, const double *y, double t, double h, const double *force,
                              const double *held, int mode)
{
    double lo = 0.0, hi = 1.0, y_mid[10];
    for (int i = 0; i < 48; i++) {
        const double mid = 0.5 * (lo + hi);
        payload_rk4(m->p, y, t, mid * h, force, held, mode, y_mid);
        if (payload_buffer_mode(m->p, y_mid[0], y_mid[4]) == mode)
            lo = mid;
        else
            hi = mid;
    }
    return hi;
}

/* integrator._contact_step: one RK4 step of size h, cut where the buffer mode switches and
 * refined in contact */
static void contact_step(Model *m, State *s, double *y, double t, double h, const double *force, const double *held)
{
    const double end = t + h;
    int mode = payload_buffer_mode(m->p, y[0], y[4]);
    const double h_contact = 2 * PI / sqrt(fmax(m->p[7], 1e-300) / m->p[0]) / 20.0;
    double y1[10];
    while (end - t > 1e-12 * fmax(1.0, fabs(end))) {
        double step = mode == 0 ? end - t : fmin(end - t, h_contact);
        payload_rk4(m->p, y, t, step, force, held, mode, y1);
        int new_mode = payload_buffer_mode(m->p, y1[0], y1[4]);
        if (new_mode != mode) {
            const double f = switch_fraction(m, y, t, step, force, held, mode);
            if (f * step > 1e-12) {
                step *= f;
                payload_rk4(m->p, y, t, step, force, held, mode, y1);
                new_mode = payload_buffer_mode(m->p, y1[0], y1[4]);
            }
        }
        t += step;
        memcpy(y, y1, sizeof y1);
        mode = new_mode;
        track(m, s, t, y[0], mode);
    }
}

/* integrator.drive: the force over a piece of the step around t_mid, as kernel.c's [value, omega] */
static void drive(const Model *m, double f_input, double t_mid, double *force)
{
    force[0] = m->profile == BANG_BANG ? bang_bang(m, t_mid) : m->profile == HARMONIC ? m->hm_amplitude : f_input;
    force[1] = m->profile == HARMONIC ? m->hm_ratio * omega_n(m) : 0.0;
}

/* integrator.axial_step: the longest internal step that resolves the cable's stretching modes */
static double axial_step(const Model *m, const double *y)
{
    const double e_x = sin(y[1]) * cos(y[2]);
    return AXIAL_RESOLUTION / sqrt(m->p[3] / m->p[1] + m->p[3] * e_x * e_x / m->p[0]);
}

/* integrator.advance: y over [t, t + H] cut at the drive's switch times; returns the force at the end */
static double advance(Model *m, State *s, double *y, double t, double H)
{
    const double end = t + H, h_max = fmin(m->max_step > 0 ? m->max_step : H, axial_step(m, y));
    double edges[5] = {t}, force[2] = {0.0, 0.0}, held[6];
    int n_edges = 1;
    if (m->profile == BANG_BANG) {
        const double switches[3] = {m->bb_start, m->bb_start + m->bb_pulse, m->bb_start + 2 * m->bb_pulse};
        for (int i = 0; i < 3; i++)
            if (t + SWITCH_TOLERANCE < switches[i] && switches[i] < end - SWITCH_TOLERANCE)
                edges[n_edges++] = switches[i];
    }
    edges[n_edges++] = end;
    memcpy(held, s->girder + 6, sizeof held);        /* a0, slope */
    for (int k = 0; k + 1 < n_edges; k++) {
        const double a = edges[k], b = edges[k + 1];
        drive(m, s->f_input, 0.5 * (a + b), force);
        const int n = (int)fmax(1.0, ceil((b - a) / h_max - 1e-9));
        if (s->contacts == 0 || s->last.released != 0) {
            double free[10];
            if (!payload_free_steps(m->p, y, a, b, n, force, held, free)) {
                memcpy(y, free, sizeof free);
                continue;
            }
        }
        for (int i = 0; i < n; i++)
            contact_step(m, s, y, a + (b - a) * i / n, (b - a) / n, force, held);
    }
    return force[1] == 0.0 ? force[0] : force[0] * sin(force[1] * end);
}

/* model.check: the reason the state y at t must not be continued from, or 0 */
static int refused(const Model *m, Instance *inst, const double *y, double t)
{
    static const char *names[] = {"x_T", "theta", "phi", "delta", "xd_T", "theta_d", "phi_d", "delta_d"};
    char a[32], b[32], c[32];
    for (int i = 0; i < 8; i++)
        if (!isfinite(y[i])) {
            report(inst, STATUS_DISCARD, "%s = %s at t = %.6g s: the state is not finite", names[i], repr(y[i], a), t);
            return 1;
        }
    if (y[3] <= -0.5 * m->p[2]) {
        report(inst, STATUS_DISCARD, "payload within half the rope's length of the trolley at t = %.6g s (delta = "
               "%.6g m, l_p = %g m): a slack cable this far is outside the model", t, y[3], m->p[2]);
        return 1;
    }
    if (!(m->p[5] - 0.1 <= y[0] && y[0] <= m->p[6] + 0.1)) {
        report(inst, STATUS_DISCARD, "x_T = %.6g m at t = %.6g s: the trolley left the girder [%s, %s] by more "
               "than 0.1 m", y[0], t, repr(m->p[5], b), repr(m->p[6], c));
        return 1;
    }
    (void)a;
    return 0;
}

/* model._predicted_anchor: the trolley point (s, sd) the held motion predicts, s'' = a0 + xdd_T s' */
static void predict(const double *g, const double *y0, const double *y, double h, double *anchor)
{
    const double travel = y[0] - y0[0] - y0[4] * h, gain = y[4] - y0[4], half = 0.5 * h * h;
    for (int i = 0; i < 3; i++) {
        anchor[i] = g[i] + h * g[3 + i] + half * g[6 + i] + travel * g[9 + i];
        anchor[3 + i] = g[3 + i] + h * g[6 + i] + gain * g[9 + i];
    }
}

/* model.step_state from the start b with the girder point g held: the end y and force into out */
static double step_from(Model *m, const Start *b, const double *g, State *out, double *y)
{
    memcpy(out->girder, g, sizeof out->girder);
    out->f_input = b->f_input, out->contacts = b->contacts, out->last = b->last;
    memcpy(y, b->y, sizeof b->y);
    return advance(m, out, y, b->t, b->h);
}

/* model.corrected: the latest step taken again with the girder's mean acceleration (v, w) that the
 * reported point implies; 1 if the physics refuses it */
static int correct(Model *m, Instance *inst, State *s, const double *girder)
{
    const Start *b = &s->before;
    const double h = b->h, travel = s->y[0] - b->y[0] - b->y[4] * h;
    double g[12], y[10];
    memcpy(g, b->girder, sizeof g);
    for (int j = 1; j < 3; j++)
        g[6 + j] = 2.0 * (girder[j] - b->girder[j] - h * b->girder[3 + j] - travel * b->girder[9 + j]) / (h * h);
    State trial = *s;
    const double force = step_from(m, b, g, &trial, y);
    if (refused(m, inst, y, b->t + h))
        return 1;
    predict(g, b->y, y, h, s->anchor);
    memcpy(s->y, y, sizeof y);
    s->f_drive = force, s->contacts = trial.contacts, s->last = trial.last;
    return 0;
}

/* model.dynamic_stiffness: -(2/h^2) dF_c/d(abar) (v, w) by a difference, symmetrised */
static void dynamic_stiffness(Model *m, State *s)
{
    const Start *b = &s->before;
    const double *y = s->y, kd0 = y[3] > 0.0 ? m->p[3] * y[3] : 0.0;
    const double f0[2] = {-kd0 * cos(y[1]) * cos(y[2]), -kd0 * sin(y[2])};
    double column[2][2], g[12], yj[10];
    for (int j = 1; j < 3; j++) {
        State trial = *s;
        memcpy(g, b->girder, sizeof g);
        g[6 + j] += STIFFNESS_PROBE;
        step_from(m, b, g, &trial, yj);
        if (!isfinite(yj[0] + yj[1] + yj[2] + yj[3] + yj[4] + yj[5] + yj[6] + yj[7]) || yj[3] <= -0.5 * m->p[2]
            || !(m->p[5] - 0.1 <= yj[0] && yj[0] <= m->p[6] + 0.1)) {   /* a refused probe: the cable's own */
            double o[16];
            payload_observables(m->p, y, s->f_drive, s->girder + 6, s->anchor, m->height, s->datum, o);
            memcpy(s->stiffness, o + 4, 3 * sizeof(double));
            return;
        }
        const double kd = yj[3] > 0.0 ? m->p[3] * yj[3] : 0.0;
        column[j - 1][0] = (-kd * cos(yj[1]) * cos(yj[2]) - f0[0]) / STIFFNESS_PROBE;
        column[j - 1][1] = (-kd * sin(yj[2]) - f0[1]) / STIFFNESS_PROBE;
    }
    const double c = 2.0 / (b->h * b->h);
    s->stiffness[0] = -c * column[0][0];
    s->stiffness[1] = -0.5 * c * (column[0][1] + column[1][0]);
    s->stiffness[2] = -c * column[1][1];
}

/* model.look_ahead: the next step of h from the predicted girder point with the held a0, slope and
 * input force; into s->ahead, or has_ahead = 0 if the physics refuses it */
static void look_ahead(Model *m, State *s, double h)
{
    Start from = {.f_input = s->f_input, .contacts = s->contacts, .last = s->last, .t = s->time, .h = h};
    memcpy(from.y, s->y, sizeof from.y);
    memcpy(from.girder, s->girder, sizeof from.girder);
    memcpy(from.girder, s->anchor, 6 * sizeof(double));
    State trial = *s;
    double y[10], anchor[6], o[16];
    const double force = step_from(m, &from, from.girder, &trial, y);
    s->has_ahead = isfinite(y[0] + y[1] + y[2] + y[3] + y[4] + y[5] + y[6] + y[7]) && y[3] > -0.5 * m->p[2]
                   && m->p[5] - 0.1 <= y[0] && y[0] <= m->p[6] + 0.1;
    if (!s->has_ahead)
        return;
    predict(from.girder, s->y, y, h, anchor);
    payload_observables(m->p, y, force, from.girder + 6, anchor, m->height, s->datum, o);
    const double ahead[8] = {y[0], y[4], o[0], o[1], o[2], o[3], anchor[1], anchor[2]};
    memcpy(s->ahead, ahead, sizeof ahead);
}

Status model_step(Model *m, Instance *inst, double t, double h)
{
    const double *girder = &inst->values[VR_s_u];
    State s = m->state;
    m->n_released = 0;
    if (s.started == 0.0) {          /* PayloadModel.take_girder */
        start(m, &s, girder);
        s.started = 1.0;
    } else {
        if (s.before.taken != 0.0 && correct(m, inst, &s, girder))   /* PayloadModel.follow_girder */
            return STATUS_DISCARD;
        m->n_released = 0;           /* reported when the step was first taken */
        int moved = 0;
        for (int i = 0; i < 6; i++)
            moved |= girder[i] != s.anchor[i];
        if (moved) {
            double y[10];
            payload_reanchor(m->p, s.y, s.anchor, girder, y);
            memcpy(s.y, y, sizeof y);
            memcpy(s.anchor, girder, 6 * sizeof(double));
        }
        memcpy(s.girder, girder, sizeof s.girder);
    }
    s.f_input = inst->values[VR_f_x];
    Start *b = &s.before;
    memcpy(b->y, s.y, sizeof b->y);
    memcpy(b->girder, s.girder, sizeof b->girder);
    b->f_input = s.f_input, b->contacts = s.contacts, b->last = s.last, b->t = t, b->h = h, b->taken = 1.0;
    double y[10];
    memcpy(y, s.y, sizeof y);
    const double force = advance(m, &s, y, t, h);
    if (refused(m, inst, y, t + h))
        return STATUS_DISCARD;
    predict(s.girder, b->y, y, h, s.anchor);
    memcpy(s.y, y, sizeof y);
    s.f_drive = force;
    const int released = m->n_released;
    s.time = t + h;
    dynamic_stiffness(m, &s);
    look_ahead(m, &s, h);
    m->n_released = released;
    m->state = s;
    for (int i = 0; i < m->n_released; i++) {
        report(inst, STATUS_WARNING, "%s", m->released[i]);
        m->state.reported += 1;
    }
    return STATUS_OK;
}

void model_outputs(Model *m, Instance *inst)
{
    const State *s = &m->state;
    double o[16], *v = inst->values;
    payload_observables(m->p, s->y, s->f_drive, s->girder + 6, s->anchor, m->height, s->datum, o);
    if (s->before.taken != 0.0)
        memcpy(o + 4, s->stiffness, 3 * sizeof(double));
    const double values[] = {s->y[0], s->y[4], o[0], o[1], o[2], o[3], o[4], o[5], o[6], s->anchor[1], s->anchor[2],
                             o[7], o[8], o[9], s->y[1], s->y[2], s->y[3], s->y[5], s->y[6], s->y[7], o[10],
                             s->f_drive, o[11], o[12], o[13], o[14], o[15], s->y[8], s->y[9]};
    const int vr[] = {VR_x_T, VR_xd_T, VR_xdd_T, VR_load_x, VR_load_y, VR_load_z, VR_K_yy, VR_K_yz, VR_K_zz,
                      VR_s_ref_v, VR_s_ref_w, VR_F_c_x, VR_F_c_y, VR_F_c_z, VR_theta, VR_phi, VR_delta, VR_theta_d,
                      VR_phi_d, VR_delta_d, VR_tension, VR_f_drive, VR_buffer_force, VR_p_x, VR_p_y, VR_p_z,
                      VR_energy, VR_drive_work, VR_buffer_work};
    for (size_t i = 0; i < sizeof vr / sizeof vr[0]; i++)
        v[vr[i]] = values[i];
    /* the time they hold for, and the next step's end predicted (or, without it, these again) */
    const int next[] = {VR_next_x_T, VR_next_xd_T, VR_next_xdd_T, VR_next_load_x, VR_next_load_y, VR_next_load_z,
                        VR_next_s_ref_v, VR_next_s_ref_w};
    const int now[] = {0, 1, 2, 3, 4, 5, 9, 10};
    const int ahead = s->has_ahead != 0.0;
    v[VR_values_time] = s->time;
    v[VR_next_time] = ahead ? s->time + s->before.h : s->time;
    for (int i = 0; i < 8; i++)
        v[next[i]] = ahead ? s->ahead[i] : values[now[i]];
}

void model_on_demand(Model *model, Instance *inst)
{
    (void)model, (void)inst;                 /* every output is computed after each step */
}

size_t model_state_size(const Model *model)
{
    (void)model;
    return sizeof(State) / sizeof(double);
}

void model_get_state(const Model *model, double *out)
{
    memcpy(out, &model->state, sizeof(State));
}

void model_set_state(Model *model, const double *in)
{
    memcpy(&model->state, in, sizeof(State));
}
