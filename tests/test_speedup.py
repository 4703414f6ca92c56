"""``bench --training-speedup``: every way of running trains the same, measured in one run."""

from __future__ import annotations

import pytest

from had_lightning.bench.commands import merge_training_speedup
from had_lightning.bench.training.ways_of_running import BASELINE, WAYS, default_way, training_speedup
from had_lightning.config import load_config

TINY = ["data.window=24", "data.batch_size=8", "agrol.latent_dim=32", "agrol.num_blocks=2", "train.compile=false"]


@pytest.mark.slow
def test_every_way_learns_the_same_from_the_same_samples():
    result = training_speedup(load_config([], TINY), ["agrol_mlp"], steps=2, rounds=1)
    ways = result["training_ways"]["agrol_mlp"]
    assert list(ways) == [w.name for w in WAYS]
    assert ways[BASELINE]["speedup"] == 1.0
    for name, way in ways.items():
        assert way["samples_per_s"] > 0 and way["step_ms"] > 0, name
        # two DDP processes of half the batch, or compiled kernels: the same loss but for rounding
        assert way["loss_rel_diff"] < 1e-3, (name, way)
    assert (ways["ddp2_eager"]["processes"], ways["ddp2_eager"]["threads"]) == (2, 1)
    assert result["training_speedup"]["agrol_mlp"] == ways[default_way("agrol_mlp")]["speedup"]


def test_default_way_follows_each_methods_experiment():
    assert default_way("had") == "ddp2_compiled"
    assert default_way("avatarposer") == "ddp2_eager"  # its experiment: compiling slows it


def test_a_methods_run_merges_into_bench_json_keeping_the_others():
    bench = {"training_ways": {"had": {"a": 1}, "agrol": {"a": 2}}, "training_speedup": {"had": 1.2, "agrol": 1.1},
             "training_speedup_setup": {"baseline": "eager_1proc", "command": "old"}}
    new = {"training_ways": {"had": {"a": 3}}, "training_speedup": {"had": 1.3},
           "training_speedup_setup": {"baseline": "eager_1proc", "command": "new"}}
    merged = merge_training_speedup(bench, new)
    assert merged["training_speedup"] == {"had": 1.3, "agrol": 1.1}
    assert merged["training_speedup_setup"]["had"]["command"] == "new"
    assert merged["training_speedup_setup"]["agrol"]["command"] == "old"


@pytest.mark.slow
def test_the_position_term_cost_runs_the_term_in_its_way():
    from had_lightning.bench.training.ways_of_running import POSITION_TERM_WAYS, position_term_cost

    result = position_term_cost(load_config([], TINY), ["agrol"], steps=2, rounds=1)["position_term_cost"]["agrol"]
    assert [w.hand_weight for w in POSITION_TERM_WAYS] == [0.0, 10.0]
    assert result["step_ms"] > 0 and result["cost"] == pytest.approx(result["step_ms_hands"] / result["step_ms"])
    # The same samples and weights: the loss with the term is the plain loss plus 10 x the wrists' error.
    assert result["loss_hands"] > result["loss"] * 1.01
