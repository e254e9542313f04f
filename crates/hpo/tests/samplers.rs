//! Samplers: every distribution's draws honour bounds, log scale and steps; seeded runs repeat;
//! TPE beats random search on Branin and Hartmann-6.

use std::sync::Arc;

use hpo::sampler::tpe::TpeOptions;
use hpo::test_functions::{self, TestFunction};
use hpo::{NopPruner, RandomSampler, Sampler, Study, TpeSampler};

/// A labelled way to make a fresh study.
type MakeStudy = (&'static str, Box<dyn Fn() -> Study>);

fn samplers(seed: u64) -> Vec<MakeStudy> {
    let study = |s: Arc<dyn Sampler>| {
        Study::builder()
            .pruner(NopPruner)
            .shared_sampler(s)
            .build()
            .unwrap()
    };
    let tpe = move |multivariate| {
        Arc::new(TpeSampler::new(TpeOptions {
            seed: Some(seed),
            n_startup_trials: 5,
            multivariate,
            ..TpeOptions::default()
        }))
    };
    vec![
        (
            "random",
            Box::new(move || study(Arc::new(RandomSampler::new(seed)))),
        ),
        ("tpe", Box::new(move || study(tpe(false)))),
        ("tpe-multivariate", Box::new(move || study(tpe(true)))),
    ]
}

#[test]
fn every_distribution_honours_bounds_log_scale_and_steps() {
    for (label, make) in samplers(11) {
        let study = make();
        study
            .optimize(
                |t| {
                    let u = t.suggest_float("u", -2.0, 3.0)?;
                    let l = t.suggest_float_log("l", 1e-4, 1.0)?;
                    let s = t.suggest_float_step("s", 0.1, 1.0, 0.15)?;
                    let i = t.suggest_int("i", -3, 4)?;
                    let il = t.suggest_int_log("il", 1, 1000)?;
                    let is = t.suggest_int_step("is", 2, 20, 3)?;
                    let c = t.suggest_categorical("c", &[1i64, 5, 9])?;
                    // Pull TPE somewhere inside, so it does not only sample the prior.
                    Ok((u - 1.0).abs()
                        + (l.log10() + 2.0).abs()
                        + s
                        + (i as f64 - 1.0).abs()
                        + il as f64 / 1000.0
                        + is as f64 / 20.0
                        + c as f64 / 9.0)
                },
                300,
                1,
            )
            .unwrap();
        let trials = study.trials().unwrap();
        let vals = |k: &str| -> Vec<f64> {
            trials
                .iter()
                .map(|t| t.param(k).unwrap().as_f64().unwrap())
                .collect()
        };
        assert!(
            vals("u").iter().all(|v| (-2.0..=3.0).contains(v)),
            "{label}"
        );
        assert!(
            vals("l").iter().all(|v| (1e-4..=1.0).contains(v)),
            "{label}"
        );
        for v in vals("s") {
            let k = (v - 0.1) / 0.15;
            assert!(
                (0.1..=1.0).contains(&v) && (k - k.round()).abs() < 1e-9,
                "{label}: s = {v}"
            );
        }
        assert!(
            vals("i")
                .iter()
                .all(|v| (-3.0..=4.0).contains(v) && v.fract() == 0.0),
            "{label}"
        );
        assert!(
            vals("il")
                .iter()
                .all(|v| (1.0..=1000.0).contains(v) && v.fract() == 0.0),
            "{label}"
        );
        // high 20 is lowered onto the grid 2, 5, …, 20.
        assert!(
            vals("is")
                .iter()
                .all(|v| (2.0..=20.0).contains(v) && (*v as i64 - 2) % 3 == 0),
            "{label}"
        );
        assert!(
            vals("c").iter().all(|v| [1.0, 5.0, 9.0].contains(v)),
            "{label}"
        );
        if label == "random" {
            // Uniform in the logarithm: half the draws below the geometric mean 1e-2, and
            // about a third below 1e-3 (of a 4-decade range, ⅓ of 3 decades = ¼ of the range).
            let l = vals("l");
            let below = |x: f64| l.iter().filter(|v| **v < x).count() as f64 / l.len() as f64;
            assert!(
                (below(1e-2) - 0.5).abs() < 0.1,
                "log-uniform: {}",
                below(1e-2)
            );
            assert!(
                (below(1e-3) - 0.25).abs() < 0.08,
                "log-uniform: {}",
                below(1e-3)
            );
            // Every grid point of a stepped parameter is drawn, the end points included.
            let s = vals("s");
            for k in 0..=6 {
                let p = 0.1 + 0.15 * k as f64;
                assert!(
                    s.iter().any(|v| (v - p).abs() < 1e-9),
                    "grid point {p} never drawn"
                );
            }
            let il = vals("il");
            assert!(il.contains(&1.0) && il.iter().filter(|v| **v <= 10.0).count() > 50);
            let c = vals("c");
            for choice in [1.0, 5.0, 9.0] {
                let share = c.iter().filter(|v| **v == choice).count() as f64 / c.len() as f64;
                assert!((share - 1.0 / 3.0).abs() < 0.1, "choice {choice}: {share}");
            }
        }
    }
}

fn params_sequence(study: &Study) -> Vec<String> {
    study
        .trials()
        .unwrap()
        .iter()
        .map(|t| format!("{:?} {:?}", t.params, t.value()))
        .collect()
}

#[test]
fn seeded_runs_with_one_job_repeat_exactly() {
    for (label, _) in samplers(0) {
        let run = |seed: u64| {
            let (_, make) = samplers(seed)
                .into_iter()
                .find(|(l, _)| *l == label)
                .unwrap();
            let study = make();
            study
                .optimize(test_functions::MIXED.objective, 30, 1)
                .unwrap();
            params_sequence(&study)
        };
        assert_eq!(run(5), run(5), "{label}");
        assert_ne!(run(5), run(6), "{label}");
    }
}

fn median_best(f: TestFunction, sampler: &str, seeds: u64, trials: usize) -> f64 {
    let mut best: Vec<f64> = (0..seeds)
        .map(|seed| {
            let study = Study::builder().pruner(NopPruner).build_with(sampler, seed);
            study.optimize(f.objective, trials, 1).unwrap();
            study.best_value().unwrap().unwrap()
        })
        .collect();
    best.sort_by(f64::total_cmp);
    let n = best.len();
    if n % 2 == 1 {
        best[n / 2]
    } else {
        0.5 * (best[n / 2 - 1] + best[n / 2])
    }
}

trait BuildWith {
    fn build_with(self, sampler: &str, seed: u64) -> Study;
}

impl BuildWith for hpo::StudyBuilder {
    fn build_with(self, sampler: &str, seed: u64) -> Study {
        match sampler {
            "random" => self.sampler(RandomSampler::new(seed)),
            "tpe" => self.sampler(TpeSampler::seeded(seed)),
            _ => self.sampler(TpeSampler::new(TpeOptions {
                seed: Some(seed),
                multivariate: true,
                ..TpeOptions::default()
            })),
        }
        .build()
        .unwrap()
    }
}

fn assert_tpe_beats_random(f: TestFunction, seeds: u64) {
    let random = median_best(f, "random", seeds, 100);
    let tpe = median_best(f, "tpe", seeds, 100);
    eprintln!(
        "{}: median best over {seeds} seeds at 100 trials: TPE {tpe:.5}, random {random:.5}",
        f.name
    );
    assert!(
        tpe < random,
        "{}: TPE {tpe} did not beat random {random}",
        f.name
    );
    assert!(tpe >= f.minimum - 1e-9);
}

#[test]
fn tpe_beats_random_on_branin_over_20_seeds() {
    assert_tpe_beats_random(test_functions::BRANIN, 20);
}

#[test]
fn tpe_beats_random_on_hartmann6_over_20_seeds() {
    assert_tpe_beats_random(test_functions::HARTMANN6, 20);
}

#[test]
fn multivariate_tpe_also_beats_random_on_hartmann6() {
    let f = test_functions::HARTMANN6;
    let random = median_best(f, "random", 10, 100);
    let mv = median_best(f, "tpe-multivariate", 10, 100);
    eprintln!("hartmann6, 10 seeds: multivariate TPE {mv:.5}, random {random:.5}");
    assert!(
        mv < random,
        "multivariate TPE {mv} did not beat random {random}"
    );
}

#[test]
fn test_functions_have_their_known_minima() {
    use std::f64::consts::PI;
    for (x1, x2) in [(-PI, 12.275), (PI, 2.275), (9.424_78, 2.475)] {
        assert!((test_functions::branin(x1, x2) - test_functions::BRANIN.minimum).abs() < 1e-5);
    }
    let x = [0.20169, 0.150011, 0.476874, 0.275332, 0.311652, 0.6573];
    assert!((test_functions::hartmann6(&x) - test_functions::HARTMANN6.minimum).abs() < 1e-5);
    assert!(
        test_functions::by_name("rosenbrock").is_some()
            && test_functions::by_name("nope").is_none()
    );
}

/// Optuna's split of finished trials into "below" (the γ best) and "above", with pruned trials
/// ranked by how far they got and running trials (the constant liar's) always above.
#[test]
fn tpe_split_ranks_complete_then_pruned_and_puts_running_trials_above() {
    use hpo::sampler::tpe::split_trials;
    use hpo::{Direction, FrozenTrial, TrialState};
    let mk = |n: usize, state: TrialState, value: Option<f64>, reports: &[(i64, f64)]| {
        let mut t = FrozenTrial::new(n, n, state);
        t.values = value.map(|v| vec![v]);
        t.intermediate_values = reports.iter().copied().collect();
        t
    };
    use TrialState::*;
    let trials = [
        mk(0, Complete, Some(5.0), &[]),
        mk(1, Complete, Some(1.0), &[]),
        mk(2, Complete, Some(3.0), &[]),
        mk(3, Pruned, None, &[(2, 0.5)]),
        mk(4, Pruned, None, &[(5, 9.0)]),
        mk(5, Pruned, None, &[]),
        mk(6, Running, None, &[]),
    ];
    let refs: Vec<&FrozenTrial> = trials.iter().collect();
    let numbers = |v: Vec<&FrozenTrial>| v.iter().map(|t| t.number).collect::<Vec<_>>();
    let (below, above) = split_trials(&refs, 4, Direction::Minimize);
    // All three complete trials, then the pruned trial that got furthest (step 5).
    assert_eq!(numbers(below), [0, 1, 2, 4]);
    assert_eq!(numbers(above), [3, 5, 6]);
    let (below, above) = split_trials(&refs, 2, Direction::Minimize);
    assert_eq!(numbers(below), [1, 2]);
    assert_eq!(numbers(above), [0, 3, 4, 5, 6]);
    let (below, _) = split_trials(&refs, 2, Direction::Maximize);
    assert_eq!(numbers(below), [0, 2]);
    // Among pruned trials at the same step, the better last report ranks first.
    let same_step = [
        mk(0, Pruned, None, &[(1, 4.0)]),
        mk(1, Pruned, None, &[(1, 2.0)]),
    ];
    let refs: Vec<&FrozenTrial> = same_step.iter().collect();
    assert_eq!(numbers(split_trials(&refs, 1, Direction::Minimize).0), [1]);
    assert_eq!(numbers(split_trials(&refs, 1, Direction::Maximize).0), [0]);
}

/// The Parzen options change the kernels as Optuna's estimator does (values worked out by hand
/// from its bandwidth rule: the larger gap to the neighbouring centres, the outermost kernels
/// taking their inner gap unless endpoints count, clipped to [range / min(100, 1 + kernels), range]).
#[test]
fn parzen_options_shape_the_kernels() {
    use hpo::distributions::FloatDistribution;
    use hpo::sampler::tpe::{Kernels, ParzenEstimator, ParzenOptions};
    let x = hpo::Distribution::Float(FloatDistribution::new("x", 0.0, 1.0, false, None).unwrap());
    let sig = |obs: &[f64], opts: ParzenOptions| {
        let pe = ParzenEstimator::new(&[obs.to_vec()], &[&x], &vec![1.0; obs.len()], &opts);
        let Kernels::Numeric { sigma, mu, .. } = &pe.kernels[0] else {
            unreachable!()
        };
        (pe.weights.clone(), mu.clone(), sigma.clone())
    };
    let close = |a: &[f64], b: &[f64]| {
        a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12)
    };
    let default = ParzenOptions::default();
    let (_, _, s) = sig(
        &[0.1, 0.5, 0.7],
        ParzenOptions {
            consider_endpoints: true,
            ..default
        },
    );
    assert!(close(&s, &[0.4, 0.4, 0.3, 1.0]), "{s:?}");
    let (_, _, s) = sig(&[0.1, 0.11, 0.5], default);
    assert!(close(&s, &[0.2, 0.39, 0.39, 1.0]), "magic clip: {s:?}");
    let (_, _, s) = sig(
        &[0.1, 0.11, 0.5],
        ParzenOptions {
            consider_magic_clip: false,
            ..default
        },
    );
    assert!(close(&s, &[0.01, 0.39, 0.39, 1.0]), "no clip: {s:?}");
    let (w, mu, s) = sig(
        &[0.1, 0.11, 0.5],
        ParzenOptions {
            consider_prior: false,
            ..default
        },
    );
    assert!(
        close(&w, &[1.0 / 3.0; 3]) && mu.len() == 3,
        "no prior: {w:?} {mu:?}"
    );
    // Without the prior the clip's bound is range / (1 + 3).
    assert!(close(&s, &[0.25, 0.39, 0.39]), "no prior: {s:?}");
    let (w, _, _) = sig(
        &[0.1, 0.11, 0.5],
        ParzenOptions {
            prior_weight: 2.0,
            ..default
        },
    );
    assert!(close(&w, &[0.2, 0.2, 0.2, 0.4]), "prior weight: {w:?}");
    // No observations: the prior alone.
    let (w, mu, s) = sig(&[], default);
    assert!(close(&w, &[1.0]) && close(&mu, &[0.5]) && close(&s, &[1.0]));
}

/// With the constant liar, running trials count as bad ("above"), so a worker's suggestion
/// moves away from configurations other workers are evaluating; without it they are ignored.
#[test]
fn constant_liar_steers_suggestions_away_from_running_trials() {
    use hpo::distributions::FloatDistribution;
    use hpo::sampler::Context;
    use hpo::{Direction, FrozenTrial, TrialState};
    let d = hpo::Distribution::Float(FloatDistribution::new("x", 0.0, 1.0, false, None).unwrap());
    let mut trials: Vec<Arc<FrozenTrial>> = Vec::new();
    let add = |x: f64, state: TrialState, trials: &mut Vec<Arc<FrozenTrial>>| {
        let n = trials.len();
        let mut t = FrozenTrial::new(n, n, state);
        t.params.insert("x".into(), x);
        t.distributions.insert("x".into(), d.clone());
        if state == TrialState::Complete {
            t.values = Some(vec![(x - 0.3).abs()]);
        }
        trials.push(Arc::new(t));
    };
    for i in 0..30 {
        add(i as f64 / 29.0, TrialState::Complete, &mut trials);
    }
    // Five workers are busy right at the best region.
    for _ in 0..5 {
        add(0.3, TrialState::Running, &mut trials);
    }
    let mean_distance = |constant_liar: bool| {
        let mut total = 0.0;
        for seed in 0..200 {
            let sampler = TpeSampler::new(TpeOptions {
                seed: Some(seed),
                constant_liar,
                ..TpeOptions::default()
            });
            let me = FrozenTrial::new(trials.len(), trials.len(), TrialState::Running);
            let mut all = trials.clone();
            all.push(Arc::new(me.clone()));
            let ctx = Context {
                direction: Direction::Minimize,
                trials: &all,
            };
            total += (sampler.sample_independent(&ctx, &me, "x", &d).unwrap() - 0.3).abs();
        }
        total / 200.0
    };
    let (lying, plain) = (mean_distance(true), mean_distance(false));
    assert!(lying > 5.0 * plain, "liar {lying} vs plain {plain}");
}

/// One sampler shared by two studies (the caches must tell their histories apart) suggests
/// exactly what two separate samplers with the same seed suggest.
#[test]
fn a_sampler_shared_by_two_studies_suggests_as_separate_ones() {
    let run = |shared: bool| {
        let make = || -> Arc<dyn Sampler> {
            Arc::new(TpeSampler::new(TpeOptions {
                seed: Some(9),
                n_startup_trials: 3,
                multivariate: true,
                ..TpeOptions::default()
            }))
        };
        let one = make();
        let samplers = if shared {
            [one.clone(), one]
        } else {
            [one, make()]
        };
        let studies: Vec<Study> = samplers
            .into_iter()
            .map(|s| Study::builder().shared_sampler(s).build().unwrap())
            .collect();
        let mut seen = Vec::new();
        for _ in 0..25 {
            for (k, study) in studies.iter().enumerate() {
                let mut t = study.ask().unwrap();
                let x = t.suggest_float("x", -1.0, 1.0).unwrap();
                let y = t.suggest_float("y", -1.0, 1.0).unwrap();
                seen.push((x, y));
                let v = if k == 0 { x + y } else { -x - y };
                study.tell(t, Ok(v)).unwrap();
            }
        }
        seen
    };
    assert_eq!(run(true), run(false));
}
