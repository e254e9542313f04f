//! The workspace's patched rapier3d (`vendor/rapier3d/PATCH.md`) is only faster: footstep3d
//! stepped through it gives, bit for bit, the observations, rewards and outcomes that the
//! published rapier3d 0.36.1 gave (`data/footstep3d-trace.txt`, recorded with it).
//!
//! Re-record (only on purpose, e.g. for a rapier release that changes the physics) with
//! `RECORD_FOOTSTEP3D_TRACE=1 cargo test -p env --test rapier_patch`.

use env::{Env, EnvConfig, speed};

const TRACE_FILE: &str = "tests/data/footstep3d-trace.txt";

/// One line per step of footstep3d (8 ms steps of two 4 ms substeps, 4 PGS iterations) under `speed::action`'s fixed actions from seed 7 (reset
/// after each episode): the step, its transition and the observation, every float printed so
/// that it reads back to the same bits.
fn trace(steps: usize) -> Vec<String> {
    // The physics settings the trace was recorded with, whatever the defaults are.
    let config: EnvConfig = toml::from_str(
        "name = \"footstep3d\"\n[footstep3d.physics]\ndt = 0.008\nsolver_iterations = 2\npgs_iterations = 4",
    )
    .unwrap();
    let mut env = config.build().unwrap();
    let mut obs = vec![0.0; env.spec().observation.dim()];
    env.reset(Some(7), &mut obs).unwrap();
    (0..steps)
        .map(|k| {
            let out = env.step(&speed::action(k, 0), &mut obs).unwrap();
            let line = format!("{k} {out:?} {obs:?}");
            if out.done() {
                env.reset(None, &mut obs).unwrap();
            }
            line
        })
        .collect()
}

#[test]
fn patched_rapier_steps_footstep3d_bit_identically_to_the_published_crate() {
    let recorded = std::fs::read_to_string(TRACE_FILE).unwrap();
    let recorded: Vec<&str> = recorded.lines().collect();
    let got = trace(recorded.len());
    if std::env::var_os("RECORD_FOOTSTEP3D_TRACE").is_some() {
        std::fs::write(TRACE_FILE, got.join("\n") + "\n").unwrap();
        return;
    }
    assert!(
        recorded.len() >= 100,
        "the trace has {} steps",
        recorded.len()
    );
    assert!(
        recorded
            .iter()
            .filter(|l| l.contains("outcome: Some"))
            .count()
            >= 10,
        "the trace should cover episode ends and resets"
    );
    for (k, (want, got)) in recorded.iter().zip(&got).enumerate() {
        assert_eq!(
            got, want,
            "footstep3d differs from rapier 0.36.1 at step {k}"
        );
    }
}
