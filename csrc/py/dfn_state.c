/*
 * py/dfn_state.c -- the state of a stateful DFN handle, in and out:
 *
 *   dfn_get_state(sim) -> (t, y);            dfn_set_state(sim, t, y)
 *   parallel_get_state(cells) -> (t, y);     parallel_set_state(cells, t, y)
 *   dfn_stats(sim), parallel_stats(cells) -> the counters, in the order of DFN_STATS
 *
 * y must have the handle's size and finite entries, t must be finite.  One prologue serves both
 * kinds of handle through a small table of their accessors, as one macro instantiates their entry points.
 */
#include "py/dfn.h"

#include "dfn/parallel/parallel.h"

typedef struct {
    const char *capsule, *name;
    int64_t (*size)(const void *obj);
    double (*time)(const void *obj);
    void (*get)(const void *obj, double *y);
    void (*set)(void *obj, double t, const double *y);
    void (*stats)(const void *obj, bc_dfn_stats *st);
} bc_state_ops;

static int64_t sim_size(const void *o) { return bc_dfn_sim_model((const bc_dfn_sim *)o)->n; }
static double sim_time(const void *o) { return bc_dfn_sim_time((const bc_dfn_sim *)o); }
static void sim_get(const void *o, double *y) { bc_dfn_sim_get_state((const bc_dfn_sim *)o, y); }
static void sim_set(void *o, double t, const double *y) { bc_dfn_sim_set_state((bc_dfn_sim *)o, t, y); }
static void sim_stats(const void *o, bc_dfn_stats *st) { bc_dfn_sim_stats((const bc_dfn_sim *)o, st); }
static const bc_state_ops sim_ops = { SIM_CAPSULE, "sim", sim_size, sim_time, sim_get, sim_set, sim_stats };

static int64_t par_size(const void *o) { return bc_dfn_parallel_size((const bc_dfn_parallel *)o); }
static double par_time(const void *o) { return bc_dfn_parallel_time((const bc_dfn_parallel *)o); }
static void par_get(const void *o, double *y) { bc_dfn_parallel_get_state((const bc_dfn_parallel *)o, y); }
static void par_set(void *o, double t, const double *y) { bc_dfn_parallel_set_state((bc_dfn_parallel *)o, t, y); }
static void par_stats(const void *o, bc_dfn_stats *st) { bc_dfn_parallel_stats((const bc_dfn_parallel *)o, st); }
static const bc_state_ops par_ops = { PAR_CAPSULE, "cells", par_size, par_time, par_get, par_set, par_stats };

static PyObject *bc_state_get(PyObject *args, const bc_state_ops *ops)
{
    bc_hold h = BC_HOLD(ops->capsule, ops->name, 1);
    if (!bc_parse(args, "O&", "get_state", "handle", bc_conv_hold, &h)) return NULL;
    npy_intp n = (npy_intp)ops->size(h.h->ptr);
    PyArrayObject *y = (PyArrayObject *)PyArray_ZEROS(1, &n, NPY_FLOAT64, 0);
    PyObject *result = NULL;
    if (y != NULL) {
        ops->get(h.h->ptr, (double *)PyArray_DATA(y));
        result = Py_BuildValue("dN", ops->time(h.h->ptr), (PyObject *)y);
    }
    bc_hold_release(&h);
    return result;
}

static PyObject *bc_state_set(PyObject *args, const bc_state_ops *ops)
{
    bc_hold h = BC_HOLD(ops->capsule, ops->name, 1);
    bc_real t = BC_REAL("t_s");
    bc_arr y = BC_ARR("state", NPY_FLOAT64, 1, 1);
    if (!bc_parse(args, "O&O&O&", "set_state", "handle, t_s, state", bc_conv_hold, &h, bc_conv_finite, &t,
                  bc_conv_array, &y)) return NULL;
    PyObject *result = NULL;
    if (bc_arr_size_is(&y, ops->size(h.h->ptr)) == 0 && bc_arr_finite(&y) == 0) {
        ops->set(h.h->ptr, t.value, bc_arr_f64(&y));
        result = Py_None;
        Py_INCREF(result);
    }
    bc_arr_release(&y);
    bc_hold_release(&h);
    return result;
}

static PyObject *bc_state_stats(PyObject *args, const bc_state_ops *ops)
{
    bc_hold h = BC_HOLD(ops->capsule, ops->name, 1);
    if (!bc_parse(args, "O&", "stats", "handle", bc_conv_hold, &h)) return NULL;
    bc_dfn_stats st;
    ops->stats(h.h->ptr, &st);
    bc_hold_release(&h);
    return bc_dfn_stats_tuple(&st);
}

#define BC_STATE_METHODS(prefix, ops)                                                                      \
    static PyObject *py_##prefix##_get(PyObject *m, PyObject *a) { (void)m; return bc_state_get(a, &ops); }   \
    static PyObject *py_##prefix##_set(PyObject *m, PyObject *a) { (void)m; return bc_state_set(a, &ops); }   \
    static PyObject *py_##prefix##_stats(PyObject *m, PyObject *a) { (void)m; return bc_state_stats(a, &ops); }
BC_STATE_METHODS(sim, sim_ops)
BC_STATE_METHODS(par, par_ops)

PyMethodDef bc_dfn_state_methods[] = {
    { "dfn_get_state", py_sim_get, METH_VARARGS, "(t, y) of a simulator." },
    { "dfn_set_state", py_sim_set, METH_VARARGS, "Restore a simulator's (t, y)." },
    { "parallel_get_state", py_par_get, METH_VARARGS, "(t, y) of parallel cells." },
    { "parallel_set_state", py_par_set, METH_VARARGS, "Restore parallel cells' (t, y)." },
    { "dfn_stats", py_sim_stats, METH_VARARGS, "A simulator's counters (order of DFN_STATS)." },
    { "parallel_stats", py_par_stats, METH_VARARGS, "Parallel cells' counters (order of DFN_STATS)." },
    { NULL, NULL, 0, NULL },
};
