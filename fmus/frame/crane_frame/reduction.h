/* The reduced frame's residual flexibility in C (reduction.py is the reference). */
#ifndef CRANE_FRAME_REDUCTION_H
#define CRANE_FRAME_REDUCTION_H

#include "frame.h"
#include "skyline.h"

/* f->R, f->Rm of the reduced frame ``f``: K^-1 - Phi Omega^-2 Phi^T on the girder elements'
 * DOFs; U: K's Cholesky factor, modes: the n mode shapes (rows of n_free), dofs: each girder
 * element's 12 global DOFs. 0, or 1 (out of memory). */
int frame_residual_flexibility(Frame *f, const Skyline *U, const double *modes, const int *dofs);

#endif
