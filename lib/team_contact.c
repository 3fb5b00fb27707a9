/* SPDX-License-Identifier: MIT */
/* The team's contacts (docs/team.md, "Contacts"): the outlines of robots,
 * ball, walls, posts and nets, where they overlap, and the impulse solver. */
#include "team_parts.h"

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

int team_disk_on_robot_exact(const omni_team_model *tm, int k, const body *rb, vec2 q, omni_real r, hit out[3])
{
    const omni_real R = tm->p.robot[k].shape.radius, reach = R + r;
    const vec2 rel = v_sub(q, rb->pos);
    if (v_dot(rel, rel) > OMNI_MUL(reach, reach)) /* (the boxes overlap: team_disk_on_robot) */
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

int team_deepest_hit(const hit *h, int count)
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
    c->arm_a = c->arm_b = v2(OMNI_R(0.0), OMNI_R(0.0));
    c->deepest = deepest;
}

/* A disk body (robot k's or the ball) against a straight net from a to b. */
static int disk_on_segment(vec2 q, omni_real r, const omni_segment *seg, hit *out)
{
    /* (most nets are far: their boxes first) */
    const int ax_low = seg->a[0] < seg->b[0], ay_low = seg->a[1] < seg->b[1];
    const omni_real lo_x = ax_low ? seg->a[0] : seg->b[0], hi_x = ax_low ? seg->b[0] : seg->a[0];
    const omni_real lo_y = ay_low ? seg->a[1] : seg->b[1], hi_y = ay_low ? seg->b[1] : seg->a[1];
    if (q.x + r < lo_x || q.x - r > hi_x || q.y + r < lo_y || q.y - r > hi_y)
        return 0;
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
    /* (a robot clear of the walls and the goals, as most are: nothing to find) */
    const omni_real reach_x = omni_fabs(rb->pos.x) + R;
    const int clear_of_walls = !tm->p.field.walls || (reach_x <= tm->wall_x && omni_fabs(rb->pos.y) + R <= tm->wall_y);
    if (clear_of_walls && reach_x < tm->goal_reach)
        return;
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
    /* (the goals' posts and nets lie beyond the goal lines less a post) */
    if (omni_fabs(rb->pos.x) + R < tm->goal_reach)
        return;
    for (int i = 0; i < tm->post_count; i++) {
        hit h[3];
        const int n = team_disk_on_robot(tm, k, rb, v2(tm->post[i][0], tm->post[i][1]), tm->p.field.post_radius, h);
        const int deepest = team_deepest_hit(h, n);
        for (int j = 0; j < n; j++)
            add_contact(list, NO_BODY, k, h[j].point, v_scale(h[j].normal, OMNI_R(-1.0)), h[j].depth, e, mu,
                        j == deepest);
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
    const int nj = team_disk_on_robot(tm, j, bj, bk->pos, tm->p.robot[k].shape.radius, on_j);
    if (nj == 0)
        return;
    const int nk = team_disk_on_robot(tm, k, bk, bj->pos, tm->p.robot[j].shape.radius, on_k);
    if (nk == 0)
        return;
    const hit *hj = &on_j[team_deepest_hit(on_j, nj)], *hk = &on_k[team_deepest_hit(on_k, nk)];
    const vec2 normal = v_unit(v_sub(hj->normal, hk->normal), hj->normal);
    const vec2 point = v_scale(v_add(hj->point, hk->point), OMNI_R(0.5));
    const omni_real depth = hj->depth < hk->depth ? hj->depth : hk->depth;
    add_contact(list, j, k, point, normal, depth, tm->p.contact.restitution, tm->p.contact.friction, 1);
}

void team_robot_contacts(const omni_team_model *tm, const body *bodies, contact_list *list)
{
    for (int k = 0; k < tm->robots; k++) {
        robot_on_field(tm, k, &bodies[k], list);
        for (int i = k + 1; i < tm->robots; i++)
            robot_on_robot(tm, k, i, &bodies[k], &bodies[i], list);
    }
}

void team_ball_contacts(const omni_team_model *tm, const body *bodies, int ball, contact_list *list)
{
    const omni_real r = tm->p.ball_params.radius, e = tm->p.ball_params.restitution, mu = tm->p.contact.friction;
    const vec2 q = bodies[ball].pos;
    for (int k = 0; k < tm->robots; k++) {
        hit h[3];
        const int n = team_disk_on_robot(tm, k, &bodies[k], q, r, h);
        const int deepest = team_deepest_hit(h, n);
        for (int i = 0; i < n; i++)
            add_contact(list, k, ball, h[i].point, h[i].normal, h[i].depth, e, mu, i == deepest);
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
            add_contact(list, NO_BODY, ball, h.point, h.normal, h.depth, tm->p.field.net_restitution, mu, 1);
    }
}

/* ---- the impulse solver ----------------------------------------------------------- */

/* The velocity of a body's point at arm from its centre. (The bodies do not
 * move while the impulses are found: each contact's arms, point minus
 * centre, are taken once.) */
OMNI_INLINE vec2 arm_velocity(const body *b, vec2 arm)
{
    return v_add(b->vel, v_scale(v_perp(arm), b->omega));
}

vec2 team_point_velocity(const body *b, vec2 point)
{
    return arm_velocity(b, v_sub(point, b->pos));
}

OMNI_INLINE vec2 relative_velocity(const body *bodies, const contact *c)
{
    vec2 v = arm_velocity(&bodies[c->b], c->arm_b);
    if (c->a != NO_BODY)
        v = v_sub(v, arm_velocity(&bodies[c->a], c->arm_a));
    return v;
}

OMNI_INLINE void push(body *b, vec2 arm, vec2 impulse)
{
    b->vel = v_add(b->vel, v_scale(impulse, b->inv_mass));
    b->omega += OMNI_MUL(b->inv_inertia, v_cross(arm, impulse));
}

OMNI_INLINE void apply_impulse(body *bodies, const contact *c, vec2 impulse)
{
    push(&bodies[c->b], c->arm_b, impulse);
    if (c->a != NO_BODY)
        push(&bodies[c->a], c->arm_a, v_scale(impulse, OMNI_R(-1.0)));
}

/* 1 / (the inverse effective mass along direction d at the contact). */
static omni_real effective_mass(const body *bodies, const contact *c, vec2 d)
{
    const body *b = &bodies[c->b];
    const omni_real rb = v_cross(c->arm_b, d);
    omni_real k = b->inv_mass + OMNI_MUL(b->inv_inertia, OMNI_MUL(rb, rb));
    if (c->a != NO_BODY) {
        const body *a = &bodies[c->a];
        const omni_real ra = v_cross(c->arm_a, d);
        k += a->inv_mass + OMNI_MUL(a->inv_inertia, OMNI_MUL(ra, ra));
    }
    return k > OMNI_R(0.0) ? OMNI_DIV(OMNI_R(1.0), k) : OMNI_R(0.0);
}

/* Sequential impulses in the list's order: each contact's normal impulse
 * (never pulling) towards its target, bouncing approaches at restitution;
 * its friction impulse within mu times the normal one. Then the bodies
 * moved apart along each pair's deepest contact, by their inverse masses. */
void team_resolve(body *bodies, contact_list *list)
{
    for (int i = 0; i < list->count; i++) {
        contact *c = &list->c[i];
        c->arm_b = v_sub(c->point, bodies[c->b].pos);
        c->arm_a = c->a != NO_BODY ? v_sub(c->point, bodies[c->a].pos) : v2(OMNI_R(0.0), OMNI_R(0.0));
        const omni_real vn = v_dot(relative_velocity(bodies, c), c->normal);
        c->target = vn < -BOUNCE_SPEED ? OMNI_MUL(-c->restitution, vn) : OMNI_R(0.0);
        c->mass_n = effective_mass(bodies, c, c->normal);
        c->mass_t = effective_mass(bodies, c, v_perp(c->normal));
    }
    /* until a pass changes the impulses by no more than a nano-newton-second
     * (a single contact is exact after one), at most SOLVER_PASSES */
    for (int pass = 0; pass < SOLVER_PASSES; pass++) {
        omni_real change = OMNI_R(0.0);
        for (int i = 0; i < list->count; i++) {
            contact *c = &list->c[i];
            const vec2 t = v_perp(c->normal);
            vec2 v = relative_velocity(bodies, c);
            omni_real jn = c->jn + OMNI_MUL(c->mass_n, c->target - v_dot(v, c->normal));
            if (jn < OMNI_R(0.0))
                jn = OMNI_R(0.0);
            apply_impulse(bodies, c, v_scale(c->normal, jn - c->jn));
            change += omni_fabs(jn - c->jn);
            c->jn = jn;
            v = relative_velocity(bodies, c);
            const omni_real limit = OMNI_MUL(c->friction, c->jn);
            const omni_real jt = omni_clamp(c->jt - OMNI_MUL(c->mass_t, v_dot(v, t)), -limit, limit);
            apply_impulse(bodies, c, v_scale(t, jt - c->jt));
            change += omni_fabs(jt - c->jt);
            c->jt = jt;
        }
        if (pass > 0 && !(change > SETTLED))
            break;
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
