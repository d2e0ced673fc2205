/* The girder's point interpolation (girder.h). */
#include <math.h>
#include <stddef.h>

#include "girder.h"

void frame_local(const Frame *f, double x, int *element, double *xi)
{
    x = fmin(fmax(x, 0.0), f->span);
    int e = 0;                                       /* bisect_right(starts, x) - 1 */
    while (e + 1 < f->elements && f->x0[e + 1] <= x)
        e++;
    *element = e;
    *xi = (x - f->x0[e]) / f->length[e];
}

void frame_interpolation(const Frame *f, int e, double xi, double *P)
{
    const double w[4] = {1.0, xi, xi * xi, xi * xi * xi};
    const double *poly = f->poly + (size_t)e * 432;
    for (int j = 0; j < 108; j++)
        P[j] = w[0] * poly[j] + w[1] * poly[108 + j] + w[2] * poly[216 + j] + w[3] * poly[324 + j];
}

void frame_shapes(const Frame *f, double x, double *shapes)
{
    int e;
    double xi, P[108];
    frame_local(f, x, &e, &xi);
    frame_interpolation(f, e, xi, P);
    const double *phi = f->phi + (size_t)e * f->n * 12;
    for (int r = 0; r < 9; r++)
        for (int i = 0; i < f->n; i++) {
            double s = 0.0;
            for (int k = 0; k < 12; k++)
                s += P[12 * r + k] * phi[12 * (size_t)i + k];
            shapes[(size_t)r * f->n + i] = s;
        }
}
