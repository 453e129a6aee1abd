//! The small services every ground station expects an answer from (filled in by the services
//! work): messages the other handlers of the core do not take end here.

use super::outbox::Outbox;
use super::{GroundStation, Sender};
use crate::pilot::Pilot;
use mavlink::dialects::common::MavMessage;

/// Handles a message no other part of the core took.
pub fn handle(_gs: &mut GroundStation, _pilot: &mut Pilot, _from: Sender, _message: &MavMessage, _out: &mut Outbox) {}
