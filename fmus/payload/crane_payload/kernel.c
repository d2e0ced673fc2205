/* One classical RK4 step of the trolley-payload state compiled: integrator.rk4 with
 * dynamics.derivatives in the same order of operations. dynamics.py is the reference;
 * tests/test_kernels.py holds the two states equal bit for bit over a run.
 *
 *   p      [m_T, m_p, l_p, k, g, x_min, x_max, k_b, c_b]
 *   y      the 10-entry state x, theta, phi, delta, their rates, drive work, buffer work
 *   force  [value, omega]: the drive force is value (omega = 0) or value sin(omega t) [N]
 *   girder [a0_u, a0_v, a0_w, slope_u, slope_v, slope_w], held over the step
 *   mode   the contact mode held over the step: the end buffer pushing (+1 upper, -1 lower,
 *          0 free), plus SLACK while the cable is slack (dynamics.contact_mode)
 * payload_rk4 writes the state after h [s] from t [s] into out (10); the functions after it
 * compute other parts of the unit the same way (their comments name the Python they mirror).
 */
#include <math.h>

#include "kernel.h"

#define SLACK 4

/* dynamics.buffer_side: the end buffer pushing in a contact mode (+1, -1 or 0) */
int payload_buffer_side(int mode)
{
    return mode > 1 ? mode - SLACK : mode;
}

static double buffer_force(const double *p, double x, double xd, int mode)
{
    mode = payload_buffer_side(mode);
    if (mode > 0)
        return -p[7] * (x - p[6]) - p[8] * xd;
    if (mode < 0)
        return -p[7] * (x - p[5]) - p[8] * xd;
    return 0.0;
}

static int buffer_mode(const double *p, double x, double xd)
{
    if (x > p[6] && p[7] * (x - p[6]) + p[8] * xd > 0.0)
        return 1;
    if (x < p[5] && p[7] * (x - p[5]) + p[8] * xd < 0.0)
        return -1;
    return 0;
}

/* dynamics.contact_mode: the buffer mode, plus SLACK while the cable is slack */
static int contact_mode(const double *p, const double *y)
{
    return buffer_mode(p, y[0], y[4]) + (y[3] <= 0.0 ? SLACK : 0);
}

int payload_contact_mode(const double *p, const double *y)
{
    return contact_mode(p, y);
}

static void derivatives(const double *p, const double *y, double f_drive, const double *girder, int mode,
                        double *out)
{
    const double m_T = p[0], m_p = p[1], l_p = p[2], k = p[3], g = p[4];
    const double x = y[0], th = y[1], ph = y[2], de = y[3], xd = y[4], thd = y[5], phd = y[6], ded = y[7];
    const double st = sin(th), ct = cos(th), sp = sin(ph), cp = cos(ph);
    const double length = l_p + de;
    const double tx = 1.0 + girder[3], ty = girder[4], tz = girder[5];
    const double ax = girder[0], ay = girder[1] + g, az = girder[2];
    const double ex = st * cp, ey = -ct * cp, ez = -sp;
    const double etx = ct * cp, ety = st * cp;
    const double epx = -st * sp, epy = ct * sp, epz = -cp;
    const double fb = buffer_force(p, x, xd, mode);
    const double kd = mode > 1 ? 0.0 : k * de;          /* a slack cable pulls nothing */
    const double xdd = ((f_drive + fb + kd * (ex * tx + ey * ty + ez * tz) - m_T * (ax * tx + ay * ty + az * tz))
                        / (m_T * (tx * tx + ty * ty + tz * tz)));
    const double w_tt = thd * thd, w_tp = 2.0 * thd * phd, w_pp = phd * phd;
    const double px = xdd * tx + ax + 2.0 * ded * (thd * etx + phd * epx)
                      + length * (-w_tt * st * cp - w_tp * ct * sp - w_pp * ex);
    const double py = xdd * ty + ay + 2.0 * ded * (thd * ety + phd * epy)
                      + length * (w_tt * ct * cp - w_tp * st * sp - w_pp * ey);
    const double pz = xdd * tz + az + 2.0 * ded * phd * epz - length * w_pp * ez;
    out[0] = xd;
    out[1] = thd;
    out[2] = phd;
    out[3] = ded;
    out[4] = xdd;
    out[5] = -(px * etx + py * ety) / (length * cp * cp);
    out[6] = -(px * epx + py * epy + pz * epz) / length;
    out[7] = -(px * ex + py * ey + pz * ez) - kd / m_p;
    out[8] = f_drive * xd;
    out[9] = fb * xd;
}

static double drive(const double *force, double t)
{
    return force[1] == 0.0 ? force[0] : force[0] * sin(force[1] * t);
}

void payload_rk4(const double *p, const double *y, double t, double h, const double *force, const double *girder,
                 int mode, double *out)
{
    double k1[10], k2[10], k3[10], k4[10], w[10];
    derivatives(p, y, drive(force, t), girder, mode, k1);
    for (int i = 0; i < 10; i++)
        w[i] = y[i] + 0.5 * h * k1[i];
    derivatives(p, w, drive(force, t + 0.5 * h), girder, mode, k2);
    for (int i = 0; i < 10; i++)
        w[i] = y[i] + 0.5 * h * k2[i];
    derivatives(p, w, drive(force, t + 0.5 * h), girder, mode, k3);
    for (int i = 0; i < 10; i++)
        w[i] = y[i] + h * k3[i];
    derivatives(p, w, drive(force, t + h), girder, mode, k4);
    const double c = h / 6.0;
    for (int i = 0; i < 10; i++)
        out[i] = y[i] + c * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
}


/* integrator.advance over one piece [a, b] of a step in n equal RK4 steps while both end
 * buffers stay free and the cable taut (integrator._contact_step in mode 0). Writes the state at
 * b into out and returns 0, or returns 1 as soon as a buffer would push or the cable slacken
 * (out is then not usable). */
int payload_free_steps(const double *p, const double *y, double a, double b, int n, const double *force,
                       const double *girder, double *out)
{
    double w[10];
    for (int i = 0; i < 10; i++)
        out[i] = y[i];
    for (int i = 0; i < n; i++) {
        double t = a + (b - a) * i / n;
        const double end = t + (b - a) / n;
        if (contact_mode(p, out) != 0)
            return 1;
        while (end - t > 1e-12 * fmax(1.0, fabs(end))) {
            const double step = end - t;
            payload_rk4(p, out, t, step, force, girder, 0, w);
            if (contact_mode(p, w) != 0)
                return 1;
            for (int j = 0; j < 10; j++)
                out[j] = w[j];
            t += step;
        }
    }
    return 0;
}

/* dynamics.reanchor: the state y measured from the girder point (s1, v1) instead of (s0, v0),
 * the payload unmoved, the trolley's speed along x kept. old and new are
 * [s_u, s_v, s_w, sd_u, sd_v, sd_w]. */
void payload_reanchor(const double *p, const double *y, const double *old, const double *new_, double *out)
{
    const double th = y[1], ph = y[2], de = y[3], thd = y[5], phd = y[6], ded = y[7];
    double st = sin(th), ct = cos(th), sp = sin(ph), cp = cos(ph);
    double length = p[2] + de;
    const double e[3] = {st * cp, -ct * cp, -sp};
    const double e_t[3] = {ct * cp, st * cp, 0.0};
    const double e_p[3] = {-st * sp, ct * sp, -cp};
    double d[3], dd[3];
    for (int i = 0; i < 3; i++) {
        d[i] = length * e[i] + old[i] - new_[i];
        dd[i] = ded * e[i] + length * (thd * e_t[i] + phd * e_p[i]) + (i ? old[3 + i] - new_[3 + i] : 0.0);
    }
    length = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    const double u[3] = {d[0] / length, d[1] / length, d[2] / length};
    const double ph1 = asin(fmax(-1.0, fmin(1.0, -u[2])));
    const double th1 = atan2(u[0], -u[1]);
    st = sin(th1), ct = cos(th1), sp = sin(ph1), cp = cos(ph1);
    const double f_t[3] = {ct * cp, st * cp, 0.0};
    const double f_p[3] = {-st * sp, ct * sp, -cp};
    for (int i = 0; i < 10; i++)
        out[i] = y[i];
    out[1] = th1;
    out[2] = ph1;
    out[3] = length - p[2];
    out[4] = y[4] + old[3] - new_[3];
    out[5] = (f_t[0] * dd[0] + f_t[1] * dd[1]) / (length * cp * cp);
    out[6] = (f_p[0] * dd[0] + f_p[1] * dd[1] + f_p[2] * dd[2]) / length;
    out[7] = u[0] * dd[0] + u[1] * dd[1] + u[2] * dd[2];
}

/* TrolleyPayload.observables: at the state y with the drive force f_drive, the held girder
 * motion girder (a0, slope) and the anchor (s, sd) = point[0:6], the height H_F and the
 * energy datum (y_T, y_p) of the first configuration, writes out (16):
 *   xdd_T, load (3), cable stiffness K_yy, K_yz, K_zz, cable force (3), tension,
 *   buffer force, payload position (3), energy. */
void payload_observables(const double *p, const double *y, double f_drive, const double *girder, const double *point,
                         double height, const double *datum, double *out)
{
    const double m_T = p[0], m_p = p[1], l_p = p[2], k = p[3], g = p[4];
    double d[10];
    const int mode = contact_mode(p, y);
    derivatives(p, y, f_drive, girder, mode, d);
    const double xdd = d[4];
    const double th = y[1], ph = y[2], de = y[3], xd = y[4], thd = y[5], phd = y[6], ded = y[7];
    const double st = sin(th), ct = cos(th), sp = sin(ph), cp = cos(ph);
    const double kd = de > 0.0 ? k * de : 0.0, stretch = de > 0.0 ? de : 0.0;
    const double fc[3] = {kd * st * cp, -kd * ct * cp, -kd * sp};
    const double e_y = -ct * cp, e_z = -sp;
    const double axial = de > 0.0 ? k : 0.0, geometric = de > 0.0 ? k * de / (l_p + de) : 0.0;
    const double dk = axial - geometric;
    const double length = l_p + de;
    const double ex = st * cp, ey = -ct * cp, ez = -sp;
    const double *s = point, *sd = point + 3;
    const double r_t[3] = {y[0] + s[0], height + s[1], s[2]};
    const double v_t[3] = {xd + sd[0], sd[1], sd[2]};
    const double r_p[3] = {r_t[0] + length * ex, r_t[1] + length * ey, r_t[2] + length * ez};
    const double v_p[3] = {v_t[0] + ded * ex + length * (thd * ct * cp - phd * st * sp),
                           v_t[1] + ded * ey + length * (thd * st * cp + phd * ct * sp),
                           v_t[2] + ded * ez - length * phd * cp};
    const double kinetic = 0.5 * (m_T * (v_t[0] * v_t[0] + v_t[1] * v_t[1] + v_t[2] * v_t[2])
                                  + m_p * (v_p[0] * v_p[0] + v_p[1] * v_p[1] + v_p[2] * v_p[2]));
    const double potential = g * (m_T * (r_t[1] - datum[0]) + m_p * (r_p[1] - datum[1]));
    out[0] = xdd;
    out[1] = fc[0] - m_T * (xdd * (1.0 + girder[3]) + girder[0]);
    out[2] = fc[1];
    out[3] = fc[2];
    out[4] = geometric + dk * e_y * e_y;
    out[5] = dk * e_y * e_z;
    out[6] = geometric + dk * e_z * e_z;
    out[7] = fc[0];
    out[8] = fc[1];
    out[9] = fc[2];
    out[10] = kd;
    out[11] = buffer_force(p, y[0], y[4], mode);
    out[12] = r_p[0];
    out[13] = r_p[1];
    out[14] = r_p[2];
    out[15] = kinetic + potential + 0.5 * k * (stretch * stretch);
}
