
/* The feed-forward (see fj_controller.h). $feedforward_made */
$feedforward_tables
/* $inverse_dynamics_origin */
$inverse_dynamics_source
static int fj_feedforward_finite(const double q_d[FJ_N], const double dq_d[FJ_N], const double ddq_d[FJ_N],
                                 const double dddq_d[FJ_N])
{
    return fj_finite(q_d, FJ_N) && fj_finite(dq_d, FJ_N) && fj_finite(ddq_d, FJ_N) && fj_finite(dddq_d, FJ_N);
}

int fj_feedforward_start(fj_feedforward *f, const double q_d[FJ_N], const double dq_d[FJ_N],
                         const double ddq_d[FJ_N], const double dddq_d[FJ_N])
{
    double F[FJ_N], dF[FJ_N], ldf[FJ_N];
    int i;
    if (!fj_feedforward_finite(q_d, dq_d, ddq_d, dddq_d)) {
        return FJ_ERROR_NONFINITE;
    }
    fj_inverse_dynamics(q_d, dq_d, ddq_d, dddq_d, F, dF);
    fj_product(FJ_N, FJ_N, &fj_D_K_inv[0][0], dF, ldf);
    for (i = 0; i < FJ_N; ++i) {  /* the consistent start: tau + D K^-1 dtau = F with dtau = dF */
        ldf[i] = F[i] - ldf[i];
    }
    if (!fj_finite(F, FJ_N) || !fj_finite(ldf, FJ_N)) {
        return FJ_ERROR_NONFINITE;
    }
    for (i = 0; i < FJ_N; ++i) {
        f->tau[i] = ldf[i];
        f->F[i] = F[i];
    }
    f->started = 1;
    f->fresh = 1;
    f->friction = 1;
    return FJ_OK;
}

int fj_feedforward_step(fj_feedforward *f, fj_controller *c, const double q_d[FJ_N], const double dq_d[FJ_N],
                        const double ddq_d[FJ_N], const double dddq_d[FJ_N])
{
    double F[FJ_N], dF[FJ_N], tau[FJ_N], slope[FJ_N], a[FJ_N], b[FJ_N], e[FJ_N];
    double dtau[FJ_N], ddtau[FJ_N], theta[FJ_N], dtheta[FJ_N], ddtheta[FJ_N];
    fj_controller next;
    int i, rc;
    if (!f->started) {
        return FJ_ERROR_ORDER;
    }
    if (!fj_feedforward_finite(q_d, dq_d, ddq_d, dddq_d)) {
        return FJ_ERROR_NONFINITE;
    }
    fj_inverse_dynamics(q_d, dq_d, ddq_d, dddq_d, F, dF);
    if (f->fresh) {
        for (i = 0; i < FJ_N; ++i) {
            tau[i] = f->tau[i];
        }
    } else {  /* tau + D K^-1 dtau = F over the period, F linear between the samples: exact */
        for (i = 0; i < FJ_N; ++i) {
            slope[i] = (F[i] - f->F[i]) / fj_period;
        }
        fj_product(FJ_N, FJ_N, &fj_ff_Phi[0][0], f->tau, a);
        fj_product(FJ_N, FJ_N, &fj_ff_G0[0][0], f->F, b);
        fj_product(FJ_N, FJ_N, &fj_ff_G1[0][0], slope, e);
        for (i = 0; i < FJ_N; ++i) {
            tau[i] = (a[i] + b[i]) + e[i];
        }
    }
    for (i = 0; i < FJ_N; ++i) {
        e[i] = F[i] - tau[i];
    }
    fj_product(FJ_N, FJ_N, &fj_ff_L_inv[0][0], e, dtau);  /* dtau = (D K^-1)^-1 (F - tau) */
    for (i = 0; i < FJ_N; ++i) {
        e[i] = dF[i] - dtau[i];
    }
    fj_product(FJ_N, FJ_N, &fj_ff_L_inv[0][0], e, ddtau);  /* ddtau = (D K^-1)^-1 (dF - dtau) */
    fj_product(FJ_N, FJ_N, &fj_K_inv[0][0], tau, a);
    fj_product(FJ_N, FJ_N, &fj_K_inv[0][0], dtau, b);
    fj_product(FJ_N, FJ_N, &fj_K_inv[0][0], ddtau, e);
    for (i = 0; i < FJ_N; ++i) {  /* theta = q + K^-1 tau and its two derivatives */
        theta[i] = q_d[i] + a[i];
        dtheta[i] = dq_d[i] + b[i];
        ddtheta[i] = ddq_d[i] + e[i];
    }
    next = *c;
    rc = fj_set_reference_state(&next, q_d, theta, dtheta, ddtheta, tau, dtau);
    if (rc != FJ_OK || !fj_finite(F, FJ_N)) {
        return rc != FJ_OK ? rc : FJ_ERROR_NONFINITE;
    }
    if (f->friction) {  /* eq. 14's slip branch at the reference's motor velocity, smoothed through zero */
        fj_product(FJ_N, FJ_N, &fj_T_inv[0][0], dtheta, a);
        for (i = 0; i < FJ_N; ++i) {  /* b = T^T tau_d */
            int j;
            double s = 0.0;
            for (j = 0; j < FJ_N; ++j) {
                s += tau[j] * fj_T[j][i];
            }
            b[i] = s;
        }
        for (i = 0; i < FJ_N; ++i) {
            const double u_f = (fj_ff_coulomb[i] + fj_ff_load[i] * fabs(b[i])) * tanh(a[i] / fj_ff_smoothing)
                               + fj_ff_viscous[i] * a[i];
            next.u0[i] += u_f;
            next.u_ref[i] += u_f;
            next.u_friction[i] = u_f;
        }
        if (!fj_finite(next.u_ref, FJ_N)) {
            return FJ_ERROR_NONFINITE;
        }
    }
    *c = next;
    for (i = 0; i < FJ_N; ++i) {
        f->tau[i] = tau[i];
        f->F[i] = F[i];
    }
    f->fresh = 0;
    return FJ_OK;
}
