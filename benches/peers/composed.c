/* C peer of benches/composed.rs: a closed loop composed of two motors, two disturbance
 * observers with the viscous friction taken off, a signed torque-difference PD in volts and two
 * PI speed loops with that PD as an extra voltage term, f64, 10^4 steps at 1 kHz:
 *
 *   two motors   Motor::step, MotorParams::paper_motor_1 (left) and _2 (right), Ts = 1 ms, ZOH
 *   two DOBs     DisturbanceObserver::step, the motor's Kt and J, G = 200 rad/s, ZOH;
 *                T_i = T^_i - B_i w_i
 *   PD in volts  TorquePdController::step: Kp 20, Kd 0.01, tau = 0, no dead band, +-24 V;
 *                the left wheel gets -u, the right +u
 *   two PIs      SpeedController::step_with_voltage: Kp 100, Ki 1000, feedforward R_i/Kt_i,
 *                conditional-integration anti-windup, +-24 V
 *
 * Scenario: speed reference 0 until 0.1 s, then 0.2 rad/s; load 0.02 N m on the left motor
 * from 2 s, 0.03 N m on the right from 6 s; checksum sum_k (w_left + w_right). The arithmetic
 * follows the crate's step functions in their order and association (it is the loop
 * `by_hand` of composed.rs), so at -O3 and at -O3 -march=native -ffp-contract=off the result
 * is bit-identical to the crate's (`cargo bench --bench composed -- --check`). Every gain and
 * limit is a run-time value in co_params, as the crate's types hold them (a program that
 * reads its configuration has them so; with compile-time constants the compiler would fold
 * Ki Ts = 1 and the limits into the code).
 *
 *   ./composed          time one whole 10^4-step run, median ns per step
 *   ./composed check    the run's checksum and final state, 17 significant digits
 */
#include "peers.h"

#define NSTEP 10000
#define TS 1e-3

typedef struct {
    double ad1[4], bd1[4], ad2[4], bd2[4]; /* motors, row-major */
    double b0, na;                         /* the Q-filter: b0 = 1 - a, na = -a */
    double kt1, jg1, bv1, kt2, jg2, bv2;   /* observers: Kt, J G, viscous B */
    double band, kpd, d_pole, d_gain, ulim; /* PD: dead band, Kp, tau/(tau+Ts), Kd/(tau+Ts), limit */
    double kp, ki_ts, vlo, vhi;            /* PI: Kp, Ki Ts, limits */
    double kff1, kff2;                     /* PI feedforward R/Kt */
} co_params;

typedef struct { double cs, i1, w1, i2, w2, t1, t2, v1, v2; } co_final;

/* SpeedController::step_with_voltage */
static inline double pi_step(const co_params *c, double *integ, double ref, double w, double torque, double kff,
                             double extra) {
    const double kp = c->kp, ki_ts = c->ki_ts, lo = c->vlo, hi = c->vhi;
    double e = ref - w;
    double ff = kff * torque;
    double p = kp * e;
    double adv = clampd(*integ + ki_ts * e, lo, hi);
    double trial = ((p + adv) + ff) + extra;
    int winding = (trial > hi && e > 0.0) || (trial < lo && e < 0.0);
    *integ = winding ? clampd(*integ, lo, hi) : adv;
    return clampd(((p + *integ) + ff) + extra, lo, hi);
}

PEER_NOINLINE static co_final run(const co_params *c) {
    double i1 = 0, w1 = 0, i2 = 0, w2 = 0, y1 = 0, y2 = 0, deriv = 0, d_prev = 0;
    double integ1 = 0, integ2 = 0, t1 = 0, t2 = 0, v1 = 0, v2 = 0, cs = 0;
    for (int k = 0; k < NSTEP; k++) {
        double t = (double)k * TS;
        double tl1 = t >= 2.0 ? 0.02 : 0.0, tl2 = t >= 6.0 ? 0.03 : 0.0, wref = t >= 0.1 ? 0.2 : 0.0;
        /* DisturbanceObserver::step (ZOH), then the viscous term */
        double jw1 = c->jg1 * w1;
        y1 = c->b0 * (c->kt1 * i1 + jw1) - c->na * y1;
        t1 = (y1 - jw1) - c->bv1 * w1;
        double jw2 = c->jg2 * w2;
        y2 = c->b0 * (c->kt2 * i2 + jw2) - c->na * y2;
        t2 = (y2 - jw2) - c->bv2 * w2;
        /* TorquePdController::step */
        double d = t1 - t2;
        deriv = c->d_pole * deriv + c->d_gain * (d - d_prev);
        d_prev = d;
        double u = fabs(d) > c->band ? clampd(c->kpd * d + deriv, -c->ulim, c->ulim) : 0.0;
        /* SpeedController::step_with_voltage, each wheel */
        v1 = pi_step(c, &integ1, wref, w1, t1, c->kff1, -u);
        v2 = pi_step(c, &integ2, wref, w2, t2, c->kff2, u);
        /* Motor::step */
        double ni1 = (c->ad1[0] * i1 + c->ad1[1] * w1) + (c->bd1[0] * v1 + c->bd1[1] * tl1);
        double nw1 = (c->ad1[2] * i1 + c->ad1[3] * w1) + (c->bd1[2] * v1 + c->bd1[3] * tl1);
        double ni2 = (c->ad2[0] * i2 + c->ad2[1] * w2) + (c->bd2[0] * v2 + c->bd2[1] * tl2);
        double nw2 = (c->ad2[2] * i2 + c->ad2[3] * w2) + (c->bd2[2] * v2 + c->bd2[3] * tl2);
        i1 = ni1; w1 = nw1; i2 = ni2; w2 = nw2;
        cs += w1 + w2;
    }
    co_final f = {cs, i1, w1, i2, w2, t1, t2, v1, v2};
    return f;
}

static double co_iter(void *ctx) { return run((const co_params *)ctx).cs; }

#pragma GCC push_options
#pragma GCC optimize("fp-contract=off")
static co_params setup(void) {
    const peer_motor *m1 = &PAPER_MOTOR_1, *m2 = &PAPER_MOTOR_2;
    co_params c;
    peer_zoh z1 = motor_zoh(m1, TS), z2 = motor_zoh(m2, TS);
    memcpy(c.ad1, z1.ad.m, sizeof c.ad1);
    memcpy(c.bd1, z1.bd.m, sizeof c.bd1);
    memcpy(c.ad2, z2.ad.m, sizeof c.ad2);
    memcpy(c.bd2, z2.bd.m, sizeof c.bd2);
    const double g = 200.0;
    peer_lowpass f = lowpass_zoh(g, TS);
    c.b0 = f.b0; c.na = -f.a;
    c.kt1 = m1->kt; c.jg1 = m1->j * g; c.bv1 = m1->b;
    c.kt2 = m2->kt; c.jg2 = m2->j * g; c.bv2 = m2->b;
    const double tau = 0.0;
    c.band = 0.0; c.kpd = 20.0; c.d_pole = tau / (tau + TS); c.d_gain = 0.01 / (tau + TS); c.ulim = 24.0;
    c.kp = 100.0; c.ki_ts = 1000.0 * TS; c.vlo = -24.0; c.vhi = 24.0;
    c.kff1 = m1->r / m1->kt; c.kff2 = m2->r / m2->kt;
    return c;
}
#pragma GCC pop_options

int main(int argc, char **argv) {
    co_params c = setup();
    if (argc > 1 && strcmp(argv[1], "check") == 0) {
        co_final f = run(&c);
        printf("flags %s\n", PEER_FLAGS);
        printf("composed 10^4 steps: checksum sum(wL+wR) %.17e\n", f.cs);
        printf("final iL wL iR wR %.17e %.17e %.17e %.17e\n", f.i1, f.w1, f.i2, f.w2);
        printf("final TL TR VL VR %.17e %.17e %.17e %.17e\n", f.t1, f.t2, f.v1, f.v2);
        return 0;
    }
    peer_report("composed_loop_f64", peer_time(co_iter, &c, NSTEP), co_iter(&c));
    return 0;
}
