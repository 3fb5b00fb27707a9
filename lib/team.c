/* SPDX-License-Identifier: MIT */
/* Several robots, a ball and the field on one floor (include/omnisim/team.h,
 * docs/team.md): the set-up and the step; the contacts are in
 * team_contact.c, the ball, dribbler and kicker in team_ball.c. */
#include <stddef.h>

#include "inputs.h"
#include "integrate.h"
#include "param_check.h"
#include "team_parts.h"

/* ---- set-up ---------------------------------------------------------------------------- */

static int team_fail(omni_team_error *err, int robot, const char *section, const char *key, const char *message)
{
    if (err != NULL) {
        err->robot = robot;
        (void)omni_param_fail(&err->error, section, key, 0, message);
    }
    return OMNI_ERR_PARAM;
}

/* The ranges of the team's table, robot by robot (each robot's own entries). */
static int check_ranges(const omni_team_params *p, omni_team_error *err)
{
    for (size_t i = 0; i < omni_team_param_count; i++) {
        const omni_param_info *info = &omni_team_param_table[i];
        const int robots = info->scope == OMNI_SCOPE_TEAM_ROBOT ? p->robots : 1;
        for (int k = 0; k < robots; k++) {
            const double value = omni_team_param_get(info, p, k);
            const char *why = info->kind == OMNI_PARAM_REAL ? omni_param_range_error(info, value) : NULL;
            if (why != NULL)
                return team_fail(err, info->scope == OMNI_SCOPE_TEAM_ROBOT ? k + 1 : 0, info->section, info->key, why);
        }
    }
    return OMNI_OK;
}

static int derive_mouth(omni_team_model *tm, int k, omni_team_error *err)
{
    const omni_body_shape *shape = &tm->p.robot[k].shape;
    const omni_real R = shape->radius, half = OMNI_MUL(OMNI_R(0.5), shape->mouth_width);
    const omni_real r = tm->p.ball_params.radius;
    omni_mouth *m = &tm->mouth[k];
    if (!(half < R))
        return team_fail(err, k + 1, "robot", "mouth_width", "must be less than the robot's diameter");
    m->half_width = half;
    m->front = omni_sqrt(OMNI_MUL(R, R) - OMNI_MUL(half, half));
    m->back = m->front - shape->mouth_depth;
    if (!(m->back > OMNI_R(0.0)))
        return team_fail(err, k + 1, "robot", "mouth_depth", "reaches the robot's centre");
    /* the ball against the back, or, in a narrow mouth, against the corners */
    m->hold = m->back + r;
    if (half < r && half > OMNI_R(0.0)) {
        const omni_real on_corners = m->front + omni_sqrt(OMNI_MUL(r, r) - OMNI_MUL(half, half));
        if (on_corners > m->hold)
            m->hold = on_corners;
    }
    if (!(half > OMNI_R(0.0)))
        m->hold = R + r;
    return OMNI_OK;
}

/* The goals: posts at the goal lines' ends of the goal, a net box behind. */
static void derive_field(omni_team_model *tm)
{
    const omni_field_params *f = &tm->p.field;
    const omni_real half_l = OMNI_MUL(OMNI_R(0.5), f->length), half_g = OMNI_MUL(OMNI_R(0.5), f->goal_width);
    tm->wall_x = half_l + f->margin;
    tm->wall_y = OMNI_MUL(OMNI_R(0.5), f->width) + f->margin;
    tm->segment_count = tm->post_count = 0;
    tm->goal_reach = half_l - f->post_radius;
    if (!(f->goal_width > OMNI_R(0.0))) {
        tm->goal_reach = OMNI_R(1e6); /* (no goals: nothing to reach) */
        return;
    }
    for (int side = -1; side <= 1; side += 2) {
        const omni_real line = side < 0 ? -half_l : half_l, back = side < 0 ? line - f->goal_depth : line + f->goal_depth;
        for (int end = -1; end <= 1; end += 2) {
            const omni_real y = end < 0 ? -half_g : half_g;
            tm->post[tm->post_count][0] = line;
            tm->post[tm->post_count][1] = y;
            tm->post_count++;
            omni_segment *net = &tm->segment[tm->segment_count++];
            net->a[0] = line;
            net->a[1] = y;
            net->b[0] = back;
            net->b[1] = y;
        }
        omni_segment *net = &tm->segment[tm->segment_count++];
        net->a[0] = net->b[0] = back;
        net->a[1] = -half_g;
        net->b[1] = half_g;
    }
}

/* Everything starts apart and within the walls (the ball may touch a
 * mouth's back, as when it is held). */
static int check_start(const omni_team_model *tm, omni_team_error *err)
{
    const omni_team_params *p = &tm->p;
    body start[OMNI_TEAM_MAX_ROBOTS];
    for (int k = 0; k < tm->robots; k++) {
        const omni_real R = p->robot[k].shape.radius;
        start[k].pos = v2(p->robot[k].start[0], p->robot[k].start[1]);
        start[k].c = omni_cos(p->robot[k].start[2]);
        start[k].s = omni_sin(p->robot[k].start[2]);
        if (p->field.walls && (omni_fabs(start[k].pos.x) + R > tm->wall_x || omni_fabs(start[k].pos.y) + R > tm->wall_y))
            return team_fail(err, k + 1, "robot", "x", "puts the robot beyond the field's walls");
        for (int j = 0; j < k; j++)
            if (v_len(v_sub(start[k].pos, start[j].pos)) < R + p->robot[j].shape.radius)
                return team_fail(err, k + 1, "robot", "x", "puts the robot onto another one");
        hit h[3];
        const int n = p->ball ? team_disk_on_robot(tm, k, &start[k], v2(p->ball_params.pos[0], p->ball_params.pos[1]),
                                              p->ball_params.radius, h)
                              : 0;
        if (n > 0 && h[team_deepest_hit(h, n)].depth > SLOP)
            return team_fail(err, 0, "ball", "x", "puts the ball onto a robot");
    }
    if (p->ball && p->field.walls &&
        (omni_fabs(p->ball_params.pos[0]) + p->ball_params.radius > tm->wall_x ||
         omni_fabs(p->ball_params.pos[1]) + p->ball_params.radius > tm->wall_y))
        return team_fail(err, 0, "ball", "x", "puts the ball beyond the field's walls");
    return OMNI_OK;
}

int omni_team_init(omni_team_model *tm, const omni_team_params *p, omni_team_error *err)
{
    if (p->robots < 1 || p->robots > OMNI_TEAM_MAX_ROBOTS)
        return team_fail(err, 0, "team", "robots", "must be 1 to 8");
    tm->p = *p;
    tm->robots = p->robots;
    int rc = check_ranges(p, err);
    if (rc != OMNI_OK)
        return rc;
    for (int k = 0; k < tm->robots; k++) {
        omni_error e;
        if (omni_model_init(&tm->model[k], &p->robot[k].model, &e) != OMNI_OK) {
            if (err != NULL) {
                err->robot = k + 1;
                err->error = e;
            }
            return OMNI_ERR_PARAM;
        }
        if (tm->model[k].p.dt < tm->model[0].p.dt || tm->model[k].p.dt > tm->model[0].p.dt)
            return team_fail(err, k + 1, "sim", "dt", "differs from robot 1's: the team steps together");
        if ((rc = derive_mouth(tm, k, err)) != OMNI_OK)
            return rc;
        /* the pull is applied explicitly, once per step: it must not ring */
        const omni_dribbler_params *d = &p->robot[k].dribbler;
        const omni_real dt = p->robot[0].model.dt, mass = p->ball_params.mass;
        if (OMNI_DIV(OMNI_MUL(d->stiffness, OMNI_MUL(dt, dt)), mass) > OMNI_R(0.5) ||
            OMNI_DIV(OMNI_MUL(d->damping, dt), mass) > OMNI_R(0.5))
            return team_fail(err, k + 1, "dribbler", "stiffness",
                             "is too stiff for sim.dt and the ball's mass (k dt^2 / m and c dt / m at most 0.5)");
    }
    const omni_field_params *f = &p->field;
    if (f->walls && f->goal_width > OMNI_R(0.0) && !(f->goal_depth < f->margin))
        return team_fail(err, 0, "field", "goal_depth", "must be less than field.margin: the net would pass the wall");
    if (f->goal_width > OMNI_R(0.0) && !(f->goal_width < f->width))
        return team_fail(err, 0, "field", "goal_width", "must be less than the field's width");
    tm->ball_inertia = OMNI_MUL(OMNI_MUL(p->ball_params.inertia_factor, p->ball_params.mass),
                                OMNI_MUL(p->ball_params.radius, p->ball_params.radius));
    derive_field(tm);
    const omni_model *models[OMNI_TEAM_MAX_ROBOTS];
    for (int k = 0; k < tm->robots; k++)
        models[k] = &tm->model[k];
    omni_batch_init(&tm->batch, models, tm->robots);
    return check_start(tm, err);
}

void omni_team_reset(const omni_team_model *tm, omni_team_state *s)
{
    static const omni_team_state zero;
    *s = zero;
    for (int k = 0; k < tm->robots; k++) {
        omni_reset(&tm->model[k], &s->robot[k]);
        for (int a = 0; a < 3; a++)
            s->robot[k].pose[a] = tm->p.robot[k].start[a];
    }
    omni_ball_state *ball = &s->ball;
    ball->holder = ball->released_by = -1;
    if (tm->p.ball) {
        for (int a = 0; a < 2; a++) {
            ball->pos[a] = tm->p.ball_params.pos[a];
            ball->vel[a] = tm->p.ball_params.vel[a];
        }
        team_ball_spin_rolling(ball, tm->p.ball_params.radius);
        team_ball_classify(ball, tm->p.ball_params.radius);
    }
}

void omni_team_inputs_init(const omni_team_model *tm, omni_team_inputs *in)
{
    static const omni_team_inputs zero;
    *in = zero;
    for (int k = 0; k < OMNI_TEAM_MAX_ROBOTS; k++)
        omni_inputs_init(&tm->model[k < tm->robots ? k : 0], &in->robot[k]);
}

omni_real omni_team_time(const omni_team_model *tm, const omni_team_state *s)
{
    return omni_time(&tm->model[0], &s->robot[0]);
}

omni_real omni_ball_spin(const omni_ball_state *b)
{
    return v_len(v2(b->spin[0], b->spin[1]));
}

/* ---- the step ---------------------------------------------------------------------------- */

static void robot_body(const omni_team_model *tm, int k, const omni_state *st, body *b)
{
    const omni_heading_trig t = omni_state_trig(st);
    b->pos = v2(st->pose[0], st->pose[1]);
    b->c = t.c;
    b->s = t.s;
    b->vel = v_rot(v2(st->vel[0], st->vel[1]), t.c, t.s);
    b->omega = st->vel[2];
    b->inv_mass = tm->model[k].inv_mass;
    b->inv_inertia = tm->model[k].inv_inertia;
    b->moved = v2(OMNI_R(0.0), OMNI_R(0.0));
}

static void ball_body(const omni_team_model *tm, const omni_ball_state *ball, body *b)
{
    b->pos = v2(ball->pos[0], ball->pos[1]);
    b->vel = v2(ball->vel[0], ball->vel[1]);
    b->omega = b->inv_inertia = OMNI_R(0.0); /* (its spin is not an in-plane rotation) */
    b->c = OMNI_R(1.0);
    b->s = OMNI_R(0.0);
    b->inv_mass = OMNI_DIV(OMNI_R(1.0), tm->p.ball_params.mass);
    b->moved = v2(OMNI_R(0.0), OMNI_R(0.0));
}

/* What the contacts did to robot k's body, back into its state: only a
 * robot that was touched changes, so that one that meets nothing steps
 * exactly as it would alone. */
static void robot_back(omni_state *st, const body *b, vec2 vel_before, omni_real omega_before)
{
    const vec2 dv = v_sub(b->vel, vel_before);
    const omni_real domega = b->omega - omega_before;
    if (omni_fabs(dv.x) > OMNI_R(0.0) || omni_fabs(dv.y) > OMNI_R(0.0) || omni_fabs(domega) > OMNI_R(0.0)) {
        const vec2 dl = v_unrot(dv, b->c, b->s);
        st->vel[0] += dl.x;
        st->vel[1] += dl.y;
        st->vel[2] += domega;
    }
    st->pose[0] += b->moved.x;
    st->pose[1] += b->moved.y;
}

/* The fastest a point of robot k moves, m/s. */
static omni_real robot_speed(const omni_team_model *tm, int k, const body *b)
{
    return v_len(b->vel) + OMNI_MUL(omni_fabs(b->omega), tm->p.robot[k].shape.radius);
}

/* Moves the ball over the step in parts short enough that it cannot pass
 * through anything (a part moves it and the robots together less than half
 * its radius), with its contacts after each part against the robots where
 * they are then; the last part's contacts are everyone's. */
static uint32_t ball_and_contacts(const omni_team_model *tm, omni_team_state *s, body *bodies, const vec2 *start,
                                  int holder, vec2 pull)
{
    const int n = tm->robots, ball = n;
    const omni_real h = tm->p.robot[0].model.dt;
    vec2 vel_before[OMNI_TEAM_MAX_ROBOTS];
    omni_real omega_before[OMNI_TEAM_MAX_ROBOTS];
    omni_real travel = OMNI_R(0.0);
    for (int k = 0; k < n; k++) {
        robot_body(tm, k, &s->robot[k], &bodies[k]);
        vel_before[k] = bodies[k].vel;
        omega_before[k] = bodies[k].omega;
        const omni_real speed = robot_speed(tm, k, &bodies[k]);
        if (speed > travel)
            travel = speed;
    }
    int parts = 1;
    if (tm->p.ball) {
        travel = OMNI_MUL(travel + v_len(v2(s->ball.vel[0], s->ball.vel[1])), h);
        const omni_real reach = OMNI_MUL(OMNI_R(0.5), tm->p.ball_params.radius);
        while (parts < MAX_BALL_PARTS && travel > OMNI_MUL(reach, omni_from_int(parts)))
            parts *= 2;
    }
    const omni_real part = OMNI_DIV(h, omni_from_int(parts));
    uint32_t contacts = 0u;
    for (int j = 1; j <= parts; j++) {
        contact_list list;
        list.count = 0;
        if (tm->p.ball) {
            omni_ball_state *b = &s->ball;
            if (holder >= 0) {
                const omni_real floor_share = OMNI_R(1.0) - tm->p.robot[holder].dribbler.load_share;
                team_ball_held(tm, b, pull, floor_share, part);
            } else {
                team_ball_free(tm, b, part);
            }
            ball_body(tm, b, &bodies[ball]);
            const omni_real frac = OMNI_DIV(omni_from_int(j), omni_from_int(parts));
            if (j < parts) /* the robots where they are at this part's end */
                for (int k = 0; k < n; k++) {
                    const vec2 end = v2(s->robot[k].pose[0], s->robot[k].pose[1]);
                    bodies[k].pos = v_add(v_add(start[k], v_scale(v_sub(end, start[k]), frac)), bodies[k].moved);
                }
            team_ball_contacts(tm, bodies, ball, &list);
        }
        if (j == parts) {
            for (int k = 0; k < n; k++)
                bodies[k].pos = v_add(v2(s->robot[k].pose[0], s->robot[k].pose[1]), bodies[k].moved);
            team_robot_contacts(tm, bodies, &list);
        }
        if (list.count > 0) {
            team_resolve(bodies, &list);
            contacts += (uint32_t)list.count;
            if (tm->p.ball) {
                omni_ball_state *b = &s->ball;
                b->pos[0] = bodies[ball].pos.x;
                b->pos[1] = bodies[ball].pos.y;
                if (omni_fabs(bodies[ball].vel.x - b->vel[0]) > OMNI_R(0.0) ||
                    omni_fabs(bodies[ball].vel.y - b->vel[1]) > OMNI_R(0.0)) {
                    b->vel[0] = bodies[ball].vel.x;
                    b->vel[1] = bodies[ball].vel.y;
                    if (holder < 0)
                        team_ball_classify(b, tm->p.ball_params.radius);
                }
            }
        }
    }
    for (int k = 0; k < n; k++)
        robot_back(&s->robot[k], &bodies[k], vel_before[k], omega_before[k]);
    return contacts;
}

/* Each robot's controller tick, then the robots' steps together in one batch
 * (omnisim/batch.h: each robot's numbers are its omni_advance_observed's);
 * the holder's inputs carry the dribbler's reaction (pull). Every robot's
 * inputs were found fit by the caller; the holder's, with the loads added
 * here, are checked again before any robot ticks. (Inlined: as a call of its
 * own, whose frame moves the kernel's below it, the team's step took 5 % longer.) */
OMNI_KERNEL int step_robots(const omni_team_model *tm, omni_team_state *s, const omni_team_inputs *in, const body *bodies,
                       int holder, vec2 pull, omni_team_outputs *out, int *culprit)
{
    const int n = tm->robots;
    omni_inputs held;
    omni_state *states[OMNI_BATCH_LANES] = {NULL};
    const omni_inputs *inputs[OMNI_BATCH_LANES] = {NULL};
    omni_outputs scratch[OMNI_BATCH_LANES];
    int rc[OMNI_BATCH_LANES];
    for (int k = 0; k < n; k++) {
        states[k] = &s->robot[k];
        inputs[k] = &in->robot[k];
        if (k == holder) {
            held = in->robot[k];
            team_dribbler_reaction(tm, k, &bodies[k], pull, &held);
            if (!omni_inputs_fit(&tm->model[k], &held)) {
                if (culprit != NULL)
                    *culprit = k;
                return OMNI_ERR_INPUT;
            }
            inputs[k] = &held;
        }
    }
    for (int k = 0; k < n; k++)
        omni_control_fitted(&tm->model[k], &s->robot[k], inputs[k]);
    /* The batch points at the models of the struct omni_team_init set up;
     * a team model copied since then steps with a copy pointed at its own. */
    const omni_batch *batch = &tm->batch;
    omni_batch moved;
    if (tm->batch.model[0] != &tm->model[0]) {
        moved = tm->batch;
        for (int k = 0; k < n; k++)
            moved.model[k] = &tm->model[k];
        batch = &moved;
    }
    omni_batch_advance_fitted(batch, states, inputs, out != NULL ? out->robot : scratch, rc, (1u << n) - 1u);
    for (int k = 0; k < n; k++)
        if (rc[k] != OMNI_OK) {
            if (culprit != NULL)
                *culprit = k;
            return rc[k];
        }
    return OMNI_OK;
}

/* (every robot of a team in the one batch) */
typedef char team_fits_one_batch[OMNI_TEAM_MAX_ROBOTS <= OMNI_BATCH_LANES ? 1 : -1];

int omni_team_step(const omni_team_model *tm, omni_team_state *s, const omni_team_inputs *in,
                   omni_team_outputs *out, int *culprit)
{
    const int n = tm->robots;
    for (int k = 0; k < n; k++)
        if (!omni_inputs_fit(&tm->model[k], &in->robot[k]) || !omni_isfinite(in->kick[k]) ||
            in->kick[k] < OMNI_R(0.0)) {
            if (culprit != NULL)
                *culprit = k;
            return OMNI_ERR_INPUT;
        }
    if (out != NULL) {
        out->ball = s->ball;
        out->contacts = 0u;
    }
    body bodies[MAX_BODIES];
    vec2 start[OMNI_TEAM_MAX_ROBOTS];
    for (int k = 0; k < n; k++) {
        robot_body(tm, k, &s->robot[k], &bodies[k]);
        start[k] = bodies[k].pos;
    }

    for (int k = 0; k < n; k++) {
        int result = OMNI_KICK_NONE;
        if (in->kick[k] > OMNI_R(0.0))
            result = team_kick(tm, s, k, in->kick[k], &bodies[k]);
        if (out != NULL)
            out->kick[k] = (unsigned char)result;
    }

    int holder = -1;
    vec2 pull = v2(OMNI_R(0.0), OMNI_R(0.0));
    if (tm->p.ball) {
        omni_ball_state *ball = &s->ball;
        if (ball->released_by >= 0) {
            const int k = ball->released_by;
            const omni_real d = v_len(v_sub(v2(ball->pos[0], ball->pos[1]), team_hold_point(tm, k, &bodies[k])));
            if (d > tm->p.robot[k].dribbler.capture)
                ball->released_by = -1;
        }
        holder = team_gripping_robot(tm, s, in, bodies);
        if (holder >= 0) {
            pull = team_dribbler_pull(tm, holder, &bodies[holder], ball);
            ball->phase = OMNI_BALL_HELD;
        } else if (ball->phase == OMNI_BALL_HELD) {
            team_ball_classify(ball, tm->p.ball_params.radius);
        }
        ball->holder = holder;
    }

    const int rc = step_robots(tm, s, in, bodies, holder, pull, out, culprit);
    if (rc != OMNI_OK)
        return rc;

    const uint32_t contacts = ball_and_contacts(tm, s, bodies, start, holder, pull);
    if (out != NULL)
        out->contacts = contacts;
    s->step++;
    return OMNI_OK;
}
