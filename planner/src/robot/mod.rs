//! Executing plans on a robot through a bridge process: the wire protocol
//! ([`wire`], `ivntr.bridge/1`, documented in `docs/robot.md`), the bridge process itself
//! ([`bridge`]), the limits every command is checked against before it is sent ([`safety`]) and
//! the [`RobotExecutor`] that turns a refined action into skills, sends them and reads back what
//! the robot observed.
//!
//! Every decision stays on this side: planning, checking, replanning, the safety limits and the
//! operator's confirmation. The bridge (Python, `bridge/` in the repository, because the Spot
//! SDK is Python only) performs skills and reports the robot's pose; a fake robot speaks the
//! same protocol, so everything here is tested without a Spot.

pub mod bridge;
pub mod executor;
pub mod safety;
pub mod wire;

pub use bridge::{Bridge, BridgeCommand};
pub use executor::{Confirm, ConfirmMode, RobotExecutor, RobotOptions, Track};
pub use wire::RobotFault;
