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
    /// Collision: detections not matching any push.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub false_detections: Option<usize>,
    /// Wall-clock time of the run [s].
    pub wall_s: f64,
    /// Drone 0's time series for plots (not printed in `--json`).
    #[serde(skip)]
    pub trace: Vec<TraceSample>,
}
