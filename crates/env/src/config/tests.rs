//! Tests of the environment configuration.

use super::*;

#[test]
fn a_policy_description_of_before_the_typed_config_still_reads() {
    let old = r#"{"name": "footstep2d", "obstacles": true, "noise": false}"#;
    let config: EnvConfig = serde_json::from_str(old).unwrap();
    assert_eq!(
        config.resolved(),
        EnvConfig::new(EnvName::Footstep2d, true, false)
    );
}

#[test]
fn unknown_and_misplaced_keys_and_bad_ranges_are_named() {
    let err = toml::from_str::<EnvConfig>("name = \"footstep3d\"\nfricton = 1.0")
        .unwrap_err()
        .to_string();
    assert!(err.contains("fricton"), "{err}");
    let cases = [
        (
            "name = \"footstep2d\"\n[footstep3d]\nterminate_on_ball_contact = true",
            "env.footstep3d",
        ),
        (
            "name = \"footstep3d\"\n[footstep3d.physics]\ndt = 0.5",
            "dt = 0.5",
        ),
        (
            "name = \"footstep3d\"\n[footstep3d.randomisation]\nfriction = [0.9, 0.1]",
            "randomisation.friction",
        ),
        ("max_steps = 0", "env.max_steps = 0"),
        ("name = \"pendulum\"\nnoise = true", "pendulum"),
        ("name = \"pendulum\"\n[route]", "env.route"),
        ("[route]\nwaypoints = 40", "env.route.waypoints = 40"),
        ("[route]\nspacing = -1", "env.route.spacing = -1"),
        ("name = \"pendulum\"\n[shield]", "env.shield"),
        ("[shield]\nmargin = 0.5", "env.shield.margin = 0.5"),
        ("collision_margin = 0.5", "env.collision_margin = 0.5"),
        ("collision_margin = -0.01", "env.collision_margin = -0.01"),
        (
            "name = \"pendulum\"\ncollision_margin = 0.02",
            "env.collision_margin = 0.02",
        ),
        (
            "name = \"footstep3d\"\n[footstep3d]\ncontact_penalty = -1",
            "env.footstep3d.contact_penalty = -1",
        ),
        (
            "name = \"footstep3d\"\n[footstep3d]\ncontact_penalty = 11",
            "env.footstep3d.contact_penalty = 11",
        ),
        (
            "name = \"footstep3d\"\n[footstep3d]\nfall_penalty = 101",
            "env.footstep3d.fall_penalty = 101",
        ),
    ];
    for (text, named) in cases {
        let config: EnvConfig = toml::from_str(text).unwrap();
        let err = config.validate().unwrap_err().to_string();
        assert!(err.contains(named), "{text}: {err}");
    }
}

#[test]
fn a_resolved_configuration_round_trips_through_toml() {
    let mut config = EnvConfig::new(EnvName::Footstep3d, true, true);
    let options = config.footstep3d.as_mut().unwrap();
    options.physics.ground_friction = 0.8;
    options.randomisation.extra_mass_kg = Some([0.0, 1.4]);
    config.route = Some(RouteOptions {
        waypoints: 6,
        ..RouteOptions::default()
    });
    let text = toml::to_string(&config).unwrap();
    assert_eq!(toml::from_str::<EnvConfig>(&text).unwrap(), config);
    // A route given by its table alone takes the defaults of the rest.
    let config: EnvConfig = toml::from_str("obstacles = true\n[route]\nwaypoints = 2").unwrap();
    let route = config.route.unwrap();
    assert_eq!(
        (route.waypoints, route.spacing),
        (2, RouteOptions::default().spacing)
    );
    assert_eq!(config.task().observation_dim(), 53 + 4);
}

#[test]
fn the_shield_reaches_both_environments_and_the_judged_one() {
    let config: EnvConfig = toml::from_str("obstacles = true\n[shield]").unwrap();
    config.validate().unwrap();
    let shield = Some(ShieldOptions::default());
    assert_eq!(config.task().shield, shield);
    assert_eq!(config.judged().footstep2d_config().task.shield, shield);
    let mut config3d = config;
    config3d.name = EnvName::Footstep3d;
    assert_eq!(config3d.resolved().footstep3d_config().task.shield, shield);
    assert!(config.describe().contains("shielded with a 0 m margin"));
    // Without one, a recorded configuration does not mention it.
    let plain = toml::to_string(&EnvConfig::new(EnvName::Footstep2d, true, false)).unwrap();
    assert!(!plain.contains("shield"), "{plain}");
}

#[test]
fn the_collision_margin_reaches_training_and_not_the_judged_environment() {
    let config: EnvConfig = toml::from_str("obstacles = true\ncollision_margin = 0.02").unwrap();
    config.validate().unwrap();
    assert_eq!(config.task().collision_margin, 0.02);
    assert_eq!(config.judged().task().collision_margin, 0.0);
    assert!(config.describe().contains("0.02 m collision margin"));
    // In footstep3d a margin turns the geometric rule on for training only.
    let mut config = EnvConfig::new(EnvName::Footstep3d, true, false);
    assert!(!config.footstep3d_config().task.collision_terminates);
    config.collision_margin = 0.05;
    config.validate().unwrap();
    assert!(config.footstep3d_config().task.collision_terminates);
    assert!(
        !config
            .judged()
            .footstep3d_config()
            .task
            .collision_terminates
    );
    // Without a margin, a recorded configuration does not mention it.
    let plain = EnvConfig::new(EnvName::Footstep2d, true, false);
    assert!(
        !toml::to_string(&plain)
            .unwrap()
            .contains("collision_margin")
    );
}

#[test]
fn the_training_penalties_reach_training_and_not_the_judged_environment() {
    let penalties = |c: &EnvConfig| {
        let options = c.footstep3d_config().options;
        (options.contact_penalty, options.fall_penalty)
    };
    for (key, value, words, expected) in [
        (
            "contact_penalty",
            "0.5",
            "contact penalty of 0.5",
            (0.5, 0.0),
        ),
        ("fall_penalty", "30", "fall penalty of 30", (0.0, 30.0)),
    ] {
        let text =
            format!("name = \"footstep3d\"\nobstacles = true\n[footstep3d]\n{key} = {value}");
        let config: EnvConfig = toml::from_str(&text).unwrap();
        config.validate().unwrap();
        assert_eq!(penalties(&config), expected, "{key}");
        assert_eq!(penalties(&config.judged()), (0.0, 0.0), "{key}");
        assert!(config.describe().contains(words), "{key}");
        assert!(!config.judged().describe().contains("penalty"), "{key}");
        // Without one, a recorded configuration does not mention it.
        let plain = EnvConfig::new(EnvName::Footstep3d, true, false);
        assert!(!toml::to_string(&plain).unwrap().contains(key), "{key}");
    }
}

#[test]
fn body_collisions_reach_2d_training_and_not_the_judged_environment() {
    let text = "obstacles = true\n[footstep2d]\nbody_collision = true";
    let config: EnvConfig = toml::from_str(text).unwrap();
    config.validate().unwrap();
    assert!(config.footstep2d_config().options.body_collision);
    assert!(config.describe().contains("body colliding"));
    let judged = config.judged();
    assert!(!judged.footstep2d_config().options.body_collision);
    assert!(!judged.describe().contains("body"));
    // Without it, a recorded configuration does not mention it.
    let plain = EnvConfig::new(EnvName::Footstep2d, true, false).resolved();
    assert!(!toml::to_string(&plain).unwrap().contains("body_collision"));
}
