/*
 * glue_interp.c -- _core.interp(grids, values, nchan, points, mode, nthreads) -> (npts, nchan)
 *
 * The Python wrapper (battctl.interp) validates and converts arguments; this glue
 * re-checks shapes so that no call can read out of bounds.
 */
#include "py/common.h"
#include "interp/interp.h"

static PyObject *py_interp(PyObject *module, PyObject *args)
{
    PyObject *grids_obj, *values_obj, *points_obj;
    Py_ssize_t nchan;
    int mode, nthreads;
    if (!bc_parse(args, "OOnOii", "interp", "grids, values, nchan, points, mode, nthreads", &grids_obj, &values_obj,
                  &nchan, &points_obj, &mode, &nthreads))
        return NULL;
    if (!PyTuple_Check(grids_obj)) {
        PyErr_SetString(PyExc_TypeError, "grids: expected a tuple of 1-D arrays");
        return NULL;
    }
    Py_ssize_t nd = PyTuple_GET_SIZE(grids_obj);
    if (nd < 1 || nd > BC_INTERP_MAXDIM) {
        PyErr_Format(PyExc_ValueError, "grids: %zd axes given; 1 to %d are supported", nd, BC_INTERP_MAXDIM);
        return NULL;
    }
    PyArrayObject *g[BC_INTERP_MAXDIM] = { NULL };
    PyArrayObject *values = NULL, *points = NULL, *out = NULL;
    const double *gp[BC_INTERP_MAXDIM];
    int64_t shape[BC_INTERP_MAXDIM];
    int64_t total = nchan;
    for (Py_ssize_t d = 0; d < nd; ++d) {
        g[d] = bc_f64_array(PyTuple_GET_ITEM(grids_obj, d), "grids", 1, 1);
        if (g[d] == NULL) goto fail;
        shape[d] = PyArray_DIM(g[d], 0);
        gp[d] = (const double *)PyArray_DATA(g[d]);
        total *= shape[d];
    }
    values = bc_f64_array(values_obj, "values", 1, 32);
    points = bc_f64_array(points_obj, "points", 2, 2);
    if (values == NULL || points == NULL) goto fail;
    if (PyArray_SIZE(values) != total) {
        PyErr_Format(PyExc_ValueError, "values: %zd elements, but the grid times %zd channels needs %lld",
                     (Py_ssize_t)PyArray_SIZE(values), nchan, (long long)total);
        goto fail;
    }
    if (PyArray_DIM(points, 1) != nd) {
        PyErr_Format(PyExc_ValueError, "points: %zd columns for a %zd-dimensional grid",
                     (Py_ssize_t)PyArray_DIM(points, 1), nd);
        goto fail;
    }
    npy_intp odims[2] = { PyArray_DIM(points, 0), nchan };
    out = (PyArrayObject *)PyArray_SimpleNew(2, odims, NPY_FLOAT64);
    if (out == NULL) goto fail;

    bc_err err;
    bc_err_clear(&err);
    bc_interp it;
    int st;
    Py_BEGIN_ALLOW_THREADS
    st = bc_interp_init(&it, (int)nd, shape, gp, (const double *)PyArray_DATA(values), nchan, mode, &err);
    if (st == BC_OK)
        st = bc_interp_eval(&it, PyArray_DIM(points, 0), (const double *)PyArray_DATA(points),
                            (double *)PyArray_DATA(out), nthreads, &err);
    Py_END_ALLOW_THREADS
    if (st != BC_OK) {
        bc_raise(module, &err, NULL);
        goto fail;
    }
    for (Py_ssize_t d = 0; d < nd; ++d) Py_DECREF(g[d]);
    Py_DECREF(values);
    Py_DECREF(points);
    return (PyObject *)out;
fail:
    for (Py_ssize_t d = 0; d < nd; ++d) Py_XDECREF(g[d]);
    Py_XDECREF(values);
    Py_XDECREF(points);
    Py_XDECREF(out);
    return NULL;
}

PyMethodDef bc_interp_methods[] = {
    { "interp", py_interp, METH_VARARGS,
      "interp(grids, values, nchan, points, mode, nthreads) -> ndarray (npts, nchan); see battctl.interp." },
    { NULL, NULL, 0, NULL },
};
