/* A bare mj_step loop: the time per step of an MJCF model, from C (bench/bench_peer.py builds and runs it).
 *
 * usage: mj_step_bare MODEL.xml INTEGRATOR STEPS REPEATS [QPOS...]
 *   INTEGRATOR: RK4 or implicitfast (the model's time step is kept: the control period)
 *   QPOS: the initial generalised positions (default the model's qpos0)
 * prints: "<integrator> <best> <median> us per step (MuJoCo <version>)", best and median over the repeats of
 *         each repeat's mean, every repeat from the same initial state.
 */
#define _POSIX_C_SOURCE 199309L /* clock_gettime under -std=c11 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <mujoco/mujoco.h>

static double now_s(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int by_value(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

int main(int argc, char **argv) {
  char error[1000] = "";
  if (argc < 5) {
    fprintf(stderr, "usage: %s MODEL.xml RK4|implicitfast STEPS REPEATS [QPOS...]\n", argv[0]);
    return 2;
  }
  mjModel *m = mj_loadXML(argv[1], NULL, error, sizeof(error));
  if (!m) {
    fprintf(stderr, "%s: %s\n", argv[1], error);
    return 2;
  }
  if (strcmp(argv[2], "RK4") == 0) {
    m->opt.integrator = mjINT_RK4;
  } else if (strcmp(argv[2], "implicitfast") == 0) {
    m->opt.integrator = mjINT_IMPLICITFAST;
  } else {
    fprintf(stderr, "integrator: expected RK4 or implicitfast, got %s\n", argv[2]);
    return 2;
  }
  long steps = atol(argv[3]);
  int repeats = atoi(argv[4]);
  if (steps < 1 || repeats < 1 || repeats > 1000 || argc - 5 > m->nq) {
    fprintf(stderr, "expected STEPS >= 1, 1 <= REPEATS <= 1000 and at most nq = %d positions\n", m->nq);
    return 2;
  }
  mjData *d = mj_makeData(m);
  double *times = (double *)malloc(sizeof(double) * (size_t)repeats);
  double checksum = 0.0;
  for (int r = 0; r < repeats; ++r) {
    mj_resetData(m, d);
    for (int i = 5; i < argc; ++i) d->qpos[i - 5] = atof(argv[i]);
    mj_forward(m, d);
    double t0 = now_s();
    for (long k = 0; k < steps; ++k) mj_step(m, d);
    times[r] = (now_s() - t0) / (double)steps * 1e6;
    checksum += d->qpos[0];
  }
  qsort(times, (size_t)repeats, sizeof(double), by_value);
  printf("%s %.4f %.4f us per step (MuJoCo %s) checksum %.6g\n", argv[2], times[0], times[repeats / 2],
         mj_versionString(), checksum);
  free(times);
  mj_deleteData(d);
  mj_deleteModel(m);
  return 0;
}
