//! Light path expressions (Heckbert 1990, "Adaptive radiosity textures for
//! bidirectional ray tracing"): regular expressions over the vertex
//! classes of a path, written from the light to the eye, that split every
//! estimate into path classes (README "Path classes").
//!
//! The alphabet is {L, D, G, S, E}: L the light vertex z_0, E the eye
//! vertex z_{n−1} (the lens), D, G, S the class of the scattering event at
//! every vertex between them (`material::Bsdf::class_at`). Operators:
//! `|`, `*`, `+`, `?`, `.` (any symbol) and parentheses; spaces are
//! ignored (`parse`). The K expressions of a spec are compiled once into
//! one DFA (`dfa`) whose states carry the class: the first expression that
//! matches the whole string wins, and a string no expression matches is
//! class K, "other". So the K + 1 classes are a partition of all paths,
//! and a path's class costs one table look-up per vertex.

mod dfa;
mod parse;

use anyhow::{Context, Result};

use crate::material::VertexClass;
pub use dfa::Dfa;

/// One letter of the alphabet.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Symbol {
    L = 0,
    D = 1,
    G = 2,
    S = 3,
    E = 4,
}

impl Symbol {
    pub const ALL: [Symbol; 5] = [Symbol::L, Symbol::D, Symbol::G, Symbol::S, Symbol::E];

    pub fn from_char(c: char) -> Option<Symbol> {
        Some(match c {
            'L' => Symbol::L,
            'D' => Symbol::D,
            'G' => Symbol::G,
            'S' => Symbol::S,
            'E' => Symbol::E,
            _ => return None,
        })
    }

    pub fn as_char(self) -> char {
        ['L', 'D', 'G', 'S', 'E'][self as usize]
    }
}

impl From<VertexClass> for Symbol {
    fn from(c: VertexClass) -> Symbol {
        match c {
            VertexClass::D => Symbol::D,
            VertexClass::G => Symbol::G,
            VertexClass::S => Symbol::S,
        }
    }
}

/// The compiled path classes of a spec: K expressions and the implicit
/// class K, "other".
#[derive(Clone, Debug)]
pub struct PathClasses {
    /// The expressions as written.
    pub expressions: Vec<String>,
    pub dfa: Dfa,
    /// Each expression compiled alone (for the warnings).
    alone: Vec<Dfa>,
}

/// The name of the implicit last class.
pub const OTHER: &str = "other";

impl PathClasses {
    /// Compiles `expressions`; a malformed one is an error naming it and
    /// the column.
    pub fn compile(expressions: &[String]) -> Result<PathClasses> {
        let asts = expressions
            .iter()
            .enumerate()
            .map(|(k, e)| parse::parse(e).with_context(|| format!("in path_classes[{k}]")))
            .collect::<Result<Vec<_>>>()?;
        let dfa = dfa::compile(&asts)?;
        let alone = asts
            .iter()
            .map(|a| dfa::compile(std::slice::from_ref(a)))
            .collect::<Result<Vec<_>>>()?;
        Ok(PathClasses {
            expressions: expressions.to_vec(),
            dfa,
            alone,
        })
    }

    /// K + 1: the expressions and "other".
    pub fn count(&self) -> usize {
        self.expressions.len() + 1
    }

    /// The name of class k (its expression, or "other").
    pub fn name(&self, k: usize) -> &str {
        self.expressions.get(k).map_or(OTHER, String::as_str)
    }

    /// The class of a vertex string, light end first.
    #[inline]
    pub fn classify(&self, syms: impl IntoIterator<Item = Symbol>) -> usize {
        self.dfa.run(syms)
    }

    /// The class of a string of letters ("LDSE"); None for another letter.
    pub fn classify_str(&self, s: &str) -> Option<usize> {
        let syms = s
            .chars()
            .map(Symbol::from_char)
            .collect::<Option<Vec<_>>>()?;
        Some(self.classify(syms))
    }

    /// Warnings for expressions that no path of at most `max_vertices`
    /// vertices (L, then D/G/S, then E) can fall into: matched by no such
    /// path at all, or only by paths an earlier expression takes.
    pub fn warnings(&self, max_vertices: u32) -> Vec<String> {
        let n = max_vertices as usize;
        let reached = self.dfa.reachable_classes(n, self.count());
        let mut out = Vec::new();
        for (k, e) in self.expressions.iter().enumerate() {
            if !self.alone[k].reachable_classes(n, 2)[0] {
                out.push(format!(
                    "path class '{e}' matches no path of at most {n} vertices (L, then D, G or S, then E): its images will be zero"
                ));
            } else if !reached[k] {
                out.push(format!(
                    "path class '{e}': every path of at most {n} vertices it matches is taken by an earlier class (first match wins): its images will be zero"
                ));
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn classes(e: &[&str]) -> PathClasses {
        PathClasses::compile(&e.iter().map(|s| s.to_string()).collect::<Vec<_>>()).unwrap()
    }

    #[test]
    fn first_match_wins_and_other_takes_the_rest() {
        let c = classes(&["L D E", "L D+ E", "L S+ D E", "L .* E"]);
        assert_eq!(c.count(), 5);
        let k = |s| c.classify_str(s).unwrap();
        assert_eq!(k("LDE"), 0);
        assert_eq!(k("LDDE"), 1);
        assert_eq!(k("LSSDE"), 2);
        assert_eq!(k("LGDE"), 3);
        assert_eq!(k("LE"), 3);
        assert_eq!(k("DE"), 4);
        assert_eq!(c.name(4), "other");
    }

    #[test]
    fn warnings_for_classes_no_path_reaches() {
        let c = classes(&["L D D D E", "L D+ E", "L D E", "D E"]);
        let w = c.warnings(4);
        assert_eq!(w.len(), 3, "{w:?}");
        assert!(w[0].contains("'L D D D E' matches no path of at most 4"));
        assert!(w[1].contains("'L D E': every path"));
        assert!(w[2].contains("'D E' matches no path"));
        assert!(classes(&["L D D D E"]).warnings(5).is_empty());
    }
}
