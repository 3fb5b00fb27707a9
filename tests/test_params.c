/* SPDX-License-Identifier: MIT */
/* The parameter table, the defaults and the parameter check. */
#include <string.h>

#include "suites.h"
#include "test_util.h"

START_TEST(defaults_match_the_model_page)
{
    omni_params p;
    omni_default_params(&p, 3);
    ck_assert_int_eq(p.wheel_count, 3);
    ck_assert_near(omni_to_double(p.kt), 0.0302, TOL(1e-12, 1e-6));
    ck_assert_near(omni_to_double(p.ke), 0.0302, TOL(1e-12, 1e-6));
    ck_assert_near(omni_to_double(p.resistance), 0.299, TOL(1e-12, 1e-6));
    ck_assert_near(omni_to_double(p.rotor_inertia), 1.42e-5, TOL3(1e-15, 1e-11, 1.2e-10)); /* fixed: half a count */
    ck_assert_near(omni_to_double(p.gear_ratio), 12.0, 0.0);
    ck_assert_near(omni_to_double(p.gear_efficiency), 0.8, TOL(1e-12, 1e-6));
    ck_assert_near(omni_to_double(p.supply), 24.0, 0.0);
    ck_assert_near(omni_to_double(p.inductance), 0.0, 0.0);
    ck_assert_near(omni_to_double(p.current_limit), 0.0, 0.0);
    ck_assert_int_eq(p.cpr, 2000);
    ck_assert_near(omni_to_double(p.period), 1e-3, TOL(1e-15, 1e-10));
    ck_assert_near(omni_to_double(p.friction_k), 100.0, 0.0);
    ck_assert_near(omni_to_double(p.gravity), 9.81, TOL(1e-12, 1e-6));
    for (int i = 0; i < 3; i++) {
        ck_assert_near(omni_to_double(p.wheel[i].distance), 0.20, TOL(1e-12, 1e-6));
        ck_assert_near(omni_to_double(p.wheel[i].radius), 0.05, TOL(1e-12, 1e-6));
        ck_assert_near(omni_to_double(p.wheel[i].mu_max), 0.25, TOL(1e-12, 1e-6));
        ck_assert_near(omni_to_double(p.wheel[i].normal), omni_to_double(p.mass) * omni_to_double(p.gravity) / 3.0,
                       TOL(1e-9, 1e-5));
    }
}
END_TEST

START_TEST(default_layouts)
{
    static const double three[] = {60, 300, 180}, four[] = {45, 315, 225, 135};
    omni_params p;
    omni_default_params(&p, 3);
    for (int i = 0; i < 3; i++)
        ck_assert_near(omni_to_double(p.wheel[i].angle) * 180.0 / TEST_PI, three[i], TOL(1e-9, 1e-4));
    omni_default_params(&p, 4);
    for (int i = 0; i < 4; i++)
        ck_assert_near(omni_to_double(p.wheel[i].angle) * 180.0 / TEST_PI, four[i], TOL(1e-9, 1e-4));
}
END_TEST

static void expect_rejected(const omni_params *p, const char *key, int wheel)
{
    omni_model m;
    omni_error e = {0};
    ck_assert_int_eq(omni_model_init(&m, p, &e), OMNI_ERR_PARAM);
    ck_assert_ptr_nonnull(e.message);
    ck_assert_msg(strcmp(e.key, key) == 0, "rejected %s, expected %s (%s)", e.key, key, e.message);
    ck_assert_int_eq(e.wheel, wheel);
}

START_TEST(bad_parameters_are_named)
{
    omni_params p;
    omni_default_params(&p, 3);
    p.mass = OMNI_R(-1.0);
    expect_rejected(&p, "mass", 0);

    omni_default_params(&p, 3);
    p.wheel[1].radius = OMNI_R(0.0);
    expect_rejected(&p, "radius", 2);

    omni_default_params(&p, 3);
    p.wheel_count = 7;
    expect_rejected(&p, "wheels", 0);

    omni_default_params(&p, 3);
    p.dt = omni_from_double((double)NAN);
    expect_rejected(&p, "dt", 0);

    omni_default_params(&p, 3);
    p.period = OMNI_R(0.0015); /* not a multiple of dt = 1 ms */
    expect_rejected(&p, "period", 0);

    omni_default_params(&p, 3);
    p.gear_efficiency = OMNI_R(1.5);
    expect_rejected(&p, "efficiency", 0);

    omni_default_params(&p, 3);
    p.friction_model = 9;
    expect_rejected(&p, "model", 0);
}
END_TEST

START_TEST(uncontrollable_layouts_are_rejected)
{
    omni_params p;
    omni_default_params(&p, 3);
    /* All three wheels roll along the same line: no wheel sees sideways motion. */
    for (int i = 0; i < 3; i++)
        p.wheel[i].angle = OMNI_R(0.0);
    expect_rejected(&p, "angle_deg", 0);
    /* Two opposite wheels and one beside them: rank 2. */
    omni_default_params(&p, 3);
    p.wheel[0].angle = OMNI_R(0.0);
    p.wheel[1].angle = omni_from_double(TEST_PI);
    p.wheel[2].angle = OMNI_R(0.0);
    expect_rejected(&p, "angle_deg", 0);
}
END_TEST

START_TEST(table_curve_is_checked)
{
    omni_params p;
    omni_default_params(&p, 3);
    p.friction_model = OMNI_FRICTION_TABLE;
    p.table_count = 3;
    p.table_slip[1] = OMNI_R(0.05);
    p.table_slip[2] = OMNI_R(0.01); /* not increasing */
    expect_rejected(&p, "table", 0);
}
END_TEST

START_TEST(cog_outside_the_wheels_is_rejected)
{
    omni_params p;
    omni_default_params(&p, 3);
    p.load_mode = OMNI_LOAD_COG;
    p.cog_x = OMNI_R(-0.5); /* behind the rear wheel, at x = -0.2 m */
    expect_rejected(&p, "cog_x", 0);
}
END_TEST

START_TEST(every_table_entry_is_consistent)
{
    omni_params p;
    omni_default_params(&p, 3);
    for (size_t k = 0; k < omni_param_count; k++) {
        const omni_param_info *info = &omni_param_table[k];
        ck_assert_ptr_nonnull(info->section);
        ck_assert_ptr_nonnull(info->help);
        if (info->kind == OMNI_PARAM_REAL || info->kind == OMNI_PARAM_INT) {
            ck_assert_msg(info->min <= info->max, "%s.%s range", info->section, info->key);
            if (strcmp(info->key, "angle_deg") != 0 && strcmp(info->key, "normal") != 0)
                ck_assert_msg(omni_param_range_error(info, info->def) == NULL, "%s.%s default out of range",
                              info->section, info->key);
        }
    }
}
END_TEST

START_TEST(get_and_set_by_key)
{
    omni_params p;
    omni_default_params(&p, 3);
    const omni_param_info *mass = omni_param_find("robot", "mass");
    ck_assert_ptr_nonnull(mass);
    ck_assert_ptr_null(omni_param_find("robot", "mas"));
    ck_assert_ptr_null(omni_param_find("wheel", "mass"));
    ck_assert_double_eq_tol(omni_param_get(mass, &p, 0), 17.0, 1e-6);
    ck_assert_ptr_null(omni_param_set(mass, &p, 0, 20.5));
    ck_assert_double_eq_tol(omni_to_double(p.mass), 20.5, 1e-6);
    /* refused values leave the parameters as they were */
    ck_assert_ptr_nonnull(omni_param_set(mass, &p, 0, -1.0));
    ck_assert_ptr_nonnull(omni_param_set(mass, &p, 0, (double)NAN));
    ck_assert_double_eq_tol(omni_to_double(p.mass), 20.5, 1e-6);
    /* a wheel key, in the file's unit (degrees), for one wheel */
    const omni_param_info *angle = omni_param_find("wheel", "angle_deg");
    ck_assert_ptr_nonnull(angle);
    ck_assert_ptr_null(omni_param_set(angle, &p, 1, 290.0));
    ck_assert_double_eq_tol(omni_param_get(angle, &p, 1), 290.0, 1e-5);
    ck_assert_double_eq_tol(omni_param_get(angle, &p, 0), 60.0, 1e-5);
    /* integers must be whole, enums one of their names */
    const omni_param_info *cpr = omni_param_find("encoder", "cpr");
    ck_assert_ptr_nonnull(cpr);
    ck_assert_ptr_nonnull(omni_param_set(cpr, &p, 0, 1000.5));
    ck_assert_ptr_null(omni_param_set(cpr, &p, 0, 1024.0));
    ck_assert_double_eq(omni_param_get(cpr, &p, 0), 1024.0);
    const omni_param_info *model = omni_param_find("friction", "model");
    ck_assert_ptr_nonnull(model);
    ck_assert_ptr_nonnull(omni_param_set(model, &p, 0, 7.0));
    ck_assert_ptr_null(omni_param_set(model, &p, 0, (double)OMNI_FRICTION_LINEAR));
    ck_assert_int_eq(p.friction_model, OMNI_FRICTION_LINEAR);
    ck_assert(isnan(omni_param_get(omni_param_find("friction", "table"), &p, 0)));
}
END_TEST

Suite *suite_params(void)
{
    Suite *s = suite_create("params");
    TCase *tc = tcase_create("defaults");
    tcase_add_test(tc, defaults_match_the_model_page);
    tcase_add_test(tc, default_layouts);
    tcase_add_test(tc, every_table_entry_is_consistent);
    tcase_add_test(tc, get_and_set_by_key);
    suite_add_tcase(s, tc);
    tc = tcase_create("check");
    tcase_add_test(tc, bad_parameters_are_named);
    tcase_add_test(tc, uncontrollable_layouts_are_rejected);
    tcase_add_test(tc, table_curve_is_checked);
    tcase_add_test(tc, cog_outside_the_wheels_is_rejected);
    suite_add_tcase(s, tc);
    return s;
}
