//! The C ABI of the stock firmware's app layer: the functions its stabilizer loop and app task
//! call (`controllerOutOfTree*`, `estimatorOutOfTree*`, `appMain`), the variables its log and
//! param tables point at (`swarmdeckLog`, `swarmdeckParam`, see `c/swarmdeck_logparam.c`), and
//! the few firmware functions we call back (only on the drone, `target_os = "none"`).
//!
//! The stock ABI has no context pointer: there is one app per process, in a static. On the
//! drone every call comes from the stabilizer task (the inits from the system task before it
//! starts, or from the stabilizer task when `stabilizer.controller` changes), so calls never
//! overlap; the static's flag still refuses a call that would (it is then skipped: zero motor
//! force, or the state left as it was). The host simulator flies a drone through these same
//! functions and must hold [`host_lock`] while it does.
//!
//! Pointers from C arrive as `Option<&T>`/`Option<&mut T>` (the same ABI as a nullable pointer),
//! so a NULL is handled, not dereferenced.
#![allow(unsafe_code)] // FFI: exported symbols and the one static the stock ABI implies.

use core::cell::UnsafeCell;
use core::mem::MaybeUninit;
use core::sync::atomic::{AtomicBool, AtomicU8, AtomicU16, AtomicU32, Ordering};

use swarmdeck_firmware::PARAM_TABLE;

use crate::abi::{Control, Measurement, SensorData, Setpoint, State};
use crate::app::{App, Report};

/// Maximum thrust of one motor [N] of a Crazyflie 2.1 with its 2.1+ propellers in the stock
/// firmware (`THRUST_MAX` with battery compensation, `platform_defaults_cf2.h`, 2026.08). On the
/// drone the value comes from the firmware itself (`powerDistributionGetMaxThrust() / 4`).
pub const STOCK_THRUST_MAX_N: f32 = 0.12;

struct Global {
    busy: AtomicBool,
    ready: AtomicBool,
    app: UnsafeCell<MaybeUninit<App>>,
}

// SAFETY: `app` is only reached through `with_app`, which takes `busy` first (an acquire swap)
// and gives it back with a release store, so no two threads ever hold `&mut App` at once.
unsafe impl Sync for Global {}

static APP: Global = Global {
    busy: AtomicBool::new(false),
    ready: AtomicBool::new(false),
    app: UnsafeCell::new(MaybeUninit::uninit()),
};

/// Runs `f` on the app; `None` when another call holds it or there is no app yet.
fn with_app<R>(f: impl FnOnce(&mut App) -> R) -> Option<R> {
    if APP.busy.swap(true, Ordering::Acquire) {
        return None;
    }
    let r = APP.ready.load(Ordering::Relaxed).then(|| {
        // SAFETY: `busy` is ours until the store below, so this is the only reference, and
        // `ready` is only set once the slot was written.
        f(unsafe { (*APP.app.get()).assume_init_mut() })
    });
    APP.busy.store(false, Ordering::Release);
    r
}

/// Writes a fresh app into the static (always when `reset`, else only if there is none).
/// `App` is 2.2 KB and is built on the caller's stack before it is moved in: on the drone this
/// runs in the app task, whose stack we size for it (`CONFIG_APP_STACKSIZE`, see
/// `docs/crazyflie-app.md`), never in the system or stabilizer task.
fn build(reset: bool) {
    if APP.busy.swap(true, Ordering::Acquire) {
        return;
    }
    if reset || !APP.ready.load(Ordering::Relaxed) {
        // SAFETY: `busy` is ours, so this is the only reference to the slot.
        let slot = unsafe { &mut *APP.app.get() };
        publish_params(slot.write(App::new(thrust_max_n())));
        APP.ready.store(true, Ordering::Relaxed);
    }
    APP.busy.store(false, Ordering::Release);
}

/// An app is wanted: 1 if there is none, 2 a fresh one.
static REQUEST: core::sync::atomic::AtomicU8 = core::sync::atomic::AtomicU8::new(0);

/// Asks for an app (`reset`: a fresh one). On the host it is built at once; on the drone the
/// app task builds it within 20 ms (meanwhile the controller gives zero motor force).
fn request(reset: bool) {
    #[cfg(target_os = "none")]
    REQUEST.fetch_max(if reset { 2 } else { 1 }, Ordering::AcqRel);
    #[cfg(not(target_os = "none"))]
    {
        let _ = &REQUEST;
        build(reset);
    }
}

/// Builds the app if one was asked for (the app task's turn).
#[cfg_attr(not(target_os = "none"), allow(dead_code))]
fn serve_request() {
    match REQUEST.swap(0, Ordering::AcqRel) {
        0 => {}
        r => build(r == 2),
    }
}

/// The values behind the `swarmdeck` log group (layout mirrored by `struct swarmdeckLogBlock`
/// in `c/swarmdeck_logparam.c`; the firmware's log task reads them while we write: each is one
/// aligned word or half-word, so it reads a whole old or new value).
#[repr(C)]
pub struct LogBlock {
    /// `fex`, `fey`, `fez`, `spx`, `spy`, `spz`, `pdx`, `pdy`, `pdz`, `m1`..`m4`, `thrust`,
    /// `mass`, `cdx`, `cdy`, `cdz` (f32 bits, in that order).
    pub floats: [AtomicU32; 18],
    /// `poseAge`, `nColl`, `nLand`, `nRefused`.
    pub halves: [AtomicU16; 4],
    /// `state`, `lastEvt`.
    pub bytes: [AtomicU8; 2],
}

/// The `swarmdeck` log group's variables.
#[unsafe(no_mangle)]
#[allow(non_upper_case_globals)]
pub static swarmdeckLog: LogBlock = LogBlock {
    floats: [const { AtomicU32::new(0) }; 18],
    halves: [const { AtomicU16::new(0) }; 4],
    bytes: [const { AtomicU8::new(0) }; 2],
};

/// One float per entry of [`PARAM_TABLE`] (f32 bits), written by the firmware's param task.
#[unsafe(no_mangle)]
#[allow(non_upper_case_globals)]
pub static swarmdeckParam: [AtomicU32; PARAM_TABLE.len()] =
    [const { AtomicU32::new(0) }; PARAM_TABLE.len()];

static PARAMS_DIRTY: AtomicBool = AtomicBool::new(false);

/// Param-write callback of every entry in `swarmdeckParam`: applied on the next position step.
#[unsafe(no_mangle)]
pub extern "C" fn swarmdeckParamsChanged() {
    PARAMS_DIRTY.store(true, Ordering::Release);
}

fn publish_params(app: &App) {
    let p = app.firmware().params();
    for (i, slot) in swarmdeckParam.iter().enumerate() {
        slot.store(p.get_index(i).unwrap_or(0.0).to_bits(), Ordering::Relaxed);
    }
}

/// Applies written parameters: each changed value is range-checked by the firmware; a refused
/// one is put back to the value in force.
fn apply_params(app: &mut App) {
    if !PARAMS_DIRTY.swap(false, Ordering::Acquire) {
        return;
    }
    for (i, slot) in swarmdeckParam.iter().enumerate() {
        let v = f32::from_bits(slot.load(Ordering::Relaxed));
        let now = app.firmware().params().get_index(i).unwrap_or(0.0);
        if v.to_bits() != now.to_bits() && app.firmware_mut().set_param_index(i, v).is_err() {
            slot.store(now.to_bits(), Ordering::Relaxed);
        }
    }
}

fn publish_report(r: &Report) {
    let f = [
        r.force_estimate_n.x,
        r.force_estimate_n.y,
        r.force_estimate_n.z,
        r.setpoint_raw_m.x,
        r.setpoint_raw_m.y,
        r.setpoint_raw_m.z,
        r.position_desired_m.x,
        r.position_desired_m.y,
        r.position_desired_m.z,
        r.motor_thrust_n[0],
        r.motor_thrust_n[1],
        r.motor_thrust_n[2],
        r.motor_thrust_n[3],
        r.thrust_n,
        r.mass_kg,
        r.collision_direction.x,
        r.collision_direction.y,
        r.collision_direction.z,
    ];
    for (slot, v) in swarmdeckLog.floats.iter().zip(f) {
        slot.store(v.to_bits(), Ordering::Relaxed);
    }
    for (slot, v) in
        swarmdeckLog
            .halves
            .iter()
            .zip([r.pose_age_ticks, r.collisions, r.landings, r.refused])
    {
        slot.store(v, Ordering::Relaxed);
    }
    for (slot, v) in swarmdeckLog.bytes.iter().zip([r.state, r.last_event]) {
        slot.store(v, Ordering::Relaxed);
    }
}

#[cfg(target_os = "none")]
mod stock {
    //! The stock firmware's functions we call (declared in its public headers).
    use crate::abi::Measurement;
    unsafe extern "C" {
        pub fn powerDistributionGetMaxThrust() -> f32;
        pub fn estimatorDequeue(measurement: *mut Measurement) -> bool;
        pub fn crtpCommanderHighLevelStop() -> i32;
        pub fn vTaskDelay(ticks: u32);
        pub fn consolePutchar(ch: i32) -> i32;
    }
}

fn thrust_max_n() -> f32 {
    #[cfg(target_os = "none")]
    {
        // SAFETY: a plain getter of the firmware's power distribution.
        let t = unsafe { stock::powerDistributionGetMaxThrust() } / 4.0;
        if t.is_finite() && t > 0.0 {
            return t;
        }
    }
    STOCK_THRUST_MAX_N
}

fn dequeue() -> Option<Measurement> {
    #[cfg(target_os = "none")]
    {
        let mut m = Measurement::default();
        // SAFETY: `m` is a valid `measurement_t` (same size and layout) for the firmware to fill.
        unsafe { stock::estimatorDequeue(&mut m) }.then_some(m)
    }
    #[cfg(not(target_os = "none"))]
    {
        host::dequeue()
    }
}

fn stop_high_level_commander() {
    #[cfg(target_os = "none")]
    // SAFETY: a public firmware call, made from the stabilizer task as the stock loop makes
    // its own high-level commander calls.
    unsafe {
        stock::crtpCommanderHighLevelStop();
    }
    #[cfg(not(target_os = "none"))]
    host::request_stop();
}

/// `void controllerOutOfTreeInit(void)`: a fresh controller (and estimator: they are one).
#[unsafe(no_mangle)]
pub extern "C" fn controllerOutOfTreeInit() {
    request(true);
}

/// `bool controllerOutOfTreeTest(void)`: on the host, whether the app exists; on the drone
/// always true (the app task builds it after the system's self-tests).
#[unsafe(no_mangle)]
pub extern "C" fn controllerOutOfTreeTest() -> bool {
    cfg!(target_os = "none") || APP.ready.load(Ordering::Acquire)
}

/// `void controllerOutOfTree(control_t*, const setpoint_t*, const sensorData_t*, const
/// state_t*, stabilizerStep_t)`, called by the stock loop at 1 kHz.
#[unsafe(no_mangle)]
pub extern "C" fn controllerOutOfTree(
    control: Option<&mut Control>,
    setpoint: Option<&Setpoint>,
    sensors: Option<&SensorData>,
    state: Option<&State>,
    step: u32,
) {
    let Some(control) = control else { return };
    let (Some(setpoint), Some(sensors), Some(state)) = (setpoint, sensors, state) else {
        *control = Control::force([0.0; 4]);
        return;
    };
    let out = with_app(|app| {
        if step.is_multiple_of(crate::app::STEPS_PER_SETPOINT) {
            apply_params(app);
        }
        let out = app.controller_step(setpoint, sensors, state, step);
        if step.is_multiple_of(crate::app::STEPS_PER_SETPOINT) {
            publish_report(app.report());
        }
        (out, app.take_stop_request())
    });
    let (out, stop) = out.unwrap_or((Control::force([0.0; 4]), false));
    *control = out;
    if stop {
        stop_high_level_commander();
    }
}

/// `void estimatorOutOfTreeInit(void)`.
#[unsafe(no_mangle)]
pub extern "C" fn estimatorOutOfTreeInit() {
    request(false);
}

/// `bool estimatorOutOfTreeTest(void)`: as [`controllerOutOfTreeTest`].
#[unsafe(no_mangle)]
pub extern "C" fn estimatorOutOfTreeTest() -> bool {
    controllerOutOfTreeTest()
}

/// `void estimatorOutOfTree(state_t*, stabilizerStep_t)`, called by the stock loop at 1 kHz
/// before the controller.
#[unsafe(no_mangle)]
pub extern "C" fn estimatorOutOfTree(state: Option<&mut State>, step: u32) {
    let Some(state) = state else { return };
    let _ = with_app(|app| app.estimator_step(state, step, dequeue));
}

/// `void appMain(void)`: the app task. On the drone it builds the app when asked and prints
/// the firmware's events to the console, every 20 ms, and never returns; elsewhere it returns
/// at once.
#[unsafe(no_mangle)]
pub extern "C" fn appMain() {
    #[cfg(target_os = "none")]
    loop {
        serve_request();
        while let Some(Some(e)) = with_app(|app| app.take_event()) {
            console_line(e.name());
        }
        // SAFETY: FreeRTOS delay from the app task (1 tick = 1 ms on the Crazyflie).
        unsafe { stock::vTaskDelay(20) };
    }
}

#[cfg(target_os = "none")]
fn console_line(name: &str) {
    for b in b"swarmdeck: "
        .iter()
        .chain(name.as_bytes())
        .chain(b"\n".iter())
    {
        // SAFETY: the firmware's console putchar, from the app task.
        unsafe { stock::consolePutchar(i32::from(*b)) };
    }
}

#[cfg(target_os = "none")]
#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    // The flight code does not panic on input (its tests say so). Should it panic anyway, the
    // motors are stopped here, and the stabilizer task stays in this loop: the stock rate
    // supervisor then asserts within 2 s ("stabilizerTask is blocking"), which stops the system.
    unsafe extern "C" {
        fn motorsStop();
    }
    // SAFETY: the firmware's own emergency motor stop.
    unsafe { motorsStop() };
    loop {
        core::hint::spin_loop();
    }
}

/// The host side of the stock firmware's calls (the simulator's stand-ins for its estimator
/// queue and high-level commander), and the lock a host user must hold while flying.
#[cfg(not(target_os = "none"))]
pub mod host {
    use std::collections::VecDeque;
    use std::sync::{Mutex, MutexGuard, PoisonError};

    use crate::abi::Measurement;

    static QUEUE: Mutex<VecDeque<Measurement>> = Mutex::new(VecDeque::new());
    static STOP: Mutex<bool> = Mutex::new(false);
    static LOCK: Mutex<()> = Mutex::new(());

    /// The one app per process is yours while the guard lives (tests run in parallel threads).
    pub fn host_lock() -> MutexGuard<'static, ()> {
        LOCK.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// `estimatorEnqueue`: what the stock localization service does with an external pose.
    /// The stock queue is short; here at most 16 wait (older ones are dropped).
    pub fn estimator_enqueue(m: Measurement) {
        let mut q = QUEUE.lock().unwrap_or_else(PoisonError::into_inner);
        if q.len() >= 16 {
            q.pop_front();
        }
        q.push_back(m);
    }

    pub(super) fn dequeue() -> Option<Measurement> {
        QUEUE
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .pop_front()
    }

    pub(super) fn request_stop() {
        *STOP.lock().unwrap_or_else(PoisonError::into_inner) = true;
    }

    /// Whether the app called `crtpCommanderHighLevelStop` since the last call.
    pub fn take_stop_request() -> bool {
        core::mem::take(&mut *STOP.lock().unwrap_or_else(PoisonError::into_inner))
    }

    /// Takes the app's oldest event not yet taken (what `appMain` prints to the console on
    /// the drone; the simulator scores them).
    pub fn take_event() -> Option<swarmdeck_firmware::EventKind> {
        super::with_app(|app| app.take_event()).flatten()
    }

    /// Empties the queue and the stop request (a fresh stock firmware).
    pub fn reset() {
        QUEUE.lock().unwrap_or_else(PoisonError::into_inner).clear();
        let _ = take_stop_request();
    }
}

/// A host-side reading of the log group (what a ground station would fetch).
#[cfg(not(target_os = "none"))]
pub fn log_snapshot() -> ([f32; 18], [u16; 4], [u8; 2]) {
    (
        swarmdeckLog
            .floats
            .each_ref()
            .map(|a| f32::from_bits(a.load(Ordering::Relaxed))),
        swarmdeckLog
            .halves
            .each_ref()
            .map(|a| a.load(Ordering::Relaxed)),
        swarmdeckLog
            .bytes
            .each_ref()
            .map(|a| a.load(Ordering::Relaxed)),
    )
}

/// A parameter write as the firmware's param task makes it: the value into `swarmdeckParam`,
/// then the callback (host side, for tests and the simulator).
#[cfg(not(target_os = "none"))]
pub fn host_param_write(index: usize, value: f32) {
    if let Some(slot) = swarmdeckParam.get(index) {
        slot.store(value.to_bits(), Ordering::Relaxed);
        swarmdeckParamsChanged();
    }
}

/// A parameter read as the param task makes it.
#[cfg(not(target_os = "none"))]
pub fn host_param_read(index: usize) -> Option<f32> {
    swarmdeckParam
        .get(index)
        .map(|a| f32::from_bits(a.load(Ordering::Relaxed)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::abi::{Control, SensorData, Setpoint, State};

    #[test]
    fn parameter_writes_apply_on_the_next_setpoint_step_and_bad_ones_are_put_back() {
        let _turn = host::host_lock();
        controllerOutOfTreeInit();
        assert!(controllerOutOfTreeTest());
        let kp = swarmdeck_firmware::Params::index_of("pos.kpXY").unwrap();
        let before = host_param_read(kp).unwrap();
        assert_eq!(before, swarmdeck_firmware::Params::full().pos_kp_xy);
        let (sp, sensors, state) = (Setpoint::default(), SensorData::default(), State::default());
        let mut control = Control::default();
        host_param_write(kp, 2.5);
        controllerOutOfTree(
            Some(&mut control),
            Some(&sp),
            Some(&sensors),
            Some(&state),
            10,
        );
        let now = with_app(|a| a.firmware().params().pos_kp_xy).unwrap();
        assert_eq!(now, 2.5);
        host_param_write(kp, 1e9);
        controllerOutOfTree(
            Some(&mut control),
            Some(&sp),
            Some(&sensors),
            Some(&state),
            20,
        );
        assert_eq!(
            host_param_read(kp),
            Some(2.5),
            "an out-of-range value is put back"
        );
        // NULL pointers are not dereferenced.
        controllerOutOfTree(None, Some(&sp), None, None, 30);
        controllerOutOfTree(Some(&mut control), None, None, None, 40);
        assert_eq!(control.floats(), [0.0; 4]);
        estimatorOutOfTree(None, 41);
    }
}
