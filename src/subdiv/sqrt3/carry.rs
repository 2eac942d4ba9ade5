//! The edge table of a step's output, from the step's own numbering instead of a sort: a flip
//! knows how its new triangles meet. Every new edge is one of
//! - the flipped edge of an old interior edge (shared by its two new triangles, local 1 of each),
//! - an old boundary edge kept whole (even steps) or its three segments (odd steps),
//! - a spoke from an old face's apex to one of its corners, shared by the triangles of the two
//!   old edges at that corner ([`Layout::left_half`] of one, [`Layout::right_half`] of the other);
//!   a trisected face instead has two edges from its trisection points to its third corner,
//!   shared with its boundary triangle `[p1, p2, x]`.
//!
//! Order: per old edge its flip or boundary segments, then per old face its spokes.

use super::layout::{Layout, Offsets};
use crate::mesh::{EdgeTable, NO_FACE};

/// The edge table of the mesh `layout` numbers, whose triangles are `new_triangles`.
pub(super) fn next_edge_table(layout: &Layout, new_triangles: &[[u32; 3]]) -> EdgeTable {
    let edges = layout.edges;
    let faces = layout.triangles.len();
    let (edge_start, face_start) = if layout.trisects() {
        (
            // Every boundary edge is trisected (three segments), every face with one too.
            Offsets::prefix(
                (0..edges.ends.len()).map(|e| 1 + 2 * edges.is_boundary(e as u32) as u32),
            ),
            Offsets::prefix((0..faces).map(|f| 3 - layout.trisected_side(f).is_some() as u32)),
        )
    } else {
        (Offsets::Stride(1), Offsets::Stride(3))
    };
    let from_edges = edge_start.at(edges.ends.len()) as usize;
    let mut halves = vec![[0u32; 2]; from_edges + face_start.at(faces) as usize];
    let (edge_part, face_part) = halves.split_at_mut(from_edges);
    super::write_by_item(edge_part, edges.ends.len(), &edge_start, |e, out| {
        let first = 3 * layout.triangle_start.at(e);
        if !edges.is_boundary(e as u32) {
            out[0] = [first + 1, first + 4];
        } else if let Some(kb) = layout.trisected_side(edges.faces[e][0] as usize) {
            let f = edges.faces[e][0] as usize;
            out[0] = [layout.right_half(f, (kb + 2) % 3), NO_FACE];
            out[1] = [first, NO_FACE];
            out[2] = [layout.left_half(f, (kb + 1) % 3), NO_FACE];
        } else {
            out[0] = [first, NO_FACE];
        }
    });
    super::write_by_item(face_part, faces, &face_start, |f, out| {
        match layout.trisected_side(f) {
            None => {
                for (k, slot) in out.iter_mut().enumerate() {
                    *slot = [layout.left_half(f, k), layout.right_half(f, (k + 2) % 3)];
                }
            }
            Some(kb) => {
                let boundary = 3 * layout.triangle_start.at(edges.face_edges[f][kb] as usize);
                out[0] = [layout.left_half(f, (kb + 2) % 3), boundary + 2];
                out[1] = [boundary + 1, layout.right_half(f, (kb + 1) % 3)];
            }
        }
    });
    EdgeTable::from_halves(new_triangles, &halves)
}
