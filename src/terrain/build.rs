//! The planned terrain mesh: every region subdivided to its own level, stitched crack-free,
//! displaced by the height map.
//!
//! Each region's base grid is refined with sqrt(3) in the flat (u, v) domain, independently and
//! in parallel. sqrt(3) trisects boundary edges every second step, so after `L` steps a region
//! border has `3^floor(L/2)` segments per base edge: the finer side's border vertices always
//! include the coarser side's. Stitching then only has to split each coarse border triangle into
//! a fan from its inner vertex through the finer neighbour's extra border vertices. Border
//! vertices are welded by an exact integer key (their position in units of the finest border
//! segment), their (u, v) is recomputed from that key, and every vertex goes through the same
//! `Terrain::position`, so shared vertices are one vertex: no cracks, no T-junctions. Normals
//! are the height field's ([`Terrain::normal`]), so they too agree across borders.

use super::Terrain;
use crate::scene::TriMesh;
use crate::subdiv::{subdivide, Base, EdgeTable, Scheme, Smoothing};
use anyhow::{bail, Result};
use glam::{DVec3, Vec2, Vec3};
use rayon::prelude::*;
use std::collections::HashMap;

/// A displaced terrain mesh with normals and the region of every triangle.
#[derive(Debug, Clone)]
pub struct TerrainMesh {
    pub mesh: TriMesh,
    pub normals: Vec<Vec3>,
    pub triangle_region: Vec<u32>,
}

/// Triangles the terrain will have at `levels` (one per region), before stitching adds its fans:
/// for refusing oversized requests before allocating anything.
pub fn estimate_triangles(terrain: &Terrain, levels: &[u32], scheme: Scheme) -> u64 {
    let per_region = 2 * terrain.cells_per_region[0] as u64 * terrain.cells_per_region[1] as u64;
    levels
        .iter()
        .map(|&l| per_region.saturating_mul(scheme.triangles_per_base_triangle(l)))
        .fold(0u64, u64::saturating_add)
}

/// One region after subdivision, in the flat domain.
struct RegionMesh {
    uv: Vec<DVec3>,
    triangles: Vec<[u32; 3]>,
    /// Boundary edges `[a, b]`, directed as their triangle runs.
    border: Vec<[u32; 2]>,
}

/// Builds the terrain at one level per region (`levels[r]` for region `r`) of `scheme`.
pub fn build_terrain_mesh(
    terrain: &Terrain,
    levels: &[u32],
    scheme: Scheme,
) -> Result<TerrainMesh> {
    if scheme == Scheme::Sqrt3Openmesh {
        // Seen on a flat unit square: after two steps no boundary vertex is left on y = 0.
        bail!(
            "scheme sqrt3-openmesh cannot build terrains: OpenMesh's Sqrt3T relaxes boundary \
             vertices, so region borders leave their lines and cannot be stitched; use sqrt3 \
             (the same scheme, native) for terrains and sqrt3-openmesh for `lodplan subdivide`"
        );
    }
    let border_segments = |level: u32| scheme.border_segments(level);
    let region_count = (terrain.regions[0] * terrain.regions[1]) as usize;
    assert_eq!(levels.len(), region_count, "one level per region");
    let regions: Vec<RegionMesh> = (0..region_count as u32)
        .into_par_iter()
        .map(|r| {
            let (p, t, corners) = terrain.base_region(r);
            let base = Base {
                positions: &p,
                triangles: &t,
                sharp_corners: &corners,
            };
            let (uv, triangles) = subdivide(scheme, &base, levels[r as usize], Smoothing::Flat)?;
            let edges = EdgeTable::new(&triangles)?;
            let border = (0..edges.ends.len())
                .filter(|&e| edges.is_boundary(e as u32))
                .map(|e| edges.ends[e])
                .collect();
            Ok(RegionMesh {
                uv,
                triangles,
                border,
            })
        })
        .collect::<Result<_>>()?;

    let finest = border_segments(levels.iter().copied().max().unwrap_or(0));
    let [nx, nz] = terrain.base_cells().map(|n| n as i64);
    let key_of = |p: DVec3| {
        (
            (p.x * (nx * finest) as f64).round() as i64,
            (p.y * (nz * finest) as f64).round() as i64,
        )
    };
    let uv_of_key = |(kx, kz): (i64, i64)| {
        Vec2::new(
            (kx as f64 / (nx * finest) as f64) as f32,
            (kz as f64 / (nz * finest) as f64) as f32,
        )
    };
    // The region containing a point given in doubled key units (so that half a key unit, a
    // point just off a grid line, is representable).
    let [rx, rz] = terrain.regions.map(|n| n as i64);
    let [cx2, cz2] = terrain.cells_per_region.map(|n| 2 * n as i64 * finest);
    let region_at_doubled = |(kx, kz): (i64, i64)| -> Option<usize> {
        let (i, j) = (kx.div_euclid(cx2), kz.div_euclid(cz2));
        ((0..rx).contains(&i) && (0..rz).contains(&j)).then(|| (j * rx + i) as usize)
    };

    let mut uvs: Vec<Vec2> = Vec::new();
    let mut welded: HashMap<(i64, i64), u32> = HashMap::new();
    let mut triangles = Vec::new();
    let mut triangle_region = Vec::new();
    // Pass 1, weld: border vertices by key, interior vertices are their region's alone. All
    // regions first, so that a region can find its finer neighbours' border vertices.
    let globals: Vec<Vec<u32>> = regions
        .iter()
        .map(|region| {
            let mut on_border = vec![false; region.uv.len()];
            for &[a, b] in &region.border {
                on_border[a as usize] = true;
                on_border[b as usize] = true;
            }
            region
                .uv
                .iter()
                .zip(&on_border)
                .map(|(&p, &border)| {
                    let mut push = |uv: Vec2| {
                        uvs.push(uv);
                        uvs.len() as u32 - 1
                    };
                    if border {
                        let key = key_of(p);
                        *welded.entry(key).or_insert_with(|| push(uv_of_key(key)))
                    } else {
                        push(Vec2::new(p.x as f32, p.y as f32))
                    }
                })
                .collect()
        })
        .collect();
    // Pass 2, stitch and emit.
    for (r, region) in regions.iter().enumerate() {
        let global = &globals[r];
        // Per border segment of this region, the keys of its points: its ends, and the finer
        // neighbour's border vertices between them.
        let own = border_segments(levels[r]);
        let mut segment_points: HashMap<[u32; 2], Vec<(i64, i64)>> = HashMap::new();
        for &[a, b] in &region.border {
            let (ka, kb) = (key_of(region.uv[a as usize]), key_of(region.uv[b as usize]));
            let mid = (ka.0 + kb.0, ka.1 + kb.1);
            let across = if ka.0 == kb.0 { (1, 0) } else { (0, 1) };
            let neighbour = [1i64, -1]
                .into_iter()
                .filter_map(|s| region_at_doubled((mid.0 + s * across.0, mid.1 + s * across.1)))
                .find(|&n| n != r);
            let pieces = match neighbour {
                Some(n) if border_segments(levels[n]) > own => border_segments(levels[n]) / own,
                _ => 1,
            };
            let points = (0..pieces)
                .map(|i| {
                    (
                        ka.0 + (kb.0 - ka.0) * i / pieces,
                        ka.1 + (kb.1 - ka.1) * i / pieces,
                    )
                })
                .collect();
            segment_points.insert([a, b], points);
        }
        for tri in &region.triangles {
            // The triangle's outline, corner by corner, with inserted border points.
            let mut outline = Vec::with_capacity(3);
            let mut split_sides = Vec::new();
            for k in 0..3 {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                match segment_points.get(&[a, b]) {
                    Some(points) if points.len() > 1 => {
                        split_sides.push(k);
                        outline.extend(points.iter().map(|key| welded[key]));
                    }
                    _ => outline.push(global[a as usize]),
                }
            }
            let mut emit = |t: [u32; 3]| {
                triangles.push(t);
                triangle_region.push(r as u32);
            };
            match split_sides.as_slice() {
                [] => emit(tri.map(|v| global[v as usize])),
                // Points on one side: a fan from the opposite corner over the outline's pieces
                // (the two sides at the apex are the fan's own edges).
                [k] => {
                    let apex = global[tri[(k + 2) % 3] as usize];
                    let n = outline.len();
                    for i in 0..n {
                        let (a, b) = (outline[i], outline[(i + 1) % n]);
                        if a != apex && b != apex {
                            emit([a, b, apex]);
                        }
                    }
                }
                // Points on several sides (a one-triangle-wide region corner): a fan from the
                // centroid, which sees every outline point.
                _ => {
                    let centre = tri.iter().map(|&v| region.uv[v as usize]).sum::<DVec3>() / 3.0;
                    uvs.push(Vec2::new(centre.x as f32, centre.y as f32));
                    let c = uvs.len() as u32 - 1;
                    let n = outline.len();
                    for i in 0..n {
                        emit([outline[i], outline[(i + 1) % n], c]);
                    }
                }
            }
        }
    }

    let positions: Vec<Vec3> = uvs.par_iter().map(|&uv| terrain.position(uv)).collect();
    // The continuous surface's normals, not the facets': a coarse region is shaded like a fine
    // one wherever its positions agree with the surface.
    let normals: Vec<Vec3> = uvs.par_iter().map(|&uv| terrain.normal(uv)).collect();
    Ok(TerrainMesh {
        mesh: TriMesh {
            positions,
            uvs: Some(uvs),
            triangles,
        },
        normals,
        triangle_region,
    })
}
