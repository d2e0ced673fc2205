/* The frame's set-up in C (setup.c): the default gantry's mesh (mesh.py), the space-frame
 * element (beam.py; beam.c), assembly and supports (assembly.py), the modes (assembly.modes, or the
 * lowest n_modes with reduction.py's residual flexibility), the girder's point interpolation
 * and the modal rows the step and the outputs need (model.py). The Python is the reference;
 * tests/test_native.py holds the two equal. Nothing here knows of FMI. */
#ifndef CRANE_FRAME_SETUP_H
#define CRANE_FRAME_SETUP_H

typedef struct {
    double A, Iy, Iz, J, E, G, rho;
} Section;

typedef struct {
    double span, height, base;       /* L_b, H_F, base [m] */
    int n_girder, n_leg;
    Section girder, leg;
    int clamped_feet;
    double m_T, zeta, rho_inf, g;
    int rigid, n_modes;              /* n_modes 0: every mode */
} FrameParameters;

typedef struct {
    int n;                           /* modes in the basis */
    int n_free;                      /* free DOFs */
    int elements;                    /* girder elements */
    double span;
    double m_T, g, alpha_m, alpha_f, beta, gamma;
    int damped, rigid;
    double *omega2, *c;              /* (n): Omega^2 [1/s2], modal damping [1/s] */
    double *phi;                     /* (elements, n, 12): modal rows of each girder element's DOFs, transposed */
    double *poly;                    /* (elements, 4, 108): point interpolation P(xi) = sum_k xi^k P_k */
    double *x0, *length, *EIz;       /* (elements): start, length, E Iz of each girder element */
    double *cp, *cp_curvature;       /* (3, n), (n): the midpoint's u, v, w and v'' rows */
    double cp_EIz;
    double *R, *Rm;                  /* reduced frame: (elements, 12, 12), (elements, 4, 12); NULL: every mode */
    double *feet;                    /* (12, 3n): the four feet's forces (x, y, z) against [eta; eta_d; eta_dd] */
    double *frequencies_hz;          /* (n) */
} Frame;

/* The frame of p, or NULL; *problem names why (a message of at most 256 characters). */
Frame *frame_new(const FrameParameters *p, char *problem);
void frame_free(Frame *frame);
/* (girder element, xi in [0, 1]) of girder coordinate x (clamped to the girder) */
void frame_local(const Frame *frame, double x, int *element, double *xi);
/* The point interpolation P (9 x 12) of element e at xi: rows N, N', N'' for u, v, w. */
void frame_interpolation(const Frame *frame, int e, double xi, double *P);
/* The modal point shapes (9 x n) at girder coordinate x: rows N^T, N'^T, N''^T (u, v, w). */
void frame_shapes(const Frame *frame, double x, double *shapes);

#endif
