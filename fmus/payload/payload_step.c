/* The trolley-payload unit's step in C: integrator.py's advance (drive switches, buffer contacts
 * and slack cables located by bisection, internal steps resolving the cable's stretching) and model.py's check,
 * corrected (the step taken again along the frame's path), dynamic_stiffness, look_ahead and
 * start_sensitivity, over
 * the compiled RK4 (crane_payload/kernel.c). tests/test_native.py holds them to the Python. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "kernel.h"
#include "payload_step.h"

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
        if (payload_contact_mode(m->p, y_mid) == mode)
            lo = mid;
        else
            hi = mid;
    }
    return hi;
}

/* integrator._contact_step: one RK4 step of size h, cut where the contact mode switches and
 * refined in buffer contact */
static void contact_step(Model *m, State *s, double *y, double t, double h, const double *force, const double *held)
{
    const double end = t + h;
    int mode = payload_contact_mode(m->p, y);
    const double h_contact = 2 * PI / sqrt(fmax(m->p[7], 1e-300) / m->p[0]) / 20.0;
    double y1[10];
    while (end - t > 1e-12 * fmax(1.0, fabs(end))) {
        double step = payload_buffer_side(mode) == 0 ? end - t : fmin(end - t, h_contact);
        payload_rk4(m->p, y, t, step, force, held, mode, y1);
        int new_mode = payload_contact_mode(m->p, y1);
        if (new_mode != mode) {
            const double f = switch_fraction(m, y, t, step, force, held, mode);
            if (f * step > 1e-12) {
                step *= f;
                payload_rk4(m->p, y, t, step, force, held, mode, y1);
                new_mode = payload_contact_mode(m->p, y1);
            }
        }
        t += step;
        memcpy(y, y1, sizeof y1);
        mode = new_mode;
        track(m, s, t, y[0], payload_buffer_side(mode));
    }
}

/* integrator.drive: the force over a piece of the step around t_mid, as kernel.c's [value, omega] */
static void drive(const Model *m, double f_input, double t_mid, double *force)
{
    force[0] = m->profile == BANG_BANG ? trolley_bang_bang(m, t_mid) : m->profile == HARMONIC ? m->hm_amplitude : f_input;
    force[1] = m->profile == HARMONIC ? m->hm_ratio * trolley_omega_n(m) : 0.0;
}

/* integrator.internal_step: the longest internal step for the cable's stretching modes (damped where H does not
 * resolve them) and for the swing with the trolley rolling along */
static double internal_step(const Model *m, const double *y, double H)
{
    const double e_x = sin(y[1]) * cos(y[2]);
    const double omega = sqrt(m->p[3] / m->p[1] + m->p[3] * e_x * e_x / m->p[0]);
    const double swing = sqrt(m->p[4] / m->p[2] * (1.0 + m->p[1] / m->p[0]));
    return fmin((omega * H <= 1.0 ? AXIAL_RESOLUTION : UNRESOLVED_AXIAL) / omega, SWING_RESOLUTION / swing);
}

/* integrator.advance: y over [t, t + H] cut at the drive's switch times; returns the force at the end */
double trolley_advance(Model *m, State *s, double *y, double t, double H)
{
    const double end = t + H, h_max = fmin(m->max_step > 0 ? m->max_step : H, internal_step(m, y, H));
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

/* model.check without its message: 1 if the state y may be continued from */
static int accepted(const Model *m, const double *y)
{
    return isfinite(y[0] + y[1] + y[2] + y[3] + y[4] + y[5] + y[6] + y[7]) && y[3] > -0.5 * m->p[2]
           && m->p[5] - 0.1 <= y[0] && y[0] <= m->p[6] + 0.1;
}

/* model.check: the reason the state y at t must not be continued from, or 0 */
int trolley_refused(const Model *m, Instance *inst, const double *y, double t)
{
    static const char *names[] = {"x_T", "theta", "phi", "delta", "xd_T", "theta_d", "phi_d", "delta_d"};
    char a[32], b[32], c[32];
    if (accepted(m, y))
        return 0;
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
void trolley_predict(const double *g, const double *y0, const double *y, double h, double *anchor)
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
    return trolley_advance(m, out, y, b->t, b->h);
}

/* model.corrected: the latest step taken again with the girder's mean slope (of the step's start
 * and end) and the mean acceleration (v, w) that the reported point implies; 1 if the physics
 * refuses it */
int trolley_correct(Model *m, Instance *inst, State *s, const double *girder)
{
    const Start *b = &s->before;
    const double h = b->h, travel = s->y[0] - b->y[0] - b->y[4] * h;
    double g[12], y[10];
    memcpy(g, b->girder, sizeof g);
    for (int j = 0; j < 3; j++)
        g[9 + j] = 0.5 * (b->girder[9 + j] + girder[9 + j]);
    for (int j = 1; j < 3; j++)
        g[6 + j] = 2.0 * (girder[j] - b->girder[j] - h * b->girder[3 + j] - travel * g[9 + j]) / (h * h);
    State trial = *s;
    const double force = step_from(m, b, g, &trial, y);
    if (trolley_refused(m, inst, y, b->t + h))
        return 1;
    trolley_predict(g, b->y, y, h, s->anchor);
    memcpy(s->y, y, sizeof y);
    s->f_drive = force, s->contacts = trial.contacts, s->last = trial.last;
    return 0;
}

/* dynamics.cable_force, its y and z parts: T e with T = k max(delta, 0) */
static void cable_pull(const Model *m, const double *y, double *f)
{
    const double kd = y[3] > 0.0 ? m->p[3] * y[3] : 0.0;
    f[0] = -kd * cos(y[1]) * cos(y[2]);
    f[1] = -kd * sin(y[2]);
}

/* model.dynamic_stiffness: -(2/h^2) dF_c/d(abar) (v, w) by a difference, symmetrised */
void trolley_dynamic_stiffness(Model *m, State *s)
{
    const Start *b = &s->before;
    double column[2][2], g[12], yj[10], f0[2], f[2];
    cable_pull(m, s->y, f0);
    for (int j = 1; j < 3; j++) {
        State trial = *s;
        memcpy(g, b->girder, sizeof g);
        g[6 + j] += STIFFNESS_PROBE;
        step_from(m, b, g, &trial, yj);
        if (!accepted(m, yj)) {                     /* a refused probe: the cable's own stiffness */
            double o[16];
            payload_observables(m->p, s->y, s->f_drive, s->girder + 6, s->anchor, m->height, s->datum, o);
            memcpy(s->stiffness, o + 4, 3 * sizeof(double));
            return;
        }
        cable_pull(m, yj, f);
        column[j - 1][0] = (f[0] - f0[0]) / STIFFNESS_PROBE;
        column[j - 1][1] = (f[1] - f0[1]) / STIFFNESS_PROBE;
    }
    const double c = 2.0 / (b->h * b->h);
    s->stiffness[0] = -c * column[0][0];
    s->stiffness[1] = -0.5 * c * (column[0][1] + column[1][0]);
    s->stiffness[2] = -c * column[1][1];
}

/* model.extrapolated: the girder's a0 and slope `ahead` s after the start of the step holding
 * `girder`, on the line through the previous step's (`prior`); 0 without a previous step */
int trolley_extrapolated(const Start *prior, const double *girder, double ahead, double *out)
{
    if (prior->taken == 0.0)
        return 0;
    const double r = ahead / prior->h;
    for (int i = 0; i < 6; i++)
        out[i] = girder[6 + i] + r * (girder[6 + i] - prior->girder[6 + i]);
    return 1;
}

/* model.look_ahead from the state s (its y, anchor, held girder, contacts): the 8 values into out;
 * 0 if the physics refuses the step */
static int predict(Model *m, const State *s, double h, const double *ending, double *out)
{
    Start from = {.f_input = s->f_input, .contacts = s->contacts, .last = s->last, .t = s->time, .h = h};
    memcpy(from.y, s->y, sizeof from.y);
    memcpy(from.girder, s->girder, sizeof from.girder);
    memcpy(from.girder, s->anchor, 6 * sizeof(double));
    State trial = *s;
    double y[10], anchor[6], o[16];
    const double force = step_from(m, &from, from.girder, &trial, y);
    if (!accepted(m, y))
        return 0;
    trolley_predict(from.girder, s->y, y, h, anchor);
    payload_observables(m->p, y, force, ending ? ending : from.girder + 6, anchor, m->height, s->datum, o);
    const double ahead[8] = {y[0], y[4], o[0], o[1], o[2], o[3], anchor[1], anchor[2]};
    memcpy(out, ahead, sizeof ahead);
    return 1;
}

/* model.look_ahead: the next step of h from the predicted girder point with the held a0, slope and
 * input force, its outputs with the girder's a0 and slope `ending` (NULL: the held ones); into
 * s->ahead, or has_ahead = 0 if the physics refuses it */
void trolley_look_ahead(Model *m, State *s, double h, const double *ending)
{
    s->has_ahead = predict(m, s, h, ending, s->ahead);
}

/* model.start_sensitivity: Ks (3) and Cs (3) of the prediction s->ahead against the girder's
 * displacement and velocity (v, w) at its start, its end held, into s->sensitivity;
 * has_sensitivity = 0 if a probe is refused */
void trolley_start_sensitivity(Model *m, State *s, const double *ending)
{
    const Start *b = &s->before;
    const double h = b->h, ds = 0.5 * SENSITIVITY_PROBE * h * h, dv = 0.5 * SENSITIVITY_PROBE * h;
    double column[4][2], g[12], y[10], taken[6], ahead[8];
    s->has_sensitivity = 0.0;
    for (int j = 1; j < 3; j++) {
        State probe = *s;                            /* the latest step taken again towards s + ds */
        memcpy(g, b->girder, sizeof g);
        g[6 + j] += SENSITIVITY_PROBE;
        step_from(m, b, g, &probe, y);
        trolley_predict(g, b->y, y, h, taken);
        g[6 + j] -= 2.0 * SENSITIVITY_PROBE;           /* the predicted step back to the same end */
        memcpy(probe.girder, g, sizeof probe.girder);
        memcpy(probe.anchor, s->anchor, sizeof probe.anchor);
        probe.anchor[j] += ds;
        payload_reanchor(m->p, y, taken, probe.anchor, probe.y);
        if (!predict(m, &probe, h, ending, ahead))
            return;
        for (int i = 0; i < 2; i++)
            column[2 * (j - 1)][i] = (s->ahead[4 + i] - ahead[4 + i]) / ds;
        probe = *s;                                  /* the next step started faster by dv */
        memcpy(probe.girder, g, sizeof probe.girder);
        probe.anchor[3 + j] += dv;
        payload_reanchor(m->p, s->y, s->anchor, probe.anchor, probe.y);
        if (!predict(m, &probe, h, ending, ahead))
            return;
        for (int i = 0; i < 2; i++)
            column[2 * (j - 1) + 1][i] = (s->ahead[4 + i] - ahead[4 + i]) / dv;
    }
    const double sensitivity[6] = {column[0][0], 0.5 * (column[0][1] + column[2][0]), column[2][1],
                                   column[1][0], 0.5 * (column[1][1] + column[3][0]), column[3][1]};
    memcpy(s->sensitivity, sensitivity, sizeof sensitivity);
    s->has_sensitivity = 1.0;
}
