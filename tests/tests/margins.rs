//! Prints the scores behind the scenario thresholds (run with `--nocapture` to read them).

use swarmdeck_sim::scenario::{Controller, ScenarioName};
use swarmdeck_tests::{describe, run_seeds};

#[test]
#[ignore = "prints figures for BENCHMARKS.md; run explicitly"]
fn print_margins() {
    let seeds: Vec<u64> = (1..=10).collect();
    for name in ScenarioName::ALL {
        for c in [Controller::Paper, Controller::Full] {
            println!(
                "== {} {}\n{}",
                name.name(),
                c.name(),
                describe(&run_seeds(name, c, &seeds, 4))
            );
        }
    }
}
