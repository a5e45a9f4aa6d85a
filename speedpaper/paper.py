"""``make paper``: run notebooks 01-05 headlessly with papermill and publish their figures and tables.

Each notebook writes into a staging folder; only when every notebook has succeeded are the outputs moved
into ``figures/`` (one rename per file), so a failing cell leaves the previous figures untouched. A failure
names the notebook, the cell and the error. Executed copies go to ``notebooks/executed/``.

    python -m speedpaper.paper [--profile paper|smoke] [--retrain] [--only 01 03]
"""
from __future__ import annotations

import argparse
import os
import shutil
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOKS = ("01_synthetic_data", "02_curriculum", "03_reward_sweep", "04_baseline_vs_optimal", "05_kinetics")


def output_dir(profile: str) -> Path:
    """Where a notebook writes by default: ``figures/`` for the paper profile, ``build/figures-smoke`` else."""
    return ROOT / ("figures" if profile == "paper" else "build/figures-smoke")


def run(profile: str = "paper", retrain: bool = False, only=None, figures: Path | None = None,
        notebook_dir: Path | None = None, notebooks=NOTEBOOKS, build_dir: Path | None = None) -> int:
    """Run ``notebooks`` (names in ``notebook_dir``, default ``notebooks/``) and publish into ``figures``.
    Returns 0, or 1 after naming the failed notebook and cell (``figures`` then stays as it was)."""
    import papermill as pm

    figures = Path(figures or output_dir(profile))
    notebook_dir = Path(notebook_dir or ROOT / "notebooks")
    build_dir = Path(build_dir or ROOT / "build")
    staging = build_dir / f"staging-{profile}"
    executed = notebook_dir / "executed"
    shutil.rmtree(staging, ignore_errors=True)
    staging.mkdir(parents=True)
    executed.mkdir(parents=True, exist_ok=True)
    names = [n for n in notebooks if not only or any(n.startswith(o) for o in only)]
    if retrain and any(not n.startswith("01") for n in names):  # agents first: a bar each, an overall ETA
        from . import results

        results.train_agents(results.PAPER_AGENTS, profile)
    env_profile = os.environ.get("SPEEDPAPER_PROFILE")
    os.environ["SPEEDPAPER_PROFILE"] = profile
    try:
        for name in names:
            src = notebook_dir / f"{name}.ipynb"
            t0 = time.perf_counter()
            print(f"[paper] {name} (profile={profile}) ...", flush=True)
            try:
                pm.execute_notebook(str(src), str(executed / f"{name}.ipynb"), cwd=str(src.parent),
                                    parameters={"profile": profile, "output_dir": str(staging),
                                                "retrain": bool(retrain)},
                                    progress_bar=False, kernel_name="python3")
            except pm.PapermillExecutionError as exc:
                print(f"[paper] FAILED: notebook {name}.ipynb, cell {exc.cell_index} "
                      f"(execution count {exc.exec_count}): {exc.ename}: {exc.evalue}\n"
                      f"[paper] executed copy with the traceback: {executed / (name + '.ipynb')}\n"
                      f"[paper] figures/ left untouched", file=sys.stderr)
                return 1
            print(f"[paper] {name} done in {time.perf_counter() - t0:.0f} s", flush=True)
    finally:
        if env_profile is None:
            os.environ.pop("SPEEDPAPER_PROFILE", None)
        else:
            os.environ["SPEEDPAPER_PROFILE"] = env_profile
    figures.mkdir(parents=True, exist_ok=True)
    moved = 0
    for f in sorted(staging.rglob("*")):
        if f.is_file():
            dest = figures / f.relative_to(staging)
            dest.parent.mkdir(parents=True, exist_ok=True)
            os.replace(f, dest)
            moved += 1
    shutil.rmtree(staging, ignore_errors=True)
    print(f"[paper] {moved} files written to {figures}")
    return 0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m speedpaper.paper", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--profile", default="paper", choices=["paper", "smoke"])
    p.add_argument("--retrain", action="store_true", help="retrain every agent instead of using shipped ones")
    p.add_argument("--only", nargs="*", help="notebook number prefixes, e.g. 01 04")
    p.add_argument("--figures", help="output folder (default figures/ for paper, build/figures-smoke else)")
    args = p.parse_args(argv)
    return run(args.profile, args.retrain, args.only, args.figures)


if __name__ == "__main__":
    sys.exit(main())
