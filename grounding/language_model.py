"""The LSTM language model both stages share: p(words | a conditioning vector).

As in UMD RefExp (reference/grounding.md §1c) the conditioning vector is a static input fed at
every step beside the word embedding; it also sets the initial state. Sequences are laid out
as input `[BOS, w1..wn]`, target `[w1..wn, EOS]`, padded with PAD.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
import torch.nn.functional as F
from torch import Tensor, nn
from torch.nn.utils.rnn import pack_padded_sequence

from grounding.text import Vocab


def as_token_list(tokens: Tensor | Sequence[int]) -> list[int]:
    """Word ids as a list, UNK dropped (as UMD drops unknown words from its sequences)."""
    ids = tokens.tolist() if isinstance(tokens, Tensor) else list(tokens)
    return [int(i) for i in ids if int(i) != Vocab.UNK]


def pack_sequences(token_lists: Sequence[Sequence[int]]) -> tuple[Tensor, Tensor]:
    """(inputs, targets), both (B, T) int64: `[BOS, w..]` and `[w.., EOS]`, PAD-padded."""
    lengths = torch.tensor([len(t) for t in token_lists], dtype=torch.long)
    words = torch.tensor([int(w) for t in token_lists for w in t], dtype=torch.long)
    longest = int(lengths.max()) + 1 if len(lengths) else 1
    inputs = torch.full((len(token_lists), longest), Vocab.PAD, dtype=torch.long)
    targets = torch.full_like(inputs, Vocab.PAD)
    # Row-major order of the word positions is the words' order: row by row, left to right.
    is_word = torch.arange(longest)[None] < lengths[:, None]
    targets[is_word] = words
    targets[torch.arange(len(lengths)), lengths] = Vocab.EOS
    inputs[:, 0] = Vocab.BOS
    inputs[:, 1:][is_word[:, :-1]] = words
    return inputs, targets


class _PackedLSTM(torch.autograd.Function):
    """One LSTM layer over a packed batch (rows longest first, `batch_sizes` rows running at
    each step) whose input's share of the gates comes in two parts: `gx` (N, 4H) per token and
    `gs` (B, 4H) per row, the same at every step (the static conditioning vector, biases
    included). nn.LSTM computes the static share at every step and, padded, every row to the
    longest; here each step multiplies only the rows still running. Gate order as nn.LSTM's
    (input, forget, cell, output); back-propagation through time is written out below."""

    @staticmethod
    def forward(  # type: ignore[override]
        ctx: torch.autograd.function.FunctionCtx,
        gx: Tensor,
        gs: Tensor,
        h0: Tensor,
        c0: Tensor,
        w_hh: Tensor,
        batch_sizes: list[int],
    ) -> Tensor:
        hid = h0.shape[1]
        gates = torch.empty_like(gx)
        cells = torch.empty(len(gx), hid, dtype=gx.dtype)
        ys = torch.empty_like(cells)
        h, c, off = h0, c0, 0
        for n in batch_sizes:
            g = gates[off : off + n]
            torch.addmm(torch.add(gx[off : off + n], gs[:n]), h[:n], w_hh.t(), out=g)
            g[:, : 2 * hid].sigmoid_()
            g[:, 2 * hid : 3 * hid].tanh_()
            g[:, 3 * hid :].sigmoid_()
            i, f, cand, o = g.chunk(4, dim=1)
            c = torch.addcmul(f * c[:n], i, cand, out=cells[off : off + n])
            h = torch.mul(o, torch.tanh(c), out=ys[off : off + n])
            off += n
        ctx.save_for_backward(gates, cells, ys, h0, c0, w_hh)
        ctx.batch_sizes = batch_sizes  # type: ignore[attr-defined]
        return ys

    @staticmethod
    def backward(  # type: ignore[override]
        ctx: torch.autograd.function.FunctionCtx, dy: Tensor
    ) -> tuple[Tensor | None, ...]:
        gates, cells, ys, h0, c0, w_hh = ctx.saved_tensors  # type: ignore[attr-defined]
        sizes: list[int] = ctx.batch_sizes  # type: ignore[attr-defined]
        starts = [0]
        for n in sizes[:-1]:
            starts.append(starts[-1] + n)
        dgates = torch.empty_like(gates)
        dh = torch.zeros_like(h0)
        dc = torch.zeros_like(c0)
        for t in range(len(sizes) - 1, -1, -1):
            off, n = starts[t], sizes[t]
            prev = slice(starts[t - 1], starts[t - 1] + n) if t else None
            c_prev = cells[prev] if prev is not None else c0[:n]
            i, f, cand, o = gates[off : off + n].chunk(4, dim=1)
            tc = torch.tanh(cells[off : off + n])
            dh_t = dy[off : off + n] + dh[:n]
            dc_t = dc[:n] + dh_t * o * (1 - tc * tc)
            di, df, dcand, do = dgates[off : off + n].chunk(4, dim=1)
            torch.mul(dh_t * tc, o * (1 - o), out=do)
            torch.mul(dc_t * cand, i * (1 - i), out=di)
            torch.mul(dc_t * c_prev, f * (1 - f), out=df)
            torch.mul(dc_t * i, 1 - cand * cand, out=dcand)
            # Going back, the rows running only grow: rows past the last step's are still 0.
            torch.mul(dc_t, f, out=dc[:n])
            torch.mm(dgates[off : off + n], w_hh, out=dh[:n])
        # The weights' gradients in one product: each step's gates against the hidden state
        # it read (the step before's rows still running, h0 at the first step).
        h_prev = torch.cat([h0] + [ys[starts[t - 1] : starts[t - 1] + n]
                                   for t, n in enumerate(sizes) if t])  # fmt: skip
        dw_hh = dgates.t() @ h_prev
        rows = torch.cat([torch.arange(n) for n in sizes])
        dgs = torch.zeros(len(h0), gates.shape[1], dtype=gates.dtype).index_add_(0, rows, dgates)
        return dgates, dgs, dh, dc, dw_hh, None


class ConditionedLM(nn.Module):
    """LSTM over [word embedding, static(cond)] with state initialised from cond.

    cond (B, cond_dim) float32; token ids (B, T) int64.
    """

    def __init__(
        self,
        vocab_size: int,
        cond_dim: int,
        word_dim: int = 64,
        static_dim: int = 128,
        hidden: int = 256,
        dropout: float = 0.2,
    ) -> None:
        super().__init__()
        self.hidden = hidden
        self.embed = nn.Embedding(vocab_size, word_dim, padding_idx=Vocab.PAD)
        self.static = nn.Sequential(nn.Linear(cond_dim, static_dim), nn.ReLU())
        self.init = nn.Linear(cond_dim, 2 * hidden)
        self.lstm = nn.LSTM(word_dim + static_dim, hidden, batch_first=True)
        self.drop = nn.Dropout(dropout)
        self.out = nn.Linear(hidden, vocab_size)

    def _state(self, cond: Tensor) -> tuple[Tensor, Tensor]:
        h0, c0 = torch.tanh(self.init(cond)).chunk(2, dim=1)
        return h0[None].contiguous(), c0[None].contiguous()

    def logits(self, cond: Tensor, inputs: Tensor) -> Tensor:
        """(B, T, V) next-word logits for teacher-forced `inputs` (B, T). Padding at the end
        does not change the earlier steps; batch similar lengths together to waste less."""
        static = self.static(cond)[:, None].expand(-1, inputs.shape[1], -1)
        x = torch.cat([self.drop(self.embed(inputs)), static], dim=2)
        y, _ = self.lstm(x, self._state(cond))
        return self.out(self.drop(y))

    def token_logprobs(self, cond: Tensor, inputs: Tensor, targets: Tensor) -> Tensor:
        """(B, T) log p(target_t | inputs_<=t, cond); 0 where the target is PAD."""
        logp = torch.log_softmax(self.logits(cond, inputs), dim=2)
        picked = logp.gather(2, targets[:, :, None])[:, :, 0]
        return picked * (targets != Vocab.PAD)

    def sequence_logprob(self, cond: Tensor, inputs: Tensor, targets: Tensor) -> Tensor:
        """(B,) mean per-token log p of each row's target sequence (EOS included, PAD not);
        stage 2's training and validation batches go this way (`sequence_sums`)."""
        return self.sequence_sums(cond, inputs, targets) / (targets != Vocab.PAD).sum(dim=1)

    def sequence_sums(self, cond: Tensor, inputs: Tensor, targets: Tensor) -> Tensor:
        """(B,) summed log p of each row's target sequence: `token_logprobs(...).sum(1)` (to
        float rounding) for a batch of mixed lengths without the padding. The rows go through
        `_PackedLSTM`; the embedding, dropout and output layer see only real tokens."""
        lengths = (targets != Vocab.PAD).sum(dim=1)
        # Inputs and targets packed together: (N, 2) real tokens, time-major, longest row first.
        packed = pack_padded_sequence(torch.stack([inputs, targets], dim=2), lengths,
                                      batch_first=True, enforce_sorted=False)  # fmt: skip
        order, back = packed.sorted_indices, packed.unsorted_indices
        assert order is not None and back is not None
        sizes = [int(n) for n in packed.batch_sizes]
        width = self.embed.embedding_dim
        w_ih, w_hh, b_ih, b_hh = self.lstm.all_weights[0]
        gx = F.linear(self.drop(self.embed(packed.data[:, 0])), w_ih[:, :width])
        gs = F.linear(self.static(cond), w_ih[:, width:], b_ih + b_hh)
        h0, c0 = (s[0, order] for s in self._state(cond))
        y = _PackedLSTM.apply(gx, gs[order], h0, c0, w_hh, sizes)
        logp = torch.log_softmax(self.out(self.drop(y)), dim=1)
        picked = logp.gather(1, packed.data[:, 1:])[:, 0]
        rows = torch.cat([torch.arange(n) for n in sizes])
        return torch.zeros(len(cond), dtype=logp.dtype).index_add(0, rows, picked)[back]

    def mean_logprob(self, cond: Tensor, tokens: Tensor | Sequence[int]) -> Tensor:
        """(B,) mean per-token log p of one word sequence (EOS included) under each cond row."""
        inputs, targets = pack_sequences([as_token_list(tokens)])
        rows = len(cond)
        lp = self.token_logprobs(cond, inputs.expand(rows, -1), targets.expand(rows, -1))
        return lp.sum(dim=1) / len(targets[0])

    def greedy(
        self,
        cond: Tensor,
        max_len: int,
        allowed: Tensor | None = None,
        prefix: Sequence[int] = (),
        min_len: int = 0,
    ) -> list[list[int]]:
        """Greedy word ids for each cond row, without BOS/EOS, at most `max_len` words, drawn
        from the `allowed` (V,) bool words (and EOS) when given; with `prefix`, the words
        that continue it (the prefix fed teacher-forced, not returned), at least `min_len`."""
        rows = len(cond)
        static = self.static(cond)[:, None]
        state = self._state(cond)
        word = torch.tensor([[Vocab.BOS, *prefix]] * rows, dtype=torch.long)
        out: list[list[int]] = [[] for _ in range(rows)]
        done = torch.zeros(rows, dtype=torch.bool)
        banned = torch.zeros(self.out.out_features, dtype=torch.bool)
        if allowed is not None:
            banned = ~allowed.clone()
            banned[Vocab.EOS] = False
        banned[[Vocab.PAD, Vocab.BOS, Vocab.UNK]] = True
        for step in range(max_len):
            y, state = self.lstm(
                torch.cat([self.embed(word), static.expand(-1, word.shape[1], -1)], dim=2), state
            )
            logits = self.out(y[:, -1])
            logits[:, banned] = float("-inf")
            if step < min_len:
                logits[:, Vocab.EOS] = float("-inf")
            word = logits.argmax(dim=1, keepdim=True)
            done |= word[:, 0] == Vocab.EOS
            if bool(done.all()):
                break
            for i in torch.nonzero(~done)[:, 0].tolist():
                out[i].append(int(word[i, 0]))
        return out
