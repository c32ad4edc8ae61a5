/*
 * py/dfn_model.c -- the DFN model capsule and the functions of one model (battctl.cell.dfn is the
 * public API):
 *
 *   dfn_model(params, mesh, window[, surface]) -> capsule   parameters in the order of DFN_PARAMS, mesh
 *                                            (nn, ns, np, nr_n, nr_p), the voltage window (v_min, v_max)
 *                                            [V], the surface-concentration code (DFN_SURFACES, default 0);
 *                                            validated and precomputed once
 *   dfn_layout(model) -> (n, mu, ml, diff_id, scales)
 *   dfn_residual(model, y, yp, mode, value) -> res
 *   dfn_jacobian(model, y, yp, cj, mode, value, floor, analytic) -> (dense dF/dy + cj dF/dy', colours)
 *   dfn_mass(model) -> the diagonal of dF/dy'
 *   dfn_rest_state(model, soc, delta | None) -> y
 *
 * and the name tuples of the DFN lists (DFN_PARAMS, DFN_MODES, ...; dfn/sim/sim.h).
 */
#include "py/dfn.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "dfn/model/jac_sparse.h"
#include "dfn/sim/sim.h"

static void model_destructor(PyObject *cap)
{
    free(PyCapsule_GetPointer(cap, BC_DFN_MODEL_CAPSULE));
}

int bc_conv_dfn_model(PyObject *obj, void *out)
{
    if (!PyCapsule_IsValid(obj, BC_DFN_MODEL_CAPSULE)) {
        PyErr_Format(PyExc_TypeError, "model: expected a DFN model capsule (_core.dfn_model), got %s",
                     Py_TYPE(obj)->tp_name);
        return 0;
    }
    *(const bc_dfn_model **)out = (const bc_dfn_model *)PyCapsule_GetPointer(obj, BC_DFN_MODEL_CAPSULE);
    return 1;
}

static PyObject *py_model(PyObject *module, PyObject *args)
{
    bc_arr par = BC_ARR("params", NPY_FLOAT64, 1, 1);
    PyObject *mesh;
    double vw[2];
    bc_code surface = BC_CODE("surface", 0, BC_DFN_NSURFACE - 1);
    if (!bc_parse(args, "O&O(dd)|O&", "dfn_model", "params, mesh, window, surface", bc_conv_array, &par, &mesh,
                  &vw[0], &vw[1], bc_conv_code, &surface))
        return NULL;
    if (!(vw[0] > 0.0) || !(vw[1] > vw[0]) || !isfinite(vw[1])) {
        bc_arr_release(&par);
        return bc_errorf(PyExc_ValueError, "window: expected 0 < v_min < v_max, finite, got (%g, %g) V", vw[0], vw[1]);
    }
    int nn, ns, np, nrn, nrp;
    const npy_intp npar = bc_dfn_param_count();
    const npy_intp ngot = PyArray_SIZE(par.a);
    if (ngot < npar) {
        bc_arr_release(&par);
        return bc_errorf(PyExc_ValueError, "params: expected at least %d values (battctl.params.pack), got %lld",
                         (int)npar, (long long)ngot);
    }
    for (npy_intp k = 0; k < npar; ++k)  /* the scalars (the curve tail is checked slot by slot in C) */
        if (!isfinite(bc_arr_f64(&par)[k])) {
            bc_arr_release(&par);
            return bc_errorf(PyExc_ValueError, "params: %s is not finite", bc_dfn_param_name((int)k));
        }
    if (!PyTuple_Check(mesh)) {
        if (!PyErr_Occurred()) PyErr_SetString(PyExc_TypeError, "mesh: expected a tuple (nn, ns, np, nr_n, nr_p)");
        bc_arr_release(&par);
        return NULL;
    }
    if (!PyArg_ParseTuple(mesh, "iiiii;mesh: expected (nn, ns, np, nr_n, nr_p)", &nn, &ns, &np, &nrn, &nrp)) {
        bc_arr_release(&par);
        return NULL;
    }
    bc_dfn_params p;
    bc_dfn_params_unpack(bc_arr_f64(&par), &p);
    bc_dfn_model *m = (bc_dfn_model *)malloc(sizeof *m);
    if (m == NULL) {
        bc_arr_release(&par);
        return PyErr_NoMemory();
    }
    bc_err err;
    bc_err_clear(&err);
    int st = bc_dfn_model_init_curves(m, &p, bc_arr_f64(&par) + npar, (int64_t)(ngot - npar), nn, ns,
                                      np, nrn, nrp, &err);
    bc_arr_release(&par);
    if (st != BC_OK) {
        free(m);
        return bc_raise(module, &err, NULL);
    }
    if (surface.value == BC_DFN_SURFACE_EXTRAPOLATE && (nrn < 2 || nrp < 2)) {
        free(m);
        return bc_errorf(PyExc_ValueError, "surface: 'extrapolate' needs at least 2 shells per particle, got %d and %d",
                         nrn, nrp);
    }
    m->surface = surface.value;
    m->v_window[0] = vw[0];
    m->v_window[1] = vw[1];
    PyObject *cap = PyCapsule_New(m, BC_DFN_MODEL_CAPSULE, model_destructor);
    if (cap == NULL) free(m);
    return cap;
}

static PyArrayObject *new_vector(npy_intp n)
{
    return (PyArrayObject *)PyArray_ZEROS(1, &n, NPY_FLOAT64, 0);
}

static PyObject *py_layout(PyObject *module, PyObject *args)
{
    (void)module;
    const bc_dfn_model *m;
    if (!bc_parse(args, "O&", "dfn_layout", "model", bc_conv_dfn_model, &m)) return NULL;
    PyArrayObject *id = new_vector((npy_intp)m->n), *sc = new_vector((npy_intp)m->n);
    if (id == NULL || sc == NULL) {
        Py_XDECREF(id);
        Py_XDECREF(sc);
        return NULL;
    }
    bc_dfn_diff_id(m, (double *)PyArray_DATA(id));
    bc_dfn_scales(m, (double *)PyArray_DATA(sc));
    int64_t mu, ml;
    bc_dfn_bandwidths(m, &mu, &ml);
    return Py_BuildValue("LLLNN", (long long)m->n, (long long)mu, (long long)ml, (PyObject *)id, (PyObject *)sc);
}

/* y and yp of the model's length (or release both and return -1). */
static int state_pair(const bc_dfn_model *m, bc_arr *y, bc_arr *yp)
{
    if (bc_arr_size_is(y, m->n) == 0 && bc_arr_size_is(yp, m->n) == 0) return 0;
    bc_arr_release(y);
    bc_arr_release(yp);
    return -1;
}

static PyObject *py_residual(PyObject *module, PyObject *args)
{
    (void)module;
    const bc_dfn_model *m;
    bc_arr y = BC_ARR("y", NPY_FLOAT64, 1, 1), yp = BC_ARR("yp", NPY_FLOAT64, 1, 1);
    bc_code mode = BC_CODE("mode", 0, BC_DFN_NMODE - 1);
    double value;
    if (!bc_parse(args, "O&O&O&O&d", "dfn_residual", "model, y, yp, mode, value", bc_conv_dfn_model, &m,
                  bc_conv_array, &y, bc_conv_array, &yp, bc_conv_code, &mode, &value))
        return NULL;
    if (state_pair(m, &y, &yp) < 0) return NULL;
    PyArrayObject *res = new_vector((npy_intp)m->n);
    int st = 0;
    if (res != NULL) {
        Py_BEGIN_ALLOW_THREADS
        st = bc_dfn_residual(m, bc_arr_f64(&y), bc_arr_f64(&yp), (int)mode.value, value, (double *)PyArray_DATA(res));
        Py_END_ALLOW_THREADS
    }
    bc_arr_release(&y);
    bc_arr_release(&yp);
    if (res != NULL && st != 0) {
        Py_DECREF(res);
        PyErr_SetString(PyExc_ValueError, "y: the residual is not defined there (a concentration outside its range)");
        return NULL;
    }
    return (PyObject *)res;
}

/* The dense matrix from the coloured sparse difference quotients of the KLU path (increments
 * max(sqrt(eps)|y|, floor)) or, with analytic, from jacobian.c (for tests). */
static PyObject *py_jacobian(PyObject *module, PyObject *args)
{
    const bc_dfn_model *m;
    bc_arr y = BC_ARR("y", NPY_FLOAT64, 1, 1), yp = BC_ARR("yp", NPY_FLOAT64, 1, 1);
    bc_arr fl = BC_ARR("floor", NPY_FLOAT64, 1, 1);
    bc_code mode = BC_CODE("mode", 0, BC_DFN_NMODE - 1);
    double cj, value;
    int analytic = 0;
    if (!bc_parse(args, "O&O&O&dO&dO&|p", "dfn_jacobian", "model, y, yp, cj, mode, value, floor, analytic",
                  bc_conv_dfn_model, &m, bc_conv_array, &y, bc_conv_array, &yp, &cj, bc_conv_code, &mode, &value,
                  bc_conv_array, &fl, &analytic))
        return NULL;
    PyObject *result = NULL;
    PyArrayObject *dense = NULL;
    double *work = NULL;
    bc_dfn_csc csc;
    memset(&csc, 0, sizeof csc);
    if (bc_arr_size_is(&y, m->n) < 0 || bc_arr_size_is(&yp, m->n) < 0 || bc_arr_size_is(&fl, m->n) < 0) goto done;
    bc_err err;
    bc_err_clear(&err);
    if (bc_dfn_csc_build(m, &csc, &err) != BC_OK) {
        bc_raise(module, &err, NULL);
        goto done;
    }
    work = (double *)PyMem_Malloc((size_t)(4 * m->n + csc.nnz) * sizeof(double));
    npy_intp dims[2] = { (npy_intp)m->n, (npy_intp)m->n };
    dense = (PyArrayObject *)PyArray_ZEROS(2, dims, NPY_FLOAT64, 0);
    if (work == NULL || dense == NULL) {
        PyErr_NoMemory();
        goto done;
    }
    double *r0 = work, *val = work + 4 * m->n, *D = (double *)PyArray_DATA(dense);
    const double *yv = bc_arr_f64(&y), *ypv = bc_arr_f64(&yp);
    int rc;
    if (analytic) {
        rc = bc_dfn_jac_analytic(m, &csc, (int)mode.value, value, cj, yv, val);
        if (rc == 2) {
            PyErr_SetString(PyExc_RuntimeError, "analytic Jacobian: an entry outside the pattern");
            goto done;
        }
    } else {
        rc = bc_dfn_residual(m, yv, ypv, (int)mode.value, value, r0);
        if (rc == 0)
            rc = bc_dfn_jac_fd(m, &csc, (int)mode.value, value, cj, yv, ypv, r0, bc_arr_f64(&fl), work + m->n,
                               work + 2 * m->n, work + 3 * m->n, val);
    }
    if (rc != 0) {
        PyErr_SetString(PyExc_ValueError, "y: the Jacobian is not defined there (not finite: a concentration outside its range)");
        goto done;
    }
    for (int64_t j = 0; j < m->n; ++j)
        for (sunindextype k = csc.colptr[j]; k < csc.colptr[j + 1]; ++k) D[csc.rowval[k] * m->n + j] = val[k];
    result = Py_BuildValue("Oi", (PyObject *)dense, csc.ncolor);
done:
    bc_dfn_csc_free(&csc);
    PyMem_Free(work);
    Py_XDECREF(dense);
    bc_arr_release(&fl);
    bc_arr_release(&yp);
    bc_arr_release(&y);
    return result;
}

/* The diagonal of dF/dy' (the BDF refactorises with it; for tests against differences in cj). */
static PyObject *py_mass(PyObject *module, PyObject *args)
{
    const bc_dfn_model *m;
    if (!bc_parse(args, "O&", "dfn_mass", "model", bc_conv_dfn_model, &m)) return NULL;
    bc_err err;
    bc_err_clear(&err);
    bc_dfn_csc csc;
    if (bc_dfn_csc_build(m, &csc, &err) != BC_OK) return bc_raise(module, &err, NULL);
    PyArrayObject *d = new_vector((npy_intp)m->n);
    sunindextype *pos = (sunindextype *)PyMem_Malloc((size_t)m->n * sizeof *pos);
    double *coef = (double *)PyMem_Malloc((size_t)m->n * sizeof *coef);
    int64_t k = -2;
    if (d != NULL && pos != NULL && coef != NULL) k = bc_dfn_mass_diag(m, &csc, pos, coef);
    if (k >= 0) {
        double *dv = (double *)PyArray_DATA(d);
        for (int64_t q = 0; q < k; ++q) dv[csc.rowval[pos[q]]] += coef[q];  /* diagonal: row = column */
    } else if (k == -1) {
        PyErr_SetString(PyExc_RuntimeError, "dF/dy': an entry outside the pattern");
    } else if (!PyErr_Occurred()) {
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

static PyObject *py_rest_state(PyObject *module, PyObject *args)
{
    (void)module;
    const bc_dfn_model *m;
    bc_arr d = BC_ARR("delta", NPY_FLOAT64, 1, 1);
    double soc;
    if (!bc_parse(args, "O&dO&", "dfn_rest_state", "model, soc, delta", bc_conv_dfn_model, &m, &soc,
                  bc_conv_array_opt, &d)) return NULL;
    if (!(soc >= 0.0 && soc <= 1.0)) {
        bc_arr_release(&d);
        return bc_errorf(PyExc_ValueError, "soc: must be in [0, 1], got %g", soc);
    }
    if (d.a != NULL && (bc_arr_size_is(&d, m->nn) < 0 || bc_arr_finite(&d) < 0)) {
        bc_arr_release(&d);
        return NULL;
    }
    PyArrayObject *y = new_vector((npy_intp)m->n);
    double *yp = (double *)PyMem_Malloc((size_t)m->n * sizeof(double));
    if (y != NULL && yp != NULL) bc_dfn_rest_state(m, soc, bc_arr_f64(&d), (double *)PyArray_DATA(y), yp);
    PyMem_Free(yp);
    bc_arr_release(&d);
    if (y != NULL && yp == NULL) {
        Py_DECREF(y);
        return PyErr_NoMemory();
    }
    return (PyObject *)y;
}

static PyObject *py_curve(PyObject *module, PyObject *args)
{
    (void)module;
    const bc_dfn_model *m;
    bc_code slot = BC_CODE("slot", 0, BC_DFN_NCURVE - 1);
    bc_arr x = BC_ARR("x", NPY_FLOAT64, 1, 1);
    if (!bc_parse(args, "O&O&O&", "dfn_curve", "model, slot, x", bc_conv_dfn_model, &m, bc_conv_code, &slot,
                  bc_conv_array, &x))
        return NULL;
    npy_intp n = PyArray_SIZE(x.a);
    PyArrayObject *v = new_vector(n), *d = new_vector(n);
    if (v == NULL || d == NULL) {
        Py_XDECREF(v);
        Py_XDECREF(d);
        bc_arr_release(&x);
        return NULL;
    }
    const double *xq = bc_arr_f64(&x);
    double *pv = (double *)PyArray_DATA(v), *pd = (double *)PyArray_DATA(d);
    for (npy_intp k = 0; k < n; ++k) {
        switch ((int)slot.value) {
        case BC_DFN_CV_OCP_NEG: pv[k] = bc_dfn_ocp(m, 0, xq[k], &pd[k]); break;
        case BC_DFN_CV_OCP_POS: pv[k] = bc_dfn_ocp(m, 1, xq[k], &pd[k]); break;
        case BC_DFN_CV_KAPPA_E: pv[k] = bc_dfn_kappa(m, xq[k], &pd[k]); break;
        case BC_DFN_CV_DIFF_E: pv[k] = bc_dfn_diff_e(m, xq[k], &pd[k]); break;
        case BC_DFN_CV_DIFF_NEG: pv[k] = bc_dfn_diff_s(m, 0, xq[k], &pd[k]); break;
        default: pv[k] = bc_dfn_diff_s(m, 1, xq[k], &pd[k]); break;
        }
    }
    bc_arr_release(&x);
    return Py_BuildValue("NN", (PyObject *)v, (PyObject *)d);
}

PyObject *bc_dfn_stats_tuple(const bc_dfn_stats *st)
{
    long v[BC_DFN_NSTAT];
    bc_dfn_stats_values(st, v);
    PyObject *t = PyTuple_New(BC_DFN_NSTAT);
    for (int k = 0; t != NULL && k < BC_DFN_NSTAT; ++k) {
        PyObject *x = PyLong_FromLong(v[k]);
        if (x == NULL) {
            Py_CLEAR(t);
            break;
        }
        PyTuple_SET_ITEM(t, k, x);
    }
    return t;
}

int bc_check_schedule_times(const bc_arr *segt, const bc_arr *tout)
{
    const npy_intp nseg = bc_arr_dim(segt, 0) - 1;
    if (nseg < 1) {
        PyErr_SetString(PyExc_ValueError, "seg_t: need at least two breakpoints");
        return -1;
    }
    if (bc_arr_finite(segt) < 0 || bc_arr_finite(tout) < 0) return -1;
    const double *st = bc_arr_f64(segt), *to = bc_arr_f64(tout);
    for (npy_intp k = 0; k < nseg; ++k)
        if (!(st[k + 1] > st[k])) {
            PyErr_Format(PyExc_ValueError, "seg_t: breakpoints must increase (at %zd)", (Py_ssize_t)k + 1);
            return -1;
        }
    for (npy_intp k = 1; k < bc_arr_dim(tout, 0); ++k)
        if (to[k] < to[k - 1]) {
            PyErr_Format(PyExc_ValueError, "t_out: output times must not decrease (at %zd)", (Py_ssize_t)k);
            return -1;
        }
    return 0;
}

int bc_check_dfn_target(const bc_dfn_model *m, int mode, double value, const char *name)
{
    if (mode == BC_DFN_VOLTAGE && !(value >= m->v_window[0] && value <= m->v_window[1])) {
        bc_errorf(PyExc_ValueError, "%s: a voltage hold of %g V is outside the cell's window [%g, %g] V", name, value,
                  m->v_window[0], m->v_window[1]);
        return -1;
    }
    return 0;
}

int bc_check_dfn_limits(const double *lim, const char *arg)
{
    for (int k = 0; k + 1 < 4; k += 2)  /* (voltage_min, voltage_max), (soc_min, soc_max) */
        if (!isnan(lim[k]) && !isnan(lim[k + 1]) && !(lim[k + 1] > lim[k])) {
            bc_errorf(PyExc_ValueError, "%s: the window is empty (%s %g .. %s %g)", arg, bc_dfn_limit_names[k], lim[k],
                      bc_dfn_limit_names[k + 1], lim[k + 1]);
            return -1;
        }
    return 0;
}

int bc_dfn_add_names(PyObject *module)
{
    const char *params[256];
    const int np = bc_dfn_param_count();
    if (np > 256) return -1;
    for (int k = 0; k < np; ++k) params[k] = bc_dfn_param_name(k);
    const char *terms[BC_DFN_NLIM + 1] = { "end" };
    for (int k = 0; k < BC_DFN_NLIM; ++k) terms[k + 1] = bc_dfn_limit_names[k];
    if (bc_add_names(module, "DFN_PARAMS", params, np) < 0 ||
        bc_add_names(module, "DFN_MODES", bc_dfn_mode_names, BC_DFN_NMODE) < 0 ||
        bc_add_names(module, "DFN_SURFACES", bc_dfn_surface_names, BC_DFN_NSURFACE) < 0 ||
        bc_add_names(module, "DFN_CURVES", bc_dfn_curve_names, BC_DFN_NCURVE) < 0 ||
        PyModule_AddIntConstant(module, "DFN_CURVE_MAXN", BC_CURVE_MAXN) < 0 ||
        bc_add_names(module, "DFN_OUTPUTS", bc_dfn_output_names, BC_DFN_NOUT) < 0 ||
        bc_add_names(module, "DFN_LIMITS", bc_dfn_limit_names, BC_DFN_NLIM) < 0 ||
        bc_add_names(module, "DFN_TERMINATIONS", terms, BC_DFN_NLIM + 1) < 0 ||
        bc_add_names(module, "DFN_STATS", bc_dfn_stat_names, BC_DFN_NSTAT) < 0 ||
        bc_add_names(module, "DFN_LINEAR_SOLVERS", bc_dfn_linsol_names, BC_DFN_NLINSOL) < 0 ||
        bc_add_names(module, "DFN_JACOBIANS", bc_dfn_jacobian_names, BC_DFN_NJAC) < 0 ||
        bc_add_names(module, "DFN_INTEGRATORS", bc_dfn_integrator_names, BC_DFN_NINT) < 0 ||
        bc_add_names(module, "DFN_FALLBACKS", bc_dfn_fallback_names, BC_DFN_NFALLBACK) < 0)
        return -1;
    return 0;
}

PyMethodDef bc_dfn_model_methods[] = {
    { "dfn_model", py_model, METH_VARARGS, "dfn_model(params, mesh, (v_min, v_max)[, surface]) -> capsule: a validated DFN model." },
    { "dfn_layout", py_layout, METH_VARARGS, "dfn_layout(model) -> (n, mu, ml, diff_id, scales)." },
    { "dfn_residual", py_residual, METH_VARARGS, "dfn_residual(model, y, yp, mode, value) -> F(y, y')." },
    { "dfn_jacobian", py_jacobian, METH_VARARGS,
      "dfn_jacobian(model, y, yp, cj, mode, value, floor[, analytic]) -> (dense matrix, colours)." },
    { "dfn_mass", py_mass, METH_VARARGS, "dfn_mass(model) -> the diagonal of dF/dy'." },
    { "dfn_curve", py_curve, METH_VARARGS,
      "dfn_curve(model, slot, x) -> (y, dy/dx): material curve `slot` (DFN_CURVES) of the model at x." },
    { "dfn_rest_state", py_rest_state, METH_VARARGS, "dfn_rest_state(model, soc, delta) -> the rested state." },
    { NULL, NULL, 0, NULL },
};
