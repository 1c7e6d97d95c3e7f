//! Streaming, mergeable per-pixel accumulators in f64 (Welford's update,
//! Chan et al.'s merge): memory O(pixels), independent of the number of
//! runs R.

use crate::image::Image;

/// Mean and sum of squared deviations of a sequence of images, per pixel
/// and channel.
#[derive(Clone, Debug, PartialEq)]
pub struct PixelStats {
    pub n: u64,
    pub mean: Vec<f64>,
    pub m2: Vec<f64>,
}

impl PixelStats {
    pub fn new(pixels: usize) -> PixelStats {
        PixelStats {
            n: 0,
            mean: vec![0.0; pixels * 3],
            m2: vec![0.0; pixels * 3],
        }
    }

    /// Welford's update with one more image.
    pub fn add(&mut self, img: &Image) {
        assert_eq!(
            img.data.len() * 3,
            self.mean.len(),
            "image size differs from the accumulator's"
        );
        self.n += 1;
        let n = self.n as f64;
        for (k, px) in img.data.iter().enumerate() {
            for c in 0..3 {
                let i = 3 * k + c;
                let x = px[c] as f64;
                let d = x - self.mean[i];
                self.mean[i] += d / n;
                self.m2[i] += d * (x - self.mean[i]);
            }
        }
    }

    /// Chan et al.'s pairwise merge: the statistics of both sequences.
    pub fn merge(&mut self, o: &PixelStats) {
        if o.n == 0 {
            return;
        }
        let (na, nb) = (self.n as f64, o.n as f64);
        let n = na + nb;
        for i in 0..self.mean.len() {
            let d = o.mean[i] - self.mean[i];
            self.mean[i] += d * nb / n;
            self.m2[i] += o.m2[i] + d * d * na * nb / n;
        }
        self.n += o.n;
    }

    /// Sample variance s² = M2 / (n − 1) per pixel and channel.
    pub fn variance(&self) -> Vec<f64> {
        let d = (self.n.max(2) - 1) as f64;
        self.m2.iter().map(|m| m / d).collect()
    }
}

/// Per-pixel sums of squared errors against a reference and the largest
/// single value, over runs.
#[derive(Clone, Debug, PartialEq)]
pub struct ErrorStats {
    pub n: u64,
    pub sq_err: Vec<f64>,
    pub max: Vec<f64>,
}

impl ErrorStats {
    pub fn new(pixels: usize) -> ErrorStats {
        ErrorStats {
            n: 0,
            sq_err: vec![0.0; pixels * 3],
            max: vec![f64::NEG_INFINITY; pixels * 3],
        }
    }

    pub fn add(&mut self, img: &Image, reference: &[f64]) {
        self.n += 1;
        for (k, px) in img.data.iter().enumerate() {
            for c in 0..3 {
                let i = 3 * k + c;
                let x = px[c] as f64;
                let e = x - reference[i];
                self.sq_err[i] += e * e;
                self.max[i] = self.max[i].max(x);
            }
        }
    }
}

/// Flat RGB f64 values of an image.
pub fn flat(img: &Image) -> Vec<f64> {
    img.data
        .iter()
        .flat_map(|p| p.iter().map(|&v| v as f64))
        .collect()
}

/// An image from flat RGB values.
pub fn to_image(width: u32, height: u32, v: &[f64]) -> Image {
    Image {
        width,
        height,
        data: v
            .chunks_exact(3)
            .map(|c| [c[0] as f32, c[1] as f32, c[2] as f32])
            .collect(),
    }
}

/// Little-endian bytes of f64 values (checkpoints).
pub fn to_bytes(v: &[f64]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

pub fn from_bytes(b: &[u8]) -> Vec<f64> {
    b.chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn img(v: f32) -> Image {
        Image {
            width: 2,
            height: 1,
            data: vec![[v, 2.0 * v, -v], [v * v, 1.0, 0.5]],
        }
    }

    /// s² is unbiased: over many groups of R = 4 uniform draws its mean is
    /// σ² = 1/12 within 4 standard errors (fixed seed).
    #[test]
    fn sample_variance_is_unbiased() {
        let mut rng = crate::rng::Sampler::new(&[77]);
        let groups = 20_000;
        let vals: Vec<f64> = (0..groups)
            .map(|_| {
                let mut st = PixelStats::new(1);
                for _ in 0..4 {
                    let x = rng.next_f32();
                    st.add(&Image {
                        width: 1,
                        height: 1,
                        data: vec![[x, x, x]],
                    });
                }
                st.variance()[0]
            })
            .collect();
        let m = vals.iter().sum::<f64>() / groups as f64;
        let se = (vals.iter().map(|v| (v - m).powi(2)).sum::<f64>()
            / (groups as f64 - 1.0)
            / groups as f64)
            .sqrt();
        assert!(
            (m - 1.0 / 12.0).abs() < 4.0 * se,
            "mean s² {m} vs 1/12 (se {se})"
        );
        // negative control: the biased 1/R estimator is caught by the same rule
        let biased = m * 3.0 / 4.0;
        assert!((biased - 1.0 / 12.0).abs() > 4.0 * se);
    }

    #[test]
    fn welford_matches_two_pass_and_merge_matches_sequential() {
        let xs = [0.3f32, 1.7, -0.2, 5.0, 2.5, 0.01];
        let mut all = PixelStats::new(2);
        for &x in &xs {
            all.add(&img(x));
        }
        let n = xs.len() as f64;
        let m: f64 = xs.iter().map(|&x| x as f64).sum::<f64>() / n;
        let v: f64 = xs.iter().map(|&x| (x as f64 - m).powi(2)).sum::<f64>() / (n - 1.0);
        assert!((all.mean[0] - m).abs() < 1e-12 && (all.variance()[0] - v).abs() < 1e-12);
        let (mut a, mut b) = (PixelStats::new(2), PixelStats::new(2));
        for &x in &xs[..2] {
            a.add(&img(x));
        }
        for &x in &xs[2..] {
            b.add(&img(x));
        }
        a.merge(&b);
        for i in 0..6 {
            assert!((a.mean[i] - all.mean[i]).abs() < 1e-12 && (a.m2[i] - all.m2[i]).abs() < 1e-10);
        }
        assert_eq!(from_bytes(&to_bytes(&all.m2)), all.m2);
    }
}
