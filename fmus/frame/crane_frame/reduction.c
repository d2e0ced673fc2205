/* The reduced frame's residual flexibility (reduction.h). */
#include <stdlib.h>
#include <string.h>

#include "girder.h"
#include "reduction.h"

/* reduction.ResidualFlexibility: K^-1 - Phi Omega^-2 Phi^T on the girder elements' DOFs, as
 * 12 x 12 blocks per element and 4 x 12 rows to the midpoint's u, v, w, v''; U: K's Cholesky
 * factor; modes: the n mode shapes, one row of n_free each. 0, or 1 (out of memory). */
int frame_residual_flexibility(Frame *f, const Skyline *U, const double *modes, const int *dofs)
{
    const int nf = f->n_free, ne = f->elements, n = f->n;
    int *local = malloc(sizeof(int) * nf), *girder = malloc(sizeof(int) * nf), count = 0;
    double *x = malloc(sizeof(double) * nf);
    if (!local || !girder || !x) {
        free(local), free(girder), free(x);
        return 1;
    }
    for (int i = 0; i < nf; i++)
        local[i] = -1;
    for (int e = 0; e < ne; e++)
        for (int k = 0; k < 12; k++)
            if (dofs[12 * e + k] >= 0)
                local[dofs[12 * e + k]] = 0;
    for (int i = 0; i < nf; i++)                        /* the girder DOFs numbered in order */
        if (local[i] == 0) {
            girder[count] = i;
            local[i] = count++;
        }
    double *residual = malloc(sizeof(double) * count * count);
    if (!residual) {
        free(local), free(girder), free(x);
        return 1;
    }
    for (int c = 0; c < count; c++) {                   /* K^-1 e_c on the girder DOFs, less the modes' part */
        memset(x, 0, sizeof(double) * nf);
        x[girder[c]] = 1.0;
        skyline_solve(U, x);
        for (int r = 0; r < count; r++) {
            double modal = 0.0;
            for (int m = 0; m < n; m++)
                modal += modes[(size_t)m * nf + girder[r]] / f->omega2[m] * modes[(size_t)m * nf + girder[c]];
            residual[(size_t)r * count + c] = x[girder[r]] - modal;
        }
    }
    for (int a = 0; a < count; a++)
        for (int b = a + 1; b < count; b++) {
            const double s = 0.5 * (residual[(size_t)a * count + b] + residual[(size_t)b * count + a]);
            residual[(size_t)a * count + b] = residual[(size_t)b * count + a] = s;
        }
    f->R = calloc((size_t)ne * 144, sizeof(double));
    f->Rm = calloc((size_t)ne * 48, sizeof(double));
    if (!f->R || !f->Rm) {
        free(local), free(girder), free(x), free(residual);
        return 1;
    }
    int c;
    double xi_c, P_c[108];
    frame_local(f, f->span / 2, &c, &xi_c);
    frame_interpolation(f, c, xi_c, P_c);
    static const int rows[4] = {0, 1, 2, 7};
    for (int e = 0; e < ne; e++)
        for (int k = 0; k < 12; k++) {
            const int de = dofs[12 * e + k];
            for (int l = 0; l < 12; l++) {
                const int dl = dofs[12 * e + l];
                f->R[(size_t)e * 144 + 12 * k + l] =
                    de >= 0 && dl >= 0 ? residual[(size_t)local[de] * count + local[dl]] : 0.0;
            }
            for (int r = 0; r < 4; r++) {                 /* P_c rows against cross = R[c's DOFs, e's DOFs] */
                double s = 0.0;
                for (int q = 0; q < 12; q++) {
                    const int dq = dofs[12 * c + q];
                    if (dq >= 0 && de >= 0)
                        s += P_c[12 * rows[r] + q] * residual[(size_t)local[dq] * count + local[de]];
                }
                f->Rm[(size_t)e * 48 + 12 * r + k] = s;
            }
        }
    free(local), free(girder), free(x), free(residual);
    return 0;
}

