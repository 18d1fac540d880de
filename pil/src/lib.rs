//! Processor-in-the-loop on the host (`docs/pil.md`): [`QemuFlightComputer`] runs the
//! `thumbv7em-none-eabihf` build of the flight code (the `swarmdeck-pil-guest` ELF) on QEMU's
//! emulated STM32F405 and flies a simulated drone with it, lock-stepped with the simulator at
//! the firmware's 500 Hz over two named pipes (semihosting file I/O on the guest side; frames
//! of [`swarmdeck_firmware::pil_wire`]). Every tick its motor output is compared with the host
//! build's (the simulator's own firmware, which keeps running beside it as the reference), and
//! the guest's instruction count and stack depth are kept ([`DroneStats`]).
//!
//! [`fly`] runs a scenario that way and [`PilReport`] is what `cargo xtask pil` prints.

use std::fs::{self, File, OpenOptions};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command as Process, ExitStatus, Stdio};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use serde::Serialize;
use swarmdeck_firmware::pil_wire::{
    CALIBRATION_INSTRUCTIONS, GuestFrame, HEADER_LEN, HostFrame, MAX_FRAME, VERSION, parse_header,
};
use swarmdeck_firmware::{Command, Event, MotorOutput, PARAM_TABLE, Params, TickInput};
use swarmdeck_sim::FlightComputer;
use swarmdeck_sim::scenario::{self, ScenarioConfig, ScenarioEvent, ScenarioName, ScenarioReport};

/// The stock Crazyflie firmware's stabilizer task stack [bytes]: `STABILIZER_TASK_STACKSIZE` =
/// `3 * configMINIMAL_STACK_SIZE` words, `FREERTOS_MIN_STACK_SIZE` = 150, 4-byte words
/// (crazyflie-firmware 2026.08, `src/config/config.h`; see `docs/pil.md`).
pub const STOCK_STABILIZER_STACK_BYTES: u32 = 3 * 150 * 4;

/// How to start the emulator.
#[derive(Clone, Debug)]
pub struct QemuOptions {
    /// `qemu-system-arm`.
    pub qemu: PathBuf,
    /// The guest ELF (`swarmdeck-pil-guest` built for `thumbv7em-none-eabihf`).
    pub elf: PathBuf,
    /// Longest wait for the guest to open its pipes, or to answer one tick.
    pub timeout: Duration,
    /// A parameter `(index in PARAM_TABLE, value)` the guest gets instead of the host's: the
    /// self-check that a divergence between the two builds is seen (`None` in a real run).
    pub guest_param_override: Option<(usize, f32)>,
}

/// A difference between the guest's and the host's motor output.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct Difference {
    /// Tick (1 = the first tick with the flight computer attached).
    pub tick: u64,
    /// The guest's PWM.
    pub guest_pwm: [u16; 4],
    /// The host build's PWM.
    pub host_pwm: [u16; 4],
}

/// What one drone's guest did, tick by tick.
#[derive(Clone, Debug, Default)]
pub struct DroneStats {
    /// Ticks answered.
    pub ticks: u64,
    /// Ticks whose motor output differed from the host build's.
    pub differing_ticks: u64,
    /// Largest |Δpwm| over motors and ticks.
    pub max_abs_dpwm: u16,
    /// The first differing tick.
    pub first_difference: Option<Difference>,
    /// Instructions of each tick, in order.
    pub instructions: Vec<u32>,
    /// Deepest stack a tick used [bytes].
    pub max_stack_bytes: u32,
    /// The guest's painted window [bytes] (a depth this large means the window overflowed).
    pub stack_window_bytes: u32,
    /// What the guest's instruction counter read over its calibration loop.
    pub calibration: u32,
    /// Commands and CRTP packets the guest refused that the host accepted.
    pub refused: u64,
    /// The guest firmware's events, in order.
    pub events: Vec<Event>,
    /// The first failure (emulator, pipe, frame); after it the drone flies the host build.
    pub error: Option<String>,
    /// QEMU's exit status (the guest exits with 0 after the host's quit).
    pub qemu_exit: Option<String>,
}

/// The guest's side of the pipes and its process.
struct Guest {
    child: Arc<Mutex<Child>>,
    to_guest: File,
    from_guest: File,
    dir: PathBuf,
}

/// A simulated drone's flight computer: the firmware on an emulated STM32F405.
pub struct QemuFlightComputer {
    guest: Option<Guest>,
    /// Frames waiting to go with the next tick.
    pending: Vec<u8>,
    stats: Arc<Mutex<DroneStats>>,
    /// Ticks answered, for the watchdog.
    progress: Arc<AtomicU64>,
    /// Set while waiting for the guest; the watchdog kills QEMU if it stays set too long.
    busy: Arc<AtomicBool>,
    stop: Arc<AtomicBool>,
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

fn encode(frame: &HostFrame, out: &mut Vec<u8>) {
    let mut buf = [0u8; MAX_FRAME];
    let n = frame.encode(&mut buf);
    out.extend_from_slice(&buf[..n]);
}

fn read_frame(from: &mut File) -> Result<GuestFrame> {
    let mut header = [0u8; HEADER_LEN];
    from.read_exact(&mut header)
        .context("reading from the guest (did QEMU stop?)")?;
    let (kind, len) = parse_header(&header).map_err(|e| anyhow::anyhow!("guest frame: {e:?}"))?;
    let mut payload = vec![0u8; len];
    from.read_exact(&mut payload)
        .context("reading from the guest")?;
    GuestFrame::decode(kind, &payload).map_err(|e| anyhow::anyhow!("guest frame: {e:?}"))
}

/// A fresh folder for one guest's pipes.
fn pipe_dir(tag: &str) -> Result<PathBuf> {
    static NEXT: AtomicU64 = AtomicU64::new(0);
    let n = NEXT.fetch_add(1, Ordering::Relaxed);
    let dir = std::env::temp_dir().join(format!("swarmdeck-pil-{}-{n}-{tag}", std::process::id()));
    if dir.exists() {
        fs::remove_dir_all(&dir).with_context(|| format!("clearing {}", dir.display()))?;
    }
    fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    for name in ["to_guest", "from_guest"] {
        let status = Process::new("mkfifo")
            .arg(dir.join(name))
            .status()
            .context("running mkfifo")?;
        if !status.success() {
            bail!("mkfifo {} failed: {status}", dir.join(name).display());
        }
    }
    Ok(dir)
}

impl QemuFlightComputer {
    /// Starts QEMU with the guest, opens the pipes, checks the guest's frame version and hands
    /// it `params` and `radio_id`. The returned stats fill in as the drone flies.
    pub fn spawn(
        options: &QemuOptions,
        params: &Params,
        radio_id: u8,
    ) -> Result<(Self, Arc<Mutex<DroneStats>>)> {
        if !options.elf.is_file() {
            bail!("guest ELF {} does not exist", options.elf.display());
        }
        // QEMU runs in the pipes' folder.
        let elf = options
            .elf
            .canonicalize()
            .with_context(|| format!("locating {}", options.elf.display()))?;
        let dir = pipe_dir(&radio_id.to_string())?;
        let child = Process::new(&options.qemu)
            .args([
                "-M",
                "netduinoplus2",
                "-nographic",
                "-monitor",
                "none",
                "-serial",
                "none",
                "-semihosting-config",
                "enable=on,target=native",
                "-icount",
                "shift=0",
                "-kernel",
            ])
            .arg(&elf)
            .current_dir(&dir)
            .stdin(Stdio::null())
            .spawn()
            .with_context(|| format!("starting {}", options.qemu.display()))?;
        let child = Arc::new(Mutex::new(child));
        // Opening a pipe blocks until the other end opens it: do it aside, and give up when
        // QEMU exits or the timeout passes (the blocked thread is then left behind).
        let (tx, rx) = std::sync::mpsc::sync_channel(1);
        let d = dir.clone();
        std::thread::spawn(move || {
            let opened = (|| -> std::io::Result<(File, File)> {
                let to = OpenOptions::new().write(true).open(d.join("to_guest"))?;
                let from = File::open(d.join("from_guest"))?;
                Ok((to, from))
            })();
            let _ = tx.send(opened);
        });
        let started = Instant::now();
        let (to_guest, from_guest) = loop {
            match rx.recv_timeout(Duration::from_millis(50)) {
                Ok(r) => break r.context("opening the guest's pipes")?,
                Err(_) => {
                    if let Some(status) = lock(&child).try_wait()? {
                        let _ = fs::remove_dir_all(&dir);
                        bail!("QEMU exited before the guest opened its pipes: {status}");
                    }
                    if started.elapsed() > options.timeout {
                        let _ = lock(&child).kill();
                        let _ = lock(&child).wait();
                        let _ = fs::remove_dir_all(&dir);
                        bail!(
                            "the guest did not open its pipes within {:?}",
                            options.timeout
                        );
                    }
                }
            }
        };
        let mut guest = Guest {
            child,
            to_guest,
            from_guest,
            dir,
        };
        let stats = Arc::new(Mutex::new(DroneStats::default()));
        match read_frame(&mut guest.from_guest)? {
            GuestFrame::Ready {
                version,
                stack_window_bytes,
                calibration,
            } if version == VERSION => {
                let mut s = lock(&stats);
                s.stack_window_bytes = stack_window_bytes;
                s.calibration = calibration;
            }
            other => bail!("the guest did not announce frame version {VERSION}: {other:?}"),
        }
        let mut setup = Vec::new();
        for index in 0..PARAM_TABLE.len() {
            let value = match options.guest_param_override {
                Some((i, v)) if i == index => Some(v),
                _ => params.get_index(index),
            };
            if let Some(value) = value {
                let index = u16::try_from(index).context("parameter index")?;
                encode(&HostFrame::Param { index, value }, &mut setup);
            }
        }
        encode(&HostFrame::Start { radio_id }, &mut setup);
        guest
            .to_guest
            .write_all(&setup)
            .context("sending the parameters")?;
        let fc = Self {
            guest: Some(guest),
            pending: Vec::new(),
            stats: Arc::clone(&stats),
            progress: Arc::new(AtomicU64::new(0)),
            busy: Arc::new(AtomicBool::new(false)),
            stop: Arc::new(AtomicBool::new(false)),
        };
        fc.start_watchdog(options.timeout);
        Ok((fc, stats))
    }

    /// Kills QEMU when one tick goes unanswered for `timeout` (a hung guest), so that the
    /// blocked read ends with end of file instead of never.
    fn start_watchdog(&self, timeout: Duration) {
        let Some(guest) = &self.guest else { return };
        let (child, progress, busy, stop) = (
            Arc::clone(&guest.child),
            Arc::clone(&self.progress),
            Arc::clone(&self.busy),
            Arc::clone(&self.stop),
        );
        std::thread::spawn(move || {
            let mut last = (progress.load(Ordering::Relaxed), Instant::now());
            while !stop.load(Ordering::Relaxed) {
                std::thread::sleep(Duration::from_millis(100));
                let now = progress.load(Ordering::Relaxed);
                if now != last.0 || !busy.load(Ordering::Relaxed) {
                    last = (now, Instant::now());
                } else if last.1.elapsed() > timeout {
                    let _ = lock(&child).kill();
                    return;
                }
            }
        });
    }

    fn fail(&mut self, error: anyhow::Error) {
        let mut s = lock(&self.stats);
        if s.error.is_none() {
            s.error = Some(format!("{error:#}"));
        }
        drop(s);
        if let Some(guest) = self.guest.take() {
            let _ = lock(&guest.child).kill();
            let _ = lock(&guest.child).wait();
            let _ = fs::remove_dir_all(&guest.dir);
        }
    }

    fn exchange(&mut self, input: &TickInput) -> Result<swarmdeck_firmware::pil_wire::TickReply> {
        let Some(guest) = &mut self.guest else {
            bail!("no guest");
        };
        encode(&HostFrame::Tick(*input), &mut self.pending);
        self.busy.store(true, Ordering::Relaxed);
        let sent = guest.to_guest.write_all(&self.pending);
        self.pending.clear();
        sent.context("writing to the guest (did QEMU stop?)")?;
        let frame = read_frame(&mut guest.from_guest);
        self.busy.store(false, Ordering::Relaxed);
        self.progress.fetch_add(1, Ordering::Relaxed);
        match frame? {
            GuestFrame::TickReply(r) => Ok(r),
            GuestFrame::StartFailed { index } => bail!(
                "the guest refused parameter {}",
                PARAM_TABLE.get(usize::from(index)).map_or("?", |p| p.name)
            ),
            other => bail!("unexpected guest frame {other:?}"),
        }
    }
}

impl FlightComputer for QemuFlightComputer {
    fn command(&mut self, command: &Command) {
        if self.guest.is_some() {
            encode(&HostFrame::Command(*command), &mut self.pending);
        }
    }

    fn crtp_receive(&mut self, bytes: &[u8]) {
        if self.guest.is_none() {
            return;
        }
        match HostFrame::crtp(bytes) {
            Some(f) => encode(&f, &mut self.pending),
            None => self.fail(anyhow::anyhow!("a CRTP packet of {} bytes", bytes.len())),
        }
    }

    fn tick(&mut self, input: &TickInput, reference: &MotorOutput) -> MotorOutput {
        if self.guest.is_none() {
            return *reference;
        }
        let reply = match self.exchange(input) {
            Ok(r) => r,
            Err(e) => {
                self.fail(e);
                return *reference;
            }
        };
        let mut s = lock(&self.stats);
        s.ticks += 1;
        let d = reply
            .motors
            .pwm
            .iter()
            .zip(reference.pwm)
            .map(|(&g, h)| g.abs_diff(h))
            .max()
            .unwrap_or(0);
        if d > 0 {
            s.differing_ticks += 1;
            if s.first_difference.is_none() {
                s.first_difference = Some(Difference {
                    tick: s.ticks,
                    guest_pwm: reply.motors.pwm,
                    host_pwm: reference.pwm,
                });
            }
        }
        s.max_abs_dpwm = s.max_abs_dpwm.max(d);
        s.instructions.push(reply.instructions);
        s.max_stack_bytes = s.max_stack_bytes.max(reply.stack_bytes);
        s.refused += u64::from(reply.refused);
        s.events.extend(reply.events.iter().flatten());
        reply.motors
    }
}

impl Drop for QemuFlightComputer {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        let Some(mut guest) = self.guest.take() else {
            return;
        };
        let mut quit = Vec::new();
        encode(&HostFrame::Quit, &mut quit);
        let _ = guest.to_guest.write_all(&quit);
        let started = Instant::now();
        let status: Option<ExitStatus> = loop {
            match lock(&guest.child).try_wait() {
                Ok(Some(s)) => break Some(s),
                Ok(None) if started.elapsed() < Duration::from_secs(5) => {
                    std::thread::sleep(Duration::from_millis(10));
                }
                _ => {
                    let _ = lock(&guest.child).kill();
                    break lock(&guest.child).wait().ok();
                }
            }
        };
        lock(&self.stats).qemu_exit = Some(status.map_or("unknown".into(), |s| s.to_string()));
        if status.is_some_and(|s| !s.success()) {
            let mut s = lock(&self.stats);
            if s.error.is_none() {
                s.error = Some(format!(
                    "QEMU exited with {}",
                    status.map_or_else(String::new, |s| s.to_string())
                ));
            }
        }
        let _ = fs::remove_dir_all(&guest.dir);
    }
}

/// Median and largest of the tick instruction counts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct InstructionStats {
    /// Median over all ticks of all drones.
    pub median: u32,
    /// Largest.
    pub max: u32,
    /// Mean.
    pub mean: f64,
}

impl InstructionStats {
    /// The statistics of `counts` (all zero when empty).
    pub fn of(counts: &[u32]) -> Self {
        if counts.is_empty() {
            return Self::default();
        }
        let mut sorted = counts.to_vec();
        sorted.sort_unstable();
        let sum: u64 = sorted.iter().map(|&c| u64::from(c)).sum();
        Self {
            median: sorted[sorted.len() / 2],
            max: sorted[sorted.len() - 1],
            mean: sum as f64 / sorted.len() as f64,
        }
    }
}

/// How the guest's events compare with the host build's (the scenario report's).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct EventComparison {
    /// Same kinds in the same order at the same times.
    pub matches: bool,
    /// The guest's events as `(t [s], kind)`; `t` is (the event's tick − 1) × 2 ms, the
    /// simulated time of that tick (the firmware's first tick is tick 1, at t = 0).
    pub guest: Vec<(f64, String)>,
    /// The host build's events for this drone.
    pub host: Vec<(f64, String)>,
    /// Largest time difference between paired events [s].
    pub max_dt_s: f64,
}

/// Instructions the counter may read beyond the calibration loop's own (the two timer reads
/// and the loop's set-up).
pub const CALIBRATION_SLACK: u32 = 16;

/// One 500 Hz tick [s].
const TICK_S: f64 = 0.002;

/// Compares one drone's guest events with the host build's events in `report_events`.
pub fn compare_events(
    drone: usize,
    guest: &[Event],
    report_events: &[ScenarioEvent],
) -> EventComparison {
    let guest: Vec<(f64, String)> = guest
        .iter()
        .map(|e| {
            let t = f64::from(e.tick.saturating_sub(1)) * TICK_S;
            (t, e.kind.name().to_string())
        })
        .collect();
    let host: Vec<(f64, String)> = report_events
        .iter()
        .filter(|e| e.drone == drone && !e.kind.starts_with("command_refused"))
        .map(|e| (e.t_s, e.kind.clone()))
        .collect();
    let mut max_dt_s = 0.0f64;
    let same_kinds = guest.len() == host.len()
        && guest.iter().zip(&host).all(|(g, h)| {
            max_dt_s = max_dt_s.max((g.0 - h.0).abs());
            g.1 == h.1
        });
    EventComparison {
        matches: same_kinds && max_dt_s < 1e-6,
        guest,
        host,
        max_dt_s,
    }
}

/// One drone's processor-in-the-loop figures.
#[derive(Clone, Debug, Serialize)]
pub struct DroneReport {
    /// Drone index.
    pub drone: usize,
    /// Ticks the guest answered.
    pub ticks: u64,
    /// Ticks whose motor output differed from the host build's.
    pub differing_ticks: u64,
    /// Largest |Δpwm| over motors and ticks.
    pub max_abs_dpwm: u16,
    /// The first differing tick.
    pub first_difference: Option<Difference>,
    /// Deepest stack a tick used [bytes].
    pub max_stack_bytes: u32,
    /// The instructions of the drone's ticks.
    pub instructions_per_tick: InstructionStats,
    /// Commands and CRTP packets the guest refused that the host accepted.
    pub refused: u64,
    /// Events against the host build's.
    pub events: EventComparison,
    /// The first failure, if any.
    pub error: Option<String>,
    /// QEMU's exit status.
    pub qemu_exit: Option<String>,
}

/// What `cargo xtask pil` prints: the scenario report with the processor-in-the-loop figures.
#[derive(Clone, Debug, Serialize)]
pub struct PilReport {
    /// The scenario's own report (flown with the guest's motor output).
    pub report: ScenarioReport,
    /// Deepest stack a tick used, over all drones [bytes].
    pub max_stack_bytes: u32,
    /// The painted window [bytes]: a depth this large means it overflowed.
    pub stack_window_bytes: u32,
    /// The budget the stack is held to: the stock firmware's stabilizer task stack [bytes].
    pub stack_budget_bytes: u32,
    /// Instructions per tick over all drones (instructions, not cycles: `docs/pil.md`).
    pub instructions_per_tick: InstructionStats,
    /// The counter check: `[counted, expected]` over the guest's calibration loop.
    pub counter_calibration: [u32; 2],
    /// The counter read within [`CALIBRATION_SLACK`] of the loop's instruction count.
    pub counter_counts_instructions: bool,
    /// Largest |Δpwm| between the guest and the host build, any drone, any tick.
    pub max_abs_dpwm: u16,
    /// The largest allowed.
    pub tolerance_pwm: u16,
    /// Per drone.
    pub drones: Vec<DroneReport>,
    /// Every drone answered every tick, within the tolerance, with the host's events, nothing
    /// refused, no error.
    pub matches_host: bool,
    /// The deepest tick fits the budget (and the window did not overflow).
    pub stack_fits: bool,
}

impl PilReport {
    /// The flight matches, the stack fits and the counter counts instructions.
    pub fn passed(&self) -> bool {
        self.matches_host && self.stack_fits && self.counter_counts_instructions
    }
}

/// Flies `name` with every drone's flight computer on its own emulated STM32F405 and compares
/// each tick with the host build.
pub fn fly(
    name: ScenarioName,
    config: &ScenarioConfig,
    options: &QemuOptions,
    tolerance_pwm: u16,
) -> Result<PilReport> {
    let mut stats: Vec<Arc<Mutex<DroneStats>>> = Vec::new();
    let mut spawn_error: Option<anyhow::Error> = None;
    let report = scenario::run_with(name, config, &mut |world| {
        for i in 0..world.drone_count() {
            let Some(params) = world.firmware(i).map(|f| *f.params()) else {
                continue;
            };
            match QemuFlightComputer::spawn(options, &params, i as u8) {
                Ok((fc, s)) => {
                    if world.set_flight_computer(i, Some(Box::new(fc))).is_ok() {
                        stats.push(s);
                    }
                }
                Err(e) => {
                    spawn_error.get_or_insert(e.context(format!("drone {i}")));
                }
            }
        }
    })
    .map_err(|e| anyhow::anyhow!("scenario: {e:?}"))?;
    if let Some(e) = spawn_error {
        return Err(e);
    }
    // The world (and with it each flight computer) is gone: QEMU has exited.
    let mut drones = Vec::new();
    let mut all_instructions = Vec::new();
    let mut window = 0;
    let mut calibration = 0;
    for (i, s) in stats.iter().enumerate() {
        let s = lock(s).clone();
        calibration = calibration.max(s.calibration);
        all_instructions.extend_from_slice(&s.instructions);
        window = window.max(s.stack_window_bytes);
        drones.push(DroneReport {
            drone: i,
            ticks: s.ticks,
            differing_ticks: s.differing_ticks,
            max_abs_dpwm: s.max_abs_dpwm,
            first_difference: s.first_difference,
            max_stack_bytes: s.max_stack_bytes,
            instructions_per_tick: InstructionStats::of(&s.instructions),
            refused: s.refused,
            events: compare_events(i, &s.events, &report.events),
            error: s.error,
            qemu_exit: s.qemu_exit,
        });
    }
    let max_stack_bytes = drones.iter().map(|d| d.max_stack_bytes).max().unwrap_or(0);
    let max_abs_dpwm = drones.iter().map(|d| d.max_abs_dpwm).max().unwrap_or(0);
    let matches_host = !drones.is_empty()
        && drones.iter().all(|d| {
            d.ticks > 0
                && d.max_abs_dpwm <= tolerance_pwm
                && d.events.matches
                && d.refused == 0
                && d.error.is_none()
        });
    Ok(PilReport {
        report,
        max_stack_bytes,
        stack_window_bytes: window,
        stack_budget_bytes: STOCK_STABILIZER_STACK_BYTES,
        instructions_per_tick: InstructionStats::of(&all_instructions),
        counter_calibration: [calibration, CALIBRATION_INSTRUCTIONS],
        counter_counts_instructions: (CALIBRATION_INSTRUCTIONS
            ..=CALIBRATION_INSTRUCTIONS + CALIBRATION_SLACK)
            .contains(&calibration),
        max_abs_dpwm,
        tolerance_pwm,
        drones,
        matches_host,
        stack_fits: max_stack_bytes > 0
            && max_stack_bytes < window
            && max_stack_bytes <= STOCK_STABILIZER_STACK_BYTES,
    })
}

/// Where `cargo build -p swarmdeck-pil-guest --target thumbv7em-none-eabihf --release` puts
/// the guest, below the target directory.
pub fn default_elf(target_dir: &Path) -> PathBuf {
    target_dir.join("thumbv7em-none-eabihf/release/swarmdeck-pil-guest")
}

#[cfg(test)]
mod tests {
    use super::*;
    use swarmdeck_firmware::EventKind;

    fn options(qemu: &str, elf: PathBuf, timeout_ms: u64) -> QemuOptions {
        QemuOptions {
            qemu: PathBuf::from(qemu),
            elf,
            timeout: Duration::from_millis(timeout_ms),
            guest_param_override: None,
        }
    }

    /// A file that exists, to stand in for the ELF where QEMU never reads it.
    fn some_file() -> PathBuf {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("Cargo.toml")
    }

    #[test]
    fn a_missing_elf_or_emulator_is_an_error_before_anything_runs() {
        let p = Params::full();
        let e = QemuFlightComputer::spawn(
            &options("qemu-system-arm", "/no/such.elf".into(), 1000),
            &p,
            0,
        )
        .err()
        .unwrap();
        assert!(format!("{e:#}").contains("does not exist"), "{e:#}");
        let e = QemuFlightComputer::spawn(&options("/no/such/qemu", some_file(), 1000), &p, 0)
            .err()
            .unwrap();
        assert!(format!("{e:#}").contains("starting"), "{e:#}");
    }

    #[test]
    fn an_emulator_that_exits_or_hangs_before_the_guest_opens_its_pipes_is_an_error() {
        let p = Params::full();
        // `false` exits at once with status 1.
        let e = QemuFlightComputer::spawn(&options("false", some_file(), 5000), &p, 0)
            .err()
            .unwrap();
        assert!(format!("{e:#}").contains("QEMU exited before"), "{e:#}");
        // A stand-in that never opens the pipes: given up after the timeout, and killed.
        let dir = std::env::temp_dir().join(format!("swarmdeck-pil-test-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        let script = dir.join("hang.sh");
        fs::write(&script, "#!/bin/sh\nexec sleep 30\n").unwrap();
        let chmod = Process::new("chmod")
            .arg("+x")
            .arg(&script)
            .status()
            .unwrap();
        assert!(chmod.success());
        let started = Instant::now();
        let e =
            QemuFlightComputer::spawn(&options(script.to_str().unwrap(), some_file(), 300), &p, 0)
                .err()
                .unwrap();
        assert!(format!("{e:#}").contains("did not open its pipes"), "{e:#}");
        assert!(started.elapsed() < Duration::from_secs(10));
        let _ = fs::remove_dir_all(&dir);
    }

    /// A stand-in guest (Python, run as the "emulator" in the pipes' folder) that opens the
    /// pipes and announces itself like the real one, then reads and never answers.
    const SILENT_GUEST: &str = "#!/usr/bin/env python3
import time
rx = open('to_guest', 'rb', buffering=0)
tx = open('from_guest', 'wb', buffering=0)
tx.write(bytes([0x53, 1, 0x81, 9, 1, 0, 64, 0, 0, 0x15, 0x27, 0, 0]))
while rx.read(4096):
    pass
time.sleep(60)
";

    #[test]
    fn a_guest_that_stops_answering_is_killed_and_the_drone_flies_the_host_build() {
        let dir = std::env::temp_dir().join(format!("swarmdeck-pil-silent-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        let script = dir.join("silent.py");
        fs::write(&script, SILENT_GUEST).unwrap();
        assert!(
            Process::new("chmod")
                .arg("+x")
                .arg(&script)
                .status()
                .unwrap()
                .success()
        );
        let (mut fc, stats) = QemuFlightComputer::spawn(
            &options(script.to_str().unwrap(), some_file(), 500),
            &Params::full(),
            0,
        )
        .unwrap();
        assert_eq!(lock(&stats).stack_window_bytes, 16 * 1024);
        let reference = MotorOutput { pwm: [1, 2, 3, 4] };
        let started = Instant::now();
        let out = fc.tick(&TickInput::default(), &reference);
        assert_eq!(out, reference);
        assert!(started.elapsed() < Duration::from_secs(10));
        let error = lock(&stats).error.clone().unwrap();
        assert!(error.contains("reading from the guest"), "{error}");
        // From then on the host build flies, without waiting.
        assert_eq!(fc.tick(&TickInput::default(), &reference), reference);
        assert_eq!(lock(&stats).ticks, 0);
        drop(fc);
        let _ = fs::remove_dir_all(&dir);
    }

    #[test]
    fn instruction_statistics() {
        let s = InstructionStats::of(&[5, 1, 9, 3, 7]);
        assert_eq!((s.median, s.max), (5, 9));
        assert!((s.mean - 5.0).abs() < 1e-12);
        assert_eq!(InstructionStats::of(&[]), InstructionStats::default());
    }

    fn ev(t_s: f64, kind: &str) -> ScenarioEvent {
        ScenarioEvent {
            t_s,
            drone: 0,
            kind: kind.into(),
        }
    }

    #[test]
    fn events_match_only_in_kind_order_and_at_the_same_tick() {
        let guest = [
            Event {
                tick: 1000,
                kind: EventKind::TakeoffComplete,
            },
            Event {
                tick: 2000,
                kind: EventKind::LandingDetected,
            },
        ];
        let host = [
            ev(1.998, "takeoff_complete"),
            ScenarioEvent {
                drone: 1,
                ..ev(3.0, "pose_lost")
            },
            ev(3.5, "command_refused:Busy"),
            ev(3.998, "landing_detected"),
        ];
        let c = compare_events(0, &guest, &host);
        assert!(c.matches, "{c:?}");
        assert!(c.max_dt_s < 1e-9);
        // A tick late.
        let late = [ev(2.0, "takeoff_complete"), ev(3.998, "landing_detected")];
        assert!(!compare_events(0, &guest, &late).matches);
        // Another kind, or one missing.
        let other = [ev(1.998, "takeoff_complete"), ev(3.998, "pose_lost")];
        assert!(!compare_events(0, &guest, &other).matches);
        assert!(!compare_events(0, &guest, &host[..1]).matches);
    }
}
