//! The texel contract per target renderer and the referees that judge it: no texture planned
//! above its reference, the supersampled target's texels per pixel, the supersampled referee's
//! level-0 lookups, and an evaluation that a sub-pixel camera shift does not overturn.

use crate::common::*;
use glam::Vec3;
use lodplan::eval::{bake_texture_set, mse, Renderer, Sampling, TextureCache};
use lodplan::lod::{Plan, Planner, TextureLimit};
use lodplan::prepass::BackendChoice;
use lodplan::scene::{load_scene, RenderTarget, Scene, SUPERSAMPLED_TEXELS_PER_PIXEL};
use serde_json::{json, Value};
use std::path::Path;

fn plan_of(scene: &Scene) -> Plan {
    Planner::open(BackendChoice::Cpu)
        .unwrap()
        .reproducible(true)
        .plan(scene)
        .unwrap_or_else(|e| panic!("{e:#}"))
}

/// A checker quad seen head-on, filling most of a 256 x 192 view, references of `reference`.
fn head_on(dir: &SceneDir, reference: u32) -> Scene {
    let mut scene = quad_scene(1.5, 1.0, 40.0, json!({}), [0.0; 3]);
    scene["render"] = json!({ "width": 256, "height": 192 });
    scene["raster"] = json!({ "width": 256, "height": 192 });
    // Free sizes: the tests measure the texel contract, not the mip chain's rounding.
    scene["plan"] = json!({ "procedural_reference_size": reference, "mip_chain": false });
    load_scene(&dir.write_scene(&scene)).unwrap()
}

#[test]
fn the_supersampled_target_plans_its_texels_per_pixel_and_nothing_above_the_reference() {
    let dir = SceneDir::new();
    let mut scene = head_on(&dir, 4096);
    let mip = plan_of(&scene);
    let [w, h] = [mip.textures[0].width, mip.textures[0].height];
    // Head-on at 1.5 units with a 40 degree view, 192 rows: 171 pixels across the quad.
    assert!((150..=200).contains(&w), "mip-filtered {w}x{h}");
    assert_eq!(mip.prepass.target, RenderTarget::MipFiltered);
    assert_eq!(mip.prepass.texels_per_pixel, 1.0);
    // By default the mip-filtered target goes up onto the reference's chain: 4096 / 16.
    scene.plan.mip_chain = None;
    let chained = plan_of(&scene);
    assert_eq!(
        [chained.textures[0].width, chained.textures[0].height],
        [256, 256]
    );
    scene.plan.mip_chain = Some(false);

    scene.plan.target = RenderTarget::Supersampled;
    let supersampled = plan_of(&scene);
    let t = &supersampled.textures[0];
    assert_eq!(
        supersampled.prepass.texels_per_pixel,
        SUPERSAMPLED_TEXELS_PER_PIXEL
    );
    for (planned, one) in [(t.width, w), (t.height, h)] {
        let want = SUPERSAMPLED_TEXELS_PER_PIXEL * one as f64;
        assert!(
            (planned as f64 - want).abs() <= SUPERSAMPLED_TEXELS_PER_PIXEL,
            "supersampled {planned} against {want} ({SUPERSAMPLED_TEXELS_PER_PIXEL} x {one})"
        );
    }
    assert_eq!(t.limited_by, None);

    // A reference between the two: the mip-filtered plan fits under it, the supersampled one
    // stops at it, and says so.
    let reference = (w + t.width) / 2;
    scene.plan.procedural_reference_size = reference;
    let capped = plan_of(&scene);
    let c = &capped.textures[0];
    assert_eq!([c.width, c.height], [reference, reference.min(t.height)]);
    assert_eq!(c.limited_by, Some(TextureLimit::Reference));
    scene.plan.target = RenderTarget::MipFiltered;
    let under = plan_of(&scene);
    assert_eq!([under.textures[0].width, under.textures[0].height], [w, h]);
    assert_eq!(under.textures[0].limited_by, None);
}

#[test]
fn a_scene_with_an_unknown_target_or_texel_count_is_refused_with_the_reason() {
    let dir = SceneDir::new();
    for (plan, says) in [
        (
            json!({ "target": "rasterized" }),
            "unknown variant `rasterized`",
        ),
        (
            json!({ "texels_per_pixel": 0.0 }),
            "texels_per_pixel must be between",
        ),
        (
            json!({ "texels_per_pixel": 40 }),
            "texels_per_pixel must be between",
        ),
    ] {
        let mut scene = quad_scene(1.5, 1.0, 40.0, json!({}), [0.0; 3]);
        scene["plan"] = plan;
        let err = load_scene(&dir.write_scene(&scene)).unwrap_err();
        assert!(format!("{err:#}").contains(says), "{err:#}");
    }
    let output = std::process::Command::new(env!("CARGO_BIN_EXE_lodplan"))
        .args(["plan", "scene.json", "--target", "rasterized"])
        .output()
        .unwrap();
    assert_eq!(output.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("mip-filtered") && stderr.contains("supersampled"),
        "{stderr}"
    );
}

/// The street at a grazing angle: a long textured ground quad seen from 1.7 units up, the
/// classic place where a filter's verdict depends on where texels fall.
fn street(dir: &SceneDir) -> Scene {
    let scene: Value = json!({
        "render": { "width": 160, "height": 90 },
        "cameras": [{ "eye": [0, 1.7, 9], "target": [0, 1.2, -10], "fov_y_deg": 50 }],
        "textures": [{ "name": "cobbles", "usage": "diffuse",
                       "procedural": { "generator": "worley", "params": { "cells": 32, "seed": 1 } } }],
        "materials": [{ "name": "street", "textures": { "diffuse": "cobbles" },
                        "uv_transform": { "scale": [2, 10] } }],
        "objects": [{ "name": "street", "material": "street", "mesh": { "path": "quad.obj" },
                      "transform": { "translate": [0, 0, -20], "rotate_deg": [-90, 0, 0],
                                     "scale": [8, 60, 1] } }],
        "plan": { "procedural_reference_size": 512, "target": "supersampled" }
    });
    load_scene(&dir.write_scene(&scene)).unwrap()
}

/// The scene with its camera turned right by `pixels` of a pixel.
fn turned(scene: &Scene, pixels: f32) -> Scene {
    let mut s = scene.clone();
    let camera = &mut s.cameras[0];
    let forward = camera.target - camera.eye;
    let right = forward.normalize().cross(Vec3::Y).normalize();
    let per_pixel = 2.0 * (camera.fov_y_deg.to_radians() * 0.5).tan() / s.render.height as f32;
    camera.target += right * (pixels * per_pixel * forward.length());
    s
}

#[test]
fn the_supersampled_referee_is_shift_invariant_and_does_not_favour_the_references_mip_chain() {
    let dir = SceneDir::new();
    let scene = street(&dir);
    let r = scene.plan.procedural_reference_size;
    let reference = [r, r];
    // Two candidates of nearly the same memory: the reference halved (its own mip level 1,
    // which a mip filter reproduces exactly wherever it reads level 1 or coarser) and a size
    // off that chain with 12 % fewer texels.
    let halved = reference.map(|r| r / 2);
    let off_chain = reference.map(|r| r * 15 / 32);
    let mut cache = TextureCache::default();
    let mut set = |size: [u32; 2]| {
        let out = dir.path(&format!("{}x{}", size[0], size[1]));
        bake_texture_set(&scene, &[size], &out, &mut cache, &|| {})
            .unwrap()
            .1
    };
    let (truth, on, off) = (set(reference), set(halved), set(off_chain));
    // Per referee and camera shift (fractions of a pixel), the two candidates' MSE.
    let verdicts = |sampling: Sampling| -> Vec<(f32, f64, f64)> {
        [0.0, 0.25, 0.5, 0.75]
            .map(|shift| {
                let s = turned(&scene, shift);
                let geometry = lodplan::trace::SceneGeometry::build(&s, &[]).unwrap();
                let render = |t: &[lodplan::eval::MipTexture]| {
                    Renderer::new(&s, &geometry, t).render(&s.cameras[0], s.render, sampling)
                };
                let truth = render(&truth);
                (shift, mse(&truth, &render(&on)), mse(&truth, &render(&off)))
            })
            .to_vec()
    };
    let supersampled = verdicts(Sampling {
        rays: 4,
        mips: false,
    });
    let on_wins = supersampled[0].1 < supersampled[0].2;
    for &(shift, a, b) in &supersampled {
        assert_eq!(a < b, on_wins, "shift {shift}: {supersampled:?}");
        // Nearly the same memory, nearly the same error, wherever the texels fall.
        assert!(
            (0.67..1.5).contains(&(b / a)),
            "shift {shift}: halved {a:.4}, off the chain {b:.4} ({supersampled:?})"
        );
        for (e, e0) in [(a, supersampled[0].1), (b, supersampled[0].2)] {
            assert!(
                (e / e0 - 1.0).abs() < 0.25,
                "shift {shift}: {supersampled:?}"
            );
        }
    }
    // The mip-filtered referee (one ray, trilinear) is shift-invariant too, but it rewards the
    // reference's own chain: what made the alley's halved references look 800x better.
    let mip_filtered = verdicts(Sampling::MIP_FILTERED);
    for &(shift, a, b) in &mip_filtered {
        assert!(b > 10.0 * a, "shift {shift}: {mip_filtered:?}");
    }
}

/// The alley (grazing street and walls, nine procedural textures) at 240 x 135 against 512
/// references, planned for the supersampled family.
fn alley_for_supersampling(dir: &SceneDir) -> std::path::PathBuf {
    let fixtures = Path::new(env!("CARGO_MANIFEST_DIR")).join("terrain_fixtures");
    let text = std::fs::read_to_string(fixtures.join("alley/scene.json")).unwrap();
    let mut scene: Value = serde_json::from_str(&text).unwrap();
    scene["render"] = json!({ "width": 240, "height": 135 });
    scene["plan"]["procedural_reference_size"] = json!(512);
    scene["plan"]["target"] = json!("supersampled");
    for object in scene["objects"].as_array_mut().unwrap() {
        object["mesh"]["path"] = json!(dir.path("quad.obj"));
    }
    dir.write_scene(&scene)
}

#[test]
fn the_alley_budget_under_the_supersampled_referee_beats_both_baselines() {
    let dir = SceneDir::new();
    let scene = alley_for_supersampling(&dir);
    let need = (plan_of(&load_scene(&scene).unwrap()).textures.iter())
        .map(|t| t.bytes)
        .sum::<u64>() as f64
        / 1e6;
    let budgets = budgets_of(need, &[0.1, 0.25, 0.5, 1.0]);
    let extra = ["--pixel-errors", "1", "--referee", "supersampled"];
    assert_budget_beats_baselines(&scene, &dir.path("cmp"), &budgets, &extra, 0.9);
}

/// What the Cycles referee bakes for a uniform point: `Plan::with_content` at reference sizes
/// and a uniform level bakes the same terrain as the bake's own uniform reference at that level.
#[test]
fn a_plan_with_uniform_content_bakes_what_uniform_subdivision_bakes() {
    use lodplan::bake::{bake, BakeSettings};
    use lodplan::lod::{BakeLayout, UniformReference};
    let dir = tempfile::tempdir().unwrap();
    let demo = demo_with(dir.path(), |s| {
        s["plan"]["procedural_reference_size"] = json!(64);
    });
    let scene = load_scene(&demo).unwrap();
    let plan = plan_of(&scene);
    let references: Vec<[u32; 2]> = plan.textures.iter().map(|t| t.reference).collect();
    let uniform = plan.with_content(&scene, &references, Some(2));
    let out = dir.path().join("bake");
    std::fs::create_dir_all(&out).unwrap();
    let settings = BakeSettings {
        layout: BakeLayout {
            tile_leaves: None,
            uniform: UniformReference::Level(2),
        },
        max_memory_gb: 8.0,
        reproducible: true,
        texture_format: None,
    };
    let manifest = bake(&scene, &uniform, &out, &settings, &|| {}).unwrap();
    let terrain = &manifest.objects[0];
    let reference = terrain.uniform.as_ref().unwrap();
    assert_eq!(
        (terrain.triangles, reference.level),
        (reference.triangles, 2)
    );
    let baked: Vec<[u32; 2]> = (manifest.textures.iter())
        .map(|t| [t.width, t.height])
        .collect();
    // Each file at its reference size, the terrain's object-space map at its height map's
    // (its mesh-frame copy, the glTF's, at the reference itself).
    let as_baked: Vec<[u32; 2]> = (scene.textures.iter().zip(&references))
        .map(|(t, &r)| t.baked_size(r))
        .collect();
    assert_eq!(baked, as_baked);
    assert_eq!(manifest.gltf_texture_bytes(), uniform.totals.texture_bytes);
    // Without a level only the textures change: the plan's own regions stay.
    let textured = plan.with_content(&scene, &references, None);
    assert_eq!(textured.objects, plan.objects);
}
