/* The colony's compiled iteration loop (planner/colony/colony.py, Colony._iterate and its phases).
 *
 * It runs whole iterations of the layered-graph colony: construct (every ant's walk by the
 * roulette table), evaluate, local search (ours), pheromone (formulas 14-15 with the MMAS
 * limits, or 6-7 for classic), stagnation (measure, restart). It does exactly the float
 * operations of the numpy reference in aco.py, in the same order (sequential and numpy-style
 * pairwise sums, the same searchsorted semantics, first minimum / maximum), so a run is the
 * same with either; tests/test_kernel.py compares them. Compile without FMA contraction.
 *
 * No numpy headers: arrays arrive as writable buffers (Py_buffer) of float64 / int64.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

typedef int64_t i64;

/* numpy's bitgen_t (numpy/random/bitgen.h): the generator's C interface, so the draws are
   Generator.random()'s stream, double by double */
typedef struct {
    void *state;
    uint64_t (*next_uint64)(void *st);
    uint32_t (*next_uint32)(void *st);
    double (*next_double)(void *st);
    uint64_t (*next_raw)(void *st);
} bitgen_t;

/* numpy's pairwise summation of a contiguous float64 run (add.reduce on one axis) */
static double pairwise(const double *a, i64 n)
{
    if (n < 8) {
        double res = 0.0;
        for (i64 i = 0; i < n; i++) res += a[i];
        return res;
    }
    if (n <= 128) {
        double r[8];
        i64 i;
        for (int j = 0; j < 8; j++) r[j] = a[j];
        for (i = 8; i < n - (n % 8); i += 8)
            for (int j = 0; j < 8; j++) r[j] += a[i + j];
        double res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        for (; i < n; i++) res += a[i];
        return res;
    }
    i64 n2 = n / 2;
    n2 -= n2 % 8;
    return pairwise(a, n2) + pairwise(a + n2, n - n2);
}

/* first index i in sorted t[0..size) with t[i] >= q (numpy searchsorted, side left) */
static i64 search_left(const double *t, i64 size, double q)
{
    i64 lo = 0, hi = size;
    while (lo < hi) {
        i64 mid = lo + ((hi - lo) >> 1);
        if (t[mid] < q) lo = mid + 1;
        else hi = mid;
    }
    return lo;
}

typedef struct {
    /* shapes */
    i64 n, G, m;
    /* arrays */
    double *tau;      /* (n+1) G G */
    const double *H;  /* n G x G */
    double *W;        /* n G x G */
    double *table;    /* 2 n G x G */
    const double *D;  /* (n+1) G G */
    double *draws;    /* (nd, n, m): this iteration's uniforms */
    i64 *stamp;       /* n G: the iteration whose weights row r holds */
    i64 it;           /* the iteration being built */
    int greedy;       /* greedy rows wanted this iteration */
    double alpha;
    uint64_t pow_key[256];  /* tau^alpha of recent tau values (most sit at the MMAS floor) */
    double pow_val[256];
    i64 *E;           /* (n+1, m) */
    double *lengths;  /* m */
    i64 *cnt;         /* (n+1) G G */
    const double *keep;  /* m (n+1) + 1 */
    const double *clogc; /* m + 1 */
    double *clog_buf; /* (n+1) G G */
    const i64 *mid;   /* n+1 */
    i64 *best_idx;    /* n+2 */
    i64 *rb_edges;    /* n+1 */
    double *out_iter_best;  /* c: lg */
    double *out_stag;       /* c */
    i64 *out_best_idx;      /* (c, n+2): the best tour's points after iteration (if new) */
    int8_t *out_new_best;   /* c */
    int8_t *out_restart;    /* c */
    i64 *ls_idx;      /* n+2 scratch */
    double *ls_c;     /* G scratch */
    double *ls_pre;   /* n scratch */
    double *ls_cur;   /* n+1 scratch */
    i64 *ls_sh;       /* n+2 scratch */
    int8_t *ls_ok;    /* n scratch */
    i64 *sel;         /* n+1 scratch */
    i64 *jpt;         /* m scratch: the point of each ant on the previous layer */
} K;

/* the point-move descent with segment shifts on layer points idx (n+2), as _descend_py */
static int segment_shift(K *k, i64 *idx)
{
    const i64 n = k->n, G = k->G, G2 = G * G;
    const double *D = k->D;
    double *cur = k->ls_cur, *pre = k->ls_pre;
    i64 *sh = k->ls_sh;
    int8_t *ok = k->ls_ok;
#define DD(b, i, j) D[(b) * G2 + (i) * G + (j)]
    for (i64 t = 0; t <= n; t++) cur[t] = DD(t, idx[t], idx[t + 1]);
    double best = INFINITY;
    int have = 0, bstep = 0;
    i64 blo = 0, bhi = 0;
    for (int s = 0; s < 2; s++) {
        const int step = s == 0 ? 1 : -1;
        for (i64 i = 0; i <= n + 1; i++) sh[i] = idx[i] + step;
        for (i64 i = 1; i <= n; i++) ok[i - 1] = sh[i] >= 0 && sh[i] < G;
        for (i64 i = 0; i <= n + 1; i++) sh[i] = sh[i] < 0 ? 0 : (sh[i] > G - 1 ? G - 1 : sh[i]);
        for (i64 i = 0; i < n; i++) pre[i] = 0.0;
        if (n > 1) {
            double acc = DD(1, sh[1], sh[2]) - cur[1];
            pre[1] = acc;
            for (i64 t = 1; t < n - 1; t++) {
                acc = acc + (DD(t + 1, sh[t + 1], sh[t + 2]) - cur[t + 1]);
                pre[t + 1] = acc;
            }
        }
        for (i64 lo = 0; lo < n; lo++) {
            if (!ok[lo]) continue;
            const double head = (DD(lo, idx[lo], sh[lo + 1]) - cur[lo]) - pre[lo];
            for (i64 hi = lo; hi < n; hi++) {
                if (!ok[hi]) break;
                const double v = head + (pre[hi] + (DD(hi + 1, sh[hi + 1], idx[hi + 2]) - cur[hi + 1]));
                if (v < best) { best = v; have = 1; bstep = step; blo = lo; bhi = hi; }
            }
        }
    }
    if (!have || !(best < 0.0)) return 0;
    for (i64 i = blo + 1; i < bhi + 2; i++) idx[i] += bstep;
    return 1;
#undef DD
}

static void descend(K *k, i64 *idx, i64 max_sweeps)
{
    const i64 n = k->n, G = k->G, G2 = G * G;
    const double *D = k->D;
    double *c = k->ls_c;
    for (i64 sweep = 0; sweep < max_sweeps; sweep++) {
        int moved = 0;
        for (int half = 0; half < 2; half++) {
            for (i64 L = 1 + half; L <= n; L += 2) {
                const double *row = D + (L - 1) * G2 + idx[L - 1] * G;  /* [L-1][idx[L-1]][j] */
                const double *col = D + L * G2 + idx[L + 1];             /* [L][j][idx[L+1]] */
                double low = INFINITY;
                i64 arg = 0;
                for (i64 j = 0; j < G; j++) {
                    c[j] = row[j] + col[j * G];
                    if (c[j] < low) { low = c[j]; arg = j; }
                }
                if (low < c[idx[L]]) { idx[L] = arg; moved = 1; }
            }
        }
        if (!moved && !segment_shift(k, idx)) break;
    }
}

/* row r (block r / G, point r % G) of the roulette table for this iteration: weights
   (formulas 4 / 10), cumulative probabilities offset by r, and the greedy row n G + r
   (formula 12) when greedy choices are on; rows are made when an ant first needs them */
/* tau^alpha as numpy computes it (exp(alpha log tau)), remembered for recent tau values */
static inline double tau_pow(K *k, double t)
{
    uint64_t bits;
    memcpy(&bits, &t, sizeof bits);
    const unsigned h = (unsigned)(((bits ^ (bits >> 31)) * 0x9E3779B97F4A7C15ull) >> 56);
    if (k->pow_key[h] == bits) return k->pow_val[h];
    const double v = exp(log(t) * k->alpha);
    k->pow_key[h] = bits;
    k->pow_val[h] = v;
    return v;
}

static void make_row(K *k, i64 r)
{
    const i64 G = k->G, nG = k->n * G;
    if (k->stamp[r] == k->it) return;
    k->stamp[r] = k->it;
    const double *t = k->tau + r * G, *h = k->H + r * G;
    double *w = k->W + r * G, *cdf = k->table + r * G;
    if (k->alpha == 1.0)
        for (i64 j = 0; j < G; j++) w[j] = t[j] * h[j];
    else
        for (i64 j = 0; j < G; j++) w[j] = tau_pow(k, t[j]) * h[j];
    double acc = 0.0;  /* numpy's matmul with triangular ones: the same sums in this order */
    for (i64 j = 0; j < G; j++) { acc = acc + w[j]; cdf[j] = acc; }
    const double total = cdf[G - 1];
    const double rid = (double)r;
    for (i64 j = 0; j < G; j++) cdf[j] = cdf[j] / total + rid;
    if (k->greedy) {
        i64 am = 0;
        double mx = w[0];
        for (i64 j = 1; j < G; j++) if (w[j] > mx) { mx = w[j]; am = j; }
        double *g = k->table + (nG + r) * G;
        const double gid = (double)(nG + r);
        for (i64 j = 0; j < G; j++) g[j] = (j >= am ? 1.0 : 0.0) + gid;
    }
}

/* numpy's searchsorted(table, q) for a query aimed at row r (q in (r, r + 1] but for
   rounding): the first position whose value is >= q, stepping back over earlier rows that
   reach q; a row is made before it is read */
static i64 lookup(K *k, i64 r, double q)
{
    const i64 G = k->G, nG = k->n * G;
    const double *T = k->table;
    make_row(k, r < nG ? r : r - nG);
    /* every row p ends at exactly p + 1 (its last cumulative probability is x / x = 1, or a
       greedy step), so the rows before r need reading only when q <= r */
    while (r > 0 && (double)r >= q) {
        r--;
        make_row(k, r < nG ? r : r - nG);
    }
    const double *row = T + r * G;
    for (i64 j = 0; j < G; j++)
        if (row[j] >= q) return j;
    /* not in its row (cannot happen: a row ends at r + 1 >= q): the whole table */
    for (i64 x = 0; x < nG; x++) make_row(k, x);
    i64 pos = search_left(T, 2 * nG * G, q);
    return (pos >= 2 * nG * G ? 2 * nG * G - 1 : pos) % G;  /* take(..., "clip") */
}

/* one construct phase (formulas 4 / 10 / 12): every ant's walk into E, from the uniforms of
   this iteration (u0: the roulette, u1: greedy if <= q0), as aco.py's _fill_queries and
   _construct compute them */
static void construct(K *k, double q0)
{
    const i64 n = k->n, G = k->G, m = k->m, G2 = G * G;
    const double nGf = (double)(n * G);
    const double *u0 = k->draws, *u1 = k->draws + n * m;
    const double qg = q0 <= 0.0 ? -1.0 : q0;  /* q0 = 0: no greedy choice at all */
    i64 *jp = k->jpt;
    for (i64 a = 0; a < m; a++) jp[a] = 0;
    for (i64 L = 0; L < n; L++) {
        const double off = (double)(L * G) + 1.0;
        for (i64 a = 0; a < m; a++) {
            double qL = off - u0[L * m + a];
            i64 r = L * G + jp[a];
            if (k->greedy && u1[L * m + a] <= qg) {
                qL = qL + nGf;
                r += n * G;
            }
            const double q = L == 0 ? qL : (double)jp[a] + qL;
            const i64 j = lookup(k, r, q);
            k->E[L * m + a] = L * G2 + jp[a] * G + j;
            jp[a] = j;
        }
    }
    for (i64 a = 0; a < m; a++) k->E[n * m + a] = n * G2 + jp[a] * G;  /* to T (point 0) */
}

static PyObject *run_iterations(PyObject *self, PyObject *args)
{
    (void)self;
    enum { NB = 28 };
    Py_buffer b[NB];
    i64 n, G, m, it_from, it_to;
    PyObject *capsule;
    PyObject *ret = NULL;
    memset(b, 0, sizeof(b));
    /* see planner/colony/colony.py, Colony._run_compiled, for the order of the buffers */
    if (!PyArg_ParseTuple(args, "LLLLLO"
                          "w*w*w*w*w*w*w*w*w*w*w*w*w*w*w*w*w*w*w*w*w*w*w*w*w*w*w*w*",
                          &n, &G, &m, &it_from, &it_to, &capsule,
                          &b[0], &b[1], &b[2], &b[3], &b[4], &b[5], &b[6], &b[7], &b[8], &b[9],
                          &b[10], &b[11], &b[12], &b[13], &b[14], &b[15], &b[16], &b[17], &b[18],
                          &b[19], &b[20], &b[21], &b[22], &b[23], &b[24], &b[25], &b[26], &b[27]))
        return NULL;
    /* the generator's capsule (BitGenerator.capsule): numpy's documented C access */
    bitgen_t *bg = PyCapsule_GetPointer(capsule, "BitGenerator");
    if (bg == NULL) {
        for (int i = 0; i < NB; i++) PyBuffer_Release(&b[i]);
        return NULL;
    }
    K k;
    k.n = n; k.G = G; k.m = m;
    k.tau = b[0].buf; k.H = b[1].buf; k.W = b[2].buf; k.table = b[3].buf; k.D = b[4].buf;
    k.draws = b[5].buf; k.E = b[6].buf; k.lengths = b[7].buf; k.cnt = b[8].buf;
    k.keep = b[9].buf; k.clogc = b[10].buf; k.clog_buf = b[11].buf; k.mid = b[12].buf;
    k.best_idx = b[13].buf; k.rb_edges = b[14].buf; k.out_iter_best = b[15].buf;
    k.out_stag = b[16].buf; k.out_best_idx = b[17].buf; k.out_new_best = b[18].buf;
    k.out_restart = b[19].buf; k.ls_idx = b[20].buf; k.ls_c = b[21].buf; k.ls_pre = b[22].buf;
    k.ls_cur = b[23].buf; k.ls_sh = b[24].buf; k.stamp = b[27].buf;
    /* b[25]: float64 state, b[26]: int64 state (layout: Colony._run_compiled) */
    double *ds = b[25].buf;
    i64 *is = b[26].buf;
    const double alpha = ds[0], rho = ds[1], tau0 = ds[2], q = ds[3], delta = ds[4];
    const double global_floor = ds[5], ls_window = ds[6], h_log = ds[7], h_max = ds[8];
    const double restart_stag = ds[9], p_dec = ds[10], avg1 = ds[11];
    double best_length = ds[12], rb_length = ds[13], tau_max = ds[14], dep_max = ds[15];
    double tau_min = ds[16];
    const i64 Nc = is[0], improved = is[1], mmas = is[2], restart_on = is[3], ls_on = is[4];
    const i64 mode = is[5];  /* 0 floor, 1 classic, 2 paper */
    const i64 initial_ant = is[6], restart_patience = is[7], restart_idle = is[8];
    const i64 ls_max_sweeps = is[9], refine_on = is[10], refine_patience = is[11];
    i64 best_iteration = is[12], rb_iteration = is[13], last_restart = is[14];
    i64 restarts = is[15], last_refine = is[16];
    i64 ib = 0, iw = 0, stop_refine = 0, it = it_from;
    double q0_last = 0.0;
    k.alpha = alpha;
    memset(k.pow_key, 0xff, sizeof k.pow_key);  /* a NaN pattern: never a tau */
    const i64 n_draws = (improved ? 2 : 1) * n * m;
    const i64 G2 = G * G, NE = (n + 1) * G2, nG = n * G;
    (void)nG;
    i64 *sel = k.ls_idx;  /* reuse: n+2 ints; the selected tour's edges go into rb-style array */
    i64 *seledges = malloc(sizeof(i64) * (size_t)(n + 1));
    i64 *jpt = malloc(sizeof(i64) * (size_t)(m > 0 ? m : 1));
    int8_t *okbuf = malloc((size_t)(n > 0 ? n : 1));
    if (!seledges || !jpt || !okbuf) {
        PyErr_NoMemory();
        goto done;
    }
    k.sel = seledges; k.jpt = jpt; k.ls_ok = okbuf;

    for (it = it_from; it < it_to; it++) {
        const i64 row = it - it_from;
        const double q0 = improved ? delta * (double)(Nc - it) / (double)Nc : 0.0;
        /* --- construct */
        for (i64 d = 0; d < n_draws; d++) k.draws[d] = bg->next_double(bg->state);
        k.it = it;
        k.greedy = improved && q0 > 0.0;
        construct(&k, q0);
        if (it == 1 && initial_ant)
            for (i64 t = 0; t <= n; t++) k.E[t * m] = k.mid[t];
        /* --- evaluate: sums over the blocks in order (add.reduce over axis 0) */
        for (i64 a = 0; a < m; a++) k.lengths[a] = k.D[k.E[a]];
        for (i64 t = 1; t <= n; t++)
            for (i64 a = 0; a < m; a++) k.lengths[a] = k.lengths[a] + k.D[k.E[t * m + a]];
        ib = 0; iw = 0;
        for (i64 a = 1; a < m; a++) {
            if (k.lengths[a] < k.lengths[ib]) ib = a;
            if (k.lengths[a] > k.lengths[iw]) iw = a;
        }
        const double lg = k.lengths[ib], lb = k.lengths[iw];
        /* --- local search (ours) on the iteration best */
        for (i64 t = 0; t <= n; t++) seledges[t] = k.E[t * m + ib];
        double ls = lg;
        if (improved && n && ls_on && lg <= best_length * (1.0 + ls_window)) {
            sel[0] = 0; sel[n + 1] = 0;
            for (i64 t = 0; t < n; t++) sel[t + 1] = seledges[t] % G;
            descend(&k, sel, ls_max_sweeps);
            double tmp[n + 1 > 0 ? n + 1 : 1];
            i64 out[n + 1 > 0 ? n + 1 : 1];
            for (i64 t = 0; t <= n; t++) {
                out[t] = t * G2 + sel[t] * G + sel[t + 1];
                tmp[t] = k.D[out[t]];
            }
            const double out_len = pairwise(tmp, n + 1);
            if (out_len < lg) {
                for (i64 t = 0; t <= n; t++) seledges[t] = out[t];
                ls = out_len;
            }
        }
        k.out_new_best[row] = 0;
        if (ls < best_length) {
            k.best_idx[0] = 0; k.best_idx[n + 1] = 0;
            for (i64 t = 0; t < n; t++) k.best_idx[t + 1] = seledges[t] % G;
            for (i64 t = 0; t < n + 2; t++) k.out_best_idx[row * (n + 2) + t] = k.best_idx[t];
            best_length = ls;
            best_iteration = it;
            k.out_new_best[row] = 1;
        }
        /* --- pheromone */
        memset(k.cnt, 0, sizeof(i64) * (size_t)NE);
        for (i64 e = 0; e < (n + 1) * m; e++) k.cnt[k.E[e]]++;
        double *tau = k.tau;
        if (improved) {
            const double c0 = (1.0 - rho) * tau0;
            for (i64 e = 0; e < NE; e++) tau[e] = (tau[e] - tau0) * k.keep[k.cnt[e]] + c0;
            if (ls < rb_length) {
                rb_length = ls;
                for (i64 t = 0; t <= n; t++) k.rb_edges[t] = seledges[t];
                rb_iteration = it;
            }
            const double lG = best_length;
            const i64 *dep_edges = seledges;
            double lk = ls;
            if (mmas) {
                const i64 age = it - 1 - last_restart;
                const i64 every = age < 25 ? 25 : age < 75 ? 5 : age < 125 ? 3 : age < 250 ? 2 : 1;
                if ((it - last_restart) % every == 0) { dep_edges = k.rb_edges; lk = rb_length; }
            }
            double factor = lG > 0.0 ? (ls - lG) / lG : 0.0;
            if (mode == 0 && factor < global_floor) factor = global_floor;
            double deposit = lk > 0.0 ? (q / lk) * factor * (ls + lb) / 2.0 : 0.0;
            if (factor == 0.0 && mode == 1 && lk > 0.0) deposit = q / lk;
            const double add = rho * deposit;
            for (i64 t = 0; t <= n; t++) tau[dep_edges[t]] += add;
            if (mmas) {
                if (deposit > dep_max) dep_max = deposit;
                tau_max = tau0 > dep_max ? tau0 : dep_max;
                /* _mmas_ratio(_q0_next(it)) */
                double q0n = delta * (double)(Nc - it - 1) / (double)Nc;
                if (q0n < 0.0) q0n = 0.0;
                double ratio;
                double x = p_dec;
                if (x <= q0n) ratio = 1.0;
                else {
                    x = (x - q0n) / (1.0 - q0n);
                    const double r = (1.0 - x) / (x * avg1);
                    if (alpha > 0) {
                        const double v = pow(r, 1.0 / alpha);
                        ratio = v < 1.0 ? v : 1.0;
                    } else ratio = 1.0;
                }
                tau_min = tau_max * ratio;
            } else {
                tau_min = ds[17];  /* TAU_MIN_REL * tau0 */
            }
        } else {
            /* classic: every ant deposits Q / L_k; bincount sums in (block, ant) order */
            double *dep = k.W;  /* reuse as scratch? sizes differ: use clog_buf (NE) */
            dep = k.clog_buf;
            for (i64 e = 0; e < NE; e++) dep[e] = 0.0;
            for (i64 t = 0; t <= n; t++)
                for (i64 a = 0; a < m; a++) {
                    const double inv = k.lengths[a] > 0.0 ? q / k.lengths[a] : 0.0;
                    dep[k.E[t * m + a]] += inv;
                }
            for (i64 e = 0; e < NE; e++) tau[e] *= 1.0 - rho;
            for (i64 e = 0; e < NE; e++) tau[e] += rho * dep[e];
            tau_min = ds[17];
        }
        for (i64 e = 0; e < NE; e++) if (tau[e] < tau_min) tau[e] = tau_min;
        /* --- stagnation: measure, record, respond */
        double stag;
        if (h_max <= 0.0) stag = 1.0;
        else {
            for (i64 e = 0; e < NE; e++) k.clog_buf[e] = k.clogc[k.cnt[e]];
            const double h = h_log - pairwise(k.clog_buf, NE) / (double)m;
            stag = 1.0 - h / h_max;
            stag = stag > 0.0 ? stag : 0.0;
            stag = stag < 1.0 ? stag : 1.0;
        }
        k.out_iter_best[row] = lg;
        k.out_stag[row] = stag;
        k.out_restart[row] = 0;
        q0_last = q0;
        if (improved && restart_on && it < Nc) {
            const i64 last = rb_iteration > last_restart ? rb_iteration : last_restart;
            const i64 lb2 = best_iteration > last_restart ? best_iteration : last_restart;
            int stagnated = (it - last) >= restart_idle
                            || (stag >= restart_stag && it - lb2 >= restart_patience);
            if (stagnated) {
                const double v = mmas ? tau_max : tau0;
                for (i64 e = 0; e < NE; e++) tau[e] = v;
                rb_length = INFINITY;
                restarts++;
                last_restart = it;
                k.out_restart[row] = 1;
            }
        }
        if (refine_on && n && it < Nc && it - best_iteration >= refine_patience
            && it - last_refine >= refine_patience) {
            stop_refine = 1;
            it++;
            break;
        }
    }
    ds[12] = best_length; ds[13] = rb_length; ds[14] = tau_max; ds[15] = dep_max;
    ds[16] = tau_min;
    is[12] = best_iteration; is[13] = rb_iteration; is[14] = last_restart; is[15] = restarts;
    ret = Py_BuildValue("LLLdL", it, ib, iw, q0_last, stop_refine);
done:
    free(seledges);
    free(jpt);
    free(okbuf);
    for (int i = 0; i < NB; i++)
        if (b[i].obj) PyBuffer_Release(&b[i]);
    return ret;
}

static PyMethodDef methods[] = {
    {"run_iterations", run_iterations, METH_VARARGS,
     "Run colony iterations it_from .. it_to - 1 in place (see planner/kernel.py)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "planner.colony._kernel",
    "The colony's compiled iteration loop (the numpy code in planner/colony/colony.py is the reference).",
    -1, methods, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__kernel(void) { return PyModule_Create(&module); }
