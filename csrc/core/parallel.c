#include "core/parallel.h"

#include <pthread.h>
#include <stdatomic.h>
#include <stdlib.h>

#include "core/status.h"

typedef struct {
    bc_range_fn fn;
    void *ctx;
    int64_t begin, end;
    int status;
} bc_chunk;

static void *bc_chunk_run(void *arg)
{
    bc_chunk *c = (bc_chunk *)arg;
    c->status = c->fn(c->ctx, c->begin, c->end);
    return NULL;
}

/* Threads for n items in contiguous shares of at least min_chunk: 1 .. nthreads. */
static int team_size(int nthreads, int64_t n, int64_t min_chunk)
{
    if (min_chunk < 1) min_chunk = 1;
    int64_t maxchunks = n / min_chunk;
    if (maxchunks < 1) maxchunks = 1;
    int nt = nthreads < 1 ? 1 : nthreads;
    if (nt > maxchunks) nt = (int)maxchunks;
    return nt;
}

int bc_parallel_for(int nthreads, int64_t n, int64_t min_chunk, bc_range_fn fn, void *ctx)
{
    if (n <= 0) return BC_OK;
    const int nt = team_size(nthreads, n, min_chunk);
    if (nt <= 1) return fn(ctx, 0, n);

    bc_chunk *chunks = calloc((size_t)nt, sizeof *chunks);
    pthread_t *tids = calloc((size_t)nt, sizeof *tids);
    int *started = calloc((size_t)nt, sizeof *started);
    int status = BC_OK;
    if (chunks == NULL || tids == NULL || started == NULL) {
        status = BC_ENOMEM;
        goto done;
    }
    for (int i = 0; i < nt; ++i) {
        chunks[i].fn = fn;
        chunks[i].ctx = ctx;
        chunks[i].begin = n * i / nt;
        chunks[i].end = n * (i + 1) / nt;
        chunks[i].status = BC_OK;
    }
    /* chunk 0 runs on the calling thread; a thread that cannot start runs inline */
    for (int i = 1; i < nt; ++i) {
        if (pthread_create(&tids[i], NULL, bc_chunk_run, &chunks[i]) == 0)
            started[i] = 1;
    }
    bc_chunk_run(&chunks[0]);
    for (int i = 1; i < nt; ++i) {
        if (started[i])
            pthread_join(tids[i], NULL);
        else
            bc_chunk_run(&chunks[i]);
    }
    for (int i = 0; i < nt; ++i) {
        if (chunks[i].status != BC_OK) {
            status = chunks[i].status;
            break;
        }
    }
done:
    free(started);
    free(tids);
    free(chunks);
    return status;
}

typedef struct {
    bc_range_fn fn;
    void *ctx;
    int64_t n, chunk;
    atomic_llong next;    /* first item not yet taken */
    atomic_int status;    /* first failure, BC_OK while none */
} bc_dyn;

static void *bc_dyn_run(void *arg)
{
    bc_dyn *d = (bc_dyn *)arg;
    for (;;) {
        if (atomic_load_explicit(&d->status, memory_order_relaxed) != BC_OK) break;
        const int64_t b = (int64_t)atomic_fetch_add_explicit(&d->next, (long long)d->chunk, memory_order_relaxed);
        if (b >= d->n) break;
        const int64_t e = b + d->chunk < d->n ? b + d->chunk : d->n;
        const int st = d->fn(d->ctx, b, e);
        if (st != BC_OK) {
            int expected = BC_OK;
            atomic_compare_exchange_strong(&d->status, &expected, st);
            break;
        }
    }
    return NULL;
}

int bc_parallel_for_dynamic(int nthreads, int64_t n, int64_t chunk, bc_range_fn fn, void *ctx)
{
    if (n <= 0) return BC_OK;
    if (chunk < 1) chunk = 1;
    int nt = nthreads < 1 ? 1 : nthreads;
    if ((int64_t)nt > (n + chunk - 1) / chunk) nt = (int)((n + chunk - 1) / chunk);
    if (nt <= 1) return fn(ctx, 0, n);
    bc_dyn d;
    d.fn = fn;
    d.ctx = ctx;
    d.n = n;
    d.chunk = chunk;
    atomic_init(&d.next, 0);
    atomic_init(&d.status, BC_OK);
    pthread_t *tids = calloc((size_t)nt, sizeof *tids);
    if (tids == NULL) return BC_ENOMEM;
    int started = 0;
    for (int i = 1; i < nt; ++i) {   /* a thread that cannot start leaves its share to the others */
        if (pthread_create(&tids[started], NULL, bc_dyn_run, &d) == 0) ++started;
    }
    bc_dyn_run(&d);
    for (int i = 0; i < started; ++i) pthread_join(tids[i], NULL);
    free(tids);
    return atomic_load(&d.status);
}

/* ---- a team for many short phases ---------------------------------------------------------- */
typedef struct {
    pthread_mutex_t mu;
    pthread_cond_t cv;
    int parties, waiting;
    unsigned gen;
} bc_barrier;

static void bc_barrier_wait(bc_barrier *b)
{
    pthread_mutex_lock(&b->mu);
    const unsigned gen = b->gen;
    if (++b->waiting == b->parties) {
        b->waiting = 0;
        ++b->gen;
        pthread_cond_broadcast(&b->cv);
    } else {
        while (gen == b->gen) pthread_cond_wait(&b->cv, &b->mu);
    }
    pthread_mutex_unlock(&b->mu);
}

typedef struct bc_team bc_team;
typedef struct {
    bc_team *team;
    int index;       /* share index */
} bc_member;

struct bc_team {
    bc_range_fn fn;
    bc_phase_fn prepare;
    void *ctx;
    int64_t nphase, n;
    int nshare;          /* shares of [0, n) */
    int *orphan;         /* shares whose thread did not start: run by the leader */
    bc_barrier bar;
    int stop;            /* set by the leader (under the barrier's ordering) */
    atomic_int status;   /* first failure */
};

static void bc_team_share(bc_team *t, int i)
{
    const int64_t b = t->n * i / t->nshare, e = t->n * (i + 1) / t->nshare;
    const int st = t->fn(t->ctx, b, e);
    if (st != BC_OK) {
        int expected = BC_OK;
        atomic_compare_exchange_strong(&t->status, &expected, st);
    }
}

static void bc_team_loop(bc_team *t, int index)
{
    for (int64_t p = 0; p < t->nphase; ++p) {
        if (index == 0) {
            int st = atomic_load(&t->status);
            if (st == BC_OK) st = t->prepare(t->ctx, p);
            if (st != BC_OK) {
                int expected = BC_OK;
                atomic_compare_exchange_strong(&t->status, &expected, st);
                t->stop = 1;
            }
        }
        bc_barrier_wait(&t->bar);   /* the leader's preparation is visible to all */
        if (t->stop) break;
        bc_team_share(t, index);
        if (index == 0)
            for (int i = 1; i < t->nshare; ++i)
                if (t->orphan[i]) bc_team_share(t, i);
        bc_barrier_wait(&t->bar);   /* the phase is done everywhere */
    }
}

static void *bc_member_run(void *arg)
{
    bc_member *m = (bc_member *)arg;
    bc_team_loop(m->team, m->index);
    return NULL;
}

int bc_parallel_phases(int nthreads, int64_t nphase, int64_t n, int64_t min_chunk, bc_range_fn fn,
                       bc_phase_fn prepare, void *ctx)
{
    if (nphase <= 0) return BC_OK;
    const int nt = team_size(nthreads, n, min_chunk);
    bc_team t;
    t.fn = fn;
    t.prepare = prepare;
    t.ctx = ctx;
    t.nphase = nphase;
    t.n = n;
    t.nshare = nt;
    t.stop = 0;
    atomic_init(&t.status, BC_OK);
    t.bar.parties = 1;
    t.bar.waiting = 0;
    t.bar.gen = 0;
    pthread_t *tids = calloc((size_t)nt, sizeof *tids);
    bc_member *members = calloc((size_t)nt, sizeof *members);
    t.orphan = calloc((size_t)nt, sizeof *t.orphan);
    int status = BC_OK;
    if (tids == NULL || members == NULL || t.orphan == NULL) {
        status = BC_ENOMEM;
        goto done;
    }
    if (pthread_mutex_init(&t.bar.mu, NULL) != 0) {
        status = BC_ENOMEM;
        goto done;
    }
    if (pthread_cond_init(&t.bar.cv, NULL) != 0) {
        pthread_mutex_destroy(&t.bar.mu);
        status = BC_ENOMEM;
        goto done;
    }
    /* the barrier counts the leader and every member that started; members block on it first,
     * so the party count is final before anyone waits (set under the mutex) */
    pthread_mutex_lock(&t.bar.mu);
    int started = 0;
    for (int i = 1; i < nt; ++i) {
        members[i].team = &t;
        members[i].index = i;
        if (pthread_create(&tids[i], NULL, bc_member_run, &members[i]) == 0) {
            ++started;
            t.orphan[i] = 0;
        } else {
            t.orphan[i] = 1;
        }
    }
    t.bar.parties = 1 + started;
    pthread_mutex_unlock(&t.bar.mu);
    bc_team_loop(&t, 0);
    for (int i = 1; i < nt; ++i)
        if (!t.orphan[i]) pthread_join(tids[i], NULL);
    pthread_cond_destroy(&t.bar.cv);
    pthread_mutex_destroy(&t.bar.mu);
    status = atomic_load(&t.status);
done:
    free(t.orphan);
    free(members);
    free(tids);
    return status;
}
