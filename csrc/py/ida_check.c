/*
 * glue_ida_check.c -- _core.ida_check(k1, k2, y0, y3_guess, tout, linsol, rtol, atol, max_steps)
 *                     -> (y (nt, 3), nsteps, nresevals);  _core.have_klu() -> bool
 */
#include "py/common.h"
#include "selftest/ida_check.h"

#include <math.h>

static PyObject *py_ida_check(PyObject *module, PyObject *args)
{
    double k1, k2, y0, y3g, rtol, atol;
    int linsol;
    long max_steps;
    PyObject *tout_obj;
    if (!bc_parse(args, "ddddOiddl", "ida_check", "k1, k2, y0, y3_guess, tout, linsol, rtol, atol, max_steps", &k1,
                  &k2, &y0, &y3g, &tout_obj, &linsol, &rtol, &atol, &max_steps))
        return NULL;
    PyArrayObject *tout = bc_f64_array(tout_obj, "tout", 1, 1);
    if (tout == NULL) return NULL;
    /* The kernel starts IDACalcIC at tout[0] and integrates to each time in turn. */
    const double *tv = (const double *)PyArray_DATA(tout);
    const npy_intp nt = PyArray_DIM(tout, 0);
    const char *bad = nt < 1 ? "tout: needs at least one output time" : NULL;
    for (npy_intp k = 0; bad == NULL && k < nt; ++k)
        if (!isfinite(tv[k]) || !(tv[k] > (k ? tv[k - 1] : 0.0)))
            bad = "tout: output times must be finite, > 0 and strictly increasing";
    if (bad == NULL && (!isfinite(k1) || !isfinite(k2) || !isfinite(y0) || !isfinite(y3g) || !(k1 > 0.0) ||
                        !(k2 > 0.0) || k1 == k2))
        bad = "k1, k2: must be positive, finite and different (y0 and y3_guess finite)";
    if (bad == NULL && (!(rtol > 0.0) || !isfinite(rtol) || !(atol > 0.0) || !isfinite(atol)))
        bad = "rtol, atol: must be positive and finite";
    if (bad == NULL && (max_steps < 0 || max_steps > 1000000000L)) bad = "max_steps: must be in [0, 1e9]";
    if (bad != NULL) {
        Py_DECREF(tout);
        PyErr_SetString(PyExc_ValueError, bad);
        return NULL;
    }
    npy_intp dims[2] = { PyArray_DIM(tout, 0), 3 };
    PyArrayObject *y = (PyArrayObject *)PyArray_ZEROS(2, dims, NPY_FLOAT64, 0);
    if (y == NULL) {
        Py_DECREF(tout);
        return NULL;
    }
    bc_err err;
    bc_err_clear(&err);
    bc_ida_check_stats stats = { 0, 0 };
    int st;
    Py_BEGIN_ALLOW_THREADS
    st = bc_ida_check_solve(k1, k2, y0, y3g, (const double *)PyArray_DATA(tout), dims[0], linsol, rtol, atol,
                            max_steps, (double *)PyArray_DATA(y), &stats, &err);
    Py_END_ALLOW_THREADS
    Py_DECREF(tout);
    if (st != BC_OK) {
        bc_raise(module, &err, (PyObject *)y);
        Py_DECREF(y);
        return NULL;
    }
    return Py_BuildValue("Nll", (PyObject *)y, stats.nsteps, stats.nresevals);
}

static PyObject *py_have_klu(PyObject *module, PyObject *noargs)
{
    (void)module; (void)noargs;
    return PyBool_FromLong(bc_have_klu());
}

PyMethodDef bc_ida_check_methods[] = {
    { "ida_check", py_ida_check, METH_VARARGS, "Solve the closed-form test DAE with IDA (see battctl.ida_check)." },
    { "have_klu", py_have_klu, METH_NOARGS, "True if this build links SUNDIALS' KLU sparse solver." },
    { NULL, NULL, 0, NULL },
};
