"""Writes optuna_rdb_example_v5.1.0.db: the study of optuna_journal_example_v5.1.0.log copied by
Optuna 5.1 itself into its RDB storage (SQLite), so that the SQL storage can be checked against
a database Optuna wrote. Run with Optuna 5.1.0 installed: python3 make_rdb_example.py"""
import os

import optuna
from optuna.storages import JournalStorage
from optuna.storages.journal import JournalFileBackend

assert optuna.__version__ == "5.1.0", optuna.__version__
here = os.path.dirname(os.path.abspath(__file__))
out = os.path.join(here, "optuna_rdb_example_v5.1.0.db")
if os.path.exists(out):
    os.remove(out)
journal = JournalStorage(JournalFileBackend(os.path.join(here, "optuna_journal_example_v5.1.0.log")))
optuna.copy_study(
    from_study_name="tiny-ppo",
    from_storage=journal,
    to_storage=f"sqlite:///{out}",
)
study = optuna.load_study(study_name="tiny-ppo", storage=f"sqlite:///{out}")
print(len(study.trials), "trials:", [t.state.name for t in study.trials])
