//! The flight state machine as a pure transition table: `(state, trigger) → next state`.
//!
//! The table decides *whether* a transition happens; [`crate::Firmware`] performs the entry
//! actions (reset filters at motor start, start the landing ramp, apply the collision offset…).
//! A `None` means the trigger is ignored (for commands: refused) in that state.

use crate::types::FlightState;

/// Everything that can move the state machine.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Trigger {
    /// Take-off command.
    TakeoffCommand,
    /// Land command.
    LandCommand,
    /// Onboard go-to command.
    GoToCommand,
    /// A streamed setpoint.
    StreamedSetpoint,
    /// A manual attitude/thrust input.
    ManualInput,
    /// Emergency-stop command.
    EmergencyStopCommand,
    /// Reset command.
    ResetCommand,
    /// The take-off height was reached.
    TakeoffReached,
    /// The force estimate says the drone rests on something.
    LandingDetected,
    /// The band-passed force crossed the collision threshold.
    CollisionDetected,
    /// The collision reaction time ran out.
    ReactionDone,
    /// No streamed setpoint for the shutdown time.
    SetpointTimeout,
    /// No mocap pose for the pose timeout.
    PoseLost,
    /// Poses arrive again.
    PoseRecovered,
    /// The blind descent ran for its longest time.
    FailsafeTimeout,
    /// Manual thrust stayed at zero: the pilot put it down.
    ManualThrustZero,
}

/// The transition table.
pub fn next_state(state: FlightState, trigger: Trigger) -> Option<FlightState> {
    use FlightState as S;
    use Trigger as T;
    if trigger == T::EmergencyStopCommand {
        return Some(S::EmergencyStop);
    }
    match (state, trigger) {
        (S::Idle | S::Landed, T::TakeoffCommand) => Some(S::TakingOff),
        (S::Idle | S::Landed, T::StreamedSetpoint | T::ManualInput) => Some(S::Flying),

        (S::TakingOff, T::TakeoffReached) => Some(S::Flying),
        (S::TakingOff | S::Flying | S::CollisionReaction, T::LandCommand | T::SetpointTimeout) => {
            Some(S::Landing)
        }
        (S::TakingOff | S::Flying | S::CollisionReaction, T::GoToCommand | T::ManualInput) => {
            Some(S::Flying)
        }
        (S::TakingOff | S::Flying, T::StreamedSetpoint) => Some(S::Flying),
        // The stream (50 Hz) would cancel the reaction at once: it waits for the reaction.
        (S::CollisionReaction, T::StreamedSetpoint) => Some(S::CollisionReaction),
        (S::Flying, T::CollisionDetected) => Some(S::CollisionReaction),
        (S::Flying, T::ManualThrustZero) => Some(S::Landed),
        (S::CollisionReaction, T::ReactionDone) => Some(S::Flying),

        (S::Landing, T::LandingDetected) => Some(S::Landed),
        (S::Landing, T::TakeoffCommand) => Some(S::TakingOff),
        (S::Landing, T::GoToCommand | T::StreamedSetpoint) => Some(S::Flying),
        (S::Landing, T::LandCommand) => Some(S::Landing),

        (S::TakingOff | S::Flying | S::Landing | S::CollisionReaction, T::PoseLost) => {
            Some(S::FailsafeDescent)
        }
        (S::FailsafeDescent, T::LandingDetected | T::FailsafeTimeout) => Some(S::Landed),
        (S::FailsafeDescent, T::PoseRecovered) => Some(S::Landing),

        (S::EmergencyStop, T::ResetCommand) => Some(S::Idle),
        (S::Idle | S::Landed, T::ResetCommand) => Some(S::Idle),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use FlightState as S;
    use Trigger as T;

    const STATES: [FlightState; 8] = [
        S::Idle,
        S::TakingOff,
        S::Flying,
        S::Landing,
        S::Landed,
        S::CollisionReaction,
        S::FailsafeDescent,
        S::EmergencyStop,
    ];
    const TRIGGERS: [Trigger; 16] = [
        T::TakeoffCommand,
        T::LandCommand,
        T::GoToCommand,
        T::StreamedSetpoint,
        T::ManualInput,
        T::EmergencyStopCommand,
        T::ResetCommand,
        T::TakeoffReached,
        T::LandingDetected,
        T::CollisionDetected,
        T::ReactionDone,
        T::SetpointTimeout,
        T::PoseLost,
        T::PoseRecovered,
        T::FailsafeTimeout,
        T::ManualThrustZero,
    ];

    #[test]
    fn emergency_stop_wins_everywhere_and_only_reset_leaves_it() {
        for s in STATES {
            assert_eq!(
                next_state(s, T::EmergencyStopCommand),
                Some(S::EmergencyStop)
            );
        }
        for t in TRIGGERS {
            let expected = match t {
                T::ResetCommand => Some(S::Idle),
                T::EmergencyStopCommand => Some(S::EmergencyStop),
                _ => None,
            };
            assert_eq!(next_state(S::EmergencyStop, t), expected, "{t:?}");
        }
    }

    #[test]
    fn the_papers_flight_goes_idle_takeoff_fly_land_landed() {
        let mut s = S::Idle;
        for (t, expect) in [
            (T::TakeoffCommand, S::TakingOff),
            (T::TakeoffReached, S::Flying),
            (T::CollisionDetected, S::CollisionReaction),
            (T::ReactionDone, S::Flying),
            (T::LandCommand, S::Landing),
            (T::LandingDetected, S::Landed),
            (T::TakeoffCommand, S::TakingOff),
        ] {
            s = next_state(s, t).unwrap_or_else(|| panic!("{s:?} refused {t:?}"));
            assert_eq!(s, expect);
        }
    }

    #[test]
    fn a_streamed_setpoint_waits_for_the_collision_reaction_and_commands_end_it() {
        assert_eq!(
            next_state(S::CollisionReaction, T::StreamedSetpoint),
            Some(S::CollisionReaction)
        );
        for t in [T::GoToCommand, T::ManualInput] {
            assert_eq!(
                next_state(S::CollisionReaction, t),
                Some(S::Flying),
                "{t:?}"
            );
        }
        assert_eq!(
            next_state(S::CollisionReaction, T::LandCommand),
            Some(S::Landing)
        );
    }

    #[test]
    fn detections_only_count_where_they_make_sense() {
        for s in STATES {
            let landing = next_state(s, T::LandingDetected);
            assert_eq!(
                landing.is_some(),
                matches!(s, S::Landing | S::FailsafeDescent),
                "{s:?}"
            );
            let collision = next_state(s, T::CollisionDetected);
            assert_eq!(collision.is_some(), s == S::Flying, "{s:?}");
        }
    }

    #[test]
    fn motors_stop_only_through_landing_failsafe_manual_or_emergency() {
        for s in STATES.into_iter().filter(|s| s.motors_enabled()) {
            for t in TRIGGERS {
                if let Some(n) = next_state(s, t)
                    && !n.motors_enabled()
                {
                    assert!(
                        matches!(
                            t,
                            T::LandingDetected
                                | T::FailsafeTimeout
                                | T::ManualThrustZero
                                | T::EmergencyStopCommand
                        ),
                        "{s:?} --{t:?}--> {n:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn losing_poses_in_flight_always_starts_the_failsafe() {
        for s in STATES
            .into_iter()
            .filter(|s| s.motors_enabled() && *s != S::FailsafeDescent)
        {
            assert_eq!(next_state(s, T::PoseLost), Some(S::FailsafeDescent));
        }
        assert_eq!(next_state(S::Idle, T::PoseLost), None);
    }
}
