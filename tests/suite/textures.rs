//! The texture path: synthesis at the planned size, resizing in linear light, baking.

use crate::common;
use glam::Vec3;
use lodplan::bake::Manifest;
use lodplan::lod::Plan;
use lodplan::texture::TextureUsage;
use lodplan::texture::{
    encode_png, resize_image, srgb_to_linear, synthesize, ColourWeight, Filter, Generator,
    ImageOrigin,
};

use common::demo_with;
use std::path::Path;

fn generator(name: &str, params: &str) -> Generator {
    Generator::parse(name, &serde_json::from_str(params).unwrap()).unwrap()
}

#[test]
fn same_seed_same_bytes_other_seed_other_bytes() {
    let bake = |seed: u32| {
        let g = generator("fbm", &format!("{{\"seed\": {seed}}}"));
        let texels = synthesize(&g, 96, 64, &|| {}).unwrap();
        encode_png(TextureUsage::Diffuse, 96, 64, &texels).unwrap()
    };
    assert_eq!(bake(5), bake(5));
    assert_ne!(bake(5), bake(6));
}

/// The eight-lane rows of the noise generators are the one-texel path bit for bit, over rows
/// whose width is not a multiple of eight (the tail runs one by one), periods from 1 to past
/// the texel size, and the ridged fold.
#[test]
fn eight_lane_rows_are_the_one_texel_path_bit_for_bit() {
    for (name, params) in [
        ("fbm", "{\"octaves\": 8, \"scale\": 3}"),
        ("ridged", "{\"octaves\": 6, \"scale\": 5, \"seed\": 7}"),
        ("perlin", "{\"scale\": 1}"),
        ("fbm", "{\"octaves\": 12, \"scale\": 16, \"lacunarity\": 3}"),
    ] {
        let g = generator(name, params);
        for (width, height) in [(37, 5), (64, 9), (203, 4)] {
            let rows = synthesize(&g, width, height, &|| {}).unwrap();
            for (i, texel) in rows.iter().enumerate() {
                let (x, y) = (i as u32 % width, i as u32 / width);
                let one = Filter::BandLimited.texel(&g, x, y, width, height);
                assert_eq!(
                    texel.to_array().map(f32::to_bits),
                    one.to_array().map(f32::to_bits),
                    "{name} {params}, {width}x{height}, texel ({x}, {y})"
                );
            }
        }
    }
}

/// Box-filters `texels` (`n x n`) down by `k` per axis.
fn box_down(texels: &[Vec3], n: usize, k: usize) -> Vec<Vec3> {
    let m = n / k;
    let mut out = vec![Vec3::ZERO; m * m];
    for y in 0..n {
        for x in 0..n {
            out[(y / k) * m + x / k] += texels[y * n + x] / (k * k) as f32;
        }
    }
    out
}

#[test]
fn a_small_bake_is_the_large_bake_filtered_down() {
    // Tolerance, measured: the 256 bake differs from the 1024 bake box-filtered to 256 by at
    // most 1 % RMS and 5 % anywhere (of the [0, 1] range) for every noise generator (the same
    // holds for 512 against 2048, which takes half a minute). Worley's distance has a cusp at
    // every feature point and a crease between cells, which one evaluation per texel does not
    // integrate once a texel is a sizeable part of a cell: 64 cells at 256 (4 texels per cell,
    // the alley's cobbles) missed by 2.1 % RMS in sRGB before its wide texels took a grid of
    // samples; 32 cells at 256 is the old case (8 per cell).
    for (name, params) in [
        ("fbm", "{\"octaves\": 8}"),
        ("ridged", "{\"octaves\": 6}"),
        ("worley", "{\"cells\": 32}"),
        ("worley", "{\"cells\": 64}"),
        ("marble", "{}"),
    ] {
        let g = generator(name, params);
        let small = synthesize(&g, 256, 256, &|| {}).unwrap();
        let large = synthesize(&g, 1024, 1024, &|| {}).unwrap();
        let filtered = box_down(&large, 1024, 4);
        let (mut sq, mut worst) = (0.0f64, 0.0f32);
        for (a, b) in small.iter().zip(&filtered) {
            let d = (*a - *b).abs().max_element();
            sq += (d as f64).powi(2);
            worst = worst.max(d);
        }
        let rms = (sq / small.len() as f64).sqrt();
        assert!(rms < 0.01 && worst < 0.05, "{name}: rms {rms}, max {worst}");
    }
}

#[test]
fn band_limited_texels_are_as_close_to_the_box_filter_as_supersampling() {
    // Every generator at the sizes: one band-limited evaluation per texel is within
    // 1 % RMS (of the [0, 1] range) of what 16-sample supersampling gives, both measured
    // against a 64-sample box filter, on 48 x 48 texels spread over the texture.
    let cases = [
        ("perlin", "{}"),
        ("fbm", "{\"octaves\": 6, \"seed\": 7}"),
        ("fbm", "{\"octaves\": 12, \"scale\": 8}"),
        ("ridged", "{\"octaves\": 5, \"seed\": 11}"),
        ("worley", "{\"cells\": 24}"),
        ("checker", "{\"squares\": 8}"),
        ("checker", "{\"squares\": 300}"),
        ("stripes", "{\"stripes\": 77, \"axis\": \"v\"}"),
        ("marble", "{}"),
        ("wood", "{}"),
        ("normal_from", "{\"source\": {\"generator\": \"fbm\"}}"),
    ];
    for (name, params) in cases {
        let g = generator(name, params);
        for size in [256u32, 1024, 4096] {
            let n = 48u32;
            let (mut ours, mut supersampled) = (0.0f64, 0.0f64);
            for j in 0..n {
                for i in 0..n {
                    let (x, y) = ((i * size) / n + i % 7, (j * size) / n + j % 5);
                    let reference = Filter::Supersampled(8).texel(&g, x, y, size, size);
                    let square = |t: Vec3| ((t - reference).length_squared() / 3.0) as f64;
                    ours += square(Filter::BandLimited.texel(&g, x, y, size, size));
                    supersampled += square(Filter::Supersampled(4).texel(&g, x, y, size, size));
                }
            }
            let rms = |sum: f64| (sum / (n * n) as f64).sqrt();
            let (ours, supersampled) = (rms(ours), rms(supersampled));
            assert!(
                ours <= supersampled + 0.01,
                "{name} {params} at {size}: band-limited {ours:.4} RMS, 16 samples {supersampled:.4}"
            );
        }
    }
}

#[test]
fn the_bake_is_the_band_limited_filter() {
    // `synthesize` is row-major from the top, one `Filter::BandLimited` texel each.
    let g = generator("marble", "{}");
    let texels = synthesize(&g, 40, 24, &|| {}).unwrap();
    for (x, y) in [(0, 0), (39, 0), (17, 11), (0, 23), (39, 23)] {
        assert_eq!(
            texels[(y * 40 + x) as usize],
            Filter::BandLimited.texel(&g, x, y, 40, 24)
        );
    }
}

fn checker_png(dir: &Path, n: u32) -> std::path::PathBuf {
    let img = image::GrayImage::from_fn(n, n, |x, y| {
        image::Luma([if (x + y) % 2 == 0 { 0 } else { 255 }])
    });
    let path = dir.join("checker.png");
    img.save(&path).unwrap();
    path
}

#[test]
fn a_size_on_the_sources_mip_chain_is_the_box_mean_of_its_blocks() {
    // A level of the source's own chain (64 -> 16, both axes by 4) is what a mip filter makes
    // of the source: each texel the mean of its 4 x 4 block, border texels too. Lanczos3 rings
    // at the ramp's steps and differs by several levels there; an off-chain size still uses it.
    let dir = tempfile::tempdir().unwrap();
    let value = |x: u32, y: u32| ((x * 37 + y * 11) % 64 * 4) as u8;
    let img = image::GrayImage::from_fn(64, 64, |x, y| image::Luma([value(x, y)]));
    let path = dir.path().join("ramp.png");
    img.save(&path).unwrap();
    let origin = ImageOrigin::File(path);
    let resized = resize_image(
        &origin,
        TextureUsage::Roughness,
        ColourWeight::Every,
        [16, 16],
        None,
    );
    let texels = resized.unwrap().texels;
    for (i, t) in texels.iter().enumerate() {
        let (bx, by) = (i as u32 % 16 * 4, i as u32 / 16 * 4);
        let block: u32 = (0..16).map(|k| value(bx + k % 4, by + k / 4) as u32).sum();
        let want = block as f32 / 16.0 / 255.0;
        assert!(
            (t.x - want).abs() < 1e-5,
            "texel {i}: {} vs box {want}",
            t.x
        );
    }
    let off_chain = resize_image(
        &origin,
        TextureUsage::Roughness,
        ColourWeight::Every,
        [16, 32],
        None,
    );
    assert_eq!(off_chain.unwrap().height, 32);
}

#[test]
fn downscaling_averages_in_linear_light() {
    let dir = tempfile::tempdir().unwrap();
    let path = checker_png(dir.path(), 64);
    // 2:1, colour: every output texel is half black, half white in light: linear 0.5, which
    // sRGB encodes as 188, not the 128 an sRGB-space average would give.
    // (Lanczos3 is renormalized where it is cut by the image border, so the outer two texels
    // are checked by the mean only.)
    let lodplan::texture::Resized {
        width: w,
        height: h,
        texels,
        ..
    } = resize_image(
        &ImageOrigin::File(path.clone()),
        TextureUsage::Diffuse,
        ColourWeight::Every,
        [32, 32],
        None,
    )
    .unwrap();
    assert_eq!((w, h), (32, 32));
    let interior = |i: usize| (2..30).contains(&(i % 32)) && (2..30).contains(&(i / 32));
    for (i, t) in texels.iter().enumerate().filter(|(i, _)| interior(*i)) {
        assert!((t.x - 0.5).abs() < 2e-3, "linear {} at {i}", t.x);
    }
    let mean = texels.iter().map(|t| t.x).sum::<f32>() / texels.len() as f32;
    assert!((mean - 0.5).abs() < 5e-3, "mean {mean}");
    let png = encode_png(TextureUsage::Diffuse, w, h, &texels).unwrap();
    let decoded = image::load_from_memory(&png).unwrap().to_rgb8();
    assert!(
        (2..30).all(|y| (2..30).all(|x| decoded.get_pixel(x, y).0[0].abs_diff(188) <= 1)),
        "sRGB {:?}",
        decoded.get_pixel(8, 8)
    );
    // Data maps are averaged as stored: 0.5 of the stored value.
    let lodplan::texture::Resized { texels: data, .. } = resize_image(
        &ImageOrigin::File(path.clone()),
        TextureUsage::Roughness,
        ColourWeight::Every,
        [32, 32],
        None,
    )
    .unwrap();
    assert!(data
        .iter()
        .enumerate()
        .filter(|(i, _)| interior(*i))
        .all(|(_, t)| (t.x - 0.5).abs() < 2e-3));
    // Non-power-of-two, anisotropic target: still mid grey on average, per axis sizes kept.
    let lodplan::texture::Resized {
        width: w,
        height: h,
        texels: odd,
        ..
    } = resize_image(
        &ImageOrigin::File(path.clone()),
        TextureUsage::Diffuse,
        ColourWeight::Every,
        [25, 9],
        None,
    )
    .unwrap();
    assert_eq!((w, h), (25, 9));
    let mean = odd.iter().map(|t| t.x).sum::<f32>() / odd.len() as f32;
    assert!((mean - 0.5).abs() < 0.03, "mean {mean}");
    assert!((srgb_to_linear(188.0 / 255.0) - 0.5).abs() < 3e-3);
}

/// An image with alpha under a blended material is resized premultiplied in linear light: an opaque red half beside a
/// green half at alpha 1/255 gives, where the two meet, red at partial alpha, never the
/// brown a straight average would give; the alpha is the coverage, and the PNG keeps it.
#[test]
fn alpha_is_kept_and_colour_averages_over_the_texels_the_material_shows() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("half.png");
    image::RgbaImage::from_fn(64, 64, |x, _| {
        if x < 32 {
            image::Rgba([255, 0, 0, 255])
        } else {
            image::Rgba([0, 255, 0, 1])
        }
    })
    .save(&path)
    .unwrap();
    let resized = resize_image(
        &ImageOrigin::File(path),
        TextureUsage::Diffuse,
        ColourWeight::Alpha,
        [16, 16],
        None,
    )
    .unwrap();
    let alpha = resized.alpha.clone().expect("the source has alpha");
    for (i, (t, a)) in resized.texels.iter().zip(&alpha).enumerate() {
        if *a > 0.02 {
            assert!(
                t.y < 0.01 && t.x > 0.99,
                "texel {i}: {t} at alpha {a}: the green leaked in"
            );
        }
    }
    let mean: f32 = alpha.iter().sum::<f32>() / alpha.len() as f32;
    assert!(
        (mean - 0.5).abs() < 0.02,
        "mean alpha {mean} (half the image is opaque)"
    );
    let bytes = lodplan::texture::encode(
        TextureUsage::Diffuse,
        lodplan::texture::TextureFormat::Jpeg,
        16,
        16,
        &resized.texels,
        Some(&alpha),
    )
    .unwrap();
    let decoded = image::load_from_memory(&bytes).unwrap();
    // A material that shows every texel (opaque, or a cut-off of 0: the dungeon's gate) sees
    // the green too, so the resized colour averages both where they meet; a cut-off of 0.5
    // hides the green again. (At 12 x 12, off the source's chain, so Lanczos3 spans the edge;
    // a chain level's 4 x 4 blocks would not straddle it.)
    let straight = |weight| {
        let origin = ImageOrigin::File(dir.path().join("half.png"));
        resize_image(&origin, TextureUsage::Diffuse, weight, [12, 12], None).unwrap()
    };
    let every = straight(ColourWeight::Every);
    let [red, green] = [every.texels[0], every.texels[11]];
    assert!(red.x > 0.99 && red.y < 0.01 && green.y > 0.99 && green.x < 0.01);
    let [left, right] = [every.texels[5], every.texels[6]];
    assert!(
        left.y > 0.02 && right.x > 0.02,
        "the two halves blend at the edge: {left} {right}"
    );
    let blended = straight(ColourWeight::Alpha).alpha.unwrap();
    let same_alpha =
        (every.alpha.as_ref().unwrap().iter().zip(&blended)).all(|(a, b)| (a - b).abs() < 1e-5);
    assert!(
        same_alpha,
        "alpha resizes the same whatever the colour's weight"
    );
    let cut = straight(ColourWeight::AtLeast(0.5));
    assert!(cut.texels[6].y < 0.01, "a hidden texel's colour stays out");
    assert!(
        decoded.color().has_alpha(),
        "JPEG asked for, PNG with alpha written"
    );
    assert_eq!(decoded.to_rgba8().get_pixel(0, 0).0[3], 255);
}

#[test]
fn images_are_never_upscaled() {
    let dir = tempfile::tempdir().unwrap();
    let path = checker_png(dir.path(), 16);
    let lodplan::texture::Resized {
        width: w,
        height: h,
        texels,
        ..
    } = resize_image(
        &ImageOrigin::File(path.clone()),
        TextureUsage::Diffuse,
        ColourWeight::Every,
        [64, 8],
        None,
    )
    .unwrap();
    assert_eq!((w, h), (16, 8), "each axis clamped to the source");
    assert_eq!(texels.len(), 16 * 8);
}

#[test]
fn zero_sized_entries_and_broken_images_are_errors() {
    let g = generator("checker", "{}");
    assert!(synthesize(&g, 0, 16, &|| {})
        .unwrap_err()
        .to_string()
        .contains("0x16"));
    let dir = tempfile::tempdir().unwrap();
    let good = checker_png(dir.path(), 16);
    let bytes = std::fs::read(&good).unwrap();
    let truncated = dir.path().join("truncated.png");
    std::fs::write(&truncated, &bytes[..bytes.len() / 2]).unwrap();
    let err = format!(
        "{:#}",
        resize_image(
            &ImageOrigin::File(truncated.clone()),
            TextureUsage::Diffuse,
            ColourWeight::Every,
            [8, 8],
            None,
        )
        .unwrap_err()
    );
    assert!(err.contains("truncated.png"), "{err}");
}

fn bake(scene: &Path, out: &Path) -> std::process::Output {
    common::bake_cpu(scene, out, &[])
}

#[test]
fn bake_writes_every_texture_at_its_planned_size() {
    let dir = tempfile::tempdir().unwrap();
    let scene = demo_with(dir.path(), |_| {});
    let out = dir.path().join("bake");
    let result = bake(&scene, &out);
    common::assert_success(&result);
    assert!(String::from_utf8_lossy(&result.stdout).contains("texture memory: reference"));
    let manifest = Manifest::load(&out).unwrap();
    let plan: Plan =
        serde_json::from_str(&std::fs::read_to_string(out.join("plan.json")).unwrap()).unwrap();
    assert_eq!(
        manifest.textures.len(),
        6,
        "five of the scene's and the terrain's normal map"
    );
    for (t, p) in manifest.textures.iter().zip(&plan.textures) {
        // The terrain's object-space map stops at its height map's 120 x 91 texels; its
        // mesh-frame copy (the glTF's, one tile here) is the planned size.
        let want = match p.kind.as_str() {
            "terrain-normal" => (p.width.min(120), p.height.min(91)),
            _ => (p.width, p.height),
        };
        assert_eq!((t.width, t.height), want, "{}", t.name);
        assert_eq!(
            image::image_dimensions(out.join(&t.path)).unwrap(),
            (t.width, t.height)
        );
    }
    let terrain_map = plan.textures.iter().find(|p| p.kind == "terrain-normal");
    assert!(
        terrain_map.is_some_and(|p| p.width > 120),
        "the demo's view asks a finer mesh-frame map than its height map: {terrain_map:?}"
    );
    assert_eq!(manifest.gltf_texture_bytes(), plan.totals.texture_bytes);
    let totals = &manifest.totals;
    assert!(
        totals.texture_bytes < totals.reference_texture_bytes,
        "{totals:?}"
    );
}

#[test]
fn bad_texture_inputs_fail_cleanly_without_output() {
    let dir = tempfile::tempdir().unwrap();
    // A truncated image: its header reads (the scene loads), its pixels do not.
    let bytes = std::fs::read(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("terrain_fixtures/bunny/TextureDouble_A.png"),
    )
    .unwrap();
    let truncated = dir.path().join("truncated.png");
    std::fs::write(&truncated, &bytes[..bytes.len() / 3]).unwrap();
    let scene = demo_with(dir.path(), |s| {
        s["textures"][0]["image"]["path"] = truncated.to_str().unwrap().into()
    });
    let out = dir.path().join("bake");
    let result = bake(&scene, &out);
    let stderr = String::from_utf8_lossy(&result.stderr);
    assert!(
        !result.status.success() && stderr.contains("truncated.png"),
        "{stderr}"
    );
    assert!(!out.exists(), "nothing half-written");
    let leftovers: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    assert!(
        leftovers.iter().all(|n| !n.contains("partial")),
        "{leftovers:?}"
    );

    // Unknown generator and out-of-range parameter: refused when the scene loads.
    for (generator, params, needle) in [
        ("plasma", "{}", "unknown generator"),
        ("fbm", "{\"gain\": 3}", "gain = 3"),
    ] {
        let scene = demo_with(dir.path(), |s| {
            s["textures"][1]["procedural"] = serde_json::json!({ "generator": generator, "params": serde_json::from_str::<serde_json::Value>(params).unwrap() });
        });
        let result = bake(&scene, &out);
        let stderr = String::from_utf8_lossy(&result.stderr);
        assert!(
            !result.status.success() && stderr.contains(needle) && stderr.contains("ground_albedo"),
            "{stderr}"
        );
    }

    // An output directory that cannot be created (its parent is a file).
    let blocker = dir.path().join("file");
    std::fs::write(&blocker, "x").unwrap();
    let scene = demo_with(dir.path(), |_| {});
    let result = bake(&scene, &blocker.join("bake"));
    let stderr = String::from_utf8_lossy(&result.stderr);
    assert!(
        !result.status.success() && stderr.contains("cannot create directory"),
        "{stderr}"
    );
}

/// Baked texture files: a JPEG input stays JPEG unless told otherwise, `--texture-format png`
/// makes PNGs, and `--texture-format exr` writes the scalar data maps as float EXR holding what
/// the 16-bit PNGs hold (to their quantization), which the renderer reads back.
#[test]
fn texture_files_follow_their_input_and_the_format_flag() {
    let dir = tempfile::tempdir().unwrap();
    let controller =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("terrain_fixtures/gltf/controller.json");
    let extensions = |out: &Path, extra: &[&str], scene: &Path| -> Manifest {
        common::assert_success(&common::bake_cpu(scene, out, extra));
        serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap()
    };
    let jpeg = extensions(&dir.path().join("jpeg"), &[], &controller);
    assert!(
        jpeg.textures.iter().all(|t| t.path.ends_with(".jpg")),
        "{:?}",
        jpeg.textures
    );
    let png = extensions(
        &dir.path().join("png"),
        &["--texture-format", "png"],
        &controller,
    );
    assert!(
        png.textures.iter().all(|t| t.path.ends_with(".png")),
        "{:?}",
        png.textures
    );
    for t in &jpeg.textures {
        let img = image::open(dir.path().join("jpeg").join(&t.path)).unwrap();
        assert_eq!(
            (img.width(), img.height()),
            (t.width, t.height),
            "{}",
            t.name
        );
    }

    // Textures only: without the uniform reference (200 MB of the demo's bake).
    let demo = demo_with(dir.path(), |_| {});
    let as_png = extensions(&dir.path().join("demo-png"), &["--no-uniform"], &demo);
    let as_exr = extensions(
        &dir.path().join("demo-exr"),
        &["--texture-format", "exr", "--no-uniform"],
        &demo,
    );
    let scene = lodplan::scene::load_scene(&demo).unwrap();
    for (t, (p, e)) in scene
        .textures
        .iter()
        .zip(as_png.textures.iter().zip(&as_exr.textures))
    {
        if !t.usage.is_scalar() {
            assert!(e.path.ends_with(".png"), "{}: {}", t.name, e.path);
            continue;
        }
        assert!(e.path.ends_with(".exr"), "{}: {}", t.name, e.path);
        let a = image::open(dir.path().join("demo-png").join(&p.path))
            .unwrap()
            .to_luma32f();
        let b = image::open(dir.path().join("demo-exr").join(&e.path))
            .unwrap()
            .to_rgb32f();
        let worst = a
            .pixels()
            .zip(b.pixels())
            .map(|(x, y)| (x[0] - y[0]).abs())
            .fold(0.0, f32::max);
        assert!(
            worst <= 0.6 / 65535.0,
            "{}: EXR and 16-bit PNG differ by {worst}",
            t.name
        );
    }
    let image = dir.path().join("exr.png");
    let output = std::process::Command::new(env!("CARGO_BIN_EXE_lodplan"))
        .args([
            "render",
            demo.to_str().unwrap(),
            "--bake",
            dir.path().join("demo-exr").to_str().unwrap(),
        ])
        .args(["--render", "160x90", "-o", image.to_str().unwrap()])
        .output()
        .unwrap();
    common::assert_success(&output);
}

/// A procedural texture is baked band by band: its file decodes to the image the whole-image
/// encoder makes of the same texels (colour and 16-bit scalar data, over more than one band),
/// and an 8192 x 8192 bake (805 MB of f32 texels whole) peaks well under that.
#[test]
fn procedural_textures_bake_in_bands_with_bounded_memory() {
    use lodplan::texture::{bake_textures, TexelSource, TextureRequest};
    let dir = tempfile::tempdir().unwrap();
    let g = generator("fbm", "{}");
    // 1100 x 1000: a band is 1 M texels, so this is one band and a part.
    let (w, h) = (1100, 1000);
    for usage in [TextureUsage::Diffuse, TextureUsage::Bump] {
        let request = TextureRequest {
            name: "t",
            usage,
            source: TexelSource::Procedural(&g),
            width: w,
            height: h,
        };
        let baked = bake_textures(&[request], dir.path(), None, None, &|| {}).unwrap();
        let banded = image::open(dir.path().join(&baked[0].path)).unwrap();
        let whole = encode_png(usage, w, h, &synthesize(&g, w, h, &|| {}).unwrap()).unwrap();
        let whole = image::load_from_memory(&whole).unwrap();
        assert_eq!(banded.color(), whole.color(), "{usage:?}");
        assert!(
            banded.as_bytes() == whole.as_bytes(),
            "{usage:?}: the same image"
        );
        assert_eq!(
            baked[0].file_bytes,
            std::fs::metadata(dir.path().join(&baked[0].path))
                .unwrap()
                .len()
        );
    }
    let scene = dir.path().join("big.json");
    std::fs::write(dir.path().join("quad.obj"), common::QUAD_OBJ).unwrap();
    std::fs::write(
        &scene,
        serde_json::json!({
            "render": { "width": 64, "height": 64 },
            "cameras": [{ "eye": [0, 0, 2], "target": [0, 0, 0], "fov_y_deg": 60 }],
            "textures": [{ "name": "paint", "usage": "diffuse",
                           "procedural": { "generator": "fbm", "params": {} } }],
            "materials": [{ "name": "m", "textures": { "diffuse": "paint" } }],
            "objects": [{ "name": "quad", "material": "m", "mesh": { "path": "quad.obj" } }],
            "plan": { "min_size": 8192, "max_size": 8192, "procedural_reference_size": 8192 }
        })
        .to_string(),
    )
    .unwrap();
    let out = dir.path().join("bake");
    common::assert_success(&bake(&scene, &out));
    let manifest = Manifest::load(&out).unwrap();
    assert_eq!(manifest.textures[0].width, 8192);
    let whole = 8192u64 * 8192 * 12;
    assert!(
        manifest.peak_rss_bytes < whole / 2,
        "peak {} MB against {} MB of texels",
        manifest.peak_rss_bytes / 1_000_000,
        whole / 1_000_000
    );
}
