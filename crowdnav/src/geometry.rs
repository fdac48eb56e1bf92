//! Small planar geometry helpers in `f64`, written as CrowdNav computes them.

/// Euclidean norm `sqrt(x*x + y*y)` (numpy's `norm` of a pair).
pub fn norm(x: f64, y: f64) -> f64 {
    (x * x + y * y).sqrt()
}

/// Distance from `(x3, y3)` to the segment from `(x1, y1)` to `(x2, y2)` (CrowdNav's
/// `point_to_segment_dist`).
pub fn point_to_segment_dist(x1: f64, y1: f64, x2: f64, y2: f64, x3: f64, y3: f64) -> f64 {
    let px = x2 - x1;
    let py = y2 - y1;
    if px == 0.0 && py == 0.0 {
        return norm(x3 - x1, y3 - y1);
    }
    let u = (((x3 - x1) * px + (y3 - y1) * py) / (px * px + py * py)).clamp(0.0, 1.0);
    let x = x1 + u * px;
    let y = y1 + u * py;
    norm(x - x3, y - y3)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segment_distance_cases() {
        // Perpendicular foot inside the segment.
        assert_eq!(point_to_segment_dist(-1.0, 1.0, 1.0, 1.0, 0.0, 0.0), 1.0);
        // Foot beyond the end: distance to the end point.
        assert_eq!(point_to_segment_dist(3.0, 4.0, 6.0, 8.0, 0.0, 0.0), 5.0);
        // Degenerate segment.
        assert_eq!(point_to_segment_dist(3.0, 4.0, 3.0, 4.0, 0.0, 0.0), 5.0);
    }
}
