/*
 * ida_advance.h -- one segment of a run on SUNDIALS IDA, shared by the cell driver (driver.c) and
 * the parallel pack (parallel.c): integrate to the segment end, stopping at the output times on the
 * way and at the first root of the limit functions.
 */
#ifndef BC_DFN_IDA_ADVANCE_H
#define BC_DFN_IDA_ADVANCE_H

#include <stdint.h>

#include <nvector/nvector_serial.h>

#include "bc_status.h"

/* Called for every output time reached, with the state at that time in yy. */
typedef void (*bc_ida_row_fn)(void *ctx, double t);

enum { BC_IDA_END = 0, BC_IDA_ROOT = -1 };  /* beside the bc_status codes (> 0) */

/*
 * From IDA's current time to tend (IDASetStopTime(tend) is set here).  Output times t_out[*k_out..]
 * up to tend are written through row() as they are reached, *k_out advanced past them.  Returns
 * BC_IDA_END (*t = tend), BC_IDA_ROOT (*t = the root's time, *root = the first of the nroot <= 16
 * limit functions crossed, -1 if IDA names none), or the error status with err set (`what` names
 * the call; *t = the time of the state IDA returned, its last successful step).  *t holds the
 * present time on entry.
 */
int bc_ida_advance(void *mem, double tend, N_Vector yy, N_Vector yp, const double *t_out, int64_t nout,
                   int64_t *k_out, int nroot, bc_ida_row_fn row, void *ctx, const char *what, const bc_err *sink,
                   double *t, int *root, bc_err *err);

#endif /* BC_DFN_IDA_ADVANCE_H */
