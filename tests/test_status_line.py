"""The status line of ``run``: one line rewritten in place on a terminal, nothing on a pipe."""

from __future__ import annotations

import io
from types import SimpleNamespace

import numpy as np

from cerlp_vln.commands.status_line import StatusLine


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def decision(scores, region="center", theta=0.0, d=2.0, reached=False):
    return SimpleNamespace(high_level=SimpleNamespace(
        scores=SimpleNamespace(scores=np.asarray(scores)), reached=reached,
        command=SimpleNamespace(best_region=region, theta_cmd_rad=theta, d_cmd_m=d)))


NOTHING = SimpleNamespace(high_level=None)


def test_status_line_rewrites_one_line_with_time_decision_s_max_and_distance():
    term = Terminal()
    line = StatusLine(term, max_time_s=90, min_interval_s=0.0)
    line.update(0.0, np.array([0.0, 0.0, 0.0]), decision([0.1, 0.3, 0.2]))
    line.update(0.1, np.array([3.0, 4.0, 0.0]), NOTHING)              # 5 m driven (3-4-5)
    line.update(0.2, np.array([3.0, 4.0, 0.0]), decision([0.9, 0.5, 0.2], "left", 0.5236, 1.3))
    text = term.getvalue()
    assert "\n" not in text and text.count("\r") == 3                # rewritten in place, never a new line
    last = text.split("\r")[-1]
    assert last.startswith("t   0.2/90 s | decision 2: left +30 deg, d 1.3 m | S_max 0.90 | driven 5.00 m")
    line.close()
    assert term.getvalue().endswith("\r\x1b[K")                     # erased before the summary


def test_status_line_writes_nothing_to_a_pipe():
    pipe = io.StringIO()
    line = StatusLine(pipe, min_interval_s=0.0)
    line.update(0.0, np.zeros(3), decision([0.9, 0.9, 0.9], reached=True))
    line.close()
    assert pipe.getvalue() == "" and line.decision == "STOP" and line.decisions == 1


def test_status_line_names_the_target_of_an_errand_as_it_changes():
    term = Terminal()
    line = StatusLine(term, max_time_s=90, min_interval_s=0.0)
    line.update(0.0, np.zeros(3), SimpleNamespace(high_level=None, target="1/2 chair"))
    assert "| target 1/2 chair | decision 0" in term.getvalue().split("\r")[-1]
    line.update(0.1, np.zeros(3), SimpleNamespace(high_level=None, target="2/2 sofa"))
    assert "| target 2/2 sofa |" in term.getvalue().split("\r")[-1]
