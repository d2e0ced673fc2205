/* The frame's types in C: a section, the parameters, and the set-up frame (setup.c makes it,
 * kernel.c steps it). */
#ifndef CRANE_FRAME_FRAME_H
#define CRANE_FRAME_FRAME_H

typedef struct {
    double A, Iy, Iz, J, E, G, rho;
} Section;

typedef struct {
    double span, height, base;       /* L_b, H_F, base [m] */
    int n_girder, n_leg;
    Section girder, leg;
    int clamped_feet;
    double m_T, zeta, rho_inf, g;
    double rho_inf_high, f_high;     /* the modes above f_high [Hz] take rho_inf_high */
    int rigid, n_modes;              /* n_modes 0: every mode */
} FrameParameters;

typedef struct {
    int n;                           /* modes in the basis */
    int n_free;                      /* free DOFs */
    int elements;                    /* girder elements */
    double span;
    double m_T, g;
    double alpha_m[2], alpha_f[2], beta[2], gamma[2];   /* generalized-alpha of modes [0, high) and [high, n) */
    int high;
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

#endif
