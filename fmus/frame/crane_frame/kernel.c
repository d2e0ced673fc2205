/* The frame's communication step compiled: MovingMassIntegrator.step of newmark.py with the
 * point shapes of FrameModel.shapes and the trolley point of FrameModel._point. newmark.py is
 * the reference; tests/test_kernels.py holds the two within 2e-11 of each quantity's range (summation order).
 *
 * The point shapes are N = P(xi) Phi_e, with Phi_e the modal rows of the girder element's
 * twelve DOFs and P the element's point interpolation (9 x 12: N, N', N'' for u, v, w). Every
 * product with N is taken through Phi_e, so the step costs O(12 n) per pass over the modes and
 * the 3 x 3 Woodbury matrix comes from M_e = Phi_e diag(d_inv) Phi_e^T (12 x 12, per element
 * and step size, computed once by the caller). Arrays are C-ordered doubles; n modes.
 *
 *   phi     (n, 12)  Phi_e transposed   poly  (4, 108) coefficients P_k, P = sum_k xi^k P_k
 *   M       (12, 12) M_e                cp    (3, n) modal rows of the midpoint displacement
 *   R, Rm   the reduced frame's residual flexibility on the element's DOFs (12 x 12) and from
 *           them to the midpoint's u, v, w, v'' (4 x 12) (reduction.py); NULL: every mode kept
 *   coef    [m_T, alpha_m, alpha_f, beta, gamma, damped, xi, h, xd, xdd]
 *   f       (3)      total load at the trolley point [N]
 *   K, ref  (3, 3), (3) the load's stiffness and the displacement it holds at (K NULL: none)
 *   omega2, c, d_inv (n) Omega^2, modal damping, 1 / diagonal of the effective matrix at h
 *   x, balance       the state: (3, n) eta, eta_d, eta_dd and the generalized-alpha balance (n)
 * Written: x_new (3, n), balance_new (n) and point (24): s, sd, a0, slope, curvature (3 each),
 * the energy dissipated over the step, the new state's energy, the midpoint displacement (3)
 * and, for the reduced frame, the total load (3) and the midpoint curvature of the truncated
 * modes' static response.
 * Returns 0, or 1 when the 3 x 3 system is singular.
 */
#include <stddef.h>

#include "kernel.h"

int frame_solve3(const double *a, const double *r, double *x)
{
    double a00 = a[0], a01 = a[1], a02 = a[2], a10 = a[3], a11 = a[4], a12 = a[5], a20 = a[6], a21 = a[7],
           a22 = a[8];
    double c00 = a11 * a22 - a12 * a21, c01 = a12 * a20 - a10 * a22, c02 = a10 * a21 - a11 * a20;
    double det = a00 * c00 + a01 * c01 + a02 * c02;
    if (det == 0.0)
        return 1;
    x[0] = (r[0] * c00 + r[1] * (a02 * a21 - a01 * a22) + r[2] * (a01 * a12 - a02 * a11)) / det;
    x[1] = (r[0] * c01 + r[1] * (a00 * a22 - a02 * a20) + r[2] * (a02 * a10 - a00 * a12)) / det;
    x[2] = (r[0] * c02 + r[1] * (a01 * a20 - a00 * a21) + r[2] * (a00 * a11 - a01 * a10)) / det;
    return 0;
}

static int invert3(const double *a, double *out)
{
    const double c00 = a[4] * a[8] - a[5] * a[7], c01 = a[5] * a[6] - a[3] * a[8], c02 = a[3] * a[7] - a[4] * a[6];
    const double det = a[0] * c00 + a[1] * c01 + a[2] * c02;
    if (det == 0.0)
        return 1;
    out[0] = c00 / det;
    out[1] = (a[2] * a[7] - a[1] * a[8]) / det;
    out[2] = (a[1] * a[5] - a[2] * a[4]) / det;
    out[3] = c01 / det;
    out[4] = (a[0] * a[8] - a[2] * a[6]) / det;
    out[5] = (a[2] * a[3] - a[0] * a[5]) / det;
    out[6] = c02 / det;
    out[7] = (a[1] * a[6] - a[0] * a[7]) / det;
    out[8] = (a[0] * a[4] - a[1] * a[3]) / det;
    return 0;
}

static double row12(const double *a, const double *b)
{
    double s = 0.0;
    for (int k = 0; k < 12; k++)
        s += a[k] * b[k];
    return s;
}

int frame_step(int n, const double *phi, const double *poly, const double *M, const double *cp, const double *R,
               const double *Rm, const double *coef, const double *f_in, const double *K, const double *ref,
               const double *omega2, const double *c, const double *d_inv, const double *x, const double *balance,
               double *x_new, double *balance_new, double *point)
{
    const double m_T = coef[0], am = coef[1], af = coef[2], beta = coef[3], gamma = coef[4];
    const int damped = coef[5] != 0.0;
    const double xi = coef[6], h = coef[7], xd = coef[8], xdd = coef[9];
    const double ca = 1.0 - am, cf = 1.0 - af;
    const double m[3] = {0.0, m_T, m_T};
    const double *eta = x, *eta_d = x + n, *eta_dd = x + 2 * (size_t)n;
    double *d = x_new, *v = x_new + n, *a = x_new + 2 * (size_t)n;
    double P[9][12], w4[4] = {1.0, xi, xi * xi, xi * xi * xi};
    for (int r = 0; r < 9; r++)
        for (int k = 0; k < 12; k++) {
            const int j = 12 * r + k;
            P[r][k] = w4[0] * poly[j] + w4[1] * poly[108 + j] + w4[2] * poly[216 + j] + w4[3] * poly[324 + j];
        }
    /* the reduced frame (R given): the truncated modes' static response G = P0 R P0t to the
     * total load; the retained modes see the load and stiffness of reduction.py */
    double resp[9][3] = {{0}}, f_eff[3] = {f_in[0], f_in[1], f_in[2]}, K_eff[9], zero[3] = {0.0, 0.0, 0.0};
    if (R != NULL) {
        double RP[12][3];
        for (int k = 0; k < 12; k++)
            for (int q = 0; q < 3; q++)
                RP[k][q] = row12(R + 12 * k, P[q]);
        for (int r = 0; r < 9; r++)
            for (int q = 0; q < 3; q++) {
                double s = 0.0;
                for (int k = 0; k < 12; k++)
                    s += P[r][k] * RP[k][q];
                resp[r][q] = s;
            }
        if (K != NULL) {
            double f0[3], B[9], Bi[9], Gf[3];
            for (int r = 0; r < 3; r++)
                f0[r] = f_in[r] + K[3 * r] * ref[0] + K[3 * r + 1] * ref[1] + K[3 * r + 2] * ref[2];
            for (int r = 0; r < 3; r++)          /* B = I + G K */
                for (int q = 0; q < 3; q++)
                    B[3 * r + q] = (r == q) + resp[r][0] * K[q] + resp[r][1] * K[3 + q] + resp[r][2] * K[6 + q];
            if (invert3(B, Bi))
                return 1;
            for (int r = 0; r < 3; r++)          /* K' = K B^-1 */
                for (int q = 0; q < 3; q++)
                    K_eff[3 * r + q] = K[3 * r] * Bi[q] + K[3 * r + 1] * Bi[3 + q] + K[3 * r + 2] * Bi[6 + q];
            for (int r = 0; r < 3; r++)
                Gf[r] = resp[r][0] * f0[0] + resp[r][1] * f0[1] + resp[r][2] * f0[2];
            for (int r = 0; r < 3; r++)
                f_eff[r] = f0[r] - (K_eff[3 * r] * Gf[0] + K_eff[3 * r + 1] * Gf[1] + K_eff[3 * r + 2] * Gf[2]);
            K = K_eff;
            ref = zero;
        }
    }
    f_in = f_eff;
    /* pass 1: predictors, and Phi_e against them */
    double ud[12] = {0}, uv[12] = {0};
    for (int i = 0; i < n; i++) {
        const double di = eta[i] + h * eta_d[i] + (h * h * (0.5 - beta)) * eta_dd[i];
        const double vi = eta_d[i] + (h * (1.0 - gamma)) * eta_dd[i];
        d[i] = di;
        v[i] = vi;
        for (int k = 0; k < 12; k++) {
            const double pk = phi[12 * (size_t)i + k];
            ud[k] += pk * di;
            uv[k] += pk * vi;
        }
    }
    double f[3], pt[3], Nd[3];
    for (int r = 0; r < 3; r++) {
        Nd[r] = row12(P[r], ud);
        f[r] = f_in[r];
        pt[r] = m[r] * ((2 * xd) * row12(P[3 + r], uv) + (xd * xd) * row12(P[6 + r], ud) + xdd * row12(P[3 + r], ud));
    }
    if (K != NULL)
        for (int r = 0; r < 3; r++) {
            f[r] += K[3 * r] * ref[0] + K[3 * r + 1] * ref[1] + K[3 * r + 2] * ref[2];
            pt[r] += K[3 * r] * Nd[0] + K[3 * r + 1] * Nd[1] + K[3 * r + 2] * Nd[2];
        }
    double G[12];
    for (int k = 0; k < 12; k++)
        G[k] = cf * ((f[0] - pt[0]) * P[0][k] + (f[1] - pt[1]) * P[1][k] + (f[2] - pt[2]) * P[2][k]);
    /* pass 2: right-hand side, y = rhs d_inv (kept in a), Phi_e y */
    double uy[12] = {0};
    for (int i = 0; i < n; i++) {
        double rhs = 0.0;
        for (int k = 0; k < 12; k++)
            rhs += G[k] * phi[12 * (size_t)i + k];
        const double yi = (rhs - cf * (c[i] * v[i] + omega2[i] * d[i]) - balance[i]) * d_inv[i];
        a[i] = yi;
        for (int k = 0; k < 12; k++)
            uy[k] += phi[12 * (size_t)i + k] * yi;
    }
    /* the rank-3 change W = Wc Phi_e; A = I + W diag(d_inv) N^T = I + Wc M_e P0^T, b = W y */
    const double kb = cf * beta * h * h;
    double Wc[3][12], A[9], b[3], s3[3];
    for (int r = 0; r < 3; r++)
        for (int k = 0; k < 12; k++) {
            double w = ca * m[r] * P[r][k] + cf * gamma * h * 2 * xd * m[r] * P[3 + r][k]
                       + kb * m[r] * (xd * xd * P[6 + r][k] + xdd * P[3 + r][k]);
            if (K != NULL)
                w += kb * (K[3 * r] * P[0][k] + K[3 * r + 1] * P[1][k] + K[3 * r + 2] * P[2][k]);
            Wc[r][k] = w;
        }
    double MP[12][3];
    for (int k = 0; k < 12; k++)
        for (int q = 0; q < 3; q++)
            MP[k][q] = row12(M + 12 * k, P[q]);
    for (int r = 0; r < 3; r++) {
        b[r] = row12(Wc[r], uy);
        for (int q = 0; q < 3; q++) {
            double s = 0.0;
            for (int k = 0; k < 12; k++)
                s += Wc[r][k] * MP[k][q];
            A[3 * r + q] = (r == q) + s;
        }
    }
    if (frame_solve3(A, b, s3))
        return 1;
    /* a = y - d_inv N^T s3 = y - d_inv Phi_e^T S, so Phi_e a = Phi_e y - M_e S */
    double S[12], ua[12], Na[3], Q[12];
    for (int k = 0; k < 12; k++)
        S[k] = s3[0] * P[0][k] + s3[1] * P[1][k] + s3[2] * P[2][k];
    for (int k = 0; k < 12; k++)
        ua[k] = uy[k] - row12(M + 12 * k, S);
    for (int r = 0; r < 3; r++)
        Na[r] = m[r] * row12(P[r], ua);
    for (int k = 0; k < 12; k++)
        Q[k] = Na[0] * P[0][k] + Na[1] * P[1][k] + Na[2] * P[2][k];
    /* pass 3: the update, the balance, dissipation, energy and the midpoint */
    double dissipated = 0.0, energy = 0.0, mid[3] = {0};
    for (int i = 0; i < n; i++) {
        double phis = 0.0, phiq = 0.0;
        for (int k = 0; k < 12; k++) {
            const double pk = phi[12 * (size_t)i + k];
            phis += S[k] * pk;
            phiq += Q[k] * pk;
        }
        const double ai = a[i] - phis * d_inv[i];
        const double vi = v[i] + (gamma * h) * ai;
        const double di = d[i] + (beta * h * h) * ai;
        if (damped) {
            const double mv = 0.5 * (eta_d[i] + vi);
            dissipated += mv * (c[i] * mv);
        }
        const double mass = ai + phiq;
        balance_new[i] = am * mass - (af / cf) * (balance[i] + ca * mass);
        energy += vi * vi + di * (omega2[i] * di);
        for (int r = 0; r < 3; r++)
            mid[r] += cp[(size_t)r * n + i] * di;
        d[i] = di;
        v[i] = vi;
        a[i] = ai;
    }
    /* the trolley point from Phi_e against the new eta, eta_d, eta_dd */
    double un[12], uvn[12];
    for (int k = 0; k < 12; k++) {
        un[k] = ud[k] + (beta * h * h) * ua[k];
        uvn[k] = uv[k] + (gamma * h) * ua[k];
    }
    for (int r = 0; r < 3; r++) {
        const double s_ = row12(P[r], un), slope = row12(P[3 + r], un), curv = row12(P[6 + r], un);
        point[r] = s_;
        point[3 + r] = row12(P[r], uvn) + xd * slope;
        point[6 + r] = row12(P[r], ua) + 2 * xd * row12(P[3 + r], uvn) + xd * xd * curv;
        point[9 + r] = slope;
        point[12 + r] = curv;
        point[17 + r] = mid[r];
    }
    point[15] = h * dissipated;
    point[16] = 0.5 * energy;
    if (R != NULL) {                             /* the truncated modes' response to the total load */
        double ft[3], Gft[3];
        for (int r = 0; r < 3; r++)
            ft[r] = f_eff[r] - (K != NULL ? K[3 * r] * point[0] + K[3 * r + 1] * point[1] + K[3 * r + 2] * point[2]
                                          : 0.0);
        for (int r = 0; r < 9; r++) {
            const double add = resp[r][0] * ft[0] + resp[r][1] * ft[1] + resp[r][2] * ft[2];
            if (r < 3)
                Gft[r] = add;
            point[r < 3 ? r : r < 6 ? 9 + r - 3 : 12 + r - 6] += add;
        }
        point[16] += 0.5 * (ft[0] * Gft[0] + ft[1] * Gft[1] + ft[2] * Gft[2]);
        double RmP[4][3];
        for (int r = 0; r < 4; r++)
            for (int q = 0; q < 3; q++)
                RmP[r][q] = row12(Rm + 12 * r, P[q]);
        for (int r = 0; r < 3; r++)
            point[17 + r] += RmP[r][0] * ft[0] + RmP[r][1] * ft[1] + RmP[r][2] * ft[2];
        for (int r = 0; r < 3; r++)
            point[20 + r] = ft[r];
        point[23] = RmP[3][0] * ft[0] + RmP[3][1] * ft[1] + RmP[3][2] * ft[2];
    }
    return 0;
}
