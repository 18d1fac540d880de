//! World stepping throughput: N = 1, 100, 1000 hovering drones, one thread and all cores,
//! reported as drone physics steps per second (`Throughput::Elements`).

#![allow(
    missing_docs,
    reason = "criterion_group! generates an undocumented function"
)]
use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use swarmdeck_sim::bench::hover_world;

/// Physics steps per measured iteration (one firmware tick at 1 kHz is 2 steps; 20 = 10 ticks).
const STEPS: u64 = 20;

fn world_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("world_step");
    group.sample_size(20);
    for &n in &[1usize, 100, 1000] {
        for &threads in &[1usize, 0] {
            let Some(mut world) = hover_world(n, threads) else {
                continue;
            };
            world.run_for(1.0);
            let label = if threads == 1 {
                "1thread".to_string()
            } else {
                format!("{}threads", world.threads())
            };
            group.throughput(Throughput::Elements(STEPS * n as u64));
            group.bench_with_input(BenchmarkId::new(label, n), &n, |b, _| {
                b.iter(|| world.run_steps(STEPS))
            });
        }
    }
    group.finish();
}

criterion_group!(benches, world_step);
criterion_main!(benches);
