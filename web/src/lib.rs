//! `swarmdeck-web`: the browser console, compiled to WASM.
//!
//! The pure logic (camera and picking, the pointer gesture machine, input mapping, waypoint
//! editing, console state and plot histories, scene building with its level of detail, geometry,
//! typed button actions) builds and tests natively; the browser half (`app`: DOM and browser
//! wiring, `render`: wgpu) exists only on `wasm32`.

pub mod camera;
pub mod geometry;
pub mod gesture;
pub mod input;
pub mod math;
pub mod mission;
pub mod scene;
pub mod state;
pub mod synthetic;
pub mod ui_action;

#[cfg(target_arch = "wasm32")]
mod app;
#[cfg(target_arch = "wasm32")]
mod render;
