/*
 * py/sdp.c -- the sweeps of the shortest-path SDP (dp/sdp.h) for battctl.dp.sdp.
 *
 *   sdp_locate(grids3, next_state, nthreads)       -> (base int32, t (nnz, 3), nclamped)
 *   sdp_problem(grids3, na, indptr, controls, base, t, P, p_off, empty_cost, fill_src)
 *                                                  -> capsule: the problem, validated once (CSR, cells,
 *                                                     weights, chain, fill sources); it keeps its arrays
 *   sdp_reachable(problem)                         -> reach uint8 (S,)
 *   sdp_improve(problem, g, J, nthreads[, ctrl])   -> (Jnew, pos int64); ctrl: optional int32 (S,)
 *                                                     output, the control id of pos (-1: none)
 *   sdp_evaluate(problem, g, pos, J, max_iter, tol, nthreads) -> (J, iters, resid)
 *
 * grids3 is the tuple (omega_e, v, soc).  Per call only the costs, J and the policy cross the
 * boundary; the kernels check every cell and position they read, so that no call reads out of
 * bounds.
 */
#include "py/handles.h"

#define SDP_CAPSULE BC_SDP_CAPSULE

typedef struct {
    PyArrayObject *grid[3], *indptr, *controls, *base, *t, *P, *p_off;
} sdp_arrays;

static void sdp_arrays_release(sdp_arrays *a)
{
    for (int d = 0; d < 3; ++d) Py_XDECREF(a->grid[d]);
    Py_XDECREF(a->indptr);
    Py_XDECREF(a->controls);
    Py_XDECREF(a->base);
    Py_XDECREF(a->t);
    Py_XDECREF(a->P);
    Py_XDECREF(a->p_off);
    memset(a, 0, sizeof *a);
}

static int sdp_grids(PyObject *grids, sdp_arrays *a, bc_sdp_problem *pb)
{
    static const char *names[3] = { "omega_e", "v", "soc" };
    if (!PyTuple_Check(grids) || PyTuple_GET_SIZE(grids) != 3) {
        PyErr_SetString(PyExc_TypeError, "grids: expected a tuple (omega_e, v, soc) of 1-D arrays");
        return -1;
    }
    for (int d = 0; d < 3; ++d) {
        a->grid[d] = bc_typed_array(PyTuple_GET_ITEM(grids, d), names[d], NPY_FLOAT64, 1, 1);
        if (a->grid[d] == NULL) return -1;
    }
    pb->nw = PyArray_DIM(a->grid[0], 0);
    pb->nv = PyArray_DIM(a->grid[1], 0);
    pb->ns = PyArray_DIM(a->grid[2], 0);
    pb->grid_w = (const double *)PyArray_DATA(a->grid[0]);
    pb->grid_v = (const double *)PyArray_DATA(a->grid[1]);
    pb->grid_s = (const double *)PyArray_DATA(a->grid[2]);
    return 0;
}

static PyObject *py_sdp_locate(PyObject *module, PyObject *args)
{
    PyObject *grids, *ns_obj;
    int nthreads;
    if (!bc_parse(args, "OOi", "sdp_locate", "grids3, next_state, nthreads", &grids, &ns_obj, &nthreads)) return NULL;
    sdp_arrays a;
    memset(&a, 0, sizeof a);
    bc_sdp_problem pb;
    memset(&pb, 0, sizeof pb);
    PyArrayObject *next = NULL, *base = NULL, *t = NULL;
    if (sdp_grids(grids, &a, &pb) < 0) goto fail;
    next = bc_typed_array(ns_obj, "next_state", NPY_FLOAT64, 2, 2);
    if (next == NULL) goto fail;
    if (PyArray_DIM(next, 1) != 3) {
        PyErr_SetString(PyExc_ValueError, "next_state: expected shape (nnz, 3)");
        goto fail;
    }
    npy_intp nnz = PyArray_DIM(next, 0), tdims[2] = { nnz, 3 };
    base = (PyArrayObject *)PyArray_SimpleNew(1, &nnz, NPY_INT32);
    t = (PyArrayObject *)PyArray_SimpleNew(2, tdims, NPY_FLOAT64);
    if (base == NULL || t == NULL) goto fail;
    bc_err err;
    bc_err_clear(&err);
    int64_t nclamped = 0;
    int st;
    Py_BEGIN_ALLOW_THREADS
    st = bc_sdp_locate(&pb, nnz, (const double *)PyArray_DATA(next), (int32_t *)PyArray_DATA(base),
                       (double *)PyArray_DATA(t), &nclamped, nthreads, &err);
    Py_END_ALLOW_THREADS
    if (st != BC_OK) {
        bc_raise(module, &err, NULL);
        goto fail;
    }
    sdp_arrays_release(&a);
    Py_DECREF(next);
    return Py_BuildValue("NNL", (PyObject *)base, (PyObject *)t, (long long)nclamped);
fail:
    sdp_arrays_release(&a);
    Py_XDECREF(next);
    Py_XDECREF(base);
    Py_XDECREF(t);
    return NULL;
}

/* The problem of a capsule: its arrays (kept alive by the capsule) and the kernel's view of them. */
typedef struct {
    sdp_arrays a;
    PyArrayObject *fill;
    bc_sdp_problem pb;
} sdp_handle;

static void sdp_handle_free(void *p)
{
    sdp_handle *h = (sdp_handle *)p;
    if (h == NULL) return;
    sdp_arrays_release(&h->a);
    Py_XDECREF(h->fill);
    PyMem_Free(h);
}

/* Fill and check the whole problem (grids, CSR structure, cells, chain). */
static int sdp_problem_from(PyObject *module, PyObject *grids, Py_ssize_t na, PyObject *indptr, PyObject *controls, PyObject *base,
                            PyObject *t, PyObject *P, PyObject *p_off, int level, sdp_arrays *a, bc_sdp_problem *pb)
{
    memset(a, 0, sizeof *a);
    memset(pb, 0, sizeof *pb);
    if (sdp_grids(grids, a, pb) < 0) return -1;
    pb->na = na;
    a->indptr = bc_typed_array(indptr, "indptr", NPY_INT64, 1, 1);
    a->controls = controls == Py_None ? NULL : bc_typed_array(controls, "controls", NPY_INT32, 1, 1);
    a->base = bc_typed_array(base, "base", NPY_INT32, 1, 1);
    a->t = bc_typed_array(t, "t", NPY_FLOAT64, 2, 2);
    a->P = bc_typed_array(P, "P", NPY_FLOAT64, 3, 3);
    a->p_off = bc_typed_array(p_off, "p_off", NPY_FLOAT64, 2, 2);
    if (a->indptr == NULL || (controls != Py_None && a->controls == NULL) || a->base == NULL || a->t == NULL
        || a->P == NULL || a->p_off == NULL)
        return -1;
    if (pb->nw < 2 || pb->nv < 2 || pb->ns < 2 || na < 1) {
        PyErr_SetString(PyExc_ValueError, "grids: omega_e, v and soc need at least 2 points and a at least 1");
        return -1;
    }
    const int64_t S = pb->nw * pb->nv * pb->ns * (int64_t)na;
    if (PyArray_DIM(a->indptr, 0) != S + 1) {
        PyErr_Format(PyExc_ValueError, "indptr: %zd entries for %lld states (needs states + 1)",
                     (Py_ssize_t)PyArray_DIM(a->indptr, 0), (long long)S);
        return -1;
    }
    const npy_intp nnz = PyArray_DIM(a->base, 0);
    if ((a->controls && PyArray_DIM(a->controls, 0) != nnz) || PyArray_DIM(a->t, 0) != nnz
        || PyArray_DIM(a->t, 1) != 3) {
        PyErr_Format(PyExc_ValueError, "controls/base/t: inconsistent pair counts (expected %zd pairs, t (%zd, 3))",
                     (Py_ssize_t)nnz, (Py_ssize_t)nnz);
        return -1;
    }
    if (PyArray_DIM(a->P, 0) != pb->nv || PyArray_DIM(a->P, 1) != na || PyArray_DIM(a->P, 2) != na
        || PyArray_DIM(a->p_off, 0) != pb->nv || PyArray_DIM(a->p_off, 1) != na) {
        PyErr_SetString(PyExc_ValueError, "P/p_off: shapes must be (n_v, n_a, n_a) and (n_v, n_a)");
        return -1;
    }
    pb->indptr = (const int64_t *)PyArray_DATA(a->indptr);
    pb->controls = a->controls ? (const int32_t *)PyArray_DATA(a->controls) : NULL;
    pb->base = (const int32_t *)PyArray_DATA(a->base);
    pb->t = (const double *)PyArray_DATA(a->t);
    pb->P = (const double *)PyArray_DATA(a->P);
    pb->p_off = (const double *)PyArray_DATA(a->p_off);
    bc_err err;
    bc_err_clear(&err);
    if (bc_sdp_check(pb, nnz, level, &err) != BC_OK) {
        bc_raise(module, &err, NULL);
        return -1;
    }
    return 0;
}

static PyArrayObject *sdp_state_vector(PyObject *obj, const char *name, int type, npy_intp n)
{
    PyArrayObject *arr = bc_typed_array(obj, name, type, 1, 1);
    if (arr != NULL && PyArray_DIM(arr, 0) != n) {
        PyErr_Format(PyExc_ValueError, "%s: %zd entries, expected %zd", name, (Py_ssize_t)PyArray_DIM(arr, 0),
                     (Py_ssize_t)n);
        Py_DECREF(arr);
        return NULL;
    }
    return arr;
}

/* fill_src: int64 (S,), -1 or the index of a state with admissible controls (checked: no chains). */
static PyArrayObject *sdp_fill_array(PyObject *obj, const bc_sdp_problem *pb)
{
    const int64_t S = bc_sdp_nstates(pb);
    PyArrayObject *arr = sdp_state_vector(obj, "fill_src", NPY_INT64, (npy_intp)S);
    if (arr == NULL) return NULL;
    const int64_t *f = (const int64_t *)PyArray_DATA(arr);
    for (int64_t s = 0; s < S; ++s) {
        const int64_t q = f[s];
        if (q < -1 || q >= S || (q >= 0 && (pb->indptr[q + 1] == pb->indptr[q] || pb->indptr[s + 1] != pb->indptr[s]))) {
            PyErr_Format(PyExc_ValueError, "fill_src: state %lld must copy -1 or a state with controls, and only "
                         "states without controls may copy (got %lld)", (long long)s, (long long)q);
            Py_DECREF(arr);
            return NULL;
        }
    }
    return arr;
}

static PyObject *py_sdp_problem(PyObject *module, PyObject *args)
{
    PyObject *grids, *indptr, *controls, *base, *t, *P, *p_off, *fill_obj;
    Py_ssize_t na;
    bc_real empty_cost = BC_REAL("empty_cost");
    if (!bc_parse(args, "OnOOOOOOO&O", "sdp_problem",
                  "grids3, na, indptr, controls, base, t, P, p_off, empty_cost, fill_src", &grids, &na, &indptr,
                  &controls, &base, &t, &P, &p_off, bc_conv_finite, &empty_cost, &fill_obj))
        return NULL;
    if (controls == Py_None) {
        PyErr_SetString(PyExc_TypeError, "controls: required");
        return NULL;
    }
    sdp_handle *h = (sdp_handle *)PyMem_Calloc(1, sizeof *h);
    if (h == NULL) return PyErr_NoMemory();
    if (sdp_problem_from(module, grids, na, indptr, controls, base, t, P, p_off, BC_SDP_CHECK_FULL, &h->a, &h->pb) < 0)
        goto fail;
    h->pb.empty_cost = empty_cost.value;
    if (fill_obj != Py_None) {
        h->fill = sdp_fill_array(fill_obj, &h->pb);
        if (h->fill == NULL) goto fail;
        h->pb.fill_src = (const int64_t *)PyArray_DATA(h->fill);
    }
    return bc_handle_new(h, SDP_CAPSULE, sdp_handle_free);
fail:
    sdp_handle_free(h);
    return NULL;
}

const bc_sdp_problem *bc_sdp_problem_of(PyObject *capsule, const char *name)
{
    if (!PyCapsule_IsValid(capsule, SDP_CAPSULE)) {
        PyErr_Format(PyExc_TypeError, "%s: expected a %s capsule, got %s", name, SDP_CAPSULE, Py_TYPE(capsule)->tp_name);
        return NULL;
    }
    return &((sdp_handle *)((bc_handle *)PyCapsule_GetPointer(capsule, SDP_CAPSULE))->ptr)->pb;
}

#define SDP_HOLD BC_HOLD(SDP_CAPSULE, "problem", 0)
#define SDP_PB(x) (&((sdp_handle *)(x).h->ptr)->pb)

static PyObject *py_sdp_reachable(PyObject *module, PyObject *args)
{
    bc_hold h = SDP_HOLD;
    if (!bc_parse(args, "O&", "sdp_reachable", "problem", bc_conv_hold, &h)) return NULL;
    const bc_sdp_problem *pb = SDP_PB(h);
    npy_intp S = (npy_intp)bc_sdp_nstates(pb);
    PyArrayObject *reach = (PyArrayObject *)PyArray_SimpleNew(1, &S, NPY_UINT8);
    if (reach == NULL) return NULL;
    bc_err err;
    bc_err_clear(&err);
    int64_t nun = 0;
    int st;
    Py_BEGIN_ALLOW_THREADS
    st = bc_sdp_reachable(pb, (uint8_t *)PyArray_DATA(reach), &nun, &err);
    Py_END_ALLOW_THREADS
    if (st != BC_OK) {
        Py_DECREF(reach);
        return bc_raise(module, &err, NULL);
    }
    return (PyObject *)reach;
}

static PyObject *py_sdp_improve(PyObject *module, PyObject *args)
{
    bc_hold h = SDP_HOLD;
    PyObject *g_obj, *J_obj, *ctrl_obj = Py_None;
    int nthreads;
    if (!bc_parse(args, "O&OOi|O", "sdp_improve", "problem, g, J, nthreads, ctrl", bc_conv_hold, &h, &g_obj, &J_obj,
                  &nthreads, &ctrl_obj)) return NULL;
    const bc_sdp_problem *pb = SDP_PB(h);
    npy_intp S = (npy_intp)bc_sdp_nstates(pb), nnz = (npy_intp)bc_sdp_nnz(pb);
    PyArrayObject *g = NULL, *J = NULL, *Jnew = NULL, *pos = NULL;
    g = sdp_state_vector(g_obj, "stage_cost", NPY_FLOAT64, nnz);
    J = sdp_state_vector(J_obj, "J", NPY_FLOAT64, S);
    if (g == NULL || J == NULL) goto fail;
    Jnew = (PyArrayObject *)PyArray_SimpleNew(1, &S, NPY_FLOAT64);
    pos = (PyArrayObject *)PyArray_SimpleNew(1, &S, NPY_INT64);
    if (Jnew == NULL || pos == NULL) goto fail;
    int32_t *ctrl = NULL;   /* optional output: a writeable C-contiguous int32 array of S entries */
    if (ctrl_obj != Py_None) {
        if (!PyArray_Check(ctrl_obj) || PyArray_TYPE((PyArrayObject *)ctrl_obj) != NPY_INT32
            || PyArray_NDIM((PyArrayObject *)ctrl_obj) != 1 || PyArray_DIM((PyArrayObject *)ctrl_obj, 0) != S
            || !PyArray_ISCARRAY((PyArrayObject *)ctrl_obj)) {
            PyErr_Format(PyExc_ValueError, "ctrl: expected a writeable C-contiguous int32 array of %zd entries",
                         (Py_ssize_t)S);
            goto fail;
        }
        ctrl = (int32_t *)PyArray_DATA((PyArrayObject *)ctrl_obj);
    }
    bc_err err;
    bc_err_clear(&err);
    int st;
    Py_BEGIN_ALLOW_THREADS
    st = bc_sdp_improve(pb, (const double *)PyArray_DATA(g), (const double *)PyArray_DATA(J),
                        (double *)PyArray_DATA(Jnew), (int64_t *)PyArray_DATA(pos), ctrl, nthreads, &err);
    Py_END_ALLOW_THREADS
    if (st != BC_OK) {
        bc_raise(module, &err, (PyObject *)J);
        goto fail;
    }
    Py_DECREF(g);
    Py_DECREF(J);
    return Py_BuildValue("NN", (PyObject *)Jnew, (PyObject *)pos);
fail:
    Py_XDECREF(g);
    Py_XDECREF(J);
    Py_XDECREF(Jnew);
    Py_XDECREF(pos);
    return NULL;
}

static PyObject *py_sdp_evaluate(PyObject *module, PyObject *args)
{
    bc_hold h = SDP_HOLD;
    PyObject *g_obj, *pos_obj, *J_obj;
    int max_iter, nthreads;
    double tol;
    if (!bc_parse(args, "O&OOOidi", "sdp_evaluate", "problem, g, pos, J, max_iter, tol, nthreads", bc_conv_hold, &h,
                  &g_obj, &pos_obj, &J_obj, &max_iter, &tol, &nthreads))
        return NULL;
    const bc_sdp_problem *pb = SDP_PB(h);
    npy_intp S = (npy_intp)bc_sdp_nstates(pb), nnz = (npy_intp)bc_sdp_nnz(pb);
    PyArrayObject *g = NULL, *pos = NULL, *J0 = NULL, *J = NULL;
    if (max_iter < 0 || !(tol >= 0.0)) {
        PyErr_SetString(PyExc_ValueError, "max_iter/tol: must be non-negative");
        return NULL;
    }
    g = sdp_state_vector(g_obj, "stage_cost", NPY_FLOAT64, nnz);
    pos = sdp_state_vector(pos_obj, "pos", NPY_INT64, S);
    J0 = sdp_state_vector(J_obj, "J", NPY_FLOAT64, S);
    if (g == NULL || pos == NULL || J0 == NULL) goto fail;
    J = (PyArrayObject *)PyArray_NewCopy(J0, NPY_CORDER);   /* the input is never modified */
    if (J == NULL) goto fail;
    bc_err err;
    bc_err_clear(&err);
    int iters = 0;
    double resid = 0.0;
    int st;
    bc_cancel cancel;
    bc_cancel_arm(&cancel);
    Py_BEGIN_ALLOW_THREADS
    st = bc_sdp_evaluate(pb, (const double *)PyArray_DATA(g), (const int64_t *)PyArray_DATA(pos),
                         (double *)PyArray_DATA(J), max_iter, tol, &iters, &resid, nthreads, &cancel, &err);
    Py_END_ALLOW_THREADS
    if (st != BC_OK) {
        bc_raise(module, &err, (PyObject *)J);
        goto fail;
    }
    Py_DECREF(g);
    Py_DECREF(pos);
    Py_DECREF(J0);
    return Py_BuildValue("Nid", (PyObject *)J, iters, resid);
fail:
    Py_XDECREF(g);
    Py_XDECREF(pos);
    Py_XDECREF(J0);
    Py_XDECREF(J);
    return NULL;
}

PyMethodDef bc_sdp_methods[] = {
    { "sdp_locate", py_sdp_locate, METH_VARARGS,
      "sdp_locate(grids3, next_state, nthreads) -> (base, t, nclamped); see battctl.dp.sdp." },
    { "sdp_problem", py_sdp_problem, METH_VARARGS,
      "sdp_problem(grids3, na, indptr, controls, base, t, P, p_off, empty_cost, fill_src) -> capsule." },
    { "sdp_reachable", py_sdp_reachable, METH_VARARGS,
      "sdp_reachable(problem) -> uint8 (S,): 1 where vehicle-off is reachable." },
    { "sdp_improve", py_sdp_improve, METH_VARARGS,
      "sdp_improve(problem, g, J, nthreads[, ctrl]) -> (T J, argmin pairs); ctrl (int32 (S,)) receives the "
      "control ids of the pairs." },
    { "sdp_evaluate", py_sdp_evaluate, METH_VARARGS,
      "sdp_evaluate(problem, g, pos, J, max_iter, tol, nthreads) -> (J, sweeps, relative change)." },
    { NULL, NULL, 0, NULL },
};
