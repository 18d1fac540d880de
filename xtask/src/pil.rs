//! `cargo xtask pil`: processor-in-the-loop (`docs/pil.md`). Installs what it needs (the
//! bare-metal Rust target, Debian's `qemu-system-arm`), builds the guest
//! (`swarmdeck-pil-guest` for `thumbv7em-none-eabihf`) and runs `swarmdeck-pil`, which flies a
//! scenario with the firmware on QEMU's emulated STM32F405 and compares it with the host build.
//! [`check`] is the step of `cargo xtask test`.

use std::ffi::OsString;
use std::path::PathBuf;
use std::process::{Command, Stdio};

use anyhow::{Context, Result, bail};

use super::{FIRMWARE_TARGET, cargo, ensure_target, run_status, target_dir, which};

/// The emulator (Debian package of the same name).
const QEMU: &str = "qemu-system-arm";

/// The guest's package.
const GUEST: &str = "swarmdeck-pil-guest";

/// Installs Debian's `qemu-system-arm` when it is missing (the machines run as root).
fn ensure_qemu() -> Result<PathBuf> {
    if let Some(path) = which(QEMU) {
        return Ok(path);
    }
    eprintln!("==> {QEMU} missing: installing Debian's {QEMU}");
    if run_status(Command::new("apt-get").args(["install", "-y", QEMU])).is_err() {
        run_status(Command::new("apt-get").arg("update"))?;
        run_status(Command::new("apt-get").args(["install", "-y", QEMU]))?;
    }
    which(QEMU).with_context(|| format!("installed {QEMU} but it is not on PATH"))
}

/// Lints the guest for its own target (the workspace clippy step sees only its host stub),
/// builds it and returns the ELF.
fn build_guest() -> Result<PathBuf> {
    ensure_target(FIRMWARE_TARGET)?;
    run_status(cargo().args([
        "clippy",
        "-p",
        GUEST,
        "--target",
        FIRMWARE_TARGET,
        "--release",
        "--",
        "-D",
        "warnings",
    ]))?;
    run_status(cargo().args([
        "build",
        "-p",
        GUEST,
        "--target",
        FIRMWARE_TARGET,
        "--release",
    ]))?;
    let elf = target_dir()
        .join(FIRMWARE_TARGET)
        .join("release")
        .join(GUEST);
    if !elf.is_file() {
        bail!("built {GUEST} but {} does not exist", elf.display());
    }
    Ok(elf)
}

/// `cargo run` of the host side with `args`, after the guest's ELF and QEMU's path. The test
/// profile: optimised, and shared with the test step's build of the simulator.
fn host(elf: &std::path::Path, qemu: &std::path::Path, args: &[OsString]) -> Command {
    let mut cmd = cargo();
    cmd.args([
        "run",
        "--quiet",
        "--profile",
        "test",
        "-p",
        "swarmdeck-pil",
        "--",
    ])
    .arg("--elf")
    .arg(elf)
    .arg("--qemu")
    .arg(qemu)
    .args(args);
    cmd
}

/// `cargo xtask pil [ARGS]`: ARGS go to `swarmdeck-pil` (`--scenario hover|step --json`, …).
pub(crate) fn pil(args: &[OsString]) -> Result<()> {
    let qemu = ensure_qemu()?;
    let elf = build_guest()?;
    run_status(&mut host(&elf, &qemu, args))
}

/// Runs the host side and returns its exit code and standard output (the JSON report).
fn fly(elf: &std::path::Path, qemu: &std::path::Path, args: &[&str]) -> Result<(i32, String)> {
    let args: Vec<OsString> = args.iter().map(OsString::from).collect();
    let mut cmd = host(elf, qemu, &args);
    cmd.stdin(Stdio::null()).stderr(Stdio::inherit());
    eprintln!("$ swarmdeck-pil --elf ... {}", super::display_args(&args));
    let out = cmd.output().context("running swarmdeck-pil")?;
    let code = out.status.code().unwrap_or(-1);
    Ok((code, String::from_utf8_lossy(&out.stdout).into_owned()))
}

/// The CI step: hover and step fly on the emulated STM32F405 bit-identical to the host build,
/// with the tick's stack inside the stock stabilizer task's and the counter counting
/// instructions (`swarmdeck-pil` exits 0 only then); and the self-check: with one parameter
/// changed on the guest only, the same run must be reported as diverging.
pub(crate) fn check() -> Result<()> {
    let qemu = ensure_qemu()?;
    let elf = build_guest()?;
    for scenario in ["hover", "step"] {
        let (code, json) = fly(&elf, &qemu, &["--scenario", scenario, "--json"])?;
        println!("{json}");
        if code != 0 {
            bail!("pil {scenario}: swarmdeck-pil exited with {code} (see its report above)");
        }
        if !json.contains("\"matches_host\":true") || !json.contains("\"stack_fits\":true") {
            bail!("pil {scenario}: the report does not say matches_host and stack_fits");
        }
    }
    let (code, json) = fly(
        &elf,
        &qemu,
        &[
            "--scenario",
            "hover",
            "--json",
            "--guest-param",
            "att.kDO=2.5",
        ],
    )?;
    if code != 1 || !json.contains("\"matches_host\":false") {
        bail!(
            "pil self-check: a guest with another att.kDO was not reported as diverging \
             (exit {code}): {json}"
        );
    }
    eprintln!("pil self-check: a guest with another att.kDO is reported as diverging, as it must");
    Ok(())
}
