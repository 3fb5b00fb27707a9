/* SPDX-License-Identifier: MIT */
/* The batch (omnisim/batch.h): every lane steps exactly as the scalar step,
 * bit for bit, whatever the other lanes hold: robots of other parameters,
 * robots outside the batch's shape, drive modes that send a lane to the
 * scalar step for a while, lanes left out of a step, a lane that diverges. */
#include <stddef.h>
#include <string.h>

#include <omnisim/batch.h>
#include <omnisim/metrics.h>

#include "suites.h"
#include "test_util.h"

enum { LANES = OMNI_BATCH_LANES };

/* The fixed-point build steps every lane alone (batch.h). */
#if defined(OMNI_NUM_FIXED)
#define OMNI_NUM_IS_FIXED 1
#else
#define OMNI_NUM_IS_FIXED 0
#endif

/* The lanes' robots: the paper's, and variants in and out of the batch's shape. */
static void lane_params(int lane, omni_params *p)
{
    paper_params(p);
    p->cpr = 2000;
    switch (lane % 8) {
    case 1: /* a softer carpet, lighter, an ideal encoder, a derivative term (and it starts moving: lane_set_init) */
        p->wheel[0].mu_max = p->wheel[1].mu_max = p->wheel[2].mu_max = OMNI_R(0.6);
        p->mass = OMNI_R(11.0);
        p->cpr = 0;
        p->kd = OMNI_R(0.0003);
        break;
    case 2: /* a steep curve, the loads from the centre of gravity */
        p->friction_k = OMNI_R(400.0);
        p->load_mode = OMNI_LOAD_COG;
        p->cog_x = OMNI_R(0.02);
        break;
    case 3: /* outside the shape: an inductive armature */
        p->inductance = OMNI_R(0.002);
        break;
    case 4: /* outside the shape: four wheels */
        omni_default_params(p, 4);
        break;
    case 5: /* a half step */
        p->dt = OMNI_R(0.0005);
        p->period = OMNI_R(0.001);
        break;
    case 6: /* a derivative term and a ramped set-point */
        p->kd = OMNI_R(0.0005);
        p->accel_limit = OMNI_R(4.0);
        break;
    case 7: /* the open-loop controller (its tick is its own) */
        p->controller_type = OMNI_CONTROLLER_OPEN_LOOP;
        break;
    default:
        break;
    }
}

/* The inputs of lane l at step k: set-points that change, for lanes 1 and 2
 * a while with a wheel off or in current mode (the scalar step's), and extra
 * loads and forces on lanes 2 and 6. */
static void lane_inputs(int lane, long k, omni_inputs *in)
{
    const double phase = (double)(k / 400 + lane);
    in->setpoint[0] = omni_from_double(1.5 * ((long)phase % 3 == 0 ? 1.0 : -0.5));
    in->setpoint[1] = omni_from_double((long)phase % 2 == 0 ? 0.8 : 0.0);
    in->setpoint[2] = omni_from_double((long)phase % 4 == 1 ? 2.5 : -0.3);
    in->drive[1] = (unsigned char)(lane == 1 && k >= 600 && k < 700 ? OMNI_DRIVE_OFF : OMNI_DRIVE_SPEED);
    in->drive[2] = (unsigned char)(lane == 2 && k >= 900 && k < 950 ? OMNI_DRIVE_CURRENT : OMNI_DRIVE_SPEED);
    in->current_set[2] = OMNI_R(1.5);
    in->enabled = !(lane == 0 && k >= 1200 && k < 1250);
    if (lane == 2 && k >= 1500 && k < 1600) /* beyond what the supply can drive: saturated controllers */
        in->setpoint[0] = omni_from_double(6.0);
    /* lane 6 in wheel speeds for a while (its command converted at the switches) */
    in->frame = lane == 6 && k >= 1000 && k < 1400 ? OMNI_FRAME_WHEELS : OMNI_FRAME_LOCAL;
    if (in->frame == OMNI_FRAME_WHEELS) {
        in->setpoint[0] = omni_from_double(8.0);
        in->setpoint[1] = omni_from_double(-3.0);
        in->setpoint[2] = omni_from_double((double)(k % 200) * 0.05);
    }
    /* an extra load on lanes 2 and 6 (as a held ball's), on lane 6 for a
     * while one that lifts a wheel, and a push */
    if (lane == 2 || lane == 6) {
        const double lift = lane == 6 && k >= 300 && k < 500 ? 60.0 : 0.0;
        in->load[0] = omni_from_double(4.0 + 0.002 * (double)(k % 700));
        in->load[1] = omni_from_double(0.4 + lift);
        in->load[2] = omni_from_double(-0.2);
        in->force[0] = omni_from_double(k >= 200 && k < 800 ? 3.0 : 0.0);
        in->torque = omni_from_double(-0.5);
    }
}

static int outputs_equal(const omni_outputs *a, const omni_outputs *b)
{
    /* field by field: the padding after flags is not part of the value */
    return memcmp(a, b, offsetof(omni_outputs, flags)) == 0 && a->flags == b->flags;
}

/* Lane l's signals are those of out, bit for bit. */
static int signals_equal(const omni_batch_signals *sig, int l, const omni_outputs *out)
{
    int same = memcmp(&sig->t[l], &out->t, sizeof out->t) == 0;
    for (int k = 0; k < 3; k++)
        same &= memcmp(&sig->pose[k][l], &out->pose[k], sizeof out->t) == 0 &&
                memcmp(&sig->vel[k][l], &out->vel[k], sizeof out->t) == 0;
    for (int i = 0; i < OMNI_MAX_WHEELS; i++)
        same &= memcmp(&sig->wheel[i][l], &out->wheel[i], sizeof out->t) == 0 &&
                memcmp(&sig->slip[i][l], &out->slip[i], sizeof out->t) == 0 &&
                memcmp(&sig->current[i][l], &out->current[i], sizeof out->t) == 0;
    return same;
}

/* The eight lanes' robots (lane_params) at rest, each twice: batched[l] for
 * the batch, alone[l] for its own scalar step. */
typedef struct {
    omni_model models[LANES];
    const omni_model *mp[LANES];
    omni_state batched[LANES], alone[LANES];
    omni_inputs in[LANES];
    omni_state *sp[LANES];
    const omni_inputs *ip[LANES];
    omni_batch b;
} lane_set;

static int lane_set_init(lane_set *ls)
{
    for (int l = 0; l < LANES; l++) {
        omni_params p;
        lane_params(l, &p);
        make_model(&ls->models[l], &p);
        ls->mp[l] = &ls->models[l];
        omni_reset(&ls->models[l], &ls->batched[l]);
        if (l == 1) { /* moving before the controller's first tick, whose derivative starts from that measure */
            ls->batched[l].vel[0] = OMNI_R(0.4);
            for (int i = 0; i < 3; i++)
                ls->batched[l].wheel[i] = omni_from_double(3.0 * (double)(i + 1));
        }
        ls->alone[l] = ls->batched[l];
        omni_inputs_init(&ls->models[l], &ls->in[l]);
        ls->sp[l] = &ls->batched[l];
        ls->ip[l] = &ls->in[l];
    }
    return omni_batch_init(&ls->b, ls->mp, LANES);
}

START_TEST(batch_lanes_equal_the_scalar_step)
{
    static lane_set ls;
    omni_model *models = ls.models;
    omni_state *batched = ls.batched, *alone = ls.alone;
    omni_inputs *in = ls.in;
    int in_shape = 0;
    for (int l = 0; l < LANES; l++)
        in_shape += l % 8 != 3 && l % 8 != 4;
    ck_assert_int_eq(lane_set_init(&ls), OMNI_NUM_IS_FIXED ? 0 : in_shape);
    long compared = 0;
    for (long k = 0; k < 2000; k++) {
        unsigned active = 0u;
        for (int l = 0; l < LANES; l++) {
            lane_inputs(l, k, &in[l]);
            ck_assert_int_eq(omni_control(&models[l], &batched[l], &in[l]), OMNI_OK);
            ck_assert_int_eq(omni_control(&models[l], &alone[l], &in[l]), OMNI_OK);
            if (!(l == 3 && k % 7 == 0)) /* lane 3 sits some steps out */
                active |= 1u << l;
        }
        omni_outputs out_b[LANES], out_a;
        int rc[LANES];
        omni_batch_advance_observed(&ls.b, ls.sp, ls.ip, out_b, rc, active);
        for (int l = 0; l < LANES; l++) {
            if (!(active & (1u << l)))
                continue;
            const int rc_a = omni_advance_observed(&models[l], &alone[l], &in[l], &out_a);
            ck_assert_msg(rc[l] == rc_a, "lane %d step %ld: rc %d, alone %d", l, k, rc[l], rc_a);
            ck_assert_msg(memcmp(&batched[l], &alone[l], sizeof alone[l]) == 0, "lane %d step %ld: the state differs",
                          l, k);
            ck_assert_msg(outputs_equal(&out_b[l], &out_a), "lane %d step %ld: the outputs differ", l, k);
            compared++;
        }
    }
    ck_assert_int_gt(compared, 2000 * (LANES - 1));
    /* the lanes went somewhere: a run that did nothing would compare trivially */
    ck_assert(omni_to_double(batched[0].pose[0]) != 0.0 && batched[0].substeps > 1000u);
}
END_TEST

/* omni_batch_step_observed is omni_control then omni_advance_observed lane by
 * lane, the inputs checked once, in a batch of count lanes: lane 5's inputs
 * (it steps in the kernel) and lane 4's (it steps alone, outside the shape)
 * are refused for a few steps (a set-point that is not a number), and then
 * neither their states nor their outputs are touched, as omni_control leaves
 * them; nor are those of a lane not in active or beyond count. */
/* held: the lanes held (omni_batch_step_held): their states compared when
 * released, every 331 steps and at the end, and held again; the outputs
 * and return codes at every step. */
static void check_step_against_control(int count, int held)
{
    static lane_set ls;
    static omni_batch_state h;
    omni_model *models = ls.models;
    omni_state *batched = ls.batched, *alone = ls.alone;
    omni_inputs *in = ls.in;
    lane_set_init(&ls);
    ck_assert_int_eq(omni_batch_init(&ls.b, ls.mp, count), OMNI_NUM_IS_FIXED ? 0 : count - 2);
    const omni_state at_rest = batched[LANES - 1];
    int refused = 0;
    static omni_metrics_acc acc_batch[LANES], acc_alone[LANES];
    omni_metrics_acc *accs[LANES];
    for (int l = 0; l < LANES; l++) {
        omni_metrics_init(&acc_batch[l], &models[l], OMNI_R(1.5));
        omni_metrics_init(&acc_alone[l], &models[l], OMNI_R(1.5));
        accs[l] = &acc_batch[l];
    }
    h.held = 0u;
    if (held) {
        omni_batch_hold(&ls.b, &h, ls.sp, 0xFFu);
        /* the lanes with the shape and a PID (not 3 and 4, outside it, nor 7, open loop) */
        ck_assert_uint_eq(h.held, OMNI_NUM_IS_FIXED ? 0u : 0x67u & ((1u << count) - 1u));
    }
    for (long k = 0; k < 1500; k++) {
        /* lane 3 (alone) and lane 5 (held) sit some steps out */
        const unsigned active = (k % 5 == 0 ? 0xF7u : 0xFFu) & (k % 7 == 3 ? 0xDFu : 0xFFu);
        for (int l = 0; l < LANES; l++) {
            lane_inputs(l, k, &in[l]);
            if ((l == 5 && k >= 300 && k < 304) || (l == 4 && k >= 700 && k < 702))
                in[l].setpoint[1] = OMNI_NAN;
        }
        omni_outputs out_b[LANES], out_a, untouched;
        unsigned recorded = 0u;
        memset(out_b, 0xA5, sizeof out_b);
        memset(&untouched, 0xA5, sizeof untouched);
        int rc[LANES];
        for (int l = 0; l < LANES; l++)
            rc[l] = 99;
        /* half the steps with outputs and signals, the others with the signals alone */
        static omni_batch_signals sig; /* (lanes not stepped keep what they held) */
        const int whole = k % 2 == 0;
        if (held)
            omni_batch_step_held(&ls.b, &h, ls.sp, ls.ip, whole ? out_b : NULL, &sig, rc, active);
        else
            omni_batch_step_observed(&ls.b, ls.sp, ls.ip, out_b, rc, active);
        const int compare_states = !held || k % 331 == 0 || k == 1499;
        if (held && compare_states)
            omni_batch_release(&ls.b, &h, ls.sp, 0xFFu);
        for (int l = 0; l < LANES; l++) {
            if (!(active & (1u << l)) || l >= count) {
                ck_assert_msg(rc[l] == 99 && memcmp(&out_b[l], &untouched, sizeof untouched) == 0,
                              "lane %d step %ld: touched though not stepped", l, k);
                continue;
            }
            int rc_a = omni_control(&models[l], &alone[l], &in[l]);
            if (rc_a == OMNI_OK)
                rc_a = omni_advance_observed(&models[l], &alone[l], &in[l], &out_a);
            ck_assert_msg(rc[l] == rc_a, "lane %d step %ld: rc %d, alone %d", l, k, rc[l], rc_a);
            ck_assert_msg(!compare_states || memcmp(&batched[l], &alone[l], sizeof alone[l]) == 0,
                          "lane %d step %ld: the state differs", l, k);
            if (rc_a == OMNI_ERR_INPUT) {
                ck_assert(memcmp(&out_b[l], &untouched, sizeof untouched) == 0);
                refused++;
            } else {
                ck_assert_msg((held && !whole) || outputs_equal(&out_b[l], &out_a),
                              "lane %d step %ld: the outputs differ", l, k);
                if (held) {
                    ck_assert_msg(signals_equal(&sig, l, &out_a), "lane %d step %ld: the signals differ", l, k);
                    omni_metrics_step(&acc_alone[l], &models[l], &in[l], &out_a);
                    recorded |= 1u << l;
                }
            }
        }
        if (held && compare_states && k < 1499)
            omni_batch_hold(&ls.b, &h, ls.sp, 0xFFu);
        if (held)
            omni_metrics_step_lanes(accs, ls.mp, ls.ip, &sig, recorded);
    }
    if (held) /* the metrics from the signals: those from the outputs */
        for (int l = 0; l < count; l++)
            ck_assert_msg(memcmp(&acc_batch[l], &acc_alone[l], sizeof acc_alone[l]) == 0, "lane %d: metrics", l);
    ck_assert_int_eq(refused, 6);
    ck_assert(omni_to_double(batched[0].pose[0]) != 0.0 && batched[0].substeps > 1000u);
    if (count < LANES) /* a lane beyond count is not stepped */
        ck_assert(memcmp(&batched[LANES - 1], &at_rest, sizeof at_rest) == 0);
}

START_TEST(batch_step_is_control_then_advance)
{
    check_step_against_control(LANES, 0);
}
END_TEST

START_TEST(batch_step_of_fewer_lanes_leaves_the_rest_alone)
{
    check_step_against_control(6, 0);
}
END_TEST

/* Held lanes step as the scalar step does, through every mode above: a
 * wheel off or in current mode, the drivers off, the wheels' frame (each
 * sends the lane to the scalar step, released and held again), two steps a
 * controller tick, a derivative term and a ramp, refused inputs. */
START_TEST(batch_held_lanes_step_as_control_then_advance)
{
    check_step_against_control(LANES, 1);
}
END_TEST

START_TEST(batch_held_lanes_of_fewer_lanes_leave_the_rest_alone)
{
    check_step_against_control(6, 1);
}
END_TEST

/* Lanes held and released again before they step are their states, bit
 * for bit: from rest, after steps, and with a heading moved by the caller
 * (its cos and sin no longer the state's), whose cache stays as it was. */
START_TEST(batch_hold_then_release_is_the_state)
{
    static lane_set ls;
    static omni_batch_state h;
    lane_set_init(&ls);
    for (int round = 0; round < 3; round++) {
        if (round == 1)
            for (long k = 0; k < 50; k++)
                for (int l = 0; l < LANES; l++) {
                    lane_inputs(l, k, &ls.in[l]);
                    omni_step(&ls.models[l], &ls.batched[l], &ls.in[l]);
                }
        if (round == 2)
            for (int l = 0; l < LANES; l++)
                ls.batched[l].pose[2] += OMNI_R(0.5);
        for (int l = 0; l < LANES; l++)
            ls.alone[l] = ls.batched[l];
        h.held = 0u;
        omni_batch_hold(&ls.b, &h, ls.sp, 0xFFu);
        ck_assert_uint_eq(h.held, OMNI_NUM_IS_FIXED ? 0u : 0x67u);
        omni_batch_release(&ls.b, &h, ls.sp, 0xFFu);
        ck_assert_uint_eq(h.held, 0u);
        for (int l = 0; l < LANES; l++)
            ck_assert_msg(memcmp(&ls.batched[l], &ls.alone[l], sizeof ls.alone[l]) == 0, "round %d lane %d", round, l);
    }
}
END_TEST

/* Eight of the paper's robots at rest in a batch, all fed one input (vx 2 m/s). */
typedef struct {
    omni_model models[LANES];
    const omni_model *mp[LANES];
    omni_state *sp[LANES];
    const omni_inputs *ip[LANES];
    omni_inputs in;
    omni_batch b;
} paper_set;

static void paper_set_init(paper_set *ps, omni_state batched[LANES])
{
    for (int l = 0; l < LANES; l++) {
        omni_params p;
        paper_params(&p);
        make_model(&ps->models[l], &p);
        ps->mp[l] = &ps->models[l];
        omni_reset(&ps->models[l], &batched[l]);
        ps->sp[l] = &batched[l];
        ps->ip[l] = &ps->in;
    }
    omni_inputs_init(&ps->models[0], &ps->in);
    ps->in.setpoint[0] = OMNI_R(2.0);
    omni_batch_init(&ps->b, ps->mp, LANES);
}

/* Eight of the paper's robots at rest, set off at vx 2 m/s for warmup steps
 * together, then lane odd's body velocity component axis set to value: one
 * step of the batch, and of lane odd alone from the same state (into *alone,
 * its return code the result). */
static int step_with_an_odd_lane(int odd, int axis, omni_real value, int warmup, omni_state batched[LANES],
                                 int rc[LANES], omni_state *alone, int held)
{
    static omni_batch_state h;
    static paper_set ps;
    paper_set_init(&ps, batched);
    omni_model *models = ps.models;
    omni_state **sp = ps.sp;
    const omni_inputs **ip = ps.ip;
    const omni_inputs *in = &ps.in;
    const omni_batch *b = &ps.b;
    const unsigned all = (1u << LANES) - 1u;
    h.held = 0u;
    if (held)
        omni_batch_hold(b, &h, sp, all);
    for (int k = 0; k < warmup; k++) {
        if (held)
            omni_batch_step_held(b, &h, sp, ip, NULL, NULL, rc, all);
        else
            omni_batch_step_observed(b, sp, ip, NULL, rc, all);
        for (int l = 0; l < LANES; l++)
            ck_assert_int_eq(rc[l], OMNI_OK);
    }
    omni_batch_release(b, &h, sp, all);
    batched[odd].vel[axis] = value;
    *alone = batched[odd];
    omni_outputs out[LANES], out_a;
    omni_control(&models[odd], alone, in);
    const int rc_alone = omni_advance_observed(&models[odd], alone, in, &out_a);
    if (held) { /* held again: the lane's first step from its new state */
        omni_batch_hold(b, &h, sp, all);
        omni_batch_step_held(b, &h, sp, ip, out, NULL, rc, all);
        omni_batch_release(b, &h, sp, all);
    } else {
        for (int l = 0; l < LANES; l++)
            omni_control(&models[l], &batched[l], in);
        omni_batch_advance_observed(b, sp, ip, out, rc, all);
    }
    if (omni_isfinite(value)) /* (a NaN's bits are not a value: which operand's a sum passes on is the compiler's) */
        ck_assert(outputs_equal(&out[odd], &out_a));
    return rc_alone;
}

START_TEST(batch_lane_that_diverges_stops_as_alone)
{
    const int held = _i; /* 0: stepped by omni_batch_step_observed, 1: held */
    /* lane 2 is handed a state far beyond any robot: diverged at once, as alone */
    omni_state batched[LANES], alone;
    int rc[LANES];
    const int rc_alone = step_with_an_odd_lane(2, 0, OMNI_R(5e3), 0, batched, rc, &alone, held);
    ck_assert_int_eq(rc[2], rc_alone);
    ck_assert_int_eq(rc[2], OMNI_ERR_DIVERGED);
    ck_assert(memcmp(&batched[2], &alone, sizeof alone) == 0);
    ck_assert_int_eq(rc[0], OMNI_OK);
    ck_assert_int_eq(rc[1], OMNI_OK);
}
END_TEST

/* A lane whose W cannot be factored (a state that is not a number, W
 * factored for the first time) is factored by the scalar code, as alone:
 * the same state, rejected substeps and W included, and the same outcome. */
START_TEST(batch_lane_with_a_singular_w_is_factored_as_alone)
{
    const int held = _i; /* 0: stepped by omni_batch_step_observed, 1: held */
    omni_state batched[LANES], alone;
    int rc[LANES];
    const int rc_alone = step_with_an_odd_lane(4, 1, OMNI_NAN, 0, batched, rc, &alone, held);
    ck_assert_int_eq(rc[4], rc_alone);
    ck_assert_int_eq(rc[4], OMNI_ERR_DIVERGED);
    ck_assert_int_eq(batched[4].w_cache.invertible, 0);
    ck_assert(memcmp(&batched[4], &alone, sizeof alone) == 0);
    for (int l = 0; l < LANES; l++)
        if (l != 4) {
            ck_assert_int_eq(rc[l], OMNI_OK);
            ck_assert_int_eq(batched[l].w_cache.invertible, 1);
        }
}
END_TEST

/* A lane whose W overflows (a finite state, but a spin so large that the
 * Schur complement's determinant is not), after steps with a good W: its W
 * factored by the scalar code (singular), and the step as alone. (Such a spin
 * is absurd, so the step diverges and keeps its last good state whichever W
 * the lane then used: W overflows only there.) */
#if !defined(OMNI_NUM_FIXED) /* (a Q31.32 value ends at 2^31: its W does not overflow so) */
START_TEST(batch_lane_with_an_overflowing_w_is_factored_as_alone)
{
    const int held = _i; /* 0: stepped by omni_batch_step_observed, 1: held */
    omni_state batched[LANES], alone;
    int rc[LANES];
#if defined(OMNI_NUM_FLOAT)
    const omni_real spin = OMNI_R(1e30);
#else
    const omni_real spin = OMNI_R(1e200);
#endif
    const int rc_alone = step_with_an_odd_lane(6, 2, spin, 20, batched, rc, &alone, held);
    ck_assert_int_eq(rc[6], rc_alone);
    ck_assert_int_eq(batched[6].w_cache.invertible, 0);
    ck_assert(memcmp(&batched[6], &alone, sizeof alone) == 0);
    for (int l = 0; l < LANES; l++)
        if (l != 6)
            ck_assert_int_eq(rc[l], OMNI_OK);
}
END_TEST
#endif

/* Held lanes keep their W when another lane's is factored by the scalar code
 * (a state that is not a number) while one of them sits the step out: the
 * others step on as alone, bit for bit, through 200 more steps; and a lane
 * the caller does not hold stays its own. */
START_TEST(batch_held_lanes_keep_their_w_when_one_is_factored_alone)
{
    static omni_state batched[LANES], twin_on, twin_out;
    static omni_batch_state h;
    static paper_set ps;
    paper_set_init(&ps, batched);
    const omni_batch *b = &ps.b;
    twin_on = twin_out = batched[0];
    const unsigned all = (1u << LANES) - 1u, unheld = 1u << 7;
    h.held = 0u;
    omni_batch_hold(b, &h, ps.sp, all & ~unheld);
    int rc[LANES];
    for (int k = 0; k < 230; k++) {
        unsigned active = all;
        if (k == 30) { /* lane 4 handed a state that is not a number, lane 2 sitting out */
            omni_batch_release(b, &h, ps.sp, 1u << 4);
            batched[4].vel[1] = OMNI_NAN;
            omni_batch_hold(b, &h, ps.sp, 1u << 4);
            active &= ~(1u << 2);
        }
        if (k > 30)
            active &= ~(1u << 4);
        omni_batch_step_held(b, &h, ps.sp, ps.ip, NULL, NULL, rc, active);
        ck_assert_int_eq(omni_step(&ps.models[0], &twin_on, &ps.in), OMNI_OK);
        if (k != 30)
            ck_assert_int_eq(omni_step(&ps.models[0], &twin_out, &ps.in), OMNI_OK);
        for (int l = 0; l < LANES; l++)
            if (active & (1u << l))
                ck_assert_msg(rc[l] == (l == 4 && k == 30 ? OMNI_ERR_DIVERGED : OMNI_OK), "lane %d step %d: rc %d", l, k,
                              rc[l]);
    }
    ck_assert_uint_eq(h.held & unheld, 0u); /* never held: stepped in its own state */
    ck_assert(memcmp(&batched[7], &twin_on, sizeof twin_on) == 0);
    omni_batch_release(b, &h, ps.sp, all);
    for (int l = 0; l < LANES; l++) {
        if (l == 4)
            continue;
        const omni_state *twin = l == 2 ? &twin_out : &twin_on;
        ck_assert_msg(memcmp(&batched[l], twin, sizeof *twin) == 0, "lane %d differs from its twin", l);
    }
    ck_assert(batched[0].w_cache.factorizations > 10u);
}
END_TEST

START_TEST(batch_init_refuses_a_bad_count)
{
    omni_model m;
    omni_params p;
    paper_params(&p);
    make_model(&m, &p);
    const omni_model *mp[LANES + 1];
    for (int l = 0; l <= LANES; l++)
        mp[l] = &m;
    omni_batch b;
    ck_assert_int_eq(omni_batch_init(&b, mp, 0), OMNI_ERR_PARAM);
    ck_assert_int_eq(omni_batch_init(&b, mp, LANES + 1), OMNI_ERR_PARAM);
    ck_assert_int_eq(omni_batch_init(&b, mp, 1), OMNI_NUM_IS_FIXED ? 0 : 1);
}
END_TEST

Suite *suite_batch(void)
{
    Suite *s = suite_create("batch");
    TCase *tc = tcase_create("batch");
    tcase_set_timeout(tc, 60);
    tcase_add_test(tc, batch_lanes_equal_the_scalar_step);
    tcase_add_test(tc, batch_step_is_control_then_advance);
    tcase_add_test(tc, batch_step_of_fewer_lanes_leaves_the_rest_alone);
    tcase_add_test(tc, batch_held_lanes_step_as_control_then_advance);
    tcase_add_test(tc, batch_held_lanes_of_fewer_lanes_leave_the_rest_alone);
    tcase_add_test(tc, batch_hold_then_release_is_the_state);
    tcase_add_test(tc, batch_held_lanes_keep_their_w_when_one_is_factored_alone);
    tcase_add_loop_test(tc, batch_lane_that_diverges_stops_as_alone, 0, 2);
    tcase_add_loop_test(tc, batch_lane_with_a_singular_w_is_factored_as_alone, 0, 2);
#if !defined(OMNI_NUM_FIXED)
    tcase_add_loop_test(tc, batch_lane_with_an_overflowing_w_is_factored_as_alone, 0, 2);
#endif
    tcase_add_test(tc, batch_init_refuses_a_bad_count);
    suite_add_tcase(s, tc);
    return s;
}
