"""Stacked torch layers and Adam for N learners of one shape: the arithmetic of batched SAC.

N learners' weights of one layer live in one tensor with the learner first: ``(N, out, in)``
(torch's ``Linear`` orientation) and biases ``(N, out)``. A layer is one ``torch.baddbmm`` over the
N learners; for CPU float32 it runs one matrix product per learner (ATen splits ``bmm`` along the
batch), so learner n's numbers do not depend on N or on its position (tested in
``tests/learners/population/test_sac*.py``).

:class:`StackedAdam` is torch's Adam (its single-tensor CPU formula, defaults β = (0.9, 0.999),
ε = 1e−8, no weight decay) over stacked parameters with one step count per learner, so learners
whose step counts differ (resumed from different snapshots) still update as they would alone.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
from numpy.typing import NDArray

Tensor = torch.Tensor


def linear(x: Tensor, weight: Tensor, bias: Tensor) -> Tensor:
    """``x @ weightᵀ + bias`` per learner: x ``(M, B, in)``, weight ``(M, out, in)``, bias
    ``(M, out)`` → ``(M, B, out)``."""
    return torch.baddbmm(bias.unsqueeze(1), x, weight.transpose(1, 2))


def take_rows(tensors: Sequence[Tensor], rows: Tensor | None, requires_grad: bool = False) -> list[Tensor]:
    """Working copies of learners ``rows`` of ``tensors`` (the tensors themselves when ``rows`` is
    None), as leaves requiring grad when ``requires_grad``."""
    if rows is None:
        return [t.requires_grad_(requires_grad) for t in tensors]
    return [t.detach()[rows].clone().requires_grad_(requires_grad) for t in tensors]


def put_rows(tensors: Sequence[Tensor], work: Sequence[Tensor], rows: Tensor | None) -> None:
    """Write working copies back into learners ``rows`` of ``tensors`` (nothing when ``rows`` is None)."""
    if rows is None:
        return
    with torch.no_grad():
        for tensor, value in zip(tensors, work):
            tensor[rows] = value.detach()


class StackedAdam:
    """Adam over stacked parameters ``(N, …)`` with per-learner step counts (module docstring).

    ``exp_avg`` and ``exp_avg_sq`` are shaped like the parameters; ``steps`` ``(N,)`` counts each
    learner's optimizer steps (torch's ``state["step"]``; 0 means no Adam state yet).
    """

    def __init__(self, params: Sequence[Tensor], lr: float, betas: tuple[float, float] = (0.9, 0.999), eps: float = 1e-8) -> None:
        self.params = list(params)
        self.lr, self.betas, self.eps = float(lr), (float(betas[0]), float(betas[1])), float(eps)
        self.exp_avg = [torch.zeros_like(p, requires_grad=False) for p in self.params]
        self.exp_avg_sq = [torch.zeros_like(p, requires_grad=False) for p in self.params]
        self.steps: NDArray[np.int64] = np.zeros(self.params[0].shape[0], dtype=np.int64)

    def _factors(self, steps: NDArray[np.int64], ndim: int) -> tuple[Tensor, Tensor]:
        """Per-learner ``−lr / (1 − β1^t)`` and ``√(1 − β2^t)`` as float32 ``(M, 1, …)`` (torch
        computes them in double precision and casts to the tensor's float32)."""
        beta1, beta2 = self.betas
        step_size = [-(self.lr / (1 - beta1 ** float(t))) for t in steps]
        root = [(1 - beta2 ** float(t)) ** 0.5 for t in steps]
        shape = (len(steps),) + (1,) * (ndim - 1)
        return torch.tensor(step_size, dtype=torch.float32).view(shape), torch.tensor(root, dtype=torch.float32).view(shape)

    def step(self, work: Sequence[Tensor], grads: Sequence[Tensor], rows: Tensor | None) -> None:
        """One Adam step of learners ``rows`` (all when None): ``work`` are their parameters (the
        stacked tensors themselves, or working copies from :func:`take_rows`), updated in place."""
        index = slice(None) if rows is None else rows.numpy()
        self.steps[index] += 1
        steps = self.steps[index]
        beta1, beta2 = self.betas
        with torch.no_grad():
            for k, (param, grad) in enumerate(zip(work, grads)):
                exp_avg = self.exp_avg[k] if rows is None else self.exp_avg[k][rows]
                exp_avg_sq = self.exp_avg_sq[k] if rows is None else self.exp_avg_sq[k][rows]
                exp_avg.lerp_(grad, 1 - beta1)
                exp_avg_sq.mul_(beta2).addcmul_(grad, grad, value=1 - beta2)
                step_size, root = self._factors(steps, param.dim())
                denom = (exp_avg_sq.sqrt() / root).add_(self.eps)
                param.add_(step_size * exp_avg / denom)
                if rows is not None:
                    self.exp_avg[k][rows] = exp_avg
                    self.exp_avg_sq[k][rows] = exp_avg_sq


def polyak(sources: Sequence[Tensor], targets: Sequence[Tensor], tau: float) -> None:
    """SB3's ``polyak_update``: ``target ← (1 − τ)·target + τ·source``, in place, same operations."""
    with torch.no_grad():
        for source, target in zip(sources, targets):
            target.mul_(1 - tau)
            torch.add(target, source, alpha=tau, out=target)


__all__ = ["StackedAdam", "linear", "polyak", "put_rows", "take_rows"]
