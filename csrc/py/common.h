/*
 * py/common.h -- shared CPython/NumPy helpers of the glue files (never included by kernels).
 *
 * Each area of the extension has one glue file that parses arguments (with the O& converters
 * below), checks arrays, releases the GIL around the whole kernel call, and turns the kernel's
 * bc_err into an exception with bc_raise (the one status -> exception table).  Fixed structure
 * (a DFN model, an SDP problem, a power-split model) lives in capsules built once; calls pass only
 * what changes.
 */
#ifndef BC_PY_COMMON_H
#define BC_PY_COMMON_H

#define PY_SSIZE_T_CLEAN
#include <Python.h>

#define PY_ARRAY_UNIQUE_SYMBOL battctl_ARRAY_API
#ifndef BC_GLUE_MODULE_MAIN
#define NO_IMPORT_ARRAY
#endif
#include <numpy/arrayobject.h>

#include "core/cancel.h"
#include "core/status.h"

typedef struct {
    PyObject *solver_error;   /* battctl.errors.SolverError */
    PyObject *interrupted;    /* battctl.errors.Interrupted */
} bc_module_state;

/* Arm c on this thread for a kernel call that releases the GIL: it polls PyErr_CheckSignals, so Ctrl-C
 * stops the kernel within about BC_CANCEL_PERIOD s (the kernel returns BC_EINTR; bc_raise turns it into
 * battctl.Interrupted with the partial result). */
void bc_cancel_arm(bc_cancel *c);

/*
 * PyArg_ParseTuple with the arguments' names: `fmt` is a PyArg format without ':' or ';' suffix, `fname`
 * the function and `names` its parameters, comma-separated ("sim, dt_s, mode").  A failed conversion's
 * TypeError, ValueError (an array's truth value) or OverflowError (an integer beyond its C type)
 * becomes "fname(): argument N (name): ..."; an overflow is a ValueError.  Converters (O&) that raise their own named exception keep it.
 */
int bc_parse(PyObject *args, const char *fmt, const char *fname, const char *names, ...);

/* Set `type` with a printf-formatted message (C's %g, %e and %zd, which PyErr_Format lacks for floats)
 * and return NULL. */
PyObject *bc_errorf(PyObject *type, const char *fmt, ...);

/* Raise the exception for err->status and return NULL.  BC_ESOLVER carries t_reached
 * and `partial` (may be NULL) as attributes of battctl.SolverError. */
PyObject *bc_raise(PyObject *module, const bc_err *err, PyObject *partial);

/*
 * A C-contiguous, aligned array of NumPy `type` with ndim in [ndim_min, ndim_max] (a copy only
 * if needed; only safe casts).  Raises TypeError/ValueError naming `name` and returns NULL.
 */
PyArrayObject *bc_typed_array(PyObject *obj, const char *name, int type, int ndim_min, int ndim_max);
PyArrayObject *bc_f64_array(PyObject *obj, const char *name, int ndim_min, int ndim_max);

/*
 * An array argument for the O& converters: fill name, type and the ndim range, pass its address
 * with bc_conv_array (None raises) or bc_conv_array_opt (None leaves a NULL), and release it with
 * bc_arr_release.  The converters support PyArg's cleanup, so a later argument's failure releases it.
 */
typedef struct bc_arr {
    const char *name;
    int type;
    int ndim_min, ndim_max;
    PyArrayObject *a;
} bc_arr;
#define BC_ARR(name, type, lo, hi) { (name), (type), (lo), (hi), NULL }
int bc_conv_array(PyObject *obj, void *arr);
int bc_conv_array_opt(PyObject *obj, void *arr);
static inline void bc_arr_release(bc_arr *x) { Py_CLEAR(x->a); }
static inline const double *bc_arr_f64(const bc_arr *x) { return x->a ? (const double *)PyArray_DATA(x->a) : NULL; }
static inline npy_intp bc_arr_dim(const bc_arr *x, int d) { return PyArray_DIM(x->a, d); }
/* ValueError naming the array unless it has exactly n elements (-1 on error). */
int bc_arr_size_is(const bc_arr *x, npy_intp n);
/* ValueError naming the array unless every element of a float64 array is finite. */
int bc_arr_finite(const bc_arr *x);

/* An integer code in [lo, hi] for the O& converter bc_conv_code: Python ints only (a float, NaN
 * or bool is a TypeError naming the argument, an out-of-range value a ValueError). */
typedef struct bc_code {
    const char *name;
    long lo, hi;
    long value;
} bc_code;
#define BC_CODE(name, lo, hi) { (name), (lo), (hi), 0 }
int bc_conv_code(PyObject *obj, void *code);

/* A finite float for the O& converter bc_conv_finite (named: ValueError for NaN or inf). */
typedef struct bc_real {
    const char *name;
    double value;
} bc_real;
#define BC_REAL(name) { (name), 0.0 }
int bc_conv_finite(PyObject *obj, void *real);

/*
 * Handles: fixed structure built once in C (a simulator, a model, a problem) behind a capsule.
 * bc_handle_new wraps ptr (freed with free_fn when the capsule goes).  bc_conv_hold is the O&
 * converter that takes a handle for one call: fill capsule (the capsule's name), name (the
 * argument's) and exclusive; an exclusive hold marks the handle busy until bc_hold_release, and a
 * second hold meanwhile (another thread, the GIL released) is a RuntimeError instead of a race.
 */
typedef struct bc_handle {
    void *ptr;
    void (*free_fn)(void *);
    int busy;
} bc_handle;
PyObject *bc_handle_new(void *ptr, const char *capsule, void (*free_fn)(void *));
typedef struct bc_hold {
    const char *capsule, *name;
    int exclusive;
    bc_handle *h;
} bc_hold;
#define BC_HOLD(capsule, name, exclusive) { (capsule), (name), (exclusive), NULL }
int bc_conv_hold(PyObject *obj, void *hold);
static inline void bc_hold_release(bc_hold *x)
{
    if (x->h && x->exclusive) x->h->busy = 0;
    x->h = NULL;
}

/* A tuple of str from a table of n C strings. */
PyObject *bc_names_tuple(const char *const *names, int n);
/* module.NAME = tuple of the n names (0 ok, -1 error). */
int bc_add_names(PyObject *module, const char *attr, const char *const *names, int n);

/* The method tables of every area, and the functions that add each area's name tuples;
 * module.c registers them all. */
extern PyMethodDef bc_interp_methods[];
extern PyMethodDef bc_ida_check_methods[];
extern PyMethodDef bc_ddp_methods[];
extern PyMethodDef bc_cycles_methods[];
extern PyMethodDef bc_powersplit_methods[];
extern PyMethodDef bc_sdp_methods[];
extern PyMethodDef bc_dfn_methods[];
extern PyMethodDef bc_dfn_parallel_methods[];
extern PyMethodDef bc_dfn_state_methods[];
extern PyMethodDef bc_dfn_model_methods[];
extern PyMethodDef bc_phev_methods[];
int bc_dfn_add_names(PyObject *module);
int bc_dfn_parallel_add_names(PyObject *module);
int bc_powersplit_add_names(PyObject *module);
int bc_ddp_add_names(PyObject *module);
int bc_phev_add_names(PyObject *module);

#endif /* BC_PY_COMMON_H */
