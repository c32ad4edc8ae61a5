/*
 * py/common.c -- the status -> exception table, array validation and the O& converters (common.h).
 */
#include "py/common.h"

#include <limits.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* The one table from a kernel status to a Python exception type. */
static PyObject *bc_exception_type(PyObject *module, int status)
{
    switch (status) {
    case BC_EVALUE: return PyExc_ValueError;
    case BC_ETYPE: return PyExc_TypeError;
    case BC_ENOMEM: return PyExc_MemoryError;
    case BC_ESOLVER: {
        bc_module_state *st = (bc_module_state *)PyModule_GetState(module);
        return (st && st->solver_error) ? st->solver_error : PyExc_RuntimeError;
    }
    default: return PyExc_RuntimeError;
    }
}

static int poll_signals(void *ctx)
{
    (void)ctx;
    PyGILState_STATE g = PyGILState_Ensure();
    const int r = PyErr_CheckSignals();
    PyGILState_Release(g);
    return r != 0;
}

void bc_cancel_arm(bc_cancel *c) { bc_cancel_init(c, poll_signals, NULL); }

/* The name of parameter k (0-based) in a comma-separated list, into buf. */
static void param_name(const char *names, int k, char *buf, size_t n)
{
    const char *p = names;
    for (int i = 0; i < k && p != NULL; ++i) {
        p = strchr(p, ',');
        if (p != NULL) ++p;
    }
    buf[0] = '\0';
    if (p == NULL) return;
    while (*p == ' ') ++p;
    size_t len = strcspn(p, ",");
    if (len >= n) len = n - 1;
    memcpy(buf, p, len);
    buf[len] = '\0';
}

/* Index of the top-level format unit an argument tuple's item k feeds (0-based), walking fmt: "O&" and
 * a parenthesised group are one unit, '|' is skipped.  Returns the unit's format character. */
static char unit_char(const char *fmt, int k)
{
    int u = 0;
    for (const char *p = fmt; *p; ++p) {
        if (*p == '|' || *p == '&' || *p == '#' || *p == '!') continue;
        if (*p == '(') {
            int depth = 1;
            while (depth > 0 && *++p) depth += (*p == '(') - (*p == ')');
            if (u++ == k) return '(';
            continue;
        }
        if (u++ == k) return *p;
    }
    return '\0';
}

/* 1 if message msg starts with one of the comma-separated names followed by ':' (a converter's own). */
static int names_itself(const char *msg, const char *names)
{
    char name[64];
    for (int k = 0;; ++k) {
        param_name(names, k, name, sizeof name);
        if (!name[0]) return 0;
        const size_t n = strlen(name);
        if (strncmp(msg, name, n) == 0 && msg[n] == ':') return 1;
    }
}

/* The first item of args a plain 'd' or integer unit of fmt cannot take (-1 if none is found). */
static int first_bad_item(PyObject *args, const char *fmt)
{
    if (!PyTuple_Check(args)) return -1;
    for (Py_ssize_t i = 0; i < PyTuple_GET_SIZE(args); ++i) {
        const char c = unit_char(fmt, (int)i);
        PyObject *it = PyTuple_GET_ITEM(args, i);
        int bad = 0;
        if (c == 'p') {
            bad = PyObject_IsTrue(it) < 0;
            PyErr_Clear();
        } else if (c == 'd' || c == 'f') {
            const double v = PyFloat_AsDouble(it);
            bad = v == -1.0 && PyErr_Occurred();
            PyErr_Clear();
        } else if (c != '\0' && strchr("bhilnIkKL", c) != NULL) {
            if (!PyLong_Check(it) && !PyIndex_Check(it)) {
                bad = 1;
            } else {
                PyObject *ix = PyNumber_Index(it);
                int of = 0;
                long long v = ix ? PyLong_AsLongLongAndOverflow(ix, &of) : 0;
                bad = ix == NULL || of || (v == -1 && PyErr_Occurred()) ||
                      (c == 'i' && (v > INT_MAX || v < INT_MIN)) || (c == 'I' && (v < 0 || v > (long long)UINT_MAX));
                Py_XDECREF(ix);
                PyErr_Clear();
            }
        }
        if (bad) return (int)i;
    }
    return -1;
}

int bc_parse(PyObject *args, const char *fmt, const char *fname, const char *names, ...)
{
    char full[128];
    snprintf(full, sizeof full, "%s:%s", fmt, fname);
    va_list ap;
    va_start(ap, names);
    const int ok = PyArg_VaParse(args, full, ap);
    va_end(ap);
    if (ok) return 1;
    if (!PyErr_ExceptionMatches(PyExc_TypeError) && !PyErr_ExceptionMatches(PyExc_OverflowError) &&
        !PyErr_ExceptionMatches(PyExc_ValueError))
        return 0;
    const int overflow = PyErr_ExceptionMatches(PyExc_OverflowError);
    PyObject *kind = PyErr_ExceptionMatches(PyExc_TypeError) ? PyExc_TypeError : PyExc_ValueError;
    PyObject *et, *ev, *tb;
    PyErr_Fetch(&et, &ev, &tb);
    PyErr_NormalizeException(&et, &ev, &tb);
    PyObject *s = ev ? PyObject_Str(ev) : NULL;
    const char *msg = s ? PyUnicode_AsUTF8(s) : NULL;
    if (msg == NULL) PyErr_Clear();
    char prefix[64];
    snprintf(prefix, sizeof prefix, "%s() argument ", fname);
    int k = -1;
    if (msg != NULL && strncmp(msg, prefix, strlen(prefix)) == 0) {
        k = atoi(msg + strlen(prefix)) - 1;   /* CPython's position, 1-based */
        const char *rest = strchr(msg + strlen(prefix), ' ');
        msg = rest ? rest + 1 : "";
    } else if (msg != NULL && !overflow && names_itself(msg, names)) {
        Py_XDECREF(s);                        /* a converter's own, named message: keep it */
        PyErr_Restore(et, ev, tb);
        return 0;
    } else {
        k = first_bad_item(args, fmt);
    }
    char name[64];
    param_name(names, k, name, sizeof name);
    const char *what = overflow ? "integer out of range" : (msg ? msg : "bad type");
    if (k >= 0 && name[0])
        PyErr_Format(kind, "%s(): argument %d (%s): %s", fname, k + 1, name, what);
    else
        PyErr_Format(kind, "%s(%s): %s", fname, names, what);
    Py_XDECREF(s);
    Py_XDECREF(et);
    Py_XDECREF(ev);
    Py_XDECREF(tb);
    return 0;
}

PyObject *bc_errorf(PyObject *type, const char *fmt, ...)
{
    char buf[BC_MSG_LEN];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    PyErr_SetString(type, buf);
    return NULL;
}

PyObject *bc_raise(PyObject *module, const bc_err *err, PyObject *partial)
{
    const char *msg = err->msg[0] ? err->msg : "battctl kernel failed";
    PyObject *type = bc_exception_type(module, err->status);
    if (err->status == BC_ENOMEM && !err->msg[0]) return PyErr_NoMemory();
    if (err->status == BC_EINTR) {
        /* the signal handler's exception is pending: a KeyboardInterrupt becomes battctl.Interrupted
         * (a KeyboardInterrupt subclass carrying the partial result); any other exception stays */
        bc_module_state *st = (bc_module_state *)PyModule_GetState(module);
        PyObject *et = NULL, *ev = NULL, *tb = NULL;
        PyErr_Fetch(&et, &ev, &tb);
        if (et != NULL && !PyErr_GivenExceptionMatches(et, PyExc_KeyboardInterrupt)) {
            PyErr_Restore(et, ev, tb);
            return NULL;
        }
        Py_XDECREF(et);
        Py_XDECREF(ev);
        Py_XDECREF(tb);
        if (st == NULL || st->interrupted == NULL) {
            PyErr_SetString(PyExc_KeyboardInterrupt, msg);
            return NULL;
        }
        type = st->interrupted;
    }
    if ((err->status != BC_ESOLVER && err->status != BC_EINTR) || type == PyExc_RuntimeError) {
        PyErr_SetString(type, msg);
        return NULL;
    }
    PyObject *exc = PyObject_CallFunction(type, "sdO", msg, err->t_reached, partial ? partial : Py_None);
    if (exc != NULL) {
        PyErr_SetObject(type, exc);
        Py_DECREF(exc);
    }
    return NULL;
}

PyArrayObject *bc_typed_array(PyObject *obj, const char *name, int type, int ndim_min, int ndim_max)
{
    if (obj == NULL || obj == Py_None) {
        PyErr_Format(PyExc_TypeError, "%s: expected an array, got None", name);
        return NULL;
    }
    PyArrayObject *arr = (PyArrayObject *)PyArray_FROMANY(obj, type, 0, 0, NPY_ARRAY_C_CONTIGUOUS | NPY_ARRAY_ALIGNED);
    if (arr == NULL) {
        PyObject *etype, *value, *tb;
        PyErr_Fetch(&etype, &value, &tb);
        PyArray_Descr *d = PyArray_DescrFromType(type);
        PyErr_Format(PyExc_TypeError, "%s: cannot be converted to a %s array", name,
                     d ? d->typeobj->tp_name : "numeric");
        Py_XDECREF(d);
        Py_XDECREF(etype);
        Py_XDECREF(value);
        Py_XDECREF(tb);
        return NULL;
    }
    int nd = PyArray_NDIM(arr);
    if (nd < ndim_min || nd > ndim_max) {
        if (ndim_min == ndim_max)
            PyErr_Format(PyExc_ValueError, "%s: expected %d dimension(s), got %d", name, ndim_min, nd);
        else
            PyErr_Format(PyExc_ValueError, "%s: expected %d to %d dimensions, got %d", name, ndim_min, ndim_max, nd);
        Py_DECREF(arr);
        return NULL;
    }
    return arr;
}

PyArrayObject *bc_f64_array(PyObject *obj, const char *name, int ndim_min, int ndim_max)
{
    return bc_typed_array(obj, name, NPY_FLOAT64, ndim_min, ndim_max);
}

int bc_conv_array(PyObject *obj, void *p)
{
    bc_arr *x = (bc_arr *)p;
    if (obj == NULL) {  /* PyArg's cleanup after a later argument failed */
        Py_CLEAR(x->a);
        return 1;
    }
    x->a = bc_typed_array(obj, x->name, x->type, x->ndim_min, x->ndim_max);
    return x->a == NULL ? 0 : Py_CLEANUP_SUPPORTED;
}

int bc_conv_array_opt(PyObject *obj, void *p)
{
    if (obj == Py_None) {
        ((bc_arr *)p)->a = NULL;
        return 1;
    }
    return bc_conv_array(obj, p);
}

int bc_arr_size_is(const bc_arr *x, npy_intp n)
{
    if (PyArray_SIZE(x->a) != n) {
        PyErr_Format(PyExc_ValueError, "%s: expected %zd values, got %zd", x->name, (Py_ssize_t)n,
                     (Py_ssize_t)PyArray_SIZE(x->a));
        return -1;
    }
    return 0;
}

int bc_arr_finite(const bc_arr *x)
{
    const double *v = (const double *)PyArray_DATA(x->a);
    const npy_intp n = PyArray_SIZE(x->a);
    for (npy_intp k = 0; k < n; ++k)
        if (!isfinite(v[k])) {
            bc_errorf(PyExc_ValueError, "%s: element %zd is not finite (%g)", x->name, (Py_ssize_t)k, v[k]);
            return -1;
        }
    return 0;
}

int bc_conv_code(PyObject *obj, void *p)
{
    bc_code *c = (bc_code *)p;
    if (!PyLong_Check(obj) || PyBool_Check(obj)) {
        PyErr_Format(PyExc_TypeError, "%s: expected an int code, got %s", c->name, Py_TYPE(obj)->tp_name);
        return 0;
    }
    int overflow = 0;
    long v = PyLong_AsLongAndOverflow(obj, &overflow);
    if (v == -1 && PyErr_Occurred()) return 0;
    if (overflow || v < c->lo || v > c->hi) {
        PyErr_Format(PyExc_ValueError, "%s: code out of range [%ld, %ld]", c->name, c->lo, c->hi);
        return 0;
    }
    c->value = v;
    return 1;
}

int bc_conv_finite(PyObject *obj, void *p)
{
    bc_real *r = (bc_real *)p;
    double v = PyFloat_AsDouble(obj);
    if (v == -1.0 && PyErr_Occurred()) {
        PyErr_Clear();
        PyErr_Format(PyExc_TypeError, "%s: expected a real number, got %s", r->name, Py_TYPE(obj)->tp_name);
        return 0;
    }
    if (!isfinite(v)) {
        bc_errorf(PyExc_ValueError, "%s: must be finite, got %g", r->name, v);
        return 0;
    }
    r->value = v;
    return 1;
}

PyObject *bc_names_tuple(const char *const *names, int n)
{
    PyObject *t = PyTuple_New(n);
    if (t == NULL) return NULL;
    for (int k = 0; k < n; ++k) {
        PyObject *s = PyUnicode_FromString(names[k]);
        if (s == NULL) {
            Py_DECREF(t);
            return NULL;
        }
        PyTuple_SET_ITEM(t, k, s);
    }
    return t;
}

int bc_add_names(PyObject *module, const char *attr, const char *const *names, int n)
{
    PyObject *t = bc_names_tuple(names, n);
    if (t == NULL) return -1;
    if (PyModule_AddObject(module, attr, t) < 0) {
        Py_DECREF(t);
        return -1;
    }
    return 0;
}

static void handle_destructor(PyObject *cap)
{
    bc_handle *h = (bc_handle *)PyCapsule_GetPointer(cap, PyCapsule_GetName(cap));
    if (h == NULL) return;
    if (h->free_fn) h->free_fn(h->ptr);
    PyMem_Free(h);
}

PyObject *bc_handle_new(void *ptr, const char *capsule, void (*free_fn)(void *))
{
    bc_handle *h = (bc_handle *)PyMem_Calloc(1, sizeof *h);
    if (h == NULL) {
        if (free_fn) free_fn(ptr);
        return PyErr_NoMemory();
    }
    h->ptr = ptr;
    h->free_fn = free_fn;
    PyObject *cap = PyCapsule_New(h, capsule, handle_destructor);
    if (cap == NULL) {
        if (free_fn) free_fn(ptr);
        PyMem_Free(h);
    }
    return cap;
}

int bc_conv_hold(PyObject *obj, void *p)
{
    bc_hold *x = (bc_hold *)p;
    if (obj == NULL) {  /* PyArg's cleanup after a later argument failed */
        bc_hold_release(x);
        return 1;
    }
    if (!PyCapsule_IsValid(obj, x->capsule)) {
        PyErr_Format(PyExc_TypeError, "%s: expected a %s capsule, got %s", x->name, x->capsule, Py_TYPE(obj)->tp_name);
        return 0;
    }
    bc_handle *h = (bc_handle *)PyCapsule_GetPointer(obj, x->capsule);
    if (x->exclusive) {
        if (h->busy) {
            PyErr_Format(PyExc_RuntimeError, "%s: in use by another thread (not thread-safe: use one per thread)",
                         x->name);
            return 0;
        }
        h->busy = 1;
    }
    x->h = h;
    return Py_CLEANUP_SUPPORTED;
}
