/* The fixed-step stepping core: Jacobi and Gauss-Seidel with held inputs (extrapolation order
 * 0) as a C loop over the FMUs' own FMI functions, n steps per call (master/core.py). It does
 * what algorithms.Jacobi / GaussSeidel and the recorder do for such a system, call for call per
 * FMU: set the inputs, doStep, get the outputs (coupling and recorded in one call), then write
 * the row. tests/test_core.py holds it equal to the Python loop, bit for bit.
 */
#include <stdbool.h>
#include <stddef.h>
#include <string.h>

typedef int (*get2_t)(void *, const unsigned *, size_t, double *);
typedef int (*set2_t)(void *, const unsigned *, size_t, const double *);
typedef int (*step2_t)(void *, double, double, int);
typedef int (*get3_t)(void *, const unsigned *, size_t, double *, size_t);
typedef int (*set3_t)(void *, const unsigned *, size_t, const double *, size_t);
typedef int (*step3_t)(void *, double, double, bool, bool *, bool *, bool *, double *);

typedef struct {
    void *component;
    void *get, *set, *step;     /* the FMU's fmi2GetReal/SetReal/DoStep or fmi3 Float64 ones */
    int fmi3;
    int n_in;
    const unsigned *in_vr;
    double *in;                 /* the inputs set for the step */
    int n_out;
    const unsigned *out_vr;
    double *out;                /* the outputs read after its last step */
    double *out_start;          /* the outputs at the start of the current step */
    const int *src_unit;        /* per input: the unit it comes from, */
    const int *src_index;       /*   its place in that unit's outputs, */
    const int *src_latest;      /*   1: the newest value (Gauss-Seidel), 0: the value at the step's start */
} unit_t;

/* Steps k0 .. k0 + n_steps - 1 from t = t0 + k h; writes rows (n_steps, width): the end time
 * of the step, then outputs col_index[j] of unit col_unit[j]. Returns the steps completed; on a
 * failure, *failed = unit, *call = 0 set / 1 doStep / 2 get, *status = its status. */
int fixed_steps(unit_t *units, int n_units, const int *order, double t0, double h, long k0, int n_steps, int width,
                const int *col_unit, const int *col_index, double *rows, int *failed, int *call, int *status)
{
    for (int s = 0; s < n_steps; s++) {
        const double t = t0 + (double)(k0 + s) * h;
        for (int u = 0; u < n_units; u++)
            if (units[u].n_out)
                memcpy(units[u].out_start, units[u].out, sizeof(double) * (size_t)units[u].n_out);
        for (int o = 0; o < n_units; o++) {
            unit_t *u = &units[order[o]];
            int st = 0;
            for (int i = 0; i < u->n_in; i++) {
                const unit_t *src = &units[u->src_unit[i]];
                u->in[i] = u->src_latest[i] ? src->out[u->src_index[i]] : src->out_start[u->src_index[i]];
            }
            if (u->n_in) {
                st = u->fmi3 ? ((set3_t)u->set)(u->component, u->in_vr, (size_t)u->n_in, u->in, (size_t)u->n_in)
                             : ((set2_t)u->set)(u->component, u->in_vr, (size_t)u->n_in, u->in);
                if (st > 1) {
                    *failed = order[o], *call = 0, *status = st;
                    return s;
                }
            }
            if (u->fmi3) {
                bool event = false, terminate = false, early = false;
                double last = 0.0;
                st = ((step3_t)u->step)(u->component, t, h, true, &event, &terminate, &early, &last);
                if (st <= 1 && terminate)
                    st = 3;
            } else {
                st = ((step2_t)u->step)(u->component, t, h, 1);
            }
            if (st > 1) {
                *failed = order[o], *call = 1, *status = st;
                return s;
            }
            if (u->n_out) {
                st = u->fmi3 ? ((get3_t)u->get)(u->component, u->out_vr, (size_t)u->n_out, u->out, (size_t)u->n_out)
                             : ((get2_t)u->get)(u->component, u->out_vr, (size_t)u->n_out, u->out);
                if (st > 1) {
                    *failed = order[o], *call = 2, *status = st;
                    return s;
                }
            }
        }
        double *row = rows + (size_t)s * (size_t)width;
        row[0] = t0 + (double)(k0 + s + 1) * h;
        for (int j = 1; j < width; j++)
            row[j] = units[col_unit[j]].out[col_index[j]];
    }
    return n_steps;
}
