/* SPDX-License-Identifier: MIT */
/* The live view's samples (feed.h). */
#include "view/feed.h"

#include <math.h>
#include <string.h>

#include "csv/numfmt.h"

int view_feed_init(view_feed *f, int wheels)
{
    f->wheels = wheels;
    f->published = 0;
    f->path_count = 0;
    f->path_stride = 1;
    f->ended = 0;
    f->waiting = 0;
    f->staged_count = 0;
    if (pthread_mutex_init(&f->lock, NULL) != 0)
        return -1;
    if (pthread_cond_init(&f->changed, NULL) != 0) {
        pthread_mutex_destroy(&f->lock);
        return -1;
    }
    return 0;
}

void view_feed_destroy(view_feed *f)
{
    pthread_cond_destroy(&f->changed);
    pthread_mutex_destroy(&f->lock);
}

void view_sample_of(view_sample *s, double t, const omni_outputs *out, int wheels)
{
    memset(s, 0, sizeof *s);
    s->t = t;
    for (int k = 0; k < 3; k++) {
        s->pose[k] = omni_to_double(out->pose[k]);
        s->vel[k] = omni_to_double(out->vel[k]);
    }
    for (int i = 0; i < wheels; i++) {
        s->w[i] = omni_to_double(out->wheel[i]);
        s->w_set[i] = omni_to_double(out->wheel_set[i]);
        s->slip[i] = omni_to_double(out->slip[i]);
        s->force[i] = omni_to_double(out->force[i]);
        s->normal[i] = omni_to_double(out->normal[i]);
        s->current[i] = omni_to_double(out->current[i]);
        s->voltage[i] = omni_to_double(out->voltage[i]);
    }
}

/* One sample into the ring and the path (the lock held). */
static void add_locked(view_feed *f, const view_sample *s)
{
    f->ring[f->published % VIEW_RING] = *s;
    if (f->published % f->path_stride == 0) {
        if (f->path_count == VIEW_PATH_MAX) { /* full: keep every other point, and half as many from now */
            for (size_t k = 0; k < VIEW_PATH_MAX / 2; k++) {
                f->path[k][0] = f->path[2 * k][0];
                f->path[k][1] = f->path[2 * k][1];
            }
            f->path_count = VIEW_PATH_MAX / 2;
            f->path_stride *= 2;
        }
        if (f->published % f->path_stride == 0) {
            f->path[f->path_count][0] = s->pose[0];
            f->path[f->path_count][1] = s->pose[1];
            f->path_count++;
        }
    }
    f->published++;
}

/* What is staged into the ring, and the waiting readers woken (the lock held). */
static void flush_locked(view_feed *f)
{
    for (size_t k = 0; k < f->staged_count; k++)
        add_locked(f, &f->staged[k]);
    f->staged_count = 0;
    if (f->waiting > 0) /* a wake-up (a futex call) only for a reader that waits */
        pthread_cond_broadcast(&f->changed);
}

void view_feed_publish(view_feed *f, const view_sample *s)
{
    f->staged[f->staged_count++] = *s;
    if (f->staged_count < VIEW_STAGED) {
        if (pthread_mutex_trylock(&f->lock) != 0)
            return; /* a reader has it: the next sample takes these along */
    } else {
        pthread_mutex_lock(&f->lock); /* a second of samples staged: a reader stuck with the lock */
    }
    flush_locked(f);
    pthread_mutex_unlock(&f->lock);
}

void view_feed_flush(view_feed *f)
{
    if (f->staged_count == 0)
        return;
    pthread_mutex_lock(&f->lock);
    flush_locked(f);
    pthread_mutex_unlock(&f->lock);
}

void view_feed_end(view_feed *f)
{
    pthread_mutex_lock(&f->lock);
    flush_locked(f);
    f->ended = 1;
    pthread_cond_broadcast(&f->changed);
    pthread_mutex_unlock(&f->lock);
}

static size_t put(char *buf, size_t at, const char *text)
{
    size_t len = strlen(text);
    memcpy(buf + at, text, len);
    return at + len;
}

/* JSON has no nan or inf: null */
static size_t put_number(char *buf, size_t at, double v)
{
    return isfinite(v) ? at + format_g9(buf + at, v) : put(buf, at, "null");
}

static size_t put_array(char *buf, size_t at, const char *name, const double *v, int n)
{
    at = put(buf, at, ",\"");
    at = put(buf, at, name);
    at = put(buf, at, "\":[");
    for (int i = 0; i < n; i++) {
        if (i > 0)
            buf[at++] = ',';
        at = put_number(buf, at, v[i]);
    }
    buf[at++] = ']';
    return at;
}

size_t view_sample_event(const view_sample *s, int wheels, char *buf)
{
    static const char *const body[6] = {"x", "y", "heading", "vx", "vy", "omega"};
    size_t at = put(buf, 0, "data: {\"t\":");
    at = put_number(buf, at, s->t);
    for (int k = 0; k < 6; k++) {
        at = put(buf, at, ",\"");
        at = put(buf, at, body[k]);
        at = put(buf, at, "\":");
        at = put_number(buf, at, k < 3 ? s->pose[k] : s->vel[k - 3]);
    }
    at = put_array(buf, at, "w", s->w, wheels);
    at = put_array(buf, at, "w_set", s->w_set, wheels);
    at = put_array(buf, at, "slip", s->slip, wheels);
    at = put_array(buf, at, "force", s->force, wheels);
    at = put_array(buf, at, "normal", s->normal, wheels);
    at = put_array(buf, at, "current", s->current, wheels);
    at = put_array(buf, at, "voltage", s->voltage, wheels);
    at = put(buf, at, "}\n\n");
    buf[at] = '\0';
    return at;
}
