//! OpenSim storage files (`io::opensim`): both header styles, tab and space separation, ground reactions turned
//! into dynid's ground-on-body wrench (Y-up → Z-up), the writer's round trip, `dynid convert`, and the errors.

use dynid::io::csv::{WrenchSeries, read_wrench};
use dynid::io::opensim::{UpAxis, grf_mot_text, grf_to_wrench, parse_storage, read_grf};
use nalgebra::{Matrix3, Vector3};
use std::process::Command;

fn dynid(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_dynid")).args(args).output().unwrap()
}

use dynid::io::opensim::GRF_COLUMNS as GRF_LABELS;

/// Two plates (`""` and `1_`, as OpenSim's gait examples name them) in a version-1 file, tab-separated.
fn two_plate_file(rows: &[(f64, [f64; 9], [f64; 9])]) -> String {
    let mut labels = vec!["time".to_string()];
    labels.extend(GRF_LABELS.iter().map(|l| l.to_string()));
    labels.extend(GRF_LABELS.iter().map(|l| format!("1_{l}")));
    let mut s = format!(
        "subject01_walk1_grf.mot\nversion=1\nnRows={}\nnColumns={}\ninDegrees=yes\nendheader\n{}\n",
        rows.len(),
        labels.len(),
        labels.join("\t")
    );
    for (t, a, b) in rows {
        let v: Vec<String> =
            std::iter::once(*t).chain(a.iter().copied()).chain(b.iter().copied()).map(|x| format!("{x}")).collect();
        s.push_str(&v.join("\t"));
        s.push('\n');
    }
    s
}

#[test]
fn both_header_styles_and_separators_parse() {
    let v1 = "walk\nversion=1\nnRows=2\nnColumns=3\ninDegrees=yes\nendheader\ntime\thip_flexion_r\tknee angle r\n0\t10\t-5\n0.01\t11\t-6\n";
    let t = parse_storage(v1, "v1.mot").unwrap();
    assert_eq!(t.name.as_deref(), Some("walk"));
    assert_eq!(t.labels, ["time", "hip_flexion_r", "knee angle r"], "tabs: labels may hold spaces");
    assert_eq!(t.in_degrees(), Some(true));
    assert_eq!(t.column("hip_flexion_r").unwrap(), [10.0, 11.0]);
    // OpenSim 4's .sto header, separated by spaces (other tools), a CRLF file.
    let v2 = "version=1\r\nOpenSimVersion=4.1\r\nDataType=double\r\ninDegrees=no\r\nendheader\r\ntime  a   b\r\n0 1 2\r\n0.5 3 4\r\n";
    let t = parse_storage(v2, "v2.sto").unwrap();
    assert_eq!(t.name, None);
    assert_eq!(t.header_value("OpenSimVersion"), Some("4.1"));
    assert_eq!((t.in_degrees(), t.labels.len(), t.time().to_vec()), (Some(false), 3, vec![0.0, 0.5]));
}

#[test]
fn ground_reactions_become_the_ground_on_body_wrench_about_the_origin_z_up() {
    // Plate 1: force, point, free torque; plate 2 another. Y-up file frame.
    let a = [10.0, 700.0, -20.0, 0.3, 0.0, 0.8, 0.0, 2.5, 0.0];
    let b = [-5.0, 300.0, 15.0, 0.1, 0.01, 1.4, 0.0, -1.0, 0.0];
    let text = two_plate_file(&[(0.0, a, b), (0.01, b, a)]);
    let table = parse_storage(&text, "grf.mot").unwrap();
    let w = grf_to_wrench(&table, "grf.mot", UpAxis::Y).unwrap();
    // Independently: the rotation as a matrix (+90° about X), the moments as p × f + τ in the file frame.
    let r = Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0);
    let v = |x: &[f64]| Vector3::new(x[0], x[1], x[2]);
    for (i, (p1, p2)) in [(a, b), (b, a)].iter().enumerate() {
        let f = v(&p1[0..3]) + v(&p2[0..3]);
        let m = v(&p1[3..6]).cross(&v(&p1[0..3])) + v(&p1[6..9]) + v(&p2[3..6]).cross(&v(&p2[0..3])) + v(&p2[6..9]);
        let (f, m) = (r * f, r * m);
        for k in 0..3 {
            assert!((w.values[i][k] - f[k]).abs() < 1e-9, "sample {i} force {k}");
            assert!((w.values[i][3 + k] - m[k]).abs() < 1e-9, "sample {i} moment {k}");
        }
    }
    // Z-up: the vertical force is the file's y; a single vertical force puts the centre of pressure of the
    // total wrench at its point (x, −z_file): cop = (−my/fz, mx/fz).
    let one = "grf\nendheader\ntime\tground_force_vx\tground_force_vy\tground_force_vz\tground_force_px\tground_force_py\tground_force_pz\tground_torque_x\tground_torque_y\tground_torque_z\n0\t0\t650\t0\t0.25\t0\t0.6\t0\t0\t0\n";
    let w = grf_to_wrench(&parse_storage(one, "one.mot").unwrap(), "one.mot", UpAxis::Y).unwrap();
    let x = w.values[0];
    assert_eq!(x[2], 650.0);
    assert!((-x[4] / x[2] - 0.25).abs() < 1e-12 && (x[3] / x[2] - (-0.6)).abs() < 1e-12, "{x:?}");
    // Already Z-up: no rotation.
    let w = grf_to_wrench(&parse_storage(one, "one.mot").unwrap(), "one.mot", UpAxis::Z).unwrap();
    assert_eq!(w.values[0][1], 650.0);
}

#[test]
fn the_writer_round_trips_exactly_and_read_wrench_reads_mot_files() {
    let wrench = WrenchSeries {
        time: vec![0.0, 0.005, 0.01],
        values: vec![
            [1.5, -2.25, 700.125, 10.0 / 3.0, -0.1, 0.7],
            [0.0, 1e-9, 690.0, 3.0, 0.2, -0.7],
            [-1.0, 2.0, 680.5, 2.0, 0.3, 0.1],
        ],
    };
    for up in [UpAxis::Y, UpAxis::Z] {
        let text = grf_mot_text(&wrench, "round trip", up);
        let back = grf_to_wrench(&parse_storage(&text, "rt.mot").unwrap(), "rt.mot", up).unwrap();
        assert_eq!(back.time, wrench.time);
        for (a, b) in back.values.iter().zip(&wrench.values) {
            for k in 0..6 {
                assert!((a[k] - b[k]).abs() <= 1e-12 * b[k].abs().max(1.0), "{up:?}: {a:?} vs {b:?}");
            }
        }
    }
    let dir = std::env::temp_dir().join(format!("dynid-opensim-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("grf.mot");
    dynid::io::opensim::write_grf(&p, &wrench, UpAxis::Y).unwrap();
    assert_eq!(read_wrench(&p, &Default::default()).unwrap(), read_grf(&p, UpAxis::Y).unwrap());
}

#[test]
fn convert_goes_between_c3d_csv_and_mot() {
    let dir = std::env::temp_dir().join(format!("dynid-opensim-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let c3d = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/c3d/Eb015pi.c3d");
    if !c3d.exists() {
        println!("SKIP convert_goes_between_c3d_csv_and_mot: {} not found", c3d.display());
        return;
    }
    let (csv, mot, back) = (dir.join("w.csv"), dir.join("w.mot"), dir.join("back.csv"));
    for (a, b) in [(&c3d, &csv), (&csv, &mot), (&mot, &back)] {
        let o = dynid(&["convert", a.to_str().unwrap(), b.to_str().unwrap()]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let want = dynid::io::c3d::C3d::read(&c3d).unwrap().ground_wrench(&Default::default()).unwrap();
    let got = read_wrench(&csv, &Default::default()).unwrap();
    let again = read_wrench(&back, &Default::default()).unwrap();
    assert_eq!(got.len(), want.len());
    for ((g, w), a) in got.values.iter().zip(&want.values).zip(&again.values) {
        for k in 0..6 {
            assert!((g[k] - w[k]).abs() <= 1e-9 * w[k].abs().max(1.0));
            assert!((a[k] - g[k]).abs() <= 1e-9 * g[k].abs().max(1.0));
        }
    }
    let o = dynid(&["convert", csv.to_str().unwrap(), dir.join("w.xyz").to_str().unwrap()]);
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("unknown output format"));
}

#[test]
fn bad_storage_files_are_refused_with_file_line_and_column() {
    let e = |text: &str| parse_storage(text, "bad.mot").unwrap_err().to_string();
    assert!(e("time\ta\n0\t1\n").contains("no `endheader`"));
    assert!(e("endheader\n").contains("no column labels"));
    assert!(e("endheader\nt\ta\n0\t1\n").contains("`time`"));
    assert!(e("endheader\ntime\ta\ta\n0\t1\t2\n").contains("appears twice"));
    let m = e("endheader\ntime\ta\n0\t1\n0.1\n");
    assert!(m.contains("bad.mot:4") && m.contains("1 values"), "{m}");
    let m = e("endheader\ntime\ta\n0\t1\n0.1\tx\n");
    assert!(m.contains("bad.mot:4") && m.contains("a: `x` is not a number"), "{m}");
    let m = e("endheader\ntime\ta\n0\tnan\n");
    assert!(m.contains("not a finite number"), "{m}");
    let m = e("nRows=3\nendheader\ntime\ta\n0\t1\n");
    assert!(m.contains("nRows") && m.contains("declares 3"), "{m}");
    let m = e("endheader\ntime\ta\n0\t1\n0\t2\n");
    assert!(m.contains("bad.mot:4") && m.contains("does not increase"), "{m}");
    assert!(e("endheader\ntime\ta\n").contains("no data rows"));
    let t = parse_storage("endheader\ntime\ta\n0\t1\n", "t.mot").unwrap();
    let m = grf_to_wrench(&t, "t.mot", UpAxis::Y).unwrap_err().to_string();
    assert!(m.contains("no ground-reaction columns"), "{m}");
    let partial = "endheader\ntime\tl_ground_force_vx\tl_ground_force_vy\tl_ground_force_vz\tl_ground_force_px\tl_ground_force_py\tl_ground_force_pz\n0\t0\t1\t0\t0\t0\t0\n";
    let m = grf_to_wrench(&parse_storage(partial, "p.mot").unwrap(), "p.mot", UpAxis::Y).unwrap_err().to_string();
    assert!(m.contains("l_ground_torque_x") && m.contains("plate `l_ground_force_`"), "{m}");
}

/// One plate's nine values under a naming scheme: (force, point, torque) column names.
fn plate_file(names: &[([String; 3], [String; 3], [String; 3])], values: &[[f64; 9]]) -> String {
    let mut labels = vec!["time".to_string()];
    for (f, p, t) in names {
        labels.extend(f.iter().chain(p).chain(t).cloned());
    }
    let mut s = format!("endheader\n{}\n", labels.join("\t"));
    for t in 0..2 {
        let mut row = vec![format!("{}", t as f64 * 0.01)];
        for v in values {
            row.extend(v.iter().map(|x| format!("{}", x + t as f64)));
        }
        s.push_str(&row.join("\t"));
        s.push('\n');
    }
    s
}

/// Every naming of OpenSim ground-reaction columns found in the wild gives the same wrench as the canonical one.
#[test]
fn grf_naming_variants_read_alike() {
    let xyz = |f: &dyn Fn(&str) -> String| ["x", "y", "z"].map(f);
    let a = [100.0, 700.0, -20.0, 0.1, 0.0, 0.3, 1.0, 2.0, 3.0];
    let b = [-50.0, 650.0, 10.0, 0.4, 0.0, -0.2, -1.0, 0.5, 0.0];
    let canonical = plate_file(
        &[
            (
                xyz(&|c| format!("ground_force_v{c}")),
                xyz(&|c| format!("ground_force_p{c}")),
                xyz(&|c| format!("ground_torque_{c}")),
            ),
            (
                xyz(&|c| format!("1_ground_force_v{c}")),
                xyz(&|c| format!("1_ground_force_p{c}")),
                xyz(&|c| format!("1_ground_torque_{c}")),
            ),
        ],
        &[a, b],
    );
    let want = grf_to_wrench(&parse_storage(&canonical, "c.mot").unwrap(), "c.mot", UpAxis::Y).unwrap();
    type Columns = ([String; 3], [String; 3], [String; 3]);
    type Scheme<'a> = Box<dyn Fn(&str, &str) -> [Columns; 1] + 'a>;
    let schemes: Vec<Scheme> = vec![
        // r_ / calcn_r_ prefixes
        Box::new(|id, _| {
            [(
                xyz(&|c| format!("{id}ground_force_v{c}")),
                xyz(&|c| format!("{id}ground_force_p{c}")),
                xyz(&|c| format!("{id}ground_torque_{c}")),
            )]
        }),
        // ground_force_r_vx with ground_torque_r_x
        Box::new(|_, id| {
            [(
                xyz(&|c| format!("ground_force_{id}v{c}")),
                xyz(&|c| format!("ground_force_{id}p{c}")),
                xyz(&|c| format!("ground_torque_{id}{c}")),
            )]
        }),
        // ground_force_1_vx with ground_force_1_p* and ground_force_1_m*
        Box::new(|_, id| {
            [(
                xyz(&|c| format!("ground_force_{id}v{c}")),
                xyz(&|c| format!("ground_force_{id}p{c}")),
                xyz(&|c| format!("ground_force_{id}m{c}")),
            )]
        }),
        // ground_moment_
        Box::new(|_, id| {
            [(
                xyz(&|c| format!("ground_force_{id}v{c}")),
                xyz(&|c| format!("ground_force_{id}p{c}")),
                xyz(&|c| format!("ground_moment_{id}{c}")),
            )]
        }),
    ];
    for (k, scheme) in schemes.iter().enumerate() {
        for (pa, pb) in [("r_", "l_"), ("calcn_r_", "calcn_l_"), ("1_", "2_")] {
            let (ia, ib) = (pa, pb);
            let names = [scheme(pa, ia)[0].clone(), scheme(pb, ib)[0].clone()];
            let text = plate_file(&names, &[a, b]);
            let got = grf_to_wrench(&parse_storage(&text, "v.mot").unwrap(), "v.mot", UpAxis::Y)
                .unwrap_or_else(|e| panic!("scheme {k} {pa}/{pb}: {e}"));
            for (x, y) in got.values.iter().zip(&want.values) {
                for i in 0..6 {
                    assert!((x[i] - y[i]).abs() < 1e-9, "scheme {k} {pa}/{pb}: {x:?} vs {y:?}");
                }
            }
        }
    }
}

/// An ExternalLoads XML names the columns authoritatively (here ones no automatic naming would find), its
/// data file relative to itself; forces expressed in a body and forces without a point are refused.
#[test]
fn external_loads_name_the_columns() {
    use dynid::io::opensim::{grf_columns_to_wrench, parse_external_loads, read_external_loads};
    let dir = std::env::temp_dir().join(format!("dynid-extloads-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let force = |name: &str, body: &str, f: &str, p: &str, t: &str| {
        format!(
            "<ExternalForce name=\"{name}\"><applied_to_body>{body}</applied_to_body><force_expressed_in_body>ground</force_expressed_in_body>\
             <point_expressed_in_body>ground</point_expressed_in_body><force_identifier>{f}</force_identifier>\
             <point_identifier>{p}</point_identifier><torque_identifier>{t}</torque_identifier><data_source_name>Unassigned</data_source_name></ExternalForce>"
        )
    };
    let xml = format!(
        "<?xml version=\"1.0\"?>\n<OpenSimDocument Version=\"40000\">\n<ExternalLoads name=\"loads\"><objects>{}{}</objects>\
         <datafile>grf.mot</datafile></ExternalLoads></OpenSimDocument>\n",
        force("right", "calcn_r", "FR", "CR", "TR"),
        force("left", "calcn_l", "FL", "CL", "")
    );
    std::fs::write(dir.join("loads.xml"), &xml).unwrap();
    let xyz = |p: &str| ["x", "y", "z"].map(|c| format!("{p}{c}"));
    let text = plate_file(
        &[(xyz("FR"), xyz("CR"), xyz("TR")), (xyz("FL"), xyz("CL"), xyz("UNUSED"))],
        &[[0.0, 800.0, 0.0, 0.2, 0.0, 0.1, 0.0, 3.0, 0.0], [0.0, 100.0, 0.0, -0.2, 0.0, 0.1, 0.0, 99.0, 0.0]],
    );
    std::fs::write(dir.join("grf.mot"), &text).unwrap();
    let loads = read_external_loads(&dir.join("loads.xml")).unwrap();
    assert_eq!(loads.datafile.as_deref(), Some(dir.join("grf.mot").as_path()));
    assert_eq!(loads.bodies, ["calcn_r", "calcn_l"]);
    let table = dynid::io::opensim::read_storage(&dir.join("grf.mot")).unwrap();
    let w = grf_columns_to_wrench(&table, "grf.mot", UpAxis::Z, &loads.forces).unwrap();
    // Z-up as written: fz... here y is the file's second axis; the left torque is not read (no identifier).
    assert!((w.values[0][1] - 900.0).abs() < 1e-12, "{:?}", w.values[0]);
    assert!((w.values[0][4] - 3.0).abs() < 1e-12, "torque about y: only the right's {:?}", w.values[0]);
    let refuse = |xml: &str| parse_external_loads(xml, "bad.xml").unwrap_err().to_string();
    let m = refuse(&xml.replace("<force_expressed_in_body>ground", "<force_expressed_in_body>calcn_r"));
    assert!(m.starts_with("bad.xml:") && m.contains("right") && m.contains("ground only"), "{m}");
    let m = refuse(&xml.replace("<point_identifier>CR</point_identifier>", ""));
    assert!(m.contains("point_identifier") && m.contains("right"), "{m}");
    assert!(refuse("<robot/>").contains("ExternalLoads"));
    assert!(refuse("<a").contains("XML"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// OpenSim's pelvis rotation, checked by where it turns the pelvis's forward axis (dynid: x forward, y left,
/// z up): `pelvis_rotation` +90° turns it to the left, `pelvis_tilt` +90° up; and body-fixed order — tilt then
/// rotation about the tilted Y — points it to the left, where the fixed-axes order would point it up.
#[test]
fn the_pelvis_rotation_follows_opensims_body_fixed_z_x_y_order_in_z_up_axes() {
    use dynid::io::opensim::pelvis_rotation;
    let forward = |tilt: f64, list: f64, rot: f64| pelvis_rotation(tilt, list, rot, UpAxis::Y) * Vector3::x();
    let close = |a: Vector3<f64>, b: [f64; 3]| (a - Vector3::new(b[0], b[1], b[2])).norm() < 1e-12;
    let q = std::f64::consts::FRAC_PI_2;
    assert!(close(forward(0.0, 0.0, q), [0.0, 1.0, 0.0]), "rotation: {}", forward(0.0, 0.0, q));
    assert!(close(forward(q, 0.0, 0.0), [0.0, 0.0, 1.0]), "tilt: {}", forward(q, 0.0, 0.0));
    assert!(close(forward(q, 0.0, q), [0.0, 1.0, 0.0]), "tilt then rotation: {}", forward(q, 0.0, q));
    // list +90° about the forward axis (OpenSim X): the pelvis's left axis (OpenSim −Z) turns up.
    let left = pelvis_rotation(0.0, q, 0.0, UpAxis::Y) * Vector3::y();
    assert!(close(left, [0.0, 0.0, 1.0]), "list: {left}");
    assert!(
        (pelvis_rotation(0.3, -0.2, 0.5, UpAxis::Y).angle() - pelvis_rotation(0.3, -0.2, 0.5, UpAxis::Z).angle()).abs()
            < 1e-12
    );
}

/// builtin:human from an OpenSim-style coordinates file: the pelvis coordinates give the free-flyer (positions
/// turned Z-up, degrees to radians), joints by their names or through a coordinate map (scale, offset, a
/// constant), velocities differentiated; the errors name what is missing.
#[test]
fn coordinates_become_a_trajectory_of_the_model() {
    use dynid::io::opensim::{CoordinateMapping, coordinates_to_trajectory, read_coordinate_map};
    let model = dynid::model::Model::load("builtin:human", &Default::default()).unwrap();
    let joints: Vec<String> = model
        .joints()
        .iter()
        .filter(|j| !matches!(j.kind, dynid::model::JointKind::Fixed | dynid::model::JointKind::FreeFlyer))
        .map(|j| j.name.clone())
        .collect();
    let mut labels = vec!["time".to_string()];
    labels.extend(dynid::io::opensim::PELVIS_COORDINATES.iter().map(|s| s.to_string()));
    labels.extend(joints.iter().cloned());
    labels.push("knee_angle_r".into());
    let n = 200;
    let mut text = format!(
        "ik\nversion=1\nnRows={n}\nnColumns={}\ninDegrees=yes\nendheader\n{}\n",
        labels.len(),
        labels.join("\t")
    );
    for k in 0..n {
        let t = k as f64 * 0.01;
        let mut row = vec![t, 0.1, 0.9, 0.2, 0.0, 0.0, 0.0];
        row.extend(joints.iter().map(|j| if j == "r_knee" { 10.0 + 20.0 * t } else { 0.0 }));
        row.push(-45.0);
        text.push_str(&row.iter().map(|v| format!("{v}")).collect::<Vec<_>>().join("\t"));
        text.push('\n');
    }
    let table = parse_storage(&text, "ik.mot").unwrap();
    let f = coordinates_to_trajectory(&table, "ik.mot", &model, None, UpAxis::Y, &Default::default()).unwrap();
    let tr = &f.trajectory;
    let knee = model.joints().iter().find(|j| j.name == "r_knee").unwrap();
    let base = &tr.q[0..7];
    assert!(
        (base[0] - 0.1).abs() < 1e-12 && (base[1] + 0.2).abs() < 1e-12 && (base[2] - 0.9).abs() < 1e-12,
        "{base:?}"
    );
    assert!((base[3] - 1.0).abs() < 1e-12, "upright pelvis: identity rotation");
    let k = 100;
    let q = tr.q[k * tr.nq + knee.q_index];
    assert!((q - (10.0 + 20.0 * 1.0f64).to_radians()).abs() < 1e-12, "{q}");
    let v = tr.v[k * tr.nv + knee.v_index];
    assert!((v - 20.0f64.to_radians()).abs() < 1e-6, "differentiated: {v}");
    // A map: OpenSim's knee_angle_r drives r_knee with the opposite sign; l_knee held at 0.1 rad.
    let map = vec![
        CoordinateMapping { coordinate: Some("knee_angle_r".into()), joint: "r_knee".into(), scale: -1.0, offset: 0.0 },
        CoordinateMapping { coordinate: None, joint: "l_knee".into(), scale: 1.0, offset: 0.1 },
    ];
    let f = coordinates_to_trajectory(&table, "ik.mot", &model, Some(&map), UpAxis::Y, &Default::default()).unwrap();
    let l = model.joints().iter().find(|j| j.name == "l_knee").unwrap();
    assert!((f.trajectory.q[knee.q_index] - 45f64.to_radians()).abs() < 1e-12);
    assert!((f.trajectory.q[l.q_index] - 0.1).abs() < 1e-12);
    // The map file reads to the same, and its errors name the line.
    let dir = std::env::temp_dir().join(format!("dynid-opensim-map-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("map.csv");
    std::fs::write(&p, "coordinate,joint,scale,offset\nknee_angle_r,r_knee,-1,\n,l_knee,,0.1\n").unwrap();
    assert_eq!(read_coordinate_map(&p).unwrap(), map);
    std::fs::write(&p, "coordinate,joint,scale\nknee_angle_r,r_knee,minus\n").unwrap();
    let e = read_coordinate_map(&p).unwrap_err().to_string();
    assert!(e.contains("map.csv:2") && e.contains("scale"), "{e}");
    // Errors: a joint without its column; no inDegrees; a map joint the model lacks.
    let short = text.replace("\tr_wrist", "\tr_wrist_gone");
    let e = coordinates_to_trajectory(
        &parse_storage(&short, "s.mot").unwrap(),
        "s.mot",
        &model,
        None,
        UpAxis::Y,
        &Default::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("r_wrist") && e.contains("coordinate map"), "{e}");
    let nodeg = text.replace("inDegrees=yes\n", "");
    let e = coordinates_to_trajectory(
        &parse_storage(&nodeg, "d.mot").unwrap(),
        "d.mot",
        &model,
        None,
        UpAxis::Y,
        &Default::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("inDegrees"), "{e}");
    let bad = vec![CoordinateMapping { coordinate: None, joint: "tail".into(), scale: 1.0, offset: 0.0 }];
    let e = coordinates_to_trajectory(&table, "ik.mot", &model, Some(&bad), UpAxis::Y, &Default::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("tail"), "{e}");
    // read_trajectory reads a .mot by joint names.
    let mot = dir.join("ik.mot");
    std::fs::write(&mot, &text).unwrap();
    let via = dynid::io::csv::read_trajectory(&mot, &model, &Default::default()).unwrap();
    assert_eq!(via.trajectory.q, tr.q);
}

/// One row of a segments table: name, mass, mass σ, mass centre, inertia matrix about it (OpenSim axes).
type SegmentRow = (String, f64, f64, Vector3<f64>, Matrix3<f64>);

fn segment_rows(text: &str) -> Vec<SegmentRow> {
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    assert_eq!(lines.next().unwrap(), dynid::io::opensim::SEGMENT_COLUMNS.join(","));
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let x: Vec<f64> = f[2..].iter().map(|s| s.parse().unwrap()).collect();
            let i = Matrix3::new(x[5], x[8], x[9], x[8], x[6], x[10], x[9], x[10], x[7]);
            (f[0].to_string(), x[0], x[1], Vector3::new(x[2], x[3], x[4]), i)
        })
        .collect()
}

#[test]
fn segments_table_rotates_each_segment_to_opensim_axes_and_combines_torso_and_head() {
    use dynid::io::opensim::{dynid_to_opensim_axes, opensim_bodies_for, segments_table};
    use dynid::model::{Model, UrdfOptions, Workspace, forward_kinematics};
    let model = Model::load("builtin:human:mass=72,height=1.78", &UrdfOptions::default()).unwrap();
    let sd = vec![("torso".to_string(), 0.3), ("head".to_string(), 0.4), ("l_thigh".to_string(), 0.2)];
    let text = segments_table(&model, &opensim_bodies_for(&model), &sd).unwrap();
    let rows = segment_rows(&text);
    assert_eq!(rows.len(), 14);
    // Every kilogram is somewhere, once.
    let total: f64 = rows.iter().map(|r| r.1).sum();
    assert!((total - 72.0).abs() < 1e-9, "{total}");
    let r = dynid_to_opensim_axes();
    // The rotation is proper and turns dynid's up (z) into OpenSim's up (y), dynid's left (y) into OpenSim's −z.
    assert!((r.determinant() - 1.0).abs() < 1e-15);
    assert_eq!(r * Vector3::z(), Vector3::y());
    assert_eq!(r * Vector3::y(), -Vector3::z());
    let body = |n: &str| model.bodies()[model.body_id(n).unwrap()].inertia.unwrap();
    // A single segment: the mass centre and the tensor turned, nothing else (thigh: along −z in dynid, −y here).
    let thigh = rows.iter().find(|x| x.0 == "femur_l").unwrap();
    let t = body("l_thigh");
    assert_eq!(thigh.1, t.mass);
    assert!((thigh.2 - 0.2).abs() < 1e-15);
    assert!((thigh.3 - r * t.com).norm() < 1e-15 && thigh.3.y < 0.0);
    assert!((thigh.4 - r * t.inertia_com * r.transpose()).norm() < 1e-15);
    // The long axis's moment (dynid z) is OpenSim's y moment, the smallest of the thigh's three.
    assert!((thigh.4[(1, 1)] - t.inertia_com[(2, 2)]).abs() < 1e-15);
    assert!(thigh.4[(1, 1)] < thigh.4[(0, 0)] && thigh.4[(1, 1)] < thigh.4[(2, 2)]);
    // torso + head, checked the other way round: both tensors about the world origin, summed, then moved to the
    // combined centre (the parallel-axis theorem used in reverse), in the torso's frame.
    let mut ws = Workspace::new(&model);
    forward_kinematics(&model, &mut ws, &model.neutral_configuration()).unwrap();
    let torso_pose = ws.body_poses[model.body_id("torso").unwrap()];
    let about = |m: f64, c: Vector3<f64>| m * (c.dot(&c) * Matrix3::identity() - c * c.transpose());
    let (mut m_sum, mut first, mut i_origin) = (0.0, Vector3::zeros(), Matrix3::zeros());
    for n in ["torso", "head"] {
        let b = body(n);
        let pose = torso_pose.inverse() * ws.body_poses[model.body_id(n).unwrap()];
        let c = (pose * nalgebra::Point3::from(b.com)).coords;
        let rot = pose.rotation.to_rotation_matrix().into_inner();
        m_sum += b.mass;
        first += b.mass * c;
        i_origin += rot * b.inertia_com * rot.transpose() + about(b.mass, c);
    }
    let com = first / m_sum;
    let expected = r * (i_origin - about(m_sum, com)) * r.transpose();
    let torso = rows.iter().find(|x| x.0 == "torso").unwrap();
    assert!((torso.1 - m_sum).abs() < 1e-12);
    assert!((torso.2 - 0.5).abs() < 1e-15, "{}", torso.2); // √(0.3² + 0.4²)
    assert!((torso.3 - r * com).norm() < 1e-12);
    assert!((torso.4 - expected).norm() < 1e-12 * expected.norm(), "{}\n{}", torso.4, expected);
    // The head sits above the torso's origin: the combined centre is higher than the torso's own.
    assert!(torso.3.y > (r * body("torso").com).y);
    // No σ given: NaN, never a made-up number.
    assert!(rows.iter().find(|x| x.0 == "pelvis").unwrap().2.is_nan());
    // Every row is a rigid body OpenSim accepts (positive definite, triangle inequality).
    for (name, m, _, _, i) in &rows {
        assert!(*m > 0.0 && dynid::model::inertia_problem(i).is_none(), "{name}");
        assert!(i.symmetric_eigenvalues().min() > 0.0, "{name}");
    }
}

#[test]
fn segments_table_of_a_urdf_without_human_bodies_is_one_row_per_body() {
    use dynid::io::opensim::{BodyMapping, opensim_bodies_for, segments_table};
    let model = dynid::model::Model::load("builtin:arm6", &Default::default()).unwrap();
    let mapping = opensim_bodies_for(&model);
    assert!(mapping.iter().all(|m| m.bodies == vec![m.opensim.clone()]));
    let rows = segment_rows(&segments_table(&model, &mapping, &[]).unwrap());
    assert_eq!(rows.len(), mapping.len());
    let bad = [BodyMapping { opensim: "x".into(), bodies: vec!["no_such_body".into()] }];
    let e = segments_table(&model, &bad, &[]).unwrap_err().to_string();
    assert!(e.contains("no_such_body"), "{e}");
}

#[test]
fn pelvis_angles_invert_pelvis_rotation_in_both_frames_and_at_gimbal_lock() {
    use dynid::io::opensim::{pelvis_angles, pelvis_rotation};
    let mut seed = 7u64;
    let mut uniform = |lo: f64, hi: f64| {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        lo + (hi - lo) * ((seed >> 11) as f64 / (1u64 << 53) as f64)
    };
    let pi = std::f64::consts::PI;
    for up in [UpAxis::Y, UpAxis::Z] {
        for _ in 0..500 {
            let (t, l, r) = (uniform(-pi, pi), uniform(-0.49 * pi, 0.49 * pi), uniform(-pi, pi));
            let q = pelvis_rotation(t, l, r, up);
            let (t2, l2, r2) = pelvis_angles(&q, up);
            assert!((t2 - t).abs() < 1e-9 && (l2 - l).abs() < 1e-9 && (r2 - r).abs() < 1e-9, "{t} {l} {r}");
        }
        // Gimbal lock: list ±90°; the angles returned give the same rotation.
        for l in [pi / 2.0, -pi / 2.0] {
            let q = pelvis_rotation(0.4, l, -0.3, up);
            let (t2, l2, r2) = pelvis_angles(&q, up);
            assert!((l2 - l).abs() < 1e-6 && r2 == 0.0);
            assert!(pelvis_rotation(t2, l2, r2, up).angle_to(&q) < 1e-6);
        }
    }
}

#[test]
fn a_trajectory_written_as_coordinates_reads_back_the_same_configurations() {
    use dynid::model::{Model, Trajectory, UrdfOptions};
    use nalgebra::{UnitQuaternion, Vector3};
    let model = Model::load("builtin:human", &UrdfOptions::default()).unwrap();
    let (nq, nv) = (model.nq(), model.nv());
    let mut traj = Trajectory::new(&model);
    for k in 0..200 {
        let t = k as f64 / 100.0;
        let mut q = vec![0.0; nq];
        q[0] = 0.3 * t;
        q[1] = -0.1 + 0.05 * t;
        q[2] = 0.95 + 0.02 * (3.0 * t).sin();
        // A full turn about the vertical over the trial: the pelvis rotation crosses ±180°.
        let r = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 3.5 * t)
            * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 0.2 * (2.0 * t).sin())
            * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -0.3 + 0.1 * t);
        let w = r.quaternion();
        q[3..7].copy_from_slice(&[w.w, w.i, w.j, w.k]);
        for (i, x) in q.iter_mut().enumerate().skip(7) {
            *x = 0.8 * ((i as f64) * 0.37 + 1.3 * t).sin();
        }
        traj.push(t, &q, &vec![0.0; nv], &vec![0.0; nv]).unwrap();
    }
    let dir = std::env::temp_dir().join(format!("dynid-opensim-coords-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("traj.csv");
    dynid::io::csv::write_trajectory(&csv, &model, &traj).unwrap();
    let (mot, back) = (dir.join("ik.mot"), dir.join("back.csv"));
    let s = |p: &std::path::Path| p.to_str().unwrap().to_string();
    for (a, b) in [(s(&csv), s(&mot)), (s(&mot), s(&back))] {
        let out = dynid(&["convert", &a, &b, "--model", "builtin:human", "-q"]);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    }
    let text = std::fs::read_to_string(&mot).unwrap();
    assert!(text.contains("inDegrees=yes") && text.contains("pelvis_tilt\tpelvis_list\tpelvis_rotation"));
    // Unwrapped: no 360° jump in any angle column, though the turn passes ±180°.
    let table = parse_storage(&text, "ik.mot").unwrap();
    for c in ["pelvis_tilt", "pelvis_list", "pelvis_rotation"] {
        let x = table.column(c).unwrap();
        assert!(x.windows(2).all(|w| (w[1] - w[0]).abs() < 10.0), "{c}");
    }
    let read = dynid::io::csv::read_trajectory(&back, &model, &Default::default()).unwrap().trajectory;
    assert_eq!(read.len(), traj.len());
    for k in 0..traj.len() {
        let (a, b) = (&traj.q[k * nq..(k + 1) * nq], &read.q[k * nq..(k + 1) * nq]);
        for i in (0..3).chain(7..nq) {
            assert!((a[i] - b[i]).abs() < 1e-12, "sample {k} q[{i}]: {} vs {}", a[i], b[i]);
        }
        let qa = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(a[3], a[4], a[5], a[6]));
        let qb = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(b[3], b[4], b[5], b[6]));
        assert!(qa.angle_to(&qb) < 1e-9, "sample {k}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
