"""Developer tools under tools/: the learning-curve comparison."""
import importlib.util
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

TOOLS = Path(__file__).resolve().parent.parent / "tools"


def _tool(name):
    spec = importlib.util.spec_from_file_location(name, TOOLS / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_compare_runs_block_means_and_equal_budgets(tmp_path, capsys):
    cr = _tool("compare_runs")
    log = pd.DataFrame({"epoch": np.arange(1, 11), "fall_rate": np.arange(10.0)})
    means = cr.block_means(log, ["fall_rate"], block=4, last_epoch=10)
    assert list(means.index) == [1, 5, 9]
    np.testing.assert_allclose(means["fall_rate"], [1.5, 5.5, 8.5])
    with pytest.raises(ValueError, match="no column.*r_disc"):
        cr.block_means(log, ["r_disc"], block=4, last_epoch=10)
    for name, n in (("long", 10), ("short", 6)):
        (tmp_path / name).mkdir()
        log.head(n).to_csv(tmp_path / name / "log.csv", index=False)
    assert cr.main([str(tmp_path / "long"), str(tmp_path / "short"), "--block", "5", "--columns", "fall_rate"]) == 0
    out = capsys.readouterr().out
    assert "epochs 1..6 of 10" in out and "epochs 1..6 of 6" in out
    assert "7.0" not in out                       # epochs past the shorter run are left out
