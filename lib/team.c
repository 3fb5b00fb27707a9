/* SPDX-License-Identifier: MIT */
/* Several robots, a ball and the field on one floor (include/omnisim/team.h,
 * docs/team.md): the ball's motion on the carpet, the dribbler and the
 * kicker, and the contacts between robots, ball, walls, posts and nets. */
#include <stddef.h>

#include <omnisim/team.h>

#include "inputs.h"
#include "integrate.h"
#include "kernel.h"
#include "param_check.h"

#define MAX_BODIES (OMNI_TEAM_MAX_ROBOTS + 1)
#define MAX_CONTACTS 128
#define SOLVER_PASSES 12
#define MAX_BALL_PARTS 64
#define BOUNCE_SPEED OMNI_R(0.01) /* m/s: slower approaches do not bounce (resting contact) */
#define SLOP OMNI_R(1e-4)         /* m: overlap left after the bodies are moved apart */
#define STILL OMNI_R(1e-6)        /* m/s: a ball slower than this rests; a contact point slower rolls */
#define NO_BODY (-1)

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
static vec2 v_unit(vec2 a, vec2 fallback)
{
    const omni_real len = v_len(a);
    return len > OMNI_R(1e-9) ? v_scale(a, OMNI_DIV(OMNI_R(1.0), len)) : fallback;
}

/* ---- outlines ------------------------------------------------------------------ */

/* A robot's outline is the union of up to three convex pieces, each its
 * circle cut by one half-plane a . p <= b (in L): behind the mouth's back,
 * and the two horns beside the mouth. */
typedef struct {
    vec2 a;
    omni_real b;
} half_plane;

static int robot_pieces(const omni_mouth *mouth, half_plane piece[3])
{
    piece[0].a = v2(OMNI_R(1.0), OMNI_R(0.0));
    piece[0].b = mouth->back;
    if (!(mouth->half_width > OMNI_R(0.0)))
        return 1;
    piece[1].a = v2(OMNI_R(0.0), OMNI_R(-1.0));
    piece[1].b = -mouth->half_width;
    piece[2].a = v2(OMNI_R(0.0), OMNI_R(1.0));
    piece[2].b = -mouth->half_width;
    return 3;
}

/* The corners where a piece's chord meets its circle; 0 if the chord misses it. */
static int piece_corners(omni_real R, half_plane h, vec2 corner[2])
{
    const omni_real rest = OMNI_MUL(R, R) - OMNI_MUL(h.b, h.b);
    if (!(rest > OMNI_R(0.0)))
        return 0;
    const vec2 mid = v_scale(h.a, h.b), along = v_scale(v_perp(h.a), omni_sqrt(rest));
    corner[0] = v_add(mid, along);
    corner[1] = v_sub(mid, along);
    return 2;
}

/* The point of a piece's boundary nearest q (all in L), and whether q lies
 * inside the piece. The nearest boundary point is the radial projection
 * onto the circle, the projection onto the chord, or a corner, whichever of
 * those that lie on the boundary is the nearest. */
static vec2 piece_nearest(vec2 q, omni_real R, half_plane h, int *inside)
{
    const omni_real R2 = OMNI_MUL(R, R);
    *inside = v_dot(q, q) <= R2 && v_dot(h.a, q) <= h.b;
    vec2 candidate[4];
    int count = 0;
    const vec2 radial = v_scale(v_unit(q, v2(OMNI_R(1.0), OMNI_R(0.0))), R);
    if (v_dot(h.a, radial) <= h.b)
        candidate[count++] = radial;
    const vec2 chord = v_sub(q, v_scale(h.a, v_dot(h.a, q) - h.b));
    if (v_dot(chord, chord) <= R2)
        candidate[count++] = chord;
    count += piece_corners(R, h, &candidate[count]);
    vec2 best = radial;
    omni_real best_d2 = OMNI_R(-1.0);
    for (int k = 0; k < count; k++) {
        const vec2 d = v_sub(candidate[k], q);
        const omni_real d2 = v_dot(d, d);
        if (best_d2 < OMNI_R(0.0) || d2 < best_d2) {
            best = candidate[k];
            best_d2 = d2;
        }
    }
    return best;
}

/* The point of a piece farthest along direction d (in L). */
static vec2 piece_support(omni_real R, half_plane h, vec2 d)
{
    const vec2 tip = v_scale(d, R);
    if (v_dot(h.a, tip) <= h.b)
        return tip;
    vec2 corner[2];
    if (piece_corners(R, h, corner) == 0)
        return v_scale(h.a, h.b);
    return v_dot(corner[0], d) >= v_dot(corner[1], d) ? corner[0] : corner[1];
}

/* ---- bodies and contacts ------------------------------------------------------- */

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

/* A disk (centre q in W, radius r) against robot k's outline: up to three
 * hits, one per piece it overlaps. */
static int disk_on_robot(const omni_team_model *tm, int k, const body *rb, vec2 q, omni_real r, hit out[3])
{
    const omni_real R = tm->p.robot[k].shape.radius;
    const vec2 rel = v_sub(q, rb->pos);
    if (v_dot(rel, rel) > OMNI_MUL(R + r, R + r))
        return 0;
    const vec2 ql = v_unrot(rel, rb->c, rb->s);
    half_plane piece[3];
    const int pieces = robot_pieces(&tm->mouth[k], piece);
    int count = 0;
    for (int i = 0; i < pieces; i++) {
        int inside;
        const vec2 p = piece_nearest(ql, R, piece[i], &inside);
        const vec2 gap = v_sub(ql, p);
        const omni_real dist = v_len(gap);
        const omni_real depth = inside ? r + dist : r - dist;
        if (!(depth > OMNI_R(0.0)))
            continue;
        vec2 n = inside ? v_scale(gap, OMNI_R(-1.0)) : gap;
        n = v_unit(n, v_unit(ql, v2(OMNI_R(1.0), OMNI_R(0.0))));
        out[count].depth = depth;
        out[count].point = v_add(rb->pos, v_rot(p, rb->c, rb->s));
        out[count].normal = v_rot(n, rb->c, rb->s);
        count++;
    }
    return count;
}

static int deepest_hit(const hit *h, int count)
{
    int best = 0;
    for (int i = 1; i < count; i++)
        if (h[i].depth > h[best].depth)
            best = i;
    return best;
}

static void add_contact(contact_list *list, int a, int b, vec2 point, vec2 normal, omni_real depth,
                        omni_real restitution, omni_real friction, int deepest)
{
    if (list->count >= MAX_CONTACTS)
        return;
    contact *c = &list->c[list->count++];
    c->a = a;
    c->b = b;
    c->point = point;
    c->normal = normal;
    c->depth = depth;
    c->restitution = restitution;
    c->friction = friction;
    c->target = c->mass_n = c->mass_t = c->jn = c->jt = OMNI_R(0.0);
    c->deepest = deepest;
}

/* A disk body (robot k's or the ball) against a straight net from a to b. */
static int disk_on_segment(vec2 q, omni_real r, const omni_segment *seg, hit *out)
{
    const vec2 a = v2(seg->a[0], seg->a[1]), ab = v_sub(v2(seg->b[0], seg->b[1]), a);
    const omni_real len2 = v_dot(ab, ab);
    omni_real t = len2 > OMNI_R(0.0) ? OMNI_DIV(v_dot(v_sub(q, a), ab), len2) : OMNI_R(0.0);
    t = omni_clamp(t, OMNI_R(0.0), OMNI_R(1.0));
    const vec2 p = v_add(a, v_scale(ab, t)), gap = v_sub(q, p);
    const omni_real dist = v_len(gap);
    if (!(dist < r))
        return 0;
    out->depth = r - dist;
    out->point = p;
    out->normal = v_unit(gap, v_unit(v_perp(ab), v2(OMNI_R(1.0), OMNI_R(0.0))));
    return 1;
}

/* The walls' faces: outward normal and where the face lies along it. */
static int wall_faces(const omni_team_model *tm, vec2 normal[4], omni_real at[4])
{
    if (!tm->p.field.walls)
        return 0;
    normal[0] = v2(OMNI_R(1.0), OMNI_R(0.0));
    normal[1] = v2(OMNI_R(-1.0), OMNI_R(0.0));
    normal[2] = v2(OMNI_R(0.0), OMNI_R(1.0));
    normal[3] = v2(OMNI_R(0.0), OMNI_R(-1.0));
    at[0] = at[1] = tm->wall_x;
    at[2] = at[3] = tm->wall_y;
    return 4;
}

/* Robot k against the walls, the posts and the nets. */
static void robot_on_field(const omni_team_model *tm, int k, const body *rb, contact_list *list)
{
    const omni_real e = tm->p.contact.restitution, mu = tm->p.contact.friction;
    const omni_real R = tm->p.robot[k].shape.radius;
    vec2 normal[4];
    omni_real at[4];
    const int faces = wall_faces(tm, normal, at);
    half_plane piece[3];
    const int pieces = robot_pieces(&tm->mouth[k], piece);
    for (int w = 0; w < faces; w++) {
        if (v_dot(normal[w], rb->pos) + R <= at[w])
            continue;
        const vec2 d = v_unrot(normal[w], rb->c, rb->s);
        vec2 far = piece_support(R, piece[0], d);
        for (int i = 1; i < pieces; i++) {
            const vec2 p = piece_support(R, piece[i], d);
            if (v_dot(p, d) > v_dot(far, d))
                far = p;
        }
        const vec2 point = v_add(rb->pos, v_rot(far, rb->c, rb->s));
        const omni_real depth = v_dot(normal[w], point) - at[w];
        if (depth > OMNI_R(0.0))
            add_contact(list, NO_BODY, k, point, v_scale(normal[w], OMNI_R(-1.0)), depth, e, mu, 1);
    }
    for (int i = 0; i < tm->post_count; i++) {
        hit h[3];
        const int n = disk_on_robot(tm, k, rb, v2(tm->post[i][0], tm->post[i][1]), tm->p.field.post_radius, h);
        for (int j = 0; j < n; j++)
            add_contact(list, NO_BODY, k, h[j].point, v_scale(h[j].normal, OMNI_R(-1.0)), h[j].depth, e, mu,
                        j == deepest_hit(h, n));
    }
    for (int i = 0; i < tm->segment_count; i++) {
        hit h;
        if (disk_on_segment(rb->pos, R, &tm->segment[i], &h))
            add_contact(list, NO_BODY, k, h.point, h.normal, h.depth, e, mu, 1);
    }
}

/* Robots j and k: each one's circle against the other's outline, each
 * overestimating only where its own mouth is. The contact is the two
 * findings' mean (normal, point), at the shallower depth: the same whichever
 * robot is named first, so that mirrored robots meet mirrored (none if
 * either finds no overlap). */
static void robot_on_robot(const omni_team_model *tm, int j, int k, const body *bj, const body *bk,
                           contact_list *list)
{
    hit on_j[3], on_k[3];
    const int nj = disk_on_robot(tm, j, bj, bk->pos, tm->p.robot[k].shape.radius, on_j);
    if (nj == 0)
        return;
    const int nk = disk_on_robot(tm, k, bk, bj->pos, tm->p.robot[j].shape.radius, on_k);
    if (nk == 0)
        return;
    const hit *hj = &on_j[deepest_hit(on_j, nj)], *hk = &on_k[deepest_hit(on_k, nk)];
    const vec2 normal = v_unit(v_sub(hj->normal, hk->normal), hj->normal);
    const vec2 point = v_scale(v_add(hj->point, hk->point), OMNI_R(0.5));
    const omni_real depth = hj->depth < hk->depth ? hj->depth : hk->depth;
    add_contact(list, j, k, point, normal, depth, tm->p.contact.restitution, tm->p.contact.friction, 1);
}

/* The ball (body index ball) against the robots, walls, posts and nets. */
static void ball_on_everything(const omni_team_model *tm, const body *bodies, int ball, contact_list *list)
{
    const omni_real r = tm->p.ball_params.radius, e = tm->p.ball_params.restitution, mu = tm->p.contact.friction;
    const vec2 q = bodies[ball].pos;
    for (int k = 0; k < tm->robots; k++) {
        hit h[3];
        const int n = disk_on_robot(tm, k, &bodies[k], q, r, h);
        for (int i = 0; i < n; i++)
            add_contact(list, k, ball, h[i].point, h[i].normal, h[i].depth, e, mu, i == deepest_hit(h, n));
    }
    vec2 normal[4];
    omni_real at[4];
    const int faces = wall_faces(tm, normal, at);
    for (int w = 0; w < faces; w++) {
        const omni_real depth = v_dot(normal[w], q) + r - at[w];
        if (depth > OMNI_R(0.0))
            add_contact(list, NO_BODY, ball, v_add(q, v_scale(normal[w], r)), v_scale(normal[w], OMNI_R(-1.0)),
                        depth, e, mu, 1);
    }
    for (int i = 0; i < tm->post_count; i++) {
        const vec2 post = v2(tm->post[i][0], tm->post[i][1]), gap = v_sub(q, post);
        const omni_real dist = v_len(gap), depth = r + tm->p.field.post_radius - dist;
        if (depth > OMNI_R(0.0)) {
            const vec2 n = v_unit(gap, v2(OMNI_R(1.0), OMNI_R(0.0)));
            add_contact(list, NO_BODY, ball, v_add(post, v_scale(n, tm->p.field.post_radius)), n, depth, e, mu, 1);
        }
    }
    for (int i = 0; i < tm->segment_count; i++) {
        hit h;
        if (disk_on_segment(q, r, &tm->segment[i], &h))
            add_contact(list, NO_BODY, ball, h.point, h.normal, h.depth, e, mu, 1);
    }
}

/* ---- the impulse solver ----------------------------------------------------------- */

static vec2 point_velocity(const body *b, vec2 point)
{
    const vec2 r = v_sub(point, b->pos);
    return v_add(b->vel, v_scale(v_perp(r), b->omega));
}

static vec2 relative_velocity(const body *bodies, const contact *c)
{
    vec2 v = point_velocity(&bodies[c->b], c->point);
    if (c->a != NO_BODY)
        v = v_sub(v, point_velocity(&bodies[c->a], c->point));
    return v;
}

static void push(body *b, vec2 point, vec2 impulse)
{
    b->vel = v_add(b->vel, v_scale(impulse, b->inv_mass));
    b->omega += OMNI_MUL(b->inv_inertia, v_cross(v_sub(point, b->pos), impulse));
}

static void apply_impulse(body *bodies, const contact *c, vec2 impulse)
{
    push(&bodies[c->b], c->point, impulse);
    if (c->a != NO_BODY)
        push(&bodies[c->a], c->point, v_scale(impulse, OMNI_R(-1.0)));
}

/* 1 / (the inverse effective mass along direction d at the contact). */
static omni_real effective_mass(const body *bodies, const contact *c, vec2 d)
{
    const body *b = &bodies[c->b];
    const omni_real rb = v_cross(v_sub(c->point, b->pos), d);
    omni_real k = b->inv_mass + OMNI_MUL(b->inv_inertia, OMNI_MUL(rb, rb));
    if (c->a != NO_BODY) {
        const body *a = &bodies[c->a];
        const omni_real ra = v_cross(v_sub(c->point, a->pos), d);
        k += a->inv_mass + OMNI_MUL(a->inv_inertia, OMNI_MUL(ra, ra));
    }
    return k > OMNI_R(0.0) ? OMNI_DIV(OMNI_R(1.0), k) : OMNI_R(0.0);
}

/* Sequential impulses in the list's order: each contact's normal impulse
 * (never pulling) towards its target, bouncing approaches at restitution;
 * its friction impulse within mu times the normal one. Then the bodies
 * moved apart along each pair's deepest contact, by their inverse masses. */
static void resolve(body *bodies, contact_list *list)
{
    for (int i = 0; i < list->count; i++) {
        contact *c = &list->c[i];
        const omni_real vn = v_dot(relative_velocity(bodies, c), c->normal);
        c->target = vn < -BOUNCE_SPEED ? OMNI_MUL(-c->restitution, vn) : OMNI_R(0.0);
        c->mass_n = effective_mass(bodies, c, c->normal);
        c->mass_t = effective_mass(bodies, c, v_perp(c->normal));
    }
    for (int pass = 0; pass < SOLVER_PASSES; pass++) {
        for (int i = 0; i < list->count; i++) {
            contact *c = &list->c[i];
            const vec2 t = v_perp(c->normal);
            vec2 v = relative_velocity(bodies, c);
            omni_real jn = c->jn + OMNI_MUL(c->mass_n, c->target - v_dot(v, c->normal));
            if (jn < OMNI_R(0.0))
                jn = OMNI_R(0.0);
            apply_impulse(bodies, c, v_scale(c->normal, jn - c->jn));
            c->jn = jn;
            v = relative_velocity(bodies, c);
            const omni_real limit = OMNI_MUL(c->friction, c->jn);
            const omni_real jt = omni_clamp(c->jt - OMNI_MUL(c->mass_t, v_dot(v, t)), -limit, limit);
            apply_impulse(bodies, c, v_scale(t, jt - c->jt));
            c->jt = jt;
        }
    }
    for (int i = 0; i < list->count; i++) {
        const contact *c = &list->c[i];
        if (!c->deepest || !(c->depth > SLOP))
            continue;
        body *b = &bodies[c->b], *a = c->a != NO_BODY ? &bodies[c->a] : NULL;
        const omni_real wa = a != NULL ? a->inv_mass : OMNI_R(0.0), total = wa + b->inv_mass;
        if (!(total > OMNI_R(0.0)))
            continue;
        const vec2 shift = v_scale(c->normal, OMNI_DIV(c->depth - SLOP, total));
        b->moved = v_add(b->moved, v_scale(shift, b->inv_mass));
        b->pos = v_add(b->pos, v_scale(shift, b->inv_mass));
        if (a != NULL) {
            a->moved = v_sub(a->moved, v_scale(shift, wa));
            a->pos = v_sub(a->pos, v_scale(shift, wa));
        }
    }
}

/* ---- the ball on the carpet ----------------------------------------------------------- */

/* The contact point's velocity: v + spin x (0, 0, -r). */
static vec2 ball_slip(const omni_ball_state *ball, omni_real r)
{
    return v2(ball->vel[0] - OMNI_MUL(r, ball->spin[1]), ball->vel[1] + OMNI_MUL(r, ball->spin[0]));
}

static void ball_spin_rolling(omni_ball_state *ball, omni_real r)
{
    ball->spin[0] = OMNI_DIV(-ball->vel[1], r);
    ball->spin[1] = OMNI_DIV(ball->vel[0], r);
}

/* The phase of a free ball from its velocity and spin. */
static void ball_classify(omni_ball_state *ball, omni_real r)
{
    const vec2 slip = ball_slip(ball, r);
    if (v_len(slip) > STILL) {
        ball->phase = OMNI_BALL_SLIDING;
    } else if (v_len(v2(ball->vel[0], ball->vel[1])) > STILL) {
        ball->phase = OMNI_BALL_ROLLING;
        ball_spin_rolling(ball, r);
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
static void ball_free(const omni_team_model *tm, omni_ball_state *ball, omni_real h)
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
                ball_spin_rolling(ball, r);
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
            ball_spin_rolling(ball, r);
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
static void ball_held(const omni_team_model *tm, omni_ball_state *ball, vec2 pull, omni_real floor_share,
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
    ball_spin_rolling(ball, bp->radius);
}

/* ---- dribbler and kicker -------------------------------------------------------------- */

static vec2 hold_point(const omni_team_model *tm, int k, const body *rb)
{
    return v_add(rb->pos, v_rot(v2(tm->mouth[k].hold, OMNI_R(0.0)), rb->c, rb->s));
}

/* The robot whose dribbler grips the ball now: on, not the kicker that
 * just released it, the ball within capture of its hold point; the nearest
 * of those (the first on a tie); -1 for none. */
static int gripping_robot(const omni_team_model *tm, const omni_team_state *s, const omni_team_inputs *in,
                          const body *bodies)
{
    const vec2 q = v2(s->ball.pos[0], s->ball.pos[1]);
    int best = -1;
    omni_real best_d = OMNI_R(0.0);
    for (int k = 0; k < tm->robots; k++) {
        if (!in->dribble[k] || s->ball.released_by == k)
            continue;
        const omni_real d = v_len(v_sub(q, hold_point(tm, k, &bodies[k])));
        if (d <= tm->p.robot[k].dribbler.capture && (best < 0 || d < best_d)) {
            best = k;
            best_d = d;
        }
    }
    return best;
}

/* The dribbler's pull on the ball (W), limited to its force. */
static vec2 dribbler_pull(const omni_team_model *tm, int k, const body *rb, const omni_ball_state *ball)
{
    const omni_dribbler_params *d = &tm->p.robot[k].dribbler;
    const vec2 hold = hold_point(tm, k, rb);
    const vec2 stretch = v_sub(hold, v2(ball->pos[0], ball->pos[1]));
    const vec2 closing = v_sub(point_velocity(rb, hold), v2(ball->vel[0], ball->vel[1]));
    vec2 pull = v_add(v_scale(stretch, d->stiffness), v_scale(closing, d->damping));
    const omni_real size = v_len(pull);
    if (size > d->force)
        pull = v_scale(pull, OMNI_DIV(d->force, size));
    return pull;
}

/* What the held ball does to robot k: the pull's reaction at the hold
 * point (force and torque in L), and the load of the ball's weight share
 * and of the reaction's moment at the dribbler's height. */
static void dribbler_reaction(const omni_team_model *tm, int k, const body *rb, vec2 pull, omni_inputs *in)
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
static int kick(const omni_team_model *tm, omni_team_state *s, int k, omni_real impulse, body *rb)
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
    ball_classify(ball, tm->p.ball_params.radius);
    /* the reaction, -impulse along L's x at the ball's point (q) */
    omni_state *st = &s->robot[k];
    st->vel[0] -= OMNI_MUL(impulse, tm->model[k].inv_mass);
    st->vel[2] += OMNI_MUL(OMNI_MUL(q.y, impulse), tm->model[k].inv_inertia);
    rb->vel = v_rot(v2(st->vel[0], st->vel[1]), rb->c, rb->s);
    rb->omega = st->vel[2];
    return OMNI_KICK_BALL;
}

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
    if (!(f->goal_width > OMNI_R(0.0)))
        return;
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
        const int n = p->ball ? disk_on_robot(tm, k, &start[k], v2(p->ball_params.pos[0], p->ball_params.pos[1]),
                                              p->ball_params.radius, h)
                              : 0;
        if (n > 0 && h[deepest_hit(h, n)].depth > SLOP)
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
        ball_spin_rolling(ball, tm->p.ball_params.radius);
        ball_classify(ball, tm->p.ball_params.radius);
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
                ball_held(tm, b, pull, floor_share, part);
            } else {
                ball_free(tm, b, part);
            }
            ball_body(tm, b, &bodies[ball]);
            if (j < parts) /* the robots where they are at this part's end */
                for (int k = 0; k < n; k++) {
                    const omni_real frac = OMNI_DIV(omni_from_int(j), omni_from_int(parts));
                    const vec2 end = v2(s->robot[k].pose[0], s->robot[k].pose[1]);
                    bodies[k].pos = v_add(v_add(start[k], v_scale(v_sub(end, start[k]), frac)), bodies[k].moved);
                }
            ball_on_everything(tm, bodies, ball, &list);
        }
        if (j == parts) {
            for (int k = 0; k < n; k++) {
                bodies[k].pos = v_add(v2(s->robot[k].pose[0], s->robot[k].pose[1]), bodies[k].moved);
                robot_on_field(tm, k, &bodies[k], &list);
                for (int i = k + 1; i < n; i++)
                    robot_on_robot(tm, k, i, &bodies[k], &bodies[i], &list);
            }
        }
        if (list.count > 0) {
            resolve(bodies, &list);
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
                        ball_classify(b, tm->p.ball_params.radius);
                }
            }
        }
    }
    for (int k = 0; k < n; k++)
        robot_back(&s->robot[k], &bodies[k], vel_before[k], omega_before[k]);
    return contacts;
}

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
            result = kick(tm, s, k, in->kick[k], &bodies[k]);
        if (out != NULL)
            out->kick[k] = (unsigned char)result;
    }

    int holder = -1;
    vec2 pull = v2(OMNI_R(0.0), OMNI_R(0.0));
    if (tm->p.ball) {
        omni_ball_state *ball = &s->ball;
        if (ball->released_by >= 0) {
            const int k = ball->released_by;
            const omni_real d = v_len(v_sub(v2(ball->pos[0], ball->pos[1]), hold_point(tm, k, &bodies[k])));
            if (d > tm->p.robot[k].dribbler.capture)
                ball->released_by = -1;
        }
        holder = gripping_robot(tm, s, in, bodies);
        if (holder >= 0) {
            pull = dribbler_pull(tm, holder, &bodies[holder], ball);
            ball->phase = OMNI_BALL_HELD;
        } else if (ball->phase == OMNI_BALL_HELD) {
            ball_classify(ball, tm->p.ball_params.radius);
        }
        ball->holder = holder;
    }

    for (int k = 0; k < n; k++) {
        omni_inputs robot_in = in->robot[k];
        if (k == holder)
            dribbler_reaction(tm, k, &bodies[k], pull, &robot_in);
        int rc = omni_control(&tm->model[k], &s->robot[k], &robot_in);
        if (rc == OMNI_OK) {
            omni_outputs scratch;
            rc = omni_advance_observed(&tm->model[k], &s->robot[k], &robot_in, out != NULL ? &out->robot[k] : &scratch);
        }
        if (rc != OMNI_OK) {
            if (culprit != NULL)
                *culprit = k;
            return rc;
        }
    }

    const uint32_t contacts = ball_and_contacts(tm, s, bodies, start, holder, pull);
    if (out != NULL)
        out->contacts = contacts;
    s->step++;
    return OMNI_OK;
}
