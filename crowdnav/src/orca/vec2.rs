//! Single-precision 2-D vectors with RVO2's operator conventions.
//!
//! Every operation is spelled out so the rounding matches RVO2's `Vector2`: a dot product is
//! `x1*x2 + y1*y2`, a division by a scalar multiplies by its reciprocal, and Rust never fuses a
//! multiply and an add on its own.

use std::ops::{Add, Div, Mul, Neg, Sub};

/// A 2-D vector of `f32`.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct V2 {
    /// x component.
    pub x: f32,
    /// y component.
    pub y: f32,
}

impl V2 {
    /// Builds a vector.
    pub const fn new(x: f32, y: f32) -> Self {
        V2 { x, y }
    }

    /// Narrows an `f64` pair.
    pub fn from_f64(p: [f64; 2]) -> Self {
        V2::new(p[0] as f32, p[1] as f32)
    }

    /// Widens to an `f64` pair.
    pub fn to_f64(self) -> [f64; 2] {
        [self.x as f64, self.y as f64]
    }

    /// Dot product `x1*x2 + y1*y2`.
    pub fn dot(self, o: V2) -> f32 {
        self.x * o.x + self.y * o.y
    }

    /// Squared length.
    pub fn abs_sq(self) -> f32 {
        self.dot(self)
    }

    /// Length.
    pub fn abs(self) -> f32 {
        self.abs_sq().sqrt()
    }

    /// Unit vector `v / |v|`.
    pub fn normalize(self) -> V2 {
        self / self.abs()
    }
}

/// Determinant `x1*y2 - y1*x2`.
pub fn det(a: V2, b: V2) -> f32 {
    a.x * b.y - a.y * b.x
}

impl Add for V2 {
    type Output = V2;
    fn add(self, o: V2) -> V2 {
        V2::new(self.x + o.x, self.y + o.y)
    }
}

impl Sub for V2 {
    type Output = V2;
    fn sub(self, o: V2) -> V2 {
        V2::new(self.x - o.x, self.y - o.y)
    }
}

impl Neg for V2 {
    type Output = V2;
    fn neg(self) -> V2 {
        V2::new(-self.x, -self.y)
    }
}

/// Division by a scalar as RVO2 computes it: multiplication by `1 / s`.
impl Div<f32> for V2 {
    type Output = V2;
    fn div(self, s: f32) -> V2 {
        let inv = 1.0f32 / s;
        V2::new(self.x * inv, self.y * inv)
    }
}

impl Mul<V2> for f32 {
    type Output = V2;
    fn mul(self, v: V2) -> V2 {
        V2::new(self * v.x, self * v.y)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn division_uses_the_reciprocal() {
        let v = V2::new(1.0, 7.0);
        let s = 3.0f32;
        let inv = 1.0f32 / s;
        assert_eq!(v / s, V2::new(1.0 * inv, 7.0 * inv));
        // 7/3 and 7*(1/3) differ in f32, so the convention is observable.
        assert_ne!(7.0f32 / s, 7.0f32 * inv);
    }

    #[test]
    fn det_and_dot() {
        let a = V2::new(1.0, 2.0);
        let b = V2::new(3.0, 4.0);
        assert_eq!(det(a, b), -2.0);
        assert_eq!(a.dot(b), 11.0);
    }
}
