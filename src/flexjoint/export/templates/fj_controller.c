/* fj_controller.c: see fj_controller.h.
 * $made
 */
#include <math.h>
#include "fj_controller.h"

$tables
/* $gravity_origin */
$gravity_source
static int fj_finite(const double *x, int count)
{
    int i;
    for (i = 0; i < count; ++i) {
        if (!isfinite(x[i])) {
            return 0;
        }
    }
    return 1;
}

$clip
static void fj_zero(double u_m[FJ_N])
{
    int i;
    for (i = 0; i < FJ_N; ++i) {
        u_m[i] = 0.0;
    }
}

/* s = A x, summed from the first column (the order flexjoint's Python controller uses) */
static void fj_product(int rows, int cols, const double *A, const double *x, double *s)
{
    int i, j;
    for (i = 0; i < rows; ++i) {
        double acc = 0.0;
        for (j = 0; j < cols; ++j) {
            acc += A[i * cols + j] * x[j];
        }
        s[i] = acc;
    }
}

/* u_m = u_ref + G (y - y_ref): G y + u0 in its well-conditioned error form */
static void fj_law(const fj_controller *c, const double theta_m[FJ_N], const double dtheta_m[FJ_N],
                   const double tau[FJ_N], const double dtau[FJ_N], double u_m[FJ_N])
{
    double e[4 * FJ_N];
    int i, j;
    for (j = 0; j < FJ_N; ++j) {
        e[j] = (theta_m[j] - c->theta_m_q[j]) - c->theta_m_g[j];
        e[FJ_N + j] = dtheta_m[j] - c->dtheta_m_ref[j];
        e[2 * FJ_N + j] = tau[j] - c->tau_ref[j];
        e[3 * FJ_N + j] = dtau[j] - c->dtau_ref[j];
    }
    for (i = 0; i < FJ_N; ++i) {
        double s = 0.0;
        for (j = 0; j < 4 * FJ_N; ++j) {
            s += fj_G[i][j] * e[j];
        }
        u_m[i] = s + c->u_ref[i];
    }
}

static int fj_inputs_finite(const double theta_m[FJ_N], const double dtheta_m[FJ_N], const double tau[FJ_N],
                            const double dtau[FJ_N])
{
    return fj_finite(theta_m, FJ_N) && fj_finite(dtheta_m, FJ_N) && fj_finite(tau, FJ_N) && fj_finite(dtau, FJ_N);
}

void fj_gravity_torque(const double q[FJ_N], double g[FJ_N])
{
    fj_gravity(q, g);
}

void fj_init(fj_controller *c)
{
    double zero[FJ_N];
    int i;
    for (i = 0; i < FJ_N; ++i) {
        zero[i] = 0.0;
    }
    (void)fj_set_reference(c, zero);
}

int fj_set_reference(fj_controller *c, const double q_d[FJ_N])
{
    double x[2 * FJ_N];  /* [q_d; g(q_d)] */
    double u0[FJ_N], corr[FJ_N], th_q[FJ_N], th_g[FJ_N], u_ref[FJ_N];
    int i;
    if (!fj_finite(q_d, FJ_N)) {
        return FJ_ERROR_NONFINITE;
    }
    for (i = 0; i < FJ_N; ++i) {
        x[i] = q_d[i];
    }
    fj_gravity(q_d, x + FJ_N);
    if (!fj_finite(x + FJ_N, FJ_N)) {
        return FJ_ERROR_NONFINITE;
    }
    fj_product(FJ_N, 2 * FJ_N, &fj_R_u[0][0], x, u0);
    fj_product(FJ_N, FJ_N, &fj_K_inv[0][0], x + FJ_N, corr);
    fj_product(FJ_N, FJ_N, &fj_T_inv[0][0], x, th_q);
    fj_product(FJ_N, FJ_N, &fj_T_inv_K_inv[0][0], x + FJ_N, th_g);
    for (i = 0; i < FJ_N; ++i) {  /* u_ref = T^T g(q_d) */
        int j;
        double s = 0.0;
        for (j = 0; j < FJ_N; ++j) {
            s += fj_T[j][i] * x[FJ_N + j];
        }
        u_ref[i] = s;
    }
    for (i = 0; i < FJ_N; ++i) {
        c->q_d[i] = x[i];
        c->theta_d[i] = x[i] + corr[i];  /* eq. 39 */
        c->u0[i] = u0[i];
        c->theta_m_q[i] = th_q[i];
        c->theta_m_g[i] = th_g[i];
        c->dtheta_m_ref[i] = 0.0;
        c->tau_ref[i] = x[FJ_N + i];
        c->dtau_ref[i] = 0.0;
        c->u_ref[i] = u_ref[i];
        c->u_friction[i] = 0.0;
    }
    return FJ_OK;
}

int fj_set_reference_state(fj_controller *c, const double q_d[FJ_N], const double theta_d[FJ_N],
                           const double dtheta_d[FJ_N], const double ddtheta_d[FJ_N],
                           const double tau_d[FJ_N], const double dtau_d[FJ_N])
{
    const double *parts[5];
    double u0[FJ_N], th_q[FJ_N], dth[FJ_N], jdd[FJ_N], ddt[FJ_N], w[FJ_N], u_ref[FJ_N];
    int i, j, b;
    parts[0] = theta_d;
    parts[1] = dtheta_d;
    parts[2] = ddtheta_d;
    parts[3] = tau_d;
    parts[4] = dtau_d;
    if (!fj_finite(q_d, FJ_N)) {
        return FJ_ERROR_NONFINITE;
    }
    for (b = 0; b < 5; ++b) {
        if (!fj_finite(parts[b], FJ_N)) {
            return FJ_ERROR_NONFINITE;
        }
    }
    for (i = 0; i < FJ_N; ++i) {
        double s = 0.0;
        for (b = 0; b < 5; ++b) {
            for (j = 0; j < FJ_N; ++j) {
                s += fj_S[i][b * FJ_N + j] * parts[b][j];
            }
        }
        u0[i] = s;
    }
    /* on the reference state (eq. 22, 23): u = J theta_d'' + tau_d + D K^-1 dtau_d, u_m = T^T u */
    fj_product(FJ_N, FJ_N, &fj_T_inv[0][0], theta_d, th_q);
    fj_product(FJ_N, FJ_N, &fj_T_inv[0][0], dtheta_d, dth);
    fj_product(FJ_N, FJ_N, &fj_J[0][0], ddtheta_d, jdd);
    fj_product(FJ_N, FJ_N, &fj_D_K_inv[0][0], dtau_d, ddt);
    for (i = 0; i < FJ_N; ++i) {
        w[i] = (jdd[i] + tau_d[i]) + ddt[i];
    }
    for (i = 0; i < FJ_N; ++i) {
        double s = 0.0;
        for (j = 0; j < FJ_N; ++j) {
            s += fj_T[j][i] * w[j];
        }
        u_ref[i] = s;
    }
    for (i = 0; i < FJ_N; ++i) {
        c->q_d[i] = q_d[i];
        c->theta_d[i] = theta_d[i];
        c->u0[i] = u0[i];
        c->theta_m_q[i] = th_q[i];
        c->theta_m_g[i] = 0.0;
        c->dtheta_m_ref[i] = dth[i];
        c->tau_ref[i] = tau_d[i];
        c->dtau_ref[i] = dtau_d[i];
        c->u_ref[i] = u_ref[i];
        c->u_friction[i] = 0.0;
    }
    return FJ_OK;
}

int fj_motor_command(const fj_controller *c, const double theta_m[FJ_N], const double dtheta_m[FJ_N],
                     const double tau[FJ_N], const double dtau[FJ_N], double u_m[FJ_N])
{
    if (!fj_inputs_finite(theta_m, dtheta_m, tau, dtau)) {
        fj_zero(u_m);
        return FJ_ERROR_NONFINITE;
    }
    fj_law(c, theta_m, dtheta_m, tau, dtau, u_m);
    fj_clip(u_m);
    return FJ_OK;
}

void fj_observer_init(fj_observer *o)
{
    int i;
    for (i = 0; i < FJ_N; ++i) {
        o->p0[i] = 0.0;
        o->integral[i] = 0.0;
        o->r[i] = 0.0;
    }
    o->started = 0;
}

int fj_observer_command(fj_observer *o, const fj_controller *c, const double theta_m[FJ_N],
                        const double dtheta_m[FJ_N], const double tau[FJ_N], const double dtau[FJ_N],
                        double u_m[FJ_N])
{
    int i, j;
    if (!fj_inputs_finite(theta_m, dtheta_m, tau, dtau)) {
        fj_zero(u_m);
        return FJ_ERROR_NONFINITE;
    }
    fj_law(c, theta_m, dtheta_m, tau, dtau, u_m);
    if (!o->started) {
        for (i = 0; i < FJ_N; ++i) {
            o->p0[i] = fj_motor_inertia[i] * dtheta_m[i];
        }
        o->started = 1;
    }
    for (i = 0; i < FJ_N; ++i) {
        o->r[i] = fj_observer_gain * (fj_motor_inertia[i] * dtheta_m[i] - o->p0[i] - o->integral[i]);
        u_m[i] -= o->r[i];
    }
    fj_clip(u_m);
    for (i = 0; i < FJ_N; ++i) {
        double s = 0.0;
        for (j = 0; j < FJ_N; ++j) {
            s += fj_joint_torque_model[i][j] * tau[j];
        }
        for (j = 0; j < FJ_N; ++j) {
            s += fj_joint_torque_model[i][FJ_N + j] * dtau[j];
        }
        o->integral[i] += (u_m[i] - s + o->r[i] - c->u_friction[i]) * fj_period;
    }
    return FJ_OK;
}
$collision_source