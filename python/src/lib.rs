//! `dynid._native`: the engine's Python bindings. The Python package (`python/pysrc/dynid`) re-exports these
//! and adds the thin conveniences that are plainer in Python (`dynid.imu`, views such as `C3d.analog`).
//!
//! Every call goes through the same library functions as the CLI (`dynid::method::session` for identification,
//! `dynid::recognition` for recognition, `dynid::io` for the readers), so both give the same numbers on the same
//! inputs; `python/tests` checks that against the CLI. Library errors become `OSError` (a file that cannot be read
//! or written) or `ValueError` (everything else), with the library's message. Long calls release the GIL.
//!
//! Conventions are the engine's: SI units, world z up, quaternions (w, x, y, z), wrenches `fx fy fz mx my mz`
//! (ground on body, about the world origin), standard parameters per body `m, mSx, mSy, mSz, XX, YY, ZZ, YZ,
//! XZ, XY` (mass, first moments m·c, inertia about the body frame's origin).

use dynid::dynamics::ParameterLayout;
use dynid::dynamics::identify::Method;
use dynid::dynamics::session::{
    Cutoff, DataWeight, Offsets, SessionOptions, SessionResult, SessionTrial, identify_session_with_progress,
};
use dynid::io::csv::{self, TrajectoryFile, TrajectoryReadOptions, WrenchReadOptions, WrenchSeries};
use dynid::method::session::{self as msession, SessionSettings};
use dynid::model::{Model as EngineModel, UrdfOptions};
use dynid::recognition::database::Database as EngineDatabase;
use dynid::recognition::recognize::{Matching, Query, RecognizeOptions, prepare_queries, score};
use nalgebra::{DMatrix, Vector3};
use numpy::ndarray::{Array2, Array3};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::{PyOSError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};
use std::path::PathBuf;

/// A library error as the Python exception a user expects, with the library's message.
fn py_err(e: dynid::Error) -> PyErr {
    match e {
        dynid::Error::Io { .. } => PyOSError::new_err(e.to_string()),
        _ => PyValueError::new_err(e.to_string()),
    }
}

trait OrPy<T> {
    fn py(self) -> PyResult<T>;
}

impl<T> OrPy<T> for dynid::Result<T> {
    fn py(self) -> PyResult<T> {
        self.map_err(py_err)
    }
}

/// JSON text into Python objects (through the standard `json` module: exact floats, dicts and lists).
fn json_to_py<'py>(py: Python<'py>, value: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(value).map_err(|e| PyValueError::new_err(e.to_string()))?;
    py.import("json")?.call_method1("loads", (text,))
}

/// A path argument: `str` or any `os.PathLike`.
fn as_path(obj: &Bound<'_, PyAny>) -> PyResult<Option<PathBuf>> {
    if obj.is_instance_of::<pyo3::types::PyString>() || obj.hasattr("__fspath__")? {
        let s: String = obj.py().import("os")?.call_method1("fspath", (obj,))?.extract()?;
        return Ok(Some(PathBuf::from(s)));
    }
    Ok(None)
}

/// A model: `Model.load("builtin:human:mass=72,height=1.78")`, `Model.load("subject.urdf", floating_base=True)`.
#[pyclass(module = "dynid._native", frozen)]
struct Model {
    inner: EngineModel,
    spec: String,
}

#[pymethods]
impl Model {
    /// Loads a model spec: a URDF path or `builtin:NAME[:key=value,...]` (`builtin:human`, `builtin:arm6`, ...).
    /// `floating_base`: attach a URDF's root link by a free-flyer; `strict_inertia`: refuse inertias no rigid
    /// body has instead of warning.
    #[staticmethod]
    #[pyo3(signature = (spec, floating_base = false, strict_inertia = false))]
    fn load(py: Python<'_>, spec: &Bound<'_, PyAny>, floating_base: bool, strict_inertia: bool) -> PyResult<Model> {
        let spec = match as_path(spec)? {
            Some(p) => p.display().to_string(),
            None => return Err(PyTypeError::new_err("Model.load: spec must be a str or a path")),
        };
        let options = UrdfOptions { floating_base, strict_inertia, ..UrdfOptions::default() };
        let inner = py.detach(|| EngineModel::load(&spec, &options)).py()?;
        Ok(Model { inner, spec })
    }

    /// The spec it was loaded from.
    #[getter]
    fn spec(&self) -> &str {
        &self.spec
    }
    #[getter]
    fn name(&self) -> &str {
        self.inner.name()
    }
    /// Configuration size (a free-flyer counts 7: position and quaternion w, x, y, z).
    #[getter]
    fn nq(&self) -> usize {
        self.inner.nq()
    }
    /// Velocity size (a free-flyer counts 6).
    #[getter]
    fn nv(&self) -> usize {
        self.inner.nv()
    }
    /// Total mass, kg.
    #[getter]
    fn total_mass(&self) -> f64 {
        self.inner.total_mass()
    }
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.inner.joints().iter().map(|j| j.name.clone()).collect()
    }
    #[getter]
    fn body_names(&self) -> Vec<String> {
        self.inner.bodies().iter().map(|b| b.name.clone()).collect()
    }
    #[getter]
    fn frame_names(&self) -> Vec<String> {
        self.inner.frame_names().into_iter().map(String::from).collect()
    }
    /// The trajectory CSV's position columns (`base_px … base_qz`, then joints), in q order.
    #[getter]
    fn q_names(&self) -> Vec<String> {
        self.inner.q_names()
    }
    #[getter]
    fn v_names(&self) -> Vec<String> {
        self.inner.v_names()
    }
    #[getter]
    fn has_floating_base(&self) -> bool {
        self.inner.has_floating_base()
    }
    /// The standard parameters' names in identification order (10 per body with an inertia).
    #[getter]
    fn parameter_names(&self) -> PyResult<Vec<String>> {
        Ok(ParameterLayout::new(&self.inner).py()?.names())
    }
    /// The model's own standard parameters (its tables, for a builtin), in `parameter_names` order.
    fn parameters<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let layout = ParameterLayout::new(&self.inner).py()?;
        Ok(layout.model_parameters(&self.inner).into_pyarray(py))
    }
    /// Writes the model as URDF (atomically).
    fn to_urdf(&self, path: &Bound<'_, PyAny>) -> PyResult<()> {
        let path = as_path(path)?.ok_or_else(|| PyTypeError::new_err("to_urdf: path must be a str or a path"))?;
        dynid::model::write_urdf(&self.inner, &path).py()
    }
    fn __repr__(&self) -> String {
        format!(
            "Model({:?}: {} bodies, nq {}, nv {}, {:.3} kg)",
            self.spec,
            self.inner.n_bodies(),
            self.inner.nq(),
            self.inner.nv(),
            self.inner.total_mass()
        )
    }
}

/// A column table given as a dict of 1-D arrays: the CSV text the file readers parse, so that a dict and a file
/// with the same columns give the same numbers and the same errors. Floats are written in Rust's shortest
/// round-trip form (exact).
fn dict_to_csv(dict: &Bound<'_, PyDict>, what: &str) -> PyResult<String> {
    let mut names = Vec::new();
    let mut columns: Vec<Vec<f64>> = Vec::new();
    for (k, v) in dict.iter() {
        let name: String =
            k.extract().map_err(|_| PyTypeError::new_err(format!("{what}: column names must be str")))?;
        let values: Vec<f64> = match v.extract::<PyReadonlyArray1<f64>>() {
            Ok(a) => a.as_array().to_vec(),
            Err(_) => v.extract().map_err(|_| {
                PyTypeError::new_err(format!("{what}: column {name:?} must be a 1-D array or sequence of floats"))
            })?,
        };
        if let Some(first) = columns.first()
            && first.len() != values.len()
        {
            return Err(PyValueError::new_err(format!(
                "{what}: column {name:?} has {} values, column {:?} {}",
                values.len(),
                names[0],
                first.len()
            )));
        }
        names.push(name);
        columns.push(values);
    }
    if names.is_empty() {
        return Err(PyValueError::new_err(format!("{what}: no columns")));
    }
    let mut text = names.join(",");
    text.push('\n');
    for i in 0..columns[0].len() {
        for (c, col) in columns.iter().enumerate() {
            if c > 0 {
                text.push(',');
            }
            let x = col[i];
            // The CSV readers refuse non-finite values by name; keep them spelled so they do.
            if x.is_nan() {
                text.push_str("NaN");
            } else {
                text.push_str(&format!("{x:?}"));
            }
        }
        text.push('\n');
    }
    Ok(text)
}

/// A trajectory argument: a path (CSV, `.mot`, `.sto`) or a dict of columns.
fn read_trajectory_arg(
    obj: &Bound<'_, PyAny>,
    model: &EngineModel,
    what: &str,
    ignore_extra: bool,
    length_unit: csv::LengthUnit,
) -> PyResult<TrajectoryFile> {
    let options = TrajectoryReadOptions {
        ignore_extra_columns: ignore_extra,
        differentiation: csv::DifferentiationOptions { cutoff_hz: 10.0, ..Default::default() },
        length_unit,
    };
    if let Some(p) = as_path(obj)? {
        return obj.py().detach(|| dynid::io::csv::read_trajectory(&p, model, &options)).py();
    }
    if let Ok(d) = obj.cast::<PyDict>() {
        let text = dict_to_csv(d, what)?;
        return obj.py().detach(|| csv::parse_trajectory(&text, what, model, &options)).py();
    }
    Err(PyTypeError::new_err(format!("{what}: expected a path or a dict of columns")))
}

/// A wrench argument: a path (CSV, `.mot`, `.sto`, C3D) or a dict with `time, fx, fy, fz, mx, my, mz`.
fn read_wrench_arg(
    obj: &Bound<'_, PyAny>,
    what: &str,
    ignore_extra: bool,
    length_unit: csv::LengthUnit,
) -> PyResult<WrenchSeries> {
    let options = WrenchReadOptions { ignore_extra_columns: ignore_extra, length_unit };
    if let Some(p) = as_path(obj)? {
        if p.extension().is_some_and(|e| e.eq_ignore_ascii_case("c3d")) {
            return obj.py().detach(|| dynid::io::c3d::C3d::read(&p)?.ground_wrench(&Default::default())).py();
        }
        return obj.py().detach(|| dynid::io::read_wrench_file(&p, &options, None)).py();
    }
    if let Ok(d) = obj.cast::<PyDict>() {
        let text = dict_to_csv(d, what)?;
        return obj.py().detach(|| csv::parse_wrench(&text, what, &options)).py();
    }
    Err(PyTypeError::new_err(format!("{what}: expected a path or a dict of columns")))
}

fn wrench_array<'py>(py: Python<'py>, w: &WrenchSeries) -> Bound<'py, PyArray2<f64>> {
    let flat: Vec<f64> = w.values.iter().flatten().copied().collect();
    Array2::from_shape_vec((w.values.len(), 6), flat).expect("N × 6").into_pyarray(py)
}

fn parse_method(method: Option<&str>) -> PyResult<Option<Method>> {
    method.map(Method::parse).transpose().py()
}

fn parse_cutoff(v: Option<&Bound<'_, PyAny>>, what: &str) -> PyResult<Cutoff> {
    match v {
        None => Ok(Cutoff::Auto),
        Some(v) if v.is_none() => Ok(Cutoff::Auto),
        Some(v) => {
            if let Ok(s) = v.extract::<String>() {
                return msession::parse_cutoff(Some(&s), what).py();
            }
            if let Ok(b) = v.extract::<bool>()
                && !b
            {
                return Ok(Cutoff::Off);
            }
            let f: f64 = v.extract().map_err(|_| {
                PyTypeError::new_err(format!("{what}: expected a frequency in Hz, \"auto\", or False (no filter)"))
            })?;
            msession::parse_cutoff(Some(&f.to_string()), what).py()
        }
    }
}

/// The result of `identify`.
#[pyclass(module = "dynid._native", frozen)]
struct Identification {
    model: EngineModel,
    layout: ParameterLayout,
    options: SessionOptions,
    result: SessionResult,
    json: serde_json::Value,
    /// After recognition (`Database.identify`): per recording, what was recognised and borrowed.
    recognitions: Option<serde_json::Value>,
    /// The model's spec (an `.osim` path for `to_osim`).
    spec: Option<String>,
}

#[pymethods]
impl Identification {
    /// Base parameter values, in the order of `base_names`.
    #[getter]
    fn base_parameters<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.result.identification.base_values.clone().into_pyarray(py)
    }
    /// Base parameter names (linear combinations of standard parameters, e.g. `m_pelvis + m_torso`).
    #[getter]
    fn base_names(&self) -> Vec<String> {
        self.result.identification.base_names.clone()
    }
    /// Relative standard deviation of each base parameter, percent (NaN where undefined).
    #[getter]
    fn base_relative_std_percent<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.result.identification.relative_std.clone().into_pyarray(py)
    }
    /// Standard parameters (10 per body, `Model.parameter_names` order); `None` for OLS, which identifies only
    /// base parameters.
    #[getter]
    fn standard_parameters<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.result.identification.standard.clone().map(|p| p.into_pyarray(py))
    }
    #[getter]
    fn method(&self) -> &'static str {
        self.result.identification.method.name()
    }
    /// Identified total mass, kg.
    #[getter]
    fn total_mass(&self) -> Option<f64> {
        self.result.identification.total_mass
    }
    /// One dict per body (bayes): `body`, `mass`, `mass_sd`, `com` (m, body frame), `com_sd`, `inertia` (about the
    /// CoM, body axes, order XX, YY, ZZ, YZ, XZ, XY), `inertia_sd`, `prior` (the tables), `physically_consistent`.
    #[getter]
    fn segments<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let list = PyList::empty(py);
        for s in &self.result.segments {
            let d = PyDict::new(py);
            d.set_item("body", &s.body)?;
            d.set_item("mass", s.mass)?;
            d.set_item("mass_sd", s.mass_sd)?;
            d.set_item("com", PyArray1::from_slice(py, &[s.com.x, s.com.y, s.com.z]))?;
            d.set_item("com_sd", PyArray1::from_slice(py, &[s.com_sd.x, s.com_sd.y, s.com_sd.z]))?;
            d.set_item("inertia", PyArray1::from_slice(py, &s.inertia))?;
            d.set_item("inertia_sd", PyArray1::from_slice(py, &s.inertia_sd))?;
            let prior = PyDict::new(py);
            prior.set_item("mass", s.prior_mass)?;
            prior.set_item("mass_sd", s.prior_mass_sd)?;
            prior.set_item("com", PyArray1::from_slice(py, &[s.prior_com.x, s.prior_com.y, s.prior_com.z]))?;
            prior.set_item("inertia", PyArray1::from_slice(py, &s.prior_inertia))?;
            d.set_item("prior", prior)?;
            d.set_item("physically_consistent", s.physically_consistent)?;
            list.append(d)?;
        }
        Ok(list.into_any())
    }
    /// After `Database.identify`: per recording, the recognised motion, the closest repetition borrowed, the
    /// windows aligned and whether the base was re-rooted on the stance feet (`dynid pipeline`'s
    /// recognition.json rows); None after `identify`.
    #[getter]
    fn recognitions<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.recognitions.as_ref().map(|r| json_to_py(py, r)).transpose()
    }
    /// The names of `standard_parameters` (the model identification ran on).
    #[getter]
    fn parameter_names(&self) -> Vec<String> {
        self.layout.names()
    }
    /// The identification as `dynid identify` writes it (the same JSON, as dicts and lists).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_to_py(py, &self.json)
    }
    /// Writes the identification JSON (`dynid identify --out`'s format, readable by `dynid reconstruct`).
    fn to_json(&self, path: &Bound<'_, PyAny>) -> PyResult<()> {
        let path = as_path(path)?.ok_or_else(|| PyTypeError::new_err("to_json: path must be a str or a path"))?;
        let text = serde_json::to_string_pretty(&self.json).map_err(|e| PyValueError::new_err(e.to_string()))?;
        dynid::io::write_atomic(&path, text.as_bytes()).py()
    }
    /// The wrench (N × 6: fx, fy, fz, mx, my, mz; N, N·m, world axes about the origin) the identified
    /// parameters predict for a trajectory (a path or a dict of columns), processed as identification processes
    /// a trial (`dynid reconstruct`'s numbers): positions without derivatives low-passed at `kinematics_cutoff`
    /// (Hz, "auto": Winter's analysis of the positions, or False: as read) and differentiated, the ends the
    /// differentiation spoils left out; `cutoff` (Hz) low-passes the prediction (default: none). With a measured
    /// wrench, use `validate`.
    #[pyo3(signature = (trajectory, kinematics_cutoff = None, cutoff = None, ignore_extra_columns = false))]
    fn predict<'py>(
        &self,
        py: Python<'py>,
        trajectory: &Bound<'py, PyAny>,
        kinematics_cutoff: Option<&Bound<'py, PyAny>>,
        cutoff: Option<&Bound<'py, PyAny>>,
        ignore_extra_columns: bool,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let file =
            read_trajectory_arg(trajectory, &self.model, "trajectory", ignore_extra_columns, Default::default())?;
        let kin = parse_cutoff(kinematics_cutoff, "kinematics_cutoff")?;
        let reg = cutoff.filter(|c| !c.is_none()).map(|c| parse_cutoff(Some(c), "cutoff")).transpose()?;
        let phi = msession::prediction_parameters(&self.result);
        let p = py
            .detach(|| {
                dynid::method::unseen::predict_recording(
                    &self.model,
                    &phi,
                    None,
                    "trajectory",
                    &file,
                    None,
                    kin,
                    reg,
                    self.options.gravity,
                )
            })
            .py()?;
        Ok(wrench_array(py, &WrenchSeries { time: p.time, values: p.identified }))
    }
    /// An unseen trial (trajectory and measured wrench: paths or dicts of columns) predicted by the identified
    /// body and by the prior's (the tables; bayes) on the processing identification gives a trial — the kinematics
    /// cutoff by the session's rule or `kinematics_cutoff`, the predicted and measured wrench through the same
    /// parallel filter (`cutoff`, default the session's rule): `dynid identify --validate`'s figures. Returns a
    /// dict: `residual`, `residual_offset_free`, `baseline_residual`, … (per channel `rms`, `normalized_rms`),
    /// `rms_ratio_to_baseline`, `processing`, and the compared series `time`, `measured`, `identified`, `baseline`
    /// (N × 6).
    #[pyo3(signature = (trajectory, wrench, kinematics_cutoff = None, cutoff = None, ignore_extra_columns = false))]
    fn validate<'py>(
        &self,
        py: Python<'py>,
        trajectory: &Bound<'py, PyAny>,
        wrench: &Bound<'py, PyAny>,
        kinematics_cutoff: Option<&Bound<'py, PyAny>>,
        cutoff: Option<&Bound<'py, PyAny>>,
        ignore_extra_columns: bool,
    ) -> PyResult<Bound<'py, PyAny>> {
        let file =
            read_trajectory_arg(trajectory, &self.model, "trajectory", ignore_extra_columns, Default::default())?;
        let measured = read_wrench_arg(wrench, "wrench", ignore_extra_columns, Default::default())?;
        let kin = kinematics_cutoff
            .filter(|c| !c.is_none())
            .map(|c| parse_cutoff(Some(c), "kinematics_cutoff"))
            .transpose()?;
        let reg = cutoff.filter(|c| !c.is_none()).map(|c| parse_cutoff(Some(c), "cutoff")).transpose()?;
        let phi = msession::prediction_parameters(&self.result);
        let baseline = dynid::method::unseen::baseline_parameters(&self.options);
        // The identification's own processing unless told otherwise.
        let mut options = self.options.clone();
        if let Some(k) = kin {
            options.kinematics_cutoff = k;
        }
        if let Some(r) = reg {
            options.regressor_cutoff = r;
        }
        let p = py
            .detach(|| {
                dynid::dynamics::prediction::predict_unseen(
                    &self.model,
                    &phi,
                    baseline.as_deref(),
                    "trajectory",
                    &file,
                    &measured,
                    &options,
                )
            })
            .py()?;
        let d = json_to_py(py, &dynid::method::unseen::prediction_json(&p))?;
        let d = d.cast_into::<PyDict>().map_err(|e| PyTypeError::new_err(e.to_string()))?;
        d.set_item("time", numpy::PyArray1::from_vec(py, p.time.clone()))?;
        let series = |v: &Vec<[f64; 6]>| wrench_array(py, &WrenchSeries { time: p.time.clone(), values: v.clone() });
        d.set_item("measured", series(&p.measured))?;
        d.set_item("identified", series(&p.identified))?;
        d.set_item("baseline", p.baseline.as_ref().map(series))?;
        Ok(d.into_any())
    }
    /// Writes the identified subject as URDF (the model's joints, the identified inertials; bayes only).
    fn to_urdf(&self, path: &Bound<'_, PyAny>) -> PyResult<()> {
        let path = as_path(path)?.ok_or_else(|| PyTypeError::new_err("to_urdf: path must be a str or a path"))?;
        let Some(phi) = &self.result.identification.standard else {
            return Err(PyValueError::new_err(
                "to_urdf: OLS identifies base parameters, not each segment; use method=\"bayes\" (with a prior)",
            ));
        };
        let subject = msession::identified_model(&self.model, &self.layout, phi).py()?;
        dynid::model::write_urdf(&subject, &path).py()
    }
    /// Writes the identified subject as an OpenSim model: the `.osim` the model was loaded from with only each
    /// body's `mass`, `mass_center` and `inertia` changed (`dynid identify --out-osim`; bayes only).
    fn to_osim(&self, path: &Bound<'_, PyAny>) -> PyResult<()> {
        let path = as_path(path)?.ok_or_else(|| PyTypeError::new_err("to_osim: path must be a str or a path"))?;
        let source = self
            .spec
            .as_deref()
            .filter(|s| dynid::model::osim::is_osim_path(std::path::Path::new(s)))
            .ok_or_else(|| PyValueError::new_err("to_osim: the model was not loaded from an .osim file"))?;
        let Some(phi) = &self.result.identification.standard else {
            return Err(PyValueError::new_err(
                "to_osim: OLS identifies base parameters, not each segment; use method=\"bayes\" (with a prior)",
            ));
        };
        let subject = msession::identified_model(&self.model, &self.layout, phi).py()?;
        let osim = dynid::model::osim::read_osim(std::path::Path::new(source)).py()?;
        let inertias: Vec<_> = subject.bodies().iter().map(|b| b.inertia).collect();
        let text = dynid::model::osim::osim_with_inertias(&osim, &inertias).py()?;
        dynid::io::write_atomic(&path, text.as_bytes()).py()
    }
    /// Writes the identified segments as a table for OpenSim (one row per OpenSim body — builtin:human's
    /// segments under the gait models' names, torso + head combined — with mass, its σ, mass centre and inertia
    /// about it in OpenSim's axes: `dynid identify --out-opensim`'s file; bayes only).
    fn to_opensim_segments(&self, path: &Bound<'_, PyAny>) -> PyResult<()> {
        let path = as_path(path)?.ok_or_else(|| PyTypeError::new_err("to_opensim_segments: path must be a path"))?;
        let text = msession::opensim_segments(&self.model, &self.result).py()?;
        dynid::io::write_atomic(&path, text.as_bytes()).py()
    }
    fn __repr__(&self) -> String {
        let id = &self.result.identification;
        format!(
            "Identification({}, {} trials, {} base parameters, total mass {})",
            id.method.name(),
            self.result.trials.len(),
            id.base_values.len(),
            id.total_mass.map(|m| format!("{m:.3} kg")).unwrap_or_else(|| "-".into())
        )
    }
}

/// `joint_offset_sd` (degrees, as `--joint-offset-sd`) in radians, refusing a σ that is not > 0.
fn joint_offset_sd_rad(deg: Option<f64>) -> PyResult<Option<f64>> {
    match deg {
        Some(d) if !(d.is_finite() && d > 0.0) => Err(PyValueError::new_err(format!(
            "joint_offset_sd {d}: must be an angle > 0 degrees (the a-priori σ of each joint's offset)"
        ))),
        d => Ok(d.map(f64::to_radians)),
    }
}

/// Identifies a session of trials with known kinematics (`dynid identify --trials`).
///
/// `trials`: a trials CSV path (`trajectory, wrench[, weight]`) or a list of `(trajectory, wrench)` or
/// `(trajectory, wrench, weight)`, each a path or a dict of 1-D arrays named as the CSV columns.
#[pyfunction]
#[pyo3(signature = (
    model, trials, method = None, prior = None, prior_spread = 1.0, subject_mass = None, mass_sigma = 0.1,
    offsets = None, kinematics_cutoff = None, cutoff = None, gravity = None, ignore_extra_columns = false,
    length_unit = "m", joint_offset_sd = None, max_data_weight = None, data_weight = None, prior_conflict = false,
    symmetric = false
))]
#[allow(clippy::too_many_arguments)]
fn identify(
    py: Python<'_>,
    model: &Model,
    trials: &Bound<'_, PyAny>,
    method: Option<&str>,
    prior: Option<&Bound<'_, PyAny>>,
    prior_spread: f64,
    subject_mass: Option<f64>,
    mass_sigma: f64,
    offsets: Option<&str>,
    kinematics_cutoff: Option<&Bound<'_, PyAny>>,
    cutoff: Option<&Bound<'_, PyAny>>,
    gravity: Option<(f64, f64, f64)>,
    ignore_extra_columns: bool,
    length_unit: &str,
    joint_offset_sd: Option<f64>,
    max_data_weight: Option<f64>,
    data_weight: Option<f64>,
    prior_conflict: bool,
    symmetric: bool,
) -> PyResult<Identification> {
    let m = &model.inner;
    let length_unit = csv::LengthUnit::parse(length_unit).py()?;
    let prior_spec = match prior {
        None => None,
        Some(p) if p.is_none() => None,
        Some(p) => Some(match p.cast::<Model>() {
            Ok(pm) => pm.get().spec.clone(),
            Err(_) => as_path(p)?
                .ok_or_else(|| PyTypeError::new_err("prior: expected a Model, a spec or a path"))?
                .display()
                .to_string(),
        }),
    };
    let (prior_params, prior_source) = msession::prior_for(m, &model.spec, prior_spec.as_deref()).py()?;
    if let Some(s) = subject_mass
        && !(s.is_finite() && s > 0.0)
    {
        return Err(PyValueError::new_err(format!("subject_mass {s}: must be a mass > 0 kg")));
    }
    let settings = SessionSettings {
        method: parse_method(method)?,
        prior_spread,
        subject_mass,
        mass_sigma,
        offsets: offsets.map(Offsets::parse).transpose().py()?,
        kinematics_cutoff: parse_cutoff(kinematics_cutoff, "kinematics_cutoff")?,
        regressor_cutoff: parse_cutoff(cutoff, "cutoff")?,
        // An OpenSim model's own gravity unless told otherwise.
        gravity: match gravity {
            Some(g) => Vector3::new(g.0, g.1, g.2),
            None if dynid::model::osim::is_osim_path(std::path::Path::new(&model.spec)) => {
                dynid::model::osim::read_osim(std::path::Path::new(&model.spec)).py()?.gravity
            }
            None => dynid::dynamics::GRAVITY,
        },
        joint_offset_sd: joint_offset_sd_rad(joint_offset_sd)?,
        data_weight: DataWeight::choose(data_weight, max_data_weight, 1.0, ["data_weight", "max_data_weight"]).py()?,
        prior_conflict,
        symmetric,
        ..SessionSettings::default()
    };
    let options = settings.options(m, &model.spec, prior_params.as_deref()).py()?;
    // The trials, read as the CLI reads them.
    let mut loaded: Vec<(String, TrajectoryFile, WrenchSeries, f64)> = Vec::new();
    if let Some(manifest) = as_path(trials)? {
        for row in msession::read_trials_manifest(&manifest).py()? {
            let (t, w) = py
                .detach(|| -> dynid::Result<_> {
                    let options = TrajectoryReadOptions {
                        ignore_extra_columns,
                        differentiation: csv::DifferentiationOptions { cutoff_hz: 10.0, ..Default::default() },
                        length_unit,
                    };
                    let t = csv::read_trajectory(&row.trajectory, m, &options)?;
                    let w = csv::read_wrench(&row.wrench, &WrenchReadOptions { ignore_extra_columns, length_unit })?;
                    Ok((t, w))
                })
                .py()?;
            loaded.push((row.trajectory.display().to_string(), t, w, row.weight));
        }
    } else {
        let list = trials.try_iter().map_err(|_| {
            PyTypeError::new_err("trials: expected a trials CSV path or a list of (trajectory, wrench[, weight])")
        })?;
        for (k, item) in list.enumerate() {
            let item = item?;
            let tuple = item.cast::<PyTuple>().map_err(|_| {
                PyTypeError::new_err(format!("trials[{k}]: expected a tuple (trajectory, wrench[, weight])"))
            })?;
            if !(2..=3).contains(&tuple.len()) {
                return Err(PyValueError::new_err(format!(
                    "trials[{k}]: expected (trajectory, wrench[, weight]), found {} items",
                    tuple.len()
                )));
            }
            let t0 = tuple.get_item(0)?;
            let name = match as_path(&t0)? {
                Some(p) => p.display().to_string(),
                None => format!("trials[{k}]"),
            };
            let t = read_trajectory_arg(&t0, m, &format!("trials[{k}] trajectory"), ignore_extra_columns, length_unit)?;
            let w = read_wrench_arg(
                &tuple.get_item(1)?,
                &format!("trials[{k}] wrench"),
                ignore_extra_columns,
                length_unit,
            )?;
            let weight: f64 = if tuple.len() == 3 { tuple.get_item(2)?.extract()? } else { 1.0 };
            if !(weight.is_finite() && weight > 0.0) {
                return Err(PyValueError::new_err(format!("trials[{k}]: weight must be > 0, found {weight}")));
            }
            loaded.push((name, t, w, weight));
        }
    }
    if loaded.is_empty() {
        return Err(PyValueError::new_err("trials: no trial given"));
    }
    let layout = ParameterLayout::new(m).py()?;
    let started = std::time::Instant::now();
    let result = py
        .detach(|| {
            let session: Vec<SessionTrial> = loaded
                .iter()
                .map(|(n, t, w, weight)| SessionTrial { name: n, trajectory: t, wrench: w, weight: *weight })
                .collect();
            identify_session_with_progress(m, &session, &options, &mut |_, _| {})
        })
        .py()?;
    let mut json = result.identification.to_json(m, &layout);
    json["prior"] = serde_json::json!(prior_source);
    json["session"] = msession::session_json(&result, &options);
    json["seconds"] = serde_json::json!(started.elapsed().as_secs_f64());
    json["gravity"] = serde_json::json!([options.gravity.x, options.gravity.y, options.gravity.z]);
    Ok(Identification {
        model: m.clone(),
        layout,
        options,
        result,
        json,
        recognitions: None,
        spec: Some(model.spec.clone()),
    })
}

/// `(time, samples × 6)`.
type TimedWrench<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray2<f64>>);

/// A C3D file, read by dynid's reader (`dynid c3d info`'s).
#[pyclass(module = "dynid._native", frozen)]
struct C3d {
    inner: dynid::io::c3d::C3d,
}

fn v3<'py>(py: Python<'py>, v: &[[f64; 3]]) -> Bound<'py, PyArray2<f64>> {
    let flat: Vec<f64> = v.iter().flatten().copied().collect();
    Array2::from_shape_vec((v.len(), 3), flat).expect("N × 3").into_pyarray(py)
}

#[pymethods]
impl C3d {
    #[staticmethod]
    fn read(py: Python<'_>, path: &Bound<'_, PyAny>) -> PyResult<C3d> {
        let path = as_path(path)?.ok_or_else(|| PyTypeError::new_err("C3d.read: path must be a str or a path"))?;
        let inner = py.detach(|| dynid::io::c3d::C3d::read(&path)).py()?;
        Ok(C3d { inner })
    }
    /// Point trajectories, frames × points × 3, metres, lab frame; NaN where a point is invalid.
    #[getter]
    fn points<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray3<f64>> {
        let p = self.inner.points();
        let flat: Vec<f64> = p.as_slice().iter().flat_map(|x| [x[0], x[1], x[2]]).collect();
        Array3::from_shape_vec((p.frames(), p.count(), 3), flat).expect("frames × points × 3").into_pyarray(py)
    }
    /// Point residuals, frames × points, metres (−1 where invalid).
    #[getter]
    fn residuals<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let p = self.inner.points();
        let flat: Vec<f64> = p.as_slice().iter().map(|x| x[3]).collect();
        Array2::from_shape_vec((p.frames(), p.count()), flat).expect("frames × points").into_pyarray(py)
    }
    #[getter]
    fn point_labels(&self) -> Vec<String> {
        self.inner.points().labels.clone()
    }
    #[getter]
    fn point_rate(&self) -> f64 {
        self.inner.points().rate_hz
    }
    /// Analog samples × channels, scaled to their units (`analog` in Python is its channels × samples view).
    #[getter]
    fn analog_samples<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let a = self.inner.analog();
        Array2::from_shape_vec((a.samples(), a.channels.len()), a.as_slice().to_vec())
            .expect("samples × channels")
            .into_pyarray(py)
    }
    #[getter]
    fn analog_labels(&self) -> Vec<String> {
        self.inner.analog().channels.iter().map(|c| c.label.clone()).collect()
    }
    #[getter]
    fn analog_units(&self) -> Vec<String> {
        self.inner.analog().channels.iter().map(|c| c.unit.clone()).collect()
    }
    #[getter]
    fn analog_rate(&self) -> f64 {
        self.inner.analog().rate_hz
    }
    /// The file's first frame number (1-based, as in the header).
    #[getter]
    fn first_frame(&self) -> u64 {
        self.inner.first_frame()
    }
    /// Events: dicts with `label`, `context`, `time_s`, `source`.
    #[getter]
    fn events<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let list = PyList::empty(py);
        for e in self.inner.events() {
            let d = PyDict::new(py);
            d.set_item("label", &e.label)?;
            d.set_item("context", &e.context)?;
            d.set_item("description", &e.description)?;
            d.set_item("time_s", e.time_s)?;
            d.set_item("source", format!("{:?}", e.source).to_lowercase())?;
            list.append(d)?;
        }
        Ok(list.into_any())
    }
    /// Warnings the reader gave (tolerated oddities of the file).
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.inner.warnings().to_vec()
    }
    /// Force plates: dicts with `index`, `type`, `channels`, `corners` (4 × 3 m), `origin`, `reference_point` (the
    /// working surface's centre, m), and per analog sample `force` and `moment` (what the plate measures: the
    /// subject on the plate; moment about `reference_point`), `cop`, `free_moment` (samples × 3, N / N·m / m, lab
    /// frame; NaN below the force threshold for the last two).
    #[getter]
    fn plates<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let (plates, wrenches) =
            py.detach(|| Ok::<_, dynid::Error>((self.inner.force_plates()?, self.inner.plate_wrenches()?))).py()?;
        let list = PyList::empty(py);
        for (p, w) in plates.iter().zip(&wrenches) {
            let d = PyDict::new(py);
            d.set_item("index", p.index)?;
            d.set_item("type", p.plate_type)?;
            d.set_item("channels", p.channels.clone())?;
            d.set_item("corners", v3(py, &p.corners))?;
            d.set_item("origin", PyArray1::from_slice(py, &p.origin))?;
            d.set_item("reference_point", PyArray1::from_slice(py, &w.reference_point))?;
            d.set_item("force", v3(py, &w.force))?;
            d.set_item("moment", v3(py, &w.moment))?;
            d.set_item("cop", v3(py, &w.cop))?;
            d.set_item("free_moment", v3(py, &w.free_moment))?;
            list.append(d)?;
        }
        Ok(list.into_any())
    }
    /// The total ground-on-body wrench of all plates about the lab origin: `(time, values)` with values
    /// samples × 6 (fx, fy, fz, mx, my, mz) — `dynid c3d plates`'s wrench.
    fn ground_wrench<'py>(&self, py: Python<'py>) -> PyResult<TimedWrench<'py>> {
        let w = py.detach(|| self.inner.ground_wrench(&Default::default())).py()?;
        Ok((w.time.clone().into_pyarray(py), wrench_array(py, &w)))
    }
    /// `dynid c3d info --json`'s dump.
    fn info<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_to_py(py, &self.inner.info_json())
    }
    fn __repr__(&self) -> String {
        let p = self.inner.points();
        let a = self.inner.analog();
        format!(
            "C3d({:?}: {} frames × {} points at {} Hz, {} analog channels at {} Hz)",
            self.inner.name(),
            p.frames(),
            p.count(),
            p.rate_hz,
            a.channels.len(),
            a.rate_hz
        )
    }
}

/// A motion database (`dynid db build`'s file).
#[pyclass(module = "dynid._native", frozen)]
struct Database {
    inner: EngineDatabase,
}

#[pymethods]
impl Database {
    #[staticmethod]
    fn open(py: Python<'_>, path: &Bound<'_, PyAny>) -> PyResult<Database> {
        let path = as_path(path)?.ok_or_else(|| PyTypeError::new_err("Database.open: path must be a str or a path"))?;
        Ok(Database { inner: py.detach(|| EngineDatabase::open(&path)).py()? })
    }

    /// Builds a database from a manifest (`dynid db build`): `path, series, motion[, subject, repetition,
    /// trajectory]` rows. Returns the opened database.
    #[staticmethod]
    #[pyo3(signature = (manifest, out, model = None, floating_base = false, channels = None, rate = None,
                        recut = "xcorr", normalize = true, lab_file = "wrench.csv"))]
    #[allow(clippy::too_many_arguments)]
    fn build(
        py: Python<'_>,
        manifest: &Bound<'_, PyAny>,
        out: &Bound<'_, PyAny>,
        model: Option<&str>,
        floating_base: bool,
        channels: Option<Vec<String>>,
        rate: Option<f64>,
        recut: &str,
        normalize: bool,
        lab_file: &str,
    ) -> PyResult<Database> {
        use dynid::recognition::build::{BuildOptions, build_database, read_manifest};
        use dynid::recognition::preprocess::PreprocessOptions;
        let manifest =
            as_path(manifest)?.ok_or_else(|| PyTypeError::new_err("Database.build: manifest must be a path"))?;
        let out = as_path(out)?.ok_or_else(|| PyTypeError::new_err("Database.build: out must be a path"))?;
        let recut = match recut {
            "xcorr" => true,
            "none" => false,
            other => return Err(PyValueError::new_err(format!("recut {other:?}: expected \"xcorr\" or \"none\""))),
        };
        let inner = py
            .detach(|| -> dynid::Result<EngineDatabase> {
                let model = match model {
                    Some(spec) => {
                        let m = EngineModel::load(spec, &UrdfOptions { floating_base, ..UrdfOptions::default() })?;
                        Some((spec.to_string(), dynid::model::fingerprint(&m)))
                    }
                    None => None,
                };
                let entries = read_manifest(&manifest, true)?;
                let options = BuildOptions {
                    channels,
                    lab_file: lab_file.to_string(),
                    sample_rate_hz: rate,
                    preprocess: PreprocessOptions { recut, normalize, ..PreprocessOptions::default() },
                };
                let mut builder = build_database(&entries, &out, &options, &|_, _| {})?;
                if let Some((spec, fp)) = model {
                    builder.model(spec, fp);
                }
                builder.write(&out)?;
                EngineDatabase::open(&out)
            })
            .py()?;
        Ok(Database { inner })
    }

    /// Tunes the database on its build `manifest` (leave-one-out, as `dynid db tune`) and stores the tuning in its
    /// file, which is rewritten atomically (and rebuilt with the other re-cut when `recut_grid` lists both and it
    /// wins). `eps_grid`, `elastic_grid` (0: plain), `recut_grid` (`"xcorr"`, `"none"`; default: the database's
    /// own) default to the CLI's. Returns the database opened on the rewritten file (`metadata["tuning"]` holds
    /// the tuning); this object keeps reading the file as it was: `db = db.tune(manifest)`.
    #[pyo3(signature = (manifest, eps_grid = None, elastic_grid = None, recut_grid = None, lab_file = "wrench.csv"))]
    fn tune(
        &self,
        py: Python<'_>,
        manifest: &Bound<'_, PyAny>,
        eps_grid: Option<Vec<f32>>,
        elastic_grid: Option<Vec<f64>>,
        recut_grid: Option<Vec<String>>,
        lab_file: &str,
    ) -> PyResult<Database> {
        use dynid::recognition::tune::{TuneGrid, tune_database};
        let manifest =
            as_path(manifest)?.ok_or_else(|| PyTypeError::new_err("Database.tune: manifest must be a path"))?;
        let defaults = TuneGrid::default();
        let grid = TuneGrid {
            eps: eps_grid.unwrap_or(defaults.eps),
            band_fractions: elastic_grid.unwrap_or(defaults.band_fractions),
        };
        let path = self.inner.path().to_path_buf();
        let inner = py
            .detach(|| -> dynid::Result<_> {
                let entries = dynid::recognition::build::read_manifest(&manifest, true)?;
                let backend = dynid::compute::Backend::cpu();
                tune_database(&path, &entries, lab_file, &backend, &grid, &recut_grid.unwrap_or_default())?;
                EngineDatabase::open(&path)
            })
            .py()?;
        Ok(Database { inner })
    }

    #[getter]
    fn n_motions(&self) -> usize {
        self.inner.n_motions()
    }
    #[getter]
    fn n_repetitions(&self) -> usize {
        self.inner.n_repetitions()
    }
    #[getter]
    fn channels(&self) -> Vec<String> {
        self.inner.channels().to_vec()
    }
    #[getter]
    fn sample_rate(&self) -> f64 {
        self.inner.sample_rate_hz()
    }
    /// Motions: dicts with `series`, `motion`, `repetitions` (each `subject`, `repetition`, `source`).
    #[getter]
    fn motions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let list = PyList::empty(py);
        for m in self.inner.motions() {
            let d = PyDict::new(py);
            d.set_item("series", m.series)?;
            d.set_item("motion", m.motion)?;
            let reps = PyList::empty(py);
            for r in m.repetitions {
                let rd = PyDict::new(py);
                rd.set_item("subject", &r.subject)?;
                rd.set_item("repetition", r.repetition)?;
                rd.set_item("source", &r.source)?;
                reps.append(rd)?;
            }
            d.set_item("repetitions", reps)?;
            list.append(d)?;
        }
        Ok(list.into_any())
    }
    /// The database's metadata (its JSON header), tuning included when `dynid db tune` stored one.
    #[getter]
    fn metadata<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_to_py(py, self.inner.metadata())
    }

    /// Recognises a query (Algorithm 1): a path (recording CSV, C3D, lab motion directory) or an array
    /// channels × samples in the database's channel order with `sample_rate` (Hz). `eps`: a threshold or
    /// `"auto"` (the tuning `dynid db tune` stored, per `series`); `elastic`: the LCSS band as a fraction of the
    /// length (0: plain). Returns the ranking, best first: dicts with `series`, `motion`, `criterion_percent`,
    /// `best_repetition`, `closest_repetition` (subject, repetition, source), `query_window_s`,
    /// `per_repetition_percent` (None for an excluded repetition) — `dynid recognize --json`'s ranking.
    #[pyo3(signature = (query, eps = None, elastic = None, series = None, sample_rate = None, backend = "cpu",
                        lab_file = "wrench.csv"))]
    #[allow(clippy::too_many_arguments)]
    fn recognize<'py>(
        &self,
        py: Python<'py>,
        query: &Bound<'py, PyAny>,
        eps: Option<&Bound<'py, PyAny>>,
        elastic: Option<f64>,
        series: Option<&str>,
        sample_rate: Option<f64>,
        backend: &str,
        lab_file: &str,
    ) -> PyResult<Bound<'py, PyAny>> {
        let db = &self.inner;
        let q = if let Some(p) = as_path(query)? {
            if sample_rate.is_some() {
                return Err(PyValueError::new_err("sample_rate: only for an array query (a file has its own times)"));
            }
            let file = if p.is_dir() { p.join(lab_file) } else { p.clone() };
            let rec = py.detach(|| dynid::recognition::build::read_recording_file(&file, Some(db.channels()))).py()?;
            Query {
                source: p.display().to_string(),
                sample_rate_hz: rec.sample_rate().py()?,
                data: rec.data,
                exclude: None,
            }
        } else {
            let a: PyReadonlyArray2<f64> = query.extract().map_err(|_| {
                PyTypeError::new_err("query: expected a path or a 2-D float array (channels × samples)")
            })?;
            let a = a.as_array();
            let (c, n) = a.dim();
            if c != db.channels().len() {
                return Err(PyValueError::new_err(format!(
                    "query: expected {} channels ({}) × samples, found {c} rows",
                    db.channels().len(),
                    db.channels().join(", ")
                )));
            }
            let Some(rate) = sample_rate else {
                return Err(PyValueError::new_err("sample_rate: required with an array query (Hz)"));
            };
            if !(rate.is_finite() && rate > 0.0) {
                return Err(PyValueError::new_err(format!("sample_rate {rate}: must be > 0 Hz")));
            }
            if let Some(((ch, s), _)) = a.indexed_iter().find(|(_, x)| !x.is_finite()) {
                return Err(PyValueError::new_err(format!(
                    "query: channel {} sample {s} is not finite",
                    db.channels()[ch]
                )));
            }
            Query {
                source: "array".into(),
                sample_rate_hz: rate,
                data: DMatrix::from_fn(n, c, |i, j| a[[j, i]]),
                exclude: None,
            }
        };
        let (eps, matching, tuned) = resolve_eps(db, eps, elastic, series)?;
        let backend = backend_named(backend)?;
        let options = RecognizeOptions { eps, weights: None, matching };
        let r = py
            .detach(|| {
                let prepared = prepare_queries(db, std::slice::from_ref(&q), series)?;
                score(db, &backend, &prepared, &options)
            })
            .py()?
            .remove(0);
        let list = PyList::empty(py);
        for s in &r.ranking {
            let d = PyDict::new(py);
            d.set_item("series", &s.series)?;
            d.set_item("motion", &s.name)?;
            d.set_item("criterion_percent", s.criterion)?;
            d.set_item("best_repetition", s.best_repetition)?;
            let rep = &db.motion(s.motion).repetitions[s.best_repetition];
            let rd = PyDict::new(py);
            rd.set_item("subject", &rep.subject)?;
            rd.set_item("repetition", rep.repetition)?;
            rd.set_item("source", &rep.source)?;
            d.set_item("closest_repetition", rd)?;
            d.set_item("query_window_s", (s.query_window_s.0, s.query_window_s.1))?;
            let per: Vec<Option<f64>> = s.per_repetition.iter().map(|v| (!v.is_nan()).then_some(*v)).collect();
            d.set_item("per_repetition_percent", per)?;
            d.set_item("eps", eps)?;
            d.set_item("matching", dynid::recognition::evaluate::matching_label(matching))?;
            d.set_item("tuned", tuned.is_some())?;
            list.append(d)?;
        }
        Ok(list.into_any())
    }
    /// The report's method without motion capture (`dynid pipeline --session`): each recording (a C3D file, a
    /// wrench CSV or a lab motion directory; or `(path, imu_dir)` with `imu_sensors`) is recognised, the closest
    /// repetition's motion is borrowed and aligned to its wrench (IMU joints spliced in with `imu_sensors`, a
    /// placements CSV; `imu_grade` — `ideal`, `research`, `consumer`, `lab` or a spec file — models what the
    /// sensors get wrong, as `pipeline --imu-grade`), and all are identified together. With `subject_mass` and
    /// `subject_height`, on
    /// `builtin:human` scaled to the subject under its tables (bayes); without, least squares on the database's
    /// model (`model`, default the spec stored in the database).
    #[pyo3(signature = (recordings, subject_mass = None, subject_height = None, subject_sex = "male", model = None,
                        floating_base = false, eps = None, elastic = None, series = None, imu_sensors = None,
                        imu_mirror = false, backend = "cpu", joint_offset_sd = None, max_data_weight = None,
                        data_weight = None, imu_grade = None))]
    #[allow(clippy::too_many_arguments)]
    fn identify(
        &self,
        py: Python<'_>,
        recordings: &Bound<'_, PyAny>,
        subject_mass: Option<f64>,
        subject_height: Option<f64>,
        subject_sex: &str,
        model: Option<&str>,
        floating_base: bool,
        eps: Option<&Bound<'_, PyAny>>,
        elastic: Option<f64>,
        series: Option<&str>,
        imu_sensors: Option<&Bound<'_, PyAny>>,
        imu_mirror: bool,
        backend: &str,
        joint_offset_sd: Option<f64>,
        max_data_weight: Option<f64>,
        data_weight: Option<f64>,
        imu_grade: Option<&str>,
    ) -> PyResult<Identification> {
        use dynid::method::{ImuSetup, MethodOptions, Recording, Subject, identify_without_mocap};
        if imu_grade.is_some() && imu_sensors.is_none() {
            return Err(PyValueError::new_err("imu_grade goes with imu_sensors"));
        }
        let grade = imu_grade.map(dynid::sim::grade::ImuGrade::parse).transpose().py()?;
        let db = &self.inner;
        let spec = match model {
            Some(m) => m.to_string(),
            None => match db.model() {
                Some(info) => info.name.clone(),
                None => {
                    return Err(PyValueError::new_err(
                        "model: the database stores no model; pass the model it was built with (model=...)",
                    ));
                }
            },
        };
        let db_model = EngineModel::load(&spec, &UrdfOptions { floating_base, ..UrdfOptions::default() }).py()?;
        if let Some(info) = db.model()
            && info.fingerprint != dynid::model::fingerprint(&db_model)
        {
            return Err(PyValueError::new_err(format!(
                "model {spec} is not the model the database was built for ({}, fingerprint {} vs {})",
                info.name,
                info.fingerprint,
                dynid::model::fingerprint(&db_model)
            )));
        }
        let sensors = match imu_sensors {
            None => None,
            Some(p) if p.is_none() => None,
            Some(p) => {
                let path = as_path(p)?.ok_or_else(|| PyTypeError::new_err("imu_sensors: expected a path"))?;
                Some(dynid::imu::body::read_sensor_placements(&path).py()?)
            }
        };
        let mut recs = Vec::new();
        let list = recordings
            .try_iter()
            .map_err(|_| PyTypeError::new_err("recordings: expected a list of paths or of (path, imu_dir)"))?;
        for (k, item) in list.enumerate() {
            let item = item?;
            let (path, imu_dir) = match as_path(&item)? {
                Some(p) => (p, None),
                None => {
                    let t = item.cast::<PyTuple>().map_err(|_| {
                        PyTypeError::new_err(format!("recordings[{k}]: expected a path or (path, imu_dir)"))
                    })?;
                    if t.len() != 2 {
                        return Err(PyValueError::new_err(format!("recordings[{k}]: expected (path, imu_dir)")));
                    }
                    let p = as_path(&t.get_item(0)?)?
                        .ok_or_else(|| PyTypeError::new_err(format!("recordings[{k}][0]: expected a path")))?;
                    (p, as_path(&t.get_item(1)?)?)
                }
            };
            let mut rec = py.detach(|| Recording::read(&path)).py()?;
            if let Some(sensors) = &sensors {
                let dir = imu_dir.unwrap_or_else(|| {
                    if path.is_dir() {
                        path.clone()
                    } else {
                        path.parent().map(|p| p.to_path_buf()).unwrap_or_default()
                    }
                });
                rec = rec.with_imus(&dir, sensors).py()?;
            }
            recs.push(rec);
        }
        let subject = match (subject_mass, subject_height) {
            (Some(mass), Some(height)) => Some(Subject { mass, height, sex: subject_sex.to_string() }),
            (None, None) => None,
            _ => return Err(PyValueError::new_err("subject_mass and subject_height go together")),
        };
        let (eps, matching, _tuned) = resolve_eps(db, eps, elastic, series)?;
        let mut options = MethodOptions::new(RecognizeOptions { eps, weights: None, matching });
        options.series = series.map(String::from);
        options.subject = subject;
        options.backend = backend_named(backend)?;
        options.joint_offset_sd = joint_offset_sd_rad(joint_offset_sd)?;
        options.data_weight = DataWeight::choose(
            data_weight,
            max_data_weight,
            dynid::method::BORROWED_KINEMATICS_MAX_WEIGHT,
            ["data_weight", "max_data_weight"],
        )
        .py()?;
        if let Some(s) = sensors {
            let mut setup = ImuSetup::new(s);
            setup.mirror = imu_mirror;
            setup.grade = grade;
            options.imu = Some(setup);
        }
        let started = std::time::Instant::now();
        let r = py.detach(|| identify_without_mocap(db, &db_model, &recs, &options, &mut |_, _| {})).py()?;
        let mut json = r.identification_json();
        json["seconds"] = serde_json::json!(started.elapsed().as_secs_f64());
        let recognitions = serde_json::json!(
            r.recordings
                .iter()
                .map(|rec| {
                    let mut j = rec.summary_json(db);
                    j["imu_corrected"] = serde_json::json!(rec.imu.is_some());
                    j
                })
                .collect::<Vec<_>>()
        );
        let layout = r.session.layout.clone();
        Ok(Identification {
            model: r.model,
            layout,
            options: r.session_options,
            result: r.session,
            json,
            recognitions: Some(recognitions),
            spec: None,
        })
    }
    fn __repr__(&self) -> String {
        format!(
            "Database({:?}: {} motions, {} repetitions, channels {})",
            self.inner.path().display().to_string(),
            self.inner.n_motions(),
            self.inner.n_repetitions(),
            self.inner.channels().join(", ")
        )
    }
}

/// ε and the matching a recognition uses: `eps` a number, `"auto"` (the database's tuning for `series`) or None
/// (0.05, the report's); `elastic` the LCSS band (0: plain), overriding the tuned matching.
fn resolve_eps(
    db: &EngineDatabase,
    eps: Option<&Bound<'_, PyAny>>,
    elastic: Option<f64>,
    series: Option<&str>,
) -> PyResult<(f32, Matching, Option<dynid::recognition::tune::TunedChoice>)> {
    let explicit = match elastic {
        None => None,
        Some(f) if (0.0..=1.0).contains(&f) => {
            Some(if f == 0.0 { Matching::Plain } else { Matching::Elastic { band_fraction: f } })
        }
        Some(f) => {
            return Err(PyValueError::new_err(format!(
                "elastic {f}: the band is a fraction of the motion's length, in [0, 1]"
            )));
        }
    };
    let (eps, matching, tuned) = match eps {
        Some(e) if e.extract::<String>().is_ok_and(|s| s == "auto") => {
            let Some(t) = dynid::recognition::tune::Tuning::from_database(db).py()? else {
                return Err(PyValueError::new_err(format!(
                    "eps=\"auto\": the database {} has not been tuned; run `dynid db tune {} --manifest <its \
                     build manifest>` (or build it with --tune)",
                    db.path().display(),
                    db.path().display()
                )));
            };
            let c = t.choice(series).py()?.clone();
            (c.eps, explicit.unwrap_or(c.matching), Some(c))
        }
        Some(e) if !e.is_none() => {
            let v: f32 = e.extract().map_err(|_| PyTypeError::new_err("eps: expected a number or \"auto\""))?;
            if !(v.is_finite() && v > 0.0) {
                return Err(PyValueError::new_err(format!("eps {v}: must be > 0")));
            }
            (v, explicit.unwrap_or(Matching::Plain), None)
        }
        _ => (0.05, explicit.unwrap_or(Matching::Plain), None),
    };
    Ok((eps, matching, tuned))
}

fn backend_named(name: &str) -> PyResult<dynid::compute::Backend> {
    match name {
        "cpu" => Ok(dynid::compute::Backend::cpu()),
        "gpu" => dynid::compute::Backend::gpu().py(),
        other => Err(PyValueError::new_err(format!("backend {other:?}: expected \"cpu\" or \"gpu\""))),
    }
}

/// Orientation of one IMU from its gyroscope (rad/s) and accelerometer (m/s²) samples, N × 3 each, at `rate`
/// Hz (optionally a magnetometer, N × 3, any unit): N × 4 quaternions (w, x, y, z), sensor to world (z up).
/// `method`: vqf (offline, the default), vqf-realtime, madgwick, mahony.
#[pyfunction]
#[pyo3(signature = (gyr, acc, rate, method = "vqf", mag = None))]
fn imu_orientation<'py>(
    py: Python<'py>,
    gyr: PyReadonlyArray2<'py, f64>,
    acc: PyReadonlyArray2<'py, f64>,
    rate: f64,
    method: &str,
    mag: Option<PyReadonlyArray2<'py, f64>>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    use dynid::imu::{ImuRecording, OrientationMethod, OrientationOptions, estimate_orientation};
    if !(rate.is_finite() && rate > 0.0) {
        return Err(PyValueError::new_err(format!("rate {rate}: must be > 0 Hz")));
    }
    let rows = |a: &PyReadonlyArray2<'py, f64>, what: &str| -> PyResult<Vec<[f64; 3]>> {
        let a = a.as_array();
        if a.ncols() != 3 {
            return Err(PyValueError::new_err(format!("{what}: expected N × 3, found {} × {}", a.nrows(), a.ncols())));
        }
        Ok(a.rows().into_iter().map(|r| [r[0], r[1], r[2]]).collect())
    };
    let gyro = rows(&gyr, "gyr")?;
    let accel = rows(&acc, "acc")?;
    if gyro.len() != accel.len() {
        return Err(PyValueError::new_err(format!("gyr has {} samples, acc {}", gyro.len(), accel.len())));
    }
    let mag = mag.map(|m| rows(&m, "mag")).transpose()?;
    let method: OrientationMethod = method.parse().py()?;
    let rec = ImuRecording { time: (0..gyro.len()).map(|i| i as f64 / rate).collect(), gyro, acc: accel, mag };
    let q = py.detach(|| estimate_orientation(&rec, method, &OrientationOptions::default())).py()?;
    let flat: Vec<f64> = q.iter().flatten().copied().collect();
    Ok(Array2::from_shape_vec((q.len(), 4), flat).expect("N × 4").into_pyarray(py))
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<Model>()?;
    m.add_class::<Identification>()?;
    m.add_class::<C3d>()?;
    m.add_class::<Database>()?;
    m.add_function(wrap_pyfunction!(identify, m)?)?;
    m.add_function(wrap_pyfunction!(imu_orientation, m)?)?;
    Ok(())
}
