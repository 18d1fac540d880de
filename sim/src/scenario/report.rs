//! What a scenario run returns: scores, events and time series for plots.

use serde::Serialize;

/// One event raised during a scenario, as printed in `--json` output.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ScenarioEvent {
    /// Simulated time [s].
    pub t_s: f64,
    /// Drone index.
    pub drone: usize,
    /// Event name (`swarmdeck_firmware::EventKind::name`).
    pub kind: String,
}

/// One sample of the plotted time series (drone 0), taken at 100 Hz.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct TraceSample {
    /// Simulated time [s].
    pub t_s: f64,
    /// True position from the simulator [m].
    pub position_m: [f32; 3],
    /// Desired position `p_d` (after the setpoint filter) [m].
    pub position_desired_m: [f32; 3],
    /// Raw commanded setpoint [m].
    pub setpoint_raw_m: [f32; 3],
    /// External-force estimate `f̂_e` [N].
    pub force_estimate_n: [f32; 3],
    /// Collision band-pass force `f_c,H` [N].
    pub collision_force_n: [f32; 3],
    /// True roll, pitch, yaw [deg].
    pub attitude_deg: [f32; 3],
    /// Collective thrust command [N].
    pub thrust_n: f32,
}

/// The outcome of one scenario run. Serialises to the `--json` object.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct ScenarioReport {
    /// Scenario name.
    pub scenario: String,
    /// Seed of the run.
    pub seed: u64,
    /// `paper` or `full`.
    pub controller: String,
    /// Number of drones flown.
    pub drones: usize,
    /// Mocap frame tilt against gravity [deg].
    pub mocap_tilt_deg: f32,
    /// 3-D RMS error of the true position against `p_d`, over the scored window, all drones [m].
    pub rmse_m: f64,
    /// Per-axis RMS error against `p_d` [m].
    pub rmse_axis_m: [f64; 3],
    /// Mean horizontal offset against `p_d`: the norm of each drone's mean x/y error over the
    /// scored window, averaged over the drones [m] (the paper's "x/y offset").
    pub offset_xy_m: f64,
    /// 3-D RMS error against the raw commanded setpoint [m].
    pub rmse_raw_m: f64,
    /// Largest overshoot past a step's target, along the step (step scenario) [m].
    pub max_overshoot_m: Option<f64>,
    /// Largest overshoot as a fraction of the step size (step scenario).
    pub max_overshoot_ratio: Option<f64>,
    /// Largest true tilt from level over the scored window [deg].
    pub max_tilt_deg: f64,
    /// Scored window `[start, end]` [s].
    pub scored_window_s: [f64; 2],
    /// Every event raised.
    pub events: Vec<ScenarioEvent>,
    /// Landing: first contact with the box top from simulator truth [s].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contact_t_s: Option<f64>,
    /// Landing: when the landing was detected [s].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub detected_t_s: Option<f64>,
    /// Landing: whether all motors were stopped at the end.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub motors_stopped: Option<bool>,
    /// Collision: pushes applied (all drones).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pushes: Option<usize>,
    /// Collision: pushes detected within the detection window.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub detected: Option<usize>,
    /// Collision and landing events inside the scored window with no physical cause (no push,
    /// drone contact, box or floor contact within 0.6 s before; a landing event outside a
    /// commanded landing), all drones (`scenario::score`).
    pub false_detections: usize,
    /// Of `false_detections`, landing events outside a landing.
    pub false_landings: usize,
    /// A drone hit the floor, a box or another drone at more than 1 m/s, tilted beyond 90°,
    /// or was not in the state the scenario expected (at the end of the scored window, landed
    /// at the end).
    pub crashed: bool,
    /// What crashed first, and when.
    pub crash_reason: Option<String>,
    /// When the first crash happened [s].
    pub crash_t_s: Option<f64>,
    /// Collision scenarios: mean delay from push start to its detection [s].
    pub detection_delay_mean_s: Option<f64>,
    /// Collision scenarios: largest delay from push start to its detection [s].
    pub detection_delay_max_s: Option<f64>,
    /// Collision scenarios: mean angle between the estimated direction `c_d` and the push
    /// force [deg].
    pub direction_error_mean_deg: Option<f64>,
    /// Collision scenarios: largest angle between `c_d` and the push force [deg].
    pub direction_error_max_deg: Option<f64>,
    /// Largest tilt the streamed setpoints' accelerations need, `atan(|a_xy| / (g + a_z))`,
    /// over the scored window [deg] (`None`: no setpoint streamed while scored).
    pub required_tilt_deg: Option<f64>,
    /// Smallest distance between two drones' centres over the scored window, from simulator
    /// truth [m] (`None`: one drone, or more than 32).
    pub min_separation_m: Option<f64>,
    /// Command packets lost on every radio try (dropped).
    pub radio_dropped: u64,
    /// Command packets sent through the radio path.
    pub radio_sent: u64,
    /// Wall-clock time of the run [s].
    pub wall_s: f64,
    /// Drone 0's time series for plots (not printed in `--json`).
    #[serde(skip)]
    pub trace: Vec<TraceSample>,
}
