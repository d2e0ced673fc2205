/* The girder's point interpolation in C (FrameModel.shapes and _point of model.py). */
#ifndef CRANE_FRAME_GIRDER_H
#define CRANE_FRAME_GIRDER_H

#include "frame.h"

/* (girder element, xi in [0, 1]) of girder coordinate x (clamped to the girder) */
void frame_local(const Frame *frame, double x, int *element, double *xi);
/* The point interpolation P (9 x 12) of element e at xi: rows N, N', N'' for u, v, w. */
void frame_interpolation(const Frame *frame, int e, double xi, double *P);
/* The modal point shapes (9 x n) at girder coordinate x: rows N^T, N'^T, N''^T (u, v, w). */
void frame_shapes(const Frame *frame, double x, double *shapes);

#endif
