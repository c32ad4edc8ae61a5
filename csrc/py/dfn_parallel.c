/*
 * py/dfn_parallel.c -- N DFN cells in parallel behind switches (dfn/parallel/parallel.h) for
 * battctl.cell.parallel.ParallelCells:
 *
 *   parallel_new(model, ncell, rtol, atol, max_steps) -> capsule
 *   parallel_rest(cells, t, soc[ncell], delta[ncell, nn] | None)
 *   parallel_get_state(cells) -> (t, y);  parallel_set_state(cells, t, y)
 *   parallel_run(cells, seg_t, seg_I, seg_sw int32 (nseg, ncell), t_out, limits[2]) -> (rows, term, stats)
 *   parallel_stats(cells) -> tuple in the order of DFN_STATS
 *   parallel_residual(model, sw int32 [ncell], i0, v_hold, y, yp) -> res (for tests)
 *
 * and the name tuples PARALLEL_OUTPUTS, PARALLEL_CELL_OUTPUTS, PARALLEL_TERMINATIONS.
 */
#include "py/dfn.h"

#include <math.h>
#include <string.h>

#include "dfn/parallel/parallel.h"

#define PAR_HOLD BC_HOLD(PAR_CAPSULE, "cells", 1)
#define PAR(x) ((bc_dfn_parallel *)(x).h->ptr)

static void par_free(void *p) { bc_dfn_parallel_free((bc_dfn_parallel *)p); }

static PyObject *stats_tuple(const bc_dfn_parallel *s)
{
    bc_dfn_stats st;
    bc_dfn_parallel_stats(s, &st);
    return bc_dfn_stats_tuple(&st);
}

static PyObject *py_new(PyObject *module, PyObject *args)
{
    const bc_dfn_model *m;
    bc_code ncell = BC_CODE("n_cells", 1, BC_PAR_MAXCELLS), maxst = BC_CODE("max_steps", 0, 1000000000L);
    double rtol, atol;
    if (!bc_parse(args, "O&O&ddO&", "parallel_new", "model, ncell, rtol, atol, max_steps", bc_conv_dfn_model, &m,
                  bc_conv_code, &ncell, &rtol, &atol, bc_conv_code, &maxst))
        return NULL;
    bc_err err;
    bc_err_clear(&err);
    bc_dfn_parallel *s = NULL;
    int st;
    Py_BEGIN_ALLOW_THREADS
    st = bc_dfn_parallel_new(m, (int)ncell.value, rtol, atol, maxst.value, &s, &err);
    Py_END_ALLOW_THREADS
    if (st != BC_OK) return bc_raise(module, &err, NULL);
    return bc_handle_new(s, PAR_CAPSULE, par_free);
}

static PyObject *py_rest(PyObject *module, PyObject *args)
{
    (void)module;
    bc_hold h = PAR_HOLD;
    bc_real t = BC_REAL("t_s");
    bc_arr soc = BC_ARR("soc", NPY_FLOAT64, 1, 1), d = BC_ARR("delta", NPY_FLOAT64, 1, 2);
    if (!bc_parse(args, "O&O&O&O&", "parallel_rest", "cells, t, soc, delta", bc_conv_hold, &h, bc_conv_finite, &t,
                  bc_conv_array, &soc, bc_conv_array_opt, &d))
        return NULL;
    bc_dfn_parallel *s = PAR(h);
    const int N = bc_dfn_parallel_ncell(s);
    PyObject *result = NULL;
    if (bc_arr_size_is(&soc, N) == 0 && bc_arr_finite(&soc) == 0 &&
        (d.a == NULL || (bc_arr_size_is(&d, (npy_intp)N * bc_dfn_parallel_model(s)->nn) == 0 && bc_arr_finite(&d) == 0))) {
        const double *z = bc_arr_f64(&soc);
        int ok = 1;
        for (int j = 0; j < N && ok; ++j) ok = z[j] >= 0.0 && z[j] <= 1.0;
        if (!ok) {
            PyErr_SetString(PyExc_ValueError, "soc: every cell's SOC must be in [0, 1]");
        } else {
            bc_dfn_parallel_rest(s, t.value, z, bc_arr_f64(&d));
            result = Py_None;
            Py_INCREF(result);
        }
    }
    bc_arr_release(&d);
    bc_arr_release(&soc);
    bc_hold_release(&h);
    return result;
}

/* The times (bc_check_schedule_times), one finite pack current and one switch row per segment. */
static int check_segments(const bc_arr *segt, const bc_arr *segI, const bc_arr *segw, const bc_arr *tout, int N)
{
    if (bc_check_schedule_times(segt, tout) < 0) return -1;
    const npy_intp nseg = bc_arr_dim(segt, 0) - 1;
    if (bc_arr_size_is(segI, nseg) < 0 || bc_arr_size_is(segw, nseg * N) < 0 || bc_arr_finite(segI) < 0) return -1;
    return 0;
}

static PyObject *py_run(PyObject *module, PyObject *args)
{
    bc_hold h = PAR_HOLD;
    bc_arr segt = BC_ARR("seg_t", NPY_FLOAT64, 1, 1), segI = BC_ARR("seg_I", NPY_FLOAT64, 1, 1);
    bc_arr segw = BC_ARR("seg_sw", NPY_INT32, 1, 2), tout = BC_ARR("t_out", NPY_FLOAT64, 1, 1);
    bc_arr lim = BC_ARR("limits", NPY_FLOAT64, 1, 1);
    if (!bc_parse(args, "O&O&O&O&O&O&", "parallel_run", "cells, seg_t, seg_I, seg_sw, t_out, limits", bc_conv_hold,
                  &h, bc_conv_array, &segt, bc_conv_array, &segI, bc_conv_array, &segw, bc_conv_array, &tout,
                  bc_conv_array, &lim))
        return NULL;
    bc_dfn_parallel *s = PAR(h);
    const int N = bc_dfn_parallel_ncell(s), nq = bc_par_nout(N);
    PyArrayObject *out = NULL;
    PyObject *result = NULL;
    if (check_segments(&segt, &segI, &segw, &tout, N) < 0 || bc_arr_size_is(&lim, BC_PAR_NLIM) < 0) goto done;
    const int64_t nseg = bc_arr_dim(&segt, 0) - 1, nout = bc_arr_dim(&tout, 0);
    npy_intp dims[2] = { (npy_intp)(nout + 1), nq };
    if ((out = (PyArrayObject *)PyArray_ZEROS(2, dims, NPY_FLOAT64, 0)) == NULL) goto done;
    bc_err err;
    bc_err_clear(&err);
    int64_t nrow = 0;
    int term = 0, st;
    bc_cancel cancel;
    bc_cancel_arm(&cancel);
    bc_dfn_parallel_set_cancel(s, &cancel);
    Py_BEGIN_ALLOW_THREADS
    st = bc_dfn_parallel_run(s, nseg, bc_arr_f64(&segt), bc_arr_f64(&segI), (const int *)PyArray_DATA(segw.a), nout,
                             bc_arr_f64(&tout), bc_arr_f64(&lim), (double *)PyArray_DATA(out), &nrow, &term, &err);
    Py_END_ALLOW_THREADS
    bc_dfn_parallel_set_cancel(s, NULL);
    PyObject *rows = PySequence_GetSlice((PyObject *)out, 0, (Py_ssize_t)nrow);
    PyObject *stats = stats_tuple(s);
    if (rows == NULL || stats == NULL) {
        Py_XDECREF(rows);
        Py_XDECREF(stats);
        goto done;
    }
    PyObject *tup = Py_BuildValue("NiN", rows, term, stats);
    if (tup == NULL) goto done;
    if (st != BC_OK) {
        bc_raise(module, &err, tup);
        Py_DECREF(tup);
        goto done;
    }
    result = tup;
done:
    Py_XDECREF(out);
    bc_arr_release(&lim);
    bc_arr_release(&tout);
    bc_arr_release(&segw);
    bc_arr_release(&segI);
    bc_arr_release(&segt);
    bc_hold_release(&h);
    return result;
}

static PyObject *py_residual(PyObject *module, PyObject *args)
{
    (void)module;
    const bc_dfn_model *m;
    bc_arr w = BC_ARR("sw", NPY_INT32, 1, 1), y = BC_ARR("y", NPY_FLOAT64, 1, 1), yp = BC_ARR("yp", NPY_FLOAT64, 1, 1);
    double i0, vh;
    if (!bc_parse(args, "O&O&ddO&O&", "parallel_residual", "model, sw, i0, v_hold, y, yp", bc_conv_dfn_model, &m,
                  bc_conv_array, &w, &i0, &vh, bc_conv_array, &y, bc_conv_array, &yp))
        return NULL;
    PyArrayObject *res = NULL;
    const npy_intp N = bc_arr_dim(&w, 0);
    if (N < 1 || N > BC_PAR_MAXCELLS) {
        PyErr_Format(PyExc_ValueError, "sw: 1 to %d cells", BC_PAR_MAXCELLS);
        goto done;
    }
    const npy_intp n = N * (npy_intp)m->n + 1;
    if (bc_arr_size_is(&y, n) < 0 || bc_arr_size_is(&yp, n) < 0) goto done;
    res = (PyArrayObject *)PyArray_ZEROS(1, &n, NPY_FLOAT64, 0);
    if (res == NULL) goto done;
    if (bc_dfn_parallel_residual(m, (int)N, (const int *)PyArray_DATA(w.a), i0, vh, bc_arr_f64(&y), bc_arr_f64(&yp),
                                 (double *)PyArray_DATA(res)) != 0) {
        PyErr_SetString(PyExc_ValueError, "y: the residual is not defined there (a concentration outside its range)");
        Py_CLEAR(res);
    }
done:
    bc_arr_release(&yp);
    bc_arr_release(&y);
    bc_arr_release(&w);
    return (PyObject *)res;
}

int bc_dfn_parallel_add_names(PyObject *module)
{
    const char *terms[BC_PAR_NLIM + 1] = { "end" };
    for (int k = 0; k < BC_PAR_NLIM; ++k) terms[k + 1] = bc_par_limit_names[k];
    if (bc_add_names(module, "PARALLEL_OUTPUTS", bc_par_output_names, BC_PAR_OUT_CELLS) < 0 ||
        bc_add_names(module, "PARALLEL_CELL_OUTPUTS", bc_par_cell_output_names, BC_PAR_NCELLOUT) < 0 ||
        bc_add_names(module, "PARALLEL_TERMINATIONS", terms, BC_PAR_NLIM + 1) < 0)
        return -1;
    return 0;
}

PyMethodDef bc_dfn_parallel_methods[] = {
    { "parallel_residual", py_residual, METH_VARARGS, "The C residual of the parallel cells (for tests)." },
    { "parallel_new", py_new, METH_VARARGS, "N DFN cells in parallel behind switches (capsule)." },
    { "parallel_rest", py_rest, METH_VARARGS, "Put every cell at rest at its SOC." },
    { "parallel_run", py_run, METH_VARARGS, "Integrate segments of pack current and switches." },
    { NULL, NULL, 0, NULL },
};
