/*
 * phev/loop.c -- the closed loop of loop.h.
 */
#include "phev/loop.h"

#include <math.h>
#include <string.h>

#define BC_NAME(id, name) name,
const char *const bc_phev_plant_names[BC_PHEV_NPLANT] = { BC_PHEV_PLANTS(BC_NAME) };
const char *const bc_phev_term_names[BC_PHEV_NTERM] = { BC_PHEV_TERMS(BC_NAME) };
const char *const bc_phev_rec_names[BC_PHEV_NREC] = { BC_PHEV_REC(BC_NAME) };
const char *const bc_phev_irec_names[BC_PHEV_NIREC] = { BC_PHEV_IREC(BC_NAME) };
#undef BC_NAME

int bc_phev_run(const bc_phev_ctrl *c, bc_phev_work *w, const bc_phev_plant *pl, int64_t n, const double *speed,
                double soc0, double we0, double *rec, int32_t *irec, int64_t *nsteps, int *term, double *soc_end,
                double *we_end, long *fallbacks, bc_cancel *cancel, bc_err *err)
{
    *fallbacks = 0;
    *nsteps = 0;
    *term = BC_PHEV_T_END;
    *soc_end = soc0;
    *we_end = we0;
    if (pl->kind < 0 || pl->kind >= BC_PHEV_NPLANT) return bc_fail(err, BC_EVALUE, "plant: unknown code %d", pl->kind);
    if (pl->kind == BC_PHEV_P_DFN && (pl->sim == NULL || !(pl->n_cells > 0.0)))
        return bc_fail(err, BC_EVALUE, "plant: a DFN plant needs a simulator and a positive cell count");
    const double dt = c->model.p.dt;
    double soc = soc0, we = we0;
    bc_phev_choice ch;
    for (int64_t k = 0; k < n; ++k) {
        if ((k & 63) == 63 && bc_cancelled(cancel)) {
            err->t_reached = (double)k * dt;
            return bc_fail(err, BC_EINTR, "closed loop interrupted at step %lld (t = %g s)", (long long)k, (double)k * dt);
        }
        const double x[4] = { we, speed[k], soc, (speed[k + 1] - speed[k]) / dt };
        bc_err e2;
        bc_err_clear(&e2);
        if (bc_phev_choose(c, w, x, &ch, &e2) != BC_OK) {
            *term = BC_PHEV_T_NO_CONTROL;
            err->t_reached = (double)k * dt;
            return bc_fail(err, BC_EVALUE, "step %lld (t = %g s): %s", (long long)k, (double)k * dt, e2.msg);
        }
        double *r = rec + k * BC_PHEV_NREC;
        int32_t *ir = irec + k * BC_PHEV_NIREC;
        const bc_ps_out *o = &ch.out;
        r[BC_PHEV_R_OMEGA_E] = we;
        r[BC_PHEV_R_SOC] = soc;
        r[BC_PHEV_R_ENGINE_T] = o->detail[BC_PS_D_TE];
        r[BC_PHEV_R_MG1_T] = o->detail[BC_PS_D_T1];
        r[BC_PHEV_R_MG2_T] = o->detail[BC_PS_D_T2];
        r[BC_PHEV_R_BRAKE_T] = o->detail[BC_PS_D_TB];
        r[BC_PHEV_R_OMEGA_E_MID] = o->detail[BC_PS_D_WE];
        r[BC_PHEV_R_OMEGA_MG1_MID] = o->detail[BC_PS_D_W1];
        r[BC_PHEV_R_OMEGA_MG2_MID] = o->detail[BC_PS_D_W2];
        r[BC_PHEV_R_FUEL] = o->fuel;
        r[BC_PHEV_R_PBATT] = o->pbatt;
        r[BC_PHEV_R_G] = ch.g;
        r[BC_PHEV_R_Q] = ch.q;
        ir[BC_PHEV_I_ID] = ch.id;
        ir[BC_PHEV_I_SOURCE] = ch.source;
        ir[BC_PHEV_I_NCAND] = ch.ncand;
        ir[BC_PHEV_I_FLAGS] = (int32_t)o->flags;
        if (pl->kind == BC_PHEV_P_ECM) {
            r[BC_PHEV_R_ICELL] = o->icell;
            r[BC_PHEV_R_VCELL] = o->vcell;
            r[BC_PHEV_R_OCV] = o->detail[BC_PS_D_OCV];
            r[BC_PHEV_R_FILM_GROWTH] = r[BC_PHEV_R_FILM] = r[BC_PHEV_R_LI_LOST] = NAN;
            r[BC_PHEV_R_DELIVERED] = o->pbatt;
            ir[BC_PHEV_I_LIMITED] = 0;
            soc = o->next[2];
        } else {
            bc_dfn_plant_out po;
            bc_err_clear(&e2);
            if (bc_dfn_power_step(pl->sim, o->pbatt / pl->n_cells, dt, pl->q_window_As, pl->v_min, pl->v_max, &po,
                                  &e2) != BC_OK) {
                *term = BC_PHEV_T_PLANT;
                err->t_reached = (double)k * dt;
                return bc_fail(err, e2.status, "step %lld (t = %g s): %s", (long long)k, (double)k * dt, e2.msg);
            }
            *fallbacks += po.fallbacks;
            r[BC_PHEV_R_ICELL] = po.i_mean;
            r[BC_PHEV_R_VCELL] = po.v_eff;
            r[BC_PHEV_R_OCV] = po.ocv;
            r[BC_PHEV_R_FILM_GROWTH] = po.growth;
            r[BC_PHEV_R_FILM] = po.delta;
            r[BC_PHEV_R_LI_LOST] = po.li_lost;
            r[BC_PHEV_R_DELIVERED] = po.energy_J / dt * pl->n_cells;
            ir[BC_PHEV_I_LIMITED] = po.limited;
            soc = po.soc;
        }
        we = o->next[0];
        *nsteps = k + 1;
        *soc_end = soc;
        *we_end = we;
    }
    return BC_OK;
}
