/* Symmetric matrices in profile (skyline) storage for the frame's set-up (skyline.c): column j
 * holds rows first[j] .. j. Assembly, product, Cholesky, solves, and the lowest eigenpairs of
 * K x = w M x by shift-invert Lanczos. Nothing here knows of frames or FMI. */
#ifndef CRANE_FRAME_SKYLINE_H
#define CRANE_FRAME_SKYLINE_H

#include <stddef.h>

typedef struct {
    int n;
    int *first;                  /* (n): the first row held in each column */
    size_t *start;               /* (n + 1): where each column begins in a */
    double *a;                   /* the upper triangle, column by column */
} Skyline;

/* An n x n zero matrix with the profile first (copied); 0, or 1 when out of memory. */
int skyline_new(Skyline *s, int n, const int *first);
void skyline_free(Skyline *s);
/* s[i][j] += v for i, j inside the profile (either order) */
void skyline_add(Skyline *s, int i, int j, double v);
double skyline_get(const Skyline *s, int i, int j);
/* y = s x */
void skyline_multiply(const Skyline *s, const double *x, double *y);
/* s = U^T U in place (U upper, in the same profile); 0, or 1 when s is not positive definite. */
int skyline_cholesky(Skyline *s);
/* x of U^T U x = b, in place, with the factor of skyline_cholesky */
void skyline_solve(const Skyline *u, double *b);
/* The lowest count eigenvalues (ascending, into w) and M-orthonormal eigenvectors (rows of
 * modes, n each) of K x = w M x, from the Cholesky factor U of K and M: Lanczos on K^-1 M with
 * full reorthogonalisation, then subspace iterations with Rayleigh-Ritz until the eigenvalues
 * settle to round-off. 0, 1 (out of memory) or 2 (no convergence). */
int skyline_lowest_modes(const Skyline *U, const Skyline *M, int count, double *w, double *modes);

#endif
