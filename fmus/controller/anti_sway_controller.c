/* AntiSwayController as a native FMU: the adapter anti_sway_controller.py over the control law
 * (crane_control/law.c, a C copy of law.py) in C. The force is computed in doStep(t, h) from
 * the inputs at t and held over [t, t + h]. */
#include <math.h>
#include <stdlib.h>

#include "law.h"
#include "model.h"

#define INITIAL_STEP 0.005         /* s: the initial output's mean reference acceleration is taken over it */

struct Model {
    AntiSwayLaw law;
    double force, r, wanted, warned;   /* the state */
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

static void control(Model *m, const double *v, double t, double h)
{
    m->force = law_force(&m->law, t, h, v[VR_x_T], v[VR_xd_T], v[VR_theta], v[VR_theta_d], &m->r, &m->wanted);
}

int model_initialize(Model *m, Instance *inst)
{
    m->warned = 0.0;
    control(m, inst->values, inst->start_time, INITIAL_STEP);
    return 0;
}

Status model_step(Model *m, Instance *inst, double t, double h)
{
    const double design = m->law.p.design_step;
    if (h > design * (1 + 1e-9) && m->warned == 0.0) {
        m->warned = 1.0;
        report(inst, STATUS_WARNING, "step h = %g s exceeds design_step = %g s: the gains were designed for the "
               "smaller step and the loop may be unstable", h, design);
    }
    control(m, inst->values, t, h);
    return STATUS_OK;
}

void model_outputs(Model *m, Instance *inst)
{
    inst->values[VR_f_x] = m->force;
    inst->values[VR_f_wanted] = m->wanted;
    inst->values[VR_x_ref] = m->r;
}

size_t model_state_size(const Model *model)
{
    (void)model;
    return 4;
}

void model_get_state(const Model *m, double *out)
{
    out[0] = m->force, out[1] = m->r, out[2] = m->wanted, out[3] = m->warned;
}

void model_set_state(Model *m, const double *in)
{
    m->force = in[0], m->r = in[1], m->wanted = in[2], m->warned = in[3];
}
