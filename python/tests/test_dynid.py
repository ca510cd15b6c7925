"""The Python package against the dynid command line on the same inputs (and against ezc3d for C3D arrays)."""

import csv
import pathlib

import numpy as np
import pytest

import dynid
from conftest import SHARED_DATA

HUMAN = "builtin:human:mass=58,height=1.63,sex=female"


def read_columns(path):
    """A CSV as a dict of float arrays (the package's dict-of-columns input)."""
    with open(path) as f:
        rows = list(csv.reader(f))
    header, body = rows[0], np.array(rows[1:], dtype=np.float64)
    return {name: body[:, k].copy() for k, name in enumerate(header)}


def read_columns_skipping(path):
    """A CSV with leading # comment lines, its numeric columns as arrays (text columns left out)."""
    with open(path) as f:
        rows = [r for r in csv.reader(line for line in f if not line.startswith("#"))]
    out = {}
    for k, name in enumerate(rows[0]):
        try:
            out[name] = np.array([float(r[k]) for r in rows[1:]])
        except ValueError:
            pass
    return out


def trials_of(lab):
    with open(lab / "trials.csv") as f:
        return [(r["trajectory"], r["wrench"]) for r in csv.DictReader(f)]


def test_version_is_the_engines(cli):
    out = cli.run("--version").stdout.split()
    assert dynid.__version__ == out[-1]


@pytest.mark.parametrize("spec", ["builtin:human:mass=72,height=1.78", "builtin:arm6"])
def test_model_matches_cli(cli, spec):
    m = dynid.Model.load(spec)
    info = cli.json("model", "info", spec)
    assert (m.nq, m.nv) == (info["nq"], info["nv"])
    assert m.total_mass == pytest.approx(info["total_mass_kg"], rel=1e-15)
    assert m.q_names == info["q_names"]
    assert m.frame_names == info["frames"]
    assert m.joint_names == [b["joint"] for b in info["bodies"]]
    assert m.body_names == [b["name"] for b in info["bodies"]]


@pytest.mark.skipif(not (SHARED_DATA / "opensim").is_dir(), reason="no ../shared/data/opensim")
@pytest.mark.parametrize("name", ["gait2392_thelen2003muscle.osim", "Rajagopal2016.osim", "arm26.osim"])
def test_osim_model_matches_cli(cli, name):
    path = SHARED_DATA / "opensim" / name
    m = dynid.Model.load(path)
    info = cli.json("model", "info", path)
    assert (m.nq, m.nv) == (info["nq"], info["nv"])
    assert m.total_mass == pytest.approx(info["total_mass_kg"], rel=1e-15)
    assert m.q_names == info["q_names"]
    # The coupled patella coordinates are computed, not free.
    assert not any(n.endswith("_beta") for n in m.q_names)


@pytest.mark.skipif(not (SHARED_DATA / "opensim").is_dir(), reason="no ../shared/data/opensim")
def test_osim_identify_and_to_osim_match_cli(cli, lab, tmp_path):
    model_path = SHARED_DATA / "opensim" / "subject01.osim"
    files = cli.json("sim", "osim-lab", "--model", model_path, "--out", tmp_path / "lab")
    train = (files["train"][0], files["train"][1])
    mass = files["truth_mass"]
    res = dynid.identify(dynid.Model.load(model_path), trials=[train], subject_mass=mass)
    cli.run("identify", "--model", model_path, "--trajectory", train[0], "--wrench", train[1], "--subject-mass",
            mass, "--out", tmp_path / "id.json", "--out-osim", tmp_path / "cli.osim")
    ref = __import__("json").loads((tmp_path / "id.json").read_text())
    assert res.to_dict()["gravity"] == ref["gravity"]  # the model's own
    for a, b in zip(res.segments, ref["session"]["segments"]):
        assert a["mass"] == pytest.approx(b["mass"], rel=1e-9)
    res.to_osim(tmp_path / "py.osim")
    assert (tmp_path / "py.osim").read_text() == (tmp_path / "cli.osim").read_text()
    # symmetric=True is identify --symmetric.
    sym = dynid.identify(dynid.Model.load(model_path), trials=[train], subject_mass=mass, symmetric=True)
    cli.run("identify", "--model", model_path, "--trajectory", train[0], "--wrench", train[1], "--subject-mass",
            mass, "--symmetric", "--out", tmp_path / "sym.json")
    ref = __import__("json").loads((tmp_path / "sym.json").read_text())
    for a, b in zip(sym.segments, ref["session"]["segments"]):
        assert a["mass"] == pytest.approx(b["mass"], rel=1e-9)
    by = {s["body"]: s for s in sym.segments}
    assert by["femur_l"]["mass"] == pytest.approx(by["femur_r"]["mass"], rel=1e-3)
    with pytest.raises(ValueError, match="not loaded from an .osim"):
        dynid.identify(dynid.Model.load(HUMAN), trials=lab / "trials.csv").to_osim(tmp_path / "x.osim")


def test_urdf_model_with_floating_base(cli, lab):
    urdf = lab / "s2" / "S2.urdf"
    m = dynid.Model.load(urdf)
    info = cli.json("model", "info", urdf)
    assert m.nv == info["nv"] and m.has_floating_base
    arm = dynid.Model.load("builtin:arm6")
    arm.to_urdf(lab / "arm6.urdf")
    fixed = dynid.Model.load(lab / "arm6.urdf")
    floating = dynid.Model.load(lab / "arm6.urdf", floating_base=True)
    assert floating.nv == fixed.nv + 6


def test_identify_matches_cli(cli, lab, tmp_path):
    model = dynid.Model.load(HUMAN)
    res = dynid.identify(model, trials=lab / "trials.csv")
    cli.run("identify", "--model", HUMAN, "--trials", lab / "trials.csv", "--out", tmp_path / "id.json",
            "--out-urdf", tmp_path / "cli.urdf", "--out-opensim", tmp_path / "cli_opensim.csv")
    ref = __import__("json").loads((tmp_path / "id.json").read_text())
    assert res.method == ref["method"] == "bayes"
    assert res.base_names == [p["name"] for p in ref["base_parameters"]]
    np.testing.assert_allclose(res.base_parameters, [p["value"] for p in ref["base_parameters"]], rtol=1e-9,
                               atol=1e-12)
    assert res.total_mass == pytest.approx(ref["total_mass"], rel=1e-9)
    seg = res.segments
    assert [s["body"] for s in seg] == [s["body"] for s in ref["session"]["segments"]]
    for a, b in zip(seg, ref["session"]["segments"]):
        assert a["mass"] == pytest.approx(b["mass"], rel=1e-9)
        np.testing.assert_allclose(a["com"], b["com"], rtol=1e-8, atol=1e-12)
        np.testing.assert_allclose(a["inertia"], b["inertia_com"], rtol=1e-8, atol=1e-12)
        assert a["mass_sd"] == pytest.approx(b["mass_sd"], rel=1e-8)
        assert a["mass"] > 0 and a["physically_consistent"]
    d = res.to_dict()
    assert d["format"] == "dynid-identification" and d["session"]["estimator"]["name"] == "bayes"
    # The identified subject as URDF: the same bodies and masses as the segments, loadable, and the CLI's.
    res.to_urdf(tmp_path / "py.urdf")
    sub = dynid.Model.load(tmp_path / "py.urdf")
    assert sub.total_mass == pytest.approx(sum(s["mass"] for s in seg), rel=1e-9)
    assert sub.total_mass == pytest.approx(dynid.Model.load(tmp_path / "cli.urdf").total_mass, rel=1e-9)
    # The OpenSim segment table: the CLI's, row for row.
    res.to_opensim_segments(tmp_path / "py_opensim.csv")
    ours, theirs = (read_columns_skipping(tmp_path / f) for f in ("py_opensim.csv", "cli_opensim.csv"))
    assert ours.keys() == theirs.keys() and len(ours["mass"]) == 14
    for k in ours:
        np.testing.assert_allclose(ours[k], theirs[k], rtol=1e-8, atol=1e-12)


def test_joint_offsets_match_cli(cli, lab, tmp_path):
    model = dynid.Model.load(HUMAN)
    res = dynid.identify(model, trials=lab / "trials.csv", joint_offset_sd=3.0)
    cli.run("identify", "--model", HUMAN, "--trials", lab / "trials.csv", "--joint-offset-sd", "3",
            "--out", tmp_path / "id.json")
    ref = __import__("json").loads((tmp_path / "id.json").read_text())["session"]["kinematic_offsets"]
    ours = res.to_dict()["session"]["kinematic_offsets"]
    assert [o["joint"] for o in ours] == [o["joint"] for o in ref] and len(ours) == 30
    np.testing.assert_allclose([o["value"] for o in ours], [o["value"] for o in ref], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose([o["sd"] for o in ours], [o["sd"] for o in ref], rtol=1e-9)
    with pytest.raises(ValueError, match="joint_offset_sd"):
        dynid.identify(model, trials=lab / "trials.csv", joint_offset_sd=0.0)


def test_data_weight_matches_cli(cli, lab, tmp_path):
    model = dynid.Model.load(HUMAN)
    res = dynid.identify(model, trials=lab / "trials.csv", data_weight=0.2)
    cli.run("identify", "--model", HUMAN, "--trials", lab / "trials.csv", "--data-weight", "0.2",
            "--out", tmp_path / "id.json")
    whole = __import__("json").loads((tmp_path / "id.json").read_text())
    ref = whole["session"]
    ours = res.to_dict()["session"]
    assert ours["estimator"]["data_weight"] == {"estimated": False, "fixed": 0.2} == ref["estimator"]["data_weight"]
    flat = lambda d: [x for b in d["standard_parameters"] for x in b["values"]]  # noqa: E731
    np.testing.assert_allclose(flat(res.to_dict()), flat(whole), rtol=1e-9, atol=1e-12)
    assert ours["estimator"]["data_tempering"] == pytest.approx(ref["estimator"]["data_tempering"], rel=1e-12)
    assert ours["estimator"]["prior_conflict"] is False
    asked = dynid.identify(model, trials=lab / "trials.csv", prior_conflict=True)
    assert asked.to_dict()["session"]["estimator"]["prior_conflict"] is True
    bounded = dynid.identify(model, trials=lab / "trials.csv", max_data_weight=0.05)
    assert bounded.to_dict()["session"]["estimator"]["data_tempering"] <= 0.05 + 1e-12
    for kw in ({"data_weight": 0.0}, {"max_data_weight": 1.5}, {"data_weight": 0.2, "max_data_weight": 0.5}):
        with pytest.raises(ValueError, match="data_weight"):
            dynid.identify(model, trials=lab / "trials.csv", **kw)


def test_dict_trials_equal_path_trials(lab):
    model = dynid.Model.load(HUMAN)
    paths = trials_of(lab)
    by_path = dynid.identify(model, trials=paths)
    by_dict = dynid.identify(model, trials=[(read_columns(t), read_columns(w)) for t, w in paths])
    np.testing.assert_array_equal(by_path.base_parameters, by_dict.base_parameters)
    np.testing.assert_array_equal(by_path.standard_parameters, by_dict.standard_parameters)


def test_predict_equals_reconstruct(cli, lab, tmp_path):
    model = dynid.Model.load(HUMAN)
    paths = trials_of(lab)
    res = dynid.identify(model, trials=paths, method="ols")
    assert res.standard_parameters is None
    with pytest.raises(ValueError, match="OLS identifies base parameters"):
        res.to_urdf(tmp_path / "x.urdf")
    res.to_json(tmp_path / "ols.json")
    traj = paths[0][0]
    cli.run("reconstruct", "--model", HUMAN, "--params", tmp_path / "ols.json", "--trajectory", traj,
            "--out", tmp_path / "w.csv")
    ref = read_columns(tmp_path / "w.csv")
    w = res.predict(traj)
    assert w.shape == (len(ref["time"]), 6)
    for k, c in enumerate(["fx", "fy", "fz", "mx", "my", "mz"]):
        np.testing.assert_allclose(w[:, k], ref[c], rtol=1e-12, atol=1e-9)
    # The dict form predicts the same.
    np.testing.assert_array_equal(res.predict(read_columns(traj)), w)


def test_validate_matches_identify_validate(cli, lab, tmp_path):
    model = dynid.Model.load(HUMAN)
    (t0, w0), (t1, w1) = trials_of(lab)[:2]
    res = dynid.identify(model, trials=[(t0, w0)])
    (tmp_path / "one.csv").write_text(f"trajectory,wrench\n{t0},{w0}\n")
    cli.run("identify", "--model", HUMAN, "--trials", tmp_path / "one.csv", "--validate", t1, w1,
            "--out", tmp_path / "id.json")
    ref = __import__("json").loads((tmp_path / "id.json").read_text())["validation"][0]
    v = res.validate(t1, w1)
    assert v["processing"] == ref["processing"]
    for key in ("residual", "baseline_residual", "residual_offset_free"):
        np.testing.assert_allclose([c["rms"] for c in v[key]], [c["rms"] for c in ref[key]], rtol=1e-9)
    n = ref["samples"]
    assert v["measured"].shape == v["identified"].shape == v["baseline"].shape == (n, 6)
    rms = np.sqrt(np.mean((v["measured"] - v["identified"]) ** 2, axis=0))
    np.testing.assert_allclose(rms, [c["rms"] for c in ref["residual"]], rtol=1e-9)
    # The positions alone, processed the same way as reconstruct's (no measured wrench: Winter's cutoff).
    w = res.predict(t1, kinematics_cutoff=4.0)
    assert w.shape == (len(read_columns(t1)["time"]), 6)  # derivatives read: every sample kept


def test_bad_input_gives_the_cli_message(cli, lab, tmp_path):
    model = dynid.Model.load(HUMAN)
    t, w = trials_of(lab)[0]
    lines = pathlib.Path(t).read_text().splitlines()
    fields = lines[5].split(",")
    fields[9] = "nan"
    lines[5] = ",".join(fields)
    bad = tmp_path / "bad.csv"
    bad.write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError) as e:
        dynid.identify(model, trials=[(bad, w)])
    r = cli.run("identify", "--model", HUMAN, "--trajectory", bad, "--wrench", w, "--out", tmp_path / "o.json",
                check=False)
    assert r.returncode != 0
    assert str(e.value) in r.stderr
    assert "bad.csv:6" in str(e.value)
    with pytest.raises(OSError, match="missing.csv"):
        dynid.identify(model, trials=[(tmp_path / "missing.csv", w)])
    with pytest.raises(ValueError, match="column"):
        dynid.identify(model, trials=[({"time": [0.0, 0.1]}, read_columns(w))])
    with pytest.raises(TypeError):
        dynid.identify(model, trials=[(1, 2)])
    with pytest.raises(ValueError, match="unknown method"):
        dynid.identify(model, trials=trials_of(lab), method="magic")


def c3d_files():
    return sorted((SHARED_DATA / "c3d").glob("*.c3d")) if (SHARED_DATA / "c3d").is_dir() else []


@pytest.mark.parametrize("path", c3d_files(), ids=lambda p: p.name)
def test_c3d_matches_cli(cli, path, tmp_path):
    c = dynid.C3d.read(path)
    info = cli.json("c3d", "info", path)
    assert c.points.shape == (info["point"]["frames"], len(c.point_labels), 3)
    assert c.point_labels == info["point"]["labels"]
    assert c.analog.shape == (len(c.analog_labels), info["analog"]["samples"])
    assert c.analog_rate == info["analog"]["rate_hz"] and c.point_rate == info["point"]["rate_hz"]
    assert c.analog.base is not None  # a view of analog_samples, not a copy
    if not c.plates:
        return
    cli.run("convert", path, tmp_path / "w.csv")
    ref = read_columns(tmp_path / "w.csv")
    t, w = c.ground_wrench()
    np.testing.assert_allclose(t, ref["time"], rtol=0, atol=1e-12)
    for k, name in enumerate(["fx", "fy", "fz", "mx", "my", "mz"]):
        np.testing.assert_allclose(w[:, k], ref[name], rtol=1e-12, atol=1e-9)
    # The ground-on-body wrench is minus what the plates measure, their moments carried to the lab origin.
    f = sum(p["force"] for p in c.plates)
    m = sum(p["moment"] + np.cross(p["reference_point"], p["force"]) for p in c.plates)
    np.testing.assert_allclose(w[:, :3], -f, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(w[:, 3:], -m, rtol=1e-9, atol=1e-9)
    for p in c.plates:
        assert p["force"].shape == p["moment"].shape == p["cop"].shape == (c.analog_samples.shape[0], 3)
        assert p["corners"].shape == (4, 3)


@pytest.mark.parametrize("path", c3d_files(), ids=lambda p: p.name)
def test_c3d_arrays_equal_ezc3d(path):
    ezc3d = pytest.importorskip("ezc3d")
    c = dynid.C3d.read(path)
    e = ezc3d.c3d(str(path))
    unit = e["parameters"]["POINT"]["UNITS"]["value"][0].strip() if "UNITS" in e["parameters"]["POINT"] else "mm"
    scale = {"mm": 1e-3, "cm": 1e-2, "m": 1.0}.get(unit, 1e-3)
    ez_points = np.transpose(e["data"]["points"][:3], (2, 1, 0)) * scale  # frames × points × 3, metres
    assert ez_points.shape == c.points.shape
    valid = ~np.isnan(c.points)
    np.testing.assert_array_equal(valid, ~np.isnan(ez_points))
    np.testing.assert_allclose(c.points[valid], ez_points[valid], rtol=1e-6, atol=1e-9)
    ez_analog = e["data"]["analogs"][0]  # channels × samples
    assert ez_analog.shape == c.analog.shape
    np.testing.assert_allclose(c.analog, ez_analog, rtol=1e-6, atol=1e-6 * max(1.0, np.abs(ez_analog).max()))
    assert c.point_labels == [s.strip() for s in e["parameters"]["POINT"]["LABELS"]["value"]][: len(c.point_labels)]


def test_database_build_and_recognize_match_cli(cli, db_lab, lab, tmp_path):
    manifest = db_lab / "s1" / "manifest.csv"
    db = dynid.Database.build(manifest, tmp_path / "py.db", model=str(db_lab / "s1" / "S1.urdf"))
    cli.run("db", "build", "--manifest", manifest, "--model", db_lab / "s1" / "S1.urdf", "--out", tmp_path / "cli.db")
    cli_db = dynid.Database.open(tmp_path / "cli.db")
    assert (db.n_motions, db.n_repetitions, db.channels) == (cli_db.n_motions, cli_db.n_repetitions, cli_db.channels)
    assert db.n_repetitions == 2 * db.n_motions
    query = sorted((lab / "s2" / "S2" / "warmup" / "rep01").iterdir())[1]
    ranking = db.recognize(query, eps=0.05)
    ref = cli.json("recognize", "--db", tmp_path / "cli.db", "--query", query, "--eps", "0.05",
                   "--top", str(db.n_motions))
    assert [(r["series"], r["motion"]) for r in ranking] == [(r["series"], r["motion"]) for r in ref["ranking"]]
    np.testing.assert_allclose([r["criterion_percent"] for r in ranking],
                               [r["criterion_percent"] for r in ref["ranking"]], rtol=1e-12)
    assert ranking[0]["closest_repetition"]["subject"] == ref["closest_repetition"]["subject"]
    assert ranking[0]["motion"] == query.name  # S2's M2 is recognised as S1's M2
    # An array query (channels × samples, with its rate) ranks as the file does.
    w = read_columns(query / "wrench.csv")
    arr = np.vstack([w[c] for c in db.channels])
    rate = (len(w["time"]) - 1) / (w["time"][-1] - w["time"][0])
    by_array = db.recognize(arr, eps=0.05, sample_rate=rate)
    np.testing.assert_allclose([r["criterion_percent"] for r in by_array],
                               [r["criterion_percent"] for r in ranking], rtol=1e-9)
    elastic = db.recognize(query, eps=0.05, elastic=0.05)
    ref_e = cli.json("recognize", "--db", tmp_path / "cli.db", "--query", query, "--eps", "0.05", "--elastic",
                     "0.05", "--top", str(db.n_motions))
    np.testing.assert_allclose([r["criterion_percent"] for r in elastic],
                               [r["criterion_percent"] for r in ref_e["ranking"]], rtol=1e-12)
    with pytest.raises(ValueError, match="has not been tuned"):
        db.recognize(query, eps="auto")
    with pytest.raises(ValueError, match="channels"):
        db.recognize(arr[:2], sample_rate=rate)
    with pytest.raises(ValueError, match="sample_rate"):
        db.recognize(arr)


def test_database_tune_matches_cli(cli, db_lab, tmp_path):
    manifest = db_lab / "s1" / "manifest.csv"
    cli.run("db", "build", "--manifest", manifest, "--out", tmp_path / "a.db")
    cli.run("db", "build", "--manifest", manifest, "--out", tmp_path / "b.db")
    grid = dict(eps_grid=[0.02, 0.2], elastic_grid=[0.0, 0.05])
    untuned = dynid.Database.open(tmp_path / "a.db")
    db = untuned.tune(manifest, **grid, recut_grid=["xcorr", "none"])
    got = db.metadata["tuning"]
    ref = cli.json("db", "tune", tmp_path / "b.db", "--manifest", manifest, "--eps-grid", "0.02,0.2",
                   "--elastic-grid", "0,0.05", "--recut-grid", "xcorr,none")
    assert got == ref
    assert untuned.metadata.get("tuning") is None  # the old object reads the file as it was
    assert db.metadata["preprocessing"]["recut"] == got["recut"]
    query = sorted((db_lab / "s1" / "S1" / "warmup" / "rep01").iterdir())[0]
    assert db.recognize(query, eps="auto")[0]["motion"] == query.name
    with pytest.raises(ValueError, match="expected xcorr or none"):
        db.tune(manifest, recut_grid=["sometimes"])
    with pytest.raises(OSError):
        db.tune(tmp_path / "missing.csv")


def test_database_errors():
    with pytest.raises(OSError):
        dynid.Database.open("/nonexistent/x.db")


def test_imu_orientation_matches_cli(cli, lab, tmp_path):
    imu = sorted((lab / "s2" / "S2" / "warmup" / "rep01").iterdir())[0] / "imu_waist.csv"
    cols = read_columns(imu)
    gyr = np.column_stack([cols["gx"], cols["gy"], cols["gz"]])
    acc = np.column_stack([cols["ax"], cols["ay"], cols["az"]])
    rate = (len(cols["time"]) - 1) / (cols["time"][-1] - cols["time"][0])
    for method in ["vqf", "madgwick"]:
        q = dynid.imu.orientation(gyr, acc, rate, method=method)
        cli.run("imu", "orientation", "--imu", imu, "--method", method, "--out", tmp_path / "q.csv")
        ref = read_columns(tmp_path / "q.csv")
        assert q.shape == (len(cols["time"]), 4)
        np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-12)
        np.testing.assert_allclose(q, np.column_stack([ref["qw"], ref["qx"], ref["qy"], ref["qz"]]), atol=1e-9)
    # A sensor at rest with gravity on +z: the identity (w first).
    rest = dynid.imu.orientation(np.zeros((50, 3)), np.tile([0.0, 0.0, 9.81], (50, 1)), 100)
    np.testing.assert_allclose(rest[-1], [1.0, 0.0, 0.0, 0.0], atol=1e-9)
    with pytest.raises(ValueError, match="N × 3"):
        dynid.imu.orientation(np.zeros((5, 2)), np.zeros((5, 3)), 100)
    with pytest.raises(ValueError, match="unknown method"):
        dynid.imu.orientation(gyr, acc, rate, method="kalman")


def test_long_calls_release_the_gil(lab):
    """The main thread keeps running Python while another thread identifies (the engine releases the GIL)."""
    import threading
    import time

    model = dynid.Model.load(HUMAN)
    paths = trials_of(lab) * 4
    span = {}

    def work():
        span["start"] = time.perf_counter()
        dynid.identify(model, trials=paths)
        span["end"] = time.perf_counter()

    worker = threading.Thread(target=work)
    ticks = []
    worker.start()
    while worker.is_alive():
        ticks.append(time.perf_counter())
        time.sleep(0.002)
    worker.join()
    inside = [t for t in ticks if span["start"] < t < span["end"]]
    duration = span["end"] - span["start"]
    # Held for the whole call, the GIL would let the main thread in only around the call (a few ticks); released,
    # the main thread ticks every ~2 ms throughout.
    assert len(inside) >= 0.25 * duration / 0.002, (len(inside), duration)


def test_identify_without_mocap_matches_pipeline(cli, db_lab, lab, tmp_path):
    """The report's method from Python (Database.identify) gives `dynid pipeline --session`'s numbers."""
    s1 = db_lab / "s1"
    cli.run("db", "build", "--manifest", s1 / "manifest.csv", "--model", s1 / "S1.urdf", "--out", tmp_path / "s1.db")
    db = dynid.Database.open(tmp_path / "s1.db")
    motions = sorted((lab / "s2" / "S2" / "warmup" / "rep01").iterdir())
    (tmp_path / "session.csv").write_text("path\n" + "".join(f"{m}\n" for m in motions))
    cli.run("pipeline", "--db", tmp_path / "s1.db", "--model", s1 / "S1.urdf", "--session", tmp_path / "session.csv",
            "--subject-mass", "58", "--subject-height", "1.63", "--subject-sex", "female", "--out", tmp_path / "out")
    ref = __import__("json").loads((tmp_path / "out" / "identification.json").read_text())
    res = db.identify(motions, subject_mass=58, subject_height=1.63, subject_sex="female",
                      model=str(s1 / "S1.urdf"))
    np.testing.assert_allclose(res.base_parameters, [p["value"] for p in ref["base_parameters"]], rtol=1e-9,
                               atol=1e-12)
    rec_ref = __import__("json").loads((tmp_path / "out" / "recognition.json").read_text())["recordings"]
    for a, b in zip(res.recognitions, rec_ref, strict=True):
        assert a["recognised"] == b["recognised"] and a["closest_repetition"] == b["closest_repetition"]
        assert a["base_rerooted_on_feet"] == b["base_rerooted_on_feet"]
        np.testing.assert_allclose(a["placement_shift_m"], b["placement_shift_m"], rtol=1e-12, atol=1e-15)
    # Most of S2's motions are recognised as S1's same motion (the synthetic lab's series differ by motion).
    assert sum(r["recognised"]["motion"] == m.name for r, m in zip(res.recognitions, motions)) >= len(motions) - 2
    assert all(s["mass"] > 0 for s in res.segments)
    res.to_urdf(tmp_path / "subject.urdf")
    sub = dynid.Model.load(tmp_path / "subject.urdf")
    assert sub.q_names == dynid.Model.load(HUMAN).q_names  # builtin:human's joints
    assert sub.total_mass == pytest.approx(58.0, abs=0.5)
    with pytest.raises(ValueError, match="go together"):
        db.identify(motions, subject_mass=58, model=str(s1 / "S1.urdf"))


def test_identify_with_an_imu_grade_matches_pipeline(cli, db_lab, lab, tmp_path):
    """Database.identify(imu_sensors=..., imu_grade="consumer") gives `dynid pipeline --imu-grade consumer`'s IMU
    identification (its error model in the JSON), and a grade without sensors or of an unknown name is refused."""
    s1 = db_lab / "s1"
    cli.run("db", "build", "--manifest", s1 / "manifest.csv", "--model", s1 / "S1.urdf", "--out", tmp_path / "s1.db")
    db = dynid.Database.open(tmp_path / "s1.db")
    motions = sorted((lab / "s2" / "S2" / "warmup" / "rep01").iterdir())[:3]
    (tmp_path / "session.csv").write_text("path\n" + "".join(f"{m}\n" for m in motions))
    sensors = lab / "s2" / "imu_sensors.csv"
    cli.run("pipeline", "--db", tmp_path / "s1.db", "--model", s1 / "S1.urdf", "--session", tmp_path / "session.csv",
            "--subject-mass", "58", "--subject-height", "1.63", "--subject-sex", "female", "--imu-sensors", sensors,
            "--imu-grade", "consumer", "--out", tmp_path / "out")
    ref = __import__("json").loads((tmp_path / "out" / "identification_imu.json").read_text())
    res = db.identify(motions, subject_mass=58, subject_height=1.63, subject_sex="female", model=str(s1 / "S1.urdf"),
                      imu_sensors=sensors, imu_grade="consumer")
    np.testing.assert_allclose(res.base_parameters, [p["value"] for p in ref["base_parameters"]], rtol=1e-9,
                               atol=1e-12)
    assert ref["session"]["kinematic_offsets"], "the consumer grade's mounting was not modelled"
    with pytest.raises(ValueError, match="imu_grade goes with imu_sensors"):
        db.identify(motions, subject_mass=58, subject_height=1.63, imu_grade="consumer")
    with pytest.raises(ValueError, match="gold"):
        db.identify(motions, subject_mass=58, subject_height=1.63, imu_sensors=sensors, imu_grade="gold")


def test_length_unit_mm(lab, tmp_path):
    """Millimetre files (base positions and derivatives, moments in N·mm) with length_unit="mm" give the metre files'
    least-squares identification."""
    model = dynid.Model.load(HUMAN)
    mm_trials = []
    for k, (t, w) in enumerate(trials_of(lab)):
        tc, wc = read_columns(t), read_columns(w)
        for name in tc:
            if name.startswith(("base_p", "base_d")) and not name.startswith("base_dw"):
                tc[name] = tc[name] * 1e3
        for name in ("mx", "my", "mz"):
            wc[name] = wc[name] * 1e3
        mm_trials.append((tc, wc))
    metres = dynid.identify(model, trials=trials_of(lab), method="ols")
    mm = dynid.identify(model, trials=mm_trials, method="ols", length_unit="mm")
    np.testing.assert_allclose(mm.base_parameters, metres.base_parameters, rtol=1e-6, atol=1e-8)
    with pytest.raises(ValueError, match="expected m or mm"):
        dynid.identify(model, trials=mm_trials, length_unit="inch")
