/*
 * py/dfn.h -- what the DFN glue files share (dfn_model.c, dfn.c, dfn_parallel.c): the model capsule,
 * the stats tuple and the schedule checks.
 */
#ifndef BC_PY_DFN_H
#define BC_PY_DFN_H

#include "py/common.h"
#include "dfn/model/model.h"
#include "dfn/sim/sim.h"

#define BC_DFN_MODEL_CAPSULE "battctl._core.dfn_model"
#define SIM_CAPSULE "battctl._core.dfn_sim"
#define PAR_CAPSULE "battctl._core.dfn_parallel"

/* O& converter: a model capsule of _core.dfn_model() -> const bc_dfn_model * (TypeError otherwise). */
int bc_conv_dfn_model(PyObject *obj, void *out);

/* The counters as a tuple in the order of DFN_STATS. */
PyObject *bc_dfn_stats_tuple(const bc_dfn_stats *st);

/* A schedule's times: seg_t has at least two finite, increasing breakpoints, t_out finite and
 * non-decreasing entries (ValueError naming the array and the index otherwise; -1). */
int bc_check_schedule_times(const bc_arr *segt, const bc_arr *tout);

/* A segment's target: a voltage hold must lie in the model's window [v_window[0], v_window[1]] (outside it
 * the cell is driven to a state it cannot reach, or drained); -1 with ValueError naming `name`. */
int bc_check_dfn_target(const bc_dfn_model *m, int mode, double value, const char *name);

/* A limits vector in the order of DFN_LIMITS (NaN: no limit): a voltage or SOC window with both ends set
 * must not be empty; -1 with ValueError naming `arg` (the argument that carries them) and the limit. */
int bc_check_dfn_limits(const double *lim, const char *arg);

#endif /* BC_PY_DFN_H */
