//! Terrain: crack-free planned meshes, level selection against analytic cases, bake outputs.

use crate::common;

use common::*;
use glam::{Vec2, Vec3};
use lodplan::bake::Manifest;
use lodplan::lod::{plan_loaded, PlanRun};
use lodplan::lod::{Plan, Visibility};
use lodplan::mesh::EdgeTable;
use lodplan::prepass::Backend;
use lodplan::scene::{load_scene, Geometry, Scene};
use lodplan::subdiv::Scheme;
use lodplan::terrain::{
    build_flat, build_terrain_mesh, displace, rtin_grid, tiles, LeafRect, Meshing, Partition,
    Refinement, Terrain, TerrainMesh,
};
use serde_json::{json, Value};

/// A terrain of side `size` centred on the origin, seen by `camera`.
fn terrain_scene(size: f32, regions: [u32; 2], camera: Value) -> Value {
    json!({
        "render": { "width": 800, "height": 600 },
        "raster": { "width": 400, "height": 300 },
        "cameras": [camera],
        "materials": [{ "name": "ground" }],
        "objects": [{ "name": "terrain", "material": "ground",
                      "terrain": { "heightmap": "h.exr", "size": [size, size], "height_scale": 1,
                                   "regions": regions } }]
    })
}

fn load_terrain(dir: &SceneDir, scene: &Value) -> (Scene, Terrain) {
    let scene = load_scene(&dir.write_scene(scene)).unwrap();
    let Geometry::Terrain(t) = &scene.objects[0].geometry else {
        panic!("not a terrain")
    };
    let t = t.clone();
    (scene, t)
}

/// The wavy test terrain in `dir`: a 65^2 EXR height map of sin 7u + cos 5v, 64 units across,
/// seen from above, cut into `regions`.
fn wavy_terrain(dir: &SceneDir, regions: [u32; 2]) -> Terrain {
    write_exr(&dir.path("h.exr"), 65, |u, v| {
        (7.0 * u).sin() + (5.0 * v).cos()
    });
    load_terrain(dir, &terrain_scene(64.0, regions, top_down(50.0))).1
}

fn top_down(height: f32) -> Value {
    json!({ "eye": [0, height, 0], "target": [0, 0, 0], "up": [0, 0, -1], "fov_y_deg": 40, "far": 1e5 })
}

/// Asserts the welded terrain is one manifold, consistently wound sheet whose only boundary is
/// the terrain's border, covering the (u, v) square exactly once.
fn assert_watertight(mesh: &TerrainMesh, what: &str) {
    let uvs = mesh.mesh.uvs.as_ref().unwrap();
    let edges = EdgeTable::new(&mesh.mesh.triangles).unwrap_or_else(|e| panic!("{what}: {e}"));
    for (e, ends) in edges.ends.iter().enumerate() {
        if edges.is_boundary(e as u32) {
            let [a, b] = ends.map(|v| uvs[v as usize]);
            let on_border = (a.x == 0.0 && b.x == 0.0)
                || (a.x == 1.0 && b.x == 1.0)
                || (a.y == 0.0 && b.y == 0.0)
                || (a.y == 1.0 && b.y == 1.0);
            assert!(
                on_border,
                "{what}: boundary edge {a} - {b} inside the terrain (a crack)"
            );
        }
    }
    let mut area = 0.0f64;
    for t in &mesh.mesh.triangles {
        let [a, b, c] = t.map(|v| uvs[v as usize].as_dvec2());
        let signed = 0.5 * (b - a).perp_dot(c - a);
        assert!(
            signed < 0.0,
            "{what}: a triangle flipped or degenerate in (u, v)"
        );
        area -= signed;
    }
    assert!(
        (area - 1.0).abs() < 1e-9,
        "{what}: the (u, v) square is covered {area} times"
    );
}

/// Vertical rays hit the terrain at `uv` (brute force, Moller-Trumbore).
fn vertical_ray_hits(mesh: &TerrainMesh, terrain: &Terrain, uv: Vec2) -> bool {
    let ground = terrain.position(uv);
    let origin = ground + Vec3::Y * 1000.0;
    mesh.mesh.triangles.iter().any(|t| {
        let [a, b, c] = t.map(|v| mesh.mesh.positions[v as usize]);
        let (e1, e2) = (b - a, c - a);
        let p = Vec3::NEG_Y.cross(e2);
        let det = e1.dot(p);
        if det.abs() < 1e-12 {
            return false;
        }
        let s = origin - a;
        let u = s.dot(p) / det;
        let q = s.cross(e1);
        let v = Vec3::NEG_Y.dot(q) / det;
        (-1e-6..=1.0 + 1e-6).contains(&u) && v >= -1e-6 && u + v <= 1.0 + 1e-6
    })
}

/// Every scheme this build has for terrains (OpenSubdiv's only with its feature; OpenMesh's
/// moves region borders, see `openmesh_cannot_build_terrains`).
/// Every vertex is exactly the shared height function of its (u, v), and vertical rays along
/// the region borders at `lines` (of constant u and of constant v, and just beside them, at
/// `samples + 1` points each) never pass through.
fn assert_displaced_without_gaps(
    mesh: &TerrainMesh,
    terrain: &Terrain,
    lines: &[f32],
    samples: u32,
    what: &str,
) {
    let uvs = mesh.mesh.uvs.as_ref().unwrap();
    for (p, &uv) in mesh.mesh.positions.iter().zip(uvs) {
        assert_eq!(*p, terrain.position(uv), "{what}");
    }
    for k in 0..=samples {
        let s = k as f32 / samples as f32;
        for &line in lines {
            for offset in [-1e-4, 0.0, 1e-4] {
                for uv in [Vec2::new(line + offset, s), Vec2::new(s, line + offset)] {
                    let uv = uv.clamp(Vec2::ZERO, Vec2::ONE);
                    assert!(
                        vertical_ray_hits(mesh, terrain, uv),
                        "{what}: a ray at {uv} passes through"
                    );
                }
            }
        }
    }
}

fn schemes() -> Vec<Scheme> {
    [Scheme::Sqrt3, Scheme::Loop, Scheme::CatmullClark]
        .into_iter()
        .filter(|s| s.is_built())
        .collect()
}

#[test]
fn neighbouring_regions_at_different_levels_are_watertight() {
    let dir = SceneDir::new();
    let terrain = wavy_terrain(&dir, [3, 3]);
    // Checkerboards with neighbours 1, 2 and 4 levels apart, and a mixed layout.
    let layouts: [(&str, [u32; 9]); 5] = [
        ("1 apart", [1, 2, 1, 2, 1, 2, 1, 2, 1]),
        ("2 apart", [0, 2, 0, 2, 0, 2, 0, 2, 0]),
        ("4 apart", [1, 5, 1, 5, 1, 5, 1, 5, 1]),
        ("4 apart, even", [0, 4, 0, 4, 0, 4, 0, 4, 0]),
        ("mixed", [0, 1, 2, 3, 4, 5, 6, 3, 0]),
    ];
    for (scheme, (what, levels)) in schemes().into_iter().flat_map(|s| layouts.map(|l| (s, l))) {
        let what = &format!("{}, {what}", scheme.name());
        let mesh = build_terrain_mesh(&terrain, &terrain.leaf_grid(), &levels, scheme).unwrap();
        assert_watertight(&mesh, what);
        assert_displaced_without_gaps(&mesh, &terrain, &[1.0 / 3.0, 2.0 / 3.0], 60, what);
    }
}

/// A 4x4 leaf grid cut into regions of two sizes: a 2x2 region beside four single leaves, above
/// two more, one 2x2 and a strip of singles: borders where one side meets two smaller
/// neighbours, and T-junction corners.
fn mixed_partition() -> Partition {
    let rect = |x0, z0, x1, z1| LeafRect { x0, z0, x1, z1 };
    let partition = Partition {
        leaves: [4, 4],
        regions: vec![
            rect(0, 0, 2, 2),
            rect(2, 0, 3, 1),
            rect(3, 0, 4, 1),
            rect(2, 1, 3, 2),
            rect(3, 1, 4, 2),
            rect(0, 2, 1, 3),
            rect(1, 2, 2, 3),
            rect(0, 3, 1, 4),
            rect(1, 3, 2, 4),
            rect(2, 2, 4, 4),
        ],
    };
    partition.validate().unwrap();
    partition
}

#[test]
fn regions_of_different_sizes_and_levels_are_watertight() {
    let dir = SceneDir::new();
    let mut terrain = wavy_terrain(&dir, [4, 4]);
    terrain.cells_per_region = [2, 2];
    let partition = mixed_partition();
    let layouts: [(&str, [u32; 10]); 4] = [
        ("all level 0", [0; 10]),
        ("big coarse, small fine", [0, 3, 4, 5, 3, 2, 4, 1, 3, 1]),
        ("big fine, small coarse", [5, 0, 1, 0, 2, 0, 1, 0, 0, 4]),
        ("odd and even", [3, 2, 1, 4, 0, 5, 2, 3, 1, 2]),
    ];
    for (scheme, (what, levels)) in schemes().into_iter().flat_map(|s| layouts.map(|l| (s, l))) {
        let what = &format!("{}, {what}", scheme.name());
        let mesh = build_terrain_mesh(&terrain, &partition, &levels, scheme).unwrap();
        assert_watertight(&mesh, what);
        assert_displaced_without_gaps(&mesh, &terrain, &[0.25, 0.5, 0.75], 80, what);
        let levels = levels.to_vec();
        let meshing = Meshing::Levels { scheme, levels };
        for side in [1, 2] {
            assert_tiles_are_the_whole(&terrain, &partition, &meshing, &mesh, side, what);
        }
    }
}

/// The RTIN and the greedy TIN meshers over the same mixed partition with each region's own
/// tolerance (none, fine and coarse side by side): one watertight sheet, without gaps once
/// displaced, whose tiles are the whole mesh; finer tolerances add triangles, a region held
/// tighter gets more of them than one held to nothing, and with no tolerance anywhere the
/// terrain is two triangles.
#[test]
fn rtin_and_tin_meshes_with_a_tolerance_per_region_are_watertight_and_tile_as_the_whole() {
    let dir = SceneDir::new();
    let terrain = wavy_terrain(&dir, [4, 4]);
    let partition = mixed_partition();
    let grid = rtin_grid(&terrain);
    assert_eq!(grid, 256, "four grid steps per texel of the 65^2 map");
    // The TIN's grid: the waves are separable, so every bilinear texel is a plane and one grid
    // step per texel follows the surface whatever the tolerance.
    for finest in [f64::INFINITY, 0.1, 1e-4] {
        assert_eq!(lodplan::terrain::tin_grid(&terrain, finest), [65, 65]);
    }
    let rtin = |tolerances| Meshing::Rtin { grid, tolerances };
    let tin = |tolerances| Meshing::Tin { tolerances };
    for (name, mesher) in [
        ("rtin", &rtin as &dyn Fn(Vec<f64>) -> Meshing),
        ("tin", &tin),
    ] {
        tolerances_per_region(&terrain, &partition, name, mesher);
    }
}

fn tolerances_per_region(
    terrain: &Terrain,
    partition: &Partition,
    name: &str,
    mesher: &dyn Fn(Vec<f64>) -> Meshing,
) {
    let none = f64::INFINITY;
    let layouts: [(&str, [f64; 10]); 4] = [
        ("no tolerance", [none; 10]),
        ("coarse", [0.1; 10]),
        ("fine", [0.01; 10]),
        (
            "mixed",
            [none, 0.001, 0.1, 0.01, none, 0.003, 0.1, none, 0.02, 0.005],
        ),
    ];
    let mut counts = Vec::new();
    for (what, tolerances) in layouts {
        let meshing = mesher(tolerances.to_vec());
        let what = &format!("{name}, {what}");
        let mesh = meshing.build(terrain, partition).unwrap();
        assert_watertight(&mesh, what);
        assert_displaced_without_gaps(&mesh, terrain, &[0.25, 0.5, 0.75], 80, what);
        for side in [1, 2] {
            assert_tiles_are_the_whole(terrain, partition, &meshing, &mesh, side, what);
        }
        let in_region = |r: u32| mesh.triangle_region.iter().filter(|&&t| t == r).count();
        counts.push((mesh.mesh.triangles.len(), in_region(1), in_region(4)));
    }
    assert_eq!(counts[0].0, 2, "{counts:?}");
    assert!(counts[1].0 < counts[2].0, "{counts:?}");
    let (_, tight, loose) = counts[3];
    assert!(tight > 4 * loose.max(1), "{counts:?}");
}

/// Every tile of `side` leaves, built alone, holds exactly the whole mesh's triangles of its
/// regions, in the same order, with bit-identical vertices.
fn assert_tiles_are_the_whole(
    terrain: &Terrain,
    partition: &Partition,
    meshing: &Meshing,
    whole: &TerrainMesh,
    side: u32,
    what: &str,
) {
    let corners = |m: &TerrainMesh, t: &[u32; 3]| {
        t.map(|v| {
            let (p, n) = (m.mesh.positions[v as usize], m.normals[v as usize]);
            [p.to_array(), n.to_array()].map(|a| a.map(f32::to_bits))
        })
    };
    let mut triangles = 0;
    for tile in tiles(partition, Some(side)) {
        let built = meshing
            .build_tile(terrain, partition, &tile.regions)
            .unwrap();
        let own = |r: &u32| tile.regions.contains(r);
        let expected: Vec<_> = (whole.mesh.triangles.iter().zip(&whole.triangle_region))
            .filter(|(_, r)| own(r))
            .map(|(t, &r)| (corners(whole, t), r))
            .collect();
        let got: Vec<_> = (built.mesh.triangles.iter().zip(&built.triangle_region))
            .map(|(t, &r)| (corners(&built, t), r))
            .collect();
        assert!(
            got == expected,
            "{what}: tile {:?} of side {side} differs from the whole mesh",
            tile.cell
        );
        let used: std::collections::HashSet<u32> =
            built.mesh.triangles.iter().flatten().copied().collect();
        assert_eq!(
            used.len(),
            built.mesh.positions.len(),
            "{what}: unused vertices"
        );
        triangles += got.len();
    }
    assert_eq!(
        triangles,
        whole.mesh.triangles.len(),
        "{what}: tiles miss triangles"
    );
}

/// The lattice (what the bake uses for sqrt(3)) is the topological steps' mesh byte for byte:
/// the same vertices in the same order with the same (u, v), positions and normals, the same
/// triangles in the same order, the same regions; over regions of several sizes and aspect,
/// base grids of 1 to 3 cells, levels 0 to 7 side by side.
#[test]
fn the_lattice_is_the_topological_steps_mesh() {
    let dir = SceneDir::new();
    let mut terrain = wavy_terrain(&dir, [4, 2]);
    let rect = |x0, z0, x1, z1| LeafRect { x0, z0, x1, z1 };
    let partition = Partition {
        leaves: [4, 2],
        regions: vec![
            rect(0, 0, 2, 2),
            rect(2, 0, 3, 1),
            rect(3, 0, 4, 1),
            rect(2, 1, 4, 2),
        ],
    };
    partition.validate().unwrap();
    let layouts: [[u32; 4]; 5] = [
        [0; 4],
        [1, 2, 3, 4],
        [7, 0, 6, 1],
        [2, 5, 4, 3],
        [6, 6, 7, 7],
    ];
    for cells in [[1, 1], [2, 3], [3, 2]] {
        terrain.cells_per_region = cells;
        for levels in layouts {
            let what = format!("cells {cells:?}, levels {levels:?}");
            let build = |refinement| {
                let flat = build_flat(&terrain, &partition, &levels, Scheme::Sqrt3, refinement);
                displace(&terrain, flat.unwrap())
            };
            let (lattice, steps) = (build(Refinement::Lattice), build(Refinement::Steps));
            assert_same(
                &lattice.mesh.triangles,
                &steps.mesh.triangles,
                "triangles",
                &what,
            );
            assert_same(
                &lattice.triangle_region,
                &steps.triangle_region,
                "regions",
                &what,
            );
            let bits = |m: &TerrainMesh| {
                let uvs = m
                    .mesh
                    .uvs
                    .as_ref()
                    .unwrap()
                    .iter()
                    .flat_map(|p| p.to_array());
                (m.mesh.positions.iter().chain(&m.normals))
                    .flat_map(|p| p.to_array())
                    .chain(uvs)
                    .map(f32::to_bits)
                    .collect::<Vec<u32>>()
            };
            assert_same(&bits(&lattice), &bits(&steps), "vertex bits", &what);
            assert_watertight(&lattice, &what);
        }
    }
}

/// Asserts two lists are equal, naming the first element where they differ (the lists are
/// too long to print whole).
fn assert_same<T: PartialEq + std::fmt::Debug>(a: &[T], b: &[T], name: &str, what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: {name} count");
    if let Some(i) = (0..a.len()).find(|&i| a[i] != b[i]) {
        panic!(
            "{what}: {name} differ first at {i}: {:?} against {:?}",
            a[i], b[i]
        );
    }
}

#[test]
fn openmesh_cannot_build_terrains() {
    let dir = SceneDir::new();
    write_exr(&dir.path("h.exr"), 65, |u, _| u);
    let (_, terrain) = load_terrain(&dir, &terrain_scene(64.0, [2, 1], top_down(50.0)));
    let err = build_terrain_mesh(
        &terrain,
        &terrain.leaf_grid(),
        &[1, 1],
        Scheme::Sqrt3Openmesh,
    )
    .unwrap_err();
    assert!(format!("{err}").contains("use sqrt3"), "{err}");
}

#[test]
fn regions_are_subdivided_to_their_own_level() {
    let dir = SceneDir::new();
    write_exr(&dir.path("h.exr"), 65, |u, _| u);
    let (_, terrain) = load_terrain(&dir, &terrain_scene(64.0, [2, 1], top_down(50.0)));
    let uniform =
        build_terrain_mesh(&terrain, &terrain.leaf_grid(), &[3, 3], Scheme::Sqrt3).unwrap();
    assert_eq!(
        uniform.mesh.triangles.len(),
        2 * 2 * 27,
        "two cells of two triangles, 3^3 each"
    );
    let mixed = build_terrain_mesh(&terrain, &terrain.leaf_grid(), &[1, 3], Scheme::Sqrt3).unwrap();
    let coarse = mixed.triangle_region.iter().filter(|&&r| r == 0).count();
    // Level 1 has 2 * 3 triangles; its border triangle next to level 3 becomes a fan of 3
    // (level 3 trisects the shared edge once more than level 1 does).
    assert_eq!(coarse, 6 + 2);
    assert_watertight(&mixed, "levels 1 and 3");
}

fn plan_terrain(dir: &SceneDir, scene: &Value) -> (Plan, Terrain) {
    let (scene, terrain) = load_terrain(dir, scene);
    (
        plan_loaded(&scene, &Backend::Cpu, &PlanRun::reproducible()).unwrap(),
        terrain,
    )
}

/// `ceil(log_sqrt3(ratio))`, the number of sqrt(3) steps that shrink a length by `ratio`.
fn sqrt3_steps(ratio: f64) -> u32 {
    (ratio.ln() / 3f64.sqrt().ln()).ceil().max(0.0) as u32
}

#[test]
fn flat_terrain_seen_from_above_gets_the_analytic_levels() {
    // Seen straight down, a plane at distance d projects uniformly: every pixel spans
    // 2 d tan(fov / 2) / H_render world units. Size 64, 4x4 regions: base cells of 16 x 16,
    // diagonal 16 sqrt(2). A 513-texel map keeps the texel cap (spacing 0.125: at most 8
    // levels) out of the way at these heights.
    let dir = SceneDir::new();
    write_exr(&dir.path("h.exr"), 513, |_, _| 0.0);
    for height in [400.0f32, 900.0] {
        let mut scene = terrain_scene(64.0, [4, 4], top_down(height));
        for (metric, pixel_error, scheme) in [
            ("edge", 1.0, "sqrt3"),
            ("edge", 3.0, "sqrt3"),
            ("error", 1.0, "sqrt3"),
            // Loop and Catmull-Clark halve edges: levels count halvings.
            ("edge", 1.0, "loop"),
            ("edge", 3.0, "catmull-clark"),
        ] {
            // Outlines held as the rest: the plane's edge against the background would halve
            // the footprint there, and the analytic one is what is checked.
            scene["plan"] = json!({ "subdivision":
                { "metric": metric, "pixel_error": pixel_error, "scheme": scheme,
                  "silhouette_error": 1.0 } });
            let (plan, _) = plan_terrain(&dir, &scene);
            let wpp = 2.0 * height as f64 * 20f64.to_radians().tan() / 600.0;
            let ratio = 16.0 * 2f64.sqrt() / (pixel_error * wpp);
            let want = match (metric, scheme) {
                ("edge", "sqrt3") => sqrt3_steps(ratio),
                ("edge", _) => ratio.log2().ceil() as u32,
                _ => 0, // flat: a linear interpolant is exact
            };
            let regions = &plan.objects[0].regions;
            let seen: Vec<_> = regions
                .iter()
                .filter(|r| r.status == Visibility::Seen)
                .collect();
            assert!(!seen.is_empty());
            for r in seen {
                assert_close(r.world_per_pixel.unwrap(), wpp, 1e-3, "footprint");
                assert_eq!(
                    r.level, want,
                    "{metric} ({scheme}) at height {height}, pixel error {pixel_error}, region {}",
                    r.index
                );
            }
        }
    }
}

#[test]
fn error_metric_follows_the_curvature() {
    // A parabolic valley h = c (x / size)^2 has second derivative K = 2c / size^2 everywhere:
    // the error metric asks for the smallest L with K e0^2 / (8 * 3^L) <= wpp.
    let dir = SceneDir::new();
    let c = 40.0f32;
    write_exr(&dir.path("h.exr"), 513, |u, _| c * (u - 0.5) * (u - 0.5));
    let height = 120.0f32;
    let mut scene = terrain_scene(64.0, [4, 4], top_down(height));
    scene["plan"] = json!({ "subdivision": { "metric": "error" } });
    let (plan, _) = plan_terrain(&dir, &scene);
    let k = 2.0 * c as f64 / (64.0 * 64.0);
    let diagonal = 16.0 * 2f64.sqrt();
    for r in &plan.objects[0].regions {
        let wpp = r.world_per_pixel.unwrap();
        let want = sqrt3_steps((k * diagonal * diagonal / (8.0 * wpp)).sqrt());
        assert!(want >= 2, "the case should need some levels");
        assert_eq!(r.level, want, "region {}", r.index);
        assert!(
            r.edge_level > r.level,
            "the edge metric asks more on a smooth valley"
        );
    }
}

#[test]
fn unseen_regions_get_min_level_and_grazing_views_no_more_than_needed() {
    let dir = SceneDir::new();
    write_exr(&dir.path("h.exr"), 513, |_, _| 0.0);
    // Looking along -z from z = 10 at low height: the row of regions at z in [16, 32] lies
    // behind the camera.
    let camera = json!({ "eye": [0, 2, 10], "target": [0, 1.5, 0], "fov_y_deg": 40, "far": 1e5 });
    let mut scene = terrain_scene(64.0, [4, 4], camera);
    // Outlines held as the rest: the far edge against the sky would halve its footprint, and
    // this is about what the projection asks.
    scene["plan"] = json!({ "subdivision": { "min_level": 1, "silhouette_error": 1.0 } });
    let (plan, _) = plan_terrain(&dir, &scene);
    let regions = &plan.objects[0].regions;
    for r in regions {
        let lo_v = r.uv_rect[1];
        if (lo_v - 0.5) * 64.0 >= 16.0 {
            assert_eq!(
                r.status,
                Visibility::Unseen,
                "region {} lies behind the camera",
                r.index
            );
            assert_eq!(r.level, 1, "unseen regions get min_level");
        }
    }
    // The four behind, and the four side regions of the two middle rows, outside the frustum.
    assert_eq!(
        regions
            .iter()
            .filter(|r| r.status == Visibility::Unseen)
            .count(),
        8
    );
    // A region seen at a grazing angle gets what its projected footprint needs and no more.
    // The projection's Jacobian has largest singular value f / (Z cos a) at view depth Z and
    // angle a off the optical axis (f the focal length in rendered pixels), so no direction on
    // the surface spans more pixels per world unit than that: the worst pixel's world footprint
    // is at least Z_min cos(a_max) / f, and the level at most what that footprint asks.
    let far = regions.iter().find(|r| r.index == 1).unwrap(); // x in [-16, 0], z in [-32, -16]
    assert_eq!(far.status, Visibility::Seen);
    let eye = Vec3::new(0.0, 2.0, 10.0);
    let axis = (Vec3::new(0.0, 1.5, 0.0) - eye).normalize();
    let depth = |p: Vec3| ((p - eye).dot(axis)) as f64;
    let z_min = depth(Vec3::new(0.0, 0.0, -16.0)).min(depth(Vec3::new(-16.0, 0.0, -16.0)));
    let tan_half = 20f64.to_radians().tan();
    let cos_max = 1.0 / (1.0 + (tan_half * 5.0 / 3.0).powi(2)).sqrt(); // image corner, 4:3
    let focal = 600.0 / (2.0 * tan_half);
    let bound = z_min * cos_max / focal;
    let wpp = far.world_per_pixel.unwrap();
    assert!(
        wpp >= bound * 0.999,
        "footprint {wpp} finer than the projection allows ({bound})"
    );
    assert!(far.level <= sqrt3_steps(16.0 * 2f64.sqrt() / bound));
    // And the grazing footprint is coarser than a head-on view from the camera's own distance
    // to the region's near edge would be: foreshortening is not mistaken for detail.
    let head_on = Vec3::new(0.0, 0.0, -16.0).distance(eye) as f64 / focal;
    assert!(
        wpp < 2.0 * head_on && wpp > 0.5 * head_on,
        "{wpp} vs {head_on}"
    );
}

#[test]
fn oversized_bakes_are_refused_before_allocating() {
    let dir = SceneDir::new();
    write_exr(&dir.path("h.exr"), 65, |_, _| 0.0);
    let scene = dir.write_scene(&terrain_scene(64.0, [2, 2], top_down(50.0)));
    let out = dir.path("bake");
    let start = std::time::Instant::now();
    let output = bake_cpu(&scene, &out, &["--uniform", "25"]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success());
    assert!(
        stderr.contains("triangles") && stderr.contains("GB") && stderr.contains("--max-memory-gb"),
        "{stderr}"
    );
    assert!(start.elapsed().as_secs() < 20, "refused only after working");
    assert!(!out.exists(), "no partial output");
}

#[test]
fn region_grid_larger_than_the_height_map_is_refused() {
    let dir = SceneDir::new();
    write_exr(&dir.path("h.exr"), 9, |_, _| 0.0);
    let err =
        load_scene(&dir.write_scene(&terrain_scene(64.0, [9, 2], top_down(50.0)))).unwrap_err();
    let err = format!("{err:#}");
    assert!(
        err.contains("region grid") && err.contains("8x8") && err.contains("h.exr"),
        "{err}"
    );
}

#[test]
fn empty_base_cells_are_refused() {
    let dir = SceneDir::new();
    write_exr(&dir.path("h.exr"), 9, |_, _| 0.0);
    let mut scene = terrain_scene(64.0, [2, 2], top_down(50.0));
    scene["objects"][0]["terrain"]["cells_per_region"] = json!([0, 1]);
    let err = format!("{:#}", load_scene(&dir.write_scene(&scene)).unwrap_err());
    assert!(
        err.contains("cells_per_region") && err.contains("[0, 1]") && err.contains("scene.json"),
        "{err}"
    );
}

#[test]
fn two_cameras_give_the_region_wise_maximum() {
    let dir = SceneDir::new();
    write_exr(&dir.path("h.exr"), 513, |u, v| {
        3.0 * (9.0 * u).sin() * (7.0 * v).cos()
    });
    let near_left =
        json!({ "eye": [-20, 12, 20], "target": [-10, 0, 0], "fov_y_deg": 40, "far": 1e5 });
    let far_right =
        json!({ "eye": [30, 60, -30], "target": [10, 0, -10], "fov_y_deg": 40, "far": 1e5 });
    let levels = |cameras: Vec<Value>| {
        let mut scene = terrain_scene(64.0, [4, 4], json!(null));
        scene["cameras"] = json!(cameras);
        let (plan, _) = plan_terrain(&dir, &scene);
        plan.objects[0]
            .regions
            .iter()
            .map(|r| r.level)
            .collect::<Vec<_>>()
    };
    let a = levels(vec![near_left.clone()]);
    let b = levels(vec![far_right.clone()]);
    let both = levels(vec![near_left, far_right]);
    let max: Vec<u32> = a.iter().zip(&b).map(|(x, y)| *x.max(y)).collect();
    assert_ne!(a, b, "the two views should disagree somewhere");
    assert_eq!(both, max);
}

/// World unit normal of the height field `h(u, v)` with gradient `(h_u, h_v)` on a terrain of
/// side `size` and height scale 1: `normalize(-dh/dx, 1, -dh/dz)`.
fn field_normal(h_u: f32, h_v: f32, size: f32) -> Vec3 {
    Vec3::new(-h_u / size, 1.0, -h_v / size).normalize()
}

#[test]
fn vertex_normals_are_the_height_fields_at_every_level() {
    // A tilted plane and a paraboloid, under both samplings: every vertex's normal is the
    // analytic one (the paraboloid's within one-sided differences near the border, excluded),
    // at every level, coarse or fine: shading no longer depends on the level.
    let dir = SceneDir::new();
    let size = 64.0f32;
    let n = 65;
    let (a, b, c) = (6.0f32, -4.0f32, 20.0f32);
    type Field = fn(f32, f32) -> f32;
    let cases: [(&str, Field); 2] = [
        ("plane", |u, v| 6.0 * u - 4.0 * v),
        ("paraboloid", |u, v| {
            20.0 * ((u - 0.5).powi(2) + (v - 0.5).powi(2))
        }),
    ];
    for (name, f) in cases {
        write_exr(&dir.path("h.exr"), n, f);
        for sampling in ["bilinear", "bicubic"] {
            let mut scene = terrain_scene(size, [2, 2], top_down(200.0));
            scene["objects"][0]["terrain"]["sampling"] = json!(sampling);
            let (_, terrain) = load_terrain(&dir, &scene);
            for level in 0..=5 {
                let mesh =
                    build_terrain_mesh(&terrain, &terrain.leaf_grid(), &[level; 4], Scheme::Sqrt3)
                        .unwrap();
                let uvs = mesh.mesh.uvs.as_ref().unwrap();
                let margin = 2.0 / (n - 1) as f32;
                let mut checked = 0;
                for (uv, normal) in uvs.iter().zip(&mesh.normals) {
                    let inside = uv.min_element() > margin && uv.max_element() < 1.0 - margin;
                    // Catmull-Rom clamps its outer samples at the border, so only the bilinear
                    // plane is exact up to the edge.
                    let (h_u, h_v) = match name {
                        "plane" if sampling == "bilinear" || inside => (a, b),
                        "plane" => continue,
                        _ if inside => (2.0 * c * (uv.x - 0.5), 2.0 * c * (uv.y - 0.5)),
                        _ => continue,
                    };
                    let want = field_normal(h_u, h_v, size);
                    let angle = normal.dot(want).clamp(-1.0, 1.0).acos();
                    assert!(
                        angle < 2e-3,
                        "{name} ({sampling}) level {level} at {uv}: normal {normal}, want {want}"
                    );
                    checked += 1;
                }
                assert!(checked >= 1, "{name}: no vertex checked");
            }
        }
    }
}

#[test]
fn a_flat_region_seen_up_close_stays_coarse_and_a_twist_raises_the_level() {
    // A tilted plane has no curvature: the position bound keeps it at level 0 however close
    // the camera comes, while the paper's edge metric refines it to the height map's texel.
    // A saddle h = s (u - 1/2)(v - 1/2) is exactly bilinear in every texel, with no second
    // difference along the axes: only its twist (h_xy) makes the error metric refine it, and
    // past the texel cap when seen up close.
    let dir = SceneDir::new();
    let camera = json!({ "eye": [0, 6, 0], "target": [0, 0, 0], "up": [0, 0, -1], "fov_y_deg": 60, "far": 1e5 });
    write_exr(&dir.path("h.exr"), 9, |u, v| 3.0 * u + 2.0 * v);
    let scene = terrain_scene(16.0, [1, 1], camera.clone());
    let (plan, _) = plan_terrain(&dir, &scene);
    let region = &plan.objects[0].regions[0];
    assert_eq!(region.level, 0, "a plane needs no subdivision: {region:?}");
    assert!(
        region.edge_level >= 4,
        "the edge metric would refine it: {region:?}"
    );

    write_exr(&dir.path("h.exr"), 9, |u, v| 8.0 * (u - 0.5) * (v - 0.5));
    let (plan, _) = plan_terrain(&dir, &scene);
    let region = &plan.objects[0].regions[0];
    // A 9-sample map over one region: the texel cap is 4 sqrt(3) steps (16 sqrt 2 / 2 = 11.3).
    assert!(
        region.level > region.edge_level && region.level > 4,
        "the twist needs sub-texel vertices up close: {region:?}"
    );
    let far = json!({ "eye": [0, 600, 0], "target": [0, 0, 0], "up": [0, 0, -1], "fov_y_deg": 60, "far": 1e5 });
    let (plan, _) = plan_terrain(&dir, &terrain_scene(16.0, [1, 1], far));
    let far_level = plan.objects[0].regions[0].level;
    assert!(
        far_level < region.level,
        "far away it needs less: {far_level} vs {}",
        region.level
    );
}

#[test]
fn terrain_normal_map_is_planned_on_the_terrains_own_uvs_and_baked_from_the_height_field() {
    // The normal map's requirement is the terrain's own UV density, whatever tiling the
    // material applies to its other textures, and never above the height map's samples.
    let dir = SceneDir::new();
    write_exr(&dir.path("h.exr"), 513, |u, v| 6.0 * u - 4.0 * v);
    let mut scene = terrain_scene(64.0, [2, 2], top_down(400.0));
    // Free sizes: the size is checked against the formula, not the mip chain's rounding.
    scene["plan"] = json!({ "mip_chain": false });
    let (plain, _) = plan_terrain(&dir, &scene);
    scene["materials"][0]["uv_transform"] = json!({ "scale": [6, 6], "rotation_deg": 30 });
    let (tiled, _) = plan_terrain(&dir, &scene);
    let normal = |p: &Plan| {
        p.textures
            .iter()
            .find(|t| t.name == "terrain.normal")
            .cloned()
            .expect("a terrain normal map in the plan")
    };
    let (a, b) = (normal(&plain), normal(&tiled));
    assert_eq!(a.kind, "terrain-normal");
    assert_eq!(
        (a.width, a.height),
        (b.width, b.height),
        "the material's tiling does not move the normal map"
    );
    // Seen top-down over 64 units at 600 rendered rows (height 400, fov 40): the terrain spans
    // 64 / (2 * 400 * tan 20 / 600) = 131.9 pixels; bias +1 doubles it. The plane's tilt
    // (slope 0.09) brings its high corner a little closer: within 3 %.
    let want = 2.0 * 64.0 * 600.0 / (2.0 * 400.0 * 20f64.to_radians().tan());
    let near = |size: u32| relative_error(size as f64, want) < 0.03;
    assert!(
        near(a.width) && near(a.height),
        "{}x{}, want about {want}",
        a.width,
        a.height
    );
    scene["cameras"][0] = top_down(5.0);
    let (close, _) = plan_terrain(&dir, &scene);
    let c = normal(&close);
    // In the mesh's frame (the default) the map also carries the frame's turn at triangle
    // edges, and may be four times the height map's size; in the flat frame, the height map's.
    assert_eq!(
        [c.width, c.height],
        [2052, 2052],
        "capped at 4x the height map"
    );
    let mut flat = scene.clone();
    flat["objects"][0]["terrain"]["normal_frame"] = json!("flat");
    let (close_flat, _) = plan_terrain(&dir, &flat);
    let c = normal(&close_flat);
    assert_eq!([c.width, c.height], [513, 513], "capped by the height map");

    // Baked: every texel decodes to the plane's normal.
    let out = dir.path("bake");
    assert_success(&bake_cpu(&dir.write_scene(&scene), &out, &[]));
    let manifest = Manifest::load(&out).unwrap();
    let map = manifest.objects[0].normal_map.as_ref().unwrap();
    assert_eq!(map.space, "object", "{map:?}");
    // The object-space copy stops at the height map's size (no frame turns in it); the glTF's
    // mesh-frame copy is baked at the planned size, and the glTF's bytes count it.
    assert_eq!([map.width, map.height], [513, 513], "{map:?}");
    let tangent = manifest.objects[0].tiles[0].normal_map.as_ref().unwrap();
    assert_eq!(
        image::image_dimensions(out.join(&tangent.path)).unwrap(),
        (2052, 2052)
    );
    let extra = (2052 * 2052 - 513 * 513) * lodplan::scene::TextureUsage::Normal.bytes_per_texel();
    assert_eq!(
        manifest.gltf_texture_bytes(),
        manifest.totals.texture_bytes + extra
    );
    let image = image::open(out.join(&map.path)).unwrap().to_rgb8();
    let want = field_normal(6.0, -4.0, 64.0);
    for texel in image.pixels() {
        let n = Vec3::from(texel.0.map(|c| c as f32 / 255.0 * 2.0 - 1.0));
        assert!(
            n.normalize().dot(want) > 0.9999,
            "texel {n}, want {want} (8-bit quantization aside)"
        );
    }
}

/// A terrain normal map is made and written in bands (bounded memory); its image is the whole
/// map's, texel for texel, in every space (a mesh's frame too), over a band and a part.
#[test]
fn terrain_normal_maps_bake_in_bands_as_the_whole_map() {
    use lodplan::texture::TextureUsage;
    use lodplan::texture::{bake_textures, encode_png, NormalSpace, TexelSource, TextureRequest};
    let dir = SceneDir::new();
    let terrain = wavy_terrain(&dir, [4, 4]);
    // 1100 x 1000: a band is 1 M texels, so this is one band and a part.
    let (w, h) = (1100, 1000);
    let frame = terrain.tangent_frame();
    let mesh = (lodplan::terrain::Meshing::Levels {
        scheme: Default::default(),
        levels: vec![1; 16],
    })
    .build_tile(&terrain, &terrain.leaf_grid(), &(0..16).collect::<Vec<_>>())
    .unwrap();
    let tangents = lodplan::terrain::vertex_tangents(&mesh.mesh, &mesh.normals);
    let mesh_frame = lodplan::terrain::MeshFrame::new(
        &mesh.mesh,
        &mesh.normals,
        &tangents,
        lodplan::terrain::TexelWindow::whole([w, h]),
    );
    assert_eq!(mesh_frame.uncovered(), 0);
    for space in [
        NormalSpace::World,
        NormalSpace::Tangent,
        NormalSpace::Mesh(&mesh_frame),
    ] {
        let request = TextureRequest {
            name: "n",
            usage: TextureUsage::Normal,
            source: TexelSource::TerrainNormal(&terrain, space),
            width: w,
            height: h,
        };
        let out = tempfile::tempdir().unwrap();
        let baked = bake_textures(&[request], out.path(), None, None, &|| {}).unwrap();
        let banded = image::open(out.path().join(&baked[0].path)).unwrap();
        let mut whole = vec![Vec3::ZERO; (w * h) as usize];
        terrain.normal_rows(w, h, 0, &mut whole);
        let encoded: Vec<Vec3> = (whole.iter().enumerate())
            .map(|(i, &n)| match space {
                NormalSpace::World => n,
                NormalSpace::Tangent => frame.to_tangent_space(n),
                NormalSpace::Mesh(f) => f.to_mesh_frame(i, n),
            })
            .map(|n| n * 0.5 + 0.5)
            .collect();
        let whole =
            image::load_from_memory(&encode_png(TextureUsage::Normal, w, h, &encoded).unwrap())
                .unwrap();
        assert!(
            banded.as_bytes() == whole.as_bytes(),
            "{space:?}: the same image"
        );
    }
}
