static void fj_clip(double u_m[FJ_N])
{
    (void)u_m;  /* the model has no torque limits */
}
