//! The parameter table: every gain, limit and constant of the control law, declared once
//! with its name, unit, range and default.
//!
//! Defaults are the paper's published values (Trizuljak et al., "Control of a small quadrotor
//! for swarm operation"), so `Params::default()` flies the law exactly as published.
//! [`Params::full`] switches on what this project adds beyond the paper.

/// How one parameter is described in the table.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParamInfo {
    /// Dotted name, `group.name` as in the stock firmware's param service.
    pub name: &'static str,
    /// Unit, `-` when dimensionless.
    pub unit: &'static str,
    /// Smallest allowed value.
    pub min: f32,
    /// Largest allowed value.
    pub max: f32,
    /// Default (the paper's value where it gives one).
    pub default: f32,
    /// One line of documentation.
    pub doc: &'static str,
}

/// Why a parameter could not be set. Nothing changes when one is returned.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ParamError {
    /// No parameter has this name or index.
    Unknown,
    /// NaN or infinite.
    NotFinite,
    /// Outside `[min, max]`.
    OutOfRange,
}

macro_rules! param_table {
    ($( $field:ident : $name:literal [$unit:literal] ($min:expr, $max:expr) = $default:expr, $doc:literal; )*) => {
        /// All tunable values of the flight code. Read by the loops every tick; set through
        /// [`Params::set`] (range-checked) or directly by trusted host code.
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct Params {
            $( #[doc = $doc] #[doc = concat!(" [", $unit, "]")] pub $field: f32, )*
        }

        impl Default for Params {
            fn default() -> Self {
                Self { $( $field: $default, )* }
            }
        }

        /// The table, in declaration order (the index is the param id).
        pub const PARAM_TABLE: &[ParamInfo] = &[
            $( ParamInfo { name: $name, unit: $unit, min: $min, max: $max, default: $default, doc: $doc }, )*
        ];

        impl Params {
            /// Value of the parameter with table index `index`.
            pub fn get_index(&self, index: usize) -> Option<f32> {
                let mut i = 0usize;
                $( if i == index { return Some(self.$field); } i += 1; )*
                let _ = i;
                None
            }

            fn slot_mut(&mut self, index: usize) -> Option<&mut f32> {
                let mut i = 0usize;
                $( if i == index { return Some(&mut self.$field); } i += 1; )*
                let _ = i;
                None
            }
        }
    };
}

param_table! {
    // --- vehicle model -----------------------------------------------------------------
    mass_kg: "model.mass" ["kg"] (0.01, 0.1) = 0.033, "Nominal mass used by the controllers (paper: 0.033 kg for every drone).";
    inertia_xx: "model.Jxx" ["kg·m²"] (1e-6, 1e-4) = 1.395e-5, "Inertia about body x (Förster 2015).";
    inertia_yy: "model.Jyy" ["kg·m²"] (1e-6, 1e-4) = 1.436e-5, "Inertia about body y (Förster 2015).";
    inertia_zz: "model.Jzz" ["kg·m²"] (1e-6, 1e-4) = 2.173e-5, "Inertia about body z (Förster 2015).";
    arm_m: "model.arm" ["m"] (0.01, 0.2) = 0.046, "Centre-to-motor distance L (firmware ARM_LENGTH).";
    torque_per_thrust_m: "model.k" ["m"] (0.001, 0.05) = 0.005964552, "Drag torque per thrust k = k_Q / k_F (Förster 2015).";
    motor_thrust_max_n: "model.thrustMax" ["N"] (0.05, 0.5) = 0.15, "Largest thrust one motor is allowed to give (paper: about 0.15 N).";
    motor_tau_s: "model.motorTau" ["s"] (0.0, 0.5) = 0.0, "Motor time constant the observers model (0 = paper: they use the command).";
    pwm_ref_v: "model.pwmRefV" ["V"] (2.5, 4.5) = 3.7, "Battery voltage at which the PWM-to-thrust fit holds (compensation reference).";
    // --- AHRS ----------------------------------------------------------------------------
    ahrs_kp_acc: "ahrs.kpAcc" ["1/s"] (0.0, 20.0) = 0.2, "Mahony proportional gain on the accelerometer tilt error.";
    ahrs_kp_mocap: "ahrs.kpMocap" ["1/s"] (0.0, 50.0) = 8.0, "Mahony proportional gain on the mocap orientation error.";
    ahrs_ki: "ahrs.ki" ["1/s"] (0.0, 5.0) = 1.0, "Mahony integral gain on the weighted error (gyro bias estimate).";
    gyro_lpf_hz: "ahrs.gyroLpf" ["Hz"] (5.0, 240.0) = 80.0, "Gyro low-pass cut-off (first order).";
    calib_qbm_w: "calib.qbmW" ["-"] (-1.0, 1.0) = 1.0, "Calibration quaternion q_bm (marker → body), w.";
    calib_qbm_x: "calib.qbmX" ["-"] (-1.0, 1.0) = 0.0, "Calibration quaternion q_bm, x.";
    calib_qbm_y: "calib.qbmY" ["-"] (-1.0, 1.0) = 0.0, "Calibration quaternion q_bm, y.";
    calib_qbm_z: "calib.qbmZ" ["-"] (-1.0, 1.0) = 0.0, "Calibration quaternion q_bm, z.";
    // --- attitude control ------------------------------------------------------------------
    att_kp_xy: "att.kpXY" ["1/s²"] (0.0, 2000.0) = 64.0, "Attitude P gain, roll and pitch (paper K_p = 64).";
    att_kp_z: "att.kpZ" ["1/s²"] (0.0, 2000.0) = 64.0, "Attitude P gain, yaw (paper K_p = 64).";
    att_kd_xy: "att.kdXY" ["1/s"] (0.0, 100.0) = 5.0, "Attitude D gain, roll and pitch (paper K_d = 5).";
    att_kd_z: "att.kdZ" ["1/s"] (0.0, 100.0) = 10.0, "Attitude D gain, yaw (paper K_d = 10).";
    att_prefilter_alpha: "att.alpha" ["1/s"] (1.0, 200.0) = 36.0, "Quaternion pre-filter parameter α (paper: 36).";
    att_prefilter_mode: "att.prefilterMode" ["-"] (0.0, 1.0) = 0.0, "Pre-filter reading: 0 = literal (ω̇ = α(−2ηε − ω)), 1 = critically damped (ω̇ = −α²·2ηε − 2αω).";
    att_do_gain: "att.kDO" ["1/s"] (0.0, 100.0) = 6.0, "Torque disturbance observer gain K_DO,a (paper: 6).";
    att_do_limit_nm: "att.dLimit" ["N·m"] (0.0, 0.01) = 0.002, "Largest torque-disturbance estimate used for compensation.";
    att_ff_accel: "att.ffAccel" ["-"] (0.0, 1.0) = 0.0, "Feed-forward of the pre-filter's angular acceleration (0 = paper).";
    // --- position control -------------------------------------------------------------------
    pos_kp_xy: "pos.kpXY" ["1/s²"] (0.0, 100.0) = 3.0, "Position P gain x, y (paper: 3.0).";
    pos_kp_z: "pos.kpZ" ["1/s²"] (0.0, 100.0) = 3.5, "Position P gain z (paper: 3.5).";
    pos_kd_xy: "pos.kdXY" ["1/s"] (0.0, 100.0) = 4.5, "Position D gain x, y (paper: 4.5).";
    pos_kd_z: "pos.kdZ" ["1/s"] (0.0, 100.0) = 6.0, "Position D gain z (paper: 6.0).";
    pos_ki_xy: "pos.kiXY" ["1/s³"] (0.0, 50.0) = 0.0, "Position integral gain x, y (0 = paper; beyond the paper).";
    pos_ki_z: "pos.kiZ" ["1/s³"] (0.0, 50.0) = 0.0, "Position integral gain z (0 = paper).";
    pos_i_limit_m_s: "pos.iLimit" ["m·s"] (0.0, 10.0) = 0.5, "Clamp on each component of the position integral.";
    pos_sp_lambda: "pos.spLambda" ["rad/s"] (0.5, 100.0) = 5.0, "Setpoint third-order filter Λ (paper: 5).";
    pos_meas_lambda: "pos.measLambda" ["rad/s"] (1.0, 200.0) = 30.0, "Measurement third-order filter Λ (paper: 30).";
    pos_fdo_xy: "pos.kDOXY" ["1/s"] (0.0, 50.0) = 2.5, "External-force observer gain x, y (paper: 2.5).";
    pos_fdo_z: "pos.kDOZ" ["1/s"] (0.0, 50.0) = 3.0, "External-force observer gain z (paper: 3.0).";
    pos_f_limit_xy_n: "pos.fLimitXY" ["N"] (0.0, 1.0) = 0.4, "Limit on |f_x|, |f_y| (paper: 0.4 N).";
    pos_f_limit_z_n: "pos.fLimitZ" ["N"] (0.0, 1.0) = 0.6, "Upper limit on f_z (paper: 0.6 N).";
    pos_meas_lead: "pos.measLead" ["-"] (0.0, 1.0) = 0.0, "Compensation of the measurement filter's lag (0 = paper, 1 = full).";
    mocap_latency_s: "mocap.latency" ["s"] (0.0, 0.03) = 0.0, "Pose latency the AHRS and the position loop compensate (0 = paper).";
    pos_mass_adapt: "pos.massAdapt" ["1/s"] (0.0, 5.0) = 0.0, "Rate of the effective-mass estimate (0 = paper: the observer holds the mass error as a force).";
    pos_fe_limit_n: "pos.feLimit" ["N"] (0.0, 1.0) = 0.3, "Largest force estimate used for compensation (guards the loop).";
    // --- state machine -------------------------------------------------------------------------
    takeoff_speed_m_s: "sm.takeoffSpeed" ["m/s"] (0.05, 2.0) = 0.5, "Climb rate of the take-off setpoint ramp.";
    land_speed_m_s: "sm.landSpeed" ["m/s"] (0.05, 2.0) = 0.3, "Descent rate of the landing setpoint ramp.";
    yaw_rate_max_rad_s: "sm.yawRateMax" ["rad/s"] (0.1, 10.0) = 1.5, "Largest rate at which a commanded heading is approached.";
    goto_speed_m_s: "sm.gotoSpeed" ["m/s"] (0.05, 3.0) = 1.0, "Speed of onboard GoTo moves.";
    land_force_n: "sm.landForce" ["N"] (0.0, 1.0) = 0.11, "Landing threshold on ‖f̂_e‖ (paper: 0.11 N).";
    land_fdo_z: "sm.landKDOZ" ["1/s"] (0.0, 50.0) = 0.0, "Force-observer z gain while landing (0 = keep pos.kDOZ, the paper).";
    land_min_descent_s: "sm.landMinTime" ["s"] (0.0, 5.0) = 0.3, "Landing detection is armed this long after the landing starts.";
    collision_force_n: "sm.collForce" ["N"] (0.0, 1.0) = 0.015, "Collision threshold on ‖f_c,H‖ (paper: 0.015 N).";
    collision_lpf_gain: "sm.collKL" ["1/s"] (0.1, 100.0) = 20.0, "Collision low-pass gain K_C,L (unstated in the paper).";
    collision_hpf_s: "sm.collTH" ["s"] (0.01, 10.0) = 0.5, "Collision high-pass time constant t_H (unstated in the paper).";
    collision_hpf_mode: "sm.collHpfMode" ["-"] (0.0, 1.0) = 1.0, "High-pass coefficient: 0 = paper's a = dt/(dt+t_H), 1 = textbook a = t_H/(t_H+dt).";
    collision_offset_m: "sm.collOffset" ["m"] (0.0, 2.0) = 0.2, "Reaction offset along the collision direction.";
    collision_hold_s: "sm.collHold" ["s"] (0.0, 30.0) = 3.0, "How long the reaction offset is held (paper: 3 s).";
    collision_rearm_s: "sm.collRearm" ["s"] (0.0, 10.0) = 1.5, "Collision detection stays disarmed this long after take-off or a reaction.";
    setpoint_warn_s: "sm.wdtWarn" ["s"] (0.05, 10.0) = 0.5, "No streamed setpoint for this long: hold position (stock: 500 ms).";
    setpoint_land_s: "sm.wdtLand" ["s"] (0.1, 30.0) = 2.0, "No streamed setpoint for this long: land (stock cuts at 2000 ms).";
    pose_timeout_s: "sm.poseTimeout" ["s"] (0.02, 5.0) = 0.2, "No mocap pose for this long: failsafe descent.";
    failsafe_cut_s: "sm.failsafeCut" ["s"] (0.5, 30.0) = 6.0, "Blind descent longest duration before the motors are cut.";
    battery_low_v: "pm.lowV" ["V"] (2.5, 4.2) = 3.2, "Low-battery threshold on the sag-compensated voltage (stock: 3.2 V).";
    battery_r_ohm: "pm.rInt" ["Ω"] (0.0, 1.0) = 0.12, "Battery internal resistance used to compensate sag with the measured current.";
    pos_gap_predict: "pos.gapPredict" ["-"] (0.0, 1.0) = 0.0, "Feed the measurement filter the last pose extrapolated over its age with the filter rate (through mocap dropouts) instead of the held pose (0 = paper).";
    att_lead_s: "att.leadTau" ["s"] (0.0, 0.2) = 0.0, "Lead time constant of the roll/pitch torque command's motor-lag compensation (1 + τ_l s)/(1 + τ_f s) (0 = paper: none).";
    att_lead_filter_s: "att.leadFilter" ["s"] (0.001, 0.1) = 0.01, "Filter time constant τ_f of that lead (bounds its high-frequency gain to τ_l/τ_f).";
    pos_outlier_gate_m: "pos.outlierGate" ["m"] (0.0, 1.0) = 0.0, "Drop a pose further than this from the last one extrapolated with the filter rate, at most 4 in a row (0 = paper: accept every pose).";
    collision_lag_s: "sm.collLagTau" ["s"] (0.0, 0.2) = 0.0, "Motor-lag uncertainty: collision detection discounts up to this times the low-passed modelled thrust rate along the thrust axis (0 = paper).";
    collision_vertical_margin_n: "sm.collVertMargin" ["N"] (0.0, 1.0) = 0.0, "Collision detection discounts up to this much of the vertical band-passed force (downwash of a drone above; 0 = paper).";
    pos_gap_inertial: "pos.gapInertial" ["rad/s"] (0.0, 50.0) = 0.0, "Bandwidth of the inertial predictor (position, velocity and accelerometer bias, pulled towards each pose) that feeds the measurement filter through pose gaps instead of the constant-velocity extrapolation of pos.gapPredict (0 = off, the paper).";
}

impl Params {
    /// The paper's law and gains exactly as printed (same as `default()`), with the literal
    /// reading of the attitude pre-filter. In this project's simulator it hovers in a ±0.1 m
    /// limit cycle and loses control under any manoeuvre: the pre-filter's slow pole (≈ −1
    /// rad/s), the lightly damped attitude loop (`K_d = 5` against `K_p = 64`, ζ ≈ 0.31) and the
    /// Λ = 30 measurement filter's lag leave the position loop almost no phase margin (see
    /// ARCHITECTURE.md, "The paper's gains").
    pub fn published() -> Self {
        Self::default()
    }

    /// The paper's law as it flies in simulation: [`Params::published`] with the two changes
    /// needed to hover, and nothing else: the critically damped pre-filter reading (one of the
    /// two readings of eq. 8 the paper's text allows) and the roll/pitch attitude D gain raised
    /// from 5 to 10 (ζ ≈ 0.6). No integral term, no lag compensation: the x/y offset from a
    /// tilted mocap frame shows exactly as the paper describes.
    pub fn paper() -> Self {
        Self {
            att_prefilter_mode: 1.0,
            att_kd_xy: 10.0,
            ..Self::default()
        }
    }

    /// This project's controller: the paper's law plus its proposed fix and tuning, each
    /// measured in the scenarios (BENCHMARKS.md):
    /// - a position integral term (the paper's proposed fix for its x/y offset from the mocap
    ///   frame's tilt against gravity, which the force observer cannot see);
    /// - the critically damped pre-filter with its angular-acceleration feed-forward;
    /// - a faster, well damped attitude loop (`K_p = 250`, `K_d = 22`, ζ ≈ 0.7);
    /// - compensation of the measurement filter's lag and of the pose latency (the paper's
    ///   manual-flight error was mostly this phase lag);
    /// - the pose extrapolated over its age with the measurement filter's rate (`pos.gapPredict`),
    ///   so that a mocap dropout does not stall the filter's input and the lag compensation
    ///   does not turn the catch-up into a tilt spike when poses return;
    /// - stiffer position gains (`K_p = 5`, `K_d = 5`);
    /// - a first-order motor model (30 ms) in both observers, so that thrust changes during
    ///   manoeuvres are not mistaken for external forces (and collisions);
    /// - an effective-mass estimate, so that a mass or thrust-scale error is not held as a
    ///   world-frame force that swings sideways (and reads as a collision) when the drone tilts;
    /// - a faster force observer in z while landing (15 instead of 3 rad/s), so the landing is
    ///   detected within a few ticks of the first contact instead of ~0.3 s after it.
    /// - a lead `(1 + 50 ms·s)/(1 + 10 ms·s)` on the roll/pitch torque command, so the attitude
    ///   loop keeps its phase margin when the motors lag 15–65 ms instead of the modelled 30 ms;
    /// - a mocap outlier gate (2 cm from the extrapolated last pose);
    /// - the torque-disturbance estimate bounded at 1 mN·m (twice the largest physical one);
    /// - collision detection that discounts what a motor-lag error (±35 ms) can fake along the
    ///   thrust axis, and 0.02 N of vertical force (downwash of a drone above), with the
    ///   threshold at 0.017 N instead of 0.015 N (the residual model error of the plant spread);
    /// - an inertial predictor (`pos.gapInertial`, 10 rad/s): through a mocap gap the
    ///   measurement filter follows the position dead-reckoned from the accelerometer instead
    ///   of the last pose extrapolated with the filter's lagging rate (a 172 ms dropout in the
    ///   middle of a 1 m step otherwise reads as 22 cm of lag and the drone overshoots by 18 %).
    pub fn full() -> Self {
        Self {
            att_prefilter_mode: 1.0,
            att_ff_accel: 1.0,
            att_kp_xy: 250.0,
            att_kd_xy: 22.0,
            pos_kp_xy: 5.0,
            pos_kd_xy: 5.0,
            pos_ki_xy: 3.0,
            pos_ki_z: 1.5,
            pos_meas_lead: 1.0,
            pos_gap_predict: 1.0,
            mocap_latency_s: 0.008,
            land_fdo_z: 15.0,
            motor_tau_s: 0.03,
            pos_mass_adapt: 1.0,
            att_do_limit_nm: 0.001,
            att_lead_s: 0.05,
            att_lead_filter_s: 0.01,
            pos_outlier_gate_m: 0.02,
            collision_lag_s: 0.035,
            collision_vertical_margin_n: 0.02,
            collision_force_n: 0.017,
            pos_gap_inertial: 10.0,
            ..Self::default()
        }
    }

    /// Index of the parameter called `name` in [`PARAM_TABLE`].
    pub fn index_of(name: &str) -> Option<usize> {
        PARAM_TABLE.iter().position(|p| p.name == name)
    }

    /// Value of the parameter called `name`.
    pub fn get(&self, name: &str) -> Option<f32> {
        Self::index_of(name).and_then(|i| self.get_index(i))
    }

    /// Sets the parameter at `index` after checking it is finite and in range.
    pub fn set_index(&mut self, index: usize, value: f32) -> Result<(), ParamError> {
        let info = PARAM_TABLE.get(index).ok_or(ParamError::Unknown)?;
        if !value.is_finite() {
            return Err(ParamError::NotFinite);
        }
        if value < info.min || value > info.max {
            return Err(ParamError::OutOfRange);
        }
        let slot = self.slot_mut(index).ok_or(ParamError::Unknown)?;
        *slot = value;
        Ok(())
    }

    /// Sets the parameter called `name` after checking it is finite and in range.
    pub fn set(&mut self, name: &str, value: f32) -> Result<(), ParamError> {
        let index = Self::index_of(name).ok_or(ParamError::Unknown)?;
        self.set_index(index, value)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_in_range_and_names_unique() {
        for (i, p) in PARAM_TABLE.iter().enumerate() {
            assert!(
                p.min <= p.default && p.default <= p.max,
                "{} default out of range",
                p.name
            );
            assert_eq!(Params::default().get_index(i), Some(p.default));
            assert_eq!(
                Params::index_of(p.name),
                Some(i),
                "duplicate name {}",
                p.name
            );
            assert!(p.name.contains('.'), "{} has no group", p.name);
        }
    }

    #[test]
    fn defaults_are_the_papers_gains() {
        let p = Params::default();
        assert_eq!(
            (p.att_kp_xy, p.att_kd_xy, p.att_kd_z, p.att_do_gain),
            (64.0, 5.0, 10.0, 6.0)
        );
        assert_eq!(
            (p.pos_kp_xy, p.pos_kp_z, p.pos_kd_xy, p.pos_kd_z),
            (3.0, 3.5, 4.5, 6.0)
        );
        assert_eq!((p.pos_fdo_xy, p.pos_fdo_z, p.mass_kg), (2.5, 3.0, 0.033));
        assert_eq!(
            (p.pos_sp_lambda, p.pos_meas_lambda, p.att_prefilter_alpha),
            (5.0, 30.0, 36.0)
        );
        assert_eq!(
            (p.land_force_n, p.collision_force_n, p.collision_hold_s),
            (0.11, 0.015, 3.0)
        );
    }

    #[test]
    fn set_rejects_bad_values_and_changes_nothing() {
        let mut p = Params::default();
        assert_eq!(p.set("pos.kpXY", f32::NAN), Err(ParamError::NotFinite));
        assert_eq!(p.set("pos.kpXY", 1e9), Err(ParamError::OutOfRange));
        assert_eq!(p.set("no.such", 1.0), Err(ParamError::Unknown));
        assert_eq!(
            p.set_index(PARAM_TABLE.len(), 1.0),
            Err(ParamError::Unknown)
        );
        assert_eq!(p, Params::default());
        p.set("pos.kpXY", 2.0).unwrap();
        assert_eq!(p.pos_kp_xy, 2.0);
    }
}
