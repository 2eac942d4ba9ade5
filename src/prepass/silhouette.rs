//! Terrain outlines: the pixels where a terrain ends against the sky or covers farther ground.
//!
//! There a position error moves an edge of full contrast (terrain against sky, a near ridge
//! against the far ground behind it), where inside the ground the same error only slides a
//! smooth, normal-mapped shading over itself. Measured on the ground fixture in Cycles, the
//! outline held 85-88 % of a plan's squared image error in 1 % of its pixels. So every raster
//! pixel of a terrain on its outline gives its leaf one more footprint, source
//! [`Source::Silhouette`], of `silhouette_error` times its own width: the outline is held to
//! that fraction of the plan's pixel error.
//!
//! A pixel is on the outline when a neighbour (of four) shows nothing, or shows another
//! surface that lies [`DEPTH_JUMP`] times as far (the world width of a pixel grows with its
//! depth) and is not the same terrain's next leaf (which continues the surface). Far ground
//! seen at a grazing angle has leaves narrower than a pixel, so that neighbouring pixels fall
//! on leaves apart without any cover between them: the jump tells them from an edge (there the
//! depth grows by a few per cent a pixel). The outline is read from the raster's ids and
//! footprints alone, so both backends find the same one.

use super::{Footprints, Frame, Source};
use crate::scene::{Geometry, Scene};

/// How much farther the surface beside an outline lies, at least: continuous ground seen at a
/// grazing angle `g` grows by `1 + alpha / tan(g)` a raster pixel of angle `alpha` (1.04 at 5
/// degrees in 270 rows of a 45 degree field), the ground behind a ridge by far more.
const DEPTH_JUMP: f32 = 1.5;

/// The outline footprints of one view's opaque `frame`.
pub fn silhouettes(scene: &Scene, frame: &Frame, silhouette_error: f32) -> Footprints {
    let leaves_across: Vec<Option<u32>> = (scene.objects.iter())
        .map(|o| match &o.geometry {
            Geometry::Terrain(t) => Some(t.leaves[0]),
            Geometry::Mesh(_) => None,
        })
        .collect();
    outline(&leaves_across, frame, silhouette_error)
}

/// [`silhouettes`] of a scene whose objects are terrains `leaves_across` leaves wide (`None`
/// for a mesh), in scene order.
fn outline(leaves_across: &[Option<u32>], frame: &Frame, silhouette_error: f32) -> Footprints {
    let mut out = Footprints::new(Source::Silhouette);
    let (w, h) = (frame.width as usize, frame.height as usize);
    let across = |object: u32| {
        let o = (object as usize).checked_sub(1)?;
        leaves_across.get(o).copied().flatten()
    };
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            let [object, leaf] = frame.ids[i];
            let Some(across) = across(object) else {
                continue;
            };
            let sigma = frame.world_footprint[i][0];
            if !(sigma.is_finite() && sigma > 0.0) {
                continue;
            }
            // The same terrain's leaf or one of its eight neighbours: the surface goes on.
            let continues = |other: [u32; 2]| {
                let (a, b) = (leaf, other[1]);
                other[0] == object
                    && (a % across).abs_diff(b % across) <= 1
                    && (a / across).abs_diff(b / across) <= 1
            };
            let neighbours = [
                (x > 0).then(|| i - 1),
                (x + 1 < w).then(|| i + 1),
                (y > 0).then(|| i - w),
                (y + 1 < h).then(|| i + w),
            ];
            let on_outline = neighbours.into_iter().flatten().any(|n| {
                let other = frame.ids[n];
                other[0] == 0
                    || (!continues(other) && frame.world_footprint[n][0] > DEPTH_JUMP * sigma)
            });
            if on_outline {
                let s = sigma * silhouette_error;
                out.push([object, leaf], [0.0; 4], [s, s]);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 6x4 frame of one terrain (object 1, 4 leaves across) under a row of sky: every pixel
    /// on leaf 0 at footprint 1.0, but the bottom row, on leaf 10 (two rows down, not a
    /// neighbour) nearer (0.5), except its last pixel, on leaf 4 (leaf 0's neighbour) farther.
    fn frame() -> Frame {
        let mut f = Frame::empty(6, 4);
        for y in 1..4 {
            for x in 0..6 {
                let i = y * 6 + x;
                f.ids[i] = [1, 0];
                f.world_footprint[i] = [1.0, 1.0];
            }
        }
        for x in 0..6 {
            let i = 3 * 6 + x;
            f.ids[i] = [1, 10];
            f.world_footprint[i] = [0.5, 0.5];
        }
        f.ids[23] = [1, 4];
        f.world_footprint[23] = [2.0, 2.0];
        f
    }

    #[test]
    fn outlines_are_the_sky_line_and_the_nearer_side_of_a_fold() {
        let found = outline(&[Some(4)], &frame(), 0.25);
        assert_eq!(found.source, Source::Silhouette);
        let mut pixels: Vec<([u32; 2], [f32; 2])> = (found.ids.iter().copied())
            .zip(found.world_footprint.iter().copied())
            .collect();
        pixels.sort_by(|a, b| a.partial_cmp(b).unwrap());
        // Row 1 under the sky: six pixels of leaf 0 at a quarter of 1.0. Row 2 borders the
        // nearer leaf 10 (it is the one farther: not an outline). Row 3: leaf 10's five
        // pixels cover farther ground above them; the last pixel, leaf 4, continues leaf 0
        // and is farther than its neighbour of leaf 10.
        let mut expected = vec![([1, 0], [0.25, 0.25]); 6];
        expected.extend(vec![([1, 10], [0.125, 0.125]); 5]);
        assert_eq!(pixels, expected);
    }

    #[test]
    fn ground_a_few_per_cent_farther_is_no_outline_whatever_its_leaf() {
        // Two rows of far, grazing ground: the nearer row on leaf 8, the farther on leaf 0, two
        // leaves apart (narrower than a pixel) but barely farther: no cover between them.
        let mut f = Frame::empty(3, 2);
        for x in 0..3 {
            f.ids[x] = [1, 0];
            f.world_footprint[x] = [1.0, 1.0];
            f.ids[3 + x] = [1, 8];
            f.world_footprint[3 + x] = [0.95, 0.95];
        }
        assert!(outline(&[Some(4)], &f, 0.5).is_empty());
        // Behind a ridge: the same two leaves, the far one twice as far.
        for x in 0..3 {
            f.world_footprint[3 + x] = [0.5, 0.5];
        }
        let found = outline(&[Some(4)], &f, 0.5);
        assert_eq!(found.ids, vec![[1, 8]; 3]);
    }

    #[test]
    fn meshes_and_other_objects_have_no_outline_of_their_own() {
        // The same frame as a mesh: nothing.
        assert!(outline(&[None], &frame(), 0.25).is_empty());
        // A mesh (object 2) nearer than the terrain around it, at pixels 7 and 13 (column 1,
        // rows 1 and 2): the terrain it covers is not an outline. Left: row 1 less pixel 7
        // (five) and row 3 less pixel 19, whose only other surface is the mesh (four).
        let mut f = frame();
        for i in [7, 13] {
            f.ids[i] = [2, 0];
            f.world_footprint[i] = [0.1, 0.1];
        }
        let found = outline(&[Some(4), None], &f, 0.5);
        assert!(found.ids.iter().all(|&[o, _]| o == 1));
        assert_eq!(found.len(), 9);
    }
}
