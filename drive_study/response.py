"""Frequency responses: the motor admittance of eq. (2), the InductionMotor FMU's admittance
identified exactly from its pulse response (Fig. 2), and |NTF| from the modulator's `ntf`
coefficients (Fig. 3)."""
import numpy as np

from .fmu import close, open_fmu
from .paper import LINEARIZED


def admittance_eq2(f, slip, Rs=17.7, Rr=13.8, Ls=0.4592, Lr=0.457, Lm=0.4425):
    """Y(j 2 pi f) of eq. (2)."""
    w = 2.0 * np.pi * np.asarray(f, dtype=float)
    delta = 1.0 - Lm ** 2 / (Ls * Lr)
    num = Rr / (Ls * Lr) + 1j * slip / Ls * w
    den = Rr * Rs / (Lr * Ls) + 1j * (Rr / Lr + slip * Rs / Ls) * w - slip * delta * w ** 2
    return num / den


def fmu_admittance(motor_path, slip, f, h_id=2e-5, n=40, order=2):
    """Y(j 2 pi f) of the InductionMotor FMU in linearized mode, phase a.

    A 1 V pulse on v_a over the first step (the FMU holds inputs, integrates exactly with the
    matrix exponential) gives the pulse response p_k = C Ad^(k-1) Bd at the step ends. A rank-
    `order` Ho-Kalman realization of the Hankel matrix of p recovers (Ad, Bd, C) exactly; then
    A = log(Ad)/h, B = A (Ad - I)^-1 Bd and Y(jw) = C (jwI - A)^-1 B.
    Returns (Y, info) with info the Hankel singular values (a 2-state model shows 2)."""
    motor = open_fmu(str(motor_path))
    fmu = motor.instantiate("fig2", {**LINEARIZED, "slip": slip})
    try:
        p = np.empty(2 * n + 1)
        for k in range(2 * n + 1):
            fmu.setReal([motor.vr["v_a"]], [1.0 if k == 0 else 0.0])
            fmu.doStep(k * h_id, h_id)
            p[k] = fmu.getReal([motor.vr["i_a"]])[0]
    finally:
        close(fmu)
    hank0 = np.array([[p[r + c] for c in range(n)] for r in range(n)])
    hank1 = np.array([[p[r + c + 1] for c in range(n)] for r in range(n)])
    u, s, vt = np.linalg.svd(hank0)
    ur, sr, vr = u[:, :order], np.sqrt(s[:order]), vt[:order, :]
    obs, ctr = ur * sr, (vr.T * sr).T
    ad = np.linalg.pinv(obs) @ hank1 @ np.linalg.pinv(ctr)
    bd, c = ctr[:, :1], obs[:1, :]
    lam, vec = np.linalg.eig(ad)
    a = (vec @ np.diag(np.log(lam.astype(complex)) / h_id) @ np.linalg.inv(vec))
    b = a @ np.linalg.solve(ad - np.eye(order), bd)
    w = 2.0 * np.pi * np.asarray(f, dtype=float)
    y = np.array([(c @ np.linalg.solve(1j * wk * np.eye(order) - a, b))[0, 0] for wk in w])
    return y, {"hankel_singular_values": s[:order + 2] / s[0], "poles": np.sort(np.log(lam).real / h_id)}


def ntf_response(ntf, f, fs=100e3):
    """NTF(e^{j 2 pi f/fs}) from b, a in powers of z^-1."""
    zinv = np.exp(-2j * np.pi * np.asarray(f, dtype=float) / fs)
    return np.polyval(ntf["b"][::-1], zinv) / np.polyval(ntf["a"][::-1], zinv)
