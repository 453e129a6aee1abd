//! The partial derivatives that the new scheme's update law (34) multiplies by κ, written out
//! per ∂ρ3/∂ν2 variant from the formulas of (34)-(35), independently of the law's code.

#![allow(dead_code)]

use autopilot::control::rate::new_scheme::Rho;
use autopilot::control::rate::{Drho3, NewScheme};
use autopilot::control::V3;
use nalgebra::Matrix3;

/// (D1, D3): the ∂ρ1/∂ν2 and ∂ρ3/∂ν2 of (34) for `law.drho3`, at ν with ρ, S and f in `r`;
/// `j1`, `j3` are the full Jacobians (the `Full` variant uses them).
pub fn designed_partials(
    law: &NewScheme,
    nu: &V3,
    r: &Rho,
    j1: &Matrix3<f64>,
    j3: &Matrix3<f64>,
) -> (Matrix3<f64>, Matrix3<f64>) {
    // Own-axis ∂ρ1_i/∂ν_i = −Λ1_i f_i (f_i does not depend on ν_i).
    let own1 = Matrix3::from_diagonal(&-law.lambda1.component_mul(&r.f));
    match law.drho3 {
        // −Λ3 S with S frozen.
        Drho3::Paper => (own1, Matrix3::from_diagonal(&-law.lambda3.component_mul(&r.s))),
        // −Λ3 [S + ν (K1 + Λ1 f² + Λ2)].
        Drho3::ExactOwnAxis => {
            let ds = law.k1 + law.lambda1.component_mul(&r.f.component_mul(&r.f)) + law.lambda2;
            (own1, Matrix3::from_diagonal(&-law.lambda3.component_mul(&(r.s + nu.component_mul(&ds)))))
        }
        Drho3::Full => (*j1, *j3),
    }
}

/// Central finite-difference Jacobian of `g` in ν (3×3, column j = ∂g/∂ν_j).
pub fn fd_jacobian(g: impl Fn(&V3) -> V3, nu: &V3, h: f64) -> Matrix3<f64> {
    let mut j = Matrix3::zeros();
    for c in 0..3 {
        let (mut a, mut b) = (*nu, *nu);
        a[c] -= h;
        b[c] += h;
        j.set_column(c, &((g(&b) - g(&a)) / (2.0 * h)));
    }
    j
}
