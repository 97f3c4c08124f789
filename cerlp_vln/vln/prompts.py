"""CLIP prompt sets: target templates, background prompts, known classes, instruction verbs.

Prompts are data (``prompts/*.yaml`` beside ``configs/``), so a user edits them without
touching code; ``load_prompts("default")`` or ``load_prompts(path)`` reads one file and checks
it strictly: every error names the file and the key, as config errors do.
"""

from __future__ import annotations

import os
import string
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cerlp_vln.config import load_yaml, looks_like_path
from cerlp_vln.errors import ConfigError

PROMPT_ROOT = Path(os.environ.get("CERLP_VLN_PROMPTS", Path(__file__).resolve().parents[2] / "prompts"))

_KEYS = ("templates", "background", "classes", "verbs", "articles")
_REQUIRED = ("templates", "background", "classes")
# Bounds on a prompt file (the shipped one holds 12 classes): CLIP encodes every template per
# class and every background sentence, so an untrusted file must not ask for millions.
MAX_CLASSES = 1000
MAX_ENTRIES = 200        # templates, background sentences, verbs, articles, synonyms of one class


@dataclass(frozen=True)
class PromptSet:
    """A validated prompt file.

    templates:  format strings with exactly one ``{}`` (the target text).
    background: full sentences the target competes with in the per-region softmax.
    classes:    class name -> synonyms (lower case; the name itself is always included).
    verbs:      leading phrases of an instruction ("go to"), stripped before the target.
    articles:   words stripped after the verb ("the", "a").
    source:     the file it came from (for messages).
    """

    templates: tuple[str, ...]
    background: tuple[str, ...]
    classes: tuple[tuple[str, tuple[str, ...]], ...]
    verbs: tuple[str, ...] = ()
    articles: tuple[str, ...] = ()
    source: str = "<memory>"

    @property
    def class_names(self) -> tuple[str, ...]:
        return tuple(name for name, _ in self.classes)

    def synonyms(self) -> dict[str, str]:
        """synonym -> class name, over all classes."""
        return {syn: name for name, syns in self.classes for syn in syns}

    def target_prompts(self, target_text: str) -> list[str]:
        """The templates filled with ``target_text``."""
        return [t.format(target_text) for t in self.templates]


def list_prompt_sets() -> list[str]:
    """Names of the shipped prompt files."""
    return sorted(p.stem for p in PROMPT_ROOT.glob("*.yaml"))


def resolve_prompts(name_or_path: str | Path) -> Path:
    """The name of a shipped prompt file (``default`` -> prompts/default.yaml), or a path, which
    must exist (``my/default.yaml`` that is not there is an error, not the shipped set)."""
    path = Path(name_or_path)
    if looks_like_path(name_or_path):
        if not path.is_file():
            raise ConfigError(str(name_or_path), None, "file not found (a shipped prompt set is named without a "
                                                       f"folder or .yaml: {', '.join(list_prompt_sets())})")
        return path
    shipped = PROMPT_ROOT / f"{name_or_path}.yaml"
    if str(name_or_path) and shipped.is_file():
        return shipped
    raise ConfigError(str(name_or_path), None,
                      f"no such file, and not a shipped prompt set (known: {', '.join(list_prompt_sets())})")


def load_prompts(name_or_path: str | Path = "default") -> PromptSet:
    """Read and validate a prompt file; see ``prompts/default.yaml`` for the format."""
    path = resolve_prompts(name_or_path)
    return prompts_from_dict(load_yaml(path), str(path))


def prompts_from_dict(data: dict[str, Any], source: str) -> PromptSet:
    """Validate a parsed prompt mapping; errors name ``source`` and the key."""
    unknown = sorted(set(data) - set(_KEYS))
    if unknown:
        raise ConfigError(source, unknown[0], f"unknown key (expected one of: {', '.join(_KEYS)})")
    for key in _REQUIRED:
        if key not in data:
            raise ConfigError(source, key, "missing required key")
    templates = _strings(data["templates"], source, "templates")
    for i, t in enumerate(templates):
        n_fields = _format_fields(t, source, f"templates[{i}]")
        if n_fields != 1:
            raise ConfigError(source, f"templates[{i}]",
                              f"must hold exactly one '{{}}' for the target, got {n_fields} in {t!r}")
    background = _strings(data["background"], source, "background")
    for i, b in enumerate(background):
        if _format_fields(b, source, f"background[{i}]"):
            raise ConfigError(source, f"background[{i}]", f"is a full sentence and takes no '{{}}': {b!r}")
    classes = _classes(data["classes"], source)
    verbs = _strings(data.get("verbs", []), source, "verbs", allow_empty=True)
    articles = _strings(data.get("articles", []), source, "articles", allow_empty=True)
    return PromptSet(templates, background, classes, tuple(v.lower() for v in verbs),
                     tuple(a.lower() for a in articles), source)


def _strings(value: Any, source: str, key: str, allow_empty: bool = False) -> tuple[str, ...]:
    if not isinstance(value, list):
        raise ConfigError(source, key, f"must be a list of strings, got {type(value).__name__}")
    if not value and not allow_empty:
        raise ConfigError(source, key, "must hold at least one entry")
    if len(value) > MAX_ENTRIES:
        raise ConfigError(source, key, f"holds {len(value)} entries, more than the {MAX_ENTRIES} a prompt file may")
    out: dict[str, None] = {}    # ordered, and a repeat found in O(1)
    for i, v in enumerate(value):
        if not isinstance(v, str) or not v.strip():
            raise ConfigError(source, f"{key}[{i}]", f"must be a non-empty string, got {v!r}")
        text = " ".join(v.split())
        if text in out:
            raise ConfigError(source, key, f"lists {text!r} twice")
        out[text] = None
    return tuple(out)


def _format_fields(text: str, source: str, key: str) -> int:
    """Number of ``{}`` fields; named/indexed fields and stray braces are errors."""
    try:
        parsed = list(string.Formatter().parse(text))
    except ValueError as exc:
        raise ConfigError(source, key, f"bad braces in {text!r}: {exc}") from None
    fields = [name for _, name, spec, conv in parsed if name is not None]
    if any(name != "" for name in fields) or any(spec or conv for _, name, spec, conv in parsed if name is not None):
        raise ConfigError(source, key, f"use a bare '{{}}' (no names, indices or format specs) in {text!r}")
    return len(fields)


def _classes(value: Any, source: str) -> tuple[tuple[str, tuple[str, ...]], ...]:
    if not isinstance(value, dict) or not value:
        raise ConfigError(source, "classes", "must be a non-empty mapping of class name -> list of synonyms")
    if len(value) > MAX_CLASSES:
        raise ConfigError(source, "classes", f"holds {len(value)} classes, more than the {MAX_CLASSES} a prompt "
                                             "file may")
    owner: dict[str, str] = {}   # synonym -> its class: every check below is a lookup, linear in all
    out: dict[str, tuple[str, ...]] = {}
    for name, syns in value.items():
        key = f"classes.{name}"
        if not isinstance(name, str) or not name.strip():
            raise ConfigError(source, key, "class names must be non-empty strings")
        norm = " ".join(name.lower().split())
        if norm in out:
            raise ConfigError(source, key, f"class {norm!r} is listed twice")
        listed = _strings(syns, source, key, allow_empty=True) if syns is not None else ()
        # The name is always a synonym of itself, first, so "chair" selects "chair".
        all_syns = tuple(dict.fromkeys((norm, *(s.lower() for s in listed))))
        for s in all_syns:
            if s in owner and owner[s] != norm:
                raise ConfigError(source, key, f"synonym {s!r} also belongs to class {owner[s]!r}")
            owner[s] = norm
        out[norm] = all_syns
    return tuple(out.items())
