//! ringside-py: the native part of the Python package `ringside` (`ringside._ringside`). The Gymnasium,
//! PettingZoo and vector-env classes are thin Python layers over the native classes `Env` and `VecEnv`
//! (bindings/python/ringside). Every error becomes a Python exception; nothing panics across. Each class
//! holds its Rust state behind a mutex, so an object may be used from any Python thread (one call at a
//! time).

#![warn(missing_docs)]

use std::sync::{Mutex, MutexGuard};

use numpy::{PyArray1, PyArray2, PyArray3, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use ringside_env::{ActionMode, ControllerKind, Env, EnvConfig, EnvError, PolicyFeedback, RewardTerms, StepInfo, VecEnv, VecStep, BODY_STATE_DIM, OBS_DIM};
use ringside_physics::correction::Mode;

fn err(e: EnvError) -> PyErr {
    match e {
        EnvError::Action { .. } | EnvError::Config(_) => PyValueError::new_err(e.to_string()),
        _ => PyRuntimeError::new_err(e.to_string()),
    }
}

/// The lock of an object's Rust state; a poisoned lock (a panic in an earlier call) is a RuntimeError.
fn locked<T>(m: &Mutex<T>) -> PyResult<MutexGuard<'_, T>> {
    m.lock().map_err(|_| PyRuntimeError::new_err("an earlier call on this object failed inside Rust; build a new one"))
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
    normalize_observations: bool,
    rigid: bool,
    blend_chunks: bool,
    assist: Option<f64>,
    feedback: &str,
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
    c.normalize_observations = normalize_observations;
    c.rigid_bodies = rigid;
    c.blend_policy_chunks = blend_chunks;
    c.policy_feedback = PolicyFeedback::parse(feedback).map_err(|e| PyValueError::new_err(format!("feedback: {e}")))?;
    // The agents' own assist; the physics mode, range and NaN are checked with the rest of the config (the
    // error names agent_assist).
    c.agent_assist = assist;
    if let Some(d) = rewards {
        for (k, v) in d.iter() {
            let key: String = k.extract()?;
            let value: f64 = v.extract().map_err(|_| PyValueError::new_err(format!("rewards[{key:?}] must be a number")))?;
            c.rewards.set(&key, value).map_err(|e| PyValueError::new_err(format!("rewards: {e}")))?;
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
    for (name, value) in info.terms[fighter].named() {
        d.set_item(format!("reward_{name}"), value)?;
    }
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
#[pyclass(name = "Env")]
struct PyEnv {
    env: Mutex<Env>,
}

#[pymethods]
impl PyEnv {
    #[new]
    #[pyo3(signature = (red="external", blue="replay", physics="resolve", action_mode="body", frames_per_step=None, max_frames=1800, start_distance=1.2, tolerance=0.01, rewards=None, record=false, models=None, normalize_observations=true, rigid=true, blend_chunks=true, assist=None, record_targets=false, feedback="contact"))]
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
        normalize_observations: bool,
        rigid: bool,
        blend_chunks: bool,
        assist: Option<f64>,
        record_targets: bool,
        feedback: &str,
    ) -> PyResult<Self> {
        let config = make_config(red, blue, physics, action_mode, frames_per_step, max_frames, start_distance, tolerance, rewards, models, normalize_observations, rigid, blend_chunks, assist, feedback)?;
        let mut env = Env::new(config).map_err(err)?;
        env.set_recording(record);
        // With `record`: `save_bout` also writes what the controllers proposed (`target_positions`,
        // `target_rotations`), in physics "dynamic" the targets the bodies tracked.
        env.set_recording_targets(record_targets);
        Ok(PyEnv { env: Mutex::new(env) })
    }

    /// Length of one fighter's observation: OBS_DIM, and BODY_STATE_DIM more in physics "dynamic".
    #[getter]
    fn obs_dim(&self) -> PyResult<usize> {
        Ok(locked(&self.env)?.obs_dim())
    }

    /// Changes the assist (physics "dynamic" only; body weights, 0 to 10) from the next frame on and for
    /// the bouts after the next reset (a curriculum).
    fn set_assist(&self, assist: f64) -> PyResult<()> {
        locked(&self.env)?.set_assist(assist).map_err(err)
    }

    #[getter]
    fn action_dim(&self) -> PyResult<usize> {
        Ok(locked(&self.env)?.action_dim())
    }

    /// Frames each step advances.
    #[getter]
    fn frames_per_step(&self) -> PyResult<usize> {
        Ok(locked(&self.env)?.config().frames_per_step)
    }

    /// Indices of the fighters whose actions `step` takes.
    #[getter]
    fn externals(&self) -> PyResult<Vec<usize>> {
        let env = locked(&self.env)?;
        Ok((0..2).filter(|&i| env.config().controllers[i] == ControllerKind::External).collect())
    }

    /// Returns observations (2, OBS_DIM) float32.
    fn reset<'py>(&self, py: Python<'py>, seed: u64) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let (obs, _) = locked(&self.env)?.reset(seed).map_err(err)?;
        Ok(PyArray2::from_vec2(py, &[obs[0].clone(), obs[1].clone()])?)
    }

    /// The current raw (unnormalised) observations (2, OBS_DIM), whatever `normalize_observations` says.
    fn raw_observations<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let obs = locked(&self.env)?.raw_observations().ok_or_else(|| PyRuntimeError::new_err("raw_observations() before reset()"))?;
        Ok(PyArray2::from_vec2(py, &[obs[0].clone(), obs[1].clone()])?)
    }

    /// `red`, `blue`: each fighter's action (an array for an external fighter, None otherwise). Returns
    /// (obs (2, OBS_DIM), rewards (2,), terminated, truncated, [info_red, info_blue]).
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &self,
        py: Python<'py>,
        red: Option<PyReadonlyArrayDyn<'py, f32>>,
        blue: Option<PyReadonlyArrayDyn<'py, f32>>,
    ) -> PyResult<(Bound<'py, PyArray2<f32>>, Bound<'py, PyArray1<f64>>, bool, bool, Vec<Bound<'py, PyDict>>)> {
        let mut env = locked(&self.env)?;
        let n = env.action_dim();
        let a0 = red.map(|a| action_values(&a, n, "red action")).transpose()?;
        let a1 = blue.map(|a| action_values(&a, n, "blue action")).transpose()?;
        let s = env.step([a0.as_deref(), a1.as_deref()]).map_err(err)?;
        let obs = PyArray2::from_vec2(py, &[s.obs[0].clone(), s.obs[1].clone()])?;
        let infos = vec![info_dict(py, &s.info, 0)?, info_dict(py, &s.info, 1)?];
        Ok((obs, PyArray1::from_slice(py, &s.reward), s.terminated, s.truncated, infos))
    }

    /// An RGB image (height, width, 3) uint8 of the current frame.
    #[pyo3(signature = (width=320, height=240))]
    fn render<'py>(&self, py: Python<'py>, width: usize, height: usize) -> PyResult<Bound<'py, PyArray3<u8>>> {
        check_render_size(width, height)?;
        let img = locked(&self.env)?.render(width, height).ok_or_else(|| PyRuntimeError::new_err("render() before reset()"))?;
        Ok(PyArray1::from_vec(py, img.pixels).reshape([height, width, 3])?)
    }

    /// Writes the frames since the last reset as a bout .npz (the env must be built with record=True).
    fn save_bout(&self, path: &str) -> PyResult<()> {
        locked(&self.env)?.save_bout(std::path::Path::new(path)).map_err(err)
    }
}

fn check_render_size(width: usize, height: usize) -> PyResult<()> {
    if width == 0 || height == 0 || width > 4096 || height > 4096 {
        return Err(PyValueError::new_err(format!("render size {width}x{height}: each side must be 1..4096")));
    }
    Ok(())
}

/// The names of the reward terms, in the order of the vector env's `reward_terms` array.
fn reward_term_names() -> Vec<&'static str> {
    RewardTerms::default().named().iter().map(|(n, _)| *n).collect()
}

/// Many bouts stepped together in Rust threads, with next-step autoreset.
#[pyclass(name = "VecEnv")]
struct PyVecEnv {
    inner: Mutex<(VecEnv, VecStep)>,
}

#[pymethods]
impl PyVecEnv {
    #[new]
    #[pyo3(signature = (num_envs, red="external", blue="replay", physics="resolve", action_mode="body", frames_per_step=None, max_frames=1800, start_distance=1.2, tolerance=0.01, rewards=None, threads=0, models=None, normalize_observations=true, rigid=true, blend_chunks=true, policy_threads=1, assist=None, feedback="contact"))]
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
        normalize_observations: bool,
        rigid: bool,
        blend_chunks: bool,
        policy_threads: usize,
        assist: Option<f64>,
        feedback: &str,
    ) -> PyResult<Self> {
        let config = make_config(red, blue, physics, action_mode, frames_per_step, max_frames, start_distance, tolerance, rewards, models, normalize_observations, rigid, blend_chunks, assist, feedback)?;
        let mut env = VecEnv::new(config, num_envs, threads).map_err(err)?;
        env.set_policy_threads(policy_threads).map_err(err)?;
        Ok(PyVecEnv { inner: Mutex::new((env, VecStep::default())) })
    }

    #[getter]
    fn num_envs(&self) -> PyResult<usize> {
        Ok(locked(&self.inner)?.0.num_envs())
    }

    #[getter]
    fn action_dim(&self) -> PyResult<usize> {
        Ok(locked(&self.inner)?.0.action_dim())
    }

    /// Length of one fighter's observation (see Env.obs_dim).
    #[getter]
    fn obs_dim(&self) -> PyResult<usize> {
        Ok(locked(&self.inner)?.0.obs_dim())
    }

    /// Changes every bout's assist (see Env.set_assist).
    fn set_assist(&self, assist: f64) -> PyResult<()> {
        locked(&self.inner)?.0.set_assist(assist).map_err(err)
    }

    #[getter]
    fn externals(&self) -> PyResult<Vec<usize>> {
        Ok(locked(&self.inner)?.0.externals().to_vec())
    }

    /// The names of the reward terms, the last axis of `infos()["reward_terms"]`.
    #[getter]
    fn reward_terms(&self) -> Vec<&'static str> {
        reward_term_names()
    }

    /// Observations (num_envs, 2, OBS_DIM); bout i is seeded seed + i.
    fn reset<'py>(&self, py: Python<'py>, seed: u64) -> PyResult<Bound<'py, PyArray3<f32>>> {
        let mut g = locked(&self.inner)?;
        let n = g.0.num_envs();
        let s = g.0.reset(seed).map_err(err)?;
        let dim = g.0.obs_dim();
        Ok(PyArray1::from_vec(py, s.obs).reshape([n, 2, dim])?)
    }

    /// `actions` (num_envs, externals, action_dim) float32 → (obs, rewards (num_envs, 2), terminated,
    /// truncated); the step's details are then in [`PyVecEnv::infos`].
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &self,
        py: Python<'py>,
        actions: PyReadonlyArrayDyn<'py, f32>,
    ) -> PyResult<(Bound<'py, PyArray3<f32>>, Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<bool>>, Bound<'py, PyArray1<bool>>)> {
        let (n, want) = {
            let g = locked(&self.inner)?;
            (g.0.num_envs(), g.0.num_envs() * g.0.externals().len() * g.0.action_dim())
        };
        let a = action_values(&actions, want, "actions")?;
        py.detach(|| -> Result<(), PyErr> {
            let mut g = locked(&self.inner)?;
            let (env, out) = &mut *g;
            env.step(&a, out).map_err(err)
        })?;
        let g = locked(&self.inner)?;
        let out = &g.1;
        Ok((
            PyArray1::from_slice(py, &out.obs).reshape([n, 2, g.0.obs_dim()])?,
            PyArray1::from_slice(py, &out.rewards).reshape([n, 2])?,
            PyArray1::from_slice(py, &out.terminated),
            PyArray1::from_slice(py, &out.truncated),
        ))
    }

    /// The last step's details per bout: `reward_terms` (num_envs, 2, terms) in the order of
    /// `reward_terms`, `hits` and `blocks` (num_envs, 2), `frame` (num_envs,), `termination` (a list of
    /// "knockdown", "out_of_ring" or ""), `penetrating_pairs_after` (num_envs,), `max_depth_before_m`
    /// (num_envs,).
    fn infos<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let g = locked(&self.inner)?;
        let infos = &g.0.infos;
        let n = infos.len();
        let k = reward_term_names().len();
        let terms: Vec<f64> = infos.iter().flat_map(|i| i.terms.iter().flat_map(|t| t.named().map(|(_, v)| v))).collect();
        let d = PyDict::new(py);
        d.set_item("reward_terms", PyArray1::from_vec(py, terms).reshape([n, 2, k])?)?;
        let pair = |f: &dyn Fn(&StepInfo) -> [usize; 2]| -> Vec<i64> { infos.iter().flat_map(|i| f(i).map(|x| x as i64)).collect() };
        d.set_item("hits", PyArray1::from_vec(py, pair(&|i| i.hits)).reshape([n, 2])?)?;
        d.set_item("blocks", PyArray1::from_vec(py, pair(&|i| i.blocks)).reshape([n, 2])?)?;
        d.set_item("frame", PyArray1::from_vec(py, infos.iter().map(|i| i.frame as i64).collect::<Vec<_>>()))?;
        d.set_item("termination", infos.iter().map(|i| i.termination).collect::<Vec<_>>())?;
        d.set_item("penetrating_pairs_after", PyArray1::from_vec(py, infos.iter().map(|i| i.penetrating_pairs_after as i64).collect::<Vec<_>>()))?;
        d.set_item("max_depth_before_m", PyArray1::from_vec(py, infos.iter().map(|i| i.max_depth_before_m).collect::<Vec<_>>()))?;
        Ok(d)
    }

    /// Resets now every bout that ended on the last step (same-step autoreset, as Stable-Baselines3 wants);
    /// returns (their indices, the new observations of every bout (num_envs, 2, OBS_DIM): rows of bouts not
    /// reset are zero).
    fn reset_ended<'py>(&self, py: Python<'py>) -> PyResult<(Vec<usize>, Bound<'py, PyArray3<f32>>)> {
        let mut g = locked(&self.inner)?;
        let n = g.0.num_envs();
        let mut out = VecStep::default();
        let done = g.0.reset_ended(&mut out).map_err(err)?;
        let dim = g.0.obs_dim();
        Ok((done, PyArray1::from_vec(py, out.obs).reshape([n, 2, dim])?))
    }

    /// An RGB image (height, width, 3) uint8 of bout `index`'s current frame.
    #[pyo3(signature = (index, width=320, height=240))]
    fn render<'py>(&self, py: Python<'py>, index: usize, width: usize, height: usize) -> PyResult<Bound<'py, PyArray3<u8>>> {
        check_render_size(width, height)?;
        let g = locked(&self.inner)?;
        let n = g.0.num_envs();
        let env = g.0.env(index).ok_or_else(|| PyValueError::new_err(format!("render: index {index} out of range (num_envs {n})")))?;
        let img = env.render(width, height).ok_or_else(|| PyRuntimeError::new_err("render() before reset()"))?;
        Ok(PyArray1::from_vec(py, img.pixels).reshape([height, width, 3])?)
    }
}

/// Registers the package's data folder as the bundled assets (`ringside/__init__.py` calls it on import;
/// `RINGSIDE_ASSETS`, when set, still wins). ValueError if the folder does not hold the assets.
#[pyfunction]
fn set_assets_dir(path: std::path::PathBuf) -> PyResult<()> {
    ringside_motion::assets::set_package_dir(&path).map_err(PyValueError::new_err)
}

/// The assets folder that bouts load from (see `set_assets_dir`); RuntimeError naming the places looked at
/// when none is found.
#[pyfunction]
fn assets_dir() -> PyResult<std::path::PathBuf> {
    ringside_motion::assets::dir().map_err(PyRuntimeError::new_err)
}

/// libtorch's numerics in this process (``RINGSIDE_NUMERICS``), pinned now if they are not yet: ``mode`` (``pinned`` or ``native``),
/// ``reference`` (the canary has the bits of every pinned x86-64 machine with AVX2 and FMA), ``canary``,
/// ``mkl_branch``, ``onednn_enabled`` and ``cpu_has_avx2_fma``.
#[pyfunction]
fn numerics(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let n = ringside_policy::numerics::pin();
    let d = PyDict::new(py);
    d.set_item("mode", n.mode.name())?;
    d.set_item("reference", n.reference)?;
    d.set_item("canary", &n.canary)?;
    d.set_item("mkl_branch", n.mkl_branch)?;
    d.set_item("onednn_enabled", n.onednn_enabled)?;
    d.set_item("cpu_has_avx2_fma", n.cpu_has_avx2_fma)?;
    Ok(d)
}

#[pymodule]
fn _ringside(m: &Bound<'_, PyModule>) -> PyResult<()> {
    // A bad RINGSIDE_NUMERICS is refused by name on import. The pin itself waits for the first policy model
    // (it is process-wide: a process whose envs run no policy keeps libtorch's own kernels for its own nets).
    ringside_policy::numerics::requested_mode().map_err(PyValueError::new_err)?;
    m.add_function(wrap_pyfunction!(numerics, m)?)?;
    m.add_function(wrap_pyfunction!(set_assets_dir, m)?)?;
    m.add_function(wrap_pyfunction!(assets_dir, m)?)?;
    m.add_class::<PyEnv>()?;
    m.add_class::<PyVecEnv>()?;
    m.add("OBS_DIM", OBS_DIM)?;
    m.add("BODY_STATE_DIM", BODY_STATE_DIM)?;
    m.add("OBS_CLIP", ringside_env::observation::OBS_CLIP)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
