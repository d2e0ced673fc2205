/* The gantry's mesh in C (mesh.py is the reference): nodes, elements with their orientation
 * and section, and the fixed DOFs of the supports. */
#ifndef CRANE_FRAME_MESH_H
#define CRANE_FRAME_MESH_H

#include "frame.h"

typedef struct {
    int n_nodes, n_elements;
    double (*nodes)[3];
    int (*elements)[2];
    double (*vecxz)[3];
    int *section;                    /* 0 girder, 1 leg */
    unsigned char (*fixed)[6];
} Mesh;

/* The mesh of the gantry of ``p`` into ``m``: 0, or 1 (out of memory). */
int gantry_mesh(const FrameParameters *p, Mesh *m);
void mesh_free(Mesh *m);

#endif
