/*
 * phev/evaluate.c -- the multi-cycle evaluation of evaluate.h.
 */
#include "phev/evaluate.h"

#include <math.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>

#include "core/parallel.h"

#define BC_NAME(id, name) name,
const char *const bc_phev_metric_names[BC_PHEV_NMET] = { BC_PHEV_METRICS(BC_NAME) };
#undef BC_NAME

typedef struct {
    const bc_phev_ctrl *c;
    const bc_phev_plant_spec *ps;
    int64_t ncyc;
    const int64_t *offsets;
    const double *speeds, *soc0;
    double cs_threshold;
    double *metrics;
    int64_t max_len;
    atomic_llong next;
    atomic_int status;   /* the first worker failure that is not a cycle's own (memory, set-up) */
    bc_cancel *cancel;   /* polled between cycles and inside each (a cancelled cycle's row stays NaN) */
} eval_job;

/* The totals of a run's rows (the steps it made). */
static void totals(const bc_phev_ctrl *c, const bc_phev_plant_spec *ps, const double *speed, int64_t nsteps,
                   const double *rec, const int32_t *irec, double soc0, double soc_end, double we_end,
                   double cs_threshold, int term, double *m)
{
    const double dt = c->model.p.dt, ncell = c->model.p.n_s * c->model.p.n_p;
    for (int q = 0; q < BC_PHEV_NMET; ++q) m[q] = 0.0;
    double film = 0.0;
    for (int64_t k = 0; k < nsteps; ++k) {
        const double *r = rec + k * BC_PHEV_NREC;
        const int32_t *ir = irec + k * BC_PHEV_NIREC;
        m[BC_PHEV_MET_DISTANCE] += 0.5 * (speed[k] + speed[k + 1]) * dt;
        m[BC_PHEV_MET_FUEL] += r[BC_PHEV_R_FUEL] * dt;
        m[BC_PHEV_MET_CHEM] += ncell * r[BC_PHEV_R_OCV] * r[BC_PHEV_R_ICELL] * dt;
        m[BC_PHEV_MET_TERMINAL] += r[BC_PHEV_R_DELIVERED] * dt;
        m[BC_PHEV_MET_AH] += fabs(r[BC_PHEV_R_ICELL]) * dt / 3600.0;
        film += r[BC_PHEV_R_FILM_GROWTH];
        if (r[BC_PHEV_R_SOC] < cs_threshold) m[BC_PHEV_MET_TIME_CS] += dt;
        m[BC_PHEV_MET_STAGE] += r[BC_PHEV_R_G];
        const double we_next = k + 1 < nsteps ? rec[(k + 1) * BC_PHEV_NREC + BC_PHEV_R_OMEGA_E] : we_end;
        if (r[BC_PHEV_R_OMEGA_E] <= 0.0 && we_next > 0.0) m[BC_PHEV_MET_STARTS] += 1.0;
        const int src = ir[BC_PHEV_I_SOURCE];
        if (src == BC_PHEV_S_TRACTION || src == BC_PHEV_S_SOC_BOUND || src == BC_PHEV_S_ACCEL) m[BC_PHEV_MET_RELAXED] += 1.0;
        if (r[BC_PHEV_R_BRAKE_T] > 0.0) m[BC_PHEV_MET_UNMET] += r[BC_PHEV_R_BRAKE_T] * r[BC_PHEV_R_OMEGA_MG2_MID] * dt;
        m[BC_PHEV_MET_LIMITED] += ir[BC_PHEV_I_LIMITED];
    }
    m[BC_PHEV_MET_STEPS] = (double)nsteps;
    m[BC_PHEV_MET_FILM] = ps->kind == BC_PHEV_P_DFN ? film : NAN;
    m[BC_PHEV_MET_SOC_FINAL] = nsteps > 0 ? soc_end : soc0;
    m[BC_PHEV_MET_STATUS] = (double)term;
}

static int eval_worker(void *vctx, int64_t begin, int64_t end)
{
    (void)begin;
    (void)end;
    eval_job *job = (eval_job *)vctx;
    const bc_phev_ctrl *c = job->c;
    bc_err err;
    bc_err_clear(&err);
    bc_phev_work w;
    double *rec = malloc((size_t)job->max_len * BC_PHEV_NREC * sizeof *rec);
    int32_t *irec = malloc((size_t)job->max_len * BC_PHEV_NIREC * sizeof *irec);
    bc_dfn_sim *sim = NULL;
    int st = (rec && irec) ? bc_phev_work_init(&w, c, &err) : BC_ENOMEM;
    if (st == BC_OK && job->ps->kind == BC_PHEV_P_DFN) {
        st = bc_dfn_sim_new(job->ps->model, &job->ps->opts, &sim, &err);
        if (st != BC_OK) bc_phev_work_free(&w);
    }
    if (st != BC_OK) {
        free(rec);
        free(irec);
        int expected = BC_OK;
        atomic_compare_exchange_strong(&job->status, &expected, st);
        return st;
    }
    bc_phev_plant pl = { job->ps->kind, sim, job->ps->n_cells, job->ps->q_window_As, job->ps->v_min, job->ps->v_max };
    for (;;) {
        const int64_t i = (int64_t)atomic_fetch_add(&job->next, 1);
        if (i >= job->ncyc || atomic_load(&job->status) != BC_OK) break;
        if (bc_cancelled(job->cancel)) {
            int expected = BC_OK;
            atomic_compare_exchange_strong(&job->status, &expected, BC_EINTR);
            break;
        }
        const double *v = job->speeds + job->offsets[i];
        const int64_t n = job->offsets[i + 1] - job->offsets[i] - 1;
        const double soc0 = job->soc0[i];
        if (sim != NULL) bc_dfn_sim_rest(sim, 0.0, soc0, NULL);
        int64_t nsteps = 0;
        int term = BC_PHEV_T_END;
        double soc_end = soc0, we_end = 0.0;
        long fb = 0;
        bc_err_clear(&err);
        if (n > 0 &&
            bc_phev_run(c, &w, &pl, n, v, soc0, 0.0, rec, irec, &nsteps, &term, &soc_end, &we_end, &fb, job->cancel,
                        &err) == BC_EINTR) {
            int expected = BC_OK;
            atomic_compare_exchange_strong(&job->status, &expected, BC_EINTR);
            break;
        }
        totals(c, job->ps, v, nsteps, rec, irec, soc0, soc_end, we_end, job->cs_threshold, term,
               job->metrics + i * BC_PHEV_NMET);
    }
    if (sim != NULL) bc_dfn_sim_free(sim);
    bc_phev_work_free(&w);
    free(rec);
    free(irec);
    return BC_OK;
}

int bc_phev_evaluate(const bc_phev_ctrl *c, const bc_phev_plant_spec *ps, int64_t ncyc, const int64_t *offsets,
                     const double *speeds, const double *soc0, double cs_threshold, double *metrics, int nthreads,
                     bc_cancel *cancel, bc_err *err)
{
    if (ncyc < 0) return bc_fail(err, BC_EVALUE, "cycles: negative count");
    if (ps->kind == BC_PHEV_P_DFN && (ps->model == NULL || !(ps->n_cells > 0.0)))
        return bc_fail(err, BC_EVALUE, "plant: a DFN plant needs a model and a positive cell count");
    int64_t max_len = 1;
    for (int64_t i = 0; i < ncyc; ++i) {
        const int64_t L = offsets[i + 1] - offsets[i];
        if (L < 1) return bc_fail(err, BC_EVALUE, "cycles: cycle %lld is empty", (long long)i);
        if (L > max_len) max_len = L;
        if (!(soc0[i] >= 0.0 && soc0[i] <= 1.0)) return bc_fail(err, BC_EVALUE, "soc0: cycle %lld's is outside [0, 1]", (long long)i);
    }
    eval_job job;
    job.c = c;
    job.ps = ps;
    job.ncyc = ncyc;
    job.offsets = offsets;
    job.speeds = speeds;
    job.soc0 = soc0;
    job.cs_threshold = cs_threshold;
    job.metrics = metrics;
    job.max_len = max_len;
    atomic_init(&job.next, 0);
    atomic_init(&job.status, BC_OK);
    job.cancel = cancel;
    for (int64_t q = 0; q < ncyc * BC_PHEV_NMET; ++q) metrics[q] = NAN;   /* rows not run stay NaN */
    int nt = nthreads < 1 ? 1 : nthreads;
    if (nt > ncyc) nt = (int)(ncyc > 0 ? ncyc : 1);
    int st = bc_parallel_for(nt, nt, 1, eval_worker, &job);
    if (st == BC_OK) st = atomic_load(&job.status);
    if (st == BC_EINTR) return bc_fail(err, st, "evaluate interrupted (cycles not finished have NaN rows)");
    if (st == BC_ENOMEM) return bc_fail(err, st, "evaluate: no memory for a worker's records");
    if (st != BC_OK) return bc_fail(err, st, "evaluate: a worker could not start (DFN simulator set-up?)");
    return BC_OK;
}
