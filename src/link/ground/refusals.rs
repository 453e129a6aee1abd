//! Where the STATUSTEXT of a refusal goes: to the client whose request was refused, not to
//! every ground station, and at most [`TEXTS_PER_SECOND`] per client per second of wall time,
//! so that a client flooding bad input floods nobody (the protocol's own refusal, the
//! COMMAND_ACK or PARAM_VALUE, always goes out; only the explanation is thinned). What is
//! held back is counted ([`RefusalTexts::suppressed`]).

use super::outbox::{status_text, Outbox, Route};
use mavlink::dialects::common::MavSeverity;
use std::collections::HashMap;
use std::time::Duration;

/// Most refusal texts one client gets per second.
pub const TEXTS_PER_SECOND: u32 = 5;
/// The rate window.
const WINDOW: Duration = Duration::from_secs(1);
/// Clients remembered before the idle ones are forgotten.
const MAX_CLIENTS: usize = 64;

/// The per-client rate windows.
#[derive(Debug, Default)]
pub struct RefusalTexts {
    /// Per client: the start of its current window and the texts sent in it.
    windows: HashMap<Route, (Duration, u32)>,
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
        if self.windows.len() >= MAX_CLIENTS && !self.windows.contains_key(&route) {
            self.windows.retain(|_, (start, _)| now.saturating_sub(*start) < WINDOW);
        }
        let (start, sent) = self.windows.entry(route).or_insert((now, 0));
        if now.saturating_sub(*start) >= WINDOW {
            *start = now;
            *sent = 0;
        }
        for text in std::mem::take(&mut out.refusals) {
            if *sent < TEXTS_PER_SECOND {
                *sent += 1;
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
        for i in 0..8 {
            out.refusal(&format!("bad {i}"));
        }
        limiter.deliver(&mut out, a, Duration::from_millis(100));
        assert_eq!(texts_to(&out, a), TEXTS_PER_SECOND as usize);
        assert_eq!(limiter.suppressed, 3);
        assert!(out.messages().all(|(d, _)| d != Dest::All), "nothing is broadcast");
        assert_eq!(out.log.len(), 8, "every refusal is logged");
        // Another client has its own budget; the first gets a new one a second later.
        let mut out = Outbox::default();
        out.refusal("b's");
        limiter.deliver(&mut out, b, Duration::from_millis(200));
        assert_eq!(texts_to(&out, b), 1);
        let mut out = Outbox::default();
        out.refusal("again");
        limiter.deliver(&mut out, a, Duration::from_millis(900));
        assert_eq!(texts_to(&out, a), 0);
        let mut out = Outbox::default();
        out.refusal("again");
        limiter.deliver(&mut out, a, Duration::from_millis(1_100));
        assert_eq!(texts_to(&out, a), 1);
        assert_eq!(limiter.suppressed, 4);
    }
}
