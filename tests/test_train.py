"""Training loop: learning signal, determinism, kill-and-resume exactness, checkpoint errors."""
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
import torch

from speedpaper.checkpoint import CheckpointError, load_checkpoint
from speedpaper.reference import builtin_reference
from speedpaper.train import TrainConfig, open_run, train

sys.path.insert(0, str(Path(__file__).parent))
from helpers_train import tiny_config  # noqa: E402


def _weights(trainer):
    return {k: v.clone() for k, v in trainer.policy.state_dict().items() if isinstance(v, torch.Tensor)}


def test_same_seed_same_weights(tmp_path, reference_expert):
    ref = builtin_reference()
    a = train(tiny_config(epochs=2), tmp_path / "a", progress=False, expert=reference_expert, reference=ref)
    b = train(tiny_config(epochs=2), tmp_path / "b", progress=False, expert=reference_expert, reference=ref)
    for k, v in _weights(a).items():
        assert torch.equal(v, _weights(b)[k]), k
    c = train(tiny_config(epochs=2, seed=4), tmp_path / "c", progress=False, expert=reference_expert, reference=ref)
    assert not torch.equal(_weights(a)["log_std"], _weights(c)["log_std"])


def test_run_directory_contents(tmp_path, reference_expert):
    cfg = tiny_config(epochs=2)
    train(cfg, tmp_path / "run", progress=False, expert=reference_expert, reference=builtin_reference())
    run = tmp_path / "run"
    assert json.loads((run / "config.json").read_text()) == cfg.to_json()
    meta = json.loads((run / "meta.json").read_text())
    assert meta["seed"] == cfg.seed and meta["versions"]["torch"] and "git" in meta
    assert meta["differences_from_paper"] == cfg.differences_from_paper() and meta["differences_from_paper"]
    assert meta["deviations"] == list(cfg.deviations)
    rows = (run / "log.csv").read_text().strip().splitlines()
    assert len(rows) == 3 and rows[0].startswith("epoch,target_speed")
    state = load_checkpoint(run / "policy.pt")
    assert state["epoch"] == 2 and "policy" in state


def test_short_run_learns(tmp_path, reference_expert):
    """Over its first epochs the discriminator gets better at telling policy from expert states and the
    episodes get longer (the policy learns to stay up); a real change, not timing."""
    cfg = tiny_config(epochs=10, steps_per_epoch=400, steps_per_fit=200, disc_batch=200, disc_lr=3e-3,
                      disc_every=1, speed_ratio=0.5, curriculum="fixed", disc_hidden=(64, 32), z_dim=16)
    trainer = open_run(cfg, tmp_path / "learn", expert=reference_expert, reference=builtin_reference())
    rows = []
    while trainer.epoch < cfg.epochs:
        rows.append(trainer.run_epoch())
    trainer.envs.close()
    acc = lambda r: 0.5 * (r["disc_acc_policy"] + r["disc_acc_expert"])  # noqa: E731
    first, last = rows[:2], rows[-2:]
    assert np.mean([acc(r) for r in last]) > np.mean([acc(r) for r in first]) + 0.1
    assert np.mean([r["ep_length"] for r in last]) > np.mean([r["ep_length"] for r in first]) + 0.5


def test_resume_after_sigkill_matches_uninterrupted(tmp_path, reference_expert):
    cfg = tiny_config(epochs=6, checkpoint_every=2)
    ref = builtin_reference()
    full = train(cfg, tmp_path / "full", progress=False, expert=reference_expert, reference=ref)

    run_dir = tmp_path / "killed"
    script = textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(Path(__file__).parent)!r})
        from conftest import ReferenceExpert
        from helpers_train import tiny_config
        from speedpaper.reference import builtin_reference
        from speedpaper.train import train
        train(tiny_config(epochs=6, checkpoint_every=2), {str(run_dir)!r}, progress=False,
              expert=ReferenceExpert(), reference=builtin_reference())
    """)
    proc = subprocess.Popen([sys.executable, "-c", script])
    log = run_dir / "log.csv"
    deadline = time.time() + 120
    while time.time() < deadline:  # kill once epoch 3 is logged: after the epoch-2 checkpoint
        if log.exists() and len(log.read_text().strip().splitlines()) >= 4:
            break
        time.sleep(0.01)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert load_checkpoint(run_dir / "checkpoint.pt")["epoch"] in (2, 4)

    resumed = train(cfg, run_dir, resume=True, progress=False, expert=reference_expert, reference=ref)
    for k, v in _weights(full).items():
        assert torch.equal(v, _weights(resumed)[k]), k
    for k, v in full.critic.state_dict().items():
        if isinstance(v, torch.Tensor):
            assert torch.equal(v, resumed.critic.state_dict()[k]), k
    epochs = [int(r.split(",")[0]) for r in log.read_text().strip().splitlines()[1:]]
    assert epochs == [1, 2, 3, 4, 5, 6]


def test_checkpoint_errors(tmp_path, reference_expert):
    ref = builtin_reference()
    run = tmp_path / "run"
    train(tiny_config(epochs=2), run, progress=False, expert=reference_expert, reference=ref)
    with pytest.raises(CheckpointError, match="already holds a run"):
        open_run(tiny_config(epochs=2), run, expert=reference_expert, reference=ref)
    with pytest.raises(CheckpointError, match="different configuration.*speed_ratio"):
        open_run(tiny_config(epochs=2, speed_ratio=0.3), run, resume=True, expert=reference_expert, reference=ref)
    (run / "checkpoint.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(CheckpointError, match="corrupt or unreadable"):
        open_run(tiny_config(epochs=2), run, resume=True, expert=reference_expert, reference=ref)
    with pytest.raises(CheckpointError, match="not found"):
        open_run(tiny_config(epochs=2), tmp_path / "nothing", resume=True, expert=reference_expert, reference=ref)


def test_config_validation():
    with pytest.raises(ValueError, match="speed_ratio"):
        TrainConfig(speed_ratio=1.5)
    with pytest.raises(ValueError, match="curriculum"):
        TrainConfig(curriculum="zigzag")
    with pytest.raises(ValueError, match="multiple of num_envs"):
        TrainConfig(num_envs=7)
    with pytest.raises(ValueError, match="unknown keys"):
        TrainConfig.from_json({"speed_ratoi": 0.5})
    with pytest.raises(ValueError, match="disc_features"):
        TrainConfig(disc_features="velocities")


def test_positions_only_discriminator_ignores_velocities(tmp_path, reference_expert):
    """disc_features="positions": D has one input per observed position, the states it scores hold no velocity
    (its reward does not change when only the velocities change), and the setting is listed as a difference
    from the paper."""
    from speedpaper import layout

    cfg = tiny_config(epochs=1, disc_features="positions")
    trainer = open_run(cfg, tmp_path / "pos", expert=reference_expert, reference=builtin_reference())
    trainer.run_epoch()
    trainer.envs.close()
    n_pos = len(layout.OBSERVED_QPOS)
    assert trainer.vail.discriminator.state_dim == n_pos
    assert list(trainer.disc_index) == list(range(n_pos))
    states = reference_expert.states(reference_expert.speeds[0])[:50]
    jittered = states.copy()
    jittered[:, n_pos:] += 5.0                                    # velocities only
    g1, g2 = torch.Generator().manual_seed(0), torch.Generator().manual_seed(0)
    r1 = trainer.vail.reward(states[:, trainer.disc_index], g1)
    r2 = trainer.vail.reward(jittered[:, trainer.disc_index], g2)
    np.testing.assert_array_equal(r1, r2)
    assert cfg.differences_from_paper()["disc_features"] == {"paper": "all", "run": "positions"}


def test_non_finite_stops_with_clear_message(tmp_path, reference_expert):
    from speedpaper.train import TrainingDiverged

    cfg = tiny_config(epochs=4)
    trainer = open_run(cfg, tmp_path / "nan", expert=reference_expert, reference=builtin_reference())
    trainer.run_epoch()
    trainer.run_epoch()
    trainer.save()
    good = {k: v.clone() for k, v in load_checkpoint(tmp_path / "nan" / "checkpoint.pt")["policy"].items()}
    with torch.no_grad():
        for p in trainer.critic.parameters():
            p.fill_(float("nan"))
    with pytest.raises(TrainingDiverged, match="non-finite.*last good checkpoint \\(epoch 2\\)"):
        trainer.run()
    kept = load_checkpoint(tmp_path / "nan" / "checkpoint.pt")
    assert kept["epoch"] == 2
    for k, v in good.items():
        assert torch.equal(v, kept["policy"][k])


def test_quick_evaluation_reports_imitation_error():
    """The per-epoch evaluation gives a finite joint RMSE when strides exist, NaN when none does."""
    from speedpaper import pretrained
    from speedpaper.evaluate import quick_evaluation

    agent = pretrained.load("optimal")
    cfg = TrainConfig(horizon=300, physics="fast")
    phase = np.linspace(0, 2 * np.pi, 101)
    truth = {1.25: {j: 20 * np.sin(phase + k) for k, j in enumerate(("hip_flexion", "knee_angle", "ankle_angle"))}}
    # a few seeds at a slow speed: the shipped agent's strides are often shorter than the 60-step minimum
    slow = {0.75: truth[1.25]}
    runs = [quick_evaluation(agent.policy, 0.75, TrainConfig(horizon=400, physics="fast"), None, seed=s, episodes=2,
                             ground_truth=slow) for s in range(3)]
    rmse = np.array([r["eval_joint_rmse"] for r in runs])
    assert np.isfinite(rmse).any() and (rmse[np.isfinite(rmse)] > 1.0).all()
    walking = quick_evaluation(agent.policy, 1.25, cfg, None, seed=0, episodes=2, ground_truth=truth)
    assert walking["eval_lateral_speed"] >= 0.0 and "eval_joint_rmse" in walking
    short = quick_evaluation(agent.policy, 1.25, TrainConfig(horizon=50, physics="fast"), None, episodes=2,
                             ground_truth=truth)
    assert np.isnan(short["eval_joint_rmse"])
    assert "eval_joint_rmse" not in quick_evaluation(agent.policy, 1.25, cfg, None, episodes=1)


def test_evaluate_command_line(capsys):
    from speedpaper.evaluate import main

    assert main(["speedpaper/pretrained/optimal.pt", "--trials", "1", "--episodes", "1", "--speeds", "0.85",
                 "1.25", "--horizon", "150"]) == 0
    out = capsys.readouterr().out
    assert "epoch" in out and "speed_rmse" in out and "1.25" in out
    assert "stride_time_s" in out and "truth_rom_hip_flexion" in out and "truth_stride_time_s" in out


def test_differences_from_paper_lists_changed_settings_only():
    assert TrainConfig(num_envs=1).differences_from_paper() == {}
    cfg = TrainConfig(num_envs=1, lr_beta=1e-2, std0=0.2, speed_ratio=0.1, curriculum="random", seed=3,
                      eval_every=10)
    assert cfg.differences_from_paper() == {"lr_beta": {"paper": 1e-5, "run": 1e-2},
                                            "std0": {"paper": 0.5, "run": 0.2}}


def test_command_line_keeps_the_config_files_deviations(tmp_path, monkeypatch):
    import speedpaper.train as train_module

    seen = {}
    monkeypatch.setattr(train_module, "train", lambda cfg, run_dir, **kw: seen.update(cfg=cfg))
    cfg = tiny_config(epochs=1).to_json()
    cfg["deviations"] = ["a documented reason"]
    (tmp_path / "c.json").write_text(json.dumps(cfg))
    assert train_module.main(["--config", str(tmp_path / "c.json"), "--run-dir", str(tmp_path / "r")]) == 0
    assert seen["cfg"].deviations == ("a documented reason",)


def test_warm_start_copies_the_networks_and_records_it(tmp_path, reference_expert):
    ref = builtin_reference()
    a = train(tiny_config(epochs=2), tmp_path / "a", progress=False, expert=reference_expert, reference=ref)
    cfg = tiny_config(epochs=1, seed=7, speed_ratio=0.1, init_from=str(tmp_path / "a" / "checkpoint.pt"))
    b = open_run(cfg, tmp_path / "b", expert=reference_expert, reference=ref)
    for k, v in _weights(a).items():
        assert torch.equal(v, _weights(b)[k]), k
    for k, v in a.critic.state_dict().items():
        if isinstance(v, torch.Tensor):
            assert torch.equal(v, b.critic.state_dict()[k]), k
    assert float(b.vail.beta) == float(a.vail.beta)
    assert b.epoch == 0 and b.env_steps == 0
    meta = json.loads((tmp_path / "b" / "meta.json").read_text())
    assert meta["warm_start"]["epoch"] == 2 and meta["warm_start"]["loaded"] == ["policy", "critic", "vail"]
    b.run(progress=False)
    assert not torch.equal(_weights(a)["log_std"], _weights(b)["log_std"])

    # an exported policy warm-starts the policy only
    c = open_run(tiny_config(epochs=1, init_from=str(tmp_path / "a" / "policy.pt")), tmp_path / "c",
                 expert=reference_expert, reference=ref)
    assert json.loads((tmp_path / "c" / "meta.json").read_text())["warm_start"]["loaded"] == ["policy"]
    c.envs.close()

    wrong = tiny_config(epochs=1, policy_hidden=(8,), init_from=str(tmp_path / "a" / "checkpoint.pt"))
    with pytest.raises(CheckpointError, match="policy_hidden"):
        open_run(wrong, tmp_path / "d", expert=reference_expert, reference=ref)
    assert not (tmp_path / "d").exists()
