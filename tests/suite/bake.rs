//! `lodplan bake` on the demo scene (the real DEM): outputs a user can load, and their contract.

use crate::common;

use lodplan::bake::{Manifest, RegionBake};
use lodplan::mesh::EdgeTable;
use std::path::Path;
use std::process::Output;

/// Bakes the demo scene into `out`, at a small render size: texture synthesis stays quick and
/// the terrain does not change (its levels are capped by the DEM either way).
fn bake(out: &Path, extra: &[&str]) -> Output {
    let scene = common::demo_with(out.parent().unwrap(), |_| {});
    common::bake_cpu(&scene, out, extra)
}

#[test]
fn bake_writes_loadable_meshes_and_a_manifest_that_matches_them() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("bake");
    let result = bake(&out, &[]);
    common::assert_success(&result);
    let m = Manifest::load(&out).unwrap();
    let terrain = &m.objects[0];
    assert_eq!(terrain.name, "terrain");
    let uniform = terrain
        .uniform
        .as_ref()
        .expect("a uniform reference by default");
    // The process held the uniform reference mesh at once: its peak memory is at least that.
    assert!(
        m.peak_rss_bytes >= uniform.bytes,
        "peak {} B under the uniform mesh's {} B",
        m.peak_rss_bytes,
        uniform.bytes
    );
    let regions = &terrain.regions;
    let leaves = terrain.leaves.map(f64::from);
    let width = |r: &RegionBake| (r.uv_rect[2] - r.uv_rect[0]) as f64;
    let area: f64 = regions
        .iter()
        .map(|r| width(r) * (r.uv_rect[3] - r.uv_rect[1]) as f64)
        .sum();
    assert!(
        (area - 1.0).abs() < 1e-6,
        "the regions tile the terrain: {area}"
    );
    assert!(
        regions.len() > 1 && regions.iter().any(|r| width(r) > 1.5 / leaves[0]),
        "the default plan chooses regions of several sizes"
    );
    // The uniform mesh is as fine as the finest region: a region `s` leaves wide at level `L`
    // has the edges of level `L - log_sqrt3(s)` on the leaf grid.
    let planned_max = regions
        .iter()
        .map(|r| {
            let side = width(r) * leaves[0];
            let leaf_level = r.level as f64 - side.ln() / 3f64.sqrt().ln();
            (leaf_level - 1e-9).ceil().max(0.0) as u32
        })
        .max()
        .unwrap();
    assert_eq!(uniform.level, planned_max);
    let sum: usize = regions.iter().map(|r| r.triangles).sum();
    assert_eq!(sum, terrain.triangles, "regions partition the triangles");
    let totals = &m.totals;
    assert!(totals.triangles < totals.reference_triangles, "{totals:?}");
    assert!(
        totals.geometry_bytes < totals.reference_geometry_bytes,
        "{totals:?}"
    );

    // The OBJ loads (tobj) with the manifest's counts, and is watertight but for the border.
    for (obj, vertices, triangles) in [
        (&terrain.tiles[0].obj, terrain.vertices, terrain.triangles),
        (&uniform.tiles[0].obj, uniform.vertices, uniform.triangles),
    ] {
        let path = out.join(obj);
        let (models, _) = tobj::load_obj(
            &path,
            &tobj::LoadOptions {
                single_index: true,
                triangulate: true,
                ..Default::default()
            },
        )
        .unwrap();
        let mesh = &models[0].mesh;
        assert_eq!(mesh.positions.len() / 3, vertices);
        assert_eq!(mesh.indices.len() / 3, triangles);
        let triangles: Vec<[u32; 3]> = mesh.indices.chunks(3).map(|t| [t[0], t[1], t[2]]).collect();
        let edges = EdgeTable::new(&triangles).unwrap();
        let (half_x, half_z) = (60.0, 45.5);
        for (e, ends) in edges.ends.iter().enumerate() {
            if edges.is_boundary(e as u32) {
                let [a, b] = ends.map(|v| {
                    [
                        mesh.positions[3 * v as usize],
                        mesh.positions[3 * v as usize + 2],
                    ]
                });
                let border = |p: [f32; 2]| {
                    (p[0].abs() - half_x).abs() < 1e-3 || (p[1].abs() - half_z).abs() < 1e-3
                };
                assert!(
                    border(a) && border(b),
                    "{obj}: boundary edge inside the terrain"
                );
            }
        }
    }
    // The PLY header states the same counts.
    let ply = std::fs::read(out.join(&terrain.tiles[0].ply)).unwrap();
    let header = String::from_utf8_lossy(&ply[..400]);
    assert!(
        header.contains(&format!("element vertex {}\n", terrain.vertices)),
        "{header}"
    );
    assert!(header.contains(&format!("element face {}\n", terrain.triangles)));
    assert!(header.contains("format binary_little_endian 1.0"));
}

#[test]
fn existing_output_needs_force_and_bakes_are_reproducible() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("bake");
    assert!(bake(&out, &["--reproducible"]).status.success());
    let first_manifest = std::fs::read(out.join("manifest.json")).unwrap();
    let first_obj = std::fs::read(out.join("terrain.obj")).unwrap();
    let again = bake(&out, &["--reproducible"]);
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("--force"));
    assert_eq!(
        std::fs::read(out.join("manifest.json")).unwrap(),
        first_manifest,
        "untouched"
    );
    let forced = bake(&out, &["--reproducible", "--force"]);
    common::assert_success(&forced);
    assert_eq!(
        std::fs::read(out.join("manifest.json")).unwrap(),
        first_manifest,
        "same plan, same bytes"
    );
    assert_eq!(std::fs::read(out.join("terrain.obj")).unwrap(), first_obj);
    let mut leftovers: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    leftovers.sort();
    assert_eq!(
        leftovers,
        ["bake", "scene.json"],
        "no staging directories left behind"
    );
}

/// `--no-uniform` writes the planned meshes alone: no uniform files, no uniform in the
/// manifest, reference totals 0; the planned mesh is the default bake's, byte for byte.
#[test]
fn no_uniform_bakes_the_plan_alone() {
    let dir = tempfile::tempdir().unwrap();
    let (with, without) = (dir.path().join("with"), dir.path().join("without"));
    common::assert_success(&bake(&with, &["--reproducible"]));
    common::assert_success(&bake(&without, &["--reproducible", "--no-uniform"]));
    let m = Manifest::load(&without).unwrap();
    assert_eq!(m.objects[0].uniform, None);
    assert_eq!(
        (
            m.totals.reference_triangles,
            m.totals.reference_geometry_bytes
        ),
        (0, 0)
    );
    assert!(!without.join("terrain.uniform.obj").exists());
    assert!(!without.join("terrain.uniform.ply").exists());
    assert_eq!(
        std::fs::read(with.join("terrain.ply")).unwrap(),
        std::fs::read(without.join("terrain.ply")).unwrap()
    );
    let both = bake(
        &dir.path().join("both"),
        &["--no-uniform", "--uniform", "2"],
    );
    assert!(
        !both.status.success(),
        "--no-uniform and --uniform conflict"
    );
}

/// The default mesher bakes the plan's greedy TIN, each seen region held to `pixel_error` times
/// its finest footprint (the manifest says so), `mesher: rtin` the RTIN held to the same
/// tolerances, and `mesher: regions` every region at its level as `build_terrain_mesh` refines
/// it; on the demo the TIN needs fewer triangles than the RTIN and the RTIN fewer than the
/// regions, and the budget counts exactly the geometry each bake of the TIN or the RTIN writes
/// (and refuses a TIN held to one `tin_tolerance`, which has no levels to trade).
#[test]
fn the_tin_is_baked_by_default_and_the_rtin_or_regions_on_request() {
    use lodplan::lod::{GeometryCosts, Plan};
    use lodplan::scene::{load_scene, Geometry, TerrainMesher};
    let dir = tempfile::tempdir().unwrap();
    let mut triangles = Vec::new();
    for mesher in [None, Some("rtin"), Some("regions")] {
        let folder = dir.path().join(mesher.unwrap_or("default"));
        std::fs::create_dir(&folder).unwrap();
        let scene = common::demo_with(&folder, |s| {
            if let Some(m) = mesher {
                s["plan"]["subdivision"]["mesher"] = m.into();
            }
        });
        let out = folder.join("bake");
        common::assert_success(&common::bake_cpu(&scene, &out, &["--no-uniform"]));
        let scene = load_scene(&scene).unwrap();
        let plan = Plan::load(&out.join("plan.json"), &scene).unwrap();
        let baked = &Manifest::load(&out).unwrap().objects[0];
        let Geometry::Terrain(terrain) = &scene.objects[0].geometry else {
            panic!("the demo's first object is its terrain")
        };
        let planned = &plan.objects[0];
        for (region, row) in planned.regions.iter().zip(&baked.regions) {
            let tolerance = region.world_per_pixel.map(|sigma| 4.0 * sigma);
            match baked.mesher {
                TerrainMesher::Rtin | TerrainMesher::Tin => assert_eq!(row.tolerance, tolerance),
                TerrainMesher::Regions | TerrainMesher::TexelGrid => {
                    assert_eq!(row.tolerance, None)
                }
            }
        }
        let expected = match mesher {
            None => TerrainMesher::Tin,
            Some("rtin") => TerrainMesher::Rtin,
            _ => TerrainMesher::Regions,
        };
        assert_eq!(baked.mesher, expected);
        let partition = planned.partition().unwrap();
        let mesh = plan.meshing(0, terrain).build(terrain, &partition).unwrap();
        assert_eq!(baked.triangles, mesh.mesh.triangles.len());
        if expected != TerrainMesher::Regions {
            let counted: u64 = baked.regions.iter().map(|r| r.bytes).sum();
            let costs = GeometryCosts::of(&scene, &plan).unwrap();
            assert_eq!(costs.total(&scene, |_| None), counted);
        }
        if expected == TerrainMesher::Tin {
            let one = plan.clone().with_tin(0.01);
            let refused = GeometryCosts::of(&scene, &one).unwrap_err().to_string();
            assert!(refused.contains("tin_tolerance"), "{refused}");
        }
        triangles.push(baked.triangles);
    }
    // Measured: 3,966, 6,650 and 37,033.
    assert!(
        triangles[0] < triangles[1] && triangles[1] < triangles[2],
        "TIN, RTIN, regions: {triangles:?}"
    );
    // The flag overrides the scene's mesher as the scene key does.
    let scene = common::demo_with(dir.path(), |_| {});
    let plan_file = dir.path().join("flag.json");
    let output = std::process::Command::new(env!("CARGO_BIN_EXE_lodplan"))
        .args([
            "plan",
            scene.to_str().unwrap(),
            "--backend",
            "cpu",
            "--mesher",
            "regions",
        ])
        .args(["-o", plan_file.to_str().unwrap()])
        .output()
        .unwrap();
    common::assert_success(&output);
    assert!(String::from_utf8_lossy(&output.stdout).contains("meshed by Regions"));
    let plan = Plan::load(&plan_file, &load_scene(&scene).unwrap()).unwrap();
    assert_eq!(plan.prepass.subdivision.mesher, TerrainMesher::Regions);
}

/// `mesher: texel_grid` bakes the converged surface whatever the plan says: every height-map
/// texel cut into `texel_grid_cells`^2 cells, watertight, with no tolerance in the manifest; a
/// budget refuses it (nothing it could trade) and the scene refuses cells outside 1 to 64.
#[test]
fn the_texel_grid_mesher_bakes_the_converged_surface_at_its_cells_per_texel() {
    use lodplan::lod::{GeometryCosts, Plan};
    use lodplan::scene::{load_scene, Geometry, TerrainMesher};
    use lodplan::terrain::texel_grid_triangles;
    let dir = tempfile::tempdir().unwrap();
    let scene = common::demo_with(dir.path(), |s| {
        s["plan"]["subdivision"]["mesher"] = "texel_grid".into();
        s["plan"]["subdivision"]["texel_grid_cells"] = 2.into();
    });
    let out = dir.path().join("bake");
    common::assert_success(&common::bake_cpu(&scene, &out, &["--no-uniform"]));
    let loaded = load_scene(&scene).unwrap();
    let Geometry::Terrain(terrain) = &loaded.objects[0].geometry else {
        panic!("the demo's first object is its terrain")
    };
    let baked = &Manifest::load(&out).unwrap().objects[0];
    assert_eq!(baked.mesher, TerrainMesher::TexelGrid);
    let want = texel_grid_triangles(&terrain.heightmap, 2);
    assert_eq!(baked.triangles as u64, want);
    assert!(baked.regions.iter().all(|r| r.tolerance.is_none()));
    let plan = Plan::load(&out.join("plan.json"), &loaded).unwrap();
    let mesh = plan.meshing(0, terrain);
    let partition = plan.objects[0].partition().unwrap();
    let built = mesh.build(terrain, &partition).unwrap();
    // Manifold, and open only along the terrain's outline: 2 (w - 1) + 2 (h - 1) texel sides
    // of two cells each.
    let edges = EdgeTable::new(&built.mesh.triangles).unwrap();
    let open = (0..edges.ends.len() as u32)
        .filter(|&e| edges.is_boundary(e))
        .count();
    let (w, h) = (
        terrain.heightmap.width as usize,
        terrain.heightmap.height as usize,
    );
    assert_eq!(open, 2 * 2 * (w - 1 + h - 1));
    let refused = GeometryCosts::of(&loaded, &plan).unwrap_err().to_string();
    assert!(refused.contains("texel_grid"), "{refused}");
    for cells in [0, 65] {
        let folder = dir.path().join(format!("bad-{cells}"));
        std::fs::create_dir(&folder).unwrap();
        let bad = common::demo_with(&folder, |s| {
            s["plan"]["subdivision"]["texel_grid_cells"] = cells.into();
        });
        let error = format!("{:#}", load_scene(&bad).unwrap_err());
        assert!(
            error.contains("texel_grid_cells must be 1 to 64"),
            "{error}"
        );
    }
}

/// A bake killed outright (SIGKILL: no destructor runs) at 20 points spread over its run
/// leaves the output absent or complete, never partial; the next bake removes the killed
/// runs' staging folders and writes the bytes of a bake never interrupted.
#[test]
fn a_killed_bake_leaves_nothing_partial_and_a_rerun_gives_the_same_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let scene = common::demo_with(dir.path(), |s| {
        s["render"] = serde_json::json!({ "width": 320, "height": 180 });
        s["plan"]["procedural_reference_size"] = serde_json::json!(256);
    });
    let bake = |out: &Path| {
        let mut command = std::process::Command::new(env!("CARGO_BIN_EXE_lodplan"));
        command.arg("bake").arg(&scene).arg("--out").arg(out);
        command.args([
            "--backend",
            "cpu",
            "--reproducible",
            "--no-uniform",
            "--force",
        ]);
        command
    };
    let reference = dir.path().join("reference");
    let start = std::time::Instant::now();
    common::assert_success(&bake(&reference).output().unwrap());
    let whole = start.elapsed();
    let want = common::tree(&reference);
    let out = dir.path().join("out");
    let finished = common::kill_at_points(
        || bake(&out),
        whole,
        20,
        |point| {
            if out.exists() {
                let got = common::tree(&out);
                assert_eq!(got, want, "kill point {point}: a partial output");
            }
        },
    );
    assert!(finished < 20, "no kill landed before the bake finished");
    common::assert_success(&bake(&out).output().unwrap());
    assert_eq!(common::tree(&out), want, "the rerun");
    let left: Vec<String> = (std::fs::read_dir(dir.path()).unwrap().flatten())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|name| name.starts_with(".out."))
        .collect();
    assert!(
        left.is_empty(),
        "the killed runs' folders are left: {left:?}"
    );
}

/// Names come from scene files and glTF assets: a terrain, a texture and a material named to
/// climb out of the bake (`../../escape`, `/abs`) write inside `--out`, under sanitized names,
/// and two terrains whose names sanitize alike are refused with both named. Before the shared
/// sanitizer, the terrain's OBJ, PLY and glTF buffer landed two folders above the bake.
#[test]
fn no_name_in_a_scene_writes_outside_the_bake() {
    let dir = tempfile::tempdir().unwrap();
    let demo = common::demo_with(dir.path(), |s| {
        s["render"] = serde_json::json!({ "width": 160, "height": 90 });
        s["objects"][0]["name"] = "../../escape".into();
        s["textures"][1]["name"] = "/abs/../texture".into();
        s["materials"][1]["textures"]["diffuse"] = "/abs/../texture".into();
        s["materials"][0]["name"] = "../material".into();
        s["objects"][1]["material"] = "../material".into();
    });
    let root = dir.path().join("a/b");
    std::fs::create_dir_all(&root).unwrap();
    let out = root.join("out");
    let output = common::bake_cpu(&demo, &out, &["--no-uniform"]);
    common::assert_success(&output);
    let inside = |path: &Path| path.starts_with("a/b/out");
    let outside: Vec<_> = (common::tree(dir.path()).into_iter())
        .map(|(path, _)| path)
        .filter(|path| !inside(path) && path != Path::new(demo.file_name().unwrap()))
        .collect();
    assert!(outside.is_empty(), "written outside the bake: {outside:?}");
    assert!(out.join("______escape.obj").is_file());

    let twins = common::demo_with(dir.path(), |s| {
        let mut second = s["objects"][0].clone();
        s["objects"][0]["name"] = "ground/a".into();
        second["name"] = "ground_a".into();
        s["objects"].as_array_mut().unwrap().push(second);
    });
    let refused = common::bake_cpu(&twins, &dir.path().join("twins"), &["--no-uniform"]);
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(!refused.status.success());
    assert!(
        stderr.contains("\"ground/a\" and \"ground_a\" map to the same file name ground_a"),
        "{stderr}"
    );
    assert!(!dir.path().join("twins").exists(), "nothing written");
}
