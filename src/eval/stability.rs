//! Stability sweeps: where a rasterization prepass is known to be fragile, how much the plan
//! moves. Four sweeps, each a list of plans compared with one another:
//!
//! - **perturbation**: every camera moved by 0.1 % of the scene's size along each axis and
//!   turned by 0.1 degree about its up and right axes; the largest region-level jump and the
//!   largest texture-size jump (in powers of two) against the unperturbed plan;
//! - **grazing**: a textured plane and a flat one-region terrain seen from 0 (facing) to 89.9
//!   degrees (edge-on), with checks that every requirement is finite, that the texture width
//!   (along the tilt axis) and the region level never drop as the angle grows, and that no size
//!   exceeds `max_size`;
//! - **raster**: the scene planned at several raster sizes, each against the largest: the
//!   smallest size whose plan is within one level and one power of two of it;
//! - **animation**: the scene's camera path (or, without one, a dolly and orbit from its first
//!   camera), frame by frame, with the union plan and the number of changes between frames.

use super::chart::{Chart, Scale, Series};
use crate::lod::Plan;
use crate::lod::{plan_loaded, PlanRun};
use crate::prepass::{Backend, DrawList, Source};
use crate::scene::{
    Camera, Geometry, HeightMap, Material, Object, PlanSettings, Resolution, Scene, Terrain,
    Texture, TextureSource, TextureUsage, TriMesh, UvTransform,
};
use anyhow::{Context, Result};
use glam::{Mat4, Quat, Vec2, Vec3};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// How far the grazing plane's width requirement may drop from one angle to the next. Within
/// 2 degrees of edge-on the plane is a sliver a few raster pixels tall, and the pixel centres
/// that sample it miss its near edge by up to half a pixel: on the 512x384 raster of the sweep
/// that under-asks by up to 9 % (88 to 89.5 degrees); below 2 raster pixels the thin-object
/// footprint takes over and asks for the near edge again.
pub const GRAZING_DROP_TOLERANCE: f64 = 0.1;

#[derive(Debug, Clone)]
pub struct StabilitySettings {
    /// Long sides of the raster sweep; the largest is the reference.
    pub raster_sizes: Vec<u32>,
    /// Tilt angles of the grazing sweep, degrees.
    pub grazing_angles: Vec<f32>,
    /// Frames of the synthesized animation (scenes without a camera path).
    pub frames: u32,
}

impl Default for StabilitySettings {
    fn default() -> Self {
        Self {
            raster_sizes: vec![64, 128, 256, 512, 1024, 2048],
            grazing_angles: vec![
                0.0, 15.0, 30.0, 45.0, 60.0, 70.0, 80.0, 85.0, 88.0, 89.0, 89.5, 89.9,
            ],
            frames: 24,
        }
    }
}

/// How far one plan is from another.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct PlanDistance {
    /// Largest difference of a region's level.
    pub levels: u32,
    /// Largest `|log2|` of a texture's width or height ratio.
    pub octaves: f64,
}

impl PlanDistance {
    pub fn between(a: &Plan, b: &Plan) -> Self {
        let levels = (a.objects.iter().zip(&b.objects))
            .flat_map(|(x, y)| x.regions.iter().zip(&y.regions))
            .map(|(r, s)| r.level.abs_diff(s.level))
            .max()
            .unwrap_or(0);
        let octaves = (a.textures.iter().zip(&b.textures))
            .flat_map(|(t, u)| [(t.width, u.width), (t.height, u.height)])
            .map(|(x, y)| (y as f64 / x as f64).log2().abs())
            .fold(0.0, f64::max);
        Self { levels, octaves }
    }

    pub fn within_one(&self) -> bool {
        self.levels <= 1 && self.octaves <= 1.0 + 1e-9
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Perturbed {
    pub camera: String,
    pub change: String,
    pub distance: PlanDistance,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PerturbationSweep {
    /// World length of the moves: 0.1 % of the scene's bounding-box diagonal.
    pub step: f32,
    pub turn_deg: f32,
    pub cases: Vec<Perturbed>,
    pub worst: PlanDistance,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GrazingPoint {
    pub angle_deg: f32,
    /// The plane's texture: continuous requirement (`null` when infinite or unseen), planned
    /// size and source.
    pub required: Option<[f64; 2]>,
    pub planned: [u32; 2],
    pub source: Source,
    /// The terrain region's level and finest footprint.
    pub level: u32,
    pub world_per_pixel: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GrazingSweep {
    pub points: Vec<GrazingPoint>,
    /// Every point planned the plane and the region (nothing lost, nothing infinite).
    pub all_finite: bool,
    /// The largest relative drop of the texture width from one angle to the next (0 when it
    /// never drops).
    pub largest_width_drop: f64,
    /// The region level never drops, and the width drops by at most [`GRAZING_DROP_TOLERANCE`].
    pub monotone: bool,
    /// No planned size exceeds `max_size`.
    pub within_max_size: bool,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RasterPoint {
    pub long_side: u32,
    pub raster: [u32; 2],
    pub prepass_ms: f64,
    /// Against the plan at the largest size.
    pub distance: PlanDistance,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RasterSweep {
    pub points: Vec<RasterPoint>,
    /// The smallest long side whose plan is within one level and one power of two of the
    /// largest's.
    pub smallest_stable: Option<u32>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AnimationFrame {
    pub camera: String,
    pub texture_bytes: u64,
    pub terrain_triangles: u64,
    /// Against the frame before.
    pub distance: PlanDistance,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AnimationSweep {
    /// `camera_path` or `dolly` (synthesized from the first camera).
    pub path: String,
    pub frames: Vec<AnimationFrame>,
    pub union_texture_bytes: u64,
    pub union_terrain_triangles: u64,
    /// Region-level changes between consecutive frames, summed over regions.
    pub level_changes: u64,
    /// Texture-size changes between consecutive frames, summed over textures.
    pub texture_changes: u64,
    /// Of those, the ones that cross a power of two in width or height (a mip level a
    /// renderer would see appear or vanish).
    pub texture_octave_changes: u64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StabilityReport {
    pub scene: String,
    pub perturbation: PerturbationSweep,
    pub grazing: GrazingSweep,
    pub raster: RasterSweep,
    pub animation: AnimationSweep,
}

fn plan(scene: &Scene, backend: &Backend) -> Result<Plan> {
    plan_loaded(scene, backend, &PlanRun::default())
}

/// Runs the four sweeps on `scene` (the grazing one on its own scenes, with the scene's plan
/// settings), calling `step` after each plan.
pub fn stability(
    scene: &Scene,
    backend: &Backend,
    settings: &StabilitySettings,
    step: &dyn Fn(&str),
) -> Result<StabilityReport> {
    Ok(StabilityReport {
        scene: scene.path.display().to_string(),
        perturbation: perturbation(scene, backend, step).context("perturbation sweep")?,
        grazing: grazing(scene, backend, &settings.grazing_angles, step)
            .context("grazing sweep")?,
        raster: raster(scene, backend, &settings.raster_sizes, step).context("raster sweep")?,
        animation: animation(scene, backend, settings.frames, step).context("animation sweep")?,
    })
}

/// Plans the sweeps will make, for a progress bar.
pub fn plan_count(scene: &Scene, settings: &StabilitySettings) -> u64 {
    let frames = path_views(scene).map_or(settings.frames as usize, |v| v.len());
    (1 + 10 * scene.cameras.len()
        + 2 * settings.grazing_angles.len()
        + settings.raster_sizes.len()
        + frames
        + 1) as u64
}

fn with_cameras(scene: &Scene, cameras: Vec<(Camera, String)>) -> Scene {
    let mut s = scene.clone();
    (s.cameras, s.camera_names) = cameras.into_iter().unzip();
    s
}

fn perturbation(
    scene: &Scene,
    backend: &Backend,
    step: &dyn Fn(&str),
) -> Result<PerturbationSweep> {
    let base = plan(scene, backend)?;
    step("perturbation: base");
    let bounds = DrawList::from_scene(scene).region_bounds(scene);
    let (lo, hi) = bounds
        .iter()
        .flatten()
        .flatten()
        .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), b| {
            (lo.min(b.0), hi.max(b.1))
        });
    let size = if lo.is_finite() {
        (hi - lo).length()
    } else {
        1.0
    };
    let (move_by, turn_deg) = (0.001 * size, 0.1f32);
    let mut cases = Vec::new();
    for (c, camera) in scene.cameras.iter().enumerate() {
        let forward = (camera.target - camera.eye).normalize();
        let right = forward.cross(camera.up).normalize();
        let up = right.cross(forward);
        let moved = |d: Vec3| Camera {
            eye: camera.eye + d,
            target: camera.target + d,
            ..*camera
        };
        let turned = |axis: Vec3, deg: f32| Camera {
            target: camera.eye
                + Quat::from_axis_angle(axis, deg.to_radians()) * (camera.target - camera.eye),
            ..*camera
        };
        let changes = [
            ("+x", moved(Vec3::X * move_by)),
            ("-x", moved(-Vec3::X * move_by)),
            ("+y", moved(Vec3::Y * move_by)),
            ("-y", moved(-Vec3::Y * move_by)),
            ("+z", moved(Vec3::Z * move_by)),
            ("-z", moved(-Vec3::Z * move_by)),
            ("yaw +", turned(up, turn_deg)),
            ("yaw -", turned(up, -turn_deg)),
            ("pitch +", turned(right, turn_deg)),
            ("pitch -", turned(right, -turn_deg)),
        ];
        for (change, perturbed) in changes {
            let mut cameras: Vec<(Camera, String)> = scene
                .cameras
                .iter()
                .copied()
                .zip(scene.camera_names.clone())
                .collect();
            cameras[c].0 = perturbed;
            let p = plan(&with_cameras(scene, cameras), backend)?;
            step("perturbation");
            cases.push(Perturbed {
                camera: scene.camera_names[c].clone(),
                change: change.to_string(),
                distance: PlanDistance::between(&base, &p),
            });
        }
    }
    let worst = cases
        .iter()
        .fold(PlanDistance::default(), |w, c| PlanDistance {
            levels: w.levels.max(c.distance.levels),
            octaves: w.octaves.max(c.distance.octaves),
        });
    Ok(PerturbationSweep {
        step: move_by,
        turn_deg,
        cases,
        worst,
    })
}

/// A scene of one object seen by one camera 5 units away, at the render and raster sizes and
/// plan settings of `like`.
fn single_object_scene(
    like: &Scene,
    camera: Camera,
    material: Material,
    geometry: Geometry,
) -> Scene {
    let checker = TextureSource::Procedural {
        generator: "checker".to_string(),
        params: Default::default(),
        function: crate::texture::Generator::parse("checker", &Default::default())
            .expect("the checker generator takes no parameters"),
    };
    Scene {
        path: like.path.clone(),
        render: like.render,
        raster: like.raster,
        cameras: vec![camera],
        camera_names: vec!["grazing".to_string()],
        textures: vec![Texture {
            name: "checker".to_string(),
            usage: TextureUsage::Diffuse,
            source: checker,
        }],
        materials: vec![material],
        objects: vec![Object {
            name: "subject".to_string(),
            material: 0,
            geometry,
        }],
        plan: PlanSettings {
            guard_band: 0.0,
            ..like.plan.clone()
        },
    }
}

fn grazing(
    like: &Scene,
    backend: &Backend,
    angles: &[f32],
    step: &dyn Fn(&str),
) -> Result<GrazingSweep> {
    let textured = Material {
        name: "textured".to_string(),
        slots: [("diffuse".to_string(), 0)].into_iter().collect(),
        uv_transform: UvTransform::default(),
        transparent: false,
        reflective: false,
    };
    let mut points = Vec::new();
    for &angle in angles {
        let (s, c) = angle.to_radians().sin_cos();
        // A 2 x 2 plane tilted about x by `angle`, its top edge towards the camera at z = 5.
        let corner = |u: f32, v: f32| Vec3::new(u, v * c, v * s);
        let plane = TriMesh {
            positions: vec![
                corner(-1.0, -1.0),
                corner(1.0, -1.0),
                corner(1.0, 1.0),
                corner(-1.0, 1.0),
            ],
            uvs: Some(vec![Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y]),
            triangles: vec![[0, 1, 2], [0, 2, 3]],
        };
        let facing = Camera {
            eye: Vec3::new(0.0, 0.0, 5.0),
            target: Vec3::ZERO,
            up: Vec3::Y,
            fov_y_deg: 40.0,
            near: 0.01,
            far: 1000.0,
        };
        let p = plan(
            &single_object_scene(like, facing, textured.clone(), Geometry::Mesh(plane)),
            backend,
        )?;
        step("grazing: plane");
        // A flat 4 x 4 terrain, one region, seen from 5 units at elevation 90 - angle.
        let (se, ce) = (90.0 - angle).to_radians().sin_cos();
        let orbit = Camera {
            eye: Vec3::new(0.0, 5.0 * se, 5.0 * ce),
            up: Vec3::new(0.0, ce, -se),
            ..facing
        };
        let terrain = Terrain {
            heightmap: HeightMap {
                path: "flat (built in)".into(),
                width: 65,
                height: 65,
                values: vec![0.0; 65 * 65],
            },
            sampling: Default::default(),
            size: Vec2::splat(4.0),
            height_scale: 1.0,
            height_offset: 0.0,
            regions: [1, 1],
            cells_per_region: [1, 1],
            transform: Mat4::IDENTITY,
        };
        let t = plan(
            &single_object_scene(like, orbit, textured.clone(), Geometry::Terrain(terrain)),
            backend,
        )?;
        step("grazing: terrain");
        let region = &t.objects[0].regions[0];
        let texture = &p.textures[0];
        points.push(GrazingPoint {
            angle_deg: angle,
            required: texture.required,
            planned: [texture.width, texture.height],
            source: texture.source,
            level: region.level,
            world_per_pixel: region.world_per_pixel,
        });
    }
    let all_finite = points
        .iter()
        .all(|p| p.required.is_some() && p.world_per_pixel.is_some());
    let width = |p: &GrazingPoint| p.required.map_or(0.0, |r| r[0]);
    let largest_width_drop = points
        .windows(2)
        .map(|w| (1.0 - width(&w[1]) / width(&w[0])).max(0.0))
        .fold(0.0, f64::max);
    let monotone = largest_width_drop <= GRAZING_DROP_TOLERANCE
        && points.windows(2).all(|w| w[1].level >= w[0].level);
    let max = like.plan.max_size;
    let within_max_size = points
        .iter()
        .all(|p| p.planned[0] <= max && p.planned[1] <= max);
    Ok(GrazingSweep {
        points,
        all_finite,
        largest_width_drop,
        monotone,
        within_max_size,
    })
}

fn raster(
    scene: &Scene,
    backend: &Backend,
    sizes: &[u32],
    step: &dyn Fn(&str),
) -> Result<RasterSweep> {
    let mut sizes = sizes.to_vec();
    sizes.sort_unstable();
    sizes.dedup();
    let mut plans = Vec::new();
    for &long in &sizes {
        let r = scene.render;
        let scale = long as f64 / r.width.max(r.height) as f64;
        let raster = Resolution {
            width: ((r.width as f64 * scale).round() as u32).max(1),
            height: ((r.height as f64 * scale).round() as u32).max(1),
        };
        let mut s = scene.clone();
        s.raster = raster;
        let p = plan(&s, backend)?;
        step("raster");
        plans.push((long, raster, p));
    }
    let Some((_, _, reference)) = plans.last() else {
        anyhow::bail!("no raster sizes to sweep");
    };
    let points: Vec<RasterPoint> = plans
        .iter()
        .map(|(long, raster, p)| RasterPoint {
            long_side: *long,
            raster: [raster.width, raster.height],
            prepass_ms: p.prepass.millis,
            distance: PlanDistance::between(reference, p),
        })
        .collect();
    // The smallest size from which every larger one stays within one of the reference.
    let smallest_stable = points
        .iter()
        .rposition(|p| !p.distance.within_one())
        .map_or(Some(0), |i| Some(i + 1))
        .and_then(|i| points.get(i))
        .map(|p| p.long_side);
    Ok(RasterSweep {
        points,
        smallest_stable,
    })
}

/// The scene's camera-path samples, when it has a path.
fn path_views(scene: &Scene) -> Option<Vec<(Camera, String)>> {
    let views: Vec<(Camera, String)> = (scene.cameras.iter().copied())
        .zip(scene.camera_names.iter().cloned())
        .filter(|(_, name)| name.starts_with("path "))
        .collect();
    (views.len() > 1).then_some(views)
}

/// `frames` views from the first camera: 20 % of the way to its target and 10 degrees around it.
fn dolly(scene: &Scene, frames: u32) -> Vec<(Camera, String)> {
    let first = scene.cameras[0];
    (0..frames.max(2))
        .map(|f| {
            let t = f as f32 / (frames.max(2) - 1) as f32;
            let arm = Quat::from_axis_angle(first.up.normalize(), (10.0 * t).to_radians())
                * (first.eye - first.target)
                * (1.0 - 0.2 * t);
            let camera = Camera {
                eye: first.target + arm,
                ..first
            };
            (camera, format!("frame {f}"))
        })
        .collect()
}

fn animation(
    scene: &Scene,
    backend: &Backend,
    frames: u32,
    step: &dyn Fn(&str),
) -> Result<AnimationSweep> {
    let (path, views) = match path_views(scene) {
        Some(v) => ("camera_path", v),
        None => ("dolly", dolly(scene, frames)),
    };
    let triangles = |p: &Plan| -> u64 {
        (scene.objects.iter().zip(&p.objects))
            .map(|(o, op)| match &o.geometry {
                Geometry::Terrain(t) => {
                    let levels: Vec<u32> = op.regions.iter().map(|r| r.level).collect();
                    crate::terrain::estimate_triangles(t, &levels, scene.plan.subdivision.scheme)
                }
                Geometry::Mesh(_) => 0,
            })
            .sum()
    };
    let mut out = Vec::new();
    let mut previous: Option<Plan> = None;
    let (mut level_changes, mut texture_changes, mut texture_octave_changes) = (0, 0, 0);
    let octave = |n: u32| 31 - n.max(1).leading_zeros();
    for view in &views {
        let p = plan(&with_cameras(scene, vec![view.clone()]), backend)?;
        step("animation");
        let distance = previous
            .as_ref()
            .map_or_else(PlanDistance::default, |q| PlanDistance::between(q, &p));
        if let Some(q) = &previous {
            level_changes += (q.objects.iter().zip(&p.objects))
                .flat_map(|(a, b)| a.regions.iter().zip(&b.regions))
                .filter(|(r, s)| r.level != s.level)
                .count() as u64;
            for (t, u) in q.textures.iter().zip(&p.textures) {
                texture_changes += u64::from((t.width, t.height) != (u.width, u.height));
                texture_octave_changes += u64::from(
                    (octave(t.width), octave(t.height)) != (octave(u.width), octave(u.height)),
                );
            }
        }
        out.push(AnimationFrame {
            camera: view.1.clone(),
            texture_bytes: p.totals.texture_bytes,
            terrain_triangles: triangles(&p),
            distance,
        });
        previous = Some(p);
    }
    let union = plan(&with_cameras(scene, views), backend)?;
    step("animation: union");
    Ok(AnimationSweep {
        path: path.to_string(),
        frames: out,
        union_texture_bytes: union.totals.texture_bytes,
        union_terrain_triangles: triangles(&union),
        level_changes,
        texture_changes,
        texture_octave_changes,
    })
}

/// The sweeps' charts, PNG and SVG, into `dir`.
pub fn write_charts(report: &StabilityReport, dir: &Path) -> Result<()> {
    let indexed = |values: Vec<f64>| -> Vec<(f64, f64)> {
        values
            .into_iter()
            .enumerate()
            .map(|(i, v)| (i as f64 + 1.0, v))
            .collect()
    };
    let cases = &report.perturbation.cases;
    Chart {
        title: "Plan change under 0.1 % moves and 0.1 degree turns",
        x_label: "perturbation (per camera: +x -x +y -y +z -z, yaw +-, pitch +-)",
        y_label: "largest change",
        series: vec![
            Series {
                name: "region levels",
                points: indexed(cases.iter().map(|c| c.distance.levels as f64).collect()),
            },
            Series {
                name: "texture size (powers of two)",
                points: indexed(cases.iter().map(|c| c.distance.octaves).collect()),
            },
        ],
        x_scale: Scale::Linear,
        y_scale: Scale::Linear,
        pareto: false,
    }
    .write(dir, "perturbation")?;
    let g = &report.grazing.points;
    let required = |k: usize| {
        g.iter()
            .filter_map(|p| Some((p.angle_deg as f64, p.required?[k])))
            .collect()
    };
    Chart {
        title: "A textured plane from facing to edge-on",
        x_label: "tilt from facing (degrees)",
        y_label: "required texels (log)",
        series: vec![
            Series {
                name: "width (along the tilt axis)",
                points: required(0),
            },
            Series {
                name: "height (foreshortened)",
                points: required(1),
            },
        ],
        x_scale: Scale::Linear,
        y_scale: Scale::Log,
        pareto: false,
    }
    .write(dir, "grazing_texture")?;
    Chart {
        title: "A flat terrain region from above to grazing",
        x_label: "tilt from straight down (degrees)",
        y_label: "subdivision level",
        series: vec![Series {
            name: "level",
            points: g
                .iter()
                .map(|p| (p.angle_deg as f64, p.level as f64))
                .collect(),
        }],
        x_scale: Scale::Linear,
        y_scale: Scale::Linear,
        pareto: false,
    }
    .write(dir, "grazing_terrain")?;
    let r = &report.raster.points;
    Chart {
        title: "Convergence with the raster size",
        x_label: "raster long side (pixels, log)",
        y_label: "distance to the largest raster's plan",
        series: vec![
            Series {
                name: "region levels",
                points: r
                    .iter()
                    .map(|p| (p.long_side as f64, p.distance.levels as f64))
                    .collect(),
            },
            Series {
                name: "texture size (powers of two)",
                points: r
                    .iter()
                    .map(|p| (p.long_side as f64, p.distance.octaves))
                    .collect(),
            },
        ],
        x_scale: Scale::Log,
        y_scale: Scale::Linear,
        pareto: false,
    }
    .write(dir, "raster_convergence")?;
    Chart {
        title: "Prepass time against the raster size",
        x_label: "raster long side (pixels, log)",
        y_label: "prepass (ms, log)",
        series: vec![Series {
            name: "prepass",
            points: r
                .iter()
                .map(|p| (p.long_side as f64, p.prepass_ms))
                .collect(),
        }],
        x_scale: Scale::Log,
        y_scale: Scale::Log,
        pareto: false,
    }
    .write(dir, "raster_time")?;
    let a = &report.animation;
    let frames = a.frames.len();
    Chart {
        title: "Terrain triangles frame by frame, and the union plan",
        x_label: "frame",
        y_label: "terrain triangles",
        series: vec![
            Series {
                name: "frame",
                points: indexed(
                    a.frames
                        .iter()
                        .map(|f| f.terrain_triangles as f64)
                        .collect(),
                ),
            },
            Series {
                name: "union",
                points: indexed(vec![a.union_terrain_triangles as f64; frames]),
            },
        ],
        x_scale: Scale::Linear,
        y_scale: Scale::Linear,
        pareto: false,
    }
    .write(dir, "animation")?;
    Ok(())
}
