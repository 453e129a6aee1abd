//! A plant with a reply window: it waits 10 ms for each answer, then integrates the step with
//! the motors off (`missed`) and counts an answer that comes after that as `late`. The
//! autopilot answers a step in well under a millisecond, so a hover at speed 1 misses almost
//! nothing. This test has a binary of its own, so no other simulation shares the two cores
//! with it. Instance 118.

mod common;

use common::*;
use std::time::Duration;

/// The flight: 12 s at speed 1, 1 kHz lockstep.
const STEPS: u64 = 12_000;
/// Missed answers allowed: 0.2 % of the steps, room for one scheduler stall of the machine of
/// about 240 ms. An autopilot that is slow to answer misses every step.
const MISSED_ALLOWED: u64 = STEPS / 500;

#[test]
fn a_plant_with_a_10_ms_reply_window_hovers_without_missing_answers() {
    let dir = scratch("reply-window");
    let log = dir.join("truth.csv");
    let truth = ground_truth_params(&dir);
    let (_, err) = run_sim_in(
        &dir,
        Duration::from_secs(60),
        &[
            "--params",
            &truth,
            "--instance",
            "118",
            "--takeoff",
            "2",
            "--speed",
            "1",
            "--max-time",
            "12",
            "--sitl-arg=--reply-window-ms=10",
            "--plant-log",
            log.to_str().unwrap(),
        ],
    );
    let (steps, missed, late) = (counter(&err, "steps="), counter(&err, "missed="), counter(&err, "late="));
    println!("reply window 10 ms at speed 1: {steps} steps, missed {missed}, late {late}");
    assert_eq!(steps, STEPS, "{err}");
    assert!(missed <= MISSED_ALLOWED, "{err}");
    // Every missed step was answered, only too late: none was lost.
    assert_eq!(late, missed, "{err}");
    assert!(counter(&err, "late steps ") <= missed, "{err}");
    let rows = read_csv(&log);
    let worst = worst_hover_error(&rows, 9.0, 2.0);
    assert!(worst < 0.05, "hover error {worst} m");
}
