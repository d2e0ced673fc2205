/* The trolley-payload unit's compiled functions (kernel.c; their comments give the arguments). */
#ifndef CRANE_PAYLOAD_KERNEL_H
#define CRANE_PAYLOAD_KERNEL_H

void payload_rk4(const double *p, const double *y, double t, double h, const double *force, const double *girder,
                 int mode, double *out);
int payload_free_steps(const double *p, const double *y, double a, double b, int n, const double *force,
                       const double *girder, double *out);
void payload_reanchor(const double *p, const double *y, const double *old, const double *new_, double *out);
void payload_observables(const double *p, const double *y, double f_drive, const double *girder, const double *point,
                         double height, const double *datum, double *out);
int payload_contact_mode(const double *p, const double *y);
int payload_buffer_side(int mode);

#endif
