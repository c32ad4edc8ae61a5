/*
 * bc_table.h -- 1-D and 2-D tables on uniform grids, linear/bilinear, clamped to the grid.
 *
 * Node i of an axis sits at x0 + i dx; the structs keep 1/dx.  A coordinate is clamped to [x0, x0 + (n-1) dx]
 * before the lookup (maps hold their values at the edges).  The NumPy twins
 * (battctl.vehicle.maps.Table1D / Table2D) use the same arithmetic.
 */
#ifndef BC_TABLE_H
#define BC_TABLE_H

#include <math.h>
#include <stdint.h>

typedef struct {
    double x0, inv_dx;   /* inverse step: the lookup multiplies (as the NumPy twin does) */
    int64_t n;
    const double *v;
} bc_tab1;

typedef struct {
    double x0, inv_dx, y0, inv_dy;
    int64_t nx, ny;
    const double *v;   /* (nx, ny) row-major */
} bc_tab2;

static inline void bc_tab_cell(double x, double x0, double inv_dx, int64_t n, int64_t *i, double *t)
{
    double u = (x - x0) * inv_dx;
    if (!(u >= 0.0)) u = 0.0;   /* NaN too: callers validate their inputs, the cast below must stay defined */
    if (u > (double)(n - 1)) u = (double)(n - 1);
    int64_t k = (int64_t)u;   /* u >= 0 after the clamp: truncation is floor (and needs no libm call) */
    if (k > n - 2) k = n - 2;
    *i = k;
    *t = u - (double)k;
}

static inline double bc_tab1_eval(const bc_tab1 *tb, double x)
{
    int64_t i;
    double t;
    bc_tab_cell(x, tb->x0, tb->inv_dx, tb->n, &i, &t);
    return tb->v[i] * (1.0 - t) + tb->v[i + 1] * t;
}

static inline double bc_tab2_eval(const bc_tab2 *tb, double x, double y)
{
    int64_t i, j;
    double tu, tw;
    bc_tab_cell(x, tb->x0, tb->inv_dx, tb->nx, &i, &tu);
    bc_tab_cell(y, tb->y0, tb->inv_dy, tb->ny, &j, &tw);
    const double *r0 = tb->v + i * tb->ny + j;
    const double *r1 = r0 + tb->ny;
    return (r0[0] * (1.0 - tw) + r0[1] * tw) * (1.0 - tu) + (r1[0] * (1.0 - tw) + r1[1] * tw) * tu;
}

#endif /* BC_TABLE_H */
