"""Instructions -> targets: "find a chair" -> Target(text="chair", class_name="chair"), and an
errand "go to the chair, then the sofa" -> the two targets in that order (``parse_targets``).

The verbs, articles and class synonyms come from the prompt file (``prompts/*.yaml``), so a
user teaches new words without touching code. A target outside the known classes is kept as
free text where the scorer can use it (CLIP scores any text) and refused where it cannot (the
oracle, the simulator's rooms): ``parse_targets(..., free_text=False)``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from cerlp_vln.errors import InputError
from cerlp_vln.vln.prompts import PromptSet

_PUNCT = re.compile(r"[\s.,;:!?\"']+$")
# What people put between the steps of an errand: the longer phrase first ("and then" before "and").
_SEPARATORS = re.compile(r"\n|[,;]|\b(?:and then|and after that|after that|followed by|then|and)\b", re.IGNORECASE)
# Words that open a step without naming anything ("first the chair, next the sofa").
_FILLERS = ("first", "next", "finally", "also", "please", "lastly")
# A negation cannot be followed ("find a chair, not the sofa"): it is refused, never dropped.
_NEGATIONS = frozenset({"not", "no", "don't", "dont", "do not", "never", "except", "without", "avoid", "nor",
                        "neither", "but not", "instead of", "other than"})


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


def parse_targets(instruction: str, prompts: PromptSet, free_text: bool = True) -> tuple[Target, ...]:
    """The targets of an instruction, in order: split on new lines, commas, semicolons and the
    sequence words people use ("and", "then", "and then", "after that", "followed by"), each step
    read by ``parse_instruction`` (its verb, articles and class synonyms). One target: what
    ``parse_instruction`` gives.

    Refused with one ``InputError`` before any work: a negation ("not the sofa": it would be
    silently dropped otherwise), a step that names no target, and, with ``free_text`` False, a
    step naming no known class (the message lists the words and the known classes).
    """
    if not isinstance(instruction, str) or not instruction.strip():
        raise InputError("instruction is empty: say what to look for, e.g. 'find a chair'")
    check_text(instruction)
    flat = " ".join(instruction.lower().split())
    negation = next((w for w in sorted(_NEGATIONS, key=len, reverse=True)
                     if re.search(rf"(?<![\w']){re.escape(w)}(?![\w'])", flat)), None)
    if negation is not None:
        raise InputError(f"instruction {instruction!r}: {negation!r} is a negation, which is not understood; "
                         "name only what to go to, in order (e.g. 'find a chair, then a sofa')")
    steps = [_strip_fillers(part) for part in _SEPARATORS.split(instruction)]
    steps = [part for part in steps if part]
    if not steps:
        raise InputError(f"instruction {instruction!r} names no target (e.g. 'find a chair')")
    targets = []
    for part in steps:
        try:
            targets.append(parse_instruction(part, prompts))
        except InputError:
            raise InputError(f"instruction {instruction!r}: {part!r} names no target "
                             "(e.g. 'find a chair, then a sofa')") from None
    unknown = [t.text for t in targets if not t.known]
    if unknown and not free_text:
        words = ", ".join(repr(u) for u in unknown)
        what = "is not a known class" if len(unknown) == 1 else "are not known classes"
        raise InputError(f"instruction {instruction!r}: {words} {what} (known: {', '.join(prompts.class_names)}; "
                         "add a class or a synonym to the prompt file)")
    return tuple(targets)


def _strip_fillers(part: str) -> str:
    """One step of an errand without its opening fillers and trailing punctuation ('' if nothing is left)."""
    words = _PUNCT.sub("", part.strip()).split()
    while words and words[0].lower() in _FILLERS:
        words.pop(0)
    return " ".join(words)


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
        # English plurals of the synonym's last word count too ("sofas", "boxes").
        if any(f" {form} " in padded for form in (syn, syn + "s", syn + "es")) and (best is None or len(syn) > best[0]):
            best = (len(syn), name)
    return best[1] if best else None
