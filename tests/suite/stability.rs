//! Stability where a prepass is known to be fragile: the four sweeps of `lodplan stability`,
//! objects shrinking below a pixel, the near-plane cap, and meshes subdivision cannot take.

use crate::common;

use common::{assert_close, pixels_per_unit, quad_scene, SceneDir};
use lodplan::eval::stability::StabilityReport;
use lodplan::lod::{plan_loaded, PlanRun};
use lodplan::lod::{ObjectCap, Plan};
use lodplan::mesh::TriMesh;
use lodplan::prepass::{Backend, Source};
use lodplan::scene::load_scene;
use serde_json::{json, Value};
use std::path::Path;
use std::process::{Command, Output};

fn lodplan(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_lodplan"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn the_four_sweeps_stay_within_their_bounds() {
    let dir = tempfile::tempdir().unwrap();
    // On the explicit grid: the sweeps measure the prepass and the level rule. The quadtree
    // regroups leaves no pixel shows at the frame's edges when the camera moves a hair (a
    // leaf's density there changed by up to 4 levels, all of it ground no pixel shows).
    let scene = common::demo_with(dir.path(), |s| {
        s["objects"][0]["terrain"]["regions"] = serde_json::json!([8, 6]);
    });
    let out = dir.path().join("stability");
    let o = out.to_str().unwrap();
    let args = [
        "stability",
        scene.to_str().unwrap(),
        "--out",
        o,
        "--backend",
        "cpu",
    ];
    let output = lodplan(
        &[
            &args[..],
            &["--raster-sizes", "64,128,256", "--frames", "4"],
        ]
        .concat(),
    );
    common::assert_success(&output);
    let r: StabilityReport =
        serde_json::from_str(&std::fs::read_to_string(out.join("stability.json")).unwrap())
            .unwrap();
    let worst = &r.perturbation.worst;
    assert!(worst.levels <= 1.0 + 1e-9, "{worst:?}");
    assert!(worst.octaves <= 1.0, "{worst:?}");
    assert_eq!(r.perturbation.cases.len(), 10);
    let g = &r.grazing;
    assert!(g.all_finite && g.monotone && g.within_max_size, "{g:?}");
    assert_eq!(g.points.last().unwrap().angle_deg, 89.9);
    // Each raster against the largest (itself the reference, so only the smaller ones say
    // anything): the textures plan within one octave from a raster 4x smaller (measured: 0).
    // The terrain's levels do not (measured 9 levels at 64 and 128: a region a coarse raster
    // barely covers), so they are not held here.
    let raster = &r.raster.points;
    assert_eq!(raster.len(), 3);
    for p in &raster[..2] {
        assert!(p.distance.octaves <= 1.0, "{p:?}");
    }
    // The dolly moves the camera, so the frames' plans differ, and the union plan is their
    // element-wise maximum: no frame over it, and, as every texture of this dolly peaks in the
    // same frame, that frame's textures exactly at it (not an over-estimate).
    let a = &r.animation;
    assert_eq!((a.path.as_str(), a.frames.len()), ("dolly", 4));
    assert!(a.level_changes > 0, "{a:?}");
    for f in &a.frames {
        assert!(f.terrain_triangles <= a.union_terrain_triangles, "{f:?}");
        assert!(f.texture_bytes <= a.union_texture_bytes, "{f:?}");
    }
    let largest = a.frames.iter().map(|f| f.texture_bytes).max();
    assert_eq!(largest, Some(a.union_texture_bytes), "{a:?}");
    for chart in [
        "perturbation",
        "grazing_texture",
        "grazing_terrain",
        "raster_convergence",
        "raster_time",
        "animation",
    ] {
        let png = image::open(out.join(format!("{chart}.png"))).unwrap();
        assert!(png.width() > 100, "{chart}");
        let svg = std::fs::read_to_string(out.join(format!("{chart}.svg"))).unwrap();
        assert!(svg.starts_with("<svg"), "{chart}");
    }
}

fn plan_of(dir: &SceneDir, scene: &Value) -> Plan {
    let scene = load_scene(&dir.write_scene(scene)).unwrap();
    plan_loaded(&scene, &Backend::Cpu, &PlanRun::reproducible()).unwrap()
}

#[test]
fn a_quad_shrinking_from_100_to_a_tenth_of_a_pixel_is_never_lost() {
    // A unit quad that projects to `px` rendered pixels needs `px` texels, whether the raster
    // (half the render's size) catches it or it slips between pixel centres.
    let dir = SceneDir::new();
    let (h, fov) = (768.0f32, 40.0f32);
    for px in [100.0f32, 30.0, 10.0, 3.0, 1.0, 0.3, 0.1] {
        let distance = h / (2.0 * px * (fov.to_radians() * 0.5).tan());
        let mut scene = quad_scene(distance, 1.0, fov, json!({}), [0.0; 3]);
        scene["cameras"][0]["far"] = json!(1e6);
        let plan = plan_of(&dir, &scene);
        let t = &plan.textures[0];
        let want = pixels_per_unit(h, distance, fov) as f64;
        assert_eq!(t.source, Source::Direct, "{px} px");
        let [w, hh] = t.required.unwrap_or_else(|| panic!("{px} px: lost"));
        assert_close(w, want, 2e-3, &format!("{px} px: width"));
        assert_close(hh, want, 2e-3, &format!("{px} px: height"));
    }
}

#[test]
fn a_sub_pixel_object_behind_a_wall_stays_unseen() {
    let dir = SceneDir::new();
    let mut scene = quad_scene(10.0, 4.0, 40.0, json!({}), [0.0; 3]);
    // A tiny second quad 20 units behind the big one: hidden, and not planned.
    common::add_second_quad(
        &mut scene,
        "speck",
        json!({ "translate": [0, 0, -20], "scale": [0.001, 0.001, 1] }),
    );
    let plan = plan_of(&dir, &scene);
    assert_eq!(plan.objects[1].source, Source::Unseen);
    // Moved beside the wall it is planned.
    scene["objects"][1]["transform"]["translate"] = json!([8, 0, -20]);
    assert_eq!(plan_of(&dir, &scene).objects[1].source, Source::Direct);
}

#[test]
fn an_object_at_the_near_plane_reports_the_cap() {
    let dir = SceneDir::new();
    // A floor running from under the camera to the horizon crosses the near plane.
    let mut scene = quad_scene(10.0, 4.0, 40.0, json!({}), [0.0; 3]);
    scene["objects"][0]["transform"] =
        json!({ "translate": [0, -1, 0], "rotate_deg": [-90, 0, 0], "scale": [100, 100, 1] });
    scene["plan"] = json!({ "max_size": 2048 });
    let path = dir.write_scene(&scene);
    let output = lodplan(&["plan", path.to_str().unwrap(), "--backend", "cpu"]);
    common::assert_success(&output);
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        stdout.contains("object \"quad\" reaches the cap (a texture at max_size)"),
        "{stdout}"
    );
    let plan = plan_of(&dir, &scene);
    assert_eq!(plan.objects[0].at_cap, Some(ObjectCap::MaxSize));
    assert_eq!(
        [plan.textures[0].width, plan.textures[0].height],
        [2048, 2048]
    );
    // Far away, the same floor is not at the cap.
    let plan = plan_of(&dir, &quad_scene(10.0, 4.0, 40.0, json!({}), [0.0; 3]));
    assert_eq!(plan.objects[0].at_cap, None);
}

const SQUARE: &str = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n";

/// Two closed tetrahedra whose apexes sit at the origin: vertex 1, the first one's apex, and
/// (with [`SHARED_APEX`]) the second one's too, or (with [`TOUCHING_APEX`]) a second vertex at
/// the same position.
const TWO_TETRAHEDRA: &str = "v 0 0 0\nv 1 0 1\nv -0.5 0.87 1\nv -0.5 -0.87 1\n\
    v 1 0 -1\nv -0.5 0.87 -1\nv -0.5 -0.87 -1\nv 0 0 0\n\
    f 1 3 2\nf 1 4 3\nf 1 2 4\nf 2 3 4\n";
const SHARED_APEX: &str = "f 1 5 6\nf 1 6 7\nf 1 7 5\nf 7 6 5\n";
const TOUCHING_APEX: &str = "f 8 5 6\nf 8 6 7\nf 8 7 5\nf 7 6 5\n";

/// Euler characteristic `V - E + F` of an OBJ's faces (its `v` lines that faces use).
fn euler_characteristic(obj: &str) -> i64 {
    let faces: Vec<Vec<u32>> = (obj.lines().filter_map(|l| l.strip_prefix("f ")))
        .map(|f| {
            f.split_whitespace()
                .map(|c| c.split('/').next().unwrap().parse().unwrap())
                .collect()
        })
        .collect();
    let vertices: std::collections::BTreeSet<u32> = faces.iter().flatten().copied().collect();
    let edges: std::collections::BTreeSet<(u32, u32)> = (faces.iter())
        .flat_map(|f| (0..f.len()).map(move |i| (f[i], f[(i + 1) % f.len()])))
        .map(|(a, b)| (a.min(b), a.max(b)))
        .collect();
    vertices.len() as i64 - edges.len() as i64 + faces.len() as i64
}

#[test]
fn welding_never_pinches_two_vertices_that_touch() {
    // Distinct vertices at one position, each in its own closed surface: welding by position
    // would make one vertex with two fans (Euler characteristic 4 -> 3).
    let dir = tempfile::tempdir().unwrap();
    let obj = format!("{TWO_TETRAHEDRA}{TOUCHING_APEX}");
    assert_eq!(euler_characteristic(&obj), 4, "two spheres as written");
    let (output, written) = subdivide(dir.path(), &obj, false);
    assert!(
        output.status.success() && written,
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let out = std::fs::read_to_string(dir.path().join("out.obj")).unwrap();
    assert_eq!(euler_characteristic(&out), 4, "still two spheres");
    // A seam's duplicates (the diagonal of a square written twice, as per-corner UVs do) share
    // the diagonal once welded, so they are joined.
    let square = [
        [0.0, 0.0],
        [1.0, 0.0],
        [1.0, 1.0],
        [0.0, 0.0],
        [1.0, 1.0],
        [0.0, 1.0],
    ];
    let mesh = TriMesh {
        positions: square.map(|[x, y]| glam::Vec3::new(x, y, 0.0)).to_vec(),
        uvs: None,
        triangles: vec![[0, 1, 2], [3, 4, 5]],
    };
    let (positions, triangles, _) = mesh.welded();
    assert_eq!(
        (positions.len(), triangles),
        (4, vec![[0, 1, 2], [0, 2, 3]])
    );
}

fn subdivide(dir: &Path, obj: &str, repair: bool) -> (Output, bool) {
    let input = dir.join("in.obj");
    std::fs::write(&input, obj).unwrap();
    let out = dir.join("out.obj");
    let _ = std::fs::remove_file(&out);
    let mut args = vec![
        "subdivide",
        input.to_str().unwrap(),
        "--steps",
        "2",
        "-o",
        out.to_str().unwrap(),
    ];
    if repair {
        args.push("--repair");
    }
    let output = lodplan(&args);
    (output, out.exists())
}

#[test]
fn meshes_sqrt3_cannot_take_are_named_or_repaired() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        (
            "inconsistent winding",
            format!("{SQUARE}f 1 2 3\nf 1 4 3\n"),
            "faces 1 and 2",
            true,
        ),
        (
            "duplicate face",
            format!("{SQUARE}f 1 2 3\nf 1 3 4\nf 2 3 1\n"),
            "faces 1 and 3",
            true,
        ),
        (
            "non-manifold",
            format!("{SQUARE}v 0.5 0.5 1\nf 1 2 3\nf 1 3 4\nf 1 3 5\n"),
            "3 faces (1, 2, 3)",
            false,
        ),
        (
            "non-manifold vertex",
            format!("{TWO_TETRAHEDRA}{SHARED_APEX}"),
            "vertex at (0, 0, 0) joins 2 separate fans",
            false,
        ),
    ];
    for (defect, obj, names, repairable) in cases {
        let (output, written) = subdivide(dir.path(), &obj, false);
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(!output.status.success() && !written, "{defect}: {stderr}");
        assert!(
            stderr.contains("in.obj") && stderr.contains(defect) && stderr.contains(names),
            "{defect}: {stderr}"
        );
        assert!(!stderr.contains("panicked"), "{stderr}");
        let (output, written) = subdivide(dir.path(), &obj, true);
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(
            output.status.success() && written,
            repairable,
            "{defect} with --repair: {stderr}"
        );
        if repairable {
            assert!(stderr.contains("repaired"), "{defect}: {stderr}");
            // The repaired square: two triangles, 2 steps of sqrt(3) on an open mesh.
            let text = std::fs::read_to_string(dir.path().join("out.obj")).unwrap();
            assert!(
                text.lines().filter(|l| l.starts_with("f ")).count() > 2,
                "{defect}"
            );
        } else {
            assert!(stderr.contains("cannot be repaired"), "{defect}: {stderr}");
        }
    }
    // The OBJ reader keeps only vertices that faces use: an isolated one never reaches the
    // scheme (the library's check names it; see subdiv::validate's tests).
    let (output, written) = subdivide(
        dir.path(),
        &format!("{SQUARE}v 5 5 5\nf 1 2 3\nf 1 3 4\n"),
        false,
    );
    assert!(
        output.status.success() && written,
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let text = std::fs::read_to_string(dir.path().join("out.obj")).unwrap();
    assert!(!text.contains("v 5 5 5"));
}
