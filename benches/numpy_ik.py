"""numpy peer of benches/ik.rs: Algorithm 2 (inverse kinematics over time) written as a plain numpy loop.

The 6-DOF arm of Table 2 (`dynid::model::builtin::arm6`, default lengths lh = 0.282, lb = 0.269, lp = 0.08 m),
one IMU on the palm. Modified Denavit–Hartenberg (Khalil–Kleinfinger), T(i-1,i) = Rx(alpha) Tx(d) Rz(theta) Tz(r):

    joint              alpha   d      theta  r
    shoulder_1          0      0      q1     0
    shoulder_2         +pi/2   0      q2     0
    shoulder_3         -pi/2   0      q3     0
    elbow              +pi/2   lh     q4     0
    forearm_rotation   +pi/2   lb/2   q5     0
    wrist              +pi/2   lb/2   q6     0
    palm (fixed)        0      lp     0      0

Per step (the report's form of Algorithm 2, as in `IkMode::Report`: q̇(0) = 0, q̇(i+1) = pinv(J(q(i))) ξ̇(i)):
FK by a loop over the joints (4×4 products), the 6×6 geometric Jacobian of the palm frame in world axes
(rows: linear velocity of the palm origin, then angular velocity), `np.linalg.pinv`, the continuity limit
(|q̇| > 90°/s -> previous value), trapezoidal integration, the joint limit (|q| > 90° -> previous value).
1,000 steps per trajectory at 60 Hz, then q̈ = np.gradient(q̇, dt). The input ξ̇ is a synthetic smooth 6-vector,
ξ̇ = J(q_true) q̇_true for a sinusoidal joint motion of 0.3 rad amplitude at 0.25–0.5 Hz (so that the IK has
something to track); only the timing matters. The Jacobian is checked against finite differences of the FK first.

Unlike benches/ik.rs (default mode: Heun, two damped solves per step, IMU processing, drift correction), this
does one pinv per step and no sensor processing: it is the cost of the bare numpy loop, a lower bound for a
numpy implementation of the same algorithm.

One core: OMP_NUM_THREADS / OPENBLAS_NUM_THREADS / MKL_NUM_THREADS are set to 1 below, before numpy is imported.

    /tmp/dbvenv/bin/python benches/numpy_ik.py
"""

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import platform  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

LH, LB, LP = 0.282, 0.269, 0.08
H = np.pi / 2
# (alpha, d) of the six revolute rows; theta and r constants are 0.
MDH = [(0.0, 0.0), (H, 0.0), (-H, 0.0), (H, LH), (H, LB / 2), (H, LB / 2)]
PALM = (0.0, LP)  # fixed row
Q0 = np.array([0.2, 0.8, -0.3, 0.9, 0.4, 0.5])  # ArmCase::arm6's q0
RATE_HZ, STEPS = 60.0, 1000
VLIM, PLIM = np.deg2rad(90.0), np.deg2rad(90.0)


def mdh(alpha, d, theta):
    """Rx(alpha) Tx(d) Rz(theta) (r = 0) as a 4×4 homogeneous transform."""
    ca, sa, ct, st = np.cos(alpha), np.sin(alpha), np.cos(theta), np.sin(theta)
    return np.array([
        [ct, -st, 0.0, d],
        [ca * st, ca * ct, -sa, 0.0],
        [sa * st, sa * ct, ca, 0.0],
        [0.0, 0.0, 0.0, 1.0],
    ])


def fk(q):
    """World-from-palm transform, plus each joint's axis z_j and origin o_j in world axes."""
    T = np.eye(4)
    z = np.empty((6, 3))
    o = np.empty((6, 3))
    for j, (alpha, d) in enumerate(MDH):
        T = T @ mdh(alpha, d, q[j])
        z[j] = T[:3, 2]
        o[j] = T[:3, 3]
    T = T @ mdh(PALM[0], PALM[1], 0.0)
    return T, z, o


def jacobian(q):
    """6×6 geometric Jacobian of the palm frame, world axes: rows 0-2 linear velocity of the palm origin,
    rows 3-5 angular velocity."""
    T, z, o = fk(q)
    p = T[:3, 3]
    J = np.empty((6, 6))
    J[:3] = np.cross(z, p - o).T
    J[3:] = z.T
    return J


def check_jacobian(q, eps=1e-6):
    """Max |J - finite differences of FK| (central differences; angular part from dR Rᵀ)."""
    J = jacobian(q)
    Jfd = np.empty((6, 6))
    R = fk(q)[0][:3, :3]
    for j in range(6):
        dq = np.zeros(6)
        dq[j] = eps
        Tp, Tm = fk(q + dq)[0], fk(q - dq)[0]
        Jfd[:3, j] = (Tp[:3, 3] - Tm[:3, 3]) / (2 * eps)
        W = (Tp[:3, :3] - Tm[:3, :3]) / (2 * eps) @ R.T  # skew(ω)
        Jfd[3:, j] = [W[2, 1], W[0, 2], W[1, 0]]
    return np.abs(J - Jfd).max()


def xi_dot(n, phase=0.0):
    """Synthetic palm twist [v (m/s); ω (rad/s)] in world axes, n samples at RATE_HZ: ξ̇ = J(q_true) q̇_true for
    a smooth joint motion q_true = Q0 + 0.3 sin(2π f t + phase) (rad), inside the limits. Returns ξ̇, q_true."""
    t = np.arange(n) / RATE_HZ
    f = np.array([0.3, 0.4, 0.5, 0.35, 0.45, 0.25])  # Hz
    w = 2 * np.pi * f * t[:, None] + phase + np.arange(6)
    q_true = Q0 + 0.3 * np.sin(w)
    qd_true = 0.3 * 2 * np.pi * f * np.cos(w)
    return np.array([jacobian(qk) @ vk for qk, vk in zip(q_true, qd_true)]), q_true


def ik(xd, q0=Q0, dt=1.0 / RATE_HZ):
    """Algorithm 2, report form. Returns q, q̇, q̈ (n×6) and the counts of held velocities and positions."""
    n = len(xd)
    q = np.empty((n, 6))
    qd = np.zeros((n, 6))
    q[0] = q0
    vholds = pholds = 0
    for i in range(n - 1):
        nxt = np.linalg.pinv(jacobian(q[i])) @ xd[i]
        over = np.abs(nxt) > VLIM
        nxt[over] = qd[i, over]
        vholds += over.sum()
        val = q[i] + 0.5 * dt * (qd[i] + nxt)
        bad = np.abs(val) > PLIM
        val[bad] = q[i, bad]
        pholds += bad.sum()
        q[i + 1] = val
        qd[i + 1] = nxt
    qdd = np.gradient(qd, dt, axis=0)
    return q, qd, qdd, int(vholds), int(pholds)


def main():
    print(f"Python {platform.python_version()}, numpy {np.__version__}, "
          f"OMP/OPENBLAS/MKL_NUM_THREADS=1 (one core)")
    rng = np.random.default_rng(1)
    err = max(check_jacobian(rng.uniform(-1.5, 1.5, 6)) for _ in range(20))
    print(f"Jacobian vs central finite differences of FK (20 random q, eps 1e-6): max |error| = {err:.2e}")

    xd, q_true = xi_dot(STEPS)
    q, qd, qdd, vh, ph = ik(xd, q_true[0])
    print(f"one trajectory: {STEPS} steps, |v| max {np.abs(xd[:, :3]).max():.2f} m/s, |ω| max "
          f"{np.abs(xd[:, 3:]).max():.2f} rad/s; velocity holds {vh}, position holds {ph}; "
          f"max |q - q_true| over 1 s {np.abs(q - q_true)[:61].max():.3f} rad, over {STEPS} steps "
          f"{np.abs(q - q_true).max():.3f} rad (open loop: the report form's lag, q̇(0) = 0, drifts)")

    times = []
    for _ in range(5):
        start = time.perf_counter()
        ik(xd, q_true[0])
        times.append(time.perf_counter() - start)
    best = min(times)
    print(f"one trajectory of {STEPS} steps, best of 5: {best:.4f} s, {STEPS / best:,.0f} steps/s "
          f"(all 5: {', '.join(f'{x:.4f}' for x in times)} s)")

    batch = 100
    inputs = [xi_dot(STEPS, phase=0.1 * b) for b in range(batch)]
    start = time.perf_counter()
    for xd_b, q_true_b in inputs:
        ik(xd_b, q_true_b[0])
    total = time.perf_counter() - start
    rate = batch * STEPS / total
    print(f"batch of {batch} trajectories × {STEPS} steps (loop over trajectories, one run): {total:.2f} s, "
          f"{rate:,.0f} steps/s")
    print(f"EXTRAPOLATED (not measured) to 10,000 × 1,000 steps at that rate on one core: "
          f"{10_000 * STEPS / rate:,.0f} s ({10_000 * STEPS / rate / 60:.1f} min)")


if __name__ == "__main__":
    main()
