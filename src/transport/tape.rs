//! The light walk's hit tape: the closest-hit primitive of every ray of a
//! tile's light walks, recorded by one render of them and read back by a
//! second render of the same walks, which then tests each ray against that
//! one primitive instead of traversing the BVH.
//!
//! The tile-major pyramid loop (`render::tile_major`) walks every light
//! subpath twice, from the same random numbers: once for the splatted
//! strategies (phase 1, which records) and once for the connections
//! (phase 2, which replays). The second walk traces exactly the rays of
//! the first, so the recorded primitive is the closest hit, and testing it
//! alone gives the same bits: the BVH's closest hit is by construction
//! that shape's own test (`geometry::bvh`, `Scene::intersect_known`).
//! Cost: 4 bytes per light-walk ray, freed tile by tile as phase 2 goes.

use crate::geometry::{Hit, Ray, SurfacePoint};
use crate::scene::Scene;

/// The id recorded for a ray that hit nothing.
const MISS: u32 = u32::MAX;

/// What a tape does with the rays it is asked to trace.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
enum Mode {
    /// Traces them (no tape).
    #[default]
    Off,
    /// Traces them and appends their closest-hit primitive.
    Record,
    /// Reads their primitive, in the recorded order.
    Replay,
}

/// A tape of closest-hit primitives (see the module doc).
#[derive(Debug, Default)]
pub struct HitTape {
    mode: Mode,
    ids: Vec<u32>,
    /// Replay: the next id to read.
    pos: usize,
}

impl HitTape {
    /// Appends from now on (to what is already recorded).
    pub fn record(&mut self) {
        self.mode = Mode::Record;
    }

    /// Reads `ids` (a recorded tape) from its start.
    pub fn replay(ids: Vec<u32>) -> HitTape {
        HitTape {
            mode: Mode::Replay,
            ids,
            pos: 0,
        }
    }

    /// The recorded ids, leaving the tape off and empty.
    pub fn take(&mut self) -> Vec<u32> {
        self.mode = Mode::Off;
        self.pos = 0;
        std::mem::take(&mut self.ids)
    }

    /// Whether a replay has read every recorded ray (true when not
    /// replaying).
    pub fn finished(&self) -> bool {
        self.mode != Mode::Replay || self.pos == self.ids.len()
    }

    /// The closest hit of `ray`, as `Scene::intersect` gives it.
    ///
    /// # Panics
    /// When replaying past the end of the tape, or when the recorded
    /// primitive is not hit (either means the walk being replayed is not
    /// the one recorded: a bug).
    #[inline]
    pub fn intersect(&mut self, scene: &Scene, ray: &Ray) -> Option<(Hit, SurfacePoint)> {
        match self.mode {
            Mode::Off => scene.intersect(ray),
            Mode::Record => {
                let hit = scene.intersect(ray);
                self.ids.push(hit.as_ref().map_or(MISS, |(h, _)| h.prim));
                hit
            }
            Mode::Replay => {
                let id = *self.ids.get(self.pos).expect("hit tape read past its end");
                self.pos += 1;
                if id == MISS {
                    return None;
                }
                let hit = scene.intersect_known(ray, id);
                assert!(
                    hit.is_some(),
                    "replayed ray misses its recorded primitive {id}"
                );
                hit
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Vec3;
    use crate::rng::Sampler;
    use crate::sampling::uniform_sphere;

    /// Rays from random points inside SmallVCM's box (mirror sphere and
    /// light box in it) in random directions, and their hits.
    fn rays_and_hits(scene: &Scene, n: usize) -> Vec<(Ray, Option<(Hit, SurfacePoint)>)> {
        let mut s = Sampler::new(&[7]);
        (0..n)
            .map(|_| {
                let o = Vec3::new(s.next_f32(), s.next_f32(), s.next_f32()) * 2.4 - 1.2;
                let ray = Ray::new(o, uniform_sphere(s.next_2d()));
                (ray, scene.intersect(&ray))
            })
            .collect()
    }

    /// A replayed tape gives `Scene::intersect`'s hits bit for bit (a
    /// property of every ray: no significance level). Negative control: a
    /// tape recorded for other rays is caught (a miss or a hit on the
    /// wrong primitive panics, or the hit differs).
    #[test]
    fn replay_gives_the_traced_hits_bit_for_bit() {
        let scene = crate::scene::builtin::builtin("smallvcm-mirror").unwrap();
        let rays = rays_and_hits(&scene, 20_000);
        let mut tape = HitTape::default();
        tape.record();
        for (ray, hit) in &rays {
            assert_eq!(tape.intersect(&scene, ray), *hit);
        }
        let ids = tape.take();
        assert_eq!(ids.len(), rays.len());
        let hits = ids.iter().filter(|&&id| id != MISS).count();
        assert!(
            hits > 15_000 && hits < 20_000,
            "{hits} hits: hits and misses both"
        );
        let mut replay = HitTape::replay(ids.clone());
        for (ray, hit) in &rays {
            assert_eq!(replay.intersect(&scene, ray), *hit);
        }
        assert!(replay.finished());

        // the tape shifted by one ray: some replay must differ or panic
        let shifted: Vec<u32> = ids[1..].iter().chain(&ids[..1]).copied().collect();
        let caught = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            let mut replay = HitTape::replay(shifted);
            rays.iter()
                .filter(|(ray, hit)| replay.intersect(&scene, ray) != *hit)
                .count()
        }));
        assert!(
            caught.map_or(true, |wrong| wrong > 1000),
            "a wrong tape went unnoticed"
        );
    }
}
