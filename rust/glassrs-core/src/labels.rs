//! The per-point label taxonomy (see docs/architecture.md), shared by the simulator, every detector and the maps.

/// What a beam met. Stored as `u8` in label arrays.
#[repr(u8)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Label {
    /// No return.
    None = 0,
    /// Return from an ordinary surface; the beam never met glass.
    Opaque = 1,
    /// Return from the glass surface itself (specular or diffuse).
    Glass = 2,
    /// The beam passed through glass and returned from what lies behind it.
    BehindGlass = 3,
    /// Ghost point: the beam was mirrored by glass and returned from elsewhere.
    Reflection = 4,
}

impl Label {
    /// All labels in id order.
    pub const ALL: [Label; 5] =
        [Label::None, Label::Opaque, Label::Glass, Label::BehindGlass, Label::Reflection];

    /// The label with this id, if any.
    pub fn from_u8(id: u8) -> Option<Label> {
        Label::ALL.get(id as usize).copied()
    }

    /// Upper-case name as used in docs and Python (`NONE`, `OPAQUE`, ...).
    pub fn name(self) -> &'static str {
        match self {
            Label::None => "NONE",
            Label::Opaque => "OPAQUE",
            Label::Glass => "GLASS",
            Label::BehindGlass => "BEHIND_GLASS",
            Label::Reflection => "REFLECTION",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_round_trip() {
        for l in Label::ALL {
            assert_eq!(Label::from_u8(l as u8), Some(l));
        }
        assert_eq!(Label::from_u8(5), None);
    }
}
