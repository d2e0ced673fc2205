/* TrolleyPayload as a native FMU: the unit of trolley_payload.py over crane_payload (model.py's
 * PayloadModel: parameters, start, the coupled step, outputs, FMU state) in C; the step itself is
 * payload_step.c, over the same compiled RK4 (crane_payload/kernel.c). The Python is the
 * reference; tests/test_native.py holds the two equal. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "kernel.h"
#include "model.h"
#include "payload_step.h"

/* the girder point's twelve inputs are read as one block s, sd, a0, slope (u, v, w each), in the
 * order trolley_payload.py declares them: a compile error if that order ever changes */
typedef char girder_inputs_in_one_block[VR_sd_u == VR_s_u + 3 && VR_a0_u == VR_s_u + 6 && VR_slope_u == VR_s_u + 9
                                        && VR_slope_w == VR_s_u + 11 ? 1 : -1];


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
double trolley_bang_bang(const Model *m, double t)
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

double trolley_omega_n(const Model *m)
{
    return sqrt(m->p[4] / m->p[2]);
}

/* PayloadModel.initial_force */
static double initial_force(const Model *m, double t, double f_input)
{
    if (m->profile == BANG_BANG)
        return trolley_bang_bang(m, t);
    if (m->profile == HARMONIC)
        return m->hm_amplitude * sin(m->hm_ratio * trolley_omega_n(m) * t);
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

Status model_step(Model *m, Instance *inst, double t, double h)
{
    const double *girder = &inst->values[VR_s_u];
    State s = m->state;
    m->n_released = 0;
    if (s.started == 0.0) {          /* PayloadModel.take_girder */
        start(m, &s, girder);
        s.started = 1.0;
    } else {
        if (s.before.taken != 0.0 && trolley_correct(m, inst, &s, girder))   /* PayloadModel.follow_girder */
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
    const Start prior = s.before;
    Start *b = &s.before;
    memcpy(b->y, s.y, sizeof b->y);
    memcpy(b->girder, s.girder, sizeof b->girder);
    b->f_input = s.f_input, b->contacts = s.contacts, b->last = s.last, b->t = t, b->h = h, b->taken = 1.0;
    double y[10];
    memcpy(y, s.y, sizeof y);
    const double force = trolley_advance(m, &s, y, t, h);
    if (trolley_refused(m, inst, y, t + h))
        return STATUS_DISCARD;
    trolley_predict(s.girder, b->y, y, h, s.anchor);
    memcpy(s.y, y, sizeof y);
    s.f_drive = force;
    const int released = m->n_released;
    s.time = t + h;
    trolley_dynamic_stiffness(m, &s);
    double later[6];
    s.has_ending = trolley_extrapolated(&prior, s.girder, h, s.ending);
    const double *ending = trolley_extrapolated(&prior, s.girder, 2.0 * h, later) ? later : NULL;
    trolley_look_ahead(m, &s, h, ending);
    s.has_sensitivity = 0.0;
    if (s.has_ahead != 0.0)
        trolley_start_sensitivity(m, &s, ending);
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
    payload_observables(m->p, s->y, s->f_drive, s->has_ending != 0.0 ? s->ending : s->girder + 6, s->anchor,
                        m->height, s->datum, o);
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
    /* the start of the prediction, and how its load follows the girder there (0 without it) */
    v[VR_sd_ref_v] = s->anchor[4], v[VR_sd_ref_w] = s->anchor[5];
    const int sensitivity[] = {VR_next_Ks_yy, VR_next_Ks_yz, VR_next_Ks_zz, VR_next_Cs_yy, VR_next_Cs_yz,
                               VR_next_Cs_zz};
    const int known = ahead && s->has_sensitivity != 0.0;
    for (int i = 0; i < 6; i++)
        v[sensitivity[i]] = known ? s->sensitivity[i] : 0.0;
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
