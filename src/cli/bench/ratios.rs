//! The ratios of `mislab bench`: n threads / 1 thread, pyramid / plain
//! wall time, balance against SmallVCM, each formed from measurements of
//! one round; with `--rounds`, the median over the rounds and every
//! round's value; and the lines against SmallVCM's published figures.

use mislab::stats::median;

use super::{
    split_pyramid, Measurement, SMALLVCM_PATHS_1T, SMALLVCM_PATHS_2T, SMALLVCM_ROW, SMALLVCM_RSS_MB,
};

/// Ratio a/b, or NaN when b is zero.
fn ratio(a: f64, b: f64) -> f64 {
    if b > 0.0 {
        a / b
    } else {
        f64::NAN
    }
}

/// One ratio of a set of measurements: `head`, the ratio of the main
/// figure, `mid`, the CPU-time companion, `tail` (a line of the text
/// output: `{head}{x:.3}x{mid}{cpu:.3}x{tail}`).
#[derive(Clone, Debug, PartialEq)]
struct Ratio {
    head: String,
    x: f64,
    mid: String,
    cpu: f64,
    tail: String,
}

impl Ratio {
    fn line(&self) -> String {
        format!(
            "{}{:.3}x{}{:.3}x{}",
            self.head, self.x, self.mid, self.cpu, self.tail
        )
    }
}

/// The ratios (n threads / 1 thread, pyramid / plain, against SmallVCM),
/// from measurements of the same round.
fn ratios(ms: &[Measurement], threads: &[usize]) -> Vec<Ratio> {
    let find = |e: &str, t: usize| ms.iter().find(|m| m.estimator == e && m.threads == t);
    let mut l = Vec::new();
    let t1 = threads.iter().copied().min().unwrap_or(1);
    let tn = threads.iter().copied().max().unwrap_or(1);
    if tn > t1 {
        for m in ms.iter().filter(|m| m.threads == t1) {
            if let Some(n) = find(&m.estimator, tn) {
                l.push(Ratio {
                    head: format!("scaling  {:<18} {tn} threads / {t1} thread: ", m.estimator),
                    x: ratio(n.paths_per_s(), m.paths_per_s()),
                    mid: " paths/s (".into(),
                    cpu: ratio(n.cpu_s, m.cpu_s),
                    tail: " the CPU time)".into(),
                });
            }
        }
    }
    for m in ms.iter() {
        let (name, pyr) = split_pyramid(&m.estimator);
        if !pyr {
            continue;
        }
        if let Some(plain) = find(name, m.threads) {
            l.push(Ratio {
                head: format!("pyramid  {:<18} {} threads: ", m.estimator, m.threads),
                x: ratio(m.wall_s, plain.wall_s),
                mid: format!(" the wall time of {name} ("),
                cpu: ratio(m.cpu_s, plain.cpu_s),
                tail: " the CPU time)".into(),
            });
        }
    }
    for s in ms.iter().filter(|m| m.estimator.starts_with(SMALLVCM_ROW)) {
        if let Some(b) = find("balance", s.threads) {
            l.push(Ratio {
                head: format!("side by side  balance {} thread(s): ", s.threads),
                x: ratio(b.paths_per_s(), s.paths_per_s()),
                mid: format!(" {}'s paths/s (", s.estimator),
                cpu: ratio(b.paths_per_cpu_s(), s.paths_per_cpu_s()),
                tail: format!(
                    " per CPU second); peak RSS {:.1} MB vs {:.1} MB",
                    b.rss_mb, s.rss_mb
                ),
            });
        }
    }
    l
}

/// The lines against SmallVCM's published figures, for the `balance`
/// measurements `b1` (1 thread) and `b2` (2 threads).
fn published_lines(b1: Option<&Measurement>, b2: Option<&Measurement>) -> Vec<String> {
    let mut l = Vec::new();
    if let Some(b) = b1 {
        l.push(format!(
            "published balance 1 thread: {:.2}x SmallVCM's {:.0}k paths/s (target 1.5x); peak RSS {:.1} MB vs {:.0} MB",
            b.paths_per_s() / SMALLVCM_PATHS_1T,
            SMALLVCM_PATHS_1T * 1e-3,
            b.rss_mb,
            SMALLVCM_RSS_MB
        ));
    }
    if let Some(b) = b2 {
        l.push(format!(
            "published balance 2 threads: {:.2}x SmallVCM's {:.0}k paths/s",
            b.paths_per_s() / SMALLVCM_PATHS_2T,
            SMALLVCM_PATHS_2T * 1e-3
        ));
    }
    l
}

/// The ratio lines of one round (`ratios`, then the published ones).
pub(super) fn ratio_lines(ms: &[Measurement], threads: &[usize]) -> Vec<String> {
    let find = |t: usize| {
        ms.iter()
            .find(|m| m.estimator == "balance" && m.threads == t)
    };
    let mut l: Vec<String> = ratios(ms, threads).iter().map(Ratio::line).collect();
    l.extend(published_lines(find(1), find(2)));
    l
}

/// The summary of several rounds: each ratio (matched by its text before
/// the number) as the median over the rounds, followed by every round's
/// value in order; then the published lines for the round-median balance
/// speed. Ratios are formed within a round (its members ran back to back),
/// so a drift of the machine's speed between rounds cancels in each.
pub(super) fn summary_lines(rounds: &[Vec<Measurement>], threads: &[usize]) -> Vec<String> {
    let per_round: Vec<Vec<Ratio>> = rounds.iter().map(|ms| ratios(ms, threads)).collect();
    let mut l = Vec::new();
    let Some(first) = per_round.first() else {
        return l;
    };
    for r in first {
        let same: Vec<&Ratio> = per_round
            .iter()
            .filter_map(|rs| rs.iter().find(|q| q.head == r.head && q.mid == r.mid))
            .collect();
        let xs: Vec<f64> = same.iter().map(|q| q.x).collect();
        let cpus: Vec<f64> = same.iter().map(|q| q.cpu).collect();
        let each: Vec<String> = xs.iter().map(|x| format!("{x:.3}")).collect();
        let m = Ratio {
            x: median(&xs),
            cpu: median(&cpus),
            ..r.clone()
        };
        l.push(format!(
            "{}   [median of {} rounds: {}]",
            m.line(),
            xs.len(),
            each.join(" ")
        ));
    }
    // The round whose balance speed is the median one, per thread count.
    let median_balance = |t: usize| {
        let mut bs: Vec<&Measurement> = rounds
            .iter()
            .filter_map(|ms| {
                ms.iter()
                    .find(|m| m.estimator == "balance" && m.threads == t)
            })
            .collect();
        bs.sort_by(|a, b| a.paths_per_s().total_cmp(&b.paths_per_s()));
        bs.get(bs.len() / 2).copied()
    };
    l.extend(published_lines(median_balance(1), median_balance(2)));
    l
}

#[cfg(test)]
mod tests {
    use super::super::smallvcm_row;
    use super::*;

    /// A measurement of `paths` paths in `wall_s` seconds (as many CPU
    /// seconds).
    fn measured(e: &str, threads: usize, paths: u64, wall_s: f64) -> Measurement {
        Measurement {
            estimator: e.into(),
            threads,
            paths,
            rays: 5000,
            wall_s,
            cpu_s: wall_s,
            rss_mb: 10.0,
            mean: [0.0; 3],
            round: 0,
        }
    }

    #[test]
    fn ratios_pair_thread_counts_and_pyramid() {
        let m = |e: &str, t: usize, wall_s: f64| measured(e, t, 1000, wall_s);
        let ms = vec![
            m("balance", 1, 2.0),
            m("balance", 2, 1.0),
            m("balance+pyramid", 1, 3.0),
            m(&smallvcm_row(0, 2), 1, 3.0),
            m(&smallvcm_row(1, 2), 1, 1.5),
        ];
        let l = ratio_lines(&ms, &[1, 2]).join("\n");
        assert!(
            l.contains("balance 1 thread(s): 1.500x SmallVCM bpt #1's"),
            "{l}"
        );
        assert!(
            l.contains("balance 1 thread(s): 0.750x SmallVCM bpt #2's"),
            "{l}"
        );
        assert!(l.contains("2 threads / 1 thread: 2.000x"), "{l}");
        assert!(l.contains("1.500x the wall time of balance"), "{l}");
    }

    /// Several rounds: each ratio is formed within its round and reported
    /// as the median over the rounds, with every round's value; the
    /// published line takes the round of median balance speed.
    #[test]
    fn rounds_give_the_median_of_per_round_ratios() {
        let m = |e: &str, t: usize, wall_s: f64| measured(e, t, 1_000_000, wall_s);
        // SmallVCM / balance wall time: 1.5, 1.2 and 2.0 (a slow round
        // for SmallVCM alone); balance itself drifts 4 s, 5 s, 4.5 s.
        let rounds: Vec<Vec<Measurement>> = [(4.0, 6.0), (5.0, 6.0), (4.5, 9.0)]
            .iter()
            .map(|&(b, s)| vec![m("balance", 1, b), m(SMALLVCM_ROW, 1, s)])
            .collect();
        let l = summary_lines(&rounds, &[1]);
        assert!(
            l[0].starts_with("side by side  balance 1 thread(s): 1.500x SmallVCM bpt's paths/s"),
            "{l:?}"
        );
        assert!(
            l[0].ends_with("[median of 3 rounds: 1.500 1.200 2.000]"),
            "{l:?}"
        );
        // Median balance: 1e6 paths / 4.5 s.
        assert!(
            l[1].contains(&format!("{:.2}x", 1e6 / 4.5 / SMALLVCM_PATHS_1T)),
            "{l:?}"
        );
    }
}
