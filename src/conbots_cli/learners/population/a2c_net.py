"""N SB3 actor-critic networks in one flat buffer, policy and value MLPs fused layer by layer.

The batched A2C (:mod:`conbots_cli.learners.population.a2c`) trains N copies of SB3's default
``ActorCriticPolicy`` for a 6-number observation and a 2-number action: a policy MLP and a value MLP
of the same hidden sizes (64-64, tanh), the heads ``action_net`` (64 → 2) and ``value_net``
(64 → 1), and a state-independent ``log_std`` (2,). At this size the cost of a training step is the
number of torch calls, not arithmetic, so the two MLPs are evaluated together:

* **layer 0** of both MLPs is one matrix ``(N, in, 2H)``: policy columns ``[:H]``, value columns
  ``[H:]``; one ``baddbmm`` over the N learners gives both hidden states;
* **hidden layers k ≥ 1** are ``(N, 2, H, H)``, read as ``2N`` matrices (learner n's policy at
  ``2n``, its value at ``2n + 1``): one ``baddbmm`` for both;
* **the heads** are ``(N, 2, H, A)`` the same way: ``action_net`` at ``[:, 0]``, ``value_net`` in
  column 0 of ``[:, 1]``; the value head's other columns are zero and stay zero (their gradient is
  exactly zero, so RMSprop never moves them);
* ``log_std`` is ``(N, A)``.

Weights are kept as ``x @ W`` (the transpose of torch's ``Linear.weight``; a contiguous right
operand is the faster ``bmm``). Every block is contiguous in one flat float32 buffer
(:attr:`StackedActorCritic.flat`), block after block, padded to a multiple of 64 numbers, so
clipping and RMSprop are one compiled pass over the buffers
(:meth:`StackedActorCritic.clipped_rmsprop_step`), and the gradients (:attr:`StackedActorCritic.grad_flat`) and RMSprop's ``square_avg`` have the same
layout. :meth:`StackedActorCritic.sb3_view` maps each of SB3's parameter names to a strided view
``(N, *SB3 shape)`` of any such buffer (the snapshots keep SB3's names and layout).

Why the numbers of a learner do not depend on N: each ``bmm`` computes one matrix product per batch
entry (ATen loops over the batch on the CPU), reductions run over a learner's own rows, and the
element-wise optimizer has no scalar tail (the buffer is a multiple of 64), so every element goes
through the same vectorised kernel whatever its position (tested bitwise: a learner alone and
among others).

The gradients are written out by hand (:meth:`StackedActorCritic.backward`): autograd's math of
the same forward pass, without its per-node cost (tested against autograd).
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from conbots_cli.errors import ConbotsError
from conbots_cli.learners.population.kernels import clipped_rmsprop, gradient_norms

Tensor = torch.Tensor
PAD_TO = 64
"""The flat buffers' length is a multiple of this (no scalar tail in element-wise kernels)."""
_HIDDEN = re.compile(r"^mlp_extractor\.(policy|value)_net\.(\d+)\.(weight|bias)$")


@dataclass(frozen=True)
class Block:
    """One fused parameter: its place ``[offset, offset + size)`` in the flat buffer and shape ``(N, …)``."""

    name: str
    offset: int
    shape: tuple[int, ...]

    @property
    def size(self) -> int:
        return math.prod(self.shape)


@dataclass
class ForwardCache:
    """What :meth:`StackedActorCritic.forward` keeps for :meth:`StackedActorCritic.backward`:
    the input ``(N, B, in)`` and every hidden layer's tanh output ``(2N, B, H)`` (learner n's
    policy rows at 2n, its value rows at 2n + 1)."""

    x: Tensor
    hidden: list[Tensor]
    slopes: list[Tensor] | None = None
    """The tanh slopes 1 − h² of :attr:`hidden` (computed by :meth:`StackedActorCritic.backward` when not given)."""


class StackedActorCritic:
    """N SB3 ``ActorCriticPolicy`` parameter sets, fused and flat (module docstring).

    ``policies`` are SB3 policies built alike (their weights are copied in, learner n from
    ``policies[n]``). Raises ``ConbotsError`` when the policy and value MLPs differ in shape.
    """

    def __init__(self, policies: Sequence[Any]) -> None:
        named = [dict(policy.named_parameters()) for policy in policies]
        self.count = count = len(named)
        self.sb3_shapes = {name: tuple(p.shape) for name, p in named[0].items()}
        widths = self._hidden_widths(self.sb3_shapes)
        self.inputs, self.actions = self.sb3_shapes["mlp_extractor.policy_net.0.weight"][1], self.sb3_shapes["log_std"][0]
        self.width = widths[0]
        self.depth = len(widths)
        shapes = [("layer0.weight", (count, self.inputs, 2 * self.width)), ("layer0.bias", (count, 1, 2 * self.width))]
        for k in range(1, self.depth):
            shapes += [(f"layer{k}.weight", (count, 2, self.width, self.width)), (f"layer{k}.bias", (count, 2, 1, self.width))]
        shapes += [("head.weight", (count, 2, self.width, self.actions)), ("head.bias", (count, 2, 1, self.actions)), ("log_std", (count, self.actions))]
        self.blocks: dict[str, Block] = {}
        offset = 0
        for name, shape in shapes:
            self.blocks[name] = Block(name, offset, shape)
            offset += math.prod(shape)
        self.flat = torch.zeros(-(-offset // PAD_TO) * PAD_TO)
        self.grad_flat = torch.zeros_like(self.flat)
        self.params = self.views(self.flat)
        self.grads = self.views(self.grad_flat)
        self._sb3 = self._sb3_selectors()
        with torch.no_grad():
            for name in self.sb3_shapes:
                target = self.sb3_view(self.flat, name)
                for n, params in enumerate(named):
                    target[n] = params[name].detach()
        self._ws: list[tuple[Tensor, Tensor]] = []
        for k in range(1, self.depth):
            self._ws.append((self.params[f"layer{k}.bias"].view(2 * count, 1, self.width), self.params[f"layer{k}.weight"].view(2 * count, self.width, self.width)))
        self._block_offsets = np.array([b.offset for b in self.blocks.values()], dtype=np.int64)
        self._block_sizes = np.array([b.size // count for b in self.blocks.values()], dtype=np.int64)
        self._head = (self.params["head.bias"].view(2 * count, 1, self.actions), self.params["head.weight"].view(2 * count, self.width, self.actions))

    @staticmethod
    def _hidden_widths(shapes: dict[str, tuple[int, ...]]) -> list[int]:
        """The hidden widths of SB3's policy MLP, checked equal to the value MLP's."""
        layers: dict[str, dict[int, tuple[int, ...]]] = {"policy": {}, "value": {}}
        for name, shape in shapes.items():
            if (match := _HIDDEN.match(name)) and match.group(3) == "weight":
                layers[match.group(1)][int(match.group(2))] = shape
        policy = [layers["policy"][k] for k in sorted(layers["policy"])]
        value = [layers["value"][k] for k in sorted(layers["value"])]
        if not policy or policy != value or len({shape[0] for shape in policy}) != 1:
            raise ConbotsError("the batched A2C engine needs policy and value MLPs of one equal hidden width; use --engine sb3")
        return [shape[0] for shape in policy]

    # -- layouts -------------------------------------------------------------------------------

    def views(self, buffer: Tensor) -> dict[str, Tensor]:
        """Every block of ``buffer`` (laid out as :attr:`flat`) as a view ``(N, …)``."""
        return {name: buffer[b.offset : b.offset + b.size].view(b.shape) for name, b in self.blocks.items()}

    def _sb3_selectors(self) -> dict[str, Callable[[dict[str, Tensor]], Tensor]]:
        """SB3 name → a function of a buffer's block views giving that parameter ``(N, *SB3 shape)``."""
        H, A = self.width, self.actions
        selectors: dict[str, Callable[[dict[str, Tensor]], Tensor]] = {}
        for name in self.sb3_shapes:
            match = _HIDDEN.match(name)
            if match:
                part = 0 if match.group(1) == "policy" else 1
                k = int(match.group(2)) // 2  # SB3 numbers Linear layers 0, 2, 4 (tanh in between)
                columns = slice(part * H, (part + 1) * H)
                if k == 0:
                    selectors[name] = (lambda v, c=columns: v["layer0.weight"][:, :, c].transpose(1, 2)) if match.group(3) == "weight" else (lambda v, c=columns: v["layer0.bias"][:, 0, c])
                else:
                    selectors[name] = (lambda v, k=k, p=part: v[f"layer{k}.weight"][:, p].transpose(1, 2)) if match.group(3) == "weight" else (lambda v, k=k, p=part: v[f"layer{k}.bias"][:, p, 0])
            elif name == "action_net.weight":
                selectors[name] = lambda v: v["head.weight"][:, 0].transpose(1, 2)
            elif name == "action_net.bias":
                selectors[name] = lambda v: v["head.bias"][:, 0, 0]
            elif name == "value_net.weight":
                selectors[name] = lambda v: v["head.weight"][:, 1, :, :1].transpose(1, 2)
            elif name == "value_net.bias":
                selectors[name] = lambda v: v["head.bias"][:, 1, 0, :1]
            elif name == "log_std":
                selectors[name] = lambda v: v["log_std"]
            else:
                raise ConbotsError(f"the batched A2C engine does not know SB3 parameter {name!r}; use --engine sb3")
        if A < 1 or H < 1:
            raise ConbotsError("the batched A2C engine needs a non-empty network")
        return selectors

    def sb3_view(self, buffer: Tensor, name: str) -> Tensor:
        """SB3 parameter ``name`` of every learner in ``buffer`` (laid out as :attr:`flat`): a
        strided view ``(N, *SB3 shape)`` (write through it to set it)."""
        return self._sb3[name](self.views(buffer))

    # -- forward and backward ------------------------------------------------------------------

    def forward(self, x: Tensor) -> tuple[Tensor, Tensor, ForwardCache]:
        """Action means ``(N, B, A)`` and values ``(N, B)`` of observations ``x`` ``(N, B, in)``
        (SB3's ``forward`` without sampling), and the cache for :meth:`backward`. No gradients."""
        count, B, H = self.count, x.shape[1], self.width
        with torch.no_grad():
            h = torch.tanh(torch.baddbmm(self.params["layer0.bias"], x, self.params["layer0.weight"]))
            # (N, B, 2H) → (2N, B, H): learner n's policy rows at 2n, its value rows at 2n + 1 (a view when B = 1)
            h = h.view(count, B, 2, H).transpose(1, 2).reshape(2 * count, B, H)
            hidden = [h]
            for bias, weight in self._ws:
                h = torch.tanh(torch.baddbmm(bias, h, weight))
                hidden.append(h)
            out = torch.baddbmm(self._head[0], h, self._head[1]).view(count, 2, B, self.actions)
        return out[:, 0], out[:, 1, :, 0], ForwardCache(x, hidden)

    def step_forward(self, x: Tensor, hidden: Sequence[Tensor], out: Tensor) -> None:
        """:meth:`forward` for one observation per learner, ``x`` ``(N, 1, in)``, with the
        fewest torch calls: every hidden layer's tanh output written into ``hidden[k]`` ``(2N, H)``
        and the heads' output into ``out`` ``(2N, A)`` (row 2n: learner n's action means; row
        2n + 1, column 0: its value). The same operations as :meth:`forward`."""
        count, H, A = self.count, self.width, self.actions
        # with one row, layer 0's (N, 1, 2H) output is already (2N, 1, H) in memory
        torch.tanh(torch.baddbmm(self.params["layer0.bias"], x, self.params["layer0.weight"]), out=hidden[0].view(count, 1, 2 * H))
        h = hidden[0].view(2 * count, 1, H)
        for k, (bias, weight) in enumerate(self._ws):
            torch.tanh(torch.baddbmm(bias, h, weight), out=hidden[k + 1].view(2 * count, 1, H))
            h = hidden[k + 1].view(2 * count, 1, H)
        torch.baddbmm(self._head[0], h, self._head[1], out=out.view(2 * count, 1, A))

    def backward(self, cache: ForwardCache, grad_out: Tensor, grad_log_std: Tensor) -> list[GradientTerm]:
        """The gradient of a loss whose gradients with respect to the heads' outputs are
        ``grad_out`` ``(N, 2, B, A)`` (``[:, 0]``: the action means, ``[:, 1, :, 0]``: the values,
        the rest zero) and with respect to ``log_std`` ``(N, A)``, back through the forward pass
        of ``cache`` (∂tanh = 1 − h²), as one :class:`GradientTerm` per block: each layer's
        inputs and the gradient at its outputs (:meth:`write_gradients` forms the gradients).
        Nothing is written."""
        count, H, A = self.count, self.width, self.actions
        B = grad_out.shape[2]
        terms: list[GradientTerm] = []
        with torch.no_grad():
            delta = grad_out.reshape(2 * count, B, A)
            h = cache.hidden[-1]
            terms += [GradientTerm("head.weight", delta, h), GradientTerm("head.bias", delta)]
            slopes = cache.slopes if cache.slopes is not None else [1.0 - a * a for a in cache.hidden]
            grad = torch.bmm(delta, self._head[1].transpose(1, 2))
            for k in range(self.depth - 1, 0, -1):
                delta = grad * slopes[k]  # through layer k's tanh
                below = cache.hidden[k - 1]
                terms += [GradientTerm(f"layer{k}.weight", delta, below), GradientTerm(f"layer{k}.bias", delta)]
                grad = torch.bmm(delta, self._ws[k - 1][1].transpose(1, 2))
            delta = grad * slopes[0]  # (2N, B, H), through layer 0's tanh
            delta = delta.view(count, 2, B, H).transpose(1, 2).reshape(count, B, 2 * H)
            terms += [GradientTerm("layer0.weight", delta, cache.x), GradientTerm("layer0.bias", delta)]
            terms.append(GradientTerm("log_std", grad_log_std.reshape(count, 1, A)))
        return terms

    # -- the optimizer -------------------------------------------------------------------------

    def write_gradients(self, terms: Sequence[GradientTerm]) -> None:
        """Write the gradient of ``terms`` (:meth:`backward`) into :attr:`grad_flat`, every block
        overwritten: G = xᵀ·delta by ``bmm``, a bias's (input a column of ones) by a sum over the rows."""
        for term in terms:
            matrices, _, outputs = term.delta.shape
            target = self.grads[term.block].view(matrices, -1, outputs)
            if term.x is None:
                torch.sum(term.delta, dim=1, keepdim=True, out=target)
            else:
                torch.bmm(term.x.transpose(1, 2), term.delta, out=target)

    def clip_coefficients(self, max_norm: float) -> tuple[Tensor, Tensor]:
        """``clip_grad_norm_``'s factor per learner ``(N,)`` for the gradients in
        :attr:`grad_flat`, min(1, max_norm / (‖g‖ + 1e−6)), and ‖g‖ itself ``(N,)``: the norm of
        all the learner's gradient numbers, summed in float64 and rounded to float32
        (:func:`~conbots_cli.learners.population.kernels.gradient_norms`; SB3's norm of the
        per-parameter norms in float32 is the same number to float rounding)."""
        norms = np.empty(self.count)
        gradient_norms(self.grad_flat.numpy(), self._block_offsets, self._block_sizes, norms)
        total = norms.astype(np.float32)
        coef = np.minimum(np.float32(max_norm) / (total + np.float32(1e-6)), np.float32(1.0))
        return torch.from_numpy(coef), torch.from_numpy(total)

    def clip_gradients(self, max_norm: float) -> Tensor:
        """Scale every learner's gradient in :attr:`grad_flat` as ``clip_grad_norm_`` scales a
        policy's (:meth:`clip_coefficients`); returns ‖g‖ before clipping ``(N,)``."""
        coef, total = self.clip_coefficients(max_norm)
        for g in self.grads.values():
            g.mul_(coef.view(self.count, *([1] * (g.dim() - 1))))
        return total

    def clipped_rmsprop_step(self, terms: Sequence[GradientTerm], square_avg: Tensor, max_norm: float, alpha: float, eps: float, lr: float) -> Tensor:
        """Write the gradient of ``terms`` (:meth:`write_gradients`), then :meth:`clip_gradients`
        and torch's single-tensor RMSprop step (no momentum, not centred) in one compiled pass
        (:func:`~conbots_cli.learners.population.kernels.clipped_rmsprop`: the same operations;
        :attr:`grad_flat` keeps the unclipped gradient). Returns ‖g‖ before clipping ``(N,)``."""
        self.write_gradients(terms)
        coef, total = self.clip_coefficients(max_norm)
        f32 = np.float32
        clipped_rmsprop(
            self.flat.numpy(), self.grad_flat.numpy(), square_avg.numpy(), coef.numpy(), self._block_offsets, self._block_sizes,
            f32(alpha), f32(1 - alpha), f32(eps), f32(-lr),
        )
        return total


@dataclass(frozen=True)
class GradientTerm:
    """One block's gradient as G_r = x_rᵀ · delta_r for its R matrices: ``delta`` ``(R, B, out)``
    the gradient at the layer's outputs, ``x`` ``(R, B, in)`` its inputs; ``None`` for a bias or
    ``log_std`` (an input of ones: G is the sum of the rows of ``delta``)."""

    block: str
    delta: Tensor
    x: Tensor | None = None


__all__ = ["Block", "ForwardCache", "GradientTerm", "StackedActorCritic", "PAD_TO"]
