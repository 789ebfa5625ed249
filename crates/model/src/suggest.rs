//! The "did you mean" of a refused name: the one known name close enough to a mistyped
//! one (a metric, a parameter path, a column, a preset) to be worth suggesting.
//!
//! Two rules, in this order, both ignoring case:
//!
//! 1. **A few edits away.** The Damerau–Levenshtein distance (insertions, deletions,
//!    substitutions and swaps of adjacent characters) is at most a quarter of the
//!    name's length, and at least one edit is allowed for names of two or more
//!    characters: `ise_z` → `ise_x`, `surfce.alpha` → `surface.alpha`. Of several
//!    candidates, the nearest wins; of equally near ones, the first in the order given.
//! 2. **The last part of exactly one name.** A name of three or more characters that is
//!    what follows the last `.` or `_` of one candidate and of no other: `alpha` →
//!    `surface_alpha`, `onset` → `fault.onset`.
//!
//! Anything else gets no suggestion: a wrong guess is worse than none.

/// The candidate closest to `name` by the rules of this module, if one is close enough.
/// A candidate equal to `name` is never suggested.
///
/// ```
/// use wmr_model::closest;
/// assert_eq!(closest("ise_z", ["ise_x", "iae_x", "chatter_right"]), Some("ise_x"));
/// assert_eq!(closest("pid", ["ismc", "ismc-sta", "fosmc-sta"]), None);
/// ```
pub fn closest<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let typed = name.to_lowercase();
    let len = typed.chars().count();
    let allowed = if len < 2 { 0 } else { (len / 4).max(1) };
    let candidates: Vec<&'a str> = candidates.into_iter().filter(|c| *c != name).collect();
    let near = candidates
        .iter()
        .map(|c| (strsim::damerau_levenshtein(&typed, &c.to_lowercase()), *c))
        .filter(|(d, _)| *d <= allowed)
        // `min_by_key` keeps the first of equal keys: ties go to the earlier candidate.
        .min_by_key(|(d, _)| *d);
    if let Some((_, c)) = near {
        return Some(c);
    }
    if len < 3 {
        return None;
    }
    let mut ending = candidates.iter().filter(|c| {
        let c = c.to_lowercase();
        c.rsplit(['.', '_']).next() == Some(typed.as_str()) && c.len() > typed.len()
    });
    match (ending.next(), ending.next()) {
        (Some(c), None) => Some(c),
        _ => None,
    }
}

/// The words a message adds for a suggestion: `` ; did you mean `x`?`` (and nothing
/// without one), written after the refused name.
pub fn did_you_mean(suggestion: Option<&str>) -> String {
    suggestion.map(|s| format!("; did you mean `{s}`?")).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    const METRICS: [&str; 6] = ["ise_x", "ise_y", "iae_x", "ise_x_post", "ise_y_post", "chatter_right"];

    #[test]
    fn a_name_a_few_edits_away_is_suggested() {
        assert_eq!(closest("ise_z", METRICS), Some("ise_x"));
        assert_eq!(closest("ise_x_pots", METRICS), Some("ise_x_post")); // a swap is one edit
        assert_eq!(closest("chatter_rigth", METRICS), Some("chatter_right"));
        assert_eq!(closest("ISE_X", METRICS), Some("ise_x")); // case is ignored
        let paths = ["surface.alpha", "surface.epsilon", "fault.onset", "fault.loss"];
        assert_eq!(closest("surfce.alpha", paths), Some("surface.alpha"));
        assert_eq!(closest("surface.alfa", paths), Some("surface.alpha"));
        assert_eq!(closest("fosmc_sta", ["ismc", "ismc-sta", "fosmc-sta"]), Some("fosmc-sta"));
    }

    #[test]
    fn a_wildly_different_name_gets_no_suggestion() {
        assert_eq!(closest("pid", ["ismc", "ismc-era", "ismc-sta", "fosmc-sta"]), None);
        assert_eq!(closest("speed", METRICS), None);
        assert_eq!(closest("ise", METRICS), None); // two edits in three characters
        assert_eq!(closest("x", ["y", "k"]), None); // one letter for another is no typo
        assert_eq!(closest("", METRICS), None);
        assert_eq!(closest("ise_z", []), None);
        // Within the allowance only: three edits in twelve characters, not four.
        assert_eq!(closest("surfxyz.alpha", ["surface.alpha"]), Some("surface.alpha"));
        assert_eq!(closest("sxrfxyz.alpha", ["surface.alpha"]), None);
    }

    #[test]
    fn ties_go_to_the_first_candidate_and_nearer_beats_earlier() {
        // `ise_z` is one edit from both `ise_x` and `ise_y`: the first given wins.
        assert_eq!(closest("ise_z", ["ise_x", "ise_y"]), Some("ise_x"));
        assert_eq!(closest("ise_z", ["ise_y", "ise_x"]), Some("ise_y"));
        // `ise_post` is two edits from both post-fault ISEs.
        assert_eq!(closest("ise_post", METRICS), Some("ise_x_post"));
        // One edit beats two, whatever the order.
        assert_eq!(closest("ise_x_psot", ["ise_y_post", "ise_x_post"]), Some("ise_x_post"));
    }

    #[test]
    fn the_last_part_of_exactly_one_name_is_suggested() {
        let columns = ["index", "surface_alpha", "surface_epsilon", "fault_onset", "reaching_k", "kinematic_k"];
        assert_eq!(closest("alpha", columns), Some("surface_alpha"));
        assert_eq!(closest("onset", ["fault.onset", "fault.ramp"]), Some("fault.onset"));
        assert_eq!(closest("k", columns), None); // too short to go by
        assert_eq!(closest("gain", ["observer.gain", "nominal.gain"]), None); // two names end so
    }

    #[test]
    fn the_name_itself_is_never_suggested() {
        assert_eq!(closest("fault", ["fault", "faults"]), Some("faults"));
        assert_eq!(closest("ise_x", ["ise_x"]), None);
    }

    #[test]
    fn the_words_follow_the_refused_name() {
        assert_eq!(format!("not a metric{}", did_you_mean(Some("ise_x"))), "not a metric; did you mean `ise_x`?");
        assert_eq!(did_you_mean(None), "");
    }
}
