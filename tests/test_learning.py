import math

import numpy as np
import pytest
import torch

from hrcplan import learning
from hrcplan.errors import InputError


def _regression(seed=0):
    g = torch.Generator().manual_seed(seed)
    x = torch.randn(256, 3, generator=g)
    y = x @ torch.tensor([[1.0], [-2.0], [0.5]]) + 0.01 * torch.randn(256, 1, generator=g)
    return x, y


def _mse(model, batch, training):
    x, y = batch
    return (model(x) - y).square().mean()


def test_fit_learns_and_keeps_the_best_validation_epoch():
    torch.manual_seed(0)
    x, y = _regression()
    model = torch.nn.Linear(3, 1)
    before = _mse(model, (x[200:], y[200:]), False).item()
    batches = lambda epoch: [(x[i:i + 32], y[i:i + 32]) for i in range(0, 200, 32)]  # noqa: E731
    result = learning.fit(model, _mse, batches, [(x[200:], y[200:])], learning.FitSettings(epochs=40, lr=0.05))
    after = _mse(model, (x[200:], y[200:]), False).item()
    assert after < 0.01 * before
    best = min(result.history, key=lambda r: r["val_loss"])
    assert result.best_epoch == best["epoch"] and math.isclose(after, best["val_loss"], rel_tol=1e-5)


def test_fit_stops_early_without_validation_gains():
    x, y = _regression()
    model = torch.nn.Linear(3, 1)
    frozen = lambda m, b, training: _mse(m, b, training) * 0 + 1.0 + 0 * sum(p.sum() for p in m.parameters())  # noqa: E731
    result = learning.fit(model, frozen, lambda e: [(x, y)], [(x, y)], learning.FitSettings(epochs=50, patience=3))
    assert len(result.history) == 4 and result.best_epoch == 1


def test_checkpoint_round_trip_and_validation(tmp_path):
    model = torch.nn.Linear(3, 2)
    path = learning.save_checkpoint(tmp_path / "m.pt", "test/1", model, {"inputs": 3, "outputs": 2}, {"seed": 4})
    build = lambda c: torch.nn.Linear(c["inputs"], c["outputs"])  # noqa: E731
    back, config, meta = learning.load_checkpoint(path, "test/1", build)
    torch.testing.assert_close(back.weight, model.weight)
    assert config == {"inputs": 3, "outputs": 2} and meta == {"seed": 4}
    with pytest.raises(InputError, match="schema"):
        learning.load_checkpoint(path, "other/1", build)
    with pytest.raises(InputError, match="shape"):
        learning.load_checkpoint(path, "test/1", lambda c: torch.nn.Linear(4, 2))
    with pytest.raises(TypeError, match="JSON"):
        learning.save_checkpoint(tmp_path / "x.pt", "test/1", model, {"a": object()})
    torch.save({"schema": "test/1"}, tmp_path / "partial.pt")
    with pytest.raises(InputError, match="missing config"):
        learning.load_checkpoint(tmp_path / "partial.pt", "test/1", build)


def test_model_card_has_command_seed_hashes_and_tables(tmp_path):
    data = tmp_path / "d.npz"
    np.savez(data, x=np.arange(3))
    card = {"title": "t", "summary": "s", "command": "hrcplan train x --seed 3", "seed": 3,
            "data": [learning.file_record(data, windows=10)],
            "tables": [{"title": "Scores", "columns": ["method", "ADE m"], "rows": [["model", 0.123456], ["zero", None]]}],
            "acknowledgements": ["thanks"]}
    path = learning.write_model_card(tmp_path / "card.md", card)
    text = path.read_text()
    assert "hrcplan train x --seed 3" in text and "- seed: 3" in text
    assert card["data"][0]["sha256"][:16] in text and "windows 10" in text
    assert "| model | 0.1235 |" in text and "| zero | n/a |" in text and "thanks" in text


def test_a_cosine_schedule_decays_the_learning_rate_to_zero_over_the_epochs():
    x, y = _regression()
    batches = lambda epoch: [(x[:200], y[:200])]  # noqa: E731
    settings = learning.FitSettings(epochs=8, lr=0.1, patience=100, schedule="cosine")
    result = learning.fit(torch.nn.Linear(3, 1), _mse, batches, [(x[200:], y[200:])], settings)
    lrs = [row["lr"] for row in result.history]
    assert lrs == pytest.approx([0.05 * (1 + math.cos(math.pi * e / 8)) for e in range(1, 9)], abs=1e-12)
    with pytest.raises(ValueError, match="schedule"):
        learning.fit(torch.nn.Linear(3, 1), _mse, batches, [(x, y)], learning.FitSettings(schedule="step"))


def test_validation_weights_pick_the_epoch_by_the_weighted_batches_and_history_has_each_labels_loss():
    x, y = _regression()
    val = [(x[200:], y[200:]), (x[200:], -y[200:])]  # the second batch gets worse as the first gets better
    batches = lambda epoch: [(x[:200], y[:200])]  # noqa: E731
    settings = learning.FitSettings(epochs=5, lr=0.05, patience=100, val_weights=(1.0, 0.0), val_labels=("a", "b"))
    result = learning.fit(torch.nn.Linear(3, 1), _mse, batches, val, settings)
    for row in result.history:
        assert row["val_loss"] == pytest.approx(row["val_by"]["a"])
    assert result.history[-1]["val_by"]["b"] > result.history[0]["val_by"]["b"]
    assert result.best_epoch == 5  # the unweighted mean would not pick the last epoch
    assert min(result.history, key=lambda r: r["val_by"]["a"] + r["val_by"]["b"])["epoch"] != 5
    with pytest.raises(ValueError, match="one entry per validation batch"):
        learning.fit(torch.nn.Linear(3, 1), _mse, batches, val, learning.FitSettings(val_weights=(1.0,)))
