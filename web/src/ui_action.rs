//! The console's buttons as typed actions: each element with a `data-action` attribute (in
//! `assets/index.html`, or in rows the console writes) names one [`UiAction`]; the browser half
//! parses the attribute here and matches on the enum, so an unknown name is an error the console
//! shows, not a click that silently does nothing.

use core::fmt;

/// What a click on a `data-action` element asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UiAction {
    /// Emergency stop of every drone.
    EmergencyStop,
    /// Take off every drone (to the height field's value).
    TakeoffAll,
    /// Land every drone.
    LandAll,
    /// Hold every drone where it is.
    HoverAll,
    /// Clear every drone's emergency stop and failsafe latch.
    ResetAll,
    /// Take off the selection.
    TakeoffSelected,
    /// Land the selection.
    LandSelected,
    /// Hold the selection where it is.
    HoverSelected,
    /// Select a drone from its table row (`data-id`).
    Select {
        /// The drone's id.
        id: u32,
    },
    /// Empty the selection.
    ClearSelection,
    /// Move the selection's centroid to the height field's value.
    SetHeight,
    /// Delete one waypoint (`data-index`).
    WaypointDelete {
        /// The waypoint's place in the list, from 0.
        index: usize,
    },
    /// Delete every waypoint.
    WaypointClear,
    /// Fly the selection through the waypoints.
    WaypointSend,
    /// Pause or resume the replay.
    ReplayToggle,
    /// Save the gamepad mapping form.
    SettingsSave,
    /// Restore the default gamepad mapping.
    SettingsReset,
}

/// Why a `data-action` element names no action.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum UiActionError {
    /// The name is not an action of this console.
    Unknown(String),
    /// The action needs an attribute the element lacks or has malformed.
    BadArgument {
        /// The action's name.
        action: &'static str,
        /// The attribute (`data-id`, `data-index`).
        attribute: &'static str,
    },
}

impl fmt::Display for UiActionError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Unknown(name) => write!(f, "unknown console action `{name}`"),
            Self::BadArgument { action, attribute } => {
                write!(f, "console action `{action}` needs a numeric {attribute}")
            }
        }
    }
}

impl std::error::Error for UiActionError {}

/// The attribute-free actions by their `data-action` names.
const SIMPLE: [(&str, UiAction); 15] = [
    ("estop", UiAction::EmergencyStop),
    ("takeoff-all", UiAction::TakeoffAll),
    ("land-all", UiAction::LandAll),
    ("hover-all", UiAction::HoverAll),
    ("reset-all", UiAction::ResetAll),
    ("takeoff-sel", UiAction::TakeoffSelected),
    ("land-sel", UiAction::LandSelected),
    ("hover-sel", UiAction::HoverSelected),
    ("clear-selection", UiAction::ClearSelection),
    ("set-height", UiAction::SetHeight),
    ("wp-clear", UiAction::WaypointClear),
    ("wp-send", UiAction::WaypointSend),
    ("replay-toggle", UiAction::ReplayToggle),
    ("settings-save", UiAction::SettingsSave),
    ("settings-reset", UiAction::SettingsReset),
];

/// `data-action` of a drone table row's select button (with `data-id`).
pub const SELECT: &str = "select";
/// `data-action` of a waypoint's delete button (with `data-index`).
pub const WAYPOINT_DELETE: &str = "wp-delete";

impl UiAction {
    /// Parses an element's `data-action`, with its `data-id` and `data-index` attributes.
    pub fn parse(
        action: &str,
        data_id: Option<&str>,
        data_index: Option<&str>,
    ) -> Result<Self, UiActionError> {
        if let Some((_, a)) = SIMPLE.iter().find(|(name, _)| *name == action) {
            return Ok(*a);
        }
        match action {
            SELECT => data_id
                .and_then(|s| s.parse().ok())
                .map(|id| Self::Select { id })
                .ok_or(UiActionError::BadArgument {
                    action: SELECT,
                    attribute: "data-id",
                }),
            WAYPOINT_DELETE => data_index
                .and_then(|s| s.parse().ok())
                .map(|index| Self::WaypointDelete { index })
                .ok_or(UiActionError::BadArgument {
                    action: WAYPOINT_DELETE,
                    attribute: "data-index",
                }),
            other => Err(UiActionError::Unknown(other.to_owned())),
        }
    }

    /// The `data-action` name of this action.
    pub fn name(self) -> &'static str {
        match self {
            Self::Select { .. } => SELECT,
            Self::WaypointDelete { .. } => WAYPOINT_DELETE,
            simple => SIMPLE
                .iter()
                .find(|(_, a)| *a == simple)
                .map_or("", |(name, _)| name),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every `data-action` value in a page.
    fn actions_in(html: &str) -> Vec<&str> {
        html.split("data-action=\"")
            .skip(1)
            .filter_map(|rest| rest.split('"').next())
            .collect()
    }

    #[test]
    fn every_button_of_the_page_is_an_action() {
        let html = include_str!("../../assets/index.html");
        let names = actions_in(html);
        assert!(names.len() >= SIMPLE.len(), "{names:?}");
        for name in names {
            let a = UiAction::parse(name, None, None)
                .unwrap_or_else(|e| panic!("index.html's data-action: {e}"));
            assert_eq!(a.name(), name);
        }
    }

    #[test]
    fn every_simple_action_is_on_the_page() {
        let html = include_str!("../../assets/index.html");
        let names = actions_in(html);
        for (name, _) in SIMPLE {
            assert!(names.contains(&name), "no button for `{name}`");
        }
    }

    #[test]
    fn row_actions_need_their_numbers() {
        assert_eq!(
            UiAction::parse("select", Some("7"), None),
            Ok(UiAction::Select { id: 7 })
        );
        assert_eq!(
            UiAction::parse("wp-delete", None, Some("2")),
            Ok(UiAction::WaypointDelete { index: 2 })
        );
        assert!(matches!(
            UiAction::parse("select", Some("seven"), None),
            Err(UiActionError::BadArgument { .. })
        ));
        assert!(matches!(
            UiAction::parse("wp-delete", None, None),
            Err(UiActionError::BadArgument { .. })
        ));
        assert_eq!(UiAction::Select { id: 1 }.name(), "select");
    }

    #[test]
    fn unknown_names_are_errors_that_say_the_name() {
        let e = UiAction::parse("launch-all", None, None).unwrap_err();
        assert_eq!(e, UiActionError::Unknown("launch-all".into()));
        assert!(e.to_string().contains("launch-all"));
    }
}
