/* SPDX-License-Identifier: MIT */
/* The team's parts (team.c: set-up and the step; team_contact.c: outlines,
 * contacts and the impulse solver; team_ball.c: the ball on the carpet, the
 * dribbler and the kicker): plane vectors, bodies and contacts, and the
 * functions they share. Not part of the API. */
#ifndef OMNISIM_LIB_TEAM_PARTS_H
#define OMNISIM_LIB_TEAM_PARTS_H

#include <omnisim/team.h>

#include "kernel.h"

#define MAX_BODIES (OMNI_TEAM_MAX_ROBOTS + 1)
#define MAX_CONTACTS 128
#define SOLVER_PASSES 12
#define MAX_BALL_PARTS 64
#define BOUNCE_SPEED OMNI_R(0.01) /* m/s: slower approaches do not bounce (resting contact) */
#define SLOP OMNI_R(1e-4)         /* m: overlap left after the bodies are moved apart */
#define STILL OMNI_R(1e-6)        /* m/s: a ball slower than this rests; a contact point slower rolls */
#define NO_BODY (-1)
#define SETTLED OMNI_R(1e-9)      /* N s: a solver pass that changes the impulses less is the last */

/* ---- plane vectors ------------------------------------------------------------ */

typedef struct {
    omni_real x, y;
} vec2;

OMNI_INLINE vec2 v2(omni_real x, omni_real y)
{
    vec2 v;
    v.x = x;
    v.y = y;
    return v;
}
OMNI_INLINE vec2 v_add(vec2 a, vec2 b) { return v2(a.x + b.x, a.y + b.y); }
OMNI_INLINE vec2 v_sub(vec2 a, vec2 b) { return v2(a.x - b.x, a.y - b.y); }
OMNI_INLINE vec2 v_scale(vec2 a, omni_real k) { return v2(OMNI_MUL(a.x, k), OMNI_MUL(a.y, k)); }
OMNI_INLINE omni_real v_dot(vec2 a, vec2 b) { return OMNI_MUL(a.x, b.x) + OMNI_MUL(a.y, b.y); }
OMNI_INLINE omni_real v_cross(vec2 a, vec2 b) { return OMNI_MUL(a.x, b.y) - OMNI_MUL(a.y, b.x); }
OMNI_INLINE omni_real v_len(vec2 a) { return omni_sqrt(v_dot(a, a)); }
OMNI_INLINE vec2 v_perp(vec2 a) { return v2(-a.y, a.x); }
/* from L to W and back, with the heading's cos c and sin s */
OMNI_INLINE vec2 v_rot(vec2 a, omni_real c, omni_real s)
{
    return v2(OMNI_MUL(c, a.x) - OMNI_MUL(s, a.y), OMNI_MUL(s, a.x) + OMNI_MUL(c, a.y));
}
OMNI_INLINE vec2 v_unrot(vec2 a, omni_real c, omni_real s)
{
    return v2(OMNI_MUL(c, a.x) + OMNI_MUL(s, a.y), OMNI_MUL(c, a.y) - OMNI_MUL(s, a.x));
}
/* a / |a|, or fallback for a vector too short to have a direction */
OMNI_INLINE vec2 v_unit(vec2 a, vec2 fallback)
{
    const omni_real len = v_len(a);
    return len > OMNI_R(1e-9) ? v_scale(a, OMNI_DIV(OMNI_R(1.0), len)) : fallback;
}

/* ---- bodies and contacts ------------------------------------------------------- */

/* A body of the contact solver: a robot (0..robots-1) or the ball (robots). */
typedef struct {
    vec2 pos, vel;   /* W */
    omni_real omega; /* rad/s */
    omni_real c, s;  /* cos and sin of the heading (robots) */
    omni_real inv_mass, inv_inertia;
    vec2 moved;      /* m, what the contacts moved it by */
} body;

typedef struct {
    int a, b;          /* bodies; a may be NO_BODY (a wall, post or net) */
    vec2 point, normal; /* W; the normal pushes b away from a */
    omni_real depth;   /* m, overlap */
    omni_real restitution, friction;
    omni_real target;  /* m/s, normal velocity to reach */
    omni_real mass_n, mass_t;
    omni_real jn, jt;  /* N s, accumulated impulses */
    vec2 arm_a, arm_b; /* m, the point from a's and b's centres (set by the solver) */
    int deepest;       /* the deepest contact of its pair: the one that moves the bodies apart */
} contact;

typedef struct {
    contact c[MAX_CONTACTS];
    int count;
} contact_list;

typedef struct {
    omni_real depth;
    vec2 point, normal; /* normal from the outline outwards, towards the disk */
} hit;

/* ---- team_contact.c ------------------------------------------------------------- */

/* A disk (centre q in W, radius r) against robot k's outline: up to three
 * hits, one per piece of the outline it overlaps; the deepest of count.
 * team_disk_on_robot_exact is the outline's geometry, for a disk whose box
 * overlaps the robot's. */
int team_disk_on_robot_exact(const omni_team_model *tm, int k, const body *rb, vec2 q, omni_real r, hit out[3]);
OMNI_INLINE int team_disk_on_robot(const omni_team_model *tm, int k, const body *rb, vec2 q, omni_real r, hit out[3])
{
    /* (most disks are far from most robots: their boxes first, without a call) */
    const omni_real reach = tm->p.robot[k].shape.radius + r;
    if (omni_fabs(q.x - rb->pos.x) > reach || omni_fabs(q.y - rb->pos.y) > reach)
        return 0;
    return team_disk_on_robot_exact(tm, k, rb, q, r, out);
}
int team_deepest_hit(const hit *h, int count);

/* The contacts of the ball (body index ball) with the robots, walls, posts
 * and nets; of the robots with the field and with each other. Appended to list. */
void team_ball_contacts(const omni_team_model *tm, const body *bodies, int ball, contact_list *list);
void team_robot_contacts(const omni_team_model *tm, const body *bodies, contact_list *list);

/* The velocity of body b's point (W). */
vec2 team_point_velocity(const body *b, vec2 point);

/* Sequential impulses over the list, then the bodies moved apart. */
void team_resolve(body *bodies, contact_list *list);

/* ---- team_ball.c ------------------------------------------------------------------ */

/* The phase of a free ball from its velocity and spin (a rolling ball's spin set to match). */
void team_ball_classify(omni_ball_state *ball, omni_real r);
/* A rolling ball's spin for its velocity. */
void team_ball_spin_rolling(omni_ball_state *ball, omni_real r);
/* The ball over h: free (sliding, rolling, resting), or held with the dribbler's pull. */
void team_ball_free(const omni_team_model *tm, omni_ball_state *ball, omni_real h);
void team_ball_held(const omni_team_model *tm, omni_ball_state *ball, vec2 pull, omni_real floor_share, omni_real h);

/* Robot k's hold point (W). */
vec2 team_hold_point(const omni_team_model *tm, int k, const body *rb);
/* The robot whose dribbler grips the ball now, or -1. */
int team_gripping_robot(const omni_team_model *tm, const omni_team_state *s, const omni_team_inputs *in,
                        const body *bodies);
/* The dribbler's pull on the ball (W), and its reaction and load on robot k's inputs. */
vec2 team_dribbler_pull(const omni_team_model *tm, int k, const body *rb, const omni_ball_state *ball);
void team_dribbler_reaction(const omni_team_model *tm, int k, const body *rb, vec2 pull, omni_inputs *in);
/* Robot k's kick at this step (enum omni_kick_result). */
int team_kick(const omni_team_model *tm, omni_team_state *s, int k, omni_real impulse, body *rb);

#endif
