//! The thin-lens camera: the eye vertex y_0 and the emitted importance W_e.
//!
//! Camera space: the lens is a disk of radius `lens_radius` (area A_pe)
//! centred at `position`, perpendicular to `forward`. Directions are
//! measured on the image plane at unit distance, which spans
//! `[-tan_x, tan_x] × [-tan_y, tan_y]` along (`right`, `up`); its area is
//! A_img = 4·tan_x·tan_y and a pixel covers A_pix = A_img / (W·H).
//! Raster coordinates: x to the right, y down, pixel (0,0) top-left, pixel
//! centres at half-integers. The field of view is that of the shorter
//! image axis (pbrt's convention). `lens_radius = 0` is a pinhole: y_0 is
//! then a delta position and strategies C_{i,−1} cannot produce any path.
//!
//! Importance (docs/notation.md#camera): with a box pixel filter,
//!   W_e^{(p)}(y_0, ω) = 1 / (A_pe · A_pix · cos⁴θ)   for ω through pixel p,
//! θ the angle between ω and `forward`. Pixel importance sampling picks a
//! point uniformly on the pixel and the lens point uniformly on the
//! aperture, so p_0 = W_e cos θ / W(S): the direction density given y_0 is
//! 1/(A_pix cos³θ), and an eye subpath starts with throughput exactly 1.
//! For MIS the whole-image density 1/(A_img cos³θ) is used (see
//! `transport::vertex` and docs/notation.md#combining-strategies).

use crate::geometry::Ray;
use crate::math::{Vec2, Vec3, PI};
use crate::sampling::concentric_disk;

#[derive(Clone, Debug)]
pub struct Camera {
    pub position: Vec3,
    pub right: Vec3,
    pub up: Vec3,
    pub forward: Vec3,
    pub width: u32,
    pub height: u32,
    pub tan_x: f32,
    pub tan_y: f32,
    pub lens_radius: f32,
    pub focus_distance: f32,
}

impl Camera {
    /// Camera at `eye` looking at `target`; right-handed world
    /// (`right = forward × up`). `fov_deg` is the full field of view of the
    /// shorter image axis.
    #[allow(clippy::too_many_arguments)]
    pub fn look_at(
        eye: Vec3,
        target: Vec3,
        up: Vec3,
        fov_deg: f32,
        width: u32,
        height: u32,
        lens_radius: f32,
        focus_distance: f32,
    ) -> Camera {
        let forward = (target - eye).normalize();
        let right = forward.cross(up).normalize();
        let up = right.cross(forward);
        Camera::from_frame(
            eye,
            right,
            up,
            forward,
            fov_deg,
            width,
            height,
            lens_radius,
            focus_distance,
        )
    }

    /// Camera from an explicit orthonormal frame (any handedness: the pbrt
    /// loader passes pbrt's camera axes, raster x along `right`, raster y
    /// against `up`).
    #[allow(clippy::too_many_arguments)]
    pub fn from_frame(
        position: Vec3,
        right: Vec3,
        up: Vec3,
        forward: Vec3,
        fov_deg: f32,
        width: u32,
        height: u32,
        lens_radius: f32,
        focus_distance: f32,
    ) -> Camera {
        assert!(
            width > 0 && height > 0,
            "camera resolution must be positive"
        );
        let t = (fov_deg.to_radians() * 0.5).tan();
        let aspect = width as f32 / height as f32;
        let (tan_x, tan_y) = if width >= height {
            (t * aspect, t)
        } else {
            (t, t / aspect)
        };
        Camera {
            position,
            right,
            up,
            forward,
            width,
            height,
            tan_x,
            tan_y,
            lens_radius,
            focus_distance: focus_distance.max(1e-4),
        }
    }

    /// The same camera at another resolution (same field of view on the
    /// shorter axis).
    pub fn with_resolution(&self, width: u32, height: u32) -> Camera {
        let short_tan = if self.width >= self.height {
            self.tan_y
        } else {
            self.tan_x
        };
        let fov = 2.0 * short_tan.atan().to_degrees();
        Camera::from_frame(
            self.position,
            self.right,
            self.up,
            self.forward,
            fov,
            width,
            height,
            self.lens_radius,
            self.focus_distance,
        )
    }

    pub fn pixel_count(&self) -> usize {
        self.width as usize * self.height as usize
    }

    pub fn is_pinhole(&self) -> bool {
        self.lens_radius <= 0.0
    }

    /// A_pe, the lens area (0 for a pinhole).
    pub fn lens_area(&self) -> f32 {
        PI * self.lens_radius * self.lens_radius
    }

    /// Area density of y_0: 1/A_pe; 1 for a pinhole (delta position,
    /// by the convention that a delta's density is its discrete probability).
    pub fn lens_pdf_area(&self) -> f32 {
        if self.is_pinhole() {
            1.0
        } else {
            1.0 / self.lens_area()
        }
    }

    /// A_img, the image-plane area at unit distance.
    pub fn image_area(&self) -> f32 {
        4.0 * self.tan_x * self.tan_y
    }

    /// A lens point y_0 from `u ∈ [0,1)²` (uniform on the aperture).
    pub fn sample_lens(&self, u: Vec2) -> Vec3 {
        if self.is_pinhole() {
            return self.position;
        }
        let d = concentric_disk(u) * self.lens_radius;
        self.position + self.right * d.x + self.up * d.y
    }

    /// The primary ray through raster position `raster` (pixel units) from
    /// lens point `y0` (from `sample_lens`): towards the point of the focal
    /// plane that `raster` images. Returns the unit direction.
    pub fn direction_through(&self, y0: Vec3, raster: Vec2) -> Vec3 {
        let sx = (2.0 * raster.x / self.width as f32 - 1.0) * self.tan_x;
        let sy = (1.0 - 2.0 * raster.y / self.height as f32) * self.tan_y;
        let focus =
            self.position + (self.forward + self.right * sx + self.up * sy) * self.focus_distance;
        (focus - y0).normalize()
    }

    /// The raster position that direction `dir` (unit, leaving lens point
    /// `y0` towards the scene) images, or `None` outside the film or
    /// behind the lens.
    pub fn raster_of(&self, y0: Vec3, dir: Vec3) -> Option<Vec2> {
        let cos = dir.dot(self.forward);
        if cos <= 1e-7 {
            return None;
        }
        let focus = y0 + dir * (self.focus_distance / cos);
        let rel = focus - self.position;
        let sx = rel.dot(self.right) / self.focus_distance;
        let sy = rel.dot(self.up) / self.focus_distance;
        let rx = (sx / self.tan_x + 1.0) * 0.5 * self.width as f32;
        let ry = (1.0 - sy / self.tan_y) * 0.5 * self.height as f32;
        if rx >= 0.0 && ry >= 0.0 && rx < self.width as f32 && ry < self.height as f32 {
            Some(Vec2::new(rx, ry))
        } else {
            None
        }
    }

    /// The pixel index (row-major) of a raster position.
    pub fn pixel_index(&self, raster: Vec2) -> usize {
        let x = (raster.x as u32).min(self.width - 1);
        let y = (raster.y as u32).min(self.height - 1);
        (y * self.width + x) as usize
    }

    /// Whole-image importance W_e(y_0, ω) = 1/(A_pe · A_img · cos⁴θ) for a
    /// direction that lands on the film (A_pe taken as 1 for a pinhole).
    /// The importance of one pixel is W·H times this.
    pub fn importance(&self, cos_theta: f32) -> f32 {
        let lens = if self.is_pinhole() {
            1.0
        } else {
            self.lens_area()
        };
        1.0 / (lens * self.image_area() * cos_theta.powi(4))
    }

    /// Whole-image solid-angle density of a primary direction given y_0:
    /// 1/(A_img cos³θ).
    pub fn pdf_direction(&self, cos_theta: f32) -> f32 {
        1.0 / (self.image_area() * cos_theta.powi(3))
    }

    /// The lens disk as geometry: where `ray` enters it from the front
    /// (from the scene side), as (t, point). Never for a pinhole.
    pub fn intersect_lens(&self, ray: &Ray) -> Option<(f32, Vec3)> {
        if self.is_pinhole() {
            return None;
        }
        let denom = ray.dir.dot(self.forward);
        if denom >= 0.0 {
            return None;
        }
        let t = (self.position - ray.origin).dot(self.forward) / denom;
        if !(t > 0.0 && t < ray.t_max) {
            return None;
        }
        let p = ray.at(t);
        if (p - self.position).length_squared() <= self.lens_radius * self.lens_radius {
            Some((t, p))
        } else {
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cam(lens: f32) -> Camera {
        Camera::look_at(
            Vec3::new(0.0, 0.0, 5.0),
            Vec3::ZERO,
            Vec3::Y,
            40.0,
            64,
            48,
            lens,
            5.0,
        )
    }

    #[test]
    fn raster_round_trips_through_directions() {
        for lens in [0.0, 0.2] {
            let c = cam(lens);
            for &(rx, ry, ux, uy) in &[
                (3.5, 7.25, 0.1, 0.9),
                (60.0, 40.0, 0.5, 0.5),
                (0.01, 47.9, 0.7, 0.2),
            ] {
                let y0 = c.sample_lens(Vec2::new(ux, uy));
                let d = c.direction_through(y0, Vec2::new(rx, ry));
                let r = c.raster_of(y0, d).expect("on film");
                assert!(
                    (r.x - rx).abs() < 1e-3 && (r.y - ry).abs() < 1e-3,
                    "{r:?} vs ({rx},{ry})"
                );
            }
        }
    }

    #[test]
    fn shorter_axis_carries_the_fov() {
        let c = cam(0.0);
        assert!((c.tan_y - (20f32).to_radians().tan()).abs() < 1e-6);
        assert!((c.tan_x / c.tan_y - 64.0 / 48.0).abs() < 1e-5);
    }

    #[test]
    fn lens_is_hit_only_from_the_front() {
        let c = cam(0.5);
        let from_scene = Ray::new(Vec3::new(0.1, 0.0, 0.0), Vec3::Z);
        assert!(c.intersect_lens(&from_scene).is_some());
        let from_behind = Ray::new(Vec3::new(0.1, 0.0, 10.0), -Vec3::Z);
        assert!(c.intersect_lens(&from_behind).is_none());
        let outside = Ray::new(Vec3::new(0.6, 0.0, 0.0), Vec3::Z);
        assert!(c.intersect_lens(&outside).is_none());
        assert!(cam(0.0).intersect_lens(&from_scene).is_none());
    }
}
