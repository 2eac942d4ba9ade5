//! `lodplan._lodplan`: the compiled half of the Python package. Each call takes the command
//! line the package's keyword arguments make (`python/lodplan/__init__.py`), parsed by the
//! CLI's own parser, so a script gets the same options, defaults and refusals as the command,
//! and the plan file byte for byte. The work runs detached from the interpreter (other Python
//! threads go on), errors come back as `lodplan.LodplanError` with lodplan's message.

use lodplan::cli::{bake_planned, compare_scene, plan_for_bake, plan_scene, Cli, Command};
use lodplan::lod::Plan;
use lodplan::scene::{Geometry, Scene};
use numpy::PyArray1;
use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;

create_exception!(
    _lodplan,
    LodplanError,
    PyException,
    "A refusal or failure of lodplan; the message names the file and the field."
);

/// lodplan's error, its causes joined (the file, then what is wrong with it).
fn error(e: anyhow::Error) -> PyErr {
    LodplanError::new_err(format!("{e:#}"))
}

/// The command line `args` (without the program's name), parsed as the CLI parses it.
fn command(args: Vec<String>) -> PyResult<Command> {
    use clap::Parser;
    let argv = std::iter::once("lodplan".to_string()).chain(args);
    Cli::try_parse_from(argv)
        .map(|cli| cli.command)
        .map_err(|e| LodplanError::new_err(e.to_string()))
}

/// `lodplan plan ARGS`: the plan file's text (pretty JSON, a final newline).
#[pyfunction]
fn plan(py: Python<'_>, args: Vec<String>) -> PyResult<String> {
    let Command::Plan { scene, options, .. } = command(args)? else {
        return Err(LodplanError::new_err("not a plan command line"));
    };
    py.detach(|| plan_scene(&scene, &options).and_then(|p| lodplan::atomic_file::json_text(&p)))
        .map_err(error)
}

/// `lodplan compare ARGS`: `compare.json`'s text, the folder written as the command writes it.
#[pyfunction]
fn compare(py: Python<'_>, args: Vec<String>) -> PyResult<String> {
    let Command::Compare { scene, options } = command(args)? else {
        return Err(LodplanError::new_err("not a compare command line"));
    };
    py.detach(|| compare_scene(&scene, &options).and_then(|c| lodplan::atomic_file::json_text(&c)))
        .map_err(error)
}

/// A finished bake: its manifest, and the scene and plan it was made from, which rebuild any
/// terrain's planned mesh in memory.
#[pyclass(module = "lodplan._lodplan", frozen)]
struct Baked {
    scene: Scene,
    plan: Plan,
    manifest: String,
}

#[pymethods]
impl Baked {
    /// `manifest.json`'s text.
    fn manifest_json(&self) -> String {
        self.manifest.clone()
    }

    /// `plan.json`'s text.
    fn plan_json(&self) -> PyResult<String> {
        lodplan::atomic_file::json_text(&self.plan).map_err(error)
    }

    /// The planned mesh of the terrain object `name`, as the bake made it (all its tiles in
    /// one): `positions` (N x 3, float32, the terrain's frame as the OBJ has it), `normals`
    /// (N x 3, the height field's), `uvs` (N x 2), `indices` (M x 3, uint32, counter-clockwise
    /// from above) and `regions` (M, the plan's region of each triangle).
    fn terrain_mesh<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyDict>> {
        let found = (self.scene.objects.iter().enumerate())
            .find(|(_, o)| o.name == name && matches!(o.geometry, Geometry::Terrain(_)));
        let Some((index, object)) = found else {
            let terrains: Vec<&str> = (self.scene.objects.iter())
                .filter(|o| matches!(o.geometry, Geometry::Terrain(_)))
                .map(|o| o.name.as_str())
                .collect();
            return Err(LodplanError::new_err(format!(
                "no terrain object {name:?} in {} (its terrains: {terrains:?})",
                self.scene.path.display()
            )));
        };
        let Geometry::Terrain(terrain) = &object.geometry else {
            unreachable!("found as a terrain")
        };
        let planned = &self.plan.objects[index];
        let partition = planned.partition().unwrap_or_else(|| terrain.leaf_grid());
        let meshing = self.plan.meshing(index, terrain);
        let made = py
            .detach(|| meshing.build(terrain, &partition))
            .map_err(error)?;
        let dict = PyDict::new(py);
        let positions = made.mesh.positions.iter().map(|p| p.to_array());
        dict.set_item("positions", matrix(py, positions)?)?;
        dict.set_item(
            "normals",
            matrix(py, made.normals.iter().map(|n| n.to_array()))?,
        )?;
        let uvs = made.mesh.uvs.as_deref().unwrap_or_default().iter();
        dict.set_item("uvs", matrix(py, uvs.map(|t| t.to_array()))?)?;
        dict.set_item("indices", matrix(py, made.mesh.triangles.iter().copied())?)?;
        dict.set_item("regions", PyArray1::from_vec(py, made.triangle_region))?;
        Ok(dict)
    }
}

/// `rows` as an N x W array: one flat copy, reshaped (an empty mesh gives 0 x W).
fn matrix<'py, T: numpy::Element, const W: usize>(
    py: Python<'py>,
    rows: impl Iterator<Item = [T; W]>,
) -> PyResult<Bound<'py, numpy::PyArray2<T>>> {
    use numpy::PyArrayMethods;
    let flat: Vec<T> = rows.flatten().collect();
    let count = flat.len() / W;
    PyArray1::from_vec(py, flat).reshape([count, W])
}

/// `lodplan bake ARGS` (a whole bake, not a shard). The bake runs on a thread of its own while
/// this one watches for Ctrl-C and reports progress to `progress(done, total)` (texel rows
/// synthesized) every tenth of a second. An interrupt lets the bake finish into its staging
/// folder and discards it: the output folder is never partial, and KeyboardInterrupt is raised.
#[pyfunction]
#[pyo3(signature = (args, progress=None))]
fn bake(py: Python<'_>, args: Vec<String>, progress: Option<Py<PyAny>>) -> PyResult<Baked> {
    let Command::Bake { scene, options } = command(args)? else {
        return Err(LodplanError::new_err("not a bake command line"));
    };
    if options.shard.is_some() {
        return Err(LodplanError::new_err(
            "a shard bakes from the command line (lodplan bake --shard K/N); the package bakes whole",
        ));
    }
    let (scene, plan) = py
        .detach(|| plan_for_bake(&scene, &options))
        .map_err(error)?;
    let total = plan.procedural_texel_rows(None);
    let (rows, interrupted, finished) = (
        AtomicU64::new(0),
        AtomicBool::new(false),
        AtomicBool::new(false),
    );
    let mut signal = None;
    let result = std::thread::scope(|s| {
        let worker = s.spawn(|| {
            let made = bake_planned(
                &scene,
                &plan,
                &options,
                &|| {
                    rows.fetch_add(1, Ordering::Relaxed);
                },
                &|| interrupted.load(Ordering::Relaxed),
            );
            finished.store(true, Ordering::Release);
            made
        });
        let report = |py: Python<'_>| -> PyResult<()> {
            if let Some(callback) = &progress {
                callback.call1(py, (rows.load(Ordering::Relaxed), total))?;
            }
            Ok(())
        };
        while !finished.load(Ordering::Acquire) {
            py.detach(|| std::thread::sleep(Duration::from_millis(100)));
            if signal.is_none() {
                if let Err(e) = py.check_signals().and_then(|()| report(py)) {
                    interrupted.store(true, Ordering::Relaxed);
                    signal = Some(e);
                }
            }
        }
        worker.join().expect("the bake thread does not panic")
    });
    if let Some(e) = signal {
        return Err(e);
    }
    let manifest = result.map_err(error)?;
    if let Some(callback) = &progress {
        callback.call1(py, (total, total))?;
    }
    let manifest = lodplan::atomic_file::json_text(&manifest).map_err(error)?;
    Ok(Baked {
        scene,
        plan,
        manifest,
    })
}

#[pymodule]
fn _lodplan(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("LodplanError", m.py().get_type::<LodplanError>())?;
    m.add_function(wrap_pyfunction!(plan, m)?)?;
    m.add_function(wrap_pyfunction!(bake, m)?)?;
    m.add_function(wrap_pyfunction!(compare, m)?)?;
    m.add_class::<Baked>()?;
    Ok(())
}
