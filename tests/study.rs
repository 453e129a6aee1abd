//! `autopilot repro` end to end, on a small study: scenario 1, ECAA, the new scheme and the ASMC,
//! every initial condition, both modes, dt = 1e-4 s. The report and `summary.json` carry a
//! verdict for every claim the runs can judge, and leave out the claims about runs not made.

use autopilot::experiment::study::{run_study, StudyOptions};
use autopilot::experiment::Variant;
use std::path::PathBuf;

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    if dir.exists() {
        std::fs::remove_dir_all(&dir).expect("removing an old scratch directory");
    }
    dir
}

#[test]
fn a_small_study_judges_each_claim_with_a_verdict() {
    let out = scratch("study-claims");
    let opts = StudyOptions {
        out: out.clone(),
        dt: 1e-4,
        scenarios: vec![1],
        variants: vec![Variant::Ecaa, Variant::New, Variant::Asmc],
        plots: false,
        csv: false,
        ..StudyOptions::default()
    };
    let study = run_study(&opts).expect("the study runs");
    assert!(study.report.contains("### Claims of the paper"));
    assert!(study.report.contains("465.18"), "the report notes the paper's inconsistent totals");

    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).expect("summary.json")).expect("json");
    let claims = summary["claims"].as_array().expect("claims");
    let by = |mode: &str, starts: &str| -> Vec<&serde_json::Value> {
        claims.iter().filter(|c| c["mode"] == mode && c["claim"].as_str().expect("text").starts_with(starts)).collect()
    };
    for c in claims {
        let verdict = c["verdict"].as_str().expect("a verdict");
        assert!(["reproduced", "direction_only", "not_reproduced"].contains(&verdict), "{c}");
        assert_eq!(c["reproduced"].as_bool(), Some(verdict == "reproduced"), "{c}");
    }
    // Only scenario 1 ran: no claim about scenario 2 is made (rather than failed).
    assert!(by("continuous", "scenario 2").is_empty());
    // Per mode: the average, p and q fitness (ψd ≡ 0), the effort ratio, the two ASMC claims,
    // the trajectory and the estimates.
    assert_eq!(claims.iter().filter(|c| c["mode"] == "continuous").count(), 8);
    assert_eq!(by("continuous", "scenario 1, p alone").len(), 1);

    // The trajectory claim reports a position error, and it is small on the reference start.
    let track = by("continuous", "both schemes keep the vehicle on the trajectory");
    assert_eq!(track.len(), 1);
    assert_eq!(track[0]["verdict"], "reproduced", "{}", track[0]);
    assert!(track[0]["ours"].as_str().expect("text").contains("mm max"));

    // The effort ratio New / ECAA is compared by magnitude with the paper's 0.449 / 0.421: ours
    // is about 0.57, within the factor 1.5.
    let effort = by("continuous", "scenario 1: the new scheme needs much less torque effort");
    assert_eq!(effort[0]["verdict"], "reproduced", "{}", effort[0]);
    // ASMC / ECAA: the paper's 68 is far from the stand-in's ratio of about 1.
    let asmc = by("continuous", "scenario 1: ASMC needs far more torque effort");
    assert_ne!(asmc[0]["verdict"], "reproduced", "{}", asmc[0]);
}
