//! The processor-in-the-loop guest (`docs/pil.md`): the `thumbv7em-none-eabihf` build of the
//! flight code on QEMU's `netduinoplus2` (an STM32F405, the Crazyflie 2.x main MCU), answering
//! the host simulator's ticks over two named pipes opened with ARM semihosting.
//!
//! Built for the bare-metal target it is a cortex-m-rt program; built for the host it is a stub
//! that says how to build it (so `cargo clippy --workspace --all-targets` and `cargo test`
//! still cover the workspace), and [`serve`]'s loop is unit-tested there with an in-memory
//! channel.
#![cfg_attr(target_os = "none", no_std, no_main)]

#[cfg_attr(
    not(target_os = "none"),
    allow(
        dead_code,
        reason = "on the host only the unit tests use the serve loop"
    )
)]
mod serve;

#[cfg(target_os = "none")]
#[allow(unsafe_code)]
mod hw;

#[cfg(target_os = "none")]
use panic_semihosting as _;

#[cfg(target_os = "none")]
#[cortex_m_rt::entry]
fn main() -> ! {
    use cortex_m_semihosting::debug;
    let code = match hw::Pipes::open() {
        Some(mut chan) => {
            let mut meter = hw::Meter::new();
            match serve::serve(&mut chan, &mut meter) {
                Ok(()) => debug::EXIT_SUCCESS,
                Err(e) => {
                    cortex_m_semihosting::hprintln!("pil guest: {:?}", e);
                    debug::EXIT_FAILURE
                }
            }
        }
        None => {
            cortex_m_semihosting::hprintln!("pil guest: cannot open the channel pipes");
            debug::EXIT_FAILURE
        }
    };
    debug::exit(code);
    #[allow(clippy::empty_loop)]
    loop {}
}

/// On the host this binary only says what it is.
#[cfg(not(target_os = "none"))]
fn main() {
    eprintln!(
        "swarmdeck-pil-guest runs on an emulated STM32F405: build it with \
         `cargo build -p swarmdeck-pil-guest --target thumbv7em-none-eabihf --release` and run \
         it through `cargo xtask pil` (docs/pil.md)"
    );
    std::process::exit(2);
}
