/*
 * core/cancel.h -- cooperative cancellation of long kernels (Ctrl-C).
 *
 * A kernel that may run for more than a second takes a `bc_cancel *` (NULL: never cancelled) and calls
 * bc_cancelled() at safe points (between segments, sweeps, time steps, paths).  Only the thread that
 * armed it (the caller's, which holds no GIL) polls, at most every BC_CANCEL_PERIOD seconds, through
 * `poll` (the glue's: take the GIL, PyErr_CheckSignals); worker threads read the shared stop flag.  A
 * kernel that sees it stops at once, keeps what it finished and returns BC_EINTR.  No global state.
 */
#ifndef BC_CANCEL_H
#define BC_CANCEL_H

#include <pthread.h>
#include <stdatomic.h>
#include <time.h>

#define BC_CANCEL_PERIOD 0.05

typedef struct bc_cancel {
    int (*poll)(void *ctx);   /* nonzero: stop (called on the owner thread only) */
    void *ctx;
    pthread_t owner;
    atomic_int stop;
    double next;              /* monotonic time of the next poll [s] (owner only) */
} bc_cancel;

static inline double bc_cancel_clock(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* Arm c on the calling thread with its poll function (NULL: only bc_cancel_request stops it). */
static inline void bc_cancel_init(bc_cancel *c, int (*poll)(void *), void *ctx)
{
    c->poll = poll;
    c->ctx = ctx;
    c->owner = pthread_self();
    atomic_init(&c->stop, 0);
    c->next = bc_cancel_clock() + BC_CANCEL_PERIOD;
}

static inline void bc_cancel_request(bc_cancel *c) { atomic_store(&c->stop, 1); }

/* 1 once the run is to stop (polls on the owner thread when due), else 0. */
static inline int bc_cancelled(bc_cancel *c)
{
    if (c == NULL) return 0;
    if (atomic_load_explicit(&c->stop, memory_order_relaxed)) return 1;
    if (c->poll == NULL || !pthread_equal(pthread_self(), c->owner)) return 0;
    const double now = bc_cancel_clock();
    if (now < c->next) return 0;
    c->next = now + BC_CANCEL_PERIOD;
    if (c->poll(c->ctx)) {
        atomic_store(&c->stop, 1);
        return 1;
    }
    return 0;
}

#endif /* BC_CANCEL_H */
