"""The LSTM language model both stages share: p(words | a conditioning vector).

As in UMD RefExp (reference/grounding.md §1c) the conditioning vector is a static input fed at
every step beside the word embedding; it also sets the initial state. Sequences are laid out
as input `[BOS, w1..wn]`, target `[w1..wn, EOS]`, padded with PAD.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import Tensor, nn

from grounding.text import Vocab


def as_token_list(tokens: Tensor | Sequence[int]) -> list[int]:
    """Word ids as a list, UNK dropped (as UMD drops unknown words from its sequences)."""
    ids = tokens.tolist() if isinstance(tokens, Tensor) else list(tokens)
    return [int(i) for i in ids if int(i) != Vocab.UNK]


def pack_sequences(token_lists: Sequence[Sequence[int]]) -> tuple[Tensor, Tensor]:
    """(inputs, targets), both (B, T) int64: `[BOS, w..]` and `[w.., EOS]`, PAD-padded."""
    longest = max((len(t) for t in token_lists), default=0) + 1
    inputs = torch.full((len(token_lists), longest), Vocab.PAD, dtype=torch.long)
    targets = torch.full_like(inputs, Vocab.PAD)
    for i, toks in enumerate(token_lists):
        ids = torch.tensor(list(toks), dtype=torch.long)
        inputs[i, 0] = Vocab.BOS
        inputs[i, 1 : len(ids) + 1] = ids
        targets[i, : len(ids)] = ids
        targets[i, len(ids)] = Vocab.EOS
    return inputs, targets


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
        """(B,) mean per-token log p of each row's target sequence (EOS included, PAD not)."""
        lp = self.token_logprobs(cond, inputs, targets)
        return lp.sum(dim=1) / (targets != Vocab.PAD).sum(dim=1)

    def mean_logprob(self, cond: Tensor, tokens: Tensor | Sequence[int]) -> Tensor:
        """(B,) mean per-token log p of one word sequence (EOS included) under each cond row."""
        inputs, targets = pack_sequences([as_token_list(tokens)])
        rows = len(cond)
        return self.sequence_logprob(cond, inputs.expand(rows, -1), targets.expand(rows, -1))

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
