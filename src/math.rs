//! Small math vocabulary shared by every module: vectors (glam, `f32`),
//! RGB triples, orthonormal frames and a few constants.
//!
//! Conventions (written once, here and in the README):
//! - World space is right-handed for the built-in scenes; the pbrt loader
//!   keeps pbrt's own conventions by building the camera frame from pbrt's
//!   world-to-camera transform (see `camera`).
//! - Directions are unit `Vec3`; a direction stored at a vertex always
//!   points *away* from that vertex.
//! - Colour is linear RGB (linear sRGB primaries), radiance in W·sr⁻¹·m⁻²
//!   per channel, stored as `Rgb` = `Vec3`.

pub use glam::{Vec2, Vec3};

/// Linear RGB radiance, reflectance or throughput.
pub type Rgb = Vec3;

pub const PI: f32 = std::f32::consts::PI;
pub const INV_PI: f32 = std::f32::consts::FRAC_1_PI;

/// Mean of the three channels: the scalar used wherever a single number
/// stands for a colour (emitted power for p(y) = L(y)/L, reporting).
#[inline]
pub fn channel_mean(c: Rgb) -> f32 {
    (c.x + c.y + c.z) * (1.0 / 3.0)
}

/// Largest channel: the lecture's reduction of the per-channel directional
/// albedo to one continuation probability P_j.
#[inline]
pub fn max_channel(c: Rgb) -> f32 {
    c.x.max(c.y).max(c.z)
}

/// An orthonormal frame (s, t, n): `n` is the normal, local z.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    pub s: Vec3,
    pub t: Vec3,
    pub n: Vec3,
}

impl Frame {
    /// The world axes (a placeholder where no shading frame is needed).
    pub const IDENTITY: Frame = Frame {
        s: Vec3::X,
        t: Vec3::Y,
        n: Vec3::Z,
    };

    /// Frame around a unit normal (Duff et al. 2017, branchless ONB).
    #[inline]
    pub fn from_normal(n: Vec3) -> Frame {
        let sign = 1.0f32.copysign(n.z);
        let a = -1.0 / (sign + n.z);
        let b = n.x * n.y * a;
        let s = Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
        let t = Vec3::new(b, sign + n.y * n.y * a, -n.y);
        Frame { s, t, n }
    }

    #[inline]
    pub fn to_local(&self, v: Vec3) -> Vec3 {
        Vec3::new(v.dot(self.s), v.dot(self.t), v.dot(self.n))
    }

    #[inline]
    pub fn to_world(&self, v: Vec3) -> Vec3 {
        self.s * v.x + self.t * v.y + self.n * v.z
    }
}

/// Spherical direction from (cos θ, φ) in a frame whose z is the pole.
#[inline]
pub fn spherical_direction(cos_theta: f32, phi: f32) -> Vec3 {
    let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
    let (sp, cp) = phi.sin_cos();
    Vec3::new(sin_theta * cp, sin_theta * sp, cos_theta)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_is_orthonormal_and_round_trips() {
        for n in [
            Vec3::Z,
            -Vec3::Z,
            Vec3::X,
            Vec3::new(0.3, -0.5, 0.8).normalize(),
        ] {
            let f = Frame::from_normal(n);
            assert!((f.s.dot(f.t)).abs() < 1e-6 && (f.s.dot(f.n)).abs() < 1e-6);
            assert!((f.s.length() - 1.0).abs() < 1e-6 && (f.t.length() - 1.0).abs() < 1e-6);
            let v = Vec3::new(0.2, 0.7, -0.1);
            assert!((f.to_world(f.to_local(v)) - v).length() < 1e-6);
        }
    }
}
