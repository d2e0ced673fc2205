/* FlexibleFrame as a native FMU: the adapter flexible_frame.py over crane_frame (FrameModel's
 * initial state, step and outputs) in C, over the set-up (crane_frame/setup.c) and the same
 * compiled step (crane_frame/kernel.c). The Python is the reference; tests/test_native.py
 * holds the two equal. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "kernel.h"
#include "model.h"
#include "setup.h"

#define GRAVITY 9.81
#define STATIONS 5               /* crane_frame.model.STATIONS: x = k L_b / 4 */

struct Model {
    Frame *frame;
    int n, undeformed;
    double *state;               /* x (3, n), balance (n), point (24), dissipated, x_T: the FMU state */
    double *next;                /* the step's new x, balance and point (the same size: the two swap) */
    double h;                    /* the step size d_inv and M_e are for (0: none yet) */
    double *d_inv, *M_e;         /* (n), (elements, 2, 12, 12): per band */
    double *stations;            /* (STATIONS, 3, n): rows of the girder's u, v, w at the stations */
};

/* the state's parts */
#define X(m) ((m)->state)
#define BALANCE(m) ((m)->state + 3 * (m)->n)
#define POINT(m) ((m)->state + 4 * (m)->n)
#define DISSIPATED(m) ((m)->state[4 * (m)->n + 24])
#define X_T(m) ((m)->state[4 * (m)->n + 25])

static int check_parameters(Instance *inst)
{
    const double *v = inst->values;
    char text[32];
    const struct { const char *name; int vr; } geometry[] = {{"span", VR_L_b}, {"height", VR_H_F}, {"base", VR_base}};
    for (int i = 0; i < 3; i++)
        if (!(v[geometry[i].vr] > 0))
            problem(inst, "%s = %s must be > 0", geometry[i].name, repr(v[geometry[i].vr], text));
    const int counts[] = {VR_n_girder, VR_n_leg};
    for (int i = 0; i < 2; i++)
        if (v[counts[i]] < 1)
            problem(inst, "%s = %d must be an integer \xe2\x89\xa5 1", VARIABLES[counts[i]].name, (int)v[counts[i]]);
    const char *keys[] = {"A", "Iy", "Iz", "J", "E", "G", "rho"};
    const int girder[] = {VR_girder_A, VR_girder_Iy, VR_girder_Iz, VR_girder_J, VR_E, VR_G, VR_rho};
    const int leg[] = {VR_leg_A, VR_leg_Iy, VR_leg_Iz, VR_leg_J, VR_E, VR_G, VR_rho};
    for (int s = 0; s < 2; s++)
        for (int i = 0; i < 7; i++) {
            const double value = v[(s ? leg : girder)[i]];
            if (!(value > 0))
                problem(inst, "%s.%s = %s must be > 0", s ? "leg" : "girder", keys[i], repr(value, text));
        }
    if (!(v[VR_m_T] >= 0))
        problem(inst, "m_T = %s must be \xe2\x89\xa5 0", repr(v[VR_m_T], text));
    if (!(v[VR_zeta] >= 0 && v[VR_zeta] < 1))
        problem(inst, "zeta = %s must be in [0, 1)", repr(v[VR_zeta], text));
    if (!(v[VR_rho_inf] >= 0 && v[VR_rho_inf] <= 1))
        problem(inst, "rho_inf = %s must be in [0, 1]", repr(v[VR_rho_inf], text));
    if (!(v[VR_rho_inf_high] >= 0 && v[VR_rho_inf_high] <= 1))
        problem(inst, "rho_inf_high = %s must be in [0, 1]", repr(v[VR_rho_inf_high], text));
    if (!(v[VR_f_high] >= 0))
        problem(inst, "f_high = %s must be \xe2\x89\xa5 0", repr(v[VR_f_high], text));
    return inst->problems[0] != '\0';
}

void model_free(Model *m)
{
    if (!m)
        return;
    frame_free(m->frame);
    free(m->state), free(m->next), free(m->d_inv), free(m->M_e), free(m->stations);
    free(m);
}

Model *model_new(Instance *inst)
{
    if (check_parameters(inst))
        return NULL;
    const double *v = inst->values;
    const FrameParameters p = {
        v[VR_L_b], v[VR_H_F], v[VR_base], (int)v[VR_n_girder], (int)v[VR_n_leg],
        {v[VR_girder_A], v[VR_girder_Iy], v[VR_girder_Iz], v[VR_girder_J], v[VR_E], v[VR_G], v[VR_rho]},
        {v[VR_leg_A], v[VR_leg_Iy], v[VR_leg_Iz], v[VR_leg_J], v[VR_E], v[VR_G], v[VR_rho]},
        v[VR_clamped_feet] != 0.0, v[VR_m_T], v[VR_zeta], v[VR_rho_inf], GRAVITY, v[VR_rho_inf_high], v[VR_f_high],
        v[VR_rigid] != 0.0, (int)v[VR_n_modes]};
    char why[256];
    Model *m = calloc(1, sizeof *m);
    if (!m)
        return NULL;
    m->frame = frame_new(&p, why);
    if (!m->frame) {
        problem(inst, "%s", why);
        free(m);
        return NULL;
    }
    m->n = m->frame->n;
    m->undeformed = v[VR_undeformed_start] != 0.0;
    m->state = calloc((size_t)4 * m->n + 26, sizeof(double));
    m->next = calloc((size_t)4 * m->n + 26, sizeof(double));
    m->d_inv = malloc(sizeof(double) * m->n);
    m->M_e = malloc(sizeof(double) * 288 * m->frame->elements);
    m->stations = malloc(sizeof(double) * STATIONS * 3 * (m->n ? m->n : 1));
    double *S = malloc(sizeof(double) * 9 * (m->n ? m->n : 1));
    if (!m->state || !m->next || !m->d_inv || !m->M_e || !m->stations || !S) {
        free(S);
        model_free(m);
        return NULL;
    }
    for (int k = 0; k < STATIONS; k++) {      /* rows 0-2 of the shapes: N^T for u, v, w */
        frame_shapes(m->frame, k * m->frame->span / (STATIONS - 1), S);
        memcpy(m->stations + (size_t)k * 3 * m->n, S, sizeof(double) * 3 * m->n);
    }
    free(S);
    return m;
}

/* the trolley's place on the girder; 0, or 1 when it is more than 0.1 m off it */
static int on_girder(const Model *m, double x)
{
    return -0.1 <= x && x <= m->frame->span + 0.1;
}

static double dot(int n, const double *a, const double *b)
{
    double s = 0.0;
    for (int i = 0; i < n; i++)
        s += a[i] * b[i];
    return s;
}

/* FrameModel.initial_state and girder_point: static equilibrium under the load at x (or
 * undeformed), eta_dd from the equation of motion, and the trolley point */
int model_initialize(Model *m, Instance *inst)
{
    const double *v = inst->values;
    const Frame *fr = m->frame;
    const int n = m->n;
    const double x = v[VR_x_T], xd = v[VR_xd_T], xdd = v[VR_xdd_T];
    if (!on_girder(m, x)) {
        char text[32];
        (void)text;
        problem(inst, "x_T = %.6g m at t = 0 s: the trolley left the girder [0, %g] by more than 0.1 m", x, fr->span);
        return 1;
    }
    memset(m->state, 0, sizeof(double) * (4 * (size_t)n + 26));
    X_T(m) = x;
    if (fr->rigid)
        return 0;
    double *eta = X(m), *eta_d = eta + n, *eta_dd = eta + 2 * n, *balance = BALANCE(m), *point = POINT(m);
    double *S = malloc(sizeof(double) * 9 * n), *r = malloc(sizeof(double) * n);
    if (!S || !r) {
        free(S), free(r);
        problem(inst, "out of memory");
        return 1;
    }
    frame_shapes(fr, x, S);
    const double f[3] = {v[VR_load_x], v[VR_load_y] - fr->m_T * fr->g, v[VR_load_z]};
    const double mr[3] = {0.0, fr->m_T, fr->m_T};
    const double *N = S, *N1 = S + 3 * n, *N2 = S + 6 * n;
    if (!m->undeformed)
        for (int i = 0; i < n; i++)
            eta[i] = (f[0] * N[i] + f[1] * N[n + i] + f[2] * N[2 * n + i]) / fr->omega2[i];
    /* newmark.MovingMassIntegrator.start */
    double inertia[3], A[9], b[3], s3[3];
    for (int q = 0; q < 3; q++)
        inertia[q] = mr[q] * (2 * xd * dot(n, N1 + q * n, eta_d) + xd * xd * dot(n, N2 + q * n, eta)
                              + xdd * dot(n, N1 + q * n, eta));
    for (int i = 0; i < n; i++)
        r[i] = (f[0] - inertia[0]) * N[i] + (f[1] - inertia[1]) * N[n + i] + (f[2] - inertia[2]) * N[2 * n + i]
               - fr->c[i] * eta_d[i] - fr->omega2[i] * eta[i];
    for (int a = 0; a < 3; a++) {
        b[a] = mr[a] * dot(n, N + a * n, r);
        for (int q = 0; q < 3; q++)
            A[3 * a + q] = (a == q) + mr[a] * dot(n, N + a * n, N + q * n);
    }
    if (frame_solve3(A, b, s3)) {
        free(S), free(r);
        problem(inst, "singular 3 x 3 system in the frame's initial state");
        return 1;
    }
    for (int i = 0; i < n; i++)
        eta_dd[i] = r[i] - (s3[0] * N[i] + s3[1] * N[n + i] + s3[2] * N[2 * n + i]);
    double Na[3];
    for (int q = 0; q < 3; q++)
        Na[q] = mr[q] * dot(n, N + q * n, eta_dd);
    for (int i = 0; i < n; i++)
        balance[i] = (fr->alpha_m[i >= fr->high] - fr->alpha_f[i >= fr->high])
                     * (eta_dd[i] + Na[0] * N[i] + Na[1] * N[n + i] + Na[2] * N[2 * n + i]);
    /* the trolley point (model._point), the energy and the midpoint */
    for (int q = 0; q < 3; q++) {
        const double slope = dot(n, N1 + q * n, eta);
        point[q] = dot(n, N + q * n, eta);
        point[3 + q] = dot(n, N + q * n, eta_d) + xd * slope;
        point[6 + q] = dot(n, N + q * n, eta_dd) + 2 * xd * dot(n, N1 + q * n, eta_d) + xd * xd * dot(n, N2 + q * n, eta);
        point[9 + q] = slope;
        point[12 + q] = dot(n, N2 + q * n, eta);
        point[17 + q] = dot(n, fr->cp + q * n, eta);
    }
    double energy = 0.0;
    for (int i = 0; i < n; i++)
        energy += eta_d[i] * eta_d[i] + eta[i] * (fr->omega2[i] * eta[i]);
    point[16] = 0.5 * energy;
    if (fr->R) {            /* reduced frame: the truncated modes' static response to f (model._with_residual) */
        int e;
        double xi, P[108], resp[9][3], mid[4][3];
        frame_local(fr, x, &e, &xi);
        frame_interpolation(fr, e, xi, P);
        const double *R = fr->R + (size_t)e * 144, *Rm = fr->Rm + (size_t)e * 48;
        for (int row = 0; row < 9; row++)
            for (int q = 0; q < 3; q++) {
                double s = 0.0;
                for (int k = 0; k < 12; k++)
                    s += P[12 * row + k] * dot(12, R + 12 * k, P + 12 * q);
                resp[row][q] = s;
            }
        for (int row = 0; row < 4; row++)
            for (int q = 0; q < 3; q++)
                mid[row][q] = dot(12, Rm + 12 * row, P + 12 * q);
        double Gf[3];
        for (int row = 0; row < 9; row++) {
            const double add = resp[row][0] * f[0] + resp[row][1] * f[1] + resp[row][2] * f[2];
            if (row < 3)
                Gf[row] = add;
            point[row < 3 ? row : row < 6 ? 9 + row - 3 : 12 + row - 6] += add;
        }
        point[16] += 0.5 * (f[0] * Gf[0] + f[1] * Gf[1] + f[2] * Gf[2]);
        for (int q = 0; q < 3; q++) {
            point[17 + q] += mid[q][0] * f[0] + mid[q][1] * f[1] + mid[q][2] * f[2];
            point[20 + q] = f[q];
        }
        point[23] = mid[3][0] * f[0] + mid[3][1] * f[1] + mid[3][2] * f[2];
    }
    free(S), free(r);
    return 0;
}

/* d_inv = 1 / diag of the effective matrix and M_e = Phi_e diag(d_inv) Phi_e^T over each band's
 * modes for step h */
static void step_matrices(Model *m, double h)
{
    const Frame *fr = m->frame;
    const int n = m->n;
    for (int i = 0; i < n; i++) {
        const int g = i >= fr->high;
        m->d_inv[i] = 1.0 / ((1.0 - fr->alpha_m[g]) + (1.0 - fr->alpha_f[g]) * (fr->gamma[g] * h * fr->c[i]
                                                                                 + fr->beta[g] * h * h * fr->omega2[i]));
    }
    for (int e = 0; e < fr->elements; e++) {
        const double *phi = fr->phi + (size_t)e * n * 12;
        double *M = m->M_e + (size_t)e * 288;
        memset(M, 0, sizeof(double) * 288);
        for (int i = 0; i < n; i++) {
            double *Mg = M + 144 * (i >= fr->high);
            for (int k = 0; k < 12; k++) {
                const double pk = phi[12 * (size_t)i + k] * m->d_inv[i];
                for (int l = 0; l < 12; l++)
                    Mg[12 * k + l] += pk * phi[12 * (size_t)i + l];
            }
        }
    }
    m->h = h;
}

/* crane_frame.prediction_weight: 0 if the trolley unit's values hold for the time end, else the weight
 * of its next_ values (at next_time) against them (at values_time), linear in time */
static double end_weight(const Instance *inst, double end)
{
    const double values_time = inst->values[VR_values_time], next_time = inst->values[VR_next_time];
    const double tolerance = 1e-9 * fmax(1.0, fabs(end));
    if (next_time <= values_time + tolerance || fabs(end - values_time) <= tolerance)
        return 0.0;
    return (end - values_time) / (next_time - values_time);
}

Status model_step(Model *m, Instance *inst, double t, double h)
{
    const Frame *fr = m->frame;
    const int n = m->n;
    /* the inputs at the step's end, where the generalized-alpha step applies them; the trolley
     * unit's timed values taken for the step's end from its prediction where they are a step old */
    const double w = end_weight(inst, t + h);
#define AT_END(name) input_at(inst, VR_##name, h)
#define TIMED(name) (w == 0.0 ? AT_END(name) : AT_END(name) + w * (inst->values[VR_next_##name] - AT_END(name)))
    const double x = TIMED(x_T);
    if (!on_girder(m, x)) {
        report(inst, STATUS_DISCARD, "x_T = %.6g m at t = %.9g s: the trolley left the girder [0, %g] by more than "
               "0.1 m", x, t, fr->span);
        return STATUS_DISCARD;
    }
    if (fr->rigid) {
        X_T(m) = x;
        return STATUS_OK;
    }
    if (h != m->h)
        step_matrices(m, h);
    int e;
    double xi;
    frame_local(fr, x, &e, &xi);
    /* crane_frame.start_followed: the prediction's part of the load moved onto the girder point at
     * the step's start (s, sd v and w), from the one the prediction started from (s_ref, sd_ref) */
    const double *start = POINT(m), *v = inst->values;
    const double ds[4] = {start[1] - v[VR_s_ref_v], start[2] - v[VR_s_ref_w], start[4] - v[VR_sd_ref_v],
                          start[5] - v[VR_sd_ref_w]};
    const double follow_y = v[VR_next_Ks_yy] * ds[0] + v[VR_next_Ks_yz] * ds[1] + v[VR_next_Cs_yy] * ds[2]
                            + v[VR_next_Cs_yz] * ds[3];
    const double follow_z = v[VR_next_Ks_yz] * ds[0] + v[VR_next_Ks_zz] * ds[1] + v[VR_next_Cs_yz] * ds[2]
                            + v[VR_next_Cs_zz] * ds[3];
    const double f[3] = {TIMED(load_x), TIMED(load_y) - w * follow_y - fr->m_T * fr->g, TIMED(load_z) - w * follow_z};
    const double K[9] = {0.0, 0.0, 0.0, 0.0, AT_END(K_yy), AT_END(K_yz), 0.0, AT_END(K_yz), AT_END(K_zz)};
    const double ref[3] = {0.0, TIMED(s_ref_v), TIMED(s_ref_w)};
    const double coef[15] = {fr->m_T, fr->alpha_m[0], fr->alpha_f[0], fr->beta[0], fr->gamma[0], fr->alpha_m[1],
                             fr->alpha_f[1], fr->beta[1], fr->gamma[1], (double)fr->damped, xi, h, TIMED(xd_T),
                             TIMED(xdd_T), (double)fr->high};
#undef TIMED
#undef AT_END
    const int singular = frame_step(n, fr->phi + (size_t)e * n * 12, fr->poly + (size_t)e * 432,
                                    m->M_e + (size_t)e * 288, fr->cp, fr->R ? fr->R + (size_t)e * 144 : NULL,
                                    fr->Rm ? fr->Rm + (size_t)e * 48 : NULL, coef, f, K, ref, fr->omega2, fr->c,
                                    m->d_inv, X(m), BALANCE(m), m->next, m->next + 3 * n, m->next + 4 * n);
    if (singular) {
        report(inst, STATUS_ERROR, "singular system in the frame step at t = %.9g s", t);
        return STATUS_ERROR;
    }
    const double energy = m->next[4 * n + 16];
    if (!isfinite(energy)) {
        char text[32];
        report(inst, STATUS_DISCARD, "frame state not finite at t = %.9g s (energy = %s)", t + h, repr(energy, text));
        return STATUS_DISCARD;
    }
    const double dissipated = DISSIPATED(m) + m->next[4 * n + 15];
    double *old = m->state;                  /* the new block becomes the state: no copy */
    m->state = m->next;
    m->next = old;
    DISSIPATED(m) = dissipated;
    X_T(m) = x;
    return STATUS_OK;
}

void model_outputs(Model *m, Instance *inst)
{
    double *v = inst->values;
    const double *point = POINT(m);
    const int outputs[] = {VR_s_u, VR_s_v, VR_s_w, VR_sd_u, VR_sd_v, VR_sd_w, VR_a0_u, VR_a0_v, VR_a0_w,
                           VR_slope_u, VR_slope_v, VR_slope_w, VR_cp_u, VR_cp_v, VR_cp_w};
    for (int i = 0; i < 12; i++)
        v[outputs[i]] = point[i];
    for (int i = 0; i < 3; i++)
        v[outputs[12 + i]] = point[17 + i];
    v[VR_energy] = point[16];
    v[VR_dissipated] = DISSIPATED(m);
}

/* the bending moments, the support forces and the girder stations (flexible_frame.py's ON_DEMAND) */
void model_on_demand(Model *m, Instance *inst)
{
    double *v = inst->values;
    const Frame *fr = m->frame;
    const int n = m->n;
    const double *point = POINT(m), *eta = X(m);
    const int feet[] = {VR_R1_x, VR_R1_y, VR_R1_z, VR_R2_x, VR_R2_y, VR_R2_z, VR_R3_x, VR_R3_y, VR_R3_z,
                        VR_R4_x, VR_R4_y, VR_R4_z};
    const int stations[STATIONS * 3] = {VR_girder_u_1, VR_girder_v_1, VR_girder_w_1, VR_girder_u_2, VR_girder_v_2,
                                        VR_girder_w_2, VR_girder_u_3, VR_girder_v_3, VR_girder_w_3, VR_girder_u_4,
                                        VR_girder_v_4, VR_girder_w_4, VR_girder_u_5, VR_girder_v_5, VR_girder_w_5};
    if (fr->rigid) {
        v[VR_M_cp] = v[VR_M_trolley] = 0.0;
        for (int i = 0; i < 12; i++)
            v[feet[i]] = 0.0;
        for (int i = 0; i < STATIONS * 3; i++)
            v[stations[i]] = 0.0;
        return;
    }
    for (int i = 0; i < STATIONS * 3; i++)
        v[stations[i]] = dot(n, m->stations + (size_t)i * n, eta);
    v[VR_M_cp] = fr->cp_EIz * (dot(n, fr->cp_curvature, eta) + (fr->R ? point[23] : 0.0));
    int e;
    double xi;
    frame_local(fr, X_T(m), &e, &xi);
    v[VR_M_trolley] = fr->EIz[e] * point[13];
    for (int i = 0; i < 12; i++)
        v[feet[i]] = dot(3 * n, fr->feet + (size_t)i * 3 * n, eta);
}

size_t model_state_size(const Model *m)
{
    return 4 * (size_t)m->n + 26;
}

void model_get_state(const Model *m, double *out)
{
    memcpy(out, m->state, sizeof(double) * model_state_size(m));
}

void model_set_state(Model *m, const double *in)
{
    memcpy(m->state, in, sizeof(double) * model_state_size(m));
}
