//! The training TOML's `[env]` table: every 3D option reaches the environment and is recorded
//! in the run; unknown keys and values out of range are named.

use clap::Parser;
use std::path::Path;

fn train(args: &[&str]) -> anyhow::Result<String> {
    let cli = cli::Cli::try_parse_from(["cli", "train"].iter().chain(args.iter()).copied())?;
    let mut out = Vec::new();
    cli::run(cli, &mut out)?;
    Ok(String::from_utf8(out)?)
}

fn p(path: &Path) -> &str {
    path.to_str().unwrap()
}

#[test]
fn every_3d_option_is_set_from_the_env_table_and_recorded_in_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("3d.toml");
    std::fs::write(
        &config,
        r#"
n_envs = 1
n_steps = 4
batch_size = 4
n_epochs = 1

[env]
name = "footstep3d"
max_steps = 3

[env.footstep3d]
terminate_on_ball_contact = true

[env.footstep3d.physics]
dt = 0.004
solver_iterations = 3
pgs_iterations = 5
ground_friction = 0.7
extra_mass_kg = 1.38
servo_gain_scale = 1.1

[env.footstep3d.randomisation]
friction = [0.4, 0.6]
extra_mass_kg = [0.0, 0.5]
servo_gain_scale = [0.9, 1.1]
pushes = { probability = 0.5, impulse_ns = [0.5, 1.0] }
"#,
    )
    .unwrap();
    let run = dir.path().join("run");
    let args = ["--config", p(&config), "--steps", "4", "--eval-freq", "0"];
    train(
        &[
            &args[..],
            &["--eval-episodes", "1", "--quiet", "--out", p(&run)],
        ]
        .concat(),
    )
    .unwrap();

    // The recorded configuration has every option, and reads back as the same environment.
    let recorded = std::fs::read_to_string(run.join("config.toml")).unwrap();
    let table: toml::Table = toml::from_str(&recorded).unwrap();
    let env: env::EnvConfig = table["env"].clone().try_into().unwrap();
    let options = env.footstep3d.unwrap();
    assert_eq!((env.name, env.max_steps), (env::EnvName::Footstep3d, 3));
    assert!(options.terminate_on_ball_contact);
    let physics = options.physics;
    assert_eq!(
        (
            physics.dt,
            physics.solver_iterations,
            physics.pgs_iterations
        ),
        (0.004, 3, 5)
    );
    assert_eq!(
        (
            physics.ground_friction,
            physics.extra_mass_kg,
            physics.servo_gain_scale
        ),
        (0.7, 1.38, 1.1)
    );
    let r = options.randomisation;
    assert_eq!(r.friction, Some([0.4, 0.6]));
    assert_eq!(r.extra_mass_kg, Some([0.0, 0.5]));
    assert_eq!(r.servo_gain_scale, Some([0.9, 1.1]));
    assert_eq!(r.pushes.map(|p| p.probability), Some(0.5));
    // The policies and the checkpoint carry the same environment, so resume rebuilds it.
    let meta = ppo::saved::load_meta(&run.join("final")).unwrap();
    assert_eq!(meta.env, env);
    let (_, saved) = ppo::checkpoint::saved_run(&run.join("checkpoint")).unwrap();
    assert_eq!(saved, env);
    // The recorded file is a valid --config of its own.
    let again = dir.path().join("again");
    train(&[
        "--config",
        p(&run.join("config.toml")),
        "--steps",
        "4",
        "--eval-freq",
        "0",
        "--eval-episodes",
        "1",
        "--quiet",
        "--out",
        p(&again),
    ])
    .unwrap();
}

#[test]
fn an_unknown_or_out_of_range_env_key_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        ("[env]\nname = \"footstep3d\"\nfricton = 0.5\n", "fricton"),
        (
            "[env]\nname = \"footstep2d\"\n[env.footstep2d]\nfoot_colision = true\n",
            "foot_colision",
        ),
        (
            "[env]\nname = \"footstep3d\"\n[env.footstep3d.physics]\ndt = 0.5\n",
            "env.footstep3d.physics.dt = 0.5",
        ),
        (
            "[env]\nname = \"footstep3d\"\n[env.footstep3d.physics]\nsolver_iterations = 0\n",
            "solver_iterations = 0",
        ),
        (
            "[env]\nname = \"footstep3d\"\n[env.footstep3d.randomisation]\nservo_gain_scale = [2.0, 1.0]\n",
            "randomisation.servo_gain_scale",
        ),
        (
            "[env]\nname = \"footstep3d\"\n[env.footstep3d.randomisation]\npushes = { probability = 2.0, impulse_ns = [1.0, 2.0] }\n",
            "pushes.probability = 2",
        ),
        (
            "[env]\nname = \"footstep2d\"\n[env.footstep3d]\nterminate_on_ball_contact = true\n",
            "env.footstep3d",
        ),
        ("[env]\nname = \"walker\"\n", "walker"),
    ];
    for (k, (text, named)) in cases.iter().enumerate() {
        let config = dir.path().join(format!("bad{k}.toml"));
        std::fs::write(&config, text).unwrap();
        let out = dir.path().join(format!("run{k}"));
        let err = train(&["--config", p(&config), "--steps", "4", "--out", p(&out)]).unwrap_err();
        let message = cli::error_message(&err);
        assert!(message.contains(named), "{text}: {message}");
        assert!(message.contains(p(&config)), "the file is named: {message}");
        assert!(!out.exists(), "nothing is written for a bad configuration");
    }
}
