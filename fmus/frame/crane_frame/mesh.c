/* The gantry's mesh (mesh.h): GantryGeometry.mesh of mesh.py in C, node for node. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "mesh.h"


void mesh_free(Mesh *m)
{
    free(m->nodes), free(m->elements), free(m->vecxz), free(m->section), free(m->fixed);
}

/* mesh.GantryGeometry.mesh: girder (0, H, 0)-(L, H, 0), an A-frame of two legs at each end */
int gantry_mesh(const FrameParameters *p, Mesh *m)
{
    const int ng = p->n_girder, nl = p->n_leg;
    m->n_nodes = ng + 1 + 4 * nl;
    m->n_elements = ng + 4 * nl;
    m->nodes = calloc((size_t)m->n_nodes, sizeof *m->nodes);
    m->fixed = calloc((size_t)m->n_nodes, sizeof *m->fixed);
    m->elements = calloc((size_t)m->n_elements, sizeof *m->elements);
    m->vecxz = calloc((size_t)m->n_elements, sizeof *m->vecxz);
    m->section = calloc((size_t)m->n_elements, sizeof *m->section);
    if (!m->nodes || !m->fixed || !m->elements || !m->vecxz || !m->section)
        return 1;
    const double step = p->span / ng;          /* numpy.linspace: i * step, the last exactly span */
    for (int i = 0; i <= ng; i++) {
        m->nodes[i][0] = i == ng ? p->span : i * step;
        m->nodes[i][1] = p->height;
    }
    for (int e = 0; e < ng; e++) {
        m->elements[e][0] = e, m->elements[e][1] = e + 1;
        m->vecxz[e][2] = 1.0;
    }
    int node = ng + 1, element = ng;
    const int tops[2] = {0, ng};
    for (int t = 0; t < 2; t++)
        for (int side = -1; side <= 1; side += 2) {
            const double *start = m->nodes[tops[t]];
            const double foot[3] = {start[0], 0.0, side * p->base / 2};
            double d[3], axis[3];
            for (int k = 0; k < 3; k++)
                d[k] = foot[k] - start[k];
            const double norm = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
            for (int k = 0; k < 3; k++)
                axis[k] = d[k] / norm;
            /* local z in the A-frame plane, so local y = +-x: Iz resists sway along x */
            const double vecxz[3] = {0.0, axis[2], -axis[1]};          /* axis x (1, 0, 0) */
            int previous = tops[t];
            for (int k = 1; k <= nl; k++, node++, element++) {
                for (int c = 0; c < 3; c++)
                    m->nodes[node][c] = start[c] + d[c] * k / nl;
                if (k == nl)
                    for (int c = 0; c < 6; c++)
                        m->fixed[node][c] = c < 3 || p->clamped_feet;
                m->elements[element][0] = previous, m->elements[element][1] = node;
                memcpy(m->vecxz[element], vecxz, sizeof vecxz);
                m->section[element] = 1;
                previous = node;
            }
        }
    return 0;
}

