"""Stacked torch layers and Adam for N learners of one shape: the arithmetic of batched SAC.

N learners' weights of one layer live in one tensor with the learner first: ``(N, in, out)``
(the transpose of torch's ``Linear`` weight) and biases ``(N, out)``. A layer is one ``torch.baddbmm`` over the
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
    """``x @ weight + bias`` per learner: x ``(M, B, in)``, weight ``(M, in, out)`` (kept transposed
    from torch's ``(out, in)``: a contiguous right operand is ≈ 10–30 % faster in ``bmm``), bias
    ``(M, out)`` → ``(M, B, out)``."""
    return torch.baddbmm(bias.unsqueeze(1), x, weight)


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

    def _factors(self, steps: NDArray[np.int64]) -> tuple[Tensor, Tensor]:
        """Per-learner ``−lr / (1 − β1^t)`` and ``√(1 − β2^t)`` as float32 ``(M,)`` (torch
        computes them in double precision and casts them to the tensor's float32)."""
        beta1, beta2 = self.betas
        step_size = [-(self.lr / (1 - beta1 ** float(t))) for t in steps]
        root = [(1 - beta2 ** float(t)) ** 0.5 for t in steps]
        return torch.tensor(step_size, dtype=torch.float32), torch.tensor(root, dtype=torch.float32)

    def step(self, work: Sequence[Tensor], grads: Sequence[Tensor], rows: Tensor | None) -> None:
        """One Adam step of learners ``rows`` (all when None): ``work`` are their parameters (the
        stacked tensors themselves, or working copies from :func:`take_rows`), updated in place.
        torch's operations in torch's order (``lerp_``, ``mul_``/``addcmul_``, ``sqrt``, ``/``,
        ``add_(ε)``, ``param + (−step_size · m) / denom``), batched over the tensors with
        ``torch._foreach_*`` (the same kernels per tensor)."""
        index = slice(None) if rows is None else rows.numpy()
        self.steps[index] += 1
        beta1, beta2 = self.betas
        step_size, root = self._factors(self.steps[index])
        shaped = {p.dim(): (step_size.view(-1, *[1] * (p.dim() - 1)), root.view(-1, *[1] * (p.dim() - 1))) for p in work}
        with torch.no_grad():
            exp_avg = self.exp_avg if rows is None else [m[rows] for m in self.exp_avg]
            exp_avg_sq = self.exp_avg_sq if rows is None else [v[rows] for v in self.exp_avg_sq]
            torch._foreach_lerp_(exp_avg, list(grads), 1 - beta1)
            torch._foreach_mul_(exp_avg_sq, beta2)
            torch._foreach_addcmul_(exp_avg_sq, list(grads), list(grads), value=1 - beta2)
            denom = torch._foreach_sqrt(exp_avg_sq)
            torch._foreach_div_(denom, [shaped[p.dim()][1] for p in work])
            torch._foreach_add_(denom, self.eps)
            update = torch._foreach_mul(exp_avg, [shaped[p.dim()][0] for p in work])
            torch._foreach_div_(update, denom)
            torch._foreach_add_(list(work), update)
            if rows is not None:
                for k in range(len(work)):
                    self.exp_avg[k][rows] = exp_avg[k]
                    self.exp_avg_sq[k][rows] = exp_avg_sq[k]


def polyak(sources: Sequence[Tensor], targets: Sequence[Tensor], tau: float) -> None:
    """SB3's ``polyak_update``: ``target ← (1 − τ)·target + τ·source``, in place, same operations."""
    with torch.no_grad():
        for source, target in zip(sources, targets):
            target.mul_(1 - tau)
            torch.add(target, source, alpha=tau, out=target)


__all__ = ["StackedAdam", "linear", "polyak", "put_rows", "take_rows"]
