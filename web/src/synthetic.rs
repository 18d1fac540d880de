//! A synthetic swarm for the `?bench=N` page mode: N drones circling over a grid, with
//! setpoints, attitudes and disturbance forces, as telemetry frames (no server needed).

use swarmdeck_protocol::console::{
    Aabb, Activity, DroneState, FlightStatus, Scene, TelemetryFrame,
};

use crate::math;

/// The scene of the synthetic swarm: a geofence sized to hold `n` drones.
pub fn scene(n: usize) -> Scene {
    let half = half_extent_m(n) + 0.5;
    Scene {
        geofence: Aabb {
            min_m: [-half, -half, 0.0],
            max_m: [half, half, 2.5],
        },
        obstacles: vec![Aabb {
            min_m: [0.6, 0.6, 0.0],
            max_m: [1.0, 1.0, 1.2],
        }],
        manual_speed_m_s: 0.5,
    }
}

fn side(n: usize) -> usize {
    (n as f64).sqrt().ceil().max(1.0) as usize
}

fn spacing_m(n: usize) -> f32 {
    if n <= 16 { 0.8 } else { 0.35 }
}

fn half_extent_m(n: usize) -> f32 {
    side(n) as f32 * spacing_m(n) / 2.0
}

/// The frame at time `t_s` of a swarm of `n` drones.
pub fn frame(n: usize, seq: u64, t_s: f64) -> TelemetryFrame {
    let side = side(n);
    let spacing = spacing_m(n);
    let half = half_extent_m(n);
    let drones = (0..n)
        .map(|i| {
            let (gx, gy) = ((i % side) as f32, (i / side) as f32);
            let phase = i as f32 * 0.37;
            let w = 0.8 + (i % 7) as f32 * 0.05;
            let angle = t_s as f32 * w + phase;
            let r = spacing * 0.25;
            let centre = [
                gx * spacing - half + spacing / 2.0,
                gy * spacing - half + spacing / 2.0,
            ];
            let position_m = [
                centre[0] + r * angle.cos(),
                centre[1] + r * angle.sin(),
                1.0 + 0.3 * (angle * 0.5).sin(),
            ];
            let setpoint_m = [
                centre[0] + r * (angle + 0.3).cos(),
                centre[1] + r * (angle + 0.3).sin(),
                position_m[2],
            ];
            let velocity_m_s = [-r * w * angle.sin(), r * w * angle.cos(), 0.0];
            let yaw = angle + core::f32::consts::FRAC_PI_2;
            let tilt = 0.15;
            // Yaw, then a bank into the turn.
            let qy = math::quat_from_yaw(yaw);
            let (s, c) = (tilt / 2.0f32).sin_cos();
            let qr = [c, s, 0.0, 0.0];
            let attitude_wxyz = [
                qy[0] * qr[0] - qy[3] * qr[3],
                qy[0] * qr[1] - qy[3] * qr[2],
                qy[0] * qr[2] + qy[3] * qr[1],
                qy[0] * qr[3] + qy[3] * qr[0],
            ];
            let f = 0.05 * (1.0 + (angle * 1.3).sin());
            DroneState {
                id: i as u32,
                name: format!("cf{i}"),
                status: FlightStatus::Flying,
                activity: Activity::Mission,
                position_m,
                velocity_m_s,
                attitude_wxyz,
                setpoint_m,
                force_n: [f * angle.cos(), f * angle.sin(), 0.0],
                thrust_n: 0.33,
                battery_v: 3.9,
                current_a: 4.2,
                link_quality_pct: Some(98.0),
                mocap_ok: true,
                waypoint_index: None,
                no_force_estimate: false,
            }
        })
        .collect();
    TelemetryFrame {
        seq,
        t_s,
        wall_us: 0,
        drones,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_synthetic_drone_stays_inside_the_geofence() {
        for n in [1, 10, 100, 1000] {
            let fence = scene(n).geofence;
            for t in [0.0, 1.3, 7.9] {
                let f = frame(n, 0, t);
                assert_eq!(f.drones.len(), n);
                for d in &f.drones {
                    assert!(fence.contains(d.position_m), "{n} {t} {:?}", d.position_m);
                    let q = d.attitude_wxyz;
                    let norm = q.iter().map(|v| v * v).sum::<f32>().sqrt();
                    assert!((norm - 1.0).abs() < 1e-4);
                }
            }
        }
    }
}
