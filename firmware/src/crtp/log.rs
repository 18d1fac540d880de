//! The log service (port 5): up to 16 blocks that send variables of the log TOC
//! (`log_vars.rs`: the table and how each reads from [`Telemetry`]) at a period.
//!
//! Each variable has a storage type (in the TOC) and is sent as the type the client asked for
//! (the low nibble of the request's type byte), converted as the stock firmware does: integers
//! are truncated to the narrower width (C casts), floats go to integers by a saturating cast
//! (NaN → 0; the stock's C cast is undefined there), to `FP16` by IEEE rounding.

use swarmdeck_protocol::log::{LOG_MAX_VALUE_BYTES, LogVariable};
use swarmdeck_protocol::{LogType, f32_to_f16_bits};

use crate::types::Telemetry;

pub(crate) use super::log_vars::{Context, toc_crc, toc_entry};
pub use super::log_vars::{LOG_TOC, LogTocDef};
use super::log_vars::{Stored, read};
use LogType::{F32, I8, U8, U16};

/// Most log blocks at once (`LOG_MAX_BLOCKS`).
pub const LOG_MAX_BLOCKS: usize = 16;
/// Most variables over all blocks (`LOG_MAX_OPS`).
pub const LOG_MAX_OPS: usize = 128;
/// Most variables in one block (each takes at least one of the 26 value bytes).
const BLOCK_MAX_VARS: usize = LOG_MAX_VALUE_BYTES;

/// Errno codes the log service answers with (newlib values, as the stock firmware).
pub(crate) mod errno {
    pub(crate) const ENOENT: u8 = 2;
    pub(crate) const E2BIG: u8 = 7;
    pub(crate) const ENOMEM: u8 = 12;
    pub(crate) const EEXIST: u8 = 17;
    pub(crate) const EINVAL: u8 = 22;
}

/// Writes `value` (stored as `storage`) as `fetch` into `out`; returns the bytes written.
fn convert(value: Stored, storage: LogType, fetch: LogType, out: &mut [u8]) -> usize {
    // A float stored value read as an integer: the stock reads the float and casts.
    let as_int = |v: Stored| -> i64 {
        match v {
            Stored::Int(i) => i,
            // Saturating, NaN → 0.
            Stored::Float(f) => i64::from(f as i32),
        }
    };
    let as_float = |v: Stored| -> f32 {
        match v {
            Stored::Float(f) => f,
            Stored::Int(i) => i as f32,
        }
    };
    // Integer storage: the stored bytes are an integer of the storage width.
    let value = match (value, storage) {
        (Stored::Float(f), U8 | U16 | LogType::U32 | I8 | LogType::I16 | LogType::I32) => {
            Stored::Int(i64::from(f as i32))
        }
        (v, _) => v,
    };
    let mut buf = [0u8; 4];
    let bytes: &[u8] = match fetch {
        U8 => {
            buf[0] = as_int(value) as u8;
            &buf[..1]
        }
        I8 => {
            buf[0] = (as_int(value) as i8) as u8;
            &buf[..1]
        }
        U16 => {
            buf[..2].copy_from_slice(&(as_int(value) as u16).to_le_bytes());
            &buf[..2]
        }
        LogType::I16 => {
            buf[..2].copy_from_slice(&(as_int(value) as i16).to_le_bytes());
            &buf[..2]
        }
        LogType::U32 => {
            buf.copy_from_slice(&(as_int(value) as u32).to_le_bytes());
            &buf
        }
        LogType::I32 => {
            buf.copy_from_slice(&(as_int(value) as i32).to_le_bytes());
            &buf
        }
        F32 => {
            buf.copy_from_slice(&as_float(value).to_le_bytes());
            &buf
        }
        LogType::Fp16 => {
            buf[..2].copy_from_slice(&f32_to_f16_bits(as_float(value)).to_le_bytes());
            &buf[..2]
        }
    };
    match out.get_mut(..bytes.len()) {
        Some(dst) => {
            dst.copy_from_slice(bytes);
            bytes.len()
        }
        None => 0,
    }
}

/// One variable in a block: its TOC id and the type it is sent as.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
struct Op {
    id: u16,
    fetch: LogType,
}

/// A log block: its variables and, when started, its period and next due time.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Block {
    pub(crate) id: u8,
    ops: [Op; BLOCK_MAX_VARS],
    n_ops: u8,
    bytes: u8,
    /// Period [ms]; `None` while stopped.
    period_ms: Option<u32>,
    /// Drone time of the next data packet [ms].
    next_due_ms: u32,
}

impl Block {
    fn ops(&self) -> &[Op] {
        self.ops.get(..usize::from(self.n_ops)).unwrap_or(&[])
    }

    /// Writes the block's current values; returns how many bytes.
    pub(crate) fn fill(&self, t: &Telemetry, ctx: &Context, out: &mut [u8]) -> usize {
        let mut n = 0;
        for op in self.ops() {
            let Some(def) = LOG_TOC.get(usize::from(op.id)) else {
                continue;
            };
            let value = read(def.var, t, ctx);
            n += convert(value, def.ty, op.fetch, out.get_mut(n..).unwrap_or(&mut []));
        }
        n
    }
}

/// The 16 block slots.
#[derive(Clone, Debug)]
pub(crate) struct Blocks {
    slots: [Option<Block>; LOG_MAX_BLOCKS],
    /// Some block is started: kept by every change of a period, so that a tick with no block
    /// running reads one flag instead of all 16 slots (they span many cache lines, and the
    /// simulator ticks thousands of drones).
    any_started: bool,
}

impl Blocks {
    pub(crate) fn new() -> Self {
        Self {
            slots: [None; LOG_MAX_BLOCKS],
            any_started: false,
        }
    }

    fn refresh_started(&mut self) {
        self.any_started = self.slots.iter().flatten().any(|b| b.period_ms.is_some());
    }

    fn find(&self, id: u8) -> Option<usize> {
        self.slots
            .iter()
            .position(|s| s.is_some_and(|b| b.id == id))
    }

    fn total_ops(&self) -> usize {
        self.slots
            .iter()
            .flatten()
            .map(|b| usize::from(b.n_ops))
            .sum()
    }

    /// Checks `vars` could be added to `block` (given the ops used elsewhere); returns the
    /// new block or an errno. Changes nothing.
    fn with_vars(&self, mut block: Block, vars: &[LogVariable]) -> Result<Block, u8> {
        if self.total_ops() + vars.len() > LOG_MAX_OPS {
            return Err(errno::ENOMEM);
        }
        for var in vars {
            if usize::from(var.id) >= LOG_TOC.len() {
                return Err(errno::ENOENT);
            }
            let size = var.fetch_as.size();
            if usize::from(block.bytes) + size > LOG_MAX_VALUE_BYTES {
                return Err(errno::E2BIG);
            }
            let slot = block
                .ops
                .get_mut(usize::from(block.n_ops))
                .ok_or(errno::E2BIG)?;
            *slot = Op {
                id: var.id,
                fetch: var.fetch_as,
            };
            block.n_ops += 1;
            block.bytes += size as u8;
        }
        Ok(block)
    }

    pub(crate) fn create(&mut self, id: u8, vars: &[LogVariable]) -> Result<(), u8> {
        if self.find(id).is_some() {
            return Err(errno::EEXIST);
        }
        let free = self
            .slots
            .iter()
            .position(Option::is_none)
            .ok_or(errno::ENOMEM)?;
        let empty = Block {
            id,
            ops: [Op::default(); BLOCK_MAX_VARS],
            n_ops: 0,
            bytes: 0,
            period_ms: None,
            next_due_ms: 0,
        };
        let block = self.with_vars(empty, vars)?;
        if let Some(s) = self.slots.get_mut(free) {
            *s = Some(block);
        }
        Ok(())
    }

    pub(crate) fn append(&mut self, id: u8, vars: &[LogVariable]) -> Result<(), u8> {
        let i = self.find(id).ok_or(errno::ENOENT)?;
        let Some(Some(block)) = self.slots.get(i).copied() else {
            return Err(errno::ENOENT);
        };
        let block = self.with_vars(block, vars)?;
        if let Some(s) = self.slots.get_mut(i) {
            *s = Some(block);
        }
        Ok(())
    }

    pub(crate) fn delete(&mut self, id: u8) -> Result<(), u8> {
        let i = self.find(id).ok_or(errno::ENOENT)?;
        if let Some(s) = self.slots.get_mut(i) {
            *s = None;
        }
        self.refresh_started();
        Ok(())
    }

    pub(crate) fn start(&mut self, id: u8, period_ms: u32, now_ms: u32) -> Result<(), u8> {
        if period_ms == 0 {
            return Err(errno::EINVAL);
        }
        let i = self.find(id).ok_or(errno::ENOENT)?;
        if let Some(Some(b)) = self.slots.get_mut(i) {
            b.period_ms = Some(period_ms);
            b.next_due_ms = now_ms.wrapping_add(period_ms);
        }
        self.refresh_started();
        Ok(())
    }

    pub(crate) fn stop(&mut self, id: u8) -> Result<(), u8> {
        let i = self.find(id).ok_or(errno::ENOENT)?;
        if let Some(Some(b)) = self.slots.get_mut(i) {
            b.period_ms = None;
        }
        self.refresh_started();
        Ok(())
    }

    pub(crate) fn reset(&mut self) {
        self.slots = [None; LOG_MAX_BLOCKS];
        self.any_started = false;
    }

    /// `true` when some started block is due at `now_ms`.
    pub(crate) fn any_due(&self, now_ms: u32) -> bool {
        self.any_started
            && self
                .slots
                .iter()
                .flatten()
                .any(|b| b.period_ms.is_some() && due(b.next_due_ms, now_ms))
    }

    /// Calls `emit` for each block due at `now_ms` and schedules its next packet (at most one
    /// packet per block per call: a period shorter than the tick sends once per tick).
    pub(crate) fn for_each_due(&mut self, now_ms: u32, mut emit: impl FnMut(&Block)) {
        for b in self.slots.iter_mut().flatten() {
            let Some(period) = b.period_ms else {
                continue;
            };
            if !due(b.next_due_ms, now_ms) {
                continue;
            }
            emit(b);
            b.next_due_ms = b.next_due_ms.wrapping_add(period);
            if due(b.next_due_ms, now_ms) {
                b.next_due_ms = now_ms.wrapping_add(period);
            }
        }
    }
}

/// `due_ms` has come at `now_ms` (wrap-safe over half the u32 range).
fn due(due_ms: u32, now_ms: u32) -> bool {
    now_ms.wrapping_sub(due_ms) < u32::MAX / 2
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_toc_entry_fits_a_reply_and_names_are_unique() {
        for (i, d) in LOG_TOC.iter().enumerate() {
            assert!(toc_entry(i as u16).is_some(), "{}.{}", d.group, d.name);
            for e in &LOG_TOC[..i] {
                assert!(
                    !(e.group == d.group && e.name == d.name),
                    "duplicate {}.{}",
                    d.group,
                    d.name
                );
            }
        }
        assert!(toc_entry(LOG_TOC.len() as u16).is_none());
    }

    use crate::math::{Quat, Vec3};

    fn value(group: &str, name: &str, t: &Telemetry, ctx: &Context) -> f32 {
        let d = LOG_TOC
            .iter()
            .find(|d| d.group == group && d.name == name)
            .unwrap_or_else(|| panic!("{group}.{name} not in the TOC"));
        match read(d.var, t, ctx) {
            Stored::Float(f) => f,
            Stored::Int(i) => i as f32,
        }
    }

    fn close(a: f32, b: f32) -> bool {
        (a - b).abs() < 1e-3 * (1.0 + b.abs())
    }

    /// The stock names carry the stock's units and signs: degrees, deg/s, the legacy pitch
    /// sign (nose up positive), the body-yaw frame of `posCtl.*`, PWM thrust units.
    #[test]
    fn stock_variables_read_in_the_stock_units_and_signs() {
        let (roll, pitch, yaw) = (0.1f32, 0.2f32, 0.5f32);
        let t = Telemetry {
            world_from_body: Quat::from_euler_zyx(roll, pitch, yaw),
            attitude_desired: Quat::from_euler_zyx(-0.05, 0.15, -0.3),
            rate_desired_rad_s: Vec3::new(0.5, -0.25, 1.0),
            gyro_filtered_rad_s: Vec3::new(-1.0, 0.75, 0.1),
            position_desired_m: Vec3::new(1.0, 2.0, 0.5),
            velocity_desired_m_s: Vec3::new(-0.5, 0.25, 0.1),
            motor_pwm: [40000, 42000, 44000, 46000],
            ..Telemetry::default()
        };
        let ctx = Context {
            position_m: Vec3::ZERO,
            supervisor_info: 0b1_1000,
            low_battery: false,
        };
        let deg = |r: f32| r.to_degrees();
        let cases = [
            ("stabilizer", "roll", deg(roll)),
            ("stabilizer", "pitch", -deg(pitch)),
            ("stabilizer", "yaw", deg(yaw)),
            ("stateEstimate", "pitch", -deg(pitch)),
            ("stabilizer", "thrust", 43000.0),
            ("controller", "roll", deg(-0.05)),
            ("controller", "pitch", -deg(0.15)),
            ("controller", "yaw", deg(-0.3)),
            ("controller", "rollRate", deg(0.5)),
            ("controller", "pitchRate", deg(0.25)),
            ("controller", "yawRate", deg(1.0)),
            ("gyro", "x", deg(-1.0)),
            ("gyro", "y", deg(0.75)),
            ("gyro", "z", deg(0.1)),
            // World (1, 2) seen from a heading of 0.5 rad.
            ("posCtl", "targetX", 0.5f32.cos() + 2.0 * 0.5f32.sin()),
            ("posCtl", "targetY", -(0.5f32.sin()) + 2.0 * 0.5f32.cos()),
            ("posCtl", "targetZ", 0.5),
            (
                "posCtl",
                "targetVX",
                -0.5 * 0.5f32.cos() + 0.25 * 0.5f32.sin(),
            ),
            (
                "posCtl",
                "targetVY",
                0.5 * 0.5f32.sin() + 0.25 * 0.5f32.cos(),
            ),
            ("posCtl", "targetVZ", 0.1),
            ("sys", "canfly", 1.0),
            ("sys", "isFlying", 1.0),
            ("sys", "isTumbled", 0.0),
        ];
        for (group, name, want) in cases {
            let got = value(group, name, &t, &ctx);
            assert!(close(got, want), "{group}.{name}: {got}, want {want}");
        }
    }

    #[test]
    fn every_variable_has_a_unit_and_a_sentence() {
        for d in LOG_TOC {
            assert!(!d.unit.is_empty(), "{}.{} has no unit", d.group, d.name);
            assert!(d.doc.ends_with('.'), "{}.{}: {}", d.group, d.name, d.doc);
        }
    }

    #[test]
    fn conversions_follow_c_casts() {
        let mut out = [0u8; 4];
        assert_eq!(convert(Stored::Float(1.5), F32, U8, &mut out), 1);
        assert_eq!(out[0], 1);
        assert_eq!(convert(Stored::Int(300), U16, U8, &mut out), 1);
        assert_eq!(out[0], 44);
        assert_eq!(convert(Stored::Int(-1), I8, U16, &mut out), 2);
        assert_eq!(&out[..2], &[0xFF, 0xFF]);
        assert_eq!(convert(Stored::Float(1.0), F32, LogType::Fp16, &mut out), 2);
        assert_eq!(&out[..2], &0x3C00u16.to_le_bytes());
        assert_eq!(
            convert(Stored::Float(f32::NAN), F32, LogType::I32, &mut out),
            4
        );
        assert_eq!(out, [0; 4]);
        assert_eq!(convert(Stored::Int(7), U8, F32, &mut out), 4);
        assert_eq!(out, 7.0f32.to_le_bytes());
        // Too little room: nothing written.
        assert_eq!(convert(Stored::Int(7), U8, F32, &mut out[..2]), 0);
    }
}
