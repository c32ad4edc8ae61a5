/*
 * phev/evaluate.h -- a controller evaluated on many drive cycles at once (thesis Sec. 3.3.1, Fig. 3.12):
 * the closed loop of loop.h on each cycle, in threads, each cycle's totals into one row of metrics.
 *
 * Cycles are dealt to the threads one at a time from a shared counter (their lengths differ by
 * orders of magnitude), and each cycle's result depends only on that cycle: the rows are the same
 * whatever the thread count.  With the DFN plant each thread owns one simulator, put at rest at the
 * cycle's initial SOC (a fresh cell, no film) before every cycle.  A cycle that stops early (no
 * admissible control, a plant failure) keeps the totals of the steps it ran and its status.
 */
#ifndef BC_PHEV_EVALUATE_H
#define BC_PHEV_EVALUATE_H

#include "core/cancel.h"
#include "phev/loop.h"

/* Per-cycle totals, in this order (battctl reads the names PHEV_METRICS). */
#define BC_PHEV_METRICS(X) X(STEPS, "steps") X(DISTANCE, "distance_m") X(FUEL, "fuel_g")              \
    X(CHEM, "chemical_energy_J") X(TERMINAL, "terminal_energy_J") X(AH, "cell_charge_Ah")                \
    X(FILM, "film_growth_m") X(SOC_FINAL, "soc_final") X(TIME_CS, "time_in_cs_s") X(STAGE, "stage_cost") \
    X(STARTS, "engine_starts") X(RELAXED, "relaxed_steps") X(UNMET, "unmet_traction_J")                  \
    X(LIMITED, "limited_steps") X(STATUS, "status")
#define BC_PHEV_MET_ENUM(id, name) BC_PHEV_MET_##id,
enum { BC_PHEV_METRICS(BC_PHEV_MET_ENUM) BC_PHEV_NMET };
extern const char *const bc_phev_metric_names[BC_PHEV_NMET];

/* How the DFN plant is made (kind BC_PHEV_P_DFN); ignored for the ECM. */
typedef struct {
    int kind;                   /* BC_PHEV_P_* */
    const bc_dfn_model *model;  /* DFN: the cell */
    bc_dfn_sim_opts opts;       /* DFN: integrator options */
    double n_cells, q_window_As, v_min, v_max;
} bc_phev_plant_spec;

/*
 * Run the cycles speeds[offsets[i] .. offsets[i+1]) (1 sample per step) from SOC soc0[i], engine
 * off, and write row i of metrics (ncyc x BC_PHEV_NMET).  cs_threshold: the SOC below which a
 * step counts as charge sustenance.  The status column holds the loop's termination code
 * (BC_PHEV_T_*).
 */
int bc_phev_evaluate(const bc_phev_ctrl *c, const bc_phev_plant_spec *ps, int64_t ncyc, const int64_t *offsets,
                     const double *speeds, const double *soc0, double cs_threshold, double *metrics, int nthreads,
                     bc_cancel *cancel, bc_err *err);

#endif /* BC_PHEV_EVALUATE_H */
