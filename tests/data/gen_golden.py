#!/usr/bin/env python3
"""Golden data for terrain-observer's discretisation tests, from scipy (an independent tool).

Writes tests/data/cont2discrete.json:
  motors[name]          : Table 1 parameters exactly as printed (B in N·m·s/rad as printed)
  discrete[name][Ts][m] : scipy.signal.cont2discrete((A, B, I, 0), Ts, m) -> Ad, Bd, Cd, Dd
                          for m in zoh, bilinear, euler, backward_diff and Ts in 1e-3, 1e-4
  step[name]            : exact continuous step response x(t) from rest, u = [12 V, 0.05 N·m],
                          expm([[A, B u], [0, 0]] t)[:2, 2] at t = 0.01, 0.05, 0.2 s
  observers[name]       : the derivative-free DOB and the rolling torque observer (friction
                          removed inside the filter), ZOH low-pass a = exp(-G Ts), G = 500 rad/s,
                          Ts = 1e-4 s, fed with the motor's own ZOH trajectory x[k] (scipy Ad, Bd,
                          x[0] = 0, u = [12 V, 0.05 N·m]):
                            y[k] = a y[k-1] + (1 - a) (Kt i[k] + J G w[k]),        T_dob = y - J G w
                            r[k] = a r[k-1] + (1 - a) (Kt i[k] + (J G - B) w[k]),  T_rtob = r - J G w
                          at k = 0, 1, 10, 100, 1000, 4999
Floats are written with repr() so they round-trip exactly.

Run:  python3 tests/data/gen_golden.py      (needs numpy and scipy; tests never do)
"""
import json
import os

import numpy as np
import scipy
import scipy.linalg as sla
import scipy.signal as ss

MOTORS = {
    "paper_motor_1": dict(R=8.062, L=51.13e-3, Kv=0.1196, Kt=0.1196, B=0.3711, C=0.01901, J=6.1016e-4),
    "paper_motor_2": dict(R=8.099, L=45.6e-3, Kv=0.1192, Kt=0.1192, B=0.5943, C=0.01573, J=6.0825e-4),
}
SAMPLE_TIMES = ["0.001", "0.0001"]
METHODS = ["zoh", "bilinear", "euler", "backward_diff"]
U = np.array([12.0, 0.05])
TIMES = [0.01, 0.05, 0.2]
OBS_K = [0, 1, 10, 100, 1000, 4999]


def mats(p):
    a = np.array([[-p["R"] / p["L"], -p["Kv"] / p["L"]], [p["Kt"] / p["J"], -p["B"] / p["J"]]])
    b = np.array([[1.0 / p["L"], 0.0], [0.0, -1.0 / p["J"]]])
    return a, b


def main():
    out = {"generator": {"scipy": scipy.__version__, "numpy": np.__version__},
           "motors": MOTORS, "discrete": {}, "step": {"u": U.tolist(), "t": TIMES}}
    for name, p in MOTORS.items():
        a, b = mats(p)
        out["discrete"][name] = {}
        for ts in SAMPLE_TIMES:
            out["discrete"][name][ts] = {}
            for m in METHODS:
                ad, bd, cd, dd, _ = ss.cont2discrete((a, b, np.eye(2), np.zeros((2, 2))), float(ts), method=m)
                out["discrete"][name][ts][m] = {k: np.asarray(v).tolist() for k, v in
                                                 (("Ad", ad), ("Bd", bd), ("Cd", cd), ("Dd", dd))}
        aug = np.zeros((3, 3))
        aug[:2, :2] = a
        aug[:2, 2] = b @ U
        out["step"][name] = [sla.expm(aug * t)[:2, 2].tolist() for t in TIMES]
    out["observers"] = {"G": 500.0, "Ts": 1e-4, "k": OBS_K}
    for name, p in MOTORS.items():
        a_m, b_m = mats(p)
        ad, bd, _, _, _ = ss.cont2discrete((a_m, b_m, np.eye(2), np.zeros((2, 2))), 1e-4, method="zoh")
        g, ts = 500.0, 1e-4
        a = float(np.exp(-g * ts))
        jg = p["J"] * g
        x = np.zeros(2)
        y = r = 0.0
        rows = {"x": [], "T_dob": [], "T_rtob": []}
        for k in range(max(OBS_K) + 1):
            i, w = float(x[0]), float(x[1])
            y = a * y + (1.0 - a) * (p["Kt"] * i + jg * w)
            r = a * r + (1.0 - a) * (p["Kt"] * i + (jg - p["B"]) * w)
            if k in OBS_K:
                rows["x"].append([i, w])
                rows["T_dob"].append(y - jg * w)
                rows["T_rtob"].append(r - jg * w)
            x = ad @ x + bd @ U
        out["observers"][name] = rows
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "cont2discrete.json")
    with open(path, "w") as f:
        json.dump(out, f, indent=1)
        f.write("\n")
    print("wrote", path)


if __name__ == "__main__":
    main()
