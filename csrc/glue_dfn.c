/*
 * glue_dfn.c -- CPython bindings of the DFN kernel (battctl.cell.dfn is the public API).
 *
 *   dfn_param_names() -> tuple of str             (the C struct order)
 *   dfn_layout(params, mesh) -> (n, mu, ml, diff_id, scales)
 *   dfn_residual(params, mesh, y, yp, mode, value) -> res
 *   dfn_rest_state(params, mesh, soc, delta|None) -> y
 *   dfn_new(params, mesh, rtol, atol, linsol[, integrator]) -> capsule (linsol 0 band, 1 KLU, 2 KLU analytic;
 *       integrator 0 IDA, 1 battctl's BDF) (the simulator; freed with the capsule)
 *   dfn_rest(sim, t, soc, delta|None);  dfn_get_state(sim) -> (t, y);  dfn_set_state(sim, t, y)
 *   dfn_run(sim, seg_t, seg_mode, seg_val, t_out, limits, want_y) -> (out, y_out|None, term, stats)
 *   dfn_step(sim, dt, mode, value, vmin, vmax, socmin, socmax) -> (row, film_before, term): one segment of
 *       dt seconds from the simulator's time, the output row at its end (the closed-loop fast path)
 *   dfn_stats(sim) -> tuple
 * `mesh` is (nn, ns, np, nr_n, nr_p).  Python validates values; the glue checks shapes.
 */
#include "glue_common.h"

#include <math.h>
#include <string.h>
#include "dfn/dfn_model.h"
#include "dfn/dfn_sim.h"
#include "dfn/jac_sparse.h"

#define SIM_CAPSULE "battctl._core.dfn_sim"

static int parse_params(PyObject *obj, bc_dfn_params *p)
{
    PyArrayObject *arr = bc_f64_array(obj, "params", 1, 1);
    if (arr == NULL) return -1;
    if (PyArray_DIM(arr, 0) != bc_dfn_param_count()) {
        PyErr_Format(PyExc_ValueError, "params: expected %d values, got %zd", bc_dfn_param_count(),
                     (Py_ssize_t)PyArray_DIM(arr, 0));
        Py_DECREF(arr);
        return -1;
    }
    bc_dfn_params_unpack((const double *)PyArray_DATA(arr), p);
    Py_DECREF(arr);
    return 0;
}

static int parse_model(PyObject *module, PyObject *pobj, PyObject *mesh, bc_dfn_model *m, bc_dfn_params *p)
{
    int nn, ns, np, nrn, nrp;
    if (parse_params(pobj, p) < 0) return -1;
    if (!PyArg_ParseTuple(mesh, "iiiii;mesh: expected (nn, ns, np, nr_n, nr_p)", &nn, &ns, &np, &nrn, &nrp))
        return -1;
    bc_err err;
    bc_err_clear(&err);
    if (bc_dfn_model_init(m, p, nn, ns, np, nrn, nrp, &err) != BC_OK) {
        bc_raise(module, &err, NULL);
        return -1;
    }
    return 0;
}

static PyArrayObject *vec_arg(PyObject *obj, const char *name, int64_t n)
{
    PyArrayObject *a = bc_f64_array(obj, name, 1, 1);
    if (a && PyArray_DIM(a, 0) != n) {
        PyErr_Format(PyExc_ValueError, "%s: expected length %lld, got %zd", name, (long long)n,
                     (Py_ssize_t)PyArray_DIM(a, 0));
        Py_DECREF(a);
        return NULL;
    }
    return a;
}

static PyObject *py_param_names(PyObject *module, PyObject *noargs)
{
    (void)module; (void)noargs;
    int n = bc_dfn_param_count();
    PyObject *t = PyTuple_New(n);
    if (t == NULL) return NULL;
    for (int k = 0; k < n; ++k) {
        PyObject *s = PyUnicode_FromString(bc_dfn_param_name(k));
        if (s == NULL) {
            Py_DECREF(t);
            return NULL;
        }
        PyTuple_SET_ITEM(t, k, s);
    }
    return t;
}

static PyObject *py_layout(PyObject *module, PyObject *args)
{
    PyObject *pobj, *mesh;
    if (!PyArg_ParseTuple(args, "OO", &pobj, &mesh)) return NULL;
    bc_dfn_model m;
    bc_dfn_params p;
    if (parse_model(module, pobj, mesh, &m, &p) < 0) return NULL;
    npy_intp dims[1] = { (npy_intp)m.n };
    PyArrayObject *id = (PyArrayObject *)PyArray_ZEROS(1, dims, NPY_FLOAT64, 0);
    PyArrayObject *sc = (PyArrayObject *)PyArray_ZEROS(1, dims, NPY_FLOAT64, 0);
    if (id == NULL || sc == NULL) {
        Py_XDECREF(id);
        Py_XDECREF(sc);
        return NULL;
    }
    bc_dfn_diff_id(&m, (double *)PyArray_DATA(id));
    bc_dfn_scales(&m, (double *)PyArray_DATA(sc));
    int64_t mu, ml;
    bc_dfn_bandwidths(&m, &mu, &ml);
    return Py_BuildValue("LLLNN", (long long)m.n, (long long)mu, (long long)ml, (PyObject *)id, (PyObject *)sc);
}

static PyObject *py_residual(PyObject *module, PyObject *args)
{
    PyObject *pobj, *mesh, *yobj, *ypobj;
    int mode;
    double value;
    if (!PyArg_ParseTuple(args, "OOOOid", &pobj, &mesh, &yobj, &ypobj, &mode, &value)) return NULL;
    bc_dfn_model m;
    bc_dfn_params p;
    if (parse_model(module, pobj, mesh, &m, &p) < 0) return NULL;
    PyArrayObject *y = vec_arg(yobj, "y", m.n);
    if (y == NULL) return NULL;
    PyArrayObject *yp = vec_arg(ypobj, "yp", m.n);
    if (yp == NULL) {
        Py_DECREF(y);
        return NULL;
    }
    npy_intp dims[1] = { (npy_intp)m.n };
    PyArrayObject *res = (PyArrayObject *)PyArray_ZEROS(1, dims, NPY_FLOAT64, 0);
    if (res != NULL) {
        Py_BEGIN_ALLOW_THREADS
        bc_dfn_residual(&m, (const double *)PyArray_DATA(y), (const double *)PyArray_DATA(yp), mode, value,
                        (double *)PyArray_DATA(res));
        Py_END_ALLOW_THREADS
    }
    Py_DECREF(y);
    Py_DECREF(yp);
    return (PyObject *)res;
}

/* dfn_jacobian(params, mesh, y, yp, cj, mode, value, floor[, analytic]) -> dense dF/dy + cj dF/dy'
 * from the coloured sparse difference quotients of the KLU path (increments max(sqrt(eps)|y|, floor))
 * or, with analytic=True, from jacobian.c (tests). */
static PyObject *py_jacobian(PyObject *module, PyObject *args)
{
    PyObject *pobj, *mesh, *yobj, *ypobj, *fobj;
    double cj, value;
    int mode, analytic = 0;
    if (!PyArg_ParseTuple(args, "OOOOdidO|p", &pobj, &mesh, &yobj, &ypobj, &cj, &mode, &value, &fobj, &analytic))
        return NULL;
    bc_dfn_model m;
    bc_dfn_params p;
    if (parse_model(module, pobj, mesh, &m, &p) < 0) return NULL;
    PyArrayObject *y = vec_arg(yobj, "y", m.n), *yp = NULL, *dense = NULL, *fl = NULL;
    double *work = NULL;
    bc_dfn_csc csc;
    memset(&csc, 0, sizeof csc);
    PyObject *result = NULL;
    if (y == NULL || (yp = vec_arg(ypobj, "yp", m.n)) == NULL || (fl = vec_arg(fobj, "floor", m.n)) == NULL)
        goto done;
    bc_err err;
    bc_err_clear(&err);
    if (bc_dfn_csc_build(&m, &csc, &err) != BC_OK) {
        bc_raise(module, &err, NULL);
        goto done;
    }
    work = (double *)PyMem_Malloc((size_t)(5 * m.n + csc.nnz) * sizeof(double));
    npy_intp dims[2] = { (npy_intp)m.n, (npy_intp)m.n };
    dense = (PyArrayObject *)PyArray_ZEROS(2, dims, NPY_FLOAT64, 0);
    if (work == NULL || dense == NULL) {
        PyErr_NoMemory();
        goto done;
    }
    double *r0 = work, *scale = work + m.n, *val = work + 5 * m.n, *D = (double *)PyArray_DATA(dense);
    const double *yv = (const double *)PyArray_DATA(y), *ypv = (const double *)PyArray_DATA(yp);
    bc_dfn_residual(&m, yv, ypv, mode, value, r0);
    (void)scale;
    if (analytic) {
        int rc = bc_dfn_jac_analytic(&m, &csc, mode, value, cj, yv, val);
        if (rc == 1) {
            PyErr_SetString(PyExc_ValueError, "y: analytic Jacobian not finite (electrolyte concentration <= 0?)");
            goto done;
        }
        if (rc != 0) {
            PyErr_SetString(PyExc_RuntimeError, "analytic Jacobian: an entry outside the pattern");
            goto done;
        }
    } else if (bc_dfn_jac_fd(&m, &csc, mode, value, cj, yv, ypv, r0, (const double *)PyArray_DATA(fl), work + 2 * m.n, work + 3 * m.n,
                      work + 4 * m.n, val) != 0) {
        PyErr_SetString(PyExc_ValueError, "y: residual not defined (electrolyte concentration <= 0)");
        goto done;
    }
    for (int64_t j = 0; j < m.n; ++j)
        for (sunindextype k = csc.colptr[j]; k < csc.colptr[j + 1]; ++k) D[csc.rowval[k] * m.n + j] = val[k];
    result = Py_BuildValue("Oi", (PyObject *)dense, csc.ncolor);
done:
    bc_dfn_csc_free(&csc);
    PyMem_Free(work);
    Py_XDECREF(dense);
    Py_XDECREF(fl);
    Py_XDECREF(yp);
    Py_XDECREF(y);
    return result;
}

static PyArrayObject *delta_arg(PyObject *obj, int nn)
{
    if (obj == Py_None) return NULL;
    return vec_arg(obj, "delta", nn);
}

static PyObject *py_rest_state(PyObject *module, PyObject *args)
{
    PyObject *pobj, *mesh, *dobj;
    double soc;
    if (!PyArg_ParseTuple(args, "OOdO", &pobj, &mesh, &soc, &dobj)) return NULL;
    bc_dfn_model m;
    bc_dfn_params p;
    if (parse_model(module, pobj, mesh, &m, &p) < 0) return NULL;
    PyArrayObject *d = delta_arg(dobj, m.nn);
    if (d == NULL && PyErr_Occurred()) return NULL;
    npy_intp dims[1] = { (npy_intp)m.n };
    PyArrayObject *y = (PyArrayObject *)PyArray_ZEROS(1, dims, NPY_FLOAT64, 0);
    double *yp = (double *)PyMem_Malloc((size_t)m.n * sizeof(double));
    if (y == NULL || yp == NULL) {
        Py_XDECREF(y);
        Py_XDECREF(d);
        PyMem_Free(yp);
        return PyErr_NoMemory();
    }
    bc_dfn_rest_state(&m, soc, d ? (const double *)PyArray_DATA(d) : NULL, (double *)PyArray_DATA(y), yp);
    PyMem_Free(yp);
    Py_XDECREF(d);
    return (PyObject *)y;
}

static void sim_destructor(PyObject *cap)
{
    bc_dfn_sim *s = (bc_dfn_sim *)PyCapsule_GetPointer(cap, SIM_CAPSULE);
    bc_dfn_sim_free(s);
}

static bc_dfn_sim *get_sim(PyObject *cap)
{
    return (bc_dfn_sim *)PyCapsule_GetPointer(cap, SIM_CAPSULE);
}

static PyObject *py_new(PyObject *module, PyObject *args)
{
    PyObject *pobj, *mesh;
    double rtol, atol;
    int linsol, integrator = BC_DFN_INT_IDA;
    if (!PyArg_ParseTuple(args, "OOddi|i", &pobj, &mesh, &rtol, &atol, &linsol, &integrator)) return NULL;
    bc_dfn_params p;
    int nn, ns, np, nrn, nrp;
    if (parse_params(pobj, &p) < 0) return NULL;
    if (!PyArg_ParseTuple(mesh, "iiiii;mesh: expected (nn, ns, np, nr_n, nr_p)", &nn, &ns, &np, &nrn, &nrp))
        return NULL;
    bc_err err;
    bc_err_clear(&err);
    bc_dfn_sim *s = NULL;
    int st;
    Py_BEGIN_ALLOW_THREADS
    st = bc_dfn_sim_new(&p, nn, ns, np, nrn, nrp, rtol, atol, linsol, integrator, &s, &err);
    Py_END_ALLOW_THREADS
    if (st != BC_OK) return bc_raise(module, &err, NULL);
    PyObject *cap = PyCapsule_New(s, SIM_CAPSULE, sim_destructor);
    if (cap == NULL) bc_dfn_sim_free(s);
    return cap;
}

static PyObject *py_rest(PyObject *module, PyObject *args)
{
    (void)module;
    PyObject *cap, *dobj;
    double t, soc;
    if (!PyArg_ParseTuple(args, "OddO", &cap, &t, &soc, &dobj)) return NULL;
    bc_dfn_sim *s = get_sim(cap);
    if (s == NULL) return NULL;
    PyArrayObject *d = delta_arg(dobj, bc_dfn_sim_model(s)->nn);
    if (d == NULL && PyErr_Occurred()) return NULL;
    bc_dfn_sim_rest(s, t, soc, d ? (const double *)PyArray_DATA(d) : NULL);
    Py_XDECREF(d);
    Py_RETURN_NONE;
}

static PyObject *py_get_state(PyObject *module, PyObject *args)
{
    (void)module;
    PyObject *cap;
    if (!PyArg_ParseTuple(args, "O", &cap)) return NULL;
    bc_dfn_sim *s = get_sim(cap);
    if (s == NULL) return NULL;
    npy_intp dims[1] = { (npy_intp)bc_dfn_sim_model(s)->n };
    PyArrayObject *y = (PyArrayObject *)PyArray_ZEROS(1, dims, NPY_FLOAT64, 0);
    if (y == NULL) return NULL;
    bc_dfn_sim_get_state(s, (double *)PyArray_DATA(y));
    return Py_BuildValue("dN", bc_dfn_sim_time(s), (PyObject *)y);
}

static PyObject *py_set_state(PyObject *module, PyObject *args)
{
    (void)module;
    PyObject *cap, *yobj;
    double t;
    if (!PyArg_ParseTuple(args, "OdO", &cap, &t, &yobj)) return NULL;
    bc_dfn_sim *s = get_sim(cap);
    if (s == NULL) return NULL;
    PyArrayObject *y = vec_arg(yobj, "state", bc_dfn_sim_model(s)->n);
    if (y == NULL) return NULL;
    bc_dfn_sim_set_state(s, t, (const double *)PyArray_DATA(y));
    Py_DECREF(y);
    Py_RETURN_NONE;
}

static PyObject *stats_tuple(const bc_dfn_sim *s)
{
    long st[BC_DFN_NSTAT];
    bc_dfn_sim_stats(s, st);
    return Py_BuildValue("lllllllll", st[0], st[1], st[2], st[3], st[4], st[5], st[6], st[7], st[8]);
}

static PyObject *py_stats(PyObject *module, PyObject *args)
{
    (void)module;
    PyObject *cap;
    if (!PyArg_ParseTuple(args, "O", &cap)) return NULL;
    bc_dfn_sim *s = get_sim(cap);
    return s ? stats_tuple(s) : NULL;
}

static PyObject *py_run(PyObject *module, PyObject *args)
{
    PyObject *cap, *tobj, *mobj, *vobj, *oobj, *lobj;
    int want_y;
    if (!PyArg_ParseTuple(args, "OOOOOOp", &cap, &tobj, &mobj, &vobj, &oobj, &lobj, &want_y)) return NULL;
    bc_dfn_sim *s = get_sim(cap);
    if (s == NULL) return NULL;
    const int64_t n = bc_dfn_sim_model(s)->n;
    PyArrayObject *segt = NULL, *segm = NULL, *segv = NULL, *tout = NULL, *lim = NULL, *out = NULL, *outy = NULL;
    PyObject *result = NULL;
    int *modes = NULL;
    segt = bc_f64_array(tobj, "seg_t", 1, 1);
    if (segt == NULL) goto fail;
    int64_t nseg = PyArray_DIM(segt, 0) - 1;
    if (nseg < 1) {
        PyErr_SetString(PyExc_ValueError, "seg_t: need at least two breakpoints");
        goto fail;
    }
    if ((segm = vec_arg(mobj, "seg_mode", nseg)) == NULL || (segv = vec_arg(vobj, "seg_val", nseg)) == NULL ||
        (tout = bc_f64_array(oobj, "t_out", 1, 1)) == NULL || (lim = vec_arg(lobj, "limits", BC_DFN_NLIM)) == NULL)
        goto fail;
    int64_t nout = PyArray_DIM(tout, 0);
    modes = (int *)PyMem_Malloc((size_t)nseg * sizeof(int));
    if (modes == NULL) {
        PyErr_NoMemory();
        goto fail;
    }
    for (int64_t k = 0; k < nseg; ++k) modes[k] = (int)((const double *)PyArray_DATA(segm))[k];
    npy_intp dims[2] = { (npy_intp)(nout + 1), BC_DFN_NOUT };
    out = (PyArrayObject *)PyArray_ZEROS(2, dims, NPY_FLOAT64, 0);
    if (out == NULL) goto fail;
    if (want_y) {
        npy_intp dy[2] = { (npy_intp)(nout + 1), (npy_intp)n };
        outy = (PyArrayObject *)PyArray_ZEROS(2, dy, NPY_FLOAT64, 0);
        if (outy == NULL) goto fail;
    }
    bc_err err;
    bc_err_clear(&err);
    int64_t nrow = 0;
    int term = 0, st;
    Py_BEGIN_ALLOW_THREADS
    st = bc_dfn_sim_run(s, nseg, (const double *)PyArray_DATA(segt), modes, (const double *)PyArray_DATA(segv),
                        nout, (const double *)PyArray_DATA(tout), (const double *)PyArray_DATA(lim),
                        (double *)PyArray_DATA(out), outy ? (double *)PyArray_DATA(outy) : NULL, &nrow, &term, &err);
    Py_END_ALLOW_THREADS
    /* keep only the rows written */
    PyObject *rows = PySequence_GetSlice((PyObject *)out, 0, (Py_ssize_t)nrow);
    PyObject *yrows = outy ? PySequence_GetSlice((PyObject *)outy, 0, (Py_ssize_t)nrow) : (Py_INCREF(Py_None), Py_None);
    if (rows == NULL || yrows == NULL) {
        Py_XDECREF(rows);
        Py_XDECREF(yrows);
        goto fail;
    }
    PyObject *tup = Py_BuildValue("NNiN", rows, yrows, term, stats_tuple(s));
    if (tup == NULL) goto fail;
    if (st != BC_OK) {
        bc_raise(module, &err, tup);
        Py_DECREF(tup);
        goto fail;
    }
    result = tup;
fail:
    PyMem_Free(modes);
    Py_XDECREF(outy);
    Py_XDECREF(out);
    Py_XDECREF(lim);
    Py_XDECREF(tout);
    Py_XDECREF(segv);
    Py_XDECREF(segm);
    Py_XDECREF(segt);
    return result;
}

static PyObject *py_step(PyObject *module, PyObject *args)
{
    PyObject *cap;
    double dt, value, lim[BC_DFN_NLIM] = { NAN, NAN, NAN, NAN, NAN };
    int mode;
    if (!PyArg_ParseTuple(args, "Odiddddd", &cap, &dt, &mode, &value, &lim[0], &lim[1], &lim[2], &lim[3])) return NULL;
    bc_dfn_sim *s = get_sim(cap);
    if (s == NULL) return NULL;
    if (!(dt > 0.0) || !isfinite(dt)) {
        PyErr_SetString(PyExc_ValueError, "dt_s: must be positive and finite");
        return NULL;
    }
    const double t0 = bc_dfn_sim_time(s);
    const double d0 = bc_dfn_sim_mean_delta(s);
    double seg_t[2] = { t0, t0 + dt }, out[2 * BC_DFN_NOUT];
    int64_t nrow = 0;
    int term = 0, st;
    bc_err err;
    bc_err_clear(&err);
    Py_BEGIN_ALLOW_THREADS
    st = bc_dfn_sim_run(s, 1, seg_t, &mode, &value, 1, &seg_t[1], lim, out, NULL, &nrow, &term, &err);
    Py_END_ALLOW_THREADS
    if (st != BC_OK) {
        npy_intp dims[2] = { (npy_intp)nrow, BC_DFN_NOUT };
        PyArrayObject *rows = (PyArrayObject *)PyArray_ZEROS(2, dims, NPY_FLOAT64, 0);
        if (rows == NULL) return NULL;
        memcpy(PyArray_DATA(rows), out, (size_t)nrow * BC_DFN_NOUT * sizeof(double));
        PyObject *partial = Py_BuildValue("(Nd)", rows, d0);
        if (partial == NULL) return NULL;
        bc_raise(module, &err, partial);
        Py_DECREF(partial);
        return NULL;
    }
    const double *r = out + (nrow - 1) * BC_DFN_NOUT;
    return Py_BuildValue("(dddddd)di", r[0], r[1], r[2], r[3], r[4], r[5], d0, term);
}

/* dfn_mass(params, mesh) -> dF/dy' as the vector of its diagonal (the BDF's refactorisation uses it;
 * for tests against differences of the Jacobian in cj) */
static PyObject *py_mass(PyObject *module, PyObject *args)
{
    PyObject *pobj, *mesh;
    if (!PyArg_ParseTuple(args, "OO", &pobj, &mesh)) return NULL;
    bc_dfn_model m;
    bc_dfn_params p;
    if (parse_model(module, pobj, mesh, &m, &p) < 0) return NULL;
    bc_err err;
    bc_err_clear(&err);
    bc_dfn_csc csc;
    if (bc_dfn_csc_build(&m, &csc, &err) != BC_OK) return bc_raise(module, &err, NULL);
    npy_intp dims[1] = { (npy_intp)m.n };
    PyArrayObject *d = (PyArrayObject *)PyArray_ZEROS(1, dims, NPY_FLOAT64, 0);
    sunindextype *pos = (sunindextype *)PyMem_Malloc((size_t)m.n * sizeof *pos);
    double *coef = (double *)PyMem_Malloc((size_t)m.n * sizeof *coef);
    int64_t k = -2;
    if (d != NULL && pos != NULL && coef != NULL) k = bc_dfn_mass_diag(&m, &csc, pos, coef);
    if (k >= 0) {
        double *dv = (double *)PyArray_DATA(d);
        for (int64_t q = 0; q < k; ++q) dv[csc.rowval[pos[q]]] += coef[q];  /* diagonal: row = column */
    } else if (k == -1) {
        PyErr_SetString(PyExc_RuntimeError, "dF/dy': an entry outside the pattern");
    } else {
        PyErr_NoMemory();
    }
    PyMem_Free(pos);
    PyMem_Free(coef);
    bc_dfn_csc_free(&csc);
    if (k < 0) {
        Py_XDECREF(d);
        return NULL;
    }
    return (PyObject *)d;
}

PyMethodDef bc_dfn_methods[] = {
    { "dfn_param_names", py_param_names, METH_NOARGS, "Names of the DFN parameters in C struct order." },
    { "dfn_layout", py_layout, METH_VARARGS, "(n, mu, ml, diff_id, scales) of a DFN mesh." },
    { "dfn_residual", py_residual, METH_VARARGS, "The C DFN residual F(y, y') (for tests)." },
    { "dfn_jacobian", py_jacobian, METH_VARARGS, "(dense coloured-FD Jacobian, number of colours) (for tests)." },
    { "dfn_mass", py_mass, METH_VARARGS, "The diagonal of dF/dy' (for tests)." },
    { "dfn_rest_state", py_rest_state, METH_VARARGS, "The rested state vector at an SOC." },
    { "dfn_new", py_new, METH_VARARGS, "A new DFN simulator (capsule)." },
    { "dfn_rest", py_rest, METH_VARARGS, "Put the simulator at rest at an SOC." },
    { "dfn_get_state", py_get_state, METH_VARARGS, "(t, y) of the simulator." },
    { "dfn_set_state", py_set_state, METH_VARARGS, "Restore (t, y)." },
    { "dfn_run", py_run, METH_VARARGS, "Integrate a schedule of segments." },
    { "dfn_step", py_step, METH_VARARGS, "One closed-loop step: (row, film before, termination)." },
    { "dfn_stats", py_stats, METH_VARARGS, "Cumulative solver statistics." },
    { NULL, NULL, 0, NULL },
};
