/* SPDX-License-Identifier: MIT */
/*
 * omnisim team: up to eight robots, a ball and the field's walls and goals
 * on one floor, with contact between them, a dribbler and a kicker on every
 * robot (docs/team.md).
 *
 * Each robot is an omni_model stepped as it would be alone; the team step
 * adds what the others do to it: the dribbler's pull and the held ball's
 * weight share through omni_inputs.force, .torque and .load, and contact
 * impulses on its body velocity. The ball slides and rolls on the carpet in
 * closed form between contacts. Contacts are resolved at the end of each
 * step by sequential impulses (restitution, Coulomb friction) in a fixed
 * order, then by moving the bodies apart; the ball's step is cut into parts
 * short enough that it cannot pass through anything. Everything is
 * deterministic and allocation-free, like the rest of the library.
 *
 * Outlines: a robot is a circle of radius R with a mouth at its front, a
 * notch mouth_width wide cut mouth_depth into the circle, whose flat back is
 * where the dribbler and kicker sit. The ball is a sphere. The field is a
 * rectangle of lines, walls a margin beyond them, and two goals: posts and a
 * net box behind each goal line.
 *
 * Use:
 *     omni_team_params p;  omni_team_default_params(&p, 2, 3);  ...edit p...
 *     omni_team_model tm;  omni_team_error e;
 *     if (omni_team_init(&tm, &p, &e) != OMNI_OK) { report e.robot, e.error }
 *     omni_team_state s;   omni_team_reset(&tm, &s);
 *     omni_team_inputs in; omni_team_inputs_init(&tm, &in);
 *     for (;;) { ...set in.robot[k], in.dribble[k], in.kick[k]...
 *                if (omni_team_step(&tm, &s, &in, &out, &culprit) != OMNI_OK) break; }
 * The models, states and inputs are the caller's (about 60 KB for a team).
 */
#ifndef OMNISIM_TEAM_H
#define OMNISIM_TEAM_H

#include "batch.h"
#include "model.h"
#include "params.h"

#ifdef __cplusplus
extern "C" {
#endif

#define OMNI_TEAM_MAX_ROBOTS 8

/* The robot's outline (m): circle and mouth. */
typedef struct {
    omni_real radius;      /* R */
    omni_real mouth_width; /* the notch's width, < 2 R */
    omni_real mouth_depth; /* how far the notch's flat back lies behind the circle's front chord */
} omni_body_shape;

/* A spring-damper from the ball to the mouth's hold point (the ball's
 * centre when it rests against the mouth's back), limited in force, acting
 * while the dribbler is on and the ball's centre is within capture of that
 * point. The robot carries load_share of the held ball's weight (the bar
 * pressing on it), and the pull's reaction acts on the robot at height. */
typedef struct {
    omni_real force;      /* N, the largest pull */
    omni_real stiffness;  /* N/m */
    omni_real damping;    /* N s/m */
    omni_real load_share; /* 1, of the held ball's weight, carried by the robot */
    omni_real height;     /* m, above the floor, where the pull acts on the robot */
    omni_real capture;    /* m, from the hold point */
} omni_dribbler_params;

/* An impulse along the heading on a ball within reach of the hold point. */
typedef struct {
    omni_real recharge; /* s, after a kick, before the next one can fire */
    omni_real reach;    /* m, from the hold point */
} omni_kicker_params;

typedef struct {
    omni_params model;       /* the robot alone (sim, drive, controller, ...) */
    omni_real start[3];      /* m, m, rad: x, y, heading in W at t = 0 */
    omni_body_shape shape;
    omni_dribbler_params dribbler;
    omni_kicker_params kicker;
} omni_team_robot_params;

typedef struct {
    omni_real pos[2];         /* m, at t = 0, in W */
    omni_real vel[2];         /* m/s, at t = 0 (rolling: the spin matches) */
    omni_real mass;           /* kg */
    omni_real radius;         /* m */
    omni_real inertia_factor; /* 1, I = factor m r^2 (2/3: a hollow ball) */
    omni_real sliding;        /* 1, friction coefficient while the contact point slides */
    omni_real rolling;        /* 1, rolling resistance: deceleration rolling * g */
    omni_real restitution;    /* 1, against robots, walls and posts */
} omni_ball_params;

typedef struct {
    omni_real length, width; /* m, between the outer lines (x along the length) */
    int walls;               /* 1: walls margin beyond the lines all round */
    omni_real margin;        /* m, lines to walls */
    omni_real goal_width;    /* m, between the posts' centres; 0: no goals */
    omni_real goal_depth;    /* m, the net box behind the goal line */
    omni_real post_radius;   /* m */
    omni_real net_restitution; /* 1, of the ball against a net (a net gives) */
} omni_field_params;

/* Between bodies other than the ball's own restitution. */
typedef struct {
    omni_real restitution; /* 1, robot-robot, robot-wall, robot-post */
    omni_real friction;    /* 1, Coulomb coefficient of every body contact */
} omni_contact_params;

typedef struct {
    int robots; /* 1..OMNI_TEAM_MAX_ROBOTS */
    omni_team_robot_params robot[OMNI_TEAM_MAX_ROBOTS];
    int ball;   /* 1: there is a ball */
    omni_ball_params ball_params;
    omni_field_params field;
    omni_contact_params contact;
} omni_team_params;

/* Documented defaults for robots robots with wheel_count wheels each (the
 * single-robot defaults, a mid-size field with walls and goals, a ball at
 * the centre spot), the robots on the x axis 1 m apart facing +x. */
#define omni_team_default_params OMNI_ABI(omni_team_default_params)
void omni_team_default_params(omni_team_params *p, int robots, int wheel_count);

/* What omni_team_init found wrong: the robot (1-based; 0 for the team's own
 * keys) and, as omni_model_init reports it, the message, section and key. */
typedef struct {
    int robot;
    omni_error error;
} omni_team_error;

/* What the mouth's geometry gives (derived). */
typedef struct {
    omni_real front;      /* m, x in L of the mouth's corners on the circle */
    omni_real back;       /* m, x in L of the mouth's flat back */
    omni_real half_width; /* m */
    omni_real hold;       /* m, x in L of the ball's centre when held (y = 0) */
} omni_mouth;

/* A straight obstacle: a wall's face or a net, from a to b. */
typedef struct {
    omni_real a[2], b[2];
} omni_segment;

#define OMNI_TEAM_MAX_SEGMENTS 10
#define OMNI_TEAM_MAX_POSTS 4

typedef struct {
    omni_team_params p;
    int robots;
    omni_model model[OMNI_TEAM_MAX_ROBOTS];
    omni_mouth mouth[OMNI_TEAM_MAX_ROBOTS];
    omni_real ball_inertia;   /* kg m^2 */
    omni_real wall_x, wall_y; /* m, the walls' faces at |x| = wall_x, |y| = wall_y (walls) */
    omni_real goal_reach;     /* m, |x| from which the goals' posts and nets can be touched */
    int segment_count, post_count;
    omni_segment segment[OMNI_TEAM_MAX_SEGMENTS]; /* the goals' nets */
    omni_real post[OMNI_TEAM_MAX_POSTS][2];      /* posts' centres */
    omni_batch batch; /* the robots' models as one batch (batch.h), which omni_team_step
                         points at this struct's models: a copied team model steps too */
} omni_team_model;

/* Checks *p and derives every robot's model and the field. Returns OMNI_OK
 * or OMNI_ERR_PARAM with *err (may be NULL) naming the robot and the key.
 * Every robot must share the first one's dt. */
#define omni_team_init OMNI_ABI(omni_team_init)
int omni_team_init(omni_team_model *tm, const omni_team_params *p, omni_team_error *err);

enum omni_ball_phase {
    OMNI_BALL_RESTING = 0, /* still on the floor */
    OMNI_BALL_SLIDING = 1, /* its contact point slides: sliding friction acts */
    OMNI_BALL_ROLLING = 2, /* rolls with its spin: rolling resistance acts */
    OMNI_BALL_HELD = 3     /* in a dribbler's grip */
};

typedef struct {
    omni_real pos[2];  /* m, in W */
    omni_real vel[2];  /* m/s */
    omni_real spin[2]; /* rad/s, angular velocity about W's x and y axes */
    int phase;         /* enum omni_ball_phase */
    int holder;        /* 0-based robot whose dribbler holds it; -1 */
    int released_by;   /* 0-based robot that kicked it and does not grip it again until
                          it has left that robot's capture zone; -1 */
    int padding_;      /* (0: whole states compare bytewise) */
} omni_ball_state;

typedef struct {
    omni_state robot[OMNI_TEAM_MAX_ROBOTS];
    omni_ball_state ball;
    uint64_t kick_ready[OMNI_TEAM_MAX_ROBOTS]; /* the step from which each kicker can fire */
    uint64_t step;                             /* steps since reset */
} omni_team_state;

/* Every robot at rest at its start pose, the ball at its start (resting,
 * or rolling at its start velocity), the kickers charged. */
#define omni_team_reset OMNI_ABI(omni_team_reset)
void omni_team_reset(const omni_team_model *tm, omni_team_state *s);

typedef struct {
    omni_inputs robot[OMNI_TEAM_MAX_ROBOTS]; /* as each robot alone would get them; the
                                                team adds the dribbler's force and load */
    unsigned char dribble[OMNI_TEAM_MAX_ROBOTS]; /* 1: the dribbler is on */
    omni_real kick[OMNI_TEAM_MAX_ROBOTS];        /* N s: fire the kicker at this step; 0 none */
} omni_team_inputs;

/* Each robot's omni_inputs_init, dribblers off, no kicks. */
#define omni_team_inputs_init OMNI_ABI(omni_team_inputs_init)
void omni_team_inputs_init(const omni_team_model *tm, omni_team_inputs *in);

enum omni_kick_result {
    OMNI_KICK_NONE = 0,     /* no kick was asked for */
    OMNI_KICK_BALL = 1,     /* the ball was kicked */
    OMNI_KICK_NO_BALL = 2,  /* fired with no ball within reach: nothing moves */
    OMNI_KICK_CHARGING = 3  /* asked for before the recharge time was over: not fired */
};

typedef struct {
    omni_outputs robot[OMNI_TEAM_MAX_ROBOTS]; /* each robot's signals at the step's start */
    omni_ball_state ball;                     /* the ball at the step's start */
    unsigned char kick[OMNI_TEAM_MAX_ROBOTS]; /* enum omni_kick_result of this step */
    uint32_t contacts;                        /* contacts resolved in this step */
} omni_team_outputs;

/* One dt for the whole team: kicks, the dribblers' forces from the state at
 * t, each robot's controller tick and step (omni_control, then
 * omni_advance_observed into out->robot[k]), the ball's motion, then the
 * contacts. out may be NULL. Returns OMNI_OK, or the first robot's error
 * (OMNI_ERR_INPUT: the state unchanged; OMNI_ERR_DIVERGED) with *culprit
 * (may be NULL) its 0-based index. */
#define omni_team_step OMNI_ABI(omni_team_step)
int omni_team_step(const omni_team_model *tm, omni_team_state *s, const omni_team_inputs *in,
                   omni_team_outputs *out, int *culprit);

/* Simulated time of a team state, s. */
#define omni_team_time OMNI_ABI(omni_team_time)
omni_real omni_team_time(const omni_team_model *tm, const omni_team_state *s);

/* The ball's spin as a CSV reports it: the magnitude of its angular velocity, rad/s. */
#define omni_ball_spin OMNI_ABI(omni_ball_spin)
omni_real omni_ball_spin(const omni_ball_state *b);

/* ---- the team's parameter table: its keys as a scenario names them --------
 *
 * Sections team, field, ball and contact are the team's own (OMNI_SCOPE_TEAM:
 * offsets into omni_team_params); robot (x, y, heading_deg, radius,
 * mouth_width, mouth_depth), dribbler and kicker are each robot's
 * (OMNI_SCOPE_TEAM_ROBOT: offsets into omni_team_robot_params), set for
 * every robot in [robot], [dribbler], [kicker] and for robot K in [robot.K],
 * [robot.K.dribbler], [robot.K.kicker]. */
#define OMNI_SCOPE_TEAM 3
#define OMNI_SCOPE_TEAM_ROBOT 4

#define omni_team_param_table OMNI_ABI(omni_team_param_table)
extern const omni_param_info omni_team_param_table[];
#define omni_team_param_count OMNI_ABI(omni_team_param_count)
extern const size_t omni_team_param_count;

/* The entry of section.key, or NULL. */
#define omni_team_param_find OMNI_ABI(omni_team_param_find)
const omni_param_info *omni_team_param_find(const char *section, const char *key);

/* Gets and sets (range-checked, NULL or why not) a team parameter in the
 * file's unit; robot: 0-based, for OMNI_SCOPE_TEAM_ROBOT. */
#define omni_team_param_get OMNI_ABI(omni_team_param_get)
double omni_team_param_get(const omni_param_info *info, const omni_team_params *p, int robot);
#define omni_team_param_set OMNI_ABI(omni_team_param_set)
const char *omni_team_param_set(const omni_param_info *info, omni_team_params *p, int robot, double value);

#ifdef __cplusplus
}
#endif

#endif
