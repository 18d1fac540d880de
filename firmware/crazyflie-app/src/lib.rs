//! Swarmdeck's flight code as an out-of-tree app for the stock Crazyflie firmware
//! (`docs/crazyflie-app.md`).
//!
//! The stock stabilizer loop calls [`ffi::controllerOutOfTree`] and [`ffi::estimatorOutOfTree`]
//! at 1 kHz; behind them [`app::App`] runs the unchanged [`swarmdeck_firmware::Firmware`] (the
//! paper's AHRS fused with the external pose, the attitude and position laws, the observers and
//! the landing and collision detection) at its own rates, and turns the stock commander's
//! setpoints into its commands. [`abi`] defines the stock structs, [`units`] is the one place
//! where stock units and frames become ours. `c/swarmdeck_logparam.c` registers the `swarmdeck`
//! log group and the law's parameters with the firmware's own macros.
//!
//! Built as a `staticlib` for `thumbv7em-none-eabihf` (`cargo xtask crazyflie-app`) and as an
//! `rlib` for the host, where the simulator flies a drone through the same functions. `no_std`
//! on the drone only.
#![cfg_attr(target_os = "none", no_std)]

pub mod abi;
pub mod app;
pub mod ffi;
pub mod units;

#[cfg(test)]
mod tests {
    use swarmdeck_firmware::PARAM_TABLE;

    const C_FILE: &str = include_str!("../c/swarmdeck_logparam.c");

    /// Every `PARAM_ADD…(…, name, &swarmdeckParam[i], …)` names table entry `i` under its group,
    /// and every table entry but the documented three is there once.
    #[test]
    fn the_c_file_registers_the_parameter_table() {
        let mut group = "";
        let mut seen = vec![0u32; PARAM_TABLE.len()];
        for line in C_FILE.lines().map(str::trim) {
            if let Some(g) = line
                .strip_prefix("PARAM_GROUP_START(")
                .and_then(|s| s.strip_suffix(')'))
            {
                group = g;
            } else if let Some(rest) = line.strip_prefix("PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, ") {
                let mut parts = rest.split(", ");
                let name = parts.next().unwrap();
                let index: usize = parts
                    .next()
                    .and_then(|a| a.strip_prefix("&swarmdeckParam["))
                    .and_then(|a| a.strip_suffix(']'))
                    .and_then(|a| a.parse().ok())
                    .unwrap_or_else(|| panic!("bad line {line}"));
                assert_eq!(PARAM_TABLE[index].name, format!("{group}.{name}"), "{line}");
                seen[index] += 1;
            }
        }
        for (i, p) in PARAM_TABLE.iter().enumerate() {
            let expected = u32::from(!["pm.lowV", "pm.rInt", "model.pwmRefV"].contains(&p.name));
            assert_eq!(seen[i], expected, "{}", p.name);
        }
    }

    /// The C mirror of the log block has the fields of `ffi::LogBlock` in the same order, and
    /// the log group serves the simulated drone's `swarmdeck.*` names.
    #[test]
    fn the_c_log_block_mirrors_the_rust_one() {
        let body = C_FILE
            .split("struct swarmdeckLogBlock {")
            .nth(1)
            .and_then(|s| s.split("};").next())
            .unwrap();
        let fields: Vec<(&str, &str)> = body
            .split(';')
            .map(str::trim)
            .filter(|s| !s.is_empty())
            .flat_map(|decl| {
                let (ty, names) = decl.split_once(' ').unwrap();
                names.split(',').map(move |n| (ty, n.trim()))
            })
            .collect();
        let floats = [
            "fex", "fey", "fez", "spx", "spy", "spz", "pdx", "pdy", "pdz", "m1", "m2", "m3", "m4",
            "thrust", "mass", "cdx", "cdy", "cdz",
        ];
        let halves = ["poseAge", "nColl", "nLand", "nRefused"];
        let bytes = ["state", "lastEvt"];
        let expected: Vec<(&str, &str)> = floats
            .iter()
            .map(|n| ("float", *n))
            .chain(halves.iter().map(|n| ("uint16_t", *n)))
            .chain(bytes.iter().map(|n| ("uint8_t", *n)))
            .collect();
        assert_eq!(fields, expected);
        assert_eq!(
            core::mem::size_of::<crate::ffi::LogBlock>(),
            (18 * 4 + 4 * 2 + 2_usize).next_multiple_of(4)
        );
        // The names the simulated drone serves (firmware/src/crtp/log_vars.rs) are all here.
        for name in [
            "fex", "fey", "fez", "spx", "spy", "spz", "pdx", "pdy", "pdz", "state", "m1", "m2",
            "m3", "m4", "thrust", "mass", "poseAge",
        ] {
            assert!(
                C_FILE.contains(&format!(", {name}, &swarmdeckLog.{name})")),
                "swarmdeck.{name} missing"
            );
        }
    }
}
