"""Instructions -> targets, with the shipped prompt file's verbs and synonyms."""

from __future__ import annotations

import pytest

from cerlp_vln.errors import InputError
from cerlp_vln.vln.instruction import match_class, parse_instruction
from cerlp_vln.vln.prompts import load_prompts

P = load_prompts("default")


@pytest.mark.parametrize("instruction, text, cls", [
    ("find a chair", "chair", "chair"),
    ("go to the sofa", "sofa", "sofa"),
    ("look for a potted plant", "potted plant", "potted plant"),   # the longer synonym wins over "plant"
    ("navigate to the red box", "red box", "box"),                 # CLIP keeps "red", the class is box
    ("Go to the SOFA.", "sofa", "sofa"),
    ("please find the couch!", "couch", "sofa"),
    ("go to the sofa, please", "sofa", "sofa"),
    ("search for an office chair", "office chair", "chair"),
    ("where is the fridge?", "fridge", "refrigerator"),
    ("chair", "chair", "chair"),                                   # no verb at all
    ("go towards the plant", "plant", "potted plant"),             # "go towards" before "go to"
    ("find a unicorn", "unicorn", None),                           # free text: CLIP only
    ("find a chairlift", "chairlift", None),                       # whole words only
])
def test_parse(instruction, text, cls):
    t = parse_instruction(instruction, P)
    assert (t.text, t.class_name) == (text, cls)
    assert t.known is (cls is not None)
    assert t.instruction == instruction


@pytest.mark.parametrize("bad", ["", "   ", "find", "go to the", "look for a ."])
def test_no_target_is_an_error(bad):
    with pytest.raises(InputError):
        parse_instruction(bad, P)


def test_match_class_longest_synonym():
    assert match_class("big potted plant", P) == "potted plant"
    assert match_class("blue traffic cone", P) == "traffic cone"
    assert match_class("nothing here", P) is None
