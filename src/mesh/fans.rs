//! Fans: the faces around a vertex, connected through the edges they share there. A manifold
//! vertex has one fan (a disc inside, a half-disc on the border); a pinch, where two sheets of
//! surface touch at one point, has several. Subdividing a pinch as one vertex smooths the two
//! sheets into each other, so welding must not make one and validation must name one.

/// Per corner (3 per face, in face order) the fan of its vertex it lies in (0 for the fan of the
/// vertex's first corner, then in order of first corners), and per vertex its number of fans
/// (0 for a vertex no face uses). With `same_fan`, corners whose `same_fan` ids (per face, like
/// `triangles`) are equal count as one fan too: welding passes the file's own vertex ids, so
/// that it undoes only the pinches it made.
pub fn corner_fans(
    vertices: usize,
    triangles: &[[u32; 3]],
    same_fan: Option<&[[u32; 3]]>,
) -> (Vec<u32>, Vec<u32>) {
    let corners = triangles.len() * 3;
    // Two corners of one vertex are in one fan when their faces share an edge there, i.e. the
    // same other end: sort (vertex, other end, corner) and join equal runs.
    let mut spokes: Vec<(u32, u32, u32)> = Vec::with_capacity(2 * corners);
    for (f, t) in triangles.iter().enumerate() {
        for k in 0..3 {
            let corner = (3 * f + k) as u32;
            spokes.push((t[k], t[(k + 1) % 3], corner));
            spokes.push((t[k], t[(k + 2) % 3], corner));
        }
    }
    spokes.sort_unstable();
    let mut parent: Vec<u32> = (0..corners as u32).collect();
    for run in spokes.chunk_by(|a, b| (a.0, a.1) == (b.0, b.1)) {
        for pair in run.windows(2) {
            union(&mut parent, pair[0].2, pair[1].2);
        }
    }
    if let Some(ids) = same_fan {
        let mut by_id: Vec<(u32, u32)> = (ids.iter().flatten().enumerate())
            .map(|(corner, &id)| (id, corner as u32))
            .collect();
        by_id.sort_unstable();
        for run in by_id.chunk_by(|a, b| a.0 == b.0) {
            for pair in run.windows(2) {
                union(&mut parent, pair[0].1, pair[1].1);
            }
        }
    }
    let mut fans = vec![0u32; vertices];
    let mut fan_of_root = vec![u32::MAX; corners];
    let corner_fan = (0..corners)
        .map(|c| {
            let root = find(&mut parent, c as u32) as usize;
            let vertex = triangles[c / 3][c % 3] as usize;
            if fan_of_root[root] == u32::MAX {
                fan_of_root[root] = fans[vertex];
                fans[vertex] += 1;
            }
            fan_of_root[root]
        })
        .collect();
    (corner_fan, fans)
}

/// The first vertex (by index) with more than one fan, and its fan count.
pub fn first_pinch(vertices: usize, triangles: &[[u32; 3]]) -> Option<(usize, u32)> {
    let (_, fans) = corner_fans(vertices, triangles, None);
    fans.iter()
        .enumerate()
        .find(|(_, &n)| n > 1)
        .map(|(v, &n)| (v, n))
}

fn find(parent: &mut [u32], mut x: u32) -> u32 {
    while parent[x as usize] != x {
        let up = parent[parent[x as usize] as usize];
        parent[x as usize] = up;
        x = up;
    }
    x
}

fn union(parent: &mut [u32], a: u32, b: u32) {
    let (a, b) = (find(parent, a), find(parent, b));
    // The smaller root wins, so the result does not depend on the order of joins.
    let (low, high) = (a.min(b), a.max(b));
    parent[high as usize] = low;
}

#[cfg(test)]
mod tests {
    use super::{corner_fans, first_pinch};

    /// Two tetrahedra that share one apex (vertex 0): closed, consistently wound, but pinched.
    fn bowtie() -> Vec<[u32; 3]> {
        let tet = |o: u32| {
            [
                [0, o + 2, o + 1],
                [0, o + 3, o + 2],
                [0, o + 1, o + 3],
                [o + 1, o + 2, o + 3],
            ]
        };
        [tet(0), tet(3)].concat()
    }

    #[test]
    fn a_closed_manifold_has_one_fan_per_vertex() {
        let tet = bowtie()[..4].to_vec();
        let (corner_fan, fans) = corner_fans(4, &tet, None);
        assert_eq!(fans, [1, 1, 1, 1]);
        assert!(corner_fan.iter().all(|&f| f == 0));
        assert_eq!(first_pinch(4, &tet), None);
    }

    #[test]
    fn a_shared_apex_has_two_fans() {
        let (corner_fan, fans) = corner_fans(7, &bowtie(), None);
        assert_eq!(fans, [2, 1, 1, 1, 1, 1, 1]);
        // The apex's corners: the first tetrahedron's in fan 0, the second's in fan 1.
        let apex: Vec<u32> = (0..24)
            .filter(|c| c % 3 == 0 && c / 3 != 3 && c / 3 != 7)
            .map(|c| corner_fan[c])
            .collect();
        assert_eq!(apex, [0, 0, 0, 1, 1, 1]);
        assert_eq!(first_pinch(7, &bowtie()), Some((0, 2)));
    }

    #[test]
    fn an_open_fan_and_an_unused_vertex() {
        // Two triangles around vertex 0 sharing edge 0-2; vertex 4 unused.
        let t = [[0, 1, 2], [0, 2, 3]];
        let (_, fans) = corner_fans(5, &t, None);
        assert_eq!(fans, [1, 1, 1, 1, 0]);
    }

    #[test]
    fn corners_of_one_file_vertex_stay_in_one_fan() {
        // The bowtie as a file wrote it (one apex vertex): not split apart.
        let (_, fans) = corner_fans(7, &bowtie(), Some(&bowtie()));
        assert_eq!(fans[0], 1);
    }
}
