/* Shared pieces of the C peers of the criterion benches (see README.md beside this file):
 * the motor constants of src/motor.rs, the zero-order-hold discretisation computed at start-up
 * (the algorithm of src/discretise.rs, `exp_and_integral`), the first-order low-pass
 * coefficients of the observers' Q-filter (`LowPass::new`), the input
 * generator of benches/common.rs, and a criterion-like timing loop.
 *
 * Everything here is f64. C11 in the GNU dialect (run.sh builds with -std=gnu11: GCC
 * contracts a*b + c into FMA only in GNU modes), POSIX clock_gettime and posix_memalign,
 * __attribute__((noinline)), GCC's optimize pragma, and an empty asm statement as a compiler
 * barrier.
 */
#ifndef TERRAIN_OBSERVER_PEERS_H
#define TERRAIN_OBSERVER_PEERS_H

#ifndef _POSIX_C_SOURCE
#define _POSIX_C_SOURCE 200112L
#endif
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#ifndef PEER_FLAGS
#define PEER_FLAGS "unknown-flags" /* run.sh passes -DPEER_FLAGS="\"...\"" */
#endif

#define PEER_NOINLINE __attribute__((noinline))
/* the C counterpart of std::hint::black_box(&mut buffer): memory may have been read */
#define PEER_CLOBBER() __asm__ __volatile__("" ::: "memory")

/* ------------------------------------------------------------------------------------------ */
/* Motor constants, SI units (src/motor.rs).                                                  */
/* MotorParams::paper_motor_1/2: Table 1 of the paper as printed (B in N m s/rad).            */
/* MotorParams::platform_motor_1/2: the same with B read as mN m s/rad (B x 1e-3), the        */
/* motors of the simulated platform and of DriveParams::platform.                     */
/* ------------------------------------------------------------------------------------------ */
typedef struct {
    double r;  /* resistance R, ohm */
    double l;  /* inductance L, H */
    double kv; /* back-EMF constant Kv, V/(rad/s) */
    double kt; /* torque constant Kt, N m/A */
    double b;  /* viscous friction B, N m/(rad/s) */
    double c;  /* Coulomb friction C, N m (not part of the linear model) */
    double j;  /* inertia J, kg m^2 */
} peer_motor;

static const peer_motor PAPER_MOTOR_1 = {8.062, 51.13e-3, 0.1196, 0.1196, 0.3711, 0.01901, 6.1016e-4};
static const peer_motor PAPER_MOTOR_2 = {8.099, 45.6e-3, 0.1192, 0.1192, 0.5943, 0.01573, 6.0825e-4};
static const peer_motor PLATFORM_MOTOR_1 = {8.062, 51.13e-3, 0.1196, 0.1196, 0.3711e-3, 0.01901, 6.1016e-4};
static const peer_motor PLATFORM_MOTOR_2 = {8.099, 45.6e-3, 0.1192, 0.1192, 0.5943e-3, 0.01573, 6.0825e-4};

/* Everything up to the kernels (discretisation, coefficients, inputs) is compiled without FMA
 * contraction in every build, so all three builds time their kernels on bit-identical
 * matrices and inputs; only the kernels themselves see the build's contraction setting. */
#pragma GCC push_options
#pragma GCC optimize("fp-contract=off")

/* ------------------------------------------------------------------------------------------ */
/* Zero-order hold of x' = A x + B u, x = [i, w], u = [V, T_load]:                            */
/*   A = [[-R/L, -Kv/L], [Kt/J, -B/J]],  B = [[1/L, 0], [0, -1/J]]                            */
/*   Ad = e^(A Ts),  Bd = (integral_0^Ts e^(A t) dt) B                                        */
/* by scaling and squaring of a Taylor series of both, in the order of                        */
/* src/discretise.rs `exp_and_integral` (a 2x2 product has two terms per entry, so any         */
/* product order rounds the same). Row-major: m[0] = m11, m[1] = m12, m[2] = m21, m[3] = m22. */
/* ------------------------------------------------------------------------------------------ */
typedef struct { double m[4]; } mat2;

static inline mat2 mat2_mul(mat2 a, mat2 b) {
    mat2 c;
    c.m[0] = a.m[0] * b.m[0] + a.m[1] * b.m[2];
    c.m[1] = a.m[0] * b.m[1] + a.m[1] * b.m[3];
    c.m[2] = a.m[2] * b.m[0] + a.m[3] * b.m[2];
    c.m[3] = a.m[2] * b.m[1] + a.m[3] * b.m[3];
    return c;
}
static inline mat2 mat2_scale(mat2 a, double s) {
    for (int k = 0; k < 4; k++) a.m[k] *= s;
    return a;
}
static inline mat2 mat2_add(mat2 a, mat2 b) {
    for (int k = 0; k < 4; k++) a.m[k] += b.m[k];
    return a;
}
/* induced 1-norm, the largest absolute column sum (NaN if an entry is NaN) */
static inline double mat2_norm1(mat2 a) {
    double c0 = (0.0 + fabs(a.m[0])) + fabs(a.m[2]);
    double c1 = (0.0 + fabs(a.m[1])) + fabs(a.m[3]);
    if (isnan(c0)) return c0;
    double best = c0 > 0.0 ? c0 : 0.0;
    if (isnan(c1)) return c1;
    return c1 > best ? c1 : best;
}

static inline void exp_and_integral(mat2 a, double h, mat2 *e_out, mat2 *w_out) {
    const mat2 eye = {{1.0, 0.0, 0.0, 1.0}};
    double hs = h;
    unsigned squarings = 0;
    while (mat2_norm1(mat2_scale(a, hs)) > 0.5 && squarings < 1100) {
        hs *= 0.5;
        squarings++;
    }
    mat2 x = mat2_scale(a, hs), e = eye, w = eye, term = eye;
    for (unsigned k = 1; k < 40; k++) {
        term = mat2_scale(mat2_mul(term, x), 1.0 / (double)k);
        mat2 term_w = mat2_scale(term, 1.0 / (double)(k + 1));
        e = mat2_add(e, term);
        w = mat2_add(w, term_w);
        if (mat2_norm1(term) <= DBL_EPSILON * 1e-3 * mat2_norm1(e)) break;
    }
    w = mat2_scale(w, hs);
    for (unsigned s = 0; s < squarings; s++) {
        w = mat2_add(w, mat2_mul(e, w));
        e = mat2_mul(e, e);
    }
    *e_out = e;
    *w_out = w;
}

typedef struct { mat2 ad, bd; } peer_zoh;

static inline peer_zoh motor_zoh(const peer_motor *p, double ts) {
    mat2 a = {{-p->r / p->l, -p->kv / p->l, p->kt / p->j, -p->b / p->j}};
    mat2 b = {{1.0 / p->l, 0.0, 0.0, -1.0 / p->j}};
    peer_zoh z;
    mat2 w;
    exp_and_integral(a, ts, &z.ad, &w);
    z.bd = mat2_mul(w, b);
    return z;
}

/* ------------------------------------------------------------------------------------------ */
/* The observers' Q-filter G/(s+G):  y[k] = a y[k-1] + b0 u[k] + b1 u[k-1]  (LowPass::new).  */
/* ------------------------------------------------------------------------------------------ */
typedef struct { double a, b0, b1; } peer_lowpass;

static inline peer_lowpass lowpass_zoh(double g, double ts) {
    double a = exp(-(g * ts));
    peer_lowpass f = {a, 1.0 - a, 0.0};
    return f;
}
static inline peer_lowpass lowpass_tustin(double g, double ts) {
    double x = g * ts;
    double a = (2.0 - x) / (2.0 + x);
    double b = (1.0 - a) / 2.0;
    peer_lowpass f = {a, b, b};
    return f;
}

/* ------------------------------------------------------------------------------------------ */
/* Inputs: benches/common.rs `uniform` (xorshift64*, uniform in [lo, hi)).                    */
/* ------------------------------------------------------------------------------------------ */
#define PEER_BUF 4096u /* samples per bench iteration (benches/common.rs BUF) */
#define PEER_SEED_A 0x9E3779B97F4A7C15ull
#define PEER_SEED_B 0x2545F4914F6CDD1Dull

static inline void peer_uniform(double *out, size_t n, double lo, double hi, uint64_t seed) {
    uint64_t s = seed;
    for (size_t k = 0; k < n; k++) {
        s ^= s >> 12;
        s ^= s << 25;
        s ^= s >> 27;
        double u = (double)((s * 2685821657736338717ull) >> 11) * (1.0 / 9007199254740992.0);
        out[k] = lo + (hi - lo) * u;
    }
}

#pragma GCC pop_options

/* 64-byte aligned, zeroed */
static inline double *peer_alloc(size_t n) {
    void *p = NULL;
    if (posix_memalign(&p, 64, n * sizeof(double)) != 0) {
        fprintf(stderr, "out of memory\n");
        exit(2);
    }
    memset(p, 0, n * sizeof(double));
    return (double *)p;
}

/* ------------------------------------------------------------------------------------------ */
/* Timing, the way criterion reports it: warm up, then SAMPLES samples, each of `iters`       */
/* back-to-back iterations (iters chosen in the warm-up so one sample takes about SAMPLE_MS), */
/* and the median over the samples of (sample time / iters / elements per iteration).         */
/* PEER_SAMPLES, PEER_SAMPLE_MS and PEER_WARMUP_MS in the environment override the defaults.  */
/* ------------------------------------------------------------------------------------------ */
typedef double (*peer_iter_fn)(void *ctx); /* one bench iteration; returns its checksum */

static volatile double peer_sink; /* every iteration's checksum is stored here */

static inline double peer_now_ns(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec * 1e9 + (double)t.tv_nsec;
}

static inline int peer_cmp(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static inline long peer_env(const char *name, long dflt) {
    const char *v = getenv(name);
    if (!v || !*v) return dflt;
    long x = strtol(v, NULL, 10);
    return x > 0 ? x : dflt;
}

typedef struct { double median_ns, min_ns, max_ns; long samples, iters; } peer_timing;

static inline peer_timing peer_time(peer_iter_fn f, void *ctx, double elements) {
    const long samples = peer_env("PEER_SAMPLES", 50);
    const double sample_ns = 1e6 * (double)peer_env("PEER_SAMPLE_MS", 10);
    const double warmup_ns = 1e6 * (double)peer_env("PEER_WARMUP_MS", 500);
    /* warm-up: run for warmup_ns, estimate the time of one iteration */
    long n = 0;
    double t0 = peer_now_ns(), t = t0;
    while (t - t0 < warmup_ns || n < 3) {
        peer_sink = f(ctx);
        n++;
        t = peer_now_ns();
    }
    long iters = (long)(sample_ns / ((t - t0) / (double)n));
    if (iters < 1) iters = 1;
    double *per = malloc(sizeof(double) * (size_t)samples);
    if (!per) exit(2);
    for (long s = 0; s < samples; s++) {
        double a = peer_now_ns();
        for (long k = 0; k < iters; k++) peer_sink = f(ctx);
        double b = peer_now_ns();
        per[s] = (b - a) / (double)iters / elements;
    }
    qsort(per, (size_t)samples, sizeof(double), peer_cmp);
    peer_timing r;
    r.median_ns = samples % 2 ? per[samples / 2] : 0.5 * (per[samples / 2 - 1] + per[samples / 2]);
    r.min_ns = per[0];
    r.max_ns = per[samples - 1];
    r.samples = samples;
    r.iters = iters;
    free(per);
    return r;
}

/* the crate's clamp (src/real.rs `clamp`): by comparisons, NaN stays NaN */
static inline double clampd(double x, double lo, double hi) { return x > hi ? hi : (x < lo ? lo : x); }

/* one line per kernel, tab-separated: name, flags, median ns per element, then details */
static inline void peer_report(const char *name, peer_timing t, double checksum) {
    printf("%s\t%s\t%.3f\tmin=%.3f max=%.3f samples=%ld iters=%ld\tchecksum=%.17g\n", name,
           PEER_FLAGS, t.median_ns, t.min_ns, t.max_ns, t.samples, t.iters, checksum);
    fflush(stdout);
}

#endif
