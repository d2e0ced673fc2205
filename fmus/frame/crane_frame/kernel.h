/* The frame's compiled step (kernel.c; its comment gives the arguments). */
#ifndef CRANE_FRAME_KERNEL_H
#define CRANE_FRAME_KERNEL_H

int frame_step(int n, const double *phi, const double *poly, const double *M, const double *cp, const double *R,
               const double *Rm, const double *coef, const double *f_in, const double *K, const double *ref,
               const double *omega2, const double *c, const double *d_inv, const double *x, const double *balance,
               double *x_new, double *balance_new, double *point);

/* x of the 3 x 3 system a x = r (row-major) by Cramer's rule, as newmark.solve3; 0, or 1 when
 * a is singular */
int frame_solve3(const double *a, const double *r, double *x);

#endif
