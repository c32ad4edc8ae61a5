/*
 * py/module.c -- battctl._core: registers every area's methods and name tuples, and holds the module
 * state.
 */
#define BC_GLUE_MODULE_MAIN
#include "py/common.h"

static int core_traverse(PyObject *m, visitproc visit, void *arg)
{
    bc_module_state *st = (bc_module_state *)PyModule_GetState(m);
    Py_VISIT(st->solver_error);
    Py_VISIT(st->interrupted);
    return 0;
}

static int core_clear(PyObject *m)
{
    bc_module_state *st = (bc_module_state *)PyModule_GetState(m);
    Py_CLEAR(st->solver_error);
    Py_CLEAR(st->interrupted);
    return 0;
}

static void core_free(void *m) { core_clear((PyObject *)m); }

static struct PyModuleDef core_module = {
    PyModuleDef_HEAD_INIT,
    "battctl._core",
    "C kernels of battctl (interpolation, DAE solvers, dynamic programming).",
    sizeof(bc_module_state),
    NULL,
    NULL,
    core_traverse,
    core_clear,
    core_free,
};

PyMODINIT_FUNC PyInit__core(void)
{
    import_array();
    PyObject *m = PyModule_Create(&core_module);
    if (m == NULL) return NULL;
    bc_module_state *st = (bc_module_state *)PyModule_GetState(m);
    st->solver_error = NULL;
    st->interrupted = NULL;
    PyObject *errors = PyImport_ImportModule("battctl.errors");
    if (errors == NULL) goto fail;
    st->solver_error = PyObject_GetAttrString(errors, "SolverError");
    st->interrupted = PyObject_GetAttrString(errors, "Interrupted");
    Py_DECREF(errors);
    if (st->solver_error == NULL || st->interrupted == NULL) goto fail;

    PyMethodDef *tables[] = {
        bc_interp_methods,
        bc_ida_check_methods,
        bc_dfn_model_methods,
        bc_dfn_methods,
        bc_ddp_methods,
        bc_cycles_methods,
        bc_powersplit_methods,
        bc_sdp_methods,
        bc_dfn_parallel_methods,
        bc_dfn_state_methods,
        bc_phev_methods,
    };
    for (size_t i = 0; i < sizeof tables / sizeof tables[0]; ++i)
        if (PyModule_AddFunctions(m, tables[i]) < 0) goto fail;
    int (*names[])(PyObject *) = { bc_dfn_add_names, bc_dfn_parallel_add_names, bc_powersplit_add_names,
                                   bc_ddp_add_names, bc_phev_add_names };
    for (size_t i = 0; i < sizeof names / sizeof names[0]; ++i)
        if (names[i](m) < 0) goto fail;
#ifdef BC_SUNDIALS_MAJOR
    if (PyModule_AddIntConstant(m, "SUNDIALS_MAJOR", BC_SUNDIALS_MAJOR) < 0) goto fail;
#endif
    return m;
fail:
    Py_DECREF(m);
    return NULL;
}
