/* The frame's set-up (setup.h): assembly of the elements (beam.c) on the mesh (mesh.c),
 * supports, modes, the girder's point interpolation, the reduced frame's residual flexibility
 * (reduction.c) and the support-force rows. K and M are assembled in profile storage on the free DOFs (skyline.c); the full frame's
 * modes come from the dense problem (eigen.c; 330 DOFs for the default gantry), the reduced
 * frame's from shift-invert Lanczos on the profile. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "beam.h"
#include "eigen.h"
#include "mesh.h"
#include "reduction.h"
#include "setup.h"
#include "skyline.h"

/* free DOFs the full frame's dense eigenproblem takes (every mode): 3000 need 0.2 GB and about
 * a minute; the reduced frame (n_modes > 0) works on the profile alone, for any mesh */
#define MAX_DENSE 3000

void frame_free(Frame *f)
{
    if (!f)
        return;
    free(f->omega2), free(f->c), free(f->phi), free(f->poly), free(f->x0), free(f->length), free(f->EIz);
    free(f->cp), free(f->cp_curvature), free(f->R), free(f->Rm), free(f->feet), free(f->frequencies_hz);
    free(f);
}

/* the element's global DOF of its local DOF a */
#define DOF(ends, a) (6 * (ends)[(a) / 6] + (a) % 6)

Frame *frame_new(const FrameParameters *p, char *problem)
{
    Mesh mesh = {0};
    Skyline Ks = {0}, Ms = {0};
    Frame *f = calloc(1, sizeof *f);
    double *Kc = NULL, *Mc = NULL, *K_ff = NULL, *M_ff = NULL, *w = NULL, *modes = NULL;
    int *free_index = NULL, *fixed = NULL, *dofs = NULL, *first = NULL;
    problem[0] = '\0';
    if (!f || gantry_mesh(p, &mesh))
        goto out_of_memory;
    const int n_dof = 6 * mesh.n_nodes;
    f->elements = p->n_girder;
    f->span = p->span;
    f->x0 = malloc(sizeof(double) * f->elements);
    f->length = malloc(sizeof(double) * f->elements);
    f->EIz = malloc(sizeof(double) * f->elements);
    f->poly = malloc(sizeof(double) * 432 * f->elements);
    free_index = malloc(sizeof(int) * n_dof);
    fixed = malloc(sizeof(int) * n_dof);
    first = malloc(sizeof(int) * n_dof);
    if (!f->x0 || !f->length || !f->EIz || !f->poly || !free_index || !fixed || !first)
        goto out_of_memory;
    /* supports: the free DOFs, numbered in order, and the fixed ones (their rows: the support forces) */
    int n_free = 0, n_fixed = 0;
    for (int d = 0; d < n_dof; d++)
        free_index[d] = mesh.fixed[d / 6][d % 6] ? -(++n_fixed) : n_free++;
    for (int d = 0; d < n_dof; d++)
        if (free_index[d] < 0)
            fixed[-free_index[d] - 1] = d;
    f->n_free = n_free;
    /* the profile: each column from the lowest free DOF an element couples it to */
    for (int j = 0; j < n_free; j++)
        first[j] = j;
    for (int e = 0; e < mesh.n_elements; e++) {
        int lowest = n_free;
        for (int a = 0; a < 12; a++) {
            const int d = free_index[DOF(mesh.elements[e], a)];
            if (d >= 0 && d < lowest)
                lowest = d;
        }
        for (int a = 0; a < 12; a++) {
            const int d = free_index[DOF(mesh.elements[e], a)];
            if (d >= 0 && lowest < first[d])
                first[d] = lowest;
        }
    }
    Kc = calloc((size_t)n_fixed * n_free + 1, sizeof(double));
    Mc = calloc((size_t)n_fixed * n_free + 1, sizeof(double));
    if (!Kc || !Mc || skyline_new(&Ks, n_free, first) || skyline_new(&Ms, n_free, first))
        goto out_of_memory;
    /* assembly.assemble: T^T k T of every element into the global matrices (the lower triangle's
     * entries, the ones scipy's eigh reads) and the fixed DOFs' rows */
    for (int e = 0; e < mesh.n_elements; e++) {
        double lambda[3][3], k[12][12], m[12][12], T[12][12] = {{0}};
        const int *ends = mesh.elements[e];
        const double L = beam_local_axes(mesh.nodes[ends[0]], mesh.nodes[ends[1]], mesh.vecxz[e], lambda);
        if (L == 0.0) {
            snprintf(problem, 256, "element %d: vecxz is parallel to the element axis", e);
            goto failed;
        }
        const Section *s = mesh.section[e] ? &p->leg : &p->girder;
        beam_local_matrices(L, s, k, m);
        for (int b = 0; b < 4; b++)
            for (int r = 0; r < 3; r++)
                for (int c = 0; c < 3; c++)
                    T[3 * b + r][3 * b + c] = lambda[r][c];
        for (int i = 0; i < 12; i++)
            for (int j = 0; j < 12; j++) {
                const int di = free_index[DOF(ends, i)], dj = free_index[DOF(ends, j)];
                if (dj < 0 || (di >= 0 && di < dj))
                    continue;
                double sk = 0.0, sm = 0.0;
                for (int a = 0; a < 12; a++) {
                    if (T[a][i] == 0.0)
                        continue;
                    double tk = 0.0, tm = 0.0;
                    for (int b = 0; b < 12; b++) {
                        tk += k[a][b] * T[b][j];
                        tm += m[a][b] * T[b][j];
                    }
                    sk += T[a][i] * tk;
                    sm += T[a][i] * tm;
                }
                if (di >= 0) {
                    skyline_add(&Ks, dj, di, sk);
                    skyline_add(&Ms, dj, di, sm);
                } else {
                    Kc[(size_t)(-di - 1) * n_free + dj] += sk;
                    Mc[(size_t)(-di - 1) * n_free + dj] += sm;
                }
            }
        if (e < f->elements) {
            f->x0[e] = mesh.nodes[ends[0]][0];
            f->length[e] = L;
            f->EIz[e] = s->E * s->Iz;
            beam_point_polynomial(lambda, L, f->poly + (size_t)e * 432);
        }
    }
    const int reduced = p->n_modes != 0;
    const int n = reduced ? p->n_modes : n_free;
    if (reduced && !(0 < p->n_modes && p->n_modes < n_free - 1)) {
        snprintf(problem, 256, "n_modes = %d must be between 1 and %d for this mesh (%d DOFs); 0 keeps all",
                 p->n_modes, n_free - 2, n_free);
        goto failed;
    }
    if (!reduced && n_free > MAX_DENSE) {
        snprintf(problem, 256, "%d free DOFs (n_girder = %d, n_leg = %d): the full frame's dense eigenproblem takes at "
                 "most %d; set n_modes (the reduced frame) or use the pythonfmu build (build/fmus/python/)", n_free,
                 p->n_girder, p->n_leg, MAX_DENSE);
        goto failed;
    }
    w = malloc(sizeof(double) * n_free);
    if (!w)
        goto out_of_memory;
    int status;
    if (reduced) {                                 /* the lowest modes from the profile */
        modes = malloc(sizeof(double) * (size_t)n * n_free);
        if (!modes)
            goto out_of_memory;
        status = skyline_cholesky(&Ks) ? 1 : skyline_lowest_modes(&Ks, &Ms, n, w, modes) ? 4 : 0;
    } else {                                       /* every mode, dense: one row of K_ff each */
        K_ff = malloc(sizeof(double) * n_free * n_free);
        M_ff = malloc(sizeof(double) * n_free * n_free);
        if (!K_ff || !M_ff)
            goto out_of_memory;
        for (int i = 0; i < n_free; i++)
            for (int j = 0; j < n_free; j++) {
                K_ff[(size_t)i * n_free + j] = skyline_get(&Ks, i, j);
                M_ff[(size_t)i * n_free + j] = skyline_get(&Ms, i, j);
            }
        status = generalized_eigen(n_free, K_ff, M_ff, w);
        modes = K_ff;
        K_ff = NULL;
    }
    if (status) {
        snprintf(problem, 256, status == 1 ? "frame is not stable on its supports (its stiffness matrix is not "
                 "positive definite)" : "the frame's eigenproblem failed (status %d)", status);
        goto failed;
    }
    f->n = n;
    f->omega2 = malloc(sizeof(double) * n);
    f->c = malloc(sizeof(double) * n);
    f->frequencies_hz = malloc(sizeof(double) * n);
    if (!f->omega2 || !f->c || !f->frequencies_hz)
        goto out_of_memory;
    double *omega = f->frequencies_hz;                 /* omega first, then in Hz */
    for (int i = 0; i < n; i++) {
        omega[i] = sqrt(w[i]);
        f->omega2[i] = omega[i] * omega[i];
    }
    /* assembly.rayleigh: C = a M + b K with zeta at the first two frequencies */
    const double factor = 2.0 * p->zeta / (omega[0] + omega[1]);
    const double ra = factor * omega[0] * omega[1], rb = factor;
    f->damped = 0;
    for (int i = 0; i < n; i++) {
        f->c[i] = ra + rb * f->omega2[i];
        f->damped |= f->c[i] != 0.0;
    }
    for (int i = 0; i < n; i++)
        omega[i] /= 2 * 3.14159265358979323846;
    /* newmark.generalized_alpha for each band; modes ascend, so the first above f_high starts band 1 */
    f->high = 0;
    while (f->high < n && omega[f->high] <= p->f_high)
        f->high++;
    for (int g = 0; g < 2; g++) {
        const double rho = g ? p->rho_inf_high : p->rho_inf;
        f->alpha_m[g] = (2.0 * rho - 1.0) / (rho + 1.0);
        f->alpha_f[g] = rho / (rho + 1.0);
        f->gamma[g] = 0.5 - f->alpha_m[g] + f->alpha_f[g];
        f->beta[g] = 0.25 * (1.0 - f->alpha_m[g] + f->alpha_f[g]) * (1.0 - f->alpha_m[g] + f->alpha_f[g]);
    }
    f->m_T = p->m_T, f->g = p->g, f->rigid = p->rigid;
    /* the girder elements' modal rows, in the kernel's layout (n, 12) per element */
    dofs = malloc(sizeof(int) * 12 * f->elements);
    f->phi = calloc((size_t)f->elements * n * 12, sizeof(double));
    if (!dofs || !f->phi)
        goto out_of_memory;
    for (int e = 0; e < f->elements; e++)
        for (int k = 0; k < 12; k++) {
            const int d = free_index[DOF(mesh.elements[e], k)];
            dofs[12 * e + k] = d >= 0 ? d : -1;
            if (d >= 0)
                for (int i = 0; i < n; i++)
                    f->phi[((size_t)e * n + i) * 12 + k] = modes[(size_t)i * n_free + d];
        }
    /* the midpoint's rows and curvature */
    f->cp = malloc(sizeof(double) * 3 * n);
    f->cp_curvature = malloc(sizeof(double) * n);
    double *shapes = malloc(sizeof(double) * 9 * n);
    if (!f->cp || !f->cp_curvature || !shapes) {
        free(shapes);
        goto out_of_memory;
    }
    frame_shapes(f, f->span / 2, shapes);
    memcpy(f->cp, shapes, sizeof(double) * 3 * n);
    memcpy(f->cp_curvature, shapes + 7 * n, sizeof(double) * n);
    free(shapes);
    int e_cp;
    double xi_cp;
    frame_local(f, f->span / 2, &e_cp, &xi_cp);
    f->cp_EIz = f->EIz[e_cp];
    /* model.reactions, feet: R = K_cf q + C_cf qd + M_cf qdd at each foot's u, v, w, in modal form */
    f->feet = calloc((size_t)12 * 3 * n, sizeof(double));
    if (!f->feet)
        goto out_of_memory;
    for (int r = 0, foot = 0; r < n_fixed; r++) {
        const int d = fixed[r];
        if (d % 6 > 2)
            continue;
        const int row = 3 * foot + d % 6;
        if (d % 6 == 2)
            foot++;
        if (row >= 12)
            break;
        for (int i = 0; i < n; i++) {
            double kq = 0.0, mq = 0.0;
            for (int j = 0; j < n_free; j++) {
                kq += Kc[(size_t)r * n_free + j] * modes[(size_t)i * n_free + j];
                mq += Mc[(size_t)r * n_free + j] * modes[(size_t)i * n_free + j];
            }
            f->feet[(size_t)row * 3 * n + i] = kq;
            f->feet[(size_t)row * 3 * n + n + i] = ra * mq + rb * kq;
            f->feet[(size_t)row * 3 * n + 2 * n + i] = mq;
        }
    }
    if (reduced && frame_residual_flexibility(f, &Ks, modes, dofs))
        goto out_of_memory;
    free(Kc), free(Mc), free(K_ff), free(M_ff), free(w), free(modes), free(free_index), free(fixed), free(dofs);
    free(first), skyline_free(&Ks), skyline_free(&Ms);
    mesh_free(&mesh);
    return f;
out_of_memory:
    snprintf(problem, 256, "out of memory for the frame's set-up");
failed:
    free(Kc), free(Mc), free(K_ff), free(M_ff), free(w), free(modes), free(free_index), free(fixed), free(dofs);
    free(first), skyline_free(&Ks), skyline_free(&Ms);
    mesh_free(&mesh);
    frame_free(f);
    return NULL;
}
