"""Instructions -> a target: "find a chair" -> Target(text="chair", class_name="chair").

The verbs, articles and class synonyms come from the prompt file (``prompts/*.yaml``), so a
user teaches new words without touching code. A target outside the known classes is kept as
free text: CLIP scores any text, the oracle scorer needs a known class (it says so).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from cerlp_vln.errors import InputError
from cerlp_vln.vln.prompts import PromptSet

_PUNCT = re.compile(r"[\s.,;:!?\"']+$")


@dataclass(frozen=True)
class Target:
    """What to look for.

    text:       the words CLIP's templates are filled with ("red box").
    class_name: the known class it names ("box"), or None for free text.
    instruction: the instruction it was read from, verbatim.
    """

    text: str
    class_name: str | None
    instruction: str = ""

    @property
    def known(self) -> bool:
        return self.class_name is not None


def parse_instruction(instruction: str, prompts: PromptSet) -> Target:
    """Read the target of a navigation instruction.

    Strips one leading verb phrase (longest first: "go to" before "go"), then articles, then
    trailing punctuation; the rest is the target text. Its class is the known class whose
    synonym occurs in the text as whole words, the longest synonym winning ("office chair"
    over "chair"; "red box" -> "box"), or None.
    """
    if not isinstance(instruction, str) or not instruction.strip():
        raise InputError("instruction is empty: say what to look for, e.g. 'find a chair'")
    check_text(instruction)
    text = " ".join(instruction.lower().split())
    text = _PUNCT.sub("", text)
    text = _PUNCT.sub("", re.sub(r"^please\s+|[,\s]+please$", "", text))
    for verb in sorted(prompts.verbs, key=len, reverse=True):
        if text == verb or text.startswith(verb + " "):
            text = text[len(verb):].strip()
            break
    words = text.split()
    articles = set(prompts.articles)
    while words and words[0] in articles:
        words.pop(0)
    text = _PUNCT.sub("", " ".join(words))
    if not text:
        raise InputError(f"instruction {instruction!r} names no target (e.g. 'find a chair')")
    return Target(text, match_class(text, prompts), instruction)


def check_text(instruction: str) -> None:
    """Refuse an instruction that is not text: bytes that are not UTF-8 reach Python from argv
    as surrogates (``os.fsdecode``), which logs and JSON cannot write."""
    try:
        instruction.encode("utf-8")
    except UnicodeEncodeError as exc:
        raise InputError(f"instruction {instruction!r}: not UTF-8 text (character {exc.start} is a byte "
                         "that is not); give the instruction as UTF-8") from None


def match_class(text: str, prompts: PromptSet) -> str | None:
    """The known class named in ``text`` (whole-word synonym match, longest first), or None."""
    padded = f" {text.lower()} "
    best: tuple[int, str] | None = None
    for syn, name in prompts.synonyms().items():
        if f" {syn} " in padded and (best is None or len(syn) > best[0]):
            best = (len(syn), name)
    return best[1] if best else None
