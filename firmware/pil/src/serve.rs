//! The guest's side of the processor-in-the-loop channel, independent of the hardware: it
//! reads [`HostFrame`]s, runs the same [`CrtpDrone`] the simulator runs (so the same
//! [`swarmdeck_firmware::Firmware`] with the same parameters), and answers every tick with a
//! [`TickReply`]. The channel and the meter (instruction counter, stack painting) are traits,
//! so the loop runs on the host in unit tests with an in-memory channel.

use swarmdeck_firmware::Params;
use swarmdeck_firmware::crtp::CrtpDrone;
use swarmdeck_firmware::pil_wire::{
    GuestFrame, HEADER_LEN, HostFrame, MAX_EVENTS_PER_REPLY, MAX_FRAME, TickReply, VERSION,
    WireError, parse_header,
};

/// A byte channel to the host, blocking.
pub trait Channel {
    /// Fills `buf` completely, or fails (the host went away).
    fn read_exact(&mut self, buf: &mut [u8]) -> Result<(), ()>;
    /// Writes all of `buf`, or fails.
    fn write_all(&mut self, buf: &[u8]) -> Result<(), ()>;
}

/// Measures one call: the instructions it took and the deepest stack it used.
pub trait Meter {
    /// Size of the painted stack window [bytes] (the most [`Meter::measure`] can report).
    fn window_bytes(&self) -> u32;
    /// Runs `f` and returns its result, its instruction count and its stack depth [bytes].
    fn measure<R>(&mut self, f: impl FnOnce() -> R) -> (R, u32, u32);
    /// The count over a loop of exactly [`CALIBRATION_INSTRUCTIONS`] instructions.
    fn calibrate(&mut self) -> u32;
}

/// Why the serve loop ended other than by [`HostFrame::Quit`].
#[derive(Debug, PartialEq, Eq)]
pub enum ServeError {
    /// Reading or writing the channel failed.
    Channel,
    /// A frame was malformed.
    Wire(WireError),
    /// A tick or command came before [`HostFrame::Start`].
    NotStarted,
}

fn send(chan: &mut impl Channel, frame: &GuestFrame) -> Result<(), ServeError> {
    let mut buf = [0u8; MAX_FRAME];
    let n = frame.encode(&mut buf);
    chan.write_all(&buf[..n]).map_err(|()| ServeError::Channel)
}

fn receive(chan: &mut impl Channel) -> Result<HostFrame, ServeError> {
    let mut header = [0u8; HEADER_LEN];
    chan.read_exact(&mut header)
        .map_err(|()| ServeError::Channel)?;
    let (kind, len) = parse_header(&header).map_err(ServeError::Wire)?;
    let mut payload = [0u8; MAX_FRAME];
    let payload = &mut payload[..len];
    chan.read_exact(payload).map_err(|()| ServeError::Channel)?;
    HostFrame::decode(kind, payload).map_err(ServeError::Wire)
}

/// Serves the host until it sends [`HostFrame::Quit`]: announces itself, takes the parameter
/// table, builds the drone on [`HostFrame::Start`], then forwards commands and CRTP packets
/// and answers each tick.
pub fn serve(chan: &mut impl Channel, meter: &mut impl Meter) -> Result<(), ServeError> {
    send(
        chan,
        &GuestFrame::Ready {
            version: VERSION,
            stack_window_bytes: meter.window_bytes(),
            calibration: meter.calibrate(),
        },
    )?;
    let mut params = Params::default();
    let mut refused_param: Option<u16> = None;
    let mut drone: Option<CrtpDrone> = None;
    let mut refused: u16 = 0;
    loop {
        match receive(chan)? {
            HostFrame::Param { index, value } => {
                if params.set_index(usize::from(index), value).is_err() {
                    refused_param.get_or_insert(index);
                }
            }
            HostFrame::Start { radio_id } => match refused_param {
                Some(index) => send(chan, &GuestFrame::StartFailed { index })?,
                None => drone = Some(CrtpDrone::new(params, radio_id)),
            },
            HostFrame::Command(c) => {
                let d = drone.as_mut().ok_or(ServeError::NotStarted)?;
                if d.firmware_mut().command(c).is_err() {
                    refused = refused.saturating_add(1);
                }
            }
            HostFrame::Crtp { len, bytes } => {
                let d = drone.as_mut().ok_or(ServeError::NotStarted)?;
                let packet = bytes.get(..usize::from(len)).unwrap_or(&[]);
                if d.receive(packet).is_err() {
                    refused = refused.saturating_add(1);
                }
            }
            HostFrame::Tick(input) => {
                let d = drone.as_mut().ok_or(ServeError::NotStarted)?;
                let (motors, instructions, stack_bytes) =
                    meter.measure(|| d.tick_with_pose(input.imu, input.power, input.pose));
                let mut reply = TickReply {
                    motors,
                    instructions,
                    stack_bytes,
                    refused,
                    events: [None; MAX_EVENTS_PER_REPLY],
                };
                // More than a reply holds wait in the firmware's own queue for the next tick.
                for slot in &mut reply.events {
                    *slot = d.firmware_mut().pop_event();
                    if slot.is_none() {
                        break;
                    }
                }
                refused = 0;
                send(chan, &GuestFrame::TickReply(reply))?;
            }
            HostFrame::Quit => return Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::VecDeque;
    use swarmdeck_firmware::pil_wire::{CALIBRATION_INSTRUCTIONS, GuestFrame};
    use swarmdeck_firmware::{Command, ImuSample, MotorOutput, PowerSample, TickInput, Vec3};
    use swarmdeck_firmware::{MocapPose, PARAM_TABLE, Quat};

    /// Host frames in, guest frames out, in memory.
    struct Memory {
        input: VecDeque<u8>,
        output: Vec<u8>,
    }

    impl Channel for Memory {
        fn read_exact(&mut self, buf: &mut [u8]) -> Result<(), ()> {
            for b in buf {
                *b = self.input.pop_front().ok_or(())?;
            }
            Ok(())
        }
        fn write_all(&mut self, buf: &[u8]) -> Result<(), ()> {
            self.output.extend_from_slice(buf);
            Ok(())
        }
    }

    /// Counts calls instead of instructions, and reports a fixed depth.
    struct Counting(u32);

    impl Meter for Counting {
        fn window_bytes(&self) -> u32 {
            4096
        }
        fn measure<R>(&mut self, f: impl FnOnce() -> R) -> (R, u32, u32) {
            self.0 += 1;
            (f(), self.0, 100)
        }
        fn calibrate(&mut self) -> u32 {
            CALIBRATION_INSTRUCTIONS
        }
    }

    fn frames(list: &[HostFrame]) -> VecDeque<u8> {
        let mut out = VecDeque::new();
        for f in list {
            let mut buf = [0u8; MAX_FRAME];
            let n = f.encode(&mut buf);
            out.extend(&buf[..n]);
        }
        out
    }

    fn replies(mut bytes: &[u8]) -> Vec<GuestFrame> {
        let mut out = Vec::new();
        while !bytes.is_empty() {
            let (f, used) = GuestFrame::decode_from(bytes).unwrap();
            out.push(f);
            bytes = &bytes[used..];
        }
        out
    }

    fn input(k: u32) -> TickInput {
        TickInput {
            imu: ImuSample {
                gyro_rad_s: Vec3::new(0.001 * (k % 7) as f32, -0.002, 0.0),
                accel_m_s2: Vec3::new(0.0, 0.01, 9.81),
            },
            power: PowerSample {
                battery_v: 4.0,
                current_a: 0.5,
            },
            pose: k.is_multiple_of(2).then_some(MocapPose {
                position_m: Vec3::new(0.0, 0.0, 0.0),
                mocap_from_marker: Quat::IDENTITY,
            }),
        }
    }

    #[test]
    fn the_guest_flies_exactly_the_drone_the_host_builds() {
        let params = Params::full();
        let mut list: Vec<HostFrame> = (0..PARAM_TABLE.len())
            .map(|i| HostFrame::Param {
                index: i as u16,
                value: params.get_index(i).unwrap(),
            })
            .collect();
        list.push(HostFrame::Start { radio_id: 3 });
        let mut reference = CrtpDrone::new(params, 3);
        let mut expected: Vec<MotorOutput> = Vec::new();
        for k in 0..600 {
            if k == 50 {
                let c = Command::Takeoff { height_m: 0.6 };
                reference.firmware_mut().command(c).unwrap();
                list.push(HostFrame::Command(c));
            }
            let i = input(k);
            expected.push(reference.tick_with_pose(i.imu, i.power, i.pose));
            list.push(HostFrame::Tick(i));
        }
        list.push(HostFrame::Quit);
        let mut chan = Memory {
            input: frames(&list),
            output: Vec::new(),
        };
        serve(&mut chan, &mut Counting(0)).unwrap();
        let got = replies(&chan.output);
        assert_eq!(
            got[0],
            GuestFrame::Ready {
                version: VERSION,
                stack_window_bytes: 4096,
                calibration: CALIBRATION_INSTRUCTIONS,
            }
        );
        assert_eq!(got.len(), 1 + expected.len());
        let mut spinning = false;
        for (k, (g, e)) in got[1..].iter().zip(&expected).enumerate() {
            let GuestFrame::TickReply(r) = g else {
                panic!("tick {k}: {g:?}");
            };
            assert_eq!(r.motors, *e, "tick {k}");
            assert_eq!(r.instructions, k as u32 + 1);
            assert_eq!(r.refused, 0);
            spinning |= r.motors.pwm.iter().any(|&p| p > 0);
        }
        assert!(spinning, "the take-off never spun the motors");
    }

    #[test]
    fn a_refused_parameter_fails_the_start_and_a_tick_before_start_is_an_error() {
        let list = [
            HostFrame::Param {
                index: 0,
                value: f32::NAN,
            },
            HostFrame::Start { radio_id: 0 },
            HostFrame::Tick(input(0)),
        ];
        let mut chan = Memory {
            input: frames(&list),
            output: Vec::new(),
        };
        assert_eq!(
            serve(&mut chan, &mut Counting(0)),
            Err(ServeError::NotStarted)
        );
        let got = replies(&chan.output);
        assert_eq!(got[1], GuestFrame::StartFailed { index: 0 });
    }

    #[test]
    fn refused_commands_are_counted_in_the_next_reply() {
        let list = [
            HostFrame::Start { radio_id: 0 },
            // Land while idle is refused by the firmware; a localization packet without
            // its payload is refused by the CRTP side.
            HostFrame::Command(Command::Land),
            HostFrame::crtp(&[0x60]).unwrap(),
            HostFrame::Tick(input(0)),
            HostFrame::Tick(input(1)),
            HostFrame::Quit,
        ];
        let mut chan = Memory {
            input: frames(&list),
            output: Vec::new(),
        };
        serve(&mut chan, &mut Counting(0)).unwrap();
        let got = replies(&chan.output);
        let refused: Vec<u16> = got[1..]
            .iter()
            .map(|g| match g {
                GuestFrame::TickReply(r) => r.refused,
                other => panic!("{other:?}"),
            })
            .collect();
        assert_eq!(refused, [2, 0]);
    }

    #[test]
    fn a_closed_channel_ends_the_loop_with_an_error() {
        let mut chan = Memory {
            input: frames(&[HostFrame::Start { radio_id: 0 }]),
            output: Vec::new(),
        };
        assert_eq!(serve(&mut chan, &mut Counting(0)), Err(ServeError::Channel));
    }
}
