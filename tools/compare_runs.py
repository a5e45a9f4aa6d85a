"""Learning curves of several training runs side by side, as block means over the same epochs.

    python tools/compare_runs.py training/optimal_std0.2 runs/optimal_std0.2_ic0.5 [--block 100] [--columns ...]

Reads each run's ``log.csv`` (one row per epoch, written by ``speedpaper.train``), keeps the epochs that every
run has reached (so the runs are compared at equal training budgets), and prints per run the mean of each column
over blocks of ``--block`` epochs. ``eval_joint_rmse`` is in degrees (the training-time evaluation at that epoch's
target speed; NaN without a valid stride), lengths in control steps (0.01 s), speeds in m/s.
"""
import argparse
import sys
from pathlib import Path

import pandas as pd

DEFAULT_COLUMNS = ("ep_length", "fall_rate", "r_disc", "disc_acc_policy", "disc_kl", "beta", "entropy",
                   "eval_length", "eval_joint_rmse", "eval_speed")


def block_means(log: pd.DataFrame, columns, block: int, last_epoch: int) -> pd.DataFrame:
    """Mean of ``columns`` over epochs 1..block, block+1..2*block, ... up to ``last_epoch``; index = block start."""
    missing = [c for c in columns if c not in log]
    if missing:
        raise ValueError(f"log.csv has no column(s) {missing}; expected some of {list(log.columns)}")
    kept = log[log["epoch"] <= last_epoch]
    first = (kept["epoch"] - 1) // block * block + 1
    return kept.groupby(first.rename("epochs_from"))[list(columns)].mean()


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", nargs="+", help="run directories holding log.csv")
    p.add_argument("--block", type=int, default=100, help="epochs per block (default 100)")
    p.add_argument("--columns", nargs="+", default=list(DEFAULT_COLUMNS))
    p.add_argument("--all-epochs", action="store_true", help="do not cut the runs to the shortest one")
    args = p.parse_args(argv)
    if args.block < 1:
        p.error("--block: expected a positive number of epochs")
    logs = {}
    for run in args.runs:
        path = Path(run) / "log.csv"
        if not path.exists():
            p.error(f"{path}: no such file (expected a training run directory)")
        logs[run] = pd.read_csv(path)
    last = max(int(d["epoch"].max()) for d in logs.values()) if args.all_epochs else \
        min(int(d["epoch"].max()) for d in logs.values())
    pd.set_option("display.width", 250)
    for run, log in logs.items():
        print(f"# {run}: epochs 1..{min(last, int(log['epoch'].max()))} of {int(log['epoch'].max())}")
        print(block_means(log, args.columns, args.block, last).round(3).to_string())
    return 0


if __name__ == "__main__":
    sys.exit(main())
