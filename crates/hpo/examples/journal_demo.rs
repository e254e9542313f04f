//! Runs a small TPE search into a journal file that Optuna's own tools open:
//!
//! ```text
//! cargo run -p hpo --example journal_demo -- study.log
//! optuna-dashboard study.log        # or: optuna.load_study(storage=JournalStorage(...))
//! ```
//!
//! The objective mixes every kind of parameter, reports intermediate values for the median
//! pruner and fails now and then, so the journal shows complete, pruned and failed trials.

use hpo::{Direction, JournalStorage, MedianPruner, Study, TpeOptions, TpeSampler, TrialError};

fn main() -> Result<(), hpo::Error> {
    let path = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "study.log".into());
    let study = Study::builder()
        .name("journal-demo")
        .direction(Direction::Maximize)
        .storage(JournalStorage::open(&path)?)
        .sampler(TpeSampler::new(TpeOptions {
            seed: Some(1),
            multivariate: true,
            constant_liar: true,
            ..TpeOptions::default()
        }))
        .pruner(MedianPruner::default())
        .load_if_exists(true)
        .build()?;
    study.set_user_attr("purpose", "journal format demo".into())?;
    study.optimize(
        |t| {
            let lr = t.suggest_float_log("learning_rate", 1e-5, 1e-2)?;
            let gamma = t.suggest_float_step("gamma", 0.9, 0.999, 0.001)?;
            let batch = t.suggest_int_log("batch_size", 16, 512)?;
            let epochs = t.suggest_int_step("n_epochs", 1, 20, 1)?;
            let act = t.suggest_categorical("activation_fn", &["tanh", "relu"])?;
            t.set_user_attr("note", format!("trial {}", t.number()).into())?;
            if t.number() % 9 == 8 {
                return Err(TrialError::failed("simulated divergence"));
            }
            let score = -(lr.log10() + 3.5).powi(2) - 50.0 * (gamma - 0.99).powi(2)
                + (batch as f64).log2() / 9.0
                - (epochs as f64 - 10.0).abs() / 10.0
                + if act == "tanh" { 0.2 } else { 0.0 };
            for step in 0..5 {
                t.report(score - 1.0 + 0.25 * step as f64, step)?;
                if t.should_prune()? {
                    return Err(TrialError::Pruned);
                }
            }
            Ok(score)
        },
        60,
        2,
    )?;
    let best = study.best_trial()?.expect("some trial completed");
    println!(
        "best value {:?} in trial {}; journal {path}",
        best.value(),
        best.number
    );
    Ok(())
}
