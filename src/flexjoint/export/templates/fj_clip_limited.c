static void fj_clip(double u_m[FJ_N])
{
    int i;
    for (i = 0; i < FJ_N; ++i) {
        if (u_m[i] > fj_torque_limit[i]) {
            u_m[i] = fj_torque_limit[i];
        } else if (u_m[i] < -fj_torque_limit[i]) {
            u_m[i] = -fj_torque_limit[i];
        }
    }
}
