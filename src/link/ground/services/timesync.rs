//! TIMESYNC: a request carries `tc1` = 0 and the requester's time in `ts1`; the answer carries
//! this vehicle's time in `tc1` (ns), the request's `ts1` unchanged, and the requester as its
//! target. This vehicle's time is simulated time. A TIMESYNC with `tc1` ≠ 0 is somebody's
//! answer and is not answered.

use crate::link::ground::outbox::Outbox;
use crate::link::ground::Sender;
use crate::link::telemetry::builders::View;
use mavlink::dialects::common::{MavMessage, TIMESYNC_DATA};

/// Nanoseconds per microsecond.
const NS_PER_US: i64 = 1_000;

/// Answers a TIMESYNC request (to the sender); ignores answers.
pub fn handle(v: &View, from: Sender, request: &TIMESYNC_DATA, out: &mut Outbox) {
    if let Some(answer) = answer(v.time_usec(), from.target(), request) {
        out.reply(from.route, MavMessage::TIMESYNC(answer));
    }
}

/// The answer to `request` at simulated time `now_usec`, addressed to `requester`; `None`
/// when `request` is itself an answer.
pub fn answer(now_usec: u64, requester: (u8, u8), request: &TIMESYNC_DATA) -> Option<TIMESYNC_DATA> {
    (request.tc1 == 0).then(|| TIMESYNC_DATA {
        tc1: i64::try_from(now_usec).map_or(i64::MAX, |us| us.saturating_mul(NS_PER_US)),
        ts1: request.ts1,
        target_system: requester.0,
        target_component: requester.1,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_request_is_answered_with_simulated_time_in_ns_and_its_own_ts1() {
        let request = TIMESYNC_DATA { tc1: 0, ts1: 987_654_321, target_system: 0, target_component: 0 };
        let a = answer(2_500_000, (255, 190), &request).unwrap();
        assert_eq!(
            a,
            TIMESYNC_DATA { tc1: 2_500_000_000, ts1: 987_654_321, target_system: 255, target_component: 190 }
        );
    }

    #[test]
    fn an_answer_is_not_answered() {
        let theirs = TIMESYNC_DATA { tc1: 5, ts1: 7, target_system: 1, target_component: 1 };
        assert_eq!(answer(1_000, (255, 190), &theirs), None);
    }
}
