//! `--world FILE` and `--set KEY=VALUE`: the simulated world's models, shared by `swarmdeck`,
//! `swarmdeck scenario` and `swarmdeck sim` (keys in `docs/world-file.md`).

use std::path::{Path, PathBuf};

use swarmdeck_sim::WorldConfig;
use swarmdeck_sim::world_file::{self, WorldFile, WorldFileError};

/// The world options.
#[derive(Debug, Default, Clone, clap::Args)]
pub struct WorldArgs {
    /// A world file (TOML, `[plant]`, `[imu]`, `[mocap]`, `[env]`, `[radio]`, `[battery]`):
    /// the simulated drones' physical truth, sensors, air and radio (docs/world-file.md).
    #[arg(long, value_name = "FILE")]
    pub world: Option<PathBuf>,
    /// Override one world key (repeatable; wins over the file), e.g. `--set env.gust_m_s=0.5`,
    /// `--set plant.mass_kg=0.03..0.036` (drawn per drone), `--set env.wind_m_s=1,0,0`.
    #[arg(long = "set", value_name = "KEY=VALUE", long_help = set_long_help())]
    pub set: Vec<String>,
}

fn set_long_help() -> String {
    format!(
        "Override one world key (repeatable; wins over the file). Values: a number, true/false, \
         MIN..MAX (a plant quantity drawn per drone), a list a,b,c or [a, b, c]. \
         Keys (docs/world-file.md):\n{}",
        world_file::keys_help()
    )
}

impl WorldArgs {
    /// The world: the defaults with the file (this one, else `fallback`, e.g. the server's
    /// config file's `world`) and the `--set`s applied, checked.
    pub fn world_config(&self, fallback: Option<&Path>) -> Result<WorldConfig, WorldFileError> {
        let path = self.world.as_deref().or(fallback);
        WorldFile::load(path, &self.set)?.applied_to(WorldConfig::default())
    }
}

/// Whether `err` is a bad world file or key (a usage error: exit code 2).
pub fn is_world_error(err: &anyhow::Error) -> bool {
    err.chain()
        .any(|c| c.downcast_ref::<WorldFileError>().is_some())
}
