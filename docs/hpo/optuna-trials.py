"""The trials Optuna's samplers choose with a seed: the fixture of `--rng numpy`.

Runs Optuna 5.1's `TPESampler(seed=s)` and `RandomSampler(seed=s)` with their defaults on the
test functions of `cli bench tpe` (branin, hartmann6 and mixed, defined as in
`crates/hpo/src/test_functions.rs`; branin and hartmann6 come from `optuna-tpe-bench.py`),
with NumPy's argsort made stable (below), and writes every trial's parameters and value as
JSON, with the first draws of NumPy's `RandomState(s)`. The test
`crates/hpo/tests/optuna_stream.rs` checks that the library's samplers with
`RandomStream::Numpy` choose the same trials:

    python3 -m venv /tmp/optuna && /tmp/optuna/bin/pip install optuna==5.1.0
    /tmp/optuna/bin/python docs/hpo/optuna-trials.py > crates/hpo/tests/data/optuna/optuna-5.1-trials.json
"""
import importlib.util
import json
import math
import pathlib
import sys

import numpy as np
import optuna

# Branin and Hartmann-6 as the benchmark script beside this one defines them.
_bench_spec = importlib.util.spec_from_file_location(
    "optuna_tpe_bench", pathlib.Path(__file__).with_name("optuna-tpe-bench.py")
)
_bench = importlib.util.module_from_spec(_bench_spec)
_bench_spec.loader.exec_module(_bench)
branin, hartmann6 = _bench.branin, _bench.hartmann6


def mixed(trial):
    lr = trial.suggest_float("lr", 1e-5, 1.0, log=True)
    n = trial.suggest_int("n", 1, 21, step=2)
    kind = trial.suggest_categorical("kind", ["a", "b", "c"])
    penalty = {"b": 0.0, "a": 1.0, "c": 2.0}[kind]
    return (math.log10(lr) + 3.0) ** 2 + ((n - 7) / 4.0) ** 2 + penalty


FUNCTIONS = {"branin": branin, "hartmann6": hartmann6, "mixed": mixed}

# TPE gives each kernel a bandwidth from its neighbours in the sorted observations. Where two
# observations are equal (integers, grid values), which of them counts as the left one is
# NumPy's argsort's choice: its default sort orders equal values differently on different CPUs
# (on an AVX-512 machine unlike its stable sort even for 10 values), so Optuna's trials of
# discrete parameters differ between machines. The library orders equal values by trial, as
# the stable sort does; with it, Optuna's trials are the same everywhere. Continuous
# parameters are never equal, and for them this changes nothing.
_argsort = np.argsort


def _stable_argsort(a, axis=-1, kind=None, order=None, **kwargs):
    return _argsort(a, axis=axis, kind=kind or "stable", order=order, **kwargs)


np.argsort = _stable_argsort
SAMPLERS = {"tpe": optuna.samplers.TPESampler, "random": optuna.samplers.RandomSampler}


def main():
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    studies = []
    for sampler in ("tpe", "random"):
        for function, objective in FUNCTIONS.items():
            for seed in (0, 1, 7):
                study = optuna.create_study(sampler=SAMPLERS[sampler](seed=seed))
                study.optimize(objective, n_trials=40 if sampler == "tpe" else 15)
                studies.append({
                    "sampler": sampler,
                    "function": function,
                    "seed": seed,
                    "trials": [{"params": t.params, "value": t.value} for t in study.trials],
                })
    draws = {str(seed): np.random.RandomState(seed).random_sample(5).tolist() for seed in (0, 1, 7)}
    json.dump({"optuna": optuna.__version__, "numpy": np.__version__,
               "random_sample": draws, "studies": studies}, fp=sys.stdout, indent=1)


if __name__ == "__main__":
    main()
