//! The `sim` link's far end: simulated drones reached only through CRTP bytes over the
//! simulated Crazyradio medium (`swarmdeck_sim::radio::SimRadio`).
//!
//! [`CellRadio`] is one simulated Crazyradio and the radio chips of the drones it reaches (a
//! range of a [`World`]'s drones); it is the medium of one `SimLink`. It times each exchange
//! the host makes (a unicast with its ack, or a broadcast) on its own clock but does not own
//! the world: whoever steps the world hands what the chips heard to the drones' flight code
//! ([`CellRadio::deliver`]) and gives each chip the packets its drone queued as future acks
//! ([`CellRadio::refill`]). So several radios, each with its own clock, can share one world:
//! the mission server steps its single world to the earliest radio clock before each exchange
//! (`runtime.rs`). A drone's radio chip is modelled as two queues: the bytes it heard go to its
//! flight code (`CrtpDrone::receive`) once the exchange is over, and the ack it attaches is the
//! oldest packet its flight code had queued before that exchange (a reply to the packet just
//! heard comes back on a later ack, as on a real Crazyflie).
//!
//! [`WorldRadio`] is the one-radio case: a [`World`] and one [`CellRadio`] for all its drones;
//! the world is stepped to the medium's clock after each exchange, so the drones fly in step
//! with the radio traffic, in virtual time.
//!
//! Duplicates: with lossless link conditions (the default) every packet arrives once. With ack
//! loss the medium delivers duplicates, as the air does; the host side must then run safelink
//! (`SimRadio` carries the header bits unchanged), which `SimLink` does not do yet.

use std::collections::VecDeque;
use std::ops::Range;

use swarmdeck_protocol::RawPacket;
use swarmdeck_sim::World;
use swarmdeck_sim::radio::{
    RadioAddress as SimAddress, RadioConfig, RadioEndpoint, RadioError, RadioEvent, SimRadio,
};

use super::RadioAddress;
use super::sim::{SimAck, SimChannel, SimMedium};

/// One drone's radio chip: what it heard, and the acks it has ready.
#[derive(Debug, Default)]
struct Chip {
    heard: Vec<Vec<u8>>,
    acks: VecDeque<RawPacket>,
}

impl RadioEndpoint for Chip {
    fn deliver(&mut self, bytes: &[u8]) {
        self.heard.push(bytes.to_vec());
    }

    fn ack_payload(&mut self) -> Option<RawPacket> {
        self.acks.pop_front()
    }
}

/// Largest number of ack payloads a chip holds (the nRF51's queue is short).
const ACK_QUEUE: usize = 8;

/// The radio address of drone `i` of one radio: `E7 E7 E7 E7 i` for the first 256, then the
/// fourth byte counts on (`E7 E7 E7 E8 00` is drone 256), so every drone has its own address.
pub fn address(i: usize) -> RadioAddress {
    let hi = (0xE7 + (i >> 8)) as u8;
    RadioAddress([0xE7, 0xE7, 0xE7, hi, (i & 0xFF) as u8])
}

/// Steps `world` to the physics step nearest to `t_us` [µs] of virtual time (so within half a
/// step of it); a time at or before the world's changes nothing.
pub fn step_world_to(world: &mut World, t_us: u64) {
    let hz = u128::from(world.config().physics_hz);
    let target = (u128::from(t_us) * hz + 500_000) / 1_000_000;
    let step = u128::from(world.step_count());
    if target > step {
        world.run_steps((target - step).min(u128::from(u64::MAX)) as u64);
    }
}

/// One simulated Crazyradio and the chips of the drones it reaches: drones
/// `first..first + count` of some [`World`], drone `first + j` answering on [`address`]`(j)`.
pub struct CellRadio {
    radio: SimRadio,
    chips: Vec<Chip>,
    first: usize,
    /// Packets the flight code refused or the medium could not carry.
    refused: u64,
}

impl std::fmt::Debug for CellRadio {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CellRadio")
            .field("drones", &self.drones())
            .field("now_us", &self.radio.now_us())
            .field("refused", &self.refused)
            .finish()
    }
}

impl CellRadio {
    /// A radio with `config` for `count` drones, the world's drones `first..first + count`.
    pub fn new(first: usize, count: usize, config: RadioConfig) -> Result<Self, RadioError> {
        let mut radio = SimRadio::new(config)?;
        for j in 0..count {
            radio.add_drone(SimAddress::from_bytes(address(j).0), j)?;
        }
        Ok(Self {
            radio,
            chips: (0..count).map(|_| Chip::default()).collect(),
            first,
            refused: 0,
        })
    }

    /// The world indices of the drones this radio reaches.
    pub fn drones(&self) -> Range<usize> {
        self.first..self.first + self.chips.len()
    }

    /// The medium's clock [µs of virtual time].
    pub fn now_us(&self) -> u64 {
        self.radio.now_us()
    }

    /// The medium (statistics, link conditions).
    pub fn radio(&self) -> &SimRadio {
        &self.radio
    }

    /// The medium, to change link conditions.
    pub fn radio_mut(&mut self) -> &mut SimRadio {
        &mut self.radio
    }

    /// Packets refused by a drone's flight code or by the medium, so far.
    pub fn refused(&self) -> u64 {
        self.refused
    }

    /// Lets the medium's clock run to `t_us` [µs] without transmitting (the radio idle). A
    /// time before the medium's clock changes nothing.
    pub fn idle_to(&mut self, t_us: u64) {
        if t_us > self.radio.now_us() && self.radio.poll(t_us, &mut self.chips).is_err() {
            self.refused += 1;
        }
    }

    /// Hands what each chip heard to its drone's flight code in `world`.
    pub fn deliver(&mut self, world: &mut World) {
        for (j, chip) in self.chips.iter_mut().enumerate() {
            for bytes in chip.heard.drain(..) {
                if world.crtp_receive(self.first + j, &bytes).is_err() {
                    self.refused += 1;
                }
            }
        }
    }

    /// Lets each chip take the packets its drone in `world` has queued, as future acks.
    pub fn refill(&mut self, world: &mut World) {
        for (j, chip) in self.chips.iter_mut().enumerate() {
            while chip.acks.len() < ACK_QUEUE {
                match world.crtp_pop_downlink(self.first + j) {
                    Some(p) => chip.acks.push_back(p),
                    None => break,
                }
            }
        }
    }
}

impl SimMedium for CellRadio {
    fn unicast(&mut self, _on: SimChannel, address: RadioAddress, bytes: &[u8]) -> SimAck {
        let Ok(packet) = RawPacket::from_bytes(bytes) else {
            self.refused += 1;
            return SimAck::default();
        };
        let event =
            self.radio
                .transmit_unicast(SimAddress::from_bytes(address.0), packet, &mut self.chips);
        match event {
            Ok(RadioEvent::Acked {
                payload, retries, ..
            }) => SimAck {
                acked: true,
                retries,
                payload: payload.map(|p| p.to_vec()).unwrap_or_default(),
            },
            Ok(RadioEvent::Lost { retries, .. }) => SimAck {
                acked: false,
                retries,
                payload: Vec::new(),
            },
            Ok(RadioEvent::Broadcast { .. }) | Err(_) => {
                self.refused += 1;
                SimAck::default()
            }
        }
    }

    fn broadcast(&mut self, _on: SimChannel, bytes: &[u8]) {
        match RawPacket::from_bytes(bytes) {
            Ok(packet) => {
                if self
                    .radio
                    .transmit_broadcast(packet, &mut self.chips)
                    .is_err()
                {
                    self.refused += 1;
                }
            }
            Err(_) => self.refused += 1,
        }
    }
}

/// A simulated swarm on one simulated Crazyradio, in its own world.
pub struct WorldRadio {
    world: World,
    cell: CellRadio,
}

impl std::fmt::Debug for WorldRadio {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("WorldRadio")
            .field("drones", &self.world.drone_count())
            .field("now_us", &self.cell.now_us())
            .field("refused", &self.cell.refused)
            .finish()
    }
}

impl WorldRadio {
    /// Puts every drone of `world` on one radio with `config`; drone `i` answers on
    /// [`WorldRadio::address`]`(i)`.
    pub fn new(world: World, config: RadioConfig) -> Result<Self, RadioError> {
        let cell = CellRadio::new(0, world.drone_count(), config)?;
        Ok(Self { world, cell })
    }

    /// The radio address of drone `i`: `E7 E7 E7 E7 i` for the first 256, then the fourth
    /// byte counts on (`E7 E7 E7 E8 00` is drone 256), so every drone has its own address.
    pub fn address(i: usize) -> RadioAddress {
        address(i)
    }

    /// The simulated world.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// The simulated world, to add pushes or read events.
    pub fn world_mut(&mut self) -> &mut World {
        &mut self.world
    }

    /// The medium (statistics, link conditions).
    pub fn radio(&self) -> &SimRadio {
        self.cell.radio()
    }

    /// The medium, to change link conditions.
    pub fn radio_mut(&mut self) -> &mut SimRadio {
        self.cell.radio_mut()
    }

    /// Lets the medium's clock run to `t_us` [µs] without transmitting (the radio idle), and
    /// steps the world to there. A time before the medium's clock changes nothing.
    pub fn advance_to(&mut self, t_us: u64) {
        self.cell.idle_to(t_us);
        self.settle();
    }

    /// Packets refused by a drone's flight code or by the medium, so far.
    pub fn refused(&self) -> u64 {
        self.cell.refused()
    }

    /// Hands what each chip heard to its drone, steps the world to the medium's clock, and
    /// lets each chip take the packets its drone queued meanwhile as future acks.
    fn settle(&mut self) {
        self.cell.deliver(&mut self.world);
        step_world_to(&mut self.world, self.cell.now_us());
        self.cell.refill(&mut self.world);
    }
}

impl SimMedium for WorldRadio {
    fn unicast(&mut self, on: SimChannel, address: RadioAddress, bytes: &[u8]) -> SimAck {
        let ack = self.cell.unicast(on, address, bytes);
        self.settle();
        ack
    }

    fn broadcast(&mut self, on: SimChannel, bytes: &[u8]) {
        self.cell.broadcast(on, bytes);
        self.settle();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::sim::SimLink;
    use crate::link::{DataRate, Delivery, Link};
    use swarmdeck_firmware::{FlightState, Params};
    use swarmdeck_protocol::Uplink;
    use swarmdeck_protocol::high_level::{HighLevel, TakeoffLand};
    use swarmdeck_sim::{DroneSpawn, WorldConfig};

    fn swarm(n: usize) -> SimLink<WorldRadio> {
        let spawns: Vec<DroneSpawn> = (0..n)
            .map(|i| DroneSpawn::on_ground(i as f32, 0.0).with_params(Params::full()))
            .collect();
        let world = World::new(WorldConfig::default(), &spawns).expect("world");
        let radio = WorldRadio::new(world, RadioConfig::default()).expect("radio");
        SimLink::new(
            radio,
            SimChannel {
                channel: 80,
                rate: DataRate::Mbps2,
            },
        )
    }

    #[test]
    fn a_drone_gathered_into_a_shared_world_keeps_its_noise_and_radio_id() {
        let spawns = [
            DroneSpawn::on_ground(0.0, 0.0),
            DroneSpawn::on_ground(3.0, 0.0),
        ];
        let config = |seed| WorldConfig {
            seed,
            ..WorldConfig::default()
        };
        // Drone 1 of a world seeded 7, alone, and as drone 1 of a world seeded 1.
        let mut own = World::new(config(7), &spawns).expect("world");
        let mut shared =
            World::with_drone_streams(config(1), &spawns, &[(1, 0), (7, 1)]).expect("shared world");
        let mut plain = World::new(config(1), &spawns).expect("world");
        for w in [&mut own, &mut shared, &mut plain] {
            w.run_steps(40);
        }
        let imu = |w: &World, i| w.last_tick_input(i).map(|t| format!("{t:?}"));
        assert_eq!(imu(&shared, 1), imu(&own, 1));
        assert_eq!(imu(&shared, 0), imu(&plain, 0));
        assert_ne!(
            imu(&shared, 1),
            imu(&plain, 1),
            "the streams differ by seed"
        );
        assert_eq!(shared.crtp(1).map(|c| c.radio_id()), Some(1));
        assert!(World::with_drone_streams(config(1), &spawns, &[(1, 0)]).is_err());
    }

    #[test]
    fn the_world_is_stepped_to_the_nearest_physics_step_and_never_back() {
        let spawns = [DroneSpawn::on_ground(0.0, 0.0)];
        let mut world = World::new(WorldConfig::default(), &spawns).expect("world");
        step_world_to(&mut world, 2_400);
        assert_eq!(world.step_count(), 2);
        step_world_to(&mut world, 2_500);
        assert_eq!(world.step_count(), 3);
        step_world_to(&mut world, 1_000);
        assert_eq!(world.step_count(), 3);
    }

    #[tokio::test]
    async fn a_high_level_take_off_over_the_simulated_radio_flies_the_drone() {
        let mut link = swarm(2);
        // Let the drones see their first poses (the take-off needs one).
        for _ in 0..200 {
            link.poll(WorldRadio::address(1)).await.expect("poll");
        }
        let takeoff = Uplink::HighLevel(HighLevel::Takeoff(TakeoffLand {
            group_mask: 0,
            height_m: 0.5,
            yaw_rad: 0.0,
            use_current_yaw: true,
            duration_s: 2.0,
        }));
        let delivery = link
            .send(WorldRadio::address(1), takeoff.encode())
            .await
            .expect("send");
        assert!(matches!(delivery, Delivery::Acked { .. }), "{delivery:?}");
        // Poll with null packets (about 0.76 ms of air each) until 4 s have passed.
        let mut replies = 0;
        while link.radio_mut().world().time_s() < 4.5 {
            if let Delivery::Acked {
                downlink: Some(_), ..
            } = link.poll(WorldRadio::address(1)).await.expect("poll")
            {
                replies += 1;
            }
        }
        let radio = link.radio_mut();
        assert_eq!(
            radio.world().firmware(1).map(|f| f.state()),
            Some(FlightState::Flying)
        );
        let z = radio
            .world()
            .ground_truth(1)
            .map(|t| t.position_m.z)
            .unwrap_or(0.0);
        assert!((z - 0.5).abs() < 0.05, "drone 1 at {z}");
        let z0 = radio
            .world()
            .ground_truth(0)
            .map(|t| t.position_m.z)
            .unwrap_or(1.0);
        assert!(z0 < 0.05, "drone 0 was not addressed: {z0}");
        assert!(
            replies >= 1,
            "the high-level commander's reply came back on an ack"
        );
        assert_eq!(radio.refused(), 0);
        let stats = radio.radio().radio_stats();
        assert!(stats.exchanges > 5_000, "{stats:?}");
    }
}
