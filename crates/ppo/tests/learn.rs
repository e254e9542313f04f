//! `ppo::learn` with its callbacks: what each writes, when evaluations run, and how a run
//! stops.

use env::{EnvConfig, EnvName};
use ppo::learn::{Callback, Control, Stop};
use ppo::{
    CheckpointCallback, EvalCallback, EvalSchedule, Evaluator, IterationLog, LearnError, PpoConfig,
    ProgressLog, RunDir, SnapshotCallback, StopFlag, Trainer,
};
use std::cell::RefCell;
use std::time::Duration;

fn small() -> (PpoConfig, EnvConfig) {
    let config = PpoConfig {
        n_envs: 2,
        n_steps: 64,
        batch_size: 64,
        n_epochs: 1,
        ..Default::default()
    };
    (config, EnvConfig::new(EnvName::Footstep2d, false, false))
}

fn trainer(config: &PpoConfig, env: &EnvConfig) -> Trainer<env::AnyEnv> {
    Trainer::new(config.clone(), env.build_many(config.n_envs).unwrap(), 1).unwrap()
}

#[test]
fn a_run_logs_every_iteration_evaluates_on_schedule_and_checkpoints_at_the_end() {
    let (config, env) = small();
    let dir = tempfile::tempdir().unwrap();
    let run = RunDir::new(dir.path());
    let mut trainer = trainer(&config, &env);
    let mut progress = ProgressLog::open(&run.progress()).unwrap();
    let evaluator = Evaluator::new(move || env.build(), 3, 0);
    let seen = RefCell::new(Vec::new());
    let mut eval = EvalCallback::new(evaluator, EvalSchedule::Every(256))
        .save_best(&run.best(), env)
        .log_to(&run.evaluations())
        .unwrap()
        .on_result(|r| {
            seen.borrow_mut().push((r.index, r.timesteps));
            Ok(Control::Continue)
        });
    // An hour between periodic checkpoints: only the one at the end is written.
    let mut checkpoint = CheckpointCallback::new(&run.checkpoint(), env, Duration::from_secs(3600));
    let learned = ppo::learn(
        &mut trainer,
        640,
        &mut [&mut progress, &mut eval, &mut checkpoint],
    )
    .unwrap();
    drop(eval);
    assert_eq!(learned.stop, Stop::Budget);
    assert_eq!(trainer.num_timesteps(), 640);
    // 5 iterations of 128 steps: a row each; evaluations after 256 and 512 steps and at the
    // end of the budget.
    let rows = std::fs::read_to_string(run.progress()).unwrap();
    assert_eq!(rows.lines().count(), 1 + 5, "{rows}");
    assert_eq!(*seen.borrow(), [(0, 256), (1, 512), (2, 640)]);
    let evals = std::fs::read_to_string(run.evaluations()).unwrap();
    assert_eq!(evals.lines().count(), 1 + 3, "{evals}");
    assert!(run.best().join(ppo::saved::META_FILE).is_file());
    let (saved, saved_env) = ppo::checkpoint::saved_run(&run.checkpoint()).unwrap();
    assert_eq!((saved, saved_env), (trainer.config().clone(), env));
    let resumed = Trainer::resume_run(&run.checkpoint()).unwrap().0;
    assert_eq!(resumed.num_timesteps(), 640);
}

#[test]
fn snapshots_are_kept_at_every_multiple_of_their_frequency_and_a_continued_run_goes_on() {
    let (config, env) = small();
    let dir = tempfile::tempdir().unwrap();
    let run = RunDir::new(dir.path());
    let mut trainer = trainer(&config, &env);
    let kept = |run: &RunDir| {
        let mut steps: Vec<u64> = std::fs::read_dir(run.root.join("snapshots"))
            .unwrap()
            .map(|e| {
                let path = e.unwrap().path();
                ppo::saved::load_meta(&path).unwrap().timesteps
            })
            .collect();
        steps.sort();
        steps
    };
    // Iterations of 128 steps: due at 256 and 512, not at the end of the budget (640).
    let mut snapshots = SnapshotCallback::new(|t| run.snapshot(t), env, 256);
    ppo::learn(&mut trainer, 640, &mut [&mut snapshots]).unwrap();
    assert_eq!(kept(&run), [256, 512]);
    // Continued from 640 steps: the next multiples, 768 and 1024.
    let mut snapshots = SnapshotCallback::new(|t| run.snapshot(t), env, 256);
    ppo::learn(&mut trainer, 1024, &mut [&mut snapshots]).unwrap();
    assert_eq!(kept(&run), [256, 512, 768, 1024]);
    assert!(run.snapshot(768).join(ppo::saved::META_FILE).is_file());
    // Frequency 0 keeps none.
    let other = tempfile::tempdir().unwrap();
    let other = RunDir::new(other.path());
    let mut none = SnapshotCallback::new(|t| other.snapshot(t), env, 0);
    ppo::learn(&mut trainer, 1280, &mut [&mut none]).unwrap();
    assert!(!other.root.join("snapshots").exists());
}

/// Stops the run after `after` iterations.
struct StopAfter {
    after: u64,
    ended: Option<Stop>,
}

impl<E: env::Env> Callback<E> for StopAfter {
    fn on_iteration(
        &mut self,
        _: &Trainer<E>,
        log: &IterationLog,
        _: u64,
    ) -> Result<Control, LearnError> {
        Ok(if log.iteration >= self.after {
            Control::Stop
        } else {
            Control::Continue
        })
    }

    fn on_end(&mut self, _: &Trainer<E>, stop: Stop) -> Result<(), LearnError> {
        self.ended = Some(stop);
        Ok(())
    }
}

#[test]
fn a_callback_or_a_raised_flag_stops_the_run_and_every_on_end_runs() {
    let (config, env) = small();
    let mut trainer = trainer(&config, &env);
    let mut stop = StopAfter {
        after: 2,
        ended: None,
    };
    let learned = ppo::learn(&mut trainer, 100_000, &mut [&mut stop]).unwrap();
    assert_eq!(
        (learned.stop, stop.ended),
        (Stop::Requested, Some(Stop::Requested))
    );
    assert_eq!((trainer.num_timesteps(), learned.last.iteration), (256, 2));

    let flag = StopFlag::default();
    flag.0.store(true, std::sync::atomic::Ordering::SeqCst);
    let mut raised = flag.clone();
    let learned = ppo::learn(&mut trainer, 100_000, &mut [&mut raised]).unwrap();
    assert_eq!(
        (learned.stop, trainer.num_timesteps()),
        (Stop::Requested, 384)
    );
}

#[test]
fn evenly_spread_evaluations_report_their_index_and_one_can_stop_the_run() {
    let (config, env) = small();
    let mut trainer = trainer(&config, &env);
    let evaluator = Evaluator::new(move || env.build(), 2, 0);
    let seen = RefCell::new(Vec::new());
    let mut eval = EvalCallback::new(evaluator, EvalSchedule::evenly(1024, 4)).on_result(|r| {
        seen.borrow_mut().push((r.index, r.timesteps));
        // A pruner's answer after the second report.
        Ok(if r.index == 1 {
            Control::Stop
        } else {
            Control::Continue
        })
    });
    let learned = ppo::learn(&mut trainer, 1024, &mut [&mut eval]).unwrap();
    drop(eval);
    assert_eq!(learned.stop, Stop::Requested);
    assert_eq!(*seen.borrow(), [(0, 256), (1, 512)]);
    assert_eq!(trainer.num_timesteps(), 512);
}

#[test]
fn a_success_target_stops_the_run_once_the_training_episodes_reach_it() {
    let (config, env) = small();
    let mut trainer = trainer(&config, &env);
    // Any finished episode counts: no episode of 100 steps ends in the first 64-step
    // rollout, so the target is met after the second.
    let mut target = ppo::SuccessTarget {
        target: 0.0,
        stop: true,
        reached: None,
    };
    let learned = ppo::learn(&mut trainer, 100_000, &mut [&mut target]).unwrap();
    assert_eq!(learned.stop, Stop::Requested);
    assert_eq!(target.reached.map(|r| r.0), Some(256));
    assert_eq!(trainer.num_timesteps(), 256);
}

/// The TensorBoard log holds, per iteration at its step, the figures `progress.csv` has; a
/// damaged record is refused with its offset.
#[test]
fn the_tensorboard_log_reads_back_to_the_progress_figures() {
    use ppo::tensorboard::{TensorBoardLog, read_scalars};
    let (config, env) = small();
    let dir = tempfile::tempdir().unwrap();
    let run = RunDir::new(dir.path());
    let mut progress = ProgressLog::open(&run.progress()).unwrap();
    let mut tb = TensorBoardLog::create(&dir.path().join("tensorboard")).unwrap();
    ppo::learn(
        &mut trainer(&config, &env),
        512,
        &mut [&mut progress, &mut tb],
    )
    .unwrap();
    drop(tb);
    let file = std::fs::read_dir(dir.path().join("tensorboard"))
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    assert!(
        file.file_name()
            .unwrap()
            .to_string_lossy()
            .starts_with("events.out.tfevents.")
    );
    let scalars = read_scalars(&file).unwrap();
    let mut csv = csv::Reader::from_path(run.progress()).unwrap();
    let header = csv.headers().unwrap().clone();
    let rows: Vec<csv::StringRecord> = csv.records().map(Result::unwrap).collect();
    assert_eq!(rows.len(), 4);
    for row in &rows {
        let step: i64 = row[0].parse::<f64>().unwrap() as i64;
        for tag in [
            "train/value_loss",
            "train/approx_kl",
            "time/iterations",
            "train/learning_rate",
        ] {
            let column = header.iter().position(|h| h == tag).unwrap();
            let want: f64 = row[column].parse().unwrap();
            let got = scalars
                .iter()
                .find(|(s, t, _)| *s == step && t == tag)
                .unwrap_or_else(|| panic!("{tag} at {step} missing"))
                .2;
            assert!(
                (f64::from(got) - want).abs() <= 1e-6 * want.abs().max(1.0),
                "{tag}@{step}"
            );
        }
    }
    let mut bytes = std::fs::read(&file).unwrap();
    let last = bytes.len() - 6;
    bytes[last] ^= 0xff;
    std::fs::write(&file, &bytes).unwrap();
    let err = read_scalars(&file).unwrap_err();
    assert!(err.contains("checksum"), "{err}");
}
