/* AntiSwayController as a native FMU: the adapter anti_sway_controller.py over the control law
 * (crane_control/law.c, a C copy of law.py) in C. It samples at its own period, design_step:
 * at the first doStep at or after a sample time the force from the inputs at t, held for
 * design_step (or the step, when larger). */
#include <math.h>
#include <stdlib.h>

#include "law.h"
#include "model.h"

#define DUE 1e-9                   /* a sample is due within this of its time (relative to max(1, |t|)) */

struct Model {
    AntiSwayLaw law;
    double force, r, wanted, warned, next_sample;   /* the state */
};


Model *model_new(Instance *inst)
{
    const double *v = inst->values;
    char text[32];
    const int positive[] = {VR_m_T, VR_m_p, VR_l, VR_g, VR_move_time, VR_f_max, VR_design_step,
                            VR_max_position_error, VR_max_speed_error, VR_max_swing, VR_max_swing_rate};
    for (size_t i = 0; i < sizeof positive / sizeof positive[0]; i++)
        if (!(v[positive[i]] > 0))
            problem(inst, "%s = %s must be > 0", VARIABLES[positive[i]].name, repr(v[positive[i]], text));
    const int shaping = (int)v[VR_shaping];
    if (shaping < 0 || shaping > 2)
        problem(inst, "shaping = %d must be 0 (none), 1 (ZV) or 2 (ZVD)", shaping);
    if (inst->problems[0])
        return NULL;
    const ControllerParameters p = {v[VR_m_T], v[VR_m_p], v[VR_l], v[VR_g], v[VR_x_start], v[VR_x_target],
                                    v[VR_t_start], v[VR_move_time], shaping, v[VR_sway_feedback] != 0.0,
                                    v[VR_max_position_error], v[VR_max_speed_error], v[VR_max_swing],
                                    v[VR_max_swing_rate], v[VR_f_max], v[VR_design_step]};
    Model *m = calloc(1, sizeof *m);
    if (!m)
        return NULL;
    if (law_init(&m->law, &p)) {
        problem(inst, "the LQR design failed: the Riccati equation has no stabilising solution for these weights");
        free(m);
        return NULL;
    }
    m->r = p.x_start;
    return m;
}

void model_free(Model *model)
{
    free(model);
}

/* sample the inputs at t: the force held over [t, t + hold] */
static void control(Model *m, const double *v, double t, double hold)
{
    m->force = law_force(&m->law, t, hold, v[VR_x_T], v[VR_xd_T], v[VR_theta], v[VR_theta_d], &m->r, &m->wanted);
    m->next_sample = t + hold;
}

int model_initialize(Model *m, Instance *inst)
{
    m->warned = 0.0;
    control(m, inst->values, inst->start_time, m->law.p.design_step);
    m->next_sample = inst->start_time;      /* the first doStep samples again, at its own point */
    return 0;
}

Status model_step(Model *m, Instance *inst, double t, double h)
{
    const double period = m->law.p.design_step;
    if (h > period * (1 + 1e-9) && m->warned == 0.0) {
        m->warned = 1.0;
        report(inst, STATUS_WARNING, "step h = %g s exceeds design_step = %g s: the gains were designed for the "
               "smaller step and the loop may be unstable", h, period);
    }
    if (t >= m->next_sample - DUE * fmax(1.0, fabs(t)))
        control(m, inst->values, t, fmax(h, period));     /* a sample every design_step, held in between */
    return STATUS_OK;
}

void model_outputs(Model *m, Instance *inst)
{
    inst->values[VR_f_x] = m->force;
    inst->values[VR_f_wanted] = m->wanted;
    inst->values[VR_x_ref] = m->r;
}

void model_on_demand(Model *model, Instance *inst)
{
    (void)model, (void)inst;                 /* every output is computed after each step */
}

size_t model_state_size(const Model *model)
{
    (void)model;
    return 5;
}

void model_get_state(const Model *m, double *out)
{
    out[0] = m->force, out[1] = m->r, out[2] = m->wanted, out[3] = m->warned, out[4] = m->next_sample;
}

void model_set_state(Model *m, const double *in)
{
    m->force = in[0], m->r = in[1], m->wanted = in[2], m->warned = in[3], m->next_sample = in[4];
}
