/* MassSpringDamper as a native FMU: coupled_oscillators.CartNewmark and the adapter
 * mass_spring_damper.py in C (the Python is the reference; tests/test_native.py holds the two
 * equal). */
#include <math.h>
#include <stdlib.h>

#include "model.h"

struct Model {
    double M, k, c, F0, Omega, k_c, d_c;
    double x, v, a, dissipated;        /* the state */
};

Model *model_new(Instance *inst)
{
    const double *v = inst->values;
    char text[32];
    if (!(v[VR_M] > 0))
        problem(inst, "M = %s must be > 0", repr(v[VR_M], text));
    if (!(v[VR_k] > 0))
        problem(inst, "k = %s must be > 0", repr(v[VR_k], text));
    const char *names[] = {"c", "k_c", "d_c"};
    const int vr[] = {VR_c, VR_k_c, VR_d_c};
    for (int i = 0; i < 3; i++)
        if (!(v[vr[i]] >= 0))
            problem(inst, "%s = %s must be \xe2\x89\xa5 0", names[i], repr(v[vr[i]], text));
    if (inst->problems[0])
        return NULL;
    Model *m = calloc(1, sizeof *m);
    if (m) {
        m->M = v[VR_M], m->k = v[VR_k], m->c = v[VR_c], m->F0 = v[VR_F0], m->Omega = v[VR_Omega];
        m->k_c = v[VR_k_c], m->d_c = v[VR_d_c];
    }
    return m;
}

void model_free(Model *model)
{
    free(model);
}

int model_initialize(Model *m, Instance *inst)
{
    const double *v = inst->values;
    m->x = v[VR_x0], m->v = v[VR_v0], m->dissipated = 0.0;
    const double t = 0.0;
    m->a = (m->F0 * sin(m->Omega * t) + v[VR_F_ext] + m->k_c * v[VR_x_c] + m->d_c * v[VR_v_c] - (m->c + m->d_c) * m->v
            - (m->k + m->k_c) * m->x) / m->M;
    return 0;
}

Status model_step(Model *m, Instance *inst, double t, double h)
{
    const double k = m->k + m->k_c, c = m->c + m->d_c;
    const double a0 = 4.0 / (h * h), a1 = 2.0 / h;
    const double f = m->F0 * sin(m->Omega * (t + h)) + input_at(inst, VR_F_ext, h) + m->k_c * input_at(inst, VR_x_c, h)
                     + m->d_c * input_at(inst, VR_v_c, h);          /* the inputs at t + h, where Newmark applies them */
    const double rhs = f + m->M * (a0 * m->x + 4.0 / h * m->v + m->a) + c * (a1 * m->x + m->v);
    const double x = rhs / (k + a0 * m->M + a1 * c);
    const double a = a0 * (x - m->x) - 4.0 / h * m->v - m->a;
    const double v = m->v + 0.5 * h * (m->a + a);
    if (fabs(x) > 1e6) {
        report(inst, STATUS_DISCARD, "x = %.6g m at t = %.9g s: the cart diverged", x, t + h);
        return STATUS_DISCARD;
    }
    const double mean = 0.5 * (m->v + v);
    m->dissipated += h * m->c * mean * mean;
    m->x = x, m->v = v, m->a = a;
    return STATUS_OK;
}

void model_outputs(Model *m, Instance *inst)
{
    double *v = inst->values;
    v[VR_x] = m->x;
    v[VR_v] = m->v;
    v[VR_a] = m->a;
    v[VR_energy] = 0.5 * m->M * m->v * m->v + 0.5 * m->k * m->x * m->x;
    v[VR_dissipated] = m->dissipated;
}

void model_on_demand(Model *model, Instance *inst)
{
    (void)model, (void)inst;                 /* every output is computed after each step */
}

size_t model_state_size(const Model *model)
{
    (void)model;
    return 4;
}

void model_get_state(const Model *m, double *out)
{
    out[0] = m->x, out[1] = m->v, out[2] = m->a, out[3] = m->dissipated;
}

void model_set_state(Model *m, const double *in)
{
    m->x = in[0], m->v = in[1], m->a = in[2], m->dissipated = in[3];
}
