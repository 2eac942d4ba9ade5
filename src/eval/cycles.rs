//! Blender Cycles as a referee: a plan is baked as a user bakes it (`scene.gltf` and its
//! textures), Blender imports that file with its own glTF importer and renders it in Cycles
//! (`scripts/cycles_gltf.py`, embedded here so that an installed `lodplan` needs no checkout),
//! and lodplan reads the linear image back through its own tone map. Cycles keeps no texture
//! mips: every lookup is level 0, bilinear, antialiased by its samples, the supersampled family.

use super::render::tone_map;
use crate::bake::{bake, BakeSettings, Manifest, GLTF_FILE};
use crate::lod::{BakeLayout, Plan, UniformReference};
use crate::scene::{Geometry, Object, Scene};
use crate::terrain::{NormalFrame, Terrain};
use anyhow::{bail, Context, Result};
use glam::Vec3;
use image::RgbImage;
use std::borrow::Cow;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The script Blender runs (`blender -b -P`): imports a glTF and renders it.
const SCRIPT: &str = include_str!("../../scripts/cycles_gltf.py");

/// How to install the referee, in every error that lacks it.
pub const INSTALL_HINT: &str =
    "install Blender (Debian/Ubuntu: `apt-get install blender python3-numpy`, which \
     `./scripts/test` does as root) or name its binary in LODPLAN_BLENDER";

/// Default samples per pixel of the Cycles referee.
pub const CYCLES_SAMPLES: u32 = 64;

/// Blender, found, with the script written beside the renders.
#[derive(Debug, Clone)]
pub struct Cycles {
    blender: PathBuf,
    script: PathBuf,
    /// Samples per pixel.
    pub samples: u32,
    /// Every normal-mapped terrain shaded with the normals of its own triangles and its map read
    /// in object space (`scripts/cycles_gltf.py --true-normals`): the flat frame's bake's
    /// vertices carry that frame's normal, and Cycles' sky light on a slope depends on the
    /// interpolated normal as well as the mapped one (on the ground fixture the flat normals
    /// held the adaptive peer, then shaded with the same map, at MSE 0.75 against 0.09 with true
    /// normals).
    pub true_normals: bool,
}

/// Cycles' adaptive subdivision of a terrain (`compare --peers cycles-adaptive`): the terrain
/// node of a coarse bake flattened, diced at render time to `dicing_rate` pixels and displaced by
/// the height map, what a Cycles user does instead of baking a plan.
#[derive(Debug, Clone, PartialEq)]
pub struct Adaptive {
    /// The terrain's node name in the bake's glTF (its object's).
    pub object: String,
    /// Its height map file.
    pub heightmap: PathBuf,
    /// World height of a sample of 1, and of 0.
    pub height_scale: f32,
    /// See `height_scale`.
    pub height_offset: f32,
    /// Bicubic sampling (Blender's cubic is a B-spline, not lodplan's Catmull-Rom).
    pub cubic: bool,
    /// Pixels per diced edge.
    pub dicing_rate: f64,
}

impl Adaptive {
    /// The adaptive peer of `scene`'s one terrain at `dicing_rate`; refused for scenes with
    /// several terrains, or one whose transform rotates or scales (the script displaces along
    /// Blender's z).
    pub fn of(scene: &Scene, dicing_rate: f64) -> Result<Self> {
        let terrains: Vec<_> = terrains(scene).collect();
        let [(object, terrain)] = terrains[..] else {
            bail!(
                "Cycles' adaptive subdivision peer takes a scene with one terrain, this one has {}",
                terrains.len()
            );
        };
        only_translated(object, terrain, "Cycles' adaptive subdivision peer")?;
        Ok(Self {
            object: object.name.clone(),
            heightmap: terrain.heightmap.path.clone(),
            height_scale: terrain.height_scale,
            height_offset: terrain.height_offset,
            cubic: terrain.sampling == crate::terrain::Sampling::Bicubic,
            dicing_rate,
        })
    }
}

/// Refuses a terrain whose transform rotates or scales: the script reads its normal map in
/// object space (and displaces along Blender's z), which is the flat terrain's frame only then.
fn only_translated(object: &Object, terrain: &Terrain, what: &str) -> Result<()> {
    let linear = glam::Mat3::from_mat4(terrain.transform);
    if !linear.abs_diff_eq(glam::Mat3::IDENTITY, 1e-6) {
        bail!(
            "terrain {:?}: {what} takes a terrain that is only translated",
            object.name
        );
    }
    Ok(())
}

/// One plan baked and rendered in Cycles.
pub struct CyclesRender {
    /// The image through lodplan's tone map.
    pub image: RgbImage,
    /// Blender's peak memory while it rendered (its own count, as it prints it), MB.
    pub peak_memory_mb: f64,
    /// The bake's manifest: its bytes and triangles.
    pub manifest: Manifest,
    /// Blender's wall time for the render (import included).
    pub render_ms: f64,
    /// The bake's time.
    pub bake_ms: f64,
}

impl Cycles {
    /// Blender from `LODPLAN_BLENDER`, else `blender` on the `PATH`, refused with the install
    /// command when there is none; the script is written into `work`.
    pub fn find(samples: u32, work: &Path) -> Result<Self> {
        if samples == 0 {
            bail!("the Cycles referee needs at least one sample per pixel");
        }
        let blender = match std::env::var_os("LODPLAN_BLENDER") {
            Some(path) if Path::new(&path).is_file() => PathBuf::from(path),
            Some(path) => bail!(
                "LODPLAN_BLENDER names {}, which is not a file: {INSTALL_HINT}",
                Path::new(&path).display()
            ),
            None => on_path("blender").with_context(|| {
                format!("the Cycles referee needs Blender, which is not on PATH: {INSTALL_HINT}")
            })?,
        };
        std::fs::create_dir_all(work)
            .with_context(|| format!("cannot create {}", work.display()))?;
        let script = work.join("cycles_gltf.py");
        std::fs::write(&script, SCRIPT)
            .with_context(|| format!("cannot write {}", script.display()))?;
        Ok(Self {
            blender,
            script,
            samples,
            true_normals: false,
        })
    }

    /// Bakes `plan` into `dir` (no uniform reference, reproducible) and renders its glTF from
    /// the scene's first camera at the scene's render size, under the scene's lights, with
    /// sample seed `seed`; with `adaptive`, its terrain subdivided by Cycles at render time.
    pub fn render_plan(
        &self,
        scene: &Scene,
        plan: &Plan,
        dir: &Path,
        seed: u32,
        adaptive: Option<&Adaptive>,
    ) -> Result<CyclesRender> {
        let start = std::time::Instant::now();
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        let settings = BakeSettings {
            layout: BakeLayout {
                tile_leaves: None,
                uniform: UniformReference::Skip,
            },
            max_memory_gb: f64::INFINITY,
            reproducible: true,
            texture_format: None,
        };
        let manifest = bake(
            &self.baked_scene(scene, adaptive),
            plan,
            dir,
            &settings,
            &|| {},
        )?;
        let bake_ms = start.elapsed().as_secs_f64() * 1e3;
        let start = std::time::Instant::now();
        let (image, peak_memory_mb) =
            self.render_gltf(scene, &dir.join(GLTF_FILE), seed, adaptive)?;
        Ok(CyclesRender {
            image,
            peak_memory_mb,
            manifest,
            render_ms: start.elapsed().as_secs_f64() * 1e3,
            bake_ms,
        })
    }

    /// `scene` as it is baked for this render: the script reads a terrain's glTF normal map in
    /// object space for true-normal shading, which only the flat frame's map is (on the flat
    /// base mesh its frame is Blender's object frame), so that bakes every terrain in it; so
    /// does the adaptive peer, which reads no map, so that one bake serves both frames.
    fn baked_scene<'s>(&self, scene: &'s Scene, adaptive: Option<&Adaptive>) -> Cow<'s, Scene> {
        let in_mesh_frame = |o: &Object| o.mesh_frame_normal_map().is_some();
        if !(self.true_normals || adaptive.is_some()) || !scene.objects.iter().any(in_mesh_frame) {
            return Cow::Borrowed(scene);
        }
        let mut flat = scene.clone();
        for object in &mut flat.objects {
            if let Geometry::Terrain(t) = &mut object.geometry {
                t.normal_frame = NormalFrame::Flat;
            }
        }
        Cow::Owned(flat)
    }

    /// Renders the glTF at `gltf` (a bake of `scene`) from the scene's first camera (with
    /// `adaptive`, its terrain diced at render time); the image and Blender's peak memory (MB).
    pub fn render_gltf(
        &self,
        scene: &Scene,
        gltf: &Path,
        seed: u32,
        adaptive: Option<&Adaptive>,
    ) -> Result<(RgbImage, f64)> {
        let Some(camera) = scene.camera_names.first() else {
            bail!("{}: the scene has no camera to render from", gltf.display());
        };
        let out = gltf.with_file_name(format!("cycles-{seed}.exr"));
        let lights = &scene.lights;
        let rgb = |v: Vec3| format!("{},{},{}", v.x, v.y, v.z);
        let mut command = Command::new(&self.blender);
        command
            .args(["-b", "--factory-startup", "-noaudio", "-P"])
            .arg(&self.script)
            .arg("--")
            .arg("--gltf")
            .arg(gltf)
            .arg("--out")
            .arg(&out)
            .arg("--resolution")
            .arg(format!("{}x{}", scene.render.width, scene.render.height))
            .args(["--samples", &self.samples.to_string()])
            .args(["--seed", &seed.to_string()])
            .args(["--camera", camera])
            // `=`: a value may start with a minus sign, which argparse would take for a flag.
            .arg(format!("--sun={}", rgb(lights.sun)))
            .arg(format!("--sun-direction={}", rgb(lights.sun_direction)))
            .arg(format!("--ambient={}", rgb(lights.ambient)))
            .arg(format!("--sky-horizon={}", rgb(lights.sky_horizon)))
            .arg(format!("--sky-zenith={}", rgb(lights.sky_zenith)));
        if self.true_normals {
            // The others keep their true normals.
            let normal_mapped = terrains(scene).filter(|(o, _)| o.normal_map.is_some());
            for (object, terrain) in normal_mapped {
                only_translated(object, terrain, "Cycles' true-normal shading")?;
                command.arg(format!("--true-normals={}", object.name));
            }
        }
        if let Some(a) = adaptive {
            command
                .arg("--adaptive")
                .arg(&a.object)
                .arg("--heightmap")
                .arg(&a.heightmap)
                .arg(format!("--height-scale={}", a.height_scale))
                .arg(format!("--height-offset={}", a.height_offset))
                .arg(format!("--dicing-rate={}", a.dicing_rate))
                .args(["--interpolation", if a.cubic { "Cubic" } else { "Linear" }]);
        }
        let output = command
            .output()
            .with_context(|| format!("cannot run {}: {INSTALL_HINT}", self.blender.display()))?;
        if !output.status.success() || !out.is_file() {
            let stderr = String::from_utf8_lossy(&output.stderr);
            let stdout = String::from_utf8_lossy(&output.stdout);
            // Blender prints Python errors on stdout; its last lines say what went wrong.
            let tail: Vec<&str> = stdout.lines().rev().take(12).collect();
            let tail: Vec<&str> = tail.into_iter().rev().collect();
            bail!(
                "Blender failed to render {} ({}):\n{}\n{}",
                gltf.display(),
                output.status,
                stderr.trim(),
                tail.join("\n")
            );
        }
        let linear = image::open(&out)
            .with_context(|| format!("cannot read Blender's render {}", out.display()))?
            .to_rgb32f();
        let mut image = RgbImage::new(linear.width(), linear.height());
        for (to, from) in image.pixels_mut().zip(linear.pixels()) {
            to.0 = tone_map(Vec3::from(from.0));
        }
        Ok((
            image,
            peak_memory_mb(&String::from_utf8_lossy(&output.stdout)),
        ))
    }
}

/// The terrain objects of `scene`, each with its terrain.
fn terrains(scene: &Scene) -> impl Iterator<Item = (&Object, &Terrain)> {
    (scene.objects.iter()).filter_map(|o| match &o.geometry {
        Geometry::Terrain(t) => Some((o, t)),
        Geometry::Mesh(_) => None,
    })
}

/// The largest of Blender's status lines' `(Peak 919.62M)`, MB (0 when it printed none).
fn peak_memory_mb(stdout: &str) -> f64 {
    (stdout.split("(Peak ").skip(1))
        .filter_map(|rest| {
            let end = rest.find(')')?;
            let value = &rest[..end];
            let (number, unit) = value.split_at(value.len().checked_sub(1)?);
            let scale = match unit {
                "K" => 1e-3,
                "M" => 1.0,
                "G" => 1e3,
                _ => return None,
            };
            Some(number.parse::<f64>().ok()? * scale)
        })
        .fold(0.0, f64::max)
}

/// `name` in one of the `PATH`'s folders.
fn on_path(name: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|dir| dir.join(name))
        .find(|p| p.is_file())
}

#[cfg(test)]
mod tests {
    #[test]
    fn blenders_peak_memory_is_read_off_its_status_lines() {
        let stdout =
            "Fra:1 Mem:632.15M (Peak 919.62M) | Time:00:06.22 | Mem:649.52M, Peak:808.98M\n\
                      Fra:1 Mem:1.20G (Peak 1.52G) | Sample 0/16\n\
                      Fra:1 Mem:12.0M (Peak 30.5M) | Finished\n";
        assert_eq!(super::peak_memory_mb(stdout), 1520.0);
        assert_eq!(super::peak_memory_mb("no status"), 0.0);
    }
}
