//! `grainfall._native`: the Python bindings of the grainfall engine and its protocols.
//!
//! The pure-Python package `grainfall` (beside this crate) re-exports these classes and wraps
//! the protocols' JSON results in result objects. Rules kept here:
//!
//! - bad input raises `ValueError` with grainfall's own message; an unstable state raises
//!   `RuntimeError`; no Rust panic crosses into Python (each entry point catches it and raises
//!   `RuntimeError`);
//! - long calls (`step`, `run`, the protocols) release the GIL and check for signals (Ctrl-C)
//!   about every 50 ms of work, raising `KeyboardInterrupt` between steps;
//! - arrays are numpy copies in SI units, rows in sphere-id order (row k is sphere id k).

use grainfall::contact::{
    ContactModel, ContactOptions, DampingModel, Hertz, Hooke, NormalModel, RollingModel,
    TangentialDamping, TangentialModel,
};
use grainfall::io::sample::Sample as EngineSample;
use grainfall::io::scenario::{paper, Scenario};
use grainfall::protocol::impact::{beta_for_restitution, run_impact, ImpactSpec, Target};
use grainfall::protocol::{Monitor, Protocol, ResumePoint};
use grainfall::walls::{Wall, WallMaterial};
use grainfall::{Error, Material as EngineMaterial, Simulation as EngineSimulation, Vec3};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::{PyKeyboardInterrupt, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;
use std::time::{Duration, Instant};

/// How long the engine runs between two checks for Ctrl-C.
const SIGNAL_CHECK_EVERY: Duration = Duration::from_millis(50);

/// grainfall's error as a Python exception: unstable runs are `RuntimeError`, an interruption
/// `KeyboardInterrupt`, everything else (parameters out of range, bad files) `ValueError`.
fn py_err(e: Error) -> PyErr {
    match e {
        Error::Unstable { .. } => PyRuntimeError::new_err(e.to_string()),
        Error::Interrupted { .. } => PyKeyboardInterrupt::new_err(e.to_string()),
        other => PyValueError::new_err(other.to_string()),
    }
}

fn value_err(msg: impl Into<String>) -> PyErr {
    PyValueError::new_err(msg.into())
}

/// Runs `f`, turning a panic into `RuntimeError` (so no panic crosses into Python).
fn guarded<T>(f: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(p) => {
            let msg = p
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "unknown panic".into());
            Err(PyRuntimeError::new_err(format!(
                "grainfall internal error (please report): {msg}"
            )))
        }
    }
}

/// Checks for a pending signal (Ctrl-C) from inside a `detach`ed section.
fn check_signals() -> PyResult<()> {
    Python::attach(|py| py.check_signals())
}

/// A serde value as a Python object (through `json.loads`, so dicts, lists, floats, None).
fn to_python<T: serde::Serialize>(py: Python<'_>, v: &T) -> PyResult<Py<PyAny>> {
    let s = serde_json::to_string(v).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    Ok(py.import("json")?.call_method1("loads", (s,))?.unbind())
}

fn vec3(name: &str, v: [f64; 3]) -> PyResult<Vec3> {
    let v = Vec3::new(v[0], v[1], v[2]);
    if !v.is_finite() {
        return Err(value_err(format!(
            "{name} = {v} is out of range (allowed: finite coordinates)"
        )));
    }
    Ok(v)
}

/// An (N, 3) float64 array from any array-like.
fn array_n3<'py>(
    py: Python<'py>,
    name: &str,
    obj: &Bound<'py, PyAny>,
) -> PyResult<PyReadonlyArray2<'py, f64>> {
    let a = py
        .import("numpy")?
        .call_method1("ascontiguousarray", (obj, "float64"))?;
    let arr: PyReadonlyArray2<'py, f64> = a
        .extract()
        .map_err(|_| value_err(format!("{name}: expected an array of shape (N, 3)")))?;
    if arr.as_array().shape()[1] != 3 {
        return Err(value_err(format!(
            "{name}: shape {:?} (allowed: (N, 3))",
            arr.as_array().shape()
        )));
    }
    Ok(arr)
}

fn array_n<'py>(
    py: Python<'py>,
    name: &str,
    obj: &Bound<'py, PyAny>,
) -> PyResult<PyReadonlyArray1<'py, f64>> {
    let a = py
        .import("numpy")?
        .call_method1("ascontiguousarray", (obj, "float64"))?;
    a.extract()
        .map_err(|_| value_err(format!("{name}: expected a one-dimensional array")))
}

/// A sphere material: shear modulus, Poisson's ratio, density, sliding and rolling friction.
///
/// Material(shear_modulus_pa, poisson, density, friction, name="custom", rolling_friction=0.0)
///
/// Parameters
/// ----------
/// shear_modulus_pa : float
///     Shear modulus G, Pa (> 0).
/// poisson : float
///     Poisson's ratio nu (-1 < nu < 0.5).
/// density : float
///     Density, kg/m^3 (> 0; the paper's materials are mass-scaled by 1000).
/// friction : float
///     Coulomb sliding friction coefficient mu (>= 0), for contacts with spheres and walls.
/// name : str
///     A name for reports (default "custom").
/// rolling_friction : float
///     Rolling friction coefficient mu_r (>= 0, default 0), used by
///     ``rolling="constant-torque"`` (the torque mu_r R* F_n) and as the slider of
///     ``rolling="sds"``.
///
/// Raises
/// ------
/// ValueError
///     A value out of its range (the message names it and the allowed range).
///
/// ``Material.paper_aluminium()``, ``Material.paper_steel()`` and
/// ``Material.by_name("steel")`` give the paper's materials.
#[pyclass(name = "Material", module = "grainfall", from_py_object)]
#[derive(Clone)]
struct Material {
    inner: EngineMaterial,
}

#[pymethods]
impl Material {
    /// A custom material: shear modulus G (`shear_modulus_pa`, Pa), Poisson's ratio nu
    /// (`poisson`), `density` (kg/m^3), sliding `friction`, `name` and the rolling friction
    /// mu_r (`rolling_friction`, >= 0; default 0). Raises ValueError on a value out of range.
    #[new]
    #[pyo3(signature = (shear_modulus_pa, poisson, density, friction, name = "custom", rolling_friction = 0.0))]
    fn new(
        shear_modulus_pa: f64,
        poisson: f64,
        density: f64,
        friction: f64,
        name: &str,
        rolling_friction: f64,
    ) -> PyResult<Material> {
        guarded(|| {
            let inner = EngineMaterial::new(name, shear_modulus_pa, poisson, density, friction)
                .and_then(|m| m.with_rolling_friction(Some(rolling_friction)))
                .map_err(py_err)?;
            Ok(Material { inner })
        })
    }

    /// The rolling friction coefficient mu_r (dimensionless, >= 0).
    #[getter]
    fn rolling_friction(&self) -> f64 {
        self.inner.rolling_friction
    }

    /// The paper's aluminium: G 26 GPa, nu 0.34, density 2.70e6 kg/m^3 (x1000 mass-scaled),
    /// friction 0.18. Returns a Material.
    #[staticmethod]
    fn paper_aluminium() -> Material {
        Material {
            inner: EngineMaterial::paper_aluminium(),
        }
    }

    /// The paper's steel: G 80 GPa, nu 0.26, density 7.85e6 kg/m^3 (x1000 mass-scaled),
    /// friction 0.15. Returns a Material.
    #[staticmethod]
    fn paper_steel() -> Material {
        Material {
            inner: EngineMaterial::paper_steel(),
        }
    }

    /// A built-in material by its name.
    ///
    /// Parameters
    /// ----------
    /// name : str
    ///     "aluminium" or "steel" (the paper's, mass-scaled densities).
    ///
    /// Returns
    /// -------
    /// Material
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     An unknown name (the message lists the allowed ones).
    #[staticmethod]
    fn by_name(name: &str) -> PyResult<Material> {
        EngineMaterial::by_name(name)
            .map(|inner| Material { inner })
            .ok_or_else(|| {
                value_err(format!(
                    "material = {name} is unknown (allowed: aluminium, steel)"
                ))
            })
    }

    /// The material's name (e.g. "aluminium").
    #[getter]
    fn name(&self) -> String {
        self.inner.name.clone()
    }
    /// Shear modulus G, Pa.
    #[getter]
    fn shear_modulus_pa(&self) -> f64 {
        self.inner.shear_modulus
    }
    /// Poisson's ratio nu.
    #[getter]
    fn poisson(&self) -> f64 {
        self.inner.poisson
    }
    /// Density, kg/m^3.
    #[getter]
    fn density(&self) -> f64 {
        self.inner.density
    }
    /// Coulomb sliding friction coefficient mu.
    #[getter]
    fn friction(&self) -> f64 {
        self.inner.friction
    }
    /// Young's modulus, Pa.
    #[getter]
    fn youngs_modulus_pa(&self) -> f64 {
        self.inner.young()
    }
    /// Rayleigh time of a sphere of this material, t_R = pi R sqrt(rho/G) / (0.1631 nu +
    /// 0.8766).
    ///
    /// Parameters
    /// ----------
    /// radius : float
    ///     Sphere radius R, m.
    ///
    /// Returns
    /// -------
    /// float
    ///     t_R, s (the time step is usually a fraction of it, 0.2 in the paper).
    fn rayleigh_time(&self, radius: f64) -> f64 {
        self.inner.rayleigh_time(radius)
    }

    fn __repr__(&self) -> String {
        let m = &self.inner;
        format!(
            "Material(name={:?}, shear_modulus_pa={}, poisson={}, density={}, friction={})",
            m.name, m.shear_modulus, m.poisson, m.density, m.friction
        )
    }
}

/// A DEM simulation: spheres, plane walls, the contact law, gravity and the time step.
///
/// Simulation(contact="hertz-mindlin", damping="paper", beta=0.002, gravity=[0, 0, -9.81],
/// stiffness=None, tangential=None, tangential_damping=None, x_gammat=None,
/// tangential_beta=None, tangential_restitution=None, rolling=None, k_roll=None,
/// gamma_roll=None)
///
/// An empty simulation: add materials, spheres and walls, set the time step
/// (``set_dt_fraction``), then ``step`` or ``run``. Arrays are copies in SI units with rows
/// in sphere-id order (row k is sphere id k). Keywords left at None keep the paper's law.
///
/// Parameters
/// ----------
/// contact : str
///     Normal and tangential law: "hertz-mindlin" (default; Hertz normal, simplified Mindlin
///     tangential with Coulomb friction), "hertz-frictionless", or "hooke" (a linear spring
///     of ``stiffness``, frictionless).
/// damping : str
///     Damping model: "paper" (mass-proportional, the paper's), "paper-no-rotation", "tsuji"
///     (contact dashpot), "tsuji-particle-mass" or "none".
/// beta : float
///     Damping ratio of the damping model (0 <= beta <= 1; default 0.002).
/// gravity : sequence of 3 floats
///     Gravitational acceleration, m/s^2 (default [0, 0, -9.81]).
/// stiffness : float or None
///     Spring stiffness of contact="hooke", N/m (> 0).
/// tangential : str or None
///     Tangential law: "mindlin" (default: the paper's simplified Mindlin with Coulomb
///     friction), "mindlin_rescale" (LAMMPS: the history rescaled by a/a_old as the contact
///     shrinks), "mindlin/force", "mindlin_rescale/force" (the history kept as a force), or
///     "frictionless".
/// tangential_damping : str or None
///     Tangential dashpot: "none" (default, the paper's law), "x_gammat" (LAMMPS: eta_t =
///     x_gammat eta_n; needs damping="tsuji") or "tsuji" (EDEM: eta_t = 2 beta_t sqrt(m* k_t)).
/// x_gammat : float or None
///     LAMMPS' eta_t / eta_n (>= 0, default 1), for tangential_damping="x_gammat".
/// tangential_beta : float or None
///     beta_t of tangential_damping="tsuji" (0 <= beta_t <= 1; default: beta).
/// tangential_restitution : float or None
///     Instead of tangential_beta, a tangential restitution e (0 < e <= 1): beta_t =
///     sqrt(5/6) |ln e| / sqrt(ln^2 e + pi^2).
/// rolling : str or None
///     Rolling resistance: "none" (default), "constant-torque" (EDEM: a torque mu_r R* F_n
///     against the rolling, mu_r the materials' rolling_friction) or "sds" (LAMMPS'
///     spring-dashpot-slider, with k_roll and gamma_roll; the slider is mu_r).
/// k_roll : float or None
///     SDS rolling spring stiffness, N/m (> 0; needed by rolling="sds").
/// gamma_roll : float or None
///     SDS rolling dashpot coefficient, N s/m (>= 0, default 0).
///
/// Raises
/// ------
/// ValueError
///     An unknown name or a value out of range, or options that do not fit together (the
///     message names the keyword and what is allowed).
#[pyclass(name = "Simulation", module = "grainfall")]
struct Simulation {
    inner: EngineSimulation,
}

fn contact_model(
    contact: &str,
    stiffness: Option<f64>,
    damping: DampingModel,
) -> PyResult<ContactModel> {
    let (normal, tangential) = match contact {
        "hertz-mindlin" | "hertz" => (NormalModel::Hertz(Hertz), TangentialModel::default()),
        "hertz-frictionless" => (NormalModel::Hertz(Hertz), TangentialModel::Frictionless),
        "hooke" => {
            let k = stiffness.ok_or_else(|| {
                value_err("contact = hooke needs stiffness (N/m, > 0)".to_string())
            })?;
            (
                NormalModel::Hooke(Hooke::new(k).map_err(py_err)?),
                TangentialModel::Frictionless,
            )
        }
        other => {
            return Err(value_err(format!(
                "contact = {other} is unknown (allowed: hertz-mindlin, hertz-frictionless, hooke)"
            )))
        }
    };
    Ok(ContactModel {
        normal,
        tangential,
        damping,
        ..Default::default()
    })
}

/// The contact sub-models from the keywords that `Simulation`, `impact` and `drop` share
/// (None: the paper's law).
#[allow(clippy::too_many_arguments)]
fn contact_options(
    tangential: Option<&str>,
    tangential_damping: Option<&str>,
    x_gammat: Option<f64>,
    tangential_beta: Option<f64>,
    tangential_restitution: Option<f64>,
    rolling: Option<&str>,
    k_roll: Option<f64>,
    gamma_roll: Option<f64>,
) -> PyResult<ContactOptions> {
    let mut o = ContactOptions::default();
    if let Some(t) = tangential {
        o.tangential = TangentialModel::from_name(t).map_err(py_err)?;
    }
    o.tangential_damping = TangentialDamping::from_name(
        tangential_damping.unwrap_or("none"),
        x_gammat.unwrap_or(1.0),
        tangential_beta,
        tangential_restitution,
    )
    .map_err(py_err)?;
    if let Some(r) = rolling {
        o.rolling = RollingModel::from_name_with(
            r,
            k_roll.unwrap_or(f64::NAN),
            gamma_roll.unwrap_or(0.0),
        )
        .map_err(py_err)?;
    }
    Ok(o)
}

impl Simulation {
    /// Runs `n` steps with the GIL released, checking for Ctrl-C between chunks.
    fn run_steps(&mut self, py: Python<'_>, n: u64) -> PyResult<()> {
        let sim = &mut self.inner;
        py.detach(|| {
            guarded(|| {
                let mut done = 0u64;
                let mut chunk = 16u64;
                while done < n {
                    let k = chunk.min(n - done);
                    let t = Instant::now();
                    sim.run(k).map_err(py_err)?;
                    done += k;
                    check_signals()?;
                    // Size the next chunk to about SIGNAL_CHECK_EVERY of work.
                    let el = t.elapsed().as_secs_f64().max(1e-6);
                    let want = SIGNAL_CHECK_EVERY.as_secs_f64() / el * k as f64;
                    chunk = (want as u64).clamp(1, chunk.saturating_mul(4));
                }
                Ok(())
            })
        })
    }

    /// Slot of sphere `id`.
    fn slot(&self, id: u32) -> PyResult<usize> {
        self.inner.particles.slot_of(id).ok_or_else(|| {
            value_err(format!(
                "sphere id = {id} is out of range (allowed: 0 ..= {})",
                self.inner.particles.len() as i64 - 1
            ))
        })
    }

    /// An (N, 3) array of a per-sphere vector, in id order.
    fn column<'py>(
        &self,
        py: Python<'py>,
        get: impl Fn(&grainfall::particles::ParticleSet, usize) -> Vec3,
    ) -> Bound<'py, PyArray2<f64>> {
        let p = &self.inner.particles;
        let n = p.len();
        let mut out = vec![0.0; 3 * n];
        for s in 0..n {
            let id = p.id[s] as usize;
            let v = get(p, s);
            out[3 * id] = v.x;
            out[3 * id + 1] = v.y;
            out[3 * id + 2] = v.z;
        }
        Array2::from_shape_vec((n, 3), out)
            .expect("3 n values")
            .into_pyarray(py)
    }

    fn scalar_column<'py>(
        &self,
        py: Python<'py>,
        get: impl Fn(&grainfall::particles::ParticleSet, usize) -> f64,
    ) -> Bound<'py, PyArray1<f64>> {
        let p = &self.inner.particles;
        let mut out = vec![0.0; p.len()];
        for s in 0..p.len() {
            out[p.id[s] as usize] = get(p, s);
        }
        PyArray1::from_vec(py, out)
    }

    fn wall_index(&self, name: &str) -> PyResult<usize> {
        self.inner.walls.index(name).ok_or_else(|| {
            let names: Vec<&str> = self
                .inner
                .walls
                .walls
                .iter()
                .map(|w| w.name.as_str())
                .collect();
            value_err(format!(
                "wall = {name} is unknown (allowed: {})",
                names.join(", ")
            ))
        })
    }

    fn ensure_forces(&mut self) -> PyResult<()> {
        if !self.inner.forces_current() && !self.inner.particles.is_empty() {
            self.inner.refresh_forces().map_err(py_err)?;
        }
        Ok(())
    }
}

#[pymethods]
impl Simulation {
    /// An empty simulation. `contact`: hertz-mindlin (default; Hertz normal, simplified Mindlin
    /// with Coulomb friction), hertz-frictionless, or hooke (with `stiffness`, N/m); `damping`:
    /// paper, paper-no-rotation, tsuji, tsuji-particle-mass or none, with ratio `beta`;
    /// `gravity` in m/s^2. `tangential`: mindlin (default), mindlin_rescale, mindlin/force,
    /// mindlin_rescale/force; `tangential_damping`: none (default), x_gammat (with `x_gammat`,
    /// needs damping = tsuji), tsuji (with `tangential_beta` or `tangential_restitution`);
    /// `rolling`: none (default), constant-torque (the materials' `rolling_friction`).
    #[new]
    #[pyo3(signature = (contact = "hertz-mindlin", damping = "paper", beta = 0.002, gravity = [0.0, 0.0, -9.81], stiffness = None, tangential = None, tangential_damping = None, x_gammat = None, tangential_beta = None, tangential_restitution = None, rolling = None, k_roll = None, gamma_roll = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        contact: &str,
        damping: &str,
        beta: f64,
        gravity: [f64; 3],
        stiffness: Option<f64>,
        tangential: Option<&str>,
        tangential_damping: Option<&str>,
        x_gammat: Option<f64>,
        tangential_beta: Option<f64>,
        tangential_restitution: Option<f64>,
        rolling: Option<&str>,
        k_roll: Option<f64>,
        gamma_roll: Option<f64>,
    ) -> PyResult<Simulation> {
        guarded(|| {
            let d = DampingModel::from_name(damping, beta).map_err(py_err)?;
            let mut model = contact_model(contact, stiffness, d)?;
            let o = contact_options(
                tangential,
                tangential_damping,
                x_gammat,
                tangential_beta,
                tangential_restitution,
                rolling,
                k_roll,
                gamma_roll,
            )?;
            if tangential.is_some() {
                model.tangential = o.tangential;
            }
            model.tangential_damping = o.tangential_damping;
            model.rolling = o.rolling;
            model.check().map_err(py_err)?;
            Ok(Simulation {
                inner: EngineSimulation::new(model, vec3("gravity", gravity)?),
            })
        })
    }

    /// Adds a material.
    ///
    /// Parameters
    /// ----------
    /// material : Material
    ///
    /// Returns
    /// -------
    /// int
    ///     Its index, the `material` argument of `add_sphere` and `add_spheres`.
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     Too many materials.
    fn add_material(&mut self, material: Material) -> PyResult<u16> {
        guarded(|| {
            self.inner
                .add_material(material.inner.clone())
                .map_err(py_err)
        })
    }

    /// Adds one sphere.
    ///
    /// Parameters
    /// ----------
    /// position : sequence of 3 floats
    ///     Centre, m.
    /// radius : float
    ///     Radius, m (> 0).
    /// material : int
    ///     Material index from `add_material` (default 0; a simulation without materials
    ///     gets the paper's aluminium as material 0).
    /// velocity : sequence of 3 floats or None
    ///     Initial velocity, m/s (default at rest).
    ///
    /// Returns
    /// -------
    /// int
    ///     The sphere's id (its row in every array).
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     A non-finite position or velocity, a radius out of range, an unknown material.
    #[pyo3(signature = (position, radius, material = 0, velocity = None))]
    fn add_sphere(
        &mut self,
        position: [f64; 3],
        radius: f64,
        material: u16,
        velocity: Option<[f64; 3]>,
    ) -> PyResult<u32> {
        guarded(|| {
            if self.inner.materials.is_empty() {
                self.inner
                    .add_material(EngineMaterial::paper_aluminium())
                    .map_err(py_err)?;
            }
            let slot = self
                .inner
                .add_sphere(vec3("position", position)?, radius, material)
                .map_err(py_err)?;
            if let Some(v) = velocity {
                let v = vec3("velocity", v)?;
                self.inner.particles.set_vel(slot, v);
            }
            Ok(self.inner.particles.id[slot])
        })
    }

    /// Adds many spheres at once.
    ///
    /// Parameters
    /// ----------
    /// positions : array_like, shape (N, 3)
    ///     Centres, m.
    /// radii : float or array_like, shape (N,)
    ///     Radii, m (> 0): one per sphere, or one for all.
    /// material : int
    ///     Material index from `add_material` (default 0).
    ///
    /// Returns
    /// -------
    /// numpy.ndarray of uint32, shape (N,)
    ///     The new spheres' ids.
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     Arrays of the wrong shape, or a sphere out of range (the message names its row).
    #[pyo3(signature = (positions, radii, material = 0))]
    fn add_spheres<'py>(
        &mut self,
        py: Python<'py>,
        positions: &Bound<'py, PyAny>,
        radii: &Bound<'py, PyAny>,
        material: u16,
    ) -> PyResult<Bound<'py, PyArray1<u32>>> {
        let pos = array_n3(py, "positions", positions)?;
        let pos = pos.as_array();
        let n = pos.shape()[0];
        let radii: Vec<f64> = if let Ok(r) = radii.extract::<f64>() {
            vec![r; n]
        } else {
            array_n(py, "radii", radii)?.as_array().to_vec()
        };
        if radii.len() != n {
            return Err(value_err(format!(
                "radii: {} values for {n} positions (allowed: one per position, or one for all)",
                radii.len()
            )));
        }
        let ids = guarded(|| {
            if self.inner.materials.is_empty() {
                self.inner
                    .add_material(EngineMaterial::paper_aluminium())
                    .map_err(py_err)?;
            }
            let mut ids = Vec::with_capacity(n);
            for k in 0..n {
                let p = vec3(
                    &format!("positions[{k}]"),
                    [pos[[k, 0]], pos[[k, 1]], pos[[k, 2]]],
                )?;
                let slot = self
                    .inner
                    .add_sphere(p, radii[k], material)
                    .map_err(|e| value_err(format!("sphere {k}: {e}")))?;
                ids.push(self.inner.particles.id[slot]);
            }
            Ok(ids)
        })?;
        Ok(PyArray1::from_vec(py, ids))
    }

    /// Adds a plane wall.
    ///
    /// Parameters
    /// ----------
    /// name : str
    ///     A new wall name (e.g. "floor").
    /// point : sequence of 3 floats
    ///     A point of the plane, m.
    /// normal : sequence of 3 floats
    ///     The normal, pointing towards the spheres (normalised here).
    /// velocity : sequence of 3 floats
    ///     Wall velocity, m/s (default at rest); the engine moves it every step.
    /// rigid : bool
    ///     True: a rigid wall, E* from the sphere alone; False (default): the wall is of the
    ///     sphere's material.
    /// area : float or None
    ///     Wall area, m^2 (> 0), for stress reports.
    ///
    /// Returns
    /// -------
    /// int
    ///     The wall's index.
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     A name in use, a zero normal, a non-finite vector or an area out of range.
    #[pyo3(signature = (name, point, normal, velocity = [0.0, 0.0, 0.0], rigid = false, area = None))]
    fn add_wall(
        &mut self,
        name: &str,
        point: [f64; 3],
        normal: [f64; 3],
        velocity: [f64; 3],
        rigid: bool,
        area: Option<f64>,
    ) -> PyResult<usize> {
        guarded(|| {
            if self.inner.walls.index(name).is_some() {
                return Err(value_err(format!(
                    "wall = {name} exists already (allowed: a new name)"
                )));
            }
            let mut w =
                Wall::new(name, vec3("point", point)?, vec3("normal", normal)?).map_err(py_err)?;
            w.velocity = vec3("velocity", velocity)?;
            if rigid {
                w.material = WallMaterial::Rigid;
            }
            if let Some(a) = area {
                if !(a.is_finite() && a > 0.0) {
                    return Err(value_err(format!(
                        "area = {a} is out of range (allowed: > 0 m^2)"
                    )));
                }
                w.area = Some(a);
            }
            let k = self.inner.walls.add(w);
            self.inner.invalidate();
            Ok(k)
        })
    }

    /// Adds the six walls of the box [lo, hi], named x-, x+, y-, y+, floor and top.
    ///
    /// Parameters
    /// ----------
    /// lo : sequence of 3 floats
    ///     The lowest corner, m.
    /// hi : sequence of 3 floats
    ///     The highest corner, m (above lo on every axis).
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     An empty box or a wall name in use.
    fn add_box(&mut self, lo: [f64; 3], hi: [f64; 3]) -> PyResult<()> {
        guarded(|| {
            self.inner
                .walls
                .add_box(vec3("lo", lo)?, vec3("hi", hi)?)
                .map_err(py_err)?;
            self.inner.invalidate();
            Ok(())
        })
    }

    /// Names of the walls, in the order they were added (list of str).
    #[getter]
    fn wall_names(&self) -> Vec<String> {
        self.inner
            .walls
            .walls
            .iter()
            .map(|w| w.name.clone())
            .collect()
    }

    /// A wall's state.
    ///
    /// Parameters
    /// ----------
    /// name : str
    ///     The wall's name (see `wall_names`).
    ///
    /// Returns
    /// -------
    /// dict
    ///     name, point (m), normal, velocity (m/s), force the spheres exert on it in the last
    ///     step (N), area (m^2 or None), active (bool) and normal_stress_pa (Pa or None).
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     An unknown wall (the message lists the walls).
    fn wall(&self, py: Python<'_>, name: &str) -> PyResult<Py<PyAny>> {
        let w = &self.inner.walls.walls[self.wall_index(name)?];
        let d = pyo3::types::PyDict::new(py);
        let v = |v: Vec3| [v.x, v.y, v.z];
        d.set_item("name", &w.name)?;
        d.set_item("point", v(w.point))?;
        d.set_item("normal", v(w.normal))?;
        d.set_item("velocity", v(w.velocity))?;
        d.set_item("force", v(w.force))?;
        d.set_item("area", w.area)?;
        d.set_item("active", w.active)?;
        d.set_item("normal_stress_pa", w.normal_stress())?;
        Ok(d.into_any().unbind())
    }

    /// Sets a wall's velocity; the engine moves it every step.
    ///
    /// Parameters
    /// ----------
    /// name : str
    ///     The wall's name.
    /// velocity : sequence of 3 floats
    ///     Velocity, m/s.
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     An unknown wall or a non-finite velocity.
    fn set_wall_velocity(&mut self, name: &str, velocity: [f64; 3]) -> PyResult<()> {
        let k = self.wall_index(name)?;
        self.inner.walls.walls[k].velocity = vec3("velocity", velocity)?;
        Ok(())
    }

    /// Moves a wall's plane through a point (its normal is kept).
    ///
    /// Parameters
    /// ----------
    /// name : str
    ///     The wall's name.
    /// point : sequence of 3 floats
    ///     The new point of the plane, m.
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     An unknown wall or a non-finite point.
    fn set_wall_point(&mut self, name: &str, point: [f64; 3]) -> PyResult<()> {
        let k = self.wall_index(name)?;
        self.inner.walls.walls[k].point = vec3("point", point)?;
        self.inner.invalidate();
        Ok(())
    }

    /// Switches a wall on or off (an inactive wall exerts no force).
    ///
    /// Parameters
    /// ----------
    /// name : str
    ///     The wall's name.
    /// active : bool
    ///     True: on.
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     An unknown wall.
    fn set_wall_active(&mut self, name: &str, active: bool) -> PyResult<()> {
        let k = self.wall_index(name)?;
        self.inner.walls.walls[k].active = active;
        self.inner.invalidate();
        Ok(())
    }

    /// Sets the damping model.
    ///
    /// Parameters
    /// ----------
    /// damping : str
    ///     "paper", "paper-no-rotation", "tsuji", "tsuji-particle-mass" or "none".
    /// beta : float
    ///     Damping ratio (0 <= beta <= 1).
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     An unknown model or beta out of range.
    fn set_damping(&mut self, damping: &str, beta: f64) -> PyResult<()> {
        guarded(|| {
            self.inner.params.model.damping =
                DampingModel::from_name(damping, beta).map_err(py_err)?;
            self.inner.invalidate_forces();
            Ok(())
        })
    }

    /// Gravitational acceleration, m/s^2, as [gx, gy, gz] (settable; ValueError if not finite).
    #[getter]
    fn gravity(&self) -> [f64; 3] {
        let g = self.inner.params.gravity;
        [g.x, g.y, g.z]
    }
    #[setter]
    fn set_gravity(&mut self, g: [f64; 3]) -> PyResult<()> {
        self.inner.params.gravity = vec3("gravity", g)?;
        self.inner.invalidate_forces();
        Ok(())
    }

    /// Sets the time step to a fraction of the shortest Rayleigh time of the spheres.
    ///
    /// Parameters
    /// ----------
    /// fraction : float
    ///     dt / t_R (0 < fraction <= 1; the paper's is 0.2).
    ///
    /// Returns
    /// -------
    /// float
    ///     The time step dt, s.
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     A fraction out of range, or no spheres yet.
    fn set_dt_fraction(&mut self, fraction: f64) -> PyResult<f64> {
        guarded(|| self.inner.set_dt_fraction(fraction).map_err(py_err))
    }

    /// Time step dt, s (settable; ValueError unless > 0).
    #[getter]
    fn dt(&self) -> f64 {
        self.inner.params.dt
    }
    #[setter(dt)]
    fn set_dt_s(&mut self, dt: f64) -> PyResult<()> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(value_err(format!(
                "dt = {dt} is out of range (allowed: > 0 s)"
            )));
        }
        self.inner.params.dt = dt;
        if self.inner.params.skin <= 0.0 {
            self.inner.params.skin = 0.1 * self.inner.particles.max_radius();
        }
        Ok(())
    }

    /// Shortest Rayleigh time of the spheres, s (infinite without spheres).
    #[getter]
    fn rayleigh_time(&self) -> f64 {
        self.inner.rayleigh_time()
    }

    /// Simulated time since the start, s.
    #[getter]
    fn time(&self) -> f64 {
        self.inner.time
    }

    /// Steps taken since the start (int).
    #[getter]
    fn steps(&self) -> u64 {
        self.inner.steps
    }

    /// Number of spheres.
    fn __len__(&self) -> usize {
        self.inner.particles.len()
    }

    /// Worker threads (int, settable; setting 0 means one per core). Results are the same bits
    /// for any number.
    #[getter]
    fn threads(&self) -> usize {
        self.inner.threads()
    }
    #[setter]
    fn set_threads(&mut self, n: usize) -> PyResult<()> {
        self.inner.set_threads(n).map_err(py_err)
    }

    /// Advances by whole steps, with the GIL released.
    ///
    /// Parameters
    /// ----------
    /// n : int
    ///     Steps (default 1).
    ///
    /// Raises
    /// ------
    /// RuntimeError
    ///     The run went unstable (the message names the step, the sphere and the likely cause).
    /// KeyboardInterrupt
    ///     Ctrl-C, between steps.
    /// ValueError
    ///     No time step set yet, or another bad state.
    #[pyo3(signature = (n = 1))]
    fn step(&mut self, py: Python<'_>, n: u64) -> PyResult<()> {
        self.run_steps(py, n)
    }

    /// Advances by a span of simulated time, rounded up to whole steps (GIL released).
    ///
    /// Parameters
    /// ----------
    /// seconds : float
    ///     Simulated time to advance, s (>= 0).
    ///
    /// Returns
    /// -------
    /// int
    ///     The steps taken.
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     seconds out of range, or no time step set yet.
    /// RuntimeError
    ///     The run went unstable.
    /// KeyboardInterrupt
    ///     Ctrl-C, between steps.
    fn run(&mut self, py: Python<'_>, seconds: f64) -> PyResult<u64> {
        let dt = self.inner.params.dt;
        if !(seconds.is_finite() && seconds >= 0.0) {
            return Err(value_err(format!(
                "seconds = {seconds} is out of range (allowed: >= 0 s)"
            )));
        }
        if dt <= 0.0 {
            return Err(value_err(
                "run: no time step yet (call set_dt_fraction or set dt)",
            ));
        }
        let n = (seconds / dt - 1e-9).ceil().max(0.0) as u64;
        self.run_steps(py, n)?;
        Ok(n)
    }

    /// Sphere centres, m: a numpy array of shape (N, 3), rows in id order.
    fn positions<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        self.column(py, |p, s| p.pos(s))
    }
    /// Velocities, m/s: a numpy array of shape (N, 3), rows in id order.
    fn velocities<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        self.column(py, |p, s| p.vel(s))
    }
    /// Angular velocities, rad/s: a numpy array of shape (N, 3), rows in id order.
    fn spins<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        self.column(py, |p, s| p.omega(s))
    }
    /// Forces of the last evaluation (contacts, walls, gravity, damping), N: a numpy array of
    /// shape (N, 3), rows in id order (evaluated first if stale; RuntimeError if that fails).
    fn forces<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.ensure_forces()?;
        Ok(self.column(py, |p, s| p.force(s)))
    }
    /// Torques of the last evaluation, N m: a numpy array of shape (N, 3), rows in id order.
    fn torques<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.ensure_forces()?;
        Ok(self.column(py, |p, s| p.torque(s)))
    }
    /// Radii, m: a numpy array of shape (N,).
    fn radii<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.scalar_column(py, |p, s| p.radius[s])
    }
    /// Masses, kg: a numpy array of shape (N,).
    fn masses<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.scalar_column(py, |p, s| p.mass[s])
    }
    /// Material index of each sphere: a numpy array (float64) of shape (N,).
    fn material_indices<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.scalar_column(py, |p, s| p.material[s] as f64)
    }
    /// Sphere ids: a numpy array (uint32) of shape (N,), 0 .. N-1, the row order of every array.
    fn ids<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u32>> {
        let n = self.inner.particles.len() as u32;
        PyArray1::from_vec(py, (0..n).collect())
    }
    /// Ids in packing files: a numpy array (int64) of shape (N,), rows in id order: an
    /// imported sphere's id in its file, else its id + 1 (LAMMPS' 1 .. N). They follow the
    /// spheres through drops and checkpoints.
    fn file_ids<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        file_ids(py, &self.inner)
    }

    /// Sets one sphere's velocity.
    ///
    /// Parameters
    /// ----------
    /// id : int
    ///     The sphere's id.
    /// velocity : sequence of 3 floats
    ///     Velocity, m/s.
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     An id out of range or a non-finite velocity.
    fn set_velocity(&mut self, id: u32, velocity: [f64; 3]) -> PyResult<()> {
        let s = self.slot(id)?;
        self.inner.particles.set_vel(s, vec3("velocity", velocity)?);
        self.inner.invalidate_forces();
        Ok(())
    }

    /// Sets every sphere's velocity.
    ///
    /// Parameters
    /// ----------
    /// v : array_like, shape (N, 3)
    ///     Velocities, m/s, rows in id order.
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     The wrong shape or a non-finite value (the message names the row).
    fn set_velocities<'py>(&mut self, py: Python<'py>, v: &Bound<'py, PyAny>) -> PyResult<()> {
        let a = array_n3(py, "velocities", v)?;
        let a = a.as_array();
        let n = self.inner.particles.len();
        if a.shape()[0] != n {
            return Err(value_err(format!(
                "velocities: {} rows (allowed: {n}, one per sphere)",
                a.shape()[0]
            )));
        }
        for s in 0..n {
            let id = self.inner.particles.id[s] as usize;
            let v = vec3(
                &format!("velocities[{id}]"),
                [a[[id, 0]], a[[id, 1]], a[[id, 2]]],
            )?;
            self.inner.particles.set_vel(s, v);
        }
        self.inner.invalidate_forces();
        Ok(())
    }

    /// Sets one sphere's angular velocity.
    ///
    /// Parameters
    /// ----------
    /// id : int
    ///     The sphere's id.
    /// omega : sequence of 3 floats
    ///     Angular velocity, rad/s.
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     An id out of range or a non-finite value.
    fn set_spin(&mut self, id: u32, omega: [f64; 3]) -> PyResult<()> {
        let s = self.slot(id)?;
        self.inner.particles.set_omega(s, vec3("omega", omega)?);
        self.inner.invalidate_forces();
        Ok(())
    }

    /// Moves one sphere.
    ///
    /// Parameters
    /// ----------
    /// id : int
    ///     The sphere's id.
    /// position : sequence of 3 floats
    ///     The new centre, m.
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     An id out of range or a non-finite position.
    fn set_position(&mut self, id: u32, position: [f64; 3]) -> PyResult<()> {
        let s = self.slot(id)?;
        self.inner.particles.set_pos(s, vec3("position", position)?);
        self.inner.invalidate();
        Ok(())
    }

    /// Sphere–sphere contacts of the last evaluation (evaluated first if stale).
    ///
    /// Returns
    /// -------
    /// dict of numpy arrays
    ///     ``i``, ``j``: the ids of the K touching pairs; ``overlap``: m, shape (K,);
    ///     ``force``: the force on sphere i, N, shape (K, 3).
    fn contacts<'py>(&mut self, py: Python<'py>) -> PyResult<Py<PyAny>> {
        self.ensure_forces()?;
        let sim = &self.inner;
        let p = &sim.particles;
        let c = &sim.contacts;
        let pf = &sim.pipeline().pair_forces;
        let (mut ii, mut jj, mut ov, mut f) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        if pf.len() == c.pair_i.len() {
            for k in 0..c.pair_i.len() {
                let (a, b) = (c.pair_i[k] as usize, c.pair_j[k] as usize);
                let d = (p.pos(a) - p.pos(b)).norm();
                let overlap = p.radius[a] + p.radius[b] - d;
                if overlap <= 0.0 {
                    continue;
                }
                let fk = pf.get(k).force;
                ii.push(p.id[a]);
                jj.push(p.id[b]);
                ov.push(overlap);
                f.extend([fk.x, fk.y, fk.z]);
            }
        }
        let n = ov.len();
        let d = pyo3::types::PyDict::new(py);
        d.set_item("i", PyArray1::from_vec(py, ii))?;
        d.set_item("j", PyArray1::from_vec(py, jj))?;
        d.set_item("overlap", PyArray1::from_vec(py, ov))?;
        d.set_item(
            "force",
            Array2::from_shape_vec((n, 3), f)
                .expect("3 K values")
                .into_pyarray(py),
        )?;
        Ok(d.into_any().unbind())
    }

    /// The energy ledger, J.
    ///
    /// Returns
    /// -------
    /// dict of float
    ///     kinetic, rotational, potential, elastic (stored in contacts), damping, friction
    ///     (dissipated so far), wall_work, stiffening, plus mechanical and balance (what
    ///     the terms leave unexplained: near 0 in a healthy run).
    fn energy(&mut self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        self.ensure_forces()?;
        let e = grainfall::observe::energy(&self.inner);
        let d = to_python(py, &e)?;
        let b = d.bind(py);
        b.set_item("mechanical", e.mechanical())?;
        b.set_item("balance", e.balance())?;
        Ok(d)
    }

    /// Coordination numbers, contacts per sphere.
    ///
    /// Returns
    /// -------
    /// dict
    ///     {"particles": sphere-sphere contacts per sphere, "walls": wall contacts per sphere}.
    fn coordination(&mut self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        self.ensure_forces()?;
        to_python(py, &grainfall::observe::coordination(&self.inner))
    }

    /// Unbalanced force ratio: the mean resultant force on a sphere over the mean contact
    /// force (float; near 0 at rest, the study's equilibrium test).
    fn unbalanced_force_ratio(&mut self) -> PyResult<f64> {
        self.ensure_forces()?;
        Ok(grainfall::observe::unbalanced_force_ratio(&self.inner))
    }

    /// Largest overlap of a contact over the smaller radius of its pair (float, dimensionless).
    fn max_overlap_ratio(&mut self) -> PyResult<f64> {
        self.ensure_forces()?;
        Ok(grainfall::observe::max_overlap_ratio(&self.inner))
    }

    /// Writes the state as a ParaView .vtp file (spheres as points with radius, velocity, ...).
    ///
    /// Parameters
    /// ----------
    /// path : str
    ///     The file to write.
    /// binary : bool
    ///     True (default): data arrays base64 binary; False: ASCII.
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     The file cannot be written.
    #[pyo3(signature = (path, binary = true))]
    fn write_vtp(&self, path: &str, binary: bool) -> PyResult<()> {
        use grainfall::io::vtk::{write_vtp_with, VtkEncoding};
        let e = if binary {
            VtkEncoding::Binary
        } else {
            VtkEncoding::Ascii
        };
        guarded(|| write_vtp_with(Path::new(path), &self.inner, e).map_err(py_err))
    }

    /// An independent copy of the whole simulation (returns a Simulation).
    fn copy(&self) -> Simulation {
        Simulation {
            inner: self.inner.clone(),
        }
    }

    fn __repr__(&self) -> String {
        format!(
            "Simulation({} spheres, {} walls, t = {} s, dt = {} s)",
            self.inner.particles.len(),
            self.inner.walls.len(),
            self.inner.time,
            self.inner.params.dt
        )
    }
}

/// A prepared sample: the state at rest in its prism, the scenario it was prepared from and
/// the preparation's figures (what `grainfall prepare` writes to a .sample file).
///
/// Made by ``grainfall.prepare(...)``, ``Sample.load(path)`` or ``Sample.import_packing(...)``;
/// dropped by ``grainfall.drop(sample, ...)``. ``len(sample)`` is its number of spheres.
#[pyclass(name = "Sample", module = "grainfall")]
struct Sample {
    inner: EngineSample,
}

#[pymethods]
impl Sample {
    /// Reads a sample file.
    ///
    /// Parameters
    /// ----------
    /// path : str
    ///     A .sample file (from ``grainfall prepare``, ``Sample.save`` or ``grainfall import``).
    ///
    /// Returns
    /// -------
    /// Sample
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     The file cannot be read, is damaged, or is of an unknown version.
    #[staticmethod]
    fn load(py: Python<'_>, path: &str) -> PyResult<Sample> {
        let inner =
            py.detach(|| guarded(|| EngineSample::load(Path::new(path)).map_err(py_err)))?;
        Ok(Sample { inner })
    }

    /// Writes the sample file (atomically: a crash leaves the old file or the new one).
    ///
    /// Parameters
    /// ----------
    /// path : str
    ///     The file to write.
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     The file cannot be written.
    fn save(&self, path: &str) -> PyResult<()> {
        guarded(|| self.inner.save(Path::new(path)).map_err(py_err))
    }

    /// A copy of the sample's state as a Simulation (settable: replaces the state, after
    /// checking it; ValueError if it is not a valid state).
    #[getter]
    fn simulation(&self) -> Simulation {
        Simulation {
            inner: self.inner.sim.clone(),
        }
    }

    /// Replaces the sample's state (e.g. after editing it in Python).
    #[setter]
    fn set_simulation(&mut self, sim: PyRef<'_, Simulation>) -> PyResult<()> {
        sim.inner.validate_state().map_err(py_err)?;
        self.inner.sim = sim.inner.clone();
        Ok(())
    }

    /// The scenario it was prepared from, as a dict of sections (the keys of a scenario file).
    #[getter]
    fn scenario(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        to_python(py, &self.inner.scenario)
    }

    /// The preparation's figures (stresses, height, packing fraction, phases), as a dict.
    #[getter]
    fn preparation(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        to_python(py, &self.inner.preparation)
    }

    /// A sample from a packing file of another code, like ``grainfall import``.
    ///
    /// Parameters
    /// ----------
    /// path : str
    ///     The packing file.
    /// format : str
    ///     "csv" (id, x, y, z, radius in m), "lammps-data" or "lammps-dump".
    /// material : str or None
    ///     One material for every sphere: "aluminium" or "steel" (the paper's presets) or a
    ///     ``[[materials]]`` name of the scenario; or by the file's type, "TYPE=NAME,..."
    ///     (e.g. "1=glass,2=steel"). Default: the scenario's material, or "aluminium".
    /// wall : str
    ///     Wall material: "same" (default, the spheres') or "rigid".
    /// container_mm : sequence of 3 floats or None
    ///     (W, D, H), mm: the prism [0, W] x [0, D] x [0, H] (default: the LAMMPS box or the
    ///     spheres' bounding box, moved to the origin).
    /// scenario : str or None
    ///     A scenario file or "paper:SA", ... for the physics and drop settings (default: the
    ///     paper's aluminium study).
    /// name : str or None
    ///     The sample's name (default: the file's stem).
    ///
    /// Returns
    /// -------
    /// Sample
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     An unreadable file, an unknown format or material, spheres outside the container.
    #[staticmethod]
    #[pyo3(signature = (path, format, material = None, wall = "same", container_mm = None, scenario = None, name = None))]
    #[allow(clippy::too_many_arguments)]
    fn import_packing(
        path: &str,
        format: &str,
        material: Option<&str>,
        wall: &str,
        container_mm: Option<[f64; 3]>,
        scenario: Option<&str>,
        name: Option<String>,
    ) -> PyResult<Sample> {
        use grainfall::io::packing::{
            read_packing, sample_from_packing, ImportSettings, MaterialChoice,
        };
        guarded(|| {
            let format = format.parse().map_err(py_err)?;
            let mut sc = scenario_of(scenario)?;
            let materials = match material {
                Some(m) => Some(m.parse::<MaterialChoice>().map_err(py_err)?),
                None if sc.materials.is_empty() && sc.particles.material.is_none() => {
                    Some(MaterialChoice::One("aluminium".into()))
                }
                None => None,
            };
            sc.container.wall = wall.to_string();
            sc.name = name.unwrap_or_else(|| {
                Path::new(path)
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_else(|| "imported".into())
            });
            let packing = read_packing(Path::new(path), format).map_err(py_err)?;
            let settings = ImportSettings {
                scenario: sc,
                container: container_mm.map(|c| Vec3::new(c[0], c[1], c[2]) * 1e-3),
                source: path.to_string(),
                materials,
                scenario_source: scenario.map(str::to_string),
            };
            let (inner, _) = sample_from_packing(&packing, &settings).map_err(py_err)?;
            Ok(Sample { inner })
        })
    }

    /// Writes the spheres as a packing file, like ``grainfall export``.
    ///
    /// Parameters
    /// ----------
    /// path : str
    ///     The file to write.
    /// format : str
    ///     "csv" or "lammps-data".
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     An unknown format or a file that cannot be written.
    fn export(&self, path: &str, format: &str) -> PyResult<()> {
        use grainfall::io::packing::{export_text, PackingFormat};
        guarded(|| {
            let format = match format {
                "csv" => PackingFormat::Csv,
                "lammps-data" => PackingFormat::LammpsData,
                other => {
                    return Err(value_err(format!(
                        "format = {other} is out of range (allowed: csv, lammps-data)"
                    )))
                }
            };
            let (text, _) = export_text(&self.inner, format).map_err(py_err)?;
            grainfall::io::sample::write_atomic(Path::new(path), text.as_bytes()).map_err(py_err)
        })
    }

    /// The spheres' ids in packing files: a numpy array (int64) of shape (N,), rows in the
    /// arrays' order (row k is sphere id k). An imported sphere keeps its file's id; a sphere
    /// grainfall placed has row + 1 (LAMMPS' 1 .. N). ``export`` writes these ids.
    #[getter]
    fn ids<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        file_ids(py, &self.inner.sim)
    }

    /// Number of spheres.
    fn __len__(&self) -> usize {
        self.inner.sim.particles.len()
    }

    fn __repr__(&self) -> String {
        format!(
            "Sample({:?}, {} spheres)",
            self.inner.scenario.name,
            self.inner.sim.particles.len()
        )
    }
}

/// A protocol monitor that checks for Ctrl-C about every 50 ms (through the protocols'
/// resume points, which come between steps).
struct SignalMonitor {
    last: Instant,
    err: Option<PyErr>,
}

impl SignalMonitor {
    fn new() -> SignalMonitor {
        SignalMonitor {
            last: Instant::now(),
            err: None,
        }
    }

    /// The protocol's error, or the KeyboardInterrupt that stopped it.
    fn error(&mut self, e: Error) -> PyErr {
        self.err.take().unwrap_or_else(|| py_err(e))
    }
}

impl<P: Protocol> Monitor<P> for SignalMonitor {
    fn checkpoint_due(&mut self, _steps: u64) -> bool {
        self.last.elapsed() >= SIGNAL_CHECK_EVERY
    }
    fn checkpoint(&mut self, point: ResumePoint<P>) -> grainfall::Result<()> {
        self.last = Instant::now();
        if let Err(e) = check_signals() {
            let step = point.sim.steps;
            self.err = Some(e);
            return Err(Error::Interrupted {
                step,
                message: "KeyboardInterrupt".into(),
            });
        }
        Ok(())
    }
}

/// A scenario from a path, `paper:SA`, `paper:SS`, `paper:<test>` (e.g. paper:TA3b), or None
/// (the built-in default, the paper's aluminium sample).
fn scenario_of(spec: Option<&str>) -> PyResult<Scenario> {
    let Some(spec) = spec else {
        return Ok(Scenario::default());
    };
    if let Some(name) = spec.strip_prefix("paper:") {
        return match name {
            "SA" => Scenario::from_str_named(paper::SA_TOML, "scenarios/paper/sa.toml")
                .map_err(|e| value_err(e.to_string())),
            "SS" => Scenario::from_str_named(paper::SS_TOML, "scenarios/paper/ss.toml")
                .map_err(|e| value_err(e.to_string())),
            _ => paper::test(name).map_err(value_err),
        };
    }
    Scenario::from_file(Path::new(spec)).map_err(|e| value_err(e.to_string()))
}

/// Prepares a sample (the study's phases 1-2): random placement, growth, settling.
///
/// The Python wrapper ``grainfall.prepare`` calls this.
///
/// Parameters
/// ----------
/// scenario : str or None
///     A scenario TOML path, "paper:SA", "paper:SS", a paper test ("paper:TA3b"), or None for
///     the built-in default (the paper's aluminium sample).
/// threads : int or None
///     Worker threads (0: automatic; results do not depend on it).
///
/// Returns
/// -------
/// Sample
///
/// Raises
/// ------
/// ValueError
///     A bad scenario (the message names the file, line and field).
/// RuntimeError
///     The preparation went unstable.
/// KeyboardInterrupt
///     Ctrl-C.
#[pyfunction]
#[pyo3(signature = (scenario = None, threads = None))]
fn prepare(py: Python<'_>, scenario: Option<&str>, threads: Option<usize>) -> PyResult<Sample> {
    let mut sc = scenario_of(scenario)?;
    if let Some(t) = threads {
        sc.physics.threads = t;
    }
    sc.validate().map_err(|e| py_err(e.into()))?;
    let settings = sc.preparation_settings().map_err(py_err)?;
    py.detach(|| {
        guarded(|| {
            let mut mon = SignalMonitor::new();
            let (sim, preparation) =
                grainfall::protocol::prepare::prepare(&settings, &mut mon)
                    .map_err(|e| mon.error(e))?;
            Ok(Sample {
                inner: EngineSample {
                    program_version: format!("grainfall {} (python)", env!("CARGO_PKG_VERSION")),
                    scenario: sc,
                    preparation,
                    sim,
                },
            })
        })
    })
}

/// Drops a sample (phase 3 and the drop) and returns the result as JSON and the final state.
///
/// The Python wrappers ``grainfall.drop`` and ``grainfall.drop_with_state`` call this; every
/// keyword left at None keeps the sample's scenario, like ``grainfall drop``'s options.
///
/// Parameters
/// ----------
/// sample : Sample
///     A prepared sample.
/// beta : float or None
///     Damping ratio of the drop (0 <= beta <= 1).
/// h0_mm : float or None
///     Drop height h0, mm (0 ..= 100000).
/// damping : str or None
///     Damping model: "paper", "paper-no-rotation", "tsuji", "tsuji-particle-mass", "none".
/// dt_fraction : float or None
///     Time step over the Rayleigh time (0 < f <= 1).
/// threads : int or None
///     Worker threads (0: automatic).
/// name : str or None
///     The run's name (default: the sample's with beta and h0).
/// tangential : str or None
///     Tangential law: "mindlin" (default: the paper's simplified Mindlin with Coulomb
///     friction), "mindlin_rescale" (LAMMPS: the history rescaled by a/a_old as the contact
///     shrinks), "mindlin/force", "mindlin_rescale/force" (the history kept as a force), or
///     "frictionless".
/// tangential_damping : str or None
///     Tangential dashpot: "none" (default, the paper's law), "x_gammat" (LAMMPS: eta_t =
///     x_gammat eta_n; needs damping="tsuji") or "tsuji" (EDEM: eta_t = 2 beta_t sqrt(m* k_t)).
/// x_gammat : float or None
///     LAMMPS' eta_t / eta_n (>= 0, default 1), for tangential_damping="x_gammat".
/// tangential_beta : float or None
///     beta_t of tangential_damping="tsuji" (0 <= beta_t <= 1; default: beta).
/// tangential_restitution : float or None
///     Instead of tangential_beta, a tangential restitution e (0 < e <= 1): beta_t =
///     sqrt(5/6) |ln e| / sqrt(ln^2 e + pi^2).
/// rolling : str or None
///     Rolling resistance: "none" (default), "constant-torque" (EDEM: a torque mu_r R* F_n
///     against the rolling, mu_r = rolling_friction) or "sds" (LAMMPS'
///     spring-dashpot-slider, with k_roll and gamma_roll; the slider is mu_r).
/// k_roll : float or None
///     SDS rolling spring stiffness, N/m (> 0; needed by rolling="sds").
/// gamma_roll : float or None
///     SDS rolling dashpot coefficient, N s/m (>= 0, default 0).
/// rolling_friction : float or None
///     Rolling friction mu_r (>= 0; default the sample's material's).
///
/// Returns
/// -------
/// tuple of (str, Simulation)
///     The drop's summary as JSON, and the final state.
///
/// Raises
/// ------
/// ValueError
///     A value out of range (the message names the field and the allowed range).
/// RuntimeError
///     The drop went unstable.
/// KeyboardInterrupt
///     Ctrl-C.
#[pyfunction]
#[pyo3(signature = (sample, beta = None, h0_mm = None, damping = None, dt_fraction = None, threads = None, name = None, tangential = None, tangential_damping = None, x_gammat = None, tangential_beta = None, tangential_restitution = None, rolling = None, rolling_friction = None, k_roll = None, gamma_roll = None))]
#[allow(clippy::too_many_arguments)]
fn drop_json(
    py: Python<'_>,
    sample: PyRef<'_, Sample>,
    beta: Option<f64>,
    h0_mm: Option<f64>,
    damping: Option<String>,
    dt_fraction: Option<f64>,
    threads: Option<usize>,
    name: Option<String>,
    tangential: Option<String>,
    tangential_damping: Option<String>,
    x_gammat: Option<f64>,
    tangential_beta: Option<f64>,
    tangential_restitution: Option<f64>,
    rolling: Option<String>,
    rolling_friction: Option<f64>,
    k_roll: Option<f64>,
    gamma_roll: Option<f64>,
) -> PyResult<(String, Simulation)> {
    let mut sc = sample.inner.scenario.clone();
    sc.set_contact_keywords(&grainfall::io::scenario::ContactKeywords {
        tangential,
        tangential_damping,
        x_gammat,
        tangential_beta,
        tangential_restitution,
        rolling,
        k_roll,
        gamma_roll,
        rolling_friction,
    });
    if let Some(b) = beta {
        sc.physics.beta = b;
    }
    if let Some(h) = h0_mm {
        sc.drop.h0_mm = h;
    }
    if let Some(d) = damping {
        sc.physics.damping = d;
    }
    if let Some(f) = dt_fraction {
        sc.physics.dt_fraction = f;
    }
    if let Some(t) = threads {
        sc.physics.threads = t;
    }
    sc.name =
        name.unwrap_or_else(|| format!("{}-beta{}-h{}", sc.name, sc.physics.beta, sc.drop.h0_mm));
    sc.validate().map_err(|e| py_err(e.into()))?;
    let settings = sc.drop_settings().map_err(py_err)?;
    let sim = sample.inner.sim.clone();
    py.detach(|| {
        guarded(|| {
            let mut mon = SignalMonitor::new();
            let (sim, r) = grainfall::protocol::drop::drop_test(sim, &settings, &mut mon)
                .map_err(|e| mon.error(e))?;
            let json =
                serde_json::to_string(&r).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
            Ok((json, Simulation { inner: sim }))
        })
    })
}

/// The packing-file ids of `sim`'s spheres, in id order.
fn file_ids<'py>(py: Python<'py>, sim: &grainfall::Simulation) -> Bound<'py, PyArray1<i64>> {
    let p = &sim.particles;
    let mut out = vec![0i64; p.len()];
    for s in 0..p.len() {
        out[p.id[s] as usize] = p.file_id(s);
    }
    PyArray1::from_vec(py, out)
}

fn material_arg(m: &Bound<'_, PyAny>) -> PyResult<EngineMaterial> {
    if let Ok(mat) = m.extract::<Material>() {
        return Ok(mat.inner);
    }
    let name: String = m
        .extract()
        .map_err(|_| value_err("material: expected a name (aluminium, steel) or a Material"))?;
    EngineMaterial::by_name(&name).ok_or_else(|| {
        value_err(format!(
            "material = {name} is unknown (allowed: aluminium, steel, or a Material)"
        ))
    })
}

fn positive(name: &str, v: Option<f64>) -> PyResult<()> {
    if let Some(x) = v {
        if !(x.is_finite() && x > 0.0) {
            return Err(value_err(format!(
                "{name} = {x} is out of range (allowed: > 0)"
            )));
        }
    }
    Ok(())
}

/// One impact of a sphere on a plate or a sphere (no gravity), as ``grainfall impact``.
///
/// The Python wrapper ``grainfall.impact`` calls this and reads the JSON into a Result.
///
/// Parameters
/// ----------
/// material : str, Material or None
///     "aluminium" (default), "steel" or a Material.
/// target : str
///     "plate" (default) or "sphere".
/// speed : float
///     Impact speed, m/s (default 0.1).
/// angle_deg : float
///     Incidence angle from the surface normal, degrees (default 0: a normal impact; < 90).
/// spin_rad_s : float
///     Initial spin of the striker about the axis normal to the plane of incidence, rad/s
///     (default 0; positive: backspin).
/// beta : float or None
///     Damping ratio (default 0.002); not with restitution.
/// restitution : float or None
///     A normal restitution to reach (0 < e <= 1), instead of beta: the beta that gives it
///     is found by bisection and reported.
/// damping : str
///     Damping model (default "paper"; "paper-no-rotation", "tsuji", "tsuji-particle-mass",
///     "none").
/// wall : str
///     Plate material: "same" (default) or "rigid".
/// radius_mm : float
///     Sphere radius, mm (default 4).
/// dt_s : float or None
///     Time step, s (default: 1/500 of the Hertz contact time).
/// shear_modulus_pa : float or None
///     Overrides the material's shear modulus G, Pa.
/// youngs_modulus_pa : float or None
///     Instead of shear_modulus_pa, Young's modulus E, Pa.
/// poisson : float or None
///     Overrides Poisson's ratio.
/// density : float or None
///     Overrides the density, kg/m^3.
/// friction : float or None
///     Overrides the sliding friction.
/// target_radius_mm : float or None
///     Radius of a target sphere, mm (default: the sphere's).
/// target_density : float or None
///     Density of a target sphere, kg/m^3 (default: the sphere's).
/// target_speed : float
///     Speed of a target sphere towards the sphere, m/s (default 0).
/// target_spin_rad_s : float
///     Spin of a target sphere, rad/s (default 0).
/// target_fixed : bool
///     Hold a target sphere in place (default False).
/// trace : bool
///     Keep the contact's time history in the result's trace (default False).
/// tangential : str or None
///     Tangential law: "mindlin" (default: the paper's simplified Mindlin with Coulomb
///     friction), "mindlin_rescale" (LAMMPS: the history rescaled by a/a_old as the contact
///     shrinks), "mindlin/force", "mindlin_rescale/force" (the history kept as a force), or
///     "frictionless".
/// tangential_damping : str or None
///     Tangential dashpot: "none" (default, the paper's law), "x_gammat" (LAMMPS: eta_t =
///     x_gammat eta_n; needs damping="tsuji") or "tsuji" (EDEM: eta_t = 2 beta_t sqrt(m* k_t)).
/// x_gammat : float or None
///     LAMMPS' eta_t / eta_n (>= 0, default 1), for tangential_damping="x_gammat".
/// tangential_beta : float or None
///     beta_t of tangential_damping="tsuji" (0 <= beta_t <= 1; default: beta).
/// tangential_restitution : float or None
///     Instead of tangential_beta, a tangential restitution e (0 < e <= 1): beta_t =
///     sqrt(5/6) |ln e| / sqrt(ln^2 e + pi^2).
/// rolling : str or None
///     Rolling resistance: "none" (default), "constant-torque" (EDEM: a torque mu_r R* F_n
///     against the rolling, mu_r the materials' rolling_friction) or "sds" (LAMMPS'
///     spring-dashpot-slider, with k_roll and gamma_roll; the slider is mu_r).
/// k_roll : float or None
///     SDS rolling spring stiffness, N/m (> 0; needed by rolling="sds").
/// gamma_roll : float or None
///     SDS rolling dashpot coefficient, N s/m (>= 0, default 0).
/// rolling_friction : float or None
///     Rolling friction mu_r (>= 0; default the material's).
///
/// Returns
/// -------
/// str
///     The JSON of ``grainfall impact --json``.
///
/// Raises
/// ------
/// ValueError
///     A value out of range or options that do not fit together.
/// RuntimeError
///     The impact went unstable.
#[pyfunction]
#[pyo3(signature = (
    material = None, target = "plate", speed = 0.1, angle_deg = 0.0, spin_rad_s = 0.0,
    beta = None, restitution = None, damping = "paper", wall = "same", radius_mm = 4.0,
    dt_s = None, shear_modulus_pa = None, youngs_modulus_pa = None, poisson = None,
    density = None, friction = None, target_radius_mm = None, target_density = None,
    target_speed = 0.0, target_spin_rad_s = 0.0, target_fixed = false, trace = false,
    tangential = None, tangential_damping = None, x_gammat = None, tangential_beta = None,
    tangential_restitution = None, rolling = None, rolling_friction = None, k_roll = None,
    gamma_roll = None
))]
#[allow(clippy::too_many_arguments)]
fn impact_json(
    py: Python<'_>,
    material: Option<&Bound<'_, PyAny>>,
    target: &str,
    speed: f64,
    angle_deg: f64,
    spin_rad_s: f64,
    beta: Option<f64>,
    restitution: Option<f64>,
    damping: &str,
    wall: &str,
    radius_mm: f64,
    dt_s: Option<f64>,
    shear_modulus_pa: Option<f64>,
    youngs_modulus_pa: Option<f64>,
    poisson: Option<f64>,
    density: Option<f64>,
    friction: Option<f64>,
    target_radius_mm: Option<f64>,
    target_density: Option<f64>,
    target_speed: f64,
    target_spin_rad_s: f64,
    target_fixed: bool,
    trace: bool,
    tangential: Option<&str>,
    tangential_damping: Option<&str>,
    x_gammat: Option<f64>,
    tangential_beta: Option<f64>,
    tangential_restitution: Option<f64>,
    rolling: Option<&str>,
    rolling_friction: Option<f64>,
    k_roll: Option<f64>,
    gamma_roll: Option<f64>,
) -> PyResult<String> {
    let contact = contact_options(
        tangential,
        tangential_damping,
        x_gammat,
        tangential_beta,
        tangential_restitution,
        rolling,
        k_roll,
        gamma_roll,
    )?;
    let base = match material {
        Some(m) => material_arg(m)?,
        None => EngineMaterial::paper_aluminium(),
    };
    if beta.is_some() && restitution.is_some() {
        return Err(value_err(
            "beta and restitution: give one of them (restitution finds beta)",
        ));
    }
    if shear_modulus_pa.is_some() && youngs_modulus_pa.is_some() {
        return Err(value_err(
            "shear_modulus_pa and youngs_modulus_pa: give one of them",
        ));
    }
    positive("youngs_modulus_pa", youngs_modulus_pa)?;
    positive("radius_mm", Some(radius_mm))?;
    positive("target_radius_mm", target_radius_mm)?;
    positive("target_density", target_density)?;
    let nu = poisson.unwrap_or(base.poisson);
    let shear = youngs_modulus_pa
        .map(|e| e / (2.0 * (1.0 + nu)))
        .or(shear_modulus_pa);
    let overridden = shear.is_some() || poisson.is_some() || density.is_some();
    let damping = damping.to_string();
    let target = target.to_string();
    let wall = wall.to_string();
    py.detach(move || {
        guarded(|| {
            let mut m = base
                .with_overrides(shear, poisson, density, friction)
                .and_then(|m| m.with_rolling_friction(rolling_friction))
                .map_err(py_err)?;
            if overridden {
                m.name = format!("custom (from {})", m.name);
            }
            let target: Target = target.parse().map_err(py_err)?;
            let wall = match wall.as_str() {
                "same" => WallMaterial::SameAsParticle,
                "rigid" => WallMaterial::Rigid,
                other => {
                    return Err(value_err(format!(
                        "wall = {other} is unknown (allowed: same, rigid)"
                    )))
                }
            };
            let d = DampingModel::from_name(&damping, beta.unwrap_or(0.002)).map_err(py_err)?;
            let mut spec = ImpactSpec::new(m, target, speed, 0.0).map_err(py_err)?;
            spec.angle_deg = angle_deg;
            spec.spin = spin_rad_s;
            spec.radius = radius_mm * 1e-3;
            spec.damping = d;
            spec.contact = contact;
            ContactModel {
                damping: d,
                ..Default::default()
            }
            .with_options(contact)
            .check()
            .map_err(py_err)?;
            spec.wall = wall;
            spec.dt = dt_s;
            spec.trace = trace;
            if let Some(dn) = target_density {
                let mut tm = spec.material.clone();
                tm.density = dn;
                spec.target_material = Some(tm);
            }
            spec.target_radius = target_radius_mm.map(|r| r * 1e-3);
            spec.target_speed = target_speed;
            spec.target_spin = target_spin_rad_s;
            spec.target_fixed = target_fixed;
            spec = spec.checked().map_err(py_err)?;
            if let Some(e) = restitution {
                let (b, _) = beta_for_restitution(&spec, e).map_err(py_err)?;
                spec.damping.set_beta(b).map_err(py_err)?;
            }
            let r = run_impact(&spec).map_err(py_err)?;
            let mut v =
                serde_json::to_value(&r).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
            v["restitution_requested"] = serde_json::json!(restitution);
            Ok(v.to_string())
        })
    })
}

/// The posterior of a calibration of several parameters from a finished folder (as
/// ``grainfall calibrate --params`` computes it after its last round), as JSON.
///
/// Parameters
/// ----------
/// folder : str
///     A ``calibrate --params`` folder (its rounds' sweep in ``sweep/``) or a sweep folder
///     whose sweep file sets ``frictions`` (or ``rolling_frictions``) per beta.
/// measured : str
///     Measured CSV: ``material,h0_mm,h_f_mm,sd_mm`` and optionally
///     ``h_f_surface_mm,h_f_surface_sd_mm``, ``packing_fraction,packing_fraction_sd``.
/// priors : list of str
///     One prior box per parameter, ``NAME=LO:HI`` or ``NAME=log:LO:HI`` (NAME one of beta,
///     friction, rolling_friction).
///
/// Returns
/// -------
/// str
///     JSON: the keys of ``posterior.json``, plus ``names`` (the parameters in order) and
///     ``notes`` (ridges, unconstrained parameters, surrogate errors, in words).
///
/// Raises
/// ------
/// ValueError
///     A bad prior, a missing or bad file, a prior box that excludes every simulated point.
#[pyfunction]
fn calibrate_json(py: Python<'_>, folder: String, measured: String, priors: Vec<String>) -> PyResult<String> {
    use grainfall::analysis::posterior as post;
    py.detach(move || {
        guarded(|| {
            let folder = Path::new(&folder);
            let mut pr = priors
                .iter()
                .map(|s| post::Prior::parse(s))
                .collect::<grainfall::Result<Vec<_>>>()
                .map_err(py_err)?;
            pr.sort_by_key(|p| post::PARAMETERS.iter().position(|n| *n == p.name));
            if pr.windows(2).any(|w| w[0].name == w[1].name) {
                return Err(value_err("priors: a parameter is given twice"));
            }
            let dir = if folder.join("sweep").join("sweep.toml").is_file() {
                folder.join("sweep")
            } else {
                folder.to_path_buf()
            };
            let sw = grainfall::io::sweep::SweepFile::from_file(&dir.join("sweep.toml"))
                .map_err(|e| value_err(e.to_string()))?;
            let rows =
                grainfall::io::results::read_results(&dir.join("results.csv")).map_err(py_err)?;
            let targets = post::read_targets(Path::new(&measured)).map_err(py_err)?;
            let runs = post::runs_from_sweep(&pr, &sw, &rows).map_err(py_err)?;
            let p = post::posterior(&pr, &targets, &runs).map_err(py_err)?;
            let converged = std::fs::read_to_string(folder.join("posterior.json"))
                .ok()
                .and_then(|t| serde_json::from_str::<post::PosteriorFile>(&t).ok())
                .is_some_and(|f| f.converged && f.drops == p.drops);
            let mut v = serde_json::to_value(p.file(p.drops, converged))
                .map_err(|e| value_err(e.to_string()))?;
            v["names"] = serde_json::json!(pr.iter().map(|p| p.name.clone()).collect::<Vec<_>>());
            v["notes"] = serde_json::json!(p.notes);
            Ok(v.to_string())
        })
    })
}

/// The native module.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Material>()?;
    m.add_class::<Simulation>()?;
    m.add_class::<Sample>()?;
    m.add_function(wrap_pyfunction!(prepare, m)?)?;
    m.add_function(wrap_pyfunction!(drop_json, m)?)?;
    m.add_function(wrap_pyfunction!(impact_json, m)?)?;
    m.add_function(wrap_pyfunction!(calibrate_json, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
