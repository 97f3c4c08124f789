"""Prompt files: the shipped one loads; a bad one fails naming the file and the key."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from cerlp_vln.errors import ConfigError
from cerlp_vln.vln.prompts import PROMPT_ROOT, list_prompt_sets, load_prompts

GOOD = {"templates": ["a photo of a {}."], "background": ["a photo of a wall."],
        "classes": {"chair": ["seat"], "sofa": ["couch"]}, "verbs": ["find"], "articles": ["a"]}


def write(tmp_path: Path, data, name="p.yaml") -> Path:
    path = tmp_path / name
    path.write_text(data if isinstance(data, str) else yaml.safe_dump(data))
    return path


def test_shipped_default_loads():
    assert "default" in list_prompt_sets()
    p = load_prompts("default")
    assert p.source == str(PROMPT_ROOT / "default.yaml")
    assert {"chair", "sofa", "potted plant"} <= set(p.class_names)
    assert p.target_prompts("chair")[0] == "a photo of a chair."
    assert p.synonyms()["couch"] == "sofa"
    assert "go to" in p.verbs and "look for" in p.verbs
    assert not set(p.synonyms()) & {"wall", "floor"}  # no class is also a background prompt


def test_user_file_by_path(tmp_path):
    p = load_prompts(write(tmp_path, GOOD))
    assert p.templates == ("a photo of a {}.",)
    # The class name is always its own first synonym.
    assert dict(p.classes) == {"chair": ("chair", "seat"), "sofa": ("sofa", "couch")}


@pytest.mark.parametrize("change, key, words", [
    ({"templates": None}, "templates", "missing"),
    ({"templates": []}, "templates", "at least one"),
    ({"templates": "a photo of a {}."}, "templates", "list"),
    ({"templates": ["a photo."]}, "templates[0]", "exactly one"),
    ({"templates": ["a {} and a {}."]}, "templates[0]", "exactly one"),
    ({"templates": ["ok {}", "a {name}."]}, "templates[1]", "bare"),
    ({"templates": ["a {:>5}."]}, "templates[0]", "bare"),
    ({"templates": ["a {."]}, "templates[0]", "braces"),
    ({"templates": ["a {}.", "a {}."]}, "templates", "twice"),
    ({"background": ["a photo of a {}."]}, "background[0]", "no '{}'"),
    ({"background": ["wall", 3]}, "background[1]", "string"),
    ({"classes": {}}, "classes", "non-empty"),
    ({"classes": ["chair"]}, "classes", "mapping"),
    ({"classes": {"chair": ["seat"], "sofa": ["seat"]}}, "classes.sofa", "also belongs"),
    ({"classes": {"chair": "seat"}}, "classes.chair", "list"),
    ({"colour": "red"}, "colour", "unknown key"),
])
def test_bad_prompt_file_names_file_and_key(tmp_path, change, key, words):
    data = {**GOOD, **change}
    data = {k: v for k, v in data.items() if v is not None}
    path = write(tmp_path, data)
    with pytest.raises(ConfigError) as err:
        load_prompts(path)
    assert err.value.source == str(path)
    assert err.value.key == key
    assert words in str(err.value)


def test_unreadable_prompt_files(tmp_path):
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_prompts(write(tmp_path, "templates: [unclosed"))
    with pytest.raises(ConfigError, match="mapping"):
        load_prompts(write(tmp_path, "- a list"))
    with pytest.raises(ConfigError, match="known: .*default"):
        load_prompts("no_such_prompt_set")
