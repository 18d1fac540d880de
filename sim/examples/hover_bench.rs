//! Prints the hover benchmark as JSON lines: `cargo run --release -p swarmdeck-sim --example
//! hover_bench -- [n_drones] [threads] [secs]`.

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(1000);
    let threads = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1);
    let secs = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(3.0);
    let r = swarmdeck_sim::bench::run_hover_bench(n, threads, secs);
    println!("{}", serde_json::to_string(&r).unwrap_or_default());
}
