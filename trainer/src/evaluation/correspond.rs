//! Colouring a correspondence: per-vertex colours for two meshes so that matched vertices share a
//! colour (the `--ply` output of `lbssd match`, `lbssd correspond` and the demos). The text file is
//! `crate::formats::correspondence`.

use crate::geometry::mesh::Mesh;
use lbssd_core::Match;

/// A smooth colour per vertex of `mesh` from its position: each coordinate normalised to the
/// bounding box becomes one RGB channel (so neighbouring vertices get similar colours).
pub fn position_colors(mesh: &Mesh) -> Vec<[u8; 3]> {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for v in &mesh.vertices {
        for k in 0..3 {
            lo[k] = lo[k].min(v[k]);
            hi[k] = hi[k].max(v[k]);
        }
    }
    mesh.vertices
        .iter()
        .map(|v| {
            let mut c = [0u8; 3];
            for k in 0..3 {
                let t = if hi[k] > lo[k] {
                    (v[k] - lo[k]) / (hi[k] - lo[k])
                } else {
                    0.5
                };
                c[k] = (40.0 + 215.0 * t).round() as u8;
            }
            c
        })
        .collect()
}

/// Colours for a pair: A by position ([`position_colors`]), and each vertex `j` of B by the colour
/// of its match `b_to_a[j]` on A, so matched vertices share a colour. A match index outside A
/// gives grey.
pub fn pair_colors(a: &Mesh, b_to_a: &[Match]) -> (Vec<[u8; 3]>, Vec<[u8; 3]>) {
    let ca = position_colors(a);
    let cb = b_to_a
        .iter()
        .map(|m| ca.get(m.index as usize).copied().unwrap_or([128, 128, 128]))
        .collect();
    (ca, cb)
}

/// Colours for a map `A → B` (one vertex of B per vertex of A): B by position
/// ([`position_colors`]), and each vertex `i` of A by the colour of its image `a_to_b[i]`, so
/// matched vertices share a colour. An image outside B gives grey.
pub fn map_colors(a_to_b: &[u32], b: &Mesh) -> (Vec<[u8; 3]>, Vec<[u8; 3]>) {
    let cb = position_colors(b);
    let ca = a_to_b
        .iter()
        .map(|&j| cb.get(j as usize).copied().unwrap_or([128, 128, 128]))
        .collect();
    (ca, cb)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formats::correspondence::write_correspondence;

    #[test]
    fn correspondence_file_and_colors() {
        let a = crate::geometry::shapes::icosphere(1, 1.0);
        let identity: Vec<Match> = (0..a.vertices.len() as u32)
            .map(|i| Match {
                distance: i % 3,
                index: i,
            })
            .collect();
        let (ca, cb) = pair_colors(&a, &identity);
        assert_eq!(ca, cb);
        assert!(ca.iter().all(|c| c.iter().all(|v| *v >= 40)));
        let dir = std::env::temp_dir().join(format!("lbssd-corr-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("corr.txt");
        write_correspondence(&p, &identity[..3]).unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "0 0\n1 1\n2 2\n");
        std::fs::remove_dir_all(&dir).ok();
        let off = [Match {
            distance: 0,
            index: 10_000,
        }];
        assert_eq!(pair_colors(&a, &off).1, vec![[128, 128, 128]]);
    }
}
