//! Where the STATUSTEXT of a refusal goes: to the client whose request was refused, not to
//! every ground station, and rate-limited per client on wall time: a burst of [`BURST`] texts,
//! then [`TEXTS_PER_SECOND`] (a token bucket), so that a script testing refusals one by one
//! hears every reason and a client flooding bad input floods nobody. The protocol's own
//! refusal (the COMMAND_ACK or PARAM_VALUE) always goes out; only the explanation is thinned.
//! What is held back is counted ([`RefusalTexts::suppressed`]).

use super::outbox::{status_text, Outbox, Route};
use mavlink::dialects::common::MavSeverity;
use std::collections::HashMap;
use std::time::Duration;

/// Refusal texts one client gets per second after its burst.
pub const TEXTS_PER_SECOND: f64 = 10.0;
/// Refusal texts a client may get at once.
pub const BURST: f64 = 30.0;
/// A client silent this long is forgotten (its bucket is full again by then).
const IDLE: Duration = Duration::from_secs(3);
/// Clients remembered before the idle ones are forgotten.
const MAX_CLIENTS: usize = 64;

/// The per-client token buckets.
#[derive(Debug, Default)]
pub struct RefusalTexts {
    /// Per client: when its bucket was last filled, and the tokens in it.
    buckets: HashMap<Route, (Duration, f64)>,
    /// Texts held back since the start.
    pub suppressed: u64,
}

impl RefusalTexts {
    /// Turns the refusals of `out` into STATUSTEXTs for `route` at wall time `now`, within the
    /// client's rate.
    pub fn deliver(&mut self, out: &mut Outbox, route: Route, now: Duration) {
        if out.refusals.is_empty() {
            return;
        }
        if self.buckets.len() >= MAX_CLIENTS && !self.buckets.contains_key(&route) {
            self.buckets.retain(|_, (at, _)| now.saturating_sub(*at) < IDLE);
        }
        let (at, tokens) = self.buckets.entry(route).or_insert((now, BURST));
        *tokens = (*tokens + now.saturating_sub(*at).as_secs_f64() * TEXTS_PER_SECOND).min(BURST);
        *at = now;
        for text in std::mem::take(&mut out.refusals) {
            if *tokens >= 1.0 {
                *tokens -= 1.0;
                out.reply(route, status_text(MavSeverity::MAV_SEVERITY_WARNING, &text));
            } else {
                self.suppressed += 1;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::ground::outbox::{Dest, LinkId};
    use crate::link::io::udp::localhost;
    use mavlink::dialects::common::MavMessage;

    fn route(port: u16) -> Route {
        Route { link: LinkId::Udp(1), peer: localhost(port) }
    }

    fn texts_to(out: &Outbox, r: Route) -> usize {
        out.messages().filter(|(d, m)| *d == Dest::Reply(r) && matches!(m, MavMessage::STATUSTEXT(_))).count()
    }

    #[test]
    fn refusals_go_to_their_client_within_its_rate_and_the_rest_are_counted() {
        let mut limiter = RefusalTexts::default();
        let (a, b) = (route(30_001), route(30_002));
        let mut out = Outbox::default();
        for i in 0..40 {
            out.refusal(&format!("bad {i}"));
        }
        limiter.deliver(&mut out, a, Duration::from_millis(100));
        assert_eq!(texts_to(&out, a), BURST as usize);
        assert_eq!(limiter.suppressed, 10);
        assert!(out.messages().all(|(d, _)| d != Dest::All), "nothing is broadcast");
        assert_eq!(out.log.len(), 40, "every refusal is logged");
        // Another client has its own bucket.
        let mut out = Outbox::default();
        out.refusal("b's");
        limiter.deliver(&mut out, b, Duration::from_millis(200));
        assert_eq!(texts_to(&out, b), 1);
        // The first one's bucket refills at TEXTS_PER_SECOND: 0.5 s later, 5 more.
        let mut out = Outbox::default();
        for _ in 0..8 {
            out.refusal("again");
        }
        limiter.deliver(&mut out, a, Duration::from_millis(600));
        assert_eq!(texts_to(&out, a), 5);
        assert_eq!(limiter.suppressed, 13);
    }
}
