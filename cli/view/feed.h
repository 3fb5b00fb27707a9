/* SPDX-License-Identifier: MIT */
/* The samples a live view shows (docs/view.md): the simulation publishes one at each CSV row's
 * step (output.interval), the HTTP threads read them. Publishing never waits for a reader: it
 * stages the sample in the publisher's own buffer and moves what is staged into the ring only
 * when it gets the mutex at once (trylock), so a reader that holds it and is preempted (the
 * machine busy with browsers) delays a sample by a step or so, never the loop. A reader that falls
 * a ring behind skips to the newest samples (its pace), and the path so far is kept apart, thinned
 * to at most VIEW_PATH_MAX points, for a page that opens late. */
#ifndef OMNISIM_CLI_VIEW_FEED_H
#define OMNISIM_CLI_VIEW_FEED_H

#include <pthread.h>
#include <stddef.h>
#include <stdint.h>

#include <omnisim/omnisim.h>

#define VIEW_RING 16384    /* samples kept for the readers (16 s at 1 ms, the default output.interval) */
#define VIEW_PATH_MAX 4096 /* points of the path so far */
#define VIEW_JSON_MAX 2048 /* bytes of one sample's "data: {...}\n\n" */
#define VIEW_STAGED 1024   /* samples the publisher holds while a reader has the lock; then it waits */

/* One sample: the CSV row's values (the same numbers, the same units). */
typedef struct {
    double t;
    double pose[3], vel[3];
    double w[OMNI_MAX_WHEELS], w_set[OMNI_MAX_WHEELS], slip[OMNI_MAX_WHEELS], force[OMNI_MAX_WHEELS],
        normal[OMNI_MAX_WHEELS], current[OMNI_MAX_WHEELS], voltage[OMNI_MAX_WHEELS];
} view_sample;

typedef struct {
    pthread_mutex_t lock;
    pthread_cond_t changed;
    int wheels;
    uint64_t published;            /* samples published: sample k is ring[k % VIEW_RING] */
    view_sample ring[VIEW_RING];
    double path[VIEW_PATH_MAX][2]; /* x, y of every path_stride-th sample */
    size_t path_count;
    uint64_t path_stride;
    int ended;                     /* no more samples will come */
    int waiting;                   /* readers waiting on changed: a publish wakes them only then */
    /* the publisher's own: samples not yet in the ring (it did not get the lock at once) */
    view_sample staged[VIEW_STAGED];
    size_t staged_count;
} view_feed;

/* Returns 0, or -1 when the lock cannot be made. */
int view_feed_init(view_feed *f, int wheels);
void view_feed_destroy(view_feed *f);

/* The sample of these outputs at time t (the CSV row's values). */
void view_sample_of(view_sample *s, double t, const omni_outputs *out, int wheels);

/* Adds a sample and wakes the readers. */
void view_feed_publish(view_feed *f, const view_sample *s);

/* What is staged into the ring, waiting for the lock if need be: for a loop about to idle (a
 * lockstep run between Syncs), so that a paused run's last samples reach the readers. */
void view_feed_flush(view_feed *f);

/* No more samples (what is staged goes into the ring): the readers send what is left and end. */
void view_feed_end(view_feed *f);

/* The sample as a server-sent event, "data: {JSON}\n\n", into buf (VIEW_JSON_MAX bytes);
 * numbers as the CSV writes them (%.9g). Returns its length. */
size_t view_sample_event(const view_sample *s, int wheels, char *buf);

#endif
