//! Scripted, scored flights: the paper's experiments (hover, step, manual, landing,
//! collision) and harsher ones (collision-hard, swarm); see `docs/scenarios.md`.

pub mod radio_path;
mod report;
mod runner;
pub mod score;
mod stick;

pub use report::{ScenarioEvent, ScenarioReport, TraceSample};
pub use runner::{run, run_with};
pub use stick::{StickIntegrator, Sticks, smooth_sticks};

impl Controller {
    /// The CLI name.
    pub fn name(self) -> &'static str {
        match self {
            Self::Paper => "paper",
            Self::Full => "full",
        }
    }

    /// Parses a CLI name.
    pub fn parse(name: &str) -> Option<Self> {
        [Self::Paper, Self::Full]
            .into_iter()
            .find(|c| c.name() == name)
    }

    /// The firmware parameters of this preset.
    pub fn params(self) -> swarmdeck_firmware::Params {
        match self {
            Self::Paper => swarmdeck_firmware::Params::paper(),
            Self::Full => swarmdeck_firmware::Params::full(),
        }
    }
}

/// Which controller preset flies the scenario.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Controller {
    /// The paper's law exactly as published.
    Paper,
    /// The paper's law with this project's fixes and tuning.
    Full,
}

/// The scenarios.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ScenarioName {
    /// Take off to 0.6 m, hold 20 s, land.
    Hover,
    /// Four 1 m steps forming a square, 5 s each, at 0.6 m.
    Step,
    /// A scripted stick profile moving the setpoint at up to 1.5 m/s for 30 s.
    Manual,
    /// Descend onto a 0.5 m box; detect the landing and stop the motors.
    Landing,
    /// Gentle pushes from different directions during hover.
    Collision,
    /// Short, vertical and off-centre pushes, a push during a manoeuvre and one right after
    /// the detector re-arms.
    CollisionHard,
    /// Eight drones crossing, one passing 0.4 m above another, one landing under a hovering
    /// drone (always 8 drones, whatever `drones` says).
    Swarm,
}

impl ScenarioName {
    /// All scenarios.
    pub const ALL: [Self; 7] = [
        Self::Hover,
        Self::Step,
        Self::Manual,
        Self::Landing,
        Self::Collision,
        Self::CollisionHard,
        Self::Swarm,
    ];

    /// The CLI name.
    pub fn name(self) -> &'static str {
        match self {
            Self::Hover => "hover",
            Self::Step => "step",
            Self::Manual => "manual",
            Self::Landing => "landing",
            Self::Collision => "collision",
            Self::CollisionHard => "collision-hard",
            Self::Swarm => "swarm",
        }
    }

    /// Parses a CLI name.
    pub fn parse(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|s| s.name() == name)
    }
}

/// How the scenario's commands reach the drones.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum CommandPath {
    /// As the server sends them: CRTP packets through a lossy, retried, delayed radio path
    /// (`world.radio`), and mocap poses as CRTP ext-pose packets ([`crate::MocapLink::Crtp`]).
    #[default]
    Radio,
    /// Handed to the firmware directly, poses too (exact comparisons in tests).
    Direct,
}

/// Options of a scenario run.
#[derive(Clone, Debug, PartialEq)]
pub struct ScenarioConfig {
    /// RNG seed: the same seed gives the same run.
    pub seed: u64,
    /// Number of drones (each flies the same script, offset on a grid).
    pub drones: usize,
    /// Tilt of the mocap frame against gravity [deg]; when not 0 it replaces the world's
    /// `mocap.tilt_deg` (the CLI's `--mocap-tilt-deg` shorthand).
    pub mocap_tilt_deg: f32,
    /// Controller preset.
    pub controller: Controller,
    /// Physics rate [Hz] (a multiple of 500).
    pub physics_hz: u32,
    /// Firmware parameters instead of the controller preset's (ablations, tuning).
    pub params: Option<swarmdeck_firmware::Params>,
    /// The world the drones fly in (plant truth, sensors, air, radio). The scenario sets its
    /// seed and physics rate from the fields above and adds its own obstacles.
    pub world: crate::WorldConfig,
    /// How commands reach the drones.
    pub command_path: CommandPath,
}

impl Default for ScenarioConfig {
    fn default() -> Self {
        Self {
            seed: 1,
            drones: 1,
            mocap_tilt_deg: 0.0,
            controller: Controller::Full,
            physics_hz: 1000,
            params: None,
            world: crate::WorldConfig::default(),
            command_path: CommandPath::Radio,
        }
    }
}
