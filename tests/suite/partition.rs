//! Regions chosen from the view: the quadtree refines near the camera, refining a region never
//! makes the image worse, ground that only casts a shadow is planned from that shadow, and an
//! explicit grid still plans as before.

use crate::common;

use common::*;
use lodplan::eval::{image_error, Renderer, Sampling};
use lodplan::lod::{plan_loaded, Plan, PlanRun};
use lodplan::prepass::{Backend, Source};
use lodplan::scene::{load_scene, Geometry, Scene};
use lodplan::terrain::{build_terrain_mesh, LeafRect, Partition, Regions, Terrain};
use lodplan::trace::SceneGeometry;
use serde_json::{json, Value};
use std::path::Path;

/// Rolling hills on a 64 x 64 terrain, seen from a low camera at its south edge looking north.
fn hills_scene(dir: &SceneDir) -> Value {
    write_exr(&dir.path("h.exr"), 129, |u, v| {
        (9.0 * u).sin() * (7.0 * v).cos() + 0.5 * (23.0 * u + 5.0 * v).sin()
    });
    json!({
        "render": { "width": 320, "height": 180 },
        "cameras": [{ "eye": [0, 6, 30], "target": [0, 0, 0], "fov_y_deg": 50, "far": 1e4 }],
        "materials": [{ "name": "ground" }],
        "objects": [{ "name": "terrain", "material": "ground",
                      "terrain": { "heightmap": "h.exr", "size": [64, 64], "height_scale": 3,
                                   "normal_map": false } }],
        "plan": { "subdivision": { "pixel_error": 2.0 } }
    })
}

/// The ground fixture (a real DEM, ETOPO5 around Everest) at a small render size.
fn ground_scene(dir: &SceneDir) -> Value {
    let fixture = Path::new(env!("CARGO_MANIFEST_DIR")).join("terrain_fixtures");
    let mut scene: Value =
        serde_json::from_str(&std::fs::read_to_string(fixture.join("ground/scene.json")).unwrap())
            .unwrap();
    std::fs::copy(
        fixture.join("etopo5_everest_128x96.png"),
        dir.path("everest.png"),
    )
    .unwrap();
    scene["render"] = json!({ "width": 320, "height": 180 });
    let terrain = &mut scene["objects"][0]["terrain"];
    terrain["heightmap"] = json!("everest.png");
    terrain["normal_map"] = json!(false);
    scene["plan"] = json!({ "subdivision": { "pixel_error": 2.0 } });
    scene
}

fn backend() -> Backend {
    Backend::open(lodplan::prepass::BackendChoice::Cpu)
        .unwrap()
        .backend
}

fn terrain_of(scene: &Scene) -> &Terrain {
    match &scene.objects[0].geometry {
        Geometry::Terrain(t) => t,
        Geometry::Mesh(_) => panic!("object 0 is not a terrain"),
    }
}

fn plan(scene: &Scene) -> Plan {
    plan_loaded(scene, &backend(), &PlanRun::default()).unwrap()
}

/// The scene with the terrain's regions given.
fn with_partition(scene: &Scene, partition: Partition) -> Scene {
    let mut s = scene.clone();
    if let Geometry::Terrain(t) = &mut s.objects[0].geometry {
        t.regions = Regions::Given(partition);
    }
    s
}

/// The terrain rendered (evaluation renderer, vertex normals) cut by `partition` at `levels`.
fn render(scene: &Scene, partition: &Partition, levels: &[u32]) -> image::RgbImage {
    let terrain = terrain_of(scene);
    let mesh =
        build_terrain_mesh(terrain, partition, levels, scene.plan.subdivision.scheme).unwrap();
    let geometry = SceneGeometry::build(scene, &[Some(&mesh)]).unwrap();
    Renderer::new(scene, &geometry, &[]).render(
        &scene.cameras[0],
        scene.render,
        Sampling::MIP_FILTERED,
    )
}

/// The rendered image error of `plan` against uniform subdivision one level finer than its
/// finest region.
fn plan_mse(scene: &Scene, plan: &Plan, reference: &image::RgbImage) -> f64 {
    let o = &plan.objects[0];
    let image = render(scene, &o.partition().unwrap(), &o.levels());
    image_error(reference, &image).unwrap().0.mse
}

fn reference(scene: &Scene, level: u32) -> image::RgbImage {
    let grid = terrain_of(scene).leaf_grid();
    let levels = vec![level; grid.regions.len()];
    render(scene, &grid, &levels)
}

/// Every region of `partition` wider than a leaf split into its quadrants.
fn refined(partition: &Partition) -> Partition {
    Partition {
        leaves: partition.leaves,
        regions: partition
            .regions
            .iter()
            .flat_map(LeafRect::quadrants)
            .collect(),
    }
}

#[test]
fn refining_regions_never_makes_the_image_worse() {
    for (name, make) in [
        ("hills", hills_scene as fn(&SceneDir) -> Value),
        ("ground", ground_scene),
    ] {
        let dir = SceneDir::new();
        let scene = load_scene(&dir.write_scene(&make(&dir))).unwrap();
        let chosen = plan(&scene);
        let top = chosen.objects[0].finest_uniform_level(scene.plan.subdivision.scheme) + 1;
        let reference = reference(&scene, top);
        let mut partition = chosen.objects[0].partition().unwrap();
        let mut mse = plan_mse(&scene, &chosen, &reference);
        // Split every region into its quadrants, plan the levels from the same prepass, and
        // again, down to single leaves.
        for step in 1..=3 {
            let finer = refined(&partition);
            assert!(finer.regions.len() > partition.regions.len());
            let refined_scene = with_partition(&scene, finer.clone());
            let p = plan(&refined_scene);
            assert_eq!(p.objects[0].partition().as_ref(), Some(&finer));
            let finer_mse = plan_mse(&refined_scene, &p, &reference);
            eprintln!(
                "{name}: {} regions, MSE {mse:.4}; refined {step}x: {} regions, MSE {finer_mse:.4}",
                partition.regions.len(),
                finer.regions.len()
            );
            assert!(
                finer_mse <= mse * (1.0 + 1e-9),
                "{name}: refining {} regions into {} raised the image error from {mse} to {finer_mse}",
                partition.regions.len(),
                finer.regions.len()
            );
            (partition, mse) = (finer, finer_mse);
        }
    }
}

/// The bundled demo or the ground fixture with an explicit 8 x 6 grid, as the scene file has
/// them otherwise (render size, plan settings).
fn grid_scene(dir: &SceneDir, which: &str) -> Scene {
    let fixtures = Path::new(env!("CARGO_MANIFEST_DIR")).join("terrain_fixtures");
    let file: Value = serde_json::from_str(
        &std::fs::read_to_string(fixtures.join(which).join("scene.json")).unwrap(),
    )
    .unwrap();
    let edit = |scene: &mut Value| {
        scene["render"] = file["render"].clone();
        scene["plan"] = file.get("plan").cloned().unwrap_or(json!({}));
        let terrain = (scene["objects"].as_array_mut().unwrap().iter_mut())
            .find(|o| o.get("terrain").is_some())
            .unwrap();
        terrain["terrain"]["regions"] = json!([8, 6]);
    };
    let path = match which {
        "demo" => demo_with(dir.dir.path(), edit),
        _ => {
            let mut scene = file.clone();
            scene["objects"][0]["terrain"]["heightmap"] = fixtures
                .join("etopo5_everest_128x96.png")
                .to_str()
                .unwrap()
                .into();
            edit(&mut scene);
            dir.write_scene(&scene)
        }
    };
    load_scene(&path).unwrap()
}

#[test]
fn an_explicit_grid_plans_as_before() {
    let fixtures = Path::new(env!("CARGO_MANIFEST_DIR")).join("terrain_fixtures");
    let before: Value = serde_json::from_str(
        &std::fs::read_to_string(fixtures.join("grid_8x6_plans.json")).unwrap(),
    )
    .unwrap();
    for which in ["ground", "demo"] {
        let dir = SceneDir::new();
        let scene = grid_scene(&dir, which);
        let p = plan(&scene);
        let o = p.objects.iter().find(|o| o.leaves.is_some()).unwrap();
        assert_eq!(o.leaves, Some([8, 6]));
        let before = before[which].as_array().unwrap();
        assert_eq!(o.regions.len(), before.len());
        for (r, b) in o.regions.iter().zip(before) {
            let b = b.as_array().unwrap();
            // New here: covered ground, shadow casters and outlines only ever add footprints
            // and detail.
            assert!(
                r.pixels >= b[1].as_u64().unwrap(),
                "{which}: {r:?} against {b:?}"
            );
            if matches!(
                r.source,
                Source::Hidden | Source::Shadow | Source::Silhouette
            ) {
                assert!(
                    r.level >= b[0].as_u64().unwrap() as u32,
                    "{which}, region {}: {r:?} against {b:?}",
                    r.index
                );
                continue;
            }
            let now = json!([r.level, r.source, r.edge_level, r.error_level]);
            let was = json!([b[0], b[3], b[4], b[5]]);
            assert_eq!(now, was, "{which}, region {}", r.index);
            // serde_json parses floats to within an ulp; the value itself is recomputed alike.
            let sigma = (r.world_per_pixel, b[2].as_f64());
            match sigma {
                (Some(x), Some(y)) => assert!((x - y).abs() <= 1e-12 * y, "{which}: {sigma:?}"),
                (None, None) => {}
                _ => panic!("{which}, region {}: {sigma:?}", r.index),
            }
        }
        assert!(o.regions.iter().all(|r| r.leaves.size() == [1, 1]));
    }
}

#[test]
fn the_quadtree_refines_near_the_camera_and_not_far_away() {
    let dir = SceneDir::new();
    let mut s = hills_scene(&dir);
    // Outlines held as the rest: the far hills against the sky are refined for their outline
    // (test `the_skyline_is_held_to_the_silhouette_error`), and this is about distance.
    s["plan"]["subdivision"]["silhouette_error"] = json!(1.0);
    let scene = load_scene(&dir.write_scene(&s)).unwrap();
    let p = plan(&scene);
    let o = &p.objects[0];
    o.partition().unwrap().validate().unwrap();
    // The camera stands at v = 0.97 looking towards v = 0; mean region width, in leaves, of
    // the seen regions near it and far from it.
    let mean_side = |near: bool| {
        let sides: Vec<f64> = (o.regions.iter())
            .filter(|r| r.pixels > 0)
            .filter(|r| {
                let v = 0.5 * (r.uv_rect[1] + r.uv_rect[3]);
                if near {
                    v > 0.7
                } else {
                    v < 0.3
                }
            })
            .map(|r| r.leaves.size()[0] as f64)
            .collect();
        assert!(
            !sides.is_empty(),
            "seen regions {}",
            if near { "near" } else { "far" }
        );
        sides.iter().sum::<f64>() / sides.len() as f64
    };
    let (near, far) = (mean_side(true), mean_side(false));
    assert!(
        1.5 * near <= far,
        "regions near the camera ({near:.2} leaves wide) are smaller than far ones ({far:.2})"
    );
    assert!(
        o.regions.iter().any(|r| r.leaves.size()[0] == 1),
        "the nearest ground gets single-leaf regions"
    );
}

#[test]
fn ground_that_shadows_a_seen_valley_is_planned_from_the_shadow() {
    let dir = SceneDir::new();
    // A smooth ridge along v at u = 0.1 (x = -25.6), 10 high, and a flat valley east of it.
    write_exr(&dir.path("h.exr"), 129, |u, _| {
        (-((u - 0.1) / 0.04).powi(2)).exp()
    });
    let sun_from_west = json!({ "sun_direction": [-1.0, 0.35, 0.0] });
    let scene = |lights: Value, regions: Option<[u32; 2]>| {
        let mut terrain = json!({ "heightmap": "h.exr", "size": [64, 64], "height_scale": 10,
                                  "normal_map": false });
        if let Some(r) = regions {
            terrain["regions"] = json!(r);
        }
        let s = json!({
            "render": { "width": 320, "height": 320 },
            // Straight down over x = -8: the valley floor from x = -19 to 3, not the ridge.
            "cameras": [{ "eye": [-8, 40, 0], "target": [-8, 0, 0], "up": [0, 0, -1], "fov_y_deg": 30 }],
            "materials": [{ "name": "ground" }],
            "objects": [{ "name": "terrain", "material": "ground", "terrain": terrain }],
            "lights": lights
        });
        plan(&load_scene(&dir.write_scene(&s)).unwrap())
    };
    for regions in [Some([8, 8]), None] {
        let lit = scene(sun_from_west.clone(), regions);
        let ridge: Vec<_> = (lit.objects[0].regions.iter())
            .filter(|r| r.uv_rect[0] <= 0.1 && r.uv_rect[2] > 0.1)
            .collect();
        assert!(!ridge.is_empty());
        let shadowed: Vec<_> = ridge
            .iter()
            .filter(|r| r.source == Source::Shadow)
            .collect();
        assert!(
            !shadowed.is_empty() && shadowed.iter().all(|r| r.level > 0),
            "{regions:?}: the ridge's regions are planned from its shadow: {ridge:#?}"
        );
        // Without a sun nothing casts a shadow: the ridge is unseen and stays at min_level.
        let dark = scene(json!({ "sun": [0, 0, 0] }), regions);
        for r in dark.objects[0].regions.iter() {
            if r.uv_rect[0] <= 0.1 && r.uv_rect[2] > 0.1 {
                assert_eq!(
                    (r.source, r.level),
                    (Source::Unseen, 0),
                    "{regions:?}: {r:?}"
                );
            }
        }
    }
}

#[test]
fn the_skyline_is_held_to_the_silhouette_error() {
    let dir = SceneDir::new();
    // A smooth ridge along v at u = 0.6, 10 high, seen from the low west against the sky.
    write_exr(&dir.path("h.exr"), 129, |u, _| {
        (-((u - 0.6) / 0.1).powi(2)).exp()
    });
    let scene = |silhouette_error: f32| {
        let s = json!({
            "render": { "width": 320, "height": 180 },
            "cameras": [{ "eye": [-40, 3, 0], "target": [0, 5, 0], "fov_y_deg": 40 }],
            "materials": [{ "name": "ground" }],
            "objects": [{ "name": "terrain", "material": "ground",
                          "terrain": { "heightmap": "h.exr", "size": [64, 64], "height_scale": 10,
                                       "regions": [8, 8], "normal_map": false } }],
            "plan": { "subdivision": { "silhouette_error": silhouette_error } }
        });
        plan(&load_scene(&dir.write_scene(&s)).unwrap())
    };
    let (plain, held) = (scene(1.0), scene(0.5));
    let pairs: Vec<_> = (plain.objects[0].regions.iter())
        .zip(&held.objects[0].regions)
        .collect();
    assert!(plain.objects[0]
        .regions
        .iter()
        .all(|r| r.source != Source::Silhouette));
    let mut outlined = 0;
    for (a, b) in pairs {
        let (Some(wa), Some(wb)) = (a.world_per_pixel, b.world_per_pixel) else {
            assert_eq!(a.world_per_pixel, b.world_per_pixel, "{a:?} {b:?}");
            continue;
        };
        // An outline pixel asks for half its own width: never more than the region's finest
        // pixel asked before, never less than half of it.
        assert!(wb <= wa && wb >= 0.5 * wa * (1.0 - 1e-6), "{a:?} {b:?}");
        assert!(b.level >= a.level, "{a:?} {b:?}");
        if b.source == Source::Silhouette {
            outlined += 1;
            // The crest: the regions across u = 0.6.
            assert!(b.uv_rect[2] > 0.4, "{b:?}");
        }
    }
    assert!(
        outlined >= 4,
        "the crest's regions along v are outlined: {outlined}"
    );
}

#[test]
fn several_views_plan_each_region_at_the_largest_of_their_levels() {
    let dir = SceneDir::new();
    let mut s = hills_scene(&dir);
    s["cameras"] = json!([
        { "eye": [0, 6, 30], "target": [0, 0, 0], "fov_y_deg": 50, "far": 1e4 },
        { "eye": [-28, 3, -28], "target": [0, 0, -10], "fov_y_deg": 40, "far": 1e4 }
    ]);
    let scene = load_scene(&dir.write_scene(&s)).unwrap();
    let run = PlanRun {
        per_view: true,
        ..PlanRun::reproducible()
    };
    let p = plan_loaded(&scene, &backend(), &run).unwrap();
    let views = p.views.as_ref().unwrap();
    let o = &p.objects[0];
    // Each view's levels are on the merged plan's regions, and the plan is their maximum.
    let mut differ = 0;
    for (r, region) in o.regions.iter().enumerate() {
        let [a, b] = [0, 1].map(|v| views[v].objects[0].levels[r]);
        assert_eq!(region.level, a.max(b), "region {r}");
        differ += usize::from(a != b);
    }
    assert!(differ > 10, "the two views ask for different regions");
}

/// `max_level` caps ground too close for any mesh, not regions made too large: under a low cap
/// the quadtree splits a node whose own level the cap would bound (merged, the whole ground fit
/// one capped region at level 5), so a region is capped only where a single leaf is.
#[test]
fn the_quadtree_never_merges_into_a_capped_region() {
    let dir = SceneDir::new();
    for (name, mut value) in [("hills", hills_scene(&dir)), ("ground", ground_scene(&dir))] {
        value["plan"]["subdivision"]["max_level"] = json!(3);
        let scene = load_scene(&dir.write_scene(&value)).unwrap();
        let planned = plan(&scene);
        let regions = &planned.objects[0].regions;
        assert!(regions.len() > 4, "{name}: {} regions", regions.len());
        for r in regions {
            if r.limited_by == Some(lodplan::lod::LevelLimit::MaxLevel) {
                assert_eq!(
                    r.leaves.size(),
                    [1, 1],
                    "{name}: capped region {:?}",
                    r.leaves
                );
            }
        }
    }
}
