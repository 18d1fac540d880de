//! The guest's hardware, the only `unsafe` of the processor-in-the-loop build: the two named
//! pipes opened and read with ARM semihosting calls, TIM2 as the instruction counter (under
//! QEMU's `-icount shift=0` it counts one per instruction), and stack painting (`docs/pil.md`).

use crate::serve;
use cortex_m_semihosting::{nr, syscall};
use swarmdeck_firmware::pil_wire::CALIBRATION_INSTRUCTIONS;

/// Host-to-guest pipe, relative to QEMU's working directory.
const TO_GUEST: &[u8] = b"to_guest\0";
/// Guest-to-host pipe.
const FROM_GUEST: &[u8] = b"from_guest\0";

/// The two pipes to the host, as semihosting file handles.
pub struct Pipes {
    rx: usize,
    tx: usize,
}

/// Opens a host file; `None` on failure.
fn open(name: &[u8], mode: usize) -> Option<usize> {
    // SYS_OPEN takes the NUL-terminated name, the mode and the length without the NUL.
    // SAFETY: the name is a static, NUL-terminated byte string that outlives the call.
    let fd = unsafe { syscall!(OPEN, name.as_ptr(), mode, name.len() - 1) };
    (fd != usize::MAX).then_some(fd)
}

impl Pipes {
    /// Opens the host-to-guest pipe, then the guest-to-host one (the host opens them in the
    /// same order, so neither side waits for the other forever).
    pub fn open() -> Option<Self> {
        let rx = open(TO_GUEST, nr::open::R_BINARY)?;
        let tx = open(FROM_GUEST, nr::open::W_TRUNC_BINARY)?;
        Some(Self { rx, tx })
    }
}

impl serve::Channel for Pipes {
    fn read_exact(&mut self, buf: &mut [u8]) -> Result<(), ()> {
        let mut done = 0;
        while done < buf.len() {
            let rest = &mut buf[done..];
            // SYS_READ returns the number of bytes it did not fill: all of them at end of file.
            // SAFETY: the pointer and length describe `rest`, writable for the call.
            let left = unsafe { syscall!(READ, self.rx, rest.as_mut_ptr(), rest.len()) };
            if left >= rest.len() {
                return Err(());
            }
            done += rest.len() - left;
        }
        Ok(())
    }

    fn write_all(&mut self, buf: &[u8]) -> Result<(), ()> {
        let mut done = 0;
        while done < buf.len() {
            let rest = &buf[done..];
            // SYS_WRITE returns the number of bytes it did not write.
            // SAFETY: the pointer and length describe `rest`, readable for the call.
            let left = unsafe { syscall!(WRITE, self.tx, rest.as_ptr(), rest.len()) };
            if left >= rest.len() {
                return Err(());
            }
            done += rest.len() - left;
        }
        Ok(())
    }
}

/// TIM2 of the STM32F405 (a 32-bit general-purpose timer).
mod tim2 {
    pub const CR1: *mut u32 = 0x4000_0000 as *mut u32;
    pub const EGR: *mut u32 = 0x4000_0014 as *mut u32;
    pub const CNT: *const u32 = 0x4000_0024 as *const u32;
    pub const PSC: *mut u32 = 0x4000_0028 as *mut u32;
    pub const ARR: *mut u32 = 0x4000_002C as *mut u32;
}

/// Reads TIM2's counter.
#[inline(always)]
fn count() -> u32 {
    // SAFETY: TIM2_CNT is a readable device register on the STM32F405.
    unsafe { tim2::CNT.read_volatile() }
}

/// The painted window below the caller's stack frame [bytes]: 16 KiB, nine times the stock
/// firmware's stabilizer task stack, so a tick that overflows that stack still reads true.
const WINDOW_BYTES: usize = 16 * 1024;
/// Left unpainted just below the measuring frame, for the painter's own frame [bytes].
const MARGIN_BYTES: usize = 64;
/// The paint.
const PATTERN: u32 = 0xA5C3_5A3C;

unsafe extern "C" {
    /// End of the statics (cortex-m-rt's linker script): the stack must stay above it.
    static __sheap: u32;
}

/// Instruction counter and stack painter.
pub struct Meter {
    /// The lowest address the window may reach.
    floor: usize,
}

impl Meter {
    /// Starts TIM2 free-running at the timer clock with the full 32-bit range.
    pub fn new() -> Self {
        // SAFETY: writes to TIM2's registers (no other code uses the timer).
        unsafe {
            tim2::CR1.write_volatile(0);
            tim2::PSC.write_volatile(0);
            tim2::ARR.write_volatile(u32::MAX);
            tim2::EGR.write_volatile(1);
            tim2::CR1.write_volatile(1);
        }
        Self {
            floor: core::ptr::addr_of!(__sheap) as usize,
        }
    }
}

/// Fills `[bottom, top)` with the pattern (word-aligned addresses).
#[inline(never)]
fn paint(bottom: usize, top: usize) {
    let mut p = bottom;
    while p < top {
        // SAFETY: `[bottom, top)` is free stack below every live frame (see `measure`).
        unsafe { (p as *mut u32).write_volatile(PATTERN) };
        p += 4;
    }
}

/// The lowest address in `[bottom, top)` whose word is no longer the pattern (`top` if none).
#[inline(never)]
fn lowest_dirty(bottom: usize, top: usize) -> usize {
    let mut p = bottom;
    while p < top {
        // SAFETY: `[bottom, top)` is stack memory of this program.
        if unsafe { (p as *const u32).read_volatile() } != PATTERN {
            return p;
        }
        p += 4;
    }
    top
}

impl serve::Meter for Meter {
    fn window_bytes(&self) -> u32 {
        WINDOW_BYTES as u32
    }

    fn calibrate(&mut self) -> u32 {
        let iterations = CALIBRATION_INSTRUCTIONS / 2;
        let start = count();
        // SAFETY: a register-only countdown loop, two instructions per iteration.
        unsafe {
            core::arch::asm!(
                "2:",
                "subs {n}, #1",
                "bne 2b",
                n = inout(reg) iterations => _,
                options(nomem, nostack),
            );
        }
        count().wrapping_sub(start)
    }

    fn measure<R>(&mut self, f: impl FnOnce() -> R) -> (R, u32, u32) {
        let sp = cortex_m::register::msp::read() as usize;
        let top = (sp - MARGIN_BYTES) & !3;
        let bottom = top.saturating_sub(WINDOW_BYTES).max((self.floor + 3) & !3);
        paint(bottom, top);
        let start = count();
        let r = f();
        let instructions = count().wrapping_sub(start);
        let depth = sp - lowest_dirty(bottom, top).min(sp);
        (r, instructions, depth as u32)
    }
}
