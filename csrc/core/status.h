/*
 * bc_status.h -- status codes and the error record shared by every battctl kernel.
 *
 * Kernels never print, abort or exit: they fill a bc_err and return its status.
 * The CPython glue (glue_common.c) turns a status into an exception through one
 * table:  BC_EVALUE -> ValueError, BC_ETYPE -> TypeError, BC_ENOMEM -> MemoryError,
 * BC_ESOLVER -> battctl.SolverError (with the time reached), BC_EINTERNAL -> RuntimeError,
 * BC_EINTR -> battctl.Interrupted (a KeyboardInterrupt carrying the partial result).
 */
#ifndef BC_STATUS_H
#define BC_STATUS_H

#include <stdarg.h>
#include <stdio.h>

enum bc_status {
    BC_OK = 0,
    BC_EVALUE = 1,    /* an argument is out of range or inconsistent */
    BC_ETYPE = 2,     /* an argument has the wrong kind */
    BC_ENOMEM = 3,    /* an allocation failed */
    BC_ESOLVER = 4,   /* a numerical solver failed; t_reached says where */
    BC_EINTERNAL = 5, /* a bug: an invariant the kernel relies on did not hold */
    BC_EINTR = 6      /* cancelled (core/cancel.h): what was finished is kept; t_reached says where */
};

#define BC_MSG_LEN 512

typedef struct bc_err {
    int status;
    double t_reached;       /* for BC_ESOLVER: the last time the solution is good at */
    char msg[BC_MSG_LEN];
} bc_err;

static inline void bc_err_clear(bc_err *e)
{
    e->status = BC_OK;
    e->t_reached = 0.0;
    e->msg[0] = '\0';
}

/* Record an error (the first one wins) and return its status. */
static inline int bc_fail(bc_err *e, int status, const char *fmt, ...)
{
    if (e != NULL && e->status == BC_OK) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(e->msg, BC_MSG_LEN, fmt, ap);
        va_end(ap);
        e->status = status;
    }
    return status;
}

#endif /* BC_STATUS_H */
