/* The colony's compiled iteration loop (planner/colony/colony.py, Colony._iterate and its phases).
 *
 * It runs whole iterations of the layered-graph colony: construct (every ant's walk by the
 * roulette table), evaluate, local search (ours), pheromone (formulas 14-15 with the MMAS
 * limits, or 6-7 for classic), stagnation (measure, restart). It does exactly the float
 * operations of the numpy reference (construct.py, local_search.py, pheromone.py,
 * stagnation.py under planner/colony/), in the same order (sequential and numpy-style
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

/* the segment shift on layer points idx (n+2), as local_search.segment_shift_lists */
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

/* the point-move descent with segment shifts, as local_search.descend_lists */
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
   this iteration (u0: the roulette, u1: greedy if <= q0), as construct.py's
   Ants._fill_queries and Ants.construct compute them */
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

/* ------------------------------------------------------------------ the named layouts
   The bridge (planner/colony/kernel.py) passes two scalar arrays and a dict of buffers, each
   field named. The tables below are the C side's one copy of those names; the module
   exports them as LAYOUT, which kernel.py compares with its own at import (and
   tests/test_kernel.py checks), so a field added on one side only fails loudly. */

/* float64 state: inputs, and (marked *) written back */
#define F64_FIELDS(X) \
    X(ALPHA, "alpha") X(RHO, "rho") X(TAU0, "tau0") X(Q, "q") X(DELTA, "delta") \
    X(GLOBAL_FLOOR, "global_floor") X(LS_WINDOW, "ls_window") X(H_LOG, "h_log") \
    X(H_MAX, "h_max") X(RESTART_STAGNATION, "restart_stagnation") X(P_DEC, "p_dec") \
    X(AVG1, "avg1") X(TAU_FLOOR, "tau_floor") \
    /* * */ X(BEST_LENGTH, "best_length") X(RB_LENGTH, "rb_length") X(TAU_MAX, "tau_max") \
    X(DEP_MAX, "dep_max") X(TAU_MIN, "tau_min") X(Q0_LAST, "q0_last")

/* int64 state: inputs, and (marked *) written back */
#define I64_FIELDS(X) \
    X(N, "n") X(G, "G") X(M, "m") X(IT_FROM, "it_from") X(IT_TO, "it_to") \
    X(ITERATIONS, "iterations") X(IMPROVED, "improved") X(MMAS, "mmas") \
    X(RESTART, "restart") X(LOCAL_SEARCH, "local_search") X(GLOBAL_MODE, "global_mode") \
    X(INITIAL_ANT, "initial_ant") X(RESTART_PATIENCE, "restart_patience") \
    X(RESTART_IDLE, "restart_idle") X(LS_MAX_SWEEPS, "ls_max_sweeps") X(REFINE, "refine") \
    X(REFINE_PATIENCE, "refine_patience") X(LAST_REFINE, "last_refine") \
    /* * */ X(BEST_ITERATION, "best_iteration") X(RB_ITERATION, "rb_iteration") \
    X(LAST_RESTART, "last_restart") X(RESTARTS, "restarts") \
    X(NEXT_ITERATION, "next_iteration") X(ITER_BEST, "iter_best") \
    X(ITER_WORST, "iter_worst") X(REFINE_DUE, "refine_due")

/* the buffers: name and item size (8: float64 or int64, 1: int8) */
#define BUFFER_FIELDS(X) \
    X(TAU, "tau", 8) X(H, "H", 8) X(W, "W", 8) X(TABLE, "table", 8) X(D, "D", 8) \
    X(DRAWS, "draws", 8) X(E, "E", 8) X(LENGTHS, "lengths", 8) X(CNT, "cnt", 8) \
    X(KEEP, "keep", 8) X(CLOGC, "clogc", 8) X(CLOG, "clog", 8) X(MID, "mid", 8) \
    X(BEST_IDX, "best_idx", 8) X(RB_EDGES, "rb_edges", 8) X(OUT_ITER_BEST, "iter_best", 8) \
    X(OUT_STAG, "stag", 8) X(OUT_BEST_ROWS, "best_rows", 8) X(OUT_NEW_BEST, "new_best", 1) \
    X(OUT_RESTARTED, "restarted", 1) X(LS_IDX, "ls_idx", 8) X(LS_C, "ls_c", 8) \
    X(LS_PRE, "ls_pre", 8) X(LS_CUR, "ls_cur", 8) X(LS_SH, "ls_sh", 8) X(STAMP, "stamp", 8)

#define AS_F(id, name) F_##id,
#define AS_I(id, name) I_##id,
#define AS_B(id, name, size) B_##id,
enum { F64_FIELDS(AS_F) F_COUNT };
enum { I64_FIELDS(AS_I) I_COUNT };
enum { BUFFER_FIELDS(AS_B) B_COUNT };
#define NAME2(id, name) name,
#define NAME3(id, name, size) name,
#define SIZE3(id, name, size) size,
static const char *const f64_names[F_COUNT] = { F64_FIELDS(NAME2) };
static const char *const i64_names[I_COUNT] = { I64_FIELDS(NAME2) };
static const char *const buffer_names[B_COUNT] = { BUFFER_FIELDS(NAME3) };
static const Py_ssize_t buffer_sizes[B_COUNT] = { BUFFER_FIELDS(SIZE3) };

/* a writable C-contiguous buffer with items of `size` bytes, or an exception */
static int get_buffer(PyObject *obj, Py_buffer *view, Py_ssize_t size, const char *what)
{
    if (PyObject_GetBuffer(obj, view, PyBUF_WRITABLE | PyBUF_ND) < 0) return -1;
    if (!PyBuffer_IsContiguous(view, 'C') || view->itemsize != size) {
        PyErr_Format(PyExc_ValueError, "%s: a C-contiguous writable buffer of %zd-byte items "
                     "is wanted", what, size);
        PyBuffer_Release(view);
        view->obj = NULL;
        return -1;
    }
    return 0;
}

static PyObject *run_iterations(PyObject *self, PyObject *args)
{
    (void)self;
    Py_buffer b[B_COUNT], fb, ib_;
    PyObject *capsule, *buffers, *f64obj, *i64obj;
    PyObject *ret = NULL;
    i64 *seledges = NULL, *jpt = NULL;
    int8_t *okbuf = NULL;
    memset(b, 0, sizeof(b));
    memset(&fb, 0, sizeof(fb));
    memset(&ib_, 0, sizeof(ib_));
    /* run_iterations(capsule, buffers, f64, i64): see planner/colony/kernel.py */
    if (!PyArg_ParseTuple(args, "OO!OO", &capsule, &PyDict_Type, &buffers, &f64obj, &i64obj))
        return NULL;
    if (get_buffer(f64obj, &fb, 8, "f64 state") < 0 || get_buffer(i64obj, &ib_, 8, "i64 state") < 0)
        goto done;
    if (fb.len != F_COUNT * 8 || ib_.len != I_COUNT * 8) {
        PyErr_Format(PyExc_ValueError, "state arrays of %zd and %zd values: the layout has %d "
                     "and %d (planner/colony/kernel.py and _kernel.c disagree)",
                     fb.len / 8, ib_.len / 8, (int)F_COUNT, (int)I_COUNT);
        goto done;
    }
    if (PyDict_Size(buffers) != B_COUNT) {
        PyErr_Format(PyExc_ValueError, "%zd buffers: the layout has %d (planner/colony/kernel.py "
                     "and _kernel.c disagree)", PyDict_Size(buffers), (int)B_COUNT);
        goto done;
    }
    for (int i = 0; i < B_COUNT; i++) {
        PyObject *obj = PyDict_GetItemString(buffers, buffer_names[i]);  /* borrowed */
        if (obj == NULL) {
            PyErr_Format(PyExc_KeyError, "buffer '%s' is missing", buffer_names[i]);
            goto done;
        }
        if (get_buffer(obj, &b[i], buffer_sizes[i], buffer_names[i]) < 0) goto done;
    }
    /* the generator's capsule (BitGenerator.capsule): numpy's documented C access */
    bitgen_t *bg = PyCapsule_GetPointer(capsule, "BitGenerator");
    if (bg == NULL) goto done;
    double *ds = fb.buf;
    i64 *is = ib_.buf;
    const i64 n = is[I_N], G = is[I_G], m = is[I_M], it_from = is[I_IT_FROM], it_to = is[I_IT_TO];
    K k;
    k.n = n; k.G = G; k.m = m;
    k.tau = b[B_TAU].buf; k.H = b[B_H].buf; k.W = b[B_W].buf; k.table = b[B_TABLE].buf;
    k.D = b[B_D].buf; k.draws = b[B_DRAWS].buf; k.E = b[B_E].buf; k.lengths = b[B_LENGTHS].buf;
    k.cnt = b[B_CNT].buf; k.keep = b[B_KEEP].buf; k.clogc = b[B_CLOGC].buf;
    k.clog_buf = b[B_CLOG].buf; k.mid = b[B_MID].buf; k.best_idx = b[B_BEST_IDX].buf;
    k.rb_edges = b[B_RB_EDGES].buf; k.out_iter_best = b[B_OUT_ITER_BEST].buf;
    k.out_stag = b[B_OUT_STAG].buf; k.out_best_idx = b[B_OUT_BEST_ROWS].buf;
    k.out_new_best = b[B_OUT_NEW_BEST].buf; k.out_restart = b[B_OUT_RESTARTED].buf;
    k.ls_idx = b[B_LS_IDX].buf; k.ls_c = b[B_LS_C].buf; k.ls_pre = b[B_LS_PRE].buf;
    k.ls_cur = b[B_LS_CUR].buf; k.ls_sh = b[B_LS_SH].buf; k.stamp = b[B_STAMP].buf;
    const double alpha = ds[F_ALPHA], rho = ds[F_RHO], tau0 = ds[F_TAU0], q = ds[F_Q];
    const double delta = ds[F_DELTA], global_floor = ds[F_GLOBAL_FLOOR];
    const double ls_window = ds[F_LS_WINDOW], h_log = ds[F_H_LOG], h_max = ds[F_H_MAX];
    const double restart_stag = ds[F_RESTART_STAGNATION], p_dec = ds[F_P_DEC], avg1 = ds[F_AVG1];
    const double tau_floor = ds[F_TAU_FLOOR];  /* TAU_MIN_REL * tau0 */
    double best_length = ds[F_BEST_LENGTH], rb_length = ds[F_RB_LENGTH];
    double tau_max = ds[F_TAU_MAX], dep_max = ds[F_DEP_MAX], tau_min = ds[F_TAU_MIN];
    const i64 Nc = is[I_ITERATIONS], improved = is[I_IMPROVED], mmas = is[I_MMAS];
    const i64 restart_on = is[I_RESTART], ls_on = is[I_LOCAL_SEARCH];
    const i64 mode = is[I_GLOBAL_MODE];  /* 0 floor, 1 classic, 2 paper */
    const i64 initial_ant = is[I_INITIAL_ANT], restart_patience = is[I_RESTART_PATIENCE];
    const i64 restart_idle = is[I_RESTART_IDLE], ls_max_sweeps = is[I_LS_MAX_SWEEPS];
    const i64 refine_on = is[I_REFINE], refine_patience = is[I_REFINE_PATIENCE];
    const i64 last_refine = is[I_LAST_REFINE];
    i64 best_iteration = is[I_BEST_ITERATION], rb_iteration = is[I_RB_ITERATION];
    i64 last_restart = is[I_LAST_RESTART], restarts = is[I_RESTARTS];
    i64 ib = 0, iw = 0, stop_refine = 0, it = it_from;
    double q0_last = 0.0;
    k.alpha = alpha;
    memset(k.pow_key, 0xff, sizeof k.pow_key);  /* a NaN pattern: never a tau */
    const i64 n_draws = (improved ? 2 : 1) * n * m;
    const i64 G2 = G * G, NE = (n + 1) * G2, nG = n * G;
    (void)nG;
    i64 *sel = k.ls_idx;  /* reuse: n+2 ints; the selected tour's edges go into rb-style array */
    seledges = malloc(sizeof(i64) * (size_t)(n + 1));
    jpt = malloc(sizeof(i64) * (size_t)(m > 0 ? m : 1));
    okbuf = malloc((size_t)(n > 0 ? n : 1));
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
                /* pheromone.mmas_ratio(q0_next(it)) */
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
                tau_min = tau_floor;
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
            tau_min = tau_floor;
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
    ds[F_BEST_LENGTH] = best_length; ds[F_RB_LENGTH] = rb_length; ds[F_TAU_MAX] = tau_max;
    ds[F_DEP_MAX] = dep_max; ds[F_TAU_MIN] = tau_min; ds[F_Q0_LAST] = q0_last;
    is[I_BEST_ITERATION] = best_iteration; is[I_RB_ITERATION] = rb_iteration;
    is[I_LAST_RESTART] = last_restart; is[I_RESTARTS] = restarts;
    is[I_NEXT_ITERATION] = it; is[I_ITER_BEST] = ib; is[I_ITER_WORST] = iw;
    is[I_REFINE_DUE] = stop_refine;
    Py_INCREF(Py_None);
    ret = Py_None;
done:
    free(seledges);
    free(jpt);
    free(okbuf);
    for (int i = 0; i < B_COUNT; i++)
        if (b[i].obj) PyBuffer_Release(&b[i]);
    if (fb.obj) PyBuffer_Release(&fb);
    if (ib_.obj) PyBuffer_Release(&ib_);
    return ret;
}

static PyMethodDef methods[] = {
    {"run_iterations", run_iterations, METH_VARARGS,
     "run_iterations(capsule, buffers, f64, i64): colony iterations it_from .. it_to - 1 in "
     "place; the fields are named by LAYOUT (see planner/colony/kernel.py)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "planner.colony._kernel",
    "The colony's compiled iteration loop (the numpy code in planner/colony/colony.py is the reference).",
    -1, methods, NULL, NULL, NULL, NULL,
};

/* a tuple of the names of a table (and, for the buffers, (name, item size) pairs) */
static PyObject *names_tuple(const char *const *names, const Py_ssize_t *sizes, int count)
{
    PyObject *t = PyTuple_New(count);
    if (t == NULL) return NULL;
    for (int i = 0; i < count; i++) {
        PyObject *v = sizes ? Py_BuildValue("(sn)", names[i], sizes[i])
                            : PyUnicode_FromString(names[i]);
        if (v == NULL) { Py_DECREF(t); return NULL; }
        PyTuple_SET_ITEM(t, i, v);
    }
    return t;
}

PyMODINIT_FUNC PyInit__kernel(void)
{
    PyObject *mod = PyModule_Create(&module);
    if (mod == NULL) return NULL;
    PyObject *layout = Py_BuildValue("{s:N,s:N,s:N}",
                                     "f64", names_tuple(f64_names, NULL, F_COUNT),
                                     "i64", names_tuple(i64_names, NULL, I_COUNT),
                                     "buffers", names_tuple(buffer_names, buffer_sizes, B_COUNT));
    if (layout == NULL || PyModule_AddObject(mod, "LAYOUT", layout) < 0) {
        Py_XDECREF(layout);
        Py_DECREF(mod);
        return NULL;
    }
    return mod;
}
