/*
 * py/ddp.c -- the DDP backward recursion (dp/ddp.h) for battctl.switching.ddp:
 *
 *   ddp_problem(shape, alpha_soc, alpha_voltage, tables) -> capsule
 *       tables: a sequence, one per distinct pack current, of dicts keyed by DDP_TABLE_FIELDS:
 *         film_rest, dfilm_on, zviol, vviol_rest, dvviol_on  float64 (N, n_max)
 *         on_shift                                          int64 (N, n_max)
 *         on_t                                              float64 (N, n_max)
 *         multi_base (S, M) int64, multi_t (S, M, N) float64, multi_cost (S, M) float64
 *       with M = 2^N - N - 1 (see ddp.h); axis j uses the first shape[j] entries of its row.  Shapes are
 *       checked here, the grid indices by the kernel before it reads them.
 *   ddp_backward(problem, step_table, forced, terminal, nthreads) -> (value0 (S,), policy (K, S) uint8)
 *       forced: None or an int32 (K,) array of imposed configurations (-1 = free).
 */
#include "py/common.h"  /* Python.h first */
#include "dp/ddp.h"

#include <string.h>

#define DDP_CAPSULE "battctl._core.ddp_problem"

#define DDP_FIELDS(X) X(film_rest, NPY_FLOAT64, 2) X(dfilm_on, NPY_FLOAT64, 2) X(zviol, NPY_FLOAT64, 2) \
    X(vviol_rest, NPY_FLOAT64, 2) X(dvviol_on, NPY_FLOAT64, 2) X(on_shift, NPY_INT64, 2) X(on_t, NPY_FLOAT64, 2) \
    X(multi_base, NPY_INT64, 2) X(multi_t, NPY_FLOAT64, 3) X(multi_cost, NPY_FLOAT64, 2)
#define DDP_FIELD_ENUM(name, type, nd) F_##name,
enum { DDP_FIELDS(DDP_FIELD_ENUM) NFIELD };
#define DDP_FIELD_NAME(name, type, nd) #name,
#define DDP_FIELD_TYPE(name, type, nd) type,
#define DDP_FIELD_NDIM(name, type, nd) nd,
static const char *const field_names[NFIELD] = { DDP_FIELDS(DDP_FIELD_NAME) };
static const int field_types[NFIELD] = { DDP_FIELDS(DDP_FIELD_TYPE) };
static const int field_ndim[NFIELD] = { DDP_FIELDS(DDP_FIELD_NDIM) };

typedef struct {
    bc_ddp_problem pb;
    bc_ddp_table *tabs;
    PyObject *keep;   /* the converted arrays */
} ddp_handle;

static void ddp_handle_free(void *p)
{
    ddp_handle *h = (ddp_handle *)p;
    if (h == NULL) return;
    free(h->tabs);
    Py_XDECREF(h->keep);
    PyMem_Free(h);
}

static int dims_are(PyArrayObject *a, int nd, const npy_intp *want)
{
    for (int k = 0; k < nd; ++k)
        if (PyArray_DIM(a, k) != want[k]) return 0;
    return 1;
}

static PyObject *py_ddp_problem(PyObject *module, PyObject *args)
{
    (void)module;
    bc_arr shape = BC_ARR("shape", NPY_INT64, 1, 1);
    double alpha_soc, alpha_v;
    PyObject *tables_obj;
    if (!bc_parse(args, "O&ddO", "ddp_problem", "shape, alpha_soc, alpha_voltage, tables", bc_conv_array, &shape,
                  &alpha_soc, &alpha_v, &tables_obj)) return NULL;
    ddp_handle *h = (ddp_handle *)PyMem_Calloc(1, sizeof *h);
    PyObject *seq = NULL;
    if (h == NULL) {
        PyErr_NoMemory();
        goto fail;
    }
    bc_ddp_problem *pb = &h->pb;
    pb->ncell = (int)bc_arr_dim(&shape, 0);
    pb->alpha_soc = alpha_soc;
    pb->alpha_voltage = alpha_v;
    if (pb->ncell < 1 || pb->ncell > BC_DDP_MAXCELLS) {
        PyErr_Format(PyExc_ValueError, "shape: 1 to %d cells are supported", BC_DDP_MAXCELLS);
        goto fail;
    }
    if (!isfinite(alpha_soc) || !isfinite(alpha_v) || alpha_soc < 0 || alpha_v < 0) {
        PyErr_SetString(PyExc_ValueError, "alpha_soc/alpha_voltage: must be finite and non-negative");
        goto fail;
    }
    const int n = pb->ncell;
    npy_intp S = 1, nmax = 0;
    for (int j = 0; j < n; ++j) {
        pb->shape[j] = ((const int64_t *)PyArray_DATA(shape.a))[j];
        if (pb->shape[j] < 2 || pb->shape[j] > 100000000) {
            PyErr_SetString(PyExc_ValueError, "shape: every axis needs 2 to 1e8 nodes");
            goto fail;
        }
        if (S > ((npy_intp)1 << 40) / pb->shape[j]) {
            PyErr_SetString(PyExc_ValueError, "shape: the grid is too large");
            goto fail;
        }
        S *= (npy_intp)pb->shape[j];
        if (pb->shape[j] > nmax) nmax = (npy_intp)pb->shape[j];
    }
    seq = PySequence_Fast(tables_obj, "tables: expected a sequence of dicts");
    if (seq == NULL) goto fail;
    pb->ntab = (int)PySequence_Fast_GET_SIZE(seq);
    if (pb->ntab < 1 || pb->ntab > 100000) {
        PyErr_SetString(PyExc_ValueError, "tables: 1 to 100000 tables");
        goto fail;
    }
    h->tabs = (bc_ddp_table *)calloc((size_t)pb->ntab, sizeof *h->tabs);
    h->keep = PyList_New(0);
    if (h->tabs == NULL || h->keep == NULL) {
        PyErr_NoMemory();
        goto fail;
    }
    const npy_intp M = bc_ddp_nmulti(n);
    const npy_intp axis_dims[2] = { n, nmax }, mb_dims[2] = { S, M }, mt_dims[3] = { S, M, n };
    for (int ti = 0; ti < pb->ntab; ++ti) {
        PyObject *d = PySequence_Fast_GET_ITEM(seq, ti);
        if (!PyDict_Check(d)) {
            PyErr_Format(PyExc_TypeError, "tables[%d]: expected a dict keyed by DDP_TABLE_FIELDS", ti);
            goto fail;
        }
        const void *data[NFIELD];
        for (int f = 0; f < NFIELD; ++f) {
            PyObject *item = PyDict_GetItemString(d, field_names[f]);
            if (item == NULL) {
                PyErr_Format(PyExc_ValueError, "tables[%d]: missing %s", ti, field_names[f]);
                goto fail;
            }
            PyArrayObject *a = bc_typed_array(item, field_names[f], field_types[f], field_ndim[f], field_ndim[f]);
            if (a == NULL) goto fail;
            int st = PyList_Append(h->keep, (PyObject *)a);
            Py_DECREF(a);  /* `keep` holds it */
            if (st < 0) goto fail;
            const npy_intp *want = f < F_multi_base ? axis_dims : (f == F_multi_t ? mt_dims : mb_dims);
            if (!dims_are(a, field_ndim[f], want)) {
                PyErr_Format(PyExc_ValueError, "tables[%d].%s: wrong shape for %d cells on this grid", ti,
                             field_names[f], n);
                goto fail;
            }
            data[f] = PyArray_DATA(a);
        }
        for (int j = 0; j < n; ++j) {
            bc_ddp_axis *ax = &h->tabs[ti].axis[j];
            ax->film_rest = (const double *)data[F_film_rest] + j * nmax;
            ax->dfilm_on = (const double *)data[F_dfilm_on] + j * nmax;
            ax->zviol = (const double *)data[F_zviol] + j * nmax;
            ax->vviol_rest = (const double *)data[F_vviol_rest] + j * nmax;
            ax->dvviol_on = (const double *)data[F_dvviol_on] + j * nmax;
            ax->on_shift = (const int64_t *)data[F_on_shift] + j * nmax;
            ax->on_t = (const double *)data[F_on_t] + j * nmax;
        }
        h->tabs[ti].multi_base = (const int64_t *)data[F_multi_base];
        h->tabs[ti].multi_t = (const double *)data[F_multi_t];
        h->tabs[ti].multi_cost = (const double *)data[F_multi_cost];
    }
    Py_DECREF(seq);
    pb->tables = h->tabs;
    bc_arr_release(&shape);
    return bc_handle_new(h, DDP_CAPSULE, ddp_handle_free);
fail:
    Py_XDECREF(seq);
    ddp_handle_free(h);
    bc_arr_release(&shape);
    return NULL;
}

static PyObject *py_ddp_backward(PyObject *module, PyObject *args)
{
    bc_hold h = BC_HOLD(DDP_CAPSULE, "problem", 0);
    bc_arr steps = BC_ARR("step_table", NPY_INT32, 1, 1), forced = BC_ARR("forced", NPY_INT32, 1, 1);
    bc_arr term = BC_ARR("terminal", NPY_FLOAT64, 1, 1);
    int nthreads;
    if (!bc_parse(args, "O&O&O&O&i", "ddp_backward", "problem, step_table, forced, terminal, nthreads",
                  bc_conv_hold, &h, bc_conv_array, &steps, bc_conv_array_opt, &forced, bc_conv_array, &term,
                  &nthreads))
        return NULL;
    const bc_ddp_problem *pb = &((ddp_handle *)h.h->ptr)->pb;
    PyArrayObject *value0 = NULL, *policy = NULL;
    PyObject *result = NULL;
    npy_intp S = 1;
    for (int j = 0; j < pb->ncell; ++j) S *= (npy_intp)pb->shape[j];
    const npy_intp K = bc_arr_dim(&steps, 0);
    if (bc_arr_size_is(&term, S) < 0 || (forced.a && bc_arr_size_is(&forced, K) < 0)) goto done;
    const int32_t *st_tab = (const int32_t *)PyArray_DATA(steps.a);
    for (npy_intp k = 0; k < K; ++k)
        if (st_tab[k] < 0 || st_tab[k] >= pb->ntab) {
            PyErr_Format(PyExc_ValueError, "step_table: step %zd names table %d of %d", (Py_ssize_t)k, st_tab[k],
                         pb->ntab);
            goto done;
        }
    if (forced.a) {
        const int32_t *fc = (const int32_t *)PyArray_DATA(forced.a);
        for (npy_intp k = 0; k < K; ++k)
            if (fc[k] < -1 || fc[k] >= (1 << pb->ncell)) {
                PyErr_Format(PyExc_ValueError, "forced: step %zd imposes configuration %d", (Py_ssize_t)k, fc[k]);
                goto done;
            }
    }
    npy_intp pdims[2] = { K, S };
    value0 = (PyArrayObject *)PyArray_SimpleNew(1, &S, NPY_FLOAT64);
    policy = (PyArrayObject *)PyArray_SimpleNew(2, pdims, NPY_UINT8);
    if (!value0 || !policy) goto done;
    bc_err err;
    bc_err_clear(&err);
    int st;
    bc_cancel cancel;
    bc_cancel_arm(&cancel);
    Py_BEGIN_ALLOW_THREADS
    st = bc_ddp_backward(pb, K, st_tab, forced.a ? (const int32_t *)PyArray_DATA(forced.a) : NULL, bc_arr_f64(&term),
                         (double *)PyArray_DATA(value0), (uint8_t *)PyArray_DATA(policy), nthreads, &cancel, &err);
    Py_END_ALLOW_THREADS
    if (st != BC_OK) {
        /* interrupted: (V_k, the policy rows of steps k .. K-1) with t_reached = k */
        PyObject *partial = NULL;
        if (st == BC_EINTR) {
            PyObject *rows = PySequence_GetSlice((PyObject *)policy, (Py_ssize_t)err.t_reached, (Py_ssize_t)K);
            partial = rows ? Py_BuildValue("(ON)", (PyObject *)value0, rows) : NULL;
        }
        bc_raise(module, &err, partial);
        Py_XDECREF(partial);
        goto done;
    }
    result = Py_BuildValue("OO", (PyObject *)value0, (PyObject *)policy);
done:
    Py_XDECREF(value0);
    Py_XDECREF(policy);
    bc_arr_release(&term);
    bc_arr_release(&forced);
    bc_arr_release(&steps);
    return result;
}

int bc_ddp_add_names(PyObject *module)
{
    return bc_add_names(module, "DDP_TABLE_FIELDS", field_names, NFIELD);
}

PyMethodDef bc_ddp_methods[] = {
    { "ddp_problem", py_ddp_problem, METH_VARARGS,
      "ddp_problem(shape, alpha_soc, alpha_voltage, tables) -> capsule (tables: dicts of DDP_TABLE_FIELDS)." },
    { "ddp_backward", py_ddp_backward, METH_VARARGS,
      "ddp_backward(problem, step_table, forced, terminal, nthreads) -> (value0, policy)." },
    { NULL, NULL, 0, NULL },
};
