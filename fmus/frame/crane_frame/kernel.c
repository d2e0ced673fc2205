/* The frame's communication step compiled: MovingMassIntegrator.step of newmark.py with the
 * point shapes of FrameModel.shapes and the trolley point of FrameModel._point. newmark.py is
 * the reference; tests/test_kernels.py holds the two within 2e-11 of each quantity's range (summation order).
 *
 * The point shapes are N = P(xi) Phi_e, with Phi_e the modal rows of the girder element's
 * twelve DOFs and P the element's point interpolation (9 x 12: N, N', N'' for u, v, w). Every
 * product with N is taken through Phi_e, so the step costs O(12 n) per pass over the modes and
 * the 6 x 6 Woodbury matrix comes from M_e = Phi_e diag(d_inv) Phi_e^T over each band's modes
 * (2 x 12 x 12, per element and step size, computed once by the caller). The modes come in two
 * bands, [0, high) and [high, n), each with its generalized-alpha parameters (newmark.py takes
 * them per mode: the same). Arrays are C-ordered doubles; n modes.
 *
 *   phi     (n, 12)  Phi_e transposed   poly  (4, 108) coefficients P_k, P = sum_k xi^k P_k
 *   M       (2, 12, 12) M_e per band    cp    (3, n) modal rows of the midpoint displacement
 *   R, Rm   the reduced frame's residual flexibility on the element's DOFs (12 x 12) and from
 *           them to the midpoint's u, v, w, v'' (4 x 12) (reduction.py); NULL: every mode kept
 *   coef    [m_T, alpha_m, alpha_f, beta, gamma (band 0), the same (band 1), damped, xi, h, xd, xdd, high]
 *   f       (3)      total load at the trolley point [N]
 *   K, ref  (3, 3), (3) the load's stiffness and the displacement it holds at (K NULL: none)
 *   omega2, c, d_inv (n) Omega^2, modal damping, 1 / diagonal of the effective matrix at h
 *   x, balance       the state: (3, n) eta, eta_d, eta_dd and the generalized-alpha balance (n)
 * Written: x_new (3, n), balance_new (n) and point (24): s, sd, a0, slope, curvature (3 each),
 * the energy dissipated over the step, the new state's energy, the midpoint displacement (3)
 * and, for the reduced frame, the total load (3) and the midpoint curvature of the truncated
 * modes' static response.
 * Returns 0, or 1 when the 6 x 6 (or the reduced frame's 3 x 3) system is singular.
 */
#include <math.h>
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

/* x of the 6 x 6 system a x = b (row-major; a and b are overwritten) by Gaussian elimination
 * with partial pivoting; 0, or 1 when singular */
static int solve6(double *a, double *b, double *x)
{
    for (int c = 0; c < 6; c++) {
        int p = c;
        for (int r = c + 1; r < 6; r++)
            if (fabs(a[6 * r + c]) > fabs(a[6 * p + c]))
                p = r;
        if (a[6 * p + c] == 0.0)
            return 1;
        if (p != c) {
            for (int k = 0; k < 6; k++) {
                const double t = a[6 * c + k];
                a[6 * c + k] = a[6 * p + k], a[6 * p + k] = t;
            }
            const double t = b[c];
            b[c] = b[p], b[p] = t;
        }
        for (int r = c + 1; r < 6; r++) {
            const double q = a[6 * r + c] / a[6 * c + c];
            for (int k = c; k < 6; k++)
                a[6 * r + k] -= q * a[6 * c + k];
            b[r] -= q * b[c];
        }
    }
    for (int r = 5; r >= 0; r--) {
        double t = b[r];
        for (int k = r + 1; k < 6; k++)
            t -= a[6 * r + k] * x[k];
        x[r] = t / a[6 * r + r];
    }
    return 0;
}

int frame_step(int n, const double *phi, const double *poly, const double *M, const double *cp, const double *R,
               const double *Rm, const double *coef, const double *f_in, const double *K, const double *ref,
               const double *omega2, const double *c, const double *d_inv, const double *x, const double *balance,
               double *x_new, double *balance_new, double *point)
{
    const double m_T = coef[0];
    const double am[2] = {coef[1], coef[5]}, af[2] = {coef[2], coef[6]}, beta[2] = {coef[3], coef[7]},
                 gamma[2] = {coef[4], coef[8]};
    const int damped = coef[9] != 0.0;
    const double xi = coef[10], h = coef[11], xd = coef[12], xdd = coef[13];
    const int high = (int)coef[14];
    const double ca[2] = {1.0 - am[0], 1.0 - am[1]}, cf[2] = {1.0 - af[0], 1.0 - af[1]};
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
        const int g = i >= high;
        const double di = eta[i] + h * eta_d[i] + (h * h * (0.5 - beta[g])) * eta_dd[i];
        const double vi = eta_d[i] + (h * (1.0 - gamma[g])) * eta_dd[i];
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
        G[k] = (f[0] - pt[0]) * P[0][k] + (f[1] - pt[1]) * P[1][k] + (f[2] - pt[2]) * P[2][k];
    /* pass 2: right-hand side, y = rhs d_inv (kept in a), Phi_e y per band */
    double uy[2][12] = {{0}};
    for (int i = 0; i < n; i++) {
        const int g = i >= high;
        double rhs = 0.0;
        for (int k = 0; k < 12; k++)
            rhs += G[k] * phi[12 * (size_t)i + k];
        const double yi = (cf[g] * rhs - cf[g] * (c[i] * v[i] + omega2[i] * d[i]) - balance[i]) * d_inv[i];
        a[i] = yi;
        for (int k = 0; k < 12; k++)
            uy[g][k] += phi[12 * (size_t)i + k] * yi;
    }
    /* the girder point's terms in eta_dd: mu = m N a (weighted by 1 - alpha_m in each mode's
     * equation) and phi = W_f a, W_f = Wf_g Phi_e over band g (moving mass and K_L, by 1 - alpha_f);
     * a = y - d_inv Phi_e^T S_g, S_g = P0^T (ca_g mu + cf_g phi): the 6 x 6 system for (mu, phi) */
    double Wf[2][3][12];
    for (int g = 0; g < 2; g++) {
        const double kb = beta[g] * h * h;
        for (int r = 0; r < 3; r++)
            for (int k = 0; k < 12; k++) {
                double w = gamma[g] * h * 2 * xd * m[r] * P[3 + r][k] + kb * m[r] * (xd * xd * P[6 + r][k] + xdd * P[3 + r][k]);
                if (K != NULL)
                    w += kb * (K[3 * r] * P[0][k] + K[3 * r + 1] * P[1][k] + K[3 * r + 2] * P[2][k]);
                Wf[g][r][k] = w;
            }
    }
    double A[36] = {0}, b[6] = {0}, z[6];
    for (int g = 0; g < 2; g++) {
        const double *Mg = M + 144 * g;
        double MP[12][3];
        for (int k = 0; k < 12; k++)
            for (int q = 0; q < 3; q++)
                MP[k][q] = row12(Mg + 12 * k, P[q]);
        for (int r = 0; r < 3; r++) {
            b[r] += m[r] * row12(P[r], uy[g]);
            b[3 + r] += row12(Wf[g][r], uy[g]);
            for (int q = 0; q < 3; q++) {
                double pm = 0.0, wm = 0.0;         /* P0 M_g P0^T and Wf_g M_g P0^T */
                for (int k = 0; k < 12; k++) {
                    pm += P[r][k] * MP[k][q];
                    wm += Wf[g][r][k] * MP[k][q];
                }
                A[6 * r + q] += ca[g] * m[r] * pm;
                A[6 * r + 3 + q] += cf[g] * m[r] * pm;
                A[6 * (3 + r) + q] += ca[g] * wm;
                A[6 * (3 + r) + 3 + q] += cf[g] * wm;
            }
        }
    }
    for (int r = 0; r < 6; r++)
        A[7 * r] += 1.0;
    if (solve6(A, b, z))
        return 1;
    /* Phi_e a = Phi_e y - M_g S_g per band */
    double S[2][12], ua[2][12], uat[12], Na[3], Q[12];
    for (int g = 0; g < 2; g++)
        for (int k = 0; k < 12; k++) {
            S[g][k] = 0.0;
            for (int r = 0; r < 3; r++)
                S[g][k] += P[r][k] * (ca[g] * z[r] + cf[g] * z[3 + r]);
        }
    for (int g = 0; g < 2; g++)
        for (int k = 0; k < 12; k++)
            ua[g][k] = uy[g][k] - row12(M + 144 * g + 12 * k, S[g]);
    for (int k = 0; k < 12; k++)
        uat[k] = ua[0][k] + ua[1][k];
    for (int r = 0; r < 3; r++)
        Na[r] = m[r] * row12(P[r], uat);
    for (int k = 0; k < 12; k++)
        Q[k] = Na[0] * P[0][k] + Na[1] * P[1][k] + Na[2] * P[2][k];
    /* pass 3: the update, the balance, dissipation, energy and the midpoint */
    double dissipated = 0.0, energy = 0.0, mid[3] = {0};
    for (int i = 0; i < n; i++) {
        const int g = i >= high;
        double phis = 0.0, phiq = 0.0;
        for (int k = 0; k < 12; k++) {
            const double pk = phi[12 * (size_t)i + k];
            phis += S[g][k] * pk;
            phiq += Q[k] * pk;
        }
        const double ai = a[i] - phis * d_inv[i];
        const double vi = v[i] + (gamma[g] * h) * ai;
        const double di = d[i] + (beta[g] * h * h) * ai;
        if (damped) {
            const double mv = 0.5 * (eta_d[i] + vi);
            dissipated += mv * (c[i] * mv);
        }
        const double mass = ai + phiq;
        balance_new[i] = am[g] * mass - (af[g] / cf[g]) * (balance[i] + ca[g] * mass);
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
        un[k] = ud[k] + (beta[0] * h * h) * ua[0][k] + (beta[1] * h * h) * ua[1][k];
        uvn[k] = uv[k] + (gamma[0] * h) * ua[0][k] + (gamma[1] * h) * ua[1][k];
    }
    for (int r = 0; r < 3; r++) {
        const double s_ = row12(P[r], un), slope = row12(P[3 + r], un), curv = row12(P[6 + r], un);
        point[r] = s_;
        point[3 + r] = row12(P[r], uvn) + xd * slope;
        point[6 + r] = row12(P[r], uat) + 2 * xd * row12(P[3 + r], uvn) + xd * xd * curv;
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
