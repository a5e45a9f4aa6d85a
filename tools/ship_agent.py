"""Ship a training run's latest policy as a named pretrained agent, and keep its checkpoint for resuming.

    python tools/ship_agent.py runs/optimal optimal [--keep-checkpoint]

Writes ``speedpaper/pretrained/<name>.pt`` (the exported policy) and ``<name>.json`` (budget reached: epoch,
env steps, wall time; config; git revision of the run), and with ``--keep-checkpoint`` copies
``checkpoint.pt``, ``config.json``, ``meta.json`` and ``log.csv`` to ``training/<name>/`` so a later session
resumes the run exactly (``cp -r training/<name> runs/<name>`` then ``--resume``).
"""
import argparse
import csv
import shutil
import sys
from pathlib import Path

from speedpaper.checkpoint import load_checkpoint, write_json
from speedpaper.pretrained import HERE, load_file
from speedpaper.train import TrainConfig

ROOT = Path(__file__).resolve().parent.parent


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run_dir")
    p.add_argument("name")
    p.add_argument("--keep-checkpoint", action="store_true")
    args = p.parse_args(argv)
    run = Path(args.run_dir)
    ckpt = load_checkpoint(run / "checkpoint.pt")
    agent = load_file(run / "policy.pt", args.name)  # validates the export
    if agent.epoch != int(ckpt["epoch"]):
        print(f"error: {run}/policy.pt is from epoch {agent.epoch} but checkpoint.pt from {ckpt['epoch']}",
              file=sys.stderr)
        return 2
    with open(run / "log.csv", newline="") as fh:
        rows = [r for r in csv.DictReader(fh) if int(r["epoch"]) <= agent.epoch]
    last = rows[-1]
    shutil.copyfile(run / "policy.pt", HERE / f"{args.name}.pt")
    meta = load_checkpoint(run / "policy.pt")
    write_json(HERE / f"{args.name}.json", {
        "name": args.name, "epoch": agent.epoch, "epochs_planned": agent.config["epochs"],
        "env_steps": agent.env_steps, "training_wall_s": float(last["wall_s"]),
        "last_epoch_log": last, "config": meta["config"],
        "differences_from_paper": TrainConfig.from_json(meta["config"]).differences_from_paper(),
        "run_meta": (run / "meta.json").read_text() if (run / "meta.json").exists() else None})
    if args.keep_checkpoint:
        dest = ROOT / "training" / args.name
        dest.mkdir(parents=True, exist_ok=True)
        for f in ("checkpoint.pt", "config.json", "meta.json", "policy.pt"):
            shutil.copyfile(run / f, dest / f)
        with open(dest / "log.csv", "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
    print(f"shipped {args.name}: epoch {agent.epoch}/{agent.config['epochs']}, {agent.env_steps} env steps")
    return 0


if __name__ == "__main__":
    sys.exit(main())
