/* fj_controller.h: the MIMO state-feedback controller of Le Tien, Albu-Schaeffer and
 * Hirzinger (ICRA 2007) for one robot, as C99.
 * $made
 *
 * Units: SI. Link coordinates for q_d, theta_d, tau, dtau (joints $joints);
 * motor coordinates for theta_m, dtheta_m, u_m (motors $motors).
 * Per period: read the sensors; fj_set_reference (or fj_set_reference_state) when the reference
 * moves; then fj_observer_command (friction observer) or fj_motor_command; send u_m.
 * Every function returns FJ_OK (0), or FJ_ERROR_NONFINITE when an input is not finite: then
 * the reference functions leave the controller unchanged and the command functions write zeros.
 */
#ifndef FJ_CONTROLLER_H
#define FJ_CONTROLLER_H

#define FJ_N $n
#define FJ_OK 0
#define FJ_ERROR_NONFINITE 1
/* the control rate the friction observer integrates at [Hz], and its bandwidth [Hz] */
#define FJ_RATE_HZ $rate_hz
#define FJ_OBSERVER_BANDWIDTH_HZ $observer_bandwidth_hz
/* 1 when u_m is clipped at the motors' torque limits */
#define FJ_TORQUE_LIMITED $torque_limited
#define FJ_MODEL_FINGERPRINT "$model_fingerprint"
#define FJ_GAINS_SHA256 "$gains_sha256"

typedef struct {
    double q_d[FJ_N];      /* desired link position [rad] */
    double theta_d[FJ_N];  /* desired motor position in link coordinates, eq. 39 [rad] */
    double u0[FJ_N];       /* command offset for q_d [N m], motor coordinates */
    /* the reference in the error form u_m = u_ref + G (y - y_ref), motor coordinates:
     * theta_m on the reference = theta_m_q + theta_m_g [rad], dtheta_m_ref [rad/s],
     * tau_ref [N m], dtau_ref [N m/s] (link coordinates) and u_ref = G y_ref + u0 [N m] */
    double theta_m_q[FJ_N];
    double theta_m_g[FJ_N];
    double dtheta_m_ref[FJ_N];
    double tau_ref[FJ_N];
    double dtau_ref[FJ_N];
    double u_ref[FJ_N];
    /* the friction feed-forward inside u_ref [N m] (fj_feedforward_step; zeros otherwise): the friction observer
     * leaves it out of the command it integrates, so that it estimates the friction the feed-forward leaves */
    double u_friction[FJ_N];
} fj_controller;

/* The friction observer's memory: r follows minus the motor friction [N m], motor coordinates. */
typedef struct {
    double p0[FJ_N];        /* J_m dtheta_m at the first call [N m s] */
    double integral[FJ_N];  /* integral of (u_m - T^T (tau + D K^-1 dtau) + r) dt [N m s] */
    double r[FJ_N];         /* the observer output of the last call [N m] */
    int started;            /* 0 until the first call */
} fj_observer;

void fj_init(fj_controller *c);  /* q_d = 0 */
int fj_set_reference(fj_controller *c, const double q_d[FJ_N]);
/* Tracking: the reference state of this period [rad], [rad], [rad/s], [rad/s^2], [N m], [N m/s]
 * (link coordinates), from the trajectory's inverse dynamics (flexjoint.runtime.feedforward). */
int fj_set_reference_state(fj_controller *c, const double q_d[FJ_N], const double theta_d[FJ_N],
                           const double dtheta_d[FJ_N], const double ddtheta_d[FJ_N],
                           const double tau_d[FJ_N], const double dtau_d[FJ_N]);
int fj_motor_command(const fj_controller *c, const double theta_m[FJ_N], const double dtheta_m[FJ_N],
                     const double tau[FJ_N], const double dtau[FJ_N], double u_m[FJ_N]);
void fj_observer_init(fj_observer *o);
/* fj_motor_command with the friction compensation -r, clipped; advances the observer by one period. */
int fj_observer_command(fj_observer *o, const fj_controller *c, const double theta_m[FJ_N],
                        const double dtheta_m[FJ_N], const double tau[FJ_N], const double dtau[FJ_N],
                        double u_m[FJ_N]);
/* g(q) [N m] of the model (link coordinates), as used by fj_set_reference. */
void fj_gravity_torque(const double q[FJ_N], double g[FJ_N]);

${collision_header}#endif /* FJ_CONTROLLER_H */
