/*
 * py/cycles.c -- the drive-cycle Markov sampler (cycles/cycles.h) for battctl.cycles.sample:
 *
 *   mc_chain(speed_grid, accel_grid, P, p_off, off_states, dt) -> capsule: the chain, validated once
 *       (grids, probabilities in [0, 1], rows of P summing to at most 1, off states 0/1, dt > 0; the
 *       kernel renormalises each row over the feasible next accelerations)
 *   mc_simulate(chain, seed, n_paths, max_steps, terminate, want_speeds, max_samples, grid, nthreads)
 *       -> (lengths int64 (n_paths,), (speeds, offsets) or None, visits int64 (n_paths, n_grid) or None)
 *
 * Speeds come from a second pass over the same streams (paths are deterministic per (seed, path)),
 * into a buffer sized from the first pass's lengths; the offsets never come from the caller, so no
 * two paths can write the same samples.  max_samples bounds that buffer.
 */
#include "py/common.h"
#include "cycles/cycles.h"

#include <math.h>
#include <string.h>

#define MC_CAPSULE "battctl._core.mc_chain"
#define MC_MAX_GRID 100000
#define MC_MAX_THREADS 1024

typedef struct {
    bc_mc_chain ch;
    PyArrayObject *sg, *ag, *P, *poff, *off;
} mc_handle;

static void mc_handle_free(void *p)
{
    mc_handle *h = (mc_handle *)p;
    if (h == NULL) return;
    Py_XDECREF(h->sg);
    Py_XDECREF(h->ag);
    Py_XDECREF(h->P);
    Py_XDECREF(h->poff);
    Py_XDECREF(h->off);
    PyMem_Free(h);
}

/* Probabilities in [0, 1], each row of P summing to at most 1 (to 1e-9), off states 0 or 1. */
static int check_chain(const mc_handle *h, npy_intp n_v, npy_intp n_a)
{
    const double *sg = (const double *)PyArray_DATA(h->sg), *P = (const double *)PyArray_DATA(h->P);
    const double *po = (const double *)PyArray_DATA(h->poff), *off = (const double *)PyArray_DATA(h->off);
    if (!(sg[0] == 0.0)) {
        PyErr_SetString(PyExc_ValueError, "speed_grid: must start at 0");
        return -1;
    }
    for (npy_intp i = 1; i < n_v; ++i)
        if (!(sg[i] > sg[i - 1]) || !isfinite(sg[i])) {
            PyErr_SetString(PyExc_ValueError, "speed_grid: must be finite and strictly increasing");
            return -1;
        }
    for (npy_intp r = 0; r < n_v * n_a; ++r) {
        double s = 0.0;
        if (!(po[r] >= 0.0 && po[r] <= 1.0)) goto bad;
        if (!(off[r] == 0.0 || off[r] == 1.0)) {
            PyErr_Format(PyExc_ValueError, "off_states: entry %zd is neither 0 nor 1", (Py_ssize_t)r);
            return -1;
        }
        for (npy_intp j = 0; j < n_a; ++j) {
            const double q = P[r * n_a + j];
            if (!(q >= 0.0 && q <= 1.0)) goto bad;
            s += q;
        }
        if (!(s <= 1.0 + 1e-9)) {
            bc_errorf(PyExc_ValueError, "P: row %zd sums to %.12g, above 1", (Py_ssize_t)r, s);
            return -1;
        }
        continue;
    bad:
        PyErr_Format(PyExc_ValueError, "P/p_off: row %zd holds a probability outside [0, 1] (or NaN)", (Py_ssize_t)r);
        return -1;
    }
    return 0;
}

static PyObject *py_mc_chain(PyObject *module, PyObject *args)
{
    (void)module;
    PyObject *sg_o, *ag_o, *P_o, *poff_o, *off_o;
    double dt;
    if (!bc_parse(args, "OOOOOd", "mc_chain", "speed_grid, accel_grid, P, p_off, off_states, dt", &sg_o, &ag_o,
                  &P_o, &poff_o, &off_o, &dt)) return NULL;
    mc_handle *h = (mc_handle *)PyMem_Calloc(1, sizeof *h);
    if (h == NULL) return PyErr_NoMemory();
    h->sg = bc_f64_array(sg_o, "speed_grid", 1, 1);
    h->ag = bc_f64_array(ag_o, "accel_grid", 1, 1);
    h->P = bc_f64_array(P_o, "P", 3, 3);
    h->poff = bc_f64_array(poff_o, "p_off", 2, 2);
    h->off = bc_f64_array(off_o, "off_states", 2, 2);
    if (!h->sg || !h->ag || !h->P || !h->poff || !h->off) goto fail;
    const npy_intp n_v = PyArray_DIM(h->sg, 0), n_a = PyArray_DIM(h->ag, 0);
    if (n_v < 2 || n_a < 1 || n_v > 1000000 || n_a > 32767) {
        PyErr_SetString(PyExc_ValueError, "speed_grid/accel_grid: 2 to 1e6 speeds and 1 to 32767 accelerations");
        goto fail;
    }
    if (PyArray_DIM(h->P, 0) != n_v || PyArray_DIM(h->P, 1) != n_a || PyArray_DIM(h->P, 2) != n_a ||
        PyArray_DIM(h->poff, 0) != n_v || PyArray_DIM(h->poff, 1) != n_a || PyArray_DIM(h->off, 0) != n_v ||
        PyArray_DIM(h->off, 1) != n_a) {
        PyErr_SetString(PyExc_ValueError, "P, p_off, off_states: shapes do not match the grids");
        goto fail;
    }
    if (!(dt > 0.0) || !isfinite(dt)) {
        PyErr_SetString(PyExc_ValueError, "dt: must be positive and finite");
        goto fail;
    }
    const double *agp = (const double *)PyArray_DATA(h->ag);
    int i0 = -1;
    for (npy_intp j = 0; j < n_a; ++j) {
        if (!isfinite(agp[j])) {
            PyErr_SetString(PyExc_ValueError, "accel_grid: must be finite");
            goto fail;
        }
        if (agp[j] == 0.0 && i0 < 0) i0 = (int)j;
    }
    if (i0 < 0) {
        PyErr_SetString(PyExc_ValueError, "accel_grid: must contain 0");
        goto fail;
    }
    if (check_chain(h, n_v, n_a) < 0) goto fail;
    bc_mc_chain ch = { (int)n_v, (int)n_a, i0, (const double *)PyArray_DATA(h->sg), agp,
                       (const double *)PyArray_DATA(h->P), (const double *)PyArray_DATA(h->poff),
                       (const double *)PyArray_DATA(h->off), dt };
    h->ch = ch;
    return bc_handle_new(h, MC_CAPSULE, mc_handle_free);
fail:
    mc_handle_free(h);
    return NULL;
}

static PyObject *py_mc_simulate(PyObject *module, PyObject *args)
{
    bc_hold hold = BC_HOLD(MC_CAPSULE, "chain", 0);
    unsigned long long seed;
    Py_ssize_t n_paths, max_steps, max_samples;
    int terminate, want_speeds, nthreads;
    PyObject *grid_o;
    if (!bc_parse(args, "O&KnnppnOi", "mc_simulate",
                  "chain, seed, n_paths, max_steps, terminate, want_speeds, max_samples, grid, nthreads",
                  bc_conv_hold, &hold, &seed, &n_paths, &max_steps, &terminate, &want_speeds, &max_samples, &grid_o,
                  &nthreads))
        return NULL;
    const bc_mc_chain *ch = &((mc_handle *)hold.h->ptr)->ch;
    PyArrayObject *grid = NULL, *lengths = NULL, *speeds = NULL, *offsets = NULL, *visits = NULL;
    PyObject *result = NULL;
    if (n_paths < 0 || n_paths > 100000000 || max_steps < 1 || max_steps > 1000000000 || max_samples < 0) {
        PyErr_SetString(PyExc_ValueError, "n_paths must be in [0, 1e8], max_steps in [1, 1e9], max_samples >= 0");
        goto done;
    }
    if (nthreads < 1 || nthreads > MC_MAX_THREADS) {
        PyErr_Format(PyExc_ValueError, "nthreads: must be 1 to %d, got %d", MC_MAX_THREADS, nthreads);
        goto done;
    }
    npy_intp n_grid = 0;
    if (grid_o != Py_None) {
        grid = bc_f64_array(grid_o, "grid", 1, 1);
        if (grid == NULL) goto done;
        n_grid = PyArray_DIM(grid, 0);
        const double *g = (const double *)PyArray_DATA(grid);
        int ok = n_grid >= 1 && n_grid <= MC_MAX_GRID;
        for (npy_intp k = 0; ok && k < n_grid; ++k) ok = !isnan(g[k]) && (k == 0 || g[k] > g[k - 1]);
        if (!ok) {
            PyErr_Format(PyExc_ValueError, "grid: 1 to %d increasing distances (the last may be inf)", MC_MAX_GRID);
            goto done;
        }
        npy_intp d2[2] = { n_paths, n_grid };
        visits = (PyArrayObject *)PyArray_ZEROS(2, d2, NPY_INT64, 0);
        if (visits == NULL) goto done;
    }
    npy_intp d1[1] = { n_paths };
    lengths = (PyArrayObject *)PyArray_ZEROS(1, d1, NPY_INT64, 0);
    if (lengths == NULL) goto done;
    bc_err err;
    bc_err_clear(&err);
    int st;
    bc_cancel cancel;
    bc_cancel_arm(&cancel);
    Py_BEGIN_ALLOW_THREADS
    st = bc_mc_simulate(ch, (uint64_t)seed, n_paths, max_steps, terminate, (int64_t *)PyArray_DATA(lengths), NULL,
                        NULL, grid ? (const double *)PyArray_DATA(grid) : NULL, n_grid,
                        visits ? (int64_t *)PyArray_DATA(visits) : NULL, nthreads, &cancel, &err);
    Py_END_ALLOW_THREADS
    if (st != BC_OK) {
        bc_raise(module, &err, st == BC_EINTR ? (PyObject *)lengths : NULL);   /* partial: lengths, 0 = unfinished */
        goto done;
    }
    if (want_speeds) {
        offsets = (PyArrayObject *)PyArray_ZEROS(1, d1, NPY_INT64, 0);
        if (offsets == NULL) goto done;
        const int64_t *L = (const int64_t *)PyArray_DATA(lengths);
        int64_t *o = (int64_t *)PyArray_DATA(offsets);
        int64_t total = 0;
        for (npy_intp p = 0; p < n_paths; ++p) {
            o[p] = total;
            total += L[p];
        }
        if (total > (int64_t)max_samples) {
            PyErr_Format(PyExc_ValueError, "n_paths: %zd cycles would hold %lld speed samples (limit %zd)",
                         n_paths, (long long)total, max_samples);
            goto done;
        }
        npy_intp dt[1] = { (npy_intp)total };
        speeds = (PyArrayObject *)PyArray_ZEROS(1, dt, NPY_FLOAT64, 0);
        PyArrayObject *lengths2 = (PyArrayObject *)PyArray_ZEROS(1, d1, NPY_INT64, 0);
        if (speeds == NULL || lengths2 == NULL) {
            Py_XDECREF(lengths2);
            goto done;
        }
        Py_BEGIN_ALLOW_THREADS
        st = bc_mc_simulate(ch, (uint64_t)seed, n_paths, max_steps, terminate, (int64_t *)PyArray_DATA(lengths2), o,
                            (double *)PyArray_DATA(speeds), NULL, 0, NULL, nthreads, &cancel, &err);
        Py_END_ALLOW_THREADS
        int same = st == BC_OK && memcmp(PyArray_DATA(lengths2), L, (size_t)n_paths * sizeof(int64_t)) == 0;
        Py_DECREF(lengths2);
        if (st != BC_OK) {
            bc_raise(module, &err, NULL);
            goto done;
        }
        if (!same) {  /* the paths are deterministic per (seed, path): a bug if they differ */
            PyErr_SetString(PyExc_RuntimeError, "mc_simulate: the two passes disagree");
            goto done;
        }
    }
    result = Py_BuildValue("(ON O)", lengths, want_speeds ? Py_BuildValue("(OO)", speeds, offsets) : (Py_INCREF(Py_None), Py_None),
                           visits ? (PyObject *)visits : Py_None);
done:
    Py_XDECREF(grid);
    Py_XDECREF(lengths);
    Py_XDECREF(speeds);
    Py_XDECREF(offsets);
    Py_XDECREF(visits);
    return result;
}

PyMethodDef bc_cycles_methods[] = {
    { "mc_chain", py_mc_chain, METH_VARARGS,
      "mc_chain(speed_grid, accel_grid, P, p_off, off_states, dt) -> capsule: a validated Markov chain." },
    { "mc_simulate", py_mc_simulate, METH_VARARGS,
      "mc_simulate(chain, seed, n_paths, max_steps, terminate, want_speeds, max_samples, grid, nthreads) -> "
      "(lengths, (speeds, offsets) | None, visits | None); see battctl.cycles.sample." },
    { NULL, NULL, 0, NULL },
};
