//! Bilevel planning. The planner issue fills this crate.
