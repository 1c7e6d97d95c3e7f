//! "Did you mean …?" for mistyped names (scenes, estimators): the closest
//! candidate by Levenshtein edit distance (`strsim`), offered when it is at
//! most a third of the typed name's length away (at least 1 edit).

/// The candidate closest to `typed`, if it is close enough to be a typo.
pub fn closest<'a>(typed: &str, candidates: &[&'a str]) -> Option<&'a str> {
    let typed = typed.trim();
    let limit = (typed.chars().count() / 3).max(1);
    candidates
        .iter()
        .map(|c| (strsim::levenshtein(typed, c), *c))
        .filter(|&(d, _)| d > 0 && d <= limit)
        .min_by_key(|&(d, _)| d)
        .map(|(_, c)| c)
}

/// `" (did you mean 'x'?)"`, or "" when no candidate is close.
pub fn hint(typed: &str, candidates: &[&str]) -> String {
    closest(typed, candidates)
        .map(|c| format!(" (did you mean '{c}'?)"))
        .unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offers_only_near_names() {
        let names = ["cornell", "furnace", "veach-mis"];
        assert_eq!(closest("cornel", &names), Some("cornell"));
        assert_eq!(closest("furnance", &names), Some("furnace"));
        assert_eq!(closest("veach_mis", &names), Some("veach-mis"));
        assert_eq!(closest("cornell", &names), None, "an exact name is no typo");
        assert_eq!(closest("teapot", &names), None);
        assert_eq!(
            hint("balanse", &["balance", "power"]),
            " (did you mean 'balance'?)"
        );
        assert_eq!(hint("xyz", &["balance"]), "");
    }
}
