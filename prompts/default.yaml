# CLIP prompts for the VLN high-level planner (cerlp_vln/vln/prompts.py loads and checks this file).
# Edit freely; `--set vln.prompts=my_prompts` (or a path) selects another file.
#
# A region's score is the probability that the target is in it:
#   softmax(logit_scale * cos(image, [target, background_1, ..., background_n]))[target]
# so the background prompts are the alternatives the target competes with. With n background
# prompts chance level is 1 / (n + 1): keep the list short and about things a robot sees
# when the target is NOT there.

# Target templates: each holds exactly one "{}" for the target text; their text embeddings are
# averaged (CLIP's prompt ensembling, Radford et al. 2021, Sec. 3.1.4).
templates:
  - "a photo of a {}."
  - "a photo of the {}."
  - "a cropped photo of a {}."
  - "a photo of a {} in a room."

# Background / negative prompts: full sentences, no "{}".
background:
  - "a photo of a wall."
  - "a photo of an empty floor."
  - "a photo of a corridor."
  - "a photo of a ceiling."

# Known target classes: class name -> synonyms (a synonym in the instruction selects the class;
# the class name is always a synonym of itself). The oracle scorer needs a known class; CLIP
# also accepts free text ("the red box" -> class "box", CLIP prompt "red box").
classes:
  chair: [chair, chairs, office chair, armchair, stool, seat]
  sofa: [sofa, couch, settee]
  potted plant: [potted plant, plant, houseplant, flower pot, pot plant]
  table: [table, desk, dining table, coffee table]
  box: [box, cardboard box, crate, carton]
  traffic cone: [traffic cone, cone]
  barrel: [barrel, drum]
  bed: [bed]
  tv: [tv, television, monitor, screen]
  refrigerator: [refrigerator, fridge]
  door: [door]
  person: [person, human, man, woman]

# Leading phrases stripped from an instruction before the target is read ("find a chair" -> "chair").
# Longest match first; matching ignores case and trailing punctuation.
verbs:
  - find
  - go to
  - go towards
  - go toward
  - walk to
  - move to
  - drive to
  - head to
  - head towards
  - navigate to
  - look for
  - search for
  - approach
  - locate
  - reach
  - where is
  - take me to
  - bring me to

# Articles and fillers stripped after the verb ("the", "a", "an", "some").
articles: [a, an, the, some, any]
