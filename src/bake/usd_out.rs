//! The bake as OpenUSD (`scene.usda`), written from the bake's own `scene.gltf` so the two say
//! the same thing: every mesh and every terrain tile as a `Mesh` (world-space points, vertex
//! normals, `st` UVs as a vertex primvar, v up as USD and lodplan have it), every material as a
//! `UsdPreviewSurface` network reading the baked textures (`UsdUVTexture`, with
//! `UsdTransform2d` for the material's UV transform, which has USD's own order: scale, rotate,
//! translate), the cameras, `upAxis = "Y"` and `metersPerUnit = 1`. A USD ASCII layer written by
//! hand: no Rust USD writer is maintained enough to depend on (`openusd` on crates.io reads
//! only; bindings to Pixar's C++ need its whole build), and the format is plain text.
//!
//! glTF slots map onto UsdPreviewSurface's inputs: base colour (times its factor, through the
//! reader's `scale`) into `diffuseColor` and, for `BLEND` and `MASK` materials, its alpha into
//! `opacity` (with `opacityThreshold` for `MASK`); metallic-roughness's blue and green channels
//! into `metallic` and `roughness`; occlusion's red; emission; a tangent-space normal map into
//! `normal` (scale 2, bias -1). lodplan's single-channel maps (`extras.lodplan.maps`):
//! `roughness` and `opacity` into theirs; `bump` has no input and is named in the material's
//! `customData`. A mirror (`extras.lodplan.mirror`) is metallic 1, roughness 0.

use anyhow::{Context, Result};
use glam::{Mat4, Quat, Vec3};
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;

/// The USD file's name in the bake directory.
pub const USD_FILE: &str = "scene.usda";

/// Writes `scene.usda` into `dir` from the `scene.gltf` and buffers there.
pub(super) fn write_usd(dir: &Path) -> Result<()> {
    let gltf_path = dir.join(super::GLTF_FILE);
    // Its buffers, not its images: USD names the texture files, and an EXR is no image the
    // gltf crate decodes.
    let context = || format!("cannot read {} back for USD", gltf_path.display());
    let gltf::Gltf { document, blob } = gltf::Gltf::open(&gltf_path).with_context(context)?;
    let buffers = gltf::import_buffers(&document, Some(dir), blob).with_context(context)?;
    let path = dir.join(USD_FILE);
    let file =
        std::fs::File::create(&path).with_context(|| format!("cannot write {}", path.display()))?;
    let mut out = std::io::BufWriter::new(file);
    let write = |out: &mut std::io::BufWriter<std::fs::File>| -> Result<()> {
        writeln!(
            out,
            "#usda 1.0\n(\n    defaultPrim = \"World\"\n    metersPerUnit = 1\n    upAxis = \"Y\"\n    doc = \"lodplan {}\"\n)\n\ndef Xform \"World\"\n{{",
            env!("CARGO_PKG_VERSION")
        )?;
        // Materials are named among themselves, the rest among the world's children.
        let mut material_names = Names::default();
        let materials: Vec<String> = (document.materials())
            .map(|m| material_names.unique(m.name().unwrap_or("material")))
            .collect();
        let mut names = Names::default();
        names.unique("Materials");
        writeln!(out, "    def Scope \"Materials\"\n    {{")?;
        for (m, name) in document.materials().zip(&materials) {
            out.write_all(material(&m, name, &document)?.as_bytes())?;
        }
        writeln!(out, "    }}")?;
        for node in document.nodes() {
            let name = names.unique(node.name().unwrap_or("node"));
            if let Some(mesh) = node.mesh() {
                writeln!(out, "    def Xform \"{name}\"\n    {{")?;
                for (p, primitive) in mesh.primitives().enumerate() {
                    let binding = primitive.material().index().map(|i| materials[i].as_str());
                    write_mesh(out, &format!("part_{p}"), &primitive, &buffers, binding)?;
                }
                writeln!(out, "    }}")?;
            } else if let Some(camera) = node.camera() {
                write_camera(out, &name, &node, &camera)?;
            }
        }
        writeln!(out, "}}")?;
        out.flush()?;
        Ok(())
    };
    write(&mut out).with_context(|| format!("cannot write {}", path.display()))
}

/// Prim names: USD identifiers (letters, digits, `_`, not starting with a digit), made unique
/// among siblings by a numbered suffix.
#[derive(Default)]
struct Names {
    taken: std::collections::BTreeSet<String>,
}

impl Names {
    fn unique(&mut self, name: &str) -> String {
        let mut id: String = (name.chars())
            .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
            .collect();
        if !id.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_') {
            id.insert(0, '_');
        }
        let mut candidate = id.clone();
        let mut n = 1;
        while !self.taken.insert(candidate.clone()) {
            candidate = format!("{id}_{n}");
            n += 1;
        }
        candidate
    }
}

/// One primitive as a `Mesh`: triangles, points, vertex normals, `st` (glTF's v-down UVs
/// flipped back), its extent and material.
fn write_mesh(
    out: &mut impl std::io::Write,
    name: &str,
    primitive: &gltf::Primitive,
    buffers: &[gltf::buffer::Data],
    material: Option<&str>,
) -> Result<()> {
    let reader = primitive.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
    let points: Vec<[f32; 3]> = reader
        .read_positions()
        .context("a mesh without positions")?
        .collect();
    let indices: Vec<u32> = match reader.read_indices() {
        Some(i) => i.into_u32().collect(),
        None => (0..points.len() as u32).collect(),
    };
    let (lo, hi) = (points.iter()).fold((Vec3::MAX, Vec3::MIN), |(lo, hi), &p| {
        (lo.min(p.into()), hi.max(p.into()))
    });
    let schemas = if material.is_some() {
        " (\n            prepend apiSchemas = [\"MaterialBindingAPI\"]\n        )"
    } else {
        ""
    };
    writeln!(out, "        def Mesh \"{name}\"{schemas}\n        {{")?;
    writeln!(out, "            uniform bool doubleSided = 1")?;
    writeln!(
        out,
        "            uniform token subdivisionScheme = \"none\""
    )?;
    writeln!(
        out,
        "            float3[] extent = [{}, {}]",
        vec3(lo.into()),
        vec3(hi.into())
    )?;
    write!(out, "            int[] faceVertexCounts = [")?;
    list(out, (0..indices.len() / 3).map(|_| "3".to_string()))?;
    write!(out, "            int[] faceVertexIndices = [")?;
    list(out, indices.iter().map(|i| i.to_string()))?;
    write!(out, "            point3f[] points = [")?;
    list(out, points.iter().map(|&p| vec3(p)))?;
    if let Some(normals) = reader.read_normals() {
        write!(out, "            normal3f[] normals = [")?;
        list(out, normals.map(vec3))?;
        writeln!(
            out,
            "            uniform token normals:interpolation = \"vertex\""
        )?;
    }
    if let Some(uvs) = reader.read_tex_coords(0) {
        write!(out, "            texCoord2f[] primvars:st = [")?;
        list(
            out,
            uvs.into_f32().map(|[u, v]| format!("({}, {})", u, 1.0 - v)),
        )?;
        writeln!(
            out,
            "            uniform token primvars:st:interpolation = \"vertex\""
        )?;
    }
    if let Some(material) = material {
        writeln!(
            out,
            "            rel material:binding = </World/Materials/{material}>"
        )?;
    }
    writeln!(out, "        }}")?;
    Ok(())
}

/// Writes `items` comma-separated and closes the list, a line of text per 8 items.
fn list(out: &mut impl std::io::Write, items: impl Iterator<Item = String>) -> Result<()> {
    for (i, item) in items.enumerate() {
        let separator = match i {
            0 => "",
            i if i % 8 == 0 => ",\n                ",
            _ => ", ",
        };
        write!(out, "{separator}{item}")?;
    }
    writeln!(out, "]")?;
    Ok(())
}

fn vec3([x, y, z]: [f32; 3]) -> String {
    format!("({x}, {y}, {z})")
}

/// A camera node as a USD `Camera`: its world transform (glTF's and USD's cameras both look
/// down -Z with +Y up) and a 50-unit focal length with the apertures that give glTF's vertical
/// field of view and aspect ratio.
fn write_camera(
    out: &mut impl std::io::Write,
    name: &str,
    node: &gltf::Node,
    camera: &gltf::Camera,
) -> Result<()> {
    let gltf::camera::Projection::Perspective(p) = camera.projection() else {
        return Ok(());
    };
    let (translation, rotation, _) = node.transform().decomposed();
    let world = Mat4::from_rotation_translation(Quat::from_array(rotation), translation.into());
    let focal = 50.0f32;
    let vertical = 2.0 * focal * (p.yfov() * 0.5).tan();
    let horizontal = vertical * p.aspect_ratio().unwrap_or(16.0 / 9.0);
    // USD's matrices are row vectors: a row of it is a column of glam's.
    let rows: Vec<String> = (0..4)
        .map(|c| {
            let col = world.col(c);
            format!("({}, {}, {}, {})", col.x, col.y, col.z, col.w)
        })
        .collect();
    writeln!(out, "    def Camera \"{name}\"\n    {{")?;
    writeln!(
        out,
        "        matrix4d xformOp:transform = ( {} )",
        rows.join(", ")
    )?;
    writeln!(
        out,
        "        uniform token[] xformOpOrder = [\"xformOp:transform\"]"
    )?;
    writeln!(out, "        float focalLength = {focal}")?;
    writeln!(out, "        float horizontalAperture = {horizontal}")?;
    writeln!(out, "        float verticalAperture = {vertical}")?;
    let far = p.zfar().unwrap_or(1.0e6);
    writeln!(out, "        float2 clippingRange = ({}, {far})", p.znear())?;
    writeln!(out, "    }}")?;
    Ok(())
}

/// The `Material` prim of `m`, named `name`: a UsdPreviewSurface and a texture reader per
/// texture it reads.
fn material(m: &gltf::Material, name: &str, document: &gltf::Document) -> Result<String> {
    let mut net = Network::new(name);
    let pbr = m.pbr_metallic_roughness();
    let factor = pbr.base_color_factor();
    let lodplan = lodplan_extras(m);
    let mirror = lodplan.get("mirror").and_then(|v| v.as_bool()) == Some(true);
    let maps = lodplan.get("maps").and_then(|v| v.as_object());
    // lodplan writes one transform on every slot (a material has one): read it off the first
    // slot whose info carries it.
    let infos = [
        pbr.base_color_texture(),
        pbr.metallic_roughness_texture(),
        m.emissive_texture(),
    ];
    let transform = infos.iter().flatten().find_map(|i| i.texture_transform());
    let transform = crate::scene::gltf_uv_transform(transform.as_ref());
    net.uv_transform(transform);
    let image = |texture: usize| -> Option<Image> {
        let texture = document.textures().nth(texture)?;
        let wrap = |mode| match mode {
            gltf::texture::WrappingMode::ClampToEdge => "clamp",
            gltf::texture::WrappingMode::MirroredRepeat => "mirror",
            gltf::texture::WrappingMode::Repeat => "repeat",
        };
        let sampler = texture.sampler();
        match texture.source().source() {
            gltf::image::Source::Uri { uri, .. } => Some(Image {
                file: uri.to_string(),
                wrap: [wrap(sampler.wrap_s()), wrap(sampler.wrap_t())],
            }),
            gltf::image::Source::View { .. } => None,
        }
    };
    let blended = !matches!(m.alpha_mode(), gltf::material::AlphaMode::Opaque);
    match pbr
        .base_color_texture()
        .and_then(|t| image(t.texture().index()))
    {
        Some(file) => {
            let reader = net.texture("BaseColor", &file, "sRGB", &[scale(factor)]);
            net.connect("color3f", "diffuseColor", &reader, "rgb");
            if blended {
                net.connect("float", "opacity", &reader, "a");
            }
        }
        None => {
            let [r, g, b, a] = factor;
            net.value("color3f", "diffuseColor", &format!("({r}, {g}, {b})"));
            if blended {
                net.value("float", "opacity", &a.to_string());
            }
        }
    }
    if let gltf::material::AlphaMode::Mask = m.alpha_mode() {
        net.value(
            "float",
            "opacityThreshold",
            &m.alpha_cutoff().unwrap_or(0.5).to_string(),
        );
    }
    let (metallic, roughness) = if mirror {
        (1.0, 0.0)
    } else {
        (pbr.metallic_factor(), pbr.roughness_factor())
    };
    match pbr
        .metallic_roughness_texture()
        .and_then(|t| image(t.texture().index()))
    {
        Some(file) if !mirror => {
            let factors = scale([1.0, roughness, metallic, 1.0]);
            let reader = net.texture("MetallicRoughness", &file, "raw", &[factors]);
            net.connect("float", "metallic", &reader, "b");
            net.connect("float", "roughness", &reader, "g");
        }
        _ => {
            net.value("float", "metallic", &metallic.to_string());
            let roughness_map = maps
                .and_then(|m| m.get("roughness"))
                .and_then(|v| v.as_u64());
            match roughness_map
                .and_then(|t| image(t as usize))
                .filter(|_| !mirror)
            {
                Some(file) => {
                    let reader = net.texture("Roughness", &file, "raw", &[]);
                    net.connect("float", "roughness", &reader, "r");
                }
                None => net.value("float", "roughness", &roughness.to_string()),
            }
        }
    }
    if let Some(file) = m
        .occlusion_texture()
        .and_then(|t| image(t.texture().index()))
    {
        let reader = net.texture("Occlusion", &file, "raw", &[]);
        net.connect("float", "occlusion", &reader, "r");
    }
    if let Some(file) = m
        .emissive_texture()
        .and_then(|t| image(t.texture().index()))
    {
        let [r, g, b] = m.emissive_factor();
        let reader = net.texture("Emission", &file, "sRGB", &[scale([r, g, b, 1.0])]);
        net.connect("color3f", "emissiveColor", &reader, "rgb");
    }
    if let Some(normal) = m.normal_texture() {
        if let Some(file) = image(normal.texture().index()) {
            // Texels `(n + 1) / 2` back to `n`, x and y by the map's scale.
            let (s, b) = (2.0 * normal.scale(), -normal.scale());
            let lines = [
                format!("float4 inputs:scale = ({s}, {s}, 2, 1)"),
                format!("float4 inputs:bias = ({b}, {b}, -1, 0)"),
            ];
            // A terrain tile's map is a window of the terrain's, reached through its own
            // transform from the primvar's UVs.
            let own = crate::scene::gltf_json_uv_transform(
                normal.extension_value("KHR_texture_transform"),
            )?;
            let st = if own == transform {
                net.st.clone()
            } else {
                net.transform("NormalTransform", own)
            };
            let reader = net.texture_at("Normal", &file, "raw", &lines, &st);
            net.connect("normal3f", "normal", &reader, "rgb");
        }
    }
    if let Some(file) = (maps.and_then(|m| m.get("opacity")).and_then(|v| v.as_u64()))
        .and_then(|t| image(t as usize))
    {
        let reader = net.texture("Opacity", &file, "raw", &[]);
        net.connect("float", "opacity", &reader, "r");
    }
    if let Some(file) =
        (maps.and_then(|m| m.get("bump")).and_then(|v| v.as_u64())).and_then(|t| image(t as usize))
    {
        net.custom
            .push(format!("string lodplan_bump = \"{}\"", file.file));
    }
    if let Some(ior) = m.ior() {
        net.value("float", "ior", &ior.to_string());
    }
    Ok(net.finish())
}

/// A texture's image file, relative to the bake, and its sampler's wrap modes (s, t) in USD's
/// tokens.
struct Image {
    file: String,
    wrap: [&'static str; 2],
}

/// A texture reader's `scale` input: its outputs multiplied by `factor` (glTF's factors).
fn scale([r, g, b, a]: [f32; 4]) -> String {
    format!("float4 inputs:scale = ({r}, {g}, {b}, {a})")
}

/// `extras.lodplan` of a material, or an empty object.
fn lodplan_extras(m: &gltf::Material) -> serde_json::Map<String, serde_json::Value> {
    let extras = m.extras().as_ref().map(|raw| raw.get());
    let value: Option<serde_json::Value> = extras.and_then(|e| serde_json::from_str(e).ok());
    value
        .and_then(|v| v.get("lodplan").and_then(|l| l.as_object().cloned()))
        .unwrap_or_default()
}

/// A material's shading network being written: the surface's inputs and the shaders feeding
/// them.
struct Network {
    name: String,
    inputs: Vec<String>,
    shaders: String,
    custom: Vec<String>,
    /// The shader output every texture reads its UVs from.
    st: String,
}

impl Network {
    fn new(name: &str) -> Self {
        let mut net = Self {
            name: name.to_string(),
            inputs: Vec::new(),
            shaders: String::new(),
            custom: Vec::new(),
            st: format!("</World/Materials/{name}/st.outputs:result>"),
        };
        net.shader(
            "st",
            "UsdPrimvarReader_float2",
            &[
                "string inputs:varname = \"st\"".to_string(),
                "float2 outputs:result".to_string(),
            ],
        );
        net
    }

    fn shader(&mut self, name: &str, id: &str, lines: &[String]) {
        let _ = writeln!(
            self.shaders,
            "            def Shader \"{name}\"\n            {{\n                uniform token info:id = \"{id}\""
        );
        for line in lines {
            let _ = writeln!(self.shaders, "                {line}");
        }
        let _ = writeln!(self.shaders, "            }}");
    }

    /// Routes every texture's UVs through the material's UV transform, unless it is the
    /// identity.
    fn uv_transform(&mut self, t: crate::scene::UvTransform) {
        if t != crate::scene::UvTransform::default() {
            self.st = self.transform("Transform", t);
        }
    }

    /// A `UsdTransform2d` named `name` of the primvar's UVs by `t`; returns its output.
    fn transform(&mut self, name: &str, t: crate::scene::UvTransform) -> String {
        let [sx, sy] = t.scale;
        let [ox, oy] = t.offset;
        let source = format!("</World/Materials/{}/st.outputs:result>", self.name);
        self.shader(
            name,
            "UsdTransform2d",
            &[
                format!("float2 inputs:in.connect = {source}"),
                format!("float2 inputs:scale = ({sx}, {sy})"),
                format!("float inputs:rotation = {}", t.rotation_deg),
                format!("float2 inputs:translation = ({ox}, {oy})"),
                "float2 outputs:result".to_string(),
            ],
        );
        format!("</World/Materials/{}/{name}.outputs:result>", self.name)
    }

    /// A `UsdUVTexture` of `image` named `name`, with `extra` inputs (its `scale` and `bias`),
    /// reading the material's UVs; returns the shader's path.
    fn texture(&mut self, name: &str, image: &Image, space: &str, extra: &[String]) -> String {
        let st = self.st.clone();
        self.texture_at(name, image, space, extra, &st)
    }

    /// [`Network::texture`] reading its UVs from `st`.
    fn texture_at(
        &mut self,
        name: &str,
        image: &Image,
        space: &str,
        extra: &[String],
        st: &str,
    ) -> String {
        let [wrap_s, wrap_t] = image.wrap;
        let mut lines = vec![
            format!("asset inputs:file = @{}@", image.file),
            format!("float2 inputs:st.connect = {st}"),
            format!("token inputs:wrapS = \"{wrap_s}\""),
            format!("token inputs:wrapT = \"{wrap_t}\""),
            format!("token inputs:sourceColorSpace = \"{space}\""),
        ];
        lines.extend_from_slice(extra);
        lines.extend(
            [
                "float3 outputs:rgb",
                "float outputs:r",
                "float outputs:g",
                "float outputs:b",
                "float outputs:a",
            ]
            .map(String::from),
        );
        self.shader(name, "UsdUVTexture", &lines);
        format!("</World/Materials/{}/{name}", self.name)
    }

    fn value(&mut self, kind: &str, input: &str, value: &str) {
        self.inputs.push(format!("{kind} inputs:{input} = {value}"));
    }

    fn connect(&mut self, kind: &str, input: &str, shader: &str, output: &str) {
        self.inputs.push(format!(
            "{kind} inputs:{input}.connect = {shader}.outputs:{output}>"
        ));
    }

    fn finish(mut self) -> String {
        let name = &self.name;
        let custom = if self.custom.is_empty() {
            String::new()
        } else {
            format!(
                " (\n            customData = {{\n                {}\n            }}\n        )",
                self.custom.join("\n                ")
            )
        };
        self.inputs
            .push("int inputs:useSpecularWorkflow = 0".to_string());
        let mut text = format!(
            "        def Material \"{name}\"{custom}\n        {{\n            token outputs:surface.connect = </World/Materials/{name}/Surface.outputs:surface>\n"
        );
        let mut surface = self.inputs.clone();
        surface.push("token outputs:surface".to_string());
        self.shader("Surface", "UsdPreviewSurface", &surface);
        text.push_str(&self.shaders);
        text.push_str("        }\n");
        text
    }
}
