//! glTF mesh primitives into world-space triangle meshes, one object per primitive instance.

use super::materials::ImportedMaterial;
use super::{for_each_node, node_label};
use crate::mesh::TriMesh;
use anyhow::{bail, Context, Result};
use glam::{Mat4, Vec2, Vec3};
use gltf::accessor::{DataType, DataType::*, Dimensions};
use gltf::mesh::Mode;
use gltf::Semantic;
use std::collections::BTreeSet;

/// Every triangle primitive of every mesh node of the default scene: its name
/// (`<object>/<node>`, `#k` per primitive when a mesh has several), its material (the untextured
/// default, last in `materials`, when it names none) and its world-space mesh.
pub(super) fn import(
    document: &gltf::Document,
    buffers: &[gltf::buffer::Data],
    object: &str,
    transform: Mat4,
    materials: &[ImportedMaterial],
) -> Result<Vec<(String, usize, TriMesh)>> {
    let mut objects = Vec::new();
    let mut names = BTreeSet::new();
    for_each_node(document, transform, |node, world| {
        let Some(mesh) = node.mesh() else {
            return Ok(());
        };
        let base = node
            .name()
            .map_or(format!("node {}", node.index()), str::to_string);
        let mut base = format!("{object}/{base}");
        if !names.insert(base.clone()) {
            base = format!("{base}~{}", node.index());
            names.insert(base.clone());
        }
        let count = mesh.primitives().len();
        for primitive in mesh.primitives() {
            let material = primitive.material().index().unwrap_or(materials.len() - 1);
            let what = format!(
                "{}, mesh {} primitive {}",
                node_label(node),
                mesh.index(),
                primitive.index()
            );
            let mesh = primitive_mesh(&primitive, buffers, world, &materials[material])
                .with_context(|| what.clone())?;
            let name = if count > 1 {
                format!("{base}#{}", primitive.index())
            } else {
                base.clone()
            };
            objects.push((name, material, mesh));
        }
        Ok(())
    })?;
    Ok(objects)
}

fn primitive_mesh(
    primitive: &gltf::Primitive,
    buffers: &[gltf::buffer::Data],
    world: Mat4,
    material: &ImportedMaterial,
) -> Result<TriMesh> {
    if primitive.mode() != Mode::Triangles {
        bail!(
            "mode {:?}: lodplan plans triangle lists only",
            primitive.mode()
        );
    }
    for (semantic, accessor) in primitive.attributes() {
        check_accessor(&accessor, buffers).with_context(|| format!("attribute {semantic:?}"))?;
    }
    if let Some(indices) = primitive.indices() {
        check_accessor(&indices, buffers).context("indices")?;
        check_format(&indices, &[U8, U16, U32], Dimensions::Scalar).context("indices")?;
    }
    if let Some(positions) = primitive.get(&Semantic::Positions) {
        check_format(&positions, &[F32], Dimensions::Vec3).context("attribute POSITION")?;
    }
    if let Some(uvs) = primitive.get(&Semantic::TexCoords(material.uv_set)) {
        check_format(&uvs, &[U8, U16, F32], Dimensions::Vec2)
            .with_context(|| format!("attribute TEXCOORD_{}", material.uv_set))?;
    }
    let reader = primitive.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
    let positions: Vec<Vec3> = reader
        .read_positions()
        .context("has no POSITION attribute")?
        .map(|p| world.transform_point3(Vec3::from(p)))
        .collect();
    if let Some(bad) = positions.iter().position(|p| !p.is_finite()) {
        bail!("vertex {bad}: its world position is not finite");
    }
    let n = positions.len() as u32;
    let indices: Vec<u32> = match reader.read_indices() {
        Some(i) => i.into_u32().collect(),
        None => (0..n).collect(),
    };
    if !indices.len().is_multiple_of(3) {
        bail!("{} indices do not make whole triangles", indices.len());
    }
    if let Some(bad) = indices.iter().find(|&&i| i >= n) {
        bail!("index {bad} is past the {n} vertices");
    }
    // A mirroring matrix turns counter-clockwise faces clockwise: reverse them back.
    let mirrored = world.determinant() < 0.0;
    let triangles = indices
        .chunks_exact(3)
        .map(|t| {
            if mirrored {
                [t[0], t[2], t[1]]
            } else {
                [t[0], t[1], t[2]]
            }
        })
        .collect();
    let textured = !material.material.slots.is_empty();
    let uvs = match reader.read_tex_coords(material.uv_set) {
        Some(uv) => {
            let uvs: Vec<Vec2> = uv.into_f32().map(|[u, v]| Vec2::new(u, 1.0 - v)).collect();
            if uvs.len() != positions.len() {
                bail!(
                    "TEXCOORD_{} has {} entries for {n} vertices",
                    material.uv_set,
                    uvs.len()
                );
            }
            if let Some(bad) = uvs.iter().position(|t| !t.is_finite()) {
                bail!(
                    "vertex {bad}: its TEXCOORD_{} is not finite",
                    material.uv_set
                );
            }
            Some(uvs)
        }
        None if textured => bail!(
            "has no TEXCOORD_{}, but its material {:?} is textured",
            material.uv_set,
            material.material.name
        ),
        None => None,
    };
    Ok(TriMesh {
        positions,
        uvs,
        triangles,
    })
}

/// Fails unless `accessor` holds `dimensions` of one of `types`, what glTF allows for the
/// attribute (the `gltf` crate's readers assume it, and panic on anything else: found by fuzzing).
fn check_format(
    accessor: &gltf::Accessor,
    types: &[DataType],
    dimensions: Dimensions,
) -> Result<()> {
    let (t, d) = (accessor.data_type(), accessor.dimensions());
    if !types.contains(&t) || d != dimensions {
        bail!(
            "accessor {} holds {d:?} of {t:?}, where glTF allows {dimensions:?} of {types:?}",
            accessor.index()
        );
    }
    Ok(())
}

/// Fails unless every element of `accessor` lies inside its buffer view and the view inside its
/// buffer (the reader would otherwise stop short or read past them).
fn check_accessor(accessor: &gltf::Accessor, buffers: &[gltf::buffer::Data]) -> Result<()> {
    let Some(view) = accessor.view() else {
        bail!(
            "accessor {} has no buffer view (sparse-only accessors are not read)",
            accessor.index()
        );
    };
    let buffer = buffers
        .get(view.buffer().index())
        .with_context(|| format!("buffer {} does not exist", view.buffer().index()))?;
    if view.offset() + view.length() > buffer.len() {
        bail!(
            "buffer view {} ({} bytes at {}) lies outside buffer {} ({} bytes)",
            view.index(),
            view.length(),
            view.offset(),
            view.buffer().index(),
            buffer.len()
        );
    }
    let element = accessor.size();
    let stride = view.stride().unwrap_or(element);
    let needed = match accessor.count() {
        0 => 0,
        c => accessor.offset() + stride * (c - 1) + element,
    };
    if needed > view.length() {
        bail!(
            "accessor {} ({} elements of {element} bytes from offset {}) is out of range of buffer view {} ({} bytes)",
            accessor.index(),
            accessor.count(),
            accessor.offset(),
            view.index(),
            view.length()
        );
    }
    if accessor.sparse().is_some() {
        bail!(
            "accessor {} is sparse, which lodplan does not read",
            accessor.index()
        );
    }
    Ok(())
}
