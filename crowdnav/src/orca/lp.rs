//! RVO2's incremental 2-D linear programs over ORCA half-planes.
//!
//! A line is the boundary of the half-plane to its left: a velocity `v` satisfies line `l` when
//! `det(l.direction, l.point - v) <= 0` (a point exactly on the line satisfies it).
//! `linear_program2` finds the velocity closest to the preferred one (or furthest along a
//! direction) inside the max-speed disc and every half-plane, adding lines one at a time;
//! `linear_program3` minimises the largest violation when that fails.

use super::vec2::{det, V2};

/// Tolerance for (almost) parallel lines.
pub const EPSILON: f32 = 0.00001;

/// A directed line: the permitted half-plane lies to its left.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Line {
    /// A point on the line.
    pub point: V2,
    /// Unit direction.
    pub direction: V2,
}

/// Solves the 1-D program on line `line_no` subject to lines `0..line_no` and the disc.
/// Returns `None` when infeasible.
fn linear_program1(
    lines: &[Line],
    line_no: usize,
    radius: f32,
    opt_velocity: V2,
    direction_opt: bool,
) -> Option<V2> {
    let line = lines[line_no];
    let dot_product = line.point.dot(line.direction);
    let discriminant = dot_product * dot_product + radius * radius - line.point.abs_sq();
    if discriminant < 0.0 {
        return None;
    }
    let sqrt_disc = discriminant.sqrt();
    let mut t_left = -dot_product - sqrt_disc;
    let mut t_right = -dot_product + sqrt_disc;

    for other in &lines[..line_no] {
        let denominator = det(line.direction, other.direction);
        let numerator = det(other.direction, line.point - other.point);
        if denominator.abs() <= EPSILON {
            if numerator < 0.0 {
                return None;
            }
            continue;
        }
        let t = numerator / denominator;
        if denominator >= 0.0 {
            t_right = t_right.min(t);
        } else {
            t_left = t_left.max(t);
        }
        if t_left > t_right {
            return None;
        }
    }

    let point_at = |t: f32| line.point + t * line.direction;
    if direction_opt {
        if opt_velocity.dot(line.direction) > 0.0 {
            Some(point_at(t_right))
        } else {
            Some(point_at(t_left))
        }
    } else {
        let t = line.direction.dot(opt_velocity - line.point);
        if t < t_left {
            Some(point_at(t_left))
        } else if t > t_right {
            Some(point_at(t_right))
        } else {
            Some(point_at(t))
        }
    }
}

/// Incremental 2-D program. Writes the best velocity found to `result` and returns the index of
/// the first line that could not be satisfied, or `lines.len()` on success.
pub fn linear_program2(
    lines: &[Line],
    radius: f32,
    opt_velocity: V2,
    direction_opt: bool,
    result: &mut V2,
) -> usize {
    *result = if direction_opt {
        V2::new(opt_velocity.x * radius, opt_velocity.y * radius)
    } else if opt_velocity.abs_sq() > radius * radius {
        let n = opt_velocity.normalize();
        V2::new(n.x * radius, n.y * radius)
    } else {
        opt_velocity
    };

    for (i, line) in lines.iter().enumerate() {
        if det(line.direction, line.point - *result) > 0.0 {
            match linear_program1(lines, i, radius, opt_velocity, direction_opt) {
                Some(v) => *result = v,
                None => return i,
            }
        }
    }
    lines.len()
}

/// Minimises the largest violation of lines `begin_line..` (all lines are agent lines here: no
/// static obstacles), starting from `result`.
pub fn linear_program3(lines: &[Line], begin_line: usize, radius: f32, result: &mut V2) {
    let mut distance = 0.0f32;
    let mut proj_lines: Vec<Line> = Vec::with_capacity(lines.len());

    for i in begin_line..lines.len() {
        let li = lines[i];
        if det(li.direction, li.point - *result) > distance {
            proj_lines.clear();
            for lj in &lines[..i] {
                let determinant = det(li.direction, lj.direction);
                let point = if determinant.abs() <= EPSILON {
                    if li.direction.dot(lj.direction) > 0.0 {
                        continue;
                    }
                    0.5f32 * (li.point + lj.point)
                } else {
                    li.point + (det(lj.direction, li.point - lj.point) / determinant) * li.direction
                };
                let direction = (lj.direction - li.direction).normalize();
                proj_lines.push(Line { point, direction });
            }

            let temp = *result;
            let opt = V2::new(-li.direction.y, li.direction.x);
            if linear_program2(&proj_lines, radius, opt, true, result) < proj_lines.len() {
                *result = temp;
            }
            distance = det(li.direction, li.point - *result);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(px: f32, py: f32, dx: f32, dy: f32) -> Line {
        Line {
            point: V2::new(px, py),
            direction: V2::new(dx, dy),
        }
    }

    #[test]
    fn unconstrained_clamps_to_disc() {
        let mut r = V2::default();
        let n = linear_program2(&[], 1.0, V2::new(3.0, 4.0), false, &mut r);
        assert_eq!(n, 0);
        assert!((r.x - 0.6).abs() < 1e-6 && (r.y - 0.8).abs() < 1e-6);
    }

    #[test]
    fn single_half_plane_projects() {
        // Permitted side: left of direction (1, 0) through (0, 0.5), i.e. y >= 0.5.
        let lines = [line(0.0, 0.5, 1.0, 0.0)];
        let mut r = V2::default();
        let n = linear_program2(&lines, 1.0, V2::new(0.3, 0.0), false, &mut r);
        assert_eq!(n, 1);
        assert!((r.x - 0.3).abs() < 1e-6 && (r.y - 0.5).abs() < 1e-6);
    }

    #[test]
    fn infeasible_falls_to_lp3() {
        // y >= 0.5 and y <= -0.5 cannot both hold.
        let lines = [line(0.0, 0.5, 1.0, 0.0), line(0.0, -0.5, -1.0, 0.0)];
        let mut r = V2::default();
        let n = linear_program2(&lines, 1.0, V2::new(0.0, 0.0), false, &mut r);
        assert_eq!(n, 1);
        linear_program3(&lines, n, 1.0, &mut r);
        // The least-violating velocity sits half way: y = 0.
        assert!(r.y.abs() < 1e-6, "{r:?}");
    }
}
