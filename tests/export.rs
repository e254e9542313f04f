//! `cli export` read back the way a robot-side program would: the safetensors file and the
//! JSON description only, with a forward pass written here in plain Rust (no burn, no ppo
//! types), must reproduce the trained policy's deterministic actions.

mod common;

use common::{p, run_cli};
use serde_json::Value;
use std::path::Path;

/// A policy read from an export directory, knowing only the documented format.
struct Exported {
    json: Value,
    layers: Vec<(Vec<f64>, Vec<f64>, usize, usize)>,
}

impl Exported {
    fn load(dir: &Path) -> Exported {
        let json: Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("policy.json")).unwrap())
                .unwrap();
        let bytes = std::fs::read(dir.join(json["weights"].as_str().unwrap())).unwrap();
        let tensors = safetensors::SafeTensors::deserialize(&bytes).unwrap();
        let read = |name: &str, shape: &[usize]| -> Vec<f64> {
            let t = tensors.tensor(name).unwrap();
            assert_eq!(t.dtype(), safetensors::Dtype::F32);
            assert_eq!(t.shape(), shape, "{name}");
            t.data()
                .chunks_exact(4)
                .map(|c| f64::from(f32::from_le_bytes(c.try_into().unwrap())))
                .collect()
        };
        let layers = json["network"]["layers"]
            .as_array()
            .unwrap()
            .iter()
            .map(|l| {
                let (inputs, outputs) = (
                    l["inputs"].as_u64().unwrap() as usize,
                    l["outputs"].as_u64().unwrap() as usize,
                );
                (
                    read(l["weight"].as_str().unwrap(), &[outputs, inputs]),
                    read(l["bias"].as_str().unwrap(), &[outputs]),
                    inputs,
                    outputs,
                )
            })
            .collect();
        Exported { json, layers }
    }

    /// The recipe of the description, step by step.
    fn act(&self, obs: &[f32]) -> Vec<f64> {
        let mut x: Vec<f64> = obs.iter().map(|&v| f64::from(v)).collect();
        let norm = &self.json["observation"]["normalization"];
        if !norm.is_null() {
            let clip = norm["clip"].as_f64().unwrap();
            let eps = norm["epsilon"].as_f64().unwrap();
            for (i, v) in x.iter_mut().enumerate() {
                let mean = norm["mean"][i].as_f64().unwrap();
                let var = norm["var"][i].as_f64().unwrap();
                *v = ((*v - mean) / (var + eps).sqrt()).clamp(-clip, clip);
            }
        }
        let activation = self.json["network"]["activation"].as_str().unwrap();
        for (k, (w, b, inputs, outputs)) in self.layers.iter().enumerate() {
            let y: Vec<f64> = (0..*outputs)
                .map(|o| b[o] + (0..*inputs).map(|i| w[o * inputs + i] * x[i]).sum::<f64>())
                .collect();
            x = if k + 1 < self.layers.len() {
                y.into_iter()
                    .map(|v| match activation {
                        "tanh" => v.tanh(),
                        "relu" => v.max(0.0),
                        other => panic!("activation {other}"),
                    })
                    .collect()
            } else {
                y
            };
        }
        let action = &self.json["action"];
        let dim = action["dim"].as_u64().unwrap() as usize;
        let unit: Vec<f64> = match self.json["distribution"].as_str().unwrap() {
            "beta" => {
                let limit = self.json["network"]["logit_limit"].as_f64().unwrap();
                let softplus = |v: f64| v.clamp(-limit, limit).exp().ln_1p();
                (0..dim)
                    .map(|d| {
                        let (a, b) = (softplus(x[d]) + 1.0, softplus(x[dim + d]) + 1.0);
                        if a + b - 2.0 <= 0.0 {
                            0.5
                        } else {
                            (a - 1.0) / (a + b - 2.0)
                        }
                    })
                    .collect()
            }
            "gaussian" => x.iter().map(|m| 0.5 * (m.clamp(-1.0, 1.0) + 1.0)).collect(),
            other => panic!("distribution {other}"),
        };
        (0..dim)
            .map(|d| {
                let low = action["low"][d].as_f64().unwrap();
                let high = action["high"][d].as_f64().unwrap();
                low + unit[d] * (high - low)
            })
            .collect()
    }
}

/// Observations spread over the observation box (a fixed linear congruential sequence).
fn observations(n: usize, dim: usize, low: &[f32], high: &[f32]) -> Vec<f32> {
    let mut state = 0x2545_f491_4f6c_dd1d_u64;
    (0..n * dim)
        .map(|i| {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            let u = (state >> 40) as f32 / (1u64 << 24) as f32;
            let d = i % dim;
            low[d] + u * (high[d] - low[d])
        })
        .collect()
}

fn check_export(dir: &Path, env: &str, extra: &[&str], config: &str) {
    let run = dir.join(format!("run-{env}"));
    let export = dir.join(format!("export-{env}"));
    let config_path = dir.join(format!("{env}.toml"));
    std::fs::write(&config_path, config).unwrap();
    let mut args = vec![
        "train",
        "--env",
        env,
        "--steps",
        "2048",
        "--config",
        p(&config_path),
        "--out",
        p(&run),
        "--quiet",
    ];
    args.extend_from_slice(extra);
    run_cli(&args).unwrap();
    let said = run_cli(&["export", "--policy", p(&run), "--out", p(&export)]).unwrap();
    assert!(said.contains("exported"), "{said}");

    let exported = Exported::load(&export);
    let (policy, meta) =
        ppo::saved::Policy::load(&run.join("final"), &ppo::config::Backend::Flex.device()).unwrap();
    let dim = meta.spec.obs_dim;
    assert_eq!(exported.json["observation"]["dim"], dim);
    // The run's normaliser and activation are the ones exported (and exercised below).
    assert_eq!(
        exported.json["observation"]["normalization"].is_object(),
        meta.normalizer.is_some(),
        "{env}"
    );
    let activation = exported.json["network"]["activation"].as_str().unwrap();
    assert_eq!(activation, if env == "pendulum" { "relu" } else { "tanh" });
    assert_eq!(
        exported.json["observation"]["labels"]
            .as_array()
            .unwrap()
            .len(),
        dim
    );
    let (low, high) = if env == "pendulum" {
        (vec![-1.0, -1.0, -8.0], vec![1.0, 1.0, 8.0])
    } else {
        (vec![-1.0; dim], vec![1.0; dim])
    };
    let n = 64;
    let obs = observations(n, dim, &low, &high);
    let expected = policy.actions(&obs);
    let act_dim = meta.spec.act_dim;
    let mut spread = 0.0f64;
    for (row, want) in obs.chunks(dim).zip(expected.chunks(act_dim)) {
        let got = exported.act(row);
        for (g, w) in got.iter().zip(want) {
            assert!(
                (g - f64::from(*w)).abs() < 1e-5,
                "{env}: {got:?} vs {want:?}"
            );
            spread = spread.max((f64::from(*w) - f64::from(expected[0])).abs());
        }
    }
    // The comparison means something only if the actions vary with the observation.
    assert!(spread > 1e-3, "{env}: actions barely vary ({spread})");
}

#[test]
fn exported_policies_reproduce_the_deterministic_actions() {
    let dir = tempfile::tempdir().unwrap();
    // A tanh Beta policy with observation normalisation, and a Gaussian one with ReLU.
    check_export(
        dir.path(),
        "footstep2d",
        &["--obstacles"],
        "n_envs = 4\nn_steps = 256\nbatch_size = 256\nn_epochs = 4\nlearning_rate = 0.003\n\
         normalize = true\nactivation_fn = \"tanh\"\n",
    );
    check_export(
        dir.path(),
        "pendulum",
        &[],
        "n_envs = 4\nn_steps = 256\nbatch_size = 256\nn_epochs = 4\nlearning_rate = 0.003\n\
         distribution = \"gaussian\"\nactivation_fn = \"relu\"\nnormalize = false\n",
    );
}
