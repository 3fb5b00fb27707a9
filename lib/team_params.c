/* SPDX-License-Identifier: MIT */
/* The team's parameter table and defaults (include/omnisim/team.h). */
#include <stddef.h>
#include <string.h>

#include <omnisim/team.h>

#include "param_check.h"

#define DEG (3.14159265358979323846 / 180.0)

static const char *const yes_no[] = {"no", "yes", NULL};

#define T_OFF(field) offsetof(omni_team_params, field), sizeof(((omni_team_params *)0)->field)
#define R_OFF(field) offsetof(omni_team_robot_params, field), sizeof(((omni_team_robot_params *)0)->field)

#define OPEN_MIN OMNI_RANGE_MIN_OPEN
#define TEAM OMNI_SCOPE_TEAM
#define ROBOT OMNI_SCOPE_TEAM_ROBOT

#define REAL(sec, key, unit, help, scope, off, def, lo, hi, fl) \
    {sec, key, unit, help, OMNI_PARAM_REAL, scope, off, def, lo, hi, fl, 1.0, NULL}

const omni_param_info omni_team_param_table[] = {
    {"team", "robots", "", "robots on the field", OMNI_PARAM_INT, TEAM, T_OFF(robots), 1.0, 1.0,
     OMNI_TEAM_MAX_ROBOTS, 0u, 1.0, NULL},

    REAL("robot", "x", "m", "start position in W (default: robot K at x = -K)", ROBOT, R_OFF(start[0]), 0.0,
         -1000.0, 1000.0, 0u),
    REAL("robot", "y", "m", "start position in W", ROBOT, R_OFF(start[1]), 0.0, -1000.0, 1000.0, 0u),
    {"robot", "heading_deg", "deg", "start heading, CCW from W's x axis", OMNI_PARAM_REAL, ROBOT,
     R_OFF(start[2]), 0.0, -3600.0, 3600.0, 0u, DEG, NULL},
    REAL("robot", "radius", "m", "radius of the robot's outline", ROBOT, R_OFF(shape.radius), 0.25, 0.0, 5.0,
         OPEN_MIN),
    REAL("robot", "mouth_width", "m", "width of the notch at the front (0: a full circle)", ROBOT,
         R_OFF(shape.mouth_width), 0.26, 0.0, 10.0, 0u),
    REAL("robot", "mouth_depth", "m", "depth of the notch behind its corners", ROBOT, R_OFF(shape.mouth_depth),
         0.06, 0.0, 5.0, 0u),

    REAL("dribbler", "force", "N", "largest pull on the ball", ROBOT, R_OFF(dribbler.force), 8.0, 0.0, 1000.0,
         0u),
    REAL("dribbler", "stiffness", "N/m", "spring from the ball to the hold point", ROBOT,
         R_OFF(dribbler.stiffness), 800.0, 0.0, 1e6, OPEN_MIN),
    REAL("dribbler", "damping", "N s/m", "damper from the ball to the hold point", ROBOT,
         R_OFF(dribbler.damping), 15.0, 0.0, 1e5, 0u),
    REAL("dribbler", "load_share", "", "share of the held ball's weight the robot carries", ROBOT,
         R_OFF(dribbler.load_share), 0.3, 0.0, 1.0, 0u),
    REAL("dribbler", "height", "m", "height at which the pull acts on the robot", ROBOT,
         R_OFF(dribbler.height), 0.11, 0.0, 2.0, 0u),
    REAL("dribbler", "capture", "m", "distance from the hold point within which it grips", ROBOT,
         R_OFF(dribbler.capture), 0.04, 0.0, 1.0, 0u),

    REAL("kicker", "recharge", "s", "time after a kick before the next can fire", ROBOT,
         R_OFF(kicker.recharge), 1.0, 0.0, 100.0, 0u),
    REAL("kicker", "reach", "m", "distance from the hold point within which it kicks", ROBOT,
         R_OFF(kicker.reach), 0.03, 0.0, 1.0, 0u),

    REAL("ball", "x", "m", "start position in W", TEAM, T_OFF(ball_params.pos[0]), 0.0, -1000.0, 1000.0, 0u),
    REAL("ball", "y", "m", "start position in W", TEAM, T_OFF(ball_params.pos[1]), 0.0, -1000.0, 1000.0, 0u),
    REAL("ball", "vx", "m/s", "start velocity in W (rolling)", TEAM, T_OFF(ball_params.vel[0]), 0.0, -100.0,
         100.0, 0u),
    REAL("ball", "vy", "m/s", "start velocity in W (rolling)", TEAM, T_OFF(ball_params.vel[1]), 0.0, -100.0,
         100.0, 0u),
    REAL("ball", "mass", "kg", "mass of the ball", TEAM, T_OFF(ball_params.mass), 0.43, 0.0, 100.0, OPEN_MIN),
    REAL("ball", "radius", "m", "radius of the ball", TEAM, T_OFF(ball_params.radius), 0.11, 0.0, 2.0, OPEN_MIN),
    REAL("ball", "inertia_factor", "", "I = factor m r^2 (2/3 a hollow ball, 2/5 a solid one)", TEAM,
         T_OFF(ball_params.inertia_factor), 2.0 / 3.0, 0.0, 1.0, OPEN_MIN),
    REAL("ball", "sliding", "", "friction coefficient while the ball slides", TEAM, T_OFF(ball_params.sliding),
         0.35, 0.0, 5.0, 0u),
    REAL("ball", "rolling", "", "rolling resistance: deceleration rolling * g", TEAM,
         T_OFF(ball_params.rolling), 0.03, 0.0, 5.0, 0u),
    REAL("ball", "restitution", "", "against robots, walls and posts", TEAM, T_OFF(ball_params.restitution),
         0.6, 0.0, 1.0, 0u),

    REAL("field", "length", "m", "between the goal lines", TEAM, T_OFF(field.length), 18.0, 0.0, 1000.0,
         OPEN_MIN),
    REAL("field", "width", "m", "between the side lines", TEAM, T_OFF(field.width), 12.0, 0.0, 1000.0,
         OPEN_MIN),
    {"field", "walls", "", "walls margin beyond the lines (yes or no)", OMNI_PARAM_ENUM, TEAM, T_OFF(field.walls),
     1.0, 0.0, 0.0, 0u, 1.0, yes_no},
    REAL("field", "margin", "m", "from the lines to the walls", TEAM, T_OFF(field.margin), 1.0, 0.0, 100.0,
         OPEN_MIN),
    REAL("field", "goal_width", "m", "between the posts' centres (0: no goals)", TEAM, T_OFF(field.goal_width),
         2.0, 0.0, 100.0, 0u),
    REAL("field", "goal_depth", "m", "depth of the net behind the goal line", TEAM, T_OFF(field.goal_depth),
         0.5, 0.0, 10.0, OPEN_MIN),
    REAL("field", "post_radius", "m", "radius of the goal posts", TEAM, T_OFF(field.post_radius), 0.0625, 0.0,
         1.0, OPEN_MIN),
    REAL("field", "net_restitution", "", "of the ball against a goal's net", TEAM, T_OFF(field.net_restitution),
         0.1, 0.0, 1.0, 0u),

    REAL("contact", "restitution", "", "robot-robot, robot-wall and robot-post", TEAM,
         T_OFF(contact.restitution), 0.3, 0.0, 1.0, 0u),
    REAL("contact", "friction", "", "Coulomb coefficient between bodies", TEAM, T_OFF(contact.friction), 0.3,
         0.0, 5.0, 0u),
};

const size_t omni_team_param_count = sizeof omni_team_param_table / sizeof omni_team_param_table[0];

const omni_param_info *omni_team_param_find(const char *section, const char *key)
{
    for (size_t i = 0; i < omni_team_param_count; i++)
        if (strcmp(omni_team_param_table[i].section, section) == 0 && strcmp(omni_team_param_table[i].key, key) == 0)
            return &omni_team_param_table[i];
    return NULL;
}

/* Where an entry's field lies in omni_team_params, for robot (0-based). */
static size_t field_offset(const omni_param_info *info, int robot)
{
    if (info->scope == OMNI_SCOPE_TEAM_ROBOT)
        return offsetof(omni_team_params, robot) + (size_t)robot * sizeof(omni_team_robot_params) + info->offset;
    return info->offset;
}

double omni_team_param_get(const omni_param_info *info, const omni_team_params *p, int robot)
{
    return omni_param_load(info, (const char *)p + field_offset(info, robot));
}

const char *omni_team_param_set(const omni_param_info *info, omni_team_params *p, int robot, double value)
{
    return omni_param_store(info, (char *)p + field_offset(info, robot), value);
}

void omni_team_default_params(omni_team_params *p, int robots, int wheel_count)
{
    memset(p, 0, sizeof *p);
    if (robots < 1)
        robots = 1;
    if (robots > OMNI_TEAM_MAX_ROBOTS)
        robots = OMNI_TEAM_MAX_ROBOTS;
    for (size_t i = 0; i < omni_team_param_count; i++) {
        const omni_param_info *info = &omni_team_param_table[i];
        for (int k = 0; k < (info->scope == OMNI_SCOPE_TEAM_ROBOT ? OMNI_TEAM_MAX_ROBOTS : 1); k++)
            (void)omni_team_param_set(info, p, k, info->def);
    }
    p->robots = robots;
    p->ball = 1;
    for (int k = 0; k < OMNI_TEAM_MAX_ROBOTS; k++) {
        omni_default_params(&p->robot[k].model, wheel_count);
        p->robot[k].start[0] = omni_from_int(-(k + 1));
    }
}
