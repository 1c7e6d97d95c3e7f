//! The strategy C_{i,j} (docs/notation.md#subpaths-and-strategies): light
//! vertices x_0..x_i joined to eye vertices y_0..y_j, −1 meaning no vertex
//! from that side. The path has n = i + j + 2 vertices z_0..z_{n−1}, and in
//! the per-path index of `mis` (pbrt's (s, t)) the strategy is s = i + 1
//! light vertices and t = j + 1 eye vertices.

use std::fmt;
use std::str::FromStr;

use anyhow::{bail, Result};

/// C_{i,j} with i, j ≥ −1 and n = i + j + 2 ≥ 2 (a path has at least its
/// two endpoints). The fields are private so that no other value exists.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Strategy {
    i: i32,
    j: i32,
}

impl Strategy {
    /// C_{i,j}. Panics unless i, j ≥ −1 and i + j ≥ 0 (use `from_str` for
    /// untrusted input).
    #[inline]
    pub const fn new(i: i32, j: i32) -> Strategy {
        assert!(
            i >= -1 && j >= -1 && i + j >= 0,
            "C[i,j] needs i, j >= -1 and i + j >= 0"
        );
        Strategy { i, j }
    }

    /// The strategy with s light vertices of a path of n vertices:
    /// C_{s−1, n−1−s}. Panics unless s ≤ n and n ≥ 2.
    #[inline]
    pub const fn from_s(s: usize, n: usize) -> Strategy {
        assert!(s <= n, "s must be at most n");
        Strategy::new(s as i32 - 1, n as i32 - 1 - s as i32)
    }

    /// Index of the last light vertex x_i (−1: none).
    #[inline]
    pub const fn i(self) -> i32 {
        self.i
    }

    /// Index of the last eye vertex y_j (−1: none).
    #[inline]
    pub const fn j(self) -> i32 {
        self.j
    }

    /// s = i + 1, the number of light vertices.
    #[inline]
    pub const fn s(self) -> usize {
        (self.i + 1) as usize
    }

    /// t = j + 1, the number of eye vertices.
    #[inline]
    pub const fn t(self) -> usize {
        (self.j + 1) as usize
    }

    /// n = i + j + 2, the number of path vertices.
    #[inline]
    pub const fn n(self) -> usize {
        (self.i + self.j + 2) as usize
    }

    /// The n + 1 strategies of paths of n vertices, s = 0..=n.
    pub fn of_length(n: usize) -> impl Iterator<Item = Strategy> {
        (0..=n).map(move |s| Strategy::from_s(s, n))
    }

    /// The strategies of the pyramid in its fixed order: n = 2..=max, s = 0..=n.
    pub fn up_to(max_vertices: usize) -> impl Iterator<Item = Strategy> {
        (2..=max_vertices).flat_map(Strategy::of_length)
    }

    /// Position in the order of [`Strategy::up_to`]: the strategies of
    /// lengths 2..n−1 come first, Σ_{m=2}^{n−1} (m + 1) = (n − 2)(n + 3)/2.
    #[inline]
    pub const fn index(self) -> usize {
        let n = self.n();
        (n - 2) * (n + 3) / 2 + self.s()
    }
}

impl fmt::Display for Strategy {
    /// `C[i,j]`, the name used in specs, file names and reports.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "C[{},{}]", self.i, self.j)
    }
}

impl FromStr for Strategy {
    type Err = anyhow::Error;

    /// Parses `C[i,j]` (spaces around the indices allowed).
    fn from_str(name: &str) -> Result<Strategy> {
        let name = name.trim();
        let Some(rest) = name.strip_prefix("C[").and_then(|r| r.strip_suffix(']')) else {
            bail!("'{name}': expected C[i,j]");
        };
        let parts: Vec<&str> = rest.split(',').collect();
        if parts.len() != 2 {
            bail!("'{name}': expected C[i,j]");
        }
        let index = |s: &str| -> Result<i32> {
            match s.trim().parse::<i32>() {
                Ok(k) if k >= -1 => Ok(k),
                _ => bail!("'{name}': index '{s}' must be an integer >= -1"),
            }
        };
        let (i, j) = (index(parts[0])?, index(parts[1])?);
        if i + j < 0 {
            bail!("'{name}': a path has at least two vertices (i + j >= 0)");
        }
        Ok(Strategy { i, j })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn indices_and_names() {
        let c = Strategy::new(1, -1);
        assert_eq!((c.s(), c.t(), c.n()), (2, 0, 2));
        assert_eq!(c.to_string(), "C[1,-1]");
        assert_eq!("C[ 1, -1 ]".parse::<Strategy>().unwrap(), c);
        assert_eq!(Strategy::from_s(2, 2), c);
        for bad in ["C[-2,1]", "C[-1,-1]", "C[1]", "D[1,1]", "C[a,1]"] {
            assert!(bad.parse::<Strategy>().is_err(), "{bad}");
        }
    }

    #[test]
    fn index_follows_the_pyramid_order() {
        for (k, st) in Strategy::up_to(7).enumerate() {
            assert_eq!(st.index(), k, "{st}");
            assert_eq!(st.to_string().parse::<Strategy>().unwrap(), st);
        }
    }
}
