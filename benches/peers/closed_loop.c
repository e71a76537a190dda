/* C peer of a linear closed loop built from the crate's parts, f64, 10^4 steps at 1 kHz:
 *
 *   two motors   Motor::step, MotorParams::platform_motor_1 (left) and _2 (right),
 *                Ts = 1 ms, zero-order hold (Ad, Bd computed at start-up, peers.h)
 *   two DOBs     DisturbanceObserver::step, the motor's Kt and J, G = 10 rad/s, Tustin
 *                Q-filter (the observer settings of DriveParams::platform)
 *   PD on dT     TorqueDiffController::step on the two estimates (ErrorMode::Paper):
 *                dead band 3 mN m, Kp 800, Kd 5, tau_d 20 ms, limit 40 rad/s, split
 *                k_high 0.85 / k_low 0.15 (platform's torque settings)
 *   two PIs      SpeedController::step with conditional-integration anti-windup and the
 *                feedforward R/Kt of the wheel's estimate: Kp 0.15, Ki 3, +-12 V
 *                (platform's speed settings)
 *
 * Scenario: speed reference 0 until 0.1 s, then 40 rad/s (motor side) for both wheels, each
 * lowered by its share of the torque-difference output; load torque 0.02 N m on the left
 * motor from 2 s, 0.03 N m on the right from 6 s; 10 s in all. Each step reads the state
 * (i, w) of both motors, runs both DOBs, the torque-difference controller, both PIs, and
 * steps both motors with the PI voltages; checksum sum_k (w_left + w_right).
 *
 * There is no Rust bench of exactly this loop: benches/closed_loop.rs times the crate's whole
 * control period (DriveController with rolling-torque observers, fault detection and terrain
 * estimation, seeded sensors, and the nonlinear robot plant), which is much more work. The
 * arithmetic here follows the crate's step functions in their order and association, so a
 * loop of those crate calls gives the same numbers (README.md, "Agreement with the crate").
 * Differences from the crate: no finiteness checks (the crate tests one value per call), and
 * the reference reductions are subtracted from the reference directly (DriveController also
 * limits a reduction to the reference's magnitude and schedules it with speed).
 *
 *   ./closed_loop          time one whole 10^4-step run, median ns per step
 *   ./closed_loop check    the run's final state and checksum, 17 significant digits
 */
#include "peers.h"

#define NSTEP 10000
#define TS 1e-3

typedef struct {
    /* motors */
    double ad1[4], bd1[4], ad2[4], bd2[4];
    /* observers: -a, b0, b1, Kt, J G */
    double na, b0, b1, kt1, jg1, kt2, jg2;
    /* torque difference: dead band, Kp, tau/(tau+Ts), Kd/(tau+Ts), limit, k_high, k_low */
    double db, tkp, d_pole, d_gain, umax, kh, kl;
    /* PI: Kp, Ki Ts, feedforward R/Kt per wheel, limits */
    double kp, ki_ts, kff1, kff2, vmin, vmax;
} cl_params;

typedef struct { double i1, w1, i2, w2, t1, t2, v1, v2, integ1, integ2, deriv; } cl_final;

/* SpeedController::compute_within */
static inline double pi_step(double *integ, double ref, double w, double torque, double kp, double ki_ts,
                             double kff, double lo, double hi) {
    double e = ref - w;
    double ff = kff * torque;
    double p = kp * e;
    double adv = clampd(*integ + ki_ts * e, lo, hi);
    double trial = p + adv + ff;
    int winding = (trial > hi && e > 0.0) || (trial < lo && e < 0.0);
    double integral = winding ? clampd(*integ, lo, hi) : adv;
    *integ = integral;
    return clampd(p + integral + ff, lo, hi);
}

PEER_NOINLINE static double run(const cl_params *c, cl_final *fin) {
    double i1 = 0, w1 = 0, i2 = 0, w2 = 0;         /* motor states */
    double y1 = 0, up1 = 0, y2 = 0, up2 = 0;       /* observer filter states y, u[k-1] */
    double deriv = 0, m_prev = 0;                  /* torque-difference derivative state */
    double integ1 = 0, integ2 = 0;                 /* PI integrals */
    double t1 = 0, t2 = 0, v1 = 0, v2 = 0, cs = 0;
    for (int k = 0; k < NSTEP; k++) {
        double t = (double)k * TS;
        double tl1 = t >= 2.0 ? 0.02 : 0.0, tl2 = t >= 6.0 ? 0.03 : 0.0, wref = t >= 0.1 ? 40.0 : 0.0;

        /* DisturbanceObserver::step, Tustin (LowPass::peek with the u[k-1] term) */
        double jw1 = c->jg1 * w1, u1 = c->kt1 * i1 + jw1;
        y1 = (c->b1 * up1 + c->b0 * u1) - c->na * y1;
        up1 = u1;
        t1 = y1 - jw1;
        double jw2 = c->jg2 * w2, u2 = c->kt2 * i2 + jw2;
        y2 = (c->b1 * up2 + c->b0 * u2) - c->na * y2;
        up2 = u2;
        t2 = y2 - jw2;

        /* TorqueDiffController::step (WheelPair::compare, ErrorMode::Paper) */
        double diff = t1 - t2, m = fabs(diff);
        deriv = c->d_pole * deriv + c->d_gain * (m - m_prev);
        m_prev = m;
        int active = m > c->db;
        double err = active ? m : 0.0;
        double prop = c->tkp * err;
        double out = active ? clampd(prop + deriv, 0.0, c->umax) : 0.0;
        double high = c->kh * out, low = c->kl * out;
        /* the wheel with more reaction torque gets the smaller reduction */
        double red1 = diff > 0.0 ? low : high, red2 = diff > 0.0 ? high : low;

        /* SpeedController::step, each wheel, with its estimate as feedforward */
        v1 = pi_step(&integ1, wref - red1, w1, t1, c->kp, c->ki_ts, c->kff1, c->vmin, c->vmax);
        v2 = pi_step(&integ2, wref - red2, w2, t2, c->kp, c->ki_ts, c->kff2, c->vmin, c->vmax);

        /* Motor::step */
        double ni1 = (c->ad1[0] * i1 + c->ad1[1] * w1) + (c->bd1[0] * v1 + c->bd1[1] * tl1);
        double nw1 = (c->ad1[2] * i1 + c->ad1[3] * w1) + (c->bd1[2] * v1 + c->bd1[3] * tl1);
        double ni2 = (c->ad2[0] * i2 + c->ad2[1] * w2) + (c->bd2[0] * v2 + c->bd2[1] * tl2);
        double nw2 = (c->ad2[2] * i2 + c->ad2[3] * w2) + (c->bd2[2] * v2 + c->bd2[3] * tl2);
        i1 = ni1; w1 = nw1; i2 = ni2; w2 = nw2;
        cs += w1 + w2;
    }
    cl_final f = {i1, w1, i2, w2, t1, t2, v1, v2, integ1, integ2, deriv};
    *fin = f;
    return cs;
}

typedef struct { cl_params p; cl_final f; } cl_ctx;
static double cl_iter(void *ctx) {
    cl_ctx *c = (cl_ctx *)ctx;
    return run(&c->p, &c->f);
}

#pragma GCC push_options
#pragma GCC optimize("fp-contract=off")
static cl_params setup(void) {
    const peer_motor *m1 = &PLATFORM_MOTOR_1, *m2 = &PLATFORM_MOTOR_2;
    cl_params c;
    peer_zoh z1 = motor_zoh(m1, TS), z2 = motor_zoh(m2, TS);
    memcpy(c.ad1, z1.ad.m, sizeof c.ad1);
    memcpy(c.bd1, z1.bd.m, sizeof c.bd1);
    memcpy(c.ad2, z2.ad.m, sizeof c.ad2);
    memcpy(c.bd2, z2.bd.m, sizeof c.bd2);
    const double g = 10.0;
    peer_lowpass f = lowpass_tustin(g, TS);
    c.na = -f.a; c.b0 = f.b0; c.b1 = f.b1;
    c.kt1 = m1->kt; c.jg1 = m1->j * g;
    c.kt2 = m2->kt; c.jg2 = m2->j * g;
    const double tau = 0.02, kd = 5.0, den = tau + TS;
    c.db = 0.003; c.tkp = 800.0; c.d_pole = tau / den; c.d_gain = kd / den;
    c.umax = 40.0; c.kh = 0.85; c.kl = 0.15;
    c.kp = 0.15; c.ki_ts = 3.0 * TS;
    c.kff1 = m1->r / m1->kt; c.kff2 = m2->r / m2->kt;
    c.vmin = -12.0; c.vmax = 12.0;
    return c;
}
#pragma GCC pop_options

int main(int argc, char **argv) {
    cl_ctx c;
    c.p = setup();
    const double cs = run(&c.p, &c.f);
    if (argc > 1 && strcmp(argv[1], "check") == 0) {
        printf("flags %s\n", PEER_FLAGS);
        printf("platform_motor_1 Ts=1e-3 zoh Ad %.17g %.17g %.17g %.17g\n", c.p.ad1[0], c.p.ad1[1], c.p.ad1[2], c.p.ad1[3]);
        printf("platform_motor_1 Ts=1e-3 zoh Bd %.17g %.17g %.17g %.17g\n", c.p.bd1[0], c.p.bd1[1], c.p.bd1[2], c.p.bd1[3]);
        printf("platform_motor_2 Ts=1e-3 zoh Ad %.17g %.17g %.17g %.17g\n", c.p.ad2[0], c.p.ad2[1], c.p.ad2[2], c.p.ad2[3]);
        printf("platform_motor_2 Ts=1e-3 zoh Bd %.17g %.17g %.17g %.17g\n", c.p.bd2[0], c.p.bd2[1], c.p.bd2[2], c.p.bd2[3]);
        printf("closed_loop 10^4 steps: sum(w1+w2) %.17g\n", cs);
        printf("final i1 w1 i2 w2 %.17g %.17g %.17g %.17g\n", c.f.i1, c.f.w1, c.f.i2, c.f.w2);
        printf("final T1 T2 V1 V2 %.17g %.17g %.17g %.17g\n", c.f.t1, c.f.t2, c.f.v1, c.f.v2);
        printf("final I1 I2 D %.17g %.17g %.17g\n", c.f.integ1, c.f.integ2, c.f.deriv);
        return 0;
    }
    peer_report("closed_loop_linear_f64", peer_time(cl_iter, &c, NSTEP), cs);
    return 0;
}
