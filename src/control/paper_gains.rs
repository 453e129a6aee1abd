//! The paper's gain sets (45), (46), (48), (49), mapped to the schemes as the paper's sentences say.
//!
//! The paper prints Λ in (45)/(48), which its sentences tie to ECAA, and Γ in (46)/(49), tied to
//! the new scheme, while ECAA's law (27) uses Γ and the new scheme's (35) uses Λ. We follow the
//! sentences (the symbols are swapped): the text says the gains of ECAA are higher than those of
//! the new scheme, which with identical K1, K2 can only mean the adaptation gains, and the new
//! scheme diverges at once with Λ = (100, 10, 100) because ρ3 adds Λ3 ν S (|S| ~ 10³) straight
//! to the inertia estimate. `SymbolLiteral` keeps the other reading for traceability.

use super::config::ControlConfig;
use super::position::PositionGains;
use super::V3;

/// Scenario 1 (Tables 2-3) or scenario 2 (w2 × 1.5, Tables 4-5).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum GainSet {
    #[default]
    Scenario1,
    Scenario2,
}

/// How the printed symbols map to the two schemes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum GainAssignment {
    /// (45)/(48) are ECAA's Γ, (46)/(49) the new scheme's Λ (default).
    #[default]
    SentenceAttribution,
    /// (45)/(48) are the new scheme's Λ, (46)/(49) ECAA's Γ, as the symbols read.
    SymbolLiteral,
}

/// The printed values of one scenario.
struct Printed {
    kp_kd: f64,
    k1: V3,
    k2: V3,
    /// The set printed with Λ symbols: (45) or (48).
    lambda_printed: V3,
    /// The set printed with Γ symbols: (46) or (49).
    gamma_printed: V3,
}

fn printed(set: GainSet) -> Printed {
    match set {
        GainSet::Scenario1 => Printed {
            kp_kd: 10.0,
            k1: V3::new(900.0, 1200.0, 1500.0),
            k2: V3::new(0.1333, 0.4, 0.02) * 1e-3,
            lambda_printed: V3::new(100.0, 10.0, 100.0),
            gamma_printed: V3::new(5.0, 0.1, 1e-3),
        },
        GainSet::Scenario2 => Printed {
            kp_kd: 7.0,
            k1: V3::new(675.0, 900.0, 1125.0),
            k2: V3::new(0.4, 1.2, 0.1) * 1e-3,
            lambda_printed: V3::new(70.0, 6.0, 80.0),
            gamma_printed: V3::new(3.0, 0.08, 8e-4),
        },
    }
}

/// The paper's configuration for one scenario: PD gains, K1, K2 and both schemes' adaptation
/// gains (each adaptation gain is the same on all three axes: Γ_k = value · I3).
pub fn paper_config(set: GainSet, assignment: GainAssignment) -> ControlConfig {
    let p = printed(set);
    let (ecaa_gains, new_gains) = match assignment {
        GainAssignment::SentenceAttribution => (p.lambda_printed, p.gamma_printed),
        GainAssignment::SymbolLiteral => (p.gamma_printed, p.lambda_printed),
    };
    let mut c = ControlConfig {
        position: PositionGains { kp: V3::repeat(p.kp_kd), kd: V3::repeat(p.kp_kd) },
        ..Default::default()
    };
    c.ecaa.k1 = p.k1;
    c.ecaa.k2 = p.k2;
    c.ecaa.gamma1 = V3::repeat(ecaa_gains[0]);
    c.ecaa.gamma2 = V3::repeat(ecaa_gains[1]);
    c.ecaa.gamma3 = V3::repeat(ecaa_gains[2]);
    c.new_scheme.k1 = p.k1;
    c.new_scheme.k2 = p.k2;
    c.new_scheme.lambda1 = V3::repeat(new_gains[0]);
    c.new_scheme.lambda2 = V3::repeat(new_gains[1]);
    c.new_scheme.lambda3 = V3::repeat(new_gains[2]);
    // The baselines get the same linear bandwidth as the adaptive laws in each scenario (the
    // ASMC's c is K1 also in scenario 2, 675/900/1125, by choice; the report says so).
    c.asmc.c = p.k1;
    c.pid.kp = p.k1;
    c.pid.ki = p.k1 * 20.0;
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_scenario_one_under_the_sentence_attribution() {
        let c = paper_config(GainSet::Scenario1, GainAssignment::SentenceAttribution);
        assert_eq!(c, ControlConfig::default());
        let s2 = paper_config(GainSet::Scenario2, GainAssignment::SymbolLiteral);
        assert_eq!(s2.ecaa.gamma3, V3::repeat(8e-4));
        assert_eq!(s2.new_scheme.lambda1, V3::repeat(70.0));
        assert_eq!(s2.position.kp, V3::repeat(7.0));
    }
}
