/* fj_mujoco_loop.c (export-c --mujoco): the exported controller (and its feed-forward) against MuJoCo's plant,
 * in C, no Python in the loop.
 *
 * The plant is the MJCF flexjoint writes (flexjoint.model.to_mjcf: links, motors, the elastic joints as fixed
 * tendons on Delta = T theta_m - q). The controller is a folder of `flexjoint export-c` (with --feedforward for
 * tracking). Every control period (the MJCF's time step is the control period):
 *
 *   1. read the sensors from MuJoCo's state: theta_m, dtheta_m on the motor joints; the joint torque
 *      tau = K Delta and its rate K dDelta from the stiffness tendons (tau = sum_i k_i v_i L_i, v_i the tendon's
 *      link coefficients with the sign reversed, L_i its length computed from qpos, the rate from qvel);
 *   2. set the reference: fj_feedforward_start (period 0) and fj_feedforward_step with the period's q_d and
 *      its three derivatives, or fj_set_reference with q_d alone;
 *   3. fj_observer_command (friction observer) or fj_motor_command, written to qfrc_applied on the motor dofs;
 *   4. mj_step.
 *
 * The robot starts at rest in the gravity equilibrium of the first q_d (theta_m from fj_set_reference: eq. 39).
 *
 * Usage: fj_mujoco_loop MODEL.xml REFERENCE.csv OUTPUT.csv OBSERVER [FRICTION_FEEDFORWARD]
 *   REFERENCE.csv: a header, then one row per control period: q_d_<joint> for every joint (the MJCF's link
 *   joint names), optionally followed by dq_d_<joint>, ddq_d_<joint> and dddq_d_<joint> (then the feed-forward
 *   runs; the export must have it). OBSERVER: 1 for fj_observer_command, 0 for fj_motor_command.
 *   FRICTION_FEEDFORWARD: 0 leaves the feed-forward's friction out (default 1).
 *   OUTPUT.csv: t and the link positions q_<joint> [rad] at the start of every period.
 * Prints the mean time per period of the controller (sensors, reference, command) and of mj_step [us].
 *
 * Build in the folder (the mujoco wheel ships the header and the library, $MJ its folder; docs/export-c.md):
 *   cc -std=c11 -O2 -Wall -Wextra -Werror -pedantic -I. -I$MJ/include fj_mujoco_loop.c fj_controller.c \
 *      -o fj_mujoco_loop -L$MJ -l:libmujoco.so.<version> -Wl,-rpath,$MJ -lm
 */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <mujoco/mujoco.h>

#include "fj_controller.h"

#define MAX_LINE 65536

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int fail(const char *what, const char *detail)
{
    fprintf(stderr, "fj_mujoco_loop: %s%s%s\n", what, detail ? ": " : "", detail ? detail : "");
    return 2;
}

/* the joint names of the header's q_d_<joint> columns; the number of columns */
static int header_joints(char *line, char names[FJ_N][128])
{
    int columns = 0, joints = 0;
    char *tok = strtok(line, ",\r\n");
    while (tok != NULL) {
        if (strncmp(tok, "q_d_", 4) == 0 && joints < FJ_N) {
            strncpy(names[joints], tok + 4, 127);
            names[joints][127] = '\0';
            ++joints;
        }
        ++columns;
        tok = strtok(NULL, ",\r\n");
    }
    return joints == FJ_N ? columns : -1;
}

int main(int argc, char **argv)
{
    char err[1000], line[MAX_LINE], names[FJ_N][128], motor[160];
    int link_q[FJ_N], motor_q[FJ_N], motor_v[FJ_N], link_joint[FJ_N];
    double *table = NULL, kv[64][FJ_N];  /* per stiffness tendon: k_i v_i on the links */
    int stiff[64], nstiff = 0, columns, rows = 0, capacity = 0, observer, friction_ff, i, j, k, rc = 0;
    double t_ctrl = 0.0, t_step = 0.0;
    FILE *ref, *out;
    mjModel *m;
    mjData *d;
    fj_controller c;
    fj_observer o;
#ifdef FJ_FEEDFORWARD
    fj_feedforward f;
#endif

    if (argc != 5 && argc != 6) {
        return fail("usage: fj_mujoco_loop MODEL.xml REFERENCE.csv OUTPUT.csv OBSERVER [FRICTION_FEEDFORWARD]", NULL);
    }
    observer = atoi(argv[4]);
    friction_ff = argc == 6 ? atoi(argv[5]) : 1;
    m = mj_loadXML(argv[1], NULL, err, sizeof(err));
    if (m == NULL) {
        return fail("cannot load the model", err);
    }
    ref = fopen(argv[2], "r");
    if (ref == NULL || fgets(line, sizeof(line), ref) == NULL) {
        return fail("cannot read the reference", argv[2]);
    }
    columns = header_joints(line, names);
    if (columns != FJ_N && columns != 4 * FJ_N) {
        return fail("the reference needs q_d_<joint> for every joint, optionally with three derivatives", argv[2]);
    }
#ifndef FJ_FEEDFORWARD
    (void)friction_ff;
    if (columns == 4 * FJ_N) {
        return fail("a reference with derivatives needs an export with --feedforward", argv[2]);
    }
#endif
    while (fgets(line, sizeof(line), ref) != NULL) {
        char *p = line, *end;
        if (rows == capacity) {
            capacity = capacity ? 2 * capacity : 1024;
            table = realloc(table, (size_t)capacity * (size_t)columns * sizeof(double));
            if (table == NULL) {
                return fail("out of memory", NULL);
            }
        }
        for (j = 0; j < columns; ++j) {
            table[(size_t)rows * (size_t)columns + (size_t)j] = strtod(p, &end);
            if (end == p) {
                return fail("a reference row is short", argv[2]);
            }
            p = (*end == ',') ? end + 1 : end;
        }
        ++rows;
    }
    fclose(ref);
    for (i = 0; i < FJ_N; ++i) {
        int lid = mj_name2id(m, mjOBJ_JOINT, names[i]);
        int mid;
        snprintf(motor, sizeof(motor), "motor_%s", names[i]);
        mid = mj_name2id(m, mjOBJ_JOINT, motor);
        if (lid < 0 || mid < 0) {
            return fail("the model has no link joint or motor joint of", names[i]);
        }
        link_joint[i] = lid;
        link_q[i] = m->jnt_qposadr[lid];
        motor_q[i] = m->jnt_qposadr[mid];
        motor_v[i] = m->jnt_dofadr[mid];
    }
    /* the stiffness tendons and k_i v_i: a tendon's coefficient on link joint l is -v_l */
    for (k = 0; k < m->ntendon; ++k) {
        if (m->tendon_stiffness[k] <= 0.0) {
            continue;
        }
        if (nstiff == 64) {
            return fail("more stiffness tendons than this example holds", NULL);
        }
        for (i = 0; i < FJ_N; ++i) {
            kv[nstiff][i] = 0.0;
        }
        for (j = m->tendon_adr[k]; j < m->tendon_adr[k] + m->tendon_num[k]; ++j) {
            for (i = 0; i < FJ_N; ++i) {
                if (m->wrap_type[j] == mjWRAP_JOINT && m->wrap_objid[j] == link_joint[i]) {
                    kv[nstiff][i] = -m->tendon_stiffness[k] * m->wrap_prm[j];
                }
            }
        }
        stiff[nstiff++] = k;
    }

    d = mj_makeData(m);
    fj_init(&c);
    fj_observer_init(&o);
    if (fj_set_reference(&c, table) != FJ_OK) {  /* the gravity equilibrium of the first q_d */
        return fail("the first reference is not finite", argv[2]);
    }
    for (i = 0; i < FJ_N; ++i) {
        d->qpos[link_q[i]] = table[i];
        d->qpos[motor_q[i]] = c.theta_m_q[i] + c.theta_m_g[i];
    }
    mj_forward(m, d);
    out = fopen(argv[3], "w");
    if (out == NULL) {
        return fail("cannot write", argv[3]);
    }
    fprintf(out, "t");
    for (i = 0; i < FJ_N; ++i) {
        fprintf(out, ",q_%s", names[i]);
    }
    fprintf(out, "\n");
    for (k = 0; k < rows && rc == 0; ++k) {
        double theta_m[FJ_N], dtheta_m[FJ_N], tau[FJ_N], dtau[FJ_N], u_m[FJ_N], t0, t1;
        const double *row = table + (size_t)k * (size_t)columns;
        fprintf(out, "%.17g", (double)k * m->opt.timestep);
        for (i = 0; i < FJ_N; ++i) {
            fprintf(out, ",%.17g", d->qpos[link_q[i]]);
        }
        fprintf(out, "\n");
        t0 = now();
        for (i = 0; i < FJ_N; ++i) {
            theta_m[i] = d->qpos[motor_q[i]];
            dtheta_m[i] = d->qvel[motor_v[i]];
            tau[i] = 0.0;
            dtau[i] = 0.0;
        }
        for (j = 0; j < nstiff; ++j) {  /* L = c^T qpos, dL = c^T qvel of each stiffness tendon */
            const int t = stiff[j];
            double len = 0.0, vel = 0.0;
            int w;
            for (w = m->tendon_adr[t]; w < m->tendon_adr[t] + m->tendon_num[t]; ++w) {
                const int jid = m->wrap_objid[w];
                len += m->wrap_prm[w] * d->qpos[m->jnt_qposadr[jid]];
                vel += m->wrap_prm[w] * d->qvel[m->jnt_dofadr[jid]];
            }
            for (i = 0; i < FJ_N; ++i) {
                tau[i] += kv[j][i] * len;
                dtau[i] += kv[j][i] * vel;
            }
        }
#ifdef FJ_FEEDFORWARD
        if (columns == 4 * FJ_N) {
            if (k == 0) {
                rc = fj_feedforward_start(&f, row, row + FJ_N, row + 2 * FJ_N, row + 3 * FJ_N);
                f.friction = friction_ff;
            }
            if (rc == FJ_OK) {
                rc = fj_feedforward_step(&f, &c, row, row + FJ_N, row + 2 * FJ_N, row + 3 * FJ_N);
            }
        } else
#endif
        {
            rc = fj_set_reference(&c, row);
        }
        if (rc == FJ_OK) {
            rc = observer ? fj_observer_command(&o, &c, theta_m, dtheta_m, tau, dtau, u_m)
                          : fj_motor_command(&c, theta_m, dtheta_m, tau, dtau, u_m);
        }
        for (i = 0; i < FJ_N; ++i) {
            d->qfrc_applied[motor_v[i]] = u_m[i];
        }
        t1 = now();
        mj_step(m, d);
        t_ctrl += t1 - t0;
        t_step += now() - t1;
    }
    fclose(out);
    if (rc != 0) {
        fprintf(stderr, "fj_mujoco_loop: the controller returned %d at period %d\n", rc, k - 1);
    }
    printf("%d periods of %.6g s: controller %.4g us per period, mj_step %.4g us per period (MuJoCo %s)\n", rows,
           m->opt.timestep, 1e6 * t_ctrl / rows, 1e6 * t_step / rows, mj_versionString());
    mj_deleteData(d);
    mj_deleteModel(m);
    free(table);
    return rc;
}
