//! footstep-rl: reinforcement learning of footstep plans for the Wolfgang-OP humanoid.
//!
//! This root package holds no code of its own; it owns the end-to-end tests in `tests/`
//! that exercise the workspace crates (`crates/*`) together, the way a user runs them.
