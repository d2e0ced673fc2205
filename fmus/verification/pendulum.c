/* Pendulum as a native FMU: coupled_oscillators.PendulumRK4 and the adapter pendulum.py in C
 * (the Python is the reference; tests/test_native.py holds the two equal). */
#include <math.h>
#include <stdlib.h>

#include "model.h"

struct Model {
    double m, l, g, max_step;
    double theta, omega, a_pivot;      /* the state; a_pivot: the pivot acceleration of the last step */
};

Model *model_new(Instance *inst)
{
    const double *v = inst->values;
    char text[32];
    const char *names[] = {"m", "l", "g"};
    const int vr[] = {VR_m, VR_l, VR_g};
    for (int i = 0; i < 3; i++)
        if (!(v[vr[i]] > 0))
            problem(inst, "%s = %s must be > 0", names[i], repr(v[vr[i]], text));
    if (inst->problems[0])
        return NULL;
    Model *model = calloc(1, sizeof *model);
    if (model) {
        model->m = v[VR_m], model->l = v[VR_l], model->g = v[VR_g], model->max_step = v[VR_max_step];
    }
    return model;
}

void model_free(Model *model)
{
    free(model);
}

int model_initialize(Model *model, Instance *inst)
{
    model->theta = inst->values[VR_theta0];
    model->omega = inst->values[VR_omega0];
    model->a_pivot = inst->values[VR_a_pivot];
    return 0;
}

static void rate(const Model *p, double theta, double omega, double a, double *out)
{
    out[0] = omega;
    out[1] = -(a * cos(theta) + p->g * sin(theta)) / p->l;
}

Status model_step(Model *model, Instance *inst, double t, double h)
{
    const double a = inst->values[VR_a_pivot];
    const int n = model->max_step > 0 ? (int)fmax(1.0, ceil(h / model->max_step - 1e-9)) : 1;
    const double dt = h / n;
    double th = model->theta, om = model->omega, k1[2], k2[2], k3[2], k4[2];
    for (int i = 0; i < n; i++) {
        rate(model, th, om, a, k1);
        rate(model, th + 0.5 * dt * k1[0], om + 0.5 * dt * k1[1], a, k2);
        rate(model, th + 0.5 * dt * k2[0], om + 0.5 * dt * k2[1], a, k3);
        rate(model, th + dt * k3[0], om + dt * k3[1], a, k4);
        th += dt / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]);
        om += dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1]);
    }
    if (fabs(om) > 1e6) {
        report(inst, STATUS_DISCARD, "omega = %.6g rad/s at t = %.9g s: diverged", om, t + h);
        return STATUS_DISCARD;
    }
    model->theta = th, model->omega = om, model->a_pivot = a;
    return STATUS_OK;
}

void model_outputs(Model *model, Instance *inst)
{
    const double tension = model->m * (model->g * cos(model->theta) + model->l * model->omega * model->omega
                                       - model->a_pivot * sin(model->theta));
    inst->values[VR_theta] = model->theta;
    inst->values[VR_omega] = model->omega;
    inst->values[VR_F_x] = tension * sin(model->theta);
}

void model_on_demand(Model *model, Instance *inst)
{
    (void)model, (void)inst;                 /* every output is computed after each step */
}

size_t model_state_size(const Model *model)
{
    (void)model;
    return 3;
}

void model_get_state(const Model *model, double *out)
{
    out[0] = model->theta, out[1] = model->omega, out[2] = model->a_pivot;
}

void model_set_state(Model *model, const double *in)
{
    model->theta = in[0], model->omega = in[1], model->a_pivot = in[2];
}
