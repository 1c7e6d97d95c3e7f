//! From the syntax trees of K expressions to one deterministic automaton
//! over the five symbols: a Thompson NFA per expression, their union with
//! every accepting state tagged by its expression's index, then the subset
//! construction. A DFA state's class is the smallest index among the
//! accepting NFA states it contains (first match wins), K ("other") when
//! it contains none: so every string gets exactly one class.

use std::collections::{BTreeSet, HashMap};

use anyhow::{bail, Result};

use super::parse::Ast;
use super::Symbol;

/// More DFA states than this is refused (an expression of a few dozen
/// symbols stays far below it).
const MAX_STATES: usize = 1 << 14;

/// The NFA: per state, ε-edges and symbol-set edges; `accept[s]` the
/// expression index when `s` is an accepting state.
#[derive(Default)]
struct Nfa {
    eps: Vec<Vec<usize>>,
    edges: Vec<Vec<(u8, usize)>>,
    accept: Vec<Option<usize>>,
}

impl Nfa {
    fn state(&mut self) -> usize {
        self.eps.push(Vec::new());
        self.edges.push(Vec::new());
        self.accept.push(None);
        self.eps.len() - 1
    }

    /// Adds the fragment of `a` and returns its (entry, exit) states.
    fn fragment(&mut self, a_node: &Ast) -> (usize, usize) {
        match a_node {
            Ast::Set(bits) => {
                let (s, e) = (self.state(), self.state());
                self.edges[s].push((*bits, e));
                (s, e)
            }
            Ast::Concat(items) => {
                let mut frags = items.iter().map(|i| self.fragment(i)).collect::<Vec<_>>();
                for k in 1..frags.len() {
                    let (prev_exit, next_entry) = (frags[k - 1].1, frags[k].0);
                    self.eps[prev_exit].push(next_entry);
                }
                let last = frags.pop().expect("non-empty concatenation");
                (frags.first().map_or(last.0, |f| f.0), last.1)
            }
            Ast::Alt(arms) => {
                let (s, e) = (self.state(), self.state());
                for arm in arms {
                    let (a, b) = self.fragment(arm);
                    self.eps[s].push(a);
                    self.eps[b].push(e);
                }
                (s, e)
            }
            Ast::Star(x) | Ast::Plus(x) | Ast::Opt(x) => {
                let (s, e) = (self.state(), self.state());
                let (a, b) = self.fragment(x);
                self.eps[s].push(a);
                self.eps[b].push(e);
                // skip the body: `*` and `?`; repeat it: `*` and `+`
                if !matches!(a_node, Ast::Plus(_)) {
                    self.eps[s].push(e);
                }
                if !matches!(a_node, Ast::Opt(_)) {
                    self.eps[b].push(a);
                }
                (s, e)
            }
        }
    }
}

/// The deterministic automaton: state 0 is the start; `next[q][σ]` the
/// state after symbol σ (`Symbol as usize`); `class[q]` the class of a
/// string that ends in q.
#[derive(Clone, Debug, PartialEq)]
pub struct Dfa {
    pub(super) next: Vec<[u16; 5]>,
    pub(super) class: Vec<u16>,
}

/// The ε-closure of `set`, in place.
fn closure(nfa: &Nfa, set: &mut BTreeSet<usize>) {
    let mut stack: Vec<usize> = set.iter().copied().collect();
    while let Some(s) = stack.pop() {
        for &t in &nfa.eps[s] {
            if set.insert(t) {
                stack.push(t);
            }
        }
    }
}

/// Compiles the expressions `asts` (class k = index k; K = "other").
pub(super) fn compile(asts: &[Ast]) -> Result<Dfa> {
    let mut nfa = Nfa::default();
    let start = nfa.state();
    for (k, a) in asts.iter().enumerate() {
        let (s, e) = nfa.fragment(a);
        nfa.eps[start].push(s);
        nfa.accept[e] = Some(k);
    }
    let other = asts.len() as u16;
    let mut first = BTreeSet::from([start]);
    closure(&nfa, &mut first);
    let mut ids: HashMap<BTreeSet<usize>, u16> = HashMap::new();
    let mut sets = vec![first.clone()];
    ids.insert(first, 0);
    let mut dfa = Dfa {
        next: Vec::new(),
        class: Vec::new(),
    };
    let mut q = 0;
    while q < sets.len() {
        let set = sets[q].clone();
        let class = set.iter().filter_map(|&s| nfa.accept[s]).min();
        dfa.class.push(class.map_or(other, |c| c as u16));
        let mut row = [0u16; 5];
        for sym in Symbol::ALL {
            let bit = 1u8 << sym as u8;
            let mut to = BTreeSet::new();
            for &s in &set {
                for &(bits, t) in &nfa.edges[s] {
                    if bits & bit != 0 {
                        to.insert(t);
                    }
                }
            }
            closure(&nfa, &mut to);
            let id = match ids.get(&to) {
                Some(&id) => id,
                None => {
                    if sets.len() >= MAX_STATES {
                        bail!("the path expressions need more than {MAX_STATES} automaton states");
                    }
                    let id = sets.len() as u16;
                    ids.insert(to.clone(), id);
                    sets.push(to);
                    id
                }
            };
            row[sym as usize] = id;
        }
        dfa.next.push(row);
        q += 1;
    }
    Ok(dfa)
}

impl Dfa {
    /// The class of the symbol string `syms` (O(length)).
    #[inline]
    pub fn run(&self, syms: impl IntoIterator<Item = Symbol>) -> usize {
        let mut q = 0usize;
        for s in syms {
            q = self.next[q][s as usize] as usize;
        }
        self.class[q] as usize
    }

    /// The classes that some path L X…X E (X ∈ {D, G, S}) of 2..=`n`
    /// vertices ends in, as a flag per class (K + 1 of them).
    pub(super) fn reachable_classes(&self, n: usize, classes: usize) -> Vec<bool> {
        let mut hit = vec![false; classes];
        let states = self.next.len();
        // states after "L" followed by m middle symbols
        let mut cur = vec![false; states];
        cur[self.next[0][Symbol::L as usize] as usize] = true;
        for m in 0..=n.saturating_sub(2) {
            for q in (0..states).filter(|&q| cur[q]) {
                hit[self.class[self.next[q][Symbol::E as usize] as usize] as usize] = true;
            }
            if m + 2 == n {
                break;
            }
            let mut nxt = vec![false; states];
            for q in (0..states).filter(|&q| cur[q]) {
                for s in [Symbol::D, Symbol::G, Symbol::S] {
                    nxt[self.next[q][s as usize] as usize] = true;
                }
            }
            cur = nxt;
        }
        hit
    }
}
