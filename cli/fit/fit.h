/* SPDX-License-Identifier: MIT */
/* `omnisim fit` (docs/fit.md): the parameters that make a simulation reproduce a logged run.
 *
 * The pieces: log.c reads the log (a CSV of omnisim's columns, or a candump log of the omnisim
 * CAN profile) into measured samples and commands; simulate.c runs the scenario with a vector
 * of free parameters in-process and gives the residuals at the logged times; pool.c runs such
 * simulations in forked workers (the finite-difference Jacobian's columns); solve.c drives
 * MINPACK's Levenberg-Marquardt and works out the errors; report.c writes the table, the fitted
 * scenario and the picture; cmd_fit.c reads the command line. */
#ifndef OMNISIM_CLI_FIT_H
#define OMNISIM_CLI_FIT_H

#include <stddef.h>
#include <stdint.h>

#include <omnisim/omnisim.h>

#include "scenario/scenario.h"

#define FIT_MAX_FREE 16
#define FIT_MAX_COLUMNS 96
#define FIT_NAME_MAX 48
#define FIT_ERR_MAX 512

int cmd_fit(int argc, char **argv);

/* What a logged column measures: a field of omni_outputs (per wheel for the wheel kinds). */
enum fit_signal {
    FIT_X, FIT_Y, FIT_HEADING, FIT_VX, FIT_VY, FIT_OMEGA,
    FIT_W, FIT_W_MEASURED, FIT_W_SET, FIT_SLIP, FIT_FORCE, FIT_NORMAL, FIT_CURRENT, FIT_VOLTAGE
};

typedef struct {
    char name[FIT_NAME_MAX]; /* omnisim's CSV name: x, heading, w2, current1, ... */
    const char *unit;
    int signal;              /* enum fit_signal */
    int wheel;               /* 0-based, for the wheel signals */
    double sigma;            /* noise, in the column's unit: --weight or estimated */
    int sigma_given;
    double resolution;       /* the log's quantisation step (CAN scale), 0 if unknown */
    size_t count;            /* samples */
} fit_column;

/* One measured value. */
typedef struct {
    double t;       /* s */
    uint64_t step;  /* the model step it is compared at (candump logs) */
    int column;
    double value;
} fit_sample;

enum fit_command_kind { FIT_COMMAND_NONE = 0, FIT_COMMAND_LOCAL, FIT_COMMAND_WHEELS, FIT_COMMAND_VOLTAGE };

/* The commands a CSV log carries: from t on (to the next one). */
typedef struct {
    double t;
    double value[OMNI_MAX_WHEELS];
} fit_command;

/* A candump log's frames in order: a received frame is given to the CAN node before the step
 * at its time; a telemetry frame's samples are compared with the signals at that point. */
typedef struct {
    uint64_t step;
    int received;           /* 1: to the node; 0: telemetry */
    omni_can_frame frame;
    size_t first_sample;    /* telemetry: its samples are [first_sample, first_sample + samples) */
    int samples;
} fit_event;

enum fit_log_kind { FIT_LOG_CSV = 0, FIT_LOG_CANDUMP = 1 };

typedef struct {
    int kind;
    char path[4096];
    size_t column_count;
    fit_column columns[FIT_MAX_COLUMNS];
    size_t sample_count;
    fit_sample *samples;     /* by time */
    int command_kind;        /* enum fit_command_kind (CSV logs) */
    char command_names[OMNI_MAX_WHEELS][FIT_NAME_MAX];
    size_t command_count;
    fit_command *commands;
    size_t event_count;
    fit_event *events;       /* candump logs */
    unsigned node;           /* candump logs: the node whose frames count */
    uint64_t saturated;      /* candump logs: telemetry values left out, at their integer's limit */
    double t_end;            /* s, the last sample's or frame's time */
    uint64_t steps;          /* model steps to simulate: to t_end */
} fit_log;

/* A free parameter. */
typedef struct {
    char key[FIT_NAME_MAX];  /* as --set names it: friction.mu_max, wheel.2.normal */
    const omni_param_info *info;
    int wheel;               /* 0-based wheel whose value is read (-1: a global key) */
    double lo, hi;           /* bounds, in the file's unit */
    double eval_lo;          /* lo, or just above it for a range open at its minimum */
    double start;            /* the scenario's value (after --set) */
    double scale;            /* for the finite-difference step: see solve.c */
    int bounds_given;
} fit_free;

/* Everything the simulations share: read once, before the workers are forked. */
typedef struct {
    const char *scenario_path;
    char *scenario_text;     /* the file, read once */
    size_t scenario_size;
    const char *const *sets; /* the user's --set */
    size_t set_count;
    size_t free_count;
    fit_free free[FIT_MAX_FREE];
    fit_log log;
    double dt;               /* s, the scenario's step */
    double duration;         /* s, the scenario's [sim] duration */
    int wheels;
    int controller_none;
} fit_problem;

#endif
