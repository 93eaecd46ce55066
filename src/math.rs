//! A small double-precision 3-vector.
//!
//! The engine keeps its state as columns of `Vec3` (one array per field), so this type is
//! deliberately plain: `Copy`, 24 bytes, `#[repr(C)]`, with the few operations the force laws use.

use serde::{Deserialize, Serialize};
use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// A 3-vector of `f64` (units depend on use: m, m/s, N, ...).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[repr(C)]
pub struct Vec3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

impl Vec3 {
    /// The zero vector.
    pub const ZERO: Vec3 = Vec3 {
        x: 0.0,
        y: 0.0,
        z: 0.0,
    };
    /// Unit vector along x.
    pub const X: Vec3 = Vec3 {
        x: 1.0,
        y: 0.0,
        z: 0.0,
    };
    /// Unit vector along y.
    pub const Y: Vec3 = Vec3 {
        x: 0.0,
        y: 1.0,
        z: 0.0,
    };
    /// Unit vector along z.
    pub const Z: Vec3 = Vec3 {
        x: 0.0,
        y: 0.0,
        z: 1.0,
    };

    /// Builds a vector from its components.
    #[inline(always)]
    pub const fn new(x: f64, y: f64, z: f64) -> Vec3 {
        Vec3 { x, y, z }
    }

    /// Dot product.
    #[inline(always)]
    pub fn dot(self, o: Vec3) -> f64 {
        self.x * o.x + self.y * o.y + self.z * o.z
    }

    /// Cross product `self × o`.
    #[inline(always)]
    pub fn cross(self, o: Vec3) -> Vec3 {
        Vec3::new(
            self.y * o.z - self.z * o.y,
            self.z * o.x - self.x * o.z,
            self.x * o.y - self.y * o.x,
        )
    }

    /// Squared Euclidean norm.
    #[inline(always)]
    pub fn norm2(self) -> f64 {
        self.dot(self)
    }

    /// Euclidean norm.
    #[inline(always)]
    pub fn norm(self) -> f64 {
        self.norm2().sqrt()
    }

    /// Whether every component is finite.
    #[inline]
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.z.is_finite()
    }

    /// Component `k` (0 = x, 1 = y, 2 = z).
    #[inline]
    pub fn get(self, k: usize) -> f64 {
        match k {
            0 => self.x,
            1 => self.y,
            _ => self.z,
        }
    }

    /// Component-wise minimum.
    #[inline]
    pub fn min(self, o: Vec3) -> Vec3 {
        Vec3::new(self.x.min(o.x), self.y.min(o.y), self.z.min(o.z))
    }

    /// Component-wise maximum.
    #[inline]
    pub fn max(self, o: Vec3) -> Vec3 {
        Vec3::new(self.x.max(o.x), self.y.max(o.y), self.z.max(o.z))
    }
}

impl Add for Vec3 {
    type Output = Vec3;
    #[inline(always)]
    fn add(self, o: Vec3) -> Vec3 {
        Vec3::new(self.x + o.x, self.y + o.y, self.z + o.z)
    }
}
impl Sub for Vec3 {
    type Output = Vec3;
    #[inline(always)]
    fn sub(self, o: Vec3) -> Vec3 {
        Vec3::new(self.x - o.x, self.y - o.y, self.z - o.z)
    }
}
impl Mul<f64> for Vec3 {
    type Output = Vec3;
    #[inline(always)]
    fn mul(self, s: f64) -> Vec3 {
        Vec3::new(self.x * s, self.y * s, self.z * s)
    }
}
impl Mul<Vec3> for f64 {
    type Output = Vec3;
    #[inline(always)]
    fn mul(self, v: Vec3) -> Vec3 {
        v * self
    }
}
impl Div<f64> for Vec3 {
    type Output = Vec3;
    #[inline(always)]
    fn div(self, s: f64) -> Vec3 {
        Vec3::new(self.x / s, self.y / s, self.z / s)
    }
}
impl Neg for Vec3 {
    type Output = Vec3;
    #[inline(always)]
    fn neg(self) -> Vec3 {
        Vec3::new(-self.x, -self.y, -self.z)
    }
}
impl AddAssign for Vec3 {
    #[inline(always)]
    fn add_assign(&mut self, o: Vec3) {
        self.x += o.x;
        self.y += o.y;
        self.z += o.z;
    }
}
impl SubAssign for Vec3 {
    #[inline(always)]
    fn sub_assign(&mut self, o: Vec3) {
        self.x -= o.x;
        self.y -= o.y;
        self.z -= o.z;
    }
}
impl MulAssign<f64> for Vec3 {
    #[inline(always)]
    fn mul_assign(&mut self, s: f64) {
        self.x *= s;
        self.y *= s;
        self.z *= s;
    }
}

/// For messages: `(x, y, z)`, each component as `f64` prints it (the shortest form that reads
/// back to the same value: `(NaN, 0, 0.1)`), or with a precision (`{:.3}`) rounded to that
/// many decimals with trailing zeros dropped, as [`fmt_decimals`] does. No unit: the caller
/// adds it (`format!("{pos} m")`).
impl std::fmt::Display for Vec3 {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let c = |x: f64| match f.precision() {
            Some(d) => fmt_decimals(x, d),
            None => fmt_decimals(x, usize::MAX),
        };
        write!(f, "({}, {}, {})", c(self.x), c(self.y), c(self.z))
    }
}

/// A number for a message: rounded to at most `decimals` decimals, trailing zeros (and a
/// trailing point) dropped, so `24.100000000000005` at 3 decimals reads `24.1` and `50.0`
/// reads `50`; `usize::MAX` keeps the shortest form that reads back to the same value
/// (in exponent form below 1e-4 and from 1e16 on: `2e-7`, not `0.0000002`). Non-finite values
/// read `NaN`, `inf`, `-inf`; a rounded `-0` reads `0`.
pub fn fmt_decimals(x: f64, decimals: usize) -> String {
    if !x.is_finite() {
        return x.to_string();
    }
    let s = if decimals == usize::MAX {
        if x == 0.0 || (1e-4..1e16).contains(&x.abs()) {
            x.to_string()
        } else {
            format!("{x:e}")
        }
    } else {
        format!("{x:.decimals$}")
    };
    let s = if s.contains('.') && !s.contains('e') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    };
    if s == "-0" {
        "0".into()
    } else {
        s
    }
}

/// Volume of a sphere of radius `r` (m): 4/3 pi r^3, m^3.
#[inline]
pub fn sphere_volume(r: f64) -> f64 {
    4.0 / 3.0 * std::f64::consts::PI * r.powi(3)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sphere_volume_is_four_thirds_pi_r_cubed() {
        // A sphere of radius 1 m: 4.18879... m^3; of 2 m: eight times that.
        assert!((sphere_volume(1.0) - 4.188_790_204_786_391).abs() < 1e-15);
        assert_eq!(sphere_volume(2.0), 8.0 * sphere_volume(1.0));
    }

    #[test]
    fn vectors_and_numbers_read_as_a_user_writes_them() {
        let v = Vec3::new(f64::NAN, 0.0, 0.1);
        assert_eq!(v.to_string(), "(NaN, 0, 0.1)");
        assert_eq!(
            format!("{} m", Vec3::new(-1.5, f64::INFINITY, 2e-7)),
            "(-1.5, inf, 2e-7) m"
        );
        let w = Vec3::new(24.100000000000005, 1.0 / 3.0, -1e-9);
        assert_eq!(format!("{w:.3}"), "(24.1, 0.333, 0)");
        assert_eq!(fmt_decimals(24.100000000000005, 3), "24.1");
        assert_eq!(fmt_decimals(50.0, 3), "50");
        assert_eq!(
            fmt_decimals(0.30000000000000004, usize::MAX),
            "0.30000000000000004"
        );
        assert_eq!(fmt_decimals(1234.5678, 2), "1234.57");
        assert_eq!(fmt_decimals(f64::NAN, 2), "NaN");
    }

    #[test]
    fn cross_follows_right_hand_rule() {
        assert_eq!(Vec3::X.cross(Vec3::Y), Vec3::Z);
        assert_eq!(Vec3::Y.cross(Vec3::Z), Vec3::X);
        assert_eq!(Vec3::Z.cross(Vec3::X), Vec3::Y);
    }
}
