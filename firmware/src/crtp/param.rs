//! The param service's table (port 2): every entry of [`PARAM_TABLE`] (ids `0..N`, all
//! `float`, group and name split at the first `.`), then the stock parameters a client
//! commonly touches ([`EXTRA_PARAMS`], ids `N..`: the high-level commander's, the
//! estimator and controller choice, and the deck flags the stock PC client reads).
//! `docs/crtp-variables.md` lists them.

use swarmdeck_protocol::param::ParamTocEntry;
use swarmdeck_protocol::{PARAM_FLAG_CORE, PARAM_FLAG_READ_ONLY, ParamType, TocCrc, TocName};

use crate::params::{PARAM_TABLE, Params};

/// What a stock parameter maps onto.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Extra {
    GroupMask,
    EnHighLevel,
    Estimator,
    Controller,
    ExtPosStdDev,
    ExtQuatStdDev,
    /// A `deck.bc*` flag: 1 when that deck is fitted.
    Deck(u8),
}

/// A stock parameter outside [`PARAM_TABLE`].
#[derive(Clone, Copy, Debug)]
pub struct ExtraParam {
    /// Group.
    pub group: &'static str,
    /// Name within the group.
    pub name: &'static str,
    /// Type on the wire.
    pub ty: ParamType,
    /// Writes are refused (no effect possible).
    pub read_only: bool,
    /// What it does here.
    pub doc: &'static str,
    pub(crate) kind: Extra,
}

/// The stock parameters after [`PARAM_TABLE`], in id order.
pub const EXTRA_PARAMS: &[ExtraParam] = &[
    ExtraParam {
        group: "hlCommander",
        name: "groupmask",
        ty: ParamType::U8,
        read_only: false,
        doc: "Groups this drone belongs to: a high-level command with mask g is obeyed when g == 0 or g & groupmask != 0 (default 0: only commands to all groups).",
        kind: Extra::GroupMask,
    },
    ExtraParam {
        group: "commander",
        name: "enHighLevel",
        ty: ParamType::U8,
        read_only: false,
        doc: "Deprecated no-op, as in the stock firmware: the high-level commander is always on. Writes (cfclient writes 1 before each take-off) are kept and read back; they change nothing.",
        kind: Extra::EnHighLevel,
    },
    ExtraParam {
        group: "stabilizer",
        name: "estimator",
        ty: ParamType::U8,
        read_only: true,
        doc: "0: none of the stock estimators; Swarmdeck runs its own (Mahony AHRS corrected by mocap, third-order position filter). Read-only: it cannot be switched.",
        kind: Extra::Estimator,
    },
    ExtraParam {
        group: "stabilizer",
        name: "controller",
        ty: ParamType::U8,
        read_only: true,
        doc: "0: none of the stock controllers; Swarmdeck runs its own force-observer law (the pos/att groups). Read-only: it cannot be switched.",
        kind: Extra::Controller,
    },
    ExtraParam {
        group: "locSrv",
        name: "extPosStdDev",
        ty: ParamType::F32,
        read_only: true,
        doc: "Stock default 0.01 m. Not used: Swarmdeck's filters do not weight poses by a standard deviation (see pos.measLambda, ahrs.kpMocap). Read-only.",
        kind: Extra::ExtPosStdDev,
    },
    ExtraParam {
        group: "locSrv",
        name: "extQuatStdDev",
        ty: ParamType::F32,
        read_only: true,
        doc: "Stock default 4.5e-3. Not used, as locSrv.extPosStdDev. Read-only.",
        kind: Extra::ExtQuatStdDev,
    },
    deck(
        "bcFlow2",
        1,
        "Reported as 1 although no Flow deck is fitted: the position comes from motion capture, and the stock PC client (cfclient) enables its take-off, land and move buttons only when one of deck.bcFlow, bcFlow2, bcLighthouse4, bcLoco or bcDWM1000 is 1; it has no flag for motion capture. Of those, bcFlow2's other effect in cfclient (its Hover assist mode, hover setpoints) is one this drone flies.",
    ),
    deck("bcFlow", 0, "Flow deck v1: not fitted."),
    deck("bcZRanger", 0, "Z-ranger deck v1: not fitted."),
    deck(
        "bcZRanger2",
        0,
        "Z-ranger deck v2: not fitted (so cfclient offers no height-hold mode, whose z-distance setpoints this drone refuses).",
    ),
    deck("bcLighthouse4", 0, "Lighthouse deck: not fitted."),
    deck("bcLoco", 0, "Loco positioning deck: not fitted."),
    deck(
        "bcDWM1000",
        0,
        "Loco positioning deck, older name: not fitted.",
    ),
    deck("bcLedRing", 0, "LED-ring deck: not fitted."),
    deck("bcColorLedBot", 0, "Color LED deck, bottom: not fitted."),
    deck("bcColorLedTop", 0, "Color LED deck, top: not fitted."),
];

/// A read-only `deck.NAME` flag (stock: `uint8`, read-only, 1 when the deck was detected).
const fn deck(name: &'static str, fitted: u8, doc: &'static str) -> ExtraParam {
    ExtraParam {
        group: "deck",
        name,
        ty: ParamType::U8,
        read_only: true,
        doc,
        kind: Extra::Deck(fitted),
    }
}

/// Number of parameters in the TOC.
pub(crate) fn count() -> usize {
    PARAM_TABLE.len() + EXTRA_PARAMS.len()
}

/// A parameter of the TOC by id.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Entry {
    /// Index into [`PARAM_TABLE`].
    Law(usize),
    /// A stock parameter.
    Extra(&'static ExtraParam),
}

pub(crate) fn entry(id: u16) -> Option<Entry> {
    let id = usize::from(id);
    if id < PARAM_TABLE.len() {
        Some(Entry::Law(id))
    } else {
        EXTRA_PARAMS.get(id - PARAM_TABLE.len()).map(Entry::Extra)
    }
}

impl Entry {
    pub(crate) fn names(&self) -> (&'static str, &'static str) {
        match self {
            Self::Law(i) => PARAM_TABLE
                .get(*i)
                .and_then(|p| p.name.split_once('.'))
                .unwrap_or(("", "")),
            Self::Extra(e) => (e.group, e.name),
        }
    }

    pub(crate) fn ty(&self) -> ParamType {
        match self {
            Self::Law(_) => ParamType::F32,
            Self::Extra(e) => e.ty,
        }
    }

    pub(crate) fn read_only(&self) -> bool {
        match self {
            Self::Law(_) => false,
            Self::Extra(e) => e.read_only,
        }
    }

    pub(crate) fn type_byte(&self) -> u8 {
        let ro = if self.read_only() {
            PARAM_FLAG_READ_ONLY
        } else {
            0
        };
        PARAM_FLAG_CORE | ro | self.ty().code()
    }

    /// The value's little-endian bytes (at most 4).
    pub(crate) fn value_bytes(
        &self,
        params: &Params,
        group_mask: u8,
        en_high_level: u8,
    ) -> ([u8; 4], usize) {
        let f = |v: f32| (v.to_le_bytes(), 4);
        let b = |v: u8| ([v, 0, 0, 0], 1);
        match self {
            Self::Law(i) => f(params.get_index(*i).unwrap_or(0.0)),
            Self::Extra(e) => match e.kind {
                Extra::GroupMask => b(group_mask),
                Extra::EnHighLevel => b(en_high_level),
                Extra::Deck(fitted) => b(fitted),
                Extra::Estimator | Extra::Controller => b(0),
                Extra::ExtPosStdDev => f(0.01),
                Extra::ExtQuatStdDev => f(4.5e-3),
            },
        }
    }
}

pub(crate) fn toc_entry(id: u16) -> Option<ParamTocEntry> {
    let e = entry(id)?;
    let (group, name) = e.names();
    let toc_name = TocName::new(group, name).ok()?;
    ParamTocEntry::new(e.ty(), e.type_byte(), toc_name).ok()
}

pub(crate) fn toc_crc() -> u32 {
    (0..count())
        .filter_map(|id| entry(id as u16))
        .fold(TocCrc::new(), |c, e| {
            let (g, n) = e.names();
            c.entry(e.type_byte(), g.as_bytes(), n.as_bytes())
        })
        .finish()
}

/// The id of the parameter `group.name`.
pub(crate) fn find(group: &[u8], name: &[u8]) -> Option<u16> {
    (0..count()).find_map(|id| {
        let e = entry(id as u16)?;
        let (g, n) = e.names();
        (g.as_bytes() == group && n.as_bytes() == name).then_some(id as u16)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_entry_fits_a_reply_and_names_are_unique() {
        for id in 0..count() as u16 {
            let e = toc_entry(id).unwrap_or_else(|| panic!("param {id} does not fit"));
            let (g, n) = (e.name().group(), e.name().name());
            assert!(!g.is_empty() && !n.is_empty());
            assert_eq!(find(g, n), Some(id), "duplicate name at {id}");
        }
        assert!(toc_entry(count() as u16).is_none());
    }
}
