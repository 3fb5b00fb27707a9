/* SPDX-License-Identifier: MIT */
/* Inverse and forward kinematics. */
#include "suites.h"
#include "test_util.h"

START_TEST(forward_motion_idles_wheel_3)
{
    omni_params p;
    omni_model m;
    omni_default_params(&p, 3);
    make_model(&m, &p);
    omni_real body[3] = {OMNI_R(2.0), OMNI_R(0.0), OMNI_R(0.0)}, w[OMNI_MAX_WHEELS];
    omni_inverse_kinematics(&m, body, w);
    /* v_t = -sin(alpha) vx: wheel 1 (60 deg) turns backwards, wheel 2 (300 deg) forwards. */
    ck_assert_near(omni_to_double(w[0]), -2.0 * sin(TEST_PI / 3.0) / 0.05, TOL(1e-9, 1e-4));
    ck_assert_near(omni_to_double(w[1]), 2.0 * sin(TEST_PI / 3.0) / 0.05, TOL(1e-9, 1e-4));
    ck_assert_near(omni_to_double(w[2]), 0.0, TOL(1e-9, 1e-5));
}
END_TEST

START_TEST(spin_drives_every_wheel_along_e_t)
{
    omni_params p;
    omni_model m;
    omni_default_params(&p, 3);
    make_model(&m, &p);
    omni_real body[3] = {OMNI_R(0.0), OMNI_R(0.0), OMNI_R(4.0)}, w[OMNI_MAX_WHEELS];
    omni_inverse_kinematics(&m, body, w);
    for (int i = 0; i < 3; i++)
        ck_assert_near(omni_to_double(w[i]), 0.2 * 4.0 / 0.05, TOL(1e-12, 1e-5));
}
END_TEST

START_TEST(forward_inverts_inverse)
{
    for (int n = 3; n <= 6; n++) {
        omni_params p;
        omni_model m;
        omni_default_params(&p, n);
        for (int i = 0; i < n; i++) {
            p.wheel[i].radius = omni_from_double(0.04 + 0.005 * i); /* uneven wheels, to catch index slips */
            p.wheel[i].distance = omni_from_double(0.18 + 0.01 * i);
        }
        make_model(&m, &p);
        omni_real body[3] = {OMNI_R(0.7), OMNI_R(-1.3), OMNI_R(2.1)}, w[OMNI_MAX_WHEELS], back[3];
        omni_inverse_kinematics(&m, body, w);
        omni_forward_kinematics(&m, w, back);
        for (int k = 0; k < 3; k++)
            ck_assert_near(omni_to_double(back[k]), omni_to_double(body[k]), TOL(1e-12, 1e-6));
    }
}
END_TEST

START_TEST(four_wheels_least_squares)
{
    omni_params p;
    omni_model m;
    omni_default_params(&p, 4);
    make_model(&m, &p);
    /* Inconsistent wheel speeds: odometry is the least-squares body velocity,
     * whose residual is orthogonal to every consistent motion. */
    omni_real w[OMNI_MAX_WHEELS] = {OMNI_R(10.0), OMNI_R(-3.0), OMNI_R(4.0), OMNI_R(1.0)}, body[3],
              fit[OMNI_MAX_WHEELS];
    omni_forward_kinematics(&m, w, body);
    omni_inverse_kinematics(&m, body, fit);
    for (int k = 0; k < 3; k++) {
        omni_real unit[3] = {0, 0, 0}, col[OMNI_MAX_WHEELS];
        unit[k] = OMNI_R(1.0);
        omni_inverse_kinematics(&m, unit, col);
        double dot = 0.0;
        for (int i = 0; i < 4; i++)
            dot += omni_to_double(OMNI_MUL(w[i] - fit[i], col[i]));
        ck_assert_near(dot, 0.0, TOL(1e-9, 1e-4));
    }
}
END_TEST

Suite *suite_kinematics(void)
{
    Suite *s = suite_create("kinematics");
    TCase *tc = tcase_create("kinematics");
    tcase_add_test(tc, forward_motion_idles_wheel_3);
    tcase_add_test(tc, spin_drives_every_wheel_along_e_t);
    tcase_add_test(tc, forward_inverts_inverse);
    tcase_add_test(tc, four_wheels_least_squares);
    suite_add_tcase(s, tc);
    return s;
}
