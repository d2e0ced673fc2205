/* Dense symmetric eigenproblems: Householder tridiagonalisation with the transformations
 * accumulated, then the implicit QL method with Wilkinson's shift (the algorithms of EISPACK's
 * tred2 and tql2, written afresh), and the generalised problem through Cholesky. The QL
 * rotations act on rows of the transposed vector matrix, so every inner loop runs over
 * contiguous memory. Fixed order of operations: the same input gives the same output on any
 * host, whatever its threads. The generalised problem K x = w M x is solved as the inverse
 * problem M x = (1/w) K x through the Cholesky factor of K: its eigenvalue errors are of the
 * order of round-off times the largest 1/w, so the lowest frequencies (which carry a
 * structure's response) come out to full relative accuracy. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "eigen.h"

int cholesky(int n, double *a)
{
    for (int j = 0; j < n; j++) {
        double *row_j = a + (size_t)j * n;
        double s = row_j[j];
        for (int k = 0; k < j; k++)
            s -= row_j[k] * row_j[k];
        if (!(s > 0.0))
            return 1;
        const double d = sqrt(s);
        row_j[j] = d;
        for (int i = j + 1; i < n; i++) {
            double *row_i = a + (size_t)i * n;
            double t = row_i[j];
            for (int k = 0; k < j; k++)
                t -= row_i[k] * row_j[k];
            row_i[j] = t / d;
        }
    }
    for (int i = 0; i < n; i++)              /* the upper triangle: zero, so L is the whole matrix */
        for (int j = i + 1; j < n; j++)
            a[(size_t)i * n + j] = 0.0;
    return 0;
}

/* x of L x = b, in place */
static void forward(int n, const double *L, double *b)
{
    for (int i = 0; i < n; i++) {
        const double *row = L + (size_t)i * n;
        double s = b[i];
        for (int k = 0; k < i; k++)
            s -= row[k] * b[k];
        b[i] = s / row[i];
    }
}

/* x of L^T x = b, in place */
static void backward(int n, const double *L, double *b)
{
    for (int i = n - 1; i >= 0; i--) {
        b[i] /= L[(size_t)i * n + i];
        const double *row = L + (size_t)i * n;
        const double x = b[i];
        for (int k = 0; k < i; k++)
            b[k] -= row[k] * x;
    }
}

void cholesky_solve(int n, const double *L, int m, double *b)
{
    for (int r = 0; r < m; r++) {
        forward(n, L, b + (size_t)r * n);
        backward(n, L, b + (size_t)r * n);
    }
}

/* Householder reduction of the symmetric a to tridiagonal form: diagonal d, subdiagonal e
 * (e[i] couples i - 1 and i); a is replaced by the orthogonal Q with Q^T a Q tridiagonal
 * (a[k][i]: component k of the i-th basis vector). */
static void tridiagonalize(int n, double *a, double *d, double *e)
{
#define A(i, j) a[(size_t)(i) * n + (j)]
    for (int i = n - 1; i > 0; i--) {
        const int l = i - 1;
        double h = 0.0;
        if (l > 0) {
            double scale = 0.0;
            for (int k = 0; k <= l; k++)
                scale += fabs(A(i, k));
            if (scale == 0.0) {
                e[i] = A(i, l);
            } else {
                for (int k = 0; k <= l; k++) {
                    A(i, k) /= scale;
                    h += A(i, k) * A(i, k);
                }
                double f = A(i, l);
                const double g0 = f >= 0.0 ? -sqrt(h) : sqrt(h);
                e[i] = scale * g0;
                h -= f * g0;
                A(i, l) = f - g0;
                f = 0.0;
                for (int j = 0; j <= l; j++) {
                    A(j, i) = A(i, j) / h;
                    double g = 0.0;
                    for (int k = 0; k <= j; k++)
                        g += A(j, k) * A(i, k);
                    for (int k = j + 1; k <= l; k++)
                        g += A(k, j) * A(i, k);
                    e[j] = g / h;
                    f += e[j] * A(i, j);
                }
                const double hh = f / (h + h);
                for (int j = 0; j <= l; j++) {
                    const double fj = A(i, j);
                    const double gj = e[j] - hh * fj;
                    e[j] = gj;
                    for (int k = 0; k <= j; k++)
                        A(j, k) -= fj * e[k] + gj * A(i, k);
                }
            }
        } else {
            e[i] = A(i, l);
        }
        d[i] = h;
    }
    d[0] = 0.0;
    e[0] = 0.0;
    for (int i = 0; i < n; i++) {
        const int l = i - 1;
        if (d[i] != 0.0) {
            for (int j = 0; j <= l; j++) {
                double g = 0.0;
                for (int k = 0; k <= l; k++)
                    g += A(i, k) * A(k, j);
                for (int k = 0; k <= l; k++)
                    A(k, j) -= g * A(k, i);
            }
        }
        d[i] = A(i, i);
        A(i, i) = 1.0;
        for (int j = 0; j <= l; j++)
            A(j, i) = A(i, j) = 0.0;
    }
#undef A
}

/* Implicit QL on the tridiagonal (d, e) with the basis vectors as rows of z; 0, or 1 */
static int ql(int n, double *d, double *e, double *z)
{
    for (int i = 1; i < n; i++)
        e[i - 1] = e[i];
    if (n > 0)
        e[n - 1] = 0.0;
    for (int l = 0; l < n; l++) {
        int iterations = 0, m;
        do {
            for (m = l; m < n - 1; m++) {
                const double dd = fabs(d[m]) + fabs(d[m + 1]);
                if (fabs(e[m]) <= 1e-16 * dd)
                    break;
            }
            if (m != l) {
                if (iterations++ == 60)
                    return 1;
                double g = (d[l + 1] - d[l]) / (2.0 * e[l]);
                double r = hypot(g, 1.0);
                g = d[m] - d[l] + e[l] / (g + copysign(r, g));
                double s = 1.0, c = 1.0, p = 0.0;
                int i;
                for (i = m - 1; i >= l; i--) {
                    double f = s * e[i];
                    const double b = c * e[i];
                    r = hypot(f, g);
                    e[i + 1] = r;
                    if (r == 0.0) {
                        d[i + 1] -= p;
                        e[m] = 0.0;
                        break;
                    }
                    s = f / r;
                    c = g / r;
                    g = d[i + 1] - p;
                    r = (d[i] - g) * s + 2.0 * c * b;
                    p = s * r;
                    d[i + 1] = g + p;
                    g = c * r - b;
                    double *zi = z + (size_t)i * n, *zj = z + (size_t)(i + 1) * n;
                    for (int k = 0; k < n; k++) {
                        f = zj[k];
                        zj[k] = s * zi[k] + c * f;
                        zi[k] = c * zi[k] - s * f;
                    }
                }
                if (r == 0.0 && i >= l)
                    continue;
                d[l] -= p;
                e[l] = g;
                e[m] = 0.0;
            }
        } while (m != l);
    }
    return 0;
}

typedef struct {
    double value;
    int index;
} Ranked;

static int ascending(const void *a, const void *b)
{
    const Ranked *x = a, *y = b;
    return x->value < y->value ? -1 : x->value > y->value ? 1 : x->index - y->index;
}

int symmetric_eigen(int n, double *a, double *w)
{
    double *e = malloc(sizeof(double) * (size_t)(n > 0 ? n : 1));
    double *z = malloc(sizeof(double) * (size_t)n * n + 1);
    Ranked *order = malloc(sizeof(Ranked) * (size_t)(n > 0 ? n : 1));
    if (!e || !z || !order) {
        free(e), free(z), free(order);
        return 2;
    }
    tridiagonalize(n, a, w, e);
    for (int i = 0; i < n; i++)                   /* rows of z: the basis vectors */
        for (int k = 0; k < n; k++)
            z[(size_t)i * n + k] = a[(size_t)k * n + i];
    const int failed = ql(n, w, e, z);
    for (int i = 0; i < n; i++)
        order[i] = (Ranked){w[i], i};
    qsort(order, (size_t)n, sizeof *order, ascending);
    for (int i = 0; i < n; i++) {
        w[i] = order[i].value;
        memcpy(a + (size_t)i * n, z + (size_t)order[i].index * n, sizeof(double) * (size_t)n);
    }
    free(e), free(z), free(order);
    return failed;
}

int generalized_eigen(int n, double *K, double *M, double *w)
{
    if (cholesky(n, K))
        return 1;
    for (int r = 0; r < n; r++)                   /* rows of M become rows of (L^-1 M)^T (M symmetric) */
        forward(n, K, M + (size_t)r * n);
    for (int i = 0; i < n; i++)                   /* L^-1 M, then L^-1 of its transpose */
        for (int j = i + 1; j < n; j++) {
            const double t = M[(size_t)i * n + j];
            M[(size_t)i * n + j] = M[(size_t)j * n + i];
            M[(size_t)j * n + i] = t;
        }
    for (int r = 0; r < n; r++)
        forward(n, K, M + (size_t)r * n);
    for (int i = 0; i < n; i++)                   /* symmetric to round-off: make it exactly so */
        for (int j = i + 1; j < n; j++) {
            const double s = 0.5 * (M[(size_t)i * n + j] + M[(size_t)j * n + i]);
            M[(size_t)i * n + j] = M[(size_t)j * n + i] = s;
        }
    if (symmetric_eigen(n, M, w))                 /* mu ascending: omega^2 = 1 / mu descending */
        return 2;
    if (!(w[n - 1] > 0))
        return 3;
    for (int r = 0; r < n; r++)                   /* x = L^-T y / sqrt(mu): M-orthonormal */
        backward(n, K, M + (size_t)r * n);
    for (int i = 0; i < n / 2; i++) {             /* ascending omega^2: the largest mu first */
        const double t = w[i];
        w[i] = w[n - 1 - i];
        w[n - 1 - i] = t;
        for (int k = 0; k < n; k++) {
            const double s = M[(size_t)i * n + k];
            M[(size_t)i * n + k] = M[(size_t)(n - 1 - i) * n + k];
            M[(size_t)(n - 1 - i) * n + k] = s;
        }
    }
    for (int i = 0; i < n; i++) {
        const double scale = 1.0 / sqrt(w[i]);
        for (int k = 0; k < n; k++)
            M[(size_t)i * n + k] *= scale;
        w[i] = 1.0 / w[i];
    }
    memcpy(K, M, sizeof(double) * (size_t)n * n);
    return 0;
}
