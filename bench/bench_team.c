/* SPDX-License-Identifier: MIT */
/* `make bench-team`: six robots and a ball on one field, the model alone
 * (omni_team_step, no files), in simulated seconds per wall second on one
 * core; and, measured in the same run, in pairs, the same six robots each
 * alone through omni_step with the same commands, one after the other. The
 * team steps its robots together in one batch (omnisim/batch.h), so the
 * ratio is what the ball, the contacts and the dribbler add less what the
 * batch saves. The robots
 * drive curves, two of them meet head on, robot 1 dribbles the ball and
 * kicks it. Target (issue "Robots, a ball, a dribbler and a kicker on one
 * field"): at least 500x real time. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include <omnisim/team.h>

#define ROBOTS 6
#define SECONDS 10.0

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* The paper's robot (scenarios/paper_fig5.ini), its loads from the centre of gravity. */
static void robot_params(omni_params *p)
{
    omni_default_params(p, 3);
    p->mass = 17.0;
    p->inertia = 0.227;
    p->load_mode = OMNI_LOAD_COG;
}

/* Robot k's set-point at time t: curves at different speeds; robots 2 and
 * 3 drive at each other for the first two seconds. */
static void commands(int k, double t, omni_inputs *in)
{
    if ((k == 1 || k == 2) && t < 2.0) {
        in->setpoint[0] = 1.5;
        in->setpoint[1] = in->setpoint[2] = 0.0;
        return;
    }
    in->setpoint[0] = 1.0 + 0.2 * k;
    in->setpoint[1] = 0.3 * sin(t + k);
    in->setpoint[2] = 0.6 * cos(0.5 * t + k);
}

static void team_setup(omni_team_params *p)
{
    omni_team_default_params(p, ROBOTS, 3);
    for (int k = 0; k < ROBOTS; k++) {
        robot_params(&p->robot[k].model);
        p->robot[k].start[0] = -6.0 + 2.0 * (k % 3);
        p->robot[k].start[1] = k < 3 ? 2.0 : -2.0;
        p->robot[k].start[2] = 0.0;
    }
    /* robots 2 and 3 face each other across the centre */
    p->robot[1].start[0] = -1.5;
    p->robot[1].start[1] = 0.0;
    p->robot[2].start[0] = 1.5;
    p->robot[2].start[1] = 0.0;
    p->robot[2].start[2] = 3.14159265358979323846;
    /* the ball just ahead of robot 1 */
    p->ball_params.pos[0] = p->robot[0].start[0] + 0.4;
    p->ball_params.pos[1] = p->robot[0].start[1];
}

/* One run of the team; returns the wall seconds and the contacts resolved. */
static double team_run(const omni_team_model *tm, unsigned long *contacts)
{
    static omni_team_state s;
    static omni_team_inputs in;
    static omni_team_outputs out;
    omni_team_reset(tm, &s);
    omni_team_inputs_init(tm, &in);
    const double dt = tm->p.robot[0].model.dt;
    const long steps = lround(SECONDS / dt);
    *contacts = 0;
    double start = now();
    for (long i = 0; i < steps; i++) {
        const double t = (double)i * dt;
        if (i % 10 == 0)
            for (int k = 0; k < ROBOTS; k++)
                commands(k, t, &in.robot[k]);
        in.dribble[0] = t < 3.0;
        in.kick[0] = i == lround(3.0 / dt) ? 2.0 : 0.0;
        int culprit;
        if (omni_team_step(tm, &s, &in, &out, &culprit) != OMNI_OK) {
            fprintf(stderr, "bench-team: robot %d failed at t = %.3f s\n", culprit + 1, t);
            exit(1);
        }
        *contacts += out.contacts;
    }
    return now() - start;
}

/* The robots one after the other, each alone on an empty floor. */
static double robots_alone(const omni_team_model *tm)
{
    double start = now();
    for (int k = 0; k < ROBOTS; k++) {
        const omni_model *m = &tm->model[k];
        omni_state s;
        omni_inputs in;
        omni_outputs out;
        omni_reset(m, &s);
        omni_inputs_init(m, &in);
        const double dt = m->p.dt;
        const long steps = lround(SECONDS / dt);
        for (long i = 0; i < steps; i++) {
            if (i % 10 == 0)
                commands(k, (double)i * dt, &in);
            if (omni_control(m, &s, &in) != OMNI_OK || omni_advance_observed(m, &s, &in, &out) != OMNI_OK) {
                fprintf(stderr, "bench-team: robot %d alone failed\n", k + 1);
                exit(1);
            }
        }
    }
    return now() - start;
}

static int compare(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(void)
{
    static omni_team_params p;
    static omni_team_model tm;
    omni_team_error e;
    team_setup(&p);
    if (omni_team_init(&tm, &p, &e) != OMNI_OK) {
        fprintf(stderr, "bench-team: robot %d: [%s] %s: %s\n", e.robot, e.error.section, e.error.key,
                e.error.message);
        return 2;
    }
    enum { PAIRS = 9 };
    double team_wall[PAIRS], robot_wall[PAIRS], ratio[PAIRS];
    unsigned long contacts = 0;
    for (int i = 0; i < PAIRS; i++) { /* in pairs, so that the ratio compares like with like */
        team_wall[i] = team_run(&tm, &contacts);
        robot_wall[i] = robots_alone(&tm);
        ratio[i] = team_wall[i] / robot_wall[i];
    }
    qsort(team_wall, PAIRS, sizeof team_wall[0], compare);
    qsort(robot_wall, PAIRS, sizeof robot_wall[0], compare);
    qsort(ratio, PAIRS, sizeof ratio[0], compare);
    const double median = team_wall[PAIRS / 2];
    printf("omnisim team benchmark: %d robots and a ball, %.0f s simulated, dt = %g s, %s build, one core\n",
           ROBOTS, SECONDS, (double)p.robot[0].model.dt, OMNI_NUM_NAME);
    printf("  team (omni_team_step):  %.4f s wall (median of %d; best %.4f): %.0fx real time (target >= 500x)\n",
           median, PAIRS, team_wall[0], SECONDS / median);
    printf("  the %d robots each alone (omni_step): %.4f s wall (median): %.0fx real time, one robot %.0fx\n", ROBOTS,
           robot_wall[PAIRS / 2], SECONDS / robot_wall[PAIRS / 2], ROBOTS * SECONDS / robot_wall[PAIRS / 2]);
    printf("  team / robots alone: %.2f (median of the pairs): the ball, contacts and dribbler, less the batch's gain\n",
           ratio[PAIRS / 2]);
    printf("  contacts resolved per run: %lu\n", contacts);
    if (SECONDS / median < 500.0)
        printf("  below the target of 500x real time\n");
    return 0;
}
