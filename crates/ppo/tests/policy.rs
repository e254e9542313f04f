//! A `Policy` saved and loaded acts as before; a description that is not its own is refused.

use env::{EnvConfig, EnvName, Footstep2d, Footstep2dConfig};
use ppo::saved::Policy;
use ppo::{PpoConfig, Trainer};

/// A PPO configuration small enough for a test: one iteration of 64 steps per environment.
fn tiny() -> PpoConfig {
    PpoConfig {
        n_envs: 1,
        n_steps: 64,
        batch_size: 64,
        n_epochs: 1,
        ..Default::default()
    }
}

#[test]
fn a_saved_policy_loads_to_the_same_actions_and_refuses_a_foreign_description() {
    let config = PpoConfig {
        n_envs: 2,
        normalize: true,
        ..tiny()
    };
    let envs = || {
        (0..2)
            .map(|_| Footstep2d::new(Footstep2dConfig::new(false, false)))
            .collect::<Vec<_>>()
    };
    let mut trainer = Trainer::new(config.clone(), envs(), 5).unwrap();
    trainer.iterate().unwrap();
    let env = EnvConfig::new(EnvName::Footstep2d, false, false);
    let dir = tempfile::tempdir().unwrap();
    let policy = trainer.policy();
    policy.save(dir.path(), &trainer.policy_meta(&env)).unwrap();

    let (loaded, meta) = Policy::load(dir.path(), &config.backend.device()).unwrap();
    assert_eq!(meta.timesteps, 128);
    assert_eq!(loaded.normalizer(), trainer.normalizer());
    let obs: Vec<f32> = (0..17 * 3).map(|i| (i % 7) as f32 * 0.3 - 1.0).collect();
    assert_eq!(loaded.actions(&obs), policy.actions(&obs));

    // The description of a trainer whose normaliser has other statistics does not fit.
    let other = Trainer::new(config, envs(), 6).unwrap();
    let err = policy
        .save(&dir.path().join("other"), &other.policy_meta(&env))
        .unwrap_err();
    assert!(err.to_string().contains("not the policy's"), "{err}");
}

/// A footstep2d policy started in footstep3d with the IMU observed (`--init-from`) acts as it
/// did, whatever the IMU's values are; an observation that is not its own extended, or a
/// normalised policy, is refused with what does not fit.
#[test]
fn a_policy_takes_an_observation_extended_at_its_end_and_acts_as_before() {
    let config = tiny();
    let envs = |n| {
        (0..n)
            .map(|_| Footstep2d::new(Footstep2dConfig::new(false, false)))
            .collect::<Vec<_>>()
    };
    let mut trainer = Trainer::new(config.clone(), envs(1), 5).unwrap();
    trainer.iterate().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let policy = trainer.policy();
    let plain = EnvConfig::new(EnvName::Footstep2d, false, false);
    policy
        .save(dir.path(), &trainer.policy_meta(&plain))
        .unwrap();

    let mut imu = EnvConfig::new(EnvName::Footstep3d, false, false);
    imu.footstep3d.as_mut().unwrap().imu.observe = true;
    let labels = imu.observation_labels();
    let (started, appended) = Trainer::starting_from(
        config.clone(),
        imu.build_many(1).unwrap(),
        5,
        dir.path(),
        &labels,
    )
    .unwrap();
    let widened = started.policy();
    let (had, has) = (policy.spec().obs_dim, widened.spec().obs_dim);
    assert_eq!(has, labels.len());
    assert!(has > had);
    assert_eq!(appended, has - had);
    let obs: Vec<f32> = (0..had * 3).map(|i| (i % 7) as f32 * 0.3 - 1.0).collect();
    let extended: Vec<f32> = obs
        .chunks(had)
        .flat_map(|row| {
            let imu = (0..has - had).map(|j| (j as f32 * 1.7).sin() * 3.0);
            row.iter().copied().chain(imu).collect::<Vec<_>>()
        })
        .collect();
    assert_eq!(widened.actions(&extended), policy.actions(&obs));
    // Saved, it loads as a footstep policy whose recorded environment gives its observation.
    let saved = tempfile::tempdir().unwrap();
    widened
        .save(saved.path(), &started.policy_meta(&imu))
        .unwrap();
    let (loaded, meta) = Policy::load_footstep(saved.path()).unwrap();
    assert!(meta.env.observes_imu());
    assert_eq!(loaded.actions(&extended), widened.actions(&extended));
    // The evaluation suite runs it with the IMU on, and only in footstep3d.
    let approach = ppo::saved::policy_approach(saved.path(), &[]).unwrap();
    assert!(approach.imu);
    assert_eq!(approach.envs, [EnvName::Footstep3d]);
    let err = ppo::saved::policy_approach(saved.path(), &[EnvName::Footstep2d])
        .err()
        .expect("refused");
    assert!(err.to_string().contains("only footstep3d"), "{err}");

    // A run started so says so: the obstacle task's 53 values begin with the 17 of the task
    // without obstacles.
    let out = tempfile::tempdir().unwrap();
    let run = out.path().join("run");
    let obstacles = ppo::setup::start(&ppo::setup::NewRun {
        env: ppo::defaults::EnvChoice {
            name: Some(EnvName::Footstep2d),
            obstacles: true,
            noise: false,
        },
        config_file: None,
        steps: None,
        envs: Some(2),
        seed: 5,
        out: Some(&run),
        init_from: Some(dir.path()),
    })
    .unwrap();
    let note = obstacles.note().expect("a note");
    assert!(
        note.contains("the first 17: the other 36 start with zero weights"),
        "{note}"
    );

    // Values of the same number that do not begin with the policy's own.
    let mut shuffled = labels.clone();
    shuffled.rotate_left(1);
    let err = Trainer::starting_from(
        config.clone(),
        imu.build_many(1).unwrap(),
        5,
        dir.path(),
        &shuffled,
    )
    .err()
    .expect("refused");
    assert!(err.to_string().contains("do not begin with"), "{err}");

    // A normalised policy cannot take more observations.
    let normalised = PpoConfig {
        normalize: true,
        ..config.clone()
    };
    let trainer = Trainer::new(normalised, envs(1), 5).unwrap();
    let dir = tempfile::tempdir().unwrap();
    trainer
        .policy()
        .save(dir.path(), &trainer.policy_meta(&plain))
        .unwrap();
    let err = Trainer::starting_from(config, imu.build_many(1).unwrap(), 5, dir.path(), &labels)
        .err()
        .expect("refused");
    assert!(err.to_string().contains("normalises"), "{err}");
}

/// The average of policies is their parameter-wise mean, layer by layer; policies of other
/// shapes or normalisers are not averaged.
#[test]
fn averaged_policies_hold_the_mean_of_their_parameters() {
    let config = |net_arch: Vec<usize>| PpoConfig { net_arch, ..tiny() };
    let policy = |seed, net_arch| {
        let envs = vec![Footstep2d::new(Footstep2dConfig::new(false, false))];
        Trainer::new(config(net_arch), envs, seed).unwrap().policy()
    };
    let members: Vec<Policy> = (1..=3).map(|seed| policy(seed, vec![8, 8])).collect();
    let mean = Policy::averaged(&members).unwrap();
    let layers: Vec<_> = members
        .iter()
        .map(|p| p.model().actor().dense_layers())
        .collect();
    let averaged = mean.model().actor().dense_layers();
    assert_eq!(averaged.len(), 3);
    for (k, layer) in averaged.iter().enumerate() {
        for (i, value) in layer.weight.iter().chain(&layer.bias).enumerate() {
            let of = |m: usize| {
                let l = &layers[m][k];
                *l.weight.iter().chain(&l.bias).nth(i).unwrap()
            };
            let expected = (of(0) + of(1) + of(2)) / 3.0;
            assert!((value - expected).abs() < 1e-6, "layer {k}, value {i}");
        }
    }
    // Fresh policies of different seeds differ, so the mean is none of them.
    let obs: Vec<f32> = (0..17).map(|i| (i % 5) as f32 * 0.4 - 1.0).collect();
    assert!(
        members
            .iter()
            .all(|m| m.actions(&obs) != mean.actions(&obs))
    );
    // One policy is its own mean.
    let alone = Policy::averaged(&members[..1]).unwrap();
    assert_eq!(alone.actions(&obs), members[0].actions(&obs));
    assert!(Policy::averaged(&[members[0].clone(), policy(4, vec![16, 16])]).is_none());
    assert!(Policy::averaged(&[]).is_none());
}

/// `write_mean` averages policies of one environment whatever their training-only options,
/// and refuses to mix a footstep2d policy with a footstep3d one of the same shape.
#[test]
fn only_policies_of_one_environment_are_averaged() {
    let envs = vec![Footstep2d::new(Footstep2dConfig::new(false, false))];
    let trainer = Trainer::new(tiny(), envs, 3).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let save = |name: &str, env: EnvConfig| {
        let path = dir.path().join(name);
        trainer
            .policy()
            .save(&path, &trainer.policy_meta(&env))
            .unwrap();
        path
    };
    let two_d = save("2d", EnvConfig::new(EnvName::Footstep2d, false, false));
    // A training-only rule (a wider collision margin) does not change what the policy drives.
    let mut margin = EnvConfig::new(EnvName::Footstep2d, false, false);
    margin.collision_margin = 0.05;
    let also_2d = save("2d-margin", margin);
    let three_d = save("3d", EnvConfig::new(EnvName::Footstep3d, false, false));
    let out = dir.path().join("mean");
    let meta = ppo::averaging::write_mean(&[two_d.clone(), also_2d], &out).unwrap();
    assert_eq!(meta.averaged_over.len(), 2);
    let err = ppo::averaging::write_mean(&[two_d, three_d.clone()], &out).unwrap_err();
    let message = err.to_string();
    assert!(
        message.contains("environment differs")
            && message.contains("(footstep3d, not footstep2d)")
            && message.contains(&three_d.display().to_string()),
        "{message}"
    );
}
