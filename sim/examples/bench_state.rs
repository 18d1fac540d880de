//! Where the hover-bench drones are after the warm-up and timed part: how many fly, how many
//! lie on the floor, with which firmware states.

fn main() {
    let n = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(1000);
    let Some(mut world) = swarmdeck_sim::bench::hover_world(n, 1) else {
        return;
    };
    for _ in 0..8 {
        world.run_for(0.5);
        let mut on_floor = 0;
        let mut states = std::collections::BTreeMap::new();
        for i in 0..n {
            if let (Some(gt), Some(fw)) = (world.ground_truth(i), world.firmware(i)) {
                on_floor += usize::from(gt.floor_contact);
                *states.entry(fw.telemetry().state.name()).or_insert(0) += 1;
            }
        }
        println!(
            "t={:.1} on_floor={on_floor} states={states:?}",
            world.time_s()
        );
    }
}
