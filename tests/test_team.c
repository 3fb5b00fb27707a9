/* SPDX-License-Identifier: MIT */
/* The team (omnisim/team.h): the ball's sliding and rolling, the kicker,
 * the dribbler's load on the wheels, contacts that keep momentum and energy
 * when they should and walls that stop a robot, symmetry, determinism, and
 * a robot that meets nothing stepping exactly as it would alone. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <omnisim/team.h>

#include "../lib/team_parts.h"
#include "suites.h"
#include "test_util.h"

static double d(omni_real x)
{
    return omni_to_double(x);
}

/* The team's objects are large: one set per test, on the heap. */
typedef struct {
    omni_team_params p;
    omni_team_model tm;
    omni_team_state s;
    omni_team_inputs in;
    omni_team_outputs out;
} team;

static team *team_new(int robots)
{
    team *t = calloc(1, sizeof *t);
    ck_assert_ptr_nonnull(t);
    omni_team_default_params(&t->p, robots, 3);
    for (int k = 0; k < robots; k++)
        paper_params(&t->p.robot[k].model);
    return t;
}

static void team_start(team *t)
{
    omni_team_error e;
    memset(&e, 0, sizeof e);
    int rc = omni_team_init(&t->tm, &t->p, &e);
    ck_assert_msg(rc == OMNI_OK, "team rejected: robot %d [%s] %s: %s", e.robot, e.error.section, e.error.key,
                  e.error.message);
    omni_team_reset(&t->tm, &t->s);
    omni_team_inputs_init(&t->tm, &t->in);
}

static void team_steps(team *t, int steps)
{
    for (int i = 0; i < steps; i++) {
        int culprit = -1;
        int rc = omni_team_step(&t->tm, &t->s, &t->in, &t->out, &culprit);
        ck_assert_msg(rc == OMNI_OK, "step %d: robot %d failed with %d", i, culprit, rc);
    }
}

/* A floor without traction: the robots glide, drives off, nothing in the
 * wheels or rollers takes energy from the bodies. */
static void glide(omni_params *p)
{
    for (int i = 0; i < p->wheel_count; i++) {
        p->wheel[i].mu_max = OMNI_R(0.0);
        p->wheel[i].damping = OMNI_R(0.0);
    }
    p->roller_damping = OMNI_R(0.0);
}

/* The ball placed at robot k's hold point, at rest. */
static void ball_in_mouth(team *t, int k)
{
    const omni_real *pose = t->p.robot[k].start;
    omni_team_model probe;
    omni_team_error e;
    t->p.ball_params.pos[0] = OMNI_R(50.0); /* out of the way while the mouth is derived */
    t->p.field.walls = 0;
    ck_assert_int_eq(omni_team_init(&probe, &t->p, &e), OMNI_OK);
    double hold = d(probe.mouth[k].hold);
    t->p.ball_params.pos[0] = omni_from_double(d(pose[0]) + hold * cos(d(pose[2])));
    t->p.ball_params.pos[1] = omni_from_double(d(pose[1]) + hold * sin(d(pose[2])));
}

static double ball_speed(const omni_ball_state *b)
{
    return hypot(d(b->vel[0]), d(b->vel[1]));
}

START_TEST(kicked_ball_leaves_at_impulse_over_mass)
{
    team *t = team_new(1);
    ball_in_mouth(t, 0);
    team_start(t);
    ck_assert_int_eq(t->s.ball.phase, OMNI_BALL_RESTING);
    const double impulse = 2.0, mass = d(t->p.ball_params.mass);
    t->in.kick[0] = omni_from_double(impulse);
    team_steps(t, 1);
    ck_assert_int_eq(t->out.kick[0], OMNI_KICK_BALL);
    /* after one step of sliding friction against the kick */
    const double g = d(t->p.robot[0].model.gravity), dt = d(t->p.robot[0].model.dt);
    const double expected = impulse / mass - d(t->p.ball_params.sliding) * g * dt;
    ck_assert_msg(fabs(ball_speed(&t->s.ball) - expected) < TOL3(1e-9, 1e-5, 1e-6), "ball at %.9f m/s, not %.9f",
                  ball_speed(&t->s.ball), expected);
    ck_assert_int_eq(t->s.ball.phase, OMNI_BALL_SLIDING);
    ck_assert_msg(d(t->s.robot[0].vel[0]) < -0.5 * impulse / d(t->p.robot[0].model.mass),
                  "the robot felt no reaction (vx %.6f)", d(t->s.robot[0].vel[0]));
    /* a second kick before the recharge: not fired */
    t->in.kick[0] = omni_from_double(impulse);
    team_steps(t, 1);
    ck_assert_int_eq(t->out.kick[0], OMNI_KICK_CHARGING);
    free(t);
}
END_TEST

START_TEST(kick_without_ball_does_nothing_but_is_reported)
{
    team *t = team_new(1);
    team_start(t);
    const omni_ball_state before = t->s.ball;
    t->in.kick[0] = OMNI_R(3.0);
    team_steps(t, 1);
    ck_assert_int_eq(t->out.kick[0], OMNI_KICK_NO_BALL);
    ck_assert(memcmp(&before, &t->s.ball, sizeof before) == 0);
    ck_assert(fabs(d(t->s.robot[0].vel[0])) < 1e-9);
    free(t);
}
END_TEST

/* A ball kicked without spin slides until its contact point stops, which
 * happens at v0 / (1 + f), then rolls, decelerated at rolling * g. */
START_TEST(ball_slides_then_rolls_at_v0_over_one_plus_f)
{
    team *t = team_new(1);
    t->p.ball_params.pos[0] = OMNI_R(-5.0);
    t->p.robot[0].start[1] = OMNI_R(3.0);
    t->p.field.length = OMNI_R(40.0);
    team_start(t);
    const double v0 = 6.0, f = d(t->p.ball_params.inertia_factor), g = d(t->p.robot[0].model.gravity);
    const double dt = d(t->p.robot[0].model.dt), mu = d(t->p.ball_params.sliding), rho = d(t->p.ball_params.rolling);
    t->s.ball.vel[0] = omni_from_double(v0);
    t->s.ball.spin[0] = t->s.ball.spin[1] = OMNI_R(0.0);
    t->s.ball.phase = OMNI_BALL_SLIDING;
    const double t_roll = v0 / (mu * g * (1.0 + 1.0 / f));
    int step = 0;
    while (t->s.ball.phase == OMNI_BALL_SLIDING && step < 5000) {
        team_steps(t, 1);
        step++;
    }
    ck_assert_int_eq(t->s.ball.phase, OMNI_BALL_ROLLING);
    ck_assert_msg(fabs(step * dt - t_roll) <= dt, "rolls from %.4f s, not %.4f s", step * dt, t_roll);
    /* the speed at the switch, from this step's rolling back to it */
    const double rolled = step * dt - t_roll;
    const double v_switch = ball_speed(&t->s.ball) + rho * g * rolled;
    ck_assert_msg(fabs(v_switch - v0 / (1.0 + f)) < TOL3(1e-9, 1e-4, 1e-6), "rolls at %.9f m/s, not %.9f",
                  v_switch, v0 / (1.0 + f));
    ck_assert(fabs(v0 / (1.0 + f) - 0.6 * v0) < 1e-6); /* the hollow ball: 3/5 */
    const double v1 = ball_speed(&t->s.ball);
    team_steps(t, 500);
    const double decel = (v1 - ball_speed(&t->s.ball)) / (500 * dt);
    ck_assert_msg(fabs(decel - rho * g) < TOL3(1e-9, 1e-3, 1e-5), "rolling deceleration %.9f, not %.9f", decel,
                  rho * g);
    ck_assert_int_eq(t->s.ball.phase, OMNI_BALL_ROLLING);
    /* a rolling ball's spin matches its speed */
    ck_assert(fabs(d(omni_ball_spin(&t->s.ball)) * d(t->p.ball_params.radius) - ball_speed(&t->s.ball)) < 1e-6);
    free(t);
}
END_TEST

static double momentum_x(const team *t)
{
    double sum = 0.0;
    for (int k = 0; k < t->tm.robots; k++) {
        const omni_state *s = &t->s.robot[k];
        const double h = d(s->pose[2]);
        sum += d(t->p.robot[k].model.mass) * (cos(h) * d(s->vel[0]) - sin(h) * d(s->vel[1]));
    }
    return sum;
}

static double kinetic_energy(const team *t)
{
    double sum = 0.0;
    for (int k = 0; k < t->tm.robots; k++) {
        const omni_state *s = &t->s.robot[k];
        const omni_params *p = &t->p.robot[k].model;
        sum += 0.5 * d(p->mass) * (d(s->vel[0]) * d(s->vel[0]) + d(s->vel[1]) * d(s->vel[1])) +
               0.5 * d(p->inertia) * d(s->vel[2]) * d(s->vel[2]);
    }
    return sum;
}

/* Two robots gliding at each other, restitution 1, no friction: momentum and
 * energy are kept, and equal masses swap their velocities. Full circles
 * (no mouth): a central impact. Then with the mouths facing each other,
 * an impact off the centres that sets them turning: still both kept. */
static void head_on(int mouths)
{
    team *t = team_new(2);
    t->p.ball = 0;
    t->p.field.walls = 0;
    t->p.field.goal_width = OMNI_R(0.0);
    t->p.contact.restitution = OMNI_R(1.0);
    t->p.contact.friction = OMNI_R(0.0);
    for (int k = 0; k < 2; k++) {
        glide(&t->p.robot[k].model);
        if (!mouths)
            t->p.robot[k].shape.mouth_width = OMNI_R(0.0);
    }
    t->p.robot[0].start[0] = OMNI_R(-1.0);
    t->p.robot[1].start[0] = OMNI_R(1.0);
    t->p.robot[1].start[1] = omni_from_double(mouths ? 0.05 : 0.0);
    t->p.robot[1].start[2] = omni_from_double(mouths ? TEST_PI : 0.0);
    team_start(t);
    t->s.robot[0].vel[0] = OMNI_R(1.0);
    t->s.robot[1].vel[0] = omni_from_double(mouths ? 1.0 : -1.0); /* towards robot 1 either way */
    for (int k = 0; k < 2; k++) {
        t->in.robot[k].enabled = 0;
        omni_inverse_kinematics(&t->tm.model[k], t->s.robot[k].vel, t->s.robot[k].wheel);
    }
    const double p0 = momentum_x(t), e0 = kinetic_energy(t);
    /* until the contact is over (with the robots turning, the model's own
     * integration of the rotating frame would blur the comparison later) */
    uint32_t contacts = 0u;
    for (int i = 0; i < 1500 && !(contacts > 0u && t->out.contacts == 0u); i++) {
        team_steps(t, 1);
        contacts += t->out.contacts;
    }
    ck_assert_msg(contacts > 0u, "the robots never met");
    const double p1 = momentum_x(t), e1 = kinetic_energy(t);
    /* the impulses keep both exactly; turning robots' steps in their rotating
     * frames keep them to the model's integration error (about 1e-7 here) */
    const double tol = mouths ? TOL3(1e-5, 1e-4, 1e-5) : TOL3(1e-9, 1e-4, 1e-6);
    ck_assert_msg(fabs(p1 - p0) < tol * 17.0, "momentum %.12f before, %.12f after", p0, p1);
    ck_assert_msg(fabs(e1 - e0) < tol * e0, "energy %.12f J before, %.12f J after", e0, e1);
    const double h0 = d(t->s.robot[0].pose[2]);
    const double v0x = cos(h0) * d(t->s.robot[0].vel[0]) - sin(h0) * d(t->s.robot[0].vel[1]);
    if (!mouths)
        ck_assert_msg(fabs(v0x + 1.0) < TOL3(1e-9, 1e-4, 1e-6), "robot 1 at %.9f m/s, not -1", v0x);
    else
        ck_assert_msg(fabs(d(t->s.robot[0].vel[2])) > 1e-3, "an off-centre impact set nothing turning");
    free(t);
}

START_TEST(head_on_elastic_collision_keeps_momentum_and_energy)
{
    head_on(0);
}
END_TEST

START_TEST(off_centre_elastic_collision_keeps_momentum_and_energy)
{
    head_on(1);
}
END_TEST

/* Driven at a wall at 2 m/s for 5 s, the robot stops at it and never passes. */
START_TEST(robot_driven_at_wall_stops_and_never_passes)
{
    team *t = team_new(1);
    t->p.ball = 0;
    t->p.robot[0].start[0] = OMNI_R(0.0);
    t->p.robot[0].start[1] = OMNI_R(-3.0); /* clear of the goal */
    team_start(t);
    t->in.robot[0].setpoint[0] = OMNI_R(2.0);
    const double wall = d(t->tm.wall_x), front = d(t->tm.mouth[0].front);
    double worst = -1e9;
    uint32_t contacts = 0u;
    for (int i = 0; i < 8000; i++) {
        team_steps(t, 1);
        contacts += t->out.contacts;
        double reach = d(t->s.robot[0].pose[0]) + front - wall;
        if (reach > worst)
            worst = reach;
    }
    ck_assert_msg(contacts > 0u, "it never reached the wall");
    ck_assert_msg(worst <= 2e-3, "the robot's front passed the wall by %.6f m", worst);
    const double gap = wall - (d(t->s.robot[0].pose[0]) + front);
    ck_assert_msg(fabs(gap) < 2e-3, "the robot stopped %.6f m short of the wall", gap);
    ck_assert_msg(fabs(d(t->s.robot[0].vel[0])) < 0.05, "still moving at %.6f m/s", d(t->s.robot[0].vel[0]));
    free(t);
}
END_TEST

/* A ball shot into the goal at 12 m/s with a step of 10 ms (12 cm a step,
 * more than its radius) never passes the net: its step is cut into parts. */
START_TEST(fast_ball_does_not_pass_through_the_net)
{
    /* from twelve starts a centimetre apart, so that some step would
     * straddle the net if the step were not cut */
    for (int start = 0; start < 12; start++) {
        team *t = team_new(1);
        t->p.robot[0].model.dt = OMNI_R(0.01);
        t->p.robot[0].model.period = OMNI_R(0.01);
        t->p.robot[0].start[1] = OMNI_R(-4.0);
        t->p.ball_params.pos[0] = omni_from_double(7.0 + 0.01 * start);
        t->p.ball_params.vel[0] = OMNI_R(12.0);
        team_start(t);
        const double back = d(t->p.field.length) / 2 + d(t->p.field.goal_depth), r = d(t->p.ball_params.radius);
        double furthest = -1e9, slowest = 1e9;
        for (int i = 0; i < 100; i++) {
            team_steps(t, 1);
            if (d(t->s.ball.pos[0]) > furthest)
                furthest = d(t->s.ball.pos[0]);
            if (d(t->s.ball.vel[0]) < slowest)
                slowest = d(t->s.ball.vel[0]);
        }
        ck_assert_msg(furthest <= back - r + 1e-3, "start %d: the ball reached x = %.4f m, the net is at %.4f m",
                      start, furthest, back);
        ck_assert_msg(slowest < -1.0, "start %d: the ball did not bounce back (%.3f m/s)", start, slowest);
        free(t);
    }
}
END_TEST

/* A held ball at rest presses load_share of its weight onto the robot at
 * the hold point: the wheels' normal forces change by that load's share,
 * the front wheels' up and the back one's down. */
START_TEST(held_ball_loads_the_front_wheels)
{
    team *t = team_new(1);
    ball_in_mouth(t, 0);
    t->p.robot[0].model.load_mode = OMNI_LOAD_COG;
    team_start(t);
    omni_outputs alone;
    omni_observe(&t->tm.model[0], &t->s.robot[0], &t->in.robot[0], &alone);
    t->in.dribble[0] = 1;
    team_steps(t, 20);
    ck_assert_int_eq(t->out.ball.phase, OMNI_BALL_HELD);
    const omni_model *m = &t->tm.model[0];
    const double fz = d(t->p.robot[0].dribbler.load_share) * d(t->p.ball_params.mass) * d(t->p.robot[0].model.gravity);
    const double hold = d(t->tm.mouth[0].hold);
    double total = 0.0;
    for (int i = 0; i < 3; i++) {
        const double expected = d(m->load_share[i]) * fz - d(m->load_transfer[0][i]) * fz * hold;
        const double change = d(t->out.robot[0].normal[i]) - d(alone.normal[i]);
        ck_assert_msg(fabs(change - expected) < TOL3(1e-6, 1e-3, 1e-5), "wheel %d: %.9f N more, not %.9f", i + 1,
                      change, expected);
        total += change;
    }
    ck_assert(fabs(total - fz) < 1e-4);
    ck_assert(d(t->out.robot[0].normal[0]) > d(alone.normal[0]) && d(t->out.robot[0].normal[1]) > d(alone.normal[1]));
    ck_assert(d(t->out.robot[0].normal[2]) < d(alone.normal[2]));
    free(t);
}
END_TEST

/* Accelerating with the ball held, the robot pulls the ball along: its
 * acceleration changes, its front wheels carry more, and the ball comes along. */
START_TEST(held_ball_changes_the_robots_acceleration)
{
    double accel[2], front_load[2];
    for (int with_ball = 0; with_ball < 2; with_ball++) {
        team *t = team_new(1);
        ball_in_mouth(t, 0);
        if (!with_ball)
            t->p.ball_params.pos[1] = OMNI_R(3.0);
        t->p.robot[0].model.load_mode = OMNI_LOAD_DYNAMIC;
        t->p.robot[0].model.cog_height = OMNI_R(0.1);
        team_start(t);
        t->in.dribble[0] = 1;
        team_steps(t, 10);
        t->in.robot[0].setpoint[0] = OMNI_R(1.0);
        team_steps(t, 60);
        accel[with_ball] = d(t->out.robot[0].accel[0]);
        front_load[with_ball] = d(t->out.robot[0].normal[0]) + d(t->out.robot[0].normal[1]);
        if (with_ball) {
            ck_assert_int_eq(t->s.ball.phase, OMNI_BALL_HELD);
            ck_assert_msg(ball_speed(&t->s.ball) > 0.5 * fabs(d(t->s.robot[0].vel[0])), "the ball stayed behind");
        }
        free(t);
    }
    ck_assert_msg(fabs(accel[1] - accel[0]) > 1e-3, "accelerates at %.6f m/s^2 with the ball, %.6f without",
                  accel[1], accel[0]);
    ck_assert_msg(front_load[1] > front_load[0] + 0.1, "front wheels %.4f N with the ball, %.4f N without",
                  front_load[1], front_load[0]);
}
END_TEST

/* Two identical robots mirrored about the x axis, with mirrored commands,
 * meeting each other on the axis and a ball rolling along it: they stay
 * mirrored. */
START_TEST(mirrored_robots_stay_mirrored)
{
    team *t = team_new(2);
    t->p.robot[0].start[0] = t->p.robot[1].start[0] = OMNI_R(0.0);
    t->p.robot[0].start[1] = OMNI_R(0.8);
    t->p.robot[1].start[1] = OMNI_R(-0.8);
    t->p.robot[0].start[2] = omni_from_double(-TEST_PI / 2);
    t->p.robot[1].start[2] = omni_from_double(TEST_PI / 2);
    t->p.ball_params.pos[0] = OMNI_R(-1.5);
    t->p.ball_params.pos[1] = OMNI_R(0.0);
    t->p.ball_params.vel[0] = OMNI_R(1.5);
    for (int k = 0; k < 2; k++) {
        t->p.robot[k].model.cpr = 0;                     /* (counts of mirrored angles round apart) */
        t->p.robot[k].model.load_mode = OMNI_LOAD_COG; /* (the paper's given loads are not mirrored) */
    }
    team_start(t);
    for (int k = 0; k < 2; k++) {
        const double sign = k == 0 ? 1.0 : -1.0;
        t->in.robot[k].setpoint[0] = OMNI_R(1.0);
        t->in.robot[k].setpoint[1] = omni_from_double(0.2 * sign);
        t->in.robot[k].setpoint[2] = omni_from_double(0.3 * sign);
    }
    uint32_t contacts = 0u, robot_contacts = 0u;
    for (int i = 0; i < 3000; i++) {
        team_steps(t, 1);
        contacts += t->out.contacts;
        const double gap = hypot(d(t->s.robot[0].pose[0]) - d(t->s.robot[1].pose[0]),
                                 d(t->s.robot[0].pose[1]) - d(t->s.robot[1].pose[1]));
        robot_contacts += gap < 0.5 + 1e-3;
        const omni_state *a = &t->s.robot[0], *b = &t->s.robot[1];
        /* (Q31.32 products round down, so a value and its mirror image round
         * one unit apart; the robots' frictional impact amplifies that) */
        const double tol = TOL3(1e-9, 1e-3, 1e-4);
        ck_assert_msg(fabs(d(a->pose[0]) - d(b->pose[0])) < tol && fabs(d(a->pose[1]) + d(b->pose[1])) < tol &&
                          fabs(d(a->pose[2]) + d(b->pose[2])) < tol,
                      "step %d: (%.9f %.9f %.9f) and (%.9f %.9f %.9f) are not mirrored", i, d(a->pose[0]),
                      d(a->pose[1]), d(a->pose[2]), d(b->pose[0]), d(b->pose[1]), d(b->pose[2]));
        ck_assert(fabs(d(t->s.ball.pos[1])) < tol);
    }
    ck_assert_msg(contacts > 0u && robot_contacts > 0u, "nothing met (%u contacts, %u of the robots)", contacts,
                  robot_contacts);
    free(t);
}
END_TEST

/* A deterministic generator for the random teams. */
static double uniform(uint32_t *state)
{
    *state = *state * 1664525u + 1013904223u;
    return (double)(*state >> 8) / 16777216.0;
}

/* How far robots j and k overlap, as the contacts measure it: each one's
 * circle against the other's outline, the shallower. */
static double robots_overlap(const team *t, int j, int k)
{
    body b[2];
    const int who[2] = {j, k};
    for (int i = 0; i < 2; i++) {
        const omni_state *st = &t->s.robot[who[i]];
        memset(&b[i], 0, sizeof b[i]);
        b[i].pos = v2(st->pose[0], st->pose[1]);
        b[i].c = omni_cos(st->pose[2]);
        b[i].s = omni_sin(st->pose[2]);
    }
    hit on_j[3], on_k[3];
    const int nj = team_disk_on_robot(&t->tm, j, &b[0], b[1].pos, t->p.robot[k].shape.radius, on_j);
    const int nk = team_disk_on_robot(&t->tm, k, &b[1], b[0].pos, t->p.robot[j].shape.radius, on_k);
    if (nj == 0 || nk == 0)
        return 0.0;
    const double dj = d(on_j[team_deepest_hit(on_j, nj)].depth), dk = d(on_k[team_deepest_hit(on_k, nk)].depth);
    return dj < dk ? dj : dk;
}

/* Random teams of two to eight robots on a small walled field, driving
 * random commands, dribbling and kicking at random: every step, everything
 * stays finite, inside the walls, and nothing sinks into anything else by
 * more than a centimetre. */
START_TEST(random_teams_keep_their_invariants)
{
    uint32_t seed = 12345u;
    unsigned long contacts = 0, kicked = 0, held = 0;
    /* (fewer in the fixed-point build, whose step is ten times slower) */
    const int trials = (int)TOL3(12, 12, 4);
    for (int trial = 0; trial < trials; trial++) {
        const int robots = 2 + trial % 7;
        team *t = team_new(robots);
        t->p.field.length = OMNI_R(6.0);
        t->p.field.width = OMNI_R(4.0);
        t->p.field.margin = OMNI_R(0.6);
        t->p.field.goal_width = OMNI_R(1.0);
        t->p.field.goal_depth = OMNI_R(0.4);
        for (int k = 0; k < robots; k++) {
            t->p.robot[k].start[0] = omni_from_double(-2.6 + 0.75 * k);
            t->p.robot[k].start[1] = omni_from_double(k % 2 ? 1.0 : -1.0);
            t->p.robot[k].start[2] = omni_from_double(6.28 * uniform(&seed));
        }
        ball_in_mouth(t, 0); /* robot 1 starts with the ball */
        t->p.field.walls = 1;
        team_start(t);
        const double wall_x = d(t->tm.wall_x), wall_y = d(t->tm.wall_y), r = d(t->p.ball_params.radius);
        for (int step = 0; step < 5000; step++) {
            if (step % 500 == 0)
                for (int k = 0; k < robots; k++) {
                    t->in.robot[k].setpoint[0] = omni_from_double(4.0 * uniform(&seed) - 2.0);
                    t->in.robot[k].setpoint[1] = omni_from_double(2.0 * uniform(&seed) - 1.0);
                    t->in.robot[k].setpoint[2] = omni_from_double(6.0 * uniform(&seed) - 3.0);
                    t->in.dribble[k] = step == 0 || uniform(&seed) < 0.5;
                    t->in.kick[k] = uniform(&seed) < 0.3 ? omni_from_double(4.0 * uniform(&seed)) : OMNI_R(0.0);
                }
            team_steps(t, 1);
            contacts += t->out.contacts;
            for (int k = 0; k < robots; k++) {
                kicked += t->out.kick[k] == OMNI_KICK_BALL;
                held += t->out.ball.phase == OMNI_BALL_HELD && k == 0;
                t->in.kick[k] = OMNI_R(0.0);
            }
            const double bx = d(t->s.ball.pos[0]), by = d(t->s.ball.pos[1]);
            ck_assert_msg(isfinite(bx) && isfinite(by) && fabs(bx) + r <= wall_x + 0.01 && fabs(by) + r <= wall_y + 0.01,
                          "trial %d step %d: the ball at (%g, %g)", trial, step, bx, by);
            for (int k = 0; k < robots; k++) {
                const omni_state *a = &t->s.robot[k];
                /* (its least extent: the mouth's corners) */
                const double front = d(t->tm.mouth[k].front);
                const double x = d(a->pose[0]), y = d(a->pose[1]);
                ck_assert_msg(isfinite(x) && isfinite(y) && fabs(x) + front <= wall_x + 0.01 &&
                                  fabs(y) + front <= wall_y + 0.01,
                              "trial %d step %d: robot %d at (%g, %g)", trial, step, k + 1, x, y);
                for (int j = 0; j < k; j++) {
                    const double sink = robots_overlap(t, j, k);
                    ck_assert_msg(sink < 0.01, "trial %d step %d: robots %d and %d overlap by %.4f m", trial, step,
                                  j + 1, k + 1, sink);
                }
            }
        }
        free(t);
    }
    printf("random teams: %lu contacts, %lu kicks, %lu steps with the ball held\n", contacts, kicked, held);
    ck_assert_msg(contacts > 1000 && kicked > 0 && held > 100, "the teams met too little: %lu contacts, %lu kicks, %lu steps held",
                  contacts, kicked, held);
}
END_TEST

/* A busy run twice: the same bytes. */
START_TEST(runs_are_byte_identical)
{
    team *run[2];
    for (int r = 0; r < 2; r++) {
        team *t = run[r] = team_new(3);
        t->p.robot[2].start[1] = OMNI_R(1.0);
        ball_in_mouth(t, 0);
        t->p.field.walls = 1;
        team_start(t);
        t->in.dribble[0] = 1;
        for (int k = 0; k < 3; k++)
            t->in.robot[k].setpoint[0] = omni_from_double(1.0 + 0.3 * k);
        t->in.robot[1].setpoint[2] = OMNI_R(2.0);
        team_steps(t, 800);
        t->in.kick[0] = OMNI_R(2.5);
        team_steps(t, 1500);
    }
    ck_assert(memcmp(&run[0]->s, &run[1]->s, sizeof run[0]->s) == 0);
    free(run[0]);
    free(run[1]);
}
END_TEST

/* One robot and nothing near it steps exactly as it would alone. */
START_TEST(robot_that_meets_nothing_steps_as_alone)
{
    team *t = team_new(1);
    t->p.ball_params.pos[1] = OMNI_R(4.0);
    team_start(t);
    omni_model m;
    omni_state s;
    omni_inputs in;
    start_at_rest(&m, &t->p.robot[0].model, &s, &in);
    s.pose[0] = t->p.robot[0].start[0];
    in.setpoint[0] = t->in.robot[0].setpoint[0] = OMNI_R(1.0);
    in.setpoint[2] = t->in.robot[0].setpoint[2] = OMNI_R(0.5);
    for (int i = 0; i < 2000; i++) {
        ck_assert_int_eq(omni_step(&m, &s, &in), OMNI_OK);
        team_steps(t, 1);
    }
    ck_assert_uint_eq(t->out.contacts, 0u);
    ck_assert(memcmp(&s, &t->s.robot[0], sizeof s) == 0);
    free(t);
}
END_TEST

START_TEST(bad_parameters_name_robot_and_key)
{
    team *t = team_new(2);
    omni_team_error e;
    t->p.robot[1].model.mass = OMNI_R(-1.0);
    ck_assert_int_eq(omni_team_init(&t->tm, &t->p, &e), OMNI_ERR_PARAM);
    ck_assert_int_eq(e.robot, 2);
    ck_assert_str_eq(e.error.key, "mass");
    paper_params(&t->p.robot[1].model);
    t->p.robot[1].start[0] = t->p.robot[0].start[0];
    ck_assert_int_eq(omni_team_init(&t->tm, &t->p, &e), OMNI_ERR_PARAM);
    ck_assert_int_eq(e.robot, 2);
    ck_assert_str_eq(e.error.key, "x");
    t->p.robot[1].start[0] = OMNI_R(-2.0);
    t->p.robot[0].shape.mouth_width = OMNI_R(0.6);
    ck_assert_int_eq(omni_team_init(&t->tm, &t->p, &e), OMNI_ERR_PARAM);
    ck_assert_str_eq(e.error.key, "mouth_width");
    t->p.robot[0].shape.mouth_width = OMNI_R(0.2);
    t->p.robot[0].dribbler.stiffness = OMNI_R(1e6);
    ck_assert_int_eq(omni_team_init(&t->tm, &t->p, &e), OMNI_ERR_PARAM);
    ck_assert_str_eq(e.error.section, "dribbler");
    t->p.robot[0].dribbler.stiffness = OMNI_R(800.0);
    t->p.robots = 9;
    ck_assert_int_eq(omni_team_init(&t->tm, &t->p, &e), OMNI_ERR_PARAM);
    ck_assert_str_eq(e.error.key, "robots");
    free(t);
}
END_TEST

/* A team model copied after omni_team_init (its batch points at the
 * original's robots) steps as the original does, byte for byte, also once
 * the original is gone. */
START_TEST(copied_team_model_steps_as_the_original)
{
    team *t = team_new(3);
    team_start(t);
    for (int k = 0; k < 3; k++)
        t->in.robot[k].setpoint[0] = OMNI_R(0.4) + OMNI_MUL(OMNI_R(0.2), omni_from_int(k));
    team_steps(t, 50);
    team *copy = malloc(sizeof *copy);
    ck_assert_ptr_nonnull(copy);
    *copy = *t;
    team_steps(t, 200);
    team *scribbled = malloc(sizeof *scribbled);
    ck_assert_ptr_nonnull(scribbled);
    *scribbled = *t;
    memset(t, 0xa5, sizeof *t); /* the original's robots are garbage now */
    team_steps(copy, 200);
    ck_assert(memcmp(&copy->s, &scribbled->s, sizeof copy->s) == 0);
    free(scribbled);
    free(copy);
    free(t);
}
END_TEST

START_TEST(bad_inputs_leave_the_team_as_it_was)
{
    team *t = team_new(2);
    team_start(t);
    team_steps(t, 10);
    team *copy = malloc(sizeof *copy);
    ck_assert_ptr_nonnull(copy);
    *copy = *t;
    t->in.robot[1].setpoint[0] = OMNI_NAN;
    int culprit = -1;
    ck_assert_int_eq(omni_team_step(&t->tm, &t->s, &t->in, &t->out, &culprit), OMNI_ERR_INPUT);
    ck_assert_int_eq(culprit, 1);
    ck_assert(memcmp(&t->s, &copy->s, sizeof t->s) == 0);
    free(copy);
    free(t);
}
END_TEST

/* The parameter table: every key found, defaults as documented, ranges kept. */
START_TEST(team_table_sets_and_checks)
{
    team *t = team_new(2);
    const omni_param_info *x = omni_team_param_find("robot", "x");
    ck_assert_ptr_nonnull(x);
    ck_assert_ptr_null(omni_team_param_set(x, &t->p, 1, 2.5));
    ck_assert(fabs(d(t->p.robot[1].start[0]) - 2.5) < 1e-9);
    ck_assert(fabs(d(t->p.robot[0].start[0]) + 1.0) < 1e-9);
    const omni_param_info *walls = omni_team_param_find("field", "walls");
    ck_assert_ptr_nonnull(walls);
    ck_assert_int_eq(t->p.field.walls, 1);
    ck_assert_ptr_nonnull(omni_team_param_set(walls, &t->p, 0, 2.0));
    const omni_param_info *mass = omni_team_param_find("ball", "mass");
    ck_assert(fabs(omni_team_param_get(mass, &t->p, 0) - 0.43) < 1e-6);
    ck_assert_ptr_nonnull(omni_team_param_set(mass, &t->p, 0, -1.0));
    const omni_param_info *heading = omni_team_param_find("robot", "heading_deg");
    ck_assert_ptr_null(omni_team_param_set(heading, &t->p, 0, 90.0));
    ck_assert(fabs(d(t->p.robot[0].start[2]) - TEST_PI / 2) < 1e-6);
    ck_assert_ptr_null(omni_team_param_find("ball", "colour"));
    free(t);
}
END_TEST

Suite *suite_team(void)
{
    Suite *s = suite_create("team");
    TCase *ball = tcase_create("ball");
    tcase_add_test(ball, kicked_ball_leaves_at_impulse_over_mass);
    tcase_add_test(ball, kick_without_ball_does_nothing_but_is_reported);
    tcase_add_test(ball, ball_slides_then_rolls_at_v0_over_one_plus_f);
    tcase_add_test(ball, held_ball_loads_the_front_wheels);
    tcase_add_test(ball, held_ball_changes_the_robots_acceleration);
    suite_add_tcase(s, ball);
    TCase *contacts = tcase_create("contacts");
    tcase_set_timeout(contacts, 120); /* the random teams under the sanitizers */
    tcase_add_test(contacts, head_on_elastic_collision_keeps_momentum_and_energy);
    tcase_add_test(contacts, off_centre_elastic_collision_keeps_momentum_and_energy);
    tcase_add_test(contacts, robot_driven_at_wall_stops_and_never_passes);
    tcase_add_test(contacts, fast_ball_does_not_pass_through_the_net);
    tcase_add_test(contacts, mirrored_robots_stay_mirrored);
    tcase_add_test(contacts, random_teams_keep_their_invariants);
    suite_add_tcase(s, contacts);
    TCase *team_case = tcase_create("team");
    tcase_add_test(team_case, runs_are_byte_identical);
    tcase_add_test(team_case, robot_that_meets_nothing_steps_as_alone);
    tcase_add_test(team_case, bad_parameters_name_robot_and_key);
    tcase_add_test(team_case, bad_inputs_leave_the_team_as_it_was);
    tcase_add_test(team_case, copied_team_model_steps_as_the_original);
    tcase_add_test(team_case, team_table_sets_and_checks);
    suite_add_tcase(s, team_case);
    return s;
}
