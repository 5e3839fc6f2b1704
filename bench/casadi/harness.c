/* CasADi peer of elgen's benchmarks: checks, then times, the C that casadi::CodeGenerator
 * emitted for Pinocchio's algorithms traced with casadi::SX (gen.cpp).
 *
 * Build: see run.sh (gcc -O3 -march=native, linked with ur5.o and panda9.o, the generated C
 * compiled separately with the same flags).
 *
 * Usage: harness STATES_DIR RESULTS_TSV
 *   STATES_DIR holds ur5.txt and panda.txt, written by run.sh from
 *   tests/fixtures/pinocchio/{ur5,panda}.json in the format of bench/pinocchio/run.sh:
 *   "n count", then per state q, qd, qdd (n values each), M (n*n, row-major), C (n*n,
 *   row-major), G (n), tau (n).
 *   Environment: CASADI_BENCH_BATCHES (default 21), CASADI_BENCH_BATCH_MS (default 30).
 *   RESULTS_TSV gets one line per (model, function), times in ns per call:
 *     model nq fn median_cpu min_cpu max_cpu median_wall min_wall calls_per_batch batches
 *
 * Checks before timing (exit 1 otherwise): at every fixture state, the generated M, C, G
 * and tau agree with the fixture (Pinocchio 4.1.0's numeric crba (mirrored), Coriolis,
 * gravity and rnea) to 1e-9 relative (max-abs error over max-abs reference value), and
 * tau = M qdd + C qd + G holds among the generated functions to 1e-10.
 *
 * Timing: the method of bench/pinocchio/harness.cpp, unchanged: per function the batch size
 * is calibrated to ~30 ms, one full batch is thrown away as warm-up, then 21 batches are
 * timed, each cycling over the 20 states in order; the figure is the median over batches
 * of the thread CPU time (CLOCK_THREAD_CPUTIME_ID) per call; wall-clock medians are kept
 * beside. Anti-DCE as there: an asm volatile memory barrier on the output buffer after each
 * call, and one element of each result summed into a volatile checksum. The generated
 * functions are called directly (one loop per function, see RUNNER), not through a pointer.
 */
#define _GNU_SOURCE
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "panda9.h"
#include "ur5.h"

#define NSTATES_MAX 64
#define NMAX 16

enum { F_M, F_TAU, F_C, F_G, NFUN };
static const char* const kFunNames[NFUN] = {"M", "tau", "C", "G"};

typedef int (*WorkFn)(casadi_int*, casadi_int*, casadi_int*, casadi_int*);

typedef struct {
  double q[NMAX], qd[NMAX], qdd[NMAX];
  double M[NMAX * NMAX], C[NMAX * NMAX], G[NMAX], tau[NMAX]; /* fixture, row-major */
  const casadi_real* arg[4];                                  /* q, qd, qdd */
} State;

typedef struct {
  double cpu, wall; /* ns */
} Span;

struct Bench;
typedef Span (*Runner)(const struct Bench*, int fn, long calls);

typedef struct Bench {
  const char* key;
  const char* states_file;
  int n, nstates;
  State states[NSTATES_MAX];
  WorkFn work[NFUN];
  Runner run[NFUN];
  /* Work arrays and output buffer, sized from the generated *_work functions. */
  const casadi_real** argv[NFUN];
  casadi_real** resv[NFUN];
  casadi_int* iw[NFUN];
  casadi_real* w[NFUN];
  casadi_real out[NMAX * NMAX];
} Bench;

static void fail(const char* fmt, ...) __attribute__((noreturn, format(printf, 1, 2)));
#include <stdarg.h>
static void fail(const char* fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  fprintf(stderr, "harness: FAILED: ");
  vfprintf(stderr, fmt, ap);
  fprintf(stderr, "\n");
  va_end(ap);
  exit(1);
}

static inline void escape(void* p) { __asm__ volatile("" : : "g"(p) : "memory"); }
static volatile double g_sink = 0.0;

static inline double thread_cpu_ns(void) {
  struct timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e9 + ts.tv_nsec;
}
static inline double wall_ns(void) { /* std::chrono::steady_clock is CLOCK_MONOTONIC */
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec * 1e9 + ts.tv_nsec;
}

/* Element of each result summed into the sink, as in bench/pinocchio/harness.cpp:
 * M(0, last), tau[last], C(last, 0), G[last]; CasADi matrices are column-major. */
static int pick(const Bench* b, int fn) {
  const int last = b->n - 1;
  switch (fn) {
    case F_M: return 0 + last * b->n;
    case F_C: return last + 0 * b->n;
    default: return last;
  }
}

/* One batch of CALLS calls of the generated function F, cycling over the states. */
#define RUNNER(F)                                                                  \
  static Span run_##F(const Bench* b, int fn, long calls) {                        \
    const int ns = b->nstates, k = pick(b, fn);                                    \
    casadi_real** res = b->resv[fn];                                               \
    casadi_int* iw = b->iw[fn];                                                    \
    casadi_real* w = b->w[fn];                                                     \
    const casadi_real* out = b->out;                                               \
    double acc = 0.0;                                                              \
    int s = 0;                                                                     \
    const double c0 = thread_cpu_ns(), t0 = wall_ns();                             \
    for (long i = 0; i < calls; ++i) {                                             \
      F((const casadi_real**)b->states[s].arg, res, iw, w, 0);                     \
      escape((void*)out);                                                          \
      acc += out[k];                                                               \
      if (++s == ns) s = 0;                                                        \
    }                                                                              \
    const double t1 = wall_ns(), c1 = thread_cpu_ns();                             \
    g_sink = g_sink + acc;                                                         \
    Span sp = {c1 - c0, t1 - t0};                                                  \
    return sp;                                                                     \
  }
RUNNER(ur5_M)
RUNNER(ur5_tau)
RUNNER(ur5_C)
RUNNER(ur5_G)
RUNNER(panda9_M)
RUNNER(panda9_tau)
RUNNER(panda9_C)
RUNNER(panda9_G)

/* --- states ------------------------------------------------------------------------- */
static void read_vals(FILE* f, const char* path, double* v, int len) {
  for (int i = 0; i < len; ++i)
    if (fscanf(f, "%lf", &v[i]) != 1) fail("%s: truncated", path);
}

static void read_states(Bench* b, const char* dir) {
  char path[4096];
  snprintf(path, sizeof path, "%s/%s", dir, b->states_file);
  FILE* f = fopen(path, "r");
  if (!f) fail("cannot open %s (run.sh writes it from the JSON fixtures)", path);
  int n = 0, count = 0;
  if (fscanf(f, "%d %d", &n, &count) != 2) fail("%s: bad header", path);
  if (n != b->n) fail("%s: fixture has %d coordinates, generated code has %d", path, n, b->n);
  if (count < 1 || count > NSTATES_MAX) fail("%s: %d states", path, count);
  b->nstates = count;
  for (int s = 0; s < count; ++s) {
    State* st = &b->states[s];
    read_vals(f, path, st->q, n);
    read_vals(f, path, st->qd, n);
    read_vals(f, path, st->qdd, n);
    read_vals(f, path, st->M, n * n);
    read_vals(f, path, st->C, n * n);
    read_vals(f, path, st->G, n);
    read_vals(f, path, st->tau, n);
    st->arg[0] = st->q;
    st->arg[1] = st->qd;
    st->arg[2] = st->qdd;
    st->arg[3] = NULL;
  }
  fclose(f);
}

/* --- setup and checks --------------------------------------------------------------- */
static void* xcalloc(size_t n, size_t size) {
  void* p = calloc(n ? n : 1, size);
  if (!p) fail("out of memory");
  return p;
}

static void setup(Bench* b) {
  for (int fn = 0; fn < NFUN; ++fn) {
    casadi_int sz_arg = 0, sz_res = 0, sz_iw = 0, sz_w = 0;
    if (b->work[fn](&sz_arg, &sz_res, &sz_iw, &sz_w) != 0) fail("%s_%s_work failed", b->key, kFunNames[fn]);
    b->resv[fn] = xcalloc((size_t)(sz_res > 1 ? sz_res : 1), sizeof(casadi_real*));
    b->resv[fn][0] = b->out;
    b->iw[fn] = xcalloc((size_t)sz_iw, sizeof(casadi_int));
    b->w[fn] = xcalloc((size_t)sz_w, sizeof(casadi_real));
    /* The states' arg arrays hold 4 pointers; the generated functions read n_in (<= 3). */
    if (sz_arg > 4) fail("%s_%s needs %lld argument slots", b->key, kFunNames[fn], (long long)sz_arg);
  }
}

/* Evaluates function FN at state S into DST (n*n or n values, column-major as CasADi). */
static void eval(Bench* b, int fn, int s, double* dst, int len) {
  int rc = 0;
  switch (fn) { /* direct calls, outside the timing */
#define CALL(F) rc = F(b->states[s].arg, b->resv[fn], b->iw[fn], b->w[fn], 0)
    case F_M: if (b->n == 6) CALL(ur5_M); else CALL(panda9_M); break;
    case F_TAU: if (b->n == 6) CALL(ur5_tau); else CALL(panda9_tau); break;
    case F_C: if (b->n == 6) CALL(ur5_C); else CALL(panda9_C); break;
    case F_G: if (b->n == 6) CALL(ur5_G); else CALL(panda9_G); break;
#undef CALL
  }
  if (rc != 0) fail("%s_%s returned %d", b->key, kFunNames[fn], rc);
  memcpy(dst, b->out, sizeof(double) * (size_t)len);
}

/* max |a - ref| / max |ref|; A is column-major (CasADi), REF row-major (fixture). */
static double rel_err(const double* a, const double* ref, int rows, int cols) {
  double err = 0.0, scale = 1e-300;
  for (int i = 0; i < rows; ++i)
    for (int j = 0; j < cols; ++j) {
      const double r = ref[i * cols + j], x = a[i + j * rows];
      if (!isfinite(x)) return INFINITY;
      err = fmax(err, fabs(x - r));
      scale = fmax(scale, fabs(r));
    }
  return err / scale;
}

static void check(Bench* b, double tol) {
  const int n = b->n;
  double worst[NFUN] = {0}, worst_self = 0.0;
  for (int s = 0; s < b->nstates; ++s) {
    const State* st = &b->states[s];
    double M[NMAX * NMAX], C[NMAX * NMAX], G[NMAX], tau[NMAX];
    eval(b, F_M, s, M, n * n);
    eval(b, F_TAU, s, tau, n);
    eval(b, F_C, s, C, n * n);
    eval(b, F_G, s, G, n);
    const double e[NFUN] = {rel_err(M, st->M, n, n), rel_err(tau, st->tau, n, 1), rel_err(C, st->C, n, n),
                            rel_err(G, st->G, n, 1)};
    for (int k = 0; k < NFUN; ++k) {
      if (!(e[k] <= tol))
        fail("%s state %d: %s vs fixture: relative error %g > %g", b->key, s, kFunNames[k], e[k], tol);
      worst[k] = fmax(worst[k], e[k]);
    }
    /* tau = M qdd + C qd + G among the generated functions (column-major M, C). */
    double rhs[NMAX], rhs_rm[NMAX];
    for (int i = 0; i < n; ++i) {
      double acc = G[i];
      for (int j = 0; j < n; ++j) acc += M[i + j * n] * st->qdd[j] + C[i + j * n] * st->qd[j];
      rhs[i] = acc;
      rhs_rm[i] = tau[i];
    }
    const double e_self = rel_err(rhs, rhs_rm, n, 1);
    if (!(e_self <= 1e-10))
      fail("%s state %d: tau vs M qdd + C qd + G: relative error %g > 1e-10", b->key, s, e_self);
    worst_self = fmax(worst_self, e_self);
  }
  printf("  check %s: %d states ok, worst relative error vs fixture: M %.2g, tau %.2g, C %.2g, G %.2g; "
         "tau vs M qdd + C qd + G %.2g\n",
         b->key, b->nstates, worst[F_M], worst[F_TAU], worst[F_C], worst[F_G], worst_self);
}

/* --- timing ------------------------------------------------------------------------- */
typedef struct {
  double median, min, max, median_wall, min_wall;
  long calls;
  int batches;
} Timing;

static int cmp_double(const void* a, const void* b) {
  const double x = *(const double*)a, y = *(const double*)b;
  return (x > y) - (x < y);
}
static double median(double* v, int n) { /* sorts v */
  qsort(v, (size_t)n, sizeof(double), cmp_double);
  return (n % 2) ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

static Timing time_it(const Bench* b, int fn, int batches, double batch_ms) {
  const long ns = b->nstates;
  Runner run = b->run[fn];
  /* Calibrate the batch size (also the warm-up): grow until a batch takes >= 1/8 batch_ms. */
  long calls = ns;
  for (;;) {
    const double t = run(b, fn, calls).cpu;
    if (t >= batch_ms * 1e6 / 8 || calls > (1L << 40)) {
      long c = (long)((double)calls * (batch_ms * 1e6 / fmax(t, 1.0)));
      calls = c > ns ? c : ns;
      calls = (calls + ns - 1) / ns * ns; /* whole cycles over the states */
      break;
    }
    calls *= 2;
  }
  run(b, fn, calls); /* one full-size warm-up batch */
  double* cpu = xcalloc((size_t)batches, sizeof(double));
  double* wall = xcalloc((size_t)batches, sizeof(double));
  for (int k = 0; k < batches; ++k) {
    const Span sp = run(b, fn, calls);
    cpu[k] = sp.cpu / (double)calls;
    wall[k] = sp.wall / (double)calls;
  }
  Timing t;
  t.median = median(cpu, batches); /* sorted: cpu[0] is the min */
  t.min = cpu[0];
  t.max = cpu[batches - 1];
  t.median_wall = median(wall, batches);
  t.min_wall = wall[0];
  t.calls = calls;
  t.batches = batches;
  free(cpu);
  free(wall);
  return t;
}

static int env_int(const char* name, int dflt) {
  const char* v = getenv(name);
  return (v && *v) ? atoi(v) : dflt;
}

static Bench g_benches[2] = {
    {.key = "ur5", .states_file = "ur5.txt", .n = 6,
     .work = {ur5_M_work, ur5_tau_work, ur5_C_work, ur5_G_work},
     .run = {run_ur5_M, run_ur5_tau, run_ur5_C, run_ur5_G}},
    {.key = "panda9", .states_file = "panda.txt", .n = 9,
     .work = {panda9_M_work, panda9_tau_work, panda9_C_work, panda9_G_work},
     .run = {run_panda9_M, run_panda9_tau, run_panda9_C, run_panda9_G}},
};

int main(int argc, char** argv) {
  if (argc != 3) {
    fprintf(stderr, "usage: %s STATES_DIR RESULTS_TSV\n", argv[0]);
    return 2;
  }
  int batches = env_int("CASADI_BENCH_BATCHES", 21);
  int batch_ms = env_int("CASADI_BENCH_BATCH_MS", 30);
  if (batches < 1) batches = 1;
  if (batch_ms < 1) batch_ms = 1;

  printf("Checks (fixture tolerance 1e-9 relative):\n");
  if (ur5_M_n_in() != 1 || ur5_tau_n_in() != 3 || ur5_C_n_in() != 2 || ur5_G_n_in() != 1 ||
      panda9_M_n_in() != 1 || panda9_tau_n_in() != 3 || panda9_C_n_in() != 2 || panda9_G_n_in() != 1)
    fail("unexpected signatures of the generated functions");
  for (int i = 0; i < 2; ++i) {
    Bench* b = &g_benches[i];
    read_states(b, argv[1]);
    setup(b);
    check(b, 1e-9);
  }

  FILE* out = fopen(argv[2], "w");
  if (!out) fail("cannot write %s", argv[2]);
  printf("Timing: %d batches of ~%d ms (thread CPU time) per function, states cycled; "
         "median ns per call [wall-clock median]\n", batches, batch_ms);
  for (int i = 0; i < 2; ++i) {
    const Bench* b = &g_benches[i];
    printf("  %s (nq %d):", b->key, b->n);
    for (int fn = 0; fn < NFUN; ++fn) {
      const Timing t = time_it(b, fn, batches, (double)batch_ms);
      printf(" %s %.0f [%.0f]", kFunNames[fn], t.median, t.median_wall);
      fflush(stdout);
      fprintf(out, "%s\t%d\t%s\t%.10g\t%.10g\t%.10g\t%.10g\t%.10g\t%ld\t%d\n", b->key, b->n, kFunNames[fn],
              t.median, t.min, t.max, t.median_wall, t.min_wall, t.calls, t.batches);
    }
    printf("\n");
  }
  fclose(out);
  printf("(checksum %g)\n", g_sink);
  return 0;
}
