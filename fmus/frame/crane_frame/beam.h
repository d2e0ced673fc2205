/* The space-frame element in C (beam.c; beam.py is the reference). DOF order per node: u, v,
 * w, theta_x, theta_y, theta_z; local axes as OpenSees' elasticBeamColumn (y = vecxz x x). */
#ifndef CRANE_FRAME_BEAM_H
#define CRANE_FRAME_BEAM_H

#include "setup.h"

/* Rows of lambda: local x, y, z in global axes, for the element from xi to xj [m]; returns its
 * length, or 0 when vecxz is parallel to the axis. */
double beam_local_axes(const double *xi, const double *xj, const double *vecxz, double lambda[3][3]);
/* Stiffness and consistent mass (torsional inertia rho (Iy + Iz)) in local axes, SI. */
void beam_local_matrices(double L, const Section *s, double k[12][12], double m[12][12]);
/* P_k (4 x 9 x 12, poly) with [N; N'; N''](xi) = sum_k xi^k P_k in global axes (u, v, w rows). */
void beam_point_polynomial(double lambda[3][3], double L, double *poly);

#endif
