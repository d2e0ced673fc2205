/* Dense symmetric linear algebra for the frame's set-up (eigen.c). Matrices are row-major
 * doubles; nothing here knows of frames or FMI. */
#ifndef CRANE_FRAME_EIGEN_H
#define CRANE_FRAME_EIGEN_H

/* Cholesky a = L L^T of the symmetric positive definite a (n x n): L in the lower triangle of a.
 * 0, or 1 when a is not positive definite. */
int cholesky(int n, double *a);
/* Solve L L^T x = b for m right-hand sides, b (m x n, one per row), in place. */
void cholesky_solve(int n, const double *L, int m, double *b);
/* The eigenvalues (ascending, into w) and eigenvectors of the symmetric a (n x n): on return
 * row k of a is the unit eigenvector of w[k]. 0, or 1 when the QL iteration did not converge. */
int symmetric_eigen(int n, double *a, double *w);
/* K x = w M x with K and M positive definite, solved as M x = (1/w) K x (the lowest w to full
 * relative accuracy): eigenvalues ascending into w, and row k of K the M-orthonormal
 * eigenvector of w[k]; M is overwritten. 0, 1 (K not positive definite), 2 (no convergence)
 * or 3 (M not positive definite). */
int generalized_eigen(int n, double *K, double *M, double *w);

#endif
