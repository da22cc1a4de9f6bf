"""Batched SAC in a population: a learner's numbers do not depend on N, on its position or on the
other learners (byte-identical), resuming mid-run gives the uninterrupted run's state byte for
byte, and learners at different step counts (resumed from different units) train as alone."""

from __future__ import annotations

import pytest
import torch

from conbots_cli.board.population import PopulationBoard
from conbots_cli.errors import ConbotsError
from conbots_cli.learners.population.sac import BatchedSAC
from conbots_cli.learners.protocol import LearnerState
from conbots_cli.learners.sac import SACConfig
from conbots_cli.learners.seeds import torch_threads
from conbots_cli.tasks.environments import task_episodes

PARAMS = SACConfig(net_arch=[16, 16], batch_size=8, buffer_size=60, learning_starts=15, train_freq=2)


@pytest.fixture(autouse=True)
def one_thread():
    with torch_threads(1):
        yield


def board_of(connected: list[bool]) -> PopulationBoard:
    return PopulationBoard(connected=connected, episode_source=task_episodes("fc", offset="random"), modality="LH")


def assert_identical(a: LearnerState, b: LearnerState) -> None:
    assert a.card == b.card
    assert sorted(a.tensors) == sorted(b.tensors)
    for name, value in a.tensors.items():
        assert value.dtype == b.tensors[name].dtype and torch.equal(value, b.tensors[name]), name


def test_a_learner_is_the_same_alone_and_among_five():
    seeds = [10, 11, 12, 13, 14]
    connected = [True, False, True, True, False]
    five = BatchedSAC(PARAMS, seeds)
    one = BatchedSAC(PARAMS, seeds[3:4])
    for unit in (1, 2):
        torch_seeds = [100 * unit + n for n in range(5)]
        env_seeds = [200 * unit + n for n in range(5)]
        five.train_unit(board_of(connected), 40, torch_seeds, env_seeds)
        one.train_unit(board_of(connected[3:4]), 40, torch_seeds[3:4], env_seeds[3:4])
    assert_identical(five.state(3), one.state(0))
    assert five.state(3).card["replay"]["full"]  # 80 rows into 60: the ring wrapped
    # and the learners differ from each other
    assert not torch.equal(five.state(0).tensors["policy.actor.mu.weight"], five.state(3).tensors["policy.actor.mu.weight"])


def test_resume_mid_run_equals_the_uninterrupted_run():
    seeds, connected = [1, 2], [True, False]
    units = [([31, 32], [41, 42]), ([51, 52], [61, 62]), ([71, 72], [81, 82])]
    straight = BatchedSAC(PARAMS, seeds)
    for torch_seeds, env_seeds in units:
        straight.train_unit(board_of(connected), 30, torch_seeds, env_seeds)
    first = BatchedSAC(PARAMS, seeds)
    first.train_unit(board_of(connected), 30, *units[0])
    saved = [first.state(n) for n in range(2)]
    resumed = BatchedSAC(PARAMS, [0, 0])  # other initial weights: everything comes from the states
    for n in range(2):
        resumed.load_state(n, saved[n], "snapshot")
    for torch_seeds, env_seeds in units[1:]:
        resumed.train_unit(board_of(connected), 30, torch_seeds, env_seeds)
    for n in range(2):
        assert_identical(resumed.state(n), straight.state(n))


def test_learners_at_different_step_counts_train_as_alone():
    """Learner 1 resumes from a unit-1 state while learner 0 is fresh (still in its warm-up)."""
    ahead = BatchedSAC(PARAMS, [7])
    ahead.train_unit(board_of([False]), 30, [3], [4])
    state = ahead.state(0)
    mixed = BatchedSAC(PARAMS, [6, 0])
    mixed.load_state(1, state, "snapshot")
    mixed.train_unit(board_of([True, False]), 12, [8, 9], [10, 11])
    alone_fresh = BatchedSAC(PARAMS, [6])
    alone_fresh.train_unit(board_of([True]), 12, [8], [10])
    alone_ahead = BatchedSAC(PARAMS, [0])
    alone_ahead.load_state(0, state, "snapshot")
    alone_ahead.train_unit(board_of([False]), 12, [9], [11])
    assert_identical(mixed.state(0), alone_fresh.state(0))
    assert_identical(mixed.state(1), alone_ahead.state(0))
    assert mixed.state(0).card["updates"] == 0 and mixed.state(1).card["updates"] > state.card["updates"]


def test_a_state_that_does_not_fit_is_a_one_line_error():
    state = BatchedSAC(PARAMS, [1]).state(0)
    other = BatchedSAC(SACConfig(net_arch=[8, 8], batch_size=8, buffer_size=60), [1])
    with pytest.raises(ConbotsError, match=r"^unit-1: tensor policy.actor.latent_pi.0.weight has shape \(16, 6\)"):
        other.load_state(0, state, "unit-1")
    fixed = BatchedSAC(SACConfig(net_arch=[16, 16], batch_size=8, buffer_size=60, ent_coef=0.1), [1])
    with pytest.raises(ConbotsError, match=r"^unit-1: optimizers \['actor', 'critic', 'ent_coef'\]"):
        fixed.load_state(0, state, "unit-1")
    bigger = BatchedSAC(SACConfig(net_arch=[16, 16], batch_size=8, buffer_size=61), [1])
    with pytest.raises(ConbotsError, match="^unit-1: replay buffer of 60 rows"):
        bigger.load_state(0, state, "unit-1")


@pytest.mark.parametrize(
    ("rows", "fan_in", "fan_out"),
    [(256, 6, 256), (256, 256, 256), (256, 256, 2), (256, 8, 256), (256, 256, 1), (64, 64, 64), (64, 64, 1), (1, 256, 2), (1, 64, 64)],
)
def test_a_stacked_product_does_not_depend_on_how_many_learners_are_stacked(rows, fan_in, fan_out):
    """The layers batched SAC computes (forward and both gradients): learner n's numbers are the same
    among 40 as in a stack of 1, 2 or 3. (A stack of one with one output column takes another BLAS path
    and can differ in the last bit; the critics always stack the twin pair, so never one.)"""
    from conbots_cli.learners.population.stacked import linear

    generator = torch.Generator().manual_seed(fan_in * fan_out + rows)
    x = torch.randn(40, rows, fan_in, generator=generator)
    w = torch.randn(40, fan_in, fan_out, generator=generator)
    b = torch.randn(40, fan_out, generator=generator)

    def forward_and_grads(part: slice):
        xs, ws = x[part].clone().requires_grad_(), w[part].clone().requires_grad_()
        out = linear(xs, ws, b[part])
        return (out.detach(), *torch.autograd.grad(out.square().sum(), (xs, ws)))

    everyone = forward_and_grads(slice(None))
    for size in (1, 2, 3) if fan_out > 1 else (2, 3):
        part = forward_and_grads(slice(10, 10 + size))
        for full, alone in zip(everyone, part):
            assert torch.equal(full[10 : 10 + size], alone)
