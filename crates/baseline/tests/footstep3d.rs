//! The navigation baseline on the simulated robot: on a fixed set of 50 goals without
//! obstacles (the default evaluation set's first 50, 100 s limit), the tuned baseline in
//! footstep3d at the default physics reaches ≥ 0.98 of them without a fall (issue 16's bound on
//! what a physics setting may cost; on the 500-goal set it reaches 1.000, `docs/footstep3d.md`).

use baseline::{BaselineController, BaselineParams, Preset};
use env::evaluation::run_set;
use env::footstep::task::EVALUATION_MAX_STEPS;
use env::{EnvConfig, EnvName, Outcome, ScenarioSet, Summary};

#[test]
fn the_tuned_baseline_reaches_49_of_50_goals_in_footstep3d() {
    let env =
        EnvConfig::new(EnvName::Footstep3d, false, false).with_max_steps(EVALUATION_MAX_STEPS);
    let set = ScenarioSet::generate(50, ScenarioSet::EVALUATION_SEED, false);
    let mut controller =
        BaselineController::new(BaselineParams::preset(Preset::Tuned), env.walk_params());
    let results = run_set(&env, &set.scenarios, 0, &mut controller).unwrap();
    let summary = Summary::new(&results);
    assert_eq!(summary.episodes, 50);
    assert!(
        summary.success_rate() >= 0.98,
        "{}",
        summary.markdown_row("baseline")
    );
    let falls = results
        .iter()
        .filter(|r| r.outcome == Outcome::Fall)
        .count();
    assert!(falls <= 1, "{falls} falls");
}
