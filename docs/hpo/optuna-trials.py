"""The trials Optuna's samplers choose with a seed: the fixture of `--rng numpy`.

Runs Optuna 5.1's `TPESampler(seed=s)` and `RandomSampler(seed=s)` with their defaults on the
test functions of `cli bench tpe` (branin, hartmann6 and mixed, defined as in
`crates/hpo/src/test_functions.rs`), with NumPy's argsort made stable (below), and writes every
trial's parameters and value as JSON, with the first draws of NumPy's `RandomState(s)`. The test `crates/hpo/tests/optuna_stream.rs`
checks that the library's samplers with `RandomStream::Numpy` choose the same trials:

    python3 -m venv /tmp/optuna && /tmp/optuna/bin/pip install optuna==5.1.0
    /tmp/optuna/bin/python docs/hpo/optuna-trials.py > crates/hpo/tests/data/optuna/optuna-5.1-trials.json
"""
import json
import math

import numpy as np
import optuna

HARTMANN6_ALPHA = [1.0, 1.2, 3.0, 3.2]
HARTMANN6_A = [
    [10, 3, 17, 3.5, 1.7, 8],
    [0.05, 10, 17, 0.1, 8, 14],
    [3, 3.5, 1.7, 10, 17, 8],
    [17, 8, 0.05, 10, 0.1, 14],
]
HARTMANN6_P = [
    [1312, 1696, 5569, 124, 8283, 5886],
    [2329, 4135, 8307, 3736, 1004, 9991],
    [2348, 1451, 3522, 2883, 3047, 6650],
    [4047, 8828, 8732, 5743, 1091, 381],
]


def branin(trial):
    x1 = trial.suggest_float("x1", -5.0, 10.0)
    x2 = trial.suggest_float("x2", 0.0, 15.0)
    b, c, t = 5.1 / (4 * math.pi**2), 5 / math.pi, 1 / (8 * math.pi)
    return (x2 - b * x1 * x1 + c * x1 - 6) ** 2 + 10 * (1 - t) * math.cos(x1) + 10


def hartmann6(trial):
    x = [trial.suggest_float(f"x{i}", 0.0, 1.0) for i in range(6)]
    total = 0.0
    for alpha, a, p in zip(HARTMANN6_ALPHA, HARTMANN6_A, HARTMANN6_P):
        total += alpha * math.exp(-sum(ai * (xi - pi * 1e-4) ** 2 for ai, xi, pi in zip(a, x, p)))
    return -total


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
               "random_sample": draws, "studies": studies}, fp=__import__("sys").stdout, indent=1)


if __name__ == "__main__":
    main()
