/* The element test's integrator in C: the same algorithm as ElementTest.run (element_test.py),
 * step for step, on the compiled law gsh_uniform (material/uniform_kernel.py, linked into the
 * same library). Variable-step BDF2 started by backward Euler (the first step checked against
 * two halves), Newton with the exact Jacobian on z = (u6, rho, T_g, free rates), the step
 * shortened only where it leaves the law's domain, the local error from the predictor-corrector
 * difference. Python keeps the controls (a callback gives their values at a time), the scales
 * and the messages; this file only integrates.
 *
 * work (resumable between calls): t, dt, npast, attempts, steps, tp[3], zp[3][nz], failure code,
 * failure time and step. rows: one per accepted step, (t, z[nz], sigma[6]). Returns 0 (t_end reached),
 * 1 (rows full: call again), 2 (a step failed below dt_min: see the failure code, 1 = state
 * out of range at the start of a step, 2 = Newton did not converge), 3 (max_steps attempts). */
#include <float.h>
#include <math.h>
#include <string.h>

void gsh_uniform(const double *x, const double *p, double *out);

typedef void (*controls_fn)(double t, double *values);

enum { NX = 14, NOUT = 15, MAXZ = 14 };
enum { P_RHO_CP = 7, P_B0 = 8, P_A = 9 }; /* indices in uniform_kernel.PARAMETERS */

typedef struct {
    int nz, nf, free_[6], kind[6]; /* kind: 0 rate, 1 stress, 2 strain */
    const double *p;
    double t_end, rtol, dt_min, rho_lp, strain_scale, entropy_scale;
    const double *z_scale, *control_scale, *constant;
    controls_fn values;
    double t_values, v[6];                 /* the controls' values at t_values */
    double out[NOUT * (1 + NX)], x[NX];
    double r[MAXZ], K[MAXZ * MAXZ], rs[8]; /* residual, Newton matrix, residual scales */
    double sigma[6];                       /* total stress at the last state evaluated */
} Ctx;

static void controls_at(Ctx *c, double t) {
    if (c->values == NULL) {
        memcpy(c->v, c->constant, sizeof c->v);
    } else if (t != c->t_values) {
        c->values(t, c->v);
    }
    c->t_values = t;
}

static double s_g(const Ctx *c, const double *z) { /* b rho T_g [2b-5] */
    return c->p[P_B0] * pow(1.0 - z[6] / c->p[P_RHO_CP], c->p[P_A]) * z[6] * z[7];
}

static int column(const Ctx *c, int j) { return j < 8 ? j : 8 + c->free_[j - 8]; }

/* residual (a0 y + old - dt f(y)) rs and control conditions at z, with the Newton matrix;
 * 0 where the state leaves the law's domain (a non-finite residual) */
static int evaluate(Ctx *c, const double *z, const double *old, double a0, double dt, double t1,
                    double *norm) {
    const int nz = c->nz;
    controls_at(c, t1);
    for (int k = 0; k < 6; k++) c->x[8 + k] = c->kind[k] == 0 ? c->v[k] : 0.0;
    for (int j = 0; j < 8; j++) c->x[j] = z[j];
    for (int n = 0; n < c->nf; n++) c->x[8 + c->free_[n]] = z[8 + n];
    gsh_uniform(c->x, c->p, c->out);
    const double *J = c->out + NOUT;
    for (int i = 0; i < 8; i++) {
        const double y = i < 7 ? z[i] : c->out[14];
        c->r[i] = (a0 * y + old[i] - dt * c->out[i]) * c->rs[i];
        for (int j = 0; j < nz; j++) {
            const int xc = column(c, j);
            const double dy = i < 7 ? (double)(i == j) : J[14 * NX + xc];
            c->K[i * nz + j] = (a0 * dy - dt * J[i * NX + xc]) * c->rs[i];
        }
    }
    for (int n = 0; n < c->nf; n++) {
        const int k = c->free_[n], row = 8 + n;
        const double cs = c->control_scale[n], target = c->v[k];
        if (c->kind[k] == 1) {
            c->r[row] = (c->out[8 + k] - target) * cs;
            for (int j = 0; j < nz; j++) c->K[row * nz + j] = J[(8 + k) * NX + column(c, j)] * cs;
        } else {
            c->r[row] = (z[k] - target) * cs;
            for (int j = 0; j < nz; j++) c->K[row * nz + j] = (j == k) ? cs : 0.0;
        }
    }
    double m = 0.0;
    for (int i = 0; i < nz; i++) {
        const double a = fabs(c->r[i]);
        if (!(a <= DBL_MAX)) return 0;
        if (a > m) m = a;
    }
    for (int k = 0; k < 6; k++) c->sigma[k] = c->out[8 + k];
    *norm = m;
    return 1;
}

/* K dz = -r by Gaussian elimination with partial pivoting; 0 if K is singular */
static int solve(int n, double *K, const double *r, double *dz) {
    double b[MAXZ];
    for (int i = 0; i < n; i++) b[i] = -r[i];
    for (int col = 0; col < n; col++) {
        int piv = col;
        for (int i = col + 1; i < n; i++)
            if (fabs(K[i * n + col]) > fabs(K[piv * n + col])) piv = i;
        if (K[piv * n + col] == 0.0) return 0;
        if (piv != col) {
            for (int j = 0; j < n; j++) {
                const double t = K[col * n + j];
                K[col * n + j] = K[piv * n + j];
                K[piv * n + j] = t;
            }
            const double t = b[col];
            b[col] = b[piv];
            b[piv] = t;
        }
        for (int i = col + 1; i < n; i++) {
            const double f = K[i * n + col] / K[col * n + col];
            if (f == 0.0) continue;
            for (int j = col; j < n; j++) K[i * n + j] -= f * K[col * n + j];
            b[i] -= f * b[col];
        }
    }
    for (int i = n - 1; i >= 0; i--) {
        double s = b[i];
        for (int j = i + 1; j < n; j++) s -= K[i * n + j] * dz[j];
        dz[i] = s / K[i * n + i];
    }
    return 1;
}

static void clip(const Ctx *c, double *z) { /* T_g >= 0, rho below random close packing */
    if (z[7] < 0.0) z[7] = 0.0;
    const double lo = 0.5 * c->rho_lp, hi = c->p[P_RHO_CP] * (1 - 1e-12);
    z[6] = z[6] < lo ? lo : (z[6] > hi ? hi : z[6]);
}

/* Newton from the predictor z (overwritten by the solution); past: npast balanced states
 * weighted by a[1], a[2]. Returns 0, or the failure code (1 out of range, 2 no convergence). */
static int newton(Ctx *c, double *z, const double *const *past, int npast, const double *a,
                  double t1, double dt) {
    const int nz = c->nz;
    double old[8] = {0}, dz[MAXZ], zt[MAXZ], norm;
    for (int q = 0; q < npast; q++) {
        for (int i = 0; i < 7; i++) old[i] += a[1 + q] * past[q][i];
        old[7] += a[1 + q] * s_g(c, past[q]);
    }
    for (int i = 0; i < 6; i++) c->rs[i] = 1.0 / c->strain_scale;
    c->rs[6] = 1.0 / past[0][6];
    c->rs[7] = 1.0 / c->entropy_scale;
    if (!evaluate(c, z, old, a[0], dt, t1, &norm)) return 1;
    for (int it = 0; it < 40; it++) {
        if (norm < 1e-10) return 0; /* scaled residual: 1e-6 of the rtol-level step errors */
        if (!solve(nz, c->K, c->r, dz)) return 2;
        double step = 1.0;
        int ok = 0;
        for (int h = 0; h < 30 && !ok; h++) { /* the full step, shortened only outside the domain */
            for (int i = 0; i < nz; i++) zt[i] = z[i] + step * dz[i];
            clip(c, zt);
            ok = evaluate(c, zt, old, a[0], dt, t1, &norm);
            if (!ok) step /= 2;
        }
        if (!ok) return 2;
        memcpy(z, zt, nz * sizeof(double));
        double moved = 0.0;
        for (int i = 0; i < nz; i++) {
            const double m = fabs(step * dz[i]) / c->z_scale[i];
            if (m > moved) moved = m;
        }
        if (moved < 1e-12) return 0;
    }
    return 2;
}

static double scaled(const Ctx *c, const double *d, const double *z) {
    double su = c->z_scale[0], e = 0.0;
    for (int i = 0; i < 6; i++) su = fabs(z[i]) > su ? fabs(z[i]) : su;
    for (int i = 0; i < 8; i++) {
        const double s = i < 6 ? su : (fabs(z[i]) > c->z_scale[i] ? fabs(z[i]) : c->z_scale[i]);
        const double m = fabs(d[i]) / s;
        if (m > e) e = m;
    }
    return e;
}

int gsh_element_run(const int *info, const double *p, const double *cfg, controls_fn values,
                    double *work, double *rows, int *nrows) {
    Ctx c;
    memset(&c, 0, sizeof c);
    c.nf = info[0];
    c.nz = 8 + c.nf;
    for (int n = 0; n < c.nf; n++) c.free_[n] = info[1 + n];
    for (int k = 0; k < 6; k++) c.kind[k] = info[7 + k];
    const int max_rows = info[13], max_steps = info[14], nz = c.nz;
    c.p = p;
    c.t_end = cfg[0], c.rtol = cfg[1], c.dt_min = cfg[2], c.rho_lp = cfg[3];
    c.strain_scale = cfg[4], c.entropy_scale = cfg[5];
    c.z_scale = cfg + 6;
    c.control_scale = cfg + 6 + nz;
    c.constant = cfg + 6 + nz + c.nf;
    c.values = values;
    c.t_values = NAN;
    double *t = work, *dt = work + 1, *tp = work + 5, *zp = work + 8, *fail = work + 8 + 3 * nz;
    double z[MAXZ], full[MAXZ], half[MAXZ], pred[MAXZ], d[MAXZ];
    *nrows = 0;
    while (work[3] < max_steps) {
        if (*t >= c.t_end * (1 - 1e-12)) return 0;
        if (*dt > c.t_end - *t) *dt = c.t_end - *t;
        const double t1 = *t + *dt;
        const int npast = (int)work[2];
        double err;
        int order, failed;
        work[3] += 1;
        if (npast == 1) { /* no history: the whole step against two halves (backward Euler) */
            const double be[3] = {1.0, -1.0, 0.0};
            const double *p0[1] = {zp};
            memcpy(full, zp, nz * sizeof(double));
            memcpy(half, zp, nz * sizeof(double));
            failed = newton(&c, full, p0, 1, be, t1, *dt);
            if (!failed) failed = newton(&c, half, p0, 1, be, *t + *dt / 2, *dt / 2);
            const double *ph[1] = {half};
            memcpy(z, half, nz * sizeof(double));
            if (!failed) failed = newton(&c, z, ph, 1, be, t1, *dt / 2);
            for (int i = 0; i < nz; i++) d[i] = z[i] - full[i];
            err = failed ? 0.0 : scaled(&c, d, z);
            order = 1;
        } else { /* BDF2 from the quadratic predictor through the last three states */
            for (int i = 0; i < nz; i++) pred[i] = 0.0;
            for (int q = 0; q < 3; q++) {
                double l = 1.0;
                for (int s = 0; s < 3; s++)
                    if (s != q) l *= (t1 - tp[s]) / (tp[q] - tp[s]);
                for (int i = 0; i < nz; i++) pred[i] += l * zp[q * nz + i];
            }
            const double w = *dt / (tp[0] - tp[1]);
            const double a[3] = {(1 + 2 * w) / (1 + w), -(1 + w), w * w / (1 + w)};
            const double *pp[2] = {zp, zp + nz};
            memcpy(z, pred, nz * sizeof(double));
            failed = newton(&c, z, pp, 2, a, t1, *dt);
            for (int i = 0; i < nz; i++) d[i] = z[i] - pred[i];
            err = failed ? 0.0 : 2.0 / 11.0 * scaled(&c, d, z);
            order = 2;
        }
        if (failed) { /* a failed step is retried smaller */
            fail[0] = failed;
            fail[1] = t1;
            fail[2] = *dt;
            *dt /= 4;
            if (*dt < c.dt_min * c.t_end) return 2;
            continue;
        }
        if (err <= c.rtol) {
            if (npast == 1) { /* the first step was taken as two halves */
                memcpy(zp + nz, half, nz * sizeof(double));
                tp[1] = *t + *dt / 2;
                memcpy(zp + 2 * nz, zp, nz * sizeof(double));
                tp[2] = tp[0];
            } else {
                memmove(zp + nz, zp, 2 * nz * sizeof(double));
                tp[2] = tp[1], tp[1] = tp[0];
            }
            *t += *dt;
            tp[0] = *t;
            memcpy(zp, z, nz * sizeof(double));
            work[2] = 3;
            work[4] += 1;
            double *row = rows + (*nrows) * (1 + nz + 6);
            row[0] = *t;
            memcpy(row + 1, z, nz * sizeof(double));
            memcpy(row + 1 + nz, c.sigma, 6 * sizeof(double));
            *nrows += 1;
        }
        double g = 0.9 * pow(c.rtol / (err > 1e-300 ? err : 1e-300), 1.0 / (order + 1));
        *dt *= g > 2.0 ? 2.0 : (g < 0.2 ? 0.2 : g);
        if (*nrows == max_rows) return 1;
    }
    return 3;
}
