/* The anti-sway control law (law.py) in C. The gain solves the discrete algebraic Riccati
 * equation of the zero-order-hold sampled linear model by the structure-preserving doubling
 * algorithm, refined by Newton (Hewer) steps; scipy's solve_discrete_are uses a Schur method,
 * so the two agree to the equation's conditioning (5e-11 here), not bit for bit. The matrix
 * exponential is a Taylor series after scaling and squaring. Matrices are row-major, at most
 * 5 x 5 (16 x 16 for the Newton steps' Stein equations). */
#include <math.h>
#include <string.h>

#include "law.h"

#define MAX 5
#define PI 3.14159265358979323846

static void multiply(int n, const double *a, const double *b, double *out)
{
    double c[MAX * MAX];
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) {
            double s = 0.0;
            for (int k = 0; k < n; k++)
                s += a[i * n + k] * b[k * n + j];
            c[i * n + j] = s;
        }
    memcpy(out, c, sizeof(double) * n * n);
}

static void transpose(int n, const double *a, double *out)
{
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++)
            out[j * n + i] = a[i * n + j];
}

/* inverse of a (n x n) by Gauss-Jordan with partial pivoting; 0, or 1 when singular */
static int invert(int n, const double *a, double *out)
{
    double m[MAX * 2 * MAX];
    for (int i = 0; i < n; i++)
        for (int j = 0; j < 2 * n; j++)
            m[i * 2 * n + j] = j < n ? a[i * n + j] : (j - n == i);
    for (int c = 0; c < n; c++) {
        int pivot = c;
        for (int r = c + 1; r < n; r++)
            if (fabs(m[r * 2 * n + c]) > fabs(m[pivot * 2 * n + c]))
                pivot = r;
        if (m[pivot * 2 * n + c] == 0.0)
            return 1;
        for (int j = 0; j < 2 * n; j++) {
            double t = m[c * 2 * n + j];
            m[c * 2 * n + j] = m[pivot * 2 * n + j];
            m[pivot * 2 * n + j] = t;
        }
        const double d = m[c * 2 * n + c];
        for (int j = 0; j < 2 * n; j++)
            m[c * 2 * n + j] /= d;
        for (int r = 0; r < n; r++)
            if (r != c) {
                const double f = m[r * 2 * n + c];
                for (int j = 0; j < 2 * n; j++)
                    m[r * 2 * n + j] -= f * m[c * 2 * n + j];
            }
    }
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++)
            out[i * n + j] = m[i * 2 * n + n + j];
    return 0;
}

/* exp(a) (n x n): scaled to a norm below 1/2, Taylor series to round-off, squared back */
static void expm(int n, const double *a, double *out)
{
    double norm = 0.0, scaled[MAX * MAX], term[MAX * MAX], sum[MAX * MAX];
    for (int i = 0; i < n; i++) {
        double row = 0.0;
        for (int j = 0; j < n; j++)
            row += fabs(a[i * n + j]);
        norm = fmax(norm, row);
    }
    int squarings = norm > 0.5 ? (int)ceil(log2(norm / 0.5)) : 0;
    const double scale = ldexp(1.0, -squarings);
    for (int i = 0; i < n * n; i++)
        scaled[i] = a[i] * scale;
    for (int i = 0; i < n * n; i++)
        sum[i] = term[i] = (i / n == i % n);
    for (int k = 1; k <= 30; k++) {
        multiply(n, term, scaled, term);
        double largest = 0.0;
        for (int i = 0; i < n * n; i++) {
            term[i] /= k;
            sum[i] += term[i];
            largest = fmax(largest, fabs(term[i]));
        }
        if (largest < 1e-18)
            break;
    }
    for (int s = 0; s < squarings; s++)
        multiply(n, sum, sum, sum);
    memcpy(out, sum, sizeof(double) * n * n);
}

/* X of X = A^T X A - A^T X B (R + B^T X B)^-1 B^T X A + Q, one input (B: n x 1, R scalar), by
 * doubling: A_k+1 = A_k W A_k, G_k+1 = G_k + A_k W G_k A_k^T, H_k+1 = H_k + A_k^T H_k W A_k,
 * W = (I + G_k H_k)^-1, from A, G = B B^T / R, H = Q; H converges to X. 0, or 1 on failure. */
static int riccati(int n, const double *A, const double *B, const double *Q, double R, double *X)
{
    double a[MAX * MAX], g[MAX * MAX], h[MAX * MAX], w[MAX * MAX], t[MAX * MAX], u[MAX * MAX], at[MAX * MAX];
    memcpy(a, A, sizeof(double) * n * n);
    memcpy(h, Q, sizeof(double) * n * n);
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++)
            g[i * n + j] = B[i] * B[j] / R;
    for (int k = 0; k < 100; k++) {
        multiply(n, g, h, t);
        for (int i = 0; i < n; i++)
            t[i * n + i] += 1.0;
        if (invert(n, t, w))
            return 1;
        transpose(n, a, at);
        double next_h[MAX * MAX], next_g[MAX * MAX], next_a[MAX * MAX];
        multiply(n, w, a, t);                    /* W A */
        multiply(n, a, t, next_a);               /* A W A */
        multiply(n, h, t, u);                    /* H W A */
        multiply(n, at, u, u);                   /* A^T H W A */
        for (int i = 0; i < n * n; i++)
            next_h[i] = h[i] + u[i];
        multiply(n, w, g, t);                    /* W G */
        multiply(n, t, at, t);                   /* W G A^T */
        multiply(n, a, t, u);                    /* A W G A^T */
        for (int i = 0; i < n * n; i++)
            next_g[i] = g[i] + u[i];
        double change = 0.0, size = 0.0;
        for (int i = 0; i < n * n; i++) {
            change = fmax(change, fabs(next_h[i] - h[i]));
            size = fmax(size, fabs(next_h[i]));
        }
        memcpy(a, next_a, sizeof a);
        memcpy(g, next_g, sizeof g);
        memcpy(h, next_h, sizeof h);
        if (!isfinite(size))
            return 1;
        if (change <= 1e-15 * size) {
            for (int i = 0; i < n; i++)          /* symmetric, as the exact solution */
                for (int j = 0; j < n; j++)
                    X[i * n + j] = 0.5 * (h[i * n + j] + h[j * n + i]);
            return 0;
        }
    }
    return 1;
}

/* x of a x = b (n x n, n <= 16) by Gaussian elimination with partial pivoting; 0, or 1 when singular */
static int solve(int n, double *a, double *b)
{
    for (int c = 0; c < n; c++) {
        int pivot = c;
        for (int r = c + 1; r < n; r++)
            if (fabs(a[r * n + c]) > fabs(a[pivot * n + c]))
                pivot = r;
        if (a[pivot * n + c] == 0.0)
            return 1;
        for (int j = 0; j < n; j++) {
            const double t = a[c * n + j];
            a[c * n + j] = a[pivot * n + j];
            a[pivot * n + j] = t;
        }
        const double t = b[c];
        b[c] = b[pivot];
        b[pivot] = t;
        for (int r = c + 1; r < n; r++) {
            const double f = a[r * n + c] / a[c * n + c];
            for (int j = c; j < n; j++)
                a[r * n + j] -= f * a[c * n + j];
            b[r] -= f * b[c];
        }
    }
    for (int r = n - 1; r >= 0; r--) {
        double s = b[r];
        for (int j = r + 1; j < n; j++)
            s -= a[r * n + j] * b[j];
        b[r] = s / a[r * n + r];
    }
    return 0;
}

/* K = (R + B^T X B)^-1 B^T X A */
static void feedback_gain(int n, const double *A, const double *B, double R, const double *X, double *K)
{
    double XB[MAX], bxb = 0.0;
    for (int i = 0; i < n; i++) {
        XB[i] = 0.0;
        for (int j = 0; j < n; j++)
            XB[i] += X[i * n + j] * B[j];
        bxb += B[i] * XB[i];
    }
    for (int j = 0; j < n; j++) {
        double s = 0.0;
        for (int i = 0; i < n; i++)
            s += XB[i] * A[i * n + j];
        K[j] = s / (R + bxb);
    }
}

/* Hewer's Newton steps on the Riccati equation from X: X solves the Stein equation
 * X = A_c^T X A_c + Q + K^T R K with A_c = A - B K of the current gain K. Doubling alone is
 * accurate to about 1e-10 here (the weights span eight decades); these steps bring X to the
 * Stein equation's own accuracy. 0, or 1 when a Stein equation is singular. */
static int refine(int n, const double *A, const double *B, const double *Q, double R, double *X)
{
    for (int step = 0; step < 4; step++) {
        double K[MAX], Ac[MAX * MAX], M[16 * 16], rhs[16];
        feedback_gain(n, A, B, R, X, K);
        for (int i = 0; i < n; i++)
            for (int j = 0; j < n; j++)
                Ac[i * n + j] = A[i * n + j] - B[i] * K[j];
        const int m = n * n;
        for (int i = 0; i < n; i++)
            for (int j = 0; j < n; j++) {
                rhs[i * n + j] = Q[i * n + j] + K[i] * R * K[j];
                for (int k = 0; k < n; k++)
                    for (int l = 0; l < n; l++)
                        M[(i * n + j) * m + k * n + l] = ((i * n + j) == (k * n + l)) - Ac[k * n + i] * Ac[l * n + j];
            }
        if (solve(m, M, rhs))
            return 1;
        for (int i = 0; i < n; i++)
            for (int j = 0; j < n; j++)
                X[i * n + j] = 0.5 * (rhs[i * n + j] + rhs[j * n + i]);
    }
    return 0;
}

/* lqr_gain: K of the discrete LQR at step h, Bryson's weights */
static int lqr_gain(const ControllerParameters *p, double h, double *gain)
{
    const int n = p->sway_feedback ? 4 : 2, size = n + 1;
    double block[MAX * MAX] = {0}, phi[MAX * MAX], Ad[MAX * MAX], Bd[MAX], Q[MAX * MAX] = {0}, X[MAX * MAX];
    if (p->sway_feedback) {
        const double A[16] = {0, 1, 0, 0, 0, 0, p->m_p * p->g / p->m_T, 0, 0, 0, 0, 1,
                              0, 0, -(p->m_T + p->m_p) * p->g / (p->m_T * p->l), 0};
        const double B[4] = {0, 1.0 / p->m_T, 0, -1.0 / (p->m_T * p->l)};
        for (int i = 0; i < 4; i++) {
            for (int j = 0; j < 4; j++)
                block[i * size + j] = A[i * 4 + j] * h;
            block[i * size + 4] = B[i] * h;
        }
    } else {
        block[0 * size + 1] = h;
        block[1 * size + 2] = h / p->m_T;
    }
    expm(size, block, phi);
    for (int i = 0; i < n; i++) {
        for (int j = 0; j < n; j++)
            Ad[i * n + j] = phi[i * size + j];
        Bd[i] = phi[i * size + n];
    }
    const double weights[4] = {1 / (p->max_position_error * p->max_position_error),
                               1 / (p->max_speed_error * p->max_speed_error), 1 / (p->max_swing * p->max_swing),
                               1 / (p->max_swing_rate * p->max_swing_rate)};
    for (int i = 0; i < n; i++)
        Q[i * n + i] = weights[i] * h;
    const double R = h / (p->f_max * p->f_max);
    if (riccati(n, Ad, Bd, Q, R, X) || refine(n, Ad, Bd, Q, R, X))
        return 1;
    for (int j = 0; j < 4; j++)
        gain[j] = 0.0;
    feedback_gain(n, Ad, Bd, R, X, gain);
    return 0;
}

int law_init(AntiSwayLaw *law, const ControllerParameters *p)
{
    law->p = *p;
    law->a = 4 * (p->x_target - p->x_start) / (p->move_time * p->move_time);
    const double period = 2 * PI * sqrt(p->l / p->g);
    if (p->shaping == 1) {
        law->impulses = 2;
        law->times[0] = 0.0, law->times[1] = period / 2;
        law->weights[0] = law->weights[1] = 0.5;
    } else if (p->shaping == 2) {
        law->impulses = 3;
        law->times[0] = 0.0, law->times[1] = period / 2, law->times[2] = period;
        law->weights[0] = 0.25, law->weights[1] = 0.5, law->weights[2] = 0.25;
    } else {
        law->impulses = 1;
        law->times[0] = 0.0, law->weights[0] = 1.0;
    }
    return lqr_gain(p, p->design_step, law->gain);
}

static void unshaped(const AntiSwayLaw *law, double t, double *x, double *xd, double *xdd)
{
    const ControllerParameters *p = &law->p;
    const double a = law->a, T = p->move_time, tau = t - p->t_start;
    if (tau <= 0) {
        *x = p->x_start, *xd = 0.0, *xdd = 0.0;
    } else if (tau >= T) {
        *x = p->x_target, *xd = 0.0, *xdd = 0.0;
    } else if (tau <= T / 2) {
        *x = p->x_start + a * (tau * tau) / 2, *xd = a * tau, *xdd = a;
    } else {
        const double rest = T - tau;
        *x = p->x_target - a * (rest * rest) / 2, *xd = a * rest, *xdd = -a;
    }
}

void law_reference(const AntiSwayLaw *law, double t, double *r, double *v, double *acc)
{
    *r = *v = *acc = 0.0;
    for (int i = 0; i < law->impulses; i++) {
        double x, xd, xdd;
        unshaped(law, t - law->times[i], &x, &xd, &xdd);
        *r += law->weights[i] * x, *v += law->weights[i] * xd, *acc += law->weights[i] * xdd;
    }
}

double law_force(const AntiSwayLaw *law, double t, double h, double x, double xd, double theta, double theta_d,
                 double *r, double *wanted)
{
    double v, acc, r1, v1, acc1;
    law_reference(law, t, r, &v, &acc);
    law_reference(law, t + h, &r1, &v1, &acc1);
    const double mean = (v1 - v) / h;           /* the mean over the held step: no jump at a switch */
    const double error[4] = {x - *r, xd - v, theta, theta_d};
    double feedback = 0.0;
    for (int i = 0; i < 4; i++)
        feedback += law->gain[i] * error[i];
    *wanted = (law->p.m_T + law->p.m_p) * mean - feedback;
    return fmax(-law->p.f_max, fmin(law->p.f_max, *wanted));
}
