"""The results store's two-stage recipe (imitation pre-training, then each agent's own run) and the
training plan behind `make paper RETRAIN=1`."""
import json
from pathlib import Path

import papermill as pm
import pytest

from speedpaper import layout, results
from speedpaper.checkpoint import load_checkpoint

NOTEBOOKS = Path(__file__).resolve().parent.parent / "notebooks"


def test_paper_agents_warm_start_from_the_shared_imitation_run():
    pre = results.agent_config(results.PRETRAIN, "paper")
    assert (pre.speed_ratio, pre.baseline, pre.speeds, pre.epochs, pre.init_from) == (
        0.0, True, (layout.ROOT_SPEED,), 1310, None)
    for name in ("optimal", "random", "baseline", "ratio_0.2"):
        cfg = results.agent_config(name, "paper")
        assert cfg.init_from == "runs/paper/imitation_1.25/checkpoint.pt" and cfg.epochs == 1880, name
        assert results.needs_pretrain(cfg, "paper")
    # the paper's single-stage recipe stays one keyword away
    single = results.agent_config("optimal", "paper", init_from=None)
    assert single.init_from is None and not results.needs_pretrain(single, "paper")
    assert results.agent_config("random", "paper").curriculum == "random"
    assert results.agent_config("baseline", "paper").baseline and not results.agent_config("optimal", "paper").baseline


def test_paper_agents_cover_every_notebook_default():
    """`make paper RETRAIN=1` trains results.PAPER_AGENTS; each agent a notebook asks for by default is there."""
    wanted = set()
    for nb in sorted(NOTEBOOKS.glob("0*.ipynb")):
        params = {k: v["default"] for k, v in pm.inspect_notebook(str(nb)).items()}
        for key, text in params.items():
            if key.endswith("_agent") or key == "agent_name":
                wanted.add(json.loads(text))
            elif key == "snapshot_agents":
                wanted.update(json.loads(text))
            elif key == "ratios":
                wanted.update(results.ratio_name(r) for r in json.loads(text))
    assert wanted >= {"optimal", "random", "baseline", "ratio_0.0", "ratio_0.8"}
    canon = {results.canonical_agent(n) for n in results.PAPER_AGENTS}
    assert {results.canonical_agent(n) for n in wanted} <= canon


def test_smoke_agent_trains_its_pretraining_first_then_reuses_both(tmp_path, monkeypatch):
    monkeypatch.setattr(results, "ROOT", tmp_path)
    monkeypatch.chdir(tmp_path)   # init_from is relative to the project root
    plan = results.training_plan(["optimal", "ratio_0.5"], "smoke")
    assert plan == [(results.PRETRAIN, 2), ("optimal", 2)]

    ticks = []
    trained = results.train_agents(["optimal", "ratio_0.5"], "smoke", progress=False, out=ticks.append)
    assert trained == plan and "2 runs, 4 epochs to go" in ticks[0]

    pre_dir = tmp_path / "build/smoke-agents" / results.PRETRAIN
    run_dir = tmp_path / "build/smoke-agents/optimal"
    meta = json.loads((run_dir / "meta.json").read_text())
    assert meta["warm_start"]["path"] == "build/smoke-agents/imitation_1.25/checkpoint.pt"
    assert meta["warm_start"]["epoch"] == 2 and meta["warm_start"]["loaded"] == ["policy", "critic", "vail"]
    assert load_checkpoint(pre_dir / "checkpoint.pt")["config"]["speeds"] == [layout.ROOT_SPEED]
    assert load_checkpoint(run_dir / "checkpoint.pt")["epoch"] == 2

    assert results.training_plan(["optimal"], "smoke") == []
    calls = []
    monkeypatch.setattr(results, "_open_agent_run", lambda *a: calls.append(a) or (None, run_dir, "done"))
    agent = results.get_agent("optimal", "smoke", progress=False)
    assert agent.epoch == 2 and len(calls) == 1
    # the budget counts both stages: 2 epochs x 400 steps each
    assert (agent.env_steps, agent.warm_start_env_steps, agent.total_env_steps) == (800, 800, 1600)

    # a shipped export finds the same record in its <name>.json (run_meta, as tools/ship_agent.py writes it)
    from speedpaper import pretrained

    shipped = tmp_path / "shipped"
    shipped.mkdir()
    (shipped / "optimal.pt").write_bytes((run_dir / "policy.pt").read_bytes())
    (shipped / "optimal.json").write_text(json.dumps({"run_meta": (run_dir / "meta.json").read_text()}))
    assert pretrained.load_file(shipped / "optimal.pt").total_env_steps == 1600
    (shipped / "optimal.json").write_text("{not json")
    with pytest.raises(Exception, match="optimal.json: unreadable run metadata"):
        pretrained.load_file(shipped / "optimal.pt")


def test_stale_smoke_run_is_replaced_but_paper_run_is_kept(tmp_path, monkeypatch):
    from speedpaper.checkpoint import CheckpointError, save_checkpoint

    monkeypatch.setattr(results, "ROOT", tmp_path)
    other = results.agent_config("random", "smoke").to_json()
    for prof in ("smoke", "paper"):
        d = results.run_dir_of("optimal", prof)
        d.mkdir(parents=True)
        save_checkpoint(d / "checkpoint.pt", {"config": other, "epoch": 1})
    _, _, state = results._open_agent_run("optimal", "smoke", {})
    assert state == "new" and not results.run_dir_of("optimal", "smoke").exists()
    with pytest.raises(CheckpointError, match="different configuration"):
        results.training_plan(["optimal"], "paper")
    assert (results.run_dir_of("optimal", "paper") / "checkpoint.pt").exists()
    # the notebooks' notice still estimates the time when such a run is in the way
    assert results.training_hours_estimate("optimal", "paper") == pytest.approx(
        (1880 + 1310) * results.SECONDS_PER_EPOCH / 3600)
