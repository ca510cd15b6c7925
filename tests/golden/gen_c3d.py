#!/usr/bin/env python3
"""Reference readings of the C3D sample files for tests/c3d.rs, from two independent readers.

Run from the crate root with a Python that has ezc3d (1.7.2) and c3d (0.6.0) installed:

    /tmp/pinvenv/bin/python -O tests/golden/gen_c3d.py   # -O: the `c3d` package asserts on sample15 (see below)

It reads every file in ../shared/data/c3d/ with ezc3d (points, analogs, header and EVENT events, and the force
plates through ezc3d's force-platform module: force, moment about the plate surface centre, centre of pressure)
and with the pure-Python `c3d` package (frame/channel counts and per-channel sums), and writes summaries
(counts, rates, labels, per-channel sums and extrema) plus selected samples to tests/golden/c3d_reference.json.

It also runs `cargo test --test c3d export_synthetic -- --ignored`, which writes dynid's synthetic files (the
writer's output for Intel, DEC and MIPS processors) to a temporary directory, and reads them back with both
readers, so that tests/c3d.rs can check that what dynid writes is what other readers read.

sample28 (TYPE-1 BTS plate): ezc3d reports no analog data (the file has no ANALOG:RATE) and so also reads its
points misaligned after frame 1; the tests take sample28's points from the `c3d` reader, and its plate reference
is computed here from the `c3d` reader's analog channels with the TYPE-1 formulas, written out in numpy below.
sample15: the `c3d` reader stops at the 3 parameter blocks the parameter header declares (ANALOG:USED, ANALOG:RATE
and FORCE_PLATFORM lie beyond) and fails; only ezc3d is used there.
"""
import json
import os
import subprocess
import sys
import tempfile

import numpy as np
import ezc3d
import c3d as pyc3d

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
DATA = os.path.join(ROOT, "..", "shared", "data", "c3d")
FZ_MIN = 10.0  # the COP threshold the tests use (N)


def r(x, digits=9):
    """Rounds to `digits` significant figures; NaN/inf become None."""
    if isinstance(x, (list, tuple, np.ndarray)):
        return [r(v, digits) for v in x]
    x = float(x)
    if not np.isfinite(x):
        return None
    return float(f"{x:.{digits}g}")


def pick(n, k=12):
    if n == 0:
        return []
    return sorted(set(np.linspace(0, n - 1, k).round().astype(int).tolist()))


def param(p, group, name, default=None):
    try:
        return p[group][name]["value"]
    except KeyError:
        return default


def ezc3d_summary(path):
    c = ezc3d.c3d(path, extract_forceplat_data=True)
    p = c["parameters"]
    pts = c["data"]["points"]  # (4, npts, frames), units of POINT:UNITS
    res = c["data"]["meta_points"]["residuals"][0]  # (npts, frames)
    an = c["data"]["analogs"][0]  # (channels, samples)
    units = param(p, "POINT", "UNITS", ["mm"])
    out = {
        "point_rate": r(c["header"]["points"]["frame_rate"]),
        "analog_rate": r(c["header"]["analogs"]["frame_rate"]),
        "frames": int(pts.shape[2]),
        "first_frame": int(c["header"]["points"]["first_frame"]) + 1,
        "points": int(pts.shape[1]),
        "channels": int(an.shape[0]),
        "point_units": units[0] if len(units) else "",
        "point_labels": list(param(p, "POINT", "LABELS", [])),
        "analog_labels": list(param(p, "ANALOG", "LABELS", []))[: an.shape[0]],
    }
    # Points: per point and axis, sum/min/max over valid frames, valid counts; all points at selected frames.
    valid = np.isfinite(pts[0])
    out["point_valid"] = valid.sum(axis=1).tolist()
    out["point_sum"] = [[r(np.nansum(pts[a, i])) for a in range(3)] for i in range(pts.shape[1])]
    out["point_min"] = [[r(np.nanmin(pts[a, i])) if valid[i].any() else None for a in range(3)] for i in range(pts.shape[1])]
    out["point_max"] = [[r(np.nanmax(pts[a, i])) if valid[i].any() else None for a in range(3)] for i in range(pts.shape[1])]
    out["residual_sum"] = [r(res[i][res[i] >= 0].sum()) for i in range(pts.shape[1])]
    fr = pick(pts.shape[2], 4)
    out["point_frames"] = fr
    out["point_samples"] = [[[r(pts[a, i, f]) for a in range(3)] + [r(res[i, f])] for i in range(pts.shape[1])] for f in fr]
    # Analog.
    out["analog_sum"] = [r(an[ch].sum()) for ch in range(an.shape[0])]
    out["analog_min"] = [r(an[ch].min()) for ch in range(an.shape[0])]
    out["analog_max"] = [r(an[ch].max()) for ch in range(an.shape[0])]
    sa = pick(an.shape[1], 8)
    out["analog_indices"] = sa
    out["analog_samples"] = [[r(an[ch, s]) for ch in range(an.shape[0])] for s in sa]
    # Events.
    ev = c["header"]["events"]
    out["header_events"] = [
        [lab, r(t)] for lab, t in zip(ev["events_label"], ev["events_time"]) if lab.strip()
    ]
    if "EVENT" in p and "TIMES" in p["EVENT"]:
        t = np.asarray(p["EVENT"]["TIMES"]["value"], dtype=float).reshape(-1, 2)
        labs = p["EVENT"]["LABELS"]["value"]
        ctx = p["EVENT"].get("CONTEXTS", {"value": [""] * len(labs)})["value"]
        out["param_events"] = [[ctx[i], labs[i], r(t[i, 0] * 60 + t[i, 1])] for i in range(len(labs))]
    else:
        out["param_events"] = []
    # Plates (ezc3d's force-platform module).
    plates = []
    for k, pl in enumerate(c["data"].get("platform", [])):
        F, M, P = pl["force"], pl["moment"], pl["center_of_pressure"]
        n = F.shape[1]
        loaded = np.abs(F[2]) >= FZ_MIN
        idx = pick(n, 24)
        peak = int(np.argmax(np.abs(F[2]))) if n else 0
        if n and peak not in idx:
            idx = sorted(idx + [peak])
        plates.append({
            "type": int(param(p, "FORCE_PLATFORM", "TYPE")[k]),
            "unit_position": pl["unit_position"],
            "unit_moment": pl["unit_moment"],
            "corners": r(np.asarray(pl["corners"]).T.tolist()),
            "origin": r(pl["origin"]),
            "force_sum": [r(F[a].sum()) for a in range(3)],
            "moment_sum": [r(M[a].sum()) for a in range(3)],
            "peak_abs_fz": r(np.abs(F[2]).max()) if n else None,
            "peak_index": peak,
            "loaded": int(loaded.sum()),
            "cop_sum_loaded": [r(P[a][loaded].sum()) for a in range(3)],
            "indices": idx,
            "force": [r(F[:, i]) for i in idx],
            "moment": [r(M[:, i]) for i in idx],
            "cop": [r(P[:, i]) if loaded[i] else None for i in idx],
        })
    out["plates"] = plates
    return out


def pyc3d_summary(path):
    with open(path, "rb") as h:
        rd = pyc3d.Reader(h)
        pts, ans = [], []
        for _, p, a in rd.read_frames():
            pts.append(p.copy())
            ans.append(np.asarray(a).copy())
        an = np.concatenate([a.T for a in ans]) if ans and ans[0].size else np.zeros((0, 0))
        out = {
            "point_rate": r(rd.point_rate),
            "analog_rate": r(rd.analog_rate),
            "frames": len(pts),
            "points": int(rd.point_used),
            "channels": int(an.shape[1]) if an.size else 0,
            "analog_sum": [r(an[:, ch].sum()) for ch in range(an.shape[1])] if an.size else [],
        }
        # Residual (low byte of word 4 × |POINT:SCALE|) and camera mask (high byte), as the specification has
        # them; ezc3d 1.7.2 swaps the two bytes.
        pa = np.stack(pts).astype(np.float64) if pts else np.zeros((0, 0, 5))
        ok = pa[:, :, 3] >= 0 if pa.size else np.zeros((0, 0), bool)
        out["residual_sum"] = [r(pa[ok[:, i], i, 3].sum()) for i in range(pa.shape[1])]
        out["camera_sum"] = [int(pa[ok[:, i], i, 4].sum()) for i in range(pa.shape[1])]
        out["point_valid"] = ok.sum(axis=0).tolist()
        out["point_sum"] = [[r(pa[ok[:, i], i, a].sum()) for a in range(3)] for i in range(pa.shape[1])]
        fr = pick(pa.shape[0], 4)
        out["point_frames"] = fr
        out["point_samples"] = [[r(pa[f, i, :4]) if ok[f, i] else [None, None, None, -1.0] for i in range(pa.shape[1])] for f in fr]
        return out, an


def type1_reference(summary, an, path):
    """TYPE-1 plate wrench written out in numpy: F, COP (plate axes, from the surface centre) and Tz channels,
    moment about the surface centre M = r x F + (0, 0, Tz), rotated with the corner frame."""
    c = ezc3d.c3d(path)
    p = c["parameters"]["FORCE_PLATFORM"]
    ch = np.asarray(p["CHANNEL"]["value"])[:, 0] - 1
    cn = np.asarray(p["CORNERS"]["value"], dtype=float)[:, :, 0].T  # (4, 3)
    x = cn[0] - cn[1]
    z = np.cross(x, cn[0] - cn[3])
    y = np.cross(z, x)
    R = np.column_stack([v / np.linalg.norm(v) for v in (x, y, z)])
    centre = cn.mean(axis=0)
    f = an[:, ch[:3]]
    rc = np.column_stack([an[:, ch[3]], an[:, ch[4]], np.zeros(len(an))])
    m = np.cross(rc, f) + np.column_stack([np.zeros(len(an)), np.zeros(len(an)), an[:, ch[5]]])
    F, M, P = f @ R.T, m @ R.T, rc @ R.T + centre
    n = len(an)
    idx = pick(n, 24)
    loaded = np.abs(f[:, 2]) >= FZ_MIN
    return {
        "type": 1,
        "unit_position": "mm",
        "unit_moment": "Nmm",
        "corners": r(cn.tolist()),
        "origin": [0.0, 0.0, 0.0],
        "force_sum": [r(F[:, a].sum()) for a in range(3)],
        "moment_sum": [r(M[:, a].sum()) for a in range(3)],
        "peak_abs_fz": r(np.abs(F[:, 2]).max()),
        "peak_index": int(np.argmax(np.abs(F[:, 2]))),
        "loaded": int(loaded.sum()),
        "cop_sum_loaded": [r(P[loaded, a].sum()) for a in range(3)],
        "indices": idx,
        "force": [r(F[i]) for i in idx],
        "moment": [r(M[i]) for i in idx],
        "cop": [r(P[i]) if loaded[i] else None for i in idx],
        "source": "numpy TYPE-1 formulas on the c3d package's analog channels",
    }


def main():
    ref = {"generator": "tests/golden/gen_c3d.py", "ezc3d": ezc3d.__version__ if hasattr(ezc3d, "__version__") else "1.7.2",
           "c3d": getattr(pyc3d, "__version__", "0.6.0"), "cop_min_force_n": FZ_MIN, "files": {}, "synthetic": {}}
    for name in sorted(os.listdir(DATA)):
        if not name.lower().endswith(".c3d"):
            continue
        path = os.path.join(DATA, name)
        e = ezc3d_summary(path)
        try:
            pc, an = pyc3d_summary(path)
        except Exception as ex:  # sample15: ANALOG:USED is 120 (values per frame), the header says 12 channels
            pc, an = {"error": f"{type(ex).__name__}: {ex}"}, None
        entry = {"ezc3d": e, "c3d": pc}
        if not name.startswith("sample28"):  # ezc3d's samples are enough elsewhere; keep the file small
            pc.pop("point_samples", None)
            pc.pop("point_frames", None)
        if name.startswith("sample28"):
            entry["type1_plate"] = type1_reference(e, an, path)
            sa = pick(an.shape[0], 8)
            entry["c3d_analog_indices"] = sa
            entry["c3d_analog_samples"] = [r(an[s]) for s in sa]
        ref["files"][name] = entry
        print(name, "ezc3d", e["frames"], e["points"], e["channels"], "c3d", pc.get("frames"), pc.get("channels", pc.get("error")), file=sys.stderr)

    # The writer's output, read back by both readers.
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, DYNID_C3D_EXPORT_DIR=tmp, CARGO_TARGET_DIR=os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target")))
        subprocess.run(["cargo", "test", "--no-default-features", "--test", "c3d", "export_synthetic", "--", "--ignored"],
                       cwd=ROOT, env=env, check=True)
        for name in sorted(os.listdir(tmp)):
            path = os.path.join(tmp, name)
            entry = {}
            try:
                entry["ezc3d"] = ezc3d_summary(path)
            except Exception as ex:  # recorded, the test checks what is there
                entry["ezc3d_error"] = str(ex)
            try:
                entry["c3d"], _ = pyc3d_summary(path)
            except Exception as ex:
                entry["c3d_error"] = str(ex)
            ref["synthetic"][name] = entry
            print("synthetic", name, {k: (v["frames"] if isinstance(v, dict) else v) for k, v in entry.items()}, file=sys.stderr)

    out = os.path.join(HERE, "c3d_reference.json")
    with open(out, "w") as f:
        json.dump(ref, f, separators=(",", ":"))
    print(out, os.path.getsize(out), "bytes", file=sys.stderr)


if __name__ == "__main__":
    main()
