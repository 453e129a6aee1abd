//! The closed rate loop's joint state for RK4: the plant's body rates ν2 and a rate law's state.

use autopilot::control::rate::RateState;
use autopilot::control::V3;
use plant::integrator::OdeState;

#[derive(Clone, Copy)]
pub struct Loop {
    pub nu: V3,
    pub law: RateState,
}

impl OdeState for Loop {
    fn axpy(&self, h: f64, d: &Self) -> Self {
        Loop { nu: self.nu + d.nu * h, law: self.law.axpy(h, &d.law) }
    }
}
