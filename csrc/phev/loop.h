/*
 * phev/loop.h -- the PHEV closed loop in C: a speed trace driven under the controller of
 * controller.h, with the control model's ECM pack or a DFN cell (dfn/sim/plant.h) as the battery.
 *
 * Step k (dt = the transition function's step): x_k = (omega_e, v_k, SOC, (v_{k+1} - v_k) / dt),
 * u_k from bc_phev_choose, the powertrain's f(x_k, u_k) gives omega_e' and the pack power; the
 * battery plant gives SOC' -- the ECM's own update of f, or the DFN cell at the cell power
 * P_pack / n_cells for dt seconds (the equal-cell pack of eqs. 2.19-2.21).
 * The record holds one row per step (columns BC_PHEV_REC / BC_PHEV_IREC).  A step without an
 * admissible control ends the run with term = NO_CONTROL; a plant failure with term = PLANT (the
 * DFN cell is then at its state before the failed step); either way the rows before are kept and
 * the status is the error's.
 */
#ifndef BC_PHEV_LOOP_H
#define BC_PHEV_LOOP_H

#include "core/cancel.h"
#include "dfn/sim/plant.h"
#include "phev/controller.h"

#define BC_PHEV_PLANTS(X) X(ECM, "ecm") X(DFN, "dfn")
#define BC_PHEV_PLANT_ENUM(id, name) BC_PHEV_P_##id,
enum { BC_PHEV_PLANTS(BC_PHEV_PLANT_ENUM) BC_PHEV_NPLANT };

#define BC_PHEV_TERMS(X) X(END, "end") X(NO_CONTROL, "no_control") X(PLANT, "plant_failure")
#define BC_PHEV_TERM_ENUM(id, name) BC_PHEV_T_##id,
enum { BC_PHEV_TERMS(BC_PHEV_TERM_ENUM) BC_PHEV_NTERM };

/* Real columns of a step's record. */
#define BC_PHEV_REC(X) X(OMEGA_E, "omega_e") X(SOC, "soc") X(ENGINE_T, "engine_torque_Nm") \
    X(MG1_T, "mg1_torque_Nm") X(MG2_T, "mg2_torque_Nm") X(BRAKE_T, "brake_torque_Nm")         \
    X(OMEGA_E_MID, "omega_e_mid") X(OMEGA_MG1_MID, "omega_mg1_mid") X(OMEGA_MG2_MID, "omega_mg2_mid") \
    X(FUEL, "fuel_g_s") X(PBATT, "battery_power_W") X(ICELL, "cell_current_A") X(VCELL, "cell_voltage_V") \
    X(OCV, "cell_ocv_V") X(G, "stage_cost") X(Q, "q_value") X(FILM_GROWTH, "film_growth_m")     \
    X(FILM, "film_thickness_m") X(LI_LOST, "li_lost_mol") X(DELIVERED, "delivered_power_W")
#define BC_PHEV_REC_ENUM(id, name) BC_PHEV_R_##id,
enum { BC_PHEV_REC(BC_PHEV_REC_ENUM) BC_PHEV_NREC };

/* Integer columns. */
#define BC_PHEV_IREC(X) X(ID, "control_id") X(SOURCE, "source") X(NCAND, "candidates") X(FLAGS, "flags") \
    X(LIMITED, "limited")
#define BC_PHEV_IREC_ENUM(id, name) BC_PHEV_I_##id,
enum { BC_PHEV_IREC(BC_PHEV_IREC_ENUM) BC_PHEV_NIREC };

extern const char *const bc_phev_plant_names[BC_PHEV_NPLANT];
extern const char *const bc_phev_term_names[BC_PHEV_NTERM];
extern const char *const bc_phev_rec_names[BC_PHEV_NREC];
extern const char *const bc_phev_irec_names[BC_PHEV_NIREC];

typedef struct {
    int kind;              /* BC_PHEV_P_* */
    bc_dfn_sim *sim;       /* DFN: the cell (held by the caller for the run) */
    double n_cells;        /* DFN: cells in the pack */
    double q_window_As;    /* DFN: the cell's charge between SOC 0 and 1 [A s] */
    double v_min, v_max;   /* DFN: the cell's cut-offs [V] */
} bc_phev_plant;

/*
 * Drive speed[0..n] (n steps) from (soc0, we0).  rec (n, BC_PHEV_NREC) and irec (n, BC_PHEV_NIREC)
 * receive the rows, *nsteps the rows written, *term the termination (BC_PHEV_T_*); soc_end and
 * we_end the state after the last step written, *fallbacks the DFN steps whose BDF run IDA repeated.
 * cancel (core/cancel.h; NULL: never), polled every 64 steps: BC_EINTR with the rows so far.
 */
int bc_phev_run(const bc_phev_ctrl *c, bc_phev_work *w, const bc_phev_plant *pl, int64_t n, const double *speed,
                double soc0, double we0, double *rec, int32_t *irec, int64_t *nsteps, int *term, double *soc_end,
                double *we_end, long *fallbacks, bc_cancel *cancel, bc_err *err);

#endif /* BC_PHEV_LOOP_H */
