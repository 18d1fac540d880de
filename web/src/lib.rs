//! `swarmdeck-web`: the browser console, compiled to WASM.
//!
//! The pure logic (camera and picking, input mapping, waypoint editing, console state and
//! plot histories, geometry) builds and tests natively; the browser half (`app`, `render`,
//! `dom`) exists only on `wasm32`.

pub mod camera;
pub mod geometry;
pub mod input;
pub mod math;
pub mod mission;
pub mod state;
pub mod synthetic;

#[cfg(target_arch = "wasm32")]
mod app;
#[cfg(target_arch = "wasm32")]
mod render;
