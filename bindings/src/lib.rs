//! ringside-py: the native part of the Python package `ringside` (`ringside._ringside`). The Gymnasium,
//! PettingZoo and vector-env classes are thin Python layers over [`PyEnv`] and [`PyVecEnv`]
//! (bindings/python/ringside). Every error becomes a Python exception; nothing panics across.

use numpy::{PyArray1, PyArray2, PyArray3, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use ringside_env::{ActionMode, ControllerKind, Env, EnvConfig, EnvError, StepInfo, VecEnv, VecStep, OBS_DIM};
use ringside_physics::correction::Mode;

fn err(e: EnvError) -> PyErr {
    match e {
        EnvError::Action { .. } | EnvError::Config(_) => PyValueError::new_err(e.to_string()),
        _ => PyRuntimeError::new_err(e.to_string()),
    }
}

fn mode(s: &str) -> PyResult<Mode> {
    s.parse().map_err(|e: String| PyValueError::new_err(format!("physics: {e}")))
}

/// The environment configuration from keyword arguments (the Python layer documents them).
#[allow(clippy::too_many_arguments)]
fn make_config(
    red: &str,
    blue: &str,
    physics: &str,
    action_mode: &str,
    frames_per_step: Option<usize>,
    max_frames: usize,
    start_distance: f64,
    tolerance: f64,
    rewards: Option<&Bound<'_, PyDict>>,
    models: Option<&Bound<'_, PyDict>>,
) -> PyResult<EnvConfig> {
    let mut c = EnvConfig::default();
    let controller = |s: &str, who: &str| ControllerKind::parse(s).map_err(|e| PyValueError::new_err(format!("{who}: {e}")));
    c.controllers = [controller(red, "red")?, controller(blue, "blue")?];
    c.action_mode = ActionMode::parse(action_mode).map_err(PyValueError::new_err)?;
    c.physics.mode = mode(physics)?;
    c.physics.tolerance_m = tolerance;
    // A latent action covers one policy round: 4 frames unless asked otherwise.
    let round = matches!(c.action_mode, ActionMode::Latent | ActionMode::Residual);
    c.frames_per_step = frames_per_step.unwrap_or(if round { 4 } else { 1 });
    c.max_frames = max_frames;
    c.start_distance_m = start_distance;
    if let Some(d) = rewards {
        for (k, v) in d.iter() {
            let key: String = k.extract()?;
            let value: f64 = v.extract().map_err(|_| PyValueError::new_err(format!("rewards[{key:?}] must be a number")))?;
            let w = &mut c.rewards;
            let slot = match key.as_str() {
                "hit_landed" => &mut w.hit_landed,
                "hit_received" => &mut w.hit_received,
                "penetration" => &mut w.penetration,
                "out_of_ring" => &mut w.out_of_ring,
                "facing_away" => &mut w.facing_away,
                _ => return Err(PyValueError::new_err(format!("rewards: unknown term {key:?}"))),
            };
            *slot = value;
        }
    }
    if let Some(d) = models {
        for (k, v) in d.iter() {
            let key: String = k.extract()?;
            let dir: std::path::PathBuf = v.extract().map_err(|_| PyValueError::new_err(format!("models[{key:?}] must be a path")))?;
            match key.as_str() {
                "policy" => c.policy_model = dir,
                "sparse" => c.sparse_model = dir,
                _ => return Err(PyValueError::new_err(format!("models: unknown key {key:?} (policy, sparse)"))),
            }
        }
    }
    c.validate().map_err(|e| PyValueError::new_err(format!("env config: {e}")))?;
    Ok(c)
}

fn info_dict<'py>(py: Python<'py>, info: &StepInfo, fighter: usize) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let t = &info.terms[fighter];
    d.set_item("reward_hit_landed", t.hit_landed)?;
    d.set_item("reward_hit_received", t.hit_received)?;
    d.set_item("reward_penetration", t.penetration)?;
    d.set_item("reward_out_of_ring", t.out_of_ring)?;
    d.set_item("reward_facing_away", t.facing_away)?;
    d.set_item("hits_landed", info.hits[fighter])?;
    d.set_item("hits_received", info.hits[1 - fighter])?;
    d.set_item("blocks", info.blocks[fighter])?;
    d.set_item("penetrating_pairs_before", info.penetrating_pairs_before)?;
    d.set_item("penetrating_pairs_after", info.penetrating_pairs_after)?;
    d.set_item("max_depth_before_m", info.max_depth_before_m)?;
    d.set_item("max_depth_after_m", info.max_depth_after_m)?;
    d.set_item("frame", info.frame)?;
    d.set_item("termination", info.termination)?;
    Ok(d)
}

/// Reads an action array of any shape holding `n` float32 values, rejecting NaN/inf.
fn action_values(a: &PyReadonlyArrayDyn<'_, f32>, n: usize, what: &str) -> PyResult<Vec<f32>> {
    if a.len() != n {
        return Err(PyValueError::new_err(format!("{what}: expected {n} values, got shape {:?}", a.shape())));
    }
    let v: Vec<f32> = a.as_array().iter().copied().collect();
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(PyValueError::new_err(format!("{what}: element {i} is {} (NaN and inf are rejected)", v[i])));
    }
    Ok(v)
}

/// One bout. Fighter 0 is red, 1 is blue.
#[pyclass(name = "Env", unsendable)]
struct PyEnv {
    env: Env,
}

#[pymethods]
impl PyEnv {
    #[new]
    #[pyo3(signature = (red="external", blue="replay", physics="resolve", action_mode="pose", frames_per_step=None, max_frames=1800, start_distance=1.2, tolerance=0.01, rewards=None, record=false, models=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        red: &str,
        blue: &str,
        physics: &str,
        action_mode: &str,
        frames_per_step: Option<usize>,
        max_frames: usize,
        start_distance: f64,
        tolerance: f64,
        rewards: Option<&Bound<'_, PyDict>>,
        record: bool,
        models: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let config = make_config(red, blue, physics, action_mode, frames_per_step, max_frames, start_distance, tolerance, rewards, models)?;
        let mut env = Env::new(config).map_err(err)?;
        env.set_recording(record);
        Ok(PyEnv { env })
    }

    #[getter]
    fn obs_dim(&self) -> usize {
        OBS_DIM
    }

    #[getter]
    fn action_dim(&self) -> usize {
        self.env.action_dim()
    }

    /// Indices of the fighters whose actions `step` takes.
    #[getter]
    fn externals(&self) -> Vec<usize> {
        (0..2).filter(|&i| self.env.config().controllers[i] == ControllerKind::External).collect()
    }

    /// Returns observations (2, OBS_DIM) float32.
    fn reset<'py>(&mut self, py: Python<'py>, seed: u64) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let (obs, _) = self.env.reset(seed).map_err(err)?;
        Ok(PyArray2::from_vec2(py, &[obs[0].clone(), obs[1].clone()])?)
    }

    /// `actions`: a sequence of two entries (an array for an external fighter, None otherwise). Returns
    /// (obs (2, OBS_DIM), rewards (2,), terminated, truncated, [info_red, info_blue]).
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        red: Option<PyReadonlyArrayDyn<'py, f32>>,
        blue: Option<PyReadonlyArrayDyn<'py, f32>>,
    ) -> PyResult<(Bound<'py, PyArray2<f32>>, Bound<'py, PyArray1<f64>>, bool, bool, Vec<Bound<'py, PyDict>>)> {
        let n = self.env.action_dim();
        let a0 = red.map(|a| action_values(&a, n, "red action")).transpose()?;
        let a1 = blue.map(|a| action_values(&a, n, "blue action")).transpose()?;
        let s = self.env.step([a0.as_deref(), a1.as_deref()]).map_err(err)?;
        let obs = PyArray2::from_vec2(py, &[s.obs[0].clone(), s.obs[1].clone()])?;
        let infos = vec![info_dict(py, &s.info, 0)?, info_dict(py, &s.info, 1)?];
        Ok((obs, PyArray1::from_slice(py, &s.reward), s.terminated, s.truncated, infos))
    }

    /// An RGB image (height, width, 3) uint8 of the current frame.
    #[pyo3(signature = (width=320, height=240))]
    fn render<'py>(&self, py: Python<'py>, width: usize, height: usize) -> PyResult<Bound<'py, PyArray3<u8>>> {
        if width == 0 || height == 0 || width > 4096 || height > 4096 {
            return Err(PyValueError::new_err(format!("render size {width}x{height}: each side must be 1..4096")));
        }
        let img = self.env.render(width, height).ok_or_else(|| PyRuntimeError::new_err("render() before reset()"))?;
        Ok(PyArray1::from_vec(py, img.pixels).reshape([height, width, 3])?)
    }

    /// Writes the frames since the last reset as a bout .npz (the env must be built with record=True).
    fn save_bout(&self, path: &str) -> PyResult<()> {
        self.env.save_bout(std::path::Path::new(path)).map_err(err)
    }
}

/// Many bouts stepped together in Rust threads, with next-step autoreset.
#[pyclass(name = "VecEnv", unsendable)]
struct PyVecEnv {
    env: VecEnv,
    out: VecStep,
}

#[pymethods]
impl PyVecEnv {
    #[new]
    #[pyo3(signature = (num_envs, red="external", blue="replay", physics="resolve", action_mode="pose", frames_per_step=None, max_frames=1800, start_distance=1.2, tolerance=0.01, rewards=None, threads=0, models=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        num_envs: usize,
        red: &str,
        blue: &str,
        physics: &str,
        action_mode: &str,
        frames_per_step: Option<usize>,
        max_frames: usize,
        start_distance: f64,
        tolerance: f64,
        rewards: Option<&Bound<'_, PyDict>>,
        threads: usize,
        models: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let config = make_config(red, blue, physics, action_mode, frames_per_step, max_frames, start_distance, tolerance, rewards, models)?;
        Ok(PyVecEnv { env: VecEnv::new(config, num_envs, threads).map_err(err)?, out: VecStep::default() })
    }

    #[getter]
    fn num_envs(&self) -> usize {
        self.env.num_envs()
    }

    #[getter]
    fn action_dim(&self) -> usize {
        self.env.action_dim()
    }

    #[getter]
    fn externals(&self) -> Vec<usize> {
        self.env.externals().to_vec()
    }

    /// Observations (num_envs, 2, OBS_DIM); bout i is seeded seed + i.
    fn reset<'py>(&mut self, py: Python<'py>, seed: u64) -> PyResult<Bound<'py, PyArray3<f32>>> {
        let s = self.env.reset(seed).map_err(err)?;
        Ok(PyArray1::from_vec(py, s.obs).reshape([self.env.num_envs(), 2, OBS_DIM])?)
    }

    /// `actions` (num_envs, externals, action_dim) float32 → (obs, rewards (num_envs, 2), terminated,
    /// truncated, hits (num_envs, 2), penetrating pairs after correction (num_envs,)).
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArrayDyn<'py, f32>,
    ) -> PyResult<(
        Bound<'py, PyArray3<f32>>,
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray2<i64>>,
    )> {
        let n = self.env.num_envs();
        let want = n * self.env.externals().len() * self.env.action_dim();
        let a = action_values(&actions, want, "actions")?;
        let env = &mut self.env;
        let out = &mut self.out;
        py.detach(|| env.step(&a, out)).map_err(err)?;
        let hits: Vec<i64> = self.env.infos.iter().flat_map(|i| [i.hits[0] as i64, i.hits[1] as i64]).collect();
        Ok((
            PyArray1::from_slice(py, &self.out.obs).reshape([n, 2, OBS_DIM])?,
            PyArray1::from_slice(py, &self.out.rewards).reshape([n, 2])?,
            PyArray1::from_slice(py, &self.out.terminated),
            PyArray1::from_slice(py, &self.out.truncated),
            PyArray1::from_vec(py, hits).reshape([n, 2])?,
        ))
    }
}

#[pymodule]
fn _ringside(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyEnv>()?;
    m.add_class::<PyVecEnv>()?;
    m.add("OBS_DIM", OBS_DIM)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
