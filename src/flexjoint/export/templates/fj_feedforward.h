/* The feed-forward of the elastic joints (flexjoint.runtime.feedforward, docs/export-c.md): from the reference
 * q_d and its first three derivatives, sample by sample as a planner gives them, the reference state that
 * fj_set_reference_state takes (theta_d, its two derivatives, tau_d, dtau_d).
 * $feedforward_made
 * Call fj_feedforward_start with the first sample, then fj_feedforward_step once per control period with
 * that period's sample (the first included), then fj_motor_command or fj_observer_command. The step adds the
 * model's friction along the reference velocity, u_f = (f_c + mu |T^T tau_d|) tanh(T^-1 dtheta_d / v_s)
 * + f_v T^-1 dtheta_d, to u_ref (and u_friction) unless friction is 0. Both return FJ_OK,
 * FJ_ERROR_NONFINITE for an input (or a result) that is not finite, FJ_ERROR_ORDER for a step before a start:
 * then both structs are left unchanged. */
#define FJ_FEEDFORWARD 1
#define FJ_ERROR_ORDER 5

typedef struct {
    double tau[FJ_N];  /* tau_d of the last sample [N m], link coordinates */
    double F[FJ_N];    /* F = M(q_d) ddq_d + C dq_d + g(q_d) of the last sample [N m] */
    int started;       /* 1 after fj_feedforward_start */
    int fresh;         /* 1 until the first step: tau holds the consistent start */
    int friction;      /* 1 (set by fj_feedforward_start): add the friction feed-forward; set 0 to leave it out */
} fj_feedforward;

/* q_d [rad], dq_d [rad/s], ddq_d [rad/s^2], dddq_d [rad/s^3], link coordinates */
int fj_feedforward_start(fj_feedforward *f, const double q_d[FJ_N], const double dq_d[FJ_N],
                         const double ddq_d[FJ_N], const double dddq_d[FJ_N]);
int fj_feedforward_step(fj_feedforward *f, fj_controller *c, const double q_d[FJ_N], const double dq_d[FJ_N],
                        const double ddq_d[FJ_N], const double dddq_d[FJ_N]);
