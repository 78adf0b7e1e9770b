//! The local nearest-neighbour search of ZoomOut's late steps ([`super::ZoomOutParams::local_from`]):
//! B's vertex adjacency ([`Neighbours`]) and, for every query, an exact search over the vertices
//! within a few edge rings of its previous image instead of over all of B.
//!
//! Same conventions as [`super::knn`]: squared Euclidean distance between a query row and a point
//! row, ties to the lowest point index. The distances are summed in `f64` over the rows' columns,
//! so the chosen point can differ from the `f32` full search's by rounding where two candidates
//! are nearly equidistant.

use super::RefineError;
use crate::cols::col_ref;
use faer::MatRef;

/// The vertex adjacency of a triangle mesh (which vertices share an edge), in compressed rows.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Neighbours {
    /// Vertex `v`'s neighbours are `list[offsets[v]..offsets[v + 1]]`, ascending.
    offsets: Vec<usize>,
    list: Vec<u32>,
}

impl Neighbours {
    /// The adjacency of `faces` (0-based triangles) over `vertices` vertices; an isolated vertex
    /// has no neighbours.
    ///
    /// # Errors
    /// [`RefineError::IndexOutOfRange`] for a face corner at or above `vertices` (`vertex` is the
    /// face's index).
    pub fn from_faces(vertices: usize, faces: &[[u32; 3]]) -> Result<Neighbours, RefineError> {
        let mut pairs: Vec<(u32, u32)> = Vec::with_capacity(6 * faces.len());
        for (f, face) in faces.iter().enumerate() {
            if let Some(&bad) = face.iter().find(|&&v| v as usize >= vertices) {
                return Err(RefineError::IndexOutOfRange {
                    vertex: f,
                    index: bad,
                    vertices,
                });
            }
            for e in 0..3 {
                let (u, v) = (face[e], face[(e + 1) % 3]);
                if u != v {
                    pairs.push((u, v));
                    pairs.push((v, u));
                }
            }
        }
        pairs.sort_unstable();
        pairs.dedup();
        let mut offsets = vec![0usize; vertices + 1];
        for &(u, _) in &pairs {
            offsets[u as usize + 1] += 1;
        }
        for v in 0..vertices {
            offsets[v + 1] += offsets[v];
        }
        let list = pairs.into_iter().map(|(_, v)| v).collect();
        Ok(Neighbours { offsets, list })
    }

    /// The number of vertices.
    pub fn len(&self) -> usize {
        self.offsets.len() - 1
    }

    /// `true` for an adjacency of no vertices.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Vertex `v`'s neighbours, ascending.
    pub fn of(&self, v: usize) -> &[u32] {
        &self.list[self.offsets[v]..self.offsets[v + 1]]
    }
}

/// Queries per parallel chunk of [`nearest_near`].
const CHUNK: usize = 512;

/// For each row `r` of `queries` (`q × d`), the nearest row of `points` (`n × d`, the rows of
/// B's vertices) among the vertices within `rings` edge rings of `previous[r]` (`rings` = 0:
/// `previous[r]` itself), with exact `f64` squared distances; ties to the lowest index.
///
/// # Panics
/// When the column counts differ, `previous` is not one in-range index per query, or
/// `neighbours` is not over `points`' rows.
pub(crate) fn nearest_near(
    queries: MatRef<'_, f64>,
    points: MatRef<'_, f64>,
    previous: &[u32],
    neighbours: &Neighbours,
    rings: usize,
) -> Vec<u32> {
    let (q, d, n) = (queries.nrows(), queries.ncols(), points.nrows());
    assert_eq!(points.ncols(), d, "query dimension");
    assert_eq!(previous.len(), q, "one previous image per query");
    assert_eq!(neighbours.len(), n, "adjacency over the points");
    assert!(
        previous.iter().all(|&p| (p as usize) < n),
        "previous image out of range"
    );
    // Transposed copies: each query and each candidate is then one contiguous column.
    let (qt, pt) = (
        queries.transpose().to_owned(),
        points.transpose().to_owned(),
    );
    let chunks = q.div_ceil(CHUNK);
    let found = crate::par::map_range(chunks, |c| {
        let lo = c * CHUNK;
        let hi = (lo + CHUNK).min(q);
        // `mark[v] == stamp` once `v` is a candidate of the current query.
        let mut mark = vec![u32::MAX; n];
        let (mut ring, mut next, mut cand) = (Vec::new(), Vec::new(), Vec::new());
        (lo..hi)
            .map(|r| {
                let stamp = r as u32;
                let start = previous[r];
                mark[start as usize] = stamp;
                cand.clear();
                cand.push(start);
                ring.clear();
                ring.push(start);
                for _ in 0..rings {
                    next.clear();
                    for &v in &ring {
                        for &u in neighbours.of(v as usize) {
                            if mark[u as usize] != stamp {
                                mark[u as usize] = stamp;
                                next.push(u);
                            }
                        }
                    }
                    cand.extend_from_slice(&next);
                    std::mem::swap(&mut ring, &mut next);
                }
                let x = col_ref(qt.as_ref(), r);
                let mut best = (f64::INFINITY, u32::MAX);
                for &j in &cand {
                    let y = col_ref(pt.as_ref(), j as usize);
                    let dist: f64 = x.iter().zip(y).map(|(a, b)| (a - b) * (a - b)).sum();
                    if dist < best.0 || (dist == best.0 && j < best.1) {
                        best = (dist, j);
                    }
                }
                // A NaN row: keep the previous image.
                if best.1 == u32::MAX {
                    start
                } else {
                    best.1
                }
            })
            .collect::<Vec<u32>>()
    });
    found.into_iter().flatten().collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shapes::icosphere;
    use faer::Mat;

    #[test]
    fn neighbours_of_a_sphere_are_its_edges() {
        let mesh = icosphere(2, 1.0);
        let nb = Neighbours::from_faces(mesh.vertices.len(), &mesh.faces).unwrap();
        assert_eq!(nb.len(), mesh.vertices.len());
        // Euler: a closed triangle mesh has 3F / 2 edges, each listed from both ends.
        let listed: usize = (0..nb.len()).map(|v| nb.of(v).len()).sum();
        assert_eq!(listed, 3 * mesh.faces.len());
        for v in 0..nb.len() {
            let of = nb.of(v);
            assert!(of.windows(2).all(|w| w[0] < w[1]) && !of.contains(&(v as u32)));
            // Symmetric.
            assert!(of.iter().all(|&u| nb.of(u as usize).contains(&(v as u32))));
        }
        let err = Neighbours::from_faces(3, &[[0, 1, 3]]).unwrap_err();
        assert_eq!(
            err,
            RefineError::IndexOutOfRange {
                vertex: 0,
                index: 3,
                vertices: 3
            }
        );
    }

    #[test]
    fn the_local_search_is_the_exact_one_within_its_rings() {
        // Points on a path 0 – 1 – … – 99 in the plane; each query sits on a point.
        let n = 100;
        let faces: Vec<[u32; 3]> = (0..n as u32 - 2).map(|i| [i, i + 1, i + 2]).collect();
        let nb = Neighbours::from_faces(n, &faces).unwrap();
        let points = Mat::from_fn(n, 2, |j, c| if c == 0 { j as f64 } else { 0.0 });
        let target = [10usize, 50, 90];
        let queries = Mat::from_fn(3, 2, |r, c| if c == 0 { target[r] as f64 } else { 0.0 });
        // Previous images 4 vertices off: with 4 rings of ±2 each the target is in reach …
        let previous = [14u32, 46, 94];
        let got = nearest_near(queries.as_ref(), points.as_ref(), &previous, &nb, 2);
        assert_eq!(got, vec![10, 50, 90]);
        // … with 1 ring the nearest reachable vertex, 2 off the previous image.
        let got = nearest_near(queries.as_ref(), points.as_ref(), &previous, &nb, 1);
        assert_eq!(got, vec![12, 48, 92]);
        // 0 rings: the previous image stays.
        let got = nearest_near(queries.as_ref(), points.as_ref(), &previous, &nb, 0);
        assert_eq!(got, previous.to_vec());
        // Ties go to the lowest index: a query halfway between two points.
        let mid = Mat::from_fn(1, 2, |_, c| if c == 0 { 30.5 } else { 0.0 });
        assert_eq!(
            nearest_near(mid.as_ref(), points.as_ref(), &[33], &nb, 3),
            vec![30]
        );
    }
}
