/* The frame's set-up in C (setup.c): the default gantry's mesh (mesh.py), the space-frame
 * element (beam.py; beam.c), assembly and supports (assembly.py), the modes (assembly.modes, or the
 * lowest n_modes with reduction.py's residual flexibility), the girder's point interpolation
 * and the modal rows the step and the outputs need (model.py). The Python is the reference;
 * tests/test_native.py holds the two equal. Nothing here knows of FMI. */
#ifndef CRANE_FRAME_SETUP_H
#define CRANE_FRAME_SETUP_H

#include "frame.h"
#include "girder.h"

/* The frame of p, or NULL; *problem names why (a message of at most 256 characters). */
Frame *frame_new(const FrameParameters *p, char *problem);
void frame_free(Frame *frame);

#endif
