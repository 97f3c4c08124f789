"""VLN high-level planner: instruction -> region scores (CLIP, or the privileged oracle) ->
the paper's (d_cmd, theta_cmd) rules -> a world-frame goal for the local planner; stop rule.

Importing this package loads no torch or open_clip: ``clip:`` scorers import them when built.
"""

from cerlp_vln.vln.config import VlnConfig, load_vln_config
from cerlp_vln.vln.high_level import HighLevelPlanner
from cerlp_vln.vln.instruction import Target, parse_instruction
from cerlp_vln.vln.prompts import load_prompts
from cerlp_vln.vln.scorer import RegionScorer, list_scorers, make_scorer

__all__ = ["HighLevelPlanner", "RegionScorer", "Target", "VlnConfig", "list_scorers", "load_prompts",
           "load_vln_config", "make_scorer", "parse_instruction"]
