"""Optuna's TPESampler with its defaults on the test functions of `cli bench tpe`.

The reference for `cli bench tpe`: the same functions, trials per seed and seeds, and the
median regret (best value less the known minimum) over the seeds. Run it with Optuna 5.1:

    python3 -m venv /tmp/optuna && /tmp/optuna/bin/pip install optuna==5.1.0
    /tmp/optuna/bin/python docs/hpo/optuna-tpe-bench.py --function hartmann6 --seeds 200

It prints one line per seed, then the median regret of all seeds and of each block of 20.
"""
import argparse
import math
import statistics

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


FUNCTIONS = {
    "branin": (branin, 0.397887357729738),
    "hartmann6": (hartmann6, -3.322368011415515),
}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--function", choices=sorted(FUNCTIONS), default="branin")
    parser.add_argument("--trials", type=int, default=100)
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--first-seed", type=int, default=0)
    args = parser.parse_args()
    objective, minimum = FUNCTIONS[args.function]
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    regrets = []
    for seed in range(args.first_seed, args.first_seed + args.seeds):
        study = optuna.create_study(sampler=optuna.samplers.TPESampler(seed=seed))
        study.optimize(objective, n_trials=args.trials)
        regrets.append(study.best_value - minimum)
        print(f"seed {seed}: best {study.best_value:.6f} regret {regrets[-1]:.6f}", flush=True)
    print(f"optuna {optuna.__version__}, {args.function}, {args.trials} trials, "
          f"{args.seeds} seeds: median regret {statistics.median(regrets):.4f}")
    for start in range(0, len(regrets), 20):
        block = regrets[start:start + 20]
        first = args.first_seed + start
        print(f"  seeds {first}-{first + len(block) - 1}: median regret {statistics.median(block):.4f}")


if __name__ == "__main__":
    main()
