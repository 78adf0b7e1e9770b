//! Small 3-vector arithmetic on `[f64; 3]` shared by the mesh code (decimation, heat geodesics,
//! the orientation cue). Crate-private: public APIs take and return plain arrays.

/// `a − b`.
pub(crate) fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// The cross product `a × b` (right-handed).
pub(crate) fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// The dot product.
pub(crate) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The Euclidean norm.
pub(crate) fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

/// A triangle's unnormalised normal `(p₁ − p₀) × (p₂ − p₀)`: counter-clockwise corners give the
/// side they are seen counter-clockwise from; its length is twice the area.
pub(crate) fn triangle_normal(p: [[f64; 3]; 3]) -> [f64; 3] {
    cross(sub(p[1], p[0]), sub(p[2], p[0]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn right_handed_and_twice_the_area() {
        assert_eq!(cross([1.0, 0.0, 0.0], [0.0, 1.0, 0.0]), [0.0, 0.0, 1.0]);
        let n = triangle_normal([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 3.0, 0.0]]);
        assert_eq!(n, [0.0, 0.0, 6.0]);
        assert_eq!(norm([3.0, 4.0, 0.0]), 5.0);
        assert_eq!(
            dot(sub([1.0, 2.0, 3.0], [1.0, 1.0, 1.0]), [1.0, 1.0, 1.0]),
            3.0
        );
    }
}
