/*
 * py/phev.c -- the PHEV stage cost, controller and closed loop (phev/) for battctl.phev:
 *
 *   phev_stage_cost(kind, health, params, film | None, soc, soc_next, fuel_g, voc, icell) -> g (n,)
 *       params: PHEV_COST_PARAMS in that order; film: (soc axis, current axis, rate table) or None
 *   phev_controller(model, feas | None, problem, grid_a, policy, J, controls, kind, health, params,
 *                   film | None, reject, mode, candidates) -> capsule
 *       model: a powersplit_model capsule, problem an sdp_problem capsule (both kept alive);
 *       policy int32 (S,), J float (S,), controls (nu, 2)
 *   phev_choose(ctrl, x) -> (id, T_e, T_MG1, source, candidates, g, q)
 *   phev_explain(ctrl, x, ids) -> (ok uint8, g, expected cost-to-go)
 *   phev_run(ctrl, speed, soc0, omega_e0, plant, sim | None, n_cells, q_window_As, v_min, v_max)
 *       -> (rec (n, len(PHEV_RECORD)), irec (n, len(PHEV_IRECORD)), term, soc_end, omega_e_end, ida_fallbacks)
 *       A run that stops early raises ValueError (no admissible control) or SolverError (the DFN plant)
 *       whose `partial` attribute (ValueError: `.partial` too) is (rec, irec, term) of the steps done.
 *
 *   phev_evaluate(ctrl, offsets int64 (n+1,), speeds, soc0 (n,), cs_threshold, plant, model | None,
 *                 (rtol, atol, linsol, jacobian, integrator, fallback, max_steps) | None, n_cells, q_window_As,
 *                 v_min, v_max, nthreads) -> metrics (n, len(PHEV_METRICS)): many cycles in threads
 *
 * Name tuples: PHEV_METRICS, PHEV_KINDS, PHEV_HEALTHS, PHEV_COST_PARAMS, PHEV_MODES, PHEV_CANDIDATES, PHEV_SOURCES,
 * PHEV_PLANTS, PHEV_TERMS, PHEV_RECORD, PHEV_IRECORD.
 */
#include "py/dfn.h"
#include "py/handles.h"

#include <math.h>
#include <string.h>

#include "phev/evaluate.h"

#define CTRL_CAPSULE "battctl._core.phev_controller"

/* A film map argument: None, or (soc axis, current axis, table (nsoc, ncur)) -> an interpolator. */
typedef struct {
    PyArrayObject *ax[2], *tab;
    bc_interp it;
    int has;
} film_arg;

static void film_release(film_arg *f)
{
    Py_CLEAR(f->ax[0]);
    Py_CLEAR(f->ax[1]);
    Py_CLEAR(f->tab);
    f->has = 0;
}

static int film_parse(PyObject *module, PyObject *obj, int mode, film_arg *f)
{
    memset(f, 0, sizeof *f);
    if (obj == Py_None) return 0;
    PyObject *a0, *a1, *tb;
    if (!PyTuple_Check(obj)) {
        PyErr_Format(PyExc_TypeError, "film: expected (soc, current, rate table) or None, got %s", Py_TYPE(obj)->tp_name);
        return -1;
    }
    if (!PyArg_ParseTuple(obj, "OOO;film: expected (soc, current, rate table)", &a0, &a1, &tb)) return -1;
    f->ax[0] = bc_f64_array(a0, "film soc axis", 1, 1);
    f->ax[1] = bc_f64_array(a1, "film current axis", 1, 1);
    f->tab = bc_f64_array(tb, "film table", 2, 2);
    if (f->ax[0] == NULL || f->ax[1] == NULL || f->tab == NULL) goto fail;
    const int64_t shape[2] = { PyArray_DIM(f->ax[0], 0), PyArray_DIM(f->ax[1], 0) };
    if (PyArray_DIM(f->tab, 0) != shape[0] || PyArray_DIM(f->tab, 1) != shape[1]) {
        PyErr_SetString(PyExc_ValueError, "film: the table's shape does not match its axes");
        goto fail;
    }
    const double *g[2] = { (const double *)PyArray_DATA(f->ax[0]), (const double *)PyArray_DATA(f->ax[1]) };
    bc_err err;
    bc_err_clear(&err);
    if (bc_interp_init(&f->it, 2, shape, g, (const double *)PyArray_DATA(f->tab), 1, mode, &err) != BC_OK) {
        bc_raise(module, &err, NULL);
        goto fail;
    }
    f->has = 1;
    return 0;
fail:
    film_release(f);
    return -1;
}

/* The cost from (kind, health, params, film); -1 with an exception. */
static int cost_parse(PyObject *module, bc_code *kind, bc_code *health, bc_arr *par, const film_arg *film, bc_phev_cost *c)
{
    if (bc_arr_size_is(par, BC_PHEV_NCOSTPARAM) < 0) return -1;
    c->kind = (int)kind->value;
    c->health = (int)health->value;
    memcpy(&c->p, bc_arr_f64(par), sizeof c->p);
    c->film = film->has ? &film->it : NULL;
    bc_err err;
    bc_err_clear(&err);
    if (bc_phev_cost_check(c, &err) != BC_OK) {
        bc_raise(module, &err, NULL);
        return -1;
    }
    return 0;
}

static PyObject *py_stage_cost(PyObject *module, PyObject *args)
{
    bc_code kind = BC_CODE("kind", 0, BC_PHEV_NKIND - 1), health = BC_CODE("health", 0, BC_PHEV_NHEALTH - 1);
    bc_arr par = BC_ARR("params", NPY_FLOAT64, 1, 1);
    bc_arr in[5] = { BC_ARR("soc", NPY_FLOAT64, 1, 1), BC_ARR("soc_next", NPY_FLOAT64, 1, 1),
                     BC_ARR("fuel_g", NPY_FLOAT64, 1, 1), BC_ARR("voc", NPY_FLOAT64, 1, 1),
                     BC_ARR("icell", NPY_FLOAT64, 1, 1) };
    PyObject *film_o;
    if (!bc_parse(args, "O&O&O&OO&O&O&O&O&", "phev_stage_cost",
                  "kind, health, params, film, soc, soc_next, fuel_g, voc, icell", bc_conv_code, &kind,
                  bc_conv_code, &health, bc_conv_array, &par, &film_o, bc_conv_array, &in[0], bc_conv_array, &in[1],
                  bc_conv_array, &in[2], bc_conv_array, &in[3], bc_conv_array, &in[4]))
        return NULL;
    PyObject *result = NULL;
    film_arg film;
    bc_phev_cost c;
    if (film_parse(module, film_o, BC_INTERP_NAN, &film) < 0) goto done;
    if (cost_parse(module, &kind, &health, &par, &film, &c) < 0) goto done;
    const npy_intp n = bc_arr_dim(&in[0], 0);
    for (int k = 1; k < 5; ++k)
        if (bc_arr_size_is(&in[k], n) < 0) goto done;
    PyArrayObject *g = (PyArrayObject *)PyArray_SimpleNew(1, &n, NPY_FLOAT64);
    if (g == NULL) goto done;
    const double *s = bc_arr_f64(&in[0]), *s1 = bc_arr_f64(&in[1]), *fu = bc_arr_f64(&in[2]), *vo = bc_arr_f64(&in[3]),
                 *ic = bc_arr_f64(&in[4]);
    double *out = (double *)PyArray_DATA(g);
    Py_BEGIN_ALLOW_THREADS
    for (npy_intp k = 0; k < n; ++k) out[k] = bc_phev_stage_cost(&c, s[k], s1[k], fu[k], vo[k], ic[k]);
    Py_END_ALLOW_THREADS
    result = (PyObject *)g;
done:
    film_release(&film);
    bc_arr_release(&par);
    for (int k = 0; k < 5; ++k) bc_arr_release(&in[k]);
    return result;
}

/* The controller of a capsule and everything it borrows. */
typedef struct {
    bc_phev_ctrl c;
    int ready;
    PyObject *model_cap, *problem_cap;
    PyArrayObject *ftab, *grid_a, *policy, *u;
    film_arg film;
} ctrl_handle;

static void ctrl_free(void *p)
{
    ctrl_handle *h = (ctrl_handle *)p;
    if (h == NULL) return;
    if (h->ready) bc_phev_ctrl_free(&h->c);
    Py_XDECREF(h->model_cap);
    Py_XDECREF(h->problem_cap);
    Py_XDECREF(h->ftab);
    Py_XDECREF(h->grid_a);
    Py_XDECREF(h->policy);
    Py_XDECREF(h->u);
    film_release(&h->film);
    PyMem_Free(h);
}

static PyObject *py_controller(PyObject *module, PyObject *args)
{
    PyObject *model_o, *feas_o, *prob_o, *ga_o, *pol_o, *film_o;
    bc_arr J = BC_ARR("J", NPY_FLOAT64, 1, 1), par = BC_ARR("params", NPY_FLOAT64, 1, 1);
    bc_arr uo = BC_ARR("controls", NPY_FLOAT64, 2, 2);
    bc_code kind = BC_CODE("kind", 0, BC_PHEV_NKIND - 1), health = BC_CODE("health", 0, BC_PHEV_NHEALTH - 1);
    bc_code mode = BC_CODE("mode", 0, BC_PHEV_NMODE - 1), cand = BC_CODE("candidates", 0, BC_PHEV_NCAND - 1);
    unsigned int reject;
    if (!bc_parse(args, "OOOOOO&O&O&O&O&OIO&O&", "phev_controller",
                  "model, feas, problem, grid_a, policy, J, controls, kind, health, params, film, reject, mode, candidates",
                  &model_o, &feas_o, &prob_o, &ga_o, &pol_o, bc_conv_array, &J, bc_conv_array, &uo, bc_conv_code,
                  &kind, bc_conv_code, &health, bc_conv_array, &par, &film_o, &reject, bc_conv_code, &mode,
                  bc_conv_code, &cand))
        return NULL;
    ctrl_handle *h = (ctrl_handle *)PyMem_Calloc(1, sizeof *h);
    if (h == NULL) {
        PyErr_NoMemory();
        goto fail;
    }
    const bc_ps_model *ps = bc_ps_model_of(model_o, "model");
    const bc_sdp_problem *pb = bc_sdp_problem_of(prob_o, "problem");
    if (ps == NULL || pb == NULL) goto fail;
    h->model_cap = model_o;
    h->problem_cap = prob_o;
    Py_INCREF(model_o);
    Py_INCREF(prob_o);
    bc_ps_feas feas;
    const int has_feas = bc_parse_feas(feas_o, &feas, &h->ftab);
    if (has_feas < 0) goto fail;
    h->grid_a = bc_f64_array(ga_o, "grid_a", 1, 1);
    h->policy = bc_typed_array(pol_o, "policy", NPY_INT32, 1, 1);
    if (h->grid_a == NULL || h->policy == NULL) goto fail;
    const npy_intp S = (npy_intp)bc_sdp_nstates(pb);
    if (PyArray_DIM(h->grid_a, 0) != pb->na || PyArray_DIM(h->policy, 0) != S || bc_arr_size_is(&J, S) < 0) {
        if (!PyErr_Occurred())
            PyErr_Format(PyExc_ValueError, "grid_a, policy: expected %lld acceleration nodes and %lld states",
                         (long long)pb->na, (long long)S);
        goto fail;
    }
    if (bc_arr_dim(&uo, 1) != 2) {
        PyErr_SetString(PyExc_ValueError, "controls: expected shape (nu, 2)");
        goto fail;
    }
    h->u = uo.a;
    Py_INCREF(h->u);
    if (film_parse(module, film_o, BC_INTERP_CLAMP, &h->film) < 0) goto fail;
    bc_phev_cost cost;
    if (cost_parse(module, &kind, &health, &par, &h->film, &cost) < 0) goto fail;
    {
        const double *g = (const double *)PyArray_DATA(h->grid_a);
        const npy_intp n = PyArray_DIM(h->grid_a, 0);
        int ok = n >= 2;
        for (npy_intp k = 0; ok && k < n; ++k) ok = isfinite(g[k]) && (k == 0 || g[k] > g[k - 1]);
        if (!ok) {
            PyErr_SetString(PyExc_ValueError, "grid_a: at least 2 finite, strictly increasing accelerations");
            goto fail;
        }
    }
    bc_err err;
    bc_err_clear(&err);
    int st;
    const int32_t *pol = (const int32_t *)PyArray_DATA(h->policy);
    const double *ga = (const double *)PyArray_DATA(h->grid_a), *Jv = bc_arr_f64(&J), *u = bc_arr_f64(&uo);
    const npy_intp nu = bc_arr_dim(&uo, 0);
    Py_BEGIN_ALLOW_THREADS
    st = bc_phev_ctrl_init(&h->c, ps, has_feas ? &feas : NULL, pb, ga, pol, Jv, u, nu, &cost, (uint32_t)reject,
                           (int)mode.value, (int)cand.value, &err);
    Py_END_ALLOW_THREADS
    if (st != BC_OK) {
        bc_raise(module, &err, NULL);
        goto fail;
    }
    h->ready = 1;
    bc_arr_release(&J);
    bc_arr_release(&par);
    bc_arr_release(&uo);
    return bc_handle_new(h, CTRL_CAPSULE, ctrl_free);
fail:
    ctrl_free(h);
    bc_arr_release(&J);
    bc_arr_release(&par);
    bc_arr_release(&uo);
    return NULL;
}

#define CTRL_HOLD BC_HOLD(CTRL_CAPSULE, "controller", 0)
#define CTRL(x) (&((ctrl_handle *)(x).h->ptr)->c)

static int state_arg(bc_arr *x)
{
    if (bc_arr_size_is(x, 4) < 0) return -1;
    return bc_arr_finite(x);
}

static PyObject *py_choose(PyObject *module, PyObject *args)
{
    bc_hold h = CTRL_HOLD;
    bc_arr x = BC_ARR("x", NPY_FLOAT64, 1, 1);
    if (!bc_parse(args, "O&O&", "phev_choose", "ctrl, x", bc_conv_hold, &h, bc_conv_array, &x)) return NULL;
    PyObject *result = NULL;
    if (state_arg(&x) < 0) goto done;
    const bc_phev_ctrl *c = CTRL(h);
    bc_phev_work w;
    bc_err err;
    bc_err_clear(&err);
    if (bc_phev_work_init(&w, c, &err) != BC_OK) {
        bc_raise(module, &err, NULL);
        goto done;
    }
    bc_phev_choice ch;
    int st;
    Py_BEGIN_ALLOW_THREADS
    st = bc_phev_choose(c, &w, bc_arr_f64(&x), &ch, &err);
    Py_END_ALLOW_THREADS
    bc_phev_work_free(&w);
    if (st != BC_OK) bc_raise(module, &err, NULL);
    else result = Py_BuildValue("iddiidd", ch.id, ch.u[0], ch.u[1], ch.source, ch.ncand, ch.g, ch.q);
done:
    bc_hold_release(&h);
    bc_arr_release(&x);
    return result;
}

static PyObject *py_explain(PyObject *module, PyObject *args)
{
    bc_hold h = CTRL_HOLD;
    bc_arr x = BC_ARR("x", NPY_FLOAT64, 1, 1), ids = BC_ARR("ids", NPY_INT32, 1, 1);
    if (!bc_parse(args, "O&O&O&", "phev_explain", "ctrl, x, ids", bc_conv_hold, &h, bc_conv_array, &x,
                  bc_conv_array, &ids)) return NULL;
    PyObject *result = NULL;
    PyArrayObject *ok = NULL, *g = NULL, *ej = NULL;
    if (state_arg(&x) < 0) goto done;
    npy_intp n = bc_arr_dim(&ids, 0);
    ok = (PyArrayObject *)PyArray_SimpleNew(1, &n, NPY_UINT8);
    g = (PyArrayObject *)PyArray_SimpleNew(1, &n, NPY_FLOAT64);
    ej = (PyArrayObject *)PyArray_SimpleNew(1, &n, NPY_FLOAT64);
    if (ok == NULL || g == NULL || ej == NULL) goto done;
    bc_err err;
    bc_err_clear(&err);
    int st;
    Py_BEGIN_ALLOW_THREADS
    st = bc_phev_explain(CTRL(h), bc_arr_f64(&x), n, (const int32_t *)PyArray_DATA(ids.a), (double *)PyArray_DATA(g),
                         (double *)PyArray_DATA(ej), (uint8_t *)PyArray_DATA(ok), &err);
    Py_END_ALLOW_THREADS
    if (st != BC_OK) bc_raise(module, &err, NULL);
    else result = Py_BuildValue("OOO", ok, g, ej);
done:
    Py_XDECREF(ok);
    Py_XDECREF(g);
    Py_XDECREF(ej);
    bc_hold_release(&h);
    bc_arr_release(&x);
    bc_arr_release(&ids);
    return result;
}

static PyObject *py_run(PyObject *module, PyObject *args)
{
    bc_hold h = CTRL_HOLD, sim = BC_HOLD(SIM_CAPSULE, "sim", 1);
    bc_arr sp = BC_ARR("speed", NPY_FLOAT64, 1, 1);
    bc_code plant = BC_CODE("plant", 0, BC_PHEV_NPLANT - 1);
    bc_real soc0 = BC_REAL("soc0"), we0 = BC_REAL("omega_e0");
    PyObject *sim_o;
    bc_phev_plant pl;
    memset(&pl, 0, sizeof pl);
    if (!bc_parse(args, "O&O&O&O&O&Odddd", "phev_run",
                  "ctrl, speed, soc0, omega_e0, plant, sim, n_cells, q_window_As, v_min, v_max", bc_conv_hold, &h,
                  bc_conv_array, &sp, bc_conv_finite, &soc0, bc_conv_finite, &we0, bc_conv_code, &plant, &sim_o,
                  &pl.n_cells, &pl.q_window_As, &pl.v_min, &pl.v_max))
        return NULL;
    PyObject *result = NULL;
    PyArrayObject *rec = NULL, *irec = NULL;
    pl.kind = (int)plant.value;
    if (pl.kind == BC_PHEV_P_DFN) {
        if (!bc_conv_hold(sim_o, &sim)) goto done;
        pl.sim = (bc_dfn_sim *)sim.h->ptr;
    }
    const npy_intp N = bc_arr_dim(&sp, 0);
    if (!(soc0.value >= 0.0 && soc0.value <= 1.0) || !(we0.value >= 0.0)) {
        bc_errorf(PyExc_ValueError, "soc0, omega_e0: need 0 <= soc0 <= 1 and omega_e0 >= 0 (got %g, %g rad/s)",
                  soc0.value, we0.value);
        goto done;
    }
    int neg = 0;
    for (npy_intp k = 0; k < N; ++k) neg |= bc_arr_f64(&sp)[k] < 0.0;
    if (N < 2 || bc_arr_finite(&sp) < 0 || neg) {
        if (!PyErr_Occurred())
            PyErr_SetString(PyExc_ValueError, neg ? "speed: must be >= 0" : "speed: expected at least 2 samples");
        goto done;
    }
    npy_intp dr[2] = { N - 1, BC_PHEV_NREC }, di[2] = { N - 1, BC_PHEV_NIREC };
    rec = (PyArrayObject *)PyArray_ZEROS(2, dr, NPY_FLOAT64, 0);
    irec = (PyArrayObject *)PyArray_ZEROS(2, di, NPY_INT32, 0);
    if (rec == NULL || irec == NULL) goto done;
    const bc_phev_ctrl *c = CTRL(h);
    bc_phev_work w;
    bc_err err;
    bc_err_clear(&err);
    if (bc_phev_work_init(&w, c, &err) != BC_OK) {
        bc_raise(module, &err, NULL);
        goto done;
    }
    int64_t nsteps = 0;
    int term = 0, st;
    double soc_end = soc0.value, we_end = we0.value;
    long fallbacks = 0;
    bc_cancel cancel;
    bc_cancel_arm(&cancel);
    Py_BEGIN_ALLOW_THREADS
    st = bc_phev_run(c, &w, &pl, N - 1, bc_arr_f64(&sp), soc0.value, we0.value, (double *)PyArray_DATA(rec),
                     (int32_t *)PyArray_DATA(irec), &nsteps, &term, &soc_end, &we_end, &fallbacks, &cancel, &err);
    Py_END_ALLOW_THREADS
    bc_phev_work_free(&w);
    if (st != BC_OK) {
        PyObject *r2 = (PyObject *)rec, *i2 = (PyObject *)irec;
        Py_INCREF(r2);
        Py_INCREF(i2);
        PyObject *partial = NULL;
        if (r2 && i2) {
            PyObject *rs = PySequence_GetSlice(r2, 0, (Py_ssize_t)nsteps), *is = PySequence_GetSlice(i2, 0, (Py_ssize_t)nsteps);
            if (rs && is) partial = Py_BuildValue("(NNi)", rs, is, term);
            else {
                Py_XDECREF(rs);
                Py_XDECREF(is);
            }
        }
        Py_XDECREF(r2);
        Py_XDECREF(i2);
        if (partial != NULL) {
            if (st == BC_ESOLVER) {
                bc_raise(module, &err, partial);
            } else {
                bc_raise(module, &err, NULL);
                PyObject *et, *ev, *tb;
                PyErr_Fetch(&et, &ev, &tb);
                PyErr_NormalizeException(&et, &ev, &tb);
                if (ev != NULL) PyObject_SetAttrString(ev, "partial", partial);
                PyErr_Restore(et, ev, tb);
            }
            Py_DECREF(partial);
        }
        goto done;
    }
    result = Py_BuildValue("OOiddl", rec, irec, term, soc_end, we_end, fallbacks);
done:
    Py_XDECREF(rec);
    Py_XDECREF(irec);
    bc_hold_release(&sim);
    bc_hold_release(&h);
    bc_arr_release(&sp);
    return result;
}

static PyObject *py_evaluate(PyObject *module, PyObject *args)
{
    bc_hold h = CTRL_HOLD;
    bc_arr off = BC_ARR("offsets", NPY_INT64, 1, 1), sp = BC_ARR("speeds", NPY_FLOAT64, 1, 1),
           s0 = BC_ARR("soc0", NPY_FLOAT64, 1, 1);
    bc_code plant = BC_CODE("plant", 0, BC_PHEV_NPLANT - 1);
    PyObject *model_o, *opts_o;
    double cs;
    int nthreads;
    bc_phev_plant_spec ps;
    memset(&ps, 0, sizeof ps);
    if (!bc_parse(args, "O&O&O&O&dO&OOddddi", "phev_evaluate",
                  "ctrl, offsets, speeds, soc0, cs_threshold, plant, model, opts, n_cells, q_window_As, v_min, v_max, nthreads",
                  bc_conv_hold, &h, bc_conv_array, &off, bc_conv_array, &sp, bc_conv_array, &s0, &cs, bc_conv_code,
                  &plant, &model_o, &opts_o, &ps.n_cells, &ps.q_window_As, &ps.v_min, &ps.v_max, &nthreads))
        return NULL;
    PyObject *result = NULL;
    PyArrayObject *met = NULL;
    ps.kind = (int)plant.value;
    const npy_intp n = bc_arr_dim(&off, 0) - 1;
    if (n < 0 || bc_arr_size_is(&s0, n) < 0 || bc_arr_finite(&sp) < 0) {
        if (!PyErr_Occurred()) PyErr_SetString(PyExc_ValueError, "offsets: expected n + 1 entries");
        goto done;
    }
    const int64_t *o = (const int64_t *)PyArray_DATA(off.a);
    const npy_intp ns = bc_arr_dim(&sp, 0);
    for (npy_intp i = 0; i < n; ++i)
        if (o[i] < 0 || o[i + 1] <= o[i] || o[i + 1] > ns) {
            PyErr_Format(PyExc_ValueError, "offsets: cycle %zd is empty or outside the speeds", (Py_ssize_t)i);
            goto done;
        }
    if (n > 0 && o[0] != 0) {
        PyErr_SetString(PyExc_ValueError, "offsets: must start at 0");
        goto done;
    }
    if (ps.kind == BC_PHEV_P_DFN) {
        if (!bc_conv_dfn_model(model_o, &ps.model)) goto done;
        bc_code ls = BC_CODE("linear_solver", 0, BC_DFN_NLINSOL - 1), jac = BC_CODE("jacobian", 0, BC_DFN_NJAC - 1);
        bc_code integ = BC_CODE("integrator", 0, BC_DFN_NINT - 1), fb = BC_CODE("fallback", 0, BC_DFN_NFALLBACK - 1);
        bc_code maxst = BC_CODE("max_steps", 0, 1000000000L);
        if (!PyTuple_Check(opts_o) ||
            !PyArg_ParseTuple(opts_o, "ddO&O&O&O&O&;opts: expected (rtol, atol, linsol, jacobian, integrator, fallback, "
                              "max_steps)", &ps.opts.rtol, &ps.opts.atol, bc_conv_code, &ls, bc_conv_code, &jac,
                              bc_conv_code, &integ, bc_conv_code, &fb, bc_conv_code, &maxst)) {
            if (!PyErr_Occurred()) PyErr_SetString(PyExc_TypeError, "opts: expected a tuple");
            goto done;
        }
        ps.opts.linsol = (int)ls.value;
        ps.opts.jacobian = (int)jac.value;
        ps.opts.integrator = (int)integ.value;
        ps.opts.fallback = (int)fb.value;
        ps.opts.max_steps = maxst.value;
    }
    npy_intp dims[2] = { n, BC_PHEV_NMET };
    met = (PyArrayObject *)PyArray_ZEROS(2, dims, NPY_FLOAT64, 0);
    if (met == NULL) goto done;
    bc_err err;
    bc_err_clear(&err);
    int st;
    bc_cancel cancel;
    bc_cancel_arm(&cancel);
    Py_BEGIN_ALLOW_THREADS
    st = bc_phev_evaluate(CTRL(h), &ps, n, o, bc_arr_f64(&sp), bc_arr_f64(&s0), cs, (double *)PyArray_DATA(met),
                          nthreads, &cancel, &err);
    Py_END_ALLOW_THREADS
    if (st != BC_OK) bc_raise(module, &err, st == BC_EINTR ? (PyObject *)met : NULL);   /* NaN rows: not run */
    else result = (PyObject *)met, met = NULL;
done:
    Py_XDECREF(met);
    bc_hold_release(&h);
    bc_arr_release(&off);
    bc_arr_release(&sp);
    bc_arr_release(&s0);
    return result;
}

PyMethodDef bc_phev_methods[] = {
    { "phev_stage_cost", py_stage_cost, METH_VARARGS, "Stage costs of PHEV pairs (eqs. 3.6-3.9, 3.22)." },
    { "phev_controller", py_controller, METH_VARARGS, "The closed loop's controller from a solved SDP (capsule)." },
    { "phev_choose", py_choose, METH_VARARGS, "The controller's choice at one state." },
    { "phev_explain", py_explain, METH_VARARGS, "Stage cost, expected cost-to-go, admissibility of controls at a state." },
    { "phev_run", py_run, METH_VARARGS, "Drive a speed trace in closed loop (ECM or DFN plant)." },
    { "phev_evaluate", py_evaluate, METH_VARARGS, "Many cycles in closed loop, in threads: per-cycle totals." },
    { NULL, NULL, 0, NULL },
};

int bc_phev_add_names(PyObject *module)
{
    if (bc_add_names(module, "PHEV_METRICS", bc_phev_metric_names, BC_PHEV_NMET) < 0) return -1;
    if (bc_add_names(module, "PHEV_KINDS", bc_phev_kind_names, BC_PHEV_NKIND) < 0) return -1;
    if (bc_add_names(module, "PHEV_HEALTHS", bc_phev_health_names, BC_PHEV_NHEALTH) < 0) return -1;
    if (bc_add_names(module, "PHEV_COST_PARAMS", bc_phev_cost_param_names, BC_PHEV_NCOSTPARAM) < 0) return -1;
    if (bc_add_names(module, "PHEV_MODES", bc_phev_mode_names, BC_PHEV_NMODE) < 0) return -1;
    if (bc_add_names(module, "PHEV_CANDIDATES", bc_phev_candidate_names, BC_PHEV_NCAND) < 0) return -1;
    if (bc_add_names(module, "PHEV_SOURCES", bc_phev_source_names, BC_PHEV_NSOURCE) < 0) return -1;
    if (bc_add_names(module, "PHEV_PLANTS", bc_phev_plant_names, BC_PHEV_NPLANT) < 0) return -1;
    if (bc_add_names(module, "PHEV_TERMS", bc_phev_term_names, BC_PHEV_NTERM) < 0) return -1;
    if (bc_add_names(module, "PHEV_RECORD", bc_phev_rec_names, BC_PHEV_NREC) < 0) return -1;
    return bc_add_names(module, "PHEV_IRECORD", bc_phev_irec_names, BC_PHEV_NIREC);
}
