//! Identifies a simulated Panda and tracks on the identified model (set-up:
//! `common/identification.rs`; docs/identification.md, "Closing the loop").
//!
//! ```sh
//! cargo run --release -p elgen-robots --example identify_panda            # table
//! cargo run --release -p elgen-robots --example identify_panda -- DIR     # + the log and
//!                                                                          #   the output in DIR
//! cargo run --release -p elgen-robots --example identify_panda -- --write # renew
//!                                     # identification/panda7_identified.toml
//! ```
//!
//! 1. The simulated robot (`Panda7True`, parameters hidden in its generated code) runs
//!    the exciting trajectory and logs joint states and noisy torques.
//! 2. The identification `elgen identify … --consistent` runs on the log; its output is
//!    the committed `identification/panda7_identified.toml` (the example says whether it
//!    reproduces it, `--write` renews it), from which `build.rs` generates
//!    `Panda7Identified`.
//! 3. NFTSM drives the true robot along a reference it was not identified on, on the
//!    URDF's model, the identified one and the true one: the model's torque error and the
//!    tracking error of each.

#[path = "common/identification.rs"]
mod identification;

use std::path::PathBuf;

use identification::{
    identify, model_error, robot_log, track, tracking_error, Which, LOG_DURATION, LOG_RATE, NOISE,
};

fn main() {
    let arg = std::env::args().nth(1);
    let write = arg.as_deref() == Some("--write");
    let dir = arg.filter(|a| a != "--write").map(PathBuf::from);
    let log = robot_log();
    let log_file = PathBuf::from("panda7_log.csv");
    let toml = identify(&log_file, &log);
    let committed = elgen_robots::path("identification/panda7_identified.toml");
    if let Some(dir) = &dir {
        std::fs::create_dir_all(dir).expect("create the output directory");
        std::fs::write(dir.join("panda7_log.csv"), &log).expect("write the log");
        std::fs::write(dir.join("panda7_identified.toml"), &toml).expect("write the result");
        println!(
            "wrote {0}/panda7_log.csv and {0}/panda7_identified.toml",
            dir.display()
        );
    }
    if write {
        std::fs::write(&committed, &toml).expect("write the identified parameters");
        println!(
            "wrote {}; rebuild to regenerate Panda7Identified",
            committed.display()
        );
    } else {
        let old = std::fs::read_to_string(&committed).expect("read the committed parameters");
        println!(
            "{}: {}",
            committed.display(),
            if old == toml {
                "reproduced byte for byte"
            } else {
                "not reproduced byte for byte (tests/identification.rs checks the dynamics agree within the fit's tolerance; --write renews it)"
            }
        );
    }
    println!(
        "log: {} samples ({LOG_DURATION} s at {LOG_RATE} Hz), torque noise σ = {NOISE:?} N m",
        (LOG_DURATION * LOG_RATE) as usize
    );
    for line in toml.lines().filter(|l| {
        l.starts_with("condition_number")
            || l.starts_with("residual_rms")
            || l.starts_with("consistent_rss")
            || l.starts_with("least_squares_rss")
    }) {
        println!("  {line}");
    }
    println!();
    println!("| controller's model | model torque error, RMS [N m] | tracking error, RMS [rad] | max [rad] |");
    println!("|---|---:|---:|---:|");
    for which in Which::ALL {
        let (rms, max) = tracking_error(&track(which));
        println!(
            "| {} | {:.3e} | {rms:.3e} | {max:.3e} |",
            which.label(),
            model_error(which)
        );
    }
}
