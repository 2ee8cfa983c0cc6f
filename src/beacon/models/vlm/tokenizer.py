"""A word-level tokenizer over the procedural benchmark's vocabulary, for the from-scratch tiny VLM.

Built with the ``tokenizers`` library and wrapped as a transformers ``PreTrainedTokenizerFast``, so it saves
and loads from a local folder like any other tokenizer. Lower-cases; splits words and punctuation.
"""

from __future__ import annotations

import re

from transformers import PreTrainedTokenizerFast

from beacon.data.stage1 import DIRECTIONS
from beacon.geometry import VIEW_NAMES

PAD, UNK, BOS, EOS = "[PAD]", "[UNK]", "<s>", "</s>"
IMAGE_TOKEN = "<IMG_CONTEXT>"
NAV_TOKEN = "[NAV]"
SPECIAL_TOKENS = (PAD, UNK, BOS, EOS, IMAGE_TOKEN, NAV_TOKEN)


def procedural_vocabulary() -> list[str]:
    """Every word the procedural instructions, the Stage-1 answers and the prompt can contain."""
    from beacon.data.stage1 import TEMPLATE
    from beacon.sim.procedural.catalogue import CATEGORIES, COLOURS, ROOM_TYPES
    from beacon.sim.procedural.instructions import SIDES, TEMPLATES

    text = [t for options in TEMPLATES.values() for t in options] + list(SIDES.values())
    text += list(COLOURS) + [c.name for c in CATEGORIES] + list(ROOM_TYPES) + list(VIEW_NAMES)
    text += [TEMPLATE, "small big", " ".join(DIRECTIONS), "instruction :", "0 1 2 3 4 5 6 7 8 9 . , meters meter"]
    words = set()
    for line in text:
        words.update(re.findall(r"\w+|[^\w\s]+", line.lower().replace("{", " ").replace("}", " ")))
    return sorted(words)


def build_tokenizer(extra_words: tuple[str, ...] = ()) -> PreTrainedTokenizerFast:
    """A word-level tokenizer: special tokens first, then the procedural vocabulary, then ``extra_words``."""
    from tokenizers import Tokenizer, models, normalizers, pre_tokenizers

    vocabulary = {token: i for i, token in enumerate(SPECIAL_TOKENS)}
    for word in [*procedural_vocabulary(), *extra_words]:
        vocabulary.setdefault(word, len(vocabulary))
    core = Tokenizer(models.WordLevel(vocab=vocabulary, unk_token=UNK))
    core.normalizer = normalizers.Lowercase()
    core.pre_tokenizer = pre_tokenizers.Whitespace()
    tokenizer = PreTrainedTokenizerFast(
        tokenizer_object=core,
        pad_token=PAD,
        unk_token=UNK,
        bos_token=BOS,
        eos_token=EOS,
        additional_special_tokens=[IMAGE_TOKEN, NAV_TOKEN],
    )
    return tokenizer
