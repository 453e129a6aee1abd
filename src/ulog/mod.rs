//! ULog flight logs (PX4's format): reading them back.

pub mod reader;
