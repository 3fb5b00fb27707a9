/* SPDX-License-Identifier: MIT */
/*
 * The real-time profile (-DOMNI_NUM_FIXED -DOMNI_RT32, docs/mcu.md) on the
 * host, a program of its own: the profile's structs and names differ from
 * every other build's, so it links its own library (make test-realtime, under
 * ASan and UBSan).
 *
 * Environment: OMNISIM_ROOT (the source tree: the double build's golden CSV)
 * and OMNISIM_FIXED_CSV (paper_fig5's CSV from the full fixed build's CLI).
 */
#include <check.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <omnisim/omnisim.h>

#include "test_util.h"

#if !defined(OMNI_RT32)
#error "this program tests the real-time profile: build it with -DOMNI_NUM_FIXED -DOMNI_RT32"
#endif

/* scenarios/paper_fig5.ini's robot (mcu/fig5.c has the same) from rest,
 * commanded to 2 m/s forward, after steps steps. */
static void fig5_after(omni_model *m, omni_state *s, omni_inputs *in, int steps)
{
    omni_params p;
    paper_params(&p);
    start_at_rest(m, &p, s, in);
    in->setpoint[0] = OMNI_R(2.0);
    for (int k = 0; k < steps; k++)
        ck_assert_int_eq(omni_step(m, s, in), OMNI_OK);
}

/* A CSV's rows of numbers: the first n columns of each row after the header. */
typedef struct {
    double (*row)[7];
    int count;
} csv_rows;

static csv_rows read_rows(const char *path)
{
    csv_rows r = {NULL, 0};
    FILE *f = fopen(path, "r");
    ck_assert_msg(f != NULL, "cannot open %s", path);
    char line[4096];
    ck_assert_msg(fgets(line, sizeof line, f) != NULL, "%s is empty", path);
    int capacity = 0;
    while (fgets(line, sizeof line, f) != NULL) {
        if (r.count == capacity) {
            capacity = capacity ? 2 * capacity : 512;
            r.row = realloc(r.row, (size_t)capacity * sizeof r.row[0]);
            ck_assert(r.row != NULL);
        }
        char *at = line;
        for (int k = 0; k < 7; k++) {
            char *end;
            r.row[r.count][k] = strtod(at, &end);
            ck_assert_msg(end != at, "%s: row %d, column %d is not a number", path, r.count + 2, k + 1);
            at = *end == ',' ? end + 1 : end;
        }
        r.count++;
    }
    fclose(f);
    return r;
}

/* paper_fig5 for 3 s: t, pose and velocity at every step (3001 rows), as the
 * CLI's CSV has them. */
#define FIG5_ROWS 3001
static void run_fig5(double rows[FIG5_ROWS][7])
{
    omni_model m;
    omni_state s;
    omni_inputs in;
    fig5_after(&m, &s, &in, 0);
    for (int k = 0; k < FIG5_ROWS; k++) {
        double *r = rows[k];
        r[0] = k * 1e-3;
        for (int j = 0; j < 3; j++) {
            r[1 + j] = omni_to_double(s.pose[j]);
            r[4 + j] = omni_to_double(s.vel[j]);
        }
        if (k < FIG5_ROWS - 1)
            ck_assert_int_eq(omni_step(&m, &s, &in), OMNI_OK);
    }
}

static const char *const names[7] = {"t", "x", "y", "heading", "vx", "vy", "omega"};

/* The profile computes what the full fixed build computes, bit for bit: the
 * same kernel takes every step of paper_fig5 in both. Tolerance: the CSV's 9
 * significant digits (1e-8 relative, 1e-9 absolute near zero). */
START_TEST(fig5_is_the_fixed_builds)
{
    const char *path = getenv("OMNISIM_FIXED_CSV");
    ck_assert_msg(path != NULL, "OMNISIM_FIXED_CSV is not set (make test-realtime sets it)");
    csv_rows ref = read_rows(path);
    ck_assert_int_eq(ref.count, FIG5_ROWS);
    static double rows[FIG5_ROWS][7];
    run_fig5(rows);
    for (int i = 0; i < FIG5_ROWS; i++)
        for (int k = 0; k < 7; k++) {
            const double a = rows[i][k], b = ref.row[i][k];
            ck_assert_msg(fabs(a - b) <= 1e-8 * fabs(b) + 1e-9, "t %.2f: %s %.10g here, %.10g in the fixed build",
                          rows[i][0], names[k], a, b);
        }
    free(ref.row);
}
END_TEST

/* And the double build's golden run (every 10 ms) within 1e-3 m and rad,
 * 1e-3 m/s and 5e-3 rad/s (docs/numeric.md's table, against the issue's
 * 1 cm and 1 %): measured 3.4e-5 m, 2.1e-4 m/s in the acceleration, and
 * 2.9e-3 rad/s where an encoder count kicks the controller a tick earlier
 * or later in one build than in the other. */
START_TEST(fig5_near_double)
{
    const char *root = getenv("OMNISIM_ROOT");
    ck_assert_msg(root != NULL, "OMNISIM_ROOT is not set (make test-realtime sets it)");
    char path[4096];
    snprintf(path, sizeof path, "%s/tests/golden/paper_fig5.csv", root);
    csv_rows ref = read_rows(path);
    ck_assert_int_eq(ref.count, 301);
    static double rows[FIG5_ROWS][7];
    run_fig5(rows);
    double worst[7] = {0};
    for (int i = 0; i < 301; i++)
        for (int k = 1; k < 7; k++) {
            const double d = fabs(rows[10 * i][k] - ref.row[i][k]);
            worst[k] = d > worst[k] ? d : worst[k];
        }
    for (int k = 1; k < 7; k++)
        ck_assert_msg(worst[k] <= (k == 6 ? 5e-3 : 1e-3), "%s differs from double by %.3g", names[k], worst[k]);
    printf("realtime: paper_fig5 against double, largest differences: x %.2g m, y %.2g m, heading %.2g rad, "
           "vx %.2g m/s, vy %.2g m/s, omega %.2g rad/s\n",
           worst[1], worst[2], worst[3], worst[4], worst[5], worst[6]);
    free(ref.row);
}
END_TEST

/* A model the kernel does not take is refused, naming the first parameter
 * that keeps it out. */
typedef struct {
    const char *what, *section, *key;
    int wheel;
} refusal;

static void change(omni_params *p, int which)
{
    switch (which) {
    case 0: p->integrator = OMNI_INTEGRATOR_RK4; break;
    case 1: p->friction_model = OMNI_FRICTION_LINEAR; break;
    case 2: p->inductance = OMNI_R(1e-3); break;
    case 3: p->load_mode = OMNI_LOAD_DYNAMIC; break;
    case 4: p->dt = p->period = OMNI_R(0.08); break;
    case 5: p->supply = OMNI_R(600.0); break;
    case 6: p->wheel[1].normal = OMNI_R(600.0); break;
    case 7: p->friction_k = OMNI_R(5000.0); break;
    case 8: p->wheel_count = 4; break;
    case 9: p->current_limit = OMNI_R(2000.0); break;
    case 10:
        p->load_mode = OMNI_LOAD_COG;
        p->mass = OMNI_R(170.0);
        p->inertia = OMNI_R(2.27);
        break;
    default: break;
    }
}

static const refusal refusals[] = {
    {"rk4", "sim", "integrator", 0},         {"the linear curve", "friction", "model", 0},
    {"an inductance", "motor", "inductance", 0}, {"load transfer", "load", "mode", 0},
    {"dt 80 ms", "sim", "dt", 0},            {"a 600 V supply", "motor", "supply", 0},
    {"600 N on wheel 2", "wheel", "normal", 2}, {"k 5000 s/m", "friction", "k", 0},
    {"four wheels", "robot", "wheels", 0},   {"a 2000 A current limit", "motor", "current_limit", 0},
    {"170 kg on the cog's loads", "robot", "mass", 0},
};

START_TEST(refuses_what_the_kernel_does_not_take)
{
    const refusal *r = &refusals[_i];
    omni_params p;
    omni_model m;
    omni_error e = {0};
    paper_params(&p);
    change(&p, _i);
    ck_assert_msg(omni_model_init(&m, &p, &e) == OMNI_ERR_PARAM, "%s is taken", r->what);
    ck_assert_msg(strcmp(e.section, r->section) == 0 && strcmp(e.key, r->key) == 0 && e.wheel == r->wheel,
                  "%s: refused as %s.%s (wheel %d), not %s.%s (wheel %d)", r->what, e.section, e.key, e.wheel,
                  r->section, r->key, r->wheel);
    const char *expected = _i == 8 ? "must be between 3 and 3" : "real-time profile";
    ck_assert_msg(strstr(e.message, expected) != NULL, "%s: \"%s\"", r->what, e.message);
}
END_TEST

/* The body's and the wheels' kinetic energy (the rotors' in the wheels' j_eff). */
static double kinetic_energy(const omni_model *m, const omni_state *s)
{
    const double vx = omni_to_double(s->vel[0]), vy = omni_to_double(s->vel[1]), w = omni_to_double(s->vel[2]);
    double e = 0.5 * omni_to_double(m->p.mass) * (vx * vx + vy * vy) + 0.5 * omni_to_double(m->p.inertia) * w * w;
    for (int i = 0; i < m->n; i++) {
        const double wi = omni_to_double(s->wheel[i]);
        e += 0.5 * omni_to_double(m->j_eff[i]) * wi * wi;
    }
    return e;
}

/* The kernel drives in every mode: a driver off leaves its terminals open
 * (no current, the back-EMF at them), a current-mode driver holds its set
 * current (within the supply), enabled = 0 turns every driver off; an
 * unknown mode is refused before anything moves. */
START_TEST(drive_modes)
{
    omni_model m;
    omni_state s;
    omni_inputs in;
    omni_outputs out;
    fig5_after(&m, &s, &in, 500);
    const double emf_k = omni_to_double(m.p.ke) * omni_to_double(m.p.gear_ratio);

    in.drive[1] = OMNI_DRIVE_OFF;
    in.drive[2] = OMNI_DRIVE_CURRENT;
    in.current_set[2] = OMNI_R(1.5);
    for (int k = 0; k < 20; k++)
        ck_assert_int_eq(omni_step(&m, &s, &in), OMNI_OK);
    ck_assert_int_eq(omni_advance_observed(&m, &s, &in, &out), OMNI_OK);
    ck_assert(out.current[1] == 0);
    ck_assert_msg(fabs(omni_to_double(out.voltage[1]) - emf_k * omni_to_double(out.wheel[1])) < 1e-4,
                  "the open terminals' voltage %.6f V, not the back-EMF", omni_to_double(out.voltage[1]));
    ck_assert_msg(fabs(omni_to_double(out.current[2]) - 1.5) < 1e-5, "the current-mode driver's %.6f A",
                  omni_to_double(out.current[2]));
    const double R = omni_to_double(m.p.resistance);
    ck_assert_msg(fabs(omni_to_double(out.voltage[2]) - emf_k * omni_to_double(out.wheel[2]) - R * 1.5) < 1e-4,
                  "the current-mode driver's voltage %.6f V, not the back-EMF plus R I",
                  omni_to_double(out.voltage[2]));
    ck_assert(fabs(omni_to_double(out.current[0])) > 0.01); /* (the speed-mode wheel drives) */
    ck_assert_uint_eq(out.flags & (OMNI_FLAG_SATURATED | OMNI_FLAG_CURRENT_LIMITED), 0);
    /* a set current beyond the supply: the voltage at it, the flag */
    in.current_set[2] = OMNI_R(200.0);
    const omni_real copper = s.energy.copper;
    ck_assert_int_eq(omni_advance_observed(&m, &s, &in, &out), OMNI_OK);
    ck_assert(out.voltage[2] == m.p.supply);
    ck_assert_uint_ne(out.flags & OMNI_FLAG_SATURATED, 0);
    ck_assert(s.energy.copper > copper);
    /* and beyond the current limit: the limit, the flag */
    in.current_set[2] = OMNI_R(1.5);
    {
        omni_params with_limit = m.p;
        with_limit.current_limit = OMNI_R(1.0);
        omni_error e;
        omni_model limited;
        ck_assert_int_eq(omni_model_init(&limited, &with_limit, &e), OMNI_OK);
        ck_assert_int_eq(omni_advance_observed(&limited, &s, &in, &out), OMNI_OK);
    }
    ck_assert_msg(fabs(omni_to_double(out.current[2]) - 1.0) < 1e-5, "a current beyond its limit: %.6f A",
                  omni_to_double(out.current[2]));
    ck_assert_uint_ne(out.flags & OMNI_FLAG_CURRENT_LIMITED, 0);
    in.current_set[2] = OMNI_R(1.5);

    /* every driver off: the robot coasts (the wheels' slip still pushes it
     * until it is gone), no current anywhere, no energy from the supply, and
     * the motion's energy can only fall */
    in.enabled = 0;
    const double before_kinetic = kinetic_energy(&m, &s);
    const omni_real electrical = s.energy.electrical;
    for (int k = 0; k < 100; k++)
        ck_assert_int_eq(omni_step(&m, &s, &in), OMNI_OK);
    ck_assert_int_eq(omni_advance_observed(&m, &s, &in, &out), OMNI_OK);
    for (int i = 0; i < 3; i++)
        ck_assert(out.current[i] == 0);
    ck_assert(s.energy.electrical == electrical);
    const double after_kinetic = kinetic_energy(&m, &s);
    ck_assert_msg(after_kinetic <= before_kinetic && after_kinetic > 0.5 * before_kinetic,
                  "coasting, the kinetic energy went from %.6f J to %.6f J", before_kinetic, after_kinetic);

    omni_inputs bad = in;
    bad.enabled = 1;
    bad.drive[0] = 3;
    const omni_state before = s;
    ck_assert_int_eq(omni_step(&m, &s, &bad), OMNI_ERR_INPUT);
    ck_assert_msg(memcmp(&before, &s, sizeof s) == 0, "the refused step changed the state");
}
END_TEST

/* A step beyond the kernel's formats (a wheel at 200 rad/s, beyond QF_W's
 * 128) is not taken: no Q31.32 kernel takes the rest of it here. The motion
 * stays where it was, the state stays valid, and the robot steps again once
 * the wheel is back within range. */
START_TEST(a_step_beyond_the_formats_is_not_taken)
{
    omni_model m;
    omni_state s;
    omni_inputs in;
    fig5_after(&m, &s, &in, 100);
    s.wheel[0] = OMNI_R(200.0);
    const omni_state before = s;
    /* omni_step: its controller's tick has run (OMNI_ERR_DIVERGED is the
     * advance's: model.h), the motion is where it was */
    ck_assert_int_eq(omni_step(&m, &s, &in), OMNI_ERR_DIVERGED);
    const omni_state ticked = s;
    ck_assert(memcmp(before.pose, s.pose, sizeof s.pose) == 0);
    /* a retry of the advance alone leaves the controller as the tick left it */
    ck_assert_int_eq(omni_advance(&m, &s, &in), OMNI_ERR_DIVERGED);
    ck_assert(memcmp(ticked.integral, s.integral, sizeof s.integral) == 0);
    ck_assert(memcmp(ticked.voltage_cmd, s.voltage_cmd, sizeof s.voltage_cmd) == 0);
    ck_assert(memcmp(ticked.enc_prev, s.enc_prev, sizeof s.enc_prev) == 0);
    ck_assert(memcmp(before.pose, s.pose, sizeof s.pose) == 0);
    ck_assert(memcmp(before.vel, s.vel, sizeof s.vel) == 0);
    ck_assert(memcmp(before.wheel, s.wheel, sizeof s.wheel) == 0);
    ck_assert(memcmp(&before.energy, &s.energy, sizeof s.energy) == 0);
    ck_assert(s.step == before.step);
    ck_assert_int_eq(omni_state_check(&m, &s), OMNI_OK);
    s.wheel[0] = before.wheel[1] < OMNI_R(0.0) ? before.wheel[1] : -before.wheel[1]; /* (wheel 1 turns backwards) */
    for (int k = 0; k < 2000; k++)
        ck_assert_int_eq(omni_step(&m, &s, &in), OMNI_OK);
    ck_assert_msg(fabs(omni_to_double(s.vel[0]) - 2.0) < 0.01, "vx %.4f after the recovery",
                  omni_to_double(s.vel[0]));
}
END_TEST

/* The outputs of a step are the kernel's signals at its start. */
START_TEST(observed_step_reports_its_start)
{
    omni_model m;
    omni_state s, t;
    omni_inputs in;
    omni_outputs seen, stepped;
    memset(&seen, 0, sizeof seen); /* (the padding too: the two are compared byte for byte) */
    memset(&stepped, 0, sizeof stepped);
    fig5_after(&m, &s, &in, 200);
    ck_assert_int_eq(omni_control(&m, &s, &in), OMNI_OK);
    t = s;
    omni_observe(&m, &s, &in, &seen);
    ck_assert_int_eq(omni_advance_observed(&m, &t, &in, &stepped), OMNI_OK);
    ck_assert(memcmp(&seen, &stepped, sizeof seen) == 0);
    ck_assert(t.step == s.step + 1);
}
END_TEST

int main(void)
{
    Suite *suite = suite_create("realtime");
    TCase *tc = tcase_create("profile");
    tcase_set_timeout(tc, 60);
    tcase_add_test(tc, fig5_is_the_fixed_builds);
    tcase_add_test(tc, fig5_near_double);
    tcase_add_loop_test(tc, refuses_what_the_kernel_does_not_take, 0,
                        (int)(sizeof refusals / sizeof refusals[0]));
    tcase_add_test(tc, drive_modes);
    tcase_add_test(tc, a_step_beyond_the_formats_is_not_taken);
    tcase_add_test(tc, observed_step_reports_its_start);
    suite_add_tcase(suite, tc);
    SRunner *runner = srunner_create(suite);
    srunner_run_all(runner, CK_NORMAL);
    const int failed = srunner_ntests_failed(runner);
    srunner_free(runner);
    return failed == 0 ? EXIT_SUCCESS : EXIT_FAILURE;
}
