"""Instructions -> targets, with the shipped prompt file's verbs and synonyms."""

from __future__ import annotations

import pytest

from cerlp_vln.errors import InputError
from cerlp_vln.vln.instruction import match_class, parse_instruction, parse_targets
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


# -- errands: several targets in order --------------------------------------------------------------
@pytest.mark.parametrize("instruction, classes", [
    ("find a chair and a sofa", ["chair", "sofa"]),
    ("find a sofa and a chair", ["sofa", "chair"]),                    # the order given, not the longest synonym
    ("find a chair\nfind a sofa", ["chair", "sofa"]),                   # one per line
    ("go to the chair, then the sofa", ["chair", "sofa"]),
    ("go to the chair and then the sofa", ["chair", "sofa"]),
    ("Find the chair; after that the couch.", ["chair", "sofa"]),       # case, synonym, punctuation
    ("first the table, next the sofas, finally the boxes", ["table", "sofa", "box"]),   # fillers, plurals
    ("find a chair then a plant followed by a cone", ["chair", "potted plant", "traffic cone"]),
    ("go to the office chair, then the red box", ["chair", "box"]),
    ("find a chair", ["chair"]),
    ("go to the sofa, please", ["sofa"]),                               # "please" is no step of its own
    ("find a sandbox", [None]),                                         # "and" only as a whole word
])
def test_parse_targets_in_order(instruction, classes):
    targets = parse_targets(instruction, P)
    assert [t.class_name for t in targets] == classes


def test_parse_targets_keeps_free_text_per_target():
    red, sofa = parse_targets("find the red box, then the couch", P, free_text=False)
    assert (red.text, red.class_name) == ("red box", "box")            # CLIP is prompted with "red box"
    assert (sofa.text, sofa.class_name) == ("couch", "sofa")
    assert parse_targets("find a unicorn, then a chair", P)[0].class_name is None   # CLIP scores any text


@pytest.mark.parametrize("bad, words", [
    ("find a unicorn, then a chair", ["'unicorn' is not a known class", "known: chair"]),
    ("find a unicorn and a dragon", ["'unicorn', 'dragon' are not known classes"]),
    ("find a chair, not the sofa", ["'not' is a negation"]),
    ("go to the table but not the chair", ["'but not' is a negation"]),
    ("find a chair; don't touch the box", ["\"don't\" is a negation"]),
    ("find a box without the plant", ["'without' is a negation"]),
    ("find a chair, then find", ["'find' names no target"]),
    (", and then ,", ["names no target"]),
])
def test_parse_targets_refuses_what_it_cannot_use(bad, words):
    with pytest.raises(InputError) as err:
        parse_targets(bad, P, free_text=False)
    message = str(err.value)
    assert "\n" not in message and repr(bad) in message
    for w in words:
        assert w in message, message
