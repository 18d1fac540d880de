//! `cargo xtask crazyflie-app`: builds Swarmdeck's out-of-tree app for the stock Crazyflie
//! firmware (`firmware/crazyflie-app`, `docs/crazyflie-app.md`) as a static library for the
//! STM32F405, checks the symbols the firmware links against, and its flash and RAM use against
//! the budget in BENCHMARKS.md. With `CRAZYFLIE_FIRMWARE_DIR` (a checkout of Bitcraze's
//! crazyflie-firmware, submodules included) it also checks our struct layouts against the
//! firmware's headers with the C compiler and builds `cf2.bin` through the firmware's own
//! out-of-tree app build, in `target/crazyflie-app/oot/`.
//!
//! Nothing of the firmware is kept in this repository: the app folder (Makefile, Kbuild,
//! app-config) is written here, from the layout the firmware documents for out-of-tree apps.

use std::collections::{BTreeSet, HashMap};
use std::env;
use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context, Result, bail};
use object::read::archive::ArchiveFile;
use object::{Object, ObjectSection, ObjectSymbol, SectionFlags, SectionKind};

use crate::{FIRMWARE_TARGET, cargo, ensure_target, run_status, target_dir, workspace_root};

/// The app crate's package name.
const PACKAGE: &str = "swarmdeck-crazyflie-app";
/// Symbols the stock firmware's app layer links against.
pub const REQUIRED_SYMBOLS: &[&str] = &[
    "controllerOutOfTreeInit",
    "controllerOutOfTreeTest",
    "controllerOutOfTree",
    "estimatorOutOfTreeInit",
    "estimatorOutOfTreeTest",
    "estimatorOutOfTree",
    "appMain",
    "swarmdeckLog",
    "swarmdeckParam",
    "swarmdeckParamsChanged",
];
/// Flash the app may take [bytes] (BENCHMARKS.md, "Crazyflie app": what the stock 2026.08
/// cf2 build leaves of the STM32F405's 1 MB, with a margin for the firmware's own growth).
pub const FLASH_BUDGET_BYTES: u64 = 160 * 1024;
/// RAM the app may take [bytes] (BENCHMARKS.md: what the stock build leaves of the 128 KB main
/// SRAM and 64 KB CCM, with a margin).
pub const RAM_BUDGET_BYTES: u64 = 8 * 1024;
// BENCHMARKS.md: the stock 2026.08 cf2 build leaves 725,484 bytes of flash and 37,888 of main
// SRAM; the budget must fit in that.
const _: () = assert!(FLASH_BUDGET_BYTES < 725_484 && RAM_BUDGET_BYTES < 37_888);

/// Flash and RAM of what a linker would take from the archive.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Footprint {
    /// `.text`, `.rodata` and the initial values of `.data` [bytes].
    pub flash: u64,
    /// `.data` and `.bss` [bytes].
    pub ram: u64,
}

/// `cargo xtask crazyflie-app`.
pub fn crazyflie_app(args: &[std::ffi::OsString]) -> Result<()> {
    if !args.is_empty() {
        bail!("`crazyflie-app` takes no arguments (set CRAZYFLIE_FIRMWARE_DIR to build cf2.bin)");
    }
    let lib = build_library()?;
    check_library(&lib)?;
    match env::var_os("CRAZYFLIE_FIRMWARE_DIR") {
        Some(dir) => build_firmware(&lib, Path::new(&dir)),
        None => {
            eprintln!("==> CRAZYFLIE_FIRMWARE_DIR not set: library only (no cf2.bin)");
            Ok(())
        }
    }
}

/// Builds the static library alone (`--crate-type staticlib`: with the rlib beside it, cargo
/// would not apply the release profile's LTO and the archive would hold bitcode).
pub fn build_library() -> Result<PathBuf> {
    ensure_target(FIRMWARE_TARGET)?;
    run_status(cargo().args([
        "rustc",
        "-p",
        PACKAGE,
        "--release",
        "--target",
        FIRMWARE_TARGET,
        "--crate-type",
        "staticlib",
    ]))?;
    let lib = target_dir()
        .join(FIRMWARE_TARGET)
        .join("release")
        .join("libswarmdeck_crazyflie_app.a");
    if !lib.is_file() {
        bail!("cargo built no {}", lib.display());
    }
    Ok(lib)
}

/// The symbol and footprint checks CI runs.
pub fn check_library(lib: &Path) -> Result<()> {
    let data = std::fs::read(lib).with_context(|| format!("reading {}", lib.display()))?;
    let fp = footprint(&data, REQUIRED_SYMBOLS)?;
    eprintln!(
        "==> {}: flash {} bytes (budget {}), RAM {} bytes (budget {})",
        lib.display(),
        fp.flash,
        FLASH_BUDGET_BYTES,
        fp.ram,
        RAM_BUDGET_BYTES
    );
    if fp.flash > FLASH_BUDGET_BYTES {
        bail!(
            "the app takes {} bytes of flash, over its budget of {FLASH_BUDGET_BYTES} (BENCHMARKS.md)",
            fp.flash
        );
    }
    if fp.ram > RAM_BUDGET_BYTES {
        bail!(
            "the app takes {} bytes of RAM, over its budget of {RAM_BUDGET_BYTES} (BENCHMARKS.md)",
            fp.ram
        );
    }
    Ok(())
}

struct Member {
    defined: Vec<String>,
    undefined: Vec<String>,
    footprint: Footprint,
}

/// What a linker would take from the archive `data` to resolve `roots`: every member that
/// defines one of them, then every member defining a symbol those leave undefined, and so on.
/// Whole members are counted (an upper bound: `--gc-sections` can drop sections inside them).
/// Fails if a root is not defined, or defined twice.
pub fn footprint(data: &[u8], roots: &[&str]) -> Result<Footprint> {
    let archive = ArchiveFile::parse(data).context("not an ar archive")?;
    let mut members = Vec::new();
    let mut definer: HashMap<String, Vec<usize>> = HashMap::new();
    for m in archive.members() {
        let m = m.context("bad archive member")?;
        let bytes = m.data(data).context("bad archive member data")?;
        let Ok(obj) = object::File::parse(bytes) else {
            continue; // the rlib metadata member
        };
        let mut member = Member {
            defined: Vec::new(),
            undefined: Vec::new(),
            footprint: Footprint::default(),
        };
        for s in obj.symbols() {
            let Ok(name) = s.name() else { continue };
            if name.is_empty() {
                continue;
            }
            if s.is_undefined() {
                member.undefined.push(name.to_owned());
            } else if s.is_global() {
                member.defined.push(name.to_owned());
            }
        }
        for sec in obj.sections() {
            let alloc = match sec.flags() {
                SectionFlags::Elf { sh_flags } => sh_flags & u64::from(object::elf::SHF_ALLOC) != 0,
                _ => false,
            };
            if !alloc {
                continue;
            }
            let size = sec.size();
            match sec.kind() {
                SectionKind::UninitializedData | SectionKind::UninitializedTls => {
                    member.footprint.ram += size;
                }
                SectionKind::Data | SectionKind::Tls => {
                    member.footprint.ram += size;
                    member.footprint.flash += size;
                }
                SectionKind::Text
                | SectionKind::ReadOnlyData
                | SectionKind::ReadOnlyDataWithRel
                | SectionKind::ReadOnlyString => member.footprint.flash += size,
                _ => {}
            }
        }
        let index = members.len();
        for d in &member.defined {
            definer.entry(d.clone()).or_default().push(index);
        }
        members.push(member);
    }
    let mut taken = BTreeSet::new();
    let mut wanted: Vec<String> = Vec::new();
    for root in roots {
        match definer.get(*root).map(Vec::as_slice) {
            None | Some([]) => bail!("the library does not export `{root}`"),
            Some([one]) => {
                if taken.insert(*one) {
                    wanted.extend(members[*one].undefined.iter().cloned());
                }
            }
            Some(_) => bail!("`{root}` is defined more than once"),
        }
    }
    while let Some(sym) = wanted.pop() {
        // Undefined everywhere in the archive: the firmware or libc provides it.
        let Some(&first) = definer.get(&sym).and_then(|v| v.first()) else {
            continue;
        };
        if taken.insert(first) {
            wanted.extend(members[first].undefined.iter().cloned());
        }
    }
    Ok(taken
        .iter()
        .fold(Footprint::default(), |acc, &i| Footprint {
            flash: acc.flash + members[i].footprint.flash,
            ram: acc.ram + members[i].footprint.ram,
        }))
}

/// Installs Debian's `gcc-arm-none-eabi` when `arm-none-eabi-gcc` is missing.
fn ensure_arm_gcc() -> Result<()> {
    if crate::which("arm-none-eabi-gcc").is_some() {
        return Ok(());
    }
    eprintln!("==> arm-none-eabi-gcc missing: installing Debian's gcc-arm-none-eabi");
    if run_status(Command::new("apt-get").args(["install", "-y", "gcc-arm-none-eabi"])).is_err() {
        run_status(Command::new("apt-get").arg("update"))?;
        run_status(Command::new("apt-get").args(["install", "-y", "gcc-arm-none-eabi"]))?;
    }
    Ok(())
}

/// The app folder for the firmware's out-of-tree build, written into `dir`.
fn write_app_folder(dir: &Path, lib: &Path, firmware: &Path) -> Result<()> {
    let c_dir = workspace_root().join("firmware/crazyflie-app/c");
    std::fs::create_dir_all(dir)?;
    let abs = |p: &Path| -> Result<String> {
        Ok(p.canonicalize()
            .with_context(|| format!("{} does not exist", p.display()))?
            .to_string_lossy()
            .into_owned())
    };
    let (dir_s, fw_s, lib_s) = (abs(dir)?, abs(firmware)?, abs(lib)?);
    // The firmware's out-of-tree entry point (tools/make/oot.mk) takes the app folder (OOT)
    // and the Kconfig fragment merged into the firmware's configuration (OOT_CONFIG).
    std::fs::write(
        dir.join("Makefile"),
        format!(
            "# Written by `cargo xtask crazyflie-app`: Swarmdeck's app for the stock firmware.\n\
             CRAZYFLIE_BASE := {fw_s}\nOOT := {dir_s}\nOOT_CONFIG := {dir_s}/app-config\n\
             include $(CRAZYFLIE_BASE)/tools/make/oot.mk\n"
        ),
    )?;
    // The app layer on, and the out-of-tree controller and estimator as the defaults. The app
    // task builds our 2.2 KB app on its stack (ffi.rs): 1000 words (4000 bytes) leave room.
    std::fs::write(
        dir.join("app-config"),
        "CONFIG_APP_ENABLE=y\nCONFIG_APP_PRIORITY=1\nCONFIG_APP_STACKSIZE=1000\n\
         CONFIG_CONTROLLER_OOT=y\nCONFIG_ESTIMATOR_OOT=y\n",
    )?;
    // Our log/param C file compiled by the firmware's Kbuild; the Rust archive copied in as an
    // object and linked whole (Kbuild only links objects).
    std::fs::copy(
        c_dir.join("swarmdeck_logparam.c"),
        dir.join("swarmdeck_logparam.c"),
    )?;
    std::fs::write(
        dir.join("Kbuild"),
        format!(
            "# Written by `cargo xtask crazyflie-app`.\n\
             obj-y += swarmdeck_logparam.o\nobj-y += swarmdeck_app.o\n\
             EXTRA_LDFLAGS += -Wl,--whole-archive -z noexecstack\n\
             $(obj)/swarmdeck_app.o: FORCE\n\tcp {lib_s} $@\n\nFORCE:\n"
        ),
    )?;
    Ok(())
}

/// The layout check against the firmware's headers, then the firmware build.
fn build_firmware(lib: &Path, firmware: &Path) -> Result<()> {
    if !firmware.join("tools/make/oot.mk").is_file() {
        bail!(
            "CRAZYFLIE_FIRMWARE_DIR={} is not a crazyflie-firmware checkout (no tools/make/oot.mk)",
            firmware.display()
        );
    }
    ensure_arm_gcc()?;
    let inc = |p: &str| format!("-I{}", firmware.join(p).display());
    // `estimator.h` includes the Kconfig output `autoconf.h`; none of what we check depends on
    // it, so an empty one stands in.
    let conf = target_dir().join("crazyflie-app/layout-include");
    std::fs::create_dir_all(&conf)?;
    std::fs::write(
        conf.join("autoconf.h"),
        "/* empty: see crazyflie_app.rs */\n",
    )?;
    run_status(
        Command::new("arm-none-eabi-gcc")
            .args([
                "-mcpu=cortex-m4",
                "-mthumb",
                "-mfloat-abi=hard",
                "-mfpu=fpv4-sp-d16",
                "-fsyntax-only",
                "-std=gnu11",
            ])
            .arg(format!("-I{}", conf.display()))
            .arg(inc("src/modules/interface"))
            .arg(inc("src/modules/interface/estimator"))
            .arg(inc("src/modules/interface/controller"))
            .arg(inc("src/hal/interface"))
            .arg(inc("src/utils/interface"))
            .arg(inc("src/utils/interface/lighthouse"))
            .arg(workspace_root().join("firmware/crazyflie-app/c/layout_check.c")),
    )
    .context("our struct layouts differ from the firmware's headers")?;
    eprintln!("==> struct layouts agree with {}", firmware.display());
    let dir = target_dir().join("crazyflie-app/oot");
    write_app_folder(&dir, lib, firmware)?;
    let jobs = std::thread::available_parallelism().map_or(2, |n| n.get());
    let make = |args: &[&str]| {
        let mut c = Command::new("make");
        c.current_dir(&dir).env("PWD", &dir).args(args);
        c
    };
    if !dir.join("build/.config").is_file() {
        run_status(&mut make(&["cf2_defconfig"]))?;
    }
    run_status(&mut make(&[&format!("-j{jobs}")]))?;
    let bin = dir.join("build/cf2.bin");
    let elf = dir.join("build/cf2.elf");
    if !bin.is_file() {
        bail!("the firmware build made no {}", bin.display());
    }
    let bin_len = std::fs::metadata(&bin)?.len();
    eprintln!("==> {} ({bin_len} bytes)", bin.display());
    let _ = run_status(Command::new("arm-none-eabi-size").arg(&elf));
    eprintln!(
        "==> flash it: cfloader flash {} stm32-fw -w radio://0/80/2M/E7E7E7E7E7",
        bin.display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn footprint_refuses_what_is_not_an_archive() {
        assert!(footprint(b"not an archive", REQUIRED_SYMBOLS).is_err());
    }
}
