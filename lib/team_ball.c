/* SPDX-License-Identifier: MIT */
/* The ball on the carpet, the dribbler and the kicker (docs/team.md). */
#include "team_parts.h"

/* ---- the ball on the carpet ----------------------------------------------------------- */

/* The contact point's velocity: v + spin x (0, 0, -r). */
static vec2 ball_slip(const omni_ball_state *ball, omni_real r)
{
    return v2(ball->vel[0] - OMNI_MUL(r, ball->spin[1]), ball->vel[1] + OMNI_MUL(r, ball->spin[0]));
}

void team_ball_spin_rolling(omni_ball_state *ball, omni_real r)
{
    ball->spin[0] = OMNI_DIV(-ball->vel[1], r);
    ball->spin[1] = OMNI_DIV(ball->vel[0], r);
}

/* The phase of a free ball from its velocity and spin. */
void team_ball_classify(omni_ball_state *ball, omni_real r)
{
    const vec2 slip = ball_slip(ball, r);
    if (v_len(slip) > STILL) {
        ball->phase = OMNI_BALL_SLIDING;
    } else if (v_len(v2(ball->vel[0], ball->vel[1])) > STILL) {
        ball->phase = OMNI_BALL_ROLLING;
        team_ball_spin_rolling(ball, r);
    } else {
        ball->phase = OMNI_BALL_RESTING;
        ball->vel[0] = ball->vel[1] = ball->spin[0] = ball->spin[1] = OMNI_R(0.0);
    }
}

/* How long a speed lasts at a deceleration, if that is within left (else
 * left, and *ends 0). */
static omni_real phase_time(omni_real speed, omni_real decel, omni_real left, int *ends)
{
    *ends = decel > OMNI_R(0.0) && OMNI_DIV(speed, decel) <= left;
    return *ends ? OMNI_DIV(speed, decel) : left;
}

/* Constant acceleration a over tau. */
static void ball_accelerate(omni_ball_state *ball, vec2 a, omni_real tau)
{
    const omni_real half_tau2 = OMNI_MUL(OMNI_R(0.5), OMNI_MUL(tau, tau));
    ball->pos[0] += OMNI_MUL(ball->vel[0], tau) + OMNI_MUL(a.x, half_tau2);
    ball->pos[1] += OMNI_MUL(ball->vel[1], tau) + OMNI_MUL(a.y, half_tau2);
    ball->vel[0] += OMNI_MUL(a.x, tau);
    ball->vel[1] += OMNI_MUL(a.y, tau);
}

/* A free ball over h, in closed form: while its contact point slides, the
 * sliding friction mu m g against the slip (a constant direction: the slip
 * shrinks along itself at mu g (1 + 1/f)); then it rolls, decelerated at
 * rolling * g, until it rests. */
void team_ball_free(const omni_team_model *tm, omni_ball_state *ball, omni_real h)
{
    const omni_ball_params *bp = &tm->p.ball_params;
    const omni_real r = bp->radius, g = tm->p.robot[0].model.gravity, f = bp->inertia_factor;
    const vec2 none = v2(OMNI_R(0.0), OMNI_R(0.0));
    omni_real left = h;
    for (int phase_changes = 0; phase_changes < 3 && left > OMNI_R(0.0); phase_changes++) {
        int ends;
        if (ball->phase == OMNI_BALL_SLIDING) {
            const vec2 slip = ball_slip(ball, r);
            const omni_real decel = OMNI_MUL(bp->sliding, g);
            const omni_real shrink = OMNI_MUL(decel, OMNI_R(1.0) + OMNI_DIV(OMNI_R(1.0), f));
            const omni_real tau = phase_time(v_len(slip), shrink, left, &ends);
            const vec2 a = v_scale(v_unit(slip, none), -decel);
            ball_accelerate(ball, a, tau);
            /* I dw/dt = (0, 0, -r) x m a */
            ball->spin[0] += OMNI_DIV(OMNI_MUL(a.y, tau), OMNI_MUL(f, r));
            ball->spin[1] -= OMNI_DIV(OMNI_MUL(a.x, tau), OMNI_MUL(f, r));
            left -= tau;
            if (ends) {
                team_ball_spin_rolling(ball, r);
                ball->phase = v_len(v2(ball->vel[0], ball->vel[1])) > STILL ? OMNI_BALL_ROLLING : OMNI_BALL_RESTING;
            }
        } else if (ball->phase == OMNI_BALL_ROLLING) {
            const vec2 v = v2(ball->vel[0], ball->vel[1]);
            const omni_real decel = OMNI_MUL(bp->rolling, g);
            const omni_real tau = phase_time(v_len(v), decel, left, &ends);
            ball_accelerate(ball, v_scale(v_unit(v, none), -decel), tau);
            left -= tau;
            if (ends) {
                ball->vel[0] = ball->vel[1] = OMNI_R(0.0);
                ball->phase = OMNI_BALL_RESTING;
            }
            team_ball_spin_rolling(ball, r);
        } else {
            break;
        }
    }
    if (ball->phase == OMNI_BALL_RESTING)
        ball->vel[0] = ball->vel[1] = ball->spin[0] = ball->spin[1] = OMNI_R(0.0);
}

/* A held ball over h: the dribbler's pull (constant over the step, as its
 * reaction on the robot is) and rolling resistance on the weight the floor
 * still carries; the dribbler's rollers keep it rolling. */
void team_ball_held(const omni_team_model *tm, omni_ball_state *ball, vec2 pull, omni_real floor_share,
                      omni_real h)
{
    const omni_ball_params *bp = &tm->p.ball_params;
    const omni_real g = tm->p.robot[0].model.gravity;
    vec2 v = v_add(v2(ball->vel[0], ball->vel[1]), v_scale(pull, OMNI_DIV(h, bp->mass)));
    const omni_real speed = v_len(v), slow = OMNI_MUL(OMNI_MUL(OMNI_MUL(bp->rolling, g), floor_share), h);
    v = speed > slow ? v_sub(v, v_scale(v_unit(v, v2(OMNI_R(0.0), OMNI_R(0.0))), slow)) : v2(OMNI_R(0.0), OMNI_R(0.0));
    ball->vel[0] = v.x;
    ball->vel[1] = v.y;
    ball->pos[0] += OMNI_MUL(v.x, h);
    ball->pos[1] += OMNI_MUL(v.y, h);
    team_ball_spin_rolling(ball, bp->radius);
}

/* ---- dribbler and kicker -------------------------------------------------------------- */

vec2 team_hold_point(const omni_team_model *tm, int k, const body *rb)
{
    return v_add(rb->pos, v_rot(v2(tm->mouth[k].hold, OMNI_R(0.0)), rb->c, rb->s));
}

/* The robot whose dribbler grips the ball now: on, not the kicker that
 * just released it, the ball within capture of its hold point; the nearest
 * of those (the first on a tie); -1 for none. */
int team_gripping_robot(const omni_team_model *tm, const omni_team_state *s, const omni_team_inputs *in,
                          const body *bodies)
{
    const vec2 q = v2(s->ball.pos[0], s->ball.pos[1]);
    int best = -1;
    omni_real best_d = OMNI_R(0.0);
    for (int k = 0; k < tm->robots; k++) {
        if (!in->dribble[k] || s->ball.released_by == k)
            continue;
        const omni_real d = v_len(v_sub(q, team_hold_point(tm, k, &bodies[k])));
        if (d <= tm->p.robot[k].dribbler.capture && (best < 0 || d < best_d)) {
            best = k;
            best_d = d;
        }
    }
    return best;
}

/* The dribbler's pull on the ball (W), limited to its force. */
vec2 team_dribbler_pull(const omni_team_model *tm, int k, const body *rb, const omni_ball_state *ball)
{
    const omni_dribbler_params *d = &tm->p.robot[k].dribbler;
    const vec2 hold = team_hold_point(tm, k, rb);
    const vec2 stretch = v_sub(hold, v2(ball->pos[0], ball->pos[1]));
    const vec2 closing = v_sub(team_point_velocity(rb, hold), v2(ball->vel[0], ball->vel[1]));
    vec2 pull = v_add(v_scale(stretch, d->stiffness), v_scale(closing, d->damping));
    const omni_real size = v_len(pull);
    if (size > d->force)
        pull = v_scale(pull, OMNI_DIV(d->force, size));
    return pull;
}

/* What the held ball does to robot k: the pull's reaction at the hold
 * point (force and torque in L), and the load of the ball's weight share
 * and of the reaction's moment at the dribbler's height. */
void team_dribbler_reaction(const omni_team_model *tm, int k, const body *rb, vec2 pull, omni_inputs *in)
{
    const omni_dribbler_params *d = &tm->p.robot[k].dribbler;
    const vec2 on_robot = v_unrot(v_scale(pull, OMNI_R(-1.0)), rb->c, rb->s);
    const omni_real hold = tm->mouth[k].hold;
    const omni_real weight = OMNI_MUL(OMNI_MUL(d->load_share, tm->p.ball_params.mass), tm->p.robot[k].model.gravity);
    in->force[0] += on_robot.x;
    in->force[1] += on_robot.y;
    in->torque += OMNI_MUL(hold, on_robot.y);
    in->load[0] += weight;
    in->load[1] += OMNI_MUL(weight, hold) - OMNI_MUL(on_robot.x, d->height);
    in->load[2] -= OMNI_MUL(on_robot.y, d->height);
}

static uint64_t steps_of(omni_real seconds, omni_real dt)
{
    const omni_real n = omni_floor(OMNI_DIV(seconds, dt) + OMNI_R(0.5));
    return n > OMNI_R(0.0) ? (uint64_t)omni_to_int(n) : 0u;
}

/* Robot k's kick at this step: the ball within reach of the hold point
 * gets the impulse along the heading, the robot its reaction. */
int team_kick(const omni_team_model *tm, omni_team_state *s, int k, omni_real impulse, body *rb)
{
    if (s->step < s->kick_ready[k])
        return OMNI_KICK_CHARGING;
    s->kick_ready[k] = s->step + steps_of(tm->p.robot[k].kicker.recharge, tm->p.robot[0].model.dt);
    omni_ball_state *ball = &s->ball;
    if (!tm->p.ball)
        return OMNI_KICK_NO_BALL;
    const vec2 q = v_unrot(v_sub(v2(ball->pos[0], ball->pos[1]), rb->pos), rb->c, rb->s);
    const vec2 from_hold = v_sub(q, v2(tm->mouth[k].hold, OMNI_R(0.0)));
    if (v_len(from_hold) > tm->p.robot[k].kicker.reach)
        return OMNI_KICK_NO_BALL;
    const vec2 along = v2(rb->c, rb->s);
    ball->vel[0] += OMNI_MUL(along.x, OMNI_DIV(impulse, tm->p.ball_params.mass));
    ball->vel[1] += OMNI_MUL(along.y, OMNI_DIV(impulse, tm->p.ball_params.mass));
    ball->released_by = k;
    ball->holder = -1;
    team_ball_classify(ball, tm->p.ball_params.radius);
    /* the reaction, -impulse along L's x at the ball's point (q) */
    omni_state *st = &s->robot[k];
    st->vel[0] -= OMNI_MUL(impulse, tm->model[k].inv_mass);
    st->vel[2] += OMNI_MUL(OMNI_MUL(q.y, impulse), tm->model[k].inv_inertia);
    rb->vel = v_rot(v2(st->vel[0], st->vel[1]), rb->c, rb->s);
    rb->omega = st->vel[2];
    return OMNI_KICK_BALL;
}
