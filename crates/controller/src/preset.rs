//! Named controllers: a preset is a surface kind paired with a reaching law. The paper's
//! four are `ismc`, `ismc-era`, `ismc-sta` and `fosmc-sta`; the other two pairings are
//! named by the same rule (`ismc`/`fosmc` + nothing/`-era`/`-sta`).

use serde::{Deserialize, Serialize};

use crate::reaching::ReachingKind;
use crate::surface::SurfaceKind;

/// A surface kind paired with a reaching law.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Preset {
    /// Integral surface, constant reaching law (paper: ISMC).
    Ismc,
    /// Integral surface, exponential reaching law (paper: ISMC + ERA).
    IsmcEra,
    /// Integral surface, super-twisting (paper: ISMC + STA).
    IsmcSta,
    /// Fractional surface, constant reaching law.
    Fosmc,
    /// Fractional surface, exponential reaching law.
    FosmcEra,
    /// Fractional surface, super-twisting (paper: FOSMC + STA, the proposed method).
    FosmcSta,
}

impl Preset {
    /// The paper's four controllers, in the paper's order.
    pub const PAPER: [Preset; 4] = [Preset::Ismc, Preset::IsmcEra, Preset::IsmcSta, Preset::FosmcSta];

    /// Every preset.
    pub const ALL: [Preset; 6] =
        [Preset::Ismc, Preset::IsmcEra, Preset::IsmcSta, Preset::Fosmc, Preset::FosmcEra, Preset::FosmcSta];

    /// The preset's surface kind.
    pub fn surface(self) -> SurfaceKind {
        match self {
            Preset::Ismc | Preset::IsmcEra | Preset::IsmcSta => SurfaceKind::Integral,
            Preset::Fosmc | Preset::FosmcEra | Preset::FosmcSta => SurfaceKind::Fractional,
        }
    }

    /// The preset's reaching law.
    pub fn reaching(self) -> ReachingKind {
        match self {
            Preset::Ismc | Preset::Fosmc => ReachingKind::Constant,
            Preset::IsmcEra | Preset::FosmcEra => ReachingKind::Exponential,
            Preset::IsmcSta | Preset::FosmcSta => ReachingKind::SuperTwisting,
        }
    }

    /// The preset built from a surface kind and a reaching law.
    pub fn from_parts(surface: SurfaceKind, reaching: ReachingKind) -> Self {
        *Self::ALL.iter().find(|p| p.surface() == surface && p.reaching() == reaching).expect("all six pairs are named")
    }

    /// The name used in configuration files and tables.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Ismc => "ismc",
            Preset::IsmcEra => "ismc-era",
            Preset::IsmcSta => "ismc-sta",
            Preset::Fosmc => "fosmc",
            Preset::FosmcEra => "fosmc-era",
            Preset::FosmcSta => "fosmc-sta",
        }
    }

    /// The paper's label, for reports.
    pub fn label(self) -> &'static str {
        match self {
            Preset::Ismc => "ISMC",
            Preset::IsmcEra => "ISMC+ERA",
            Preset::IsmcSta => "ISMC+STA",
            Preset::Fosmc => "FOSMC",
            Preset::FosmcEra => "FOSMC+ERA",
            Preset::FosmcSta => "FOSMC+STA",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_pairing_round_trips() {
        for p in Preset::ALL {
            assert_eq!(Preset::from_parts(p.surface(), p.reaching()), p);
            let json = serde_json_like(p);
            assert_eq!(json, p.name());
        }
    }

    fn serde_json_like(p: Preset) -> String {
        // The serde name must equal `name()`: the kebab-case rename of the variant.
        let debug = format!("{p:?}");
        let mut out = String::new();
        for (i, c) in debug.chars().enumerate() {
            if c.is_uppercase() && i > 0 {
                out.push('-');
            }
            out.push(c.to_ascii_lowercase());
        }
        out
    }
}
