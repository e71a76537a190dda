/* C peers of the single-kernel criterion benches, f64, on the benches' own inputs:
 *
 *   motor_step_f64     benches/motor.rs      group motor_step_f64 (library, raw_scalar)
 *   dob_seq_f64        benches/observers.rs  group dob_seq_f64
 *   dob_seq_ay_f64     the same recurrence in the association a*y + b0*u (no Rust bench)
 *   fma_floor_f64      benches/observers.rs  dob_seq_f64/fma_floor (`--features fma`)
 *   rtob_seq_f64       benches/observers.rs  group rtob_seq_f64
 *   dob_bank_1024_f64  benches/observers.rs  group dob_bank_1024_f64
 *
 * Motor: MotorParams::paper_motor_1, Ts = 1e-4 s, zero-order hold. Observers: the same motor's
 * Kt and J, G = 500 rad/s, Ts = 1e-4 s, zero-order-hold Q-filter (b1 = 0). One iteration is
 * 4096 dependent steps (the bank: 4 rows of 1024 lanes), the state carries over from one
 * iteration to the next as in the Rust benches, and the time is reported per step (per
 * observer-step for the bank).
 *
 *   ./kernels          time every kernel, one tab-separated line each:
 *                      name  flags  median_ns  details  checksum
 *   ./kernels check    print the deterministic results (from a fresh state, one iteration)
 *                      with 17 significant digits, for comparison with the Rust crate
 *
 * The checksum on each timing line is that deterministic value: the same in every build
 * without FMA contraction, and equal to what the crate computes (see README.md).
 */
#include "peers.h"

#define LANES 1024u
#define ROWS 4u

/* ------------------------------------------------------------------------------------------ */
/* Motor::step (src/motor.rs):                                                                */
/*   i' = (ad11 i + ad12 w) + (bd11 V + bd12 T),  w' = (ad21 i + ad22 w) + (bd21 V + bd22 T)  */
/* same association as the crate. Difference: the crate also tests i' + w' for finiteness     */
/* (one subtraction and one compare per step, off the dependency chain); C does not.          */
/* ------------------------------------------------------------------------------------------ */
typedef struct {
    double ad[4], bd[4];
    double x0, x1;
    const double *v, *tl;
} motor_ctx;

PEER_NOINLINE static double motor_seq(motor_ctx *c) {
    const double a00 = c->ad[0], a01 = c->ad[1], a10 = c->ad[2], a11 = c->ad[3];
    const double b00 = c->bd[0], b01 = c->bd[1], b10 = c->bd[2], b11 = c->bd[3];
    const double *restrict v = c->v, *restrict tl = c->tl;
    double x0 = c->x0, x1 = c->x1, cs = 0.0;
    for (unsigned k = 0; k < PEER_BUF; k++) {
        double n0 = (a00 * x0 + a01 * x1) + (b00 * v[k] + b01 * tl[k]);
        double n1 = (a10 * x0 + a11 * x1) + (b10 * v[k] + b11 * tl[k]);
        x0 = n0;
        x1 = n1;
        cs += x0 + x1;
    }
    c->x0 = x0;
    c->x1 = x1;
    return cs;
}
static double motor_iter(void *c) { return motor_seq((motor_ctx *)c); }

/* ------------------------------------------------------------------------------------------ */
/* DisturbanceObserver::step and RollingTorqueObserver::step with a zero-order-hold filter   */
/* (the observer's compute_with::<false>, i.e. LowPass::peek_without_prev, b1 = 0):           */
/*   jw = (J G) w;  u = Kt i + (jw - f);  y = b0 u - (-a) y;  T = y - jw                      */
/* with f = 0 for the disturbance observer (x - 0.0 == x exactly, so C writes Kt i + jw) and  */
/* f = B w for the viscous rolling torque observer. Same association as the crate. The crate  */
/* evaluates its friction model B w + C sgn_e(w) with C = 0 (the Coulomb part adds +-0, which */
/* does not change the sum) and tests T for finiteness; C does neither.                       */
/* ------------------------------------------------------------------------------------------ */
typedef struct {
    double na, b0, kt, jg, bv;
    double y;
    const double *i, *w;
} dob_ctx;

PEER_NOINLINE static double dob_seq(dob_ctx *c) {
    const double na = c->na, b0 = c->b0, kt = c->kt, jg = c->jg;
    const double *restrict i = c->i, *restrict w = c->w;
    double y = c->y, cs = 0.0;
    for (unsigned k = 0; k < PEER_BUF; k++) {
        double jw = jg * w[k];
        double u = kt * i[k] + jw;
        y = b0 * u - na * y;
        cs += y - jw;
    }
    c->y = y;
    return cs;
}
static double dob_iter(void *c) { return dob_seq((dob_ctx *)c); }

/* The same recurrence written y = a y + b0 u: bit-identical to dob_seq without contraction
 * (a y == -((-a) y) exactly), but under FMA contraction GCC fuses it as fma(a, y, b0 u), one
 * FMA on the loop-carried chain, where dob_seq's b0 u - (-a) y becomes fms(b0, u, (-a) y), a
 * multiply and an FMA on the chain. Not a crate kernel: it shows what the association costs
 * or saves once contraction is allowed. */
PEER_NOINLINE static double dob_seq_ay(dob_ctx *c) {
    const double a = -c->na, b0 = c->b0, kt = c->kt, jg = c->jg;
    const double *restrict i = c->i, *restrict w = c->w;
    double y = c->y, cs = 0.0;
    for (unsigned k = 0; k < PEER_BUF; k++) {
        double jw = jg * w[k];
        double u = kt * i[k] + jw;
        y = a * y + b0 * u;
        cs += y - jw;
    }
    c->y = y;
    return cs;
}
static double dob_ay_iter(void *c) { return dob_seq_ay((dob_ctx *)c); }

/* One fused multiply-add on the loop-carried chain per step, y = fma(a, y, i[k]): the latency
 * floor of any observer step where the target has FMA (the -march=native build; elsewhere
 * fma() is a library call). Not an observer: the yardstick of one. */
PEER_NOINLINE static double fma_floor(dob_ctx *c) {
    const double a = -c->na;
    const double *restrict i = c->i;
    double y = c->y, cs = 0.0;
    for (unsigned k = 0; k < PEER_BUF; k++) {
        y = fma(a, y, i[k]);
        cs += y;
    }
    c->y = y;
    return cs;
}
static double fma_floor_iter(void *c) { return fma_floor((dob_ctx *)c); }

PEER_NOINLINE static double rtob_seq(dob_ctx *c) {
    const double na = c->na, b0 = c->b0, kt = c->kt, jg = c->jg, bv = c->bv;
    const double *restrict i = c->i, *restrict w = c->w;
    double y = c->y, cs = 0.0;
    for (unsigned k = 0; k < PEER_BUF; k++) {
        double jw = jg * w[k];
        double u = kt * i[k] + (jw - bv * w[k]);
        y = b0 * u - na * y;
        cs += y - jw;
    }
    c->y = y;
    return cs;
}
static double rtob_iter(void *c) { return rtob_seq((dob_ctx *)c); }

/* ------------------------------------------------------------------------------------------ */
/* DisturbanceObserverBank<f64, 1024>::step, zero-order hold (the `lanes` loop with           */
/* PREV = false): per lane the single observer's arithmetic, in the same association. The C   */
/* loop keeps one state array and writes the estimates to `out` (like the bench's raw_scalar  */
/* loop); the crate double-buffers its state and adds the estimates into eight running sums   */
/* for its finiteness check (one more add per lane). A compiler barrier after each row stands */
/* for the bench's black_box(out).                                                            */
/* Layout: one block, the arrays placed so that no load of a row is 4 KiB apart from a        */
/* recent store (state at 0 mod 4 KiB, out at 2 KiB, current rows at 1 KiB, speed rows at     */
/* 3 KiB).                                                                                    */
/* ------------------------------------------------------------------------------------------ */
typedef struct {
    double na, b0, kt, jg;
    double *block;
    double *ys, *out;       /* LANES each */
    const double *i, *w;    /* ROWS x LANES each, row-major */
} bank_ctx;

PEER_NOINLINE static void bank_rows(bank_ctx *c, unsigned r0, unsigned r1) {
    const double na = c->na, b0 = c->b0, kt = c->kt, jg = c->jg;
    double *restrict ys = c->ys, *restrict out = c->out;
    for (unsigned r = r0; r < r1; r++) {
        const double *restrict ir = c->i + (size_t)r * LANES;
        const double *restrict wr = c->w + (size_t)r * LANES;
        for (unsigned m = 0; m < LANES; m++) {
            double jw = jg * wr[m];
            double u = kt * ir[m] + jw;
            double y = b0 * u - na * ys[m];
            ys[m] = y;
            out[m] = y - jw;
        }
        PEER_CLOBBER();
    }
}
static double bank_iter(void *c) {
    bank_ctx *b = (bank_ctx *)c;
    bank_rows(b, 0, ROWS);
    return b->out[0];
}

/* ------------------------------------------------------------------------------------------ */

static double motor_check(motor_ctx *c) {
    c->x0 = 0.0;
    c->x1 = 0.0;
    return motor_seq(c);
}
static double dob_check(dob_ctx *c, double (*k)(dob_ctx *)) {
    c->y = 0.0;
    return k(c);
}
static double bank_check(bank_ctx *c) {
    memset(c->ys, 0, LANES * sizeof(double));
    double cs = 0.0;
    for (unsigned r = 0; r < ROWS; r++) {
        bank_rows(c, r, r + 1);
        for (unsigned m = 0; m < LANES; m++) cs += c->out[m];
    }
    return cs;
}

int main(int argc, char **argv) {
    const int check = argc > 1 && strcmp(argv[1], "check") == 0;

    /* inputs of benches/motor.rs and benches/observers.rs */
    double *v = peer_alloc(PEER_BUF), *tl = peer_alloc(PEER_BUF);
    double *cur = peer_alloc(PEER_BUF), *spd = peer_alloc(PEER_BUF);
    peer_uniform(v, PEER_BUF, -12.0, 12.0, PEER_SEED_A);
    peer_uniform(tl, PEER_BUF, -0.05, 0.05, PEER_SEED_B);
    peer_uniform(cur, PEER_BUF, -2.0, 2.0, PEER_SEED_A);
    peer_uniform(spd, PEER_BUF, -50.0, 50.0, PEER_SEED_B);

    const peer_motor *p = &PAPER_MOTOR_1;
    const double ts = 1e-4, g = 500.0;
    peer_zoh z = motor_zoh(p, ts);
    peer_lowpass f = lowpass_zoh(g, ts);

    motor_ctx mc;
    memcpy(mc.ad, z.ad.m, sizeof mc.ad);
    memcpy(mc.bd, z.bd.m, sizeof mc.bd);
    mc.v = v;
    mc.tl = tl;

    dob_ctx dc = {-f.a, f.b0, p->kt, p->j * g, p->b, 0.0, cur, spd};

    /* the bank's block, see the layout note above (offsets in doubles; 512 doubles = 4 KiB) */
    bank_ctx bc = {-f.a, f.b0, p->kt, p->j * g, NULL, NULL, NULL, NULL, NULL};
    bc.block = peer_alloc(11136);
    bc.ys = bc.block;          /* [0, 1024)       0 mod 4 KiB */
    bc.out = bc.block + 1280;  /* [1280, 2304)    2 KiB       */
    double *bi = bc.block + 2688, *bw = bc.block + 7040; /* 1 KiB and 3 KiB, 4096 each */
    /* rows r of the bench: i[r*1024 + m], w[r*1024 + m] of the 4096-sample buffers */
    memcpy(bi, cur, PEER_BUF * sizeof(double));
    memcpy(bw, spd, PEER_BUF * sizeof(double));
    bc.i = bi;
    bc.w = bw;

    const double cs_motor = motor_check(&mc);
    const double x_motor[2] = {mc.x0, mc.x1};
    const double cs_dob = dob_check(&dc, dob_seq);
    const double y_dob = dc.y;
    const double cs_dob_ay = dob_check(&dc, dob_seq_ay);
    const double y_dob_ay = dc.y;
    const double cs_rtob = dob_check(&dc, rtob_seq);
    const double y_rtob = dc.y;
    const double cs_bank = bank_check(&bc);
    const double bank_y0 = bc.ys[0], bank_ylast = bc.ys[LANES - 1];

    if (check) {
        printf("flags %s\n", PEER_FLAGS);
        printf("paper_motor_1 Ts=1e-4 zoh Ad %.17g %.17g %.17g %.17g\n", z.ad.m[0], z.ad.m[1], z.ad.m[2], z.ad.m[3]);
        printf("paper_motor_1 Ts=1e-4 zoh Bd %.17g %.17g %.17g %.17g\n", z.bd.m[0], z.bd.m[1], z.bd.m[2], z.bd.m[3]);
        printf("lowpass zoh G=500 Ts=1e-4 a b0 %.17g %.17g\n", f.a, f.b0);
        printf("inputs v[0] v[4095] tl[4095] i[4095] w[4095] %.17g %.17g %.17g %.17g %.17g\n", v[0], v[PEER_BUF - 1],
               tl[PEER_BUF - 1], cur[PEER_BUF - 1], spd[PEER_BUF - 1]);
        printf("motor_step 4096 steps: sum(i+w) %.17g  x %.17g %.17g\n", cs_motor, x_motor[0], x_motor[1]);
        printf("dob_seq 4096 steps: sum(T) %.17g  y %.17g\n", cs_dob, y_dob);
        printf("dob_seq_ay 4096 steps: sum(T) %.17g  y %.17g\n", cs_dob_ay, y_dob_ay);
        printf("rtob_seq 4096 steps: sum(T) %.17g  y %.17g\n", cs_rtob, y_rtob);
        printf("dob_bank_1024 4 rows: sum(T) %.17g  y[0] %.17g  y[1023] %.17g\n", cs_bank, bank_y0, bank_ylast);
        return 0;
    }

    /* timed runs start from the state the check left, as the Rust benches start from theirs */
    peer_report("motor_step_f64", peer_time(motor_iter, &mc, PEER_BUF), cs_motor);
    peer_report("dob_seq_f64", peer_time(dob_iter, &dc, PEER_BUF), cs_dob);
    peer_report("dob_seq_ay_f64", peer_time(dob_ay_iter, &dc, PEER_BUF), cs_dob_ay);
    peer_report("rtob_seq_f64", peer_time(rtob_iter, &dc, PEER_BUF), cs_rtob);
    const double cs_floor = dob_check(&dc, fma_floor);
    peer_report("fma_floor_f64", peer_time(fma_floor_iter, &dc, PEER_BUF), cs_floor);
    peer_report("dob_bank_1024_f64", peer_time(bank_iter, &bc, (double)ROWS * LANES), cs_bank);
    free(v); free(tl); free(cur); free(spd); free(bc.block);
    return 0;
}
