//! Every region's border segments by the grid line they lie on: which points other regions put
//! on a segment (a finer neighbour's, a smaller neighbour's corner), for the stitch's fans.

use super::weld::{Key, KeyHashing, Segment};
use std::collections::HashMap;

/// Every border segment's ends, by the grid line they lie on: for finding the points that other
/// regions put on a border segment. A vertex is listed on the lines of its own segments only,
/// which is enough: a point strictly inside another region's segment lies on a segment of its
/// own along the same line (a partition's regions do not overlap).
#[derive(Default)]
pub(super) struct BorderLines {
    /// Per `kz`, the sorted `kx` of the segment ends on that line of constant v.
    along_u: HashMap<i64, Vec<i64>, KeyHashing>,
    /// Per `kx`, the sorted `kz` of the segment ends on that line of constant u.
    along_v: HashMap<i64, Vec<i64>, KeyHashing>,
}

impl BorderLines {
    /// The lines of `segments` (every border segment of every region), each `[a, b]`.
    pub fn of_segments(segments: &[[Key; 2]]) -> Self {
        let mut lines = Self::default();
        let mut side = Vec::new();
        for run in segments.chunk_by(|p, q| line_of(*p) == line_of(*q)) {
            let (along_u, at) = line_of(run[0]);
            let (lines, along): (_, fn(&Key) -> i64) = match along_u {
                true => (&mut lines.along_u, |k| k.0),
                false => (&mut lines.along_v, |k| k.1),
            };
            // A run (a region's side: every inner point twice) is sorted and deduplicated on
            // its own, so a line is left as a few ascending runs, which a stable sort merges
            // rather than sorting every point again.
            side.clear();
            side.extend(run.iter().flatten().map(along));
            side.sort_unstable();
            side.dedup();
            lines.entry(at).or_default().extend_from_slice(&side);
        }
        for line in lines.along_u.values_mut().chain(lines.along_v.values_mut()) {
            line.sort();
            line.dedup();
        }
        lines
    }

    /// Per segment of one region's `border` that other regions' border vertices split, its
    /// points ([`Self::points_from`]). Consecutive segments on one line (a lattice region's
    /// side) are first checked together: when the line holds nothing in their span but their
    /// own ends, none of them is split, found with two searches for the side instead of two per
    /// segment.
    pub fn split_segments(&self, border: &[Segment]) -> HashMap<[u32; 2], Vec<Key>, KeyHashing> {
        let mut split = HashMap::default();
        for run in border.chunk_by(|(_, p), (_, q)| line_of(*p) == line_of(*q)) {
            if self.holds_only_its_ends(run) {
                continue;
            }
            let points = run
                .iter()
                .filter_map(|&(edge, [a, b])| Some((edge, self.points_from(a, b)?)));
            split.extend(points);
        }
        split
    }

    /// Whether the line of `run` (segments on one line) holds no point in the run's span but
    /// the run's own ends: then no segment of the run has a point strictly inside. A region's
    /// border segments do not overlap, so `n` of them in `k` chains have `n + k` ends, all on
    /// the line: `n + 1` points in the span means one chain and nothing else.
    pub fn holds_only_its_ends(&self, run: &[Segment]) -> bool {
        let (along_u, at) = line_of(run[0].1);
        let (lo, hi) = span(run, along_u);
        let lines = if along_u {
            &self.along_u
        } else {
            &self.along_v
        };
        let Some(line) = lines.get(&at) else {
            return false;
        };
        let inside = line.partition_point(|&k| k <= hi) - line.partition_point(|&k| k < lo);
        inside == run.len() + 1
    }

    /// The points of the segment from `a` to `b` (on a line of constant u or v): `a`, then every
    /// border vertex strictly between them, in order from `a`; `b` is the next segment's. None
    /// when nothing lies between them (most segments: nothing to allocate for them).
    pub fn points_from(&self, a: Key, b: Key) -> Option<Vec<Key>> {
        // `along_u` keys a line by its kz and holds kx; `along_v` the other way round.
        let along_u = a.1 == b.1;
        debug_assert!(along_u || a.0 == b.0, "region borders run along u or v");
        let (lines, at, from, to) = if along_u {
            (&self.along_u, a.1, a.0, b.0)
        } else {
            (&self.along_v, a.0, a.1, b.1)
        };
        let point = |along: i64| if along_u { (along, at) } else { (at, along) };
        let line = lines.get(&at)?;
        let (lo, hi) = (from.min(to), from.max(to));
        let inner = &line[line.partition_point(|&k| k <= lo)..line.partition_point(|&k| k < hi)];
        if inner.is_empty() {
            return None;
        }
        let mut points = Vec::with_capacity(inner.len() + 1);
        points.push(a);
        if from < to {
            points.extend(inner.iter().map(|&k| point(k)));
        } else {
            points.extend(inner.iter().rev().map(|&k| point(k)));
        }
        Some(points)
    }
}

/// The line a border segment lies on: along u (constant v, keyed by its `kz`) or along v
/// (constant u, keyed by its `kx`).
pub(super) fn line_of([a, b]: [Key; 2]) -> (bool, i64) {
    if a.1 == b.1 {
        (true, a.1)
    } else {
        (false, a.0)
    }
}

/// The least and greatest coordinate along their line of `run`'s ends (segments along u when
/// `along_u`, else along v).
pub(super) fn span(run: &[Segment], along_u: bool) -> (i64, i64) {
    let along = |k: Key| if along_u { k.0 } else { k.1 };
    (run.iter().flat_map(|&(_, ends)| ends.map(along)))
        .fold((i64::MAX, i64::MIN), |(lo, hi), k| (lo.min(k), hi.max(k)))
}

#[cfg(test)]
mod tests {
    use super::BorderLines;
    use crate::terrain::weld::Segment;

    #[test]
    fn only_the_segments_another_region_splits_are_listed() {
        // Region A's top side along v = 0 from u = 0 to 6 in segments of 2, directed right to
        // left as a lattice region's bottom side runs; then its right side (u = 6). Beyond
        // A's top, region B has the same points on [0, 4] and region C halves A's last
        // segment (a point at 5).
        let a: Vec<Segment> = vec![
            ([1, 0], [(2, 0), (0, 0)]),
            ([2, 1], [(4, 0), (2, 0)]),
            ([3, 2], [(6, 0), (4, 0)]),
            ([3, 4], [(6, 0), (6, 2)]),
        ];
        let others = [
            [(0, 0), (2, 0)],
            [(2, 0), (4, 0)],
            [(4, 0), (5, 0)],
            [(5, 0), (6, 0)],
        ];
        let ends: Vec<_> = a.iter().map(|s| s.1).chain(others).collect();
        let lines = BorderLines::of_segments(&ends);
        let split = lines.split_segments(&a);
        assert_eq!(split.len(), 1, "{split:?}");
        assert_eq!(split[&[3, 2]], vec![(6, 0), (5, 0)]);
        // Without C, A's side holds only its own ends: nothing is split.
        let lines = BorderLines::of_segments(&ends[..6]);
        assert!(lines.split_segments(&a).is_empty());
        // Segments with a gap (2 to 4, where B's point 3 lies) hold more ends than one chain:
        // looked at one by one, neither holds the point.
        let gap: Vec<Segment> = vec![([1, 0], [(2, 0), (0, 0)]), ([3, 2], [(6, 0), (4, 0)])];
        let ends: Vec<_> = (gap.iter().map(|s| s.1))
            .chain([[(2, 0), (3, 0)], [(3, 0), (4, 0)]])
            .collect();
        let lines = BorderLines::of_segments(&ends);
        assert!(lines.split_segments(&gap).is_empty());
    }

    #[test]
    fn a_segment_holds_the_border_vertices_strictly_between_its_ends_in_order() {
        // A coarse segment along u from (0, 3) to (6, 3), with a finer neighbour's segments
        // ending at kx = 2 and 4 on it, one point off the segment (kx = 8) and a segment on
        // another line.
        let lines = BorderLines::of_segments(&[
            [(0, 3), (6, 3)],
            [(0, 3), (2, 3)],
            [(2, 3), (4, 3)],
            [(4, 3), (6, 3)],
            [(6, 3), (8, 3)],
            [(2, 5), (4, 5)],
        ]);
        assert_eq!(
            lines.points_from((0, 3), (6, 3)),
            Some(vec![(0, 3), (2, 3), (4, 3)])
        );
        // Run backwards, the points come from the other end.
        assert_eq!(
            lines.points_from((6, 3), (0, 3)),
            Some(vec![(6, 3), (4, 3), (2, 3)])
        );
        // Along v, on a line that holds only the segment's own ends: nothing splits it.
        let lines = BorderLines::of_segments(&[[(2, 3), (2, 5)], [(2, 5), (4, 5)]]);
        assert_eq!(lines.points_from((2, 5), (2, 3)), None);
        // A line nobody's segment lies on.
        assert_eq!(lines.points_from((7, 1), (7, 3)), None);
    }
}
