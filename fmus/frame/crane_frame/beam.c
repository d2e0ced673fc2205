/* The 12-DOF space-frame element (beam.py) in C, for the native frame's set-up (setup.c): local
 * axes, stiffness and consistent mass, and the girder's point interpolation (model.py's
 * _point_polynomial). beam.py is the reference; tests/test_kernels.py holds the set-up to it. */
#include <math.h>
#include <string.h>

#include "beam.h"

static void cross(const double *a, const double *b, double *out)
{
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

/* beam.local_axes: rows of lambda = local x, y, z in global axes; returns the length, or 0 */
double beam_local_axes(const double *xi, const double *xj, const double *vecxz, double lambda[3][3])
{
    double d[3];
    for (int k = 0; k < 3; k++)
        d[k] = xj[k] - xi[k];
    const double length = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    for (int k = 0; k < 3; k++)
        lambda[0][k] = d[k] / length;
    cross(vecxz, lambda[0], lambda[1]);
    const double ny = sqrt(lambda[1][0] * lambda[1][0] + lambda[1][1] * lambda[1][1] + lambda[1][2] * lambda[1][2]);
    if (ny < 1e-9)
        return 0.0;
    for (int k = 0; k < 3; k++)
        lambda[1][k] /= ny;
    cross(lambda[0], lambda[1], lambda[2]);
    return length;
}

/* beam.local_matrices: stiffness and consistent mass (12 x 12) in local axes */
void beam_local_matrices(double L, const Section *s, double k[12][12], double m[12][12])
{
    static const int xy[4] = {1, 5, 7, 11}, xz[4] = {2, 4, 8, 10};
    static const double sign[4] = {1.0, -1.0, 1.0, -1.0};      /* theta_y = -dw/dx */
    const double kb[4][4] = {{12, 6 * L, -12, 6 * L}, {6 * L, 4 * L * L, -6 * L, 2 * L * L},
                             {-12, -6 * L, 12, -6 * L}, {6 * L, 2 * L * L, -6 * L, 4 * L * L}};
    const double mb[4][4] = {{156, 22 * L, 54, -13 * L}, {22 * L, 4 * L * L, 13 * L, -3 * L * L},
                             {54, 13 * L, 156, -22 * L}, {-13 * L, -3 * L * L, -22 * L, 4 * L * L}};
    memset(k, 0, sizeof(double) * 144);
    memset(m, 0, sizeof(double) * 144);
    const double axial = s->E * s->A / L, torsion = s->G * s->J / L;
    const double bar_mass = s->rho * s->A * L, torsion_mass = s->rho * (s->Iy + s->Iz) * L;
    const int pairs[2][2] = {{0, 6}, {3, 9}};
    for (int a = 0; a < 2; a++)
        for (int b = 0; b < 2; b++) {
            const double bar = a == b ? 1.0 : -1.0, lump = (a == b ? 2.0 : 1.0) / 6.0;
            k[pairs[0][a]][pairs[0][b]] = axial * bar;
            m[pairs[0][a]][pairs[0][b]] = bar_mass * lump;
            k[pairs[1][a]][pairs[1][b]] = torsion * bar;
            m[pairs[1][a]][pairs[1][b]] = torsion_mass * lump;
        }
    const double kz = s->E * s->Iz / (L * L * L), ky = s->E * s->Iy / (L * L * L), ms = s->rho * s->A * L / 420.0;
    for (int a = 0; a < 4; a++)
        for (int b = 0; b < 4; b++) {
            k[xy[a]][xy[b]] = kz * kb[a][b];
            k[xz[a]][xz[b]] = ky * kb[a][b] * sign[a] * sign[b];
            m[xy[a]][xy[b]] = ms * mb[a][b];
            m[xz[a]][xz[b]] = ms * mb[a][b] * sign[a] * sign[b];
        }
}

/* beam.shape_functions: H, H1, H2 (3 x 12 each, local axes) at xi for an element of length L */
static void shape_functions(double xi, double L, double h[3][3][12])
{
    static const int xy[4] = {1, 5, 7, 11}, xz[4] = {2, 4, 8, 10};
    static const double sign[4] = {1.0, -1.0, 1.0, -1.0};
    const double n[3][4] = {
        {1 - 3 * xi * xi + 2 * xi * xi * xi, L * (xi - 2 * xi * xi + xi * xi * xi), 3 * xi * xi - 2 * xi * xi * xi,
         L * (-xi * xi + xi * xi * xi)},
        {(-6 * xi + 6 * xi * xi) / L, 1 - 4 * xi + 3 * xi * xi, (6 * xi - 6 * xi * xi) / L, -2 * xi + 3 * xi * xi},
        {(-6 + 12 * xi) / (L * L), (-4 + 6 * xi) / L, (6 - 12 * xi) / (L * L), (-2 + 6 * xi) / L}};
    memset(h, 0, sizeof(double) * 108);
    h[0][0][0] = 1 - xi, h[0][0][6] = xi;
    h[1][0][0] = -1 / L, h[1][0][6] = 1 / L;
    for (int order = 0; order < 3; order++)
        for (int a = 0; a < 4; a++) {
            h[order][1][xy[a]] = n[order][a];
            h[order][2][xz[a]] = n[order][a] * sign[a];
        }
}

/* model._point_polynomial: P_k (4, 9, 12) with [N; N'; N''](xi) = sum_k xi^k P_k in global axes,
 * from four samples of the cubic (the shape functions stay the one source) */
void beam_point_polynomial(double lambda[3][3], double L, double *poly)
{
    static const double samples[4] = {0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0};
    double values[4][108], V[4][4];
    for (int s = 0; s < 4; s++) {
        double h[3][3][12];
        shape_functions(samples[s], L, h);
        for (int order = 0; order < 3; order++)
            for (int r = 0; r < 3; r++)               /* (lambda^T H T): global rows against global DOFs */
                for (int node = 0; node < 4; node++)
                    for (int c = 0; c < 3; c++) {
                        double sum = 0.0;
                        for (int q = 0; q < 3; q++) {   /* (lambda^T H)[r][3 node + q] lambda[q][c] */
                            double lh = 0.0;
                            for (int a = 0; a < 3; a++)
                                lh += lambda[a][r] * h[order][a][3 * node + q];
                            sum += lh * lambda[q][c];
                        }
                        values[s][12 * (3 * order + r) + 3 * node + c] = sum;
                    }
        for (int k = 0; k < 4; k++)
            V[s][k] = pow(samples[s], k);
    }
    /* solve V P = values by Gaussian elimination with partial pivoting */
    for (int c = 0; c < 4; c++) {
        int pivot = c;
        for (int r = c + 1; r < 4; r++)
            if (fabs(V[r][c]) > fabs(V[pivot][c]))
                pivot = r;
        for (int j = 0; j < 4; j++) {
            const double t = V[c][j];
            V[c][j] = V[pivot][j], V[pivot][j] = t;
        }
        for (int j = 0; j < 108; j++) {
            const double t = values[c][j];
            values[c][j] = values[pivot][j], values[pivot][j] = t;
        }
        for (int r = c + 1; r < 4; r++) {
            const double f = V[r][c] / V[c][c];
            for (int j = c; j < 4; j++)
                V[r][j] -= f * V[c][j];
            for (int j = 0; j < 108; j++)
                values[r][j] -= f * values[c][j];
        }
    }
    for (int r = 3; r >= 0; r--)
        for (int j = 0; j < 108; j++) {
            double s = values[r][j];
            for (int k = r + 1; k < 4; k++)
                s -= V[r][k] * poly[108 * k + j];
            poly[108 * r + j] = s / V[r][r];
        }
}

