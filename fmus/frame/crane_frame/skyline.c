/* Symmetric profile (skyline) matrices (skyline.h). The Cholesky factor keeps the profile, so a
 * frame's set-up costs its profile, not n^2: a 1000-element mesh's 6000 DOFs hold about 0.1 M
 * entries. The eigensolver is the structural engineer's: Lanczos on K^-1 M (shift-invert at 0,
 * the lowest modes converge first), then subspace iterations with Rayleigh-Ritz, as
 * reduction.truncated_modes refines ARPACK's. Fixed orders of operations throughout. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "eigen.h"
#include "skyline.h"

int skyline_new(Skyline *s, int n, const int *first)
{
    s->n = n;
    s->first = malloc(sizeof(int) * (size_t)(n > 0 ? n : 1));
    s->start = malloc(sizeof(size_t) * (size_t)(n + 1));
    if (!s->first || !s->start) {
        free(s->first), free(s->start);
        return 1;
    }
    memcpy(s->first, first, sizeof(int) * (size_t)n);
    s->start[0] = 0;
    for (int j = 0; j < n; j++)
        s->start[j + 1] = s->start[j] + (size_t)(j - first[j] + 1);
    s->a = calloc(s->start[n] ? s->start[n] : 1, sizeof(double));
    if (!s->a) {
        free(s->first), free(s->start);
        return 1;
    }
    return 0;
}

void skyline_free(Skyline *s)
{
    free(s->first), free(s->start), free(s->a);
    s->first = NULL, s->start = NULL, s->a = NULL;
}

void skyline_add(Skyline *s, int i, int j, double v)
{
    if (i > j) {
        const int t = i;
        i = j, j = t;
    }
    s->a[s->start[j] + (size_t)(i - s->first[j])] += v;
}

double skyline_get(const Skyline *s, int i, int j)
{
    if (i > j) {
        const int t = i;
        i = j, j = t;
    }
    return i < s->first[j] ? 0.0 : s->a[s->start[j] + (size_t)(i - s->first[j])];
}

void skyline_multiply(const Skyline *s, const double *x, double *y)
{
    memset(y, 0, sizeof(double) * (size_t)s->n);
    for (int j = 0; j < s->n; j++) {
        const double *col = s->a + s->start[j];
        const int f = s->first[j];
        double sum = 0.0;
        for (int i = f; i < j; i++) {
            y[i] += col[i - f] * x[j];
            sum += col[i - f] * x[i];
        }
        y[j] += sum + col[j - f] * x[j];
    }
}

int skyline_cholesky(Skyline *s)
{
    for (int j = 0; j < s->n; j++) {
        double *cj = s->a + s->start[j];
        const int fj = s->first[j];
        for (int i = fj; i < j; i++) {          /* U_ij = (A_ij - sum_k U_ki U_kj) / U_ii */
            const double *ci = s->a + s->start[i];
            const int fi = s->first[i], k0 = fi > fj ? fi : fj;
            double t = cj[i - fj];
            for (int k = k0; k < i; k++)
                t -= ci[k - fi] * cj[k - fj];
            cj[i - fj] = t / ci[i - fi];
        }
        double d = cj[j - fj];
        for (int k = fj; k < j; k++)
            d -= cj[k - fj] * cj[k - fj];
        if (!(d > 0.0))
            return 1;
        cj[j - fj] = sqrt(d);
    }
    return 0;
}

void skyline_solve(const Skyline *u, double *b)
{
    for (int j = 0; j < u->n; j++) {             /* U^T y = b: y_j = (b_j - sum_k U_kj y_k) / U_jj */
        const double *cj = u->a + u->start[j];
        const int f = u->first[j];
        double t = b[j];
        for (int k = f; k < j; k++)
            t -= cj[k - f] * b[k];
        b[j] = t / cj[j - f];
    }
    for (int j = u->n - 1; j >= 0; j--) {        /* U x = y, column by column */
        const double *cj = u->a + u->start[j];
        const int f = u->first[j];
        b[j] /= cj[j - f];
        const double x = b[j];
        for (int k = f; k < j; k++)
            b[k] -= cj[k - f] * x;
    }
}

static double dot(int n, const double *a, const double *b)
{
    double s = 0.0;
    for (int i = 0; i < n; i++)
        s += a[i] * b[i];
    return s;
}

/* Rayleigh-Ritz on X = K^-1 M V for the p rows of V (n each): V becomes the p Ritz vectors
 * (M-orthonormal, ascending), w their eigenvalues. 0, or 1 (out of memory / no convergence). */
static int ritz(const Skyline *U, const Skyline *M, int p, double *V, double *w)
{
    const int n = U->n;
    double *Y = malloc(sizeof(double) * (size_t)n * p), *Kr = malloc(sizeof(double) * (size_t)p * p);
    double *Mr = malloc(sizeof(double) * (size_t)p * p), *MX = malloc(sizeof(double) * (size_t)n);
    int failed = !Y || !Kr || !Mr || !MX;
    if (!failed) {
        for (int k = 0; k < p; k++) {            /* Y = M V, then V = K^-1 Y = X */
            skyline_multiply(M, V + (size_t)k * n, Y + (size_t)k * n);
            memcpy(V + (size_t)k * n, Y + (size_t)k * n, sizeof(double) * (size_t)n);
            skyline_solve(U, V + (size_t)k * n);
        }
        for (int b = 0; b < p; b++) {             /* X^T K X = X^T Y, X^T M X */
            skyline_multiply(M, V + (size_t)b * n, MX);
            for (int a = 0; a <= b; a++) {
                Kr[(size_t)a * p + b] = Kr[(size_t)b * p + a] =
                    0.5 * (dot(n, V + (size_t)a * n, Y + (size_t)b * n) + dot(n, V + (size_t)b * n, Y + (size_t)a * n));
                Mr[(size_t)a * p + b] = Mr[(size_t)b * p + a] = dot(n, V + (size_t)a * n, MX);
            }
        }
        failed = generalized_eigen(p, Kr, Mr, w) != 0;
    }
    if (!failed) {                                /* V = Q X, Q's rows the Ritz coefficients */
        for (int k = 0; k < p; k++)
            memset(Y + (size_t)k * n, 0, sizeof(double) * (size_t)n);
        for (int k = 0; k < p; k++)
            for (int j = 0; j < p; j++) {
                const double q = Kr[(size_t)k * p + j];
                const double *x = V + (size_t)j * n;
                double *y = Y + (size_t)k * n;
                for (int i = 0; i < n; i++)
                    y[i] += q * x[i];
            }
        memcpy(V, Y, sizeof(double) * (size_t)n * p);
    }
    free(Y), free(Kr), free(Mr), free(MX);
    return failed;
}

int skyline_lowest_modes(const Skyline *U, const Skyline *M, int count, double *w, double *modes)
{
    const int n = U->n;
    const int m = 2 * count + 30 < n ? 2 * count + 30 : n;      /* Lanczos steps */
    const int p = 2 * count < m ? 2 * count : m;      /* vectors the refinement carries: mode count converges as
                                                         (w_count / w_p+1)^2 per iteration */
    double *Q = malloc(sizeof(double) * (size_t)n * (m + 1)), *MQ = malloc(sizeof(double) * (size_t)n * (m + 1));
    double *T = calloc((size_t)m * m, sizeof(double)), *theta = malloc(sizeof(double) * m);
    double *r = malloc(sizeof(double) * n), *V = calloc((size_t)n * p, sizeof(double)), *wp = malloc(sizeof(double) * p);
    int status = !Q || !MQ || !T || !theta || !r || !V || !wp;
    unsigned long long seed = 88172645463325252ull;              /* xorshift: the same start every time */
    for (int j = 0; !status && j < m; j++) {
        double *q = Q + (size_t)j * n, *mq = MQ + (size_t)j * n;
        if (j == 0) {
            for (int i = 0; i < n; i++) {
                seed ^= seed << 13, seed ^= seed >> 7, seed ^= seed << 17;
                q[i] = (double)(seed >> 11) / 9007199254740992.0 - 0.5;
            }
            skyline_multiply(M, q, mq);
            const double norm = sqrt(dot(n, q, mq));
            for (int i = 0; i < n; i++)
                q[i] /= norm, mq[i] /= norm;
        }
        memcpy(r, mq, sizeof(double) * n);                        /* r = K^-1 M q_j */
        skyline_solve(U, r);
        for (int pass = 0; pass < 2; pass++)                      /* full reorthogonalisation, twice */
            for (int i = 0; i <= j; i++) {
                const double c = dot(n, MQ + (size_t)i * n, r);
                if (pass == 0 && i == j)
                    T[(size_t)j * m + j] = c;
                else if (pass == 0 && i == j - 1)
                    T[(size_t)j * m + i] = T[(size_t)i * m + j] = c;
                const double *qi = Q + (size_t)i * n;
                for (int k = 0; k < n; k++)
                    r[k] -= c * qi[k];
            }
        if (j + 1 == m)
            break;
        double *next = Q + (size_t)(j + 1) * n, *mnext = MQ + (size_t)(j + 1) * n;
        skyline_multiply(M, r, mnext);
        const double beta = sqrt(fmax(dot(n, r, mnext), 0.0));
        if (!(beta > 1e-14 * fabs(T[(size_t)j * m + j]))) {       /* an invariant subspace: a fresh start */
            for (int i = 0; i < n; i++) {
                seed ^= seed << 13, seed ^= seed >> 7, seed ^= seed << 17;
                r[i] = (double)(seed >> 11) / 9007199254740992.0 - 0.5;
            }
            for (int i = 0; i <= j; i++) {
                const double c = dot(n, MQ + (size_t)i * n, r);
                for (int k = 0; k < n; k++)
                    r[k] -= c * Q[(size_t)i * n + k];
            }
            skyline_multiply(M, r, mnext);
            const double norm = sqrt(dot(n, r, mnext));
            for (int i = 0; i < n; i++)
                next[i] = r[i] / norm, mnext[i] /= norm;
            continue;
        }
        T[(size_t)(j + 1) * m + j] = T[(size_t)j * m + j + 1] = beta;
        for (int i = 0; i < n; i++)
            next[i] = r[i] / beta, mnext[i] /= beta;
    }
    if (!status)
        status = symmetric_eigen(m, T, theta) ? 2 : 0;           /* theta ascending: 1/w descending */
    if (!status) {                                                /* the p largest theta: the lowest modes */
        for (int k = 0; k < p; k++) {
            const double *s = T + (size_t)(m - 1 - k) * m;
            double *v = V + (size_t)k * n;
            for (int j = 0; j < m; j++)
                for (int i = 0; i < n; i++)
                    v[i] += s[j] * Q[(size_t)j * n + i];
        }
        double previous = 0.0;
        status = 2;
        for (int iteration = 0; iteration < 100; iteration++) {
            if (ritz(U, M, p, V, wp)) {
                status = 1;
                break;
            }
            double change = 0.0;
            for (int k = 0; k < count; k++)
                change = fmax(change, fabs(wp[k] - w[k]) / wp[k]);
            memcpy(w, wp, sizeof(double) * count);
            if (iteration > 0 && change <= 1e-14 && previous <= 1e-14) {
                status = 0;
                break;
            }
            previous = iteration > 0 ? change : 1.0;
        }
    }
    if (!status)
        memcpy(modes, V, sizeof(double) * (size_t)n * count);
    free(Q), free(MQ), free(T), free(theta), free(r), free(V), free(wp);
    return status;
}
