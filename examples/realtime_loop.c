/* The exported controller in a real-time loop (C)
 * ================================================
 *
 * realtime_loop.c: the exported controller in a real-time loop, one call sequence per period.
 * Build it with the exported files (docs/export-c.md)::
 *
 *     flexjoint export-c testbed-45 --gains g.json -o rt
 *     cc -std=c99 -O2 -Wall -Wextra -Werror -pedantic -Irt examples/realtime_loop.c rt/fj_controller.c -lm
 *
 * read_sensors and write_torques stand for the robot's I/O; here the robot rests on its
 * reference, so the command is the motors' share of gravity, T^T g(q_d), and one period
 * brings a non-finite torque reading to show what the return codes are for.
 * The documentation site builds and runs it so, with the test-bed's default design (its output
 * below); the test suite checks that output (tests/test_export_c.py).
 */
#include <math.h>
#include <stdio.h>
#include "fj_controller.h"

#define PERIODS 3000      /* one second at 3 kHz */
#define BAD_PERIOD 1500   /* the period whose torque reading is not finite */
#define MAX_BAD 3         /* consecutive bad periods before the loop stops the robot */

static void read_sensors(const fj_controller *c, long period, double theta_m[FJ_N], double dtheta_m[FJ_N],
                         double tau[FJ_N], double dtau[FJ_N])
{
    int i;
    for (i = 0; i < FJ_N; ++i) {
        theta_m[i] = c->theta_m_q[i] + c->theta_m_g[i];  /* motor position [rad], motor coordinates */
        dtheta_m[i] = 0.0;                               /* motor velocity [rad/s] */
        tau[i] = c->tau_ref[i];                          /* joint torque [N m], link coordinates */
        dtau[i] = 0.0;                                   /* its rate [N m/s] */
    }
    if (period == BAD_PERIOD) {
        tau[0] = NAN;  /* a torque sensor dropped out */
    }
}

static void write_torques(const double u_m[FJ_N])
{
    (void)u_m;  /* to the motor drives [N m], motor coordinates */
}

int main(void)
{
    fj_controller ctrl;
    fj_observer observer;
    double q_d[FJ_N], theta_m[FJ_N], dtheta_m[FJ_N], tau[FJ_N], dtau[FJ_N], u_m[FJ_N];
    long period;
    int i, bad = 0;

    fj_init(&ctrl);              /* once, before the loop: q_d = 0 */
    fj_observer_init(&observer);
    for (i = 0; i < FJ_N; ++i) {
        q_d[i] = 0.1;            /* desired link position [rad]: where the robot is at the start */
    }
    if (fj_set_reference(&ctrl, q_d) != FJ_OK) {
        return 1;
    }
    for (period = 0; period < PERIODS; ++period) {
        read_sensors(&ctrl, period, theta_m, dtheta_m, tau, dtau);
        /* a new reference when it moves (every period on a trajectory); on a non-finite q_d
         * the controller keeps the last one */
        if (fj_set_reference(&ctrl, q_d) != FJ_OK) {
            printf("period %ld: non-finite reference, the last one kept\n", period);
        }
        if (fj_observer_command(&observer, &ctrl, theta_m, dtheta_m, tau, dtau, u_m) != FJ_OK) {
            /* u_m is zero and the observer did not move: send it, and stop after MAX_BAD in a row */
            printf("period %ld: non-finite measurement, zero command\n", period);
            if (++bad >= MAX_BAD) {
                printf("stopping the robot\n");
                return 1;
            }
        } else {
            bad = 0;
        }
        write_torques(u_m);
    }
    for (i = 0; i < FJ_N; ++i) {
        printf("u_m[%d] = %.12g N m\n", i, u_m[i]);
    }
    return 0;
}
