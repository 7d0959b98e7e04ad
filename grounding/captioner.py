"""Stage 1, the semantic captioner (paper §III-A): an LSTM that describes a region from its
feature. Generation gives each region a caption; comprehension scores a query by its caption
loss per region, and the lowest loss is the best match (argmin L(R, S, I), paper Eq. 2)."""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Iterable, Sequence

import torch
from torch import Tensor, nn

from grounding.language_model import ConditionedLM, as_token_list, pack_sequences
from grounding.text import SPECIALS, Vocab, caption_lookup

# A word naming one attribute value in this share of the regions it describes is a name of it.
KIN_PURITY = 0.95


class Captioner(nn.Module):
    """p(description | f): f (N, feat_dim) float32 region features from RegionEncoder.

    `caption_map` (V,) int64 sends each word id to the caption word it is scored as: itself
    for the words of the training descriptions, an in-caption WordNet stand-in of the same
    meaning for others (a base form: "cups" -> "cup"; a synonym: "grey" -> "gray", "little"
    -> "small"), -1 for the rest ("the", "left", "of"), which never follow a region in
    training, so their probabilities are noise (`learn_words`). `word_kin` (V,) sends each
    caption word to the first of its kin, the words that name the same category, colour or
    size in the training descriptions ("cube" and "block", "plate" and "dish": `learn_kin`).
    """

    def __init__(
        self,
        vocab_size: int,
        feat_dim: int = 128,
        word_dim: int = 64,
        hidden: int = 256,
        max_len: int = 8,
    ) -> None:
        super().__init__()
        self.max_len = max_len
        self.lm = ConditionedLM(vocab_size, feat_dim, word_dim=word_dim, hidden=hidden)
        self.caption_map: Tensor
        self.register_buffer("caption_map", torch.arange(vocab_size))
        # log p(word) said of a region at all, marginal over the training regions
        # (`learn_prior`): what `word_evidence` compares a scene's support with.
        self.word_prior: Tensor
        self.register_buffer("word_prior", torch.zeros(vocab_size))
        self.word_kin: Tensor
        self.register_buffer("word_kin", torch.arange(vocab_size))

    def learn_words(
        self,
        descriptions: Sequence[Sequence[int]],
        vocab: Vocab,
        alternatives: Callable[[str], Iterable[str]] = caption_lookup,
    ) -> None:
        """Caption words = the word ids of the training descriptions; every other vocabulary
        word maps to its first stand-in among them (`alternatives`: the WordNet rule that
        maps out-of-vocabulary words, but none for graded adjectives: text.caption_lookup),
        else -1. Through adjective senses alone, as before, the plurals of "the left one of
        the two cans" named nothing, so the query passed every object to stage 2
        (comparatives 75 -> 88 % on val), and "the bigger bowl" was scored as a large one."""
        used = {i for ids in descriptions for i in ids}
        mapping = torch.full_like(self.caption_map, -1)
        for i, word in enumerate(vocab.words):
            if i in used:
                mapping[i] = i
            elif i >= len(SPECIALS):
                ids = (vocab.word_id(w) for w in alternatives(word) if w in vocab)
                mapping[i] = next((j for j in ids if j in used), -1)
        self.caption_map.copy_(mapping)

    def learn_kin(self, descriptions: Sequence[Sequence[Sequence[int]]], labels: Tensor) -> None:
        """Sets `word_kin` from each training region's descriptions (token ids, caption words)
        and its attribute labels (R, A) (trainsets.attribute_labels, -1 = none): a word that
        describes regions of one value of just one attribute at least KIN_PURITY of the time
        names that value, and the words naming one value are kin. Training draws a category's name
        among its synonyms at random, so the captioner's odds between "cube" and "block" on a
        region are noise: `word_evidence` judges a word by its best kin."""
        seen: Counter[int] = Counter()
        named: Counter[tuple[int, int, int]] = Counter()
        for texts, row_labels in zip(descriptions, labels.tolist(), strict=True):
            for word in {i for text in texts for i in text}:
                seen[word] += 1
                named.update((word, k, v) for k, v in enumerate(row_labels) if v >= 0)
        pure: dict[int, list[tuple[int, int]]] = {}
        for (word, k, v), n in sorted(named.items()):
            if n >= KIN_PURITY * seen[word]:
                pure.setdefault(word, []).append((k, v))
        first: dict[tuple[int, int], int] = {}
        kin = torch.arange(len(self.word_kin))
        for word, values in sorted(pure.items()):
            # A word that fits two attributes ("small" said only of small balls) names neither.
            if len(values) == 1:
                kin[word] = first.setdefault(values[0], word)
        self.word_kin.copy_(kin)

    def caption_tokens(self, tokens: Tensor | Sequence[int]) -> list[int]:
        """A query's word ids as caption words, in order (UNK and non-caption words dropped)."""
        mapped = [int(self.caption_map[i]) for i in as_token_list(tokens)]
        return [i for i in mapped if i >= 0]

    def phrases(self, tokens: Tensor | Sequence[int]) -> list[list[int]]:
        """The query's caption words in runs that other words separate: "the bowl in front of
        the green package" -> [bowl], [green, package], each a description-like phrase."""
        runs: list[list[int]] = [[]]
        for i in as_token_list(tokens):
            mapped = int(self.caption_map[i])
            if mapped >= 0:
                runs[-1].append(mapped)
            elif runs[-1]:
                runs.append([])
        return [r for r in runs if r]

    @torch.no_grad()
    def phrase_gaps(self, f: Tensor, phrases: Sequence[Sequence[int]]) -> list[Tensor]:
        """Per phrase, (len(phrase),) for each of its words: its log p on the phrase's best
        region minus its best log p on any region (0 where it fits best; EOS not counted),
        the best region being the one whose worst such word is highest. Low for a word when
        the words of the phrase fit best on different regions ("pink" in "the pink mug"
        beside a red mug and a pink ball); [] without phrases or regions.
        f: (N, D) region features; phrases: caption word ids (Captioner.phrases)."""
        if not phrases or len(f) == 0:
            return []
        inputs, targets = pack_sequences([list(p) for p in phrases])
        n, k = len(f), len(phrases)
        lp = self.lm.token_logprobs(
            f.repeat_interleave(k, dim=0), inputs.repeat(n, 1), targets.repeat(n, 1)
        ).view(n, k, -1)
        words = (targets != Vocab.PAD) & (targets != Vocab.EOS)  # (k, T)
        # Each word against its best region: what no region says well is not held against
        # the query (a rare synonym), only words that fit best on different regions are.
        rel = lp - lp.max(dim=0, keepdim=True).values
        worst = rel.masked_fill(~words[None], 0.0).min(dim=2).values  # (N, k)
        best = worst.argmax(dim=0)  # (k,) each phrase's best region
        return [rel[int(best[j]), j, : len(p)] for j, p in enumerate(phrases)]

    @torch.no_grad()
    def next_word_logprobs(self, f: Tensor, captions: Sequence[Sequence[int]]) -> Tensor:
        """(N, T, V) log p of every word after each start of each region's own caption (the
        generated word ids `captions`: after BOS, after its first word, ...), -inf past the
        caption's end; what `word_evidence` reads, the same for every query on a scene."""
        if len(captions) == 0:
            return torch.zeros(0, 1, self.lm.out.out_features)
        inputs, _ = pack_sequences([list(c) for c in captions])  # [BOS, c1 .. cn], PAD after
        logp = torch.log_softmax(self.lm.logits(f, inputs), dim=2)
        lengths = torch.tensor([len(c) for c in captions])
        after = torch.arange(inputs.shape[1])[None] <= lengths[:, None]  # (N, T) real starts
        return logp.masked_fill(~after[:, :, None], float("-inf"))

    @torch.no_grad()
    def learn_prior(self, f: Tensor, batch: int = 512) -> None:
        """Sets `word_prior` from (M, D) features of training regions: per word, the log of its
        mean over the regions of its best probability after a start of the region's own
        caption; the language-only reference a scene's support is judged against, so a rare
        synonym ("tumbler") is not taken for an absent thing."""
        total = torch.zeros_like(self.word_prior, dtype=torch.float64)
        for i in range(0, len(f), batch):
            chunk = f[i : i + batch]
            best = self.next_word_logprobs(chunk, self.generate(chunk)).amax(dim=1)
            total += best.double().exp().sum(dim=0)
        prior = (total / max(len(f), 1)).clamp_min(1e-12).log().float()
        self.word_prior.copy_(prior)

    def word_evidence(self, next_logprobs: Tensor, words: Sequence[int]) -> Tensor:
        """(W,) for each caption word of a query: its best log p on any region of the scene
        after any start of that region's own caption (`next_logprobs` from
        `next_word_logprobs`), minus `word_prior`: how much more the scene says it than regions
        in general. A word is scored where a description would say it (descriptions name size,
        colour and category in turn): about 0 or above for a word something in view bears,
        strongly negative for a colour or category nothing has (what `phrase_gaps`, relative
        to the best region, cannot see). A word counts as its best kin (`word_kin`): an
        occluded block captioned "small ball" gave "cube" -6.6 nats and "block" -1.3."""
        if not words or len(next_logprobs) == 0:
            return torch.zeros(len(words))
        every = next_logprobs.amax(dim=(0, 1)) - self.word_prior  # (V,)
        kin = self.word_kin
        return torch.stack([every[kin == kin[i]].max() for i in words])

    def token_logprobs(self, f: Tensor, inputs: Tensor, targets: Tensor) -> Tensor:
        """(B, T) log p of each target word (0 at PAD), teacher-forced; for training."""
        return self.lm.token_logprobs(f, inputs, targets)

    @torch.no_grad()
    def nll(self, f: Tensor, tokens: Tensor | Sequence[int]) -> Tensor:
        """(N,) the comprehension loss L(R, S, I) of a query for every region: the mean
        negative log-likelihood of its caption words (the others dropped, `tokens` (T,) word
        ids) as the start of the region's description. EOS is not scored: a query is part
        of a description ("the grey one ..." says the target is grey, not that "grey" is all
        there is to say of it), and with EOS the grey objects whose descriptions go on to
        name their category scored worse than a grey ball, and relevancy clustering split
        them (val, two-stage: 95.9 -> 96.4 %). A query without caption words is scored by
        EOS alone, as every region's description is then equally unspoken."""
        words = self.caption_tokens(tokens)
        if not words:
            return -self.lm.mean_logprob(f, words)
        inputs, targets = pack_sequences([words])
        rows = len(f)
        lp = self.lm.token_logprobs(f, inputs.expand(rows, -1), targets.expand(rows, -1))
        return -lp[:, : len(words)].mean(dim=1)

    @torch.no_grad()
    def generate(self, f: Tensor) -> list[list[int]]:
        """Greedy caption word ids for each of the N regions (no BOS/EOS)."""
        allowed = self.caption_map == torch.arange(len(self.caption_map))
        return self.lm.greedy(f, self.max_len, allowed=allowed)
