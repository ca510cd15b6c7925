#!/usr/bin/env python3
"""Golden vectors for tests/imu_orientation.rs: orientation filters on a synthetic motion with known truth and on
a subsampled stretch of the BROAD trial 24_disturbed_tapping_A, plus the BROAD error metrics on the whole trial.

References (independent of the Rust code):
- VQF: the `vqf` package from PyPI (2.1.2, the authors' C++ implementation behind Cython): `vqf.VQF` (real-time)
  and `vqf.offlineVQF`, default parameters.
- Madgwick and Mahony: the numpy implementations below, written from the papers' equations (Madgwick 2011: the
  objective f and its Jacobian J, step -beta * J^T f / |J^T f|; Mahony 2008 in Madgwick's quaternion form).
  They work in the NWU earth frame of the papers and are converted to ENU (rot_z(90 deg) * q), as BROAD's
  process_data.py does.

Run from the repository root with a Python that has numpy and vqf:
    /tmp/pinvenv/bin/python tests/golden/gen_orientation.py
It needs /work/shared/data/imu/24_disturbed_tapping_A.csv.gz (BROAD, CC BY 4.0) and writes
tests/golden/orientation_synthetic.json, orientation_broad_stretch.json and orientation_broad_rmse.json.
"""
import gzip
import json
import math
from pathlib import Path

import numpy as np
import vqf

OUT = Path(__file__).resolve().parent
BROAD = Path('/work/shared/data/imu/24_disturbed_tapping_A.csv.gz')
NWU_TO_ENU = np.array([math.sqrt(0.5), 0, 0, math.sqrt(0.5)])


def qmul(a, b):
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


def qconj(q):
    return np.array([q[0], -q[1], -q[2], -q[3]])


def qmat(q):
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def quat_from_matrix(R):
    # scipy-free: eigenvector of the Bar-Itzhack K matrix (largest eigenvalue), w >= 0
    K = np.array([[R[0, 0] + R[1, 1] + R[2, 2], R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]],
                  [R[2, 1] - R[1, 2], R[0, 0] - R[1, 1] - R[2, 2], R[0, 1] + R[1, 0], R[0, 2] + R[2, 0]],
                  [R[0, 2] - R[2, 0], R[0, 1] + R[1, 0], R[1, 1] - R[0, 0] - R[2, 2], R[1, 2] + R[2, 1]],
                  [R[1, 0] - R[0, 1], R[0, 2] + R[2, 0], R[1, 2] + R[2, 1], R[2, 2] - R[0, 0] - R[1, 1]]]) / 3
    w, v = np.linalg.eigh(K)
    q = v[:, np.argmax(w)]
    return q if q[0] >= 0 else -q


def initial_enu(acc, mag):
    """Sensor-to-ENU orientation at rest: z along acc, x (east) along mag x acc."""
    up = acc / np.linalg.norm(acc)
    if mag is None:
        w = math.sqrt((up[2] + 1) / 2)
        return np.array([w, 0.5 * up[1] / w, -0.5 * up[0] / w, 0.0])
    east = np.cross(mag, up)
    east /= np.linalg.norm(east)
    north = np.cross(up, east)
    return quat_from_matrix(np.array([east, north, up]))


def madgwick(gyr, acc, mag, ts, beta, q_enu0, halved=False):
    q = qmul(qconj(NWU_TO_ENU), q_enu0)
    out = np.zeros((len(gyr), 4))
    for i in range(len(gyr)):
        q0, q1, q2, q3 = q
        q_dot = 0.5 * qmul(q, np.r_[0.0, gyr[i]])
        a = acc[i] / np.linalg.norm(acc[i])
        F = [2 * (q1 * q3 - q0 * q2) - a[0], 2 * (q0 * q1 + q2 * q3) - a[1], 1 - 2 * (q1 * q1 + q2 * q2) - a[2]]
        J = [[-2 * q2, 2 * q3, -2 * q0, 2 * q1], [2 * q1, 2 * q0, 2 * q3, 2 * q2], [0, -4 * q1, -4 * q2, 0]]
        if mag is not None:
            m = mag[i] / np.linalg.norm(mag[i])
            h = qmat(q) @ m
            bx, bz = math.hypot(h[0], h[1]), h[2]
            if halved:
                bx, bz = bx / 2, bz / 2
            F += [2 * bx * (0.5 - q2 * q2 - q3 * q3) + 2 * bz * (q1 * q3 - q0 * q2) - m[0],
                  2 * bx * (q1 * q2 - q0 * q3) + 2 * bz * (q0 * q1 + q2 * q3) - m[1],
                  2 * bx * (q0 * q2 + q1 * q3) + 2 * bz * (0.5 - q1 * q1 - q2 * q2) - m[2]]
            J += [[-2 * bz * q2, 2 * bz * q3, -4 * bx * q2 - 2 * bz * q0, -4 * bx * q3 + 2 * bz * q1],
                  [-2 * bx * q3 + 2 * bz * q1, 2 * bx * q2 + 2 * bz * q0, 2 * bx * q1 + 2 * bz * q3,
                   -2 * bx * q0 + 2 * bz * q2],
                  [2 * bx * q2, 2 * bx * q3 - 4 * bz * q1, 2 * bx * q0 - 4 * bz * q2, 2 * bx * q1]]
        s = np.array(J).T @ np.array(F)
        n = np.linalg.norm(s)
        if n > 1e-12:  # no correction when the estimate agrees with the measurements to rounding
            q_dot = q_dot - beta * s / n
        q = q + q_dot * ts
        q = q / np.linalg.norm(q)
        out[i] = qmul(NWU_TO_ENU, q)
    return out


def mahony(gyr, acc, mag, ts, kp, ki, q_enu0):
    q = qmul(qconj(NWU_TO_ENU), q_enu0)
    integral = np.zeros(3)
    out = np.zeros((len(gyr), 4))
    for i in range(len(gyr)):
        R = qmat(q)
        a = acc[i] / np.linalg.norm(acc[i])
        e = np.cross(a, R.T @ np.array([0.0, 0.0, 1.0]))
        if mag is not None:
            m = mag[i] / np.linalg.norm(mag[i])
            h = R @ m
            e = e + np.cross(m, R.T @ np.array([math.hypot(h[0], h[1]), 0.0, h[2]]))
        w = gyr[i].copy()
        if ki > 0:
            integral = integral + ki * e * ts
            w = w + integral
        w = w + kp * e
        q = q + 0.5 * qmul(q, np.r_[0.0, w]) * ts
        q = q / np.linalg.norm(q)
        out[i] = qmul(NWU_TO_ENU, q)
    return out


def broad_rmse(est, ref, mask):
    """broad_utils.calculateRMSE: e = q_est * inv(q_ref), movement mask, nanmean."""
    est = est / np.linalg.norm(est, axis=1)[:, None]
    ref = ref / np.linalg.norm(ref, axis=1)[:, None]
    e = np.array([qmul(a, qconj(b)) for a, b in zip(est, ref)])
    e /= np.linalg.norm(e, axis=1)[:, None]
    tot = 2 * np.arccos(np.clip(np.abs(e[:, 0]), 0, 1))[mask]
    head = 2 * np.arctan(np.abs(e[:, 3] / e[:, 0]))[mask]
    incl = 2 * np.arccos(np.clip(np.sqrt(e[:, 0] ** 2 + e[:, 3] ** 2), 0, 1))[mask]
    r = lambda x: float(np.rad2deg(np.sqrt(np.nanmean(x ** 2))))
    return dict(total_deg=r(tot), heading_deg=r(head), inclination_deg=r(incl))


MADGWICK_BETA = 0.1
MAHONY_KP, MAHONY_KI = 0.5, 0.01


def run_all(gyr, acc, mag, ts, every):
    """Every reference on one recording; outputs kept at indices 0, every, 2*every, ... and the last."""
    n = len(gyr)
    idx = sorted(set(range(0, n, every)) | {n - 1})
    rt = vqf.VQF(ts).updateBatch(gyr, acc, mag)
    off = vqf.offlineVQF(gyr, acc, mag, ts)
    init6 = initial_enu(acc[0], None)
    init9 = initial_enu(acc[0], mag[0])
    res = dict(
        vqf_6d=rt['quat6D'], vqf_9d=rt['quat9D'], vqf_bias=rt['bias'],
        vqf_offline_6d=off['quat6D'], vqf_offline_9d=off['quat9D'], vqf_offline_bias=off['bias'],
        madgwick_6d=madgwick(gyr, acc, None, ts, MADGWICK_BETA, init6),
        madgwick_9d=madgwick(gyr, acc, mag, ts, MADGWICK_BETA, init9),
        madgwick_9d_halved=madgwick(gyr, acc, mag, ts, MADGWICK_BETA, init9, halved=True),
        mahony_6d=mahony(gyr, acc, None, ts, MAHONY_KP, MAHONY_KI, init6),
        mahony_9d=mahony(gyr, acc, mag, ts, MAHONY_KP, MAHONY_KI, init9),
    )
    out = dict(indices=idx, initial_6d=init6.tolist(), initial_9d=init9.tolist())
    for k, v in res.items():
        out[k] = np.asarray(v)[idx].tolist()
    for k, key in (('rest', 'restDetected'), ('mag_dist', 'magDistDetected')):
        out[f'vqf_{k}'] = [bool(x) for x in np.asarray(rt[key])[idx]]
        out[f'vqf_offline_{k}'] = [bool(x) for x in np.asarray(off[key])[idx]]
    return out, res


def synthetic():
    """40 Hz, 25 s: 4 s at rest, 17 s of 3-axis rotation (up to ~100 deg/s), 4 s at rest; a magnetic
    disturbance from 12 to 14 s; constant gyroscope bias; white noise. Truth by exact integration."""
    fs, T = 40.0, 25.0
    ts = 1 / fs
    n = int(T * fs)
    t = np.arange(n) * ts
    rng = np.random.default_rng(7)
    env = np.clip((t - 4) / 1.0, 0, 1) * np.clip((21 - t) / 1.0, 0, 1)
    omega = env[:, None] * np.column_stack([1.2 * np.sin(2 * np.pi * 0.31 * t), 0.9 * np.sin(2 * np.pi * 0.17 * t + 1),
                                            1.5 * np.sin(2 * np.pi * 0.23 * t + 2)])
    q = initial = np.array([math.cos(0.3), math.sin(0.3) * 0.6, 0.0, math.sin(0.3) * 0.8])
    truth = np.zeros((n, 4))
    for i in range(n):
        # the sample-k rate acts over [t_k, t_k + ts] (the filters' convention)
        rate = np.linalg.norm(omega[i])
        if rate > 0:
            dq = np.r_[math.cos(rate * ts / 2), math.sin(rate * ts / 2) * omega[i] / rate]
            q = qmul(q, dq)
        truth[i] = q
    g_up = np.array([0.0, 0.0, 9.81])
    b_earth = np.array([0.0, 20.0, -40.0])  # ENU, uT: north and down
    bias = np.array([0.01, -0.02, 0.005])
    acc = np.array([qmat(truth[i]).T @ g_up for i in range(n)]) + 0.05 * rng.standard_normal((n, 3))
    mag = np.array([qmat(truth[i]).T @ b_earth for i in range(n)]) + 0.3 * rng.standard_normal((n, 3))
    dist = (t >= 12) & (t < 14)
    mag[dist] += np.array([25.0, -10.0, 15.0])
    gyr = omega + bias + 0.005 * rng.standard_normal((n, 3))
    # round the inputs to what the JSON holds, so that Rust reads exactly what the references saw
    gyr, acc, mag = (np.array([[float(f'{x:.10g}') for x in row] for row in a]) for a in (gyr, acc, mag))
    out, res = run_all(gyr, acc, mag, ts, 10)
    out.update(description='synthetic: rest, 3-axis rotation, rest; magnetic disturbance 12-14 s; gyro bias '
                           '[0.01, -0.02, 0.005] rad/s; ENU field [0, 20, -40] uT; g up 9.81',
               ts=ts, true_bias=bias.tolist(), truth=truth[out['indices']].tolist(), initial_truth=initial.tolist(),
               gyr=gyr.tolist(), acc=acc.tolist(), mag=mag.tolist(),
               madgwick_beta=MADGWICK_BETA, mahony_kp=MAHONY_KP, mahony_ki=MAHONY_KI)
    return out


def load_broad():
    with gzip.open(BROAD, 'rt') as f:
        lines = [l for l in f if not l.startswith('#')]
    header = lines[0].strip().split(',')
    data = np.array([[float(x) for x in l.strip().split(',')] for l in lines[1:]])
    col = {h: data[:, i] for i, h in enumerate(header)}
    xyz = lambda p: np.column_stack([col[p + c] for c in 'xyz'])
    quat = np.column_stack([col['opt_q' + c] for c in 'wxyz'])
    return col['t_s'], xyz('gyr_'), xyz('acc_'), xyz('mag_'), quat, col['movement'].astype(bool)


def broad_stretch(broad):
    t, gyr, acc, mag, _, _ = broad
    # 40 s to 60 s (rest, then the movement starts at 44.8 s), every 4th sample: 71.4 Hz
    sel = np.arange(np.searchsorted(t, 40.0), np.searchsorted(t, 60.0), 4)
    ts = 4 * 0.0035
    g, a, m = (np.ascontiguousarray(x[sel]) for x in (gyr, acc, mag))
    out, _ = run_all(g, a, m, ts, 20)
    out.update(description='BROAD 24_disturbed_tapping_A (CC BY 4.0, Laidig et al. 2021), t = 40..60 s, every 4th '
                           'sample (Ts = 0.014 s)', ts=ts, gyr=g.tolist(), acc=a.tolist(), mag=m.tolist(),
               madgwick_beta=MADGWICK_BETA, mahony_kp=MAHONY_KP, mahony_ki=MAHONY_KI)
    return out


def broad_rmse_all(broad):
    t, gyr, acc, mag, ref, mask = broad
    ts = 0.0035
    init9 = initial_enu(acc[0], mag[0])
    beta, kp, ki = 0.12, 0.74, 0.0012  # BROAD's TAGP (results_*_average_rmse.json)
    est = dict(
        vqf_offline=vqf.offlineVQF(gyr, acc, mag, ts)['quat9D'],
        vqf=vqf.VQF(ts).updateBatch(gyr, acc, mag)['quat9D'],
        madgwick=madgwick(gyr, acc, mag, ts, beta, init9),
        madgwick_halved=madgwick(gyr, acc, mag, ts, beta, init9, halved=True),
        mahony=mahony(gyr, acc, mag, ts, kp, ki, init9),
    )
    return dict(description='BROAD metrics (movement mask, no heading alignment) on the whole trial '
                            '24_disturbed_tapping_A, 9D, numpy/vqf peers; madgwick beta 0.12, mahony Kp 0.74 Ki 0.0012',
                published=dict(madgwick_total_deg=1.76842896572884, mahony_total_deg=2.1462017007065968),
                **{k: broad_rmse(v, ref, mask) for k, v in est.items()})


def dump(name, obj):
    text = json.dumps(obj, separators=(',', ':'))
    (OUT / name).write_text(text)
    print(f'{name}: {len(text) / 1024:.0f} KiB')


if __name__ == '__main__':
    dump('orientation_synthetic.json', synthetic())
    broad = load_broad()
    dump('orientation_broad_stretch.json', broad_stretch(broad))
    rm = broad_rmse_all(broad)
    dump('orientation_broad_rmse.json', rm)
    print(json.dumps(rm, indent=1))
