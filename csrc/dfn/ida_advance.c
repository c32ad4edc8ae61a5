/*
 * ida_advance.c -- one segment of a run on SUNDIALS IDA (see ida_advance.h).
 */
#include <ida/ida.h>

#include "bc_sundials.h"
#include "ida_advance.h"

int bc_ida_advance(void *mem, double tend, N_Vector yy, N_Vector yp, const double *t_out, int64_t nout,
                   int64_t *k_out, int nroot, bc_ida_row_fn row, void *ctx, const char *what, const bc_err *sink,
                   double *t, int *root, bc_err *err)
{
    int flag;
    if ((flag = IDASetStopTime(mem, tend)) != IDA_SUCCESS)
        return bc_ida_fail(err, BC_EINTERNAL, "IDASetStopTime", flag, sink);
    for (;;) {
        double target = (*k_out < nout && t_out[*k_out] < tend) ? t_out[*k_out] : tend;
        double tret = *t;
        flag = IDASolve(mem, target, &tret, yy, yp, IDA_NORMAL);
        if (flag < 0) {
            /* IDA returns the solution of its last successful step, at tret */
            if (tret > *t) *t = tret;
            return bc_ida_fail(err, BC_ESOLVER, what, flag, sink);
        }
        *t = tret;
        if (flag == IDA_ROOT_RETURN) {
            int info[16];
            if (nroot > 16) return bc_fail(err, BC_EINTERNAL, "bc_ida_advance: at most 16 root functions");
            IDAGetRootInfo(mem, info);
            *root = -1;
            for (int q = 0; q < nroot; ++q)
                if (info[q] != 0) {
                    *root = q;
                    break;
                }
            return BC_IDA_ROOT;
        }
        while (*k_out < nout && t_out[*k_out] <= tret * (1 + 1e-15)) row(ctx, t_out[(*k_out)++]);
        if (tret >= tend) return BC_IDA_END;
    }
}
