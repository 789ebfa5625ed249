//! Named controllers: a preset is a sliding surface paired with a reaching law,
//! `Preset { surface, reaching }`. Its name follows one rule, the surface's stem and the
//! law's suffix — `ismc` / `fosmc` + nothing / `-era` / `-sta` — so the paper's four
//! (`ismc`, `ismc-era`, `ismc-sta`, `fosmc-sta`) and the other pairings (`fosmc`,
//! `fosmc-era`) are aliases of their pairs, and a new reaching law or surface is named in
//! every pairing without a new list.

use std::borrow::Cow;

use wmr_model::Named;

use crate::reaching::ReachingKind;
use crate::surface::SurfaceKind;

/// A surface kind paired with a reaching law.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Preset {
    /// The sliding surface.
    pub surface: SurfaceKind,
    /// The reaching law.
    pub reaching: ReachingKind,
}

impl Preset {
    /// Integral surface, constant reaching law (paper: ISMC).
    pub const ISMC: Preset = Preset { surface: SurfaceKind::Integral, reaching: ReachingKind::Constant };
    /// Integral surface, exponential reaching law (paper: ISMC + ERA).
    pub const ISMC_ERA: Preset = Preset { surface: SurfaceKind::Integral, reaching: ReachingKind::Exponential };
    /// Integral surface, super-twisting (paper: ISMC + STA).
    pub const ISMC_STA: Preset = Preset { surface: SurfaceKind::Integral, reaching: ReachingKind::SuperTwisting };
    /// Fractional surface, super-twisting (paper: FOSMC + STA, the proposed method).
    pub const FOSMC_STA: Preset = Preset { surface: SurfaceKind::Fractional, reaching: ReachingKind::SuperTwisting };

    /// The paper's four controllers, in the paper's order.
    pub const PAPER: [Preset; 4] = [Preset::ISMC, Preset::ISMC_ERA, Preset::ISMC_STA, Preset::FOSMC_STA];

    /// Every pairing of a surface and a reaching law: surfaces slowest, in the order of
    /// [`SurfaceKind::ALL`] and [`ReachingKind::ALL`].
    pub fn all() -> Vec<Preset> {
        SurfaceKind::ALL
            .iter()
            .flat_map(|&surface| ReachingKind::ALL.iter().map(move |&reaching| Preset { surface, reaching }))
            .collect()
    }

    /// The label used in reports and in the paper: `ISMC+ERA`, `FOSMC+STA`.
    pub fn label(self) -> String {
        format!("{}{}", self.surface.preset_stem().1, self.reaching.preset_suffix().1)
    }
}

impl Named for Preset {
    fn variants() -> Vec<Self> {
        Preset::all()
    }

    fn name(self) -> Cow<'static, str> {
        Cow::Owned(format!("{}{}", self.surface.preset_stem().0, self.reaching.preset_suffix().0))
    }
}

wmr_model::by_name!(Preset);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_labels_follow_the_rule() {
        let names: Vec<String> = Preset::names();
        assert_eq!(names, ["ismc", "ismc-era", "ismc-sta", "fosmc", "fosmc-era", "fosmc-sta"]);
        let labels: Vec<String> = Preset::all().into_iter().map(Preset::label).collect();
        assert_eq!(labels, ["ISMC", "ISMC+ERA", "ISMC+STA", "FOSMC", "FOSMC+ERA", "FOSMC+STA"]);
        assert_eq!(Preset::PAPER.map(|p| p.name().into_owned()), ["ismc", "ismc-era", "ismc-sta", "fosmc-sta"]);
    }

    #[test]
    fn every_preset_round_trips_through_serde_and_from_str() {
        for p in Preset::all() {
            let json = serde_json::to_string(&p).unwrap();
            assert_eq!(json, format!("\"{}\"", p.name()));
            assert_eq!(serde_json::from_str::<Preset>(&json).unwrap(), p);
            assert_eq!(p.name().parse::<Preset>().unwrap(), p);
            assert_eq!(p.to_string(), p.name());
        }
        let err = serde_json::from_str::<Preset>("\"pid\"").unwrap_err().to_string();
        assert!(
            err.starts_with(
                "unknown variant `pid`, expected one of `ismc`, `ismc-era`, `ismc-sta`, `fosmc`, `fosmc-era`, `fosmc-sta`"
            ),
            "{err}"
        );
        assert_eq!(
            "fosmc_sta".parse::<Preset>().unwrap_err(),
            "unknown variant `fosmc_sta`, expected one of `ismc`, `ismc-era`, `ismc-sta`, `fosmc`, `fosmc-era`, \
             `fosmc-sta`; did you mean `fosmc-sta`?"
        );
    }
}
